"""sampeff.unwrap: every method on generated meshes, packing, options, fallbacks."""

import numpy as np
import pytest
import xatlas
from shapes import SHAPES, developable_strip, sphere, torus

import sampeff
from sampeff import score
from sampeff.charts import uv_charts
from sampeff.domain import uv_coverage
from sampeff.unwrap import match_faces
from sampeff.errors import InvalidMeshError, InvalidOptionError, MethodFailedError
from sampeff.jacobian import triangle_areas, uv_signed_area
from sampeff.mesh import make_uvmesh
from sampeff.unwrap import (
    CHART_OPTIONS,
    DEFAULT_METHODS,
    METHODS,
    PACK_OPTIONS,
    method_options,
    pack,
    resolve_options,
    unwrap,
    unwrap_with_info,
)
from sampeff.unwrap._worker import run_isolated


@pytest.fixture(scope="module")
def shapes():
    return {name: make() for name, make in SHAPES.items()}


def _fresh_process(mesh, method, **options):
    out, info, _ = run_isolated(mesh, method, timeout=600, **options)
    return out, info


def _texel_area(mesh):
    w, h = mesh.textures[0].size
    return uv_signed_area(mesh.uv, mesh.uv_faces, (w, h))


@pytest.mark.parametrize("shape", list(SHAPES))
@pytest.mark.parametrize("method", DEFAULT_METHODS)
def test_every_method_covers_every_face_inside_the_unit_square(shapes, method, shape):
    vertices, faces = shapes[shape]
    # MeshLab's Voronoi atlas seeds its random generator once per process: only a first
    # call is reproducible, so it runs in a fresh worker, as sampeff compare runs it
    run = _fresh_process if method == "meshlab-voronoi" else unwrap_with_info
    out, info = run((vertices, faces), method)
    # same geometry, same face order
    np.testing.assert_array_equal(out.faces, faces)
    np.testing.assert_array_equal(out.vertices, vertices)
    assert np.isfinite(out.uv).all()
    assert out.uv.min() >= 0.0 and out.uv.max() <= 1.0
    # every face has a UV triangle of its own: nonzero area, no two charts overlapping
    assert (np.abs(_texel_area(out)) > 0).all()
    assert uv_coverage(out.uv[out.uv_faces], 256).overlap == 0.0
    # the atlas size is the texture size, and the scores are taken in it
    assert out.textures[0].size == tuple(info.atlas_size)
    assert info.n_atlases == len(out.textures) == 1
    assert info.n_fallback_charts == 0


@pytest.mark.parametrize("method", ["slim", "lscm", "arap", "xatlas"])
def test_developable_strip_is_near_isometric_up_to_packing(shapes, method):
    vertices, faces = shapes["developable_strip"]
    s = score(unwrap((vertices, faces), method)).scores
    # xatlas stretches every chart to whole texels in x and in y (ceil of its extents),
    # so even an isometric chart loses about 1/extent of isotropy: hence 1%, not 1e-6
    assert s.efficiency_inf == pytest.approx(s.utilization, rel=0.01)
    assert s.efficiency_2 == pytest.approx(s.utilization, rel=0.01)
    assert s.min_isotropy > 0.99


def test_harmonic_is_not_isometric_on_the_strip(shapes):
    # the fixed circular boundary cannot unroll a 2:1 rectangle: the test above can fail
    vertices, faces = shapes["developable_strip"]
    s = score(unwrap((vertices, faces), "harmonic")).scores
    assert s.efficiency_inf < 0.5 * s.utilization


def test_scores_in_texel_space_of_a_non_square_atlas(shapes):
    vertices, faces = shapes["developable_strip"]
    out = unwrap((vertices, faces), "xatlas")
    w, h = out.textures[0].size
    assert max(w, h) / min(w, h) > 1.5  # a 2:1 strip gives a wide atlas
    right = score(out).scores
    wrong = score(out, texture_size=(1024, 1024)).scores  # as if the UVs were square texels
    assert right.min_isotropy > 0.99
    assert wrong.min_isotropy < 0.8


def test_charts_are_packed_at_one_texel_density(shapes):
    # every chart is rescaled to its 3D area before packing: texels per area agree
    vertices, faces = shapes["torus"]
    out = unwrap((vertices, faces), "lscm")
    ch = uv_charts(out.vertices, out.faces, out.uv, out.uv_faces)
    a3 = np.bincount(ch.labels, weights=triangle_areas(vertices, faces))
    auv = np.bincount(ch.labels, weights=np.abs(_texel_area(out)))
    density = auv / a3
    assert ch.n_charts > 3
    np.testing.assert_allclose(density, np.median(density), rtol=0.05)


