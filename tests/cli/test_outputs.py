"""Nothing lost: inputs are never touched, outputs appear whole or not at all.

Every file sampeff writes goes through ``sampeff.io.write_atomic`` / ``save_mesh``
(a temporary file in the target's folder, synced, then renamed): a failing or
interrupted write leaves the old file (or none) and no temporary file; scoring
leaves the input's bytes and modification time as they were; a batch with a
bad file scores the others.
"""

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
from io_helpers import make_png, small_gltf, write_ply

from sampeff import api
from sampeff.cli import EXIT_INPUT, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, main
from sampeff.io import _common, save_mesh, write_atomic
from sampeff.mesh import Texture, make_uvmesh

ROOT = Path(__file__).resolve().parent.parent.parent
GOOD = "mtllib m.mtl\nusemtl a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"

#: what writes a file, outside the one module that does it atomically
WRITES = re.compile(
    r"""\bopen\([^)]*,\s*(mode\s*=\s*)?["'][^"']*[wax+][^"']*["']|\.write_(bytes|text)\(|\bos\.(open|fdopen|replace"""
    r"""|rename|remove|unlink)\(|\bshutil\.|mkstemp|NamedTemporaryFile|\.to_csv\("""
    r"""|np\.save(txt|z)?\((?!buf)|\.savefig\((?!buf)|\bImage\.[a-z]+\([^)]*\)\.save\("""
    r"""|\.tofile\("""
)


#: modules allowed to write: the atomic writer itself, the unwrap workers' scratch logs
#: (in the system's temporary folder, removed in a ``finally`` even on Ctrl-C), the
#: benchmark's scratch files (its C reference and peak-memory probes, in its own folder), and
#: the Blender add-on's temporary export for the sampeff command (it runs inside Blender,
#: where the library may be missing; a temporary folder removed afterwards), and the results
#: database's writer lock (``<db>.lock``, removed when the batch ends)
ALLOWED_WRITERS = {
    "sampeff/io/_common.py", "sampeff/unwrap/_worker.py", "sampeff/perf/bench.py",
    "sampeff/blender/addon/export.py", "sampeff/batch/_db.py",
}


def test_every_writer_goes_through_write_atomic():
    """Static check of the library and the sphere package: only io/_common.py writes outputs."""
    offenders = []
    for folder in ("sampeff", "sphere"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            if path.relative_to(ROOT).as_posix() in ALLOWED_WRITERS:
                continue
            for n, line in enumerate(path.read_text().splitlines(), 1):
                code = line.split("#", 1)[0]
                if WRITES.search(code) and ">>>" not in line and "..." not in line[:8]:
                    offenders.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert offenders == []


def inputs(tmp_path):
    """One mesh of each format, with side files (MTL, image, .bin)."""
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "m.mtl").write_text("newmtl a\nmap_Kd tex.png\n")
    make_png(folder / "tex.png", (8, 8))
    (folder / "a.obj").write_text(GOOD)
    small_gltf().save_gltf(folder / "b.gltf", bin_name="b.bin")
    small_gltf().save_glb(folder / "c.glb")
    v = [("x", "float"), ("y", "float"), ("z", "float"), ("s", "float"), ("t", "float")]
    rows = [(0, 0, 0, 0, 0), (1, 0, 0, 1, 0), (0, 1, 0, 0, 1)]
    face = ("face", [("vertex_indices", ("uchar", "int"))], [((0, 1, 2),)])
    write_ply(folder / "d.ply", "binary_little_endian", [("vertex", v, rows), face])
    past = 1_000_000_000  # an old mtime, so that any rewrite would show
    for p in folder.iterdir():
        os.utime(p, ns=(past, past))
    return folder


def snapshot(folder):
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(folder.iterdir())}


