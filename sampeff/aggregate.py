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
from .chart_figures import chart_figures, chart_optimal_requirements
from .quantile import area_weighted_quantile, top_share

__all__ = [
    "SCORE_NAMES",
    "HIGHER_IS_BETTER",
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


#: the direction of every score, and of the counts a report adds: True where higher is better
HIGHER_IS_BETTER = {
    "efficiency_inf": True, "efficiency_2": True, "M_inf": False, "M_2": False, "M_p99": False,
    "M_bilinear": False, "M_inf_bound": False, "M_2_bound": False, "min_isotropy": True,
    "density_min": True, "density_p01": True, "density_mean": True, "utilization": True,
    "sander_L2": False, "sander_Linf": False, "M_2_top_share": False, "n_foldovers": False,
    "n_charts": False, "n_degenerate_uv": False,
}  # fmt: skip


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
    area = metrics.area_3d[face_mask]
    lam1 = metrics.lambda1[face_mask]
    lam2 = np.nan_to_num(metrics.lambda2[face_mask], nan=0.0)
    row = _sums_row(metrics, face_mask, gamma, area, lam1, lam2)
    if row.n == 0:
        return _scores_from_row(row, math.nan, utilization, math.nan, math.nan, math.nan,
                                unscored)  # fmt: skip
    with np.errstate(invalid="ignore", over="ignore"):
        g99 = area_weighted_quantile(gamma, area, 0.99)
        sigma2_99 = area_weighted_quantile(0.5 * (lam1 * lam1 + lam2 * lam2), area, 0.99)
        top = top_share(np.where(np.isfinite(gamma), gamma, 0.0), area)
    samples = domain_texels / metrics.sample_area
    return _scores_from_row(row, samples, utilization, g99, sigma2_99, top, unscored)


class _DomainSums(NamedTuple):
    """The sums and extremes over one domain's scored faces that its :class:`Scores` are
    built from (:func:`_scores_from_row`): the fields of :data:`sampeff._aggregatenb.SUM_FIELDS`,
    with the three area-weighted sums ``Σ A·x`` as means ``Σ A·x / Σ A``.

    The numpy reference (:func:`domain_scores`) weighs each face by ``A_t / A``; the
    compiled loops (:func:`sampeff._aggregatenb.face_sums`) sum in one pass and divide once
    (:meth:`from_sums`).
    """

    n: int
    area: float
    gamma_max: float
    bound_max: float
    #: Σ A Γ² / A (0 when A = 0)
    mean_gamma2: float
    #: Σ A Γ_bound² / A (0 when A = 0)
    mean_bound2: float
    #: Σ A / Γ over the faces with A > 0 and Γ > 0
    area_over_gamma: float
    #: smallest finite isotropy (inf: none)
    isotropy_min: float
    #: |UV area| of the faces with Γ > 0
    uv_area: float
    #: Σ A (λ1² + λ2²)/2 / A: Sander's L2 before its normalisation
    mean_sander2: float
    lambda1_max: float
    #: |UV area| of every face of the domain but the zero-UV-area ones (scored or not)
    uv_area_nondegenerate: float

    @classmethod
    def from_sums(cls, sums):
        """The row of :func:`sampeff._aggregatenb.face_sums` (:data:`~sampeff._aggregatenb.SUM_FIELDS`
        order) with its weighted sums divided by the area."""
        from ._aggregatenb import SUM_FIELDS

        f = dict(zip(SUM_FIELDS, (float(x) for x in sums), strict=True))
        area = f["area"]
        return cls(
            n=int(f["n"]), area=area, gamma_max=f["gamma_max"], bound_max=f["bound_max"],
            mean_gamma2=f["area_gamma2"] / area if area > 0 else 0.0,
            mean_bound2=f["area_bound2"] / area if area > 0 else 0.0,
            area_over_gamma=f["area_over_gamma"], isotropy_min=f["isotropy_min"],
            uv_area=f["uv_area"],
            mean_sander2=f["area_sander2"] / area if area > 0 else math.nan,
            lambda1_max=f["lambda1_max"], uv_area_nondegenerate=f["uv_area_nondegenerate"],
        )  # fmt: skip


def _sums_row(metrics, face_mask, gamma, area, lam1, lam2):
    """:class:`_DomainSums` of the scored faces ``face_mask`` in numpy (``gamma`` .. ``lam2``:
    their values, ``lam2`` with NaN as 0)."""
    n = int(face_mask.sum())
    uv_all = np.abs(metrics.uv_area[face_mask & ~metrics.degenerate_uv_mask])
    if n == 0:
        return _DomainSums(0, 0.0, -math.inf, -math.inf, 0.0, 0.0, 0.0, math.inf, 0.0, 0.0,
                          -math.inf, float(uv_all.sum()))  # fmt: skip
    bound = metrics.gamma_bound[face_mask]
    uv_area = np.abs(metrics.uv_area[face_mask])
    iso = metrics.isotropy[face_mask]
    total_area = float(area.sum())
    with np.errstate(invalid="ignore", over="ignore"):
        w = area / total_area if total_area > 0 else np.zeros_like(area)
        # a zero-area face of infinite stretch carries no weight: 0 * inf -> 0
        g2 = np.where(w > 0, gamma * gamma, 0.0)
        b2 = np.where(w > 0, bound * bound, 0.0)
        positive = (area > 0) & (gamma > 0)
        finite_iso = iso[np.isfinite(iso)]
        return _DomainSums(
            n=n, area=total_area, gamma_max=float(gamma.max()), bound_max=float(bound.max()),
            mean_gamma2=float((w * g2).sum()), mean_bound2=float((w * b2).sum()),
            area_over_gamma=float((area[positive] / gamma[positive]).sum()),
            isotropy_min=float(finite_iso.min()) if finite_iso.size else math.inf,
            uv_area=float(uv_area[gamma > 0].sum()),  # zero-3D-area faces (Γ = 0): no effect
            mean_sander2=float((w * 0.5 * (lam1 * lam1 + lam2 * lam2)).sum()),
            lambda1_max=float(lam1.max()), uv_area_nondegenerate=float(uv_all.sum()),
        )  # fmt: skip


def _scores_from_row(row, samples, utilization, g99, sigma2_99, top, unscored=0.0):
    """The :class:`Scores` of one domain, the one formula of both backends: its
    :class:`_DomainSums` ``row``, ``samples`` = texels / lattice sample area, its
    ``utilization``, and the area-weighted 99th percentiles of Γ (``g99``) and of
    (λ1² + λ2²)/2 (``sigma2_99``) with the share ``top`` of M_2 on the worst 0.1 %."""
    n, total_area = int(row.n), row.area
    if n == 0:
        nan = math.nan
        return Scores(*([nan] * 11), utilization, nan, nan, 0.0, nan, 0, unscored)
    gmax, bmax = row.gamma_max, row.bound_max
    with np.errstate(invalid="ignore", over="ignore"):
        m_inf = samples * gmax * gmax
        m_2 = samples * row.mean_gamma2
        m_p99 = samples * g99 * g99
        m_bilinear = samples * sigma2_99
        density_mean = row.area_over_gamma / total_area if total_area > 0 else math.nan
        norm = math.sqrt(row.uv_area / total_area) if total_area > 0 else math.nan
        sander_l2 = math.sqrt(row.mean_sander2) * norm
        sander_linf = row.lambda1_max * norm
    return _surfaceless(total_area, Scores(
        M_inf=m_inf,
        M_2=m_2,
        M_inf_bound=samples * bmax * bmax,
        M_2_bound=samples * row.mean_bound2,
        M_p99=m_p99,
        efficiency_inf=_safe_div(total_area, m_inf),
        efficiency_2=_safe_div(total_area, m_2),
        min_isotropy=row.isotropy_min if math.isfinite(row.isotropy_min) else math.nan,
        density_min=_safe_div(1.0, gmax),
        density_p01=_safe_div(1.0, g99),
        density_mean=density_mean,
        utilization=float(utilization),
        sander_L2=sander_l2,
        sander_Linf=sander_linf,
        surface_area=total_area,
        M_2_top_share=top,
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
    from ._aggregatenb import SUM_FIELDS, face_sums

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
        uv_sum = float(sums[d, SUM_FIELDS.index("uv_area_nondegenerate")])
        util = _utilization(uv_sum, domain_texels[d], mult[d])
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
    if _compiled("auto", len(face_domain)):  # a counting sort: linear
        from ._aggregatenb import group_order

        order, starts = group_order(face_domain, n_domains)
        bounds = starts.tolist()
    else:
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


def _scores_from_sums(sums, metrics, mask, samples, utilization):
    """:func:`domain_scores` from a row of :func:`sampeff._aggregatenb.face_sums`, the
    percentiles by selection."""
    from ._aggregatenb import (
        SUM_FIELDS,
        mean_square_select,
        quantile_and_top,
        top_candidates,
        weighted_select,
    )

    row = _DomainSums.from_sums(sums)
    if row.n == 0:
        return _scores_from_row(row, samples, utilization, math.nan, math.nan, math.nan)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        gamma, area = metrics.gamma, metrics.area_3d
        if math.isfinite(row.gamma_max):  # no Γ = inf among the scored faces: one gather
            g99, thr = quantile_and_top(gamma, area, 0.99, 0.001, mask)
            cand = top_candidates(gamma, area, 0.001, mask, threshold=thr)
            totals = (float(sums[SUM_FIELDS.index("area_gamma2")]), row.area)
            top = _top_share_prefix(gamma, area, mask, cand, 0.001, totals)
        else:  # strict, with zero-UV-area faces: M_2's share is over the finite Γ
            g99 = weighted_select(gamma, area, 0.99, mask)
            finite_g = np.where(np.isfinite(gamma), gamma, 0.0)
            cand = top_candidates(finite_g, area, 0.001, mask)
            top = _top_share_prefix(finite_g, area, mask, cand, 0.001)
        sigma2_99 = mean_square_select(metrics.lambda1, metrics.lambda2, area, 0.99, mask)
    return _scores_from_row(row, samples, utilization, g99, sigma2_99, top)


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
