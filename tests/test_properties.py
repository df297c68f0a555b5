"""Properties of the per-face quantities through whole meshes, on both backends.

``tests/test_stretch.py`` checks them on single Jacobians; here hypothesis draws
triangle soups (3D and UV corners) and the quantities come out of
``face_metrics(..., backend="numpy" | "compiled")`` and ``api.score_mesh``, the
way a file's faces do.
"""

import contextlib

import numpy as np
import pytest
from conftest import random_rotation
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sampeff import _backend, api
from sampeff.errors import SampeffError
from sampeff.mesh import make_uvmesh
from sampeff.stretch import face_metrics

BACKENDS = ("numpy", "compiled")
SETTINGS = settings(max_examples=60, deadline=None)

coordinate = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
texcoord = st.floats(0, 1, allow_nan=False, allow_infinity=False)


@st.composite
def soups(draw, max_faces=8):
    """``(vertices, faces, uv, uv_faces)`` of 1..max_faces separate triangles."""
    k = draw(st.integers(1, max_faces))
    p = draw(arrays(np.float64, (3 * k, 3), elements=coordinate))
    q = draw(arrays(np.float64, (3 * k, 2), elements=texcoord))
    faces = np.arange(3 * k).reshape(-1, 3)
    return p, faces, q, faces


def well_shaped(p, q, faces, size=(1.0, 1.0)):
    """Faces whose 3D and texel triangles are far from slivers (area > 1e-3 longest edge²),
    with edges above 1e-4 of the coordinates' magnitude (an edge of 6e-8 between corners
    near 3 keeps only 8 digits of its length, whatever the kernel does)."""

    def ok(points):
        e1 = points[faces[:, 1]] - points[faces[:, 0]]
        e2 = points[faces[:, 2]] - points[faces[:, 0]]
        if points.shape[1] == 2:
            cross = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        else:
            cross = np.linalg.norm(np.cross(e1, e2), axis=1)
        e3 = e2 - e1
        longest = np.max([np.einsum("ij,ij->i", e, e) for e in (e1, e2, e3)], axis=0)
        scale = float(np.abs(points).max()) if points.size else 0.0
        return (cross > 1e-3 * longest) & (longest > (1e-4 * scale) ** 2)

    return ok(p) & ok(q * size)


def unimodular_matrices():
    """Integer 2×2 matrices of determinant ±1: products of small elementary shears."""
    shear = st.integers(-4, 4)
    step = st.sampled_from(["upper", "lower", "swap", "flip"])

    def build(steps):
        m = np.eye(2, dtype=np.int64)
        for kind, k in steps:
            e = {"upper": [[1, k], [0, 1]], "lower": [[1, 0], [k, 1]], "swap": [[0, 1], [1, 0]],
                 "flip": [[-1, 0], [0, 1]]}[kind]  # fmt: skip
            m = m @ np.array(e)
        return m

    return st.lists(st.tuples(step, shear), min_size=1, max_size=4).map(build)


@contextlib.contextmanager
def scoring_backend(name):
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(_backend, "COMPILED_MIN_FACES", 0 if name == "compiled" else 1 << 62)
        yield


@SETTINGS
@given(soups(), st.sampled_from([(1, 1), (512, 256), (4096, 4096)]))
def test_backends_agree_face_by_face(soup, size):
    v, f, uv, ft = soup
    a = face_metrics(v, f, uv, ft, size, backend="numpy")
    b = face_metrics(v, f, uv, ft, size, backend="compiled")
    np.testing.assert_array_equal(a.degenerate_uv_mask, b.degenerate_uv_mask)
    np.testing.assert_array_equal(a.degenerate_3d_mask, b.degenerate_3d_mask)
    for name in ("gamma", "lambda1", "lambda2", "tau", "isotropy", "area_3d", "uv_area"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-9, err_msg=name)


@SETTINGS
@given(soups(), st.sampled_from(BACKENDS), st.sampled_from(["rect", "hex"]))
def test_gamma_at_most_its_bound_and_isotropy_in_unit_interval(soup, backend, lattice):
    m = face_metrics(*soup, (256, 256), lattice, backend=backend)
    ok = ~(m.degenerate_uv_mask | m.degenerate_3d_mask)
    assert (m.gamma[ok] >= 0).all() and (m.gamma[ok] <= m.gamma_bound[ok] * (1 + 1e-12)).all()
    assert (m.lambda2[ok] <= m.lambda1[ok]).all()
    assert ((m.isotropy[ok] >= 0) & (m.isotropy[ok] <= 1)).all()
    assert np.isnan(m.isotropy[~ok]).all()
    assert (m.gamma[m.degenerate_uv_mask] == np.inf).all()
    assert (m.gamma[m.degenerate_3d_mask] == 0).all()


