"""Area-weighted aggregation of per-face stretch into sampling requirements.

Definitions (DESIGN §2), for one texture domain of ``D`` texels sampled on a
lattice of sample area ``|det L|`` (1 on the texel grid), faces of 3D area
``A_t`` and surface area ``A = Σ A_t``:

- ``M_inf = D/|det L| · max Γ²``, ``M_2 = D/|det L| · Σ A_t Γ_t² / A``;
  the ``_bound`` variants use the λ1 bound in place of Γ;
- ``efficiency = A / M`` (1 = isometric and fully packed square texels);
- ``M_p99 = D/|det L| · Γ²`` at the 99th percentile of surface area;
- ``M_bilinear = D/|det L| · σ²`` at the 99th percentile of surface area, with
  ``σ² = (λ1² + λ2²)/2`` the mean squared singular value: the requirement of
  bilinear filtering, whose error follows σ (and λ1), not Γ;
- densities are ``1/Γ`` (samples per world unit).

Scene figures add the requirements of the texture domains (each texture
needs its own texels).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import NamedTuple

import numpy as np

# from COMPILED_MIN_FACES faces on, aggregation runs the compiled loops of sampeff._aggregatenb
from ._backend import COMPILED_MIN_FACES
from ._backend import use_compiled as _compiled

__all__ = [
    "SCORE_NAMES",
    "Scores",
    "area_weighted_quantile",
    "domain_scores",
    "scene_scores",
    "chart_figures",
    "chart_optimal_requirements",
    "required_texture_size",
    "faces_below_density",
    "BelowDensity",
    "worst_faces",
    "top_share",
    "domain_and_scene_scores",
    "domain_faces",
    "face_subset",
    "COMPILED_MIN_FACES",
]

#: the score names of DESIGN §2, in report order
SCORE_NAMES = (
    "M_inf",
    "M_2",
    "M_inf_bound",
    "M_2_bound",
    "M_p99",
    "M_bilinear",
    "efficiency_inf",
    "efficiency_2",
    "min_isotropy",
    "density_min",
    "density_p01",
    "density_mean",
    "utilization",
    "sander_L2",
    "sander_Linf",
)


@dataclass(frozen=True)
class Scores:
    """The DESIGN §2 figures of one texture domain, or of a whole scene."""

    M_inf: float
    M_2: float
    M_inf_bound: float
    M_2_bound: float
    M_p99: float
    efficiency_inf: float
    efficiency_2: float
    min_isotropy: float
    density_min: float
    density_p01: float
    density_mean: float
    utilization: float
    sander_L2: float
    sander_Linf: float
    #: 3D area of the scored faces: the figures, efficiencies included, are taken over it
    surface_area: float
    #: share of M_2's sum carried by the worst 0.1 % of surface area
    M_2_top_share: float
    #: faces scored (zero-UV-area faces are left out unless strict)
    n_scored: int
    #: 3D area of the faces left out (zero UV area; 0 when strict, which scores them)
    surface_area_unscored: float = 0.0
    #: D · (λ1² + λ2²)/2 at the 99th area percentile: the texels bilinear filtering needs
    M_bilinear: float = math.nan

    def as_dict(self) -> dict[str, float]:
        return asdict(self)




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


def _safe_div(num, den):
    if den == 0:
        return math.inf if num > 0 else math.nan
    return num / den


def domain_scores(metrics, face_mask, domain_texels, utilization, *, strict=False):
    """Scores of one texture domain.

    Parameters
    ----------
    metrics : FaceMetrics
        Per-face quantities of the whole mesh.
    face_mask : (n_faces,) bool array
        Faces of this domain.
    domain_texels : float
        Texel area of the domain (W·H for a texture, per tile for UDIM).
    utilization : float
        Covered share of the domain, overlaps counted once.
    strict : bool
        Keep zero-UV-area faces (Γ = ∞), which makes ``M_inf`` infinite.

    Returns
    -------
    Scores

    Examples
    --------
    An isometric, fully packed unit square (two faces) at 1×1 texels:

    >>> from sampeff.stretch import face_metrics
    >>> v = [[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    >>> f = [[0, 1, 2], [0, 2, 3]]
    >>> m = face_metrics(v, f, [[0.0, 0], [1, 0], [1, 1], [0, 1]], f)
    >>> s = domain_scores(m, np.ones(2, bool), 1.0, 1.0)
    >>> s.M_inf, s.efficiency_inf, s.efficiency_2, s.sander_L2
    (1.0, 1.0, 1.0, 1.0)
    """
    face_mask = np.asarray(face_mask, dtype=bool)
    unscored = 0.0
    if not strict:
        unscored = float(metrics.area_3d[face_mask & metrics.degenerate_uv_mask].sum())
        face_mask = face_mask & ~metrics.degenerate_uv_mask
    gamma = metrics.gamma[face_mask]
    bound = metrics.gamma_bound[face_mask]
    area = metrics.area_3d[face_mask]
    lam1 = metrics.lambda1[face_mask]
    lam2 = np.nan_to_num(metrics.lambda2[face_mask], nan=0.0)
    uv_area = np.abs(metrics.uv_area[face_mask])
    iso = metrics.isotropy[face_mask]
    samples = domain_texels / metrics.sample_area
    total_area = float(area.sum())
    n = int(face_mask.sum())

    if n == 0:
        nan = math.nan
        return Scores(*([nan] * 11), utilization, nan, nan, 0.0, nan, 0, unscored)

    with np.errstate(invalid="ignore", over="ignore"):
        gmax = float(gamma.max())
        bmax = float(bound.max())
        m_inf = samples * gmax * gmax
        m_inf_bound = samples * bmax * bmax
        w = area / total_area if total_area > 0 else np.zeros_like(area)
        # a zero-area face of infinite stretch carries no weight: 0 * inf -> 0
        g2 = np.where(w > 0, gamma * gamma, 0.0)
        b2 = np.where(w > 0, bound * bound, 0.0)
        m_2 = samples * float((w * g2).sum())
        m_2_bound = samples * float((w * b2).sum())
        g99 = area_weighted_quantile(gamma, area, 0.99)
        m_p99 = samples * g99 * g99
        m_bilinear = samples * area_weighted_quantile(0.5 * (lam1 * lam1 + lam2 * lam2), area,
                                                      0.99)  # fmt: skip
        positive = (area > 0) & (gamma > 0)
        density_mean = (
            float((area[positive] / gamma[positive]).sum() / total_area)
            if total_area > 0
            else math.nan
        )
        finite_iso = iso[np.isfinite(iso)]
        uv_total = float(uv_area[gamma > 0].sum())  # zero-3D-area faces (Γ = 0): no effect
        norm = math.sqrt(uv_total / total_area) if total_area > 0 else math.nan
        sander_l2 = math.sqrt(float((w * 0.5 * (lam1 * lam1 + lam2 * lam2)).sum())) * norm
        sander_linf = float(lam1.max()) * norm
    return _surfaceless(total_area, Scores(
        M_inf=m_inf,
        M_2=m_2,
        M_inf_bound=m_inf_bound,
        M_2_bound=m_2_bound,
        M_p99=m_p99,
        efficiency_inf=_safe_div(total_area, m_inf),
        efficiency_2=_safe_div(total_area, m_2),
        min_isotropy=float(finite_iso.min()) if finite_iso.size else math.nan,
        density_min=_safe_div(1.0, gmax),
        density_p01=_safe_div(1.0, g99),
        density_mean=density_mean,
        utilization=float(utilization),
        sander_L2=sander_l2,
        sander_Linf=sander_linf,
        surface_area=total_area,
        M_2_top_share=top_share(np.where(np.isfinite(gamma), gamma, 0.0), area),
        n_scored=n,
        surface_area_unscored=unscored,
        M_bilinear=m_bilinear,
    ))


def _surfaceless(total_area, scores):
    """A domain whose scored faces have no 3D area (Γ = 0 on all of them) needs no samples:
    its requirements are 0, like ``M_inf`` and ``M_2``, and its densities undefined."""
    if total_area > 0:
        return scores
    nan = math.nan
    return replace(scores, M_p99=0.0, M_bilinear=0.0, density_min=nan, density_p01=nan,
                   density_mean=nan)  # fmt: skip


def scene_scores(domains, metrics, face_mask, domain_texels, *, strict=False):
    """Scene figures: requirements summed over the texture domains.

    Parameters
    ----------
    domains : sequence of Scores
        One per texture domain.
    metrics : FaceMetrics
    face_mask : (n_faces,) bool array
        Faces of all the domains.
    domain_texels : sequence of float
        Texel area of each domain, to weigh utilization.
    strict : bool

    Returns
    -------
    Scores
        ``M_*`` are sums over domains; efficiencies use the total surface
        area; isotropy, densities and Sander's norms are taken over all faces
        (densities are then in each face's own texels).
    """
    whole = domain_scores(metrics, face_mask, 1.0, 0.0, strict=strict)
    return _scene_from(domains, whole, domain_texels)


def _scene_from(domains, whole, domain_texels):
    texels = np.asarray(domain_texels, dtype=np.float64)

    def total(name):
        vals = [getattr(d, name) for d in domains if d.n_scored]
        return float(np.sum(vals)) if vals else math.nan

    names = ("M_inf", "M_2", "M_inf_bound", "M_2_bound", "M_p99", "M_bilinear")
    m = {name: total(name) for name in names}
    used = np.array([d.utilization for d in domains], dtype=np.float64)
    util = float((used * texels).sum() / texels.sum()) if texels.sum() > 0 else math.nan
    area = whole.surface_area
    return Scores(
        M_inf=m["M_inf"],
        M_2=m["M_2"],
        M_inf_bound=m["M_inf_bound"],
        M_2_bound=m["M_2_bound"],
        M_p99=m["M_p99"],
        efficiency_inf=_safe_div(area, m["M_inf"]),
        efficiency_2=_safe_div(area, m["M_2"]),
        min_isotropy=whole.min_isotropy,
        density_min=whole.density_min,
        density_p01=whole.density_p01,
        density_mean=whole.density_mean,
        utilization=util,
        sander_L2=whole.sander_L2,
        sander_Linf=whole.sander_Linf,
        surface_area=area,
        M_2_top_share=whole.M_2_top_share,
        n_scored=whole.n_scored,
        surface_area_unscored=whole.surface_area_unscored,
        M_bilinear=m["M_bilinear"],
    )


def _utilization(uv_area, texels, multiplicity):
    """UV area over the domain's texels, overlaps counted once: the exact area divided by
    the rasterized multiplicity, which can overshoot 1 by the raster's error (a full
    layout with one extra face on top of it): capped there.  NaN stays NaN."""
    util = uv_area / texels / multiplicity
    return 1.0 if util > 1.0 else util


def domain_and_scene_scores(
    metrics, face_domain, n_domains, domain_texels, multiplicity=None, *, strict=False,
    backend="auto",
):  # fmt: skip
    """Scores of every texture domain and of the scene, in one pass over the faces.

    Parameters
    ----------
    metrics : FaceMetrics
    face_domain : (n_faces,) int array or None
        Domain of each face, ``0 .. n_domains - 1`` (None: every face in domain 0).
    n_domains : int
    domain_texels : (n_domains,) float sequence
        As for :func:`domain_scores`, per domain.
    multiplicity : (n_domains,) float sequence, optional
        :attr:`sampeff.domain.Coverage.multiplicity` of each domain: the
        utilization is the UV area of the faces (zero-UV-area ones left out)
        over the domain's texels, divided by it (overlaps counted once).
        None: no coverage measured, overlaps count twice.
    strict : bool
    backend : {"auto", "numpy", "compiled"}
        ``numpy`` calls :func:`domain_scores` per domain and
        :func:`scene_scores` (the reference); ``compiled`` (``auto`` from
        :data:`COMPILED_MIN_FACES` faces on) takes every sum in one compiled
        pass and the percentiles by selection.  Same figures to rounding.

    Returns
    -------
    domains : list of Scores
    scene : Scores
    """
    n = len(metrics.gamma)
    mult = [1.0] * n_domains if multiplicity is None else [float(m) for m in multiplicity]
    if face_domain is not None:
        face_domain = np.asarray(face_domain, dtype=np.int64)
    # each domain works on its own faces: a mask per domain would cost n_faces x n_domains
    groups = domain_faces(face_domain, n_domains) if n_domains > 1 else None
    if not _compiled(backend, n):
        domains = []
        for d in range(n_domains):
            sub = metrics if groups is None else face_subset(metrics, groups[d])
            uv_sum = float(np.abs(sub.uv_area[~sub.degenerate_uv_mask]).sum())
            util = _utilization(uv_sum, domain_texels[d], mult[d])
            everything = np.ones(sub.n_faces, dtype=bool)
            domains.append(domain_scores(sub, everything, domain_texels[d], util, strict=strict))
        scene = scene_scores(domains, metrics, np.ones(n, dtype=bool), domain_texels,
                             strict=strict)  # fmt: skip
        return domains, scene
    from ._aggregatenb import face_sums

    sums = face_sums(face_domain, n_domains, metrics, strict=strict)
    scored = None if strict or not metrics.degenerate_uv_mask.any() else ~metrics.degenerate_uv_mask
    domains = []
    for d in range(n_domains):
        sub, mask = metrics, scored
        if groups is not None:
            ids = groups[d]
            sub = _Faces(metrics.gamma[ids], metrics.area_3d[ids], metrics.lambda1[ids],
                         metrics.lambda2[ids])  # fmt: skip
            mask = None if scored is None else scored[ids]
        util = _utilization(float(sums[d, 11]), domain_texels[d], mult[d])
        domains.append(
            _scores_from_sums(sums[d], sub, mask, domain_texels[d] / metrics.sample_area, util)
        )
    if n_domains == 1:
        whole = domains[0]
    else:
        all_sums = face_sums(None, 1, metrics, strict=strict)[0]
        whole = _scores_from_sums(all_sums, metrics, scored, 1.0, 0.0)
    if scored is not None:  # the 3D area of the faces left out, per domain and in all
        left = metrics.degenerate_uv_mask
        area = metrics.area_3d[left]
        per = (np.bincount(face_domain[left], weights=area, minlength=n_domains)
               if face_domain is not None else np.array([area.sum()]))  # fmt: skip
        domains = [replace(d, surface_area_unscored=float(a)) for d, a in zip(domains, per)]
        whole = replace(whole, surface_area_unscored=float(area.sum()))
    return domains, _scene_from(domains, whole, domain_texels)


class _Faces(NamedTuple):
    """The per-face arrays :func:`_scores_from_sums` reads, for one domain's faces."""

    gamma: np.ndarray
    area_3d: np.ndarray
    lambda1: np.ndarray
    lambda2: np.ndarray


def domain_faces(face_domain, n_domains):
    """The faces of every domain, ascending: ``n_domains`` index arrays from one stable sort.

    Examples
    --------
    >>> [ids.tolist() for ids in domain_faces(np.array([1, 0, 1, 2, 0]), 4)]
    [[1, 4], [0, 2], [3], []]
    """
    face_domain = np.asarray(face_domain, dtype=np.int64)
    order = np.argsort(face_domain, kind="stable")
    bounds = np.searchsorted(face_domain[order], np.arange(n_domains + 1)).tolist()
    return [order[bounds[d] : bounds[d + 1]] for d in range(n_domains)]


def face_subset(metrics, ids):
    """:class:`~sampeff.stretch.FaceMetrics` of the faces ``ids`` only (in that order)."""
    arrays = {
        f.name: getattr(metrics, f.name)[ids]
        for f in fields(metrics)
        if isinstance(getattr(metrics, f.name), np.ndarray)
    }
    return replace(metrics, **arrays)


def _scores_from_sums(row, metrics, mask, samples, utilization):
    """:func:`domain_scores` from the sums of :func:`sampeff._aggregatenb.face_sums`."""
    from ._aggregatenb import quantile_and_top, top_candidates, weighted_select

    (n, total_area, gmax, bmax, s_g2, s_b2, s_dens, iso_min, uv_total, s_sander,
     lam1_max, _) = (float(x) for x in row)  # fmt: skip
    n = int(n)
    if n == 0:
        nan = math.nan
        return Scores(*([nan] * 11), utilization, nan, nan, 0.0, nan, 0)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        m_inf = samples * gmax * gmax
        m_inf_bound = samples * bmax * bmax
        m_2 = samples * (s_g2 / total_area) if total_area > 0 else 0.0
        m_2_bound = samples * (s_b2 / total_area) if total_area > 0 else 0.0
        gamma, area = metrics.gamma, metrics.area_3d
        if math.isfinite(gmax):  # no Γ = inf among the scored faces: one gather for both
            g99, thr = quantile_and_top(gamma, area, 0.99, 0.001, mask)
            cand = top_candidates(gamma, area, 0.001, mask, threshold=thr)
            top = _top_share_prefix(gamma, area, mask, cand, 0.001, (s_g2, total_area))
        else:  # strict, with zero-UV-area faces: M_2's share is over the finite Γ
            g99 = weighted_select(gamma, area, 0.99, mask)
            finite_g = np.where(np.isfinite(gamma), gamma, 0.0)
            cand = top_candidates(finite_g, area, 0.001, mask)
            top = _top_share_prefix(finite_g, area, mask, cand, 0.001)
        m_p99 = samples * g99 * g99
        lam1, lam2 = metrics.lambda1, np.nan_to_num(metrics.lambda2, nan=0.0)
        m_bilinear = samples * weighted_select(0.5 * (lam1 * lam1 + lam2 * lam2), area, 0.99,
                                               mask)  # fmt: skip
        density_mean = s_dens / total_area if total_area > 0 else math.nan
        norm = math.sqrt(uv_total / total_area) if total_area > 0 else math.nan
        sander_l2 = math.sqrt(s_sander / total_area) * norm if total_area > 0 else math.nan
        sander_linf = lam1_max * norm
    return _surfaceless(total_area, Scores(
        M_inf=m_inf,
        M_2=m_2,
        M_inf_bound=m_inf_bound,
        M_2_bound=m_2_bound,
        M_p99=m_p99,
        efficiency_inf=_safe_div(total_area, m_inf),
        efficiency_2=_safe_div(total_area, m_2),
        min_isotropy=iso_min if math.isfinite(iso_min) else math.nan,
        density_min=_safe_div(1.0, gmax),
        density_p01=_safe_div(1.0, g99),
        density_mean=density_mean,
        utilization=float(utilization),
        sander_L2=sander_l2,
        sander_Linf=sander_linf,
        surface_area=total_area,
        M_2_top_share=top,
        n_scored=n,
        M_bilinear=m_bilinear,
    ))


def _top_share_prefix(gamma, area, mask, cand, share, totals=None):
    """:func:`top_share` of ``gamma[mask]`` (mask None: all) from its candidate faces ``cand``;
    ``totals`` = ``(Σ A Γ², Σ A)`` over those faces when already summed."""
    if totals is None:
        a = area if mask is None else area[mask]
        g = gamma if mask is None else gamma[mask]
        contrib_total, area_total = float((a * g * g).sum()), float(a.sum())
        del a, g
    else:
        contrib_total, area_total = totals
    if not contrib_total > 0 or not np.isfinite(contrib_total):
        return math.nan
    order = cand[np.argsort(-gamma[cand], kind="stable")]
    cum = np.cumsum(area[order])
    limit = share * area_total
    k = int(np.searchsorted(cum, limit, side="left"))
    if k >= len(order):  # rounding left the candidates short of the limit: sort them all
        g, a = (gamma, area) if mask is None else (gamma[mask], area[mask])
        return top_share(g, a, share, backend="numpy")
    contrib = area[order] * gamma[order] * gamma[order]
    before = cum[k - 1] if k else 0.0
    frac = (limit - before) / area[order[k]] if area[order[k]] > 0 else 0.0
    return float((contrib[:k].sum() + frac * contrib[k]) / contrib_total)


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


def required_texture_size(m_inf, density, aspect=1.0, *, pow2=False):
    """Texture size that reaches ``density`` samples per world unit everywhere.

    ``N = ρ² · M_inf`` texels (paper Sec. 2.2), split with the texture's
    aspect ratio ``W/H``.

    Parameters
    ----------
    m_inf : float
    density : float
        Target texel density ρ (texels per world unit).
    aspect : float
        ``W / H`` of the texture.
    pow2 : bool
        Round width and height up to powers of two.

    Returns
    -------
    texels : float
        ``N`` (before rounding).
    width, height : int

    Examples
    --------
    The unit cube map (M = 24) at 512 texels per unit, on a 6:1 strip:

    >>> required_texture_size(24.0, 512.0, aspect=6.0)
    (6291456.0, 6144, 1024)
    >>> required_texture_size(24.0, 500.0, pow2=True)[1:]
    (4096, 4096)
    >>> required_texture_size(24.0, 1e200), required_texture_size(24.0, 1e-308)[1:]
    ((inf, -1, -1), (1, 1))
    """
    n = float(density) * float(density) * float(m_inf)  # inf, not OverflowError, past 1e308
    if not np.isfinite(n):
        return n, -1, -1
    w = math.sqrt(n * aspect)
    h = math.sqrt(n / aspect)
    # at least one texel a side: a density far below the mesh's needs still needs a texture
    wi, hi = max(1, math.ceil(w - 1e-9 * w)), max(1, math.ceil(h - 1e-9 * h))
    if pow2:
        wi, hi = 1 << max(wi - 1, 0).bit_length(), 1 << max(hi - 1, 0).bit_length()
    return n, int(wi), int(hi)


class BelowDensity(NamedTuple):
    """The faces of a domain that miss a texel density (see :func:`faces_below_density`)."""

    #: number of faces below the density
    n_faces: int
    #: their share of the domain's scored surface area
    area_share: float
    #: up to ``k`` of them, worst (largest Γ) first, ties by face index
    worst: np.ndarray


#: relative margin on Γ·ρ > 1: a face whose density misses the target by less (the round-off
#: of recomputing Γ at another size) meets it
DENSITY_TOLERANCE = 1e-9


def faces_below_density(gamma, area, face_mask, density, *, face_ids=None, k=5):
    """The scored faces whose texel density ``1/Γ`` is below ``density``.

    Parameters
    ----------
    gamma, area : (n,) float arrays
        Γ (world units per texel, at the texture size in question) and 3D area.
    face_mask : (n,) bool array
        The scored faces (the others are neither counted nor in the area).
    density : float
        Target ρ, texels per world unit: a face misses it when
        ``Γ·ρ > 1 + DENSITY_TOLERANCE``.
    face_ids : (n,) int array, optional
        The mesh's face index of each row (default ``arange(n)``).
    k : int
        Number of faces to list.

    Returns
    -------
    BelowDensity
        ``worst``: mesh face indices ordered by Γ, largest first, then by face index,
        smallest first (a stated order: equal Γ never depend on a reduction's order).

    Examples
    --------
    >>> out = faces_below_density(np.array([0.5, 2.0, 2.0, 1.0]), np.array([1.0, 1, 1, 1]),
    ...                           np.ones(4, bool), 1.0, face_ids=np.array([7, 9, 3, 4]))
    >>> out.n_faces, out.area_share, out.worst.tolist()
    (2, 0.5, [3, 9])
    """
    gamma = np.asarray(gamma, dtype=np.float64)
    area = np.asarray(area, dtype=np.float64)
    mask = np.asarray(face_mask, dtype=bool)
    ids = np.arange(len(gamma)) if face_ids is None else np.asarray(face_ids, dtype=np.int64)
    below = mask & (gamma * float(density) > 1.0 + DENSITY_TOLERANCE)
    total = float(area[mask].sum())
    share = float(area[below].sum()) / total if total > 0 else math.nan
    sel = np.flatnonzero(below)
    order = np.lexsort((ids[sel], -gamma[sel]))[:k]
    return BelowDensity(len(sel), share, ids[sel][order])


def worst_faces(metrics, face_mask, k=5, *, backend="auto"):
    """The ``k`` scored faces of largest Γ, worst first: indices into the mesh.

    Faces are ordered by Γ, largest first, then by face index, smallest first:
    of several faces of equal Γ the lowest index comes first, and the ``k``
    listed are the lowest-index ones of a tie that ``k`` cuts.  ``backend``:
    ``compiled`` (``auto`` from :data:`COMPILED_MIN_FACES` on) keeps the ``k``
    largest in one pass; ``numpy`` selects with a partition.  Both give the
    same faces.

    Examples
    --------
    >>> from sampeff.stretch import face_metrics
    >>> v = [[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 3, 0]]
    >>> m = face_metrics(v, [[0, 1, 2], [0, 1, 3]], [[0.0, 0], [1, 0], [0, 1]],
    ...                  [[0, 1, 2], [0, 1, 2]])
    >>> worst_faces(m, np.ones(2, bool), k=1).tolist()
    [1]
    """
    if _compiled(backend, len(metrics.gamma)):
        from ._aggregatenb import top_k

        return top_k(metrics.gamma, k, face_mask)
    idx = np.flatnonzero(np.asarray(face_mask, dtype=bool))
    if len(idx) == 0:
        return idx
    g = metrics.gamma[idx]
    k = min(k, len(idx))
    if k == 0:
        return idx[:0]
    kth = np.partition(g, len(g) - k)[len(g) - k]  # the k-th largest Γ
    above = np.flatnonzero(g > kth)
    tied = np.flatnonzero(g == kth)[: k - len(above)]  # lowest indices of the tie at the cut
    part = np.concatenate([above, tied])
    return idx[part[np.lexsort((part, -g[part]))]]
