"""Cutting a mesh into topological disks that a per-chart parameterization can flatten.

A *chart* here is a set of faces given by a segmentation (xatlas's charts,
the mesh's connected components, or the input's UV charts).  Each chart is
split at non-manifold vertices and edges, separated into edge-connected
components, and every component that is not a disk is cut:

- a closed genus-0 component (Euler characteristic 2, no boundary), which
  ``igl.cut_to_disk`` leaves uncut, gets one open cut along the shortest edge
  path between two far-apart vertices (a double Dijkstra sweep);
- any other non-disk (genus > 0, several boundary loops) is cut by
  ``igl.cut_to_disk`` (Gu et al.'s triangle deletion) and ``igl.cut_mesh``.

A component that is still not a disk after cutting is returned as failed,
with the reason, so that the caller can fall back and say so.
"""

from __future__ import annotations

import itertools
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra

__all__ = [
    "Disk",
    "DiskCharts",
    "Topology",
    "disk_charts",
    "face_components",
    "mesh_topology",
    "path_cut_flags",
    "uv_seam_length",
]


class Disk(NamedTuple):
    """One chart cut to a topological disk, in its own vertex numbering."""

    #: (m,) int64 ids of the chart's faces in the input mesh
    faces: np.ndarray
    #: (m, 3) int64 corners of those faces, indexing ``vertex_ids``
    local_faces: np.ndarray
    #: (n,) int64 input-mesh vertex of every local vertex (cut vertices repeat)
    vertex_ids: np.ndarray
    #: how the chart became a disk: "none", "path" (closed genus 0) or "cut_to_disk"
    cut: str


class DiskCharts(NamedTuple):
    """The disks of a segmentation, and what could not be made a disk."""

    disks: list[Disk]
    #: (face ids, reason) of every component left as it was
    failed: list[tuple[np.ndarray, str]]

    @property
    def n_path_cuts(self) -> int:
        return sum(d.cut == "path" for d in self.disks)

    @property
    def n_disk_cuts(self) -> int:
        return sum(d.cut == "cut_to_disk" for d in self.disks)


class Topology(NamedTuple):
    """Counts that decide whether a face set is a disk."""

    n_vertices: int
    n_edges: int
    n_faces: int
    #: V - E + F (1 for a disk, 2 for a closed genus-0 surface)
    euler: int
    n_boundary_loops: int
    #: edges shared by more than two faces
    n_nonmanifold_edges: int

    @property
    def is_disk(self) -> bool:
        return self.euler == 1 and self.n_boundary_loops == 1 and self.n_nonmanifold_edges == 0

    @property
    def is_closed_sphere(self) -> bool:
        return self.euler == 2 and self.n_boundary_loops == 0 and self.n_nonmanifold_edges == 0


def _edges(faces):
    """Unique undirected edges, the face-edge -> edge map and the use count."""
    he = np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)  # (F*3, 2)
    lo, hi = he.min(axis=1), he.max(axis=1)
    edges, emap, count = np.unique(
        np.stack([lo, hi], axis=1), axis=0, return_inverse=True, return_counts=True
    )
    return edges, emap.reshape(-1), count


def mesh_topology(faces) -> Topology:
    """Euler characteristic, boundary loops and non-manifold edges of a face set.

    Parameters
    ----------
    faces : (n_faces, 3) int array
        Only the referenced vertices count.

    Returns
    -------
    Topology

    Examples
    --------
    Two triangles of a square, then a closed tetrahedron:

    >>> t = mesh_topology([[0, 1, 2], [0, 2, 3]])
    >>> t.euler, t.n_boundary_loops, t.is_disk
    (1, 1, True)
    >>> mesh_topology([[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]]).is_closed_sphere
    True
    """
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(faces) == 0:
        return Topology(0, 0, 0, 0, 0, 0)
    n_v = len(np.unique(faces))
    edges, _, count = _edges(faces)
    boundary = edges[count == 1]
    n_loops = 0
    if len(boundary):
        ids, inv = np.unique(boundary.ravel(), return_inverse=True)
        inv = inv.reshape(-1, 2)
        g = sp.coo_matrix((np.ones(len(inv)), (inv[:, 0], inv[:, 1])), shape=(len(ids), len(ids)))
        n_loops = int(connected_components(g, directed=False)[0])
    return Topology(
        n_vertices=int(n_v),
        n_edges=len(edges),
        n_faces=len(faces),
        euler=int(n_v - len(edges) + len(faces)),
        n_boundary_loops=n_loops,
        n_nonmanifold_edges=int((count > 2).sum()),
    )


