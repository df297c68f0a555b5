"""The best affine map of each chart on the texel lattice (DESIGN §8).

A chart's UVs may be mapped by any 2×2 ``A`` with ``det A > 0`` (plus a
translation) without changing its faces or seams.  Its per-face Jacobians
become ``J A⁻¹`` and its metric tensors ``A⁻ᵀ G A⁻¹``.  Maps are searched with
``det A = 1``; the scale is set across charts afterwards
(:mod:`sampeff.optimize._scales`).  A map is written

    A = R(θ) · diag(e^{t/2}, e^{-t/2}) · R(φ)ᵀ

(stretch by ``e^t`` along the UV direction ``φ``, then rotate by ``θ``
against the texel grid).  Scaling divides Γ; rotating changes Γ only through
the lattice (Γ < λ1 where the texel axes do not map to orthogonal
directions); the stretch ``t`` can make an anisotropic chart isotropic.

A map is judged with the chart's packed footprint: the objective of a chart
is ``S(Γ²) · bbox(A · chart)``, with ``S`` the maximum, the 99th area
percentile or the area mean of Γ² over its faces (``inf``, ``p99``, ``2``)
and ``bbox`` the area of its axis-aligned bounding box in the texel frame
(the rectangle a packer must find for it).  That is what rules out the
Γ-optimal shear of a 4:1 chart (a hexagonal lattice on the surface, 0.87 of
the isometric requirement, but a parallelogram that fills half its box) in
favour of the plain stretch in its principal frame, which fills its box.

The search starts in the chart's principal frame (the eigenvectors of the
area-weighted mean of ``G / √det G``, which give the stretch ``t0`` that
makes the chart isotropic on average), evaluates a grid of stretches around
``t0``, directions around ``φ0`` and rotations ``θ``, and refines the best
points by a pattern search.  The identity is always a candidate, so a
chart's objective never exceeds its input's.  On large charts the search
runs on a subset of faces (the largest λ1 under the identity and the
principal map, and an area-proportional sample for the quantile and mean
objectives); the chosen map is then evaluated exactly on every face, and for
``inf`` the search repeats with the faces that turned out worst.

During the search Γ comes from Gauss reduction of the quadratic form
``(a, b, c)`` of ``A⁻ᵀ G A⁻¹``, which loses a few digits on extreme shears;
the reported figures are always the exact reduction of the 3D vectors
(:func:`sampeff.stretch.spectral_stretch`).
"""

from __future__ import annotations

import math
import sys
from typing import NamedTuple

import numpy as np

from ..stretch import spectral_stretch

__all__ = [
    "COMPILED_MIN",
    "OBJECTIVES",
    "TRANSFORMS",
    "ChartMaps",
    "chart_hull",
    "chart_maps",
    "chart_statistics",
    "map_matrices",
]

#: objectives: the statistic of Γ over a chart that its scale equalizes
OBJECTIVES = ("p99", "inf", "2")
#: families of chart maps: general affine (det > 0), similarities, or scale only
TRANSFORMS = ("affine", "similarity", "scale")

#: area quantile of the ``p99`` objective (as in ``M_p99``)
_QUANTILE = 0.99
#: area-proportional draws of a chart's faces for the quantile and mean objectives
#: (at most; about four per face on small charts)
_DRAWS = 400
#: faces of largest λ1 under the identity and under the principal map, for the maximum
_TOP = 96
#: charts whose share of the layout's objective is below this get a coarse search
_MINOR = 1e-3
#: ... and so do those beyond the largest charts making up this share of it
_FULL_SHARE = 0.99
#: ... or beyond this many charts
_MAX_FULL = 256
#: charts below this share of it keep the identity (on a layout of thousands of charts,
#: together a few percent at most)
_NEGLIGIBLE = 1e-5
#: largest stretch searched (e^t): a chart made 64 times longer than wide is enough
_T_MAX = math.log(64.0)
#: charts searched in full from which ``backend="auto"`` compiles the map search (numba's
#: start-up, about 1.5 s, costs more than it saves on a few charts; with numba loaded
#: already, the search is always compiled)
COMPILED_MIN = 8
#: pattern-search refinements (each halves the step)
_REFINE = 7
#: moves at one step length, at most (a pattern search on a flat objective could wander)
_MOVES = 64
#: share of an atlas the packer fills with the charts' bounding boxes, against which a
#: chart's span (the atlas-shaped box around it) is weighed
_FILL = 0.9


