"""The PLY loader of sampeff.io, against struct-written values and pymeshlab: ASCII and
binary formats, texture files, errors naming the element and row.

Every fixture is generated in ``tmp_path``.
"""

import re
import struct

import numpy as np
import pymeshlab
import pytest
from io_helpers import PLY_F, PLY_V, assert_same_corners, make_png, ply_fixture, write, write_ply

from sampeff.errors import InvalidMeshError, MeshFormatError, MissingUVError
from sampeff.io import (
    load_mesh,
    load_ply,
)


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


PLY_ROWS = [(0, 0, 0, 0, 0), (1, 0, 0, 1, 0), (0, 1, 0, 0, 1)]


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