def face_components(faces):
    """Components of faces connected through shared edges.

    Parameters
    ----------
    faces : (n_faces, 3) int array

    Returns
    -------
    labels : (n_faces,) int64 array
        Components numbered by their first face.
    n_components : int

    Examples
    --------
    Two triangles sharing an edge, and one touching them at a vertex only:

    >>> face_components([[0, 1, 2], [0, 2, 3], [2, 4, 5]])
    (array([0, 0, 1]), 2)
    """
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    n = len(faces)
    if n == 0:
        return np.zeros(0, dtype=np.int64), 0
    _, emap, _ = _edges(faces)
    face_of = np.repeat(np.arange(n), 3)
    # faces incident to the same edge are connected: link each to the edge's node
    g = sp.coo_matrix((np.ones(3 * n), (face_of, n + emap)), shape=(n + emap.max() + 1,) * 2)
    _, raw = connected_components(g, directed=False)
    raw = raw[:n]
    _, first = np.unique(raw, return_index=True)
    order = np.argsort(first)
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    lookup = np.full(raw.max() + 1, -1, dtype=np.int64)
    lookup[np.unique(raw)] = rank
    return lookup[raw], len(order)


def path_cut_flags(vertices, faces):
    """Cut flags of one open edge path between two far-apart vertices.

    Cutting a closed genus-0 surface along a simple open path leaves a disk
    whose boundary runs up one side of the path and back down the other.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (n_faces, 3) int array
        A connected, closed, edge-manifold surface.

    Returns
    -------
    flags : (n_faces, 3) bool array
        ``flags[f, k]`` marks the edge ``faces[f, k] -> faces[f, (k+1) % 3]``
        (the convention of ``igl.cut_mesh``).

    Examples
    --------
    A tetrahedron: the path has at least one edge, flagged on both its faces.

    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> f = np.array([[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]])
    >>> int(path_cut_flags(v, f).sum()) % 2
    0
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    edges, emap, _ = _edges(faces)
    length = np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1)
    n = len(vertices)
    # zero-length edges would vanish from a sparse matrix: keep them tiny instead
    w = np.maximum(length, 1e-300)
    g = sp.coo_matrix((w, (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()
    start = int(faces[0, 0])
    d0 = dijkstra(g, directed=False, indices=start)
    a = int(np.argmax(np.where(np.isfinite(d0), d0, -1.0)))
    da, pred = dijkstra(g, directed=False, indices=a, return_predecessors=True)
    b = int(np.argmax(np.where(np.isfinite(da), da, -1.0)))
    path = [b]
    while path[-1] != a:
        path.append(int(pred[path[-1]]))
    if len(path) == 2:
        # one edge splits no vertex (cut_mesh duplicates only a path's inner vertices):
        # extend the path by an edge at b
        nb = np.union1d(g[b].indices, g[:, b].nonzero()[0])
        path.insert(0, int(nb[nb != a][0]))
    cut_edges = {(min(p, q), max(p, q)) for p, q in itertools.pairwise(path)}
    is_cut = np.array([(int(e[0]), int(e[1])) in cut_edges for e in edges], dtype=bool)
    return is_cut[emap].reshape(-1, 3)


def _cut_to_disk_flags(faces):
    import igl

    cuts = igl.cut_to_disk(np.ascontiguousarray(faces, dtype=np.int64))
    cut_edges = set()
    for c in cuts:
        for p, q in itertools.pairwise(c):
            cut_edges.add((min(p, q), max(p, q)))
    edges, emap, _ = _edges(faces)
    is_cut = np.array([(int(e[0]), int(e[1])) in cut_edges for e in edges], dtype=bool)
    return is_cut[emap].reshape(-1, 3)


def _cut(vertices, faces, flags):
    """Apply cut flags; return the new faces and each new vertex's old id."""
    import igl

    _, new_faces, old_id = igl.cut_mesh(
        np.ascontiguousarray(vertices, dtype=np.float64),
        np.ascontiguousarray(faces, dtype=np.int64),
        np.ascontiguousarray(flags, dtype=bool),
    )
    return np.asarray(new_faces, dtype=np.int64), np.asarray(old_id, dtype=np.int64).ravel()


def _compact(face_vertices):
    """Renumber the referenced vertices 0..n-1; return local faces and their old ids."""
    ids, inv = np.unique(face_vertices.ravel(), return_inverse=True)
    return inv.reshape(-1, 3).astype(np.int64), ids.astype(np.int64)


def _component_disk(vertices, face_ids, local_faces, vertex_ids):
    """Make one connected manifold component a disk: a Disk, or a failure reason."""
    topo = mesh_topology(local_faces)
    if topo.is_disk:
        return Disk(face_ids, local_faces, vertex_ids, "none")
    if topo.n_nonmanifold_edges:
        return f"{topo.n_nonmanifold_edges} non-manifold edges after splitting"
    local_v = vertices[vertex_ids]
    if topo.is_closed_sphere:
        flags, how = path_cut_flags(local_v, local_faces), "path"
    else:
        flags, how = _cut_to_disk_flags(local_faces), "cut_to_disk"
    new_faces, old_id = _cut(local_v, local_faces, flags)
    after = mesh_topology(new_faces)
    if not after.is_disk:
        return (
            f"not a disk after the {how} cut (Euler characteristic {after.euler}, "
            f"{after.n_boundary_loops} boundary loops; before: {topo.euler}, "
            f"{topo.n_boundary_loops})"
        )
    new_faces, used = _compact(new_faces)
    return Disk(face_ids, new_faces, vertex_ids[old_id[used]], how)


