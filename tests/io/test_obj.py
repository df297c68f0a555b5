"""The OBJ loader of sampeff.io, corner by corner against a slow line parser (an
independent decode of the same file), both engines (numpy and numba) and the whole-file path.

Every fixture is generated in ``tmp_path``.
"""

import re

import igl
import numpy as np
import pytest

from sampeff.errors import InvalidMeshError, MeshFormatError, MissingUVError, SampeffError
from sampeff.io import (
    _obj,
    _objnb,
    load_mesh,
    load_obj,
)
from sampeff.mesh import Texture

from io_helpers import (
    HEAD,
    MESSY_OBJ,
    assert_same_corners,
    face_material_names,
    make_png,
    oracle_obj,
    seamed_grid,
    streamed_obj,
    write,
)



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


def test_whole_file_obj_slices_filled_side_by_side_give_one_pass_arrays(tmp_path, rng,
                                                                         monkeypatch):
    """Slices are scanned, then filled on several threads from the offsets their scans give:
    relative indices, materials and polygons across slice borders come out as the reader's,
    and the same for any number of threads."""
    v, vt, quads, quad_vt = seamed_grid(30, rng)
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v.tolist()]
    lines += [f"vt {a:.6f} {b:.6f}" for a, b in vt.tolist()]
    n_v, n_vt = len(v), len(vt)
    for i, (q, t) in enumerate(zip(quads.tolist(), quad_vt.tolist())):
        if i % 97 == 0:
            lines.append(f"usemtl m{i % 3}")
        corners = q if i % 2 else q[:3]  # triangles and quads
        tcs = t if i % 2 else t[:3]
        lines.append("f " + " ".join(f"{a - n_v}/{b - n_vt}" if i % 5 == 0 else f"{a + 1}/{b + 1}"
                                     for a, b in zip(corners, tcs)))  # fmt: skip
    path = write(tmp_path / "sides.obj", "\n".join(lines) + "\n")
    monkeypatch.setattr(_obj, "_PLAIN_SLICE", 1 << 11)
    want = _obj._ObjReader(path.read_bytes(), str(path)).mesh()
    for threads in ("1", "2", "5"):
        monkeypatch.setenv("SAMPEFF_THREADS", threads)
        fast = _obj._load_plain(str(path))
        assert fast is not None
        same_mesh(fast, want)
