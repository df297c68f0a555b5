"""Compiled per-face kernels: Jacobian, metric tensor, Tissot axes and exact Γ in one pass.

The same arithmetic as :mod:`sampeff.jacobian`, :mod:`sampeff.stretch` and
:mod:`sampeff.lattice` (which stay the reference implementation), fused into
one compiled loop over faces (``sampeff/_native_loops.c``, built with the
package): no ``(n_faces, 3, 2)`` temporaries, one read of each corner, and
only the outputs the caller asks for are written.  The faces are split over
the machine's cores (:func:`sampeff._native.split`); every face is computed
by one thread with the same operations, so the results are bit-identical to
one thread's.

- :func:`fused_face_metrics` — every per-face quantity (or the scoring subset);
- :func:`face_bounds` and :func:`face_gammas` — the λ1 bound of every face, and
  the exact Γ of chosen faces: the two halves of the early-exit L∞
  (:func:`sampeff.stretch.max_gamma`);
- :func:`face_stretch32` — Γ, λ1 and the areas in float32 arithmetic, for the
  speed/accuracy trade (``sampeff tradeoff``).

Nothing compiles at run time except the float32 kernel, which numba compiles
at its first use (``sampeff tradeoff`` only) and caches on disk.
"""

from __future__ import annotations

import math

import numpy as np

from .jacobian import COORDINATE_NOISE, DEGENERATE_RTOL, MAX_STRETCH
from .lattice import MAX_REDUCTION_STEPS, _two_product

__all__ = [
    "fused_face_metrics", "face_bounds", "face_gammas", "face_gammas_areas", "face_stretch32",
    "ROWS", "FULL_ROWS",
]  # fmt: skip

_SPLIT32 = np.float32(4097.0)  # 2**12 + 1

#: rows :func:`fused_face_metrics` always returns
ROWS = ("lambda1", "lambda2", "isotropy", "gamma", "area_3d", "uv_area")
#: and the metric tensor and area element with ``full=True``
FULL_ROWS = ("a", "b", "c", "tau") + ROWS

#: the tolerances of :mod:`sampeff.jacobian` and :mod:`sampeff.lattice`, as the C loops read them
_TOLERANCES = np.array(
    [DEGENERATE_RTOL, COORDINATE_NOISE, MAX_STRETCH, float(MAX_REDUCTION_STEPS)]
)


def _mesh_args(vertices, faces, uv, uv_faces, tex_size, face_texture, basis=None, rect=True):
    """The ``Mesh`` struct of the C loops (it holds pointers: keep the arrays alive)."""
    from ._native import MeshArgs

    eye = _EYE if basis is None else basis
    return MeshArgs(
        vertices.ctypes.data, vertices.shape[0], faces.ctypes.data, uv.ctypes.data, uv.shape[0],
        uv_faces.ctypes.data, tex_size.ctypes.data, face_texture.ctypes.data,
        face_texture.shape[0], eye.ctypes.data, int(bool(rect)), _TOLERANCES.ctypes.data,
    )  # fmt: skip


_EYE = np.eye(2)


def _metrics_kernel(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, rect,
                    lam1_o, lam2_o, iso_o, gamma_o, area3_o, uvarea_o, deg_uv_o, deg_3d_o,
                    a_o, b_o, c_o, tau_o):  # fmt: skip
    """Every output its own array; ``a_o .. tau_o`` may be empty.  The faces are split
    over :func:`sampeff._native.threads` threads (each face written by one of them).

    Returns -1, or the first face with an index out of range.
    """
    import ctypes

    from ._native import lib, split

    mesh = _mesh_args(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, rect)
    full = a_o.shape[0] > 0
    rows = (ctypes.c_void_p * 10)(
        *(r.ctypes.data for r in (lam1_o, lam2_o, iso_o, gamma_o, area3_o, uvarea_o)),
        *((r.ctypes.data for r in (a_o, b_o, c_o, tau_o)) if full else (None,) * 4),
    )
    fn = lib().sampeff_metrics
    ref = ctypes.byref(mesh)
    d_uv, d_3d = deg_uv_o.ctypes.data, deg_3d_o.ctypes.data
    return split(lambda a, b: fn(ref, a, b, rows, d_uv, d_3d), faces.shape[0])


