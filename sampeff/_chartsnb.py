"""Compiled charts, welds and coverage: the C twins of :mod:`.charts` and :mod:`.domain`.

C loops of ``_native_loops.c``, with the same results as the numpy implementations
there (which stay the reference and serve small meshes), in near-linear time
whatever the mesh holds, and without the ``np.unique`` sorts and copies:

- welding by value hashes the bit patterns of each row (open addressing,
  each row's slot prefetched a block ahead), and sorts instead if crafted
  rows make the probes pass a linear budget;
- charts: every face edge is filed under the welded vertex of its first
  corner by a counting sort; a vertex's edges are compared pairwise when they
  are few and sorted when they are many (fans, coincident faces, non-manifold
  edges), and faces sharing an edge are joined by a union-find (a root only
  links to a smaller root, path halving); each pass runs on ranges of
  vertices, one per thread, all joining in the one union-find, and charts are
  numbered by their smallest face whatever the thread count;
- the rasterizer tests each pixel centre of a triangle's bounding box with
  the same edge functions (same float64 expressions) as the numpy one, each
  thread into a grid of its own.
"""

from __future__ import annotations

import numpy as np

from . import _native
from ._native import index32, lib, map_ranges, ptr, split, thread_count
from ._weld import weld_by_sort

__all__ = [
    "weld_rows",
    "chart_components",
    "orientation",
    "coverage_hits",
    "corner_bounds",
    "outside_unit",
    "udim_face_tiles",
]

#: probes the weld may make per row (plus a constant) before it stops hashing: the hash is
#: not keyed, so rows crafted to collide would otherwise cost n^2 / 2 probes
_PROBES_PER_ROW = 16
_PROBES_MIN = 1 << 16


