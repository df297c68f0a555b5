""" "Optimise chart scales": the check for ``sampeff.optimize``, and the operator's handling
of its result (a new UV map, the original left bit-identical, undo) with a stand-in for
``sampeff.optimize`` that follows its signature; and the operator with the real
``sampeff.optimize`` on a uniform 4:1 chart, whose optimum is known in closed form."""

import dataclasses
import json

import bpy
import numpy as np
import pytest
from scenes import image_material, quad

import sampeff

STRETCHED = [(0, 0), (1, 0), (1, 0.25), (0, 0.25)]


def library_folder(tmp_path, *, with_optimize):
    folder = tmp_path / "sampeff"
    (folder / "optimize").mkdir(parents=True)
    if with_optimize:
        (folder / "optimize" / "__init__.py").write_text("")
    return str(folder)


@pytest.fixture
def found(addon, monkeypatch):
    """Point the add-on's view of the library at a folder (with or without optimize)."""

    def point(folder):
        monkeypatch.setitem(addon.library._cache, "library", (folder, sampeff.__version__))

    yield point
    addon.library.forget()


def test_greyed_out_with_a_reason_without_sampeff_optimize(scene, addon, found, tmp_path):
    quad(STRETCHED)
    found(library_folder(tmp_path, with_optimize=False))
    ok, why = addon.operators.optimize_available(bpy.context)
    assert not ok and why.startswith("needs sampeff.optimize, which sampeff")
    assert not bpy.ops.sampeff.optimize.poll()
    with pytest.raises(RuntimeError, match="needs sampeff.optimize"):
        bpy.ops.sampeff.optimize()
    found(library_folder(tmp_path / "b", with_optimize=True))
    assert addon.operators.optimize_available(bpy.context) == (True, "")


def test_needs_the_library_not_the_command(scene, addon, found):
    quad(STRETCHED)
    found(None)  # no library in Blender's Python
    ok, why = addon.operators.optimize_available(bpy.context)
    assert not ok and why == "needs sampeff.optimize in Blender's Python (install sampeff there)"


@dataclasses.dataclass
class StandInInfo:
    gain: float
    score_name: str

    def to_dict(self):
        return {"gain": self.gain, "score": self.score_name, "inf": float("inf")}


def test_result_becomes_a_new_uv_map_and_undo_removes_it(scene, addon, found, tmp_path,
                                                        monkeypatch):  # fmt: skip
    calls = []

    def stand_in(mesh, *, objective, keep_shape, other_aspect, progress):
        """sampeff.optimize's contract: the same triangles, new UVs (here: halved)."""
        calls.append((mesh.n_faces, objective, keep_shape, other_aspect))
        progress(1, 2)
        return dataclasses.replace(mesh, uv=mesh.uv * 0.5), StandInInfo(4.0, "M_p99")

    monkeypatch.setattr(sampeff, "optimize", stand_in, raising=False)
    found(library_folder(tmp_path, with_optimize=True))
    obj = quad(STRETCHED, materials=[image_material("mat", (256, 256))])
    mesh = obj.data
    before = np.empty(2 * len(mesh.loops), np.float32)
    mesh.uv_layers["UVMap"].data.foreach_get("uv", before)
    # the undo steps the interface pushes around an operator with the UNDO flag (operators
    # called from a script in background mode push none)
    bpy.ops.ed.undo_push(message="before optimising")
    assert bpy.ops.sampeff.optimize(objective="inf", keep_shape=True) == {"FINISHED"}
    bpy.ops.ed.undo_push(message="Optimise Chart Scales")
    assert calls == [(2, "inf", True, False)]
    assert [layer.name for layer in mesh.uv_layers] == ["UVMap", "UVMap.sampeff"]
    assert mesh.uv_layers.active.name == "UVMap.sampeff"
    new, old = (np.empty(2 * len(mesh.loops), np.float32) for _ in range(2))
    mesh.uv_layers["UVMap.sampeff"].data.foreach_get("uv", new)
    mesh.uv_layers["UVMap"].data.foreach_get("uv", old)
    assert old.tobytes() == before.tobytes()  # the original, bit for bit
    np.testing.assert_array_equal(new, before * np.float32(0.5))
    assert json.loads(obj["sampeff_optimize"]) == {"gain": 4.0, "score": "M_p99", "inf": "inf"}
    # a second run gets its own name
    assert bpy.ops.sampeff.optimize() == {"FINISHED"}
    bpy.ops.ed.undo_push(message="Optimise Chart Scales")
    assert [layer.name for layer in mesh.uv_layers][-1] == "UVMap.sampeff.2"
    bpy.ops.ed.undo()
    bpy.ops.ed.undo()
    names = [layer.name for layer in bpy.data.objects["quad"].data.uv_layers]
    assert names == ["UVMap"]


