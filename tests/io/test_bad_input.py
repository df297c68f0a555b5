"""The catalogue of bad inputs: every case with its documented outcome.

Each entry of ``BAD`` is a file that sampeff refuses: the exception and a
fragment of its message, and the exit code of ``sampeff score`` on it, which
must print exactly one line on stderr (the README's "Bad input" section lists the same
cases).  Each entry of ``HANDLED`` is a file that is odd but readable: it must
score, with the documented handling (a note, a count, the same mesh as the
plain file).  Files are generated in ``tmp_path``; the 2 GB ones are sparse
(``truncate``), so they cost no disk.
"""

import json
import os
import re
import resource
import struct
import sys
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from io_helpers import draco_glb, ply_fixture, small_gltf, write_ply

from sampeff import api
from sampeff.cli import EXIT_INPUT, EXIT_OK, main
from sampeff.errors import (
    DegenerateMeshError,
    InvalidMeshError,
    MeshFormatError,
    MissingUVError,
)
from sampeff.io import _common, load_mesh

TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"  # + a face line
GOOD = TRI + "f 1/1 2/2 3/3\n"


def text(content):
    """A file builder writing ``content`` (str or bytes) to the entry's file name."""
    data = content.encode() if isinstance(content, str) else content

    def make(path):
        path.write_bytes(data)
        return path

    return make


def garbage(seed, printable=False):
    rng = np.random.default_rng(seed)
    if printable:
        return bytes(rng.integers(32, 127, 4000, dtype=np.uint8))
    return bytes(rng.integers(0, 256, 4000, dtype=np.uint8))


def gltf(edit=None, *, glb=False, drop_bin=False):
    """A small glTF (one triangle) with ``edit(doc)`` applied, as .gltf + .bin or .glb."""

    def make(path):
        g = small_gltf()
        if edit:
            edit(g)
        if glb:
            return g.save_glb(path)
        out = g.save_gltf(path, bin_name=path.stem + ".bin")
        if drop_bin:
            (path.parent / (path.stem + ".bin")).unlink()
        return out

    return make


def set_indices(*values):
    def edit(g):
        start = g.doc["bufferViews"][g.doc["accessors"][2]["bufferView"]]["byteOffset"]
        g.bin[start : start + 6] = struct.pack("<3H", *values)

    return edit


def ply(fmt, *, cut=0, rows=None):
    """A one-triangle PLY in ``fmt``; ``cut`` bytes cut off the end."""

    def make(path):
        v = [("x", "float"), ("y", "float"), ("z", "float"), ("s", "float"), ("t", "float")]
        f = [("vertex_indices", ("uchar", "int"))]
        vr = rows or [(0, 0, 0, 0, 0), (1, 0, 0, 1, 0), (0, 1, 0, 0, 1)]
        write_ply(path, fmt, [("vertex", v, vr), ("face", f, [((0, 1, 2),)])])
        if cut:
            path.write_bytes(path.read_bytes()[:-cut])
        return path

    return make


def no_dracopy(monkeypatch):
    monkeypatch.setitem(sys.modules, "DracoPy", None)  # the import fails


def draco(path):
    return draco_glb(path.parent, np.random.default_rng(3), path.name)[0]


@dataclass
class Bad:
    id: str
    name: str
    make: object  # callable(path) -> path of the mesh to score
    error: type
    message: str  # regular expression searched in the message
    code: int = EXIT_INPUT
    setup: object = None  # callable(monkeypatch)


