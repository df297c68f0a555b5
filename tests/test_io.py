"""Loaders and writers of sampeff.io, each checked corner by corner against an
independent decode of the same file (a slow line parser for OBJ, struct/json
for glTF and PLY) and against libigl / pymeshlab where those are right.

Every fixture is generated in ``tmp_path``.
"""

import base64
import json
import os
import re
import stat
import struct
import sys

import igl
import numpy as np
import pymeshlab
import pytest
from PIL import Image
from scipy.spatial.transform import Rotation

from sampeff.errors import InvalidMeshError, MeshFormatError, MissingUVError
from sampeff.io import (
    SUPPORTED_SUFFIXES,
    load_gltf,
    load_mesh,
    load_obj,
    load_ply,
    save_mesh,
    write_atomic,
)
from sampeff.io import _obj
from sampeff.mesh import Texture, make_uvmesh

# --------------------------------------------------------------------------- helpers


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


def corners(mesh):
    """Per-corner positions (n, 3, 3) and UVs (n, 3, 2) of a loaded mesh."""
    return mesh.vertices[mesh.faces], mesh.uv[mesh.uv_faces]


def assert_same_corners(mesh, positions, uvs):
    got_p, got_uv = corners(mesh)
    assert got_p.shape == np.shape(positions)
    assert np.array_equal(got_p, positions)
    assert np.array_equal(got_uv, uvs)


def seamed_grid(n, rng):
    """An n×n grid cut into 4 UV charts: vt indexed differently from v (seams)."""
    xs = np.linspace(0.0, 1.0, n + 1)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    v = np.stack([gx.ravel(), gy.ravel(), rng.random(gx.size)], axis=1)
    vid = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    half = n // 2
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    chart = (i >= half) * 2 + (j >= half)
    vt_id = np.full((4, n + 1, n + 1), -1)
    vt, base = [], 0
    for c in range(4):
        r = np.arange(0, half + 1) if c < 2 else np.arange(half, n + 1)
        s = np.arange(0, half + 1) if c % 2 == 0 else np.arange(half, n + 1)
        ii, jj = np.meshgrid(r, s, indexing="ij")
        vt_id[c, ii, jj] = base + np.arange(ii.size).reshape(ii.shape)
        vt.append(np.stack([ii.ravel() / n + 0.01 * c, jj.ravel() / n * 0.9 + rng.random(ii.size) * 1e-3], 1))
        base += ii.size
    quad = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
    f = np.stack([vid[a, b] for a, b in quad], -1).reshape(-1, 4)
    ft = np.stack([vt_id[chart, a, b] for a, b in quad], -1).reshape(-1, 4)
    return v, np.concatenate(vt), f, ft


def fmt_float(x):
    return repr(float(x))


def streamed_obj(v, vt, faces, face_vt, rng, *, negative=0.5, mtl=None, materials=None, styles=2):
    """OBJ text that emits v/vt lines just before the faces that need them, with a
    random share of negative (relative) indices and random corner formats."""
    lines = [f"mtllib {mtl}"] if mtl else []
    n_v = n_vt = 0
    current = None
    for k, (f, ft) in enumerate(zip(faces, face_vt)):
        while n_v <= max(f):
            lines.append("v " + " ".join(map(fmt_float, v[n_v])))
            n_v += 1
        if ft is not None:
            while n_vt <= max(ft):
                lines.append("vt " + " ".join(map(fmt_float, vt[n_vt])))
                n_vt += 1
        if materials is not None and materials[k] != current:
            current = materials[k]
            lines.append(f"usemtl {current}")
        rel = rng.random() < negative
        vi = [a - n_v if rel else a + 1 for a in f]
        if ft is None:
            style = rng.integers(2)
            cs = [f"{a}" if style == 0 else f"{a}//{a}" for a in vi]
        else:
            ti = [b - n_vt if rel else b + 1 for b in ft]
            style = rng.integers(styles)
            cs = [f"{a}/{b}" if style == 0 else f"{a}/{b}/1" for a, b in zip(vi, ti)]
        lines.append("f " + " ".join(cs))
    lines.append("vn 0 0 1")
    return "\n".join(lines) + "\n"


