"""Compiled per-face kernels: Jacobian, metric tensor, Tissot axes and exact Γ in one pass.

The same arithmetic as :mod:`sampeff.jacobian`, :mod:`sampeff.stretch` and
:mod:`sampeff.lattice` (which stay the reference implementation), fused into
one numba loop over faces: no ``(n_faces, 3, 2)`` temporaries, one read of
each corner, and only the outputs the caller asks for are written.

- :func:`fused_face_metrics` — every per-face quantity (or the scoring subset);
- :func:`face_bounds` and :func:`face_gammas` — the λ1 bound of every face, and
  the exact Γ of chosen faces: the two halves of the early-exit L∞
  (:func:`sampeff.stretch.max_gamma`);
- :func:`face_stretch32` — Γ, λ1 and the areas in float32 arithmetic, for the
  speed/accuracy trade (``sampeff tradeoff``).

numba is imported only when this module is, and compiled functions are
cached on disk (``cache=True``, in ``__pycache__`` next to this file, or under
``NUMBA_CACHE_DIR``), so only the first run after installation pays for
compilation.
"""

from __future__ import annotations

import math

import numpy as np
from ._backend import njit

from .jacobian import COORDINATE_NOISE, DEGENERATE_RTOL, MAX_STRETCH
from .lattice import MAX_REDUCTION_STEPS

__all__ = [
    "fused_face_metrics", "face_bounds", "face_gammas", "face_gammas_areas", "face_stretch32",
    "ROWS", "FULL_ROWS",
]  # fmt: skip

_SPLIT = 134217729.0  # 2**27 + 1
_SPLIT32 = np.float32(4097.0)  # 2**12 + 1

#: rows :func:`fused_face_metrics` always returns
ROWS = ("lambda1", "lambda2", "isotropy", "gamma", "area_3d", "uv_area")
#: and the metric tensor and area element with ``full=True``
FULL_ROWS = ("a", "b", "c", "tau") + ROWS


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


@njit(cache=True, inline="always")
def _reduce_coef(a0, a1, b0, b1, e1x, e1y, e1z, e2x, e2y, e2z):
    """Gauss reduction of the lattice {n E a + m E b} made on the coefficients a, b
    (:func:`sampeff.lattice.reduce_coefficients`); returns the reduced a, b.

    Each subtraction ``b - round(·) a`` is exact (Dekker's two-product) on the
    coefficients, so a texel lattice sheared 1e12 times reduces without the
    loss of forming huge 3D vectors first.
    """
    ux, uy, uz = e1x * a0 + e2x * a1, e1y * a0 + e2y * a1, e1z * a0 + e2z * a1
    vx, vy, vz = e1x * b0 + e2x * b1, e1y * b0 + e2y * b1, e1z * b0 + e2z * b1
    uu = ux * ux + uy * uy + uz * uz
    vv = vx * vx + vy * vy + vz * vz
    if vv < uu:
        a0, a1, b0, b1, ux, uy, uz, vx, vy, vz = b0, b1, a0, a1, vx, vy, vz, ux, uy, uz
        uu, vv = vv, uu
    if uu > 0.0 and math.isfinite(uu) and math.isfinite(vv):
        for _ in range(MAX_REDUCTION_STEPS):
            dot = ux * vx + uy * vy + uz * vz
            # |u·v| <= |u|²/2 means round(u·v / |u|²) = 0 (rint rounds halves to even):
            # reduced, without the division
            if 2.0 * abs(dot) <= uu:
                break
            mu = np.rint(dot / uu)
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