BAD = [
    # ------------------------------------------------------------------ any format
    Bad("empty-obj", "e.obj", text(""), InvalidMeshError, r"e\.obj: no faces \(f lines\)"),
    Bad("empty-ply", "e.ply", text(""), MeshFormatError, r"e\.ply: not a PLY file"),
    Bad("empty-glb", "e.glb", text(""), MeshFormatError, r"e\.glb: truncated GLB header \(0 bytes\)"),
    Bad("empty-gltf", "e.gltf", text(""), MeshFormatError, r"e\.gltf: invalid glTF JSON"),
    Bad("garbage-obj", "g.obj", text(garbage(1)), MeshFormatError,
        r"g\.obj: byte \d+: expected a text OBJ file, got binary data \(a NUL byte\)"),
    Bad("text-garbage-obj", "t.obj", text(garbage(1, printable=True)), InvalidMeshError,
        r"t\.obj: no faces \(f lines\)"),
    Bad("garbage-ply", "g.ply", text(garbage(2)), MeshFormatError,
        r"g\.ply: not a PLY file \(it does not start with 'ply'\)"),
    Bad("garbage-glb", "g.glb", text(garbage(3)), MeshFormatError, r"g\.glb: not a GLB file \(magic"),
    Bad("garbage-gltf", "g.gltf", text(garbage(4)), MeshFormatError,
        r"g\.gltf: byte \d+: expected a text glTF JSON file, got binary data"),
    Bad("unknown-suffix", "m.stl", text(GOOD), MeshFormatError,
        r"m\.stl: unsupported mesh format '\.stl'; expected one of \.obj, \.gltf, \.glb, \.ply"),
    Bad("missing-file", "absent.obj", lambda p: p, FileNotFoundError, r"absent\.obj"),
    Bad("directory", "dir.obj", lambda p: (p.mkdir(), p)[1], MeshFormatError,
        r"dir\.obj: is a directory, expected a mesh file"),
    Bad("fifo", "pipe.obj", lambda p: (os.mkfifo(p), p)[1], MeshFormatError,
        r"pipe\.obj: expected a regular file, got a device, pipe or socket"),
    Bad("device", "zero.glb", lambda p: (p.symlink_to("/dev/zero"), p)[1], MeshFormatError,
        r"zero\.glb: expected a regular file, got a device, pipe or socket"),
    Bad("unreadable", "locked.obj", text(GOOD), PermissionError, r"Permission denied",
        setup=lambda mp: mp.setattr(_common, "open_input", _denied)),
    # ------------------------------------------------------------------ OBJ
    Bad("obj-truncated-face", "t.obj", text(TRI + "f 1/1 2/2 3"), MeshFormatError,
        r"t\.obj:7: face 0: mixes corners with and without texture coordinates"),
    Bad("obj-truncated-corner", "t.obj", text(TRI + "f 1/1 2/2 3/"), MeshFormatError,
        r"t\.obj:7: face 0: cannot parse corner '3/'"),
    Bad("obj-truncated-vt", "t.obj", text(TRI + "vt 0.5"), MeshFormatError,
        r"t\.obj:7: texture coordinate 3: expected 2 numbers, got 1"),
    Bad("obj-missing-index", "m.obj", text(TRI + "f 1/1 2/2 /3\n"), MeshFormatError,
        r"m\.obj:7: face 0: cannot parse corner '/3'"),
    Bad("obj-zero-index", "z.obj", text(TRI + "f 1/1 2/2 0/3\n"), InvalidMeshError,
        r"z\.obj:7: face 0: vertex index 0 \(OBJ indices start at 1\)"),
    Bad("obj-zero-vt-index", "z.obj", text(TRI + "f 1/1 2/2 3/0\n"), InvalidMeshError,
        r"z\.obj:7: face 0: texture coordinate index 0 \(OBJ indices start at 1\)"),
    Bad("obj-index-past-end", "p.obj", text(TRI + "f 1/1 2/2 4/3\n"), InvalidMeshError,
        r"p\.obj:7: face 0: vertex index 4 out of range \(3 vertices\)"),
    Bad("obj-vt-index-past-end", "p.obj", text(TRI + "f 1/1 2/2 3/9\n"), InvalidMeshError,
        r"p\.obj:7: face 0: texture coordinate index 9 out of range \(3 texture coordinates\)"),
    Bad("obj-huge-index", "h.obj", text(TRI + "f 1/1 2/2 18446744073709551619/3\n"),
        InvalidMeshError, r"h\.obj:7: face 0: vertex index 18446744073709551619 out of range"),
    Bad("obj-mixed-corners", "x.obj", text(TRI + "f 1/1 2 3/3\n"), MeshFormatError,
        r"x\.obj:7: face 0: mixes corners with and without texture coordinates"),
    Bad("obj-negative-out-of-range", "n.obj", text(TRI + "f -1/-1 -2/-2 -4/-3\n"),
        InvalidMeshError, r"n\.obj:7: face 0: vertex index -4 out of range \(3 vertices so far\)"),
    Bad("obj-negative-vt-out-of-range", "n.obj", text(TRI + "f -1/-1 -2/-2 -3/-5\n"),
        InvalidMeshError,
        r"n\.obj:7: face 0: texture coordinate index -5 out of range \(3 texture coordinates so far\)"),
    Bad("obj-nan-vertex", "n.obj", text("v nan 0 0\n" + GOOD), InvalidMeshError,
        r"n\.obj:1: vertex 0: coordinates \[nan, 0\.0, 0\.0\] are not finite"),
    Bad("obj-inf-vertex", "i.obj", text("v 0 -inf 0\n" + GOOD), InvalidMeshError,
        r"i\.obj:1: vertex 0: coordinates \[0\.0, -inf, 0\.0\] are not finite"),
    Bad("obj-overflowing-vertex", "o.obj", text("v 1e999 0 0\n" + GOOD), InvalidMeshError,
        r"o\.obj:1: vertex 0: coordinates \[inf, 0\.0, 0\.0\] are not finite"),
    Bad("obj-nan-uv", "n.obj", text("vt nan 0\n" + GOOD), InvalidMeshError,
        r"n\.obj:1: texture coordinate 0: coordinates \[nan, 0\.0\] are not finite"),
    Bad("obj-inf-uv", "i.obj", text("vt 0 inf\n" + GOOD), InvalidMeshError,
        r"i\.obj:1: texture coordinate 0: coordinates \[0\.0, inf\] are not finite"),
    Bad("obj-1e300", "b.obj", text(GOOD.replace("v 1 0 0", "v 1e300 0 0")), InvalidMeshError,
        r"b\.obj: vertices\[1\] = \[1e\+300, 0\.0, 0\.0\] is out of range: expected "
        r"\|values\| <= 1e\+60 \(rescale the mesh\)"),
    Bad("obj-1e-300", "s.obj", text(GOOD.replace(" 1 ", " 1e-300 ").replace(" 1\n", " 1e-300\n")
                                    .replace("vt 1e-300 0", "vt 1 0").replace("vt 0 1e-300", "vt 0 1")),
        InvalidMeshError, r"s\.obj: vertices: expected coordinates of magnitude 1e-60 or more, "
        r"got none above 1e-300"),
    Bad("obj-uv-1e30", "u.obj", text(GOOD.replace("vt 1 0", "vt 1e30 0")), InvalidMeshError,
        r"u\.obj: uv\[1\] = \[1e\+30, 0\.0\] is out of range: expected \|values\| <= 1e\+12"),
    Bad("obj-no-vt", "novt.obj", text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), MissingUVError,
        r"novt\.obj: no texture coordinates \(vt lines\); sampeff needs a UV layout to score "
        r"\(try `sampeff unwrap`\)"),
    Bad("obj-vt-unused", "unused.obj", text(TRI + "f 1 2 3\n"), MissingUVError,
        r"unused\.obj: none of the 1 faces has texture coordinates"),
    Bad("obj-no-faces", "pts.obj", text(TRI), InvalidMeshError, r"pts\.obj: no faces \(f lines\)"),
    Bad("obj-1-corner", "c.obj", text(TRI + "f 1/1\n"), MeshFormatError,
        r"c\.obj:7: face 0: expected at least 3 corners, got 1"),
    Bad("obj-2-corners", "c.obj", text(TRI + "f 1/1 2/2\n"), MeshFormatError,
        r"c\.obj:7: face 0: expected at least 3 corners, got 2"),
    Bad("obj-all-collinear", "col.obj",
        text("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\n" + TRI[24:] + "f 1/1 2/2 3/3\nf 2/1 3/2 4/3\n"),
        DegenerateMeshError, r"col\.obj: nothing to score: all 2 faces are degenerate "
        r"\(2 of zero 3D area, 0 of zero UV area\)"),
    Bad("obj-all-zero-uv-area", "zuv.obj", text(TRI.replace("vt 0 1", "vt 2 0") + "f 1/1 2/2 3/3\n"),
        DegenerateMeshError, r"zuv\.obj: nothing to score: all 1 faces are degenerate \(0 of zero "
        r"3D area, 1 of zero UV area\); strict mode counts zero-UV-area faces"),
    Bad("obj-same-vertex-twice", "twice.obj", text(TRI + "f 1/1 1/2 3/3\n"), DegenerateMeshError,
        r"twice\.obj: nothing to score: all 1 faces are degenerate \(1 of zero 3D area"),
    Bad("obj-nul-in-comment", "nul.obj", text(GOOD + "# \0\n"), MeshFormatError,
        r"nul\.obj: byte 61: expected a text OBJ file, got binary data \(a NUL byte\)"),
    # ------------------------------------------------------------------ glTF
    Bad("gltf-missing-bin", "nobin.gltf", gltf(drop_bin=True), MeshFormatError,
        r"nobin\.gltf: buffer 0: file 'nobin\.bin' not found"),
    Bad("gltf-bad-accessor", "acc.gltf", gltf(lambda g: g.doc["accessors"][0].update(count=40)),
        MeshFormatError, r"acc\.gltf: mesh 0 \('m'\) primitive 0: POSITION: accessor 0: needs "
        r"bytes \[0, 480\) of bufferView 0, which has 36"),
    Bad("gltf-accessor-index", "acc.gltf",
        gltf(lambda g: g.doc["meshes"][0]["primitives"][0]["attributes"].update(POSITION=7)),
        MeshFormatError, r"acc\.gltf: .*accessors index 7 out of range \(3 accessors\)"),
    Bad("glb-index-out-of-range", "idx.glb", gltf(set_indices(0, 1, 7), glb=True),
        MeshFormatError, r"idx\.glb: mesh 0 \('m'\) primitive 0: indices\[2\] = 7 out of range "
        r"\(3 vertices\)"),
    Bad("gltf-points-mode", "pts.gltf",
        gltf(lambda g: g.doc["meshes"][0]["primitives"][0].update(mode=0)), InvalidMeshError,
        r"pts\.gltf: no triangles"),
    Bad("gltf-lines-mode", "lines.glb",
        gltf(lambda g: g.doc["meshes"][0]["primitives"][0].update(mode=1), glb=True),
        InvalidMeshError, r"lines\.glb: no triangles"),
    Bad("glb-draco-without-decoder", "d.glb", draco, MeshFormatError,
        r"d\.glb: mesh 0 primitive 0: uses KHR_draco_mesh_compression; install the DracoPy "
        r"package", setup=no_dracopy),
    Bad("glb-truncated", "cut.glb", lambda p: text(gltf(glb=True)(p).read_bytes()[:-10])(p),
        MeshFormatError, r"cut\.glb: truncated GLB: header says \d+ bytes, file has \d+"),
    Bad("gltf-no-uv", "nouv.glb",
        gltf(lambda g: g.doc["meshes"][0]["primitives"][0]["attributes"].pop("TEXCOORD_0"),
             glb=True), MissingUVError, r"nouv\.glb: .*TEXCOORD_0"),
    # ------------------------------------------------------------------ PLY
    Bad("ply-truncated-binary", "cut.ply", ply("binary_little_endian", cut=7), MeshFormatError,
        r"cut\.ply: element 'face' row 0: data end early \(1 rows declared\)"),
    Bad("ply-truncated-binary-be", "cut.ply", ply("binary_big_endian", cut=30), MeshFormatError,
        r"cut\.ply: element 'vertex' row 2: data end early \(3 rows declared\)"),
    Bad("ply-truncated-ascii", "cut.ply", ply("ascii", cut=8), MeshFormatError,
        r"cut\.ply: element 'face' row 0: data end early"),
    Bad("ply-huge-count", "count.ply",
        lambda p: text(ply("binary_little_endian")(p).read_bytes()
                       .replace(b"element vertex 3", b"element vertex 4000000000"))(p),
        MeshFormatError, r"count\.ply: element 'vertex': expected at most \d+ rows \(the bytes "
        r"after the header\), got 4000000000 declared"),
    Bad("ply-nan", "nan.ply", ply("ascii", rows=[(0, 0, "nan", 0, 0), (1, 0, 0, 1, 0),
                                                 (0, 1, 0, 0, 1)]),
        InvalidMeshError, r"nan\.ply: vertex 0 = \[0\.0, 0\.0, nan\] is not finite"),
    Bad("ply-no-uv", "nouv.ply",
        lambda p: text(ply("ascii")(p).read_bytes().replace(b"property float s\n", b"")
                       .replace(b"property float t\n", b"").replace(b" 0 0\n1 0 0 1 0\n0 1 0 0 1",
                                                                  b"\n1 0 0\n0 1 0"))(p),
        MissingUVError, r"nouv\.ply: no texture coordinates"),
    Bad("ply-duplicate-property", "dup.ply",
        lambda p: text(ply("ascii")(p).read_bytes().replace(b"property float y", b"property float x"))(p),
        MeshFormatError, r"dup\.ply:5: property 'x' defined twice in element 'vertex'"),
]  # fmt: skip


