import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import sampeff
from conftest import random_rotation
from sampeff.lattice import HEX
from sampeff.stretch import face_metrics, metric_tensor, singular_values, spectral_stretch


def brute_gamma(jac, reach=40):
    ss, st_ = jac[:, 0], jac[:, 1]
    best = min(
        np.linalg.norm(n * ss + m * st_)
        for n, m in itertools.product(range(-reach, reach + 1), repeat=2)
        if n or m
    )
    return np.linalg.norm(np.cross(ss, st_)) / best


def right_triangle(jac):
    """A single face whose Jacobian (texel -> 3D) is ``jac`` on a 1x1 texture."""
    uv = np.array([[0.0, 0], [1, 0], [0, 1]])
    v = uv @ np.asarray(jac).T
    return v, np.array([[0, 1, 2]]), uv


def test_pure_stretch_gamma_equals_lambda1():
    for s in (1.0, 2.5, 40.0):
        m = face_metrics(*right_triangle(np.diag([s, 1.0, 0])[:, :2]), [[0, 1, 2]])
        assert m.gamma[0] == pytest.approx(s) and m.lambda1[0] == pytest.approx(s)
        assert m.lambda2[0] == pytest.approx(1.0) and m.isotropy[0] == pytest.approx(1 / s)


def test_rotated_anisotropic_chart_gamma_below_lambda1_and_brute_force():
    c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)
    rot = np.array([[c, -s], [s, c]])
    for stretch in (1.5, 3.0, 10.0):
        jac = np.vstack([np.diag([stretch, 1.0]) @ rot.T, [0, 0]])
        g = spectral_stretch(jac[None])[0]
        lam1 = singular_values(jac[None])[0, 0]
        assert lam1 == pytest.approx(stretch)
        assert g < lam1 * (1 - 1e-3)
        assert g == pytest.approx(brute_gamma(jac), rel=1e-12)


def test_gamma_matches_brute_force_on_random_triangles(rng):
    for _ in range(60):
        jac = rng.normal(size=(3, 2))
        assert spectral_stretch(jac[None])[0] == pytest.approx(brute_gamma(jac, 15), rel=1e-10)


def test_hexagonal_map_reaches_two_over_root_three():
    # the texel grid mapped onto an equilateral lattice (rect sampling) ...
    jac = np.vstack([HEX, [0, 0]])
    m = face_metrics(*right_triangle(jac), [[0, 1, 2]])
    eff = m.area_3d[0] / (abs(m.uv_area[0]) * m.gamma[0] ** 2)
    assert eff == pytest.approx(2 / math.sqrt(3), rel=1e-12)
    # ... and hexagonal sampling of an isometric map
    m = face_metrics(*right_triangle(np.eye(3)[:, :2]), [[0, 1, 2]], lattice="hex")
    eff = m.area_3d[0] / (abs(m.uv_area[0]) / m.sample_area * m.gamma[0] ** 2)
    assert eff == pytest.approx(2 / math.sqrt(3), rel=1e-12)
    assert m.gamma[0] <= m.gamma_bound[0] * (1 + 1e-12)


def test_degenerate_faces_follow_the_policy():
    v = [[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]]
    uv = [[0.0, 0], [1, 0], [0, 1], [2, 0]]
    m = face_metrics(v, [[0, 1, 2], [0, 1, 2], [0, 1, 3]], uv, [[0, 1, 2], [0, 1, 3], [0, 1, 2]])
    # face 1: zero UV area, real 3D area -> infinitely stretched
    assert m.degenerate_uv_mask.tolist() == [False, True, False]
    assert np.isinf(m.gamma[1]) and np.isinf(m.lambda1[1]) and np.isnan(m.isotropy[1])
    # face 2: zero 3D area -> no stretch at all
    assert m.degenerate_3d_mask.tolist() == [False, False, True]
    assert m.gamma[2] == 0 and m.lambda1[2] == 0 and np.isnan(m.isotropy[2])


