"""Compiled aggregation: the numba versions of the hot loops of :mod:`sampeff.score`.

- :func:`weighted_select` — the area-weighted quantile by selection (expected
  linear time) instead of a full sort;
- :func:`face_sums` — every sum, maximum and minimum a texture domain's
  scores need, for every domain, in one pass over the faces;
- :func:`chart_sums` — the per-chart table in one pass (the same sums, in
  the same face order, as the ``np.bincount`` / ``ufunc.at`` reference).

The numpy functions of :mod:`sampeff.score` stay the reference; sums here
run in face order, so they agree with the reference's pairwise sums to
rounding (about 1e-15 relative), and the selected quantile is the same face
value except when ``q · Σw`` falls within rounding of a cumulative boundary.
"""

from __future__ import annotations

import math

import numpy as np
from ._backend import njit

__all__ = ["weighted_select", "face_sums", "chart_sums", "SUM_FIELDS"]


@njit(cache=True)
def _select(vals, wts, target):
    """Smallest value whose weight, with all smaller values', reaches ``target``."""
    lo, hi = 0, vals.shape[0]
    below = 0.0
    best = -np.inf
    for x in vals:
        best = max(best, x)
    seed = np.uint64(0x2545F4914F6CDD1D)
    while hi > lo:
        # pivot: median of three pseudo-random entries
        seed ^= seed << np.uint64(13)
        seed ^= seed >> np.uint64(7)
        seed ^= seed << np.uint64(17)
        span = np.uint64(hi - lo)
        a = vals[lo + np.int64(seed % span)]
        b = vals[lo + np.int64((seed >> np.uint64(21)) % span)]
        c = vals[lo + np.int64((seed >> np.uint64(42)) % span)]
        p = max(min(a, b), min(max(a, b), c))
        # three-way partition: [lo, lt) < p, [lt, gt) == p, [gt, hi) > p
        lt, i, gt = lo, lo, hi
        w_less = 0.0
        w_eq = 0.0
        while i < gt:
            x = vals[i]
            if x < p:
                w_less += wts[i]
                vals[i], vals[lt] = vals[lt], vals[i]
                wts[i], wts[lt] = wts[lt], wts[i]
                lt += 1
                i += 1
            elif x > p:
                gt -= 1
                vals[i], vals[gt] = vals[gt], vals[i]
                wts[i], wts[gt] = wts[gt], wts[i]
            else:
                w_eq += wts[i]
                i += 1
        if lt > lo and below + w_less >= target:
            hi = lt
        elif below + w_less + w_eq >= target:
            return p
        else:
            below += w_less + w_eq
            lo = gt
    return best


@njit(cache=True)
def _gather(values, weights, mask, use_mask, sign):
    n = values.shape[0]
    k = 0
    for i in range(n):
        if (not use_mask or mask[i]) and weights[i] > 0:
            k += 1
    vals = np.empty(k)
    wts = np.empty(k)
    total = 0.0
    k = 0
    for i in range(n):
        if (not use_mask or mask[i]) and weights[i] > 0:
            vals[k] = sign * values[i]
            wts[k] = weights[i]
            total += weights[i]
            k += 1
    return vals, wts, total


@njit(cache=True)
def _quantile(values, weights, mask, use_mask, q):
    vals, wts, total = _gather(values, weights, mask, use_mask, 1.0)
    if vals.shape[0] == 0:
        return np.nan
    return _select(vals, wts, q * total)


def weighted_select(values, weights, q, mask=None):
    """:func:`sampeff.score.area_weighted_quantile` of ``values[mask]``, by selection."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    weights = np.ascontiguousarray(weights, dtype=np.float64)
    use_mask = mask is not None
    mask = np.ascontiguousarray(mask, dtype=np.bool_) if use_mask else np.zeros(1, np.bool_)
    return float(_quantile(values, weights, mask, use_mask, float(q)))


@njit(cache=True)
def _quantile_and_top(values, weights, mask, use_mask, q, share):
    """:func:`_quantile` and :func:`_top_threshold` from one gather (selection permutes
    the copy; the second query runs on the permuted, negated copy)."""
    vals, wts, total = _gather(values, weights, mask, use_mask, 1.0)
    if vals.shape[0] == 0:
        return np.nan, np.nan
    quantile = _select(vals, wts, q * total)
    for i in range(vals.shape[0]):
        vals[i] = -vals[i]
    return quantile, -_select(vals, wts, share * total)


def quantile_and_top(values, weights, q, share, mask=None):
    """``(weighted_select(values, weights, q, mask), the top_candidates threshold)``."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    weights = np.ascontiguousarray(weights, dtype=np.float64)
    use_mask = mask is not None
    mask = np.ascontiguousarray(mask, dtype=np.bool_) if use_mask else np.zeros(1, np.bool_)
    qv, thr = _quantile_and_top(values, weights, mask, use_mask, float(q), float(share))
    return float(qv), float(thr)