class ChartMaps(NamedTuple):
    """The map chosen for every chart, and what it does."""

    #: (n_charts, 2, 2) det-1 linear maps from input texel units to output texel units
    linear: np.ndarray
    #: (n_charts, 3) the parameters (t, φ, θ) of each map (radians)
    params: np.ndarray
    #: (n_charts,) objective statistic of Γ (max, p99 or rms, world units per input
    #: texel) under the map, exact over all faces of the chart
    stat: np.ndarray
    #: (n_charts,) the same under the identity
    stat_identity: np.ndarray
    #: (n_charts,) bounding-box area of the mapped chart (input texels²)
    footprint: np.ndarray
    #: (n_charts,) the same under the identity
    footprint_identity: np.ndarray


def map_matrices(params):
    """``A`` and ``A⁻¹`` of maps ``(t, φ, θ)``: two ``(k, 2, 2)`` arrays.

    Examples
    --------
    The stretch that makes a 4:1 chart square, along v:

    >>> a, inv = map_matrices(np.array([[math.log(4), math.pi / 2, math.pi / 2]]))
    >>> (a[0] * 2).round(12) + 0.0
    array([[1., 0.],
           [0., 4.]])
    """
    p = np.atleast_2d(np.asarray(params, dtype=np.float64))
    t, phi, theta = p[:, 0], p[:, 1], p[:, 2]
    e = np.exp(0.5 * t)
    f = 1.0 / e
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    a = np.empty((len(p), 2, 2))
    inv = np.empty((len(p), 2, 2))
    # R(θ) diag(e, 1/e) R(φ)ᵀ and its inverse R(φ) diag(1/e, e) R(θ)ᵀ, element by element
    a[:, 0, 0] = ct * e * cp + st * f * sp
    a[:, 0, 1] = ct * e * sp - st * f * cp
    a[:, 1, 0] = st * e * cp - ct * f * sp
    a[:, 1, 1] = st * e * sp + ct * f * cp
    inv[:, 0, 0] = cp * f * ct + sp * e * st
    inv[:, 0, 1] = cp * f * st - sp * e * ct
    inv[:, 1, 0] = sp * f * ct - cp * e * st
    inv[:, 1, 1] = sp * f * st + cp * e * ct
    return a, inv


def _mapped_forms(a, b, c, inv):
    """Quadratic forms ``M^T G M`` for every map ``M`` (k, 2, 2) and face: (k, m) each."""
    m00, m01 = inv[:, 0, 0, None], inv[:, 0, 1, None]
    m10, m11 = inv[:, 1, 0, None], inv[:, 1, 1, None]
    a2 = m00 * m00 * a + 2.0 * m00 * m10 * b + m10 * m10 * c
    b2 = m00 * m01 * a + (m00 * m11 + m01 * m10) * b + m10 * m11 * c
    c2 = m01 * m01 * a + 2.0 * m01 * m11 * b + m11 * m11 * c
    return a2, b2, c2


def _shortest_squared(a, b, c):
    """Squared length of the shortest nonzero lattice vector of positive-definite forms.

    Gauss (Lagrange) reduction on the form: swap to ``a <= c``, subtract
    ``round(b / a)`` times the first vector from the second, repeat.

    Examples
    --------
    The basis (1, 0), (10.3, 1) reduces to (1, 0), (0.3, 1); the shortest is (1, 0):

    >>> float(_shortest_squared(np.array([1.0]), np.array([10.3]), np.array([107.09]))[0])
    1.0
    """
    a, b, c = a.copy(), b.copy(), c.copy()
    for _ in range(80):
        swap = a > c
        a, c = np.where(swap, c, a), np.where(swap, a, c)
        mu = np.rint(b / a)
        if not mu.any():
            break
        c = c - mu * (2.0 * b - mu * a)
        b = b - mu * a
    return np.minimum(a, c)


