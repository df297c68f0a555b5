"""The add-on's operators: score, heatmap, select the worst faces, optimise chart scales.

Each one works on the active mesh object and its active UV map, in Object or
Edit mode (Edit mode is left for the duration, so that Blender's mesh data is
current, and entered again after), reports bad input in one line (no
traceback), shows Blender's progress indicator and can be undone.
"""

import contextlib
import json
import os
import re
import time

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, IntProperty

from . import attributes, figures, heatmap, library
from .meshdata import MeshDataError
from .properties import OBJECTIVES, settings
from .scoring import ScoringError, read_arrays, score_arrays

__all__ = [
    "SAMPEFF_OT_heatmap",
    "SAMPEFF_OT_optimize",
    "SAMPEFF_OT_score",
    "SAMPEFF_OT_select_worst",
    "optimize_available",
    "register",
    "unregister",
]

#: the custom property holding the document of ``sampeff score --json``
SCORES_PROPERTY = "sampeff_scores"
#: the custom property holding ``OptimizeInfo.to_dict()`` of the last optimisation
OPTIMIZE_PROPERTY = "sampeff_optimize"


def _mesh_object(cls, context):
    obj = context.active_object
    if obj is None or obj.type != "MESH":
        cls.poll_message_set("needs an active mesh object")
        return None
    return obj


class _ModeAfter:
    """What :func:`_object_mode` returns to: the mode it found, or Edit mode once
    ``edit()`` is called (a selection to show)."""

    def __init__(self, was_edit):
        self.edit_mode = was_edit

    def edit(self):
        self.edit_mode = True


@contextlib.contextmanager
def _object_mode(obj):
    """Object mode for the block (Blender's mesh data is stale in Edit mode), then the mode
    it was in, or Edit mode when the block asked for it."""
    after = _ModeAfter(obj.mode == "EDIT")
    if after.edit_mode:
        bpy.ops.object.mode_set(mode="OBJECT")
    try:
        yield after
    finally:
        if after.edit_mode:
            bpy.ops.object.mode_set(mode="EDIT")


_NEEDS_FACES = (
    "{}: the modifiers change the faces, and the {} needs the mesh's own: untick Apply Modifiers"
)


class _Scored:
    """Score the active object, store the document and write the face attributes."""

    def score(self, context, obj):
        """``(ScoreResult, PolygonValues, attributes written)``, or None after a report."""
        wm = context.window_manager
        options = settings(context).as_settings()
        wm.progress_begin(0, 100)
        t0 = time.perf_counter()
        try:
            found = library.backend(library.preferences(context))
            arrays = read_arrays(context, obj, apply_modifiers=options.apply_modifiers)
            t_read = time.perf_counter() - t0
            wm.progress_update(10)

            def progress(done, total):
                wm.progress_update(10 + int(80 * done / max(total, 1)))

            result = score_arrays(obj, arrays, options, found, progress=progress)
        except (MeshDataError, ScoringError) as err:
            self.report({"ERROR"}, str(err))
            return None
        finally:
            wm.progress_end()
        t1 = time.perf_counter()
        values = heatmap.polygon_values(result.face_arrays, arrays.tri_polygon,
                                        arrays.polygon_start, result.mirrored_chart)  # fmt: skip
        written = attributes.matches_mesh(arrays, obj.data)
        if written:
            attributes.write_face_attributes(obj.data, values)
        else:
            self.report(
                {"WARNING"},
                f"{obj.name}: the modifiers change the faces, so the face attributes are not "
                "written (untick Apply Modifiers for them)",
            )
        t_write = time.perf_counter() - t1
        result.document["blender"]["timings"] = {"read": t_read, "score": t1 - t0 - t_read,
                                                 "write": t_write}  # fmt: skip
        obj[SCORES_PROPERTY] = json.dumps(result.document, allow_nan=False)
        return result, values, written


class SAMPEFF_OT_score(_Scored, bpy.types.Operator):
    bl_idname = "sampeff.score"
    bl_label = "Score"
    bl_description = (
        "Score the active object's active UV map with sampeff: stores the document of "
        "`sampeff score --json` as its custom property sampeff_scores and writes the face "
        "attributes sampeff_gamma, sampeff_density, sampeff_isotropy, sampeff_foldover"
    )
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 - Blender reads a set

    @classmethod
    def poll(cls, context):
        return _mesh_object(cls, context) is not None

    def execute(self, context):
        obj = context.active_object
        with _object_mode(obj):
            out = self.score(context, obj)
        if out is None:
            return {"CANCELLED"}
        result = out[0].document["results"][0]
        self.report({"INFO"}, f"{obj.name}: M_inf {figures.format_number(result['M_inf'])}, "
                    f"efficiency_inf {figures.format_number(result['efficiency_inf'])}, "
                    f"density_min {figures.format_number(result['density_min'])} "
                    f"({out[0].backend.kind})")  # fmt: skip
        return {"FINISHED"}


