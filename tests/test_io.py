"""Loaders and writers of sampeff.io, each checked corner by corner against an
independent decode of the same file (a slow line parser for OBJ, struct/json
for glTF and PLY) and against libigl / pymeshlab where those are right.

Every fixture is generated in ``tmp_path``.
"""

import base64
import json
import os
import pathlib
import re
import stat
import struct
import sys

import igl
import numpy as np
import pymeshlab
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image
from scipy.spatial.transform import Rotation

from sampeff.errors import InvalidMeshError, MeshFormatError, MissingUVError, SampeffError
from sampeff.io import (
    SUPPORTED_SUFFIXES,
    _obj,
    _objnb,
    load_gltf,
    load_mesh,
    load_obj,
    load_ply,
    save_layout,
    save_mesh,
    write_atomic,
)
from sampeff.mesh import Texture, make_uvmesh

# --------------------------------------------------------------------------- helpers


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


@pytest.fixture(params=["numpy", "numba"])
def obj_engine(request, monkeypatch):
    """Run an OBJ test with the vectorized numpy parser and with the compiled one."""
    monkeypatch.setattr(_obj, "_NUMBA_MIN_BYTES", 1 << 62 if request.param == "numpy" else 0)
    return request.param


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
        vt.append(
            np.stack(
                [ii.ravel() / n + 0.01 * c, jj.ravel() / n * 0.9 + rng.random(ii.size) * 1e-3], 1
            )
        )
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


@pytest.mark.usefixtures("obj_engine")
def test_obj_seams_and_negative_indices_match_oracle(tmp_path, rng):
    v, vt, quads, quad_vt = seamed_grid(12, rng)
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    tris_vt = np.concatenate([quad_vt[:, [0, 1, 2]], quad_vt[:, [0, 2, 3]]])
    path = write(tmp_path / "seams.obj", streamed_obj(v, vt, tris, tris_vt, rng))
    m = load_obj(path)
    pos, uvs, _, n_poly, n_without = oracle_obj(path)
    assert_same_corners(m, pos, uvs)
    assert (m.n_polygons, m.n_faces_without_uv, m.notes) == (n_poly, n_without, ()) == (0, 0, ())
    assert len(m.uv) == len(vt) > len(v) == m.n_vertices  # nothing welded or split
    assert m.source == str(path)
    # libigl resolves relative indices too, but needs one corner format in the file
    path = write(tmp_path / "seams_vvt.obj", streamed_obj(v, vt, tris, tris_vt, rng, styles=1))
    V, TC, _, F, FTC, _ = igl.readOBJ(str(path))
    m = load_obj(path)
    assert np.array_equal(m.vertices, V) and np.array_equal(m.uv, TC)
    assert np.array_equal(m.faces, F) and np.array_equal(m.uv_faces, FTC)


@pytest.mark.usefixtures("obj_engine")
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


@pytest.mark.usefixtures("obj_engine")
def test_obj_faces_without_uv_left_out(tmp_path, rng, monkeypatch):
    v, vt, quads, quad_vt = seamed_grid(6, rng)
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    tris_vt = [None if k % 5 == 0 else list(t) for k, t in
               enumerate(np.concatenate([quad_vt[:, [0, 1, 2]], quad_vt[:, [0, 2, 3]]]))]  # fmt: skip
    path = write(
        tmp_path / "partial.obj",
        streamed_obj(v, vt, tris, tris_vt, rng, materials=["m"] * len(tris)),
    )
    monkeypatch.setattr(_obj, "_CHUNK", 300)  # slices with and without such faces
    m = load_obj(path)
    pos, uvs, _, _, n_without = oracle_obj(path)
    assert_same_corners(m, pos, uvs)
    assert m.n_faces_without_uv == n_without == len(tris) // 5 + 1
    assert m.notes[0] == f"{n_without} of {len(tris)} faces have no texture coordinates: left out"
    assert m.textures[0].name == "m" and not m.face_texture.any()


@pytest.mark.usefixtures("obj_engine")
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


def test_obj_line_by_line_path_gives_the_same_mesh(tmp_path, rng, monkeypatch, obj_engine):
    v, vt, quads, quad_vt = seamed_grid(8, rng)
    path = write(tmp_path / "m.obj", streamed_obj(v, vt, quads, quad_vt, rng))
    fast = load_obj(path)
    monkeypatch.setattr(_obj, "_parse_faces", lambda block, off: None)
    monkeypatch.setattr(_obj, "_parse_coords", lambda *args: None)
    monkeypatch.setattr(_objnb, "face_block", lambda buf, n: (False, None, None, None, None))
    monkeypatch.setattr(_objnb, "coord_block", lambda *args: (False, None, None))
    slow = load_obj(path)
    for name in ("vertices", "faces", "uv", "uv_faces", "face_texture"):
        assert np.array_equal(getattr(fast, name), getattr(slow, name)), name
    assert fast.notes == slow.notes and fast.n_polygons == slow.n_polygons


@pytest.mark.parametrize("style", ["mixed", "repr"])
def test_obj_decimals_parse_exactly(tmp_path, rng, obj_engine, style):
    """Every way of writing a decimal, against Python's correctly rounded float().

    "mixed" has a few decimals beyond the compiled parser's fast path (reparsed
    one by one), "repr" mostly such (the slice goes to np.fromstring)."""
    n = 900 if style == "repr" else 600  # repr: more than 256 lines, the kernel gives up early
    x = rng.normal(size=n) * 10.0 ** rng.integers(
        -30 if style == "repr" else -3, 30 if style == "repr" else 7, n
    )
    words = []
    for k, value in enumerate(x):
        if style == "repr":
            words.append(repr(float(value)))
            continue
        form = ["%.6f", "%.3e", "%g", "%+.9E", "%.0f", "%.1f"][k % 6]
        words.append(form % value)
    words += ["-0.0", ".5", "5.", "+1", "1e-300", "4.9e-324", "1.7976931348623157e308",
              "0.1234567890123456789012345", "123456789012345678901234567890", "1e0000005",
              "9007199254740993", "2.2250738585072011e-308", "0.000000000000000000000001"]  # fmt: skip
    words += ["0"] * (-len(words) % 3)
    lines = ["v " + " ".join(words[i : i + 3]) for i in range(0, len(words), 3)]
    text = "\n".join(lines) + "\nvt 0 0\nf 1/1 2/1 3/1\n"
    m = load_obj(write(tmp_path / "num.obj", text))
    assert np.array_equal(m.vertices.ravel(), [float(w) for w in words])
    assert np.array_equal(np.signbit(m.vertices.ravel()), [w.startswith("-") for w in words])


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


@pytest.mark.usefixtures("obj_engine")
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


@pytest.mark.usefixtures("obj_engine")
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
    assert set(by_name) == {
        "default",
        "wood grain.png",
        "plain",
        "metal",
        "gone",
        "bad",
        "nowhere",
    }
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


@pytest.mark.usefixtures("obj_engine")
def test_obj_missing_uv(tmp_path):
    write(tmp_path / "novt.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(
        MissingUVError, match=r"novt\.obj: no texture coordinates \(vt lines\).*sampeff unwrap"
    ):
        load_mesh(tmp_path / "novt.obj")
    write(
        tmp_path / "unused.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1 2 3\nf 1//1 2//1 3//1\n"
    )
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
@pytest.mark.usefixtures("obj_engine")
def test_obj_errors_name_file_line_and_face(tmp_path, body, error, message):
    path = write(tmp_path / "bad.obj", HEAD + body)
    with pytest.raises(error, match=re.escape(message)):
        load_obj(path)


