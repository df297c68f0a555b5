"""A Blender mesh as sampeff's arrays: triangles, per-corner UVs, texture domains.

Everything is read with ``foreach_get`` into numpy arrays (the attribute
arrays where Blender has them, which copy memory in one go); nothing loops
over faces in Python.

- Triangles are Blender's own (``loop_triangles``, as it renders and bakes
  the mesh), in polygon order.  Triangles and quads are split as an OBJ
  export fan-triangulates them, so ``sampeff score`` of the exported file
  sees the same triangles; n-gons and the few quads Blender splits along the
  other diagonal are counted in a note.
- UVs stay per corner (UV indices apart from vertex indices), so seams stay
  seams; :func:`sampeff_arrays` welds equal UVs as Blender's OBJ exporter
  writes its ``vt`` lines (one per distinct value, in corner order).
- Coordinates are in world space (the object's transform applied): texel
  densities are per world unit, as the scene measures.
- Textures: each material's image (the one feeding the Principled BSDF's Base
  Color, else the node tree's active or first image node), grouped as
  sampeff's OBJ loader groups an exported file's materials: one texture per
  image (named after the material, or after the image when several materials
  share it), one per material without an image, and ``default`` for faces
  without a material; in material-slot order.  (An OBJ export also groups the
  faces by material; here they keep Blender's order, so that face numbers are
  Blender's.)
"""

from __future__ import annotations

import contextlib
import os
from typing import NamedTuple

import numpy as np

__all__ = [
    "MeshArrays",
    "MeshDataError",
    "TextureInfo",
    "evaluated_mesh",
    "material_image",
    "mesh_arrays",
    "polygon_starts",
    "sampeff_arrays",
]


class MeshDataError(ValueError):
    """The object cannot be scored (no faces, no UV map): the message says why."""


class TextureInfo(NamedTuple):
    """One texture domain of the mesh, as :class:`sampeff.Texture` takes it."""

    name: str
    #: absolute path of the image file, or None (no image, or one packed / generated)
    image: str | None
    #: (W, H) texels, or None when the image has no pixels (a missing file)
    size: tuple[int, int] | None
    materials: tuple[str, ...]
    #: the image's Blender name, or None
    image_name: str | None = None
    #: a UDIM (tiled) image
    tiled: bool = False


class MeshArrays(NamedTuple):
    """What sampeff needs of one mesh, plus how triangles and corners map back to it."""

    #: (n_vertices, 3) float64 world-space positions
    vertices: np.ndarray
    #: (n_triangles, 3) int64 vertex indices
    faces: np.ndarray
    #: (n_loops, 2) float32 UVs of the UV map, per corner (Blender's loops)
    loop_uv: np.ndarray
    #: (n_triangles, 3) int64 loops (corners) of each triangle
    tri_loops: np.ndarray
    #: (n_triangles,) int64 polygon of each triangle (ascending)
    tri_polygon: np.ndarray
    #: (n_polygons,) int64 first triangle of each polygon
    polygon_start: np.ndarray
    #: (n_triangles,) int32 texture domain of each triangle
    face_texture: np.ndarray
    textures: tuple[TextureInfo, ...]
    n_polygons: int
    uv_map: str
    #: polygons of more than 3 corners
    n_ngons: int
    #: polygons Blender triangulates otherwise than a fan from their first corner
    n_unlike_fan: int
    notes: tuple[str, ...]


def _read(collection, name, count, dtype):
    out = np.empty(count, dtype=dtype)
    collection.foreach_get(name, out)
    return out


#: the data type and domain each attribute read here must have
_ATTRIBUTE_KINDS = {
    "position": ("FLOAT_VECTOR", "POINT"), ".corner_vert": ("INT", "CORNER"),
    "material_index": ("INT", "FACE"),
}  # fmt: skip


def _attribute(mesh, name, field, n, width, dtype, kind=None):
    """The values of an attribute of ``n`` elements of ``width`` numbers through its
    contiguous data (fast), or None when it is absent, or not of the expected ``kind``
    (data type, domain) and size: the callers then read the slower way."""
    attr = mesh.attributes.get(name)
    kind = kind or _ATTRIBUTE_KINDS[name]
    if attr is None or (attr.data_type, attr.domain) != kind or len(attr.data) != n:
        return None
    return _read(attr.data, field, n * width, dtype)


@contextlib.contextmanager
def evaluated_mesh(obj, depsgraph, *, apply_modifiers):
    """``(object, mesh)`` to read: the evaluated ones (modifiers applied) or the originals.

    The evaluated mesh is a temporary copy, freed on exit.
    """
    if not apply_modifiers:
        yield obj, obj.data
        return
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh(preserve_all_data_layers=True, depsgraph=depsgraph)
    try:
        yield evaluated, mesh
    finally:
        evaluated.to_mesh_clear()


