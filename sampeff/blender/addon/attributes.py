"""What sampeff found, written onto the Blender mesh: face attributes, colours, selections.

Per-face (polygon) attributes, each polygon showing its worst triangle:
``sampeff_gamma`` (Γ, world units per texel), ``sampeff_density`` (1/Γ, texels
per world unit), ``sampeff_isotropy`` (λ2/λ1), ``sampeff_foldover`` (bool),
``sampeff_chart`` (int).  The heatmap is the corner colour attribute
``sampeff_heatmap`` (linear float colours; Solid view shows it with
Viewport Shading → Color → Attribute).  All writes go through
``foreach_set`` on whole arrays, in Object mode.
"""

from __future__ import annotations

import numpy as np

from .heatmap import linear_from_srgb

__all__ = [
    "COLOR_ATTRIBUTE",
    "FACE_ATTRIBUTES",
    "corner_polygons",
    "matches_mesh",
    "select_polygons",
    "write_colors",
    "write_face_attributes",
]

#: attribute name -> (Blender data type, field of PolygonValues)
FACE_ATTRIBUTES = {
    "sampeff_gamma": ("FLOAT", "gamma"),
    "sampeff_density": ("FLOAT", "density"),
    "sampeff_isotropy": ("FLOAT", "isotropy"),
    "sampeff_foldover": ("BOOLEAN", "foldover"),
    "sampeff_chart": ("INT", "chart"),
}
COLOR_ATTRIBUTE = "sampeff_heatmap"
_NUMPY_TYPES = {"FLOAT": np.float32, "BOOLEAN": bool, "INT": np.int32}


def matches_mesh(arrays, mesh) -> bool:
    """Whether ``arrays`` (read with or without modifiers) have ``mesh``'s polygons and corners."""
    return arrays.n_polygons == len(mesh.polygons) and len(arrays.loop_uv) == len(mesh.loops)


def _attribute(collection, name, data_type, domain):
    attr = collection.get(name)
    if attr is not None and (attr.data_type != data_type or attr.domain != domain):
        collection.remove(attr)
        attr = None
    if attr is None:
        attr = collection.new(name, data_type, domain)
    return attr


def write_face_attributes(mesh, values):
    """Write the :data:`FACE_ATTRIBUTES` of ``values`` (:class:`~.heatmap.PolygonValues`)."""
    for name, (data_type, field) in FACE_ATTRIBUTES.items():
        data = np.ascontiguousarray(getattr(values, field), dtype=_NUMPY_TYPES[data_type])
        # look the attribute up again each time: adding one may move the others
        _attribute(mesh.attributes, name, data_type, "FACE").data.foreach_set("value", data)


def corner_polygons(arrays):
    """(n_loops,) polygon of every corner, from the triangles' corners."""
    out = np.zeros(len(arrays.loop_uv), dtype=np.int64)
    out[arrays.tri_loops.ravel()] = np.repeat(arrays.tri_polygon, 3)
    return out


def write_colors(mesh, rgb, corner_polygon):
    """Write per-polygon sRGB colours ``rgb`` as the active corner colour attribute."""
    attr = _attribute(mesh.color_attributes, COLOR_ATTRIBUTE, "FLOAT_COLOR", "CORNER")
    rgba = np.ones((len(corner_polygon), 4), dtype=np.float32)
    rgba[:, :3] = linear_from_srgb(rgb)[corner_polygon]
    attr.data.foreach_set("color", rgba.ravel())
    mesh.color_attributes.active_color = attr


def _read(collection, name, count, dtype):
    out = np.empty(count, dtype=dtype)
    collection.foreach_get(name, out)
    return out


def _boolean(mesh, name, domain, count):
    """A boolean attribute of the given domain and size, or None (absent, or not that)."""
    attr = mesh.attributes.get(name)
    if attr is None or (attr.data_type, attr.domain) != ("BOOLEAN", domain):
        return None
    return attr if len(attr.data) == count else None


def _corner_indices(mesh, attribute, field, count):
    """A corner attribute through its contiguous data, else through the loops (slower)."""
    attr = mesh.attributes.get(attribute)
    if attr is not None and (attr.data_type, attr.domain) == ("INT", "CORNER"):
        return _read(attr.data, "value", count, np.int32)
    return _read(mesh.loops, field, count, np.int32)


def _repair_edge_selection(mesh):
    """Blender 5.0.1 gives meshes made by ``from_pydata`` a ``.select_edge`` layer of the
    wrong type (two ints an edge): ``edges.foreach_set("select")`` then writes out of bounds
    and crashes, and the edit mode reads it as selected edges.  That layer holds nothing but
    the edge selection, which is set next: remove it, and Blender makes a proper one."""
    attr = mesh.attributes.get(".select_edge")
    if attr is not None and _boolean(mesh, ".select_edge", "EDGE", len(mesh.edges)) is None:
        mesh.attributes.remove(attr)


def select_polygons(mesh, mask):
    """Select exactly the polygons of ``mask`` (their edges, vertices and UV corners too)."""
    mask = np.ascontiguousarray(mask, dtype=bool)
    n_loops = len(mesh.loops)
    loop_total = _read(mesh.polygons, "loop_total", len(mesh.polygons), np.int32)
    loop_mask = np.repeat(mask, loop_total)
    corner_vert = _corner_indices(mesh, ".corner_vert", "vertex_index", n_loops)
    corner_edge = _corner_indices(mesh, ".corner_edge", "edge_index", n_loops)
    vert_mask = np.zeros(len(mesh.vertices), dtype=bool)
    vert_mask[corner_vert[loop_mask]] = True
    edge_mask = np.zeros(len(mesh.edges), dtype=bool)
    edge_mask[corner_edge[loop_mask]] = True
    _repair_edge_selection(mesh)
    mesh.polygons.foreach_set("select", mask)
    mesh.edges.foreach_set("select", edge_mask)
    mesh.vertices.foreach_set("select", vert_mask)
    uv_layer = mesh.uv_layers.active
    if uv_layer is not None and hasattr(uv_layer, "vertex_selection"):  # Blender 4.x
        for name in ("vertex_selection", "edge_selection"):  # the UV editor's own selection
            layer = getattr(uv_layer, name)
            if len(layer) == n_loops:
                layer.foreach_set("value", loop_mask)
        return
    # Blender 5.x keeps the UV editor's selection in mesh attributes, once Edit mode made
    # them; where they are missing, only the faces are selected
    for name, domain, values in ((".uv_select_vert", "CORNER", loop_mask),
                                 (".uv_select_edge", "CORNER", loop_mask),
                                 (".uv_select_face", "FACE", mask)):  # fmt: skip
        attr = _boolean(mesh, name, domain, len(values))
        if attr is not None:
            attr.data.foreach_set("value", values)