@pytest.mark.usefixtures("obj_engine")
def test_obj_no_faces(tmp_path):
    write(tmp_path / "pts.obj", "v 0 0 0\nvt 0 0\n")
    with pytest.raises(InvalidMeshError, match=r"pts\.obj: no faces \(f lines\)"):
        load_obj(tmp_path / "pts.obj")


# --------------------------------------------------------------------------- load_mesh


def test_load_mesh_dispatch_and_path_errors(tmp_path):
    assert SUPPORTED_SUFFIXES == (".obj", ".gltf", ".glb", ".ply")
    write(tmp_path / "UPPER.OBJ", HEAD)
    assert load_mesh(tmp_path / "UPPER.OBJ").n_faces == 1
    with pytest.raises(
        MeshFormatError,
        match=r"x\.stl: unsupported mesh format '\.stl'; expected one of \.obj, \.gltf, \.glb, \.ply",
    ):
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

    monkeypatch.setattr(_common, "open_input", denied)  # also denied to root
    with pytest.raises(PermissionError, match=r"Permission denied: '.*locked\.obj'"):
        load_mesh(path)


# --------------------------------------------------------------------------- glTF

_PACK = {5126: "f", 5121: "B", 5123: "H", 5125: "I", 5120: "b", 5122: "h"}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}


class GltfBuilder:
    """Writes glTF buffers with struct, independently of the loader's numpy decoding."""

    def __init__(self):
        self.bin = bytearray()
        self.doc = {"asset": {"version": "2.0"}, "buffers": [{}], "bufferViews": [],
                    "accessors": [], "meshes": [], "nodes": [], "scenes": [], "scene": 0}  # fmt: skip

    def view(self, raw, stride=None):
        self.bin += b"\0" * (-len(self.bin) % 4)
        view = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(raw)}
        if stride:
            view["byteStride"] = stride
        self.bin += raw
        self.doc["bufferViews"].append(view)
        return len(self.doc["bufferViews"]) - 1

    def accessor(self, rows, ctype, atype, *, normalized=False, stride=None, view=True, **extra):
        n = _NCOMP[atype]
        acc = {"componentType": ctype, "type": atype, "count": len(rows), **extra}
        if normalized:
            acc["normalized"] = True
        if view:
            size = struct.calcsize("<" + _PACK[ctype] * n)
            raw = b"".join(struct.pack("<" + _PACK[ctype] * n, *(r if n > 1 else [r]))
                           + b"\0" * ((stride or size) - size) for r in rows)  # fmt: skip
            acc["bufferView"] = self.view(raw, stride)
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def image(self, name, *, uri=None, png=None):
        images = self.doc.setdefault("images", [])
        image = {"name": name}
        if uri is not None:
            image["uri"] = uri
        else:
            image["bufferView"], image["mimeType"] = self.view(png), "image/png"
        images.append(image)
        self.doc.setdefault("textures", []).append({"source": len(images) - 1})
        return len(self.doc["textures"]) - 1

    def material(self, name, texture=None):
        mat = {"name": name}
        if texture is not None:
            mat["pbrMetallicRoughness"] = {"baseColorTexture": {"index": texture}}
        self.doc.setdefault("materials", []).append(mat)
        return len(self.doc["materials"]) - 1

    def save_gltf(self, path, bin_name="mesh.bin", *, data_uri=False):
        doc = json.loads(json.dumps(self.doc))
        doc["buffers"][0]["byteLength"] = len(self.bin)
        if data_uri:
            doc["buffers"][0]["uri"] = (
                "data:application/octet-stream;base64," + base64.b64encode(self.bin).decode()
            )
        else:
            (path.parent / bin_name).write_bytes(self.bin)
            doc["buffers"][0]["uri"] = bin_name.replace(" ", "%20")
        path.write_text(json.dumps(doc))
        return path

    def save_glb(self, path, byte_length=None):
        doc = json.loads(json.dumps(self.doc))
        doc["buffers"][0]["byteLength"] = len(self.bin) if byte_length is None else byte_length
        path.write_bytes(pack_glb(doc, bytes(self.bin)))
        return path


def pack_glb(doc, binary):
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text
    body += struct.pack("<II", len(binary), 0x004E4942) + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def f32(x):
    return np.asarray(x, dtype=np.float32).astype(np.float64)


def png_bytes(size):
    import io

    buf = io.BytesIO()
    Image.new("RGB", size).save(buf, format="PNG")
    return buf.getvalue()


def scene_fixture(tmp_path, rng):
    """Two primitives (indexed + interleaved, normalized UVs), three instances of
    mesh 0 (matrix parent × TRS child, plain) and a mirrored instance of mesh 1."""
    g = GltfBuilder()
    p0 = rng.normal(size=(5, 3)).tolist()
    uv0 = rng.random((5, 2)).tolist()
    idx0 = [0, 1, 2, 2, 3, 4, 4, 1, 0]
    p1 = rng.normal(size=(3, 3)).tolist()
    uv1 = [(0, 65535), (32768, 1), (65535, 12345)]
    make_png(tmp_path / "albedo.png", (32, 16))
    tex_file = g.image("albedo", uri="albedo.png")
    tex_again = g.image("albedo again", uri="albedo.png")  # another image entry, same file
    tex_embedded = g.image("decal", png=png_bytes((8, 4)))
    mat_a, mat_b = g.material("A", tex_file), g.material("B", tex_again)
    mat_c = g.material("C", tex_embedded)
    prim0 = {"attributes": {"POSITION": g.accessor(p0, 5126, "VEC3"),
                            "TEXCOORD_0": g.accessor(uv0, 5126, "VEC2")},
             "indices": g.accessor(idx0, 5123, "SCALAR"), "material": mat_a}  # fmt: skip
    # interleaved: positions and uvs in one bufferView with byteStride 16
    raw = b"".join(struct.pack("<3f", *p) + struct.pack("<2H", *t) for p, t in zip(p1, uv1))
    view = g.view(raw, stride=16)
    g.doc["accessors"] += [
        {"bufferView": view, "componentType": 5126, "type": "VEC3", "count": 3},
        {"bufferView": view, "byteOffset": 12, "componentType": 5123, "type": "VEC2",
         "count": 3, "normalized": True},
    ]  # fmt: skip
    n = len(g.doc["accessors"])
    prim1 = {"attributes": {"POSITION": n - 2, "TEXCOORD_0": n - 1}, "material": mat_b}
    prim2 = {"attributes": {"POSITION": g.accessor(p1, 5126, "VEC3"),
                            "TEXCOORD_0": g.accessor(uv0[:3], 5126, "VEC2")}, "material": mat_c}  # fmt: skip
    g.doc["meshes"] = [{"name": "body", "primitives": [prim0, prim1]}, {"primitives": [prim2]}]
    parent = np.array([[0, -2, 0, 1], [2, 0, 0, 2], [0, 0, 2, 3], [0, 0, 0, 1.0]])
    q = Rotation.random(random_state=7).as_quat()  # x, y, z, w
    g.doc["nodes"] = [
        {"matrix": parent.T.reshape(-1).tolist(), "children": [1]},
        {"mesh": 0, "rotation": q.tolist(), "translation": [0.5, -1, 2], "scale": [1, 3, 0.5]},
        {"mesh": 0},
        {"mesh": 1, "scale": [-1, 1, 1]},
    ]
    g.doc["scenes"] = [{"nodes": [0, 2, 3]}]
    child = np.eye(4)
    child[:3, :3] = Rotation.from_quat(q).as_matrix() @ np.diag([1, 3, 0.5])
    child[:3, 3] = [0.5, -1, 2]
    world = [parent @ child, np.eye(4)]
    # expected per-corner arrays, computed from the values written
    tri0 = np.array(idx0).reshape(-1, 3)
    uv0e = f32(uv0) * [1, -1] + [0, 1]
    uv1e = np.array(uv1) / 65535.0 * [1, -1] + [0, 1]
    exp_p, exp_uv, exp_tex = [], [], []
    for w in world:
        for pts, tri, uv, tex in (
            (p0, tri0, uv0e, "albedo"),
            (p1, np.array([[0, 1, 2]]), uv1e, "albedo"),
        ):
            xyz = f32(pts) @ w[:3, :3].T + w[:3, 3]
            exp_p.append(xyz[tri])
            exp_uv.append(uv[tri])
            exp_tex += [tex] * len(tri)
    mirrored = np.array([[0, 2, 1]])  # winding reversed under the mirror
    exp_p.append((f32(p1) * [-1, 1, 1])[mirrored])
    exp_uv.append((f32(uv0[:3]) * [1, -1] + [0, 1])[mirrored])
    exp_tex.append("decal")
    return g, np.concatenate(exp_p), np.concatenate(exp_uv), exp_tex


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


