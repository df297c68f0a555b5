"""The glTF/GLB loader of sampeff.io, corner by corner against a struct/json decode of the
same file: nodes, primitives, sparse and normalized accessors, Draco, errors.

Every fixture is generated in ``tmp_path``.
"""

import json
import re
import struct
import sys

import numpy as np
import pytest
from io_helpers import (
    _NCOMP,
    _PACK,
    GltfBuilder,
    assert_same_corners,
    corners,
    draco_glb,
    make_png,
    scene_fixture,
    small_gltf,
    write,
)

from sampeff.errors import InvalidMeshError, MeshFormatError, MissingUVError
from sampeff.io import (
    load_gltf,
    load_mesh,
)


def check_scene(m, exp_p, exp_uv, exp_tex):
    got_p, got_uv = corners(m)
    assert np.allclose(got_p, exp_p, rtol=1e-12, atol=1e-12)
    assert np.array_equal(got_p[-1], exp_p[-1])  # untransformed... except the mirror
    assert np.array_equal(got_uv, exp_uv)  # float64 first, then 1 - v: exact
    assert [m.textures[t].name for t in m.face_texture] == exp_tex
    albedo, decal = m.textures
    assert (albedo.name, albedo.size, albedo.materials) == ("albedo", (32, 16), ("A", "B"))
    assert (decal.name, decal.size, decal.materials, decal.image) == (
        "decal",
        (8, 4),
        ("C",),
        None,
    )
    assert "glTF v flipped to v-up (v = 1 - v)" in m.notes


def test_gltf_nodes_primitives_and_v_flip(tmp_path, rng):
    g, exp_p, exp_uv, exp_tex = scene_fixture(tmp_path, rng)
    m = load_mesh(g.save_gltf(tmp_path / "scene.gltf", "my mesh.bin"))
    check_scene(m, exp_p, exp_uv, exp_tex)
    assert m.n_faces == 2 * (3 + 1) + 1 and m.n_faces_without_uv == 0
    glb = load_mesh(g.save_glb(tmp_path / "scene.glb"))
    check_scene(glb, exp_p, exp_uv, exp_tex)
    for name in ("vertices", "faces", "uv", "uv_faces", "face_texture"):
        assert np.array_equal(getattr(m, name), getattr(glb, name))
    embedded = load_gltf(g.save_gltf(tmp_path / "inline.gltf", data_uri=True))
    assert np.array_equal(embedded.uv, m.uv) and np.array_equal(embedded.vertices, m.vertices)


def test_gltf_untransformed_corners_match_struct_decode(tmp_path, rng):
    """The loader's numpy decode against a struct decode of the same bytes."""
    g, *_ = scene_fixture(tmp_path, rng)
    g.doc["nodes"] = [{"mesh": 0}]
    g.doc["scenes"] = [{"nodes": [0]}]
    path = g.save_glb(tmp_path / "plain.glb")
    m = load_gltf(path)
    data = path.read_bytes()
    doc = json.loads(data[20 : 20 + struct.unpack_from("<I", data, 12)[0]])
    binary = data[20 + struct.unpack_from("<I", data, 12)[0] + 8 :]

    def decode(a):
        acc = doc["accessors"][a]
        view = doc["bufferViews"][acc["bufferView"]]
        n, code = _NCOMP[acc["type"]], _PACK[acc["componentType"]]
        size = struct.calcsize("<" + code * n)
        base = view["byteOffset"] + acc.get("byteOffset", 0)
        rows = [struct.unpack_from("<" + code * n, binary, base + i * view.get("byteStride", size))
                for i in range(acc["count"])]  # fmt: skip
        if acc.get("normalized"):
            rows = [[c / 65535.0 for c in r] for r in rows]
        return [list(map(float, r)) for r in rows]

    exp_p, exp_uv = [], []
    for prim in doc["meshes"][0]["primitives"]:
        pos, uv = decode(prim["attributes"]["POSITION"]), decode(prim["attributes"]["TEXCOORD_0"])
        idx = (
            [int(r[0]) for r in decode(prim["indices"])] if "indices" in prim else range(len(pos))
        )
        for k in range(0, len(idx), 3):
            exp_p.append([pos[i] for i in idx[k : k + 3]])
            exp_uv.append([[uv[i][0], 1.0 - uv[i][1]] for i in idx[k : k + 3]])
    assert_same_corners(m, np.array(exp_p), np.array(exp_uv))


