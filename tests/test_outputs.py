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
from test_io import make_png, small_gltf, write_ply

from sampeff import api
from sampeff.cli import EXIT_INPUT, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, main
from sampeff.io import _common, save_mesh, write_atomic
from sampeff.mesh import Texture, make_uvmesh

ROOT = Path(__file__).resolve().parent.parent
GOOD = "mtllib m.mtl\nusemtl a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"

#: what writes a file, outside the one module that does it atomically
WRITES = re.compile(
    r"""\bopen\([^)]*,\s*(mode\s*=\s*)?["'][^"']*[wax+][^"']*["']|\.write_(bytes|text)\(|\bos\.(open|fdopen|replace"""
    r"""|rename|remove|unlink)\(|\bshutil\.|mkstemp|NamedTemporaryFile|\.to_csv\("""
    r"""|np\.save(txt|z)?\((?!buf)|\.savefig\((?!buf)|\bImage\.[a-z]+\([^)]*\)\.save\("""
    r"""|\.tofile\("""
)


#: modules allowed to write: the atomic writer itself, the unwrap workers' scratch logs
#: (in the system's temporary folder, removed in a ``finally`` even on Ctrl-C), and the
#: benchmark's scratch files (its C reference and peak-memory probes, in its own folder)
ALLOWED_WRITERS = {"sampeff/io/_common.py", "sampeff/worker.py", "sampeff/bench.py"}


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
        capture_output=True, text=True, timeout=120, cwd=ROOT, check=False,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    assert proc.returncode == EXIT_INTERRUPTED, proc.stderr
    assert "sampeff: interrupted" in proc.stderr
    assert only(out) == []