def _row_statistic(g2, w, objective):
    """The objective's statistic of Γ² per row of ``g2`` (k, m) with face weights ``w``."""
    if objective == "inf":
        return g2.max(axis=1)
    if objective == "2":
        return (g2 * w).sum(axis=1) / w.sum()
    order = np.argsort(g2, axis=1, kind="stable")
    cum = np.cumsum(w[order], axis=1)
    k = np.minimum((cum < _QUANTILE * cum[:, -1:]).sum(axis=1), g2.shape[1] - 1)
    return np.take_along_axis(g2, order[np.arange(len(g2)), k][:, None], axis=1)[:, 0]


def _extents(hull, a):
    """Bounding-box extents (k, 2) of ``A · hull`` for every map ``A`` (k, 2, 2)."""
    x = np.einsum("kij,hj->khi", a, hull)
    return x.max(axis=1) - x.min(axis=1)


def _bbox_areas(hull, a):
    """Bounding-box area of ``A · hull`` for every map ``A`` (k, 2, 2)."""
    ext = _extents(hull, a)
    return ext[:, 0] * ext[:, 1]


def _span_areas(hull, a, atlas):
    """Area of the atlas-shaped box around ``A · hull``: ``max(w/W, h/H)² · W H``.

    A chart packed into a ``W × H`` atlas takes at least that share of it
    whatever else is packed: its longer side, relative to the atlas's,
    bounds the scale it can have.
    """
    ext = _extents(hull, a)
    w, h = atlas
    r = np.maximum(ext[:, 0] / w, ext[:, 1] / h)
    return r * r * w * h


class _Chart:
    """One chart's search data and the objective of maps.

    ``forms``/``det`` hold two groups of faces: the first ``n_draws`` columns
    are area-proportional draws (equal weights: the quantile is an order
    statistic, the mean a plain mean), the others the faces of largest λ1,
    which only the maximum sees.  With ``max_ratio`` (``p99``), maps whose
    worst Γ exceeds ``max_ratio`` times their 99th percentile are refused.
    """

    def __init__(self, forms, det, n_draws, hull, objective, max_ratio=None, span=None,
                 compiled=False):  # fmt: skip
        self.compiled = compiled
        self.a, self.b, self.c = (np.ascontiguousarray(x, dtype=np.float64) for x in forms)
        det = np.ascontiguousarray(det, dtype=np.float64)
        self.det, self.n_draws, self.hull = det, n_draws, hull
        self.objective, self.max_ratio = objective, max_ratio
        #: (atlas (W, H), the other charts' objectives): judge the chart with its span
        self.span = span

    def values(self, params):
        _, inv = map_matrices(params)
        if self.compiled:
            from ._affinenb import mapped_gamma2

            g2 = mapped_gamma2(self.a, self.b, self.c, self.det, inv)
        else:
            a, b, c = _mapped_forms(self.a, self.b, self.c, inv)
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                g2 = self.det / _shortest_squared(a, b, c)
            g2 = np.where(np.isfinite(g2), g2, np.inf)
        if self.objective == "inf":
            return g2.max(axis=1)
        draws = g2[:, : self.n_draws]
        if self.objective == "2":
            return draws.mean(axis=1)
        k = max(math.ceil(_QUANTILE * self.n_draws) - 1, 0)
        q = np.partition(draws, k, axis=1)[:, k]
        if self.max_ratio is not None:
            q = np.where(g2.max(axis=1) <= self.max_ratio**2 * q, q, np.inf)
        return q

    def objective_of(self, params):
        params = np.atleast_2d(params)
        a, _ = map_matrices(params)
        v = self.values(params)
        box = v * _bbox_areas(self.hull, a)
        if self.span is None:
            return box
        atlas, rest = self.span
        with np.errstate(invalid="ignore"):
            return np.maximum(rest + box, _FILL * v * _span_areas(self.hull, a, atlas))


