"""UV charts, mirrored charts, fold-overs and the texture domains faces sample.

A *chart* is a set of faces connected through UV edges: two faces are
neighbours when they share an edge whose two corners have the same 3D
position and the same UV on both faces.  Corners are welded by value first,
so files that split vertices for normals (glTF, PLY) give the same charts as
files that index UVs separately (OBJ).  A chart whose faces are mostly
mirrored (negative UV orientation) is a *mirrored chart*, which is normal; a
face whose orientation differs from its chart's majority is a *fold-over*.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .errors import InvalidMeshError

__all__ = [
    "ChartLabels",
    "weld_by_value",
    "uv_charts",
    "chart_components",
    "chart_orientation",
    "coarse_grid_reason",
    "uv_outside_unit_mask",
    "udim_tiles",
    "DOMAINS",
    "Coverage",
    "uv_coverage",
    "domain_corners",
    "domain_coverage",
    "domain_extent",
    "COMPILED_MIN",
]

#: texture-domain modes: the stored texture with wrapping, UDIM tiles, or the UV bounding box
DOMAINS = ("auto", "unit", "udim", "bbox")

#: from this many rows (weld) or faces (charts, coverage) on, the compiled versions of
#: :mod:`sampeff._chartsnb` run; below it numba's import costs more than it saves
COMPILED_MIN = 50_000


#: faces from which charts run in numpy whatever the backend: the compiled kernel codes an
#: edge as ``8 face + 4 swapped + k`` in 32 bits
_COMPILED_MAX = 1 << 28


def _compiled(backend, n):
    if backend not in ("auto", "numpy", "compiled"):
        raise ValueError(f"backend: expected 'auto', 'numpy' or 'compiled', got {backend!r}")
    return backend == "compiled" or (backend == "auto" and n >= COMPILED_MIN)


class ChartLabels(NamedTuple):
    """Chart of every face and what each chart's orientation says."""

    #: (n_faces,) int64 chart id, 0..n_charts-1, charts numbered by their smallest face
    labels: np.ndarray
    n_charts: int
    #: (n_charts,) True where the chart's majority orientation is mirrored
    mirrored: np.ndarray
    #: (n_faces,) True where a face's orientation differs from its chart's majority
    foldover_mask: np.ndarray


def weld_by_value(points, *, backend="auto"):
    """Index of each row among the distinct rows of ``points`` (exact equality).

    Parameters
    ----------
    points : (n, d) float array
    backend : {"auto", "numpy", "compiled"}
        ``compiled`` hashes the rows (linear time); ``numpy`` sorts them
        (``np.unique``); ``auto`` picks ``compiled`` from :data:`COMPILED_MIN`
        rows on.  Both give the same ids.

    Returns
    -------
    ids : (n,) int64 array
        Equal rows get equal ids; ``-0.0`` and ``0.0`` are equal.
    n_distinct : int

    Examples
    --------
    >>> weld_by_value(np.array([[0.0, 1.0], [2.0, 3.0], [-0.0, 1.0]]))
    (array([0, 1, 0]), 2)
    """
    if _compiled(backend, len(points)):
        from ._chartsnb import weld_rows

        return weld_rows(points)
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64) + 0.0)  # -0.0 -> 0.0
    if len(pts) == 0:
        return np.zeros(0, dtype=np.int64), 0
    rows = pts.view(np.dtype((np.void, pts.dtype.itemsize * pts.shape[1]))).ravel()
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    # renumber by first occurrence so ids are stable under np.unique's byte order
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[inverse.ravel()].astype(np.int64), int(len(first))


