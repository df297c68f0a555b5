"""Gnomonic sets of the platonic solids (paper Sec. 3.1 table) and the equi-angular cube map.

Each face of a polyhedron circumscribing the unit sphere (inradius 1) is a
gnomonic chart of the face's tangent plane,

    S(u, v) = (u, v, 1) / √(1 + u² + v²)   in the face's frame (normal = +z),

whose region is the face polygon itself.  Its stretch is largest at the
tangent point (``λ1 = λ2 = 1``) and its isotropy ``α = cos θ`` smallest at
the face's corners, where ``cos θ`` is the ratio of inradius to circumradius.
So the set's requirement is the polyhedron's surface area: 41.57 (tetrahedron),
24 (cube), 20.78 (octahedron), 16.65 (dodecahedron), 15.16 (icosahedron).
The paper charges triangular faces their own area ("triangular sampling
arrays"); packed into one rectangle they go in strips of alternating
triangles (pentagons as fans of five), which wastes one triangle per strip.

The **cube map** is the hexahedral set; the **equi-angular cube map**
(EAC) reparameterizes each face by ``(u, v) = (tan(πa/4), tan(πb/4))``,
``a, b ∈ [−1, 1]``, which makes the stretch along the face's axes constant
(``π/4``): its requirement is ``24 (π/4)² = 3π²/2 ≈ 14.80``, the same as the
stretch-invariant polar-capped map.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from .maps import Component, Rect, SphereMap, Triangles, normalize

__all__ = [
    "SOLIDS",
    "GnomonicFace",
    "EquiAngularFace",
    "solid_faces",
    "gnomonic_set",
    "cube_map",
    "equiangular_cube_map",
    "surface_area",
]

_PHI = (1 + np.sqrt(5.0)) / 2

#: vertices of the five platonic solids (any size; rescaled to inradius 1)
SOLIDS = {
    "tetrahedron": [[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]],
    "cube": [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)],
    "octahedron": [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
    "dodecahedron": (
        [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
        + [[0, s / _PHI, t * _PHI] for s in (-1, 1) for t in (-1, 1)]
        + [[s / _PHI, t * _PHI, 0] for s in (-1, 1) for t in (-1, 1)]
        + [[s * _PHI, 0, t / _PHI] for s in (-1, 1) for t in (-1, 1)]
    ),
    "icosahedron": (
        [[0, s, t * _PHI] for s in (-1, 1) for t in (-1, 1)]
        + [[s, t * _PHI, 0] for s in (-1, 1) for t in (-1, 1)]
        + [[s * _PHI, 0, t] for s in (-1, 1) for t in (-1, 1)]
    ),
}


def solid_faces(solid):
    """Faces of a platonic solid of inradius 1.

    Returns
    -------
    normals : (n_faces, 3) float64 array
        Unit outward normals (= tangent points on the sphere).
    polygons : list of (k, 3) float64 arrays
        Corners of each face, counter-clockwise seen from outside.

    Examples
    --------
    >>> normals, polys = solid_faces("dodecahedron")
    >>> len(polys), {len(p) for p in polys}, round(float(np.abs(polys[0] @ normals[0] - 1).max()), 12)
    (12, {5}, 0.0)
    """
    if solid not in SOLIDS:
        raise ValueError(f"solid: expected one of {tuple(SOLIDS)}, got {solid!r}")
    pts = np.asarray(SOLIDS[solid], dtype=np.float64)
    hull = ConvexHull(pts)
    inradius = -hull.equations[0, 3]
    pts = pts / inradius
    keys = np.round(hull.equations[:, :3], 9)
    normals, polygons = [], []
    for key in np.unique(keys, axis=0):
        idx = np.unique(hull.simplices[(keys == key).all(axis=1)])
        corners = pts[idx]
        centre = corners.mean(axis=0)  # the tangent point of a regular face
        n = centre / np.linalg.norm(centre)
        ref = normalize((corners[0] - centre)[None])[0]
        ang = np.arctan2((corners - centre) @ np.cross(n, ref), (corners - centre) @ ref)
        normals.append(n)
        polygons.append(corners[np.argsort(ang)])
    # a stable, readable order: by z then longitude of the tangent point
    normals = np.array(normals)
    order = np.lexsort((np.round(np.arctan2(normals[:, 1], normals[:, 0]), 9), -np.round(normals[:, 2], 9)))
    return normals[order], [polygons[i] for i in order]


def surface_area(solid):
    """Surface area of the platonic solid of inradius 1 (closed form of the paper's table).

    Examples
    --------
    >>> round(surface_area("tetrahedron"), 2), round(float(24 * np.sqrt(3)), 2)
    (41.57, 41.57)
    """
    _, polys = solid_faces(solid)
    total = 0.0
    for p in polys:
        c = p.mean(axis=0)
        for a, b in zip(p, np.roll(p, -1, axis=0)):
            total += 0.5 * np.linalg.norm(np.cross(a - c, b - c))
    return float(total)


def _face_frame(normal, polygon):
    x = polygon[1] - polygon[0]
    x = x - (x @ normal) * normal
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(normal, x), normal], axis=1)


class _CubeFaceOwner:
    """Ownership of faces by the largest dot product with the face normals."""

    def _owns(self, xyz):
        world = xyz @ self.frame.T
        return np.argmax(world @ self.all_normals.T, axis=1) == self.index


class GnomonicFace(_CubeFaceOwner, Component):
    """Gnomonic chart of one face of a circumscribing polyhedron.

    Parameters
    ----------
    frame : (3, 3) array-like
        Columns: face's u axis, v axis, outward normal.
    region : Region
        The face in tangent-plane coordinates (``Rect`` for squares,
        ``Triangles`` otherwise).
    all_normals : (n_faces, 3) array
        Normals of every face (for :meth:`owns`).
    index : int
        This face's row in ``all_normals``.
    name : str
    """

    def __init__(self, frame, region, all_normals, index, name):
        self.all_normals = np.asarray(all_normals, dtype=np.float64)
        self.index = int(index)
        super().__init__(name, region, frame, 1.0)

    @staticmethod
    def _chart(u, v):
        w = np.sqrt(1 + u * u + v * v)
        n = np.stack([u, v, np.ones_like(u)], axis=1) / w[:, None]
        jac = np.zeros((len(u), 3, 2))
        jac[:, 0, 0] = 1.0
        jac[:, 1, 1] = 1.0
        jac -= n[:, :, None] * n[:, None, :2]
        return n, jac / w[:, None, None]

    def _forward(self, uv, branch):
        return self._chart(uv[:, 0], uv[:, 1])[0]

    def _jacobian(self, uv, branch):
        return self._chart(uv[:, 0], uv[:, 1])[1]

    def _inverse(self, xyz):
        return xyz[:, :2] / xyz[:, 2:3]


class EquiAngularFace(GnomonicFace):
    """Equi-angular cube face: ``(a, b) ↦`` gnomonic ``(tan(πa/4), tan(πb/4))``, ``a, b ∈ [−1, 1]``."""

    def __init__(self, frame, all_normals, index, name):
        super().__init__(frame, Rect(-1.0, 1.0, -1.0, 1.0), all_normals, index, name)
        self.gamma_max = None

    def _forward(self, uv, branch):
        t = np.tan(np.pi / 4 * uv)
        return self._chart(t[:, 0], t[:, 1])[0]

    def _jacobian(self, uv, branch):
        q = np.pi / 4 * uv
        t = np.tan(q)
        _, jac = self._chart(t[:, 0], t[:, 1])
        return jac * (np.pi / 4 / np.cos(q) ** 2)[:, None, :]

    def _inverse(self, xyz):
        return 4 / np.pi * np.arctan2(xyz[:, :2], xyz[:, 2:3])


def _faces(solid):
    normals, polys = solid_faces(solid)
    out = []
    for i, (n, poly) in enumerate(zip(normals, polys)):
        frame = _face_frame(n, poly)
        local = poly @ frame[:, :2]
        out.append((i, n, frame, local))
    return normals, out


def gnomonic_set(solid, layout=None):
    """The gnomonic map set of a platonic solid.

    Squares (cube) are packed in a row (6:1); triangles in strips of
    alternating triangles; pentagons as fans of five triangles in strips.

    Parameters
    ----------
    solid : {"tetrahedron", "cube", "octahedron", "dodecahedron", "icosahedron"}
    layout : {"row", "strip"}, optional
        Default ``"row"`` for the cube, ``"strip"`` otherwise.

    Examples
    --------
    >>> m = gnomonic_set("icosahedron")
    >>> len(m.components), len(m.placements), round(m.aspect, 3)
    (20, 20, 3.175)
    """
    normals, faces = _faces(solid)
    comps, pieces = [], []
    for i, _, frame, local in faces:
        if len(local) == 4:
            lo, hi = local.min(axis=0), local.max(axis=0)
            region = Rect(lo[0], hi[0], lo[1], hi[1])
            pieces.append((i, region))
        else:
            if len(local) == 3:
                tris = [local]
            else:
                tris = [[a, b, np.zeros(2)] for a, b in zip(local, np.roll(local, -1, axis=0))]
            region = Triangles(tris)
            pieces.extend((i, Triangles([t])) for t in tris)
        comps.append(GnomonicFace(frame, region, normals, i, f"face{i}"))
    if layout is None:
        layout = "row" if solid == "cube" else "strip"
    name = "cube" if solid == "cube" else f"gnomonic-{solid}"
    title = "Cube (gnomonic hexahedron)" if solid == "cube" else f"Gnomonic {solid}"
    return SphereMap(
        name, title, comps, pieces=pieces, layout=layout, params={"solid": solid},
        notes="one gnomonic chart per face of the solid of inradius 1",
    )  # fmt: skip


def cube_map():
    """The cube map (six gnomonic faces, 6:1).

    Examples
    --------
    >>> cube_map().aspect
    6.0
    """
    return gnomonic_set("cube")


def equiangular_cube_map():
    """The equi-angular cube map (six faces ``tan(πa/4)``-reparameterized, 6:1).

    Examples
    --------
    >>> m = equiangular_cube_map()
    >>> m.aspect, m.components[0].gamma_max is None
    (6.0, True)
    """
    normals, faces = _faces("cube")
    comps = [EquiAngularFace(frame, normals, i, f"face{i}") for i, n, frame, local in faces]
    return SphereMap(
        "eac", "Equi-angular cube", comps,
        notes="cube faces with (u, v) = (tan(pi a/4), tan(pi b/4))",
    )  # fmt: skip