def _principal_frame(forms, det, w):
    """``(t0, φ0)``: the stretch and UV direction that make the chart isotropic on average."""
    a, b, c = forms
    root = np.sqrt(det)
    ww = w / root
    ma, mb, mc = float((ww * a).sum()), float((ww * b).sum()), float((ww * c).sum())
    half = 0.5 * math.hypot(ma - mc, 2.0 * mb)
    mean = 0.5 * (ma + mc)
    hi, lo = mean + half, mean - half
    if not (lo > 0 and hi > 0):
        return 0.0, 0.0
    t0 = min(0.5 * math.log(hi / lo), _T_MAX)
    phi0 = 0.5 * math.atan2(2.0 * mb, ma - mc)  # direction of the largest eigenvalue
    return t0, phi0


def _grid(transform, t0, phi0, coarse=False):
    step = (15.0 if coarse else 0.5) if transform == "similarity" else (15.0 if coarse else 4.0)
    thetas = np.deg2rad(np.arange(0.0, 90.0, step))
    if transform == "similarity":
        return np.c_[np.zeros_like(thetas), np.zeros_like(thetas), thetas]
    rows = [np.c_[np.zeros_like(thetas), np.zeros_like(thetas), thetas]]
    if t0 > 0.02:
        ts = t0 * (np.array([0.5, 1.0]) if coarse else
                   np.array([0.25, 0.5, 0.75, 0.9, 1.0, 1.1, 1.25, 1.5]))  # fmt: skip
    else:
        ts = np.array([0.1]) if coarse else np.array([0.05, 0.1, 0.2, 0.35])
    ts = ts[ts <= _T_MAX]
    dphis = [0.0] if coarse else [-30.0, -15.0, 0.0, 15.0, 30.0]
    for t in ts:
        for dphi in np.deg2rad(dphis):
            phi = phi0 + dphi
            extra = np.array([phi, phi - math.pi / 2])  # keep the chart's own orientation
            th = np.concatenate([thetas, np.mod(extra, math.pi / 2)])
            rows.append(np.c_[np.full_like(th, t), np.full_like(th, phi), th])
    return np.concatenate(rows)


def _refine(chart, starts, transform, t0):
    """Pattern search from each start; the best point and its objective."""
    best_p, best_v = np.zeros(3), math.inf  # the identity when nothing is finite
    dims = [2] if transform == "similarity" else [0, 1, 2]
    for p in starts:
        p = p.copy()
        v = float(chart.objective_of(p)[0])
        step = np.array([max(0.1 * t0, 0.03), math.radians(7.5), math.radians(2.0)])
        for _ in range(_REFINE):
            moved, moves = True, 0
            while moved and moves < _MOVES:
                moved, moves = False, moves + 1
                trial = []
                for d in dims:
                    for sign in (-1.0, 1.0):
                        q = p.copy()
                        q[d] += sign * step[d]
                        q[0] = min(max(q[0], 0.0), _T_MAX)
                        trial.append(q)
                trial = np.array(trial)
                vals = chart.objective_of(trial)
                k = int(np.argmin(vals))
                if vals[k] < v * (1.0 - 1e-9):
                    p, v, moved = trial[k], float(vals[k]), True
            step = step * 0.5
        if v < best_v:
            best_p, best_v = p, v
    return best_p, best_v


