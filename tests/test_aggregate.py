import json
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import grid_mesh, random_rotation
import sampeff
from sampeff.mesh import make_uvmesh
from sampeff.aggregate import area_weighted_quantile, required_texture_size, top_share


@pytest.mark.parametrize("size", [(1, 1), (256, 256), (1024, 512)])
def test_isometric_square_is_fully_efficient(size):
    # a 2:1 texture needs a 2:1 surface to be isometric
    mesh = grid_mesh(3, 3, size=(size[0] / size[1], 1.0))
    s = sampeff.score(mesh, texture_size=size).scores
    assert s.efficiency_inf == pytest.approx(1.0, rel=1e-12)
    assert s.efficiency_2 == pytest.approx(1.0, rel=1e-12)
    assert s.min_isotropy == pytest.approx(1.0)
    assert s.utilization == pytest.approx(1.0)
    assert s.sander_L2 == pytest.approx(1.0) and s.sander_Linf == pytest.approx(1.0)
    assert s.density_min == pytest.approx(size[1])


def test_uniform_scale_keeps_efficiency_and_scales_m():
    for k in (1e-3, 1.0, 250.0):
        mesh = grid_mesh(2, 2, size=(k, k))
        s = sampeff.score(mesh, texture_size=(64, 64)).scores
        assert s.efficiency_inf == pytest.approx(1.0)
        assert s.M_inf == pytest.approx(k * k)
        assert s.density_mean == pytest.approx(64 / k)


def test_pure_stretch_requirement():
    mesh = grid_mesh(2, 2, size=(3.0, 1.0))
    s = sampeff.score(mesh, texture_size=(10, 10)).scores
    # Γ = λ1 = 3 / 10 everywhere, domain 100 texels
    assert s.M_inf == pytest.approx(100 * 0.09) and s.M_2 == pytest.approx(9.0)
    assert s.M_inf_bound == pytest.approx(s.M_inf)
    assert s.efficiency_inf == pytest.approx(1 / 3)


@pytest.mark.parametrize("degrees", [0.0, 22.5, 45.0])
def test_bilinear_requirement_is_the_mean_squared_singular_value(degrees, monkeypatch):
    """A flat chart stretched 4:1 in UV and rotated against the texel grid: λ1 = 4, λ2 = 1
    (in 1/W world units per texel) at any angle, so M_bilinear = W·H·(16 + 1)/2 / W² while
    Γ, and M_inf with it, change with the angle (Γ = λ1 = 4 only at 0°)."""
    import importlib

    score_module = importlib.import_module("sampeff._backend")
    t = math.radians(degrees)
    rot = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    mesh = grid_mesh(4, 4, uv_fn=lambda u, v: 0.5 + np.c_[(u - 0.5) / 4, v - 0.5] @ rot.T)
    for limit in (1 << 40, 0):  # the numpy aggregation, then the compiled one
        monkeypatch.setattr(score_module, "COMPILED_MIN_FACES", limit)
        s = sampeff.score(mesh, texture_size=(64, 64)).scores
        assert s.M_bilinear == pytest.approx(8.5, rel=1e-12)
        assert (s.M_inf == pytest.approx(16.0, rel=1e-12)) == (degrees == 0.0)
        assert s.M_inf <= 16.0 * (1 + 1e-12)


def test_hexagonal_lattice_reaches_two_over_root_three():
    s = sampeff.score(grid_mesh(2, 2), texture_size=(32, 32), lattice="hex").scores
    assert s.efficiency_inf == pytest.approx(2 / math.sqrt(3), rel=1e-12)
    assert s.efficiency_2 == pytest.approx(2 / math.sqrt(3), rel=1e-12)
    assert s.M_inf_bound == pytest.approx(s.M_inf, rel=1e-12)  # bound is tight here


def _sheared_mesh(rng):
    """A curved, non-uniformly stretched chart: Γ varies and differs from λ1."""
    return grid_mesh(
        6, 5, xyz_fn=lambda u, v: np.c_[u + 0.7 * v, np.sin(2 * v) + 0.2 * u, 0.3 * u * v]
    )


def test_invariances_of_the_requirement(rng):
    mesh = _sheared_mesh(rng)
    base = sampeff.score(mesh, texture_size=(64, 32)).scores
    assert base.M_inf > base.M_2 > 0 and base.M_inf_bound >= base.M_inf
    rot = random_rotation(rng)
    moved = mesh.replace(vertices=mesh.vertices @ rot.T + [10.0, -4.0, 2.0])
    s = sampeff.score(moved, texture_size=(64, 32)).scores
    for name in sampeff.SCORE_NAMES:
        assert getattr(s, name) == pytest.approx(getattr(base, name), rel=1e-9), name
    # UV translation by whole texels
    shifted = mesh.replace(uv=mesh.uv + [7 / 64, 3 / 32])
    s = sampeff.score(shifted, texture_size=(64, 32)).scores
    assert s.M_inf == pytest.approx(base.M_inf, rel=1e-7)
    assert s.M_2 == pytest.approx(base.M_2, rel=1e-7)
    # face order
    perm = rng.permutation(mesh.n_faces)
    shuffled = mesh.replace(faces=mesh.faces[perm], uv_faces=mesh.uv_faces[perm])
    s = sampeff.score(shuffled, texture_size=(64, 32)).scores
    assert s.M_inf == pytest.approx(base.M_inf, rel=1e-12)
    assert s.M_2 == pytest.approx(base.M_2, rel=1e-12)
    assert s.M_p99 == pytest.approx(base.M_p99, rel=1e-12)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 4096), st.integers(1, 4096), st.integers(2, 16))