def draco_glb(tmp_path, rng, name="draco.glb"):
    import DracoPy

    v, _, quads, _ = seamed_grid(4, rng)
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    tex = rng.random((len(v), 2))
    blob = DracoPy.encode(v, faces, tex_coord=tex, quantization_bits=16, preserve_order=True)
    decoded = DracoPy.decode(blob)
    ids = {
        a["attribute_type"]: a["unique_id"] for a in decoded.attributes
    }  # 0 position, 3 texcoord
    g = GltfBuilder()
    view = g.view(blob)
    pos = g.accessor([(0, 0, 0)] * len(v), 5126, "VEC3", view=False)
    uv = g.accessor([(0, 0)] * len(v), 5126, "VEC2", view=False)
    idx = g.accessor([0] * faces.size, 5125, "SCALAR", view=False)
    ext = {"bufferView": view, "attributes": {"POSITION": ids[0], "TEXCOORD_0": ids[3]}}
    g.doc["meshes"] = [{"primitives": [{"attributes": {"POSITION": pos, "TEXCOORD_0": uv}, "indices": idx,
                                        "extensions": {"KHR_draco_mesh_compression": ext}}]}]  # fmt: skip
    g.doc["extensionsUsed"] = g.doc["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    g.doc["nodes"] = [{"mesh": 0}]
    g.doc["scenes"] = [{"nodes": [0]}]
    return g.save_glb(tmp_path / name), decoded, v, tex, faces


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


def small_gltf():
    g = GltfBuilder()
    prim = {"attributes": {"POSITION": g.accessor([(0, 0, 0), (1, 0, 0), (0, 1, 0)], 5126, "VEC3"),
                           "TEXCOORD_0": g.accessor([(0, 0), (1, 0), (0, 1)], 5126, "VEC2")},
            "indices": g.accessor([0, 1, 2], 5123, "SCALAR")}  # fmt: skip
    g.doc["meshes"] = [{"name": "m", "primitives": [prim]}]
    g.doc["nodes"] = [{"mesh": 0}]
    g.doc["scenes"] = [{"nodes": [0]}]
    return g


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


# --------------------------------------------------------------------------- PLY

_PLY_TYPES = {"float": "f", "double": "d", "uchar": "B", "char": "b", "ushort": "H", "short": "h",
              "int": "i", "uint": "I"}  # fmt: skip


def num(x):
    return str(x) if isinstance(x, int | np.integer) else repr(float(x))


def write_ply(path, fmt, elements, comments=()):
    """PLY writer for tests: ``elements`` = [(name, [(prop, type or (count_t, item_t))], rows)]."""
    head = ["ply", f"format {fmt} 1.0", *[f"comment {c}" for c in comments]]
    for name, props, rows in elements:
        head.append(f"element {name} {len(rows)}")
        for prop, kind in props:
            head.append(f"property list {kind[0]} {kind[1]} {prop}" if isinstance(kind, tuple)
                        else f"property {kind} {prop}")  # fmt: skip
    head.append("end_header")
    out = ("\n".join(head) + "\n").encode()
    end = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(fmt)
    for _, props, rows in elements:
        for row in rows:
            if end is None:
                words = []
                for (_, kind), value in zip(props, row):
                    words += (
                        [str(len(value)), *map(num, value)]
                        if isinstance(kind, tuple)
                        else [num(value)]
                    )
                out += (" ".join(words) + "\n").encode()
                continue
            for (_, kind), value in zip(props, row):
                if isinstance(kind, tuple):
                    out += struct.pack(end + _PLY_TYPES[kind[0]], len(value))
                    out += struct.pack(end + _PLY_TYPES[kind[1]] * len(value), *value)
                else:
                    out += struct.pack(end + _PLY_TYPES[kind], value)
    path.write_bytes(out)
    return path


def ply_fixture(rng, *, per_face, polygons=False):
    """Vertices with normals and colours around the UVs, faces (some quads) and an
    extra element; returns (elements, expected corner positions, expected corner UVs)."""
    n = 9
    pos = f32(rng.normal(size=(n, 3)))
    st = f32(rng.random((n, 2)))
    faces = [[0, 1, 2], [2, 1, 3], [3, 4, 5], [5, 6, 7], [7, 8, 0]]
    if polygons:
        faces[1], faces[3] = [2, 1, 3, 4], [5, 6, 7, 8, 0]
    vprops = [("x", "float"), ("nx", "float"), ("y", "float"), ("z", "double"), ("red", "uchar")]
    vrows = [(p[0], 0.0, p[1], p[2], 7) for p in pos]
    if not per_face:
        vprops += [("s", "float"), ("t", "float")]
        vrows = [r + tuple(uv) for r, uv in zip(vrows, st)]
    fprops = [("flags", "uchar"), ("vertex_indices", ("uchar", "int"))]
    corner_uv = [[tuple(f32(rng.random(2))) for _ in f] for f in faces]
    frows = [(1, tuple(f)) for f in faces]
    if per_face:
        fprops.append(("texcoord", ("uchar", "float")))
        frows = [r + (tuple(x for uv in cu for x in uv),) for r, cu in zip(frows, corner_uv)]
    fprops.append(("quality", "double"))
    frows = [r + (0.5,) for r in frows]
    elements = [("vertex", vprops, vrows), ("face", fprops, frows),
                ("edge", [("vertex1", "int"), ("vertex2", "int")], [(0, 1), (1, 2)])]  # fmt: skip
    exp_p, exp_uv = [], []
    for f, cu in zip(faces, corner_uv):
        for k in range(1, len(f) - 1):
            tri = [0, k, k + 1]
            exp_p.append(pos[[f[i] for i in tri]])
            exp_uv.append(np.array([cu[i] for i in tri]) if per_face else st[[f[i] for i in tri]])
    return elements, np.array(exp_p), np.array(exp_uv)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
@pytest.mark.parametrize("per_face", [False, True], ids=["vertex_st", "face_texcoord"])
@pytest.mark.parametrize("polygons", [False, True], ids=["triangles", "polygons"])
def test_ply_formats_match_struct_written_values(tmp_path, rng, fmt, per_face, polygons):
    elements, exp_p, exp_uv = ply_fixture(rng, per_face=per_face, polygons=polygons)
    path = write_ply(tmp_path / "m.ply", fmt, elements)
    m = load_mesh(path)
    assert_same_corners(m, exp_p, exp_uv)
    assert m.n_polygons == (2 if polygons else 0)
    n_corners = sum(len(row[1]) for row in elements[1][2])
    assert m.n_vertices == 9 and len(m.uv) == (n_corners if per_face else 9)


def test_ply_cross_checked_with_pymeshlab(tmp_path, rng):
    elements, _, _ = ply_fixture(rng, per_face=True)
    elements = elements[:2]
    elements[0] = (
        "vertex",
        elements[0][1][:1] + elements[0][1][2:4],
        [(r[0], r[2], r[3]) for r in elements[0][2]],
    )
    elements[1] = (
        "face",
        [elements[1][1][1], elements[1][1][2]],
        [(r[1], r[2]) for r in elements[1][2]],
    )
    path = write_ply(tmp_path / "wedge.ply", "binary_little_endian", elements)
    m = load_ply(path)
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(path))
    ref = ms.current_mesh()
    assert np.array_equal(ref.vertex_matrix()[ref.face_matrix()], m.vertices[m.faces])
    assert np.array_equal(ref.wedge_tex_coord_matrix(), m.uv[m.uv_faces].reshape(-1, 2))


