"""xatlas's own segmentation behind sampeff's types: its chart options and its input scale.

xatlas's epsilons are absolute (faces below 1.2e-7 area are dropped,
vertices within 1.2e-7 are welded) and its segmentation is not
scale-invariant: xatlas runs on the mesh as given, the layout plain
``xatlas.parametrize`` makes (``normalize="auto"``), unless that would drop
faces of positive area; then, or always with ``normalize="true"``, on the
mesh centred and scaled to a mean face area of 1 (length and area options
with it), with a note (:func:`xatlas_input_scale`).  The charts are packed
by the packer every method shares (:mod:`sampeff.pack`).
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidOptionError
from ..geometry import face_areas
from ..pack import pack_options, world_scale

__all__ = [
    "CHART_OPTIONS",
    "NORMALIZE_CHOICES",
    "XATLAS_EPSILON",
    "chart_options",
    "xatlas_atlas",
    "xatlas_input_scale",
]


#: xatlas ``ChartOptions`` (sampeff name = python-xatlas attribute -> default)
CHART_OPTIONS = {
    "max_chart_area": 0.0,
    "max_boundary_length": 0.0,
    "normal_deviation_weight": 2.0,
    "roundness_weight": 0.01,
    "straightness_weight": 6.0,
    "normal_seam_weight": 4.0,
    "texture_seam_weight": 0.5,
    "max_cost": 2.0,
    "max_iterations": 1,
    "use_input_mesh_uvs": False,
    "fix_winding": False,
}


#: xatlas's absolute epsilon (FLT_EPSILON): faces of smaller area get no UVs, and vertices
#: closer than it are welded
XATLAS_EPSILON = float(np.finfo(np.float32).eps)

#: values of the ``normalize`` option: run xatlas on the mesh as given unless its epsilon
#: would drop faces (``auto``), always scaled to a mean face area of 1, or never
NORMALIZE_CHOICES = ("auto", "true", "false")


def _faces_below_epsilon(vertices, faces):
    """Faces of positive area (not flat to rounding) that xatlas's epsilon would drop: area
    or an edge at most :data:`XATLAS_EPSILON`, in the float32 coordinates xatlas gets."""
    from ..jacobian import DEGENERATE_RTOL

    v = np.asarray(vertices, dtype=np.float32).astype(np.float64)
    e1 = v[faces[:, 1]] - v[faces[:, 0]]
    e2 = v[faces[:, 2]] - v[faces[:, 0]]
    area = face_areas(v, faces)
    n1, n2 = np.linalg.norm(e1, axis=1), np.linalg.norm(e2, axis=1)
    real = 2.0 * area > DEGENERATE_RTOL * n1 * n2
    shortest = np.minimum(np.minimum(n1, n2), np.linalg.norm(e2 - e1, axis=1))
    return int((real & ((area <= XATLAS_EPSILON) | (shortest <= XATLAS_EPSILON))).sum())


def xatlas_input_scale(vertices, faces, normalize="auto"):
    """The factor xatlas's input is scaled by (1: the mesh as given) and a note, or None.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (n_faces, 3) int array
    normalize : {"auto", "true", "false"}
        ``false``: the mesh as given, what plain ``xatlas.parametrize`` gets.
        ``true``: centred and scaled to a mean face area of 1 (:func:`sampeff.pack.world_scale`).
        ``auto``: as given, unless xatlas's absolute epsilon (:data:`XATLAS_EPSILON`,
        in area and in edge length) would drop faces of positive area that the
        scaled mesh keeps: a mesh in small units (a 4 cm apple modelled in metres
        loses 167 of its 7012 faces to it).

    Returns
    -------
    scale : float
    note : str or None
        Says why, when the mesh was scaled.

    Examples
    --------
    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> xatlas_input_scale(v, np.array([[0, 1, 2]]))
    (1.0, None)
    >>> xatlas_input_scale(v * 1e-4, np.array([[0, 1, 2]]))[0]
    14142.13562373095
    """
    if normalize not in NORMALIZE_CHOICES:
        raise InvalidOptionError(
            f"normalize: expected one of {', '.join(NORMALIZE_CHOICES)}, got {normalize!r}"
        )
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    if normalize == "false":
        return 1.0, None
    g = world_scale(vertices, faces)
    how = f"xatlas ran on the mesh centred and scaled by {g:.4g} (mean face area 1)"
    if normalize == "true":
        return g, f"{how}: normalize=true"
    dropped = _faces_below_epsilon(vertices, faces)
    if dropped == 0 or g == 1.0:
        return 1.0, None
    kept = _faces_below_epsilon((vertices - vertices.mean(axis=0)) * g, faces)
    if kept >= dropped:
        return 1.0, None
    return g, (
        f"{how}: as given, {dropped} of its {len(faces)} faces are below xatlas's absolute "
        f"epsilon {XATLAS_EPSILON:.3g} (area or edge) and would get no UVs "
        "(normalize=auto; normalize=false runs it as given)"
    )


def chart_options(opts, scale):
    import xatlas

    co = xatlas.ChartOptions()
    for key in CHART_OPTIONS:
        value = opts[key]
        if key == "max_chart_area":
            value *= scale**2
        elif key == "max_boundary_length":
            value *= scale
        setattr(co, key, value)
    return co


def xatlas_atlas(vertices, faces, base, opts):
    """Run xatlas on the mesh, as given or scaled (:func:`xatlas_input_scale` with the
    ``normalize`` option); return the atlas, the corner map of its input and the note
    on its scale (None: the mesh as given)."""
    import xatlas

    g, note = xatlas_input_scale(vertices, faces, opts.get("normalize", "auto"))
    pos = vertices if g == 1.0 else (vertices - vertices.mean(axis=0)) * g
    atlas = xatlas.Atlas()
    xref_to_vertex = None
    if opts["use_input_mesh_uvs"]:
        if base is None:
            raise InvalidOptionError("xatlas: use_input_mesh_uvs needs a mesh with UVs (a UVMesh)")
        # xatlas takes one UV per vertex: split vertices at UV seams
        corner = faces.astype(np.int64) * np.int64(len(base.uv)) + base.uv_faces
        keys, inv = np.unique(corner.ravel(), return_inverse=True)
        split_faces = inv.reshape(-1, 3)
        xref_to_vertex = (keys // len(base.uv)).astype(np.int64)
        split_uv = base.uv[keys % len(base.uv)]
        atlas.add_mesh(
            np.ascontiguousarray(pos[xref_to_vertex], dtype=np.float32),
            np.ascontiguousarray(split_faces, dtype=np.uint32),
            uvs=np.ascontiguousarray(split_uv, dtype=np.float32),
        )
    else:
        atlas.add_mesh(
            np.ascontiguousarray(pos, dtype=np.float32),
            np.ascontiguousarray(faces, dtype=np.uint32),
        )
    atlas.generate(chart_options(opts, g), pack_options(opts, g))
    return atlas, xref_to_vertex, note