def _upstream_image(socket, depth=8):
    """The first image node feeding ``socket`` (through up to ``depth`` nodes)."""
    frontier = [socket]
    for _ in range(depth):
        nodes = [link.from_node for s in frontier for link in s.links]
        for node in nodes:
            if node.type == "TEX_IMAGE" and node.image is not None:
                return node.image
        frontier = [s for node in nodes for s in node.inputs if s.is_linked]
        if not frontier:
            return None
    return None


def material_image(material):
    """The image a material's colour comes from, or None.

    The image feeding a Principled BSDF's Base Color (what an OBJ export
    writes as ``map_Kd``), else the node tree's active image node, else its
    first image node with an image.
    """
    tree = getattr(material, "node_tree", None) if material is not None else None
    if tree is None:
        return None
    for node in tree.nodes:
        if node.type == "BSDF_PRINCIPLED":
            socket = node.inputs.get("Base Color")
            image = _upstream_image(socket) if socket is not None else None
            if image is not None:
                return image
    active = tree.nodes.active
    if active is not None and active.type == "TEX_IMAGE" and active.image is not None:
        return active.image
    for node in tree.nodes:
        if node.type == "TEX_IMAGE" and node.image is not None:
            return node.image
    return None


def _image_info(image):
    """``(path or None, size or None, label, note or None)`` of a Blender image."""
    import bpy

    path = None
    if image.filepath and image.packed_file is None and image.source in ("FILE", "TILED"):
        path = os.path.normpath(bpy.path.abspath(image.filepath, library=image.library))
    label = os.path.basename(image.filepath) if image.filepath else image.name
    width, height = (int(x) for x in image.size)
    if width > 0 and height > 0:
        return path, (width, height), label, None
    return (
        path,
        None,
        label,
        f"texture image {label!r} has no pixels (missing file?): texture size unknown",
    )


def _textures(obj, slot_of_tri):
    """``(face_texture, textures, notes)`` from the materials of the triangles' slots."""
    slots = [s.material for s in obj.material_slots]
    if not slots:
        return (np.zeros(len(slot_of_tri), dtype=np.int32),
                (TextureInfo("default", None, None, ()),), ())  # fmt: skip
    slot_of_tri = np.clip(slot_of_tri, 0, len(slots) - 1)  # as Blender draws: the last slot
    used = np.unique(slot_of_tri)  # in slot order, as an OBJ export lists its materials
    groups: dict[tuple, list[int]] = {}
    images = {}
    for slot in used.tolist():
        material = slots[slot]
        if material is None:
            key = ("default",)
        else:
            image = material_image(material)
            key = ("material", material.name) if image is None else ("image", image.name)
            if image is not None:
                images[key] = image
        groups.setdefault(key, []).append(slot)
    texture_of_slot = np.zeros(len(slots), dtype=np.int32)
    textures, notes = [], []
    for t, (key, members) in enumerate(groups.items()):
        texture_of_slot[members] = t
        names = tuple(dict.fromkeys(slots[s].name for s in members if slots[s] is not None))
        if key[0] == "default":
            textures.append(TextureInfo("default", None, None, ()))
        elif key[0] == "material":
            textures.append(TextureInfo(names[0], None, None, names))
        else:
            image = images[key]
            path, size, label, note = _image_info(image)
            if note:
                notes.append(note)
            name = label if len(names) > 1 else names[0]
            textures.append(TextureInfo(name, path, size, names, image.name,
                                        image.source == "TILED"))  # fmt: skip
    return texture_of_slot[slot_of_tri], tuple(textures), tuple(notes)


def polygon_starts(tri_polygon, n_polygons):
    """Index of the first triangle of every polygon (triangles come in polygon order).

    Examples
    --------
    >>> polygon_starts(np.array([0, 0, 1, 2, 2, 2]), 3).tolist()
    [0, 2, 3]
    """
    n = len(tri_polygon)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    starts = np.flatnonzero(np.r_[True, tri_polygon[1:] != tri_polygon[:-1]])
    if len(starts) != n_polygons or tri_polygon[0] != 0 or (np.diff(tri_polygon) < 0).any():
        raise MeshDataError(
            f"the mesh's triangles cover {len(starts)} of its {n_polygons} polygons, or are "
            "out of polygon order"
        )
    return starts


def _unlike_fan(tri_loops, starts):
    """Polygons whose triangles differ from the fan ``(c0, ck, ck+1)`` of their first corner."""
    n_tri = len(tri_loops)
    count = np.diff(np.r_[starts, n_tri])
    first = np.minimum.reduceat(tri_loops.min(axis=1), starts)
    k = np.arange(n_tri) - np.repeat(starts, count)
    s = np.repeat(first, count)
    fan = np.stack([s, s + k + 1, s + k + 2], axis=1)
    differs = (tri_loops != fan).any(axis=1)
    return int(np.count_nonzero(np.logical_or.reduceat(differs, starts)))