def _show_attribute_colors(context):
    """Solid view with attribute colours in every 3D view of the current screen."""
    screen = context.screen
    for area in screen.areas if screen is not None else ():
        for space in area.spaces:
            if space.type == "VIEW_3D":
                shading = space.shading
                items = shading.bl_rna.properties["color_type"].enum_items.keys()
                # "Attribute" in the menu: VERTEX in Blender 4.x
                shading.color_type = "ATTRIBUTE" if "ATTRIBUTE" in items else "VERTEX"


class SAMPEFF_OT_heatmap(_Scored, bpy.types.Operator):
    bl_idname = "sampeff.heatmap"
    bl_label = "Heatmap"
    bl_description = (
        "Score, then colour the faces by texel density (or isotropy, or fold-overs) in the "
        "colour attribute sampeff_heatmap, shown in Solid view with attribute colours; the "
        "legend is in the sampeff panel"
    )
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 - Blender reads a set

    metric: EnumProperty(
        name="Show",
        items=[(m, m.capitalize(), heatmap.LABELS[m]) for m in heatmap.METRICS],
        default="density",
    )

    @classmethod
    def poll(cls, context):
        return _mesh_object(cls, context) is not None

    def execute(self, context):
        try:
            from ._colormaps import COLORMAPS
        except ImportError:
            self.report({"ERROR"}, "the add-on has no colour maps: build it with "
                        "`sampeff blender-addon -o sampeff_blender.zip`")  # fmt: skip
            return {"CANCELLED"}
        obj = context.active_object
        with _object_mode(obj):
            out = self.score(context, obj)
            if out is None:
                return {"CANCELLED"}
            result, values, written = out
            if not written:
                self.report({"ERROR"}, _NEEDS_FACES.format(obj.name, "heatmap"))
                return {"CANCELLED"}
            rgb, scale = heatmap.heatmap_colors(values, self.metric, COLORMAPS)
            attributes.write_colors(obj.data, rgb, attributes.corner_polygons(result.arrays))
        obj.sampeff_legend.clear()
        for color, text in heatmap.legend(self.metric, scale, COLORMAPS):
            row = obj.sampeff_legend.add()
            row.color, row.text = color, text
        obj.sampeff_legend_title = heatmap.LABELS[self.metric]
        _show_attribute_colors(context)
        self.report({"INFO"}, f"{obj.name}: {heatmap.LABELS[self.metric]} in the colour "
                    f"attribute {attributes.COLOR_ATTRIBUTE}")  # fmt: skip
        return {"FINISHED"}


class SAMPEFF_OT_select_worst(_Scored, bpy.types.Operator):
    bl_idname = "sampeff.select_worst"
    bl_label = "Select Worst Faces"
    bl_description = (
        "Score, then select the faces of least texel density (in Edit mode, in the 3D view "
        "and the UV editor): those below density_p01, or a given number"
    )
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 - Blender reads a set

    mode: EnumProperty(
        name="Worst Faces",
        items=(
            ("P01", "Below density_p01", "The worst 1% of the surface"),
            ("COUNT", "Count", "The given number of faces of largest Γ"),
        ),
        default="P01",
    )
    count: IntProperty(name="Count", default=10, min=1)

    @classmethod
    def poll(cls, context):
        return _mesh_object(cls, context) is not None

    def execute(self, context):
        obj = context.active_object
        with _object_mode(obj) as mode:
            out = self.score(context, obj)
            if out is None:
                return {"CANCELLED"}
            result, values, written = out
            if not written:
                self.report({"ERROR"}, _NEEDS_FACES.format(obj.name, "selection"))
                return {"CANCELLED"}
            doc = result.document["results"][0]
            if self.mode == "COUNT":
                order = np.argsort(-values.gamma, kind="stable")  # ties: the lower index
                mask = np.zeros(len(values.gamma), dtype=bool)
                mask[order[: self.count]] = True
                what = f"the {int(mask.sum())} faces of largest Γ"
            else:
                p01 = doc.get("density_p01")
                p01 = float(p01) if p01 is not None else float("nan")
                mask = values.density < p01
                what = f"{int(mask.sum())} faces below density_p01 {figures.format_number(p01)}"
            attributes.select_polygons(obj.data, mask)
            mode.edit()
        context.tool_settings.mesh_select_mode = (False, False, True)
        share = float(values.area[mask].sum() / values.area.sum()) if values.area.sum() else 0.0
        self.report({"INFO"}, f"{obj.name}: selected {what} ({100 * share:.3g}% of the surface)")
        return {"FINISHED"}


def optimize_available(context):
    """``(True, "")`` when the library has ``sampeff.optimize``, else ``(False, why)``.

    Cheap: looks for the module's file, without importing sampeff.
    """
    found = library.backend(library.preferences(context))
    if found.kind != "library":
        return False, "needs sampeff.optimize in Blender's Python (install sampeff there)"
    if not any(os.path.exists(os.path.join(found.where, *p))
               for p in (("optimize", "__init__.py"), ("optimize.py",))):  # fmt: skip
        return False, (f"needs sampeff.optimize, which sampeff {found.version or ''} does not "
                       "have yet")  # fmt: skip
    return True, ""