def _denied(file, mode="r", *args, **kwargs):
    raise PermissionError(13, "Permission denied", os.fspath(file))


@pytest.fixture(params=BAD, ids=[b.id for b in BAD])
def bad(request, tmp_path, monkeypatch):
    case = request.param
    path = case.make(tmp_path / case.name)
    if case.setup:
        case.setup(monkeypatch)
    return case, path


def test_bad_input_raises_the_documented_error(bad):
    case, path = bad
    with pytest.raises(case.error, match=case.message):
        api.load_and_score(path)


def test_bad_input_is_one_line_on_stderr_and_exit_3(bad, capsys):
    case, path = bad
    code = main(["score", str(path)])
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == case.code == EXIT_INPUT
    assert len(lines) == 1, err
    assert lines[0].startswith("sampeff: ") and path.name in lines[0]
    assert "Traceback" not in err and "internal error" not in err
    if case.error is not PermissionError:  # OSErrors print strerror only
        assert re.search(case.message, lines[0]), (case.message, lines[0])


@pytest.mark.parametrize("command", ["show", "report"])
def test_bad_input_in_show_and_report_is_one_line_too(tmp_path, capsys, command):
    picked = ("empty-obj", "garbage-glb", "obj-index-past-end", "obj-all-collinear", "ply-nan")
    for case in (c for c in BAD if c.id in picked):
        path = case.make(tmp_path / f"{case.id}-{case.name}")
        out = tmp_path / ("p.png" if command == "show" else "r.html")
        code = main([command, str(path), "-o", str(out)])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == EXIT_INPUT and len(err) == 1, err
        assert err[0].startswith("sampeff: ") and path.name in err[0]
        assert out.exists() == (command == "report")  # the page lists the error