def mesh_arrays(obj, mesh, *, name=None) -> MeshArrays:
    """Read ``mesh`` (the data of ``obj``, or its evaluated copy) into :class:`MeshArrays`.

    Parameters
    ----------
    obj : bpy.types.Object
        Gives the world transform and the material slots.
    mesh : bpy.types.Mesh
    name : str, optional
        Name used in messages (default: the object's).

    Raises
    ------
    MeshDataError
        No faces, or no UV map.
    """
    name = name or obj.name
    n_polygons = len(mesh.polygons)
    if n_polygons == 0:
        raise MeshDataError(f"{name}: the mesh has no faces: nothing to score")
    uv_layer = mesh.uv_layers.active
    if uv_layer is None:
        raise MeshDataError(
            f"{name}: no UV map; sampeff needs a UV layout to score (unwrap the mesh first: "
            "UV > Unwrap)"
        )
    n_vertices, n_loops = len(mesh.vertices), len(mesh.loops)
    if hasattr(mesh, "calc_loop_triangles"):  # Blender 4.x; later ones keep them current
        mesh.calc_loop_triangles()
    n_tri = len(mesh.loop_triangles)

    co = _attribute(mesh, "position", "vector", n_vertices, 3, np.float32)
    if co is None:
        co = _read(mesh.vertices, "co", 3 * n_vertices, np.float32)
    corner_vert = _attribute(mesh, ".corner_vert", "value", n_loops, 1, np.int32)
    if corner_vert is None:
        corner_vert = _read(mesh.loops, "vertex_index", n_loops, np.int32)
    loop_uv = _attribute(mesh, uv_layer.name, "vector", n_loops, 2, np.float32,
                         ("FLOAT2", "CORNER"))  # fmt: skip
    if loop_uv is None:
        loop_uv = _read(uv_layer.data, "uv", 2 * n_loops, np.float32)
    tri_loops = _read(mesh.loop_triangles, "loops", 3 * n_tri, np.int32)
    if hasattr(mesh, "loop_triangle_polygons"):
        tri_polygon = _read(mesh.loop_triangle_polygons, "value", n_tri, np.int32)
    else:
        tri_polygon = _read(mesh.loop_triangles, "polygon_index", n_tri, np.int32)
    material = _attribute(mesh, "material_index", "value", n_polygons, 1, np.int32)

    tri_loops = tri_loops.astype(np.int64).reshape(-1, 3)
    tri_polygon = tri_polygon.astype(np.int64)
    starts = polygon_starts(tri_polygon, n_polygons)
    vertices = co.reshape(-1, 3).astype(np.float64)
    matrix = np.array(obj.matrix_world, dtype=np.float64)
    if not np.array_equal(matrix, np.eye(4)):
        vertices = vertices @ matrix[:3, :3].T + matrix[:3, 3]
    faces = corner_vert.astype(np.int64)[tri_loops]
    slot = material[tri_polygon] if material is not None else np.zeros(n_tri, dtype=np.int32)
    face_texture, textures, notes = _textures(obj, slot)
    n_ngons = int(np.count_nonzero(np.diff(np.r_[starts, n_tri]) > 1))
    unlike = _unlike_fan(tri_loops, starts) if n_ngons else 0
    notes = list(notes)
    if n_ngons:
        notes.append(
            f"{n_ngons} polygon{'s' if n_ngons > 1 else ''} triangulated into "
            f"{n_tri - (n_polygons - n_ngons)} triangles as Blender draws them"
            + (f" ({unlike} not as a fan from their first corner, as an OBJ export's reader "
               "would)" if unlike else "")
        )  # fmt: skip
    return MeshArrays(
        vertices=vertices, faces=faces, loop_uv=loop_uv.reshape(-1, 2), tri_loops=tri_loops,
        tri_polygon=tri_polygon, polygon_start=starts, face_texture=face_texture.astype(np.int32),
        textures=textures, n_polygons=n_polygons, uv_map=uv_layer.name, n_ngons=n_ngons,
        n_unlike_fan=unlike, notes=tuple(notes),
    )  # fmt: skip


def sampeff_arrays(arrays: MeshArrays, weld_by_value):
    """``(uv, uv_faces)`` for sampeff: one UV per distinct value, as an OBJ export's ``vt``.

    Parameters
    ----------
    arrays : MeshArrays
    weld_by_value : callable
        :func:`sampeff.charts.weld_by_value` (ids numbered by first occurrence).

    Returns
    -------
    uv : (n_uv, 2) float64 array
        Distinct UVs in the order of their first corner.
    uv_faces : (n_triangles, 3) int64 array
    """
    loop_uv = arrays.loop_uv.astype(np.float64)
    ids, n_uv = weld_by_value(loop_uv)
    uv = np.empty((n_uv, 2), dtype=np.float64)
    uv[ids[::-1]] = loop_uv[::-1]  # the first corner's value (equal up to the sign of 0)
    return uv, ids[arrays.tri_loops]
