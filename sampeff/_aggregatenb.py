"""Compiled aggregation: the C versions (``_native_loops.c``) of the hot loops of
:mod:`sampeff.aggregate`.

- :func:`weighted_select` — the area-weighted quantile by selection (expected
  linear time) instead of a full sort;
- :func:`face_sums` — every sum, maximum and minimum a texture domain's
  scores need, for every domain, in one pass over the faces;
- :func:`chart_sums` — the per-chart figures in one pass (the same sums, in
  the same face order, as the ``np.bincount`` / ``ufunc.at`` reference).

The numpy functions of :mod:`sampeff.aggregate` stay the reference; sums here
run in face order, so they agree with the reference's pairwise sums to
rounding (about 1e-15 relative), and the selected quantile is the same face
value except when ``q · Σw`` falls within rounding of a cumulative boundary.
"""

from __future__ import annotations

import math

import numpy as np

from . import _native
from ._native import lib, ptr, thread_count

__all__ = [
    "weighted_select",
    "mean_square_select",
    "face_sums",
    "chart_sums",
    "group_order",
    "SUM_FIELDS",
]


def _quantiles(values, weights, mask, q, share, sign, lam=None):
    """``sampeff_quantiles``: (the q quantile or, with ``sign`` -1, the top threshold; the
    top threshold after the quantile when ``share >= 0``; the total weight).  ``values``
    None: the values are ``0.5 (λ1² + λ2²)`` of ``lam = (λ1, λ2)``, computed in the loop."""
    out = np.empty(3)
    n = weights.shape[0]
    lam1, lam2 = (None, None) if lam is None else lam
    if lib().sampeff_quantiles(ptr(values), ptr(weights), ptr(mask), n, q, share, sign,
                               ptr(out), ptr(lam1), ptr(lam2), _native.BLOCK,
                               thread_count(n)) == -2:  # fmt: skip
        raise MemoryError(f"quantile of {n} values: out of memory")
    return out


def _arrays(values, weights, mask):
    values = np.ascontiguousarray(values, dtype=np.float64)
    weights = np.ascontiguousarray(weights, dtype=np.float64)
    if mask is not None:
        mask = np.ascontiguousarray(mask, dtype=np.bool_)
    return values, weights, mask


def weighted_select(values, weights, q, mask=None):
    """:func:`sampeff.aggregate.area_weighted_quantile` of ``values[mask]``, by selection."""
    values, weights, mask = _arrays(values, weights, mask)
    return float(_quantiles(values, weights, mask, float(q), -1.0, 1.0)[0])


def mean_square_select(lambda1, lambda2, weights, q, mask=None):
    """:func:`weighted_select` of the mean squared singular values ``0.5 (λ1² + λ2²)`` (λ2
    as ``np.nan_to_num(λ2, nan=0.0)``), computed face by face in the loop: no temporary."""
    lam1, lam2, _ = _arrays(lambda1, lambda2, None)
    weights, _, mask = _arrays(weights, weights, mask)
    return float(_quantiles(None, weights, mask, float(q), -1.0, 1.0, lam=(lam1, lam2))[0])


def quantile_and_top(values, weights, q, share, mask=None):
    """``(weighted_select(values, weights, q, mask), the top_candidates threshold)``."""
    values, weights, mask = _arrays(values, weights, mask)
    out = _quantiles(values, weights, mask, float(q), float(share), 1.0)
    return float(out[0]), float(out[1])


def top_candidates(values, weights, share, mask=None, threshold=None):
    """Indices (ascending) of every face whose value is at least the one where the
    largest values reach ``share`` of the weight (ties included); ``threshold``, when
    known (:func:`quantile_and_top`), saves the selection."""
    values, weights, mask_arr = _arrays(values, weights, mask)
    thr = threshold
    if thr is None:
        thr = float(_quantiles(values, weights, mask_arr, 0.0, float(share), -1.0)[0])
    if math.isnan(thr):
        return np.zeros(0, dtype=np.int64)
    sel = values >= thr
    if mask_arr is not None:
        sel &= mask_arr
    return np.flatnonzero(sel)