def _bounds_kernel(vertices, faces, uv, uv_faces, tex_size, face_texture, out):
    import ctypes

    from ._native import lib, split

    mesh = _mesh_args(vertices, faces, uv, uv_faces, tex_size, face_texture)
    fn, ref, o = lib().sampeff_bounds, ctypes.byref(mesh), out.ctypes.data
    return split(lambda a, b: fn(ref, a, b, o), faces.shape[0])


def _gammas_kernel(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, rect, idx,
                   gamma, area=None, deg_uv=None):  # fmt: skip
    import ctypes

    from ._native import lib, ptr, split

    mesh = _mesh_args(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, rect)
    fn, ref = lib().sampeff_gammas, ctypes.byref(mesh)
    g, a, d = gamma.ctypes.data, ptr(area), ptr(deg_uv)
    return split(lambda lo, hi: fn(ref, idx.ctypes.data, lo, hi, g, a, d), idx.shape[0])


def _check(bad):
    if bad >= 0:
        raise IndexError(f"face {bad}: a vertex or uv index is out of range")


def _prepare(vertices, faces, uv, uv_faces, tex_size, face_texture, dtype=np.float64):
    from ._native import index32

    vertices = np.ascontiguousarray(vertices, dtype=dtype)
    uv = np.ascontiguousarray(uv, dtype=dtype)
    faces, uv_faces = index32(faces), index32(uv_faces)  # the meshes' int32: no copy
    tex_size = np.ascontiguousarray(tex_size, dtype=dtype).reshape(-1, 2)
    if tex_size.shape[0] == 1:
        face_texture = np.zeros(1, dtype=np.int32)  # every face reads entry 0
    else:
        face_texture = index32(face_texture)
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


def _prepare_ids(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, face_ids):
    """The kernels' arguments, the lattice basis and the checked ``face_ids`` (int64)."""
    args = _prepare(vertices, faces, uv, uv_faces, tex_size, face_texture)
    basis, rect = _basis(basis)
    idx = np.ascontiguousarray(face_ids, dtype=np.int64)
    if idx.size and (idx.min() < 0 or idx.max() >= args[1].shape[0]):
        raise IndexError("face_ids: out of range")
    return args, basis, rect, idx


def face_gammas(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, face_ids):
    """Exact Γ of the faces ``face_ids``, bit for bit what :func:`fused_face_metrics` gives."""
    args, basis, rect, idx = _prepare_ids(vertices, faces, uv, uv_faces, tex_size, face_texture,
                                          basis, face_ids)  # fmt: skip
    out = np.empty(idx.shape[0])
    _check(_gammas_kernel(*args, basis, rect, idx, out))
    return out


def face_gammas_areas(vertices, faces, uv, uv_faces, tex_size, face_texture, basis, face_ids):
    """Exact Γ, 3D area and the zero-UV-area flag of the faces ``face_ids`` (a sample)."""
    args, basis, rect, idx = _prepare_ids(vertices, faces, uv, uv_faces, tex_size, face_texture,
                                          basis, face_ids)  # fmt: skip
    gamma, area = np.empty(idx.shape[0]), np.empty(idx.shape[0])
    deg_uv = np.empty(idx.shape[0], dtype=np.bool_)
    _check(_gammas_kernel(*args, basis, rect, idx, gamma, area, deg_uv))
    return gamma, area, deg_uv


# --------------------------------------------------------------------------- float32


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
            p, e = _two_product(mu, ux, _SPLIT32)
            vx = (vx - p) - e
            p, e = _two_product(mu, uy, _SPLIT32)
            vy = (vy - p) - e
            p, e = _two_product(mu, uz, _SPLIT32)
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


def _compiled_stretch32():
    """The float32 kernel, compiled by numba at its first use (only ``sampeff tradeoff``
    runs it, so no other command imports numba for it)."""
    global _two_product, _stretch32_kernel
    if not hasattr(_stretch32_kernel, "py_func"):
        from ._backend import njit

        _two_product = njit(cache=True, inline="always")(_two_product)
        _stretch32_kernel = njit(cache=True)(_stretch32_kernel)
    return _stretch32_kernel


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
    _check(_compiled_stretch32()(*args, out))
    return out
