"""Small generated meshes for the unwrapping tests, and test-only methods for the workers.

Every shape is a ``(vertices, faces)`` pair with consistent outward winding;
the crash helpers are module-level so that a spawned worker can import them.
"""

import os
import signal
import time

import numpy as np


def _grid_faces(rows, cols, *, wrap=False):
    """Two triangles per cell of a (rows+1) x (cols or cols+1) vertex grid."""
    width = cols if wrap else cols + 1
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = r * width + c
    b = r * width + (c + 1) % width
    d = (r + 1) * width + c
    e = (r + 1) * width + (c + 1) % width
    return np.concatenate(
        [np.stack([a, b, e], -1).reshape(-1, 3), np.stack([a, e, d], -1).reshape(-1, 3)]
    )


def torus(n_major=40, n_minor=16, r_major=1.0, r_minor=0.35):
    """A closed genus-1 torus: 2 * n_major * n_minor faces."""
    u, v = np.meshgrid(
        np.arange(n_major) * 2 * np.pi / n_major, np.arange(n_minor) * 2 * np.pi / n_minor,
        indexing="ij",
    )  # fmt: skip
    ring = r_major + r_minor * np.cos(v)
    xyz = np.stack([ring * np.cos(u), ring * np.sin(u), r_minor * np.sin(v)], -1).reshape(-1, 3)
    # rows around the major circle (wrapping), columns around the minor one (wrapping)
    faces = _grid_faces(n_major, n_minor, wrap=True) % (n_major * n_minor)
    return xyz, faces[:, ::-1].copy()  # outward


def sphere(n_lat=16, n_lon=32):
    """A closed genus-0 latitude-longitude sphere with pole vertices."""
    theta = np.arange(1, n_lat) * np.pi / n_lat
    phi = np.arange(n_lon) * 2 * np.pi / n_lon
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    xyz = np.concatenate([[[0.0, 0.0, 1.0]], ring, [[0.0, 0.0, -1.0]]])
    body = _grid_faces(n_lat - 2, n_lon, wrap=True)[:, ::-1] + 1  # outward
    j = np.arange(n_lon)
    top = np.stack([np.zeros(n_lon, int), 1 + j, 1 + (j + 1) % n_lon], -1)
    last = 1 + (n_lat - 2) * n_lon
    bottom = np.stack([np.full(n_lon, len(xyz) - 1), last + (j + 1) % n_lon, last + j], -1)
    return xyz, np.concatenate([top, body, bottom])


def capped_cylinder(n_around=32, n_height=8, radius=0.5, height=2.0):
    """A closed genus-0 cylinder: a tube with a fan cap at each end."""
    phi = np.arange(n_around) * 2 * np.pi / n_around
    z = np.linspace(0.0, height, n_height + 1)
    zz, pp = np.meshgrid(z, phi, indexing="ij")
    side = np.stack([radius * np.cos(pp), radius * np.sin(pp), zz], -1).reshape(-1, 3)
    xyz = np.concatenate([side, [[0.0, 0.0, 0.0]], [[0.0, 0.0, height]]])
    tube = _grid_faces(n_height, n_around, wrap=True)
    j = np.arange(n_around)
    bottom_c, top_c = len(side), len(side) + 1
    bottom = np.stack([np.full(n_around, bottom_c), (j + 1) % n_around, j], -1)
    first_top = n_height * n_around
    top = np.stack([np.full(n_around, top_c), first_top + j, first_top + (j + 1) % n_around], -1)
    return xyz, np.concatenate([tube, bottom, top])


def developable_strip(n_long=40, n_wide=8, bend=2.0, length=1.0, width=0.5):
    """An open strip rolled on a cylinder of radius ``length / bend``: developable, a disk.

    Its isometric unrolling is the ``length x width`` rectangle.
    """
    s, w = np.meshgrid(np.linspace(0, length, n_long + 1), np.linspace(0, width, n_wide + 1))
    r = length / bend
    xyz = np.stack([r * np.sin(s / r), r * (1 - np.cos(s / r)), w], -1).reshape(-1, 3)
    return xyz, _grid_faces(n_wide, n_long)


SHAPES = {
    "torus": torus,
    "sphere": sphere,
    "capped_cylinder": capped_cylinder,
    "developable_strip": developable_strip,
}


def with_planar_uv(vertices, faces):
    """A UVMesh of the shape with a planar (xy) projection as UVs: loaders need some UVs."""
    from sampeff.mesh import make_uvmesh

    xy = vertices[:, :2]
    uv = (xy - xy.min(axis=0)) / np.ptp(xy, axis=0).max()
    return make_uvmesh(vertices, faces, uv)


# test-only "methods" for the worker processes ---------------------------------


def crash_segfault(mesh, **options):
    """Die the way a native library does."""
    os.kill(os.getpid(), signal.SIGSEGV)


def crash_exit(mesh, **options):
    """Leave without a word (os._exit skips every handler)."""
    os._exit(3)


def fail_raise(mesh, **options):
    raise ValueError("the test method refuses this mesh")


def hang(mesh, **options):
    time.sleep(120)


def stretched_square(mesh, **options):
    """A layout of its own, ignoring ``mesh``: the unit square with ``u = x, v = y / 4`` in a
    64x64 texture (a uniform 4:1 chart; M_inf = 64² · (4/64)² = 16)."""
    from sampeff.mesh import Texture, make_uvmesh

    v = [[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    uv = [[0.0, 0], [1, 0], [1, 0.25], [0, 0.25]]
    return make_uvmesh(v, [[0, 1, 2], [0, 2, 3]], uv, textures=(Texture("t", size=(64, 64)),))
