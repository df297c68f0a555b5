"""Per-chart figures: every chart's own, and the requirements of the layout's best packing.

A chart's figures (3D and UV area, RMS and maximum Γ, isotropy, fold-overs) are area-weighted
aggregates of its faces, like a texture domain's in :mod:`sampeff.aggregate`; the optimum asks
what the layout would need if each chart were scaled to its own best size.
"""

from __future__ import annotations

import math

import numpy as np

from ._backend import use_compiled as _compiled

__all__ = ["chart_figures", "chart_optimal_requirements"]


def chart_figures(
    metrics, labels, n_charts, *, foldover_mask, mirrored, face_texture, strict=False,
    backend="auto",
):  # fmt: skip
    """Per-chart figures, as a dict of ``(n_charts,)`` arrays.

    Keys: ``texture``, ``n_faces``, ``area_3d``, ``uv_area`` (texels²),
    ``gamma_max``, ``gamma_rms`` (area-weighted), ``min_isotropy``,
    ``density_min``, ``efficiency_inf`` and ``efficiency_2`` (the chart's own
    efficiency if it alone filled a domain of its UV area), ``mirrored``,
    ``n_foldovers``, ``n_degenerate_uv``.

    ``backend`` (``auto``: compiled from :data:`COMPILED_MIN_FACES` faces on)
    picks one compiled pass over the faces or the ``np.bincount`` reference;
    the same counts, and the same sums to rounding.

    Examples
    --------
    >>> from sampeff.stretch import face_metrics
    >>> v = [[0.0, 0, 0], [2, 0, 0], [0, 1, 0]]
    >>> m = face_metrics(v, [[0, 1, 2]], [[0.0, 0], [1, 0], [0, 1]], [[0, 1, 2]])
    >>> t = chart_figures(m, np.array([0]), 1, foldover_mask=np.array([False]),
    ...                   mirrored=np.array([False]), face_texture=np.array([0]))
    >>> t["gamma_max"].tolist(), t["efficiency_inf"].tolist()
    ([2.0], [0.5])
    """
    labels = np.asarray(labels, dtype=np.int64)
    deg = metrics.degenerate_uv_mask
    use = np.ones(len(labels), dtype=bool) if strict else ~deg
    if _compiled(backend, len(labels)):
        from ._aggregatenb import chart_sums

        t = chart_sums(labels, n_charts, use, metrics, foldover_mask, face_texture)
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            a3, auv, g2, gmax, iso = (t[k] for k in ("area_3d", "uv_area", "g2", "gamma_max",
                                                      "min_isotropy"))  # fmt: skip
            iso[np.isinf(iso)] = np.nan
            return _chart_columns(t["texture"], t["n_faces"], a3, auv, g2, gmax, iso,
                                  mirrored, t["n_foldovers"], t["n_degenerate_uv"])  # fmt: skip
    area = np.where(use, metrics.area_3d, 0.0)
    uv_area = np.where(use, np.abs(metrics.uv_area), 0.0)
    gamma = np.where(use, metrics.gamma, 0.0)

    def sums(w):
        return np.bincount(labels, weights=w, minlength=n_charts)

    n_faces = np.bincount(labels, minlength=n_charts)
    a3 = sums(area)
    auv = sums(uv_area)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        g2 = sums(np.where(area > 0, area * gamma * gamma, 0.0))
        gmax = np.zeros(n_charts)
        np.maximum.at(gmax, labels, gamma)
        iso = np.full(n_charts, np.inf)
        finite = np.isfinite(metrics.isotropy) & use
        np.minimum.at(iso, labels[finite], metrics.isotropy[finite])
        iso[np.isinf(iso)] = np.nan
        texture = np.zeros(n_charts, dtype=np.int64)
        texture[labels] = face_texture
        n_fold = np.bincount(labels, weights=foldover_mask, minlength=n_charts).astype(np.int64)
        n_deg = np.bincount(labels, weights=deg, minlength=n_charts).astype(np.int64)
        return _chart_columns(texture, n_faces, a3, auv, g2, gmax, iso, mirrored, n_fold, n_deg)


def _chart_columns(texture, n_faces, a3, auv, g2, gmax, iso, mirrored, n_fold, n_deg):
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        gamma_rms = np.sqrt(g2 / a3)
        return {
            "texture": texture,
            "n_faces": n_faces,
            "area_3d": a3,
            "uv_area": auv,
            "gamma_max": gmax,
            "gamma_rms": gamma_rms,
            "min_isotropy": iso,
            "density_min": 1.0 / gmax,
            "efficiency_inf": a3 / (auv * gmax * gmax),
            "efficiency_2": a3 / (auv * g2 / a3),
            "mirrored": np.asarray(mirrored, dtype=bool),
            "n_foldovers": n_fold,
            "n_degenerate_uv": n_deg,
        }


def chart_optimal_requirements(table, chart_mask, utilization, sample_area=1.0):
    """Requirements if every chart were rescaled optimally (DESIGN §2, Sec. 4.1).

    Scaling chart ``c`` by ``s_c`` divides its Γ by ``s_c``.  Keeping the
    packing's utilization ``u``: for L∞ equal max-Γ across charts is optimal,
    ``M_inf* = Σ_c Γ*_c² area_c / u``; for L², ``s_c² ∝ √(w_c G_c / area_c)``
    gives ``M_2* = (Σ_c √(area_c w_c G_c))² / u``.

    Parameters
    ----------
    table : dict
        :func:`chart_figures`.
    chart_mask : (n_charts,) bool array, or int array of chart indices
        The charts of the domain.
    utilization : float
    sample_area : float

    Returns
    -------
    M_inf_opt, M_2_opt : float

    Examples
    --------
    Two isometric charts, one at twice the texel density of the other:
    rescaling lets both use the coarser density.

    >>> t = {"uv_area": np.array([4.0, 1.0]), "area_3d": np.array([1.0, 1.0]),
    ...      "gamma_max": np.array([0.5, 1.0]), "gamma_rms": np.array([0.5, 1.0])}
    >>> [round(m, 12) for m in chart_optimal_requirements(t, np.array([True, True]), 1.0)]
    [2.0, 2.0]
    """
    mask = np.asarray(chart_mask)
    if mask.dtype != bool:
        mask = mask.astype(np.int64)  # chart indices
    area = table["uv_area"][mask]
    gmax = table["gamma_max"][mask]
    a3 = table["area_3d"][mask]
    if not area.size or not utilization > 0:
        return math.nan, math.nan
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        w = a3 / a3.sum()  # NaN on a domain of zero surface area: no optimum then
        g2 = table["gamma_rms"][mask] ** 2
        m_inf = float((gmax * gmax * area).sum() / utilization / sample_area)
        m_2 = float(np.nansum(np.sqrt(area * w * g2)) ** 2 / utilization / sample_area)
    return m_inf, m_2
