"""Compiled charts, welds and coverage: the numba twins of :mod:`.charts` and :mod:`.domain`.

Same results as the numpy implementations there (which stay the reference
and serve small meshes, where importing numba costs more than it saves), in
near-linear time whatever the mesh holds, and without the ``np.unique`` sorts
and copies:

- welding by value hashes the bit patterns of each row (open addressing),
  and sorts instead if crafted rows make the probes pass a linear budget;
- charts: every face edge is filed under the welded vertex of its first
  corner by a counting sort; a vertex's edges are compared pairwise when they
  are few and sorted when they are many (fans, coincident faces, non-manifold
  edges), and faces sharing an edge are joined by a union-find (the smaller
  root wins, path halving); charts are numbered by their smallest face;
- the rasterizer tests each pixel centre of a triangle's bounding box with
  the same edge functions (same float64 expressions) as the numpy one.
"""

from __future__ import annotations

import numpy as np
from ._backend import njit

__all__ = [
    "weld_rows",
    "chart_components",
    "orientation",
    "coverage_hits",
    "corner_bounds",
    "outside_unit",
]

_MUL = np.uint64(0x9E3779B97F4A7C15)
_MIX = np.uint64(0xBF58476D1CE4E5B9)
_S30 = np.uint64(30)
_S27 = np.uint64(27)


_LOW32 = np.uint64(0xFFFFFFFF)
_NEG_ZERO = np.uint64(0x8000000000000000)
_S32 = np.uint64(32)


#: probes the weld may make per row (plus a constant) before it stops hashing: the hash is
#: not keyed, so rows crafted to collide would otherwise cost n^2 / 2 probes
_PROBES_PER_ROW = 16
_PROBES_MIN = 1 << 16


@njit(cache=True)
def _weld_kernel(bits, ids, table, max_probes, work):
    """Open addressing on the rows' bit patterns.  A slot holds ``hash-high-bits << 32 |
    row + 1`` (0 = empty), so a probe that meets another row's slot moves on without
    reading that row unless the 32 fingerprint bits agree.  Returns the number of distinct
    rows, or -1 once the probes pass ``max_probes``; ``work[0]`` gets the probes made."""
    n, d = bits.shape
    mask = np.uint64(table.shape[0] - 1)
    n_distinct = 0
    probes = 0
    for i in range(n):
        h = np.uint64(0)
        for k in range(d):
            b = bits[i, k]
            if b == _NEG_ZERO:  # -0.0 welds with 0.0
                b = np.uint64(0)
            h = (h ^ b) * _MUL
            h = (h ^ (h >> _S30)) * _MIX
        h = h ^ (h >> _S27)
        tag = h & ~_LOW32
        j = h & mask
        while True:
            probes += 1
            slot = table[j]
            if slot == 0:
                table[j] = tag | np.uint64(i + 1)
                ids[i] = n_distinct
                n_distinct += 1
                break
            if (slot & ~_LOW32) == tag:
                r = (slot & _LOW32) - np.uint64(1)
                same = True
                for k in range(d):
                    a, b = bits[r, k], bits[i, k]
                    if a != b and not ((a | b) == _NEG_ZERO and (a & b) == 0):
                        same = False
                        break
                if same:
                    ids[i] = ids[r]
                    break
            if probes > max_probes:
                work[0] = probes
                return -1
            j = (j + np.uint64(1)) & mask
    work[0] = probes
    return n_distinct


