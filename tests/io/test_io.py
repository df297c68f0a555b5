"""Loaders and writers of sampeff.io, each checked corner by corner against an
independent decode of the same file (a slow line parser for OBJ, struct/json
for glTF and PLY) and against libigl / pymeshlab where those are right.

Every fixture is generated in ``tmp_path``.
"""

import base64
import json
import os
import pathlib
import stat
import struct

import numpy as np
import pymeshlab
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from sampeff.errors import InvalidMeshError, MeshFormatError, MissingUVError, SampeffError
from sampeff.io import (
    SUPPORTED_SUFFIXES,
    _obj,
    load_gltf,
    load_mesh,
    load_obj,
    load_ply,
    save_layout,
    save_mesh,
    write_atomic,
)
from sampeff.mesh import Texture, make_uvmesh

from io_helpers import (
    HEAD,
    MESSY_OBJ,
    PLY_F,
    PLY_V,
    assert_same_corners,
    corners,
    face_material_names,
    make_png,
    oracle_obj,
    pack_glb,
    ply_fixture,
    png_bytes,
    scene_fixture,
    seamed_grid,
    small_gltf,
    write,
    write_ply,
)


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
    # a context per example: hypothesis runs many examples in one call of the test
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(_obj, "_NUMBA_MIN_BYTES", engine)
        folder = tmp_path_factory.mktemp("fz")
        must_load_or_refuse(folder / "f.obj", mutate(MESSY_OBJ.encode() + HEAD.encode(), edits))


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
