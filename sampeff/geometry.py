"""Geometry shared by the wings: triangle areas, vertex welds, meshes matched face by face.

The packer (:mod:`sampeff.pack`), the unwrapping methods and the comparison of
layouts (:mod:`sampeff.unwrap`) and the sphere maps all use these; they live below all of
them.  The areas are scoring's own (:mod:`sampeff.jacobian`, which imports nothing of the
package), so that a chart's area is the same number in every wing.
"""

from __future__ import annotations

import numpy as np

from .errors import InvalidMeshError, MethodFailedError
from .jacobian import triangle_areas, uv_signed_area
from .mesh import UVMesh, check_index_array, check_points

__all__ = ["face_areas", "match_faces", "mesh_geometry", "uv_areas", "welded"]


def welded(vertices, faces):
    """The mesh with vertices welded by exact position (files split them at UV and normal seams).

    Cutting and flattening need the surface's connectivity, not the file's
    vertex splits; faces keep their order, so results map back face by face.
    """
    from .charts import weld_by_value

    vid, n = weld_by_value(vertices)
    welded = np.zeros((n, 3))
    welded[vid] = vertices
    return welded, vid[faces]


#: the 3D area of every triangle: :func:`sampeff.jacobian.triangle_areas`, the one
#: implementation (scoring's), under the name the packer and the unwrapping methods use
face_areas = triangle_areas
#: the signed UV area of every triangle (positive: counter-clockwise), in texel units when
#: given a texture size: :func:`sampeff.jacobian.uv_signed_area`, the one implementation
uv_areas = uv_signed_area


def mesh_geometry(mesh):
    """``(vertices, faces, uv_mesh)`` of a :class:`UVMesh` or of a ``(vertices, faces)`` pair
    (``uv_mesh`` None), the pair's arrays checked."""
    if isinstance(mesh, UVMesh):
        return mesh.vertices, mesh.faces, mesh
    try:
        vertices, faces = mesh
    except (TypeError, ValueError):
        raise InvalidMeshError(
            f"mesh: expected a UVMesh or a (vertices, faces) pair, got {type(mesh).__name__}"
        ) from None
    vertices = check_points("vertices", vertices, 3)
    faces = check_index_array("faces", faces, len(vertices), "vertices")
    return vertices, faces, None


def match_faces(vertices, faces, other_vertices, other_faces, *, rtol=1e-6):
    """Which face of another mesh is each face, and which of its corners is each corner.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (n_faces, 3) int array
    other_vertices : (m_vertices, 3) float array
    other_faces : (n_faces, 3) int array
        The same triangles in any order, corners rotated or reversed,
        vertices duplicated or renumbered.
    rtol : float
        Positions match within ``rtol`` times the bounding-box diagonal, plus
        float32 rounding of the largest coordinate (GLB stores float32).

    Returns
    -------
    corner : (n_faces, 3) int64 array
        ``corner[i, k]`` is the flat index ``3 * j + c`` of the other mesh's
        corner that is corner ``k`` of face ``i``.

    Raises
    ------
    MethodFailedError
        The triangles differ (count, a vertex without a match, a missing face);
        the message says how.

    Examples
    --------
    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    >>> match_faces(v, [[0, 1, 2], [1, 3, 2]], v[[3, 2, 1, 0]], [[2, 1, 0], [3, 2, 1]])
    array([[3, 4, 5],
           [0, 2, 1]])
    """
    from scipy.spatial import cKDTree

    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    other_vertices = np.asarray(other_vertices, dtype=np.float64)
    other_faces = np.asarray(other_faces, dtype=np.int64)
    if other_faces.shape != faces.shape:
        raise MethodFailedError(f"{len(other_faces)} triangles instead of {len(faces)}")
    pos, welded_faces = welded(vertices, faces)
    diag = float(np.linalg.norm(np.ptp(vertices, axis=0))) if len(vertices) else 0.0
    big = float(np.abs(vertices).max()) if len(vertices) else 0.0
    tol = rtol * diag + 1.2e-7 * big + 1e-300
    dist, near = cKDTree(pos).query(other_vertices, distance_upper_bound=tol)
    if np.isinf(dist).any():
        bad = int(np.flatnonzero(np.isinf(dist))[0])
        raise MethodFailedError(
            f"vertex {bad} at {other_vertices[bad].tolist()} is at no vertex of the reference "
            f"(within {tol:.3g}; {int(np.isinf(dist).sum())} such)"
        )
    a = np.sort(welded_faces, axis=1)
    mapped = near[other_faces]
    b = np.sort(mapped, axis=1)
    ia = np.lexsort(a.T[::-1])
    ib = np.lexsort(b.T[::-1])
    if not np.array_equal(a[ia], b[ib]):
        n_bad = int((a[ia] != b[ib]).any(axis=1).sum())
        raise MethodFailedError(f"other triangles ({n_bad} of {len(faces)} differ)")
    j = np.empty(len(faces), dtype=np.int64)
    j[ia] = ib
    eq = welded_faces[:, :, None] == mapped[j][:, None, :]  # (n, k, c)
    if not eq.any(axis=2).all():
        raise MethodFailedError("degenerate triangles that the reference does not have")
    return 3 * j[:, None] + eq.argmax(axis=2)