def test_requirement_invariant_under_uniform_texture_resize(w, h, c):
    mesh = grid_mesh(3, 2, xyz_fn=lambda u, v: np.c_[u, v * v, u * v])
    a = sampeff.score(mesh, texture_size=(w, h), coverage_resolution=0).scores
    b = sampeff.score(mesh, texture_size=(c * w, c * h), coverage_resolution=0).scores
    assert b.M_inf == pytest.approx(a.M_inf, rel=1e-9)
    assert b.M_2 == pytest.approx(a.M_2, rel=1e-9)
    assert b.density_min == pytest.approx(c * a.density_min, rel=1e-9)


def test_degenerate_uv_faces_are_flagged_and_strict_makes_m_infinite():
    v = [[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 2, 0]]
    uv = [[0.0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]]
    f = [[0, 1, 2], [0, 2, 3], [3, 2, 4]]
    ft = [[0, 1, 2], [0, 2, 3], [3, 2, 4]]
    # face 2: UV corners 3, 2, 4 are collinear? make them so
    uv[4] = [0.5, 1.0]
    mesh = make_uvmesh(v, f, uv, ft)
    r = sampeff.score(mesh, texture_size=(8, 8))
    assert r.defects["n_degenerate_uv"] == 1
    assert math.isfinite(r.scores.M_inf) and r.scores.n_scored == 2
    doc = r.to_dict()
    assert doc["n_faces"] == 3 and doc["n_scored"] == 2  # the file's faces, and those scored
    r = sampeff.score(mesh, texture_size=(8, 8), strict=True)
    assert math.isinf(r.scores.M_inf) and r.scores.density_min == 0.0


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_efficiencies_use_the_scored_area_and_the_unscored_is_given_beside(backend):
    """Texture a: a unit square (2 faces) and a zero-UV-area face of 3D area 1/2; texture b:
    only a zero-UV-area face of area 2.  The efficiencies use the scored area (1), the
    area left out is given per texture and for the file; --strict scores all of it."""
    from sampeff.aggregate import domain_and_scene_scores
    from sampeff.stretch import face_metrics

    v = [[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 2], [2, 0, 0]]
    uv = [[0.0, 0], [1, 0], [1, 1], [0, 1]]
    f = [[0, 1, 2], [0, 2, 3], [0, 1, 4], [0, 6, 5]]
    ft = [[0, 1, 2], [0, 2, 3], [0, 1, 1], [2, 2, 2]]  # faces 2 and 3: zero UV area
    m = face_metrics(v, f, uv, ft, (1, 1))
    (a, b), scene = domain_and_scene_scores(m, np.array([0, 0, 0, 1]), 2, [1.0, 1.0],
                                            backend=backend)
    assert (a.surface_area, a.surface_area_unscored) == pytest.approx((1.0, 0.5))
    assert a.efficiency_inf == pytest.approx(1.0) and a.efficiency_2 == pytest.approx(1.0)
    assert (b.n_scored, b.surface_area, b.surface_area_unscored) == (0, 0.0, 2.0)
    assert (scene.surface_area, scene.surface_area_unscored) == pytest.approx((1.0, 2.5))
    assert scene.efficiency_inf == pytest.approx(1.0)
    (a, b), scene = domain_and_scene_scores(m, np.array([0, 0, 0, 1]), 2, [1.0, 1.0],
                                            strict=True, backend=backend)  # fmt: skip
    assert (a.surface_area, a.surface_area_unscored, b.surface_area) == (1.5, 0.0, 2.0)
    assert (scene.surface_area, scene.surface_area_unscored) == (3.5, 0.0)
    mesh = make_uvmesh(v, f, uv, ft, [0, 0, 0, 1],
                       [sampeff.Texture("a", None, (1, 1)), sampeff.Texture("b", None, (1, 1))])
    doc = sampeff.score(mesh).to_dict()
    assert (doc["surface_area"], doc["surface_area_unscored"]) == pytest.approx((1.0, 2.5))
    assert [(t["surface_area"], t["surface_area_unscored"]) for t in doc["textures"]] == [
        pytest.approx((1.0, 0.5)), (0.0, 2.0)]


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_a_texture_without_surface_needs_no_samples(backend):
    """Texture b's only face has no 3D area: its requirements are 0 (Γ = 0), its densities
    undefined, and the file's figures are texture a's."""
    from sampeff.aggregate import domain_and_scene_scores
    from sampeff.stretch import face_metrics

    v = [[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0]]
    uv = [[0.0, 0], [1, 0], [1, 1], [0, 1]]
    f = [[0, 1, 2], [0, 2, 3], [0, 1, 4]]  # face 2 is collinear in 3D
    ft = [[0, 1, 2], [0, 2, 3], [0, 1, 2]]
    m = face_metrics(v, f, uv, ft, (4, 4))
    (a, b), scene = domain_and_scene_scores(m, np.array([0, 0, 1]), 2, [16.0, 16.0],
                                            backend=backend)
    assert (a.M_inf, a.M_2, a.M_p99, a.density_min) == pytest.approx((1.0, 1.0, 1.0, 4.0))
    assert (b.M_inf, b.M_2, b.M_p99, b.n_scored) == (0.0, 0.0, 0.0, 1)
    assert all(math.isnan(x) for x in (b.density_min, b.density_p01, b.density_mean))
    assert (scene.M_inf, scene.M_2, scene.M_p99) == pytest.approx((1.0, 1.0, 1.0))
    assert scene.density_min == pytest.approx(4.0) and scene.efficiency_inf == pytest.approx(1.0)


