"""Hand-built meshes with exact answers, shared by the tests."""

import numpy as np
import pytest

from sampeff.io import _obj
from sampeff.mesh import make_uvmesh


def grid_mesh(nx=4, ny=4, *, size=(1.0, 1.0), uv_fn=None, xyz_fn=None):
    """A regular grid of 2·nx·ny triangles over the unit square in UV.

    ``xyz_fn(u, v) -> (n, 3)`` maps UV to 3D (default: the plane z = 0 scaled by ``size``).
    """
    u, v = np.meshgrid(np.linspace(0, 1, nx + 1), np.linspace(0, 1, ny + 1))
    u, v = u.ravel(), v.ravel()
    uv = np.c_[u, v] if uv_fn is None else uv_fn(u, v)
    xyz = np.c_[u * size[0], v * size[1], np.zeros_like(u)] if xyz_fn is None else xyz_fn(u, v)
    i = (np.arange(ny)[:, None] * (nx + 1) + np.arange(nx)[None, :]).ravel()
    faces = np.r_[np.c_[i, i + 1, i + nx + 2], np.c_[i, i + nx + 2, i + nx + 1]]
    return make_uvmesh(xyz, faces, uv)


@pytest.fixture
def unit_square():
    """Two triangles: the unit square, isometric to its UV square."""
    v = [[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    f = [[0, 1, 2], [0, 2, 3]]
    return make_uvmesh(v, f, [[0.0, 0], [1, 0], [1, 1], [0, 1]], f)


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


@pytest.fixture(params=["numpy", "numba"])
def obj_engine(request, monkeypatch):
    """Run an OBJ test with the vectorized numpy parser and with the compiled one."""
    monkeypatch.setattr(_obj, "_NUMBA_MIN_BYTES", 1 << 62 if request.param == "numpy" else 0)
    return request.param
