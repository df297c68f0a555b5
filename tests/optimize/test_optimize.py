"""sampeff.optimize: closed forms, the polar-capped optimum, invariants, and the command."""

import json
import math
import os

import numpy as np
import pytest
from click.testing import CliRunner

import sampeff
from conftest import grid_mesh
from sampeff import charts
from sampeff.cli import cli
from sampeff.errors import InvalidOptionError
from sampeff.mesh import Texture, make_uvmesh
from sampeff.optimize import optimize
from sampeff.optimize._affine import chart_hull, chart_maps
from sampeff.optimize._scales import chart_scales, predicted_requirement

MESHES = os.path.join(os.path.dirname(__file__), "..", "..", "meshes")


def _four_to_one(size=64):
    """One chart, the unit square with u = x, v = y / 4, in a size x size texture."""
    m = grid_mesh(4, 4, uv_fn=lambda u, v: np.c_[u, v / 4])
    return m.replace(textures=(Texture("t", size=(size, size)),))


def _two_squares(n=96):
    """Two isometric-shaped square charts of 3D side 1 and 2, packed at equal UV area."""
    a = grid_mesh(2, 2, uv_fn=lambda u, v: np.c_[0.05 + 0.4 * u, 0.05 + 0.4 * v])
    b = grid_mesh(2, 2, size=(2.0, 2.0), uv_fn=lambda u, v: np.c_[0.55 + 0.4 * u, 0.55 + 0.4 * v])
    v = np.r_[a.vertices, b.vertices + [5.0, 0, 0]]
    f = np.r_[a.faces, b.faces + len(a.vertices)]
    return make_uvmesh(v, f, np.r_[a.uv, b.uv], f, textures=(Texture("t", size=(n, n)),))


def _texel_fit(src, dst):
    """Least-squares 2x2 map and translation with ``dst ≈ src @ M.T + t``."""
    x = np.c_[src, np.ones(len(src))]
    sol, *_ = np.linalg.lstsq(x, dst, rcond=None)
    return sol[:2].T


def _chart_of_uv(mesh, labels):
    out = np.zeros(len(mesh.uv), dtype=np.int64)
    out[mesh.uv_faces.ravel()] = np.repeat(labels, 3)
    return out


# --------------------------------------------------------------------------- closed forms


def test_four_to_one_chart_maps_closed_form():
    m = _four_to_one()
    fj = sampeff.jacobian.face_jacobians(m.vertices, m.faces, m.uv, m.uv_faces, (64, 64))
    hull = [chart_hull(m.uv * 64)]
    labels = np.zeros(m.n_faces, dtype=np.int64)
    usable = ~fj.degenerate_uv_mask
    for objective in ("inf", "p99", "2"):
        affine = chart_maps(
            fj.jacobian,
            fj.area_3d,
            usable,
            labels,
            1,
            hull,
            objective=objective,
            transform="affine",
            fixed=np.zeros(1, bool),
        )
        # u = x, v = y/4 in 64 texels: Γ = 4/64 before; the stretch diag(1/2, 2) makes it
        # isotropic at 1/32 and keeps its footprint: 4x fewer texels for the same Γ
        assert affine.stat_identity[0] == pytest.approx(4 / 64, rel=1e-12)
        assert affine.stat[0] == pytest.approx(1 / 32, rel=1e-9)
        assert affine.footprint[0] == pytest.approx(1024.0, rel=1e-9)
        sv = np.linalg.svd(affine.linear[0], compute_uv=False)
        assert sv[0] / sv[1] == pytest.approx(4.0, rel=1e-6)
        scale = chart_maps(
            fj.jacobian,
            fj.area_3d,
            usable,
            labels,
            1,
            hull,
            objective=objective,
            transform="scale",
            fixed=np.zeros(1, bool),
        )
        np.testing.assert_array_equal(scale.linear[0], np.eye(2))


def test_four_to_one_affine_gains_sixteen_with_the_wasted_domain():
    _out, info = optimize(_four_to_one(), objective="inf", padding=0)
    assert info.before["M_inf"] == pytest.approx(16.0, rel=1e-12)
    t = info.textures[0]
    assert t["predicted_scale_only"] == pytest.approx(16.0, rel=1e-12)  # at utilization 1/4
    assert t["predicted"] == pytest.approx(4.0, rel=1e-9)
    assert t["optimum"] == pytest.approx(1.0, rel=1e-9)  # its box tiles the atlas
    # 16x up to the packing loss (xatlas's one-texel bilinear border on 64 texels)
    assert 1.0 <= info.after["M_inf"] <= 16 / 12
    assert info.after["M_inf"] * t["bbox_fill_after"] == pytest.approx(1.0, rel=1e-9)