def test_area_weighted_quantile_and_top_share():
    vals = np.array([5.0, 1.0, 3.0])
    w = np.array([1.0, 1.0, 2.0])
    assert area_weighted_quantile(vals, w, 0.25) == 1.0
    assert area_weighted_quantile(vals, w, 0.5) == 3.0
    assert area_weighted_quantile(vals, w, 0.76) == 5.0
    assert math.isnan(area_weighted_quantile(vals, np.zeros(3), 0.5))
    # uniform Γ: the worst 0.1% of the area carries 0.1% of the sum
    assert top_share(np.ones(1000), np.ones(1000)) == pytest.approx(0.001)


def test_required_texture_size_matches_paper_formula():
    # N = (Δ*/π)² M_S: the unit cube map at 1024 texels per unit
    n, w, h = required_texture_size(24.0, 1024.0, aspect=1.5)
    assert n == pytest.approx(24 * 1024**2)
    assert w * h >= n and (w - 1) * (h - 1) < n and w / h == pytest.approx(1.5, rel=1e-3)
    assert required_texture_size(24.0, 1000.0, pow2=True)[1:] == (8192, 8192)


def test_density_option_reports_required_size():
    mesh = grid_mesh(2, 2, size=(2.0, 2.0))
    r = sampeff.score(mesh, texture_size=(64, 64), density=100.0, pow2=True)
    tex = r.textures[0]
    assert tex.required_size[0] == pytest.approx(100.0**2 * 4.0)
    assert tex.required_size[1:] == (256, 256)
    assert r.required_texels == pytest.approx(40000.0)


# --- compiled aggregation against the numpy reference --------------------------------------


def _skewed(rng, n):
    """Heavy-tailed values with ties and zero weights, like Γ over real meshes."""
    vals = rng.lognormal(sigma=2.0, size=n)
    vals[::17] = vals[3]  # ties
    w = rng.random(n)
    w[::11] = 0.0
    return vals, w


@pytest.mark.parametrize("n", [7, 1000, 60_000])
def test_compiled_quantile_and_top_share_match_numpy(rng, n):
    vals, w = _skewed(rng, n)
    for q in (0.0, 0.01, 0.5, 0.99):  # (q = 1 depends on how the last tiny weights round)
        assert area_weighted_quantile(vals, w, q, backend="compiled") == area_weighted_quantile(
            vals, w, q, backend="numpy"
        ), q
    for share in (0.001, 0.3, 1.0):
        assert top_share(vals, w, share, backend="compiled") == pytest.approx(
            top_share(vals, w, share, backend="numpy"), rel=1e-12
        )


