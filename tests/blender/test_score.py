"""``bpy.ops.sampeff.score()``: the document, the panel's values and the face attributes.

Meshes with known layouts are built in Blender; the stored document must equal
``sampeff.score`` on the same arrays exactly, and the closed forms of the layouts.
"""

import json
import math
import os
import tempfile

import bpy
import numpy as np
import pytest
from scenes import command_path, image_material, mesh_object, preferences, quad

import sampeff
from sampeff.report import format_number
from sampeff.aggregate import SCORE_NAMES, required_texture_size

SQUARE_V = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
ISOMETRIC = [(0, 0), (1, 0), (1, 1), (0, 1)]
STRETCHED = [(0, 0), (1, 0), (1, 0.25), (0, 0.25)]  # 4:1: u = x, v = y / 4
QUAD_NOTE = "1 polygon triangulated into 2 triangles as Blender draws them"


def scores_of(obj):
    return json.loads(obj["sampeff_scores"])


def without_timings(result):
    return {k: v for k, v in result.items() if k != "timings"}


def reference(vertices, uv, *, textures, notes=(QUAD_NOTE,), n_polygons=1, **options):
    """``sampeff.score`` on the quad's arrays: corners (0,1,2) (0,2,3), UVs in corner order."""
    faces = [[0, 1, 2], [0, 2, 3]]
    mesh = sampeff.make_uvmesh(vertices, faces, uv, faces, [0, 0], textures, source="quad",
                               n_polygons=n_polygons, notes=notes)  # fmt: skip
    return sampeff.score(mesh, per_face=True, **options)


@pytest.mark.parametrize(
    ("uv", "closed_form"),
    [
        (ISOMETRIC, {"M_inf": 1.0, "M_2": 1.0, "M_p99": 1.0, "efficiency_inf": 1.0,
                     "min_isotropy": 1.0, "density_min": 256.0, "utilization": 1.0}),
        (STRETCHED, {"M_inf": 16.0, "M_2": 16.0, "M_p99": 16.0, "efficiency_inf": 1 / 16,
                     "min_isotropy": 0.25, "density_min": 64.0, "utilization": 0.25}),
    ],
    ids=["isometric", "stretched-4:1"],
)  # fmt: skip
def test_document_equals_sampeff_score_on_the_same_arrays(scene, uv, closed_form):
    mat = image_material("mat", (256, 256))
    obj = quad(uv, materials=[mat])
    assert bpy.ops.sampeff.score() == {"FINISHED"}
    doc = scores_of(obj)
    assert doc["schema_version"] == sampeff.SCHEMA_VERSION and doc["status"] == "ok"
    assert doc["sampeff_version"] == sampeff.__version__ and doc["errors"] == []
    (result,) = doc["results"]
    ref = reference(SQUARE_V, uv, textures=(sampeff.Texture("mat", None, (256, 256), ("mat",)),),
                    density=1024.0, pow2=True)  # fmt: skip
    assert without_timings(result) == without_timings(sampeff.json_safe(ref.to_dict()))
    for name, value in closed_form.items():
        assert result[name] == value, name
    assert result["n_charts"] == 1 and result["n_foldovers"] == 0
    assert doc["blender"]["object"] == "quad" and doc["blender"]["uv_map"] == "UVMap"
    assert doc["blender"]["sampeff"] == "library"


def test_panel_shows_the_names_and_values_of_sampeff_score(scene, addon):
    obj = quad(STRETCHED, materials=[image_material("mat", (256, 128))])
    bpy.context.scene.sampeff.density = 100.0
    assert bpy.ops.sampeff.score() == {"FINISHED"}
    result = scores_of(obj)["results"][0]
    ref = reference(SQUARE_V, STRETCHED, textures=(sampeff.Texture("mat", None, (256, 128),
                    ("mat",)),), density=100.0, pow2=True)  # fmt: skip
    figures = addon.figures
    expected = [(name, format_number(getattr(ref.scores, name))) for name in figures.SCORE_ROWS]
    expected += [("charts", "1"), ("fold-overs", "0")]
    assert figures.panel_rows(result) == expected
    assert set(figures.SCORE_ROWS) <= set(SCORE_NAMES)
    # the texture sizes for 100 texels per unit, both from the document: the library's
    # required_size (M_inf) and required_size_p99 (M_p99), rounded to powers of two
    (tex,) = ref.textures
    _, w, h = tex.required_size
    _, pw, ph = tex.required_size_p99
    assert figures.texture_rows(result) == [("mat", "256x128", f"{w}x{h}", f"{pw}x{ph}")]
    # uniform stretch: M_p99 = M_inf = 16 at 2:1 texels: N = 100² · 16 -> 566 x 283 -> 1024x512
    assert (w, h) == (pw, ph) == (1024, 512)
    assert required_texture_size(tex.scores.M_p99, 100.0, 2.0, pow2=True)[1:] == (pw, ph)