def test_four_to_one_scale_only_gains_nothing_square_and_four_free():
    out, info = optimize(_four_to_one(), objective="inf", transform="scale", padding=0)
    # a square atlas: the 4:1 chart cannot use more of it, so the input is kept
    assert info.after["M_inf"] == pytest.approx(16.0, rel=1e-12)
    assert info.textures[0]["kept_input"]
    m = _four_to_one()
    np.testing.assert_array_equal(out.uv[out.uv_faces], m.uv[m.uv_faces])
    assert info.other_aspect["aspect"] == "free"
    free = info.other_aspect["scores"]["M_inf"]
    w, h = info.other_aspect["sizes"][0]
    assert w > 3 * h  # xatlas finds a 4:1 rectangle
    assert 4.0 <= free <= 4.0 * 1.15  # 4x, up to the border of a 1-texel-per-16 atlas


def test_two_isometric_charts_get_uv_area_in_proportion_to_3d_area():
    m = _two_squares()
    before = sampeff.score(m)
    out, info = optimize(m, objective="inf", transform="scale", padding=1)
    # closed form: Γ = 1/(0.4 N) and 2/(0.4 N) on UV area 0.16 N² each, utilization 0.32
    assert info.before["M_inf"] == pytest.approx(25.0, rel=1e-12)
    assert info.textures[0]["predicted_scale_only"] == pytest.approx((1 + 4) / 0.32, rel=1e-12)
    assert info.textures[0]["predicted_scale_only"] == pytest.approx(
        before.textures[0].M_inf_chart_optimal, rel=1e-12
    )
    after = sampeff.score(out, per_face=True)
    labels = after.face_arrays["chart"]
    gamma = after.face_metrics.gamma
    g0, g1 = gamma[labels == labels[0]], gamma[labels != labels[0]]
    # equal density on both, each chart isometric: UV areas 1 : 4, no per-axis stretch left
    assert g0.max() == pytest.approx(g1.max(), rel=1e-9)
    np.testing.assert_allclose(gamma, gamma[0], rtol=1e-9)
    assert after.scores.efficiency_inf == pytest.approx(after.scores.utilization, rel=1e-6)
    assert after.scores.M_inf == pytest.approx(5.0 / after.scores.utilization, rel=1e-6)


def test_scales_closed_forms():
    stat, area, a3 = np.array([0.5, 1.0]), np.array([4.0, 1.0]), np.array([1.0, 1.0])
    s = chart_scales(stat, area, a3, "inf", np.zeros(2, bool), 1.0)
    np.testing.assert_allclose(s, [0.5, 1.0])
    assert predicted_requirement(stat, area, a3, s, "inf", 1.0) == pytest.approx(2.0)
    # L²: s_c² ∝ √(w G / a) gives (Σ √(a w G))² / u
    s2 = chart_scales(stat, area, a3, "2", np.zeros(2, bool), 1.0)
    expect = float(np.sqrt(area * (a3 / a3.sum()) * stat**2).sum() ** 2)
    assert predicted_requirement(stat, area, a3, s2, "2", 1.0) == pytest.approx(expect, rel=1e-12)
    # any other scales need more
    for r in (0.5, 0.9, 1.1, 2.0):
        other = s2 * [r, 1.0]
        assert predicted_requirement(stat, area, a3, other, "2", 1.0) > expect


# --------------------------------------------------------------------------- sphere