def _scored_mesh(strict_faces=True):
    from sampeff.perf.bench import seamed_mesh_arrays

    v, f, uv, ft = seamed_mesh_arrays(4000, seed=3)
    ft = ft.copy()
    ft[5, 2] = ft[5, 0]  # a zero-UV-area face (Γ = inf)
    tex = (np.arange(len(f)) * 7 // len(f)) % 3  # three textures
    return v, f, uv, ft, tex


@pytest.mark.parametrize("strict", [False, True])
def test_compiled_domain_and_scene_scores_chart_figures_and_worst_faces_match_numpy(strict):
    from sampeff.charts import uv_charts
    from sampeff.aggregate import chart_figures, domain_and_scene_scores, worst_faces
    from sampeff.stretch import face_metrics_by_texture

    v, f, uv, ft, tex = _scored_mesh()
    m = face_metrics_by_texture(v, f, uv, ft, [[512, 512], [256, 1024], [64, 64]], tex)
    ch = uv_charts(v, f, uv, ft, face_group=tex, uv_area=m.uv_area)
    texels, mult = [512.0 * 512, 256.0 * 1024, 64.0 * 64], [1.0, 1.5, 2.0]
    ref_d, ref_s = domain_and_scene_scores(m, tex, 3, texels, mult, strict=strict, backend="numpy")
    got_d, got_s = domain_and_scene_scores(m, tex, 3, texels, mult, strict=strict,
                                           backend="compiled")
    one = domain_and_scene_scores(m, None, 1, texels[:1], strict=strict, backend="compiled")
    ref_one = domain_and_scene_scores(m, None, 1, texels[:1], strict=strict, backend="numpy")
    for key, want in ref_one[1].as_dict().items():
        assert getattr(one[1], key) == pytest.approx(want, rel=1e-12, nan_ok=True), key
    for a, b in zip(got_d + [got_s], ref_d + [ref_s]):
        for key, want in b.as_dict().items():
            assert getattr(a, key) == pytest.approx(want, rel=1e-12, nan_ok=True), key
    kw = {"foldover_mask": ch.foldover_mask, "mirrored": ch.mirrored, "face_texture": tex,
          "strict": strict}  # fmt: skip
    ref_t = chart_figures(m, ch.labels, ch.n_charts, backend="numpy", **kw)
    got_t = chart_figures(m, ch.labels, ch.n_charts, backend="compiled", **kw)
    for key, want in ref_t.items():  # counts exact; sums to rounding (np.bincount's order)
        if want.dtype.kind == "f":
            np.testing.assert_allclose(got_t[key], want, rtol=1e-13, err_msg=key)
        else:
            np.testing.assert_array_equal(got_t[key], want, err_msg=key)
    scored = np.ones(len(f), bool) if strict else ~m.degenerate_uv_mask
    got = worst_faces(m, scored, k=9, backend="compiled")
    ref = worst_faces(m, scored, k=9, backend="numpy")
    # the rule, from a full sort: by Γ descending, then by face index
    ids = np.flatnonzero(scored)
    want = ids[np.lexsort((ids, -m.gamma[ids]))][:9]
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(ref, want)
    assert got[0] == (5 if strict else want[0])


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_worst_faces_among_ties_are_the_lowest_indices(backend):
    """Ten faces of one stretch, three of a larger one: the larger first, each tie by face
    index, and a tie cut by ``k`` keeps its lowest indices."""
    from sampeff.aggregate import worst_faces
    from sampeff.stretch import face_metrics

    rng = np.random.default_rng(3)
    scale = np.ones(13)
    scale[[4, 9, 11]] = 2.0  # Γ twice as large on these
    order = rng.permutation(13)
    tri = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    v = np.concatenate([tri * s for s in scale[order]])
    f = np.arange(39).reshape(-1, 3)
    m = face_metrics(v, f, [[0.0, 0], [1, 0], [0, 1]], np.zeros((13, 3), int) + [0, 1, 2])
    big = np.sort(np.flatnonzero(scale[order] == 2.0))
    small = np.sort(np.flatnonzero(scale[order] == 1.0))
    every = np.ones(13, bool)
    assert worst_faces(m, every, k=5, backend=backend).tolist() == [*big, *small[:2]]
    assert worst_faces(m, every, k=2, backend=backend).tolist() == big[:2].tolist()
    assert worst_faces(m, every, k=13, backend=backend).tolist() == [*big, *small]
    assert worst_faces(m, every, k=0, backend=backend).tolist() == []


def test_pipeline_gives_the_same_report_on_both_sides_of_the_compiled_threshold(monkeypatch):
    """score_mesh through numpy and through the compiled paths: the same figures."""
    import importlib

    backend = importlib.import_module("sampeff._backend")  # one threshold for every stage
    v, f, uv, ft, tex = _scored_mesh()
    mesh = make_uvmesh(v, f, uv, ft, tex, [sampeff.Texture(n, None, (512, 256)) for n in "abc"])
    reports = []
    for limit in (1 << 40, 0):
        monkeypatch.setattr(backend, "COMPILED_MIN_FACES", limit)
        reports.append(sampeff.score(mesh).to_dict())
    numpy_rep, compiled_rep = reports
    for key in sampeff.SCORE_NAMES:
        assert compiled_rep[key] == pytest.approx(numpy_rep[key], rel=1e-12, nan_ok=True), key
    for a, b in zip(compiled_rep["textures"], numpy_rep["textures"]):
        for key in sampeff.SCORE_NAMES + ("n_charts", "n_foldovers", "overlap"):
            assert a[key] == pytest.approx(b[key], rel=1e-12, nan_ok=True), key
    assert len(compiled_rep["charts"]) == len(numpy_rep["charts"])
    for a, b in zip(compiled_rep["charts"], numpy_rep["charts"]):
        assert a == pytest.approx(b, rel=1e-12, nan_ok=True)
    assert [w["face"] for w in compiled_rep["worst_faces"]] == [
        w["face"] for w in numpy_rep["worst_faces"]
    ]


def test_scoring_only_the_textures_asked_for():
    v, f, uv, ft, tex = _scored_mesh()
    names = [sampeff.Texture(n, None, (512, 256)) for n in ("a", "b", "c")]
    mesh = make_uvmesh(v, f, uv, ft, tex, names)
    whole = sampeff.score(mesh)
    only_b = sampeff.score(mesh, textures=["b"])
    assert [t.name for t in only_b.textures] == ["b"] and only_b.n_faces == int((tex == 1).sum())
    b = next(t for t in whole.textures if t.name == "b")
    assert only_b.textures[0].scores.M_inf == b.scores.M_inf
    assert only_b.scores.M_2 == pytest.approx(b.scores.M_2, rel=1e-12)
    assert sampeff.score(mesh, textures=[2, 0]).scores.M_inf == pytest.approx(
        sum(t.scores.M_inf for t in whole.textures if t.name in ("a", "c")), rel=1e-12
    )
    assert sampeff.score(mesh, textures=[0, 1, 2]).scores == whole.scores
    with pytest.raises(sampeff.InvalidMeshError, match="no texture named 'd'"):
        sampeff.score(mesh, textures=["d"])
    with pytest.raises(sampeff.InvalidMeshError, match="expected names or indices below 3"):
        sampeff.score(mesh, textures=[3])


def test_score_options_are_checked_and_named():
    from sampeff.mesh import UVMesh

    mesh = grid_mesh(2, 2)
    bad = [
        ({"texture_size": (-512, 256)}, "texture_size: expected (W, H), two positive integers"),
        ({"texture_size": (0, 256)}, "texture_size"),
        ({"texture_size": (512.7, 512)}, "texture_size"),
        ({"texture_size": (float("nan"), 256)}, "texture_size"),
        ({"texture_size": 512}, "texture_size"),
        ({"texture_size": (512, 256, 1)}, "texture_size"),
        ({"worst": -1}, "worst: expected an integer >= 0"),
        ({"worst": 2.5}, "worst"),
        ({"coverage_resolution": -5}, "coverage_resolution"),
        ({"density": "512"}, "density: expected a positive number"),
        ({"density": True}, "density"),
        ({"density": float("inf")}, "density"),
        ({"textures": []}, "textures: expected at least one texture"),
    ]
    for options, words in bad:
        with pytest.raises(sampeff.InvalidMeshError, match=re.escape(words)):
            sampeff.score(mesh, **options)
    # integral floats and numpy scalars are fine, and the options stay JSON-able
    r = sampeff.score(mesh, texture_size=np.array([64.0, 32.0]), density=np.float32(8.0),
                      worst=np.int64(2), textures="default")  # fmt: skip
    assert r.options["texture_size"] == [64, 32] and r.options["density"] == 8.0
    assert len(r.worst_faces) == 2
    json.dumps(r.to_dict())
    # a UVMesh built by hand gets make_uvmesh's checks (on construction): no silent wrap of -1
    with pytest.raises(sampeff.InvalidMeshError, match=r"faces\[0\] = \[-1, "):
        raw = UVMesh(vertices=mesh.vertices, faces=mesh.faces - 1, uv=mesh.uv,
                     uv_faces=mesh.uv_faces, face_texture=mesh.face_texture,
                     textures=mesh.textures)
        sampeff.score(raw)
    listy = UVMesh(vertices=mesh.vertices.tolist(), faces=mesh.faces, uv=mesh.uv,
                   uv_faces=mesh.uv_faces, face_texture=mesh.face_texture, textures=mesh.textures)
    assert sampeff.score(listy).scores.M_inf == sampeff.score(mesh).scores.M_inf


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_a_zero_area_face_leaves_sanders_norms_alone(backend):
    """DESIGN §3: a zero-3D-area face has no effect on the scores, so Sander's normalization
    (UV area over 3D area) leaves its UV area out: an isometric square stays at 1."""
    from sampeff.aggregate import domain_and_scene_scores
    from sampeff.stretch import face_metrics

    v = [[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0]]
    uv = [[0.0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5], [0.9, 0.9], [1, 0.9], [1, 1]]
    f = [[0, 1, 2], [0, 2, 3], [0, 1, 4]]  # face 2 collinear in 3D, with UV area
    ft = [[0, 1, 2], [0, 2, 3], [4, 5, 6]]
    m = face_metrics(v, f, uv, ft, (2, 2))
    (dom,), scene = domain_and_scene_scores(m, None, 1, [4.0], backend=backend)
    assert dom.sander_L2 == pytest.approx(1.0) and dom.sander_Linf == pytest.approx(1.0)


# --- texture sizes for a density: everywhere (M_inf) and on 99% of the surface (M_p99) ------


def _square_and_slivers(order=(0, 1, 2, 3)):
    """An isometric unit square at 2 texels per unit (4x4 texture, half the UV square) and
    two slivers of 0.005 world units² each at 1 texel per unit: 0.99% of the surface.
    Γ: 0.5 on the square, 1 on both slivers (a tie). ``order``: the face order."""
    v = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
         [2, 0, 0], [2.01, 0, 0], [2, 1, 0], [3, 0, 0], [3.01, 0, 0], [3, 1, 0]]  # fmt: skip
    uv = [[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5],
          [0.75, 0], [0.7525, 0], [0.75, 0.25], [0.8, 0.5], [0.8025, 0.5], [0.8, 0.75]]  # fmt: skip
    f = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [7, 8, 9]])[list(order)]
    return make_uvmesh(v, f, uv, f)


