"""UV charts, mirrored charts and fold-overs (the texture domains are :mod:`sampeff.domain`).

A *chart* is a set of faces connected through UV edges: two faces are
neighbours when they share an edge whose two corners have the same 3D
position and the same UV on both faces.  Corners are welded by value first,
so files that split vertices for normals (glTF, PLY) give the same charts as
files that index UVs separately (OBJ).  A chart whose faces are mostly
mirrored (negative UV orientation) is a *mirrored chart*, which is normal; a
face whose orientation differs from its chart's majority is a *fold-over*.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._backend import use_compiled as _compiled
from ._weld import weld_by_sort
from .errors import InvalidMeshError

__all__ = [
    "ChartLabels",
    "weld_by_value",
    "uv_charts",
    "chart_components",
    "chart_orientation",
]




#: faces from which charts run in numpy whatever the backend: the compiled kernel codes an
#: edge as ``8 face + 4 swapped + k`` in 32 bits
_COMPILED_MAX = 1 << 28


#: names that moved to :mod:`sampeff.domain` (importable here for one version, with a warning)
_MOVED_TO_DOMAIN = frozenset({
    "DOMAINS", "Coverage", "MAX_COVERAGE_TESTS", "coarse_grid_reason", "domain_corners",
    "domain_coverage", "domain_extent", "udim_tiles", "uv_coverage", "uv_outside_unit_mask",
})  # fmt: skip


def __getattr__(name):
    if name in _MOVED_TO_DOMAIN:
        import warnings

        warnings.warn(f"sampeff.charts.{name} is sampeff.domain.{name}", DeprecationWarning,
                      stacklevel=2)  # fmt: skip
        from . import domain

        return getattr(domain, name)
    if name == "COMPILED_MIN":  # one threshold for every stage now
        import warnings

        warnings.warn("sampeff.charts.COMPILED_MIN is sampeff._backend.COMPILED_MIN_FACES",
                      DeprecationWarning, stacklevel=2)  # fmt: skip
        from . import _backend

        return _backend.COMPILED_MIN_FACES
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
        (``np.unique``); ``auto`` picks ``compiled`` from
        :data:`sampeff._backend.COMPILED_MIN_FACES`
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
    return weld_by_sort(points)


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
        ``compiled`` (with ``auto``, from :data:`~sampeff._backend.COMPILED_MIN_FACES` faces) welds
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