def _search_faces(forms, area, objective, principal_inv):
    """``(faces, n_draws)``: area-proportional draws, then the faces of largest λ1."""
    n = len(area)
    a, b, c = forms
    lam1 = 0.5 * (a + c) + np.sqrt(0.25 * (a - c) ** 2 + b * b)
    pa, pb, pc = (x[0] for x in _mapped_forms(a, b, c, principal_inv[None]))
    lam1p = 0.5 * (pa + pc) + np.sqrt(0.25 * (pa - pc) ** 2 + pb * pb)
    top = np.union1d(
        np.argsort(-lam1, kind="stable")[:_TOP], np.argsort(-lam1p, kind="stable")[:_TOP]
    )
    if objective == "inf":
        return top, 0
    m = int(min(_DRAWS, max(16, 4 * n)))
    cum = np.cumsum(area)
    draws = np.searchsorted(cum, (np.arange(m) + 0.5) / m * cum[-1], side="left")
    draws = np.minimum(draws, n - 1)
    return np.concatenate([draws, top]), m


def chart_hull(points):
    """Vertices of the convex hull of 2D points (all points when they are collinear).

    Examples
    --------
    >>> chart_hull(np.array([[0.0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]])).shape
    (4, 2)
    """
    points = np.unique(np.asarray(points, dtype=np.float64), axis=0)
    if len(points) < 3:
        return points
    from scipy.spatial import ConvexHull, QhullError

    try:
        return points[ConvexHull(points).vertices]
    except QhullError:
        return points


def chart_statistics(gamma, area, labels, n_charts, objective):
    """The objective's statistic of Γ per chart, exact: max, p99 (area) or rms (area).

    Faces with zero area or non-finite Γ must be left out by the caller
    (``labels`` of -1 are ignored).  Charts without faces get 0.

    Examples
    --------
    >>> chart_statistics(np.array([1.0, 2.0, 3.0]), np.ones(3), np.array([0, 0, 1]), 2, "inf")
    array([2., 3.])
    """
    keep = labels >= 0
    gamma, area, labels = gamma[keep], area[keep], labels[keep]
    out = np.zeros(n_charts)
    if objective == "inf":
        np.maximum.at(out, labels, gamma)
        return out
    if objective == "2":
        num = np.bincount(labels, weights=area * gamma * gamma, minlength=n_charts)
        den = np.bincount(labels, weights=area, minlength=n_charts)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(den > 0, np.sqrt(num / np.where(den > 0, den, 1.0)), 0.0)
    order = np.lexsort((gamma, labels))
    lab, g, w = labels[order], gamma[order], area[order]
    cum = np.cumsum(w)
    total = np.bincount(lab, weights=w, minlength=n_charts)
    ends = np.cumsum(np.bincount(lab, minlength=n_charts))
    starts = ends - np.bincount(lab, minlength=n_charts)
    before = np.where(starts > 0, cum[np.maximum(starts - 1, 0)], 0.0)
    k = np.searchsorted(cum, before + _QUANTILE * total, side="left")
    k = np.minimum(np.maximum(k, starts), ends - 1)
    has = ends > starts
    out[has] = g[k[has]]
    return out


def _exact_gamma(jac, inv_per_face):
    return spectral_stretch(np.einsum("fij,fjk->fik", jac, inv_per_face))


class _Search(NamedTuple):
    """What the map search of one chart and the exact figures read (:func:`chart_maps`)."""

    jac: np.ndarray
    area: np.ndarray
    labels: np.ndarray
    n_charts: int
    hulls: list
    objective: str
    transform: str
    forms: tuple
    det: np.ndarray
    ok: np.ndarray
    lab: np.ndarray
    gamma_id: np.ndarray
    minor: np.ndarray
    group: np.ndarray
    bound: np.ndarray | None
    compiled: bool
    order: np.ndarray
    bounds: np.ndarray