def test_scoring_never_touches_the_inputs(tmp_path, capsys, monkeypatch):
    folder = inputs(tmp_path)
    before = snapshot(folder)
    meshes = [str(folder / n) for n in ("a.obj", "b.gltf", "c.glb", "d.ply")]
    out = tmp_path / "out"
    out.mkdir()
    monkeypatch.chdir(out)
    assert main(["score", *meshes, "--json", "--per-face", str(out / "{stem}.npz")]) == EXIT_OK
    assert main(["show", meshes[0], "-o", str(out / "a.png"), "--export-colored",
                 str(out / "a.ply")]) == EXIT_OK  # fmt: skip
    assert main(["report", *meshes, "-o", str(out / "r.html")]) == EXIT_OK
    for m in meshes:
        api.load_and_score(m, per_face=True)
    capsys.readouterr()
    assert snapshot(folder) == before  # same bytes, same mtimes, no new file
    assert sorted(p.name for p in out.iterdir()) == [
        "a.npz", "a.ply", "a.png", "b.npz", "c.npz", "d.npz", "r.html"
    ]


def test_writing_next_to_the_input_leaves_it_alone(tmp_path, capsys):
    folder = inputs(tmp_path)
    before = snapshot(folder)
    assert main(["score", str(folder / "a.obj"), "--per-face", str(folder / "a-faces.csv")]) == 0
    after = snapshot(folder)
    assert after.pop("a-faces.csv")[0].startswith(b"face,")
    assert after == before


@pytest.fixture
def mesh():
    return make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], [[0, 0], [1, 0], [0, 1]],
                       textures=[Texture("a", None, (8, 8))])  # fmt: skip


def only(folder):
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize("error", [OSError(28, "No space left on device"), KeyboardInterrupt()],
                         ids=["disk-full", "ctrl-c"])  # fmt: skip
@pytest.mark.parametrize("suffix", [".obj", ".ply", ".glb"])
def test_a_mesh_write_failing_midway_leaves_the_old_file_and_no_temporary(
    tmp_path, mesh, monkeypatch, error, suffix
):
    target = save_mesh(mesh, tmp_path / f"m{suffix}")
    old = {name: (tmp_path / name).read_bytes() for name in only(tmp_path)}
    real_fsync = os.fsync
    calls = []

    def failing_fsync(fd):  # the second file (OBJ after its MTL) or the first fails
        calls.append(fd)
        if len(calls) == (2 if suffix == ".obj" else 1):
            raise error
        real_fsync(fd)

    monkeypatch.setattr(_common.os, "fsync", failing_fsync)
    bigger = mesh.replace(vertices=mesh.vertices * 2, textures=[Texture("b", None, (8, 8))])
    with pytest.raises(type(error)):
        save_mesh(bigger, target)
    assert {name: (tmp_path / name).read_bytes() for name in only(tmp_path)} == old


@pytest.mark.parametrize("error", [OSError(5, "Input/output error"), KeyboardInterrupt()],
                         ids=["io-error", "ctrl-c"])  # fmt: skip
def test_write_atomic_failing_midway_leaves_no_file(tmp_path, error):
    target = tmp_path / "report.html"

    def half(fh):
        fh.write(b"<html>" * 1000)
        raise error

    with pytest.raises(type(error)):
        write_atomic(target, half)
    assert only(tmp_path) == []
    write_atomic(target, "old")
    with pytest.raises(type(error)):
        write_atomic(target, half)
    assert only(tmp_path) == ["report.html"] and target.read_text() == "old"


def test_cli_output_failure_names_the_output_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    src = tmp_path / "a.obj"
    src.write_text(GOOD.replace("mtllib m.mtl\n", ""))
    out = tmp_path / "faces.npz"
    out.write_bytes(b"previous")
    def full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(_common.os, "fsync", full)
    assert main(["score", str(src), "--per-face", str(out), "--json"]) == EXIT_INPUT
    captured = capsys.readouterr()
    errors = [line for line in captured.err.splitlines() if line.startswith("sampeff:")]
    assert errors == [f"sampeff: {out}: no space left on device"]
    doc = json.loads(captured.out)  # the scores stand; the error is the output's
    assert doc["status"] == "partial" and len(doc["results"]) == 1
    assert [(e["code"], e["path"]) for e in doc["errors"]] == [("write_failed", str(out))]
    assert out.read_bytes() == b"previous" and only(tmp_path) == ["a.obj", "faces.npz"]
    # a folder that is missing or not a folder: refused before any work, as a usage error
    for bad, words in [(tmp_path / "missing" / "f.npz", "does not exist"),
                       (tmp_path / "a.obj" / "f.npz", "does not exist")]:  # fmt: skip
        assert main(["score", str(src), "--per-face", str(bad)]) == EXIT_USAGE
        assert words in capsys.readouterr().err
    assert only(tmp_path) == ["a.obj", "faces.npz"]


