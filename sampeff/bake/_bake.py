"""Baking: the signal point-sampled at the texel centres of each texture domain.

Texel ``(s, t)`` (column ``s``, row ``t``; ``t = v·H`` runs up with ``v``)
has its centre at ``(s + ½, t + ½)`` in texel coordinates.  The face whose
texel-space triangle contains the centre gives its 3D point by barycentric
interpolation, and the texel stores the signal there (point sampling, as
bakers do without prefiltering), as float32.  Where several faces contain a
centre (overlapping or mirrored-onto-each-other charts, shared edges), the
lowest-numbered face wins.

Faces are rasterized one at a time, row by row: each row's span comes from
the three edge half-planes, and every candidate centre is tested with the
same edge functions (inclusive), so the work is the face's rows plus its
texels whatever its shape.  The signal is stepped along a row by a complex
rotation per wave (``e^{2πi k·S_s}`` per texel) instead of a cosine per wave
per texel; the error this accumulates is about 1e-13, far below float32.

Wrapping domains (UVs outside the unit square on a repeating texture) store
texel ``(s, t)`` at ``(s mod W, t mod H)``, each face within the window of W
columns and H rows that starts at its lowest texel centre.  A face whose UVs
span a whole repeat of the texture (or more) is not baked: the texture
repeats under it, so one texel would have to hold several of its points,
and baking it would cost a texture's worth of texels per face.  Its points
are still measured (they read what the other faces baked).  Other domains
keep only the texels inside the texture.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._backend import njit
from ..jacobian import face_jacobians
from ..stretch import singular_values

__all__ = ["Domain", "FaceFrames", "bake_domain", "bake_reference", "bakeable_faces",
           "face_frames"]


class Domain(NamedTuple):
    """One texture domain to bake: a texture, or one UDIM tile of it."""

    #: (n,) int64 face ids of the domain, increasing
    faces: np.ndarray
    width: int
    height: int
    #: texel lookups and the bake wrap around (repeat) instead of stopping at the edge
    wrap: bool
    #: (2,) float64: texture coordinates of the domain's origin (the UDIM tile's corner)
    offset: np.ndarray


class FaceFrames(NamedTuple):
    """Every face's affine map from its domain's texel coordinates to the surface."""

    #: (n_faces, 3, 2) texel coordinates of the corners, in the face's domain
    texel_corners: np.ndarray
    #: (n_faces, 3, 3) 3D corners
    corners: np.ndarray
    #: (n_faces, 3, 2) Jacobian, columns S_s and S_t (zero where not usable)
    jacobian: np.ndarray
    #: (n_faces,) largest singular value λ1 of the Jacobian (world units per texel)
    lambda1: np.ndarray
    #: (n_faces,) both triangles (3D and UV) have an area
    usable_mask: np.ndarray
    #: (n_faces, 2) int64: first column and row of the face's repeat window
    window: np.ndarray


def face_frames(mesh, domains):
    """The :class:`FaceFrames` of ``mesh`` with each face in its domain's texel units.

    Parameters
    ----------
    mesh : UVMesh
    domains : sequence of Domain
        Every face in exactly one.

    Returns
    -------
    FaceFrames
    """
    n = mesh.n_faces
    size = np.ones((n, 2))
    offset = np.zeros((n, 2))
    for d in domains:
        size[d.faces] = (d.width, d.height)
        offset[d.faces] = d.offset
    fj = face_jacobians(mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, size)
    usable = ~(fj.degenerate_uv_mask | fj.degenerate_3d_mask)
    jac = np.where(usable[:, None, None], fj.jacobian, 0.0)
    lam1 = singular_values(jac)[0]
    q = (mesh.uv[mesh.uv_faces] - offset[:, None, :]) * size[:, None, :]
    window = np.ceil(q.min(axis=1) - 0.5).astype(np.int64)
    return FaceFrames(
        np.ascontiguousarray(q), np.ascontiguousarray(mesh.vertices[mesh.faces]),
        np.ascontiguousarray(jac), np.ascontiguousarray(lam1), usable, window,
    )  # fmt: skip


def bake_domain(frames, domain, signal):
    """Bake ``signal`` into one texture domain.

    Parameters
    ----------
    frames : FaceFrames
    domain : Domain
    signal : Signal

    Returns
    -------
    values : (H, W) float32 array
        The signal at each texel's point; 0 where no face covers the texel.
    owner : (H, W) int32 array
        The face whose point the texel holds, -1 where none.
    """
    values = np.zeros((domain.height, domain.width), dtype=np.float32)
    owner = np.full((domain.height, domain.width), -1, dtype=np.int32)
    faces = bakeable_faces(frames, domain)
    _bake_faces(
        frames.texel_corners, frames.corners, frames.jacobian, frames.window,
        np.ascontiguousarray(faces, dtype=np.int64), bool(domain.wrap),
        signal.wave_vectors, signal.phases, signal.amplitudes, values, owner,
    )  # fmt: skip
    return values, owner


def bakeable_faces(frames, domain):
    """The domain's faces a bake writes: both triangles with an area, and (wrapping
    domains) UVs spanning less than a whole repeat of the texture."""
    faces = domain.faces[frames.usable_mask[domain.faces]]
    if domain.wrap and len(faces):
        extent = np.ptp(frames.texel_corners[faces], axis=1)  # (n, 2) texels
        faces = faces[(extent[:, 0] < domain.width) & (extent[:, 1] < domain.height)]
    return np.ascontiguousarray(faces, dtype=np.int64)


#: a row's first candidate is reached by stepping from the face's reference column when it
#: is at most this many texels away, by a fresh cosine and sine per wave otherwise
_MAX_STEPS = 32


@njit(cache=True)
def _edge(q, k, x, y):
    """Edge function of the edge opposite corner ``k`` at ``(x, y)``: twice the signed area
    of ``(q[k+1], q[k+2], (x, y))``."""
    a = (k + 1) % 3
    b = (k + 2) % 3
    return (q[b, 0] - q[a, 0]) * (y - q[a, 1]) - (q[b, 1] - q[a, 1]) * (x - q[a, 0])


@njit(cache=True)
def _bake_faces(q_all, p_all, jac_all, window, faces, wrap, kvec, phase, amp, values, owner):
    height, width = values.shape
    n_waves = phase.shape[0]
    two_pi = 2.0 * math.pi
    row_re = np.empty(n_waves)
    row_im = np.empty(n_waves)
    re = np.empty(n_waves)
    im = np.empty(n_waves)
    step_s_re = np.empty(n_waves)
    step_s_im = np.empty(n_waves)
    step_t_re = np.empty(n_waves)
    step_t_im = np.empty(n_waves)
    for f in faces:
        q = q_all[f]
        d = (q[1, 0] - q[0, 0]) * (q[2, 1] - q[0, 1]) - (q[1, 1] - q[0, 1]) * (q[2, 0] - q[0, 0])
        sign = 1.0 if d > 0 else -1.0
        xmin = min(q[0, 0], min(q[1, 0], q[2, 0]))
        xmax = max(q[0, 0], max(q[1, 0], q[2, 0]))
        ymin = min(q[0, 1], min(q[1, 1], q[2, 1]))
        ymax = max(q[0, 1], max(q[1, 1], q[2, 1]))
        t_lo = np.int64(math.ceil(ymin - 0.5))
        t_hi = np.int64(math.floor(ymax - 0.5))
        s_first = np.int64(math.ceil(xmin - 0.5)) - 1
        s_last = np.int64(math.floor(xmax - 0.5)) + 1
        if wrap:  # the face spans less than a repeat: its window holds it whole
            t_lo = window[f, 1]
            t_hi = min(t_hi, t_lo + height - 1)
            s_first = window[f, 0]
            s_last = min(s_last, s_first + width - 1)
        else:
            t_lo = max(t_lo, 0)
            t_hi = min(t_hi, height - 1)
            s_first = max(s_first, 0)
            s_last = min(s_last, width - 1)
        if t_lo > t_hi or s_first > s_last:
            continue
        # the texel centre (s_first + ½, t_lo + ½) and one texel step along s and t, per wave
        px, py, pz = p_all[f, 0, 0], p_all[f, 0, 1], p_all[f, 0, 2]
        dx = s_first + 0.5 - q[0, 0]
        dy = t_lo + 0.5 - q[0, 1]
        bx = px + jac_all[f, 0, 0] * dx + jac_all[f, 0, 1] * dy
        by = py + jac_all[f, 1, 0] * dx + jac_all[f, 1, 1] * dy
        bz = pz + jac_all[f, 2, 0] * dx + jac_all[f, 2, 1] * dy
        for i in range(n_waves):
            kx, ky, kz = two_pi * kvec[i, 0], two_pi * kvec[i, 1], two_pi * kvec[i, 2]
            a = kx * bx + ky * by + kz * bz + phase[i]
            row_re[i] = math.cos(a)
            row_im[i] = math.sin(a)
            a = kx * jac_all[f, 0, 0] + ky * jac_all[f, 1, 0] + kz * jac_all[f, 2, 0]
            step_s_re[i] = math.cos(a)
            step_s_im[i] = math.sin(a)
            a = kx * jac_all[f, 0, 1] + ky * jac_all[f, 1, 1] + kz * jac_all[f, 2, 1]
            step_t_re[i] = math.cos(a)
            step_t_im[i] = math.sin(a)
        for t in range(t_lo, t_hi + 1):
            if t > t_lo:
                _rotate(row_re, row_im, step_t_re, step_t_im)
            y = t + 0.5
            # the row's span from the three half-planes sign·edge_k(x, y) >= 0 (linear in x)
            lo = -math.inf
            hi = math.inf
            empty = False
            for k in range(3):
                a_i = (k + 1) % 3
                b_i = (k + 2) % 3
                slope = -sign * (q[b_i, 1] - q[a_i, 1])  # d(sign·edge)/dx
                value0 = sign * _edge(q, k, 0.0, y)
                if slope > 0:
                    lo = max(lo, -value0 / slope)
                elif slope < 0:
                    hi = min(hi, -value0 / slope)
                elif value0 < 0:
                    empty = True
            if empty or not lo <= hi:
                continue
            s_lo = max(np.int64(math.ceil(lo - 0.5)) - 1, s_first)
            s_hi = min(np.int64(math.floor(hi - 0.5)) + 1, s_last)
            if s_lo > s_hi:
                continue
            steps = s_lo - s_first
            if steps <= _MAX_STEPS:
                for i in range(n_waves):
                    re[i] = row_re[i]
                    im[i] = row_im[i]
                for _ in range(steps):
                    _rotate(re, im, step_s_re, step_s_im)
            else:
                dx = s_lo + 0.5 - q[0, 0]
                dy = y - q[0, 1]
                bx = px + jac_all[f, 0, 0] * dx + jac_all[f, 0, 1] * dy
                by = py + jac_all[f, 1, 0] * dx + jac_all[f, 1, 1] * dy
                bz = pz + jac_all[f, 2, 0] * dx + jac_all[f, 2, 1] * dy
                for i in range(n_waves):
                    a = two_pi * (kvec[i, 0] * bx + kvec[i, 1] * by + kvec[i, 2] * bz) + phase[i]
                    re[i] = math.cos(a)
                    im[i] = math.sin(a)
            tt = t % height if wrap else t
            for s in range(s_lo, s_hi + 1):
                x = s + 0.5
                inside = True
                for k in range(3):
                    if sign * _edge(q, k, x, y) < 0:
                        inside = False
                if inside:
                    ss = s % width if wrap else s
                    if owner[tt, ss] < 0:
                        values[tt, ss] = _dot(amp, re)
                        owner[tt, ss] = f
                if s < s_hi:
                    _rotate(re, im, step_s_re, step_s_im)


@njit(cache=True, fastmath={"reassoc", "contract", "nsz"})
def _dot(a, b):
    """``Σ a_i b_i``, summed in SIMD lanes (the order is fixed by the compiled code)."""
    v = 0.0
    for i in range(a.shape[0]):
        v += a[i] * b[i]
    return v


@njit(cache=True)
def _rotate(re, im, c, s):
    """``(re + i·im) *= (c + i·s)``, elementwise."""
    for i in range(re.shape[0]):
        r = re[i] * c[i] - im[i] * s[i]
        im[i] = re[i] * s[i] + im[i] * c[i]
        re[i] = r


def bake_reference(frames, domain, signal):
    """:func:`bake_domain` the slow way: every texel centre against every face (numpy).

    The independent oracle of the tests: barycentric coordinates from the same
    edge functions, the point by barycentric interpolation of the 3D corners,
    and a cosine per wave.  O(texels × faces): small inputs only.
    """
    h, w = domain.height, domain.width
    values = np.zeros((h, w), dtype=np.float32)
    owner = np.full((h, w), -1, dtype=np.int32)
    faces = bakeable_faces(frames, domain)
    for f in faces:  # lowest index first: a texel keeps its first face
        q = frames.texel_corners[f]
        d = (q[1, 0] - q[0, 0]) * (q[2, 1] - q[0, 1]) - (q[1, 1] - q[0, 1]) * (q[2, 0] - q[0, 0])
        sign = 1.0 if d > 0 else -1.0
        if domain.wrap:
            s0, t0 = frames.window[f]
            s = np.arange(s0, s0 + w)
            t = np.arange(t0, t0 + h)
        else:
            s, t = np.arange(w), np.arange(h)
        x, y = np.meshgrid(s + 0.5, t + 0.5)
        e = []
        for k in range(3):
            a, b = q[(k + 1) % 3], q[(k + 2) % 3]
            e.append((b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]))
        inside = (sign * e[0] >= 0) & (sign * e[1] >= 0) & (sign * e[2] >= 0)
        ss, tt = np.meshgrid(s % w, t % h)
        free = inside & (owner[tt, ss] < 0)
        if not free.any():
            continue
        bary = np.stack([e[0][free], e[1][free], e[2][free]], axis=1) / d
        points = bary @ frames.corners[f]
        k2pi = 2.0 * math.pi * signal.wave_vectors
        v = np.cos(points @ k2pi.T + signal.phases) @ signal.amplitudes
        values[tt[free], ss[free]] = v
        owner[tt[free], ss[free]] = f
    return values, owner