def _search_chart(st, ci, span=None):
    """The best map of chart ``ci`` (its parameters)."""
    jac, area, hulls, objective, transform = st.jac, st.area, st.hulls, st.objective, st.transform
    fa, fb, fc = st.forms
    det, ok, minor, group = st.det, st.ok, st.minor, st.group
    bound, compiled = st.bound, st.compiled
    order, bounds = st.order, st.bounds
    ids = order[bounds[ci] : bounds[ci + 1]]
    ids = ids[ok[ids]]
    if len(ids) == 0:
        return np.zeros(3)
    forms = (fa[ids], fb[ids], fc[ids])
    t0, phi0 = _principal_frame(forms, det[ids], area[ids])
    if transform == "similarity":
        t0 = 0.0
    _, pinv = map_matrices(np.array([[t0, phi0, 0.0]]))
    pick, n_draws = _search_faces(forms, area[ids], objective, pinv[0])
    grid = _grid(transform, t0, phi0, coarse=bool(minor[ci]) and span is None)
    max_ratio = None
    if bound is not None:  # the sample's estimate of the identity's ratio passes too
        probe = _Chart(tuple(f[pick] for f in forms), det[ids][pick], n_draws,
                       hulls[ci], "inf", compiled=compiled)  # fmt: skip
        top = float(probe.values(np.zeros((1, 3)))[0])
        probe.objective = "p99"
        q = float(probe.values(np.zeros((1, 3)))[0])
        own = math.sqrt(top / q) if q > 0 else 1.0
        max_ratio = max(float(bound[group[ci]]), own) * (1 + 1e-9)
    best = np.zeros(3)
    for _round in range(3):
        chart = _Chart(tuple(f[pick] for f in forms), det[ids][pick], n_draws,
                       hulls[ci], objective, max_ratio, span, compiled)  # fmt: skip
        vals = chart.objective_of(grid)
        if minor[ci] and span is None:
            best = grid[int(np.argmin(vals))]
        else:
            starts = grid[np.argsort(vals, kind="stable")[:3]]
            best, _ = _refine(chart, starts, transform, t0)
        if objective == "2":
            break
        # the worst faces under the chosen map must be among the searched ones
        _, inv = map_matrices(best[None])
        g = _exact_gamma(jac[ids], np.broadcast_to(inv[0], (len(ids), 2, 2)))
        worst = np.argsort(-g, kind="stable")[:_TOP]
        if g[worst[0]] <= g[pick].max() * (1 + 1e-9):
            break
        pick = np.concatenate([pick, np.setdiff1d(worst, pick[n_draws:])])
    return best


def _exact_figures(st, params, previous=None, changed=None):
    """Exact Γ, statistics and footprints under ``params``; with ``previous``
    (the figures of other params), recomputed for the ``changed`` charts only."""
    jac, area, labels, n_charts, hulls = st.jac, st.area, st.labels, st.n_charts, st.hulls
    objective, ok, lab, gamma_id = st.objective, st.ok, st.lab, st.gamma_id
    order, bounds = st.order, st.bounds
    linear, inv = map_matrices(params)
    if previous is None:
        gamma = gamma_id.copy()
        moved = ok & np.any(params != 0.0, axis=1)[labels]
        gamma[moved] = _exact_gamma(jac[moved], inv[labels[moved]])
        stat = chart_statistics(gamma, area, lab, n_charts, objective)
        fp = np.array([_bbox_areas(h, linear[i][None])[0] for i, h in enumerate(hulls)])
        return linear, gamma, stat, fp
    _, gamma, stat, fp = (np.array(x, copy=True) for x in previous)
    changed = np.asarray(changed, dtype=np.int64)
    faces = np.concatenate([order[bounds[c] : bounds[c + 1]] for c in changed])
    faces = faces[ok[faces]]
    gamma[faces] = _exact_gamma(jac[faces], inv[labels[faces]])
    sub = np.full(len(labels), -1)
    sub[faces] = labels[faces]
    stat[changed] = chart_statistics(gamma, area, sub, n_charts, objective)[changed]
    for c in changed:
        fp[c] = _bbox_areas(hulls[c], linear[c][None])[0]
    return linear, gamma, stat, fp


