"""What the measured errors say: summaries, per-face errors, rank correlations, predictions.

- Global errors of a bake are taken over every sample point pooled over the
  signal realizations: the RMS, the 99.9th percentile of ``|error|``
  (``p999_error``, the stable worst case: the maximum of a million points
  is one point) and the maximum.
- Per-face errors are the RMS over the points that fell on each face;
  faces with fewer than :data:`MIN_FACE_POINTS` points are left out of the
  correlations.
- Per-face predictors are dimensionless: the band limit ``f`` times a
  stretch in world units per texel (cycles per texel; the paper's
  alias-free limit is ``f·Γ ≤ ½``): :data:`FACE_PREDICTORS`.
- Rank correlations are Spearman's ρ (average ranks for ties); NaN when
  fewer than 3 values or when either side is constant.
- Predicted sizes (:func:`predicted_texels`): the texel count at which a
  score says the band limit is held, ``N = (2f)²·M``, for the textures
  scaled together as the sweep scales them.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "FACE_PREDICTORS",
    "MIN_FACE_POINTS",
    "PREDICTION_SCORES",
    "error_summary",
    "face_predictors",
    "face_rms",
    "predicted_texels",
    "rank_correlation",
    "required_factor",
]

#: per-face predictors of filtered error: name -> what it is
FACE_PREDICTORS = {
    "gamma": "f·Γ, the exact lattice spectral stretch",
    "lambda1": "f·λ1, the largest singular value (Γ's bound)",
    "rms_singular": "f·√((λ1²+λ2²)/2), the RMS singular value (per-face Sander L2)",
}
#: scores whose texel counts are predicted
PREDICTION_SCORES = ("M_inf", "M_inf_bound", "M_2", "M_2_bound", "M_bilinear")
#: of which these are worst cases (every domain must hold the band limit)
_WORST_CASE = ("M_inf", "M_inf_bound", "M_bilinear")
#: fewest sample points on a face for its error to enter the correlations
MIN_FACE_POINTS = 10


def error_summary(sum_sq, abs_error):
    """``(rms, p999, max)`` of pooled errors.

    Parameters
    ----------
    sum_sq : float
        Sum of the squared errors (accumulated in float64).
    abs_error : (n,) float array
        ``|error|`` of every point.

    Examples
    --------
    >>> e = np.abs(np.linspace(-1, 1, 2001))
    >>> [round(x, 4) for x in error_summary(float((e ** 2).sum()), e)]
    [0.5776, 0.999, 1.0]
    """
    n = len(abs_error)
    if n == 0:
        return math.nan, math.nan, math.nan
    return (
        math.sqrt(sum_sq / n),
        float(np.quantile(abs_error, 0.999)),
        float(np.max(abs_error)),
    )


def face_rms(sum_sq, count):
    """Per-face RMS error from per-face sums of squares and point counts (NaN: no point).

    Examples
    --------
    >>> face_rms(np.array([8.0, 0.0]), np.array([2, 0])).tolist()
    [2.0, nan]
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, np.sqrt(sum_sq / np.maximum(count, 1)), np.nan)


def face_predictors(metrics, frequency):
    """The :data:`FACE_PREDICTORS` of each face: ``{name: (n_faces,) array}``.

    Parameters
    ----------
    metrics : FaceMetrics
        At the texture sizes of the bake (world units per texel).
    frequency : float
        Band limit, cycles per world unit.

    Examples
    --------
    >>> from sampeff.stretch import face_metrics
    >>> m = face_metrics([[0.0, 0, 0], [4, 0, 0], [0, 1, 0]], [[0, 1, 2]],
    ...                  [[0.0, 0], [1, 0], [0, 1]], [[0, 1, 2]])
    >>> {k: v.round(6).tolist() for k, v in face_predictors(m, 0.1).items()}
    {'gamma': [0.4], 'lambda1': [0.4], 'rms_singular': [0.291548]}
    """
    lam1, lam2 = metrics.lambda1, metrics.lambda2
    return {
        "gamma": frequency * metrics.gamma,
        "lambda1": frequency * lam1,
        "rms_singular": frequency * np.sqrt(0.5 * (lam1 * lam1 + lam2 * lam2)),
    }


def _ranks(x):
    """Average ranks (1-based), ties sharing the mean of their positions."""
    order = np.argsort(x, kind="stable")
    xs = x[order]
    ranks = np.empty(len(x))
    start = np.flatnonzero(np.r_[True, xs[1:] != xs[:-1]])
    stop = np.r_[start[1:], len(x)]
    mean_rank = 0.5 * (start + stop - 1) + 1.0
    ranks[order] = np.repeat(mean_rank, stop - start)
    return ranks