def test_gltf_modes_sparse_normalized_and_uv_sets(tmp_path):
    g = GltfBuilder()
    pts = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (2, 0.5, 0)]
    pos = g.accessor(pts, 5126, "VEC3")
    t0 = g.accessor(
        [(0, 0), (127, 0), (0, 127), (127, 127), (-128, 64)], 5120, "VEC2", normalized=True
    )
    t1 = g.accessor(
        [(0, 0), (255, 0), (0, 255), (255, 255), (128, 64)], 5121, "VEC2", normalized=True
    )
    t0_sparse = g.accessor([(0.0, 0.0)] * 5, 5126, "VEC2")
    g.doc["accessors"][t0_sparse]["sparse"] = {
        "count": 2,
        "indices": {"bufferView": g.view(struct.pack("<2B", 1, 4)), "componentType": 5121},
        "values": {"bufferView": g.view(struct.pack("<4f", 0.5, 0.25, 1, 1))},
    }
    zeros = g.accessor([(0, 0, 0)] * 3, 5126, "VEC3", view=False)
    g.doc["accessors"][zeros]["sparse"] = {
        "count": 2,
        "indices": {"bufferView": g.view(struct.pack("<2H", 1, 2)), "componentType": 5123},
        "values": {"bufferView": g.view(struct.pack("<6f", 1, 0, 0, 0, 1, 0))},
    }
    strip = {"attributes": {"POSITION": pos, "TEXCOORD_0": t0, "TEXCOORD_1": t1}, "mode": 5}
    fan = {"attributes": {"POSITION": pos, "TEXCOORD_0": t0_sparse}, "mode": 6}
    lines = {"attributes": {"POSITION": pos, "TEXCOORD_0": t0}, "mode": 1}
    t3 = g.accessor([(0, 0), (0.5, 0.25), (1, 1)], 5126, "VEC2")
    sparse_pos = {"attributes": {"POSITION": zeros, "TEXCOORD_0": t3},
                  "indices": g.accessor([0, 1, 2], 5121, "SCALAR")}  # fmt: skip
    g.doc["meshes"] = [{"primitives": [strip, fan, lines, sparse_pos]}]
    g.doc["nodes"] = [{"mesh": 0}]
    g.doc["scenes"] = [{"nodes": [0]}]
    path = g.save_glb(tmp_path / "modes.glb")
    m = load_mesh(path)
    strip_tris = [[0, 1, 2], [1, 3, 2], [2, 3, 4]]  # {i, i+1+i%2, i+2-i%2}
    fan_tris = [[1, 2, 0], [2, 3, 0], [3, 4, 0]]  # {i+1, i+2, 0}
    p = np.array(pts, dtype=np.float64)
    uv0 = np.maximum(np.array([(0, 0), (127, 0), (0, 127), (127, 127), (-128, 64)]) / 127.0, -1)
    uvs = np.array([(0, 0), (0.5, 0.25), (0, 0), (0, 0), (1, 1)])
    exp_p = np.concatenate(
        [p[strip_tris], p[fan_tris], np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]])]
    )
    exp_uv = np.concatenate([uv0[strip_tris], uvs[fan_tris], uvs[[[0, 1, 4]]]]) * [1, -1] + [0, 1]
    assert_same_corners(m, exp_p, exp_uv)
    assert "mesh 0 primitive 2 (mode LINES) skipped: not triangles" in m.notes
    m1 = load_mesh(path, uv_set=1)
    assert m1.n_faces == 3 and m1.n_faces_without_uv == 4
    assert "4 of 7 triangles have no TEXCOORD_1: left out" in m1.notes
    uv1 = np.array([(0, 0), (255, 0), (0, 255), (255, 255), (128, 64)]) / 255.0 * [1, -1] + [0, 1]
    assert np.array_equal(m1.uv[m1.uv_faces[:3]], uv1[strip_tris])
    with pytest.raises(
        MissingUVError,
        match=r"no primitive has TEXCOORD_2 \(texture coordinate sets present: TEXCOORD_0, TEXCOORD_1\)",
    ):
        load_mesh(path, uv_set=2)
    with pytest.raises(ValueError, match="uv_set: expected a non-negative integer"):
        load_gltf(path, uv_set=-1)