def test_bad_input_json_document(bad, capsys):
    case, path = bad
    assert main(["score", "--json", str(path)]) == EXIT_INPUT
    out, err = capsys.readouterr()
    doc = json.loads(out)
    assert doc["status"] == "error" and doc["results"] == []
    (entry,) = doc["errors"]
    expected = {FileNotFoundError: "not_found", PermissionError: "os_error"}.get(
        case.error, getattr(case.error, "code", None)
    )
    assert entry["code"] == expected and entry["path"] == str(path)
    assert len(err.strip().splitlines()) == 1


@pytest.mark.skipif(
    not hasattr(os, "fork"),
    reason="POSIX only: the check runs in a forked child that drops to user nobody, and "
    "chmod 000 does not make a file unreadable on Windows",
)
def test_unreadable_file_as_another_user(tmp_path):
    """chmod 000 for real: as root (who reads anything) the check runs in a forked child
    that drops to user nobody first; the parent only collects what the child saw."""
    folder = Path(tempfile.mkdtemp(dir="/tmp", prefix="sampeff-locked-"))
    try:
        folder.chmod(0o755)
        path = folder / "locked.obj"
        path.write_text(GOOD)
        path.chmod(0)
        read, write = os.pipe()
        with warnings.catch_warnings():  # 3.12+ warns about fork in a threaded process
            warnings.simplefilter("ignore", DeprecationWarning)
            pid = os.fork()
        if pid == 0:  # the child: never returns into pytest
            try:
                os.close(read)
                if os.geteuid() == 0:
                    os.setgroups([])
                    os.setgid(65534)
                    os.setuid(65534)
                try:
                    load_mesh(path)
                    result = "loaded"
                except OSError as err:
                    result = f"{type(err).__name__}: {err}"
                os.write(write, result.encode())
            finally:
                os._exit(0)
        os.close(write)
        with os.fdopen(read, "rb") as fh:
            result = fh.read().decode()
        os.waitpid(pid, 0)
        assert result.startswith("PermissionError") and "locked.obj" in result, result
    finally:
        path.chmod(0o644)
        path.unlink()
        folder.rmdir()


