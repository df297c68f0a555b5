"""The compiled kernel against the numpy reference implementation."""

import numpy as np
import pytest

from sampeff.stretch import face_metrics

FIELDS = ("a", "b", "c", "tau", "lambda1", "lambda2", "isotropy", "gamma", "area_3d", "uv_area",
          "degenerate_uv_mask", "degenerate_3d_mask")


def _random_mesh(rng, n=3000):
    v = rng.normal(size=(n, 3))
    uv = rng.random((n, 2))
    f = rng.integers(0, n, size=(2 * n, 3))
    ft = rng.integers(0, n, size=(2 * n, 3))
    # degenerate cases: repeated corners in 3D, in UV, in both; collinear UVs
    f[:5, 1] = f[:5, 0]
    ft[5:10, 2] = ft[5:10, 0]
    f[10:12, 2] = f[10:12, 0]
    ft[10:12, 1] = ft[10:12, 0]
    return v, f, uv, ft


@pytest.mark.parametrize("lattice", [None, "hex"])
def test_compiled_kernel_matches_numpy(rng, lattice):
    v, f, uv, ft = _random_mesh(rng)
    sizes = rng.integers(1, 2048, size=(len(f), 2)).astype(float)
    ref = face_metrics(v, f, uv, ft, sizes, lattice, backend="numpy")
    fast = face_metrics(v, f, uv, ft, sizes, lattice, backend="compiled")
    assert ref.degenerate_uv_mask[5:10].all() and ref.degenerate_3d_mask[:5].all()
    for name in FIELDS:
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=1e-12,
                                   atol=0, equal_nan=True, err_msg=name)
    assert fast.sample_area == ref.sample_area and fast.bound_factor == ref.bound_factor


def test_compiled_kernel_on_extreme_shear():
    uv = np.array([[0.0, 0], [1, 0], [1e12, 1]])
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    ref = face_metrics(v, [[0, 1, 2]], uv, [[0, 1, 2]], backend="numpy")
    fast = face_metrics(v, [[0, 1, 2]], uv, [[0, 1, 2]], backend="compiled")
    np.testing.assert_allclose(fast.gamma, ref.gamma, rtol=1e-12)
    np.testing.assert_allclose(fast.tau, ref.tau, rtol=1e-12)


def test_unknown_backend_is_rejected():
    with pytest.raises(ValueError, match="backend: expected"):
        face_metrics([[0.0, 0, 0]] * 3, [[0, 1, 2]], [[0.0, 0]] * 3, [[0, 1, 2]], backend="gpu")