def weld_rows(points, *, work=None):
    """Ids of equal rows, numbered by first occurrence: :func:`sampeff.charts.weld_by_value`.

    Hashing makes it linear in time for any rows but ones crafted to collide;
    past ``16 n + 65536`` probes it sorts the rows instead (the numpy path,
    same ids), so no input costs more than ``O(n log n)``.  ``work`` (a
    1-element int64 array), when given, receives the probes made, plus
    ``n log2 n`` for a sort.
    """
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64))
    if pts.ndim != 2:
        pts = pts.reshape(len(pts), -1)
    n = len(pts)
    ids = np.empty(n, dtype=np.int64)
    count = np.zeros(1, dtype=np.int64)
    if n == 0:
        return ids, 0
    if n >= 2**32 - 1:
        raise ValueError(f"points: at most 2**32 - 2 rows, got {n}")
    size = 1 << max(4, int(2 * n - 1).bit_length())
    table = np.zeros(size, dtype=np.uint64)
    budget = _PROBES_PER_ROW * n + _PROBES_MIN
    n_distinct = _weld_kernel(pts.view(np.uint64).reshape(n, -1), ids, table, budget, count)
    del table
    if n_distinct < 0:
        from .charts import weld_by_value

        count[0] += n * n.bit_length()
        ids, n_distinct = weld_by_value(pts, backend="numpy")
    if work is not None:
        work[0] += count[0]
    return ids, int(n_distinct)


@njit(cache=True)
def _find(parent, i):
    """``(root of i, steps)``, with path halving (unsigned indices: no wraparound checks)."""
    i = np.uint64(i)
    steps = 0
    while np.uint64(parent[i]) != i:
        steps += 1
        parent[i] = parent[np.uint64(parent[i])]
        i = np.uint64(parent[i])
    return i, steps


@njit(cache=True, inline="always")
def _union(parent, a, b):
    """Join the sets of ``a`` and ``b`` under the smaller root (so a root is its set's
    smallest face); returns the find steps.  Linking by index with path halving takes
    ``O(m log n)`` steps at worst for ``m`` unions (Tarjan and van Leeuwen 1984), and
    half the memory traffic of linking by rank."""
    ra, sa = _find(parent, a)
    rb, sb = _find(parent, b)
    if ra != rb:
        parent[max(ra, rb)] = np.int32(min(ra, rb))
    return sa + sb


@njit(cache=True)
def _corners(ids, index, out):
    """``out[3 i + k] = ids[index[i, k]]``: welded ids of every face corner, in face order."""
    n = np.uint64(ids.shape[0])
    for i in range(index.shape[0]):
        for k in range(3):
            g = np.uint64(index[i, k])
            if g >= n:
                return i
            out[3 * i + k] = ids[g]
    return -1


@njit(cache=True)
def _uv_less(ub, uv_faces, f, ka, kb):
    """The UV of corner ``ka`` of face ``f`` before that of corner ``kb`` (by bits): the
    order of two corners on one welded vertex."""
    ga, gb = np.uint64(uv_faces[f, ka]), np.uint64(uv_faces[f, kb])
    if ub[ga, 0] != ub[gb, 0]:
        return ub[ga, 0] < ub[gb, 0]
    return ub[ga, 1] < ub[gb, 1]


@njit(cache=True)
def _edge_buckets(cv, ub, uv_faces, n_v):
    """Every face edge grouped by the welded vertex of its first corner (a counting sort):
    ``(offsets, order)``.  Corners are ordered by (welded vertex, u bits, v bits); an edge
    is ``8 face + 4 swapped + k``, corners ``k`` and ``k + 1`` of the face (``swapped``:
    ``k + 1`` comes first), so the buckets are read back with shifts, not divisions.
    (Unsigned indices here and below: numba then skips the negative-index wraparound.)"""
    n_f = uv_faces.shape[0]
    one, three = np.uint64(1), np.uint64(3)
    offsets = np.zeros(n_v + 1, dtype=np.int64)
    first = np.empty(3 * n_f, dtype=np.uint32)  # the welded vertex of each edge's first corner
    code = np.empty(3 * n_f, dtype=np.int32)
    for fi in range(n_f):
        f = np.uint64(fi)
        for ki in range(3):
            k = np.uint64(ki)
            k1 = k + one if ki < 2 else np.uint64(0)
            e = three * f + k
            va, vb = cv[e], cv[three * f + k1]
            swapped = vb < va if va != vb else _uv_less(ub, uv_faces, f, k1, k)
            v = np.uint64(vb if swapped else va)
            first[e] = v
            code[e] = 8 * fi + 4 * np.int64(swapped) + ki
            offsets[v + one] += 1
    for v in range(n_v):
        offsets[v + 1] += offsets[v]
    fill = offsets[:-1].copy()
    order = np.empty(3 * n_f, dtype=np.int32)
    for ei in range(3 * n_f):
        e = np.uint64(ei)
        v = np.uint64(first[e])
        order[np.uint64(fill[v])] = code[e]
        fill[v] += 1
    return offsets, order


