"""Numerical extremes through whole meshes, on both backends: world scales from 1e-12
to 1e12, texel-space shear up to 1e12 and hard integer lattices against exact rational
arithmetic, float-noise slivers at a sphere's poles, float32 input, meshes that are all
degenerate, and the coordinate range scoring accepts."""

import contextlib
import json
from fractions import Fraction

import numpy as np
import pytest
from conftest import grid_mesh, random_rotation

from sampeff import _backend, api
from sampeff.cli import EXIT_INPUT, EXIT_QUALITY, main
from sampeff.errors import DegenerateMeshError, InvalidMeshError
from sampeff.io import save_mesh
from sampeff.mesh import MAX_COORDINATE, MAX_UV_COORDINATE, MIN_SCALE, Texture, make_uvmesh
from sampeff.stretch import face_metrics

BACKENDS = ["numpy", "compiled"]


@contextlib.contextmanager
def scoring_backend(name):
    """``api.score_mesh`` on one backend (it picks the compiled one from a face count)."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(_backend, "COMPILED_MIN_FACES", 0 if name == "compiled" else 1 << 62)
        yield


def wavy_mesh(rng, n=12):
    """A curved, unevenly parametrized grid: every face has its own stretch and shear."""

    def xyz(u, v):
        return np.c_[u + 0.1 * np.sin(3 * v), v * (1 + 0.5 * u), 0.3 * np.sin(2 * u) * np.cos(v)]

    base = grid_mesh(n, n, xyz_fn=xyz)
    uv = base.uv * [0.9, 0.8] + rng.random(base.uv.shape) * 0.01
    return base.replace(uv=uv)


SCALE_FREE = (
    "efficiency_inf", "efficiency_2", "min_isotropy", "utilization", "sander_L2",
    "sander_Linf", "M_2_top_share",
)  # fmt: skip


@pytest.mark.parametrize("backend", BACKENDS)
def test_efficiencies_are_scale_invariant_from_1e_12_to_1e12(rng, backend):
    mesh = wavy_mesh(rng)
    with scoring_backend(backend):
        ref = api.score_mesh(mesh, texture_size=(512, 256))
        for k in range(-12, 13, 3):
            s = 10.0**k
            rep = api.score_mesh(mesh.replace(vertices=mesh.vertices * s), texture_size=(512, 256))
            for name in SCALE_FREE:
                got, want = getattr(rep.scores, name), getattr(ref.scores, name)
                assert got == pytest.approx(want, rel=1e-9, abs=1e-300), (k, name)
            for name in ("M_inf", "M_2", "M_p99", "M_inf_bound", "surface_area"):
                assert getattr(rep.scores, name) / s**2 == pytest.approx(
                    getattr(ref.scores, name), rel=1e-9
                ), (k, name)
            assert rep.scores.density_min * s == pytest.approx(ref.scores.density_min, rel=1e-9)
            assert rep.defects == ref.defects


# --------------------------------------------------------------------------- exact Γ


def _dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def exact_gamma(p, q, lattice=((1, 0), (0, 1))):
    """Γ of one triangle in exact rational arithmetic on the float inputs.

    ``p`` (3, 3) corners in 3D, ``q`` (3, 2) corners in texel units, ``lattice``
    columns the sampling basis.  Γ² = |u × v|² / |u|² for a Gauss-reduced basis
    u, v of J L Z², J = E3 E2⁻¹; exact rationals need no care about accuracy."""
    P = [[Fraction(x) for x in row] for row in p]
    Q = [[Fraction(x) for x in row] for row in q]
    L = [[Fraction(x) for x in row] for row in lattice]
    e1, e2 = ([P[k][i] - P[0][i] for i in range(3)] for k in (1, 2))
    d1, d2 = ([Q[k][i] - Q[0][i] for i in range(2)] for k in (1, 2))
    det = d1[0] * d2[1] - d1[1] * d2[0]
    ss = [(e1[i] * d2[1] - e2[i] * d1[1]) / det for i in range(3)]
    st = [(e2[i] * d1[0] - e1[i] * d2[0]) / det for i in range(3)]
    u = [ss[i] * L[0][0] + st[i] * L[1][0] for i in range(3)]
    v = [ss[i] * L[0][1] + st[i] * L[1][1] for i in range(3)]
    while True:
        if _dot(v, v) < _dot(u, u):
            u, v = v, u
        mu = round(_dot(u, v) / _dot(u, u))
        if mu == 0:
            break
        v = [v[i] - mu * u[i] for i in range(3)]
        if _dot(v, v) >= _dot(u, u):
            break
    c = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    return float(_dot(c, c) / _dot(u, u)) ** 0.5


def fibonacci(n):
    f = [1, 1]
    while len(f) < n + 2:
        f.append(f[-1] + f[-2])
    return f


def sheared_mesh(rng):
    """One face per case, each with its own 3D triangle; UV corners are integers in
    texel units on a 4096² texture, so the inputs (and exact answers) are exact."""
    w = 4096
    texel_tris = []
    for k in (1, 10, 1e3, 1e6, 1e9, 1e12):  # shear: texel triangle (0,0), (1,0), (k,1)
        for _ in range(3):
            kk = float(round(k * (1 + rng.random())))
            base = rng.integers(-50, 50, 2)
            texel_tris.append(np.array([[0, 0], [1, 0], [kk, 1]]) + base)
    fib = fibonacci(32)
    for n in (10, 20, 28):  # hard integer lattices: consecutive Fibonacci columns, det ±1
        texel_tris.append(np.array([[0, 0], [fib[n + 1], fib[n]], [fib[n], fib[n - 1]]]))
        texel_tris.append(np.array([[0, 0], [fib[n], -fib[n + 1]], [fib[n - 1], -fib[n]]]))
    texel = np.concatenate(texel_tris).astype(np.float64)
    n_faces = len(texel_tris)
    p = rng.normal(size=(3 * n_faces, 3))
    faces = np.arange(3 * n_faces).reshape(-1, 3)
    return make_uvmesh(p, faces, texel / w, faces), texel, w


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("lattice", [None, [[1.0, 0.5], [0.0, 0.75]], [[2.0, 1.0], [1.0, 3.0]]],
                         ids=["rect", "skew-dyadic", "integer"])  # fmt: skip
def test_gamma_under_texel_shear_matches_rational_arithmetic(rng, backend, lattice):
    mesh, texel, w = sheared_mesh(rng)
    m = face_metrics(mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, (w, w), lattice,
                     backend=backend)  # fmt: skip
    assert not m.degenerate_uv_mask.any() and not m.degenerate_3d_mask.any()
    basis = ((1, 0), (0, 1)) if lattice is None else lattice
    want = np.array(
        [exact_gamma(mesh.vertices[f], texel[f], basis) for f in mesh.faces], dtype=np.float64
    )
    np.testing.assert_allclose(m.gamma, want, rtol=1e-12)
    assert (m.gamma <= m.gamma_bound * (1 + 1e-12)).all()


def test_whole_mesh_scores_under_shear_match_rational_gamma(rng):
    mesh, texel, w = sheared_mesh(rng)
    want = np.array([exact_gamma(mesh.vertices[f], texel[f]) for f in mesh.faces])
    area = np.array([np.linalg.norm(np.cross(*(mesh.vertices[f[1:]] - mesh.vertices[f[0]]))) / 2
                     for f in mesh.faces])  # fmt: skip
    for backend in BACKENDS:
        with scoring_backend(backend):
            rep = api.score_mesh(mesh, texture_size=(w, w), domain="bbox", per_face=True)
        np.testing.assert_allclose(rep.face_metrics.gamma, want, rtol=1e-12)
        samples = rep.textures[0].domain_size[0] * rep.textures[0].domain_size[1]
        assert rep.scores.M_inf == pytest.approx(samples * want.max() ** 2, rel=1e-12)
        assert rep.scores.M_2 == pytest.approx(samples * (area * want**2).sum() / area.sum(),
                                               rel=1e-12)  # fmt: skip


# --------------------------------------------------------------------------- pole noise


def latlong_sphere(nu=64, nv=32, *, pole_noise=0.0, rng=None):
    """Lat/long sphere with one vertex per longitude at the poles (as exporters write
    it); ``pole_noise`` moves those apart by float noise (sin(π) = 1.2e-16 does so too)."""
    u, v = np.meshgrid(np.linspace(0, 1, nu + 1), np.linspace(0, 1, nv + 1))
    u, v = u.ravel(), v.ravel()
    theta, phi = 2 * np.pi * u, np.pi * v
    xyz = np.c_[np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)]
    pole = (v == 0) | (v == 1)
    xyz[pole] = [[0.0, 0.0, 1.0] if t == 0 else [0.0, 0.0, -1.0] for t in v[pole]]
    if pole_noise:
        xyz[pole, :2] += pole_noise * rng.standard_normal((pole.sum(), 2))
    i = (np.arange(nv)[:, None] * (nu + 1) + np.arange(nu)[None, :]).ravel()
    faces = np.r_[np.c_[i, i + 1, i + nu + 2], np.c_[i, i + nu + 2, i + nu + 1]]
    return make_uvmesh(xyz, faces, np.c_[u, v])


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("noise", [1e-17, 1e-16, "sin(pi)"])
def test_pole_noise_slivers_do_not_change_the_figures(rng, backend, noise):
    exact = latlong_sphere()
    if noise == "sin(pi)":  # the textbook formula, without cleaning the poles
        u, v = exact.uv[:, 0], exact.uv[:, 1]
        xyz = np.c_[np.cos(2 * np.pi * u) * np.sin(np.pi * v),
                    np.sin(2 * np.pi * u) * np.sin(np.pi * v), np.cos(np.pi * v)]  # fmt: skip
        noisy = exact.replace(vertices=xyz)
    else:
        noisy = latlong_sphere(pole_noise=noise, rng=rng)
    assert not np.array_equal(noisy.vertices, exact.vertices)
    with scoring_backend(backend):
        want = api.score_mesh(exact, texture_size=(1024, 512), per_face=True)
        got = api.score_mesh(noisy, texture_size=(1024, 512), per_face=True)
    assert got.defects["n_degenerate_3d"] == want.defects["n_degenerate_3d"] == 2 * 64
    for name in ("M_inf", "M_2", "M_p99", "efficiency_inf", "min_isotropy", "density_min",
                 "sander_Linf", "M_2_top_share"):  # fmt: skip
        assert getattr(got.scores, name) == pytest.approx(getattr(want.scores, name), rel=1e-12)
    # the faces of a ring tie at the largest Γ up to rounding, which the machine's sin and
    # cos decide: the worst face is one of them, and the lowest index of the exact ties
    g = want.face_metrics.gamma
    ring = np.flatnonzero(g >= g.max() * (1 - 1e-12))
    assert len(ring) >= 64
    for rep in (want, got):
        g = rep.face_metrics.gamma
        assert [w["face"] for w in rep.worst_faces[:1]] == [np.flatnonzero(g == g.max())[0]]
        assert rep.worst_faces[0]["face"] in ring
    # the paper's lat/long requirement on the unit sphere: 2π² (tessellation error ~0.1%)
    assert want.scores.M_inf == pytest.approx(2 * np.pi**2, rel=3e-3)


def test_real_slivers_above_float_noise_are_measured(rng):
    """1e-9 is not noise: those pole faces are real slivers and do set min_isotropy."""
    noisy = latlong_sphere(pole_noise=1e-9, rng=rng)
    rep = api.score_mesh(noisy, texture_size=(1024, 512))
    assert rep.defects["n_degenerate_3d"] == 0
    assert rep.scores.min_isotropy < 1e-7


# --------------------------------------------------------------------------- float32


@pytest.mark.parametrize("backend", BACKENDS)
def test_float32_input_is_promoted_before_any_arithmetic(rng, backend):
    """Small triangles far from the origin: float32 arithmetic would lose their edges;
    promoted first, Γ is exact for the float32 values (rational reference)."""
    n = 40
    p = (rng.normal(size=(3 * n, 3)) * 0.1 + [1e4, -2e4, 3e3]).astype(np.float32)
    q = rng.random((3 * n, 2)).astype(np.float32)
    faces = np.arange(3 * n).reshape(-1, 3)
    m32 = face_metrics(p, faces, q, faces, (1024, 1024), backend=backend)
    p64, q64 = p.astype(np.float64), q.astype(np.float64)
    m64 = face_metrics(p64, faces, q64, faces, (1024, 1024), backend=backend)
    np.testing.assert_array_equal(m32.gamma, m64.gamma)
    assert not m64.degenerate_3d_mask.any() and not m64.degenerate_uv_mask.any()
    want = [exact_gamma(p64[f], q64[f] * 1024) for f in faces]
    np.testing.assert_allclose(m64.gamma, want, rtol=1e-9)
    # what the promotion protects: the same formula in float32 is off by far more
    e = (p[faces[:, 1:]] - p[faces[:, :1]]) * np.float32(1e4)  # world edges, scaled
    d = (q[faces[:, 1:]] - q[faces[:, :1]]) * np.float32(1024)
    det32 = d[:, 0, 0] * d[:, 1, 1] - d[:, 0, 1] * d[:, 1, 0]
    det64 = (q64[faces[:, 1:]] - q64[faces[:, :1]]) * 1024
    det64 = det64[:, 0, 0] * det64[:, 1, 1] - det64[:, 0, 1] * det64[:, 1, 0]
    assert np.abs(det32 / det64 - 1).max() > 1e-7 and e.dtype == np.float32
    mesh = make_uvmesh(p, faces, q, faces)
    assert mesh.vertices.dtype == mesh.uv.dtype == np.float64
    with scoring_backend(backend):
        r32 = api.score_mesh(mesh)
        r64 = api.score_mesh(make_uvmesh(p64, faces, q64, faces))
    assert r32.scores == r64.scores


def test_float32_glb_scores_like_its_float64_values(tmp_path, rng):
    mesh = wavy_mesh(rng)
    v32 = mesh.vertices.astype(np.float32)
    uv32 = (np.round(mesh.uv * 2**16) / 2**16).astype(np.float32)  # 1 - v exact in float32
    exact32 = mesh.replace(vertices=v32.astype(np.float64), uv=uv32.astype(np.float64))
    path = save_mesh(exact32, tmp_path / "m.glb")
    loaded, rep = api.load_and_score(path, texture_size=(256, 256))
    np.testing.assert_array_equal(loaded.vertices[loaded.faces], exact32.vertices[exact32.faces])
    np.testing.assert_array_equal(loaded.uv[loaded.uv_faces], exact32.uv[exact32.uv_faces])
    want = api.score_mesh(exact32, texture_size=(256, 256))
    for name in ("M_inf", "M_2", "efficiency_inf", "min_isotropy"):
        assert getattr(rep.scores, name) == pytest.approx(getattr(want.scores, name), rel=1e-12)


# --------------------------------------------------------------------------- all degenerate

ALL_DEGENERATE = {
    "zero 3D area": ([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 0], [1, 0], [0, 1]],
                     r"all 1 faces are degenerate \(1 of zero 3D area, 0 of zero UV area\)$"),
    "zero UV area": ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0], [1, 0], [2, 0]],
                     r"\(0 of zero 3D area, 1 of zero UV area\); strict mode counts"),
    "all vertices equal": ([[1, 2, 3]] * 3, [[0, 0], [1, 0], [0, 1]], r"1 of zero 3D area"),
    "all at the origin": ([[0, 0, 0]] * 3, [[0, 0], [1, 0], [0, 1]], r"1 of zero 3D area"),
}  # fmt: skip


@pytest.mark.parametrize("case", ALL_DEGENERATE)
@pytest.mark.parametrize("backend", BACKENDS)
def test_all_degenerate_mesh_is_a_clear_error(tmp_path, capsys, case, backend):
    v, uv, message = ALL_DEGENERATE[case]
    mesh = make_uvmesh(v, [[0, 1, 2]], uv)
    with scoring_backend(backend), pytest.raises(DegenerateMeshError, match=message):
        api.score_mesh(mesh)
    path = save_mesh(mesh, tmp_path / "deg.obj")
    assert main(["score", path, "--json"]) == EXIT_INPUT
    out, err = capsys.readouterr()
    assert json.loads(out)["errors"][0]["code"] == "degenerate_mesh"
    assert len(err.strip().splitlines()) == 1 and "nothing to score" in err


def test_no_faces_and_strict_outcomes(capsys, tmp_path):
    empty = make_uvmesh([[0, 0, 0]], np.zeros((0, 3), int), [[0, 0]])
    with pytest.raises(DegenerateMeshError, match=r"nothing to score: the mesh has no faces"):
        api.score_mesh(empty)
    zero_uv = make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], [[0, 0], [1, 0], [2, 0]])
    rep = api.score_mesh(zero_uv, strict=True)  # undersampled, not unknown: M_inf is infinite
    assert rep.scores.M_inf == np.inf and rep.scores.efficiency_inf == 0.0
    path = save_mesh(zero_uv, tmp_path / "zuv.obj")
    assert main(["score", path, "--strict"]) == EXIT_QUALITY
    out, _ = capsys.readouterr()
    assert "nan" not in out.lower() and "inf" in out


def test_partly_degenerate_domain_shows_no_nan_as_a_number(capsys, tmp_path):
    """A texture whose faces all have zero area, beside a good one: its column reads '-'
    where a figure does not exist; JSON has null, never NaN."""
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]]
    mesh = make_uvmesh(v, [[0, 1, 2], [0, 1, 3]], [[0, 0], [1, 0], [0, 1]], [[0, 1, 2], [0, 1, 2]],
                       face_texture=[0, 1], textures=[Texture("good"), Texture("flat")])
    path = save_mesh(mesh, tmp_path / "two.obj")
    assert main(["score", path]) == 0
    out, _ = capsys.readouterr()
    assert "nan" not in out.lower()
    assert main(["score", path, "--json"]) == 0
    text = capsys.readouterr().out
    assert "NaN" not in text and "Infinity" not in text
    flat = json.loads(text)["results"][0]["textures"][1]
    assert flat["efficiency_inf"] is None and flat["M_inf"] == 0.0


# --------------------------------------------------------------------------- coordinate range


def test_scoring_range_limits_are_inclusive():
    tri = [[0, 1, 2]]
    ok = make_uvmesh([[0, 0, 0], [MAX_COORDINATE, 0, 0], [0, MAX_COORDINATE, 0]], tri,
                     [[0, 0], [MAX_UV_COORDINATE, 0], [0, 1]])  # fmt: skip
    rep = api.score_mesh(ok, coverage_resolution=0)
    assert np.isfinite(rep.scores.M_inf) and rep.scores.efficiency_inf > 0
    small = make_uvmesh([[0, 0, 0], [MIN_SCALE, 0, 0], [0, MIN_SCALE, 0]], tri,
                        [[0, 0], [1, 0], [0, 1]])  # fmt: skip
    assert api.score_mesh(small).scores.efficiency_inf == pytest.approx(0.5)
    with pytest.raises(InvalidMeshError, match=r"vertices\[1\] = \[1\.0000000000000001e\+60"):
        api.score_mesh(ok.replace(vertices=ok.vertices * (1 + 2**-52)))
    with pytest.raises(InvalidMeshError, match=r"expected coordinates of magnitude 1e-60 or more"):
        api.score_mesh(small.replace(vertices=small.vertices * 0.5))
    with pytest.raises(InvalidMeshError, match=r"uv\[1\] = \[2000000000000\.0, 0\.0\]"):
        api.score_mesh(ok.replace(uv=ok.uv * 2))


def test_rotation_and_translation_far_from_origin_keep_gamma(rng):
    """Rigid motions within the coordinate range change Γ only by rounding."""
    mesh = wavy_mesh(rng)
    ref = face_metrics(mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, (256, 256))
    r = random_rotation(rng)
    moved = mesh.vertices @ r.T + [1e3, -2e3, 5e2]
    m = face_metrics(moved, mesh.faces, mesh.uv, mesh.uv_faces, (256, 256))
    np.testing.assert_allclose(m.gamma, ref.gamma, rtol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_uv_triangle_too_small_for_float64_counts_as_zero_uv_area(backend):
    """UV edges of 1e-283 texels under a unit 3D triangle: the stretch (1e283) cannot be
    squared in float64, so the face is degenerate in UV (Γ = ∞), without a warning."""
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0]] * 2
    uv = [[0, 0], [1.5e-283, 0], [0, 1.5e-283], [0, 0], [1e-60, 0], [0, 1e-60]]
    f = [[0, 1, 2], [3, 4, 5]]
    m = face_metrics(v, f, uv, f, backend=backend)
    assert m.degenerate_uv_mask.tolist() == [True, False]
    assert m.gamma[0] == np.inf and m.gamma[1] == pytest.approx(1e60)