def test_polar_capped_unmatched_scales_reach_the_matched_optimum():
    from sphere.polar_capped import polar_capped
    from sphere.tessellate import tessellate

    m = tessellate(polar_capped("stretch-invariant"), 16, texture_height=64)
    labels, n = charts.chart_components(m.vertices, m.faces, m.uv, m.uv_faces)
    assert n == 3
    uv = m.uv.copy()
    of = _chart_of_uv(m, labels)
    for c, factor in enumerate((1.0, 0.55, 1.3)):  # unmatched starting scales
        sel = of == c
        centre = uv[sel].mean(axis=0)
        uv[sel] = centre + (uv[sel] - centre) * factor
    _out, info = optimize(m.replace(uv=uv), objective="inf", transform="scale", padding=0)
    t = info.textures[0]
    # the matched map's 3π²/2 = 14.8044 (caps in their squares), to tessellation accuracy
    # (level 16: the tessellated matched map itself scores 14.876)
    assert t["optimum_scale_only"] == pytest.approx(1.5 * math.pi**2, rel=2e-3)
    assert info.before["M_inf"] > 3 * t["optimum_scale_only"]
    # the layout reaches it up to its packing loss (the atlas its charts' boxes leave empty)
    assert info.after["M_inf"] * t["bbox_fill_after"] == pytest.approx(
        t["optimum_scale_only"], rel=1e-9
    )
    assert info.after["M_inf"] <= t["optimum_scale_only"] / 0.95


# --------------------------------------------------------------------------- invariants


@pytest.fixture(scope="module")
def blob():
    return sampeff.load(os.path.join(MESHES, "blob.obj"))


@pytest.mark.parametrize("objective", ["p99", "inf", "2"])
def test_invariants_and_never_worse(blob, objective):
    small = blob.replace(textures=(Texture("blob", size=(384, 256)),))
    out, info = optimize(small, objective=objective, other_aspect=False)
    np.testing.assert_array_equal(out.vertices, small.vertices)
    np.testing.assert_array_equal(out.faces, small.faces)
    a = sampeff.score(small, per_face=True)
    b = sampeff.score(out, per_face=True)
    # same charts (a partition of the faces: the same labels up to renumbering) ...
    la, lb = a.face_arrays["chart"], b.face_arrays["chart"]
    pairs = np.unique(np.c_[la, lb], axis=0)
    assert len(pairs) == len(np.unique(la)) == len(np.unique(lb))
    # ... with the same fold-overs and orientations
    np.testing.assert_array_equal(a.face_arrays["foldover"], b.face_arrays["foldover"])
    np.testing.assert_array_equal(np.sign(a.face_metrics.uv_area), np.sign(b.face_metrics.uv_area))
    # never worse on the objective, and the reported figures are the output's
    key = info.score_name
    assert getattr(b.scores, key) <= getattr(a.scores, key)
    assert info.after == b.scores.as_dict()
    assert ((out.uv >= -1e-12) & (out.uv <= 1 + 1e-12)).all()


def test_keep_shape_maps_are_similarities(blob):
    small = blob.replace(textures=(Texture("blob", size=(384, 256)),))
    out, info = optimize(small, objective="inf", keep_shape=True, other_aspect=False)
    assert info.transform == "similarity"
    labels, n = charts.chart_components(small.vertices, small.faces, small.uv, small.uv_faces)
    w_in, w_out = np.array([384.0, 256.0]), np.array(out.textures[0].size, dtype=float)
    for c in range(n):
        f = labels == c
        src = (small.uv[small.uv_faces[f]] * w_in).reshape(-1, 2)
        dst = (out.uv[out.uv_faces[f]] * w_out).reshape(-1, 2)
        sv = np.linalg.svd(_texel_fit(src, dst), compute_uv=False)
        assert abs(sv[0] / sv[1] - 1.0) < 1e-12
    for row in info.charts:
        assert abs(row["anisotropy"] - 1.0) < 1e-12


def test_lock_keeps_the_density_ratio():
    m = _two_squares()
    _out, info = optimize(m, objective="inf", lock=[0], padding=1)
    g = {r["id"]: r["gamma_after"] for r in info.charts}
    g0 = {r["id"]: r["gamma_before"] for r in info.charts}
    assert g[0] / g[1] == pytest.approx(g0[0] / g0[1], rel=1e-9)
    assert info.charts[0]["locked"] and info.charts[0]["anisotropy"] == 1.0


def test_bad_options():
    m = _two_squares()
    with pytest.raises(InvalidOptionError, match="objective: expected one of"):
        optimize(m, objective="max")
    with pytest.raises(InvalidOptionError, match="lock: chart 7 is out of range"):
        optimize(m, lock=[7])
    with pytest.raises(InvalidOptionError, match="lock: no material or texture named 'wood'"):
        optimize(m, lock="wood")
    with pytest.raises(InvalidOptionError, match="texture_size and density"):
        optimize(m, texture_size=(64, 64), density=10.0)
    with pytest.raises(InvalidOptionError, match="padding: expected an integer from 0 to 32"):
        optimize(m, padding=40)
    with pytest.raises(InvalidOptionError, match="texture_size: expected"):
        optimize(m, texture_size=(0, 64))