#: buckets larger than this are matched by sorting their edges, smaller ones pairwise
_SMALL_BUCKET = 16
#: fields that identify an edge within its bucket: the other corner's welded vertex, the
#: UV bits of both corners, the face's group
_EDGE_FIELDS = 6


@njit(cache=True)
def _join_faces(cv, ub, uv_faces, group, has_group, n_v, parent, work):
    """Union faces that share an edge: same two corners (welded vertex and UV, by value),
    same group.

    Every edge is filed under the vertex of its first corner (a counting sort), so two
    edges that are the same share a bucket; a bucket's edges are compared pairwise when it
    is small, and sorted by their fields otherwise (fans, coincident faces, non-manifold
    edges), whose equal runs are then joined: ``O(k log k)`` for a bucket of ``k`` edges,
    whatever the content.  ``work`` counts pair tests (``[0]``), merge-sort comparisons
    (the most a merge sort makes, ``[1]``) and find steps (``[2]``).
    """
    offsets, order = _edge_buckets(cv, ub, uv_faces, n_v)
    biggest = 0
    for v in range(n_v):
        biggest = max(biggest, offsets[v + 1] - offsets[v])
    face = np.empty(biggest, dtype=np.int64)
    rec = np.empty((biggest, _EDGE_FIELDS), dtype=np.uint64)
    pairs = compared = steps = 0
    for v in range(n_v):
        lo, hi = offsets[v], offsets[v + 1]
        k = hi - lo
        if k < 2:
            continue
        for j in range(k):
            code = np.uint64(order[np.uint64(lo + j)])
            f = code >> np.uint64(3)
            c = code & np.uint64(3)
            c1 = c + np.uint64(1) if c < np.uint64(2) else np.uint64(0)
            a, b = (c1, c) if code & np.uint64(4) else (c, c1)
            ga, gb = np.uint64(uv_faces[f, a]), np.uint64(uv_faces[f, b])
            face[j] = f
            rec[j, 0] = cv[np.uint64(3) * f + b]
            rec[j, 1] = ub[ga, 0]
            rec[j, 2] = ub[ga, 1]
            rec[j, 3] = ub[gb, 0]
            rec[j, 4] = ub[gb, 1]
            rec[j, 5] = group[f] if has_group else 0
        if k <= _SMALL_BUCKET:
            for j in range(1, k):
                for m in range(j):
                    pairs += 1
                    if (rec[j, 0] != rec[m, 0] or rec[j, 1] != rec[m, 1]
                            or rec[j, 2] != rec[m, 2] or rec[j, 3] != rec[m, 3]
                            or rec[j, 4] != rec[m, 4] or rec[j, 5] != rec[m, 5]):  # fmt: skip
                        continue
                    if face[j] != face[m]:  # equal edges are one class: the first will do
                        steps += _union(parent, face[j], face[m])
                    break
            continue
        perm = np.arange(k)
        depth = 1
        while (1 << depth) < k:
            depth += 1
        for c in range(_EDGE_FIELDS - 1, -1, -1):  # stable passes, the first field last
            perm = perm[np.argsort(rec[:k, c][perm], kind="mergesort")]
            compared += k * depth  # a merge sort's comparisons, at most
        for j in range(1, k):
            p, q = perm[j], perm[j - 1]
            same = True
            for c in range(_EDGE_FIELDS):
                if rec[p, c] != rec[q, c]:
                    same = False
                    break
            if same and face[p] != face[q]:
                steps += _union(parent, face[p], face[q])
    work[0] += pairs
    work[1] += compared
    work[2] += steps