def _judged_by_span(st, params, figures, identity, atlas, free):
    """Charts whose atlas-shaped box outweighs the group's boxes, searched again with
    their span (``params`` updated in place): ``(again, linear, gamma, stat, fp)``."""
    hulls, group = st.hulls, st.group
    linear, gamma, stat, fp = figures
    stat_id, fp_id = identity
    again = []  # charts judged with their span
    # a chart whose atlas-shaped box outweighs every chart's bounding box is judged
    # with its span (a long chart cannot use a square atlas)
    atlas = np.asarray(atlas, dtype=np.float64)
    span_id = np.array([_span_areas(h, np.eye(2)[None], atlas[group[i]])[0]
                        for i, h in enumerate(hulls)])  # fmt: skip
    box = stat * stat * fp
    total = np.bincount(group, weights=box, minlength=len(atlas))
    for ci in free:
        span_c = _span_areas(hulls[ci], linear[ci][None], atlas[group[ci]])[0]
        if _FILL * stat[ci] ** 2 * span_c > 0.5 * total[group[ci]]:
            again.append(ci)
    for ci in again:
        rest = total[group[ci]] - box[ci]
        params[ci] = _search_chart(st, ci, (atlas[group[ci]], rest))
    if again:
        first = (linear, gamma, stat, fp)
        linear, gamma, stat, fp = _exact_figures(st, params, first, again)
        for ci in again:  # never worse than the identity on the same footing
            rest = total[group[ci]] - box[ci]
            span_c = _span_areas(hulls[ci], linear[ci][None], atlas[group[ci]])[0]
            chosen = max(rest + stat[ci] ** 2 * fp[ci], _FILL * stat[ci] ** 2 * span_c)
            ident = max(rest + stat_id[ci] ** 2 * fp_id[ci],
                        _FILL * stat_id[ci] ** 2 * span_id[ci])  # fmt: skip
            if not chosen <= ident * (1 + 1e-12):
                params[ci] = 0.0
        linear, gamma, stat, fp = _exact_figures(st, params, (linear, gamma, stat, fp), again)
    return again, linear, gamma, stat, fp