@pytest.mark.parametrize("command", ["score", "show", "report"])
def test_ctrl_c_during_a_cli_write_exits_130_and_leaves_nothing(tmp_path, capsys, monkeypatch,
                                                                command):  # fmt: skip
    src = tmp_path / "a.obj"
    src.write_text(GOOD.replace("mtllib m.mtl\n", ""))
    out = tmp_path / "out"
    out.mkdir()

    def interrupted(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(_common.os, "fsync", interrupted)
    args = {"score": ["score", str(src), "--per-face", str(out / "f.npz")],
            "show": ["show", str(src), "-o", str(out / "a.png")],
            "report": ["report", str(src), "-o", str(out / "r.html")]}[command]  # fmt: skip
    assert main(args) == EXIT_INTERRUPTED
    assert "sampeff: interrupted" in capsys.readouterr().err
    assert only(out) == [] and only(tmp_path) == ["a.obj", "out"]


def test_outputs_never_overwrite_an_input_or_each_other(tmp_path, capsys):
    folder = inputs(tmp_path)
    before = snapshot(folder)
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "a.ply").write_bytes((folder / "d.ply").read_bytes())
    two = [str(folder / "d.ply"), str(tmp_path / "x" / "a.ply"), str(folder / "a.obj")]
    assert main(["score", *two, "--per-face", str(tmp_path / "{stem}.npz")]) == 2
    assert "would both write" in capsys.readouterr().err
    assert not list(tmp_path.glob("*.npz"))
    (folder / "link.ply").symlink_to(folder / "d.ply")
    for target in (folder / "d.ply", folder / "link.ply"):
        code = main(["show", str(folder / "d.ply"), "-o", str(tmp_path / "p.png"),
                     "--export-colored", str(target)])  # fmt: skip
        assert code == 2 and "is the input mesh" in capsys.readouterr().err
    (folder / "link.ply").unlink()
    assert snapshot(folder) == before and not (tmp_path / "p.png").exists()


def test_batch_with_bad_files_scores_the_others(tmp_path, capsys):
    folder = inputs(tmp_path)
    (folder / "bad.obj").write_text("v 0 0 0\nf 1 2 3\n")
    (folder / "worse.glb").write_bytes(b"glTF\x02\0\0\0")
    (folder / "empty.ply").write_bytes(b"")
    good = [folder / n for n in ("a.obj", "b.gltf", "c.glb", "d.ply")]
    bad = [folder / n for n in ("bad.obj", "worse.glb", "empty.ply")]
    order = [bad[0], good[0], good[1], bad[1], good[2], good[3], bad[2]]
    out = tmp_path / "out"
    out.mkdir()
    code = main(["score", *map(str, order), "--per-face", str(out / "{stem}.csv"), "-q"])
    stdout, err = capsys.readouterr()
    assert code == EXIT_INPUT
    lines = err.strip().splitlines()
    assert len(lines) == 3 and all(b.name in line for b, line in zip(bad, lines))
    assert only(out) == ["a.csv", "b.csv", "c.csv", "d.csv"]  # none for the bad ones
    for g in good:
        assert g.name in stdout
    np.testing.assert_equal(len((out / "a.csv").read_text().splitlines()), 2)