@njit(cache=True, inline="always")
def _lattice_reduce(a0, a1, b0, b1, e1x, e1y, e1z, e2x, e2y, e2z, det):
    """(|u|², |u × v|) of a reduced basis u, v of {n E a + m E b} / det."""
    a0, a1, b0, b1 = _reduce_coef(a0, a1, b0, b1, e1x, e1y, e1z, e2x, e2y, e2z)
    ux = (e1x * a0 + e2x * a1) / det
    uy = (e1y * a0 + e2y * a1) / det
    uz = (e1z * a0 + e2z * a1) / det
    vx = (e1x * b0 + e2x * b1) / det
    vy = (e1y * b0 + e2y * b1) / det
    vz = (e1z * b0 + e2z * b1) / det
    cx = uy * vz - uz * vy
    cy = uz * vx - ux * vz
    cz = ux * vy - uy * vx
    uu = min(ux * ux + uy * uy + uz * uz, vx * vx + vy * vy + vz * vz)  # reduced up to rounding
    return uu, math.sqrt(cx * cx + cy * cy + cz * cz)


@njit(cache=True, inline="always")
def _jacobian(vertices, faces, uv, uv_faces, tex_size, face_texture, i):
    """Corners of face ``i`` -> (ok, deg_uv, deg_3d, 3D area, signed texel area, S_s, S_t,
    edges): ``edges`` = (3D edges e1, e2, texel edges d1, d2, their determinant), what the
    exact Γ reduces.

    Indices are read as unsigned (no negative wrap-around: a C loop's code) and
    range-checked; ``ok`` is False for an index out of range.  The degeneracy
    rules are those of :func:`sampeff.jacobian.face_jacobians`.
    """
    rtol = DEGENERATE_RTOL
    nv = np.uint64(vertices.shape[0])
    nt = np.uint64(uv.shape[0])
    f0, f1, f2 = np.uint64(faces[i, 0]), np.uint64(faces[i, 1]), np.uint64(faces[i, 2])
    g0, g1, g2 = np.uint64(uv_faces[i, 0]), np.uint64(uv_faces[i, 1]), np.uint64(uv_faces[i, 2])
    ok = f0 < nv and f1 < nv and f2 < nv and g0 < nt and g1 < nt and g2 < nt
    if not ok:
        z = 0.0
        return (False, True, True, z, z, z, z, z, z, z, z,
                (z, z, z, z, z, z, z, z, z, z, 1.0))  # fmt: skip
    x0, y0, z0 = vertices[f0, 0], vertices[f0, 1], vertices[f0, 2]
    x1, y1, z1 = vertices[f1, 0], vertices[f1, 1], vertices[f1, 2]
    x2, y2, z2 = vertices[f2, 0], vertices[f2, 1], vertices[f2, 2]
    e1x, e1y, e1z = x1 - x0, y1 - y0, z1 - z0
    e2x, e2y, e2z = x2 - x0, y2 - y0, z2 - z0
    # one texture: face_texture has one entry and the mask is 0 (no branch in the loop)
    t = face_texture[i & (face_texture.shape[0] > 1) * -1]
    w, h = tex_size[t, 0], tex_size[t, 1]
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
    r_3d = max(abs(x0), abs(y0), abs(z0), abs(x1), abs(y1), abs(z1), abs(x2), abs(y2), abs(z2))
    # zero 3D area up to rounding, or an area that is rounding noise of the coordinates
    deg_3d = not (cn > rtol * (n1 * n2) and cn > COORDINATE_NOISE * r_3d * (n1 + n2))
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
    edges = (e1x, e1y, e1z, e2x, e2y, e2z, d1s, d1t, d2s, d2t, det)
    return True, deg_uv, deg_3d, 0.5 * cn, 0.5 * det, sx, sy, sz, tx, ty, tz, edges


