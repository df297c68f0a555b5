"""Per-face Jacobians of the piecewise-linear map from texel space to the surface.

Texture coordinates are converted to texel units first (``s = u·W``,
``t = v·H``), so the Jacobian's columns ``S_s``, ``S_t`` are the surface step per
texel step and every derived quantity is in world units per texel.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = [
    "FACE_CLASSES",
    "FaceJacobians",
    "face_classes",
    "face_jacobians",
    "face_texel_scale",
    "triangle_areas",
    "uv_signed_area",
    "DEGENERATE_RTOL",
    "COORDINATE_NOISE",
    "MAX_STRETCH",
]

#: a triangle is degenerate when |e1 × e2| <= DEGENERATE_RTOL · |e1| · |e2|
#: (about 45 ulps: below that, the area is rounding noise of the corner values)
DEGENERATE_RTOL = 1e-14
#: a UV triangle is also degenerate when an entry of its Jacobian exceeds MAX_STRETCH world
#: units per texel: it is then ~1e-70 of its 3D triangle's size, and squares of the stretch
#: (and areas times them) would overflow float64; like a zero UV area, Γ = ∞
MAX_STRETCH = 1e70
#: a 3D triangle is also degenerate when |e1 × e2| <= COORDINATE_NOISE · R · (|e1| + |e2|),
#: R the largest |coordinate| of its corners: an area that rounding the coordinates to
#: float64 can make or unmake (a sliver between pole vertices that differ by 1e-17).  UV
#: triangles keep the relative test only: a UV sliver is a layout defect to report, and an
#: exactly given UV triangle sheared 1e12 times is still scored exactly
COORDINATE_NOISE = 4 * 2.0**-52


class FaceJacobians(NamedTuple):
    """Per-face Jacobian and the areas it is made of."""

    #: (n_faces, 3, 2) Jacobian, columns S_s and S_t; NaN where the UV triangle is degenerate
    jacobian: np.ndarray
    #: (n_faces,) signed texel-space area (negative = mirrored against the 3D winding)
    uv_area: np.ndarray
    #: (n_faces,) 3D triangle area
    area_3d: np.ndarray
    #: (n_faces,) True where the UV triangle has zero area up to rounding
    degenerate_uv_mask: np.ndarray
    #: (n_faces,) True where the 3D triangle has zero area up to rounding
    degenerate_3d_mask: np.ndarray
    #: (n_faces, 3, 2) 3D edges ``[p1 - p0, p2 - p0]`` (``jacobian = edges @ inverse(uv_edges)``)
    edges: np.ndarray | None = None
    #: (n_faces, 2, 2) texel-space edges ``[q1 - q0, q2 - q0]``, in columns
    uv_edges: np.ndarray | None = None


def face_texel_scale(n_faces, texture_size):
    """Per-face texel scale ``(W, H)`` from one size or a per-face array.

    Parameters
    ----------
    n_faces : int
    texture_size : (2,) or (n_faces, 2) array-like
        ``(W, H)`` in texels.

    Returns
    -------
    scale : (n_faces, 2) float64 array

    Examples
    --------
    >>> face_texel_scale(2, (512, 256)).tolist()
    [[512.0, 256.0], [512.0, 256.0]]
    """
    size = np.asarray(texture_size, dtype=np.float64)
    if size.shape == (2,):
        return np.broadcast_to(size, (n_faces, 2))
    if size.shape != (n_faces, 2):
        raise ValueError(
            f"texture_size: expected (W, H) or an array of shape ({n_faces}, 2), "
            f"got shape {size.shape}"
        )
    return size


def _columns(points, index):
    """Structure-of-arrays gather: corner k of every face, per coordinate."""
    return [[points[index[:, k], d] for d in range(points.shape[1])] for k in range(3)]


def _largest_abs(columns):
    out = np.abs(columns[0])
    for c in columns[1:]:
        np.maximum(out, np.abs(c), out=out)
    return out


def _degeneracy(e1, e2, uv_edges, corners):
    """The degeneracy tests of :func:`face_jacobians`: ``(det, degenerate_uv, |e1 × e2|,
    flat_3d, noise_3d)``, the 3D tests apart (zero area against the edges' product; area
    within rounding noise of the coordinates)."""
    d1s, d1t, d2s, d2t = uv_edges
    det = d1s * d2t - d1t * d2s
    uv_norms = np.sqrt(d1s * d1s + d1t * d1t) * np.sqrt(d2s * d2s + d2t * d2t)
    degenerate_uv = ~(np.abs(det) > DEGENERATE_RTOL * uv_norms)
    cross = np.stack(
        [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]]
    )
    cross_norm = np.sqrt((cross * cross).sum(axis=0))
    n1, n2 = np.sqrt((e1 * e1).sum(axis=0)), np.sqrt((e2 * e2).sum(axis=0))
    flat_3d = ~(cross_norm > DEGENERATE_RTOL * (n1 * n2))
    noise_3d = ~flat_3d & ~(cross_norm > COORDINATE_NOISE * _largest_abs(corners) * (n1 + n2))
    return det, degenerate_uv, cross_norm, flat_3d, noise_3d


#: the class of a face (:func:`face_classes`), by precedence: zero area in 3D comes first
FACE_CLASSES = ("ok", "degenerate_uv", "degenerate_3d", "noise_3d", "degenerate_both")


def face_classes(vertices, faces, uv, uv_faces, texture_size, degenerate_uv_mask,
                 degenerate_3d_mask):  # fmt: skip
    """Name the class of every face, from the masks that scoring used.

    Parameters
    ----------
    vertices, faces, uv, uv_faces, texture_size
        As in :func:`face_jacobians`.
    degenerate_uv_mask, degenerate_3d_mask : (n_faces,) bool arrays
        :class:`sampeff.stretch.FaceMetrics`' masks (zero UV area only where the 3D area
        is positive).

    Returns
    -------
    (n_faces,) str array
        One of :data:`FACE_CLASSES`: ``ok`` (positive 3D and UV area), ``degenerate_uv``
        (zero UV area, or a stretch above :data:`MAX_STRETCH`; Γ = ∞), ``degenerate_3d``
        (zero 3D area: its angle is rounding noise; Γ = 0), ``noise_3d`` (a 3D area that is
        rounding noise of its coordinates; Γ = 0) and ``degenerate_both`` (zero area in 3D
        and in UV; Γ = 0).  The last three are the faces counted as ``degenerate_3d``.  Only
        those are tested again here (which 3D test, and their UV triangle).

    Examples
    --------
    >>> v = [[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]]
    >>> t = [[0.0, 0], [1, 0], [0, 1]]
    >>> f, ft = [[0, 1, 2], [0, 1, 3], [0, 1, 2]], [[0, 1, 2], [0, 1, 2], [0, 1, 1]]
    >>> fj = face_jacobians(v, f, t, ft, (1, 1))
    >>> face_classes(v, f, t, ft, (1, 1), fj.degenerate_uv_mask & ~fj.degenerate_3d_mask,
    ...              fj.degenerate_3d_mask).tolist()
    ['ok', 'degenerate_3d', 'degenerate_uv']
    """
    deg_uv = np.asarray(degenerate_uv_mask, dtype=bool)
    deg_3d = np.asarray(degenerate_3d_mask, dtype=bool)
    out = np.full(len(deg_uv), FACE_CLASSES[0], dtype=f"<U{max(map(len, FACE_CLASSES))}")
    out[deg_uv] = "degenerate_uv"
    ids = np.flatnonzero(deg_3d)
    if ids.size:
        vertices = np.asarray(vertices, dtype=np.float64)
        uv = np.asarray(uv, dtype=np.float64)
        f = np.asarray(faces, dtype=np.int64)[ids]
        ft = np.asarray(uv_faces, dtype=np.int64)[ids]
        scale = face_texel_scale(len(np.asarray(faces)), texture_size)[ids]
        (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = _columns(vertices, f)
        e1 = np.stack([x1 - x0, y1 - y0, z1 - z0])
        e2 = np.stack([x2 - x0, y2 - y0, z2 - z0])
        (s0, t0), (s1, t1), (s2, t2) = _columns(uv, ft)
        uv_edges = ((s1 - s0) * scale[:, 0], (t1 - t0) * scale[:, 1],
                    (s2 - s0) * scale[:, 0], (t2 - t0) * scale[:, 1])  # fmt: skip
        _, zero_uv, _, _, noise = _degeneracy(
            e1, e2, uv_edges, [x0, y0, z0, x1, y1, z1, x2, y2, z2]
        )
        out[ids] = np.where(zero_uv, "degenerate_both", np.where(noise, "noise_3d",
                                                                 "degenerate_3d"))  # fmt: skip
    return out


def uv_signed_area(uv, uv_faces, texture_size=(1.0, 1.0)):
    """Signed area of each UV triangle in texel units (positive = counter-clockwise).

    Examples
    --------
    >>> uv_signed_area([[0.0, 0.0], [1, 0], [0, 1]], [[0, 1, 2], [0, 2, 1]], (4, 2)).tolist()
    [4.0, -4.0]
    """
    uv = np.asarray(uv, dtype=np.float64)
    uv_faces = np.asarray(uv_faces, dtype=np.int64)
    scale = face_texel_scale(len(uv_faces), texture_size)
    (s0, t0), (s1, t1), (s2, t2) = _columns(uv, uv_faces)
    e1s, e1t = (s1 - s0) * scale[:, 0], (t1 - t0) * scale[:, 1]
    e2s, e2t = (s2 - s0) * scale[:, 0], (t2 - t0) * scale[:, 1]
    return 0.5 * (e1s * e2t - e1t * e2s)


def triangle_areas(vertices, faces):
    """Area of each 3D triangle.

    Examples
    --------
    >>> triangle_areas([[0.0, 0, 0], [2, 0, 0], [0, 3, 0]], [[0, 1, 2]]).tolist()
    [3.0]
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = _columns(vertices, faces)
    ax, ay, az = x1 - x0, y1 - y0, z1 - z0
    bx, by, bz = x2 - x0, y2 - y0, z2 - z0
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    return 0.5 * np.sqrt(cx * cx + cy * cy + cz * cz)