def oracle_obj(path):
    """A slow, independent OBJ reader: per-triangle corner positions, UVs and material.

    Returns (positions (n,3,3), uvs (n,3,2), materials list, n_polygons, n_faces_without_uv).
    """
    text = path.read_bytes().decode("utf-8")
    text = text.lstrip("\ufeff").replace("\\\r\n", " ").replace("\\\n", " ")
    v, vt, pending, material = [], [], [], None
    for raw in text.splitlines():
        words = raw.split("#")[0].split()
        if not words:
            continue
        if words[0] == "v":
            v.append([float(x) for x in words[1:4]])
        elif words[0] == "vt":
            vt.append([float(x) for x in words[1:3]])
        elif words[0] == "usemtl":
            material = " ".join(words[1:]) or None
        elif words[0] == "f":
            face = []
            for c in words[1:]:
                parts = c.split("/")
                a = int(parts[0])
                b = int(parts[1]) if len(parts) > 1 and parts[1] else None
                a = a - 1 if a > 0 else len(v) + a
                if b is not None:
                    b = b - 1 if b > 0 else len(vt) + b
                face.append((a, b))
            pending.append((face, material))
    pos, uvs, mats, n_poly, n_without = [], [], [], 0, 0
    for face, material in pending:
        if face[0][1] is None:
            n_without += 1
            continue
        n_poly += len(face) > 3
        for k in range(1, len(face) - 1):
            tri = (face[0], face[k], face[k + 1])
            pos.append([v[a] for a, _ in tri])
            uvs.append([vt[b] for _, b in tri])
            mats.append(material)
    return np.array(pos), np.array(uvs), mats, n_poly, n_without


def write(path, text):
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return path


def face_material_names(mesh):
    return [mesh.textures[t].materials[0] if mesh.textures[t].materials else None
            for t in mesh.face_texture]  # fmt: skip


# --------------------------------------------------------------------------- OBJ


def test_obj_seams_and_negative_indices_match_oracle(tmp_path, rng):
    v, vt, quads, quad_vt = seamed_grid(12, rng)
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    tris_vt = np.concatenate([quad_vt[:, [0, 1, 2]], quad_vt[:, [0, 2, 3]]])
    path = write(tmp_path / "seams.obj", streamed_obj(v, vt, tris, tris_vt, rng))
    m = load_obj(path)
    pos, uvs, _, n_poly, n_without = oracle_obj(path)
    assert_same_corners(m, pos, uvs)
    assert (m.n_polygons, m.n_faces_without_uv, m.notes) == (0, 0, ())
    assert len(m.uv) == len(vt) > len(v) == m.n_vertices  # nothing welded or split
    assert m.source == str(path)
    # libigl resolves relative indices too, but needs one corner format in the file
    path = write(tmp_path / "seams_vvt.obj", streamed_obj(v, vt, tris, tris_vt, rng, styles=1))
    V, TC, _, F, FTC, _ = igl.readOBJ(str(path))
    m = load_obj(path)
    assert np.array_equal(m.vertices, V) and np.array_equal(m.uv, TC)
    assert np.array_equal(m.faces, F) and np.array_equal(m.uv_faces, FTC)


def test_obj_polygons_fan_triangulated_and_counted(tmp_path, rng):
    v, vt, quads, quad_vt = seamed_grid(6, rng)
    faces = [list(q) for q in quads[:10]] + [list(quads[10]) + [len(v) - 1]]
    face_vt = [list(q) for q in quad_vt[:10]] + [list(quad_vt[10]) + [len(vt) - 1]]
    path = write(tmp_path / "quads.obj", streamed_obj(v, vt, faces, face_vt, rng))
    m = load_obj(path)
    pos, uvs, _, n_poly, _ = oracle_obj(path)
    assert_same_corners(m, pos, uvs)
    assert m.n_polygons == n_poly == 11 and m.n_faces == 10 * 2 + 3
    assert m.notes == ("11 polygons fan-triangulated into 23 triangles",)