def test_metric_tensor_entries():
    a, b, c = metric_tensor(np.array([[[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]]))
    assert (a[0], b[0], c[0]) == (35.0, 44.0, 56.0)


def test_rigid_motion_and_face_order_invariance(rng):
    v = rng.normal(size=(20, 3))
    uv = rng.random((20, 2))
    f = np.array([rng.permutation(20)[:3] for _ in range(30)])
    m0 = face_metrics(v, f, uv, f, (128, 64))
    rot = random_rotation(rng)
    m1 = face_metrics(v @ rot.T + [3.0, -2.0, 7.0], f, uv, f, (128, 64))
    np.testing.assert_allclose(m1.gamma, m0.gamma, rtol=1e-9)
    np.testing.assert_allclose(m1.lambda1, m0.lambda1, rtol=1e-9)
    perm = rng.permutation(len(f))
    m2 = face_metrics(v, f[perm], uv, f[perm], (128, 64))
    np.testing.assert_array_equal(m2.gamma, m0.gamma[perm])
    # whole-texel UV translation keeps the lattice: Γ unchanged
    m3 = face_metrics(v, f, uv + [5 / 128, -3 / 64], f, (128, 64))
    np.testing.assert_allclose(m3.gamma, m0.gamma, rtol=1e-7)


# --- properties -----------------------------------------------------------------

finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
jacobians = arrays(np.float64, (3, 2), elements=finite).filter(
    lambda j: np.linalg.norm(np.cross(j[:, 0], j[:, 1])) > 1e-3 * (1 + np.abs(j).max() ** 2)
)
unimodular = st.sampled_from(
    [np.array(m) for m in ([[1, 1], [0, 1]], [[0, 1], [-1, 0]], [[2, 1], [1, 1]], [[1, -3], [0, 1]],
                            [[5, 2], [2, 1]], [[-1, 0], [0, 1]])]
)


@settings(max_examples=200, deadline=None)
@given(jacobians)
def test_gamma_never_exceeds_lambda1(jac):
    m = face_metrics(*right_triangle(jac), [[0, 1, 2]])
    assert m.gamma[0] <= m.lambda1[0] * (1 + 1e-12)
    assert 0.0 <= m.isotropy[0] <= 1.0


@settings(max_examples=100, deadline=None)
@given(st.floats(0.01, 100), st.floats(0.01, 100))
def test_orthogonal_axis_aligned_gamma_equals_lambda1(sx, sy):
    m = face_metrics(*right_triangle(np.diag([sx, sy, 1.0])[:, :2]), [[0, 1, 2]])
    assert m.gamma[0] == pytest.approx(max(sx, sy), rel=1e-12)
    assert m.lambda1[0] == pytest.approx(max(sx, sy), rel=1e-12)


@settings(max_examples=150, deadline=None)
@given(jacobians, unimodular)
def test_gamma_invariant_under_unimodular_change_of_texel_basis(jac, u):
    g0 = spectral_stretch(jac[None])[0]
    g1 = spectral_stretch((jac @ u)[None])[0]
    assert g1 == pytest.approx(g0, rel=1e-9)


@settings(max_examples=100, deadline=None)
@given(jacobians, st.integers(0, 2**32 - 1))
def test_gamma_invariant_under_3d_rotation(jac, seed):
    rot = random_rotation(np.random.default_rng(seed))
    assert spectral_stretch((rot @ jac)[None])[0] == pytest.approx(
        spectral_stretch(jac[None])[0], rel=1e-9
    )


V = [[0.0, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 0]]
F = [[0, 1, 2], [1, 3, 2]]
UV = [[0.0, 0], [1, 0], [0, 1], [1, 1]]


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
@pytest.mark.parametrize(
    "change, words",
    [
        ({"faces": [[0, 1, -1], [1, 3, 2]]}, "faces[0] = [0, 1, -1] is out of range"),
        ({"faces": [[0, 1, 9], [1, 3, 2]]}, "faces[0] = [0, 1, 9] is out of range"),
        ({"faces": [[0, 1, 2, 3], [1, 3, 2, 0]]}, "faces: expected an integer array of shape"),
        ({"faces": np.ones((2, 3), dtype=bool)}, "faces: expected an integer array"),
        ({"uv_faces": [[0, 1, 2]]}, "uv_faces: expected 2 rows"),
        ({"vertices": [[0.0, 0], [2, 0], [0, 1], [1, 1]]}, "vertices: expected a numeric array"),
        ({"vertices": [[0.0, 0, 0], [2, 0, 0], [0, float("nan"), 0], [1, 1, 0]]},
         "vertices[2] = [0.0, nan, 0.0] is not finite"),
        ({"uv": [[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]}, "uv: expected a numeric array"),
        ({"texture_size": (-512, 256)}, "texture_size: expected positive finite sizes"),
        ({"texture_size": (float("nan"), 256)}, "texture_size: expected positive finite"),
        ({"texture_size": 512}, "texture_size: expected (W, H)"),
        ({"texture_size": [[4, 4]] * 3}, "texture_size: expected (W, H)"),
    ],
)  # fmt: skip
def test_public_array_functions_validate_their_input(change, words, backend):
    """face_metrics and max_gamma refuse what make_uvmesh refuses, naming the array and row,
    on both backends (the compiled one read past short rows; the numpy one wrapped -1)."""
    from sampeff.errors import InvalidMeshError
    from sampeff.stretch import max_gamma

    args = {"vertices": V, "faces": F, "uv": UV, "uv_faces": F, "texture_size": (4, 4)} | change
    with pytest.raises(InvalidMeshError) as err:
        face_metrics(**args, backend=backend)
    assert words in str(err.value)
    if "texture_size" not in change or np.ndim(change["texture_size"]) < 2:
        with pytest.raises(InvalidMeshError) as err:
            max_gamma(**args, backend=backend)
        assert words in str(err.value)


def test_public_array_functions_take_any_equivalent_layout():
    """Lists, big-endian, Fortran-ordered, unsigned and read-only arrays: the same numbers."""
    from sampeff.stretch import max_gamma

    want = face_metrics(V, F, UV, F, (4, 4)).gamma
    v = np.asfortranarray(np.array(V, dtype=">f8"))
    f = np.array(F, dtype=">u4")
    v.flags.writeable = False
    for backend in ("numpy", "compiled"):
        got = face_metrics(v, f, np.array(UV, dtype=np.float32), f, (4, 4), backend=backend)
        np.testing.assert_array_equal(got.gamma, want)
        assert max_gamma(v, f, UV, f, (4, 4), backend=backend).gamma == want.max()
    with pytest.raises(sampeff.InvalidMeshError, match="face_texture\\[1\\] = -1 is out of range"):
        max_gamma(V, F, UV, F, [(4, 4)], face_texture=[0, -1])
    with pytest.raises(sampeff.InvalidMeshError, match="face_mask: expected a bool array"):
        max_gamma(V, F, UV, F, (4, 4), face_mask=[1, 0])