# --------------------------------------------------------------------------- sparse 2 GB


TWO_GB = 2 << 30


def sparse(path, head=b""):
    path.write_bytes(head)
    os.truncate(path, TWO_GB)
    return path


def _bytes_read():
    """Bytes this process has read through read calls (Linux ``/proc/self/io``), or None."""
    try:
        with open("/proc/self/io", "rb") as fh:
            return int(fh.read().split(b"rchar:")[1].split()[0])
    except (OSError, IndexError, ValueError):
        return None


def _reads_little(func):
    """Run ``func``; assert it read, touched and kept little of the 2 GB file: under 64 MiB
    through read calls, under 2**16 page faults (256 MiB of 4 KiB pages: what a memory map
    scanned would cost) and under 200 MB more peak RSS.  Work, not seconds: a clock limit
    fails on a busy machine."""
    before = resource.getrusage(resource.RUSAGE_SELF)
    read = _bytes_read()
    result = func()
    after = resource.getrusage(resource.RUSAGE_SELF)
    faults = (after.ru_minflt + after.ru_majflt) - (before.ru_minflt + before.ru_majflt)
    grew = (after.ru_maxrss - before.ru_maxrss) / 1024
    read = None if read is None else _bytes_read() - read
    assert faults < 1 << 16 and grew < 200 and (read is None or read < 64 << 20), (
        faults, grew, read
    )
    return result