def test_required_sizes_everywhere_and_at_p99_and_the_faces_that_miss_it():
    r = sampeff.score(_square_and_slivers(), texture_size=(4, 4), density=10.0)
    (tex,) = r.textures
    # M_inf = 16 · 1² and M_p99 = 16 · 0.5²: N = 10² · M -> 1600 (40x40) and 400 (20x20)
    assert tex.scores.M_inf == pytest.approx(16.0) and tex.scores.M_p99 == pytest.approx(4.0)
    assert tex.required_size == (pytest.approx(1600.0), 40, 40)
    assert tex.required_size_p99 == (pytest.approx(400.0), 20, 20)
    # at 20x20 the square has Γ = 0.5 · 4/20 = 0.1 (exactly 10 texels/unit: it meets it), the
    # slivers Γ = 0.2 (5 texels/unit): both miss, tied, listed by face index
    below = tex.below_density_p99
    assert below.n_faces == 2 and below.worst.tolist() == [2, 3]
    assert below.area_share == pytest.approx(0.01 / 1.01)
    d = r.to_dict()["textures"][0]
    assert d["required_size_inf"] == [40, 40] and d["required_size_p99"] == [20, 20]
    assert d["required_texels_inf"] == pytest.approx(1600.0)
    assert d["required_texels_p99"] == pytest.approx(400.0)
    assert d["n_below_density_p99"] == 2 and d["below_density_p99_faces"] == [2, 3]
    assert d["required_size"] == {"texels": pytest.approx(1600.0), "width": 40, "height": 40}
    assert r.required_texels == pytest.approx(1600.0)
    assert r.required_texels_p99 == pytest.approx(400.0)
    # the tie rule does not depend on the face order: the slivers swapped keep index order
    swapped = sampeff.score(_square_and_slivers((0, 1, 3, 2)), texture_size=(4, 4), density=10.0)
    assert swapped.textures[0].below_density_p99.worst.tolist() == [2, 3]


