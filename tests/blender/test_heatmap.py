"""The heatmap (colours, legend, viewport) and the worst-face selection."""

import json

import bpy
import numpy as np
import pytest
from scenes import mesh_object

import sampeff
from sampeff.viz.render import metric_field


def scattered_triangles(n=40, seed=0):
    """``n`` separate right triangles of equal 3D size whose UV scales span 50:1, plus a
    three-triangle chart with a fold-over and a triangle of zero UV area."""
    rng = np.random.default_rng(seed)
    vertices, polygons, loop_uv = [], [], []
    for i in range(n):
        base = len(vertices)
        vertices += [(2 * i, 0, 0), (2 * i + 1, 0, 0), (2 * i, 1, 0)]
        polygons.append((base, base + 1, base + 2))
        s = 0.2 * np.exp(-rng.uniform(0, np.log(50)))
        x, y = rng.uniform(0, 1 - s, 2)
        loop_uv += [(x, y), (x + s, y), (x, y + s * rng.uniform(0.5, 1.0))]
    base = len(vertices)  # the fold strip (one chart): its third triangle folds back
    vertices += [(0, 3, 0), (1, 3, 0), (0, 4, 0), (1, 4, 0), (0, 5, 0)]
    strip = {0: (0.0, 0.5), 1: (0.25, 0.5), 2: (0.0, 0.75), 3: (0.25, 0.75), 4: (0.125, 0.625)}
    for tri in ((0, 1, 2), (1, 3, 2), (2, 3, 4)):
        polygons.append(tuple(base + k for k in tri))
        loop_uv += [strip[k] for k in tri]
    base = len(vertices)  # zero UV area
    vertices += [(0, 7, 0), (1, 7, 0), (0, 8, 0)]
    polygons.append((base, base + 1, base + 2))
    loop_uv += [(0.5, 0.5)] * 3
    return vertices, polygons, np.array(loop_uv, dtype=np.float32)


def read_colors(mesh):
    attr = mesh.color_attributes["sampeff_heatmap"]
    assert (attr.domain, attr.data_type) == ("CORNER", "FLOAT_COLOR")
    out = np.empty(4 * len(mesh.loops), np.float32)
    attr.data.foreach_get("color", out)
    return out.reshape(-1, 4)


@pytest.mark.parametrize("metric", ["density", "isotropy", "fold"])
def test_colors_are_those_of_sampeff_show(scene, addon, metric):
    vertices, polygons, loop_uv = scattered_triangles()
    obj = mesh_object("tris", vertices, polygons, loop_uv)
    assert bpy.ops.sampeff.heatmap(metric=metric) == {"FINISHED"}
    n = len(polygons)
    report = sampeff.score(
        sampeff.make_uvmesh(vertices, polygons, loop_uv.astype(float), np.arange(3 * n)
                            .reshape(n, 3)), per_face=True, density=1024.0, pow2=True
    )  # fmt: skip
    field = metric_field(report, metric)
    expected = addon.heatmap.linear_from_srgb(field.colors[:, :3]).astype(np.float32)
    colors = read_colors(obj.data)
    np.testing.assert_array_equal(colors[:, :3], np.repeat(expected, 3, axis=0))
    assert (colors[:, 3] == 1).all()
    assert obj.data.color_attributes.active_color.name == "sampeff_heatmap"
    # the markers: the folded triangle magenta, the zero-area one red
    fold, degenerate = field.fold_mask, field.degenerate_mask
    assert fold.tolist().count(True) == 1 and degenerate.tolist().count(True) == 1
    assert field.colors[degenerate][0, :3].tolist() == [1.0, 0.0, 0.0]
    if metric == "density":
        assert field.log  # the layout spans more than a decade
    # the legend: the scale's ends in the colour map's ends, then the markers
    legend = [(tuple(round(c, 6) for c in row.color), row.text) for row in obj.sampeff_legend]
    assert legend[-2:] == [((1.0, 0.0, 1.0), "fold-over"), ((1.0, 0.0, 0.0), "zero UV or 3D area")]
    if metric != "fold":
        assert len(legend) == 8
        assert legend[0][1] == sampeff.report.format_number(field.vmin)
        assert legend[5][1] == sampeff.report.format_number(field.vmax)
        assert obj.sampeff_legend_title.startswith(
            {"density": "texel density 1/Γ (texels per world unit)",
             "isotropy": "isotropy"}[metric])  # fmt: skip