def test_ply_texture_files_and_texnumber(tmp_path, rng):
    make_png(tmp_path / "a.png", (20, 10))
    make_png(tmp_path / "b.png", (5, 50))
    pos = rng.random((4, 3)).tolist()
    elements = [
        ("vertex", [("x", "double"), ("y", "double"), ("z", "double"), ("texture_u", "float"),
                    ("texture_v", "float")], [tuple(p) + (0.25, 0.5) for p in pos]),
        ("face", [("vertex_index", ("uchar", "uint")), ("texnumber", "int")],
         [((0, 1, 2), 1), ((0, 2, 3), 0), ((1, 2, 3), 1)]),
    ]  # fmt: skip
    path = write_ply(
        tmp_path / "tex.ply", "ascii", elements, ["TextureFile a.png", "TextureFile b.png"]
    )
    m = load_ply(path)
    assert [(t.name, t.size) for t in m.textures] == [("b.png", (5, 50)), ("a.png", (20, 10))]
    assert m.face_texture.tolist() == [0, 1, 0]
    assert m.textures[0].image == str(tmp_path / "b.png")
    elements[1] = (
        "face",
        [("vertex_index", ("uchar", "uint")), ("texnumber", "int")],
        [((0, 1, 2), 2)],
    )
    with pytest.raises(
        InvalidMeshError, match=r"face 0: texnumber 2 out of range \(2 TextureFile comments\)"
    ):
        load_ply(
            write_ply(
                tmp_path / "bad.ply", "ascii", elements, ["TextureFile a.png", "TextureFile b.png"]
            )
        )


def test_ply_faces_without_texcoord_left_out(tmp_path):
    elements = [
        ("vertex", [("x", "float"), ("y", "float"), ("z", "float")], [(0, 0, 0), (1, 0, 0), (0, 1, 0)]),
        ("face", [("vertex_indices", ("uchar", "int")), ("texcoord", ("uchar", "float"))],
         [((0, 1, 2), (0, 0, 1, 0, 0, 1)), ((0, 2, 1), ())]),
    ]  # fmt: skip
    m = load_ply(write_ply(tmp_path / "some.ply", "binary_little_endian", elements))
    assert m.n_faces == 1 and m.n_faces_without_uv == 1
    assert "1 of 2 faces have no texcoord: left out" in m.notes


PLY_V = [("x", "float"), ("y", "float"), ("z", "float"), ("s", "float"), ("t", "float")]
PLY_ROWS = [(0, 0, 0, 0, 0), (1, 0, 0, 1, 0), (0, 1, 0, 0, 1)]
PLY_F = [("vertex_indices", ("uchar", "int"))]


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian"])
def test_ply_errors(tmp_path, fmt):
    def load(faces, vprops=PLY_V, vrows=PLY_ROWS, fprops=PLY_F):
        return load_ply(
            write_ply(
                tmp_path / "e.ply", fmt, [("vertex", vprops, vrows), ("face", fprops, faces)]
            )
        )

    with pytest.raises(
        InvalidMeshError, match=r"e\.ply: face 1: vertex index 3 out of range \(3 vertices\)"
    ):
        load([((0, 1, 2),), ((0, 1, 3),)])
    with pytest.raises(InvalidMeshError, match=r"face 0: expected at least 3 corners, got 2"):
        load([((0, 1),)])
    with pytest.raises(MissingUVError, match=r"e\.ply: no texture coordinates .*sampeff unwrap"):
        load([((0, 1, 2),)], PLY_V[:3], [r[:3] for r in PLY_ROWS])
    with pytest.raises(MeshFormatError, match=r"face 0: texcoord has 4 values, expected 6"):
        load([((0, 1, 2), (0, 0, 1, 1))], fprops=PLY_F + [("texcoord", ("uchar", "float"))])
    with pytest.raises(MeshFormatError, match=r"vertex element has no z property"):
        load([((0, 1, 2),)], PLY_V[:2] + PLY_V[3:], [r[:2] + r[3:] for r in PLY_ROWS])
    nan_rows = [(0, float("nan"), 0, 0, 0)] + PLY_ROWS[1:]
    with pytest.raises(InvalidMeshError, match=r"vertex 0 = \[0.0, nan, 0.0\] is not finite"):
        load([((0, 1, 2),)], vrows=nan_rows)
    with pytest.raises(MissingUVError, match=r"uv_set=1"):
        load_ply(tmp_path / "e.ply", uv_set=1)
    with pytest.raises(InvalidMeshError, match=r"e\.ply: no faces \(the face element is empty\)"):
        load([])

    float_faces = [("vertex_indices", ("uchar", "float"))]
    with pytest.raises(MeshFormatError, match=r"face vertex_indices: value 1.5 is not an integer"):
        load([((0, 1.5, 2),)], fprops=float_faces)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian"])
@pytest.mark.parametrize("row", [0, 1])
def test_ply_bad_list_length(tmp_path, fmt, row):
    faces = [((0, 1, 2),), ((0, 2, 1),), ((1, 2, 0),)]
    fprops = [("vertex_indices", ("char", "int"))]
    path = write_ply(
        tmp_path / "l.ply", fmt, [("vertex", PLY_V, PLY_ROWS), ("face", fprops, faces)]
    )
    data = path.read_bytes()
    body = data.index(b"end_header\n") + 11
    if fmt == "ascii":
        lines = data[body:].split(b"\n")
        lines[3 + row] = b"-3" + lines[3 + row][1:]
        data = data[:body] + b"\n".join(lines)
    else:
        at = body + 3 * 20 + row * 13
        data = data[:at] + struct.pack("b", -3) + data[at + 1 :]
    with pytest.raises(MeshFormatError, match=rf"element 'face' row {row}: bad list length -3"):
        load_ply(write(path, data))


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
@pytest.mark.parametrize("polygons", [False, True])
def test_ply_truncated_names_element_and_row(tmp_path, fmt, polygons):
    faces = [((0, 1, 2),)] * 4 + ([((0, 1, 2, 0),)] if polygons else [((0, 2, 1),)])
    path = write_ply(
        tmp_path / "t.ply", fmt, [("vertex", PLY_V, PLY_ROWS), ("face", PLY_F, faces)]
    )
    data = path.read_bytes()
    cut = data[: -4 if fmt == "ascii" else -9]  # inside the last face
    with pytest.raises(
        MeshFormatError, match=r"t\.ply: element 'face' row 4: data end early \(5 rows declared\)"
    ):
        load_ply(write(tmp_path / "t.ply", cut))
    head = data[: data.index(b"end_header")]
    with pytest.raises(MeshFormatError, match=r"element 'vertex' row 1: data end early"):
        load_ply(
            write(tmp_path / "t.ply", data[: len(head) + 11 + (12 if fmt == "ascii" else 20)])
        )