def test_density_gives_the_smallest_power_of_two():
    m = _two_squares()
    out, info = optimize(m, objective="inf", transform="scale", density=20.0, padding=1)
    w, h = out.textures[0].size
    assert w == h and w & (w - 1) == 0
    assert info.after["density_min"] >= 20.0 * (1 - 1e-9)
    # half the side would not do: its texels are fewer than ρ² times the isometric area
    assert (w // 2) ** 2 < 20.0**2 * 5.0


# --------------------------------------------------------------------------- command


def test_command_output_scores_as_reported(tmp_path):
    src = tmp_path / "two.obj"
    sampeff.io.save_layout(_two_squares(), src)
    out = tmp_path / "opt.obj"
    pic = tmp_path / "ba.png"
    runner = CliRunner()
    res = runner.invoke(
        cli,
        [
            "optimize",
            str(src),
            "-o",
            str(out),
            "--objective",
            "inf",
            "--picture",
            str(pic),
            "--json",
        ],
    )
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["status"] == "ok"
    r = doc["results"][0]
    scored = json.loads(runner.invoke(cli, ["score", str(out), "--json"]).stdout)["results"][0]
    for key in ("M_inf", "M_2", "M_p99", "efficiency_inf", "utilization", "min_isotropy"):
        assert r["after"][key] == scored[key]
    assert r["gain"] == pytest.approx(r["before"]["M_inf"] / scored["M_inf"])
    assert pic.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["two.obj", "two.mtl", "two_atlas.png", "opt.obj", "opt.mtl", "opt_atlas.png", "ba.png"]
    )
    text = runner.invoke(cli, ["optimize", str(src), "-o", str(tmp_path / "t.obj"), "-q"])
    assert text.exit_code == 0 and "gain on M_p99" in text.stdout


def test_command_refuses_inputs_and_bad_lines(tmp_path):
    src = tmp_path / "two.obj"
    sampeff.io.save_layout(_two_squares(), src)
    runner = CliRunner()
    cases = [
        (["-o", str(src)], f"--output {src}: is the input mesh; choose another name"),
        (
            ["-o", str(tmp_path / "x.obj"), "--picture", str(tmp_path / "two_atlas.png")],
            f"--picture {tmp_path / 'two_atlas.png'}: is two.obj's texture (map_Kd",
        ),
        (
            ["-o", str(tmp_path / "x.obj"), "--picture", str(tmp_path / "x_atlas.png")],
            f"--picture {tmp_path / 'x_atlas.png'}: --output (its atlas image) would write it",
        ),
        (
            ["-o", str(tmp_path / "x.obj"), "--texture-size", "64x64", "--density", "3"],
            "give one of them",
        ),
        (["-o", str(tmp_path / "x.obj"), "--lock", "9"], "out of range"),
        (["-o", str(tmp_path / "x.stl")], "expected a"),
    ]
    before = sorted(p.name for p in tmp_path.iterdir())
    for args, message in cases:
        res = runner.invoke(cli, ["optimize", str(src), *args])
        assert res.exit_code == 2, (args, res.output)
        assert message in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    missing = runner.invoke(
        cli, ["optimize", str(tmp_path / "nope.obj"), "-o", str(tmp_path / "x.obj"), "--json"]
    )
    assert missing.exit_code == 3
    assert json.loads(missing.stdout)["errors"][0]["code"] == "not_found"


# --------------------------------------------------------------------------- packing


def _joined_by_slivers():
    """Two charts; the first is two triangles joined only through two zero-UV-area faces
    (in UV they share no point), the second a square."""
    a, b, c = (0.0, 0.0), (0.25, 0.0), (0.0, 0.25)  # exact in float32, at any texel scale
    d, e, f = (0.125, 0.125), (0.1875, 0.0625), (0.3125, 0.3125)  # d, e on the segment bc
    uv = np.array([a, b, c, d, e, f, (0.5, 0.5), (0.9, 0.5), (0.9, 0.9), (0.5, 0.9)])
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.5, 0.5, 1], [0.75, 0.3, 0.5], [1, 1, 1],
                  [5, 0, 0], [6, 0, 0], [6, 1, 0], [5, 1, 0]], dtype=float)  # fmt: skip
    f_ = np.array([[0, 1, 2], [1, 3, 2], [1, 4, 3], [3, 4, 5], [6, 7, 8], [6, 8, 9]])
    return make_uvmesh(v, f_, uv, f_, textures=(Texture("t", size=(128, 128)),))