#: columns of :func:`face_sums`, per domain
SUM_FIELDS = (
    "n", "area", "gamma_max", "bound_max", "area_gamma2", "area_bound2", "area_over_gamma",
    "isotropy_min", "uv_area", "area_sander2", "lambda1_max", "uv_area_nondegenerate",
)  # fmt: skip


def face_sums(domain, n_domains, metrics, *, strict=False):
    """Per-domain sums and extremes (:data:`SUM_FIELDS`) over the scored faces.

    ``domain`` gives each face's domain (``-1``: in none; None: all in domain 0).
    Zero-UV-area faces count only when ``strict`` (and never in
    ``uv_area_nondegenerate``, which utilization uses).
    """
    if domain is not None:
        domain = np.ascontiguousarray(domain, dtype=np.int64)
    out = np.empty((int(n_domains), len(SUM_FIELDS)))
    rows = [np.ascontiguousarray(x, dtype=np.float64) for x in (
        metrics.gamma, metrics.gamma_bound, metrics.area_3d, metrics.lambda1, metrics.lambda2,
        metrics.uv_area, metrics.isotropy,
    )]  # fmt: skip
    deg = np.ascontiguousarray(metrics.degenerate_uv_mask, dtype=np.bool_)
    n = len(rows[0])
    if lib().sampeff_face_sums(ptr(domain), n, *(ptr(r) for r in rows), ptr(deg),
                               int(bool(strict)), ptr(out), out.shape[0], _native.BLOCK,
                               thread_count(n)) == -2:  # fmt: skip
        raise MemoryError(f"sums of {n} faces: out of memory")
    return out


def chart_sums(labels, n_charts, use, metrics, foldover_mask, face_texture):
    """The per-chart sums of :func:`sampeff.aggregate.chart_figures`, in one pass."""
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
    labels = np.ascontiguousarray(labels, dtype=np.int64)
    flags = [np.ascontiguousarray(x, dtype=np.bool_)
             for x in (use, foldover_mask, metrics.degenerate_uv_mask)]  # fmt: skip
    rows = [np.ascontiguousarray(x, dtype=np.float64)
            for x in (metrics.area_3d, metrics.uv_area, metrics.gamma, metrics.isotropy)]
    texture = np.ascontiguousarray(face_texture, dtype=np.int32)  # the mesh's own: no copy
    if texture.shape != labels.shape:
        texture = np.broadcast_to(texture, labels.shape).copy()
    lib().sampeff_chart_sums(
        ptr(labels), len(labels), n, ptr(flags[0]), *(ptr(r) for r in rows), ptr(flags[1]),
        ptr(flags[2]), ptr(texture), *(ptr(x) for x in out.values()),
        thread_count(len(labels)),
    )  # fmt: skip
    return out


def top_k(values, k, mask=None):
    """Indices of the ``k`` largest ``values[mask]``, largest first (ties: lower index first)."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    if mask is not None:
        mask = np.ascontiguousarray(mask, dtype=np.bool_)
    size = max(int(k), 1)
    out = np.empty(size, dtype=np.int64)
    top = np.empty(size)
    n = lib().sampeff_top_k(ptr(values), len(values), ptr(mask), size, ptr(out), ptr(top),
                            _native.BLOCK, thread_count(len(values)))  # fmt: skip
    if n == -2:
        raise MemoryError(f"the {k} largest of {len(values)} values: out of memory")
    return out[: min(n, int(k))]


def group_order(keys, n_keys):
    """``(order, starts)``: the indices grouped by key, each group ascending, as
    ``np.argsort(keys, kind="stable")`` orders them, by a counting sort (linear); group
    ``k`` is ``order[starts[k]:starts[k + 1]]``.  Keys outside ``[0, n_keys)`` are in none."""
    keys = np.ascontiguousarray(keys, dtype=np.int64)
    starts = np.empty(int(n_keys) + 1, dtype=np.int64)
    order = np.empty(len(keys), dtype=np.int64)
    if lib().sampeff_group_order(ptr(keys), len(keys), int(n_keys), ptr(starts),
                                 ptr(order)) == -2:  # fmt: skip
        raise MemoryError(f"groups of {len(keys)} faces: out of memory")
    return order[: starts[-1]], starts