@njit(cache=True)
def _top_threshold(values, weights, mask, use_mask, share):
    """The value where the largest values reach ``share`` of the weight, and the total."""
    vals, wts, total = _gather(values, weights, mask, use_mask, -1.0)
    if vals.shape[0] == 0:
        return np.nan, 0.0
    return -_select(vals, wts, share * total), total


def top_candidates(values, weights, share, mask=None, threshold=None):
    """Indices (ascending) of every face whose value is at least the one where the
    largest values reach ``share`` of the weight (ties included); ``threshold``, when
    known (:func:`quantile_and_top`), saves the selection."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    weights = np.ascontiguousarray(weights, dtype=np.float64)
    use_mask = mask is not None
    mask_arr = np.ascontiguousarray(mask, dtype=np.bool_) if use_mask else np.zeros(1, np.bool_)
    thr = threshold
    if thr is None:
        thr, _ = _top_threshold(values, weights, mask_arr, use_mask, float(share))
    if math.isnan(thr):
        return np.zeros(0, dtype=np.int64)
    sel = values >= thr
    if use_mask:
        sel &= mask_arr
    return np.flatnonzero(sel)


#: columns of :func:`face_sums`, per domain
SUM_FIELDS = (
    "n", "area", "gamma_max", "bound_max", "area_gamma2", "area_bound2", "area_over_gamma",
    "isotropy_min", "uv_area", "area_sander2", "lambda1_max", "uv_area_nondegenerate",
)  # fmt: skip


@njit(cache=True)
def _face_sums(domain, gamma, bound, area, lam1, lam2, uv_area, iso, deg_uv, strict, out):
    n_dom = out.shape[0]
    for d in range(n_dom):
        out[d, 0] = 0.0
        out[d, 1] = 0.0
        out[d, 2] = -np.inf
        out[d, 3] = -np.inf
        out[d, 4] = 0.0
        out[d, 5] = 0.0
        out[d, 6] = 0.0
        out[d, 7] = np.inf
        out[d, 8] = 0.0
        out[d, 9] = 0.0
        out[d, 10] = -np.inf
        out[d, 11] = 0.0
    one = domain.shape[0] == 0  # every face in domain 0
    for i in range(gamma.shape[0]):
        d = 0 if one else domain[i]
        if d < 0:
            continue
        if not deg_uv[i]:
            out[d, 11] += abs(uv_area[i])
        elif not strict:
            continue
        g, b, a = gamma[i], bound[i], area[i]
        out[d, 0] += 1.0
        out[d, 1] += a
        out[d, 2] = max(out[d, 2], g)
        out[d, 3] = max(out[d, 3], b)
        if a > 0:
            out[d, 4] += a * (g * g)
            out[d, 5] += a * (b * b)
            if g > 0:
                out[d, 6] += a / g
        s = iso[i]
        if math.isfinite(s):
            out[d, 7] = min(out[d, 7], s)
        if g > 0:  # Sander's normalization: zero-3D-area faces (Γ = 0) have no effect
            out[d, 8] += abs(uv_area[i])
        l1 = lam1[i]
        l2 = lam2[i]
        if math.isnan(l2):
            l2 = 0.0
        if a > 0:
            out[d, 9] += a * (0.5 * (l1 * l1 + l2 * l2))
        out[d, 10] = max(out[d, 10], l1)


def face_sums(domain, n_domains, metrics, *, strict=False):
    """Per-domain sums and extremes (:data:`SUM_FIELDS`) over the scored faces.

    ``domain`` gives each face's domain (``-1``: in none; None: all in domain 0).
    Zero-UV-area faces count only when ``strict`` (and never in
    ``uv_area_nondegenerate``, which utilization uses).
    """
    if domain is None:
        domain = np.zeros(0, dtype=np.int64)
    out = np.empty((int(n_domains), len(SUM_FIELDS)))
    bound = metrics.gamma_bound
    _face_sums(
        np.ascontiguousarray(domain, dtype=np.int64), metrics.gamma, bound, metrics.area_3d,
        metrics.lambda1, metrics.lambda2, metrics.uv_area, metrics.isotropy,
        metrics.degenerate_uv_mask, bool(strict), out,
    )  # fmt: skip
    return out


@njit(cache=True)
def _chart_sums(labels, n_charts, use, area3, uv_area, gamma, iso, foldover, deg, texture,
                n_faces, a3, auv, g2, gmax, iso_min, n_fold, n_deg, chart_texture):  # fmt: skip
    for c in range(n_charts):
        n_faces[c] = 0
        a3[c] = 0.0
        auv[c] = 0.0
        g2[c] = 0.0
        gmax[c] = 0.0
        iso_min[c] = np.inf
        n_fold[c] = 0
        n_deg[c] = 0
    for i in range(labels.shape[0]):
        c = labels[i]
        u = use[i]
        a = area3[i] if u else 0.0
        g = gamma[i] if u else 0.0
        n_faces[c] += 1
        a3[c] += a
        auv[c] += abs(uv_area[i]) if u else 0.0
        g2[c] += (a * g) * g if a > 0 else 0.0
        gmax[c] = max(gmax[c], g)
        s = iso[i]
        if u and math.isfinite(s):
            iso_min[c] = min(iso_min[c], s)
        n_fold[c] += foldover[i]
        n_deg[c] += deg[i]
        chart_texture[c] = texture[i]


def chart_sums(labels, n_charts, use, metrics, foldover_mask, face_texture):
    """The per-chart sums of :func:`sampeff.score.chart_table`, in one pass."""
    n = int(n_charts)
    out = {
        "n_faces": np.empty(n, dtype=np.int64),
        "area_3d": np.empty(n),
        "uv_area": np.empty(n),
        "g2": np.empty(n),
        "gamma_max": np.empty(n),
        "min_isotropy": np.empty(n),
        "n_foldovers": np.empty(n, dtype=np.int64),
        "n_degenerate_uv": np.empty(n, dtype=np.int64),
        "texture": np.zeros(n, dtype=np.int64),
    }
    _chart_sums(
        np.ascontiguousarray(labels, dtype=np.int64), n, np.ascontiguousarray(use),
        metrics.area_3d, metrics.uv_area, metrics.gamma, metrics.isotropy,
        np.ascontiguousarray(foldover_mask), metrics.degenerate_uv_mask,
        np.ascontiguousarray(face_texture), *out.values(),
    )  # fmt: skip
    return out


@njit(cache=True)
def _top_k(values, mask, use_mask, k, out_idx):
    # a sorted list of the k largest so far: (value desc, index asc)
    n_top = 0
    top_v = np.empty(k)
    for i in range(values.shape[0]):
        if use_mask and not mask[i]:
            continue
        x = values[i]
        if n_top == k and not (x > top_v[k - 1]):
            continue
        j = n_top if n_top < k else k - 1
        while j > 0 and x > top_v[j - 1]:
            if j < k:
                top_v[j] = top_v[j - 1]
                out_idx[j] = out_idx[j - 1]
            j -= 1
        top_v[j] = x
        out_idx[j] = i
        if n_top < k:
            n_top += 1
    return n_top


def top_k(values, k, mask=None):
    """Indices of the ``k`` largest ``values[mask]``, largest first (ties: lower index first)."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    use_mask = mask is not None
    mask = np.ascontiguousarray(mask, dtype=np.bool_) if use_mask else np.zeros(1, np.bool_)
    out = np.empty(max(int(k), 1), dtype=np.int64)
    n = _top_k(values, mask, use_mask, max(int(k), 1), out)
    return out[: min(n, int(k))]