def test_numbers_are_formatted_as_sampeff_score_prints_them(addon):
    for x in (19.7392088, 1234567.0, math.nan, math.inf, -math.inf, 0.0, 1e-4, 0.5, None):
        assert addon.figures.format_number(x) == format_number(x)
    assert addon.figures.format_number("inf") == "inf"


def test_world_transform_scales_the_densities(scene):
    obj = quad(ISOMETRIC, materials=[image_material("mat", (256, 256))])
    obj.scale = (2.0, 2.0, 2.0)
    bpy.context.view_layer.update()
    assert bpy.ops.sampeff.score() == {"FINISHED"}
    result = scores_of(obj)["results"][0]
    assert result["M_inf"] == 4.0 and result["density_min"] == 128.0
    assert result["efficiency_inf"] == 1.0  # scale-invariant
    assert result["surface_area"] == 4.0


def fold_strip():
    """Three triangles in a strip, one chart; the third folded over in UV."""
    vertices = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (0, 2, 0)]
    polygons = [(0, 1, 2), (1, 3, 2), (2, 3, 4)]
    uv = {0: (0, 0), 1: (1, 0), 2: (0, 1), 3: (1, 1), 4: (0.5, 0.5)}  # v4 folded back
    return vertices, polygons, [uv[i] for p in polygons for i in p]


def test_face_attributes_hold_the_per_face_figures(scene):
    vertices, polygons, loop_uv = fold_strip()
    obj = mesh_object("strip", vertices, polygons, loop_uv)
    assert bpy.ops.sampeff.score() == {"FINISHED"}
    mesh = obj.data
    result = scores_of(obj)["results"][0]
    assert result["n_foldovers"] == 1 and result["n_charts"] == 1
    ref = sampeff.score(
        sampeff.make_uvmesh(vertices, polygons, np.array(loop_uv, dtype=float),
                            np.arange(9).reshape(3, 3)), per_face=True, density=1024.0, pow2=True
    )  # fmt: skip
    m = ref.face_metrics

    def values(name):
        attr = mesh.attributes[name]
        assert attr.domain == "FACE"
        n = len(mesh.polygons)
        out = np.empty(
            n, dtype={"FLOAT": np.float32, "BOOLEAN": bool, "INT": np.int32}[attr.data_type]
        )
        attr.data.foreach_get("value", out)
        return out

    np.testing.assert_array_equal(values("sampeff_gamma"), m.gamma.astype(np.float32))
    np.testing.assert_array_equal(values("sampeff_density"), (1 / m.gamma).astype(np.float32))
    np.testing.assert_array_equal(values("sampeff_isotropy"), m.isotropy.astype(np.float32))
    assert values("sampeff_foldover").tolist() == [False, False, True]
    assert values("sampeff_chart").tolist() == [0, 0, 0]
    # the closed forms: the first two faces isometric on 1024², the folded one 2:1 stretched
    assert values("sampeff_gamma")[0] == np.float32(1 / 1024)


def test_a_quad_shows_its_worst_triangle(scene):
    """A quad whose two triangles differ: the attribute holds the larger Γ, smaller isotropy."""
    obj = quad([(0, 0), (1, 0), (1, 1), (0, 0.5)])
    assert bpy.ops.sampeff.score() == {"FINISHED"}
    ref = reference(SQUARE_V, [(0, 0), (1, 0), (1, 1), (0, 0.5)],
                    textures=(sampeff.Texture("default"),))  # fmt: skip
    gamma = np.empty(1, np.float32)
    obj.data.attributes["sampeff_gamma"].data.foreach_get("value", gamma)
    iso = np.empty(1, np.float32)
    obj.data.attributes["sampeff_isotropy"].data.foreach_get("value", iso)
    assert gamma[0] == np.float32(ref.face_metrics.gamma.max())
    assert iso[0] == np.float32(ref.face_metrics.isotropy.min())
    assert ref.face_metrics.gamma[0] != ref.face_metrics.gamma[1]


def run_error(op, **kwargs):
    with pytest.raises(RuntimeError) as info:
        op(**kwargs)
    message = str(info.value)
    assert "Traceback" not in message and "Python:" not in message
    return message


