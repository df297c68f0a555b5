"""Reconstruction: the baked texture sampled through the layout's UVs, as a renderer does.

Sample points are drawn uniformly by 3D area (a face with probability ∝ its
area, then uniform barycentric coordinates), from a seeded generator.  Each
point's texture coordinates (its face's UVs, interpolated) are looked up in
the texture with a separable filter, with texel centres at ``+½``
(:data:`FILTERS`):

- ``bilinear`` -- the 2×2 texels around the point, weights ``1 - t`` and ``t``;
- ``bicubic`` -- 4×4 texels, Keys' cubic convolution with ``a = -½``
  (Catmull-Rom: interpolating, exact on quadratics);
- ``lanczos`` -- 6×6 texels, ``sinc(x)·sinc(x/3)``, normalized per axis.

Footprint texels outside the texture are clamped to its edge, or wrap
around on a domain whose UVs repeat; with ``ideal`` seams they are replaced
by the face's continuation instead (:mod:`sampeff.bake._seams`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._backend import njit
from ._seams import ideal_texel

__all__ = ["FILTERS", "SamplePoints", "filter_weights", "reconstruct", "sample_points"]

#: reconstruction filters
FILTERS = ("bilinear", "bicubic", "lanczos")
#: taps per axis of each filter
_TAPS = {"bilinear": 2, "bicubic": 4, "lanczos": 6}


class SamplePoints(NamedTuple):
    """Points on the surface: a face and barycentric coordinates each."""

    #: (n,) int64
    face: np.ndarray
    #: (n, 3) float64, rows summing to 1
    barycentric: np.ndarray


def sample_points(area, face_mask, n, rng):
    """``n`` points uniform by area over the faces of ``face_mask``.

    Parameters
    ----------
    area : (n_faces,) float array
        3D area of each face.
    face_mask : (n_faces,) bool array
        Faces to draw from (at least one with positive area).
    n : int
    rng : numpy.random.Generator

    Returns
    -------
    SamplePoints

    Examples
    --------
    >>> p = sample_points(np.array([1.0, 0.0, 3.0]), np.ones(3, bool), 4000,
    ...                   np.random.default_rng(0))
    >>> sorted(set(p.face.tolist())), round(float((p.face == 2).mean()), 2)
    ([0, 2], 0.75)
    """
    weight = np.where(face_mask, np.asarray(area, dtype=np.float64), 0.0)
    cum = np.cumsum(weight)
    u = rng.random(n) * cum[-1]
    # "right": a draw on a boundary goes to the next face, never to a zero-area one before it;
    # sorted by face, so that the texture is read in the layout's order (the draws stay iid)
    face = np.sort(np.minimum(np.searchsorted(cum, u, side="right"), len(cum) - 1))
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    bary = np.stack([1.0 - s, s * (1.0 - r2), s * r2], axis=1)
    return SamplePoints(face.astype(np.int64), bary)


def filter_weights(name, t):
    """Per-axis weights of a filter at fractional offsets ``t`` in [0, 1) (numpy reference).

    The taps are at offsets ``-(taps/2 - 1) .. taps/2`` from ``floor(x - ½)``.

    Examples
    --------
    >>> filter_weights("bilinear", np.array([0.25])).tolist()
    [[0.75, 0.25]]
    >>> filter_weights("bicubic", np.array([0.0])).tolist()
    [[0.0, 1.0, 0.0, 0.0]]
    """
    t = np.asarray(t, dtype=np.float64)[:, None]
    taps = _TAPS[name]
    offsets = np.arange(-(taps // 2 - 1), taps // 2 + 1, dtype=np.float64)[None, :]
    x = np.abs(offsets - t)
    if name == "bilinear":
        return np.maximum(1.0 - x, 0.0)
    if name == "bicubic":
        a = -0.5
        near = ((a + 2) * x - (a + 3)) * x * x + 1
        far = ((a * x - 5 * a) * x + 8 * a) * x - 4 * a
        return np.where(x <= 1, near, np.where(x < 2, far, 0.0))
    w = np.sinc(x) * np.sinc(x / 3.0)
    return w / w.sum(axis=1, keepdims=True)


@njit(cache=True)
def _weights(filt, t, w):
    """Per-axis weights of filter ``filt`` (0 bilinear, 1 bicubic, 2 lanczos) into ``w``."""
    if filt == 0:
        w[0] = 1.0 - t
        w[1] = t
    elif filt == 1:
        a = -0.5
        for k in range(4):
            x = abs(k - 1 - t)
            if x <= 1.0:
                w[k] = ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0
            elif x < 2.0:
                w[k] = ((a * x - 5.0 * a) * x + 8.0 * a) * x - 4.0 * a
            else:
                w[k] = 0.0
    else:
        total = 0.0
        for k in range(6):
            x = k - 2 - t
            if x == 0.0:
                w[k] = 1.0
            else:
                px = math.pi * x
                w[k] = 3.0 * math.sin(px) * math.sin(px / 3.0) / (px * px)
            total += w[k]
        for k in range(6):
            w[k] /= total


@njit(cache=True)
def _reconstruct(tex, owner, wrap, ideal, filt, face, qs, q_all, p_all, jac_all, window, lam1,
                 kvec, phase, amp, out):  # fmt: skip
    height, width = tex.shape
    taps = 2 if filt == 0 else (4 if filt == 1 else 6)
    first = -(taps // 2 - 1)
    wx = np.empty(taps)
    wy = np.empty(taps)
    replaced = 0
    for n in range(face.shape[0]):
        f = face[n]
        x = qs[n, 0] - 0.5
        y = qs[n, 1] - 0.5
        i0 = math.floor(x)
        j0 = math.floor(y)
        _weights(filt, x - i0, wx)
        _weights(filt, y - j0, wy)
        i0 = np.int64(i0) + first
        j0 = np.int64(j0) + first
        v = 0.0
        for b in range(taps):
            j = j0 + b
            row = 0.0
            for a in range(taps):
                i = i0 + a
                if ideal and not wrap and 0 <= i < width and 0 <= j < height and owner[j, i] == f:
                    value = np.float64(tex[j, i])  # the face's own texel: nothing to check
                elif ideal:
                    value, was = ideal_texel(i, j, f, tex, owner, wrap, q_all, p_all, jac_all,
                                             window, lam1, kvec, phase, amp)  # fmt: skip
                    replaced += was
                elif wrap:
                    value = np.float64(tex[j % height, i % width])
                else:
                    value = np.float64(tex[min(max(j, 0), height - 1), min(max(i, 0), width - 1)])
                row += wx[a] * value
            v += wy[b] * row
        out[n] = v
    return replaced


def reconstruct(texture, owner, frames, domain, points, texel_xy, signal, *, filter, ideal):
    """The texture read at ``points`` with a filter: a float64 value per point.

    Parameters
    ----------
    texture : (H, W) float32 array
        Baked (and, for ``dilate``, dilated) values.
    owner : (H, W) int32 array
        Faces of the texels (from the bake; used by ``ideal``).
    frames : FaceFrames
    domain : Domain
    points : SamplePoints
        On faces of ``domain``.
    texel_xy : (n, 2) float64 array
        The points' texel coordinates in their face's domain (unwrapped).
    signal : Signal
        Needed by ``ideal``: replaced texels take its value at the continuation.
    filter : {"bilinear", "bicubic", "lanczos"}
    ideal : bool
        Ideal seams (else the texture is read as it is).

    Returns
    -------
    values : (n,) float64 array
    replaced : int
        Footprint texels the ideal treatment replaced.
    """
    out = np.empty(len(points.face))
    replaced = _reconstruct(
        texture, owner, bool(domain.wrap), bool(ideal), FILTERS.index(filter),
        np.ascontiguousarray(points.face), np.ascontiguousarray(texel_xy),
        frames.texel_corners, frames.corners, frames.jacobian, frames.window, frames.lambda1,
        signal.wave_vectors, signal.phases, signal.amplitudes, out,
    )  # fmt: skip
    return out, int(replaced)