def test_obj_small_slices_match_one_slice(tmp_path, rng, monkeypatch):
    """Slice boundaries cut v/vt/f runs, usemtl groups and relative indices."""
    v, vt, quads, quad_vt = seamed_grid(10, rng)
    mats = [f"m{k // 37 % 3}" for k in range(len(quads))]
    text = streamed_obj(v, vt, quads, quad_vt, rng, materials=mats)
    path = write(tmp_path / "sliced.obj", text)
    whole = load_obj(path)
    monkeypatch.setattr(_obj, "_CHUNK", 97)
    sliced = load_obj(path)
    pos, uvs, omats, _, _ = oracle_obj(path)
    for m in (whole, sliced):
        assert_same_corners(m, pos, uvs)
        assert face_material_names(m) == omats
    assert np.array_equal(whole.face_texture, sliced.face_texture)


def test_obj_line_by_line_path_gives_the_same_mesh(tmp_path, rng, monkeypatch):
    v, vt, quads, quad_vt = seamed_grid(8, rng)
    path = write(tmp_path / "m.obj", streamed_obj(v, vt, quads, quad_vt, rng))
    fast = load_obj(path)
    monkeypatch.setattr(_obj, "_parse_faces", lambda block, off: None)
    monkeypatch.setattr(_obj, "_parse_coords", lambda *args: None)
    slow = load_obj(path)
    for name in ("vertices", "faces", "uv", "uv_faces", "face_texture"):
        assert np.array_equal(getattr(fast, name), getattr(slow, name)), name
    assert fast.notes == slow.notes and fast.n_polygons == slow.n_polygons


MESSY_OBJ = (
    "\ufeff# exported by hand\r\n"
    "mtllib none.mtl\r\n"
    "o thing\r\n"
    "g group one\r\n"
    "v 0 0 0 1\r\n"  # w ignored
    "v\t1.5\t0\t0\r\n"  # tabs
    "  v 1 1 0 0.5 0.5 0.5\r\n"  # indented, vertex colours
    "v 0 1 \\\r\n 0\r\n"  # continuation
    "v 2e0 1E+0 -0.0   # trailing comment\r\n"
    "vt 0 0 0\r\n"
    "vt 1 0\r\n"
    "vt 1 1\r\n"
    "vt 0 1\r\n"
    "vn 0 0 1\r\n"
    "vp 0.5\r\n"
    "s 1\r\n"
    "usemtl first\r\n"
    "f 1/1/1 2/2/1 3/3/1 4/4/1\r\n"
    "\r\n"
    "l 1 2\r\n"
    "p 3\r\n"
    "f -4/-4 -3/-3 \\\r\n -1/-2\r\n"
    "something unknown 1 2 3\r\n"
    "s off\r\n"
    "f 1//1 2//1 5//1\r\n"  # no vt: left out
    "\tf 2/2 5/3 3/3 # comment\r\n"
    "usemtl\r\n"
    "f 3/3 4/4 1/1"  # no final newline, back to no material
)


def test_obj_quirks_match_oracle(tmp_path):
    path = write(tmp_path / "messy.obj", MESSY_OBJ)
    m = load_obj(path)
    pos, uvs, mats, n_poly, n_without = oracle_obj(path)
    assert_same_corners(m, pos, uvs)
    assert face_material_names(m) == mats == ["first"] * 4 + [None]
    assert (m.n_polygons, m.n_faces_without_uv) == (n_poly, n_without) == (1, 1)
    assert m.vertices[3].tolist() == [0, 1, 0] and m.n_vertices == 5
    assert "1 of 5 faces have no texture coordinates: left out" in m.notes
    assert any("none.mtl" in n for n in m.notes)


def make_png(path, size, color=(255, 0, 0)):
    Image.new("RGB", size, color).save(path)
    return path


