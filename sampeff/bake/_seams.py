"""Seam treatments: what the filter reads beyond a face's own texels.

A filter's footprint around a sample reaches texels the sampled face did not
bake: across a chart's border, into the gutter, off the texture.  Two
treatments, always reported apart (:data:`SEAM_MODES`):

- ``dilate`` -- what a baker gives: every uncovered texel within ``gutter``
  texels (Euclidean) of a covered one takes the value of the nearest covered
  texel; texels farther away keep the background value 0 (the signal's
  mean).  The footprint then reads whatever lies there: a neighbouring
  chart, the gutter, the clamped edge.  Dilation does not wrap around the
  texture's edges, as most bakers' does not.
- ``ideal`` -- what the sampling theory models, a face continued beyond its
  edges: a footprint texel that is uncovered, off the texture, or not the
  continuation of the looked-up face is replaced by the signal at that
  continuation.  The continuation of face ``f`` at texel ``(i, j)`` (in
  ``f``'s own, unwrapped texel coordinates) is the point ``c`` of ``f``'s
  affine map extended to the texel's centre; the stored texel is that
  continuation when its baked point lies within half a texel of ``c``,
  half a texel being ``λ1(f)/2``, half of ``f``'s longest texel step.  A
  neighbouring face of the same chart continues ``f`` to within the
  change of its Jacobian and its bend over a few texels; another chart's
  texel lies elsewhere on the surface.  The replacement is rounded to
  float32, as a stored texel is.  On a face far thinner than a texel the
  continuation reaches far along its plane: the ideal treatment then shows
  that face's undersampling, which a dilated bake hides behind its
  neighbours' texels.
"""

from __future__ import annotations

import math

import numpy as np

from .._backend import njit

__all__ = ["DEFAULT_GUTTER", "SEAM_MODES", "dilated", "dilation_source", "ideal_texel"]

#: seam treatments
SEAM_MODES = ("ideal", "dilate")
#: texels of dilation around the charts (Blender's default bake margin)
DEFAULT_GUTTER = 16


def dilation_source(owner, gutter=DEFAULT_GUTTER):
    """The texel each texel takes its value from under dilation.

    Parameters
    ----------
    owner : (H, W) int array
        Face of each texel, -1 where uncovered (from the bake).
    gutter : int
        Largest distance, in texels, from a covered texel that dilation fills.

    Returns
    -------
    (H·W,) int64 array
        Flat index of the source texel: itself where covered, the nearest
        covered texel within ``gutter``, -1 beyond (the background).

    Notes
    -----
    The exact Euclidean distance transform of Felzenszwalb & Huttenlocher
    (nearest covered texel in each column, then the lower envelope of
    parabolas along each row), compiled: linear in the texels.  Of several
    covered texels at the same distance, the one found first (lowest row in
    the column pass, lowest column in the envelope) is the source.

    Examples
    --------
    >>> owner = np.array([[-1, 5, -1, -1, -1]])
    >>> dilation_source(owner, 2).tolist()
    [1, 1, 1, 1, -1]
    """
    owner = np.ascontiguousarray(owner)
    h, w = owner.shape
    source = np.empty(h * w, dtype=np.int64)
    _nearest_covered(owner, float(gutter) ** 2, source)
    return source


@njit(cache=True)
def _nearest_covered(owner, max_d2, source):
    h, w = owner.shape
    far = np.int64(h + w + 1)  # farther than any texel: no covered texel in the column
    gap = np.empty((h, w), dtype=np.int32)  # rows to the nearest covered texel of the column
    near_row = np.empty((h, w), dtype=np.int32)
    last = np.full(w, -1, dtype=np.int64)
    for r in range(h):  # row by row, downwards then upwards: memory order
        for c in range(w):
            if owner[r, c] >= 0:
                last[c] = r
            if last[c] >= 0:
                gap[r, c] = r - last[c]
                near_row[r, c] = last[c]
            else:
                gap[r, c] = far
                near_row[r, c] = -1
    last[:] = -1
    for r in range(h - 1, -1, -1):
        for c in range(w):
            if owner[r, c] >= 0:
                last[c] = r
            if last[c] >= 0 and last[c] - r < gap[r, c]:
                gap[r, c] = last[c] - r
                near_row[r, c] = last[c]
    sites = np.empty(w, dtype=np.int64)
    bounds = np.empty(w + 1)
    for r in range(h):
        # lower envelope of the parabolas (x - j)² + gap(j)² over the columns j with a site
        k = -1
        for j in range(w):
            if gap[r, j] >= far:
                continue
            fj = float(gap[r, j]) ** 2
            while k >= 0:
                i = sites[k]
                fi = float(gap[r, i]) ** 2
                cross = ((fj + j * j) - (fi + i * i)) / (2.0 * (j - i))
                if cross <= bounds[k]:
                    k -= 1
                else:
                    break
            k += 1
            sites[k] = j
            if k == 0:
                bounds[k] = -math.inf
            else:
                i = sites[k - 1]
                fi = float(gap[r, i]) ** 2
                bounds[k] = ((fj + j * j) - (fi + i * i)) / (2.0 * (j - i))
        if k < 0:
            for x in range(w):
                source[r * w + x] = -1
            continue
        bounds[k + 1] = math.inf
        m = 0
        for x in range(w):
            while bounds[m + 1] < x:
                m += 1
            j = sites[m]
            d2 = float((x - j) * (x - j)) + float(gap[r, j]) ** 2
            if d2 <= max_d2:
                source[r * w + x] = np.int64(near_row[r, j]) * w + j
            else:
                source[r * w + x] = -1