@njit(cache=True, inline="always")
def _gamma(edges, basis, rect):
    """Exact Γ of a non-degenerate face, and τ (texel lattice).

    The lattice ``J L Z² = E3 adj(E2) L Z² / det`` is reduced on its
    coefficients ``adj(E2) L`` (no accuracy lost to shear in texel space).
    """
    e1x, e1y, e1z, e2x, e2y, e2z, d1s, d1t, d2s, d2t, det = edges
    uu, tau = _lattice_reduce(d2t, -d1t, -d2s, d1s, e1x, e1y, e1z, e2x, e2y, e2z, det)
    if rect:
        return tau / math.sqrt(uu), tau
    l00, l01, l10, l11 = basis[0, 0], basis[0, 1], basis[1, 0], basis[1, 1]
    uu_l, tau_l = _lattice_reduce(
        d2t * l00 - d2s * l10, -d1t * l00 + d1s * l10,
        d2t * l01 - d2s * l11, -d1t * l01 + d1s * l11,
        e1x, e1y, e1z, e2x, e2y, e2z, det,
    )  # fmt: skip
    return tau_l / math.sqrt(uu_l), tau


@njit(cache=True, inline="always")
def _lambda1(a, b, c):
    """``sqrt(((a + c) + sqrt((a - c)² + 4 b²)) / 2)``; ``hypot`` only where squares overflow."""
    d = a - c
    if abs(d) < 1e150 and abs(b) < 1e150:
        r = math.sqrt(d * d + 4.0 * (b * b))
    else:
        r = math.hypot(d, 2.0 * b)
    return math.sqrt(0.5 * ((a + c) + r))


@njit(cache=True)
def _metrics_kernel(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, rect,
                    lam1_o, lam2_o, iso_o, gamma_o, area3_o, uvarea_o, deg_uv_o, deg_3d_o,
                    a_o, b_o, c_o, tau_o):  # fmt: skip
    """Every output its own array (as a C loop writes them); ``a_o .. tau_o`` may be empty.

    Returns -1, or the first face with an index out of range.
    """
    n = faces.shape[0]
    full = a_o.shape[0] > 0
    inf = np.inf
    nan = np.nan
    for i in range(n):
        ok, dg_uv, dg_3d, area3, uvarea, sx, sy, sz, tx, ty, tz, edges = _jacobian(
            vertices, faces, uv, uv_faces, tex_size, face_texture, i
        )
        if not ok:
            return i
        area3_o[i] = area3
        uvarea_o[i] = uvarea
        deg_uv_o[i] = dg_uv and not dg_3d
        deg_3d_o[i] = dg_3d
        if dg_uv:
            g = 0.0 if dg_3d else inf
            if full:
                a_o[i] = nan
                b_o[i] = nan
                c_o[i] = nan
                tau_o[i] = g
            lam1_o[i] = g
            lam2_o[i] = 0.0 if dg_3d else nan
            iso_o[i] = nan
            gamma_o[i] = g
            continue
        a = sx * sx + sy * sy + sz * sz
        b = sx * tx + sy * ty + sz * tz
        c = tx * tx + ty * ty + tz * tz
        if full:
            a_o[i] = a
            b_o[i] = b
            c_o[i] = c
        if dg_3d:
            if full:
                tau_o[i] = 0.0
            lam1_o[i] = 0.0
            lam2_o[i] = 0.0
            iso_o[i] = nan
            gamma_o[i] = 0.0
            continue
        gamma, tau = _gamma(edges, basis, rect)
        lam1 = _lambda1(a, b, c)
        lam2 = min(tau / lam1, lam1) if lam1 > 0.0 else 0.0
        if full:
            tau_o[i] = tau
        lam1_o[i] = lam1
        lam2_o[i] = lam2
        iso_o[i] = lam2 / lam1 if lam1 > 0.0 else nan
        gamma_o[i] = gamma
    return -1


@njit(cache=True)
def _bounds_kernel(vertices, faces, uv, uv_faces, tex_size, face_texture, out):
    n = faces.shape[0]
    for i in range(n):
        ok, dg_uv, dg_3d, _, _, sx, sy, sz, tx, ty, tz, edges = _jacobian(
            vertices, faces, uv, uv_faces, tex_size, face_texture, i
        )
        if not ok:
            return i
        if dg_3d:
            out[i] = 0.0
        elif dg_uv:
            out[i] = np.inf
        else:
            a = sx * sx + sy * sy + sz * sz
            b = sx * tx + sy * ty + sz * tz
            c = tx * tx + ty * ty + tz * tz
            out[i] = _lambda1(a, b, c)
    return -1