def test_obj_materials_and_texture_sizes(tmp_path, rng):
    (tmp_path / "tex").mkdir()
    make_png(tmp_path / "tex" / "wood grain.png", (64, 32))
    make_png(tmp_path / "metal.png", (16, 128))
    (tmp_path / "broken.png").write_bytes(b"not a png")
    write(tmp_path / "a.mtl", (
        "newmtl wood\nKd 1 1 1\nmap_Kd -s 1 1 1 -o 0 0 0 -bm 1 -clamp on tex/wood grain.png\n"
        "newmtl wood_again\nmap_Kd tex/wood grain.png\n"
        "newmtl plain\nKd 0.5 0.5 0.5\n"
    ))  # fmt: skip
    write(tmp_path / "b.mtl", "newmtl metal\nmap_Kd metal.png\nnewmtl gone\nmap_Kd missing.png\n"
                              "newmtl bad\nmap_Kd broken.png\n")  # fmt: skip
    v, vt, quads, quad_vt = seamed_grid(4, rng)
    names = ["wood", "plain", "wood_again", "metal", "gone", "bad", "nowhere"]
    mats = [None] * 2 + [names[k % 7] for k in range(len(quads) - 2)]
    text = streamed_obj(v, vt, quads, quad_vt, rng, materials=mats, mtl="a.mtl b.mtl")
    path = write(tmp_path / "multi.obj", text)
    m = load_obj(path)
    pos, uvs, omats, _, _ = oracle_obj(path)
    assert_same_corners(m, pos, uvs)
    by_name = {t.name: t for t in m.textures}
    assert set(by_name) == {"default", "wood grain.png", "plain", "metal", "gone", "bad", "nowhere"}
    wood = by_name["wood grain.png"]
    assert wood.materials == ("wood", "wood_again") and wood.size == (64, 32)
    assert wood.image == str(tmp_path / "tex" / "wood grain.png")
    assert by_name["metal"].size == (16, 128)
    assert by_name["plain"] == Texture("plain", None, None, ("plain",))
    assert by_name["gone"].size is None and by_name["bad"].size is None
    assert by_name["default"].materials == ()
    # per face: the texture of the face's material
    expected = [{"wood": "wood grain.png", "wood_again": "wood grain.png"}.get(n, n) or "default"
                for n in omats]  # fmt: skip
    assert [m.textures[t].name for t in m.face_texture] == expected
    notes = " | ".join(m.notes)
    assert "'missing.png'" in notes and "not found" in notes
    assert "'broken.png' unreadable" in notes
    assert "'nowhere' not defined" in notes