def dilated(values, source):
    """``values`` with each texel replaced by its :func:`dilation_source` (0 where -1).

    Examples
    --------
    >>> dilated(np.array([[0.0, 2.0, 0.0]], dtype=np.float32), np.array([1, 1, -1])).tolist()
    [[2.0, 2.0, 0.0]]
    """
    flat = np.asarray(values).ravel()
    out = np.where(source >= 0, flat[np.maximum(source, 0)], 0).astype(flat.dtype)
    return out.reshape(np.shape(values))


@njit(cache=True)
def signal_at(x, y, z, kvec, phase, amp):
    """The signal ``Σ a cos(2π k·p + φ)`` at one point."""
    v = 0.0
    two_pi = 2.0 * math.pi
    for i in range(phase.shape[0]):
        v += amp[i] * math.cos(two_pi * (kvec[i, 0] * x + kvec[i, 1] * y + kvec[i, 2] * z)
                               + phase[i])  # fmt: skip
    return v


@njit(cache=True)
def ideal_texel(i, j, f, tex, owner, wrap, q_all, p_all, jac_all, window, lam1, kvec, phase, amp):
    """The value the ideal treatment reads at footprint texel ``(i, j)`` of face ``f``.

    ``(i, j)`` is in ``f``'s own texel coordinates (not wrapped).  Returns
    ``(value, replaced)``.
    """
    height, width = tex.shape
    if wrap:
        ii = i % width
        jj = j % height
    else:
        ii = i
        jj = j
    # the continuation of f at the texel's centre
    dx = i + 0.5 - q_all[f, 0, 0]
    dy = j + 0.5 - q_all[f, 0, 1]
    cx = p_all[f, 0, 0] + jac_all[f, 0, 0] * dx + jac_all[f, 0, 1] * dy
    cy = p_all[f, 0, 1] + jac_all[f, 1, 0] * dx + jac_all[f, 1, 1] * dy
    cz = p_all[f, 0, 2] + jac_all[f, 2, 0] * dx + jac_all[f, 2, 1] * dy
    keep = False
    if 0 <= ii < width and 0 <= jj < height:
        g = owner[jj, ii]
        if g == f and not wrap:
            keep = True  # the face's own texel: its baked point is c
        elif g >= 0:
            # the baked point of g at this texel, in g's window of the texture's repeats
            if wrap:
                s = window[g, 0] + (ii - window[g, 0]) % width
                t = window[g, 1] + (jj - window[g, 1]) % height
            else:
                s = ii
                t = jj
            ex = s + 0.5 - q_all[g, 0, 0]
            ey = t + 0.5 - q_all[g, 0, 1]
            bx = p_all[g, 0, 0] + jac_all[g, 0, 0] * ex + jac_all[g, 0, 1] * ey - cx
            by = p_all[g, 0, 1] + jac_all[g, 1, 0] * ex + jac_all[g, 1, 1] * ey - cy
            bz = p_all[g, 0, 2] + jac_all[g, 2, 0] * ex + jac_all[g, 2, 1] * ey - cz
            half = 0.5 * lam1[f]
            keep = bx * bx + by * by + bz * bz <= half * half
    if keep:
        return np.float64(tex[jj, ii]), False
    return np.float64(np.float32(signal_at(cx, cy, cz, kvec, phase, amp))), True