def disk_charts(vertices, faces, labels) -> DiskCharts:
    """Split every chart of a segmentation into disks, cutting where needed.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (n_faces, 3) int array
    labels : (n_faces,) int array
        Chart of every face; negative labels are left out.

    Returns
    -------
    DiskCharts
        One :class:`Disk` per connected, manifold piece of a chart; pieces
        that could not be cut to a disk are listed in ``failed``.

    Examples
    --------
    A closed tetrahedron as one chart becomes one disk through a path cut:

    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> f = np.array([[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]])
    >>> d = disk_charts(v, f, [0, 0, 0, 0])
    >>> len(d.disks), d.disks[0].cut, mesh_topology(d.disks[0].local_faces).is_disk
    (1, 'path', True)
    """
    import igl

    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    labels = np.asarray(labels, dtype=np.int64)
    disks, failed = [], []
    keep = np.flatnonzero(labels >= 0)
    order = keep[np.argsort(labels[keep], kind="stable")]
    bounds = np.flatnonzero(np.diff(labels[order])) + 1
    for chart_faces in np.split(order, bounds):
        if len(chart_faces) == 0:
            continue
        local, ids = _compact(faces[chart_faces])
        # split non-manifold vertices and edges (and inconsistent orientation) apart
        split_faces, split_ids = igl.split_nonmanifold(np.ascontiguousarray(local))
        split_faces = np.asarray(split_faces, dtype=np.int64)
        split_ids = np.asarray(split_ids, dtype=np.int64).ravel()
        comp, n_comp = face_components(split_faces)
        for c in range(n_comp):
            sel = np.flatnonzero(comp == c)
            comp_faces, used = _compact(split_faces[sel])
            result = _component_disk(vertices, chart_faces[sel], comp_faces, ids[split_ids[used]])
            if isinstance(result, str):
                failed.append((chart_faces[sel], result))
            else:
                disks.append(result)
    return DiskCharts(disks, failed)


def uv_seam_length(vertices, faces, uv, uv_faces):
    """Total 3D length of the mesh edges that are cut in UV (seams), each counted once.

    An edge is a seam when the two faces that share it in 3D (vertices
    welded by position) do not share its two UV corners.  Open boundary
    edges of the surface are not seams.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces, uv_faces : (n_faces, 3) int arrays
    uv : (n_uv, 2) float array

    Returns
    -------
    length : float
        In world units.

    Examples
    --------
    A unit square of two triangles, split along its diagonal in UV:

    >>> v = [[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    >>> f = [[0, 1, 2], [0, 2, 3]]
    >>> t = [[0.0, 0], [1, 0], [1, 1], [2, 0], [3, 1], [2, 1]]
    >>> round(uv_seam_length(v, f, t, [[0, 1, 2], [3, 4, 5]]), 6)
    1.414214
    >>> uv_seam_length(v, f, t, [[0, 1, 2], [0, 2, 5]])
    0.0
    """
    from ..charts import weld_by_value

    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    uv_faces = np.asarray(uv_faces, dtype=np.int64)
    if len(faces) == 0:
        return 0.0
    vid, _ = weld_by_value(vertices)
    tid, _ = weld_by_value(np.asarray(uv, dtype=np.float64))
    pv = vid[faces]
    pt = tid[uv_faces]
    a, b = pv.ravel(), np.roll(pv, -1, axis=1).ravel()
    ta, tb = pt.ravel(), np.roll(pt, -1, axis=1).ravel()
    # undirected 3D edge key, and the UV corners in the same (lo, hi) order
    swap = a > b
    lo, hi = np.where(swap, b, a), np.where(swap, a, b)
    tlo, thi = np.where(swap, tb, ta), np.where(swap, ta, tb)
    e3d, inv, count = np.unique(
        np.stack([lo, hi], axis=1), axis=0, return_inverse=True, return_counts=True
    )
    inv = inv.ravel()
    # per 3D edge: number of distinct UV edges among its face-edges
    uv_key = np.stack([inv, tlo, thi], axis=1)
    distinct = np.unique(uv_key, axis=0)
    n_uv_edges = np.bincount(distinct[:, 0], minlength=len(e3d))
    seam = (count >= 2) & (n_uv_edges >= 2)
    first = vertices[faces.ravel()]  # any representative positions of the welded ids
    pos = np.zeros((vid.max() + 1, 3))
    pos[vid[faces.ravel()]] = first
    seg = pos[e3d[seam, 0]] - pos[e3d[seam, 1]]
    return float(np.linalg.norm(seg, axis=1).sum())
