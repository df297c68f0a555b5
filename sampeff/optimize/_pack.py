"""Repacking mapped charts with xatlas's packer, and undoing what it does to them.

The charts arrive in texel units at a common scale ``λ = 1`` (each already
mapped and scaled, centred on itself).  xatlas packs them at a trial ``λ``;
the largest ``λ`` whose charts fit one atlas of the asked size is found by
bisection (``--aspect keep``), or xatlas picks the rectangle (``free``).
xatlas behaviour handled here (xatlas 0.0.11, measured):

- it stretches every chart per axis to whole texels, by ``ceil(extent) /
  extent`` (up to 1.12 on small charts), which changes Γ and isotropy: each
  chart's transform is refitted from xatlas's output (least squares), its
  stretch dropped, and the UVs rebuilt in float64 from the chart's own
  coordinates, centred where xatlas put the stretched chart (so a chart moves
  by under half a texel inside the raster xatlas reserved for it);
- ``rotate_charts`` is a transpose (Γ unchanged, but the chart is mirrored):
  off unless asked for; ``rotate_charts_to_axis`` rotates arbitrarily and
  changes Γ: always off, the rotation is the optimizer's;
- it treats a UV mesh as a copy of an earlier one when their declarations
  match, data pointers included, so a freed and reused buffer can silently
  duplicate a chart: every array handed to xatlas stays referenced until its
  atlas is generated;
- UV-mesh charts are its connected components by shared vertex: corners are
  welded by value within each chart, and every chart has a material of its
  own so that overlapping charts are never merged; a packing whose chart
  count differs from the charts given is refused;
- its resolution is square: a W×H target is packed in a square of side
  ``max(W, H)`` in which the charts are scaled by ``max/W`` and ``max/H``
  (a packing stays a packing under that affine map).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..charts import weld_by_value
from ..errors import MethodFailedError
from ..pack import MAX_ATLAS_RESOLUTION, atlas_result

__all__ = [
    "NoFitError",
    "Packing",
    "chart_corners",
    "first_scale",
    "fit_scale",
    "outline_faces",
    "pack_at",
    "packing_proxy",
]

#: relative precision of the bisection on the largest scale that fits
_FIT_RTOL = 0.006
#: share of the atlas the charts' grown bounding boxes are expected to fill
_FILL = 0.8


class NoFitError(MethodFailedError):
    """The charts do not fit the atlas (at the scale asked for, or at any)."""


class Packing(NamedTuple):
    """Charts placed in one atlas."""

    #: (n_uv, 2) float64 UVs in the atlas's unit square
    uv: np.ndarray
    #: (W, H) texels
    size: tuple[int, int]
    #: texels of the atlas per unit of the charts' coordinates
    scale: float
    #: xatlas runs
    n_packs: int
    #: (n_charts,) True where xatlas transposed the chart (``rotate_charts``)
    transposed: np.ndarray


def chart_corners(uv, uv_faces, labels):
    """One UV vertex per (chart, distinct UV value): ``(corner_uv_index, new_faces, chart_of)``.

    Charts never share a UV vertex (so each can move alone), and within a
    chart equal UV values share one (so xatlas sees each chart as one
    connected piece).

    Examples
    --------
    >>> uv = np.array([[0.0, 0], [1, 0], [0, 1], [1, 0]])
    >>> src, faces, chart = chart_corners(uv, np.array([[0, 1, 2], [3, 1, 2]]), np.array([0, 1]))
    >>> src.tolist(), faces.tolist(), chart.tolist()
    ([0, 1, 2, 3, 2], [[0, 1, 2], [3, 3, 4]], [0, 0, 0, 1, 1])
    """
    value, n_values = weld_by_value(uv)
    labels = np.asarray(labels, dtype=np.int64)
    key = labels[:, None] * np.int64(n_values) + value[uv_faces]
    keys, first, inv = np.unique(key.ravel(), return_index=True, return_inverse=True)
    src = np.asarray(uv_faces).ravel()[first].astype(np.int64)
    return src, inv.reshape(-1, 3).astype(np.int64), (keys // n_values).astype(np.int64)


def _pack_options(resolution, padding, rotate):
    import xatlas

    po = xatlas.PackOptions()
    po.resolution = int(resolution)
    po.padding = int(padding)
    po.texels_per_unit = 1.0
    po.bilinear = True
    po.blockAlign = False
    po.bruteForce = False
    po.rotate_charts = bool(rotate)
    po.rotate_charts_to_axis = False
    return po


#: a face xatlas packs must have a float32 area above its FLT_EPSILON by this factor
_AREA_MARGIN = 4.0
#: smallest extent (texels) of the box that stands in for a chart without area
_MIN_EXTENT = 0.05


#: charts of at least this many faces are packed by their outline when it is simple
_OUTLINE_MIN = 64
#: ... on layouts of at least this many faces (on fewer, xatlas is quick and numba's
#: start-up is not)
_OUTLINE_TOTAL = 2_000


def _polygon_area(points):
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float((x * np.roll(y, -1) - np.roll(x, -1) * y).sum())


def _boundary_loops(chart_rows, out_deg, nxt, seen):
    """The boundary loops of one chart, walked from its rows (``seen`` marks the rows
    walked, across charts); ``None`` where one does not close."""
    loops = []
    for start in chart_rows[out_deg[chart_rows] == 1]:
        if seen[start]:
            continue
        loop = [start]
        seen[start] = True
        v = nxt[start]
        while v != start and v >= 0 and not seen[v]:
            loop.append(v)
            seen[v] = True
            v = nxt[v]
        if v != start:
            loops = None
            break
        loops.append(np.array(loop, dtype=np.int64))
    return loops


def _outline_triangles(local, loops, signed, chart_rows, chart_faces, ear_clip):
    """The ear-clipped triangles of one chart's outer loop and the rows they hold, or
    ``None`` where they would not cover the chart exactly (``ear_clip``: the compiled
    clipper, :func:`~sampeff.optimize._packnb.ear_clip`)."""
    areas = [_polygon_area(local[lp]) for lp in loops]
    k = int(np.argmax(np.abs(areas)))
    outer = loops[k] if areas[k] > 0 else loops[k][::-1]
    # corners on a straight edge cut into triangles of no area: leave them out
    q = local[outer]
    d_in, d_out = q - np.roll(q, 1, axis=0), np.roll(q, -1, axis=0) - q
    turn = d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0]
    straight = turn == 0
    if (straight & ((d_in * d_out).sum(axis=1) <= 0)).any():
        return None  # a spike of no width
    outer = outer[~straight]
    if len(outer) < 3:
        return None
    total = float(np.abs(signed[chart_faces]).sum())
    holes = sum(abs(a) for i, a in enumerate(areas) if i != k)
    if not abs(abs(areas[k]) - holes - total) <= 1e-9 * abs(areas[k]):
        return None  # the faces do not tile the outline (overlaps)
    pts = local[outer]
    tri = ear_clip(np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]))
    if len(tri) != len(outer) - 2:
        return None
    p = pts[tri]
    tri_area = 0.5 * np.abs(
        (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
        - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0])
    )
    if not abs(tri_area.sum() - abs(areas[k])) <= 1e-9 * abs(areas[k]):
        return None  # not a simple polygon after all
    # ears of (next to) no area: their middle corner lies on the edge that replaces it
    tri = outer[tri[tri_area > 1e-9 * abs(areas[k])]]
    held = np.unique(tri)
    lo, hi = local[held].min(axis=0), local[held].max(axis=0)
    box = local[chart_rows]
    if (box < lo).any() or (box > hi).any():
        return None  # the triangles must span the chart's bounding box
    return tri, held


def outline_faces(local, faces, chart_of, n_charts):
    """The faces to pack: a chart's outline, ear-clipped, where that covers it exactly.

    xatlas's packing time grows with the triangles it rasterizes; only the
    region a chart covers matters to it.  A chart of :data:`_OUTLINE_MIN`
    faces or more, none flipped, whose boundary is one simple loop around
    (holes are filled: the hull of their loop is covered) is packed by the
    triangles of that loop; any other keeps its faces.

    Parameters
    ----------
    local : (n_rows, 2) float array
        Chart coordinates (any common scale).
    faces : (n_faces, 3) int array
        Indices into ``local``; charts share no row.
    chart_of : (n_rows,) int array
    n_charts : int

    Returns
    -------
    faces : (k, 3) int64 array
        The faces to pack, in rows of ``local``.
    members : (n_rows,) bool array
        The rows the packing must hold together: those of the faces.

    Examples
    --------
    A fan of 64 triangles around a square's centre is packed as two (62 ears, 60 of
    them of no area along the square's sides; on layouts of 2,000 faces or more).

    >>> t = np.linspace(0.0, 4.0, 17)[:-1]
    >>> ring = np.concatenate([np.c_[t, 0 * t], np.c_[4 + 0 * t, t], np.c_[4 - t, 4 + 0 * t],
    ...                        np.c_[0 * t, 4 - t]])
    >>> pts = np.r_[ring, [[2.0, 2.0]]]
    >>> fan = np.c_[np.full(64, 64), np.arange(64), (np.arange(64) + 1) % 64]
    >>> many = np.concatenate([fan + 65 * k for k in range(32)])
    >>> out, members = outline_faces(np.tile(pts, (32, 1)), many, np.repeat(np.arange(32), 65),
    ...                              32)
    >>> len(out), int(members.sum())
    (64, 128)
    """
    from ._packnb import ear_clip

    faces = np.asarray(faces, dtype=np.int64)
    chart_of = np.asarray(chart_of, dtype=np.int64)
    n_rows = len(local)
    chart_face = chart_of[faces[:, 0]]
    per_chart = np.bincount(chart_face, minlength=n_charts)
    big = per_chart >= _OUTLINE_MIN
    members = np.ones(n_rows, dtype=bool)
    if not big.any() or len(faces) < _OUTLINE_TOTAL:
        return faces, members
    e = local[faces[:, 1]] - local[faces[:, 0]]
    g = local[faces[:, 2]] - local[faces[:, 0]]
    signed = 0.5 * (e[:, 0] * g[:, 1] - e[:, 1] * g[:, 0])
    pos = np.bincount(chart_face, weights=signed > 0, minlength=n_charts)
    neg = np.bincount(chart_face, weights=signed < 0, minlength=n_charts)
    big &= (pos == 0) | (neg == 0)  # no fold-over
    # directed edges; a boundary edge's reverse is in no face
    src = faces[:, [0, 1, 2]].ravel()
    dst = faces[:, [1, 2, 0]].ravel()
    key = src * np.int64(n_rows) + dst
    rev = dst * np.int64(n_rows) + src
    sorted_key = np.sort(key)
    at = np.minimum(np.searchsorted(sorted_key, rev), len(key) - 1)
    boundary = sorted_key[at] != rev
    b_src, b_dst = src[boundary], dst[boundary]
    out_deg = np.bincount(b_src, minlength=n_rows)
    bad = np.zeros(n_charts, dtype=bool)
    bad[chart_of[b_src[out_deg[b_src] != 1]]] = True
    big &= ~bad
    nxt = np.full(n_rows, -1, dtype=np.int64)
    nxt[b_src] = b_dst
    keep = np.ones(len(faces), dtype=bool)
    extra = []
    order = np.argsort(chart_of, kind="stable")
    bounds = np.searchsorted(chart_of[order], np.arange(n_charts + 1))
    face_order = np.argsort(chart_face, kind="stable")
    face_bounds = np.searchsorted(chart_face[face_order], np.arange(n_charts + 1))
    seen = np.zeros(n_rows, dtype=bool)
    for c in np.flatnonzero(big):
        chart_rows = order[bounds[c] : bounds[c + 1]]
        chart_faces = face_order[face_bounds[c] : face_bounds[c + 1]]
        loops = _boundary_loops(chart_rows, out_deg, nxt, seen)
        if not loops:
            continue
        outline = _outline_triangles(local, loops, signed, chart_rows, chart_faces, ear_clip)
        if outline is None:
            continue
        tri, held = outline
        keep[chart_faces] = False
        members[chart_rows] = False
        members[held] = True
        extra.append(tri)
    return np.concatenate([faces[keep], *extra]), members


class _Proxy(NamedTuple):
    """What xatlas packs for the charts: triangles whose union covers each chart."""

    #: (m, 2) float32 coordinates handed to xatlas (the charts' rows, then extra points)
    coords: np.ndarray
    #: (k, 3) uint32 triangles, (k, 1) uint32 chart of each (its material)
    faces: np.ndarray
    material: np.ndarray
    #: (m,) chart of every coordinate row
    chart_of: np.ndarray
    #: (n_charts,) True where a chart is stood in for by its convex hull (or a box)
    outlined: np.ndarray


def _areas32(c32, faces):
    """Triangle areas as xatlas computes them (float32, its order of operations)."""
    v1, v2, v3 = c32[faces[:, 0]], c32[faces[:, 1]], c32[faces[:, 2]]
    cross = (v2[:, 0] - v1[:, 0]) * (v3[:, 1] - v1[:, 1]) - (v3[:, 0] - v1[:, 0]) * (
        v2[:, 1] - v1[:, 1]
    )
    return np.abs(cross) * np.float32(0.5)


def _whole_charts(n_rows, faces, keep, chart_of, n_charts, members=None):
    """(n_charts,) True where the ``keep`` faces join every row of a chart (every one of
    ``members``) into one piece."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    f = faces[keep]
    i = np.r_[f[:, 0], f[:, 1]]
    j = np.r_[f[:, 1], f[:, 2]]
    graph = coo_matrix((np.ones(len(i), dtype=np.int8), (i, j)), shape=(n_rows, n_rows))
    _, comp = connected_components(graph, directed=False)
    if members is not None:
        chart_of, comp = chart_of[members], comp[members]
    lo = np.full(n_charts, np.iinfo(np.int64).max)
    hi = np.full(n_charts, -1)
    np.minimum.at(lo, chart_of, comp)
    np.maximum.at(hi, chart_of, comp)
    return lo == hi