def weld_rows(points, *, work=None):
    """Ids of equal rows, numbered by first occurrence: :func:`sampeff.charts.weld_by_value`.

    Hashing makes it linear in time for any rows but ones crafted to collide;
    past ``16 n + 65536`` probes it sorts the rows instead (the numpy path,
    same ids), so no input costs more than ``O(n log n)``.  ``work`` (a
    1-element int64 array), when given, receives the probes made, plus
    ``n log2 n`` for a sort.  One thread: with each row's slot prefetched a
    block ahead, a second thread's table costs more than it saves.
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
    bits = np.ascontiguousarray(pts.view(np.uint64).reshape(n, -1))
    n_distinct = lib().sampeff_weld(ptr(bits), n, bits.shape[1], ptr(ids), ptr(table), size,
                                    budget, ptr(count))  # fmt: skip
    del table
    if n_distinct < 0:
        count[0] += n * n.bit_length()
        ids, n_distinct = weld_by_sort(pts)
    if work is not None:
        work[0] += count[0]
    return ids, int(n_distinct)


def orientation(labels, n_charts, uv_area):
    """``(mirrored, foldover_mask)`` of :func:`sampeff.charts.chart_orientation`, compiled."""
    mirrored = np.empty(int(n_charts), dtype=np.bool_)
    foldover = np.empty(len(labels), dtype=np.bool_)
    labels = np.ascontiguousarray(labels, dtype=np.int64)
    uv_area = np.ascontiguousarray(uv_area, dtype=np.float64)
    if lib().sampeff_orientation(ptr(labels), len(labels), int(n_charts), ptr(uv_area),
                                 ptr(mirrored), ptr(foldover)) == -2:  # fmt: skip
        raise MemoryError("chart orientation: out of memory")
    return mirrored, foldover


def chart_components(vid, n_v, uv, faces, uv_faces, group, *, work=None, n_threads=None):
    """``(labels, n_charts)``: the charts of :func:`sampeff.charts.uv_charts`, compiled.

    ``vid`` are the welded ids of the vertices (``n_v`` distinct positions);
    UVs are compared by value (their bit patterns, ``-0.0`` as ``0.0``);
    ``group`` (or None) keeps faces of different groups apart.  The vertices
    are cut in ranges, one per thread, and every pass (count, file, join)
    runs on the ranges at once; the labels do not depend on the thread count.
    ``work`` (a 3-element int64 array), when given, receives the work done:
    pair tests, merge-sort comparisons (at most), union-find steps --
    together ``O(n log n)`` at most for ``n`` faces, whatever the mesh.
    """
    faces, uv_faces = index32(faces), index32(uv_faces)  # the meshes' int32: no copy
    n_f = len(faces)
    has_group = group is not None
    group = np.ascontiguousarray(group, dtype=np.int64) if has_group else None
    if max(n_v, 8 * n_f) >= 2**31:  # (an edge is 8 face + 4 swapped + k, in int32)
        raise ValueError("chart_components: at most 2**28 - 1 faces and 2**31 - 1 vertices")
    if n_f and (uv_faces.min() < 0 or uv_faces.max() >= len(uv)):
        raise IndexError("uv_faces: an index is out of range")
    # UV bit patterns, -0.0 as 0.0 (adding 0.0 does that): equal bits, equal values
    ub = np.ascontiguousarray((np.asarray(uv, dtype=np.float64) + 0.0).view(np.uint64))
    cv = np.empty(3 * n_f, dtype=np.int32)
    vid = np.ascontiguousarray(vid, dtype=np.int64)
    c = lib()
    if split(lambda a, b: c.sampeff_corners(ptr(vid), len(vid), ptr(faces), a, b, ptr(cv)),
             n_f, n_threads=n_threads) >= 0:  # fmt: skip
        raise IndexError("faces: an index is out of range")
    # one thread per range of vertices, as many as the faces allow
    n_parts = thread_count(n_f, n_threads)
    args = (ptr(cv), ptr(ub), ptr(uv_faces), n_f)
    offsets = np.zeros(n_v + 1, dtype=np.int64)
    map_ranges(lambda a, b: c.sampeff_edge_count(*args, a, b, ptr(offsets)), n_v,
               n_threads=n_parts, min_per_thread=1)  # fmt: skip
    np.cumsum(offsets, out=offsets)
    fill = offsets[:-1].copy()
    order = np.empty(3 * n_f, dtype=np.int32)
    map_ranges(lambda a, b: c.sampeff_edge_file(*args, a, b, ptr(fill), ptr(order)), n_v,
               n_threads=n_parts, min_per_thread=1)  # fmt: skip
    del fill
    parent = np.arange(n_f, dtype=np.int32)

    def join(a, b):
        done = np.zeros(3, dtype=np.int64)
        result = c.sampeff_edge_join(ptr(cv), ptr(ub), ptr(uv_faces), ptr(group), ptr(offsets),
                                     ptr(order), a, b, ptr(parent), ptr(done))  # fmt: skip
        return result, done

    joined = map_ranges(join, n_v, n_threads=n_parts, min_per_thread=1)
    counts = np.sum([done for _, done in joined], axis=0)
    if min(result for result, _ in joined) == -2:
        raise MemoryError(f"charts of {n_f} faces: out of memory")
    del order, offsets
    labels = np.empty(n_f, dtype=np.int64)
    n_charts = c.sampeff_chart_labels(ptr(parent), n_f, ptr(labels), ptr(counts))
    if work is not None:
        work[:3] += counts
    return labels, int(n_charts)


# --------------------------------------------------------------------------- coverage

#: pixel tests the first rasterizing pass makes before it only counts (~0.05 s of tests)
SPECULATIVE_TESTS = 1 << 23


def _raster(uv, uv_faces, face_ids, every_face, shift, scale, res, hits, max_candidates,
            has_tests=None, *, count=None):  # fmt: skip
    """Count the pixel centres of every face; False (and ``hits`` partial) as soon as the
    candidate pixel tests, zero-area faces' included, exceed ``max_candidates``.  Each
    thread counts into a grid of its own; the grids are added (integer counts).
    ``has_tests`` (from :func:`_candidate_tests` on the same grid): the faces to visit.
    ``count`` (a ``uint8`` array, one per face): past ``max_candidates``, go on counting
    the tests of every face without rasterizing, the faces with any into ``count``; then
    returns ``(done, tests)``."""
    uv_faces = index32(uv_faces)  # no copy of the meshes' int32
    n = len(uv_faces) if every_face else len(face_ids)
    tests = np.zeros(1)
    done = lib().sampeff_raster(
        ptr(uv), ptr(uv_faces), len(uv_faces), None if every_face else ptr(face_ids),
        len(face_ids), ptr(shift), ptr(scale), int(res), ptr(hits), float(max_candidates),
        ptr(has_tests), int(count is not None), ptr(count), ptr(tests), thread_count(n),
    )  # fmt: skip
    return done == 1 if count is None else (done == 1, float(tests[0]))


def _candidate_tests(uv, uv_faces, face_ids, every_face, shift, scale, res, has_tests):
    """The pixel tests :func:`_raster` would make on a ``res`` grid (bounding boxes, as
    floats): one cheap pass, so a grid too fine for the budget is never rasterized; and in
    ``has_tests``, the faces with any (on a fine grid most faces hold no pixel centre, and
    the rasterizer then skips them)."""
    uv_faces = index32(uv_faces)  # no copy of the meshes' int32
    n = len(uv_faces) if every_face else len(face_ids)
    tests = lib().sampeff_candidate_tests(
        ptr(uv), ptr(uv_faces), len(uv_faces), None if every_face else ptr(face_ids),
        len(face_ids), ptr(shift), ptr(scale), int(res), ptr(has_tests), _native.BLOCK,
        thread_count(n),
    )  # fmt: skip
    if tests < 0:
        raise MemoryError(f"coverage of {n} faces: out of memory")
    return tests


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
    uv_faces = index32(uv_faces)
    every = face_ids is None
    face_ids = np.zeros(0, np.int64) if every else np.ascontiguousarray(face_ids, dtype=np.int64)
    shift = np.ascontiguousarray(shift, dtype=np.float64)
    scale = np.ascontiguousarray(scale, dtype=np.float64)
    res = int(resolution)
    has_tests = np.empty(len(uv_faces) if every else len(face_ids), dtype=np.uint8)
    # one pass counts the tests and rasterizes as long as they stay within a budget cheap to
    # waste (real layouts need far fewer), then only counts: a grid too fine for the cap is
    # never rasterized further
    hits = np.zeros(res * res, dtype=np.int64)
    done, tests = _raster(uv, uv_faces, face_ids, every, shift, scale, res, hits,
                          min(max_candidates, SPECULATIVE_TESTS), count=has_tests)  # fmt: skip
    if done:
        return hits, res
    counted = res  # the grid has_tests belongs to
    # halve the grid while the candidate tests exceed the cap, counted before rasterizing:
    # each failed attempt would otherwise rasterize up to the cap before giving up
    while res > 16 and tests > max_candidates:
        res //= 2
        counted = res
        tests = _candidate_tests(uv, uv_faces, face_ids, every, shift, scale, res, has_tests)
    while True:  # rasterize (the float bounds of the count and of _raster agree; in case not)
        hits = np.zeros(res * res, dtype=np.int64)
        if _raster(uv, uv_faces, face_ids, every, shift, scale, res, hits, max_candidates,
                   has_tests if res == counted else None):  # fmt: skip
            return hits, res
        if res <= 16:  # UVs wrapping over ~10^5 tiles or more: not measured, as uv_coverage
            return None, 0
        res //= 2


def corner_bounds(uv, uv_faces, face_ids):
    """Smallest and largest UV corner coordinates of the faces ``face_ids``."""
    lo = np.full(2, np.inf)
    hi = np.full(2, -np.inf)
    uv = np.ascontiguousarray(uv, dtype=np.float64)
    uv_faces = index32(uv_faces)
    face_ids = np.ascontiguousarray(face_ids, dtype=np.int64)
    if lib().sampeff_corner_bounds(ptr(uv), ptr(uv_faces), ptr(face_ids), len(face_ids), ptr(lo),
                                   ptr(hi), _native.BLOCK, thread_count(len(face_ids))) == -2:  # fmt: skip
        raise MemoryError(f"corner bounds of {len(face_ids)} faces: out of memory")
    return lo, hi


def outside_unit(uv, uv_faces):
    """:func:`sampeff.domain.uv_outside_unit_mask`, compiled."""
    out = np.empty(len(uv_faces), dtype=np.bool_)
    uv = np.ascontiguousarray(uv, dtype=np.float64)
    uv_faces = index32(uv_faces)
    n_threads = thread_count(max(len(uv), len(uv_faces)))
    if lib().sampeff_outside(ptr(uv), len(uv), ptr(uv_faces), len(uv_faces), ptr(out),
                             n_threads) == -2:  # fmt: skip
        raise MemoryError("outside_unit: out of memory")
    return out


def udim_face_tiles(uv, uv_faces, tol):
    """``(tile, ok_face)`` of :func:`sampeff.domain.udim_tiles`, face by face, compiled: the
    tile of each face's centroid, and whether the face lies inside it and it in range."""
    uv = np.ascontiguousarray(uv, dtype=np.float64)
    uv_faces = index32(uv_faces)
    tile = np.empty(len(uv_faces), dtype=np.int64)
    ok = np.empty(len(uv_faces), dtype=np.bool_)
    lib().sampeff_udim_tiles(ptr(uv), ptr(uv_faces), len(uv_faces), float(tol), ptr(tile),
                             ptr(ok), thread_count(len(uv_faces)))  # fmt: skip
    return tile, ok