SPARSE_BAD = [
    ("zeros.obj", b"", r"zeros\.obj: byte 0: expected a text OBJ file, got binary data"),
    ("zeros.gltf", b"", r"zeros\.gltf: byte 0: expected a text glTF JSON file"),
    ("zeros.ply", b"", r"zeros\.ply: not a PLY file"),
    ("zeros.glb", b"", r"zeros\.glb: not a GLB file \(magic b'\\x00\\x00\\x00\\x00'"),
    ("mesh-then-hole.obj", GOOD.encode(), r"mesh-then-hole\.obj: byte 59: expected a text OBJ"),
]


@pytest.mark.parametrize("name, head, message", SPARSE_BAD, ids=[c[0] for c in SPARSE_BAD])
def test_sparse_2gb_fails_without_reading_it(tmp_path, capsys, name, head, message):
    path = sparse(tmp_path / name, head)
    with pytest.raises(MeshFormatError, match=message):
        _reads_little(lambda: load_mesh(path))
    code = _reads_little(lambda: main(["score", str(path)]))
    err = capsys.readouterr().err
    assert code == EXIT_INPUT and len(err.strip().splitlines()) == 1


def test_sparse_2gb_after_a_binary_mesh_is_never_read(tmp_path):
    """Binary containers that declare their length are read up to it: the 2 GB hole
    after a valid GLB or binary PLY is never read, touched or kept."""
    glb = sparse(tmp_path / "tail.glb", gltf(glb=True)(tmp_path / "g.glb").read_bytes())
    assert _reads_little(lambda: load_mesh(glb)).n_faces == 1
    elements, _, _ = ply_fixture(np.random.default_rng(0), per_face=True)
    good = write_ply(tmp_path / "p.ply", "binary_little_endian", elements).read_bytes()
    path = sparse(tmp_path / "tail.ply", good)
    assert _reads_little(lambda: load_mesh(path)).n_faces == 5


def test_size_limit_refuses_before_reading(tmp_path, monkeypatch, capsys):
    path = sparse(tmp_path / "big.obj", GOOD.encode())
    monkeypatch.setenv("SAMPEFF_MAX_FILE_BYTES", str(1 << 30))
    message = (
        r"big\.obj: expected at most 1\.0 GiB \(SAMPEFF_MAX_FILE_BYTES=1073741824\), got 2\.0 GiB "
        r"\(2147483648 bytes\); set SAMPEFF_MAX_FILE_BYTES to read larger files"
    )
    with pytest.raises(MeshFormatError, match=message):
        _reads_little(lambda: load_mesh(path))
    assert main(["score", str(path)]) == EXIT_INPUT
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    monkeypatch.setenv("SAMPEFF_MAX_FILE_BYTES", "lots")
    with pytest.raises(MeshFormatError, match=r"SAMPEFF_MAX_FILE_BYTES: expected a number"):
        load_mesh(path)
    monkeypatch.delenv("SAMPEFF_MAX_FILE_BYTES")
    assert _common.max_file_bytes() == _common.MAX_FILE_BYTES == 4 << 30


# --------------------------------------------------------------------------- handled


def same_mesh_as_good(mesh):
    assert mesh.vertices.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    assert mesh.uv.tolist() == [[0, 0], [1, 0], [0, 1]]
    assert mesh.faces.tolist() == mesh.uv_faces.tolist() == [[0, 1, 2]]


def efficiency_one(mesh, report):
    same_mesh_as_good(mesh)
    assert report.scores.efficiency_inf == pytest.approx(0.5 / 1.0)  # half the square used


def polygon(n):
    k = np.arange(n)
    ring = np.c_[np.cos(2 * np.pi * k / n), np.sin(2 * np.pi * k / n)].tolist()
    lines = [f"v {x!r} {y!r} 0" for x, y in ring] + [
        f"vt {0.5 + 0.5 * x!r} {0.5 + 0.5 * y!r}" for x, y in ring
    ]
    lines.append("f " + " ".join(f"{i}/{i}" for i in range(1, n + 1)))
    return "\n".join(lines) + "\n"


def check_polygon(mesh, report):
    assert mesh.n_faces == 98 and mesh.n_polygons == 1
    assert "1 polygon fan-triangulated into 98 triangles" in mesh.notes
    area = 50 * np.sin(2 * np.pi / 100)  # of the 100-gon, in 3D; Γ = 1/512 everywhere
    assert report.scores.efficiency_inf == pytest.approx(area / 4, rel=1e-12)