def test_uv_layouts_get_the_texel_budget_of_xatlas_charts(shapes):
    # xatlas halves UV-mesh chart areas when it estimates texels per unit; unwrap
    # estimates it itself, so a repacked layout is not sqrt(2) finer than xatlas's own
    vertices, faces = shapes["sphere"]
    own = unwrap((vertices, faces), "xatlas")
    repacked = unwrap((vertices, faces), "lscm")
    texels = [np.abs(_texel_area(m)).sum() for m in (own, repacked)]
    assert texels[1] / texels[0] == pytest.approx(1.0, rel=0.15)


def test_pack_options_reach_every_method(shapes):
    vertices, faces = shapes["capped_cylinder"]
    small = unwrap((vertices, faces), "slim", resolution=256)
    large = unwrap((vertices, faces), "slim", resolution=2048)
    assert max(small.textures[0].size) < 400
    assert max(large.textures[0].size) > 1600
    padded = unwrap((vertices, faces), "lscm", padding=4)
    plain = unwrap((vertices, faces), "lscm")
    assert score(padded).scores.utilization < score(plain).scores.utilization


def test_unwrap_is_deterministic(shapes):
    vertices, faces = shapes["capped_cylinder"]
    for method in ("xatlas", "slim", "lscm", "meshlab-trivial"):
        a, b = unwrap((vertices, faces), method), unwrap((vertices, faces), method)
        np.testing.assert_array_equal(a.uv, b.uv)
        np.testing.assert_array_equal(a.uv_faces, b.uv_faces)
    # the Voronoi atlas only on a first call in a process (see above)
    a, b = (_fresh_process((vertices, faces), "meshlab-voronoi")[0] for _ in range(2))
    np.testing.assert_array_equal(a.uv, b.uv)


def test_uvmesh_input_keeps_geometry_and_source(shapes):
    vertices, faces = shapes["developable_strip"]
    mesh = make_uvmesh(vertices, faces, vertices[:, :2], source="strip.obj")
    out = unwrap(mesh, "lscm", charts="input")
    assert out.source == "strip.obj"
    assert any("1 input UV charts" in n for n in out.notes)
    assert out.n_faces == mesh.n_faces


@pytest.mark.parametrize(
    "shape, expected",
    [("sphere", "1 closed genus-0 pieces cut along a path"), ("torus", "1 cut by cut_to_disk")],
)
def test_cut_to_disk_segmentation_cuts_what_igl_leaves(shapes, shape, expected):
    vertices, faces = shapes[shape]
    out = unwrap((vertices, faces), "slim", charts="cut_to_disk")
    assert any(expected in n for n in out.notes), out.notes
    assert uv_charts(out.vertices, out.faces, out.uv, out.uv_faces).n_charts == 1
    assert np.isfinite(out.uv).all() and (np.abs(_texel_area(out)) > 0).all()


def test_a_failing_chart_falls_back_and_says_so(shapes, monkeypatch):
    import importlib

    # sampeff.unwrap is the function: the module is reached through importlib
    unwrap_module = importlib.import_module("sampeff.unwrap._unwrap")

    def refuse(vertices, faces):
        raise MethodFailedError("refused for the test")

    monkeypatch.setattr(unwrap_module, "_flatteners", lambda: {"lscm": refuse})
    vertices, faces = shapes["capped_cylinder"]
    out, info = unwrap_with_info((vertices, faces), "lscm")
    assert info.n_fallback_charts == info.n_charts > 0
    assert any("fell back to Tutte" in n and "refused for the test" in n for n in out.notes)
    assert (np.abs(_texel_area(out)) > 0).all()


def test_xatlas_use_input_mesh_uvs_keeps_the_input_charts(shapes):
    vertices, faces = shapes["torus"]
    first = unwrap((vertices, faces), "xatlas")
    again = unwrap(first, "xatlas", use_input_mesh_uvs=True)
    n = [uv_charts(m.vertices, m.faces, m.uv, m.uv_faces).n_charts for m in (first, again)]
    assert n[0] == n[1]


def test_default_options_are_xatlas_defaults():
    co, po = xatlas.ChartOptions(), xatlas.PackOptions()
    for key, value in CHART_OPTIONS.items():
        assert getattr(co, key) == pytest.approx(value, rel=1e-6), key
    names = {"block_align": "blockAlign", "brute_force": "bruteForce"}
    for key, value in PACK_OPTIONS.items():
        assert getattr(po, names.get(key, key)) == value, key