def test_gltf_without_scene_or_nodes(tmp_path):
    g = GltfBuilder()
    prim = {"attributes": {"POSITION": g.accessor([(0, 0, 0), (1, 0, 0), (0, 1, 0)], 5126, "VEC3"),
                           "TEXCOORD_0": g.accessor([(0, 0), (1, 0), (0, 1)], 5126, "VEC2")}}  # fmt: skip
    g.doc["meshes"] = [{"primitives": [prim]}]
    del g.doc["scene"]
    g.doc["scenes"] = []
    g.doc["nodes"] = [{"children": [1], "translation": [1, 0, 0]}, {"mesh": 0}]
    m = load_gltf(g.save_glb(tmp_path / "roots.glb"))  # root nodes: node 0 only
    assert m.vertices[:, 0].tolist() == [1, 2, 1]
    g.doc["nodes"] = []
    m = load_gltf(g.save_glb(tmp_path / "bare.glb"))
    assert m.vertices.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    assert "no nodes: every mesh read once, untransformed" in m.notes
    g.doc["meshes"][0]["primitives"][0]["mode"] = 0
    with pytest.raises(InvalidMeshError, match=r"no triangles"):
        load_gltf(g.save_glb(tmp_path / "points.glb"))


def test_gltf_draco(tmp_path, rng):
    path, decoded, v, tex, faces = draco_glb(tmp_path, rng)
    m = load_mesh(path)
    dpos = np.asarray(decoded.points, dtype=np.float64)
    duv = np.asarray(decoded.tex_coord, dtype=np.float64) * [1, -1] + [0, 1]
    dfaces = np.asarray(decoded.faces)
    assert_same_corners(m, dpos[dfaces], duv[dfaces])
    assert np.allclose(m.vertices[m.faces], v[faces], atol=1e-4)  # 16-bit quantization
    assert np.allclose(m.uv[m.uv_faces], (tex * [1, -1] + [0, 1])[faces], atol=1e-6)


def test_gltf_draco_corrupt(tmp_path, rng):
    path, *_ = draco_glb(tmp_path, rng)
    data = bytearray(path.read_bytes())
    start = data.index(b"DRACO")
    data[start : start + 5] = b"XXXXX"
    with pytest.raises(
        MeshFormatError,
        match=r"primitive 0: Draco decoding failed \(Input mesh is not draco encoded\)",
    ):
        load_gltf(write(tmp_path / "corrupt.glb", bytes(data)))


def test_gltf_draco_without_dracopy(tmp_path, rng, monkeypatch):
    path, *_ = draco_glb(tmp_path, rng)
    monkeypatch.setitem(sys.modules, "DracoPy", None)  # import fails
    with pytest.raises(
        MeshFormatError,
        match=r"mesh 0 primitive 0: uses KHR_draco_mesh_compression; install the DracoPy package",
    ):
        load_gltf(path)


def _broken(g, tmp_path, edit, name="bad.gltf"):
    edit(g.doc)
    return g.save_gltf(tmp_path / name)