def uv_charts(vertices, faces, uv, uv_faces, *, face_group=None, uv_area=None, backend="auto"):
    """Label UV charts and find mirrored charts and fold-overs.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces, uv_faces : (n_faces, 3) int arrays
    uv : (n_uv, 2) float array
    face_group : (n_faces,) int array, optional
        Faces of different groups (textures, UDIM tiles) never share a chart.
    uv_area : (n_faces,) float array, optional
        Signed UV area; computed when omitted.  Zero-area faces do not vote on
        their chart's orientation and are never fold-overs.
    backend : {"auto", "numpy", "compiled"}
        ``compiled`` (from :data:`COMPILED_MIN` faces on with ``auto``) welds
        the vertices by hashing, files every edge under the vertex of its
        first corner with a counting sort, matches a vertex's edges there by
        value (pairwise when few, sorted when many) and joins faces with a
        union-find; ``numpy`` welds both by sorting, sorts the edge keys and
        calls scipy's connected components.  Both give the same labels, in
        ``O(n log n)`` time at worst whatever the mesh holds (coincident
        faces, fans, non-manifold edges, duplicate vertices).

    Returns
    -------
    ChartLabels

    Examples
    --------
    Two triangles of a square sharing the diagonal, the second one flipped in UV:

    >>> v = [[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    >>> t = [[0.0, 0], [1, 0], [1, 1], [0, 1], [0.5, 2]]
    >>> ch = uv_charts(v, [[0, 1, 2], [0, 2, 3]], t, [[0, 1, 2], [0, 2, 4]])
    >>> ch.n_charts, ch.foldover_mask.tolist()
    (1, [False, False])
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    uv = np.asarray(uv, dtype=np.float64)
    faces = np.asarray(faces)
    uv_faces = np.asarray(uv_faces)
    if not np.issubdtype(faces.dtype, np.integer):
        faces = faces.astype(np.int64)
    if not np.issubdtype(uv_faces.dtype, np.integer):
        uv_faces = uv_faces.astype(np.int64)
    n_faces = len(faces)
    if uv_area is None:
        from .jacobian import uv_signed_area

        uv_area = uv_signed_area(uv, uv_faces)
    if n_faces == 0:
        empty = np.zeros(0, dtype=bool)
        return ChartLabels(np.zeros(0, dtype=np.int64), 0, empty, empty)
    labels, n_charts = chart_components(
        vertices, faces, uv, uv_faces, face_group, backend=backend
    )
    mirrored, foldover = chart_orientation(labels, n_charts, uv_area, backend=backend)
    return ChartLabels(labels, int(n_charts), mirrored, foldover)


def chart_components(vertices, faces, uv, uv_faces, face_group=None, *, backend="auto"):
    """The chart of every face, without orientations: ``(labels, n_charts)``.

    The first half of :func:`uv_charts` (the heavy one), for callers that
    compute the UV areas later: :func:`chart_orientation` is the second half.

    Examples
    --------
    >>> v = [[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    >>> t = [[0.0, 0], [1, 0], [1, 1], [0, 1], [0.5, 2]]
    >>> chart_components(v, [[0, 1, 2], [0, 2, 3]], t, [[0, 1, 2], [0, 2, 4]])
    (array([0, 0]), 1)
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    uv = np.asarray(uv, dtype=np.float64)
    faces, uv_faces = np.asarray(faces), np.asarray(uv_faces)
    n_faces = len(faces)
    if n_faces == 0:
        return np.zeros(0, dtype=np.int64), 0
    group = None
    if face_group is not None:
        group = np.asarray(face_group)
        if group.shape != (n_faces,):
            raise InvalidMeshError(f"face_group: expected shape ({n_faces},), got {group.shape}")
        if group.min() == group.max():
            group = None  # one group: nothing to keep apart
    if _compiled(backend, n_faces) and n_faces < _COMPILED_MAX:
        from ._chartsnb import chart_components as components

        vid, n_v = weld_by_value(vertices, backend="compiled")
        return components(vid, n_v, uv, faces, uv_faces, group)  # UVs compared by value
    vid, n_v = weld_by_value(vertices, backend="numpy")
    tid, n_t = weld_by_value(uv, backend="numpy")
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    faces = faces.astype(np.int64, copy=False)
    uv_faces = uv_faces.astype(np.int64, copy=False)
    # a corner is a (vertex, uv) pair by value, and a face's group: faces of different
    # groups never share a corner, hence never an edge
    corner = vid[faces] * np.int64(max(n_t, 1)) + tid[uv_faces]  # (n_faces, 3)
    _, corner_id = np.unique(corner.ravel(), return_inverse=True)
    if group is not None:
        _, g = np.unique(group, return_inverse=True)
        pair = corner_id.astype(np.int64) * np.int64(g.max() + 1) + np.repeat(g, 3)
        _, corner_id = np.unique(pair, return_inverse=True)
    corner_id = corner_id.reshape(n_faces, 3).astype(np.int64)

    # edges (k, k+1) of every face, as an unordered pair of dense corner ids
    a = corner_id.ravel()
    b = corner_id[:, [1, 2, 0]].ravel()
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * np.int64(corner_id.max() + 1) + hi  # < (3 n_faces)^2
    face_of = np.repeat(np.arange(n_faces, dtype=np.int64), 3)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = ks[1:] == ks[:-1]
    f1, f2 = face_of[order[:-1]][same], face_of[order[1:]][same]
    adj = sp.coo_matrix(
        (np.ones(len(f1), dtype=np.int8), (f1, f2)), shape=(n_faces, n_faces)
    ).tocsr()
    n_charts, raw = connected_components(adj, directed=False)
    # charts numbered by their smallest face, as the compiled path does
    first = np.full(n_charts, n_faces, dtype=np.int64)
    np.minimum.at(first, raw, np.arange(n_faces))
    rank = np.empty(n_charts, dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(n_charts)
    labels = rank[raw]
    return labels, int(n_charts)


def chart_orientation(labels, n_charts, uv_area, *, backend="auto"):
    """Majority orientation of each chart and the faces that disagree with it.

    The majority is by face count; a tie goes to the orientation with the
    larger total UV area (summed in face order), and a tie in both to the
    unmirrored orientation.  Zero-area faces count for neither and are never
    fold-overs.  ``backend`` as in :func:`uv_charts` (same result).

    Returns
    -------
    mirrored : (n_charts,) bool array
    foldover_mask : (n_faces,) bool array

    Examples
    --------
    >>> chart_orientation(np.array([0, 0, 0, 1]), 2, np.array([1.0, 1.0, -0.5, -2.0]))
    (array([False,  True]), array([False, False,  True, False]))
    """
    if _compiled(backend, len(labels)):
        from ._chartsnb import orientation

        return orientation(labels, n_charts, uv_area)
    sign = np.sign(uv_area)
    pos = np.bincount(labels, weights=(sign > 0).astype(float), minlength=n_charts)
    neg = np.bincount(labels, weights=(sign < 0).astype(float), minlength=n_charts)
    area_pos = np.bincount(labels, weights=np.where(sign > 0, uv_area, 0.0), minlength=n_charts)
    area_neg = np.bincount(labels, weights=np.where(sign < 0, -uv_area, 0.0), minlength=n_charts)
    mirrored = (neg > pos) | ((neg == pos) & (area_neg > area_pos))
    majority = np.where(mirrored, -1.0, 1.0)
    foldover = (sign != 0) & (sign != majority[labels])
    return mirrored, foldover


def uv_outside_unit_mask(uv, uv_faces, *, backend="auto"):
    """Faces with a UV corner outside the unit square ``[0, 1]²``.

    ``backend`` as in :func:`uv_charts` (same result).

    Examples
    --------
    >>> uv_outside_unit_mask([[0.0, 0], [1, 0], [0, 1.5]], [[0, 1, 2], [0, 1, 0]]).tolist()
    [True, False]
    """
    if _compiled(backend, len(uv_faces)):
        from ._chartsnb import outside_unit

        return outside_unit(uv, uv_faces)
    uv = np.asarray(uv, dtype=np.float64)
    out = ((uv < 0.0) | (uv > 1.0)).any(axis=1)
    return out[np.asarray(uv_faces)].any(axis=1)


def udim_tiles(uv, uv_faces, labels, *, tol=1e-6):
    """UDIM tile of each face, and whether every chart sits inside one tile.

    Tiles follow the UDIM convention ``1001 + u_tile + 10 · v_tile`` with
    ``u_tile`` in 0..9 and ``v_tile >= 0``.

    Parameters
    ----------
    uv : (n_uv, 2) float array
    uv_faces : (n_faces, 3) int array
    labels : (n_faces,) int array
        Chart of each face.
    tol : float
        Corners within ``tol`` of a tile border count as inside the tile.

    Returns
    -------
    tile : (n_faces,) int64 array
        UDIM number of each face (from its centroid).
    valid : bool
        True when every corner lies in ``u ∈ [0, 10]``, ``v ≥ 0`` and no chart
        or face straddles a tile border.
    straddling_chart : int or None
        First chart found that straddles a border (None when ``valid``).

    Examples
    --------
    >>> uv = [[0.1, 0.1], [0.9, 0.1], [0.1, 0.9], [1.1, 0.1], [1.9, 0.1], [1.1, 0.9]]
    >>> udim_tiles(uv, [[0, 1, 2], [3, 4, 5]], np.array([0, 1]))[:2]
    (array([1001, 1002]), True)
    """
    uv = np.asarray(uv, dtype=np.float64)
    uv_faces = np.asarray(uv_faces, dtype=np.int64)
    labels = np.asarray(labels, dtype=np.int64)
    corners = uv[uv_faces]  # (n, 3, 2)
    centroid = corners.mean(axis=1)
    tile_uv = np.floor(centroid).astype(np.int64)
    tile = 1001 + tile_uv[:, 0] + 10 * tile_uv[:, 1]
    lo = tile_uv[:, None, :] - tol
    hi = tile_uv[:, None, :] + 1 + tol
    face_inside = ((corners >= lo) & (corners <= hi)).all(axis=(1, 2))
    in_range = (tile_uv[:, 0] >= 0) & (tile_uv[:, 0] <= 9) & (tile_uv[:, 1] >= 0)
    ok_face = face_inside & in_range
    n_charts = int(labels.max()) + 1 if len(labels) else 0
    tmin = np.full(n_charts, np.iinfo(np.int64).max)
    tmax = np.full(n_charts, np.iinfo(np.int64).min)
    np.minimum.at(tmin, labels, tile)
    np.maximum.at(tmax, labels, tile)
    bad_chart = tmin != tmax
    bad_chart[np.unique(labels[~ok_face])] = True
    if bad_chart.any():
        return tile, False, int(np.flatnonzero(bad_chart)[0])
    return tile, True, None


class Coverage(NamedTuple):
    """How a set of UV triangles covers its texture domain, on a pixel grid."""

    #: share of pixel centres covered at least once
    covered: float
    #: share of the covered pixel centres covered twice or more
    overlap: float
    #: pixel centres counted with multiplicity / pixel centres covered once or more (>= 1)
    multiplicity: float
    #: grid resolution used (pixels per side)
    resolution: int


#: candidate pixel tests per chunk of the numpy rasterizer (memory bound)
_RASTER_CHUNK = 2_000_000


def _candidate_chunks(keep, count):
    """``(face, offset)`` of the candidate pixel tests of faces ``keep``, about
    ``_RASTER_CHUNK`` at a time; a face with more candidates is split, so memory
    stays bounded whatever the size of a triangle."""
    small = keep[count[keep] <= _RASTER_CHUNK]
    cum = np.cumsum(count[small])
    start = 0
    while start < len(small):
        stop = int(np.searchsorted(cum, (cum[start - 1] if start else 0) + _RASTER_CHUNK))
        stop = max(stop, start + 1)
        idx = small[start:stop]
        start = stop
        c = count[idx]
        yield np.repeat(idx, c), np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c)
    for f in keep[count[keep] > _RASTER_CHUNK].tolist():
        n = int(count[f])
        for first in range(0, n, _RASTER_CHUNK):
            offs = np.arange(first, min(first + _RASTER_CHUNK, n))
            yield np.full(offs.size, f), offs


#: pixel tests the coverage rasterizer may make before it coarsens its grid (compiled: ~1 s)
MAX_COVERAGE_TESTS = 200_000_000
#: and, in numpy, tests per grid pixel (layouts wrapping over ~30 tiles or more get a coarser
#: grid there; domain_coverage sends those to the compiled rasterizer)
_TESTS_PER_PIXEL = 64
#: pixel tests (bounding boxes) above which domain_coverage rasterizes compiled, whatever
#: the number of faces
_NUMPY_MAX_TESTS = 8_000_000


def uv_coverage(corners, resolution=512, *, max_candidates=MAX_COVERAGE_TESTS):
    """Rasterize UV triangles over the unit domain (wrapping) and measure overlap.

    Parameters
    ----------
    corners : (n_faces, 3, 2) float array
        Triangle corners in domain units: the domain is ``[0, 1)²`` and
        coordinates outside it wrap, as a repeating texture does.
    resolution : int
        Pixels per side of the test grid.  Pixel centres on a shared edge are
        counted once (top-left fill rule), so a watertight layout has no false
        overlap.
    max_candidates : int
        Upper bound on pixel tests; the grid is coarsened until it fits.

    Returns
    -------
    Coverage
        All NaN (and resolution 0) when even a 16×16 grid needs more than
        ``max_candidates`` tests (UVs wrapping over ~10^5 tiles or more): the
        overlap and the utilization are then unknown.  Layouts that wrap over
        many tiles get a coarser grid (at most about 64 tests per pixel), and
        tests run in chunks, so time and memory stay bounded whatever the
        size of the triangles.

    Examples
    --------
    Two triangles tiling the unit square, then the same square twice:

    >>> sq = np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]], float)
    >>> uv_coverage(sq, 64)
    Coverage(covered=1.0, overlap=0.0, multiplicity=1.0, resolution=64)
    >>> uv_coverage(np.concatenate([sq, sq]), 64).overlap
    1.0
    """
    grid = _numpy_grid(corners, resolution, max_candidates)
    if grid is None:  # wrapping over ~10^5 tiles or more: overlaps not measured
        return Coverage(math.nan, math.nan, math.nan, resolution=0)
    res, p, lo, span, _ = grid
    count = span[:, 0] * span[:, 1]
    hits = np.zeros(res * res, dtype=np.int64)
    # CCW orientation for the edge functions
    area = (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (
        p[:, 1, 1] - p[:, 0, 1]
    ) * (p[:, 2, 0] - p[:, 0, 0])
    flip = area < 0
    p[flip] = p[flip][:, [0, 2, 1]]
    keep = np.flatnonzero((area != 0) & (count > 0))
    # large triangles one at a time on their own pixel block (no per-test gathers), the many
    # small ones in chunks of gathered tests; both with the same edge arithmetic
    big = count[keep] >= _BIG_FACE
    for f in keep[big].tolist():
        hits += _face_hits(p[f], lo[f], span[f], res)
    for face, offs in _candidate_chunks(keep[~big], count):
        w = span[face, 0]
        px = lo[face, 0] + offs % w
        py = lo[face, 1] + offs // w
        cx, cy = px + 0.5, py + 0.5
        inside = np.ones(len(face), dtype=bool)
        for k in range(3):
            a, b = p[face, k], p[face, (k + 1) % 3]
            dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
            e = dx * (cy - a[:, 1]) - dy * (cx - a[:, 0])
            top_left = (dy < 0) | ((dy == 0) & (dx < 0))
            inside &= (e > 0) | ((e == 0) & top_left)
        lin = (py[inside] % res) * res + (px[inside] % res)
        hits += np.bincount(lin, minlength=res * res)
    return _coverage(hits, res)


def _numpy_grid(corners, resolution, max_candidates):
    """The grid :func:`uv_coverage` rasterizes on: ``(res, corners in pixels, first pixel,
    pixel span, total tests)`` of each face, or None when even 16×16 needs more than
    ``max_candidates`` tests."""
    corners = np.asarray(corners, dtype=np.float64)
    res = int(resolution)
    while True:
        p = corners * res
        lo = np.floor(p.min(axis=1) - 0.5).astype(np.int64) + 1  # first centre >= min
        hi = np.floor(p.max(axis=1) - 0.5).astype(np.int64)  # last centre <= max
        span = np.maximum(hi - lo + 1, 0)
        # in float: a triangle over 10^9 tiles has more tests than int64 holds
        total = float((span[:, 0].astype(np.float64) * span[:, 1]).sum())
        # layouts wrapping over many tiles need no fine grid: keep the work near the grid size
        if total <= max_candidates and (
            total <= _TESTS_PER_PIXEL * res * res + 16 * len(p) or res <= 16
        ):
            return res, p, lo, span, total
        if res <= 16:
            return None
        res //= 2


#: triangles with at least this many candidate pixel tests are rasterized one by one
_BIG_FACE = 4096


def _face_hits(pt, lo, span, res):
    """Pixel-centre hits of one CCW triangle ``pt`` (pixel units) over its bounding block,
    in blocks of at most ``_RASTER_CHUNK`` pixels (a triangle over many tiles, alone, has up
    to ``MAX_COVERAGE_TESTS`` of them: gigabytes at once)."""
    hits = np.zeros(res * res, dtype=np.int64)
    width = min(int(span[0]), _RASTER_CHUNK)
    rows = max(1, _RASTER_CHUNK // width)
    for x0 in range(0, int(span[0]), width):
        xs = lo[0] + np.arange(x0, min(x0 + width, int(span[0])))
        for y0 in range(0, int(span[1]), rows):
            ys = lo[1] + np.arange(y0, min(y0 + rows, int(span[1])))
            cx, cy = (xs + 0.5)[None, :], (ys + 0.5)[:, None]
            inside = np.ones((len(ys), len(xs)), dtype=bool)
            for k in range(3):
                a, b = pt[k], pt[(k + 1) % 3]
                dx, dy = b[0] - a[0], b[1] - a[1]
                e = dx * (cy - a[1]) - dy * (cx - a[0])
                if (dy < 0) or (dy == 0 and dx < 0):  # top-left edge: centres on it are inside
                    inside &= e >= 0
                else:
                    inside &= e > 0
            lin = ((ys % res)[:, None] * res + (xs % res)[None, :])[inside]
            hits += np.bincount(lin, minlength=res * res)
    return hits


def _coverage(hits, res):
    covered = int((hits > 0).sum())
    total = int(hits.sum())
    n_pix = res * res
    return Coverage(
        covered=covered / n_pix,
        overlap=float((hits > 1).sum() / covered) if covered else 0.0,
        multiplicity=total / covered if covered else 1.0,
        resolution=res,
    )


def domain_corners(corners, mode, tile=None):
    """UV corners of a texture domain's faces, in that domain's unit square.

    Parameters
    ----------
    corners : (k, 3, 2) float array
        UV corners of the domain's faces.
    mode : {"unit", "udim", "bbox"}
        ``unit`` leaves them as they are (they wrap, as a repeating texture
        does); ``udim`` moves ``tile`` onto the first tile; ``bbox`` scales
        the corners' bounding box onto the unit square.
    tile : int, optional
        UDIM number (``udim`` only).

    Returns
    -------
    corners : (k, 3, 2) float64 array
    extent : (2,) float64 array
        Size of the domain in units of the texture: ``(1, 1)`` except for
        ``bbox``, where it is the box's size.

    Examples
    --------
    >>> c = np.array([[[2.5, 1.0], [3.0, 1.0], [2.5, 1.5]]])
    >>> domain_corners(c, "udim", 1013)[0][0].tolist()
    [[0.5, 0.0], [1.0, 0.0], [0.5, 0.5]]
    >>> [a.tolist() for a in domain_corners(c, "bbox")]
    [[[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]], [0.5, 0.5]]
    """
    corners = np.asarray(corners, dtype=np.float64)
    extent = np.ones(2)
    if mode == "udim":
        t = int(tile) - 1001
        corners = corners - np.array([t % 10, t // 10], dtype=np.float64)
    elif mode == "bbox" and len(corners):
        lo = corners.reshape(-1, 2).min(axis=0)
        ext = corners.reshape(-1, 2).max(axis=0) - lo
        extent = np.where(ext > 0, ext, 1.0)
        corners = (corners - lo) / extent
    return corners, extent


def domain_coverage(
    uv, uv_faces, face_ids, mode, tile=None, resolution=512, *, max_candidates=MAX_COVERAGE_TESTS,
    backend="auto",
):  # fmt: skip
    """:func:`uv_coverage` of some faces in their texture domain, and the domain's extent.

    The same as ``uv_coverage(domain_corners(uv[uv_faces[face_ids]], mode, tile)[0], ...)``
    without the ``(k, 3, 2)`` corner array: the compiled rasterizer reads the
    corners through the indices and applies the domain transform itself.

    Parameters
    ----------
    uv : (n_uv, 2) float array
    uv_faces : (n_faces, 3) int array
    face_ids : (k,) int array or None
        Faces of the domain (None: every face).
    mode, tile
        As in :func:`domain_corners`.
    resolution, max_candidates
        As in :func:`uv_coverage`.
    backend : {"auto", "numpy", "compiled"}
        ``auto`` compiles from :data:`COMPILED_MIN` faces on; both count the
        same pixels.

    Returns
    -------
    coverage : Coverage
    extent : (2,) float64 array

    Examples
    --------
    >>> uv = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
    >>> domain_coverage(uv, np.array([[0, 1, 2], [0, 2, 3]]), np.array([0]), "unit", None, 64)[0]
    Coverage(covered=0.5078125, overlap=0.0, multiplicity=1.0, resolution=64)
    """
    n_ids = len(uv_faces) if face_ids is None else len(face_ids)
    if not _compiled(backend, n_ids):
        if face_ids is None:
            face_ids = np.arange(len(uv_faces))
        corners, extent = domain_corners(np.asarray(uv)[np.asarray(uv_faces)[face_ids]], mode, tile)
        box = (corners.max(axis=1) - corners.min(axis=1)) * resolution + 1.0
        tests = float((box[:, 0] * box[:, 1]).sum())
        # few faces but many pixel tests (UVs wrapping over many tiles, large overlapping
        # triangles): compiled, where the grid stays as asked, or is halved only as far as
        # the test budget needs, instead of coarsening to bound numpy's time
        fits = min(_NUMPY_MAX_TESTS, _TESTS_PER_PIXEL * resolution**2 + 16 * len(corners))
        if backend == "numpy" or tests <= fits:  # numpy keeps the asked grid then
            return uv_coverage(corners, resolution, max_candidates=max_candidates), extent
    from ._chartsnb import coverage_hits

    uv = np.asarray(uv, dtype=np.float64)
    extent = np.ones(2)
    shift = np.zeros(2)
    if mode == "udim":
        t = int(tile) - 1001
        shift = np.array([t % 10, t // 10], dtype=np.float64)
    elif mode == "bbox" and n_ids:
        from ._chartsnb import corner_bounds

        ids = np.arange(len(uv_faces)) if face_ids is None else face_ids
        lo, hi = corner_bounds(uv, uv_faces, ids)
        ext = hi - lo
        extent = np.where(ext > 0, ext, 1.0)
        shift = lo
    hits, res = coverage_hits(uv, uv_faces, face_ids, shift, extent, resolution, max_candidates)
    if hits is None:
        return Coverage(math.nan, math.nan, math.nan, resolution=0), extent
    return _coverage(hits, res), extent


def coarse_grid_reason(uv, uv_faces, face_ids, mode, tile=None, resolution=512, *,
                       max_candidates=MAX_COVERAGE_TESTS):  # fmt: skip
    """Why :func:`domain_coverage` measured on a coarser grid than ``resolution``, or not
    at all: the pixel tests that the bounding boxes of the faces' UV triangles need on the
    asked grid, and how many texture tiles the UVs span.

    Returns
    -------
    str
        A clause for the report's note, from the case that applies: UVs that wrap over
        several tiles, or (all in one tile) large, overlapping or long thin triangles.

    Examples
    --------
    A thousand triangles, each over the whole texture, all in [0, 1]:

    >>> uv = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> coarse_grid_reason(uv, np.zeros((1000, 3), int) + [0, 1, 2], None, "unit")
    'its UVs lie in one tile, but the bounding boxes of its UV triangles need 2.6e+08 pixel tests on the 512² grid (1e+03 per pixel; the budget is 2e+08): large, overlapping or long thin triangles'
    """
    uv = np.asarray(uv, dtype=np.float64)
    uv_faces = np.asarray(uv_faces)
    ids = np.arange(len(uv_faces)) if face_ids is None else np.asarray(face_ids)
    chunk = 1 << 20
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    for start in range(0, len(ids), chunk):
        c = uv[uv_faces[ids[start : start + chunk]]].reshape(-1, 2)
        lo, hi = np.minimum(lo, c.min(axis=0)), np.maximum(hi, c.max(axis=0))
    shift, scale = np.zeros(2), np.ones(2)
    if mode == "udim":
        t = int(tile) - 1001
        shift = np.array([t % 10, t // 10], dtype=np.float64)
    elif mode == "bbox" and len(ids):
        shift, scale = lo, np.where(hi > lo, hi - lo, 1.0)
    tests = 0.0
    for start in range(0, len(ids), chunk):
        p = (uv[uv_faces[ids[start : start + chunk]]] - shift) / scale * resolution
        first = np.floor(p.min(axis=1) - 0.5) + 1
        last = np.floor(p.max(axis=1) - 0.5)
        span = np.maximum(last - first + 1, 0.0)
        tests += float((span[:, 0] * span[:, 1]).sum())
    with np.errstate(invalid="ignore", over="ignore"):
        d_lo, d_hi = (lo - shift) / scale, (hi - shift) / scale
        tiles = np.maximum(np.ceil(d_hi) - np.floor(d_lo), 1.0) if len(ids) else np.ones(2)
    need = (f"the bounding boxes of its UV triangles need {tests:.2g} pixel tests on the "
            f"{resolution}² grid ({tests / resolution**2:.2g} per pixel; the budget is "
            f"{max_candidates:.0e})")  # fmt: skip
    if tiles[0] * tiles[1] > 1:
        return f"its UVs span {tiles[0]:.3g}x{tiles[1]:.3g} tiles, which wrap: {need}"
    return f"its UVs lie in one tile, but {need}: large, overlapping or long thin triangles"


def domain_extent(uv, uv_faces, face_ids, mode):
    """The ``extent`` of :func:`domain_corners` for the faces ``face_ids`` (no corner copy).

    Examples
    --------
    >>> uv = np.array([[0.0, 0], [0.5, 0], [0, 0.25]])
    >>> domain_extent(uv, np.array([[0, 1, 2]]), np.array([0]), "bbox").tolist()
    [0.5, 0.25]
    """
    if face_ids is None:
        face_ids = np.arange(len(uv_faces))
    if mode != "bbox" or len(face_ids) == 0:
        return np.ones(2)
    corners = np.asarray(uv, dtype=np.float64)[np.unique(np.asarray(uv_faces)[face_ids])]
    ext = corners.max(axis=0) - corners.min(axis=0)
    return np.where(ext > 0, ext, 1.0)
