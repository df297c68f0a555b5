"""Compiled per-face kernel: Jacobian, metric tensor, Tissot axes and exact Γ in one pass.

The same arithmetic as :mod:`sampeff.jacobian`, :mod:`sampeff.stretch` and
:mod:`sampeff.lattice` (which stay the reference implementation), fused into
one numba loop over faces: no ``(n_faces, 3, 2)`` temporaries, one read of
each corner.  numba is imported only when this module is, and compiled
functions are cached on disk (``cache=True``), so only the first run after
installation pays for compilation.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jacobian import COORDINATE_NOISE, DEGENERATE_RTOL, MAX_STRETCH
from .lattice import MAX_REDUCTION_STEPS

__all__ = ["fused_face_metrics"]

_SPLIT = 134217729.0  # 2**27 + 1


@njit(cache=True, inline="always")
def _two_product(a, b):
    p = a * b
    ca = _SPLIT * a
    ah = ca - (ca - a)
    al = a - ah
    cb = _SPLIT * b
    bh = cb - (cb - b)
    bl = b - bh
    e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, e


@njit(cache=True)
def _reduce_coef(a0, a1, b0, b1, e1x, e1y, e1z, e2x, e2y, e2z):
    """Gauss reduction of the lattice {n E a + m E b} made on the coefficients a, b
    (:func:`sampeff.lattice.reduce_coefficients`); returns the reduced a, b."""
    ux, uy, uz = e1x * a0 + e2x * a1, e1y * a0 + e2y * a1, e1z * a0 + e2z * a1
    vx, vy, vz = e1x * b0 + e2x * b1, e1y * b0 + e2y * b1, e1z * b0 + e2z * b1
    uu = ux * ux + uy * uy + uz * uz
    vv = vx * vx + vy * vy + vz * vz
    if vv < uu:
        a0, a1, b0, b1, ux, uy, uz, vx, vy, vz = b0, b1, a0, a1, vx, vy, vz, ux, uy, uz
        uu, vv = vv, uu
    if uu > 0.0 and math.isfinite(uu) and math.isfinite(vv):
        for _ in range(MAX_REDUCTION_STEPS):
            mu = np.rint((ux * vx + uy * vy + uz * vz) / uu)
            if mu == 0.0:
                break
            p, e = _two_product(mu, a0)
            b0 = (b0 - p) - e
            p, e = _two_product(mu, a1)
            b1 = (b1 - p) - e
            vx, vy, vz = e1x * b0 + e2x * b1, e1y * b0 + e2y * b1, e1z * b0 + e2z * b1
            vv = vx * vx + vy * vy + vz * vz
            if vv < uu:
                a0, a1, b0, b1, ux, uy, uz, vx, vy, vz = b0, b1, a0, a1, vx, vy, vz, ux, uy, uz
                uu, vv = vv, uu
            else:
                break
    return a0, a1, b0, b1


@njit(cache=True)
def _lattice_reduce(a0, a1, b0, b1, e1x, e1y, e1z, e2x, e2y, e2z, det):
    """(|u|², |u × v|) of a reduced basis u, v of {n E a + m E b} / det."""
    a0, a1, b0, b1 = _reduce_coef(a0, a1, b0, b1, e1x, e1y, e1z, e2x, e2y, e2z)
    ux, uy, uz = (e1x * a0 + e2x * a1) / det, (e1y * a0 + e2y * a1) / det, (
        e1z * a0 + e2z * a1
    ) / det
    vx, vy, vz = (e1x * b0 + e2x * b1) / det, (e1y * b0 + e2y * b1) / det, (
        e1z * b0 + e2z * b1
    ) / det
    cx = uy * vz - uz * vy
    cy = uz * vx - ux * vz
    cz = ux * vy - uy * vx
    uu = min(ux * ux + uy * uy + uz * uz, vx * vx + vy * vy + vz * vz)  # reduced up to rounding
    return uu, math.sqrt(cx * cx + cy * cy + cz * cz)


@njit(cache=True)
def _kernel(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, rect, out):
    n = faces.shape[0]
    rtol = DEGENERATE_RTOL
    noise = COORDINATE_NOISE
    l00, l01, l10, l11 = basis[0, 0], basis[0, 1], basis[1, 0], basis[1, 1]
    inf = np.inf
    nan = np.nan
    for i in range(n):
        f0, f1, f2 = faces[i, 0], faces[i, 1], faces[i, 2]
        x0, y0, z0 = vertices[f0, 0], vertices[f0, 1], vertices[f0, 2]
        e1x, e1y, e1z = vertices[f1, 0] - x0, vertices[f1, 1] - y0, vertices[f1, 2] - z0
        e2x, e2y, e2z = vertices[f2, 0] - x0, vertices[f2, 1] - y0, vertices[f2, 2] - z0
        t = face_texture[i]
        w, h = tex_size[t, 0], tex_size[t, 1]
        g0, g1, g2 = uv_faces[i, 0], uv_faces[i, 1], uv_faces[i, 2]
        s0, t0 = uv[g0, 0], uv[g0, 1]
        d1s, d1t = (uv[g1, 0] - s0) * w, (uv[g1, 1] - t0) * h
        d2s, d2t = (uv[g2, 0] - s0) * w, (uv[g2, 1] - t0) * h
        det = d1s * d2t - d1t * d2s
        uvn = math.sqrt(d1s * d1s + d1t * d1t) * math.sqrt(d2s * d2s + d2t * d2t)
        deg_uv = not (abs(det) > rtol * uvn)
        cx = e1y * e2z - e1z * e2y
        cy = e1z * e2x - e1x * e2z
        cz = e1x * e2y - e1y * e2x
        cn = math.sqrt(cx * cx + cy * cy + cz * cz)
        n1 = math.sqrt(e1x * e1x + e1y * e1y + e1z * e1z)
        n2 = math.sqrt(e2x * e2x + e2y * e2y + e2z * e2z)
        r_3d = max(abs(x0), abs(y0), abs(z0), abs(vertices[f1, 0]), abs(vertices[f1, 1]),
                   abs(vertices[f1, 2]), abs(vertices[f2, 0]), abs(vertices[f2, 1]),
                   abs(vertices[f2, 2]))  # fmt: skip
        deg_3d = not (cn > rtol * (n1 * n2) and cn > noise * r_3d * (n1 + n2))
        sx = sy = sz = tx = ty = tz = 0.0
        if not deg_uv:
            inv = 1.0 / det
            sx = (e1x * d2t - e2x * d1t) * inv
            sy = (e1y * d2t - e2y * d1t) * inv
            sz = (e1z * d2t - e2z * d1t) * inv
            tx = (e2x * d1s - e1x * d2s) * inv
            ty = (e2y * d1s - e1y * d2s) * inv
            tz = (e2z * d1s - e1z * d2s) * inv
            big = max(abs(sx), abs(sy), abs(sz), abs(tx), abs(ty), abs(tz))
            deg_uv = not (big <= MAX_STRETCH)  # too small a UV triangle: zero UV area
        out[8, i] = 0.5 * cn
        out[9, i] = 0.5 * det
        out[10, i] = 1.0 if (deg_uv and not deg_3d) else 0.0
        out[11, i] = 1.0 if deg_3d else 0.0
        if deg_uv:
            out[0, i] = nan
            out[1, i] = nan
            out[2, i] = nan
            if deg_3d:
                out[3, i] = 0.0
                out[4, i] = 0.0
                out[5, i] = 0.0
                out[7, i] = 0.0
            else:
                out[3, i] = inf
                out[4, i] = inf
                out[5, i] = nan
                out[7, i] = inf
            out[6, i] = nan
            continue
        a = sx * sx + sy * sy + sz * sz
        b = sx * tx + sy * ty + sz * tz
        c = tx * tx + ty * ty + tz * tz
        out[0, i] = a
        out[1, i] = b
        out[2, i] = c
        if deg_3d:
            out[3, i] = 0.0
            out[4, i] = 0.0
            out[5, i] = 0.0
            out[6, i] = nan
            out[7, i] = 0.0
            continue
        # the lattice J L Z² = E3 adj(E2) L Z² / det, reduced on the coefficients
        # adj(E2) L first: no accuracy lost to shear in texel space
        uu, tau = _lattice_reduce(d2t, -d1t, -d2s, d1s, e1x, e1y, e1z, e2x, e2y, e2z, det)
        if rect:
            gamma = tau / math.sqrt(uu)
        else:
            uu_l, tau_l = _lattice_reduce(
                d2t * l00 + -d2s * l10, -d1t * l00 + d1s * l10,
                d2t * l01 + -d2s * l11, -d1t * l01 + d1s * l11,
                e1x, e1y, e1z, e2x, e2y, e2z, det,
            )  # fmt: skip
            gamma = tau_l / math.sqrt(uu_l)
        lam1 = math.sqrt(0.5 * ((a + c) + math.hypot(a - c, 2.0 * b)))
        lam2 = min(tau / lam1, lam1) if lam1 > 0.0 else 0.0
        out[3, i] = tau
        out[4, i] = lam1
        out[5, i] = lam2
        out[6, i] = lam2 / lam1 if lam1 > 0.0 else nan
        out[7, i] = gamma


def fused_face_metrics(vertices, faces, uv, uv_faces, tex_size, face_texture, basis):
    """Per-face quantities in one compiled pass.

    Parameters
    ----------
    vertices : (n_vertices, 3) float64 array
    faces, uv_faces : (n_faces, 3) integer arrays
    uv : (n_uv, 2) float64 array
    tex_size : (n_textures, 2) float64 array
        ``(W, H)`` of each texture.
    face_texture : (n_faces,) integer array
    basis : (2, 2) float64 array
        Sampling lattice.

    Returns
    -------
    out : (12, n_faces) float64 array
        Rows ``a, b, c, tau, lambda1, lambda2, isotropy, gamma, area_3d,
        uv_area, degenerate_uv, degenerate_3d`` with the degenerate-face
        policy of :class:`sampeff.stretch.FaceMetrics`.
    """
    n = len(faces)
    out = np.empty((12, n))
    basis = np.ascontiguousarray(basis, dtype=np.float64)
    rect = bool(np.array_equal(basis, np.eye(2)))
    _kernel(
        np.ascontiguousarray(vertices, dtype=np.float64),
        np.ascontiguousarray(faces),
        np.ascontiguousarray(uv, dtype=np.float64),
        np.ascontiguousarray(uv_faces),
        np.ascontiguousarray(tex_size, dtype=np.float64),
        np.ascontiguousarray(face_texture),
        basis,
        rect,
        out,
    )
    return out
