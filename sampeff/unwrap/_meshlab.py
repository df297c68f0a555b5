"""MeshLab's whole-mesh parameterizations (Voronoi atlas, trivial per-triangle, isoparametrization).

The filters run on the mesh with its vertices welded (MeshLab sees split
vertices as separate components), their per-wedge UVs are mapped back to the
input's faces by position, and their charts go to the shared packer.  The
Voronoi atlas and the isoparametrization may split triangles along their
charts: such a result is kept only when it is the same surface (area and
positions checked), with the refined triangles and a note.

Measured on pymeshlab 2025.7: the Voronoi atlas seeds its random generator
once per process (a first call is reproducible, later ones differ) and hangs
on some tiny meshes; the isoparametrization is not deterministic (its
triangle count varies from run to run), fails on meshes with boundaries,
several components or non-manifold vertices, and crashes (SIGSEGV) on some
closed ones.
"""

from __future__ import annotations

import numpy as np

from ..errors import MethodFailedError
from ..geometry import face_areas, match_faces, welded
from ..pack import Layout

__all__ = ["same_surface", "whole_mesh_method"]


def same_surface(vertices, faces, new_vertices, new_faces, *, rtol=1e-6):
    """Why a refined mesh is not the same surface (None when it is)."""
    import igl

    a0 = float(face_areas(vertices, faces).sum())
    a1 = float(face_areas(new_vertices, new_faces).sum())
    if not abs(a1 - a0) <= rtol * max(a0, 1e-300) * 10:
        return f"surface area {a1:.9g} instead of {a0:.9g}"
    d2, _, _ = igl.point_mesh_squared_distance(
        np.ascontiguousarray(new_vertices), np.ascontiguousarray(vertices), faces
    )
    diag = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    far = float(np.sqrt(np.max(d2))) if len(d2) else 0.0
    if far > rtol * diag:
        return f"a vertex lies {far:.3g} off the surface"
    return None


def whole_mesh_method(steps, label, *, refines=False):
    """A MeshLab method on the whole mesh: run the filters, read the wedge UVs, repack.

    ``steps`` are ``(filter name, {filter parameter: sampeff option})``.  With
    ``refines`` the result may split triangles (same surface, more faces):
    the layout then comes with the refined geometry.
    """

    def run(vertices, faces, base, opts, tick):
        import pymeshlab

        from ..charts import uv_charts

        tick(0, 2)
        ms = pymeshlab.MeshSet()
        wv, wf = welded(vertices, faces)  # MeshLab sees split vertices as separate components
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=wv, face_matrix=wf.astype(np.int32)))
        for filter_name, params in steps:
            try:
                getattr(ms, filter_name)(**{k: opts[v] for k, v in params.items()})
            except pymeshlab.PyMeshLabException as err:
                raise MethodFailedError(f"{filter_name}: {' '.join(str(err).split())}") from None
        # filters that make a new layer leave it last
        ids = [i for i in range(ms.mesh_number() + 64) if ms.mesh_id_exists(i)]
        m = ms.mesh(ids[-1])
        if not m.has_wedge_tex_coord():
            raise MethodFailedError(f"{steps[-1][0]}: the result has no per-wedge UVs")
        uv = np.asarray(m.wedge_tex_coord_matrix(), dtype=np.float64)
        if not np.isfinite(uv).all():
            raise MethodFailedError(f"{steps[-1][0]}: non-finite UVs")
        new_v = np.asarray(m.vertex_matrix(), dtype=np.float64)
        new_f = np.asarray(m.face_matrix(), dtype=np.int64)
        geometry = None
        try:
            corner = match_faces(vertices, faces, new_v, new_f)
        except MethodFailedError as err:
            differs = f"{steps[-1][0]}: the result differs from the mesh: {err}"
            if not refines:
                raise MethodFailedError(differs) from None
            why = same_surface(vertices, faces, new_v, new_f)
            if why is not None:
                raise MethodFailedError(f"{differs}; not a refinement: {why}") from None
            corner = np.arange(3 * len(new_f)).reshape(-1, 3)
            geometry = (new_v, new_f)
        gv, gf = geometry if geometry is not None else (vertices, faces)
        ch = uv_charts(gv, gf, uv, corner)
        tick(1, 2)
        notes = [f"{label} on the whole mesh: {ch.n_charts} charts (its own packing discarded)"]
        if geometry is not None:
            notes.append(
                f"{label} split triangles along its charts' borders: {len(gf)} triangles instead "
                f"of {len(faces)}, same surface (area and positions checked)"
            )
        return Layout(uv, corner, ch.labels, tuple(notes), geometry), tuple(notes), 0

    return run