def test_ply_header_errors(tmp_path):
    cases = {
        b"PLY\n": "not a PLY file",
        b"ply\nformat ascii 1.0\nelement vertex 1\n": "PLY header has no end_header line",
        b"ply\nformat binary 1.0\nend_header\n": "h.ply:2: unknown PLY format 'format binary 1.0'",
        b"ply\nelement vertex 1\nend_header\n": "PLY header has no format line",
        b"ply\nformat ascii 1.0\nproperty float x\nend_header\n": "h.ply:3: property before any element",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n": "h.ply:4: bad property line",
        b"ply\nformat ascii 1.0\nelement vertex x\nend_header\n": "h.ply:3: bad element line",
        b"ply\nformat ascii 1.0\nbogus\nend_header\n": "h.ply:3: unknown PLY header line 'bogus'",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n": "needs 'vertex' and 'face' elements",
        b"ply\nformat binary_little_endian 1.0\nelement vertex 99999999999\nelement face 0\nend_header\n": "needs 'vertex' and 'face' elements",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nelement face 0\n"
        b"property list uchar int vertex_indices\nend_header\n0 x\n": "h.ply:8: cannot parse 'x' as a number",
    }
    for data, message in cases.items():
        with pytest.raises(
            MeshFormatError if "needs" not in message else InvalidMeshError,
            match=re.escape(message),
        ):
            load_ply(write(tmp_path / "h.ply", data))


# --------------------------------------------------------------------------- writers


def textured_mesh(tmp_path, rng, *, exact32=False):
    """A seamed grid on three textures: an image with a space in its name, none, default."""
    v, vt, quads, quad_vt = seamed_grid(5, rng)
    if exact32:  # values float32 holds exactly, and so does 1 - v
        v, vt = np.round(v * 1024) / 1024, np.round(vt * 1024) / 1024
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    uv_faces = np.concatenate([quad_vt[:, [0, 1, 2]], quad_vt[:, [0, 2, 3]]])
    texture = (np.arange(len(faces)) * 7 // len(faces)) % 3
    (tmp_path / "img").mkdir(exist_ok=True)
    image = make_png(tmp_path / "img" / "paint coat.png", (8, 16))
    textures = (Texture("painted", str(image), (8, 16), ("painted",)),
                Texture("plain", None, None, ("plain",)), Texture("default"))  # fmt: skip
    return make_uvmesh(v, faces, vt, uv_faces, texture, textures)


def only_files(folder):
    return sorted(p.name for p in folder.iterdir() if p.is_file())


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".glb"])
def test_writers_round_trip(tmp_path, rng, suffix):
    mesh = textured_mesh(tmp_path, rng, exact32=suffix == ".glb")
    out = tmp_path / "out"
    out.mkdir()
    path = save_mesh(mesh, out / f"round trip{suffix}")
    assert path == str(out / f"round trip{suffix}")
    back = load_mesh(path, root=tmp_path)  # the image is in a sibling folder: widen the root
    if suffix != ".ply":  # by default the image, outside the output's folder, is not read
        alone = load_mesh(path)
        assert alone.textures[0].size is None
        assert any(("'../img/paint%20coat.png'" in n or "'../img/paint coat.png'" in n)
                   and "outside the asset root" in n for n in alone.notes), alone.notes
    order = np.argsort(mesh.face_texture, kind="stable") if suffix == ".glb" else slice(None)
    want_p, want_uv = corners(mesh)
    assert_same_corners(back, want_p[order], want_uv[order])
    names = [t.name for t in back.textures]
    if suffix == ".ply":
        assert names == ["paint coat.png", "plain", "default"]
    else:
        assert names == ["painted", "plain", "default"]
        assert back.textures[0].size == (8, 16)
    assert [names[t] for t in back.face_texture] == [names[t] for t in mesh.face_texture[order]]
    expected = {".obj": ["round trip.mtl", "round trip.obj"]}.get(suffix, [f"round trip{suffix}"])
    assert only_files(out) == expected  # and no temporary files
    if suffix == ".obj":
        assert np.array_equal(back.vertices, mesh.vertices) and np.array_equal(back.uv, mesh.uv)
        assert np.array_equal(back.faces, mesh.faces) and np.array_equal(
            back.uv_faces, mesh.uv_faces
        )
        assert "map_Kd ../img/paint coat.png" in (out / "round trip.mtl").read_text()


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".glb"])
def test_writers_leave_nothing_on_failure(tmp_path, rng, suffix, monkeypatch):
    mesh = textured_mesh(tmp_path, rng)
    out = tmp_path / "out"
    out.mkdir()
    (out / f"keep{suffix}").write_text("old")

    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", fail)  # every writer syncs before renaming
    with pytest.raises(OSError, match="No space left"):
        save_mesh(mesh, out / f"keep{suffix}")
    assert only_files(out) == [f"keep{suffix}"] and (out / f"keep{suffix}").read_text() == "old"


def test_obj_writer_failure_midway_leaves_no_mtl(tmp_path, rng, monkeypatch):
    mesh = textured_mesh(tmp_path, rng)
    calls = []

    def broken(fh, fmt, rows, batch=1 << 16):
        calls.append(fmt)
        if fmt.startswith("f "):
            fh.write(b"f 1/1 2/2")
            raise RuntimeError("formatting failed")
        _write_lines(fh, fmt, rows, batch)

    _write_lines = _obj._write_lines
    monkeypatch.setattr(_obj, "_write_lines", broken)
    with pytest.raises(RuntimeError, match="formatting failed"):
        save_mesh(mesh, tmp_path / "half.obj")
    assert calls and not list(tmp_path.glob("half*")) and not list(tmp_path.glob(".half*"))


def test_save_mesh_errors(tmp_path, rng):
    mesh = textured_mesh(tmp_path, rng)
    with pytest.raises(
        MeshFormatError,
        match=r"unsupported output format '\.gltf'; expected one of \.obj, \.glb, \.ply",
    ):
        save_mesh(mesh, tmp_path / "x.gltf")
    with pytest.raises(FileNotFoundError):
        save_mesh(mesh, tmp_path / "no such folder" / "x.obj")


def test_write_atomic(tmp_path, monkeypatch):
    target = tmp_path / "report.json"
    assert write_atomic(target, b"\x00\x01") == str(target)
    assert target.read_bytes() == b"\x00\x01"
    write_atomic(target, "é\n")
    assert target.read_text(encoding="utf-8") == "é\n"
    write_atomic(target, lambda fh: fh.write(b"from a callback"))
    assert target.read_bytes() == b"from a callback"
    umask = os.umask(0o022)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask  # not mkstemp's 0600

    def broken(fh):
        fh.write(b"partial")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_atomic(target, broken)
    assert target.read_bytes() == b"from a callback" and only_files(tmp_path) == ["report.json"]

    def no_rename(src, dst):
        raise PermissionError(13, "Permission denied", dst)

    monkeypatch.setattr(os, "replace", no_rename)
    with pytest.raises(PermissionError):
        write_atomic(tmp_path / "new.txt", b"x")
    monkeypatch.undo()
    assert only_files(tmp_path) == ["report.json"]
    with pytest.raises(
        TypeError, match="data_or_callback: expected bytes, str or a callable, got int"
    ):
        write_atomic(target, 42)
    with pytest.raises(FileNotFoundError):
        write_atomic(tmp_path / "missing" / "x.txt", b"x")


