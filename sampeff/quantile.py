"""Area-weighted quantiles and the share of ``M_2`` that the worst faces hold.

The percentiles of :mod:`sampeff.aggregate` (``M_p99``, ``M_bilinear``, ``density_p01``) are
quantiles of per-face values weighted by the faces' 3D area.
"""

from __future__ import annotations

import math

import numpy as np

from ._backend import use_compiled as _compiled

__all__ = ["area_weighted_quantile", "top_share"]


def area_weighted_quantile(values, weights, q, *, backend="auto"):
    """Smallest value whose faces, with all smaller ones, hold a share ``q`` of the weight.

    Parameters
    ----------
    values, weights : (n,) float arrays
    q : float in [0, 1]
    backend : {"auto", "numpy", "compiled"}
        ``numpy`` sorts; ``compiled`` (``auto`` from :data:`COMPILED_MIN_FACES`
        on) selects in expected linear time.  The value is the same unless
        ``q · Σ weights`` lies within rounding of a cumulative boundary.

    Returns
    -------
    float
        NaN when the total weight is zero.

    Examples
    --------
    >>> area_weighted_quantile([1.0, 2.0, 3.0], [1.0, 1.0, 98.0], 0.01)
    1.0
    >>> area_weighted_quantile([1.0, 2.0, 3.0], [1.0, 1.0, 98.0], 0.99)
    3.0
    """
    values = np.asarray(values, dtype=np.float64)
    weights = np.asarray(weights, dtype=np.float64)
    if _compiled(backend, len(values)):
        from ._aggregatenb import weighted_select

        return weighted_select(values, weights, q)
    keep = weights > 0
    values, weights = values[keep], weights[keep]
    if len(values) == 0:
        return math.nan
    order = np.argsort(values, kind="stable")
    cum = np.cumsum(weights[order])
    k = int(np.searchsorted(cum, q * cum[-1], side="left"))
    return float(values[order[min(k, len(order) - 1)]])


def top_share(gamma, area, share=0.001, *, backend="auto"):
    """Share of ``Σ A Γ²`` carried by the worst ``share`` of surface area.

    The face that crosses the threshold counts with the fraction of its area
    inside it.  ``backend``: ``compiled`` (``auto`` from
    :data:`COMPILED_MIN_FACES` on) sorts only the faces of the worst ``share``,
    found by selection; ``numpy`` sorts all.  Same result to rounding.

    Examples
    --------
    One small face with a huge stretch carries nearly all of the sum:

    >>> round(top_share(np.array([100.0, 1.0]), np.array([0.001, 0.999])), 4)
    0.9092
    """
    gamma = np.asarray(gamma, dtype=np.float64)
    area = np.asarray(area, dtype=np.float64)
    contrib = area * gamma * gamma
    total = contrib.sum()
    if not total > 0 or not np.isfinite(total):
        return math.nan
    if _compiled(backend, len(gamma)):
        from ._aggregatenb import top_candidates

        cand = top_candidates(gamma, area, share)
        order = cand[np.argsort(-gamma[cand], kind="stable")]
        cum = np.cumsum(area[order])
        limit = share * float(area.sum())
        k = int(np.searchsorted(cum, limit, side="left"))
        if k < len(order):  # else rounding left the prefix short: sort everything
            full = contrib[order[:k]].sum()
            before = cum[k - 1] if k else 0.0
            frac = (limit - before) / area[order[k]] if area[order[k]] > 0 else 0.0
            return float((full + frac * contrib[order[k]]) / total)
    order = np.argsort(-gamma, kind="stable")
    cum = np.cumsum(area[order])
    limit = share * cum[-1]
    k = int(np.searchsorted(cum, limit, side="left"))
    k = min(k, len(order) - 1)
    full = contrib[order[:k]].sum()
    before = cum[k - 1] if k else 0.0
    frac = (limit - before) / area[order[k]] if area[order[k]] > 0 else 0.0
    return float((full + frac * contrib[order[k]]) / total)
