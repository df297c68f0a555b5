"""The weld by sorting: ids of equal rows with ``np.unique``, below :mod:`.charts` (whose
numpy path it is) and :mod:`._chartsnb` (whose hashing falls back to it)."""

from __future__ import annotations

import numpy as np

__all__ = ["weld_by_sort"]


def weld_by_sort(points):
    """:func:`sampeff.charts.weld_by_value` by sorting the rows (``O(n log n)``): ids
    numbered by first occurrence, ``-0.0`` equal to ``0.0``.

    Parameters
    ----------
    points : (n, d) float array

    Returns
    -------
    ids : (n,) int64 array
    n_distinct : int
    """
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64) + 0.0)  # -0.0 -> 0.0
    if len(pts) == 0:
        return np.zeros(0, dtype=np.int64), 0
    rows = pts.view(np.dtype((np.void, pts.dtype.itemsize * pts.shape[1]))).ravel()
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    # renumber by first occurrence so ids are stable under np.unique's byte order
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[inverse.ravel()].astype(np.int64), int(len(first))
