"""Compiled charts, welds and coverage: the numba versions of :mod:`sampeff.charts`.

Same results as the numpy implementations there (which stay the reference
and serve small meshes, where importing numba costs more than it saves), in
linear time and without the ``np.unique`` sorts and copies:

- welding by value hashes the bit patterns of each row (open addressing);
- corners and half-edges are grouped by a counting sort on their first
  index, which keeps the memory access as local as the mesh is;
- charts are the components of a union-find over faces sharing a half-edge;
- the rasterizer tests each pixel centre of a triangle's bounding box with
  the same edge functions (same float64 expressions) as the numpy one.
"""

from __future__ import annotations

import numpy as np

from ._numba import njit

__all__ = [
    "chart_components",
    "corner_bounds",
    "coverage_hits",
    "orientation",
    "outside_unit",
    "weld_rows",
]

_MUL = np.uint64(0x9E3779B97F4A7C15)
_MIX = np.uint64(0xBF58476D1CE4E5B9)
_S30 = np.uint64(30)
_S27 = np.uint64(27)


_LOW32 = np.uint64(0xFFFFFFFF)
_NEG_ZERO = np.uint64(0x8000000000000000)
_S32 = np.uint64(32)


@njit(cache=True)
def _weld_kernel(bits, ids, table):
    """Open addressing on the rows' bit patterns.  A slot holds ``hash-high-bits << 32 |
    row + 1`` (0 = empty), so a probe that meets another row's slot moves on without
    reading that row unless the 32 fingerprint bits agree."""
    n, d = bits.shape
    mask = np.uint64(table.shape[0] - 1)
    n_distinct = 0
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
            j = (j + np.uint64(1)) & mask
    return n_distinct