@njit(cache=True)
def _gammas_kernel(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, rect, idx, out):
    for j in range(idx.shape[0]):
        i = idx[j]
        ok, dg_uv, dg_3d, _, _, sx, sy, sz, tx, ty, tz, edges = _jacobian(
            vertices, faces, uv, uv_faces, tex_size, face_texture, i
        )
        if not ok:
            return i
        if dg_3d:
            out[j] = 0.0
        elif dg_uv:
            out[j] = np.inf
        else:
            out[j] = _gamma(edges, basis, rect)[0]
    return -1


@njit(cache=True)
def _gammas_areas_kernel(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, rect, idx,
                         gamma, area, deg_uv):  # fmt: skip
    for j in range(idx.shape[0]):
        i = idx[j]
        ok, dg_uv, dg_3d, area3, _, sx, sy, sz, tx, ty, tz, edges = _jacobian(
            vertices, faces, uv, uv_faces, tex_size, face_texture, i
        )
        if not ok:
            return i
        area[j] = area3
        deg_uv[j] = dg_uv and not dg_3d
        if dg_3d:
            gamma[j] = 0.0
        elif dg_uv:
            gamma[j] = np.inf
        else:
            gamma[j] = _gamma(edges, basis, rect)[0]
    return -1


def _check(bad):
    if bad >= 0:
        raise IndexError(f"face {bad}: a vertex or uv index is out of range")


def _prepare(vertices, faces, uv, uv_faces, tex_size, face_texture, dtype=np.float64):
    vertices = np.ascontiguousarray(vertices, dtype=dtype)
    uv = np.ascontiguousarray(uv, dtype=dtype)
    faces = np.ascontiguousarray(faces)
    uv_faces = np.ascontiguousarray(uv_faces)
    tex_size = np.ascontiguousarray(tex_size, dtype=dtype).reshape(-1, 2)
    if tex_size.shape[0] == 1:
        face_texture = np.zeros(1, dtype=np.int32)  # every face reads entry 0
    else:
        face_texture = np.ascontiguousarray(face_texture)
        if face_texture.shape != (faces.shape[0],):
            raise ValueError(f"face_texture: expected shape ({faces.shape[0]},), "
                             f"got {face_texture.shape}")  # fmt: skip
        if face_texture.size and (face_texture.min() < 0 or face_texture.max() >= len(tex_size)):
            raise IndexError("face_texture: out of range for tex_size")
    return vertices, faces, uv, uv_faces, tex_size, face_texture


def _basis(basis):
    basis = np.ascontiguousarray(basis, dtype=np.float64)
    return basis, bool(np.array_equal(basis, np.eye(2)))