def test_options_are_validated():
    assert resolve_options("slim", {"iterations": "7", "init": "lscm"})["iterations"] == 7
    assert resolve_options("xatlas", {"bilinear": "false"})["bilinear"] is False
    with pytest.raises(InvalidOptionError, match="unknown option 'energy'"):
        resolve_options("lscm", {"energy": "arap"})
    with pytest.raises(InvalidOptionError, match="expected an integer"):
        resolve_options("slim", {"iterations": "many"})
    with pytest.raises(InvalidOptionError, match="expected an integer >= 1"):
        resolve_options("harmonic", {"k": 0})
    with pytest.raises(InvalidOptionError, match="expected a finite number"):
        resolve_options("xatlas", {"max_cost": "nan"})
    with pytest.raises(InvalidOptionError, match="expected true or false"):
        resolve_options("xatlas", {"bilinear": "maybe"})
    with pytest.raises(InvalidOptionError, match="expected one of symmetric_dirichlet"):
        resolve_options("slim", {"energy": "dirichlet"})
    with pytest.raises(InvalidOptionError, match="method: expected one of xatlas"):
        unwrap(torus(), "blender")
    assert set(method_options("arap")) >= set(PACK_OPTIONS) | {"charts", "energy"}


def test_refused_arap_energies_name_the_crash():
    with pytest.raises(MethodFailedError, match="crashes libigl 2.6"):
        unwrap(developable_strip(), "arap", energy="spokes_and_rims")


def test_bad_meshes_raise():
    with pytest.raises(InvalidMeshError, match="UVMesh or a"):
        unwrap("mesh.obj", "xatlas")
    with pytest.raises(InvalidMeshError, match="no faces"):
        unwrap((np.zeros((3, 3)), np.zeros((0, 3), dtype=int)), "xatlas")
    with pytest.raises(InvalidMeshError, match="out of range"):
        unwrap((np.zeros((3, 3)), [[0, 1, 3]]), "xatlas")


def test_every_slim_energy_runs(shapes):
    vertices, faces = shapes["developable_strip"]
    for energy in METHODS["slim"].choices["energy"]:
        out = unwrap((vertices, faces), "slim", energy=energy, iterations=10)
        assert np.isfinite(out.uv).all(), energy


def test_pack_keeps_chart_shapes_and_removes_overlaps():
    v, f = developable_strip(8, 2)
    # two copies of the strip, both with its isometric unrolling as UVs: they overlap
    r = 0.5  # developable_strip's radius, length / bend
    unrolled = np.c_[r * np.arctan2(v[:, 0], r - v[:, 1]), v[:, 2]]
    v2 = np.concatenate([v, v + [0, 0, 5]])
    f2 = np.concatenate([f, f + len(v)])
    uv = np.concatenate([unrolled, unrolled])
    mesh = make_uvmesh(v2, f2, uv)
    assert uv_coverage(mesh.uv[mesh.uv_faces], 128).overlap > 0.9
    out = pack(mesh, padding=2)
    assert uv_coverage(out.uv[out.uv_faces], 128).overlap == 0.0
    # shapes kept: per-face isotropy is the input's, up to the whole-texel rounding
    before = sampeff.face_metrics(v2, f2, mesh.uv, mesh.uv_faces)
    after = sampeff.face_metrics(v2, f2, out.uv, out.uv_faces, out.textures[0].size)
    np.testing.assert_allclose(after.lambda2 / after.lambda1, before.lambda2 / before.lambda1,
                               rtol=0.02)  # fmt: skip
    with pytest.raises(InvalidOptionError, match="unknown option 'charts'"):
        pack(mesh, charts="xatlas")


def test_match_faces_finds_rotated_reversed_renumbered_faces():
    v, f = sphere(6, 8)
    rng = np.random.default_rng(7)
    perm = rng.permutation(len(v))
    inv = np.argsort(perm)
    other_v = v[perm]
    order = rng.permutation(len(f))
    other_f = inv[f[order]]
    other_f[::2] = other_f[::2][:, [1, 2, 0]]  # rotated
    other_f[1::3] = other_f[1::3][:, ::-1]  # reversed
    corner = match_faces(v, f, other_v, other_f)
    flat = other_f.ravel()
    np.testing.assert_array_equal(perm[flat[corner]], f)
    with pytest.raises(MethodFailedError, match="triangles"):
        match_faces(v, f, other_v, other_f[:-1])
    moved = other_v.copy()
    moved[3] += 0.1
    with pytest.raises(MethodFailedError, match="is at no vertex of the reference"):
        match_faces(v, f, moved, other_f)