def test_sigterm_during_a_write_leaves_nothing(tmp_path):
    """``kill`` (SIGTERM) while an output is being written: exit 130, no file, no temporary.
    Run in a child process, which sends itself the signal from inside the write."""
    import subprocess
    import sys

    src = tmp_path / "a.obj"
    src.write_text(GOOD.replace("mtllib m.mtl\n", ""))
    out = tmp_path / "out"
    out.mkdir()
    script = (
        "import os, signal, sys\n"
        "from sampeff.io import _common\n"
        "from sampeff.cli import main\n"
        "_common.os.fsync = lambda fd: os.kill(os.getpid(), signal.SIGTERM)\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script, "score", str(src), "--per-face", str(out / "f.npz"), "-q"],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    assert proc.returncode == EXIT_INTERRUPTED, proc.stderr
    assert "sampeff: interrupted" in proc.stderr
    assert only(out) == []


# --------------------------------------------------------------------------- inputs' own files


def textured(folder, name="blob", image="blob.png", mtl=None, size=(12, 8)):
    """``folder/<name>.obj`` with its MTL (``mtl``, default ``<name>.mtl``) naming ``image``."""
    mtl = mtl or f"{name}.mtl"
    (folder / mtl).write_text(f"newmtl a\nmap_Kd {image}\n")
    if image and "/" not in image and not image.startswith("future"):
        if image.endswith(".png"):
            make_png(folder / image, size)
        else:
            (folder / image).write_bytes(b"not an image")
    (folder / f"{name}.obj").write_text(GOOD.replace("m.mtl", mtl))
    return folder / f"{name}.obj"


def refused(capsys, args, message):
    assert main(args) == EXIT_USAGE
    err = capsys.readouterr().err
    assert message in err, err
    return err


def test_show_refuses_to_overwrite_the_mesh_texture(tmp_path, capsys):
    mesh = textured(tmp_path)
    before = snapshot(tmp_path)
    err = refused(capsys, ["show", str(mesh), "-o", str(tmp_path / "blob.png")],
                  f"--output {tmp_path / 'blob.png'}: is blob.obj's texture (map_Kd 'blob.png'); "
                  "choose another name")  # fmt: skip
    assert err.strip().splitlines()[-1].startswith("Error: --output ")  # after click's usage
    assert snapshot(tmp_path) == before


def test_writes_refused_through_links_and_for_names_not_read(tmp_path, capsys):
    """A symlink or a hard link to a texture; a texture outside the root (never read) and a
    missing one (an output there would become the texture): all refused."""
    folder = tmp_path / "asset"
    folder.mkdir()
    mesh = textured(folder)
    (tmp_path / "alias.png").symlink_to(folder / "blob.png")
    os.link(folder / "blob.png", tmp_path / "hard.png")
    before = snapshot(folder)
    for out in ("alias.png", "hard.png"):
        refused(capsys, ["show", str(mesh), "-o", str(tmp_path / out)], "is blob.obj's texture")
    textured(folder, image="../up.png")
    make_png(tmp_path / "up.png", (4, 4))
    refused(capsys, ["show", str(mesh), "-o", str(tmp_path / "up.png")],
            "is blob.obj's texture (map_Kd '../up.png')")  # fmt: skip
    textured(folder, image="future.png")
    refused(capsys, ["show", str(mesh), "-o", str(folder / "future.png")],
            "is blob.obj's texture (map_Kd 'future.png')")  # fmt: skip
    assert (tmp_path / "up.png").exists() and not (folder / "future.png").exists()
    assert sorted(snapshot(folder)) == sorted(before)


def test_unwrap_refuses_outputs_that_replace_the_input_mtl_or_texture(tmp_path, capsys):
    """``unwrap a.obj -o lib.obj`` (lib.mtl is a's); ``unwrap x_in.obj -o x.obj`` (x_atlas.png is
    x_in's texture); refused before the method runs."""
    a = textured(tmp_path, "a", image="t.png", mtl="lib.mtl")
    before = snapshot(tmp_path)
    refused(capsys, ["unwrap", str(a), "-o", str(tmp_path / "lib.obj")],
            f"--output (its material library) {tmp_path / 'lib.mtl'}: is a.obj's material "
            "library (mtllib 'lib.mtl'); choose another name")  # fmt: skip
    x = textured(tmp_path, "x_in", image="x_atlas.png")
    before = snapshot(tmp_path)
    refused(capsys, ["unwrap", str(x), "-o", str(tmp_path / "x.obj")],
            "is x_in.obj's texture (map_Kd 'x_atlas.png')")
    assert snapshot(tmp_path) == before


def test_score_compare_and_rank_refuse_the_same(tmp_path, capsys):
    g = small_gltf()
    path = g.save_gltf(tmp_path / "m.gltf", bin_name="faces.npz")  # a buffer named like an output
    refused(capsys, ["score", str(path), "--per-face", str(tmp_path / "faces.npz")],
            "--per-face " + str(tmp_path / "faces.npz") + ": is m.gltf's buffer (buffer 0 "
            "'faces.npz')")  # fmt: skip
    mesh = textured(tmp_path, "c", image="c.xatlas_atlas.png")
    refused(capsys, ["compare", str(mesh), "--methods", "xatlas", "--output-dir", str(tmp_path)],
            "is c.obj's texture (map_Kd 'c.xatlas_atlas.png')")  # fmt: skip
    page = textured(tmp_path, "r", image="page.html")
    refused(capsys, ["rank", str(page), "--html", str(tmp_path / "page.html")],
            "--html " + str(tmp_path / "page.html") + ": is r.obj's texture")
    refused(capsys, ["report", str(page), "-o", str(tmp_path / "page.html")], "is r.obj's texture")


# --------------------------------------------------------------------------- output sets


def grid_obj(path, n=12):
    """An ``n`` x ``n`` grid OBJ without UVs (for unwrap): some 2n² faces, tens of kB."""
    xy = np.stack(np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0)), -1).reshape(-1, 2)
    lines = [f"v {x} {y} {0.05 * x * y}" for x, y in xy]
    for i in range(n):
        for j in range(n):
            a = i * (n + 1) + j + 1
            lines += [f"f {a} {a + 1} {a + n + 2}", f"f {a} {a + n + 2} {a + n + 1}"]
    path.write_text("\n".join(lines) + "\n")
    return path