@njit(cache=True)
def _components(cv, ub, uv_faces, group, has_group, n_v, labels, work):
    n = labels.shape[0]
    parent = np.arange(n, dtype=np.int32)  # (the caller checks n < 2**28)
    _join_faces(cv, ub, uv_faces, group, has_group, n_v, parent, work)
    # charts numbered by their smallest face: a root is its chart's smallest face, so the
    # faces, in order, meet each chart first at its root
    n_charts = steps = 0
    for i in range(n):
        r, s = _find(parent, i)
        steps += s
        if r == np.uint64(i):
            labels[i] = n_charts
            n_charts += 1
        else:
            labels[i] = labels[r]  # r < i
    work[2] += steps
    return n_charts


@njit(cache=True)
def _orientation(labels, n_charts, uv_area, mirrored, foldover):
    # the sums of chart_orientation's np.bincount calls, in the same (face) order
    pos = np.zeros(n_charts)
    neg = np.zeros(n_charts)
    area_pos = np.zeros(n_charts)
    area_neg = np.zeros(n_charts)
    for i in range(labels.shape[0]):
        c = labels[i]
        a = uv_area[i]
        if a > 0:
            pos[c] += 1.0
            area_pos[c] += a
        elif a < 0:
            neg[c] += 1.0
            area_neg[c] += -a
    for c in range(n_charts):
        mirrored[c] = (neg[c] > pos[c]) or (neg[c] == pos[c] and area_neg[c] > area_pos[c])
    for i in range(labels.shape[0]):
        a = uv_area[i]
        m = -1.0 if mirrored[labels[i]] else 1.0
        s = 1.0 if a > 0 else (-1.0 if a < 0 else 0.0)
        foldover[i] = s != 0.0 and s != m


def orientation(labels, n_charts, uv_area):
    """``(mirrored, foldover_mask)`` of :func:`sampeff.charts.chart_orientation`, compiled."""
    mirrored = np.empty(int(n_charts), dtype=np.bool_)
    foldover = np.empty(len(labels), dtype=np.bool_)
    _orientation(np.ascontiguousarray(labels), int(n_charts),
                 np.ascontiguousarray(uv_area, dtype=np.float64), mirrored, foldover)  # fmt: skip
    return mirrored, foldover


def chart_components(vid, n_v, uv, faces, uv_faces, group, *, work=None):
    """``(labels, n_charts)``: the charts of :func:`sampeff.charts.uv_charts`, compiled.

    ``vid`` are the welded ids of the vertices (``n_v`` distinct positions);
    UVs are compared by value (their bit patterns, ``-0.0`` as ``0.0``);
    ``group`` (or None) keeps faces of different groups apart.  ``work`` (a
    3-element int64 array), when given, receives the work done: pair tests,
    merge-sort comparisons (at most), union-find steps -- together
    ``O(n log n)`` at most for ``n`` faces, whatever the mesh.
    """
    faces = np.ascontiguousarray(faces)
    uv_faces = np.ascontiguousarray(uv_faces)
    has_group = group is not None
    group = np.ascontiguousarray(group, dtype=np.int64) if has_group else np.zeros(1, np.int64)
    if max(n_v, 8 * len(faces)) >= 2**31:  # (an edge is 8 face + 4 swapped + k, in int32)
        raise ValueError("chart_components: at most 2**28 - 1 faces and 2**31 - 1 vertices")
    if len(uv_faces) and (uv_faces.min() < 0 or uv_faces.max() >= len(uv)):
        raise IndexError("uv_faces: an index is out of range")
    # UV bit patterns, -0.0 as 0.0 (adding 0.0 does that): equal bits, equal values
    ub = (np.asarray(uv, dtype=np.float64) + 0.0).view(np.uint64)
    cv = np.empty(3 * len(faces), dtype=np.int32)
    if _corners(vid, faces, cv) >= 0:
        raise IndexError("faces: an index is out of range")
    labels = np.empty(len(faces), dtype=np.int64)
    counts = np.zeros(3, dtype=np.int64)
    n_charts = _components(cv, ub, uv_faces, group, has_group, n_v, labels, counts)
    if work is not None:
        work[:3] += counts
    return labels, int(n_charts)