@pytest.mark.parametrize(
    "names", [("s", "t"), ("u", "v"), ("texture_u", "texture_v"), ("texture_s", "texture_t")]
)
def test_ply_vertex_uv_names(tmp_path, names):
    vprops = PLY_V[:3] + [(names[0], "float"), (names[1], "float")]
    rows = [(0, 0, 0, 0.25, 0.5), (1, 0, 0, 0.75, 0.5), (0, 1, 0, 0.25, 1.0)]
    m = load_ply(
        write_ply(
            tmp_path / "n.ply",
            "binary_big_endian",
            [("vertex", vprops, rows), ("face", PLY_F, [((0, 1, 2),)])],
        )
    )
    assert m.uv[m.uv_faces[0]].tolist() == [[0.25, 0.5], [0.75, 0.5], [0.25, 1.0]]


def test_gltf_data_uri_image_size(tmp_path):
    g = small_gltf()
    uri = "data:image/png;base64," + base64.b64encode(png_bytes((6, 3))).decode()
    tex = g.image("inline", uri=uri)
    g.doc["meshes"][0]["primitives"][0]["material"] = g.material("M", tex)
    m = load_gltf(g.save_glb(tmp_path / "d.glb"))
    assert (m.textures[0].name, m.textures[0].size, m.textures[0].image) == (
        "inline",
        (6, 3),
        None,
    )


# --------------------------------------------------------------------------- fuzz
# `pytest -m fuzz`: random byte edits of valid files and random JSON values anywhere in
# a glTF document must give a mesh or a SampeffError/OSError, never another exception
# (or a numpy warning, which the test configuration turns into an error).

FUZZ = settings(max_examples=500, deadline=None, suppress_health_check=list(HealthCheck))


def mutate(data, edits):
    data = bytearray(data)
    for kind, pos, value in edits:
        if not data:
            break
        pos %= len(data)
        if kind == 0:
            data[pos] = value
        elif kind == 1:
            del data[pos : pos + 1 + value % 8]
        else:
            data[pos:pos] = bytes([value]) * (1 + value % 3)
    return bytes(data)


EDITS = st.lists(
    st.tuples(st.integers(0, 2), st.integers(0, 1 << 30), st.integers(0, 255)), max_size=6
)


def must_load_or_refuse(path, data):
    path.write_bytes(data)
    try:
        load_mesh(path)
    except (SampeffError, OSError):
        pass


@pytest.mark.fuzz
@given(edits=EDITS, engine=st.sampled_from([1 << 62, 0]))
@FUZZ
def test_fuzz_obj(tmp_path_factory, edits, engine):
    _obj._NUMBA_MIN_BYTES = engine
    try:
        folder = tmp_path_factory.mktemp("fz")
        must_load_or_refuse(folder / "f.obj", mutate(MESSY_OBJ.encode() + HEAD.encode(), edits))
    finally:
        _obj._NUMBA_MIN_BYTES = 24 << 20


@pytest.mark.fuzz
@given(edits=EDITS, fmt=st.sampled_from(["ascii", "binary_little_endian", "binary_big_endian"]))
@FUZZ
def test_fuzz_ply(tmp_path_factory, edits, fmt):
    folder = tmp_path_factory.mktemp("fz")
    elements, _, _ = ply_fixture(np.random.default_rng(1), per_face=True, polygons=True)
    good = write_ply(folder / "g.ply", fmt, elements).read_bytes()
    must_load_or_refuse(folder / "f.ply", mutate(good, edits))


@pytest.mark.fuzz
@given(edits=EDITS, json_only=st.booleans())
@FUZZ
def test_fuzz_glb(tmp_path_factory, edits, json_only):
    folder = tmp_path_factory.mktemp("fz")
    g, *_ = scene_fixture(folder, np.random.default_rng(2))
    good = g.save_glb(folder / "g.glb").read_bytes()
    if json_only:  # edit inside the JSON chunk, keeping the container valid
        n = struct.unpack_from("<I", good, 12)[0]
        text = mutate(good[20 : 20 + n], edits)
        doc_bytes = text + b" " * (-len(text) % 4)
        data = (
            good[:12] + struct.pack("<II", len(doc_bytes), 0x4E4F534A) + doc_bytes + good[20 + n :]
        )
        data = data[:8] + struct.pack("<I", len(data)) + data[12:]
    else:
        data = mutate(good, edits)
    must_load_or_refuse(folder / "f.glb", data)


def json_slots(node, out):
    """Every (container, key) pair of a JSON document."""
    items = (
        node.items()
        if isinstance(node, dict)
        else enumerate(node)
        if isinstance(node, list)
        else ()
    )
    for key, value in items:
        out.append((node, key))
        json_slots(value, out)
    return out


JSON_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-3, 70), st.sampled_from([2**31, 2**64, -(2**40)]),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=4),
    st.lists(st.integers(-2, 5), max_size=17), st.dictionaries(st.sampled_from(["index", "source", "uri"]), st.integers(-1, 3)),
)  # fmt: skip


@pytest.mark.fuzz
@given(changes=st.lists(st.tuples(st.integers(0, 1 << 20), JSON_VALUES), min_size=1, max_size=3))
@FUZZ
def test_fuzz_gltf_document(tmp_path_factory, changes):
    """Wrong types, ranges and shapes anywhere in the JSON: a clear error or a mesh."""
    folder = tmp_path_factory.mktemp("fz")
    g, *_ = scene_fixture(folder, np.random.default_rng(3))
    doc = json.loads(json.dumps(g.doc))
    doc["buffers"][0]["byteLength"] = len(g.bin)
    for pick, value in changes:
        slots = json_slots(doc, [])
        container, key = slots[pick % len(slots)]
        container[key] = value
    try:
        data = pack_glb(doc, bytes(g.bin))
    except ValueError:  # NaN is not JSON
        return
    must_load_or_refuse(folder / "f.glb", data)


@st.composite
def obj_texts(draw):
    """Valid OBJ text: random number formats, blanks, comments, statements, corner
    formats, relative indices, materials and polygons."""
    blank = st.sampled_from([" ", "  ", "\t", " \t "])
    number = st.one_of(
        st.integers(-99, 99).map(str),
        st.floats(-1e6, 1e6, allow_nan=False).map(repr),
        st.floats(-10, 10, allow_nan=False).map(lambda x: f"{x:.6f}"),
        st.floats(-1e-3, 1e-3, allow_nan=False).map(lambda x: f"{x:.3e}"),
    )
    lines, n_v, n_vt, n_f = ["v 0 0 0", "v 1 0 0", "v 0 1 0", "vt 0 0"], 3, 1, 0
    for _ in range(draw(st.integers(1, 40))):
        kind = draw(st.sampled_from(["v", "vt", "f", "f", "other"]))
        b = draw(blank)
        if kind == "v":
            extra = draw(st.sampled_from([[], ["1"], ["0.5", "0.5", "0.5"]]))
            lines.append("v" + b + b.join([draw(number) for _ in range(3)] + extra))
            n_v += 1
        elif kind == "vt":
            lines.append("vt" + b + b.join([draw(number) for _ in range(draw(st.integers(2, 3)))]))
            n_vt += 1
        elif kind == "f":
            k = draw(st.integers(3, 6))
            with_vt = draw(st.booleans())
            corners = []
            for _ in range(k):
                v = draw(st.integers(1, n_v))
                v = v if draw(st.booleans()) else v - n_v - 1
                t = draw(st.integers(1, n_vt))
                t = t if draw(st.booleans()) else t - n_vt - 1
                style = draw(st.integers(0, 1))
                if with_vt:
                    corners.append(f"{v}/{t}" if style == 0 else f"{v}/{t}/1")
                else:
                    corners.append(f"{v}" if style == 0 else f"{v}//1")
            lines.append("f" + b + b.join(corners))
            n_f += with_vt
        else:
            lines.append(draw(st.sampled_from(["# comment", "", "o thing", "g a b", "s 1", "vn 0 0 1",
                                               "usemtl red", "usemtl blue", "l 1 2", "p 1"])))  # fmt: skip
        if draw(st.integers(0, 9)) == 0:
            lines[-1] += " # trailing comment"
    if n_f == 0:
        lines.append("f 1/1 2/1 3/1")
    ending = draw(st.sampled_from(["\n", "\r\n"]))
    return ending.join(lines) + draw(st.sampled_from(["", ending]))