def test_an_object_without_uvs_gets_a_clear_report(scene):
    obj = quad(None, name="bare")
    message = run_error(bpy.ops.sampeff.score)
    assert "bare: no UV map; sampeff needs a UV layout to score" in message
    assert "sampeff_scores" not in obj and "sampeff_gamma" not in obj.data.attributes
    assert "no UV map" in run_error(bpy.ops.sampeff.heatmap)
    assert "no UV map" in run_error(bpy.ops.sampeff.select_worst)


def test_other_bad_objects_get_clear_reports(scene):
    mesh_object("points", [(0, 0, 0), (1, 0, 0)], [], None)
    assert "points: the mesh has no faces" in run_error(bpy.ops.sampeff.score)
    quad([(0, 0), (0, 0), (0, 0), (0, 0)], name="flat")  # every UV triangle of zero area
    assert "nothing to score: all 2 faces are degenerate" in run_error(bpy.ops.sampeff.score)
    empty = bpy.data.objects.new("empty", None)
    bpy.context.scene.collection.objects.link(empty)
    bpy.context.view_layer.objects.active = empty
    assert "needs an active mesh object" in run_error(bpy.ops.sampeff.score)


def test_modifiers_applied_or_not(scene):
    obj = quad(ISOMETRIC)
    obj.modifiers.new("subdivide", "SUBSURF").levels = 1
    assert bpy.ops.sampeff.score() == {"FINISHED"}
    doc = scores_of(obj)
    assert doc["results"][0]["n_faces"] == 8 and doc["blender"]["modifiers_applied"] is True
    assert "sampeff_gamma" not in obj.data.attributes  # 4 faces evaluated, 1 in the mesh
    bpy.context.scene.sampeff.apply_modifiers = False
    assert bpy.ops.sampeff.score() == {"FINISHED"}
    doc = scores_of(obj)
    assert doc["results"][0]["n_faces"] == 2 and doc["blender"]["modifiers_applied"] is False
    assert "sampeff_gamma" in obj.data.attributes


def test_deforming_modifiers_keep_the_attributes(scene):
    obj = quad(ISOMETRIC, materials=[image_material("mat", (256, 256))])
    obj.modifiers.new("bigger", "DISPLACE").strength = 0.0  # keeps the faces
    obj.modifiers.new("simple", "SIMPLE_DEFORM").deform_method = "STRETCH"
    obj.modifiers["simple"].factor = 1.0  # stretches along z: the flat quad's z is 0
    assert bpy.ops.sampeff.score() == {"FINISHED"}
    assert "sampeff_gamma" in obj.data.attributes


def test_edit_mode_is_kept_and_edits_are_seen(scene):
    obj = quad(ISOMETRIC, materials=[image_material("mat", (256, 256))])
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    bpy.ops.transform.resize(value=(2.0, 1.0, 1.0))  # an edit not yet in the mesh data
    assert bpy.ops.sampeff.score() == {"FINISHED"}
    assert obj.mode == "EDIT"
    assert scores_of(obj)["results"][0]["M_inf"] == 4.0  # 2:1 stretched now


def test_textures_from_materials_images_and_sizes(scene):
    a = image_material("a", (512, 256))
    b = bpy.data.materials.new("b")  # no image: a texture of unknown size
    obj = mesh_object(
        "two", [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (2, 1, 0)],
        [(0, 1, 2, 3), (1, 4, 5, 2)], [(0, 0), (1, 0), (1, 1), (0, 1)] * 2,
        materials=[a, b], material_index=[1, 0],
    )  # fmt: skip
    assert bpy.ops.sampeff.score() == {"FINISHED"}
    textures = scores_of(obj)["results"][0]["textures"]
    assert [(t["name"], t["size"], t["size_source"]) for t in textures] == [
        ("a", [512, 256], "image"),
        ("b", [1024, 1024], "assumed"),
    ]  # in slot order, as an OBJ export lists them
    bpy.context.scene.sampeff.texture_size_from = "CUSTOM"
    bpy.context.scene.sampeff.texture_width = 64
    assert bpy.ops.sampeff.score() == {"FINISHED"}
    textures = scores_of(obj)["results"][0]["textures"]
    assert [(t["size"], t["size_source"]) for t in textures] == [([64, 1024], "option")] * 2