# --------------------------------------------------------------------------- coverage


@njit(cache=True)
def _raster(uv, uv_faces, face_ids, every_face, shift, scale, res, hits, max_candidates):
    """Count the pixel centres of every face; False (and ``hits`` partial) as soon as the
    candidate pixel tests, zero-area faces' included, exceed ``max_candidates``."""
    px = np.empty(3)
    py = np.empty(3)
    tested = 0.0
    every = every_face
    n = uv_faces.shape[0] if every else face_ids.shape[0]
    for j in range(n):
        i = j if every else face_ids[j]
        for k in range(3):
            g = uv_faces[i, k]
            px[k] = ((uv[g, 0] - shift[0]) / scale[0]) * res
            py[k] = ((uv[g, 1] - shift[1]) / scale[1]) * res
        x_lo = np.int64(np.floor(min(px[0], px[1], px[2]) - 0.5)) + 1
        x_hi = np.int64(np.floor(max(px[0], px[1], px[2]) - 0.5))
        y_lo = np.int64(np.floor(min(py[0], py[1], py[2]) - 0.5)) + 1
        y_hi = np.int64(np.floor(max(py[0], py[1], py[2]) - 0.5))
        if x_hi >= x_lo and y_hi >= y_lo:
            # in float: a triangle over 10^9 tiles has more tests than int64 holds
            tested += float(x_hi - x_lo + 1) * float(y_hi - y_lo + 1)
            if tested > max_candidates:
                return False
        area = (px[1] - px[0]) * (py[2] - py[0]) - (py[1] - py[0]) * (px[2] - px[0])
        if area == 0:
            continue
        if area < 0:  # CCW orientation for the edge functions
            px[1], px[2] = px[2], px[1]
            py[1], py[2] = py[2], py[1]
        for y in range(y_lo, y_hi + 1):
            cy = y + 0.5
            for x in range(x_lo, x_hi + 1):
                cx = x + 0.5
                inside = True
                for k in range(3):
                    ax, ay = px[k], py[k]
                    bx, by = px[(k + 1) % 3], py[(k + 1) % 3]
                    dx, dy = bx - ax, by - ay
                    e = dx * (cy - ay) - dy * (cx - ax)
                    top_left = (dy < 0) or (dy == 0 and dx < 0)
                    if not ((e > 0) or (e == 0 and top_left)):
                        inside = False
                        break
                if inside:
                    hits[(y % res) * res + (x % res)] += 1
    return True


@njit(cache=True)
def _candidate_tests(uv, uv_faces, face_ids, every_face, shift, scale, res):
    """The pixel tests :func:`_raster` would make on a ``res`` grid (bounding boxes, as
    floats): one cheap pass, so a grid too fine for the budget is never rasterized."""
    tested = 0.0
    n = uv_faces.shape[0] if every_face else face_ids.shape[0]
    for j in range(n):
        i = j if every_face else face_ids[j]
        x_min = y_min = np.inf
        x_max = y_max = -np.inf
        for k in range(3):
            g = uv_faces[i, k]
            x = ((uv[g, 0] - shift[0]) / scale[0]) * res
            y = ((uv[g, 1] - shift[1]) / scale[1]) * res
            x_min, x_max = min(x_min, x), max(x_max, x)
            y_min, y_max = min(y_min, y), max(y_max, y)
        x_lo = np.floor(x_min - 0.5) + 1
        x_hi = np.floor(x_max - 0.5)
        y_lo = np.floor(y_min - 0.5) + 1
        y_hi = np.floor(y_max - 0.5)
        if x_hi >= x_lo and y_hi >= y_lo:
            tested += (x_hi - x_lo + 1) * (y_hi - y_lo + 1)
    return tested