@given(text=obj_texts())
@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
def test_obj_engines_agree_with_the_oracle(tmp_path_factory, text):
    """numpy and compiled engines, in one slice or in many, against the slow oracle."""
    path = tmp_path_factory.mktemp("prop") / "p.obj"
    path.write_text(text)
    pos, uvs, mats, n_poly, n_without = oracle_obj(path)
    saved = _obj._NUMBA_MIN_BYTES, _obj._CHUNK
    try:
        for engine, chunk in ((1 << 62, 1 << 22), (0, 1 << 22), (1 << 62, 61), (0, 61)):
            _obj._NUMBA_MIN_BYTES, _obj._CHUNK = engine, chunk
            m = load_obj(path)
            assert_same_corners(m, pos, uvs)
            assert face_material_names(m) == mats
            assert (m.n_polygons, m.n_faces_without_uv) == (n_poly, n_without)
    finally:
        _obj._NUMBA_MIN_BYTES, _obj._CHUNK = saved


# ---------------------------------------------------------------- face colours (coloured exports)


def test_face_colors_are_checked_and_refused_by_obj(tmp_path):
    from sampeff.io import check_face_colors, save_mesh
    from sampeff.mesh import make_uvmesh

    tri = make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], [[0, 0], [1, 0], [0, 1]])
    np.testing.assert_array_equal(check_face_colors([[2.0, -1.0, 0.5, 0.0]], 1),
                                  [[255, 0, 128, 0]])  # fmt: skip
    with pytest.raises(ValueError, match=r"face_colors: expected an array of shape \(1, 3\)"):
        check_face_colors([[0.0, 0.0]], 1)
    with pytest.raises(ValueError, match=r"face_colors: expected .* got shape \(2, 3\)"):
        check_face_colors(np.zeros((2, 3)), 1)
    with pytest.raises(ValueError, match=r"face_colors\[0\] = \[nan, 0.0, 0.0\] is not finite"):
        check_face_colors([[np.nan, 0.0, 0.0]], 1)
    with pytest.raises(MeshFormatError, match=r"tri.obj: .obj has no face colours; expected one of .glb, .ply"):
        save_mesh(tri, tmp_path / "tri.obj", face_colors=[[1.0, 0.0, 0.0]])
    assert list(tmp_path.iterdir()) == []
    for suffix in (".ply", ".glb"):  # the colour-less files are unchanged by the option's existence
        with open(save_mesh(tri, tmp_path / f"plain{suffix}"), "rb") as fh:
            data = fh.read()
        assert b"COLOR_0" not in data and b"property uchar red" not in data


@pytest.mark.parametrize("suffix", [".ply", ".glb"])
def test_coloured_exports_load_back(tmp_path, rng, suffix):
    """Face colours add PLY face properties / a glTF COLOR_0 that the loaders skip."""
    mesh = textured_mesh(tmp_path, rng, exact32=True)
    colors = rng.random((mesh.n_faces, 3))
    back = load_mesh(save_mesh(mesh, tmp_path / f"c{suffix}", face_colors=colors))
    order = np.argsort(mesh.face_texture, kind="stable") if suffix == ".glb" else slice(None)
    want_p, want_uv = corners(mesh)
    assert_same_corners(back, want_p[order], want_uv[order])


def test_ply_texcoords_float_when_exact_and_meshlab_reads_coloured_ones(tmp_path, rng):
    """Texcoords are written as float32 when nothing is lost (or for a coloured export,
    which is for viewing), double otherwise; MeshLab reads the float ones."""

    def texcoord_type(path):
        head = pathlib.Path(path).read_bytes().split(b"end_header")[0].decode()
        return next(x.split()[3] for x in head.splitlines() if x.endswith(" texcoord"))

    mesh = textured_mesh(tmp_path, rng)
    assert not np.array_equal(mesh.uv.astype(np.float32), mesh.uv)
    plain = save_mesh(mesh, tmp_path / "double.ply")
    assert texcoord_type(plain) == "double"
    exact32 = textured_mesh(tmp_path, rng, exact32=True)
    single = save_mesh(exact32, tmp_path / "float.ply")
    assert texcoord_type(single) == "float"
    assert_same_corners(load_mesh(single), *corners(exact32))  # still exact
    colors = rng.random((mesh.n_faces, 3))
    coloured = save_mesh(mesh, tmp_path / "coloured.ply", face_colors=colors)
    assert texcoord_type(coloured) == "float"
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(coloured)
    m = ms.current_mesh()
    assert m.face_number() == mesh.n_faces and m.has_wedge_tex_coord() and m.has_face_color()
    want_uv = mesh.uv[mesh.uv_faces].reshape(-1, 2).astype(np.float32)
    np.testing.assert_array_equal(m.wedge_tex_coord_matrix(), want_uv)
    np.testing.assert_array_equal(m.vertex_matrix(), mesh.vertices)
    np.testing.assert_allclose(m.face_color_matrix()[:, :3], colors, atol=0.5 / 255 + 1e-9)


# ---------------------------------------------------------------- OBJ: the whole-file compiled path


def same_mesh(a, b):
    for name in ("vertices", "faces", "uv", "uv_faces", "face_texture"):
        got, want = getattr(a, name), getattr(b, name)
        assert got.dtype == want.dtype and np.array_equal(got, want), name
    assert (a.notes, a.textures, a.n_polygons, a.n_faces_without_uv) == (
        b.notes, b.textures, b.n_polygons, b.n_faces_without_uv)  # fmt: skip


PLAIN_OBJ = """\ufeff# plain, with everything the whole-file path takes
mtllib m.mtl
o thing
v 0 0 0
v 1.5 0 0   # trailing comment
  v 1 1 0
v 0 1 0.25 1.0
vt 0 0
vt 1 0 0
vt 1 1
vt 0.123456789012345678 1
vn 0 0 1
g group
usemtl red # comment after the name
f 1/1 2/2 3/3
f 1/1/1 3/3/1 4/4/1
s off
usemtl blue
f -4/-4 -3/-3 -2/-2 -1/-1
\tf 1/1 3/3 4/4\r
l 1 2
"""


