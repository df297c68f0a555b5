"""Compiled outline triangulation for the packer's stand-ins (:mod:`sampeff.optimize._pack`).

Ear clipping of one simple polygon, counter-clockwise: a vertex is an ear
when its corner turns left (or goes straight) and no other vertex of the
polygon lies in its triangle; the ear is cut off and the search goes on from
its successor.  Quadratic in the polygon's vertices, which is a chart's
outline, not its faces.
"""

from __future__ import annotations

import numpy as np

from .._backend import njit

__all__ = ["ear_clip"]


@njit(cache=True, inline="always")
def _cross(ax, ay, bx, by, cx, cy):  # pragma: no cover - compiled
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def ear_clip(x, y):  # pragma: no cover - compiled
    """Triangles ``(n - 2, 3)`` (indices into the polygon) of a counter-clockwise simple
    polygon ``x, y``; an empty array when no ear is found (a clockwise polygon).  A
    self-intersecting polygon may be clipped all the same: callers compare the
    triangles' area with the polygon's."""
    n = x.shape[0]
    out = np.empty((max(n - 2, 0), 3), dtype=np.int64)
    if n < 3:
        return out[:0]
    nxt = np.empty(n, dtype=np.int64)
    prv = np.empty(n, dtype=np.int64)
    for i in range(n):
        nxt[i] = (i + 1) % n
        prv[i] = (i - 1) % n
    left = n
    count = 0
    i = 0
    miss = 0
    while left > 3:
        if miss > left:
            return out[:0]  # no ear: not simple, or wound the other way
        p, q = prv[i], nxt[i]
        turn = _cross(x[p], y[p], x[i], y[i], x[q], y[q])
        ear = turn >= 0.0
        if ear and turn > 0.0:
            j = nxt[q]
            while j != p:
                # inside or on the triangle p, i, q (a vertex of the outline touching it)
                if (
                    _cross(x[p], y[p], x[i], y[i], x[j], y[j]) >= 0.0
                    and _cross(x[i], y[i], x[q], y[q], x[j], y[j]) >= 0.0
                    and _cross(x[q], y[q], x[p], y[p], x[j], y[j]) >= 0.0
                ):
                    ear = False
                    break
                j = nxt[j]
        if ear:
            out[count, 0], out[count, 1], out[count, 2] = p, i, q
            count += 1
            nxt[p], prv[q] = q, p
            left -= 1
            i = q
            miss = 0
        else:
            i = nxt[i]
            miss += 1
    p, q = prv[i], nxt[i]
    out[count, 0], out[count, 1], out[count, 2] = p, i, q
    return out[: count + 1]