def test_default_xatlas_is_plain_xatlas_parametrize(shapes):
    """By default xatlas gets the mesh as given: the layout a user gets from
    ``xatlas.parametrize`` (same faces, same UVs to the bit, same charts)."""
    vertices, faces = shapes["capped_cylinder"]
    out, info = unwrap_with_info((vertices, faces), "xatlas")
    vmap, ind, uv = xatlas.parametrize(vertices.astype(np.float32), faces.astype(np.uint32))
    np.testing.assert_array_equal(out.uv_faces, ind)
    np.testing.assert_array_equal(out.uv, np.asarray(uv, dtype=np.float64))
    np.testing.assert_array_equal(np.asarray(vmap)[ind], faces)
    assert info.xatlas_scale == 1.0 and info.options["normalize"] == "auto"
    assert not any("scaled by" in n for n in out.notes)


def test_xatlas_on_a_tiny_mesh_is_scaled_and_says_so(shapes):
    """xatlas's epsilons are absolute (1.2e-7): at 1e-4 of its size the cylinder would lose
    its faces' UVs as given, so normalize=auto scales it to a mean face area of 1 first (as
    normalize=true always does), and the notes and the info say so.  Scaled, the layout is
    the same at any size; a huge mesh loses nothing and is taken as given."""
    from sampeff.pack import world_scale

    vertices, faces = shapes["capped_cylinder"]
    tiny = vertices * 1e-4
    out, info = unwrap_with_info((tiny, faces), "xatlas")
    assert info.xatlas_scale == world_scale(tiny, faces) > 1
    note = next(n for n in out.notes if "scaled by" in n)
    assert "below xatlas's absolute epsilon" in note and "normalize=auto" in note
    ref, ref_info = unwrap_with_info((vertices, faces), "xatlas", normalize="true")
    assert ref_info.xatlas_scale == world_scale(vertices, faces)
    a, b = score(out).scores, score(ref).scores
    assert a.efficiency_2 == pytest.approx(b.efficiency_2, rel=1e-6)
    assert score(out).defects["n_degenerate_uv"] == 0
    with pytest.raises(MethodFailedError, match=r"xatlas returned non-finite UVs for \d+ of "
                       r"\d+ vertices: faces below its absolute epsilon 1.19e-07"):  # fmt: skip
        unwrap((tiny, faces), "xatlas", normalize="false")  # as given, it has no layout
    assert unwrap_with_info((vertices * 1e4, faces), "xatlas")[1].xatlas_scale == 1.0
    with pytest.raises(InvalidOptionError, match="normalize: expected one of auto, true"):
        unwrap((vertices, faces), "xatlas", normalize="maybe")


@pytest.mark.slow
def test_isoparametrization_where_it_succeeds():
    # MeshLab's isoparametrization is not deterministic (its triangle count varies from
    # run to run), splits triangles along its charts (same surface, more faces), fails on
    # some closed meshes and crashes on others: it runs in a worker.  An icosphere is one
    # where it succeeded every time it was measured.
    import trimesh

    ico = trimesh.creation.icosphere(3)
    vertices, faces = np.asarray(ico.vertices), np.asarray(ico.faces)
    out, _ = _fresh_process((vertices, faces), "meshlab-iso")
    assert out.n_faces > len(faces)
    assert float(triangle_areas(out.vertices, out.faces).sum()) == pytest.approx(
        float(triangle_areas(vertices, faces).sum()), rel=1e-6
    )
    assert np.isfinite(out.uv).all() and out.uv.min() >= 0 and out.uv.max() <= 1
    assert any("split triangles" in n for n in out.notes)


# ---------------------------------------------------------------------------
# bounded xatlas options: out-of-range values are refused before xatlas runs

#: three triangles: padding=1e9 on it ran xatlas for minutes before options were bounded
TRI3 = (
    np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0]]),
    np.array([[0, 1, 2], [0, 2, 3], [1, 4, 2]]),
)