def seamed_mesh(folder):
    """Two quads with a UV seam between them and a triangle, one image; coordinates and UVs
    in eighths, which an OBJ export writes exactly."""
    vertices = [(0, 0, 0), (1, 0, 0.25), (2, 0, 0), (0, 1, 0), (1, 1, 0.25), (2, 1, 0),
                (2.5, 0.5, 0.125)]  # fmt: skip
    polygons = [(0, 1, 4, 3), (1, 2, 5, 4), (2, 6, 5)]
    loop_uv = [
        (0, 0),
        (0.5, 0),
        (0.5, 0.5),
        (0, 0.5),  # chart 1
        (0.625, 0),
        (1, 0),
        (1, 0.5),
        (0.625, 0.5),  # chart 2, a seam at x = 1
        (1, 0),
        (0.875, 0.75),
        (1, 0.5),
    ]  # shares the edge 2-5 with chart 2
    return mesh_object("seamed", vertices, polygons, loop_uv,
                       materials=[image_material("tex", (64, 32), folder=folder)])  # fmt: skip


def test_same_as_sampeff_score_of_the_exported_obj(scene, tmp_path):
    obj = seamed_mesh(tmp_path)
    assert bpy.ops.sampeff.score() == {"FINISHED"}
    result = scores_of(obj)["results"][0]
    path = tmp_path / "seamed.obj"
    bpy.ops.wm.obj_export(filepath=str(path), export_selected_objects=True,
                          forward_axis="Y", up_axis="Z", export_normals=False)  # fmt: skip
    exported = sampeff.json_safe(sampeff.score(path, density=1024.0, pow2=True).to_dict())
    ignore = ("source", "notes", "timings", "references")
    assert exported["options"].pop("uv_set") == 0  # the file's one UV set
    assert result["references"] == []  # scored from Blender's memory: no file read
    assert [(r["kind"], r["name"], r["status"]) for r in exported["references"]] == [
        ("mtllib", "seamed.mtl", "read"), ("map_Kd", "tex.png", "read")
    ]
    assert {k: v for k, v in result.items() if k not in ignore} == {
        k: v for k, v in exported.items() if k not in ignore
    }
    assert result["n_uv"] == exported["n_uv"] == 9  # the exporter's vt: distinct values
    assert result["n_charts"] == 2 and result["textures"][0]["size"] == [64, 32]
    assert result["notes"] == ["2 polygons triangulated into 4 triangles as Blender draws them"]
    assert exported["notes"] == ["2 polygons fan-triangulated into 4 triangles"]


def test_the_command_path_gives_the_librarys_figures(scene, tmp_path):
    obj = seamed_mesh(tmp_path)

    def colors():
        out = np.empty(4 * len(obj.data.loops), np.float32)
        obj.data.color_attributes["sampeff_heatmap"].data.foreach_get("color", out)
        return out

    assert bpy.ops.sampeff.heatmap() == {"FINISHED"}  # scores, then colours
    library_doc, library_colors = scores_of(obj), colors()
    gamma_library = np.empty(3, np.float32)
    obj.data.attributes["sampeff_gamma"].data.foreach_get("value", gamma_library)
    prefs = preferences()
    prefs.use, prefs.command = "COMMAND", command_path()
    assert bpy.ops.sampeff.heatmap() == {"FINISHED"}
    command_doc = scores_of(obj)
    np.testing.assert_array_equal(colors(), library_colors)
    assert command_doc["blender"]["sampeff"] == "command"
    assert command_doc["blender"]["sampeff_detail"].endswith(
        f"the command {command_path()} on a temporary export"
    )
    ignore = ("timings", "n_uv")  # the PLY export keeps one UV per corner
    lib, cmd = library_doc["results"][0], command_doc["results"][0]
    assert {k: v for k, v in cmd.items() if k not in ignore} == {
        k: v for k, v in lib.items() if k not in ignore
    }
    gamma_command = np.empty(3, np.float32)
    obj.data.attributes["sampeff_gamma"].data.foreach_get("value", gamma_command)
    np.testing.assert_array_equal(gamma_command, gamma_library)


def _exports():
    folder = tempfile.gettempdir()
    return {name for name in os.listdir(folder) if name.startswith("sampeff-blender-")}


def test_the_command_path_reports_the_commands_error(scene):
    quad([(0, 0), (0, 0), (0, 0), (0, 0)], name="flat")
    prefs = preferences()
    prefs.use, prefs.command = "COMMAND", command_path()
    before = _exports()
    message = run_error(bpy.ops.sampeff.score)
    assert "sampeff: flat: nothing to score: all 2 faces are degenerate" in message
    assert _exports() <= before  # the temporary export is gone


def test_a_missing_command_is_a_clear_report(scene):
    quad(ISOMETRIC)
    prefs = preferences()
    prefs.use, prefs.command = "COMMAND", "no-such-sampeff-command"
    message = run_error(bpy.ops.sampeff.score)
    assert "sampeff not found: no command 'no-such-sampeff-command' on the PATH" in message
    assert "install it from the sampeff panel" in message