def test_a_chart_joined_by_zero_area_faces_moves_as_one():
    m = _joined_by_slivers()
    labels, n = charts.chart_components(m.vertices, m.faces, m.uv, m.uv_faces)
    assert n == 2 and len(set(labels[:4])) == 1  # one chart for sampeff, two pieces for xatlas
    out, info = optimize(m, objective="inf", transform="scale", padding=1, other_aspect=False)
    assert not info.textures[0]["kept_input"]
    # the chart's corners (the slivers' included) keep their relative places: one map
    f = labels == labels[0]
    src = (m.uv[m.uv_faces[f]] * 128).reshape(-1, 2)
    dst = (out.uv[out.uv_faces[f]] * np.array(out.textures[0].size)).reshape(-1, 2)
    x = np.c_[src, np.ones(len(src))]
    sol, *_ = np.linalg.lstsq(x, dst, rcond=None)
    np.testing.assert_allclose(x @ sol, dst, atol=1e-9)
    sv = np.linalg.svd(sol[:2].T, compute_uv=False)
    assert sv[0] == pytest.approx(sv[1], rel=1e-12)  # scale only


def test_packing_proxy_stands_in_for_split_and_empty_charts():
    from sampeff.optimize._pack import packing_proxy

    m = _joined_by_slivers()
    labels, n = charts.chart_components(m.vertices, m.faces, m.uv, m.uv_faces)
    p = packing_proxy(m.uv * 128, m.uv_faces, _chart_of_uv(m, labels), n)
    # the split chart is its hull (a fan about its mean), the square its own two faces
    assert p.outlined.tolist() == [True, False]
    mats = p.material[:, 0]
    assert (mats == labels[4]).sum() == 2
    hull = chart_hull(m.uv[:6] * 128)
    assert (mats == labels[0]).sum() == len(hull)
    # a chart of zero area: a box of positive area around it
    line = np.array([[0.0, 0], [1, 0], [2, 0]])
    q = packing_proxy(line, np.array([[0, 1, 2]]), np.zeros(3, int), 1)
    assert q.outlined[0] and len(q.faces) == 2
    lo, hi = q.coords[q.faces.ravel()].min(axis=0), q.coords[q.faces.ravel()].max(axis=0)
    assert lo[0] <= 0 and hi[0] >= 2 and hi[1] - lo[1] > 0


def test_xatlas_arrays_stay_alive_until_generate(monkeypatch):
    """xatlas takes a UV mesh whose declaration (pointers included) matches an earlier one
    for a copy of it: nothing handed to it may be freed before the atlas is generated."""
    import weakref

    import xatlas

    from sampeff.pack import PACK_OPTIONS, Layout, pack_layout

    real = xatlas.Atlas
    seen = []

    class Recording:
        def __init__(self):
            self._atlas = real()
            self._refs = []

        def add_uv_mesh(self, *arrays, **kw):
            self._refs += [weakref.ref(a) for a in (*arrays, *kw.values())]
            return self._atlas.add_uv_mesh(*arrays, **kw)

        def generate(self, *args, **kw):
            seen.append(all(r() is not None for r in self._refs))
            return self._atlas.generate(*args, **kw)

        def __getattr__(self, name):
            return getattr(self._atlas, name)

    monkeypatch.setattr(xatlas, "Atlas", Recording)
    m = _two_squares()
    labels, _ = charts.chart_components(m.vertices, m.faces, m.uv, m.uv_faces)
    opts = dict(PACK_OPTIONS, resolution=64)
    pack_layout(m.vertices, m.faces, Layout(m.uv, m.uv_faces, labels, ()), opts)
    optimize(m, objective="inf", transform="scale", other_aspect=False)
    assert len(seen) >= 2 and all(seen)


