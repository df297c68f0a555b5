"""The sampeff panel, in the sidebar (N) of the 3D viewport and of the UV editor.

It says which sampeff is used (library or command), holds the settings and
the buttons, and lists the last scores of the active object as its stored
document has them (``sampeff_scores``), with the names ``sampeff score``
uses, the texture sizes a target density needs, and the heatmap's legend.
"""

from __future__ import annotations

import json

import bpy

from . import library
from .figures import format_number, panel_rows, texture_rows
from .operators import SCORES_PROPERTY, optimize_available
from .properties import settings

__all__ = ["document", "draw_panel", "register", "unregister"]

#: parsed documents by object, keyed by the stored text's hash: drawing must stay cheap
_parsed: dict[int, tuple[int, dict]] = {}


def document(obj):
    """The object's stored score document (parsed once per change), or None."""
    text = obj.get(SCORES_PROPERTY) if obj is not None else None
    if not isinstance(text, str):
        return None
    key = hash(text)
    cached = _parsed.get(obj.session_uid)
    if cached is None or cached[0] != key:
        try:
            cached = (key, json.loads(text))
        except ValueError:
            return None
        _parsed[obj.session_uid] = cached
    return cached[1]


def _draw_results(layout, obj, doc):
    result = doc["results"][0]
    info = doc.get("blender", {})
    uv_layer = obj.data.uv_layers.active
    if uv_layer is None or info.get("uv_map") != uv_layer.name:
        layout.label(text=f"Scores of UV map {info.get('uv_map')!r}", icon="INFO")
    col = layout.column(align=True)
    for name, text in panel_rows(result):
        row = col.split(factor=0.55)
        row.label(text=name)
        row.label(text=text)
    row = col.split(factor=0.55)
    row.label(text="surface_area (scored)")
    row.label(text=format_number(result.get("surface_area")))
    if result.get("n_degenerate_uv"):
        col.label(text=f"{result['n_degenerate_uv']} zero-UV-area faces left out", icon="ERROR")
    density = info.get("density")
    for name, size, worst, p99 in texture_rows(result):
        box = layout.box()
        box.label(text=f"{name}: {size}", icon="TEXTURE")
        if density:
            for label, text in ((f"required_size ({format_number(density)}/unit)", worst),
                                ("required_size_p99", p99)):  # fmt: skip
                row = box.split(factor=0.55)
                row.label(text=label)
                row.label(text=text)
    layout.label(text=info.get("sampeff_detail", ""), icon="INFO")


def _draw_legend(layout, obj):
    if not len(obj.sampeff_legend):
        return
    box = layout.box()
    box.label(text=obj.sampeff_legend_title, icon="COLOR")
    col = box.column(align=True)
    for row_data in obj.sampeff_legend:
        row = col.split(factor=0.25)
        row.prop(row_data, "color", text="")
        row.label(text=row_data.text)


def draw_panel(layout, context):
    """Draw the panel's contents (shared by the 3D viewport and the UV editor)."""
    found = library.backend(library.preferences(context))
    box = layout.box()
    box.label(text=found.detail, icon="CHECKMARK" if found.kind != "missing" else "ERROR")
    if found.kind != "library":
        box.operator("sampeff.install", icon="IMPORT")
    obj = context.active_object
    if obj is None or obj.type != "MESH":
        layout.label(text="Select a mesh object")
        return
    s = settings(context)
    uv_layer = obj.data.uv_layers.active
    layout.label(text=f"{obj.name}: UV map {uv_layer.name if uv_layer else '(none)'}",
                 icon="UV")  # fmt: skip
    col = layout.column()
    col.prop(s, "apply_modifiers")
    col.row().prop(s, "texture_size_from", expand=True)
    if s.texture_size_from == "CUSTOM":
        row = col.row(align=True)
        row.prop(s, "texture_width")
        row.prop(s, "texture_height")
    col.prop(s, "density")
    col.prop(s, "pow2")
    layout.operator("sampeff.score", icon="PLAY")
    row = layout.row(align=True)
    row.prop(s, "heatmap_metric", text="")
    row.operator("sampeff.heatmap", icon="COLOR").metric = s.heatmap_metric
    row = layout.row(align=True)
    row.prop(s, "worst", text="")
    if s.worst == "COUNT":
        row.prop(s, "worst_count", text="")
    op = row.operator("sampeff.select_worst", icon="RESTRICT_SELECT_OFF", text="Select")
    op.mode, op.count = s.worst, s.worst_count
    box = layout.box()
    row = box.row(align=True)
    row.prop(s, "objective", text="")
    row.prop(s, "keep_shape")
    op = box.operator("sampeff.optimize", icon="MOD_UVPROJECT")
    op.objective, op.keep_shape = s.objective, s.keep_shape
    ok, why = optimize_available(context)
    if not ok:
        box.label(text=why, icon="INFO")
    doc = document(obj)
    if doc is None:
        layout.label(text="Not scored yet")
    else:
        _draw_results(layout, obj, doc)
    _draw_legend(layout, obj)


class SAMPEFF_PT_view3d(bpy.types.Panel):
    bl_idname = "SAMPEFF_PT_view3d"
    bl_label = "sampeff"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "sampeff"

    def draw(self, context):
        draw_panel(self.layout, context)


class SAMPEFF_PT_uv(bpy.types.Panel):
    bl_idname = "SAMPEFF_PT_uv"
    bl_label = "sampeff"
    bl_space_type = "IMAGE_EDITOR"
    bl_region_type = "UI"
    bl_category = "sampeff"

    def draw(self, context):
        draw_panel(self.layout, context)


_CLASSES = (SAMPEFF_PT_view3d, SAMPEFF_PT_uv)


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