@pytest.mark.parametrize(
    "edit, error, message",
    [
        (lambda d: d["accessors"][0].update(count=4), MeshFormatError,
         "mesh 0 ('m') primitive 0: POSITION: accessor 0: needs bytes [0, 48) of bufferView 0, which has 36"),
        (lambda d: d["bufferViews"][0].update(byteLength=400), MeshFormatError,
         "bufferView 0 spans bytes [0, 400) of buffer 0, which has"),
        (lambda d: d["accessors"][2].update(byteOffset=2, count=3), MeshFormatError, "accessor 2: needs bytes [2, 8)"),
        (lambda d: d["meshes"][0]["primitives"][0].update(indices=9), MeshFormatError,
         "indices: accessors index 9 out of range (3 accessors)"),
        (lambda d: d["meshes"][0]["primitives"][0].update(mode=9), MeshFormatError, "primitive 0: unknown mode 9"),
        (lambda d: d["meshes"][0]["primitives"][0]["attributes"].pop("POSITION"), MeshFormatError,
         "no POSITION attribute"),
        (lambda d: d["accessors"][0].update(componentType=5130), MeshFormatError,
         "accessor 0: unsupported componentType 5130"),
        (lambda d: d["accessors"][2].update(componentType=5126, count=1), MeshFormatError,
         "indices: accessor 2: indices must be SCALAR integers, got SCALAR of componentType 5126"),
        (lambda d: d["accessors"][2].update(count=2), MeshFormatError, "2 indices, not a multiple of 3"),
        (lambda d: d["accessors"][1].update(type="VEC3", count=2), MeshFormatError,
         "TEXCOORD_0 has shape (2, 3), expected (3, 2)"),
        (lambda d: d.update(extensionsRequired=["EXT_meshopt_compression"]), MeshFormatError,
         "requires EXT_meshopt_compression, which sampeff cannot decode"),
        (lambda d: d["buffers"][0].update(uri="gone.bin"), MeshFormatError, "buffer 0: file 'gone.bin' not found"),
        (lambda d: d["nodes"][0].update(children=[0]), MeshFormatError, "node hierarchy has a cycle"),
        (lambda d: d["nodes"][0].update(rotation=[0, 0, 0, 0]), MeshFormatError,
         "node 0: rotation: the quaternion is zero"),
        (lambda d: d["nodes"][0].update(matrix=[1, 2]), MeshFormatError,
         "node 0: matrix: expected 16 finite numbers, got [1, 2]"),
        (lambda d: d["nodes"].extend([{"children": [0], "scale": [1e200] * 3}, {"children": [1], "scale": [1e200] * 3}])
         or d["scenes"][0].update(nodes=[2]), MeshFormatError, "node 1: transform overflows"),
        (lambda d: d["accessors"][0].update(count="3"), MeshFormatError,
         "POSITION: accessor 0: count must be a non-negative integer, got '3'"),
        (lambda d: d["meshes"][0].update(primitives={}), MeshFormatError,
         "mesh 0 ('m'): primitives must be an array, got {}"),
        (lambda d: d["meshes"][0]["primitives"][0].update(material=-1), MeshFormatError,
         "primitive 0: material must be a non-negative integer, got -1"),
        (lambda d: d.update(accessors={}), MeshFormatError, "document: accessors must be an array"),
    ],
)  # fmt: skip
def test_gltf_errors_name_mesh_primitive_accessor(tmp_path, edit, error, message):
    g = small_gltf()
    uri_edit = "gone.bin" in message
    path = g.save_gltf(tmp_path / "bad.gltf")
    doc = json.loads(path.read_text())
    edit(doc)
    if not uri_edit:
        doc["buffers"][0]["uri"] = "mesh.bin"
    path.write_text(json.dumps(doc))
    with pytest.raises(error, match=re.escape(message)):
        load_gltf(path)


def test_gltf_index_out_of_range_and_nan(tmp_path):
    g = small_gltf()
    g.bin[36 + 24 + 4 : 36 + 24 + 6] = struct.pack("<H", 7)
    with pytest.raises(
        MeshFormatError,
        match=re.escape("mesh 0 ('m') primitive 0: indices[2] = 7 out of range (3 vertices)"),
    ):
        load_gltf(g.save_glb(tmp_path / "idx.glb"))
    g = small_gltf()
    g.bin[12:16] = struct.pack("<f", float("nan"))
    with pytest.raises(
        InvalidMeshError,
        match=re.escape("primitive 0: POSITION[1] = [nan, 0.0, 0.0] is not finite"),
    ):
        load_gltf(g.save_glb(tmp_path / "nan.glb"))


