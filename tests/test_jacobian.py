import numpy as np
import igl

from sampeff.jacobian import face_jacobians, face_texel_scale, triangle_areas, uv_signed_area


def test_jacobian_reproduces_the_3d_edges(rng):
    v = rng.normal(size=(30, 3))
    uv = rng.random((30, 2))
    f = rng.choice(30, size=(50, 3), replace=True)
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    fj = face_jacobians(v, f, uv, f, (64, 32))
    e3 = v[f[:, 1:]] - v[f[:, :1]]  # (n, 2, 3)
    e2 = (uv[f[:, 1:]] - uv[f[:, :1]]) * [64, 32]  # (n, 2, 2)
    np.testing.assert_allclose(np.einsum("nij,nkj->nki", fj.jacobian, e2), e3, atol=1e-9)


def test_areas_match_libigl(rng):
    v = rng.normal(size=(40, 3))
    f = np.array([rng.permutation(40)[:3] for _ in range(60)])
    uv = rng.random((40, 2))
    np.testing.assert_allclose(triangle_areas(v, f), 0.5 * igl.doublearea(v, f), rtol=1e-12)
    fj = face_jacobians(v, f, uv, f)
    np.testing.assert_allclose(fj.uv_area, 0.5 * igl.doublearea(uv, f), rtol=1e-12)  # signed in 2D
    # signed: libigl's flipped_triangles lists the clockwise ones
    flipped = np.asarray(igl.flipped_triangles(uv, f)).ravel()
    np.testing.assert_array_equal(np.sort(np.flatnonzero(fj.uv_area < 0)), np.sort(flipped))


def test_degenerate_masks():
    v = [[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]]
    uv = [[0.0, 0], [1, 0], [2, 0], [0, 1]]
    # face 0: collinear in UV and 3D; face 1: valid; face 2: UV collinear only
    uv2 = [[0.0, 0], [1, 0], [0, 1], [2, 0]]
    fj = face_jacobians(v, [[0, 1, 2], [0, 1, 3], [0, 1, 3]], np.r_[uv, uv2],
                        [[0, 1, 2], [0, 1, 3], [4, 5, 7]])
    assert fj.degenerate_3d_mask.tolist() == [True, False, False]
    assert fj.degenerate_uv_mask.tolist() == [True, False, True]
    assert np.isnan(fj.jacobian[2]).all() and np.isfinite(fj.jacobian[1]).all()


def test_texel_scale_and_signed_area():
    assert face_texel_scale(3, (8, 4)).shape == (3, 2)
    per_face = np.array([[8, 4], [2, 2]])
    np.testing.assert_array_equal(face_texel_scale(2, per_face), per_face)
    a = uv_signed_area([[0.0, 0], [1, 0], [0, 1]], [[0, 1, 2], [0, 1, 2]], per_face)
    np.testing.assert_allclose(a, [16.0, 2.0])


def test_texel_scale_rejects_wrong_shape():
    import pytest

    with pytest.raises(ValueError, match="texture_size: expected"):
        face_texel_scale(3, np.ones((2, 2)))