def test_pow2_rounds_both_sizes_and_judges_the_faces_at_the_rounded_size():
    r = sampeff.score(_square_and_slivers(), texture_size=(4, 4), density=10.0, pow2=True)
    (tex,) = r.textures
    assert tex.required_size[1:] == (64, 64) and tex.required_size_p99[1:] == (32, 32)
    # at 32x32 the slivers have Γ = 4/32 = 0.125: 8 texels/unit, still short of 10
    assert tex.below_density_p99.n_faces == 2
    lines = "\n".join(sampeff.report.report_lines(r))
    # the rounded sizes and their texel counts, not the unrounded ρ² · M
    assert "everywhere needs 64x64 (4096 texels); on 99% of the surface 32x32 (1024 texels)" in lines
    assert "at 32x32, 2 faces (0.99% of the surface) fall short of 10 texels/unit; worst faces 2, 3" in lines
    # the square alone: every face meets the density at the p99 size, no line about it
    square = _square_and_slivers()
    square = make_uvmesh(square.vertices, square.faces[:2], square.uv, square.uv_faces[:2])
    r = sampeff.score(square, texture_size=(4, 4), density=10.0)
    assert r.textures[0].below_density_p99.n_faces == 0
    assert "fall short" not in "\n".join(sampeff.report.report_lines(r))


def test_p99_size_on_a_texture_of_other_proportions_is_judged_at_that_size():
    # a 3:1 texture: the square has Γ = 0.5 (along t), M_p99 = 48 · 0.25 = 12, N = 1200 at
    # 10 texels/unit: 60x20, rounded to 64x32 (2:1): Γ at that size is recomputed, not scaled
    r = sampeff.score(_square_and_slivers(), texture_size=(12, 4), density=10.0, pow2=True)
    (tex,) = r.textures
    _, w, h = tex.required_size_p99
    assert tex.required_size_p99[0] == pytest.approx(1200.0) and (w, h) == (64, 32)
    # the slivers at 64x32: 8 texels over 1 world unit along t -> Γ = 0.125: both miss
    assert tex.below_density_p99.n_faces == 2
    at = sampeff.score(_square_and_slivers(), texture_size=(w, h), per_face=True)
    gamma = at.face_arrays["gamma"]
    assert tex.below_density_p99.n_faces == int((gamma * 10.0 > 1 + 1e-9).sum())


