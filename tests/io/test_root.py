"""The asset root: nothing outside it is opened, whatever the asset names.

Each hostile reference (a path that climbs out, an absolute path, percent-encoded
climbs, ``file:`` and ``http:`` URIs, a symlink that leaves the folder) is
checked three ways: the documented outcome (a glTF buffer fails the file with
one line; an image or a material library gets a note and an unknown size), an
audit hook that records every file the process opens while loading (none may
lie outside the root), and a FIFO in the outside file's place (reading it
would block: the load must return).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import PIL.Image
import pytest
from io_helpers import make_png, small_gltf, write_ply

from sampeff import api
from sampeff.cli import EXIT_INPUT, EXIT_OK, EXIT_USAGE, main
from sampeff.errors import MeshFormatError, OutsideRootError
from sampeff.io import files_read, load_geometry, load_mesh, references

ROOT = Path(__file__).resolve().parent.parent.parent
TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"

# --------------------------------------------------------------------------- watching opens

_OPENED: list[str] | None = None


def _audit(event, args):
    if _OPENED is not None and event == "open" and isinstance(args[0], str | bytes):
        _OPENED.append(os.fsdecode(args[0]))


sys.addaudithook(_audit)  # for this process; idle unless a test is recording
PIL.Image.init()  # its plugins imported now, not while a load is watched


def opened_during(fn, *args, **kwargs):
    """``(result or exception, paths opened)`` of a call, Python's own modules left out."""
    global _OPENED
    _OPENED = []
    try:
        result = fn(*args, **kwargs)
    except Exception as err:  # noqa: BLE001 - the caller checks what it is
        result = err
    finally:
        opened, _OPENED = _OPENED, None
    modules = tuple(os.path.realpath(p) for p in sys.path if p and os.path.isdir(p))
    return result, [p for p in opened if not os.path.realpath(p).startswith(modules)]


def assert_nothing_outside(root, mesh_path, opened):
    root = os.path.realpath(root)
    outside = [p for p in opened if os.path.realpath(p) != os.path.realpath(mesh_path)
               and not os.path.realpath(p).startswith(root + os.sep)]  # fmt: skip
    assert outside == []


# --------------------------------------------------------------------------- builders