@SETTINGS
@given(arrays(np.float64, (6, 2), elements=texcoord), st.floats(0.01, 100), st.floats(0.01, 100),
       st.integers(0, 2**32 - 1), st.sampled_from(BACKENDS))  # fmt: skip
def test_gamma_equals_lambda1_for_orthogonal_axis_aligned_jacobians(q, s1, s2, seed, backend):
    """3D corners J·q with J = R[:, :2]·diag(s1, s2): S_s ⟂ S_t, so Γ = λ1 = max(s1, s2)."""
    rot = random_rotation(np.random.default_rng(seed))
    jac = rot[:, :2] * [s1, s2]
    faces = np.arange(6).reshape(-1, 3)
    p = q @ jac.T + rot[:, 2] * 3.0
    m = face_metrics(p, faces, q, faces, backend=backend)
    ok = well_shaped(p, q, faces)
    np.testing.assert_allclose(m.gamma[ok], max(s1, s2), rtol=1e-9)
    np.testing.assert_allclose(m.lambda1[ok], max(s1, s2), rtol=1e-9)


@SETTINGS
@given(soups(), unimodular_matrices(), st.sampled_from(BACKENDS))
def test_gamma_invariant_under_unimodular_change_of_texel_basis(soup, u, backend):
    """UVs moved by an integer unimodular map of texel space: the texel lattice maps onto
    itself, so every face's lattice on the surface, hence Γ, is the same (λ1 is not)."""
    v, f, uv, ft = soup
    size = np.array([64.0, 32.0])
    moved = (uv * size) @ u.T / size
    a = face_metrics(v, f, uv, ft, size, backend=backend)
    b = face_metrics(v, f, moved, ft, size, backend=backend)
    ok = well_shaped(v, uv, f, size) & well_shaped(v, moved, f, size)
    np.testing.assert_allclose(b.gamma[ok], a.gamma[ok], rtol=1e-9)
    np.testing.assert_allclose(b.tau[ok], a.tau[ok], rtol=1e-9)


@SETTINGS
@given(soups(), st.integers(0, 2**32 - 1), st.sampled_from(BACKENDS))
def test_face_quantities_invariant_under_3d_rigid_motion(soup, seed, backend):
    v, f, uv, ft = soup
    rng = np.random.default_rng(seed)
    moved = v @ random_rotation(rng).T + rng.normal(size=3) * 10
    a = face_metrics(v, f, uv, ft, (128, 128), backend=backend)
    b = face_metrics(moved, f, uv, ft, (128, 128), backend=backend)
    ok = well_shaped(v, uv, f) & well_shaped(moved, uv, f)
    for name in ("gamma", "lambda1", "lambda2", "isotropy", "area_3d"):
        np.testing.assert_allclose(getattr(b, name)[ok], getattr(a, name)[ok], rtol=1e-8,
                                   err_msg=name)  # fmt: skip


@settings(max_examples=30, deadline=None)
@given(soups(), st.integers(1, 2048), st.integers(1, 2048), st.integers(2, 8),
       st.sampled_from(BACKENDS))  # fmt: skip
def test_requirements_invariant_under_uniform_texture_resize(soup, w, h, c, backend):
    v, f, uv, ft = soup
    if not well_shaped(v, uv, f).all():  # slivers amplify the rounding of u·W: 1e-9 is too tight
        return
    mesh = make_uvmesh(v, f, uv, ft)
    with scoring_backend(backend):
        try:
            a = api.score_mesh(mesh, texture_size=(w, h))
        except SampeffError:  # nothing to score, or out of the range scoring takes
            return
        b = api.score_mesh(mesh, texture_size=(c * w, c * h))
    for name in ("M_inf", "M_2", "M_p99", "M_inf_bound", "M_2_bound", "efficiency_inf",
                 "efficiency_2", "min_isotropy", "sander_L2"):  # fmt: skip
        assert getattr(b.scores, name) == pytest.approx(getattr(a.scores, name), rel=1e-9,
                                                        nan_ok=True), name  # fmt: skip
    assert b.scores.density_min == pytest.approx(c * a.scores.density_min, rel=1e-9, nan_ok=True)