def test_score_takes_arrays_as_make_uvmesh_does_or_says_what_it_takes():
    mesh = _square_and_slivers()
    ref = sampeff.score(mesh, texture_size=(4, 4))
    for arrays in ((mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces),
                   (mesh.vertices.tolist(), mesh.faces.tolist(), mesh.uv.tolist())):  # fmt: skip
        r = sampeff.score(arrays, texture_size=(4, 4))
        assert r.scores.M_inf == pytest.approx(ref.scores.M_inf) == pytest.approx(16.0)
        assert r.source == "<arrays>"
    for bad, shown in (((mesh.vertices, mesh.faces), "a tuple of 2"), (42, "int"),
                       ([mesh.vertices, mesh.faces, mesh.uv], "list")):  # fmt: skip
        with pytest.raises(TypeError, match=r"mesh_or_path: expected a UVMesh, a file path, or "
                           rf"a tuple \(vertices, faces, uv\[, uv_faces\]\) .*, got {shown}$"):
            sampeff.score(bad)


def test_udim_domains_of_far_tiles_stay_apart_from_other_textures():
    """A UDIM tile past 100000 (v >= 9900) on texture a is its own domain: neither merged with
    texture b's tile 1001 nor read as another texture; each domain scores as its face alone."""
    tri = [[0.0, 0, 0], [2, 0, 0], [0, 1, 0]]
    corners = {1001: (0.0, 0.0), 101001: (0.0, 10000.0)}  # 1001 + 10 * 10000
    uv_of = lambda tile, k: [[corners[tile][0] + 0.1 + 0.1 * k, corners[tile][1] + 0.1],  # noqa: E731
                             [corners[tile][0] + 0.6 + 0.1 * k, corners[tile][1] + 0.1],
                             [corners[tile][0] + 0.1, corners[tile][1] + 0.4 + 0.2 * k]]  # fmt: skip
    faces = [("a", 1001, 0), ("a", 101001, 1), ("b", 1001, 2)]
    textures = [sampeff.Texture("a", None, (64, 64)), sampeff.Texture("b", None, (32, 32))]
    v, uv = [], []
    for i, (_, tile, k) in enumerate(faces):
        v += [[x, y, z + i] for x, y, z in tri]
        uv += uv_of(tile, k)
    f = [[3 * i, 3 * i + 1, 3 * i + 2] for i in range(len(faces))]
    mesh = make_uvmesh(v, f, uv, f, face_texture=[0, 0, 1], textures=textures)
    report = sampeff.score(mesh, domain="udim").to_dict()
    assert [(t["name"], t["tile"]) for t in report["textures"]] == [
        ("a [1001]", 1001), ("a [101001]", 101001), ("b [1001]", 1001)]
    for t, (name, tile, k) in zip(report["textures"], faces):
        alone = make_uvmesh(tri, [[0, 1, 2]], uv_of(tile, k), [[0, 1, 2]],
                            textures=[textures[name == "b"]])  # fmt: skip
        expected = sampeff.score(alone, domain="udim").to_dict()["textures"][0]
        assert t["size"] == expected["size"]
        assert t["M_inf"] == pytest.approx(expected["M_inf"], rel=1e-12)
        assert t["surface_area"] == pytest.approx(expected["surface_area"], rel=1e-12)