@pytest.mark.parametrize("objective", ["inf", "p99", "2"])
def test_affine_is_never_worse_than_the_simpler_maps_after_packing(blob, objective):
    # a long atlas: charts stretched for their bounding boxes alone would not fit it
    small = blob.replace(textures=(Texture("blob", size=(512, 128)),))
    got = {}
    for transform in ("affine", "similarity", "scale"):
        _, info = optimize(small, objective=objective, transform=transform, other_aspect=False)
        got[transform] = info
    key = got["affine"].score_name
    t = got["affine"].textures[0]
    assert [c["transform"] for c in t["candidates"]] == ["affine", "similarity", "scale"]
    packed = [c["after"] for c in t["candidates"] if c["after"] is not None]
    assert (
        t["transform"]
        == t["candidates"][
            int(np.argmin([np.inf if c["after"] is None else c["after"] for c in t["candidates"]]))
        ]["transform"]
    )
    assert min(packed) == pytest.approx(got["affine"].after[key], rel=1e-9) or t["kept_input"]
    # each family is packed as it would be alone: the best is never worse than either
    for simpler in ("similarity", "scale"):
        assert got["affine"].after[key] <= got[simpler].after[key]


def test_compiled_map_search_matches_numpy(blob):
    from sampeff.optimize._affine import _Chart, map_matrices

    rng = np.random.default_rng(7)
    m = blob
    fj = sampeff.jacobian.face_jacobians(m.vertices, m.faces, m.uv, m.uv_faces, (384, 256))
    ok = ~fj.degenerate_uv_mask
    s, t = fj.jacobian[ok, :, 0], fj.jacobian[ok, :, 1]
    forms = tuple(np.einsum("ij,ij->i", x, y) for x, y in ((s, s), (s, t), (t, t)))
    cross = np.cross(s, t)
    det = np.einsum("ij,ij->i", cross, cross)
    params = np.c_[rng.uniform(0, 3, 40), rng.uniform(-3, 3, 40), rng.uniform(-3, 3, 40)]
    hull = chart_hull(m.uv[m.uv_faces[ok]].reshape(-1, 2) * [384, 256])
    for objective, n_draws in (("inf", 0), ("p99", 200), ("2", 200)):
        a, b = (_Chart(forms, det, n_draws, hull, objective, compiled=c) for c in (False, True))
        np.testing.assert_array_equal(a.objective_of(params), b.objective_of(params))
    # the maps are R(θ) diag(e^{t/2}, e^{-t/2}) R(φ)ᵀ and their inverses
    lin, inv = map_matrices(params)
    np.testing.assert_allclose(lin @ inv, np.broadcast_to(np.eye(2), lin.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(lin), 1.0, rtol=1e-12)


def test_outlines_cover_their_charts_and_pack_without_overlap(blob):
    from sampeff.optimize._pack import chart_corners, outline_faces
    from sampeff.optimize._packnb import ear_clip

    labels, n = charts.chart_components(blob.vertices, blob.faces, blob.uv, blob.uv_faces)
    src, faces, chart_of = chart_corners(blob.uv, blob.uv_faces, labels)
    local = blob.uv[src] * 1024
    out, members = outline_faces(local, faces, chart_of, n)
    assert len(out) < len(faces) / 4  # the charts' outlines, not their faces

    def area(f):
        e, g = local[f[:, 1]] - local[f[:, 0]], local[f[:, 2]] - local[f[:, 0]]
        return 0.5 * np.abs(e[:, 0] * g[:, 1] - e[:, 1] * g[:, 0])

    # per chart: the outline's triangles cover exactly the chart's faces (no holes here)
    per_in = np.bincount(chart_of[faces[:, 0]], weights=area(faces), minlength=n)
    per_out = np.bincount(chart_of[out[:, 0]], weights=area(out), minlength=n)
    np.testing.assert_allclose(per_out, per_in, rtol=1e-9)
    assert members[np.unique(out)].all() and members.sum() == len(np.unique(out))
    # a simple polygon's ears: n - 2 triangles of the polygon's area (3 of a notched square)
    notched = np.array([[0.0, 0], [2, 0], [2, 2], [1, 1], [0, 2]])
    ears = ear_clip(notched[:, 0].copy(), notched[:, 1].copy())
    assert len(ears) == 3
    e, g = notched[ears[:, 1]] - notched[ears[:, 0]], notched[ears[:, 2]] - notched[ears[:, 0]]
    assert 0.5 * (e[:, 0] * g[:, 1] - e[:, 1] * g[:, 0]).sum() == pytest.approx(3.0)
    # clockwise: no ear
    assert len(ear_clip(notched[::-1, 0].copy(), notched[::-1, 1].copy())) == 0
    small = blob.replace(textures=(Texture("blob", size=(512, 512)),))
    packed, _ = optimize(small, objective="inf", other_aspect=False)
    assert sampeff.score(packed).textures[0].overlap == 0.0


# --------------------------------------------------------------------------- zero-UV-area faces


def _sheared_with_flap(size=2048):
    """One sheared chart (a parallelogram in UV over a 3D square, in a quarter of the
    texture) and a face of zero UV area and positive 3D area: its three distinct corners on
    the chart's bottom edge (v = 0.125), a few texels long, its third 3D corner out of the
    plane."""
    d = 12.0 / 8192  # three texels
    v = [[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.4 * d * 4, -0.01, 0.01],
         [d * 4, 0, 0]]  # fmt: skip
    # u = 0.125 + (x + 0.6 y) / 4, v = 0.125 + y / 4
    uv = [[0.125, 0.125], [0.375, 0.125], [0.525, 0.375], [0.275, 0.375],
          [0.125 + 0.4 * d, 0.125], [0.125 + d, 0.125]]  # fmt: skip
    f = [[0, 5, 3], [5, 1, 2], [5, 2, 3], [5, 0, 4]]
    return make_uvmesh(v, f, uv, f, textures=(Texture("t", size=(size, size)),))


def test_zero_uv_area_face_stays_zero_and_the_reported_figure_is_the_output(tmp_path):
    # the flap's corners are distinct and collinear: a rotation or shear of the chart lets
    # rounding open it into a sliver of enormous stretch; the chart keeps an axis-aligned map,
    # the flap stays of zero UV area, and the figure chosen is the written output's
    m = _sheared_with_flap()
    before = sampeff.score_mesh(m)
    assert before.defects["n_degenerate_uv"] == 1
    for transform in ("affine", "similarity", "scale"):
        out, info = optimize(m, objective="inf", transform=transform, padding=0)
        tex = info.textures[0]
        assert not tex["kept_input"]
        report = sampeff.score_mesh(out)
        assert report.defects["n_degenerate_uv"] == 1
        fa = sampeff.score_mesh(out, per_face=True).face_arrays
        assert fa["uv_area"][3] == 0.0
        chosen = next(c for c in tex["candidates"] if c["transform"] == tex["transform"])
        assert chosen["after"] == pytest.approx(report.scores.M_inf, rel=1e-12)
        assert report.scores.M_inf == pytest.approx(info.after["M_inf"], rel=1e-12)
        # the chart's map is a scale: Γ at the same faces is the input's divided by it
        s = info.charts[0]["scale"]
        assert info.charts[0]["linear"] == [[s, 0.0], [0.0, s]]
        assert report.scores.M_inf == pytest.approx(before.scores.M_inf / s**2, rel=1e-12)
        assert report.scores.M_inf < before.scores.M_inf
        # written as glTF (float32 UVs) and read back: the same figures
        path = str(tmp_path / f"{transform}.glb")
        sampeff.io.save_mesh(out, path)
        written = sampeff.score_mesh(sampeff.io.load_mesh(path))
        assert written.defects["n_degenerate_uv"] == 1
        assert written.scores.M_inf == pytest.approx(info.after["M_inf"], rel=1e-6)


def _square_and_chart(side_3d, n=256):
    """A unit square chart in one quarter of the texture and a square chart of 3D side
    ``side_3d`` in the opposite quarter, both 0.4 of the texture wide."""
    a = grid_mesh(2, 2, uv_fn=lambda u, v: np.c_[0.05 + 0.4 * u, 0.05 + 0.4 * v])
    b = grid_mesh(2, 2, size=(side_3d, side_3d),
                  uv_fn=lambda u, v: np.c_[0.55 + 0.4 * u, 0.55 + 0.4 * v])  # fmt: skip
    v = np.r_[a.vertices, b.vertices + [5.0, 0, 0]]
    f = np.r_[a.faces, b.faces + len(a.vertices)]
    return make_uvmesh(v, f, np.r_[a.uv, b.uv], f, textures=(Texture("t", size=(n, n)),))


@pytest.mark.parametrize("objective", ["inf", "p99", "2"])
def test_a_chart_of_near_zero_3d_area_takes_no_texels(objective):
    # isometric-shaped charts: Γ is the 3D side over the UV side, so equal Γ (and the L²
    # optimum, s² ∝ √(w G / a) with equal UV areas) scales the 1e-6 chart by 1e-6 against
    # the other: it takes 1e-12 of the texels, and the unit square nearly all of them
    m = _square_and_chart(1e-6)
    _out, info = optimize(m, objective=objective, padding=2)
    assert not info.textures[0]["kept_input"]
    ratio = info.charts[1]["scale"] / info.charts[0]["scale"]
    assert ratio == pytest.approx(1e-6, rel=1e-6)
    alone = grid_mesh(2, 2, uv_fn=lambda u, v: np.c_[0.05 + 0.4 * u, 0.05 + 0.4 * v])
    _, single = optimize(alone.replace(textures=m.textures), objective=objective, padding=2)
    # the square alone, at most one packing slot (the tiny chart's texel and padding) worse
    assert single.after["M_inf"] <= info.after["M_inf"] <= single.after["M_inf"] * 1.1
    assert info.after["M_inf"] < info.before["M_inf"] / 5.8  # 6.25 before


def test_charts_sharing_texels_keep_the_input_layout():
    # two unit squares mapped onto the same texels (the whole texture): M_inf 1 as they
    # are; apart, two squares in a square atlas need M_inf >= 4, so the input is kept
    a = grid_mesh(2, 2)
    v = np.r_[a.vertices, a.vertices + [5.0, 0, 0]]
    f = np.r_[a.faces, a.faces + len(a.vertices)]
    m = make_uvmesh(v, f, np.r_[a.uv, a.uv], f, textures=(Texture("t", size=(64, 64)),))
    before = sampeff.score_mesh(m)
    assert before.scores.M_inf == pytest.approx(1.0, rel=1e-12)
    out, info = optimize(m, objective="inf", padding=0)
    tex = info.textures[0]
    assert tex["kept_input"]
    np.testing.assert_array_equal(out.uv[out.uv_faces], m.uv[m.uv_faces])
    assert info.after["M_inf"] == before.scores.M_inf
    packed = [c["after"] for c in tex["candidates"] if c["after"] is not None]
    assert packed and min(packed) >= 4.0
    assert any("input layout is kept" in n for n in info.notes)


def test_moved_most_names_the_charts_that_gained_or_lost_texels():
    # A (0.4 wide) and B (0.2 wide) unit squares, and C of 3D side 1e-3 and 1e-4 texels
    # wide: equal Γ scales them 1 : 2 : 1024, which gives A and B half the charts' area
    # each (A 0.8 -> 0.5 of it, B 0.2 -> 0.5) and C 1024² / 1.6 times its share, from
    # 7.6e-13 to 5e-7: still none of the atlas
    w = 1e-4 / 256
    a = grid_mesh(2, 2, uv_fn=lambda u, v: np.c_[0.05 + 0.4 * u, 0.05 + 0.4 * v])
    b = grid_mesh(2, 2, uv_fn=lambda u, v: np.c_[0.55 + 0.2 * u, 0.55 + 0.2 * v])
    c = grid_mesh(2, 2, size=(1e-3, 1e-3), uv_fn=lambda u, v: np.c_[0.9 + w * u, 0.1 + w * v])
    v = np.r_[a.vertices, b.vertices + [5.0, 0, 0], c.vertices + [10.0, 0, 0]]
    f = np.r_[a.faces, b.faces + len(a.vertices), c.faces + 2 * len(a.vertices)]
    m = make_uvmesh(v, f, np.r_[a.uv, b.uv, c.uv], f, textures=(Texture("t", size=(256, 256)),))
    _, info = optimize(m, objective="inf", transform="scale", padding=2)
    rows = info.charts
    assert rows[0]["share_before"] == pytest.approx(0.8, rel=1e-9)
    assert rows[1]["share_before"] == pytest.approx(0.2, rel=1e-9)
    assert rows[2]["share_after"] / rows[2]["share_before"] == pytest.approx(1024**2 / 1.6,
                                                                            rel=1e-6)
    moved = [n for n in info.notes if n.startswith("chart ")]
    assert [n.split(":")[0] for n in moved] == ["chart 0", "chart 1"]  # equal gains: by id
    assert "0.62x its share" in moved[0] and "2.50x its share" in moved[1]