@dataclass
class Handled:
    id: str
    name: str
    make: object
    check: object  # check(mesh, report)
    notes: list = field(default_factory=list)  # fragments of notes the loader must give


def check_scale(factor):
    def check(mesh, report):
        s = report.scores
        assert s.efficiency_inf == pytest.approx(0.5, rel=1e-12)
        assert s.M_inf == pytest.approx(factor**2 * 1024 * 1024 * 2 / 1024**2 * 0.5, rel=1e-12)

    return check


def check_counts(**expected):
    def check(mesh, report):
        for key, value in expected.items():
            assert report.defects[key] == value, (key, report.defects)
        assert np.isfinite(report.scores.M_inf) and report.scores.efficiency_inf > 0

    return check


HANDLED = [
    Handled("obj-crlf", "crlf.obj", text(GOOD.replace("\n", "\r\n")), efficiency_one),
    Handled("obj-tabs", "tabs.obj", text(GOOD.replace(" ", "\t")), efficiency_one),
    Handled("obj-comments", "c.obj", text("# head\n" + GOOD.replace("f 1/1", "f 1/1 #x\n#y\nf 1/1")
                                          .replace("#x\n#y\nf 1/1 2/2 3/3", "2/2 3/3 # tail")),
            efficiency_one),
    Handled("obj-continuation", "cont.obj", text(GOOD.replace("f 1/1 ", "f 1/1 \\\n")),
            efficiency_one),
    Handled("obj-bom", "bom.obj", text(b"\xef\xbb\xbf" + GOOD.encode()), efficiency_one),
    Handled("obj-no-final-newline", "nl.obj", text(GOOD.rstrip("\n")), efficiency_one),
    Handled("obj-missing-mtllib", "m.obj", text("mtllib gone.mtl\nusemtl a\n" + GOOD),
            check_counts(), ["material library 'gone.mtl' not found: texture sizes unknown"]),
    Handled("obj-unreadable-image", "img.obj",
            lambda p: ((p.parent / "m.mtl").write_text("newmtl a\nmap_Kd broken.png\n"),
                       (p.parent / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 9),
                       text("mtllib m.mtl\nusemtl a\n" + GOOD)(p))[-1],
            check_counts(), ["texture image 'broken.png' unreadable", "texture size unknown"]),
    Handled("obj-missing-image", "img.obj",
            lambda p: ((p.parent / "m.mtl").write_text("newmtl a\nmap_Kd gone.png\n"),
                       text("mtllib m.mtl\nusemtl a\n" + GOOD)(p))[-1],
            check_counts(), ["texture image 'gone.png' not found: texture size unknown"]),
    Handled("obj-binary-mtl", "bm.obj",
            lambda p: ((p.parent / "m.mtl").write_bytes(b"newmtl a\0\n"),
                       text("mtllib m.mtl\nusemtl a\n" + GOOD)(p))[-1],
            check_counts(), ["material library 'm.mtl' unreadable", "binary data"]),
    Handled("obj-polygon-100", "poly.obj", text(polygon(100)), check_polygon),
    Handled("obj-duplicate-triangles", "dup.obj", text(GOOD + "f 1/1 2/2 3/3\n"),
            lambda m, r: (r.textures[0].overlap == 1.0 and r.scores.efficiency_inf == 1.0
                          and r.scores.utilization == 0.5)
            or pytest.fail(f"{r.textures[0].overlap} {r.scores.efficiency_inf}")),
    Handled("obj-one-zero-uv-face", "zuv.obj",
            text(TRI + "vt 2 0\nf 1/1 2/2 3/3\nf 1/1 2/2 3/4\n"), check_counts(n_degenerate_uv=1)),
    Handled("obj-one-zero-area-face", "z3.obj", text(TRI + "f 1/1 2/2 3/3\nf 1/1 1/2 3/3\n"),
            check_counts(n_degenerate_3d=1)),
    Handled("obj-collinear-face", "col.obj", text("v 2 0 0\n" + TRI + "f 2/1 3/2 4/3\nf 2/1 3/2 1/3\n"),
            check_counts(n_degenerate_3d=1)),
    Handled("obj-1e30", "big.obj", text(GOOD.replace("v 1 0 0", "v 1e30 0 0")
                                        .replace("v 0 1 0", "v 0 1e30 0")), check_scale(1e30)),
    Handled("obj-1e-30", "small.obj", text(GOOD.replace("v 1 0 0", "v 1e-30 0 0")
                                           .replace("v 0 1 0", "v 0 1e-30 0")), check_scale(1e-30)),
    Handled("obj-faces-without-uv", "some.obj", text(GOOD + "f 1 2 3\n"),
            check_counts(), ["1 of 2 faces have no texture coordinates: left out"]),
    Handled("ply-ascii", "a.ply", ply("ascii"), lambda m, r: same_mesh_as_good(m)),
    Handled("ply-binary-le", "le.ply", ply("binary_little_endian"), lambda m, r: same_mesh_as_good(m)),
    Handled("ply-binary-be", "be.ply", ply("binary_big_endian"), lambda m, r: same_mesh_as_good(m)),
    Handled("glb-points-and-triangles", "mix.glb",
            gltf(lambda g: g.doc["meshes"][0]["primitives"].append(
                {**g.doc["meshes"][0]["primitives"][0], "mode": 0}), glb=True),
            lambda m, r: m.n_faces == 1 or pytest.fail(), ["(mode POINTS) skipped: not triangles"]),
    Handled("glb-trailing-bytes", "tail.glb",
            lambda p: text(gltf(glb=True)(p).read_bytes() + b"\0" * 1000)(p),
            lambda m, r: m.vertices.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]] or pytest.fail()),
]  # fmt: skip


