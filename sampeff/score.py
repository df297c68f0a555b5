"""Area-weighted aggregation of per-face stretch into sampling requirements.

Definitions (DESIGN §2), for one texture domain of ``D`` texels sampled on a
lattice of sample area ``|det L|`` (1 on the texel grid), faces of 3D area
``A_t`` and surface area ``A = Σ A_t``:

- ``M_inf = D/|det L| · max Γ²``, ``M_2 = D/|det L| · Σ A_t Γ_t² / A``;
  the ``_bound`` variants use the λ1 bound in place of Γ;
- ``efficiency = A / M`` (1 = isometric and fully packed square texels);
- ``M_p99 = D/|det L| · Γ²`` at the 99th percentile of surface area;
- densities are ``1/Γ`` (samples per world unit).

Scene figures add the requirements of the texture domains (each texture
needs its own texels).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = [
    "SCORE_NAMES",
    "Scores",
    "area_weighted_quantile",
    "domain_scores",
    "scene_scores",
    "chart_table",
    "chart_optimal_requirements",
    "required_texture_size",
    "worst_faces",
    "top_share",
]

#: the score names of DESIGN §2, in report order
SCORE_NAMES = (
    "M_inf",
    "M_2",
    "M_inf_bound",
    "M_2_bound",
    "M_p99",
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
    #: surface area the figures are taken over
    surface_area: float
    #: share of M_2's sum carried by the worst 0.1 % of surface area
    M_2_top_share: float
    #: faces scored (degenerate-UV faces are left out unless strict)
    n_faces: int

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def area_weighted_quantile(values, weights, q):
    """Smallest value whose faces, with all smaller ones, hold a share ``q`` of the weight.

    Parameters
    ----------
    values, weights : (n,) float arrays
    q : float in [0, 1]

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
    keep = weights > 0
    values, weights = values[keep], weights[keep]
    if len(values) == 0:
        return math.nan
    order = np.argsort(values, kind="stable")
    cum = np.cumsum(weights[order])
    k = int(np.searchsorted(cum, q * cum[-1], side="left"))
    return float(values[order[min(k, len(order) - 1)]])


def top_share(gamma, area, share=0.001):
    """Share of ``Σ A Γ²`` carried by the worst ``share`` of surface area.

    The face that crosses the threshold counts with the fraction of its area
    inside it.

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
    if not strict:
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
        return Scores(*([nan] * 11), utilization, nan, nan, 0.0, nan, 0)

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
        positive = (area > 0) & (gamma > 0)
        density_mean = (
            float((area[positive] / gamma[positive]).sum() / total_area)
            if total_area > 0
            else math.nan
        )
        finite_iso = iso[np.isfinite(iso)]
        uv_total = float(uv_area.sum())
        norm = math.sqrt(uv_total / total_area) if total_area > 0 else math.nan
        sander_l2 = math.sqrt(float((w * 0.5 * (lam1 * lam1 + lam2 * lam2)).sum())) * norm
        sander_linf = float(lam1.max()) * norm
    return Scores(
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
        n_faces=n,
    )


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
    texels = np.asarray(domain_texels, dtype=np.float64)

    def total(name):
        vals = [getattr(d, name) for d in domains if d.n_faces]
        return float(np.sum(vals)) if vals else math.nan

    m = {name: total(name) for name in ("M_inf", "M_2", "M_inf_bound", "M_2_bound", "M_p99")}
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
        n_faces=whole.n_faces,
    )


def chart_table(metrics, labels, n_charts, *, foldover_mask, mirrored, face_texture, strict=False):
    """Per-chart figures, as a dict of ``(n_charts,)`` arrays.

    Keys: ``texture``, ``n_faces``, ``area_3d``, ``uv_area`` (texels²),
    ``gamma_max``, ``gamma_rms`` (area-weighted), ``min_isotropy``,
    ``density_min``, ``efficiency_inf`` and ``efficiency_2`` (the chart's own
    efficiency if it alone filled a domain of its UV area), ``mirrored``,
    ``n_foldovers``, ``n_degenerate_uv``.

    Examples
    --------
    >>> from sampeff.stretch import face_metrics
    >>> v = [[0.0, 0, 0], [2, 0, 0], [0, 1, 0]]
    >>> m = face_metrics(v, [[0, 1, 2]], [[0.0, 0], [1, 0], [0, 1]], [[0, 1, 2]])
    >>> t = chart_table(m, np.array([0]), 1, foldover_mask=np.array([False]),
    ...                 mirrored=np.array([False]), face_texture=np.array([0]))
    >>> t["gamma_max"].tolist(), t["efficiency_inf"].tolist()
    ([2.0], [0.5])
    """
    labels = np.asarray(labels, dtype=np.int64)
    deg = metrics.degenerate_uv_mask
    use = np.ones(len(labels), dtype=bool) if strict else ~deg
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
        gamma_rms = np.sqrt(g2 / a3)
        texture = np.zeros(n_charts, dtype=np.int64)
        texture[labels] = face_texture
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
            "n_foldovers": np.bincount(labels, weights=foldover_mask, minlength=n_charts).astype(
                np.int64
            ),
            "n_degenerate_uv": np.bincount(labels, weights=deg, minlength=n_charts).astype(
                np.int64
            ),
        }


def chart_optimal_requirements(table, chart_mask, utilization, sample_area=1.0):
    """Requirements if every chart were rescaled optimally (DESIGN §2, Sec. 4.1).

    Scaling chart ``c`` by ``s_c`` divides its Γ by ``s_c``.  Keeping the
    packing's utilization ``u``: for L∞ equal max-Γ across charts is optimal,
    ``M_inf* = Σ_c Γ*_c² area_c / u``; for L², ``s_c² ∝ √(w_c G_c / area_c)``
    gives ``M_2* = (Σ_c √(area_c w_c G_c))² / u``.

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
    mask = np.asarray(chart_mask, dtype=bool)
    area = table["uv_area"][mask]
    gmax = table["gamma_max"][mask]
    a3 = table["area_3d"][mask]
    if not mask.any() or not utilization > 0:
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
    """
    n = float(density) ** 2 * float(m_inf)
    if not np.isfinite(n):
        return n, -1, -1
    w = math.sqrt(n * aspect)
    h = math.sqrt(n / aspect)
    wi, hi = math.ceil(w - 1e-9 * w), math.ceil(h - 1e-9 * h)
    if pow2:
        wi, hi = 1 << max(wi - 1, 0).bit_length(), 1 << max(hi - 1, 0).bit_length()
    return n, int(wi), int(hi)


def worst_faces(metrics, face_mask, k=5):
    """The ``k`` scored faces of largest Γ, worst first: indices into the mesh.

    Examples
    --------
    >>> from sampeff.stretch import face_metrics
    >>> v = [[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 3, 0]]
    >>> m = face_metrics(v, [[0, 1, 2], [0, 1, 3]], [[0.0, 0], [1, 0], [0, 1]],
    ...                  [[0, 1, 2], [0, 1, 2]])
    >>> worst_faces(m, np.ones(2, bool), k=1).tolist()
    [1]
    """
    idx = np.flatnonzero(np.asarray(face_mask, dtype=bool))
    if len(idx) == 0:
        return idx
    g = metrics.gamma[idx]
    k = min(k, len(idx))
    part = np.argpartition(-g, k - 1)[:k]
    return idx[part[np.argsort(-g[part], kind="stable")]]