OUT_OF_RANGE = [
    ("padding", "1e9", r"an integer in \[0, 32\]"),
    ("padding", "-1", r"an integer in \[0, 32\]"),
    ("resolution", "100000", r"an integer in \[0, 16384\]"),
    ("max_chart_size", "1e9", r"an integer in \[0, 16384\]"),
    ("max_iterations", "1e9", r"an integer in \[1, 100\]"),
    ("max_iterations", "0", r"an integer in \[1, 100\]"),
    ("max_cost", "1e9", r"a number in \[0, 1000\]"),
    ("max_cost", "-1", r"a number in \[0, 1000\]"),
    ("normal_deviation_weight", "-2", r"a number in \[0, 1000\]"),
    ("roundness_weight", "1e30", r"a number in \[0, 1000\]"),
    ("straightness_weight", "1e4", r"a number in \[0, 1000\]"),
    ("normal_seam_weight", "-1e-3", r"a number in \[0, 1000\]"),
    ("texture_seam_weight", "5000", r"a number in \[0, 1000\]"),
    ("max_chart_area", "-1", r"a number >= 0"),
    ("max_boundary_length", "-1", r"a number >= 0"),
    ("texels_per_unit", "-5", r"a number >= 0"),
]


@pytest.fixture
def no_xatlas_runs(monkeypatch):
    """xatlas's Atlas made unusable: what the test does must be refused before xatlas
    works (before the bounds, these options ran it for minutes)."""

    def refuse(*args, **kwargs):
        raise AssertionError("xatlas ran")

    monkeypatch.setattr(xatlas, "Atlas", refuse)
    monkeypatch.setattr(xatlas, "parametrize", refuse)
    return monkeypatch


@pytest.mark.parametrize(("key", "value", "message"), OUT_OF_RANGE)
def test_out_of_range_xatlas_options_are_refused_before_xatlas_runs(
    no_xatlas_runs, key, value, message
):
    assert {k for k, _, _ in OUT_OF_RANGE} == {
        k for k, d in {**CHART_OPTIONS, **PACK_OPTIONS}.items() if not isinstance(d, bool)
    }
    with pytest.raises(InvalidOptionError, match=f"xatlas: option {key}: expected {message}"):
        resolve_options("xatlas", {key: value})
    with pytest.raises(InvalidOptionError, match=f"option {key}: expected {message}"):
        unwrap(TRI3, "xatlas", **{key: value})
    if key in PACK_OPTIONS:  # pack options apply to every method, and to pack()
        with pytest.raises(InvalidOptionError, match=f"slim: option {key}: expected {message}"):
            unwrap(TRI3, "slim", **{key: value})
        with pytest.raises(InvalidOptionError, match=f"pack: option {key}: expected {message}"):
            pack(make_uvmesh(*TRI3, TRI3[0][:, :2]), **{key: value})


def test_in_range_bounds_are_accepted():
    ok = resolve_options(
        "xatlas", {"padding": "32", "resolution": "16384", "max_iterations": "100",
                   "max_cost": "1000", "max_chart_size": "0", "max_chart_area": "0"},
    )  # fmt: skip
    assert (ok["padding"], ok["resolution"], ok["max_iterations"]) == (32, 16384, 100)


def test_texels_per_unit_is_refused_when_the_atlas_would_be_too_wide(no_xatlas_runs):
    # with a mesh, resolve_options checks it too; without one it cannot
    assert resolve_options("xatlas", {"texels_per_unit": "1e9"})["texels_per_unit"] == 1e9
    with pytest.raises(InvalidOptionError, match="largest atlas side is 16384"):
        resolve_options("xatlas", {"texels_per_unit": "1e9"}, mesh=TRI3)
    with pytest.raises(InvalidOptionError, match=r"texels_per_unit: 1e\+09 .*largest atlas side "
                       r"is 16384, so expected texels_per_unit <= 1\.159e\+04"):  # fmt: skip
        unwrap(TRI3, "xatlas", texels_per_unit="1e9")
    with pytest.raises(InvalidOptionError, match="largest atlas side is 16384"):
        unwrap(TRI3, "lscm", texels_per_unit=1e5)
    with pytest.raises(InvalidOptionError, match="pack: option texels_per_unit"):
        pack(make_uvmesh(*TRI3, TRI3[0][:, :2]), texels_per_unit=1e5)
    # refused even with a resolution: xatlas would make as many atlases as the texels need
    with pytest.raises(InvalidOptionError, match="largest atlas side is 16384"):
        unwrap(TRI3, "xatlas", texels_per_unit=1e5, resolution=64)
    no_xatlas_runs.undo()
    # the limit is in the mesh's own units: fine on the unit mesh, too much 1000x larger
    _, info = unwrap_with_info(TRI3, "xatlas", texels_per_unit=100)
    assert max(info.atlas_size) <= 16384
    with pytest.raises(InvalidOptionError, match="surface area 1.5e\\+06"):
        unwrap((TRI3[0] * 1000, TRI3[1]), "xatlas", texels_per_unit=100)