def fail_on_second_file(monkeypatch):
    real = os.fsync
    calls = []

    def fsync(fd):
        calls.append(fd)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        real(fd)

    monkeypatch.setattr(_common.os, "fsync", fsync)
    return calls


@pytest.mark.parametrize("command", ["unwrap", "show", "compare", "optimize"])
def test_an_output_set_is_written_whole_or_not_at_all(tmp_path, capsys, monkeypatch, command):
    """The second file of a set fails: none of the set is left (no orphan atlas image, no
    MTL, no picture without its coloured mesh), and the message names the output."""
    src = tmp_path / "in"
    src.mkdir()
    mesh = grid_obj(src / "g.obj") if command not in ("show", "optimize") else src / "a.obj"
    if command in ("show", "optimize"):
        mesh.write_text(GOOD.replace("mtllib m.mtl\n", ""))
    out = tmp_path / "out"
    out.mkdir()
    args = {
        "unwrap": ["unwrap", str(mesh), "-o", str(out / "uw.obj")],
        "show": ["show", str(mesh), "-o", str(out / "p.png"), "--export-colored",
                 str(out / "c.ply")],
        "compare": ["compare", str(mesh), "--methods", "xatlas", "--output-dir",
                    str(out / "layouts"), "--html", str(out / "r.html")],
        "optimize": ["optimize", str(mesh), "-o", str(out / "o.obj"), "--picture",
                     str(out / "ba.png")],
    }[command]  # fmt: skip
    calls = fail_on_second_file(monkeypatch)
    assert main(args) == EXIT_INPUT
    err = capsys.readouterr().err
    assert "no space left on device" in err and str(out) in err
    assert len(calls) == 2 and only(out) == [] and only(src) == [mesh.name]