def coverage_hits(uv, uv_faces, face_ids, shift, scale, resolution, max_candidates):
    """Pixel hit counts of :func:`sampeff.domain.uv_coverage` for faces ``face_ids`` (None: all).

    Corners are ``(uv - shift) / scale`` in domain units (the transform of
    :func:`sampeff.domain.domain_corners`); the grid is halved until the
    candidate pixel tests fit ``max_candidates``, as there.

    Returns
    -------
    hits : (res * res,) int64 array, or None (and res 0) when even a 16x16 grid needs more
        than ``max_candidates`` tests
    res : int
    """
    uv = np.ascontiguousarray(uv, dtype=np.float64)
    uv_faces = np.ascontiguousarray(uv_faces)
    every = face_ids is None
    face_ids = np.zeros(0, np.int64) if every else np.ascontiguousarray(face_ids, dtype=np.int64)
    shift = np.ascontiguousarray(shift, dtype=np.float64)
    scale = np.ascontiguousarray(scale, dtype=np.float64)
    res = int(resolution)
    # halve the grid while the candidate tests exceed the cap, counted before rasterizing:
    # each failed attempt would otherwise rasterize up to the cap before giving up
    while res > 16 and (
        _candidate_tests(uv, uv_faces, face_ids, every, shift, scale, res) > max_candidates
    ):
        res //= 2
    while True:  # rasterize (the float bounds of the count and of _raster agree; in case not)
        hits = np.zeros(res * res, dtype=np.int64)
        if _raster(uv, uv_faces, face_ids, every, shift, scale, res, hits, max_candidates):
            return hits, res
        if res <= 16:  # UVs wrapping over ~10^5 tiles or more: not measured, as uv_coverage
            return None, 0
        res //= 2


@njit(cache=True)
def _corner_bounds(uv, uv_faces, face_ids, lo, hi):
    for j in range(face_ids.shape[0]):
        i = face_ids[j]
        for k in range(3):
            g = uv_faces[i, k]
            for d in range(2):
                x = uv[g, d]
                lo[d] = min(lo[d], x)
                hi[d] = max(hi[d], x)


def corner_bounds(uv, uv_faces, face_ids):
    """Smallest and largest UV corner coordinates of the faces ``face_ids``."""
    lo = np.full(2, np.inf)
    hi = np.full(2, -np.inf)
    _corner_bounds(np.ascontiguousarray(uv, dtype=np.float64), np.ascontiguousarray(uv_faces),
                   np.ascontiguousarray(face_ids, dtype=np.int64), lo, hi)  # fmt: skip
    return lo, hi


@njit(cache=True)
def _outside(uv, uv_faces, out):
    n_uv = uv.shape[0]
    flag = np.empty(n_uv, dtype=np.bool_)
    for g in range(n_uv):
        u, v = uv[g, 0], uv[g, 1]
        flag[g] = u < 0.0 or u > 1.0 or v < 0.0 or v > 1.0
    for i in range(uv_faces.shape[0]):
        out[i] = flag[uv_faces[i, 0]] or flag[uv_faces[i, 1]] or flag[uv_faces[i, 2]]


def outside_unit(uv, uv_faces):
    """:func:`sampeff.domain.uv_outside_unit_mask`, compiled."""
    out = np.empty(len(uv_faces), dtype=np.bool_)
    _outside(np.ascontiguousarray(uv, dtype=np.float64), np.ascontiguousarray(uv_faces), out)
    return out
