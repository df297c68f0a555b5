"""Benchmark meshes and timings (``sampeff bench``): placeholder, filled below."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["seamed_mesh_arrays"]


def seamed_mesh_arrays(n_triangles, seed=0):
    """A wavy height field cut into square UV charts, about ``n_triangles`` triangles.

    Parameters
    ----------
    n_triangles : int
        Target triangle count (the result has ``2 (k b)²`` triangles for
        ``k × k`` charts of ``b × b`` quads, the nearest such count).
    seed : int
        Seed of the small 3D jitter and the chart placements.

    Returns
    -------
    vertices : (n_vertices, 3) float64 array
    faces : (n_faces, 3) int64 array
    uv : (n_uv, 2) float64 array
    uv_faces : (n_faces, 3) int64 array

    Notes
    -----
    Every chart is a block of the grid with its own UV corners (so ``uv``
    is indexed apart from ``vertices``, and corners on chart borders are
    seams), rotated by its own angle in its cell of the atlas (so Γ < λ1 on
    most faces), scaled unequally along its two axes, and every third chart
    is mirrored.  Faces are stored chart by chart, row by row inside each
    chart, as exporters write them: neighbouring faces are near in memory.

    Examples
    --------
    >>> v, f, uv, ft = seamed_mesh_arrays(1000)
    >>> len(f), len(v) < len(uv), bool((f != ft).any())
    (968, True, True)
    """
    rng = np.random.default_rng(seed)
    side = max(2.0, math.sqrt(n_triangles / 2.0))
    k = int(min(24, max(2, round(side / 40))))  # charts per side
    b = max(2, round(side / k))  # quads per chart side
    n = k * b
    # 3D: a smooth wavy sheet with a jitter of a tenth of a cell
    xs = np.linspace(0.0, 1.0, n + 1)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    z = 0.15 * np.sin(3.0 * np.pi * gx) * np.cos(2.0 * np.pi * gy) + 0.3 * gx * gy
    z = z + rng.random(z.shape) * (0.1 / n)
    vertices = np.stack([gx.ravel(), gy.ravel(), z.ravel()], axis=1)

    # quads chart by chart, row-major inside each chart
    chart = np.repeat(np.arange(k * k), b * b)
    li = np.tile(np.repeat(np.arange(b), b), k * k)
    lj = np.tile(np.arange(b), k * k * b)
    gi = (chart // k) * b + li
    gj = (chart % k) * b + lj

    def vid(di, dj):
        return (gi + di) * (n + 1) + (gj + dj)

    def tid(di, dj):
        return chart * (b + 1) ** 2 + (li + di) * (b + 1) + (lj + dj)

    quad_v = [vid(0, 0), vid(1, 0), vid(1, 1), vid(0, 1)]
    quad_t = [tid(0, 0), tid(1, 0), tid(1, 1), tid(0, 1)]
    faces = np.empty((2 * chart.size, 3), dtype=np.int64)
    uv_faces = np.empty_like(faces)
    for out, q in ((faces, quad_v), (uv_faces, quad_t)):
        out[0::2] = np.stack([q[0], q[1], q[2]], axis=1)
        out[1::2] = np.stack([q[0], q[2], q[3]], axis=1)

    # UVs: each chart's (b+1)² grid, centred, mirrored (every third), scaled, rotated
    c = np.arange(k * k)
    theta = rng.uniform(0.0, 0.5 * np.pi, k * k)
    sx = rng.uniform(0.75, 1.0, k * k)
    sy = rng.uniform(0.75, 1.0, k * k)
    mirror = np.where(c % 3 == 2, -1.0, 1.0)
    fit = 0.95 / (np.abs(np.cos(theta)) + np.abs(np.sin(theta))) / k
    cu = ((c // k) + 0.5) / k
    cv = ((c % k) + 0.5) / k
    ti = np.repeat(np.arange(b + 1), b + 1) / b - 0.5
    tj = np.tile(np.arange(b + 1), b + 1) / b - 0.5
    pu = ti[None, :] * (sx * mirror * fit)[:, None]
    pv = tj[None, :] * (sy * fit)[:, None]
    cos, sin = np.cos(theta)[:, None], np.sin(theta)[:, None]
    u = cu[:, None] + cos * pu - sin * pv
    v = cv[:, None] + sin * pu + cos * pv
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    return vertices, faces, uv, uv_faces