def test_a_file_size_limit_during_unwrap_leaves_no_orphan(tmp_path):
    """``ulimit -f``: the OBJ does not fit, its atlas image and MTL would; none is left."""
    import subprocess
    import sys

    mesh = grid_obj(tmp_path / "g.obj", n=20)
    out = tmp_path / "out"
    out.mkdir()
    script = (
        "import resource, signal, sys\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit: EFBIG\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))\n"
        "from sampeff.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script, "unwrap", str(mesh), "-o", str(out / "uw.obj"), "-q"],
        capture_output=True, text=True, timeout=300, cwd=ROOT, check=False,
        env={**os.environ, "PYTHONPATH": str(ROOT), "PYTHONDONTWRITEBYTECODE": "1"},
    )  # fmt: skip
    assert proc.returncode == EXIT_INPUT, proc.stderr
    assert "file too large" in proc.stderr.lower() and "uw.obj" in proc.stderr
    assert only(out) == []


# --------------------------------------------------------------------------- interrupts

#: a child running ``sampeff`` whose ``hook`` (a dotted name) is made to stop on its second
#: call: it says so on stderr and waits to be killed
_STALLING = (
    "import importlib, sys, time\n"
    "from sampeff.cli import main\n"
    "module, name = sys.argv[1].rsplit('.', 1)\n"
    "mod = importlib.import_module(module)\n"
    "real, calls = getattr(mod, name), []\n"
    "def stall(*a, **k):\n"
    "    calls.append(1)\n"
    "    if len(calls) == 2:\n"
    "        print('STALLED', file=sys.stderr, flush=True)\n"
    "        time.sleep(600)\n"
    "    return real(*a, **k)\n"
    "setattr(mod, name, stall)\n"
    "sys.exit(main(sys.argv[2:]))\n"
)


def interrupt(hook, args, signum):
    """Run ``sampeff ARGS`` in a child, send it ``signum`` once ``hook`` stalls; return
    ``(exit code, stdout, stderr)``."""
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-c", _STALLING, hook, *args], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    try:
        lines = []
        for line in proc.stderr:  # until the hook stalls (or the child ends)
            lines.append(line)
            if line.startswith("STALLED"):
                proc.send_signal(signum)
                break
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert any(line.startswith("STALLED") for line in lines), "".join(lines) + err
    return proc.returncode, out, "".join(lines) + err


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGINT"])
def test_score_json_interrupted_prints_the_document_and_exits_130(tmp_path, signame):
    import signal

    files = []
    for name in ("a", "b", "c"):
        (tmp_path / f"{name}.obj").write_text(GOOD.replace("mtllib m.mtl\n", ""))
        files.append(str(tmp_path / f"{name}.obj"))
    code, out, err = interrupt("sampeff.api.score_mesh", ["score", *files, "--json"],
                               getattr(signal, signame))  # fmt: skip
    assert code == EXIT_INTERRUPTED, err
    doc = json.loads(out)  # exactly one document
    assert doc["status"] == "error"
    assert [r["source"] for r in doc["results"]] == files[:1]  # the file done so far
    (entry,) = doc["errors"]
    assert entry["code"] == "interrupted" and entry["path"] == files[1]
    assert entry["message"] == f"interrupted by {signame} while reading {files[1]}; 1 result done"
    assert f"sampeff: interrupted ({signame})" in err


def test_every_json_command_survives_sigterm(tmp_path):
    """The same for a command of one mesh: rank stalls while reading its second layout."""
    import signal

    for name in ("a", "b"):
        (tmp_path / f"{name}.obj").write_text(GOOD.replace("mtllib m.mtl\n", ""))
    files = [str(tmp_path / "a.obj"), str(tmp_path / "b.obj")]
    code, out, err = interrupt("sampeff.api.load", ["rank", *files, "--json"], signal.SIGTERM)
    assert code == EXIT_INTERRUPTED, err
    doc = json.loads(out)
    assert doc["status"] == "error" and doc["results"] == []
    assert [(e["code"], e["path"]) for e in doc["errors"]] == [("interrupted", files[1])]