def weld_rows(points):
    """Ids of equal rows, numbered by first occurrence: :func:`sampeff.charts.weld_by_value`."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64))
    if pts.ndim != 2:
        pts = pts.reshape(len(pts), -1)
    n = len(pts)
    ids = np.empty(n, dtype=np.int64)
    if n == 0:
        return ids, 0
    if n >= 2**32 - 1:
        raise ValueError(f"points: at most 2**32 - 2 rows, got {n}")
    size = 1 << max(4, int(2 * n - 1).bit_length())
    table = np.zeros(size, dtype=np.uint64)
    n_distinct = _weld_kernel(pts.view(np.uint64).reshape(n, -1), ids, table)
    return ids, int(n_distinct)


@njit(cache=True)
def _find(parent, i):
    i = np.uint64(i)
    while np.uint64(parent[i]) != i:
        parent[i] = parent[np.uint64(parent[i])]
        i = np.uint64(parent[i])
    return np.int64(i)


@njit(cache=True)
def _bucket(keys, n_keys):
    """Counting sort of ``keys`` (values in [0, n_keys)): (offsets, order)."""
    offsets = np.zeros(n_keys + 1, dtype=np.int64)
    for x in keys:
        offsets[x + 1] += 1
    for k in range(n_keys):
        offsets[k + 1] += offsets[k]
    fill = offsets[:-1].copy()
    order = np.empty(keys.shape[0], dtype=np.int64)
    for i in range(keys.shape[0]):
        x = keys[i]
        order[fill[x]] = i
        fill[x] += 1
    return offsets, order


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
def _corner_buckets(cv, n_v):
    """Face corners ``3 i + k`` grouped by welded vertex: (offsets, order), a counting sort."""
    offsets = np.zeros(n_v + 1, dtype=np.int64)
    for c in range(cv.shape[0]):
        offsets[np.uint64(cv[c]) + np.uint64(1)] += 1
    for v in range(n_v):
        offsets[v + 1] += offsets[v]
    fill = offsets[:-1].copy()
    order = np.empty(cv.shape[0], dtype=np.int32)
    for c in range(cv.shape[0]):
        v = np.uint64(cv[c])
        order[np.uint64(fill[v])] = c
        fill[v] += 1
    return offsets, order


@njit(cache=True)
def _union(parent, a, b):
    ra, rb = _find(parent, a), _find(parent, b)
    if ra != rb:
        parent[max(ra, rb)] = np.int32(min(ra, rb))


@njit(cache=True, inline="always")
def _corner_uv(uv, uv_faces, f, k):
    g = np.uint64(uv_faces[f, k])
    return uv[g, 0], uv[g, 1]


@njit(cache=True)
def _join_faces(cv, faces, uv, uv_faces, group, has_group, n_v, parent):
    """Union faces that share an edge: same corners at both ends, same group.

    A corner is a welded vertex (``cv[3 i + k]``, the welded id of corner ``k``
    of face ``i``) with a UV value: two corners are the same when their vertices
    are and their UVs are equal (``==``, so ``-0.0`` is ``0.0``), which is what
    welding the UVs first would give, without the weld.  Every shared edge has
    an endpoint ``v``; both faces have a corner at ``v`` with equal UV, and the
    edge's other end is the next or previous corner of each.  So comparing the
    corners of each vertex's bucket pairwise finds all of them.  Buckets are as
    large as the vertex valence; a huge one (a fan apex) is sorted by the
    edges' other vertex first.
    """
    offsets, order = _corner_buckets(cv, n_v)
    biggest = 0
    for v in range(n_v):
        biggest = max(biggest, offsets[v + 1] - offsets[v])
    fc = np.empty(biggest, dtype=np.int64)
    vn = np.empty(biggest, dtype=np.int64)
    vp = np.empty(biggest, dtype=np.int64)
    uvs = np.empty((biggest, 6))  # uv here, uv of the next corner, uv of the previous one
    for v in range(n_v):
        lo, hi = offsets[v], offsets[v + 1]
        k = hi - lo
        if k < 2:
            continue
        for j in range(k):
            c = np.uint64(order[np.uint64(lo + j)])
            f = c // np.uint64(3)
            base = np.uint64(3) * f
            kk = c - base
            kn = kk + np.uint64(1) if kk < np.uint64(2) else np.uint64(0)
            kp = kk - np.uint64(1) if kk > np.uint64(0) else np.uint64(2)
            fc[j] = f
            vn[j] = cv[base + kn]
            vp[j] = cv[base + kp]
            uvs[j, 0], uvs[j, 1] = _corner_uv(uv, uv_faces, f, kk)
            uvs[j, 2], uvs[j, 3] = _corner_uv(uv, uv_faces, f, kn)
            uvs[j, 4], uvs[j, 5] = _corner_uv(uv, uv_faces, f, kp)
        if k > _BIG_BUCKET:
            _join_big(fc, vn, vp, uvs, k, group, has_group, parent)
            continue
        for j in range(1, k):
            for m in range(j):
                if uvs[j, 0] != uvs[m, 0] or uvs[j, 1] != uvs[m, 1] or fc[j] == fc[m]:
                    continue
                if has_group and group[fc[j]] != group[fc[m]]:
                    continue
                if (
                    (vn[j] == vn[m] and uvs[j, 2] == uvs[m, 2] and uvs[j, 3] == uvs[m, 3])
                    or (vn[j] == vp[m] and uvs[j, 2] == uvs[m, 4] and uvs[j, 3] == uvs[m, 5])
                    or (vp[j] == vn[m] and uvs[j, 4] == uvs[m, 2] and uvs[j, 5] == uvs[m, 3])
                    or (vp[j] == vp[m] and uvs[j, 4] == uvs[m, 4] and uvs[j, 5] == uvs[m, 5])
                ):
                    _union(parent, fc[j], fc[m])


#: vertex buckets larger than this are matched by sorting instead of pairwise
_BIG_BUCKET = 64


@njit(cache=True)
def _join_big(fc, vn, vp, uvs, k, group, has_group, parent):
    # one record per edge at this vertex: (other vertex, face, uv here, uv there)
    m = 2 * k
    other = np.empty(m, dtype=np.int64)
    face = np.empty(m, dtype=np.int64)
    rec = np.empty((m, 4))
    for j in range(k):
        other[2 * j], face[2 * j] = vn[j], fc[j]
        other[2 * j + 1], face[2 * j + 1] = vp[j], fc[j]
        rec[2 * j, 0], rec[2 * j, 1] = uvs[j, 0], uvs[j, 1]
        rec[2 * j, 2], rec[2 * j, 3] = uvs[j, 2], uvs[j, 3]
        rec[2 * j + 1, 0], rec[2 * j + 1, 1] = uvs[j, 0], uvs[j, 1]
        rec[2 * j + 1, 2], rec[2 * j + 1, 3] = uvs[j, 4], uvs[j, 5]
    # sort by the other vertex; compare the UVs pairwise within its runs
    srt = np.argsort(other, kind="mergesort")
    a = 0
    while a < m:
        b = a + 1
        while b < m and other[srt[b]] == other[srt[a]]:
            b += 1
        for j in range(a + 1, b):
            for i in range(a, j):
                rj, ri = srt[j], srt[i]
                if face[rj] == face[ri]:
                    continue
                if (rec[rj, 0] != rec[ri, 0] or rec[rj, 1] != rec[ri, 1]
                        or rec[rj, 2] != rec[ri, 2] or rec[rj, 3] != rec[ri, 3]):  # fmt: skip
                    continue
                if has_group and group[face[rj]] != group[face[ri]]:
                    continue
                _union(parent, face[rj], face[ri])
        a = b


@njit(cache=True)
def _components(cv, faces, uv, uv_faces, group, has_group, n_v, labels):
    n = labels.shape[0]
    parent = np.arange(n, dtype=np.int32)  # (the caller checks n < 2**31)
    _join_faces(cv, faces, uv, uv_faces, group, has_group, n_v, parent)
    # charts numbered by their first face
    n_charts = 0
    for i in range(n):
        r = _find(parent, i)
        if r == i:
            labels[i] = n_charts
            n_charts += 1
        else:
            labels[i] = labels[r]  # r < i: the root is the component's first face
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


def chart_components(vid, n_v, uv, faces, uv_faces, group):
    """``(labels, n_charts)``: the charts of :func:`sampeff.charts.uv_charts`, compiled.

    ``vid`` are the welded ids of the vertices (``n_v`` distinct positions);
    UVs are compared by value; ``group`` (or None) keeps faces of different
    groups apart.
    """
    faces = np.ascontiguousarray(faces)
    uv_faces = np.ascontiguousarray(uv_faces)
    has_group = group is not None
    group = np.ascontiguousarray(group) if has_group else np.zeros(1, dtype=np.int64)
    if max(n_v, 3 * len(faces)) >= 2**31:
        raise ValueError("chart_components: at most 2**31 - 1 corners and vertices")
    uv = np.ascontiguousarray(uv, dtype=np.float64)
    if len(uv_faces) and (uv_faces.min() < 0 or uv_faces.max() >= len(uv)):
        raise IndexError("uv_faces: an index is out of range")
    cv = np.empty(3 * len(faces), dtype=np.int32)
    if _corners(vid, faces, cv) >= 0:
        raise IndexError("faces: an index is out of range")
    labels = np.empty(len(faces), dtype=np.int64)
    n_charts = _components(cv, faces, uv, uv_faces, group, has_group, n_v, labels)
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


def coverage_hits(uv, uv_faces, face_ids, shift, scale, resolution, max_candidates):
    """Pixel hit counts of :func:`sampeff.charts.uv_coverage` for faces ``face_ids`` (None: all).

    Corners are ``(uv - shift) / scale`` in domain units (the transform of
    :func:`sampeff.charts.domain_corners`); the grid is halved until the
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
    while True:  # rasterize; halve the grid while the candidate tests exceed the cap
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
    """:func:`sampeff.charts.uv_outside_unit_mask`, compiled."""
    out = np.empty(len(uv_faces), dtype=np.bool_)
    _outside(np.ascontiguousarray(uv, dtype=np.float64), np.ascontiguousarray(uv_faces), out)
    return out