def gltf(folder, uri, *, name="m.gltf", image_uri=None):
    """A one-triangle glTF in ``folder`` whose buffer 0 is ``uri`` (its bytes are the caller's
    to place); with ``image_uri``, a base-colour image."""
    g = small_gltf()
    doc = json.loads(json.dumps(g.doc))
    doc["buffers"][0].update(uri=uri, byteLength=len(g.bin))
    if image_uri is not None:
        doc["images"] = [{"uri": image_uri}]
        doc["textures"] = [{"source": 0}]
        doc["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
        doc["meshes"][0]["primitives"][0]["material"] = 0
    path = Path(folder) / name
    path.write_text(json.dumps(doc))
    return path, bytes(g.bin)


@pytest.fixture
def tree(tmp_path):
    """``tmp/outside.bin`` (the buffer), ``tmp/outside.png``, ``tmp/outside.mtl``, and the
    asset folder ``tmp/a/b`` two levels down."""
    folder = tmp_path / "a" / "b"
    folder.mkdir(parents=True)
    _, data = gltf(folder, "x.bin")
    (tmp_path / "outside.bin").write_bytes(data)
    make_png(tmp_path / "outside.png", (32, 16))
    (tmp_path / "outside.mtl").write_text("newmtl a\nmap_Kd outside.png\n")
    return folder


ESCAPES = {
    "climb": "../../outside.bin",
    "percent-climb": "..%2F..%2Foutside.bin",
    "percent-dots": "%2E%2E/%2E%2E/outside.bin",
    "percent-all": "%2E%2E%2F%2E%2E%2Foutside.bin",
    "absolute": "{tmp}/outside.bin",
    "file-uri": "file://{tmp}/outside.bin",
    "http": "http://127.0.0.1:9/outside.bin",
    "https": "https://example.invalid/outside.bin",
    "drive": "C:outside.bin",
}


def escape(uri, tmp):
    return uri.replace("{tmp}", str(tmp))


# --------------------------------------------------------------------------- glTF buffers


@pytest.mark.parametrize("uri", list(ESCAPES.values()), ids=list(ESCAPES))
def test_a_gltf_buffer_outside_the_root_fails_the_file_and_is_never_opened(tree, uri):
    uri = escape(uri, tree.parent.parent)
    path, _ = gltf(tree, uri)
    result, opened = opened_during(load_mesh, path)
    assert isinstance(result, OutsideRootError)
    message = str(result)
    assert message.startswith(f"{path}: buffer 0: {uri!r} ")
    assert f"outside the asset root ({os.path.realpath(tree)})" in message
    relative = not ("://" in uri or uri.startswith(("/", "C:")))
    assert message.endswith("pass --root to widen it") == relative
    assert set(opened) == {str(path)}  # the glTF alone (its head, then the whole)
    assert_nothing_outside(tree, path, opened)


def test_the_cli_refuses_it_in_one_line_and_root_widens(tree, capsys):
    path, _ = gltf(tree, "../../outside.bin")
    assert main(["score", str(path), "--json"]) == EXIT_INPUT
    out, err = capsys.readouterr()
    root = os.path.realpath(tree)
    assert err.splitlines() == [
        (f"sampeff: {path}: buffer 0: '../../outside.bin' is outside the asset root ({root}); "
         "pass --root to widen it")
    ]
    doc = json.loads(out)
    assert [(e["code"], e["path"]) for e in doc["errors"]] == [("outside_root", str(path))]
    # --root widens the root: the same file is read, and the reference says so
    assert main(["score", str(path), "--json", "--root", str(tree.parent.parent)]) == EXIT_OK
    result = json.loads(capsys.readouterr().out)["results"][0]
    assert result["n_faces"] == 1
    assert result["references"] == [{
        "kind": "buffer 0", "name": "../../outside.bin", "referrer": str(path),
        "status": "read", "path": str(tree.parent.parent / "outside.bin"),
    }]  # fmt: skip
    mesh = load_mesh(path, root=tree.parent.parent)
    assert files_read(mesh) == (str(path), str(tree.parent.parent / "outside.bin"))
    assert load_geometry(path, root=tree.parent.parent)[1].tolist() == [[0, 1, 2]]
    with pytest.raises(OutsideRootError):
        load_geometry(path)
    assert api.score_file(path, root=tree.parent.parent).scores.M_inf > 0
    assert api.score(path, root=tree.parent.parent).n_faces == 1
    # a root that is not a folder is a usage error, before anything is read
    assert main(["score", str(path), "--root", str(tree / "nope")]) == EXIT_USAGE
    capsys.readouterr()


def test_etc_passwd_as_a_buffer_is_never_read_nor_exported(tmp_path, capsys):
    """The exfiltration: POSITION from /etc/passwd, exported as a coloured PLY."""
    folder = tmp_path / "upload"
    folder.mkdir()
    path, _ = gltf(folder, "../../../../../../../../etc/passwd")
    doc = json.loads(path.read_text())
    doc["buffers"][0]["byteLength"] = 36
    path.write_text(json.dumps(doc))
    out = tmp_path / "out"
    out.mkdir()
    code = main(["show", str(path), "-o", str(out / "p.png"), "--export-colored",
                 str(out / "c.ply")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == EXIT_INPUT and list(out.iterdir()) == []
    assert err.count("\n") == 1 and "outside the asset root" in err
    assert "indices[" not in err and "root:" not in err  # nothing of the file is quoted


def test_symlinks_leaving_the_root_are_outside_and_those_inside_are_read(tree):
    (tree / "link.bin").symlink_to(tree.parent.parent / "outside.bin")
    path, data = gltf(tree, "link.bin")
    result, opened = opened_during(load_mesh, path)
    assert isinstance(result, OutsideRootError) and "'link.bin' is outside" in str(result)
    assert_nothing_outside(tree, path, opened)
    (tree / "sub").mkdir()
    (tree / "sub" / "real.bin").write_bytes(data)
    (tree / "inside.bin").symlink_to(tree / "sub" / "real.bin")
    path, _ = gltf(tree, "inside.bin")
    mesh, opened = opened_during(load_mesh, path)
    assert mesh.n_faces == 1
    assert files_read(mesh) == (str(path), str(tree / "sub" / "real.bin"))
    assert_nothing_outside(tree, path, opened)
    # a folder symlink that leaves the root, then climbs back in: still judged by its target
    (tree / "up").symlink_to(tree.parent.parent)
    path, _ = gltf(tree, "up/outside.bin")
    assert isinstance(opened_during(load_mesh, path)[0], OutsideRootError)


def test_a_symlinked_mesh_file_resolves_beside_the_link(tmp_path):
    """The named file may be a link: its folder (the user's) is the root and the base of its
    references; the mesh file itself is read through the link."""
    store, library = tmp_path / "store", tmp_path / "library"
    store.mkdir()
    library.mkdir()
    path, data = gltf(store, "m.bin")
    (store / "m.bin").write_bytes(data)
    (library / "m.gltf").symlink_to(path)
    with pytest.raises(MeshFormatError, match=r"file 'm\.bin' not found \(.*library/m\.bin\)"):
        load_mesh(library / "m.gltf")
    (library / "m.bin").write_bytes(data)
    assert files_read(load_mesh(library / "m.gltf")) == (str(path), str(library / "m.bin"))


# --------------------------------------------------------------------------- images, MTL


def ply_with_texture(path, name):
    v = [("x", "float"), ("y", "float"), ("z", "float"), ("s", "float"), ("t", "float")]
    rows = [(0, 0, 0, 0, 0), (1, 0, 0, 1, 0), (0, 1, 0, 0, 1)]
    write_ply(path, "ascii", [("vertex", v, rows),
                              ("face", [("vertex_indices", ("uchar", "int"))], [((0, 1, 2),)])],
              comments=[f"TextureFile {name}"])  # fmt: skip
    return path


def asset(kind, folder, name):
    """A mesh in ``folder`` whose texture image (or material library) is ``name``."""
    if kind == "gltf":
        path, data = gltf(folder, "m.bin", image_uri=name)
        (folder / "m.bin").write_bytes(data)
        return path
    if kind == "ply":
        return ply_with_texture(folder / "m.ply", name)
    path = folder / "m.obj"
    if kind == "mtllib":
        path.write_text(f"mtllib {name}\nusemtl a\n{TRI}f 1/1 2/2 3/3\n")
    else:  # map_Kd
        (folder / "m.mtl").write_text(f"newmtl a\nmap_Kd {name}\n")
        path.write_text(f"mtllib m.mtl\nusemtl a\n{TRI}f 1/1 2/2 3/3\n")
    return path


IMAGE_ESCAPES = {
    "climb": "../../outside.{ext}",
    "absolute": "{tmp}/outside.{ext}",
    "file-uri": "file://{tmp}/outside.{ext}",
    "http": "http://127.0.0.1:9/outside.{ext}",
    "percent": "..%2F..%2Foutside.{ext}",
}


@pytest.mark.parametrize("kind", ["gltf", "ply", "mtllib", "map_Kd"])
@pytest.mark.parametrize("how", list(IMAGE_ESCAPES), ids=list(IMAGE_ESCAPES))
def test_an_image_or_mtl_outside_gets_a_note_and_an_assumed_size(tree, kind, how, capsys):
    ext = "mtl" if kind == "mtllib" else "png"
    name = escape(IMAGE_ESCAPES[how], tree.parent.parent).replace("{ext}", ext)
    path = asset(kind, tree, name)
    mesh, opened = opened_during(load_mesh, path)
    assert_nothing_outside(tree, path, opened)
    assert [t.size for t in mesh.textures] == [None]
    what = "material library" if kind == "mtllib" else "texture image"
    percent_obj = how == "percent" and kind in ("ply", "mtllib", "map_Kd")
    if percent_obj:  # OBJ, MTL and PLY hold file names: the name first, as written (inside,
        # missing), then decoded (outside: not opened)
        assert [r.status for r in mesh.references if r.name == name] == ["missing"]
        assert any(f"{name!r} not found" in n for n in mesh.notes), mesh.notes
    else:
        assert any(n.startswith(f"{what} {name!r} is ") and "outside the asset root" in n
                   for n in mesh.notes), mesh.notes  # fmt: skip
        assert [r.status for r in mesh.references if r.name == name] == ["outside"]
    # the table marks the size as assumed; the file scores (exit 0)
    assert main(["score", str(path)]) == EXIT_OK
    assert "1024x1024?" in capsys.readouterr().out
    # widened, what lies in the new root is read (URIs and absolute paths stay outside)
    wide = load_mesh(path, root=tree.parent.parent)
    read = [r for r in wide.references if r.name == name]
    assert [r.status for r in read] == (["read"] if how in ("climb", "percent") else ["outside"])
    if how == "climb":
        assert [t.size for t in wide.textures] == [(32, 16)]


def test_an_mtl_map_falls_back_to_its_name_beside_the_mtl_inside_the_root(tree):
    """Exporters write absolute or Windows paths: the base name beside the MTL is read, the
    path as written is not."""
    make_png(tree / "outside.png", (8, 4))
    for name in ("../../outside.png", str(tree.parent.parent / "outside.png"),
                 "C:\\textures\\outside.png"):  # fmt: skip
        path = asset("map_Kd", tree, name)
        mesh, opened = opened_during(load_mesh, path)
        assert [t.size for t in mesh.textures] == [(8, 4)]
        assert_nothing_outside(tree, path, opened)
        assert [(r.kind, r.status, r.path) for r in mesh.references] == [
            ("mtllib", "read", str(tree / "m.mtl")), ("map_Kd", "read", str(tree / "outside.png"))
        ]  # fmt: skip


def test_fifos_never_block_a_load(tree):
    """A FIFO outside (a reference that escapes) and inside the root (a texture): a read would
    block for ever; the load returns, in a child process guarded by a timeout."""
    os.unlink(tree.parent.parent / "outside.bin")
    os.mkfifo(tree.parent.parent / "outside.bin")
    os.mkfifo(tree / "tex.png")
    os.mkfifo(tree / "lib.mtl")
    cases = [gltf(tree, "../../outside.bin", name="escape.gltf")[0]]
    cases.append(asset("map_Kd", tree, "tex.png"))
    (tree / "mtl.obj").write_text(f"mtllib lib.mtl\n{TRI}f 1/1 2/2 3/3\n")
    cases.append(tree / "mtl.obj")
    script = (
        "import sys\nfrom sampeff.io import load_mesh\n"
        "for p in sys.argv[1:]:\n"
        "    try:\n        m = load_mesh(p)\n        print('ok', m.notes)\n"
        "    except Exception as e:\n        print('error', type(e).__name__)\n"
    )
    proc = subprocess.run([sys.executable, "-c", script, *map(str, cases)], capture_output=True,
                          text=True, timeout=120, cwd=ROOT, check=False)  # fmt: skip
    lines = proc.stdout.splitlines()
    assert proc.returncode == 0, proc.stderr
    assert lines[0] == "error OutsideRootError"
    assert lines[1].startswith("ok") and "texture image 'tex.png'" in lines[1]
    assert lines[2].startswith("ok") and "material library 'lib.mtl' not found" in lines[2]


# --------------------------------------------------------------------------- references()


def test_references_lists_every_file_an_asset_names_without_loading_it(tree):
    (tree / "m.mtl").write_text(
        "newmtl a\nmap_Kd -s 1 1 1 tex.png\nmap_Bump bump.png\nbump ../../b.png\n"
        "disp -mm 0 1 d.png\nnewmtl b\nmap_Ks spec.png\n"
    )
    make_png(tree / "tex.png", (4, 4))
    (tree / "m.obj").write_text(f"mtllib m.mtl \\\n ../../outside.mtl\nusemtl a\n{TRI}f 1/1 2/2 3/3\n")
    refs, opened = opened_during(references, tree / "m.obj")
    assert_nothing_outside(tree, tree / "m.obj", opened)
    got = [(r.kind, r.name, r.status) for r in refs]
    assert got == [
        ("mtllib", "m.mtl", "read"), ("map_Bump", "bump.png", "missing"),
        ("bump", "../../b.png", "outside"), ("disp", "d.png", "missing"),
        ("map_Ks", "spec.png", "missing"), ("mtllib", "../../outside.mtl", "outside"),
        ("map_Kd", "tex.png", "found"),
    ]  # fmt: skip
    mesh = load_mesh(tree / "m.obj")
    loaded = {(r.kind, r.name) for r in mesh.references}
    assert loaded <= {(r.kind, r.name) for r in refs}  # the scan covers what the loader met
    # glTF: every buffer and image URI, data URIs aside; PLY: TextureFile comments
    path, _ = gltf(tree, "../../outside.bin", image_uri="tex.png")
    doc = json.loads(path.read_text())
    doc["images"].append({"uri": "data:image/png;base64,AAAA"})
    path.write_text(json.dumps(doc))
    got = [(r.kind, r.name, r.status) for r in references(path)]
    assert got == [("buffer 0", "../../outside.bin", "outside"), ("image 0", "tex.png", "found")]
    ply = ply_with_texture(tree / "t.ply", "../x.png")
    assert [(r.kind, r.status) for r in references(ply)] == [("TextureFile", "outside")]
    # candidates: every local path a name may stand for (for outputs to avoid)
    ref = next(r for r in references(tree / "m.obj") if r.kind == "bump")
    assert str(tree.parent.parent / "b.png") in ref.candidates
    assert str(tree / "b.png") in ref.candidates  # the base-name fallback


def test_files_read_are_what_a_cache_must_hash(tree):
    make_png(tree / "tex.png", (4, 4))
    path = asset("map_Kd", tree, "tex.png")
    assert files_read(load_mesh(path)) == tuple(str(tree / n) for n in ("m.obj", "m.mtl",
                                                                         "tex.png"))
    mesh = api.load(path)
    report = api.score_mesh(mesh)
    assert [r["status"] for r in report.to_dict()["references"]] == ["read", "read"]
    assert np.isfinite(report.scores.M_inf)