def test_heatmap_shows_attribute_colours_in_the_3d_views(scene):
    vertices, polygons, loop_uv = scattered_triangles(4)
    mesh_object("tris", vertices, polygons, loop_uv)
    spaces = [s for a in bpy.context.screen.areas for s in a.spaces if s.type == "VIEW_3D"]
    assert spaces
    for space in spaces:
        space.shading.color_type = "MATERIAL"
    assert bpy.ops.sampeff.heatmap() == {"FINISHED"}
    assert {space.shading.color_type for space in spaces} == {"VERTEX"}  # "Attribute"


def selection(mesh):
    polys = np.empty(len(mesh.polygons), bool)
    mesh.polygons.foreach_get("select", polys)
    verts = np.empty(len(mesh.vertices), bool)
    mesh.vertices.foreach_get("select", verts)
    layer = mesh.uv_layers.active
    uv = None  # Blender 5.x keeps the UV editor's selection elsewhere, made in Edit mode
    if hasattr(layer, "vertex_selection"):  # Blender 4.x
        uv = np.empty(len(mesh.loops), bool)
        layer.vertex_selection.foreach_get("value", uv)
    return polys, verts, uv


def test_select_the_worst_faces_by_count(scene):
    vertices, polygons, loop_uv = scattered_triangles()
    obj = mesh_object("tris", vertices, polygons, loop_uv)
    assert bpy.ops.sampeff.select_worst(mode="COUNT", count=5) == {"FINISHED"}
    assert obj.mode == "EDIT"
    assert tuple(bpy.context.tool_settings.mesh_select_mode) == (False, False, True)
    bpy.ops.object.mode_set(mode="OBJECT")
    polys, verts, uv = selection(obj.data)
    gamma = np.empty(len(polygons), np.float32)
    obj.data.attributes["sampeff_gamma"].data.foreach_get("value", gamma)
    worst = set(np.argsort(-gamma, kind="stable")[:5].tolist())
    assert set(np.flatnonzero(polys).tolist()) == worst
    assert len(polygons) - 1 in worst  # the zero-UV-area triangle: Γ = inf
    expected_verts = np.zeros(len(vertices), bool)
    expected_verts[np.array(polygons)[sorted(worst)].ravel()] = True
    np.testing.assert_array_equal(verts, expected_verts)
    if uv is not None:  # the UV editor's selection too
        np.testing.assert_array_equal(uv, np.repeat(polys, 3))


def test_select_the_faces_below_density_p01(scene):
    vertices, polygons, loop_uv = scattered_triangles()
    obj = mesh_object("tris", vertices, polygons, loop_uv)
    assert bpy.ops.sampeff.select_worst(mode="P01") == {"FINISHED"}
    bpy.ops.object.mode_set(mode="OBJECT")
    polys, _, _ = selection(obj.data)
    p01 = json.loads(obj["sampeff_scores"])["results"][0]["density_p01"]
    density = np.empty(len(polygons), np.float32)
    obj.data.attributes["sampeff_density"].data.foreach_get("value", density)
    report = sampeff.score(
        sampeff.make_uvmesh(vertices, polygons, loop_uv.astype(float),
                            np.arange(3 * len(polygons)).reshape(-1, 3)), per_face=True
    )  # fmt: skip
    below = 1 / report.face_metrics.gamma < p01
    np.testing.assert_array_equal(polys, below)
    # they hold at most 1% of the surface (all triangles here have the same 3D area)
    assert 0 < polys.sum() <= 0.01 * len(polygons) + 1


def test_heatmap_and_selection_need_the_meshs_own_faces(scene):
    vertices, polygons, loop_uv = scattered_triangles(4)
    obj = mesh_object("tris", vertices, polygons, loop_uv)
    obj.modifiers.new("subdivide", "SUBSURF").levels = 1
    for op in (bpy.ops.sampeff.heatmap, bpy.ops.sampeff.select_worst):
        with pytest.raises(RuntimeError) as info:
            op()
        assert "the modifiers change the faces" in str(info.value)
        assert "untick Apply Modifiers" in str(info.value)
        assert obj.mode == "OBJECT"  # a failed selection does not enter Edit mode
    assert "sampeff_heatmap" not in obj.data.color_attributes
    bpy.context.scene.sampeff.apply_modifiers = False
    assert bpy.ops.sampeff.heatmap() == {"FINISHED"}