def face_jacobians(vertices, faces, uv, uv_faces, texture_size=(1.0, 1.0)):
    """Per-face Jacobian of the linear map from texel space to the surface.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces, uv_faces : (n_faces, 3) int arrays
        Row ``i`` indexes the 3D and the UV corners of the same triangle.
    uv : (n_uv, 2) float array
    texture_size : (2,) or (n_faces, 2) array-like
        ``(W, H)`` in texels; UVs are scaled by it first.

    Returns
    -------
    FaceJacobians
        ``jacobian`` (n_faces, 3, 2), ``uv_area`` (signed, texels²),
        ``area_3d``, and the two degeneracy masks.

    Notes
    -----
    With 3D edges ``E3 = [p1-p0, p2-p0]`` and texel edges ``E2 = [q1-q0, q2-q0]``,
    ``J = E3 · E2⁻¹``; ``E2⁻¹`` is written out with the 2×2 adjugate.  A triangle
    (3D, or in texel units) is degenerate when its doubled area ``|e1 × e2|`` is
    at most ``DEGENERATE_RTOL · |e1| |e2|`` (its angle is rounding noise); a 3D
    triangle also when it is at most ``COORDINATE_NOISE · R · (|e1| + |e2|)``
    with ``R`` the largest |coordinate| of its corners (its area is rounding
    noise of its coordinates: pole vertices that differ by 1e-17 make no
    triangle).  Both tests are invariant under scaling.  The
    gathers are one coordinate at a time (structure of arrays), which is
    several times faster than ``vertices[faces]``.

    Examples
    --------
    >>> v = [[0.0, 0, 0], [2, 0, 0], [0, 2, 0]]
    >>> fj = face_jacobians(v, [[0, 1, 2]], [[0.0, 0], [1, 0], [0, 1]], [[0, 1, 2]])
    >>> fj.jacobian[0].T
    array([[2., 0., 0.],
           [0., 2., 0.]])
    >>> fj.uv_area.tolist(), fj.area_3d.tolist()
    ([0.5], [2.0])
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    uv = np.asarray(uv, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    uv_faces = np.asarray(uv_faces, dtype=np.int64)
    n = len(faces)
    scale = face_texel_scale(n, texture_size)

    (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = _columns(vertices, faces)
    e1 = np.stack([x1 - x0, y1 - y0, z1 - z0])  # (3, n)
    e2 = np.stack([x2 - x0, y2 - y0, z2 - z0])
    (s0, t0), (s1, t1), (s2, t2) = _columns(uv, uv_faces)
    d1s, d1t = (s1 - s0) * scale[:, 0], (t1 - t0) * scale[:, 1]
    d2s, d2t = (s2 - s0) * scale[:, 0], (t2 - t0) * scale[:, 1]

    det, degenerate_uv, cross_norm, flat_3d, noise_3d = _degeneracy(
        e1, e2, (d1s, d1t, d2s, d2t), [x0, y0, z0, x1, y1, z1, x2, y2, z2]
    )
    degenerate_3d = flat_3d | noise_3d

    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv_det = np.where(degenerate_uv, np.nan, 1.0 / np.where(degenerate_uv, 1.0, det))
        # E2^-1 = [[d2t, -d2s], [-d1t, d1s]] / det ;  J = E3 @ E2^-1
        jac = np.empty((n, 3, 2))
        jac[:, :, 0] = ((e1 * d2t - e2 * d1t) * inv_det).T
        jac[:, :, 1] = ((e2 * d1s - e1 * d2s) * inv_det).T
        huge = ~(np.abs(jac).max(axis=(1, 2), initial=0.0) <= MAX_STRETCH) & ~degenerate_uv
    if huge.any():  # a UV triangle too small for float64 to square its stretch: zero UV area
        degenerate_uv = degenerate_uv | huge
        jac[huge] = np.nan
    return FaceJacobians(
        jacobian=jac,
        uv_area=0.5 * det,
        area_3d=0.5 * cross_norm,
        degenerate_uv_mask=degenerate_uv,
        degenerate_3d_mask=degenerate_3d,
        edges=np.stack([e1.T, e2.T], axis=2),
        uv_edges=np.stack([np.stack([d1s, d1t], axis=1), np.stack([d2s, d2t], axis=1)], axis=2),
    )