@pytest.mark.parametrize("case", HANDLED, ids=[c.id for c in HANDLED])
def test_handled_input_scores_as_documented(tmp_path, capsys, case):
    path = case.make(tmp_path / case.name)
    mesh, report = api.load_and_score(path, texture_size=(1024, 1024))
    case.check(mesh, report)
    for fragment in case.notes:
        assert any(fragment in n for n in mesh.notes), (fragment, mesh.notes)
    code = main(["score", str(path), "--texture-size", "1024x1024"])
    out, err = capsys.readouterr()
    assert code == EXIT_OK and "Traceback" not in err
    assert all(line.startswith("note: ") for line in err.strip().splitlines() if line), err


def test_ply_formats_and_obj_quirks_give_the_same_mesh(tmp_path):
    """The ascii and both binary PLYs, and every OBJ spelling above, are one mesh."""
    meshes = [
        load_mesh(c.make(tmp_path / f"{k}-{c.name}"))
        for k, c in enumerate(HANDLED)
        if c.check in (efficiency_one,) or c.id.startswith("ply-")
    ]
    assert len(meshes) == 9
    for m in meshes:
        same_mesh_as_good(m)


def test_strict_scores_zero_uv_faces_as_infinite(tmp_path, capsys):
    path = text(TRI.replace("vt 0 1", "vt 2 0") + "f 1/1 2/2 3/3\n")(tmp_path / "zuv.obj")
    report = api.score_file(path, strict=True)
    assert report.scores.M_inf == np.inf and report.defects["n_degenerate_uv"] == 1
    assert main(["score", str(path), "--strict", "--json"]) == 1  # a quality gate, not bad input
    doc = json.loads(capsys.readouterr().out)
    assert doc["results"][0]["M_inf"] == "inf" and doc["status"] == "ok"


def test_batch_reports_every_bad_file_and_scores_the_others(tmp_path, capsys):
    good = text(GOOD)(tmp_path / "good.obj")
    bads = [c.make(tmp_path / f"{k}-{c.name}") for k, c in enumerate(BAD[:12]) if not c.setup]
    code = main(["score", "--json", str(bads[0]), str(good), *map(str, bads[1:])])
    out, err = capsys.readouterr()
    doc = json.loads(out)
    assert code == EXIT_INPUT and doc["status"] == "partial"
    assert [r["source"] for r in doc["results"]] == [str(good)]
    assert [e["path"] for e in doc["errors"]] == [str(p) for p in bads]
    assert len(err.strip().splitlines()) == len(bads)


@pytest.mark.parametrize("args, message", [
    (["--density", "nan"], "Invalid value for '--density': expected a positive finite number"),
    (["--density", "0"], "expected a positive finite number, got 0.0"),
    (["--fail-below", "inf"], "Invalid value for '--fail-below': expected a finite number"),
    (["--texture-size", "0x4"], "expected positive sizes"),
    (["--per-face", "out.txt"], "--per-face: expected a .npz or .csv path"),
])  # fmt: skip
def test_bad_options_are_usage_errors(tmp_path, capsys, args, message):
    path = text(GOOD)(tmp_path / "good.obj")
    assert main(["score", str(path), *args]) == 2
    assert message in capsys.readouterr().err