def test_gltf_container_errors(tmp_path):
    g = small_gltf()
    good = g.save_glb(tmp_path / "good.glb").read_bytes()
    cases = {
        "magic.glb": (b"glTX" + good[4:], "not a GLB file (magic b'glTX', expected b'glTF')"),
        "short.glb": (good[:8], "truncated GLB header (8 bytes)"),
        "cut.glb": (
            good[:-10],
            f"truncated GLB: header says {len(good)} bytes, file has {len(good) - 10}",
        ),
        "version.glb": (good[:4] + struct.pack("<I", 1) + good[8:], "GLB version 1"),
    }
    for name, (data, message) in cases.items():
        with pytest.raises(MeshFormatError, match=re.escape(message)):
            load_gltf(write(tmp_path / name, data))
    write(tmp_path / "bad.gltf", "{not json")
    with pytest.raises(MeshFormatError, match=r"bad\.gltf: invalid glTF JSON"):
        load_mesh(tmp_path / "bad.gltf")
    with pytest.raises(
        MeshFormatError, match=r"buffer 0: expected 10000 bytes \(byteLength\), got 68"
    ):
        load_gltf(g.save_glb(tmp_path / "len.glb", byte_length=10_000))


def test_gltf_quaternion_normalized_with_a_note(tmp_path):
    g = small_gltf()
    g.doc["nodes"][0]["rotation"] = [0, 0, 2, 0]  # 180° about z, length 2
    m = load_gltf(g.save_glb(tmp_path / "q.glb"))
    assert np.allclose(m.vertices, [[0, 0, 0], [-1, 0, 0], [0, -1, 0]], atol=1e-15)
    assert "rotation quaternion of length 2 normalized" in m.notes


def _rotation(axis, angle):
    """Rodrigues' rotation matrix and the unit quaternion (x, y, z, w) of the same rotation."""
    axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    r = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    return r, np.r_[np.sin(angle / 2) * axis, np.cos(angle / 2)]


@pytest.mark.parametrize("length", [1 + 1e-7, 1 - 3e-7, 2.0, 0.25])
def test_gltf_quaternion_off_unit_length_is_always_normalized(tmp_path, length):
    """A quaternion of length s is a rotation and a scale s²: exporters write them ~1e-7
    off (they were taken as they came below 1e-6).  The node matrix is a pure rotation
    to rounding, the one of the unit quaternion; a note only beyond 1e-6."""
    from sampeff.io._gltf import _node_matrix

    want, q = _rotation([1.0, -2.0, 0.5], 0.7)
    notes = []
    m = _node_matrix({"rotation": (q * length).tolist()}, notes)
    r = m[:3, :3]
    assert np.abs(r.T @ r - np.eye(3)).max() < 1e-15
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-15)
    assert np.abs(r - want).max() < 1e-15
    assert notes == ([] if abs(length - 1) < 1e-6 else [
        f"rotation quaternion of length {length:.6g} normalized"])
    # through the loader: the triangle keeps its edge lengths (float32 corners, as stored)
    g = small_gltf()
    g.doc["nodes"][0]["rotation"] = (q * length).tolist()
    mesh = load_gltf(g.save_glb(tmp_path / "q.glb"))
    e = mesh.vertices[1:] - mesh.vertices[0]
    np.testing.assert_allclose(np.linalg.norm(e, axis=1), [1.0, 1.0], rtol=1e-15)
    np.testing.assert_allclose(mesh.vertices, [[0, 0, 0], want[:, 0], want[:, 1]], atol=1e-15)


def test_gltf_missing_texture_image_is_a_note(tmp_path):
    g = small_gltf()
    tex = g.image("skin", uri="textures/skin%20tone.png")
    g.doc["meshes"][0]["primitives"][0]["material"] = g.material("M", tex)
    m = load_gltf(g.save_gltf(tmp_path / "s.gltf"))
    assert m.textures[0].name == "skin" and m.textures[0].size is None
    assert m.textures[0].image == str(tmp_path / "textures" / "skin tone.png")
    assert any("'skin'" in n and "not found" in n for n in m.notes)
    (tmp_path / "textures").mkdir()
    make_png(tmp_path / "textures" / "skin tone.png", (4, 2))
    assert load_gltf(tmp_path / "s.gltf").textures[0].size == (4, 2)