def _outline(points, lift):
    """A chart's stand-in: its convex hull as a fan ``(extra_points, triangles)`` with the
    points numbered from ``lift`` on, or ``None`` when the hull is too thin."""
    from ._affine import chart_hull

    hull = chart_hull(points).astype(np.float32)
    if len(hull) < 3:
        return None
    k = len(hull)
    pts = np.r_[hull, hull.mean(axis=0, keepdims=True)]
    tri = np.c_[np.full(k, k), np.arange(k), np.r_[np.arange(1, k), 0]]
    if not (_areas32(pts, tri) > _AREA_MARGIN * np.finfo(np.float32).eps).all():
        return None
    return pts, tri + lift


def _box(points, lift):
    """A box around a chart (its bounding box, at least :data:`_MIN_EXTENT` texels a side)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    mid, half = 0.5 * (lo + hi), np.maximum(0.5 * (hi - lo), 0.5 * _MIN_EXTENT)
    pts = (mid + half * np.array([[-1.0, -1], [1, -1], [1, 1], [-1, 1]])).astype(np.float32)
    return pts, np.array([[0, 1, 2], [0, 2, 3]]) + lift


def packing_proxy(coords, faces, chart_of, n_charts, outlined=None, members=None):
    """The triangles xatlas packs for charts at their trial coordinates.

    xatlas's UV-mesh charts are the pieces its flood fill finds over shared
    UV values, and it ignores faces whose float32 area is at most
    ``FLT_EPSILON``: a chart joined only through zero-area faces would come
    back as two charts placed apart, a chart of zero-area faces as none.
    So a chart is packed with its own faces only when those of positive
    area join all its corners into one piece; otherwise (and where
    ``outlined`` says so) with its convex hull as a fan, or a box where even
    that has no area.  Either covers the chart, so packings never overlap.

    Parameters
    ----------
    coords : (n_rows, 2) float array
        Chart coordinates in texels of the atlas.
    faces : (n_faces, 3) int array
    chart_of : (n_rows,) int array
    n_charts : int
    outlined : (n_charts,) bool array, optional
        Charts to stand in for by their hull whatever their faces.
    members : (n_rows,) bool array, optional
        The rows the faces must join (default: all; :func:`outline_faces`
        leaves a chart's inner rows out).

    Returns
    -------
    _Proxy

    Examples
    --------
    Two triangles joined only through a zero-area one: the hull stands in.

    >>> c = np.array([[0.0, 0], [1, 0], [0, 1], [2, 0], [3, 0], [3, 1]])
    >>> p = packing_proxy(c, np.array([[0, 1, 2], [1, 3, 4], [3, 4, 5]]), np.zeros(6, int), 1)
    >>> bool(p.outlined[0]), len(p.faces)
    (True, 4)
    """
    c32 = np.ascontiguousarray(coords, dtype=np.float32)
    faces = np.asarray(faces, dtype=np.int64)
    chart_of = np.asarray(chart_of, dtype=np.int64)
    keep = _areas32(c32, faces) > _AREA_MARGIN * np.finfo(np.float32).eps
    whole = _whole_charts(len(c32), faces, keep, chart_of, n_charts, members)
    out = ~whole if outlined is None else (~whole | np.asarray(outlined, dtype=bool))
    chart_of_face = chart_of[faces[:, 0]]
    own = keep & ~out[chart_of_face]
    pts, tris, mats, extra_chart = [c32], [faces[own]], [chart_of_face[own]], []
    lift = len(c32)
    if out.any():
        order = np.argsort(chart_of, kind="stable")
        bounds = np.searchsorted(chart_of[order], np.arange(n_charts + 1))
        for c in np.flatnonzero(out):
            rows = c32[order[bounds[c] : bounds[c + 1]]].astype(np.float64)
            piece = _outline(rows, lift) or _box(rows, lift)
            pts.append(piece[0])
            tris.append(piece[1])
            mats.append(np.full(len(piece[1]), c))
            extra_chart.append(np.full(len(piece[0]), c))
            lift += len(piece[0])
    return _Proxy(
        np.ascontiguousarray(np.concatenate(pts), dtype=np.float32),
        np.ascontiguousarray(np.concatenate(tris), dtype=np.uint32),
        np.ascontiguousarray(np.concatenate(mats)[:, None], dtype=np.uint32),
        np.concatenate([chart_of, *extra_chart]).astype(np.int64),
        out,
    )


class _Trial(NamedTuple):
    fits: bool
    atlas: object
    coords: np.ndarray  # float64 chart coordinates at the trial scale (texels of xatlas's frame)
    proxy: _Proxy


def _run(proxy, resolution, padding, rotate, keep):
    import xatlas

    keep.append(proxy)  # every array stays alive until the atlas is generated (and after)
    atlas = xatlas.Atlas()
    atlas.add_uv_mesh(proxy.coords, proxy.faces, proxy.material)
    atlas.generate(xatlas.ChartOptions(), _pack_options(resolution, padding, rotate))
    return atlas


def _refit(coords, chart_of, n_charts, fit_coords, fit_out, fit_chart, rotate):
    """Rebuild xatlas's placement of every chart without its per-axis stretch.

    ``fit_coords`` are the points given to xatlas that it placed (of chart
    ``fit_chart``), ``fit_out`` where it placed them (texels).  Per chart,
    ``out ≈ M coords + t``; ``M`` is a per-axis stretch (a transposed one
    with ``rotate``).  The chart's own coordinates ``coords`` are placed with
    the orientation of ``M`` and the image of their bounding-box centre
    under the fitted map (the stand-ins of :func:`packing_proxy` share the
    chart's bounding box, or its centre).
    """
    n = np.bincount(fit_chart, minlength=n_charts).astype(np.float64)
    nz = np.maximum(n, 1.0)

    def mean(x):
        return (
            np.stack(
                [np.bincount(fit_chart, weights=x[:, d], minlength=n_charts) for d in range(2)], 1
            )
            / nz[:, None]
        )

    mx, my = mean(fit_coords), mean(fit_out)
    dx, dy = fit_coords - mx[fit_chart], fit_out - my[fit_chart]
    cxx = np.zeros((n_charts, 2, 2))
    cyx = np.zeros((n_charts, 2, 2))
    for i in range(2):
        for j in range(2):
            cxx[:, i, j] = np.bincount(fit_chart, weights=dx[:, i] * dx[:, j], minlength=n_charts)
            cyx[:, i, j] = np.bincount(fit_chart, weights=dy[:, i] * dx[:, j], minlength=n_charts)
    det = cxx[:, 0, 0] * cxx[:, 1, 1] - cxx[:, 0, 1] ** 2
    scale = np.maximum(cxx[:, 0, 0] + cxx[:, 1, 1], 1e-300)
    ok = det > 1e-12 * scale * scale
    m = np.tile(np.eye(2), (n_charts, 1, 1))
    m[ok] = cyx[ok] @ np.linalg.inv(cxx[ok])
    straight = np.abs(m[:, 0, 0]) + np.abs(m[:, 1, 1]) >= np.abs(m[:, 0, 1]) + np.abs(m[:, 1, 0])
    if not rotate and not straight.all():
        raise MethodFailedError("xatlas rotated a chart although rotate_charts was off")
    p = np.zeros((n_charts, 2, 2))
    p[straight, 0, 0] = np.sign(m[straight, 0, 0])
    p[straight, 1, 1] = np.sign(m[straight, 1, 1])
    p[~straight, 0, 1] = np.sign(m[~straight, 0, 1])
    p[~straight, 1, 0] = np.sign(m[~straight, 1, 0])
    p[p.sum(axis=(1, 2)) == 0] = np.eye(2)  # a one-point chart: no orientation to keep
    lo = np.full((n_charts, 2), np.inf)
    hi = np.full((n_charts, 2), -np.inf)
    np.minimum.at(lo, chart_of, coords)
    np.maximum.at(hi, chart_of, coords)
    centre = 0.5 * (lo + hi)
    target = np.einsum("cij,cj->ci", m, centre - mx) + my  # where xatlas put the centre
    rebuilt = np.einsum("fij,fj->fi", p[chart_of], coords - centre[chart_of]) + target[chart_of]
    # per-axis factor xatlas applied (>= 1: its ceil to whole texels; < 1: it shrank the chart)
    stretch = np.where(ok, np.abs(m).max(axis=2).min(axis=1), 1.0)
    return rebuilt, ~straight, stretch


def _trial(local, outline, chart_of, n_charts, frame, resolution, padding, rotate, lam, keep,
           outlined=None):  # fmt: skip
    """One xatlas run; ``outline`` is :func:`outline_faces`'s ``(faces, members)``."""
    coords = local * (lam * frame)
    proxy = packing_proxy(coords, outline[0], chart_of, n_charts, outlined, outline[1])
    atlas = _run(proxy, resolution, padding, rotate, keep)
    fits = int(atlas.atlas_count) <= 1 and (resolution == 0 or (
        int(atlas.width) <= resolution and int(atlas.height) <= resolution))  # fmt: skip
    return _Trial(fits, atlas, coords, proxy)


def _referenced(proxy):
    """(m,) True for the points of ``proxy`` that its triangles use."""
    out = np.zeros(len(proxy.coords), dtype=bool)
    out[proxy.faces.ravel()] = True
    return out


def _split_charts(trial, n_charts):
    """Charts xatlas did not pack as exactly one of its charts (ids), from its output."""
    atlas = trial.atlas
    vmap, _, _ = atlas.get_mesh(0)
    vmap = np.asarray(vmap, dtype=np.int64)
    _, chart_index = atlas.get_mesh_vertex_assignment(0)
    chart_index = np.asarray(chart_index).astype(np.uint32).view(np.int32).astype(np.int64)
    used = _referenced(trial.proxy)[vmap]  # xatlas returns unreferenced points too
    ours = trial.proxy.chart_of[vmap[used]]
    pairs = np.unique(np.c_[ours, chart_index[used]], axis=0)
    count = np.bincount(pairs[:, 0], minlength=n_charts)
    bad = count != 1
    # one xatlas chart per chart of ours, and never one xatlas chart for two of ours
    shared = np.bincount(pairs[:, 1] + 1)[pairs[:, 1] + 1] > 1
    bad[pairs[shared, 0]] = True
    return np.flatnonzero(bad)


def _placement(trial, n_charts, rotate):
    """Rebuilt chart coordinates (texels of xatlas's atlas), transposed charts, and whether
    xatlas kept every chart's size (it shrinks charts larger than its resolution)."""
    atlas = trial.atlas
    proxy = trial.proxy
    out_uv, _, _ = atlas_result(atlas, proxy.faces.astype(np.int64))
    vmap, _, _ = atlas.get_mesh(0)
    vmap = np.asarray(vmap, dtype=np.int64)
    aw, ah = int(atlas.width), int(atlas.height)
    n_rows = len(trial.coords)
    src = np.zeros((len(proxy.coords), 2))
    src[:n_rows] = trial.coords  # the charts' own rows in float64, the stand-ins' in float32
    src[n_rows:] = proxy.coords[n_rows:]
    chart_of = proxy.chart_of[:n_rows]
    used = _referenced(proxy)[vmap]
    rebuilt, transposed, stretch = _refit(
        trial.coords, chart_of, n_charts, src[vmap[used]], out_uv[used] * [aw, ah],
        proxy.chart_of[vmap[used]], rotate,
    )  # fmt: skip
    eps = 1e-3 * max(aw, ah, 1)
    whole = bool((stretch >= 1.0 - 1e-3).all()) and bool(
        (rebuilt >= -eps).all() and (rebuilt[:, 0] <= aw + eps).all()
        and (rebuilt[:, 1] <= ah + eps).all()
    )  # fmt: skip
    return rebuilt, transposed, whole


def _packed(local, outline, chart_of, n_charts, frame, resolution, padding, rotate, lam, keep):
    """One xatlas run at scale ``lam``; a chart xatlas splits is packed by its outline."""
    outlined = None
    for _ in range(3):
        trial = _trial(local, outline, chart_of, n_charts, frame, resolution, padding, rotate,
                       lam, keep, outlined)  # fmt: skip
        if not trial.fits:
            return trial
        bad = _split_charts(trial, n_charts)
        if not len(bad):
            return trial
        outlined = trial.proxy.outlined.copy()
        if outlined[bad].all():
            break
        outlined[bad] = True
    raise MethodFailedError(
        f"xatlas did not pack charts {', '.join(map(str, bad[:5].tolist()))}"
        f"{' ...' if len(bad) > 5 else ''} as one piece each ({len(bad)} of {n_charts}), even "
        "stood in for by their convex hulls"
    )


def _spilled_share(trial):
    """Share of the charts' area xatlas put beyond its first atlas."""
    proxy = trial.proxy
    atlas_index, _ = trial.atlas.get_mesh_vertex_assignment(0)
    vmap, _, _ = trial.atlas.get_mesh(0)
    where = np.zeros(len(proxy.coords), dtype=np.int64)
    where[np.asarray(vmap, dtype=np.int64)] = (
        np.asarray(atlas_index).astype(np.uint32).view(np.int32)
    )
    area = _areas32(proxy.coords, proxy.faces.astype(np.int64)).astype(np.float64)
    total = float(area.sum())
    return float(area[where[proxy.faces[:, 0]] > 0].sum()) / total if total > 0 else 1.0


def _used_extent(placement, padding):
    """Texels a fitting packing uses (its larger side, with padding and the bilinear texel)."""
    rebuilt = placement[0]
    return float(rebuilt.max(initial=0.0)) + padding + 1.0


def _result(trial, placement, size, lam, n_packs):
    rebuilt, transposed, _ = placement
    aw, ah = int(trial.atlas.width), int(trial.atlas.height)
    if size is None:
        return Packing(rebuilt / [aw, ah], (aw, ah), float(lam), n_packs, transposed)
    w, h = size
    # the square frame's unit square is the target's unit square
    return Packing(rebuilt / max(w, h), (int(w), int(h)), float(lam), n_packs, transposed)


def pack_at(local, faces, chart_of, n_charts, lam, *, padding, rotate=False, keep=None):
    """Pack at scale ``lam`` into the rectangle xatlas finds (``--aspect free``)."""
    keep = [] if keep is None else keep
    outline = outline_faces(local, faces, chart_of, n_charts)
    trial = _packed(local, outline, chart_of, n_charts, np.ones(2), 0, padding, rotate, lam,
                    keep)  # fmt: skip
    w, h = int(trial.atlas.width), int(trial.atlas.height)
    if max(w, h) > MAX_ATLAS_RESOLUTION:
        raise NoFitError(f"the packed atlas would be {w}x{h} texels")
    placement = _placement(trial, n_charts, rotate)
    if not placement[2]:
        raise MethodFailedError("xatlas changed the size of a chart")
    return _result(trial, placement, None, lam, 1)


def first_scale(local, faces, chart_of, n_charts, size, *, padding):
    """The scale to try first: the charts' bounding boxes filling the atlas, the largest
    chart fitting it (``size`` (W, H) in texels; ``local`` in texels of the target)."""
    w, h = size
    side = max(w, h)
    frame = np.array([side / w, side / h])
    pts = local * frame
    lo = np.full((n_charts, 2), np.inf)
    hi = np.full((n_charts, 2), -np.inf)
    np.minimum.at(lo, chart_of, pts)
    np.maximum.at(hi, chart_of, pts)
    ext = np.where(np.isfinite(hi - lo), hi - lo, 0.0)
    pad = math.ceil(padding * max(frame))
    # boxes grown by xatlas's ceil, bilinear texel and padding, at a packing fill of :data:`_FILL`
    box = float(ext.prod(axis=1).sum())
    perimeter = float(ext.sum())
    grow = (pad + 1.5) * perimeter
    room = _FILL * side * side
    if box <= 0:
        return 1.0
    # (λ² box + λ grow) = room
    lam = (-grow + math.sqrt(grow * grow + 4 * box * room)) / (2 * box)
    largest = float(ext.max())
    if largest > 0:
        lam = min(lam, (side - 2 * pad - 2) / largest)
    return max(lam, 1e-9)


def fit_scale(local, faces, chart_of, n_charts, size, *, padding, rotate=False, lower=None,
              strict_lower=False, progress=None, keep=None):  # fmt: skip
    """Pack at the largest scale whose charts fit one ``size`` atlas.

    A safeguarded secant: a packing that fits at ``λ`` and uses ``E`` of the
    atlas's ``S`` texels a side predicts that ``λ S / E`` just fits (xatlas
    packs greedily towards a square, so its packings scale with the charts);
    a bracket ``[fits, fails]`` bounds every proposal, and bisection takes
    over where a proposal would not shrink it.

    Parameters
    ----------
    local : (n_uv, 2) float array
        Chart coordinates at scale 1, in texels of the target.
    faces : (n_faces, 3) int array
        Indices into ``local``; charts share no vertex.
    chart_of : (n_uv,) int array
    n_charts : int
    size : (W, H)
    padding : int
        Texels between charts.
    rotate : bool
        Let xatlas transpose charts.
    lower : float, optional
        A scale that should fit: the search starts there.
    strict_lower : bool
        Raise :class:`NoFitError` when ``lower`` does not fit (instead of
        searching below it).
    progress : callable(done, total), optional
    keep : list, optional
        Receives every array handed to xatlas.

    Returns
    -------
    Packing

    Raises
    ------
    NoFitError
        Nothing fits (or ``lower`` does not, with ``strict_lower``).
    """
    keep = [] if keep is None else keep
    w, h = size
    side = max(w, h)
    frame = np.array([side / w, side / h])
    pad = math.ceil(padding * max(frame))
    tick = progress or (lambda done, total: None)
    n_packs = 0
    outline = outline_faces(local, faces, chart_of, n_charts)

    def attempt(lam):
        nonlocal n_packs
        n_packs += 1
        t = _packed(local, outline, chart_of, n_charts, frame, side, pad, rotate, lam, keep)
        tick(n_packs, n_packs + 3)
        if not t.fits:
            return None, _spilled_share(t)
        placement = _placement(t, n_charts, rotate)
        return ((t, placement) if placement[2] else None), 0.0

    best, lo, hi = None, None, math.inf
    lam = lower if lower is not None else first_scale(local, faces, chart_of, n_charts, size,
                                                      padding=padding)  # fmt: skip
    step = 2 * _FIT_RTOL  # growth tried above a fit while no failure bounds it
    for _ in range(60):
        if lo is not None and hi / lo <= 1 + _FIT_RTOL:
            break
        got, spill = attempt(lam)
        if got is not None:
            best, lo = got, lam
        elif lower is not None and strict_lower and lam == lower:
            raise NoFitError(f"the charts do not fit a {w}x{h} atlas at scale {lower:.4g}")
        else:
            hi = lam
        if lo is None:  # shrink by the share of the charts' area that did not fit
            lam = hi * min(max(math.sqrt(max(1.0 - spill, 0.0)) * (1 - _FIT_RTOL), 0.7), 0.97)
            continue
        if not math.isfinite(hi):
            guess = lo * side / _used_extent(best[1], pad) * (1 - 0.25 * _FIT_RTOL)
            lam = max(guess, lo * (1 + step))
            step *= 2
            continue
        lam = math.sqrt(lo * hi)
    else:
        raise NoFitError(f"the charts do not fit a {w}x{h} atlas at any scale")
    return _result(best[0], best[1], (w, h), lo, n_packs)