def rank_correlation(x, y):
    """Spearman's rank correlation of two samples (NaN where it does not exist).

    Pairs where either value is not finite are left out.  Values equal to
    within 1e-12 relative count as ties, so a field that is constant up to
    rounding (a uniform chart's Γ) is constant.

    Examples
    --------
    >>> rank_correlation([1, 2, 3, 4], [10, 20, 30, 40])
    1.0
    >>> rank_correlation([1, 2, 3, 4], [4, 3, 2, 1])
    -1.0
    >>> rank_correlation([1, 1, 1], [1, 2, 3])
    nan
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(x) < 3:
        return math.nan
    x, y = _snap(x), _snap(y)
    rx, ry = _ranks(x), _ranks(y)
    rx -= rx.mean()
    ry -= ry.mean()
    den = math.sqrt(float((rx * rx).sum()) * float((ry * ry).sum()))
    if den == 0.0:
        return math.nan
    return float(np.clip((rx * ry).sum() / den, -1.0, 1.0))


def _snap(x):
    """``x`` with values within 1e-12 relative of the previous distinct one merged."""
    order = np.argsort(x, kind="stable")
    xs = x[order]
    scale = max(float(np.abs(xs).max()), np.finfo(float).tiny)
    new = np.r_[True, np.diff(xs) > 1e-12 * scale]
    out = np.empty_like(x)
    out[order] = xs[np.flatnonzero(new)][np.cumsum(new) - 1]
    return out


def predicted_texels(domain_scores, domain_texels, frequency):
    """Texel counts at which each score says the band limit ``frequency`` is held.

    Parameters
    ----------
    domain_scores : sequence of Scores
        One per texture domain, at the sizes of the bake.
    domain_texels : sequence of float
        Texels of each domain (W·H).
    frequency : float
        Band limit, cycles per world unit.

    Returns
    -------
    dict
        ``{score: texels}`` for :data:`PREDICTION_SCORES`.

    Notes
    -----
    With every domain scaled together, domain ``d`` holds the share
    ``s_d = W_d·H_d / N`` of the ``N`` texels.  A worst case (``M_inf``,
    ``M_inf_bound``, ``M_bilinear``) holds everywhere when each domain does:
    ``N = (2f)²·max_d M_d / s_d``.  An area-weighted average (``M_2``,
    ``M_2_bound``; ``w_d`` the domains' shares of the surface area) holds
    when ``N = (2f)²·Σ_d w_d·M_d / s_d``.  With one domain both are
    ``(2f)²·M``.  ``M_bilinear`` is the alias-free count of bilinear
    filtering; its error needs a factor k more (see the README).

    Examples
    --------
    >>> from types import SimpleNamespace as S
    >>> s = S(M_inf=20.0, M_inf_bound=30.0, M_2=10.0, M_2_bound=15.0, M_bilinear=25.0,
    ...       surface_area=1.0)
    >>> predicted_texels([s], [256 * 256], 5.0)["M_bilinear"]
    2500.0

    Two domains of equal surface, holding a quarter and three quarters of the texels:
    the worst case is the first's, 20 / ¼; the average weighs both, (10/¼ + 10/¾) / 2.

    >>> two = predicted_texels([s, s], [1, 3], 5.0)
    >>> two["M_inf"], round(two["M_2"], 6)
    (8000.0, 2666.666667)
    """
    texels = np.asarray(domain_texels, dtype=np.float64)
    share = texels / texels.sum()
    area = np.array([s.surface_area for s in domain_scores], dtype=np.float64)
    weight = area / area.sum() if area.sum() > 0 else np.full(len(area), 1.0 / len(area))
    scale = (2.0 * frequency) ** 2
    out = {}
    for name in PREDICTION_SCORES:
        m = np.array([getattr(s, name) for s in domain_scores], dtype=np.float64)
        if name in _WORST_CASE:
            value = float(np.max(m / share))
        else:
            value = float(np.sum(weight * m / share))
        out[name] = scale * value
    return out


def required_factor(factors, errors, target):
    """The smallest factor ``k`` at which ``errors`` fall to ``target`` (log-log interpolation).

    Parameters
    ----------
    factors : (n,) increasing float array
        ``k = N / ((2f)²·M)`` of each measurement.
    errors : (n,) float array
        The error measured at each.
    target : float

    Returns
    -------
    float
        NaN when the errors never reach ``target``; ``factors[0]`` when the
        first already does.

    Examples
    --------
    >>> round(required_factor([1, 4, 16], [0.4, 0.1, 0.025], 0.05), 9)
    8.0
    """
    k = np.asarray(factors, dtype=np.float64)
    e = np.asarray(errors, dtype=np.float64)
    below = np.flatnonzero(e <= target)
    if not below.size:
        return math.nan
    i = int(below[0])
    if i == 0:
        return float(k[0])
    k0, k1, e0, e1 = k[i - 1], k[i], e[i - 1], e[i]
    if not (e0 > 0 and e1 > 0):
        return float(k1)
    t = math.log(target / e0) / math.log(e1 / e0)
    return float(math.exp(math.log(k0) + t * math.log(k1 / k0)))
