"""Scales across charts: equal p99 Γ, equal worst Γ, or the L² optimum (DESIGN §2).

Scaling chart ``c`` by ``s_c`` divides its Γ by ``s_c`` and multiplies its UV
area by ``s_c²``.  With ``g_c`` the objective's statistic of Γ on the chart
(its maximum, 99th area percentile or area rms, after its affine map) and
``a_c`` its UV area:

- ``inf`` and ``p99``: ``s_c ∝ g_c``, so every chart reaches the same worst
  (or 99th-percentile) Γ: the paper's matched spectral radii.  The layout
  then needs ``M = Σ_c g_c² a_c / u`` at utilization ``u``;
- ``2``: ``s_c² ∝ √(w_c G_c / a_c)`` (``w_c`` the chart's share of the surface,
  ``G_c = g_c²`` its mean Γ²), giving ``M_2 = (Σ_c √(a_c w_c G_c))² / u``.

Locked charts keep their input size relative to the others: the free charts
are scaled to the objective's value over the free charts of the input, so a
locked chart keeps its density ratio to them.  With ``2`` the free charts'
common factor is the one that minimizes ``M_2`` with the locked ones fixed.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["chart_scales", "predicted_requirement"]


def chart_scales(stat, uv_area, area_3d, objective, fixed, reference):
    """The scale of every chart (1 = its input size, after its det-1 map).

    Parameters
    ----------
    stat : (n_charts,) float array
        Objective statistic of Γ of each chart at scale 1 (rms Γ for ``2``).
    uv_area : (n_charts,) float array
        UV area of each chart at scale 1 (texels²).
    area_3d : (n_charts,) float array
    objective : {"p99", "inf", "2"}
    fixed : (n_charts,) bool array
        Charts whose scale stays 1 (locked, or without scorable faces).
    reference : float
        The Γ the free charts are scaled to for ``inf`` and ``p99`` (the
        input's value over the free charts); for ``2`` the free charts'
        rms Γ when nothing is fixed.

    Returns
    -------
    scales : (n_charts,) float array

    Examples
    --------
    Two isometric charts, one at twice the other's density: both get the
    coarser one.

    >>> chart_scales(np.array([0.5, 1.0]), np.array([4.0, 1.0]), np.array([1.0, 1.0]),
    ...              "inf", np.array([False, False]), 1.0)
    array([0.5, 1. ])
    """
    stat = np.asarray(stat, dtype=np.float64)
    fixed = np.asarray(fixed, dtype=bool)
    free = ~fixed & (stat > 0)
    s = np.ones(len(stat))
    if not free.any():
        return s
    if objective in ("inf", "p99"):
        s[free] = stat[free] / reference
        return s
    w = area_3d / area_3d.sum()
    with np.errstate(divide="ignore", invalid="ignore"):
        shape = np.sqrt(np.sqrt(w * stat * stat / uv_area))  # s_c up to a common factor
    shape = np.where(free & np.isfinite(shape) & (shape > 0), shape, 1.0)
    p = float((np.sqrt(w * stat * stat * uv_area))[free].sum())
    locked_area = float(uv_area[fixed].sum())
    locked_g2 = float((w * stat * stat)[fixed].sum())
    if locked_area > 0 and locked_g2 > 0 and p > 0:
        kappa = math.sqrt(locked_area * p / (p * locked_g2))  # minimizes (κP + L)(P/κ + R)
        s[free] = shape[free] * math.sqrt(kappa)
    else:
        # no constraint: the free charts' rms Γ equals the reference
        rms = math.sqrt(float((w * stat * stat / shape**2)[free].sum() / w[free].sum()))
        s[free] = shape[free] * rms / reference
    return s


def predicted_requirement(stat, uv_area, area_3d, scales, objective, utilization):
    """The requirement of charts at ``scales`` packed at ``utilization``.

    ``(Σ_c s_c² a_c / u) · S``, with ``S`` the largest ``(g_c / s_c)²`` for
    ``inf`` and ``p99`` (exact for ``inf``; for ``p99`` exact when the charts'
    99th percentiles are equal) and the area mean of ``G_c / s_c²`` for ``2``.

    Examples
    --------
    >>> predicted_requirement(np.array([0.5, 1.0]), np.array([4.0, 1.0]), np.ones(2),
    ...                       np.array([0.5, 1.0]), "inf", 1.0)
    2.0
    """
    if not utilization > 0:
        return math.nan
    texels = float((scales * scales * uv_area).sum()) / utilization
    with np.errstate(divide="ignore", invalid="ignore"):
        g2 = np.where(scales > 0, (stat / scales) ** 2, 0.0)
    if objective in ("inf", "p99"):
        return texels * float(g2.max())
    w = area_3d / area_3d.sum()
    return texels * float((w * g2).sum())