def test_threaded_aggregation_is_bit_identical_to_one_thread(rng, monkeypatch):
    """The aggregation loops on 1, 2 and 5 threads (blocks of 100 faces, so that a small
    mesh really splits): every sum, quantile, chart figure and worst face the same bits, and
    the numpy reference's figures (quantiles and counts exactly, sums to rounding)."""
    from sampeff import _aggregatenb as compiled
    from sampeff import _native
    from sampeff.aggregate import chart_figures, domain_and_scene_scores
    from sampeff.charts import uv_charts
    from sampeff.stretch import face_metrics_by_texture

    v, f, uv, ft, tex = _scored_mesh()
    m = face_metrics_by_texture(v, f, uv, ft, [[512, 512], [256, 1024], [64, 64]], tex)
    ch = uv_charts(v, f, uv, ft, face_group=tex, uv_area=m.uv_area)
    scored = ~m.degenerate_uv_mask
    vals, w = _skewed(rng, 5000)
    vals[[40, 900]] = np.nan  # NaN sorts last, as in numpy
    w[[40, 900]] = 5.0  # (together more than the last 0.1 % of the weight)
    texels, mult = [512.0 * 512, 256.0 * 1024, 64.0 * 64], [1.0, 1.5, 2.0]
    kw = {"foldover_mask": ch.foldover_mask, "mirrored": ch.mirrored, "face_texture": tex}
    monkeypatch.setattr(_native, "_MIN_PER_THREAD", 7)
    monkeypatch.setattr(_native, "BLOCK", 100)
    runs = []
    for threads in ("1", "2", "5"):
        monkeypatch.setenv("SAMPEFF_THREADS", threads)
        dom, scene = domain_and_scene_scores(m, tex, 3, texels, mult, backend="compiled")
        table = chart_figures(m, ch.labels, ch.n_charts, backend="compiled", **kw)
        quantiles = [compiled.weighted_select(vals, w, q) for q in (0.0, 0.01, 0.5, 0.99)]
        quantiles += [*compiled.quantile_and_top(vals, w, 0.5, 0.001),
                      compiled.mean_square_select(m.lambda1, m.lambda2, m.area_3d, 0.99, scored),
                      compiled.weighted_select(vals, w, 0.999)]  # fmt: skip
        runs.append([
            compiled.face_sums(tex, 3, m), compiled.face_sums(None, 1, m, strict=True),
            np.array([[*d.as_dict().values()] for d in [*dom, scene]]), *table.values(),
            np.array(quantiles), compiled.top_k(m.gamma, 9, scored), compiled.top_k(vals, 40),
        ])  # fmt: skip
    for other in runs[1:]:
        for a, b in zip(runs[0], other, strict=True):
            assert a.tobytes() == b.tobytes()
    # against the numpy reference, on the split run
    ref_d, ref_s = domain_and_scene_scores(m, tex, 3, texels, mult, backend="numpy")
    for row, ref in zip(runs[0][2], [*ref_d, ref_s], strict=True):
        for got, (key, want) in zip(row, ref.as_dict().items(), strict=True):
            assert got == pytest.approx(want, rel=1e-12, nan_ok=True), key
    ref_t = chart_figures(m, ch.labels, ch.n_charts, backend="numpy", **kw)
    for got, (key, want) in zip(runs[0][3:-3], ref_t.items(), strict=True):
        if want.dtype.kind == "f":
            np.testing.assert_allclose(got, want, rtol=1e-13, err_msg=key)
        else:
            np.testing.assert_array_equal(got, want, err_msg=key)
    want_q = [area_weighted_quantile(vals, w, q, backend="numpy") for q in (0.0, 0.01, 0.5, 0.99)]
    np.testing.assert_array_equal(runs[0][-3][:4], want_q)
    # the buckets span a sample's range (every 64th face): values outside it, one value in it
    for sampled in (1.0, 1e-30):
        wide = rng.lognormal(sigma=8.0, size=5000)
        wide[::64] = sampled
        for q in (0.0, 0.01, 0.3, 0.5, 0.99):
            assert compiled.weighted_select(wide, w, q) == area_weighted_quantile(
                wide, w, q, backend="numpy"
            )
    # the top 0.1 % of the weight: the value where the largest reach it (NaN last: finite)
    order = np.argsort(-np.where(np.isnan(vals), -np.inf, vals), kind="stable")
    cum = np.cumsum(w[order])
    assert runs[0][-3][5] == vals[order[np.searchsorted(cum, 0.001 * w.sum())]]
    lam2 = np.nan_to_num(m.lambda2, nan=0.0)
    sigma2 = 0.5 * (m.lambda1 * m.lambda1 + lam2 * lam2)
    assert runs[0][-3][6] == area_weighted_quantile(sigma2[scored], m.area_3d[scored], 0.99,
                                                    backend="numpy")  # fmt: skip
    assert math.isnan(runs[0][-3][7])  # the NaN values hold the last 0.1 %
    assert math.isnan(area_weighted_quantile(vals, w, 0.999, backend="numpy"))
    ids = np.flatnonzero(scored)
    np.testing.assert_array_equal(runs[0][-2], ids[np.lexsort((ids, -m.gamma[ids]))][:9])
    finite = np.flatnonzero(~np.isnan(vals))
    np.testing.assert_array_equal(runs[0][-1], finite[np.lexsort((finite, -vals[finite]))][:40])


def test_faces_of_each_domain_by_counting_sort_are_those_of_a_stable_sort(rng):
    """The faces of every domain, from the compiled counting sort (from 50,000 faces on):
    those of a stable argsort, each ascending; keys outside the domains in none."""
    from sampeff._aggregatenb import group_order
    from sampeff.aggregate import domain_faces

    keys = rng.integers(-1, 9, 60_000)  # -1 and 8: in no domain of 8
    order = np.argsort(keys, kind="stable")
    bounds = np.searchsorted(keys[order], np.arange(9))
    want = [order[bounds[d] : bounds[d + 1]] for d in range(8)]
    for a, b in zip(domain_faces(keys, 8), want, strict=True):
        np.testing.assert_array_equal(a, b)
    order_c, starts = group_order(keys, 8)
    np.testing.assert_array_equal(starts, bounds - bounds[0])
    np.testing.assert_array_equal(order_c, np.concatenate(want))