class SAMPEFF_OT_optimize(bpy.types.Operator):
    bl_idname = "sampeff.optimize"
    bl_label = "Optimise Chart Scales"
    bl_description = (
        "Run sampeff.optimize on the active UV map (a per-chart affine map on the texel "
        "lattice, repacked) and write the result as a new UV map; the original is untouched"
    )
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 - Blender reads a set

    objective: EnumProperty(name="Objective", items=OBJECTIVES, default="p99")
    keep_shape: BoolProperty(name="Keep Shape", default=False,
                             description="Only rotate and scale the charts")  # fmt: skip

    @classmethod
    def poll(cls, context):
        if _mesh_object(cls, context) is None:
            return False
        ok, why = optimize_available(context)
        if not ok:
            cls.poll_message_set(why)
        return ok

    def execute(self, context):
        obj = context.active_object
        options = settings(context).as_settings()
        try:
            sampeff = library.import_library()
            from sampeff.charts import weld_by_value
        except ImportError as err:
            self.report({"ERROR"}, f"sampeff cannot be imported in Blender's Python: {err}")
            return {"CANCELLED"}
        optimize = getattr(sampeff, "optimize", None)
        if not callable(optimize):
            self.report({"ERROR"}, optimize_available(context)[1] or "needs sampeff.optimize")
            return {"CANCELLED"}
        from .meshdata import sampeff_arrays

        wm = context.window_manager
        with _object_mode(obj):
            wm.progress_begin(0, 100)
            try:
                # the original corners get the new UVs: read the mesh without its modifiers
                arrays = read_arrays(context, obj, apply_modifiers=False)
                uv, uv_faces = sampeff_arrays(arrays, weld_by_value)
                textures = tuple(sampeff.Texture(t.name, t.image, t.size, t.materials)
                                 for t in arrays.textures)  # fmt: skip
                mesh = sampeff.make_uvmesh(
                    arrays.vertices, arrays.faces, uv, uv_faces, arrays.face_texture, textures,
                    source=obj.name,
                )  # fmt: skip
                wm.progress_update(10)
                # one UV map comes back: the other atlas shape is not packed
                kwargs = {"objective": self.objective, "keep_shape": self.keep_shape,
                          "other_aspect": False,
                          "progress": lambda done, total: wm.progress_update(
                              10 + int(90 * done / max(total, 1)))}  # fmt: skip
                if options.texture_size is not None:
                    kwargs["texture_size"] = options.texture_size
                out, info = optimize(mesh, **kwargs)
            except (MeshDataError, sampeff.SampeffError) as err:
                self.report({"ERROR"}, str(err))
                return {"CANCELLED"}
            finally:
                wm.progress_end()
            if out.faces.shape != mesh.faces.shape or not np.array_equal(out.faces, mesh.faces):
                self.report({"ERROR"}, "sampeff.optimize returned other triangles than it was "
                            "given: no UV map written")  # fmt: skip
                return {"CANCELLED"}
            corner_uv = np.asarray(out.uv)[np.asarray(out.uv_faces)]  # (n_triangles, 3, 2)
            loop_uv = np.empty((len(arrays.loop_uv), 2), dtype=np.float32)
            # a corner shared by two triangles of a polygon is in one chart: one value
            loop_uv[arrays.tri_loops.ravel()] = corner_uv.reshape(-1, 2)
            me = obj.data
            base = re.sub(r"\.sampeff(\.\d+)?$", "", arrays.uv_map)  # UVMap.sampeff -> UVMap
            name, n = f"{base}.sampeff", 1
            while name in me.uv_layers:
                n += 1
                name = f"{base}.sampeff.{n}"
            layer = me.uv_layers.new(name=name, do_init=False)
            if layer is None:
                self.report({"ERROR"}, f"{obj.name}: no room for another UV map (Blender "
                            "allows 8): remove one first")  # fmt: skip
                return {"CANCELLED"}
            me.attributes[name].data.foreach_set("vector", loop_uv.ravel())
            me.uv_layers.active = me.uv_layers[name]
        to_dict = getattr(info, "to_dict", None)
        if callable(to_dict):
            obj[OPTIMIZE_PROPERTY] = json.dumps(sampeff.json_safe(to_dict()), allow_nan=False)
        gain = getattr(info, "gain", float("nan"))
        self.report({"INFO"}, f"{obj.name}: new UV map {name!r} (the active one now); "
                    f"{getattr(info, 'score_name', 'requirement')} {figures.format_number(gain)}x "
                    "lower")  # fmt: skip
        return {"FINISHED"}


_CLASSES = (SAMPEFF_OT_score, SAMPEFF_OT_heatmap, SAMPEFF_OT_select_worst, SAMPEFF_OT_optimize)


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