def test_obj_missing_uv(tmp_path):
    write(tmp_path / "novt.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(MissingUVError, match=r"novt\.obj: no texture coordinates \(vt lines\).*sampeff unwrap"):
        load_mesh(tmp_path / "novt.obj")
    write(tmp_path / "unused.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1 2 3\nf 1//1 2//1 3//1\n")
    with pytest.raises(MissingUVError, match=r"none of the 2 faces has texture coordinates"):
        load_obj(tmp_path / "unused.obj")
    with pytest.raises(MissingUVError, match=r"uv_set=1: OBJ files have a single set"):
        load_obj(tmp_path / "unused.obj", uv_set=1)


HEAD = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"


@pytest.mark.parametrize(
    "body, error, message",
    [
        ("f 1/1 2/2\n", MeshFormatError, "bad.obj:8: face 1: expected at least 3 corners, got 2"),
        ("f\n", MeshFormatError, "bad.obj:8: face 1: expected at least 3 corners, got 0"),
        ("f 1/1 2/2 0/3\n", InvalidMeshError, "bad.obj:8: face 1: vertex index 0 (OBJ indices start at 1)"),
        ("f 1/1 2/2 3/0\n", InvalidMeshError, "bad.obj:8: face 1: texture coordinate index 0"),
        ("f 1/1 2/2 9/3\n", InvalidMeshError, "bad.obj:8: face 1: vertex index 9 out of range (3 vertices)"),
        ("f 1/1 2/2 3/4\n", InvalidMeshError, "bad.obj:8: face 1: texture coordinate index 4 out of range (3 texture coordinates)"),
        ("f 1/1 2/2 -4/3\n", InvalidMeshError, "bad.obj:8: face 1: vertex index -4 out of range (3 vertices so far)"),
        ("f 1/1 2/2 3/-7\n", InvalidMeshError, "bad.obj:8: face 1: texture coordinate index -7 out of range (3 texture coordinates so far)"),
        ("f 1/1 2/2 3.5/3\n", MeshFormatError, "bad.obj:8: face 1: cannot parse corner '3.5/3'"),
        ("f 1/1 2/2 3/\n", MeshFormatError, "bad.obj:8: face 1: cannot parse corner '3/'"),
        ("f 1/1 2/2 3///3\n", MeshFormatError, "bad.obj:8: face 1: cannot parse corner '3///3'"),
        ("f 1/1 2 3/3\n", MeshFormatError, "bad.obj:8: face 1: mixes corners with and without texture coordinates"),
        ("f 1/1/1 2//1 3/3/1\n", MeshFormatError, "bad.obj:8: face 1: mixes corners"),
        ("v 1 nan 0\n", InvalidMeshError, "bad.obj:8: vertex 3: coordinates [1.0, nan, 0.0] are not finite"),
        ("v 1 1e999 0\n", InvalidMeshError, "bad.obj:8: vertex 3: coordinates [1.0, inf, 0.0] are not finite"),
        ("vt 0 inf\n", InvalidMeshError, "bad.obj:8: texture coordinate 3: coordinates [0.0, inf] are not finite"),
        ("v 1 2\n", MeshFormatError, "bad.obj:8: vertex 3: expected 3 numbers, got 2"),
        ("vt 0.5\n", MeshFormatError, "bad.obj:8: texture coordinate 3: expected 2 numbers, got 1"),
        ("v 1 2 3x\n", MeshFormatError, "bad.obj:8: vertex 3: cannot parse '3x'"),
        ("v 1 2 \\\n3x\n", MeshFormatError, "bad.obj:8: vertex 3: cannot parse '3x'"),
        ("\n\\\n\nf 1/1 2/2 9/3\n", InvalidMeshError, "bad.obj:11: face 1: vertex index 9 out of range"),
    ],
)  # fmt: skip
def test_obj_errors_name_file_line_and_face(tmp_path, body, error, message):
    path = write(tmp_path / "bad.obj", HEAD + body)
    with pytest.raises(error, match=re.escape(message)):
        load_obj(path)


def test_obj_no_faces(tmp_path):
    write(tmp_path / "pts.obj", "v 0 0 0\nvt 0 0\n")
    with pytest.raises(InvalidMeshError, match=r"pts\.obj: no faces \(f lines\)"):
        load_obj(tmp_path / "pts.obj")


# --------------------------------------------------------------------------- load_mesh


def test_load_mesh_dispatch_and_path_errors(tmp_path):
    assert SUPPORTED_SUFFIXES == (".obj", ".gltf", ".glb", ".ply")
    write(tmp_path / "UPPER.OBJ", HEAD)
    assert load_mesh(tmp_path / "UPPER.OBJ").n_faces == 1
    with pytest.raises(MeshFormatError, match=r"x\.stl: unsupported mesh format '\.stl'; expected one of \.obj, \.gltf, \.glb, \.ply"):
        load_mesh(tmp_path / "x.stl")
    with pytest.raises(MeshFormatError, match=r"unsupported mesh format '\(no suffix\)'"):
        load_mesh(tmp_path / "noext")
    with pytest.raises(FileNotFoundError, match=r"missing\.obj"):
        load_mesh(tmp_path / "missing.obj")
    (tmp_path / "dir.obj").mkdir()
    with pytest.raises(MeshFormatError, match=r"dir\.obj: is a directory"):
        load_mesh(tmp_path / "dir.obj")


def test_load_mesh_unreadable_file(tmp_path, monkeypatch):
    path = write(tmp_path / "locked.obj", HEAD)
    from sampeff.io import _common

    def denied(file, mode="r", *args, **kwargs):
        raise PermissionError(13, "Permission denied", os.fspath(file))

    monkeypatch.setattr(_common, "open", denied, raising=False)  # also denied to root
    with pytest.raises(PermissionError, match=r"Permission denied: '.*locked\.obj'"):
        load_mesh(path)