def test_whole_file_obj_path_gives_the_reader_s_mesh(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl red\nnewmtl blue\n")
    path = write(tmp_path / "m.obj", PLAIN_OBJ)
    fast = _obj._load_plain(str(path))
    assert fast is not None  # polygons, BOM, comments, CRLF, indents: all plain
    same_mesh(fast, _obj._ObjReader(path.read_bytes(), str(path)).mesh())
    assert fast.n_polygons == 1 and len(fast.textures) == 2


@pytest.mark.parametrize(
    "text",
    [
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1",  # no final newline
        "v 0 0 0\nv 1 0 0\\\n\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n",  # a line continuation
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1 2 3\nf 1/1 2/1 3/1\n",  # a face without vt
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1 4/1\n",  # index out of range
        "v 0 0 0\nv 1 0 0\nv 0 1 nan\nvt 0 0\nf 1/1 2/1 3/1\n",  # not a plain number
        "v 0 0 0\nv 1 0 0\nv 0 1 1e999\nvt 0 0\nf 1/1 2/1 3/1\n",  # overflows
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 0/1 2/1 3/1\n",  # index 0
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1\n",  # two corners
        "v\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n",  # a bare keyword
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/1 3/1\n",  # no vt at all
    ],
)
def test_whole_file_obj_path_leaves_anything_else_to_the_reader(tmp_path, text):
    path = write(tmp_path / "odd.obj", text)
    assert _obj._load_plain(str(path)) is None
    try:
        want = _obj._ObjReader(path.read_bytes(), str(path)).mesh()
    except SampeffError as err:
        with pytest.raises(type(err), match=re.escape(str(err))):
            load_obj(path)
    else:
        same_mesh(load_obj(path), want)


def test_whole_file_obj_path_reparses_17_digit_decimals_exactly(tmp_path, rng, monkeypatch):
    v, vt, quads, quad_vt = seamed_grid(40, rng)
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in (v * np.pi).tolist()]
    lines += [f"vt {a!r} {b!r}" for a, b in vt.tolist()]
    lines += ["f " + " ".join(f"{a + 1}/{b + 1}" for a, b in zip(q, t)) for q, t in
              zip(quads.tolist(), quad_vt.tolist())]  # fmt: skip
    path = write(tmp_path / "repr.obj", "\n".join(lines) + "\n")
    monkeypatch.setattr(_obj, "_PLAIN_SLICE", 1 << 12)  # many slices, each re-run for room
    fast = _obj._load_plain(str(path))
    assert fast is not None and fast.n_polygons == len(quads)
    same_mesh(fast, _obj._ObjReader(path.read_bytes(), str(path)).mesh())
    np.testing.assert_array_equal(fast.vertices, np.array([float(x) for x in " ".join(
        lines[: len(v)]).replace("v ", " ").split()]).reshape(-1, 3))  # fmt: skip


# --------------------------------------------------------------------------- geometry only


def test_load_geometry_reads_meshes_without_uvs_in_every_format(tmp_path):
    from sampeff.io import load_geometry

    quad = "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\nv 0 0 3\nf 1 2 3 4\nf 1 2 5\n"
    (tmp_path / "q.obj").write_text(quad)
    v, f = load_geometry(tmp_path / "q.obj")
    assert f.tolist() == [[0, 1, 2], [0, 2, 3], [0, 1, 4]] and v[4].tolist() == [0, 0, 3]
    # faces without vt among faces with vt are kept too (load_mesh leaves them out)
    (tmp_path / "mixed.obj").write_text(quad.replace("f 1 2 5", "vt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 5/3"))
    assert load_geometry(tmp_path / "mixed.obj")[1].shape == (3, 3)
    assert load_mesh(tmp_path / "mixed.obj").n_faces == 1
    ply = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
           "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
           "end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n")  # fmt: skip
    (tmp_path / "q.ply").write_text(ply)
    v, f = load_geometry(tmp_path / "q.ply")
    assert f.tolist() == [[0, 1, 2], [0, 2, 3]] and v.shape == (4, 3)
    with pytest.raises(MissingUVError):
        load_mesh(tmp_path / "q.ply")
    # glTF: a primitive without TEXCOORD_0 under a scaled node
    mesh = make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], [[0, 0], [1, 0], [0, 1]])
    glb = save_mesh(mesh, tmp_path / "t.glb")
    v, f = load_geometry(glb)
    np.testing.assert_array_equal(v[f], mesh.vertices[mesh.faces])
    with pytest.raises(MeshFormatError, match="unsupported mesh format"):
        load_geometry(tmp_path / "q.stl")
    (tmp_path / "bad.obj").write_text("v 0 0 0\nf 1 2 3\n")
    with pytest.raises(InvalidMeshError, match=r"bad.obj:2: face 0: vertex index 2 out of range"):
        load_geometry(tmp_path / "bad.obj")


# --------------------------------------------------------------------------- unwrapped layouts

TRI3 = (
    np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0]]),
    np.array([[0, 1, 2], [0, 2, 3], [1, 4, 2]]),
)


def glb_json_and_binary(path):
    data = path.read_bytes()
    n = struct.unpack("<I", data[12:16])[0]
    doc = json.loads(data[20 : 20 + n])
    return doc, data[20 + n + 8 :]


@pytest.fixture(scope="module")
def unwrapped_pair():
    """Two unwrapped layouts of different atlas sizes."""
    from sampeff.unwrap import unwrap

    a, b = unwrap(TRI3), unwrap(TRI3, resolution=256)
    assert a.textures[0].size != b.textures[0].size
    return a, b


def test_save_layout_embeds_the_atlas_image_in_a_glb(tmp_path, unwrapped_pair):
    import io

    import trimesh

    m = unwrapped_pair[0]
    size = m.textures[0].size
    out, images = save_layout(m, tmp_path / "c.glb")
    assert images == () and only_files(tmp_path) == ["c.glb"]  # self-contained, no side file
    doc, binary = glb_json_and_binary(tmp_path / "c.glb")
    (image,) = doc["images"]
    assert "uri" not in image and image["mimeType"] == "image/png"
    view = doc["bufferViews"][image["bufferView"]]
    png = binary[view["byteOffset"] : view["byteOffset"] + view["byteLength"]]
    assert Image.open(io.BytesIO(png)).size == size
    back = load_mesh(out)
    assert [t.size for t in back.textures] == [size]
    np.testing.assert_allclose(back.uv[back.uv_faces], m.uv[m.uv_faces], atol=1e-6)
    # other readers see the image too
    geom = next(iter(trimesh.load(out).geometry.values()))
    assert geom.visual.material.baseColorTexture.size == size
    from sampeff.io._gltf import save_glb

    with pytest.raises(ValueError, match="PNG or JPEG"):
        save_glb(m, tmp_path / "x.glb", embedded_images=[b"not an image"])
    with pytest.raises(ValueError, match="one entry per texture"):
        save_glb(m, tmp_path / "x.glb", embedded_images=[None, None])
    # without the image, no texture at all
    out, images = save_layout(m, tmp_path / "bare.glb", atlas_image=False)
    assert images == () and "images" not in glb_json_and_binary(tmp_path / "bare.glb")[0]


@pytest.mark.parametrize("order", [(".obj", ".ply", ".glb"), (".glb", ".ply", ".obj")])
def test_layouts_of_one_stem_keep_their_own_atlas(tmp_path, unwrapped_pair, order):
    a, b = unwrapped_pair
    layout = {".obj": a, ".ply": b, ".glb": a}  # the PLY's atlas has another size
    written = {}
    for suffix in order:
        written[suffix] = save_layout(layout[suffix], tmp_path / f"c{suffix}")[1]
    assert [os.path.basename(p) for p in written[".obj"]] == ["c_atlas.png"]
    assert [os.path.basename(p) for p in written[".ply"]] == ["c_atlas.ply.png"]
    assert written[".glb"] == ()
    assert only_files(tmp_path) == ["c.glb", "c.mtl", "c.obj", "c.ply", "c_atlas.ply.png",
                                    "c_atlas.png"]  # fmt: skip
    for suffix, m in layout.items():
        assert load_mesh(tmp_path / f"c{suffix}").textures[0].size == m.textures[0].size, suffix


def test_uv_set_must_be_a_non_negative_integer(tmp_path):
    from sampeff.errors import InvalidOptionError

    path = tmp_path / "t.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")
    for bad in (-1, "0", 1.0, True, None):
        with pytest.raises(InvalidOptionError, match="uv_set: expected a non-negative integer"):
            load_mesh(path, uv_set=bad)
    assert load_mesh(path, uv_set=np.int64(0)).n_faces == 1