def test_other_triangles_are_refused(scene, addon, found, tmp_path, monkeypatch):
    def wrong(mesh, *, objective, keep_shape, other_aspect, progress):
        return dataclasses.replace(mesh, faces=mesh.faces[:, ::-1].copy()), StandInInfo(1, "M")

    monkeypatch.setattr(sampeff, "optimize", wrong, raising=False)
    found(library_folder(tmp_path, with_optimize=True))
    obj = quad(STRETCHED)
    with pytest.raises(RuntimeError, match="returned other triangles than it was given"):
        bpy.ops.sampeff.optimize()
    assert [layer.name for layer in obj.data.uv_layers] == ["UVMap"]


def loop_uv(mesh, name):
    out = np.empty(2 * len(mesh.loops), np.float32)
    mesh.uv_layers[name].data.foreach_get("uv", out)
    return out.reshape(-1, 2)


def test_the_real_optimize_makes_a_4_to_1_chart_isotropic(scene, addon):
    # u = x, v = y / 4 in a 64x64 image: M_inf = 64² (4/64)² = 16; stretched to a square the
    # chart needs about the surface's own area (>= 1, <= 16/12 with xatlas's padding)
    assert addon.operators.optimize_available(bpy.context) == (True, "")
    obj = quad(STRETCHED, materials=[image_material("mat", (64, 64))])
    mesh = obj.data
    assert bpy.ops.sampeff.optimize(objective="inf") == {"FINISHED"}
    assert [layer.name for layer in mesh.uv_layers] == ["UVMap", "UVMap.sampeff"]
    np.testing.assert_array_equal(loop_uv(mesh, "UVMap"), np.float32(STRETCHED))
    new = loop_uv(mesh, "UVMap.sampeff").astype(np.float64)
    # the new UV map, scored on its own: the quad's two triangles (Blender's 0-1-2, 0-2-3)
    corners = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    tri = [[0, 1, 2], [0, 2, 3]]
    scored = sampeff.score(sampeff.make_uvmesh(corners, tri, new, tri, textures=(
        sampeff.Texture("mat", size=(64, 64)),))).scores  # fmt: skip
    assert 1.0 <= scored.M_inf <= 16.0 / 12
    info = json.loads(obj["sampeff_optimize"])
    assert info["objective"] == "inf" and info["before"]["M_inf"] == pytest.approx(16.0)
    assert info["after"]["M_inf"] == pytest.approx(scored.M_inf, rel=1e-6)  # float32 UVs
    assert info["gain"] == pytest.approx(16.0 / scored.M_inf, rel=1e-6)
    assert info["other_aspect"] is None
    # the same as sampeff.optimize on the same layout, outside Blender
    direct, _ = sampeff.optimize(sampeff.make_uvmesh(corners, tri, np.float32(STRETCHED), tri,
        textures=(sampeff.Texture("mat", size=(64, 64)),)), objective="inf",
        other_aspect=False)  # fmt: skip
    np.testing.assert_array_equal(new, np.float32(direct.uv[direct.uv_faces]).reshape(-1, 2)[
        [0, 1, 2, 5]])  # fmt: skip


def test_the_real_optimize_keeps_a_layout_it_cannot_improve(scene, addon):
    # the unit square as itself in a 64x64 image is isometric and fills the atlas
    # (M_inf = 64² (1/64)² = 1, efficiency 1): any repacking with padding needs more, so
    # the input layout is kept, bit for bit, and the gain is 1
    square = [(0, 0), (1, 0), (1, 1), (0, 1)]
    obj = quad(square, materials=[image_material("mat", (64, 64))])
    assert bpy.ops.sampeff.optimize(objective="inf") == {"FINISHED"}
    mesh = obj.data
    np.testing.assert_array_equal(loop_uv(mesh, "UVMap.sampeff"), loop_uv(mesh, "UVMap"))
    info = json.loads(obj["sampeff_optimize"])
    assert info["before"]["M_inf"] == pytest.approx(1.0, rel=1e-12)
    assert info["gain"] == 1.0 and info["textures"][0]["kept_input"]