def chart_maps(jac, area, usable, labels, n_charts, hulls, *, objective, transform, fixed,
               group=None, atlas=None, start=None, backend="auto", progress=None):  # fmt: skip
    """The det-1 map of every chart that minimizes its objective after packing.

    Parameters
    ----------
    jac : (n_faces, 3, 2) float array
        Jacobians in input texel units (NaN where the UV area is zero).
    area : (n_faces,) float array
        3D areas.
    usable : (n_faces,) bool array
        Faces that count (positive 3D and UV area).
    labels : (n_faces,) int array
        Chart of every face, ``0..n_charts-1``.
    n_charts : int
    hulls : list of (h, 2) float arrays
        Convex hull of each chart in input texel units.
    objective : {"p99", "inf", "2"}
    transform : {"affine", "similarity", "scale"}
    fixed : (n_charts,) bool array
        Charts that keep the identity (locked, or without usable faces).
    group : (n_charts,) int array, optional
        Charts packed together (a texture): with ``p99``, no chart's map may
        make its worst Γ more than the group's largest worst-to-p99 ratio
        under the identity times its p99, so that ``M_inf`` does not grow for
        the sake of ``M_p99``.
    atlas : (n_groups, 2) float array, optional
        The shape ``(W, H)`` of each group's atlas, when it is fixed: a
        chart whose atlas-shaped box (its longer side against the atlas's)
        would outweigh the group's bounding boxes is judged with it, so that
        a dominant chart is not stretched longer than the atlas can hold.
    start : ChartMaps, optional
        The maps of the same call without ``atlas``: only the charts its
        span concerns are searched again.
    backend : {"auto", "numpy", "compiled"}
        The map search's Γ² (:mod:`~sampeff.optimize._affinenb`):
        ``auto`` compiles it from :data:`COMPILED_MIN` charts on (or when
        numba is loaded already); both give the same figures.
    progress : callable(done, total), optional

    Returns
    -------
    ChartMaps
    """
    params = np.zeros((n_charts, 3))
    group = np.zeros(n_charts, dtype=np.int64) if group is None else np.asarray(group)
    s, t = jac[:, :, 0], jac[:, :, 1]
    fa, fb, fc = (np.einsum("ij,ij->i", x, y) for x, y in ((s, s), (s, t), (t, t)))
    cross = np.cross(s, t)
    det = np.einsum("ij,ij->i", cross, cross)
    ok = usable & (det > 0) & np.isfinite(det)
    if backend not in ("auto", "numpy", "compiled"):
        raise ValueError(f"backend: expected 'auto', 'numpy' or 'compiled', got {backend!r}")
    lab = np.where(ok, labels, -1)
    gamma_id = np.zeros(len(labels))
    gamma_id[ok] = spectral_stretch(jac[ok])
    stat_id = chart_statistics(gamma_id, area, lab, n_charts, objective)
    max_id = chart_statistics(gamma_id, area, lab, n_charts, "inf")
    fp_id = np.array([_bbox_areas(h, np.eye(2)[None])[0] for h in hulls])
    contrib = stat_id * stat_id * fp_id
    total = np.bincount(group, weights=contrib, minlength=int(group.max(initial=0)) + 1)
    minor = contrib < _MINOR * total[group]
    # beyond the charts that make up _FULL_SHARE of their group's requirement (at most
    # _MAX_FULL of them), a coarse search; below _NEGLIGIBLE of it, none
    rank = np.lexsort((np.arange(n_charts), -contrib, group))
    share = np.zeros(n_charts)
    with np.errstate(invalid="ignore", divide="ignore"):
        share[rank] = np.where(total[group[rank]] > 0, contrib[rank] / total[group[rank]], 0.0)
    before = np.zeros(n_charts)
    place = np.zeros(n_charts, dtype=np.int64)
    for g in np.unique(group):
        in_g = rank[group[rank] == g]
        before[in_g] = np.cumsum(share[in_g]) - share[in_g]
        place[in_g] = np.arange(len(in_g))
    minor |= (before >= _FULL_SHARE) | (place >= _MAX_FULL)
    negligible = minor & (share < _NEGLIGIBLE)
    searched = int((~fixed & ~minor).sum()) if transform != "scale" else 0
    compiled = backend == "compiled" or (
        backend == "auto" and ("numba" in sys.modules or searched >= COMPILED_MIN)
    )
    bound = None
    if objective == "p99":
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(stat_id > 0, max_id / stat_id, 1.0)
        bound = np.zeros(len(total))
        np.maximum.at(bound, group, ratio)
    order = np.argsort(labels, kind="stable")
    bounds = np.searchsorted(labels[order], np.arange(n_charts + 1))
    tick = progress or (lambda done, total: None)
    st = _Search(jac, area, labels, n_charts, hulls, objective, transform, (fa, fb, fc), det,
                 ok, lab, gamma_id, minor, group, bound, compiled, order, bounds)  # fmt: skip

    free = (np.flatnonzero(~fixed & ~negligible) if transform != "scale"
            else np.zeros(0, dtype=np.int64))  # fmt: skip
    if start is not None:
        params = np.array(start.params, dtype=np.float64)
    else:
        for k, ci in enumerate(free):
            params[ci] = _search_chart(st, ci)
            tick(k + 1, len(free))
    linear, gamma, stat, fp = _exact_figures(st, params)
    again = []  # charts judged with their span
    if atlas is not None and len(free):
        again, linear, gamma, stat, fp = _judged_by_span(
            st, params, (linear, gamma, stat, fp), (stat_id, fp_id), atlas, free
        )
    # the exact figures may disagree with the search's estimate: never worse than the
    # identity, and (p99) never a worst Γ beyond the group's bound
    worse = ~fixed & (stat * stat * fp > stat_id * stat_id * fp_id * (1 + 1e-12))
    worse[again] = False  # checked on their own footing above
    if bound is not None:
        mx = chart_statistics(gamma, area, lab, n_charts, "inf")
        worse |= mx > bound[group] * stat * (1 + 1e-6)
    if worse.any():
        params[worse] = 0.0
        linear[worse] = np.eye(2)
        stat[worse], fp[worse] = stat_id[worse], fp_id[worse]
    return ChartMaps(linear, params, stat, stat_id, fp, fp_id)