def fused_face_metrics(
    vertices, faces, uv, uv_faces, tex_size, face_texture, basis, *, full=True
):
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
    full : bool
        Also return the metric tensor ``a, b, c`` and the area element ``tau``
        (only per-face exports need them).

    Returns
    -------
    rows : dict of (n_faces,) float64 arrays
        :data:`FULL_ROWS` (``full``) or :data:`ROWS`, with the degenerate-face
        policy of :class:`sampeff.stretch.FaceMetrics`.
    degenerate_uv, degenerate_3d : (n_faces,) bool arrays

    Raises
    ------
    IndexError
        A vertex or uv index out of range (the numba code does not wrap).
    """
    args = _prepare(vertices, faces, uv, uv_faces, tex_size, face_texture)
    basis, rect = _basis(basis)
    n = args[1].shape[0]
    rows = {name: np.empty(n) for name in (FULL_ROWS if full else ROWS)}
    empty = np.empty(0)
    deg_uv = np.empty(n, dtype=np.bool_)
    deg_3d = np.empty(n, dtype=np.bool_)
    extra = [rows[k] if full else empty for k in ("a", "b", "c", "tau")]
    _check(_metrics_kernel(*args, basis, rect, *(rows[k] for k in ROWS), deg_uv, deg_3d,
                           *extra))  # fmt: skip
    return rows, deg_uv, deg_3d


def face_bounds(vertices, faces, uv, uv_faces, tex_size, face_texture):
    """λ1 of every face (∞ where only the UV triangle is degenerate, 0 for zero 3D area).

    The Jacobian and metric tensor of :func:`fused_face_metrics` without the
    lattice reduction: ``λ1 · bound_factor ≥ Γ`` on any lattice.
    """
    args = _prepare(vertices, faces, uv, uv_faces, tex_size, face_texture)
    out = np.empty(args[1].shape[0])
    _check(_bounds_kernel(*args, out))
    return out


def face_gammas(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, face_ids):
    """Exact Γ of the faces ``face_ids``, bit for bit what :func:`fused_face_metrics` gives."""
    args = _prepare(vertices, faces, uv, uv_faces, tex_size, face_texture)
    basis, rect = _basis(basis)
    idx = np.ascontiguousarray(face_ids, dtype=np.int64)
    if idx.size and (idx.min() < 0 or idx.max() >= args[1].shape[0]):
        raise IndexError("face_ids: out of range")
    out = np.empty(idx.shape[0])
    _check(_gammas_kernel(*args, basis, rect, idx, out))
    return out


def face_gammas_areas(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, face_ids):
    """Exact Γ, 3D area and the zero-UV-area flag of the faces ``face_ids`` (a sample)."""
    args = _prepare(vertices, faces, uv, uv_faces, tex_size, face_texture)
    basis, rect = _basis(basis)
    idx = np.ascontiguousarray(face_ids, dtype=np.int64)
    if idx.size and (idx.min() < 0 or idx.max() >= args[1].shape[0]):
        raise IndexError("face_ids: out of range")
    gamma, area = np.empty(idx.shape[0]), np.empty(idx.shape[0])
    deg_uv = np.empty(idx.shape[0], dtype=np.bool_)
    _check(_gammas_areas_kernel(*args, basis, rect, idx, gamma, area, deg_uv))
    return gamma, area, deg_uv


# --------------------------------------------------------------------------- float32


@njit(cache=True, inline="always")
def _two_product32(a, b):
    p = a * b
    ca = _SPLIT32 * a
    ah = ca - (ca - a)
    al = a - ah
    cb = _SPLIT32 * b
    bh = cb - (cb - b)
    bl = b - bh
    e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, e


@njit(cache=True)
def _stretch32_kernel(vertices, faces, uv, uv_faces, tex_size, face_texture, out):
    # every operand float32: rows gamma, lambda1, area_3d, |uv_area| (0 / inf as in float64)
    n = faces.shape[0]
    half = np.float32(0.5)
    two = np.float32(2.0)
    zero = np.float32(0.0)
    rtol = np.float32(1e-6)
    nv = np.uint64(vertices.shape[0])
    nt = np.uint64(uv.shape[0])
    for i in range(n):
        f0, f1, f2 = np.uint64(faces[i, 0]), np.uint64(faces[i, 1]), np.uint64(faces[i, 2])
        g0, g1, g2 = np.uint64(uv_faces[i, 0]), np.uint64(uv_faces[i, 1]), np.uint64(uv_faces[i, 2])
        if not (f0 < nv and f1 < nv and f2 < nv and g0 < nt and g1 < nt and g2 < nt):
            return i
        x0, y0, z0 = vertices[f0, 0], vertices[f0, 1], vertices[f0, 2]
        e1x, e1y, e1z = vertices[f1, 0] - x0, vertices[f1, 1] - y0, vertices[f1, 2] - z0
        e2x, e2y, e2z = vertices[f2, 0] - x0, vertices[f2, 1] - y0, vertices[f2, 2] - z0
        t = face_texture[i & (face_texture.shape[0] > 1) * -1]
        w, h = tex_size[t, 0], tex_size[t, 1]
        s0, t0 = uv[g0, 0], uv[g0, 1]
        d1s, d1t = (uv[g1, 0] - s0) * w, (uv[g1, 1] - t0) * h
        d2s, d2t = (uv[g2, 0] - s0) * w, (uv[g2, 1] - t0) * h
        det = d1s * d2t - d1t * d2s
        uvn = math.sqrt(d1s * d1s + d1t * d1t) * math.sqrt(d2s * d2s + d2t * d2t)
        cx = e1y * e2z - e1z * e2y
        cy = e1z * e2x - e1x * e2z
        cz = e1x * e2y - e1y * e2x
        cn = math.sqrt(cx * cx + cy * cy + cz * cz)
        n3 = math.sqrt(e1x * e1x + e1y * e1y + e1z * e1z) * math.sqrt(
            e2x * e2x + e2y * e2y + e2z * e2z
        )
        out[2, i] = half * cn
        out[3, i] = abs(half * det)
        if not (cn > rtol * n3):
            out[0, i] = zero
            out[1, i] = zero
            continue
        if not (abs(det) > rtol * uvn):
            out[0, i] = np.float32(np.inf)
            out[1, i] = np.float32(np.inf)
            continue
        inv = np.float32(1.0) / det
        sx = (e1x * d2t - e2x * d1t) * inv
        sy = (e1y * d2t - e2y * d1t) * inv
        sz = (e1z * d2t - e2z * d1t) * inv
        tx = (e2x * d1s - e1x * d2s) * inv
        ty = (e2y * d1s - e1y * d2s) * inv
        tz = (e2z * d1s - e1z * d2s) * inv
        a = sx * sx + sy * sy + sz * sz
        b = sx * tx + sy * ty + sz * tz
        c = tx * tx + ty * ty + tz * tz
        d = a - c
        out[1, i] = math.sqrt(half * ((a + c) + math.sqrt(d * d + two * two * b * b)))
        ux, uy, uz, vx, vy, vz, uu, vv = sx, sy, sz, tx, ty, tz, a, c
        if vv < uu:
            ux, uy, uz, vx, vy, vz = vx, vy, vz, ux, uy, uz
            uu, vv = vv, uu
        for _ in range(MAX_REDUCTION_STEPS):
            dot = ux * vx + uy * vy + uz * vz
            if two * abs(dot) <= uu:
                break
            mu = np.rint(dot / uu)
            p, e = _two_product32(mu, ux)
            vx = (vx - p) - e
            p, e = _two_product32(mu, uy)
            vy = (vy - p) - e
            p, e = _two_product32(mu, uz)
            vz = (vz - p) - e
            vv = vx * vx + vy * vy + vz * vz
            if vv < uu:
                ux, uy, uz, vx, vy, vz = vx, vy, vz, ux, uy, uz
                uu, vv = vv, uu
            else:
                break
        rx = uy * vz - uz * vy
        ry = uz * vx - ux * vz
        rz = ux * vy - uy * vx
        out[0, i] = math.sqrt(rx * rx + ry * ry + rz * rz) / math.sqrt(uu)
    return -1


def face_stretch32(vertices, faces, uv, uv_faces, tex_size, face_texture):
    """Γ (texel lattice), λ1, 3D area and |texel area| per face, computed in float32.

    Inputs are rounded to float32 first (as a GLB stores them), then every
    operation is single precision.  Degenerate faces use a float32 tolerance.

    Returns
    -------
    out : (4, n_faces) float32 array
        Rows ``gamma, lambda1, area_3d, uv_area`` (``uv_area`` unsigned).
    """
    args = _prepare(vertices, faces, uv, uv_faces, tex_size, face_texture, np.float32)
    out = np.empty((4, args[1].shape[0]), dtype=np.float32)
    _check(_stretch32_kernel(*args, out))
    return out
