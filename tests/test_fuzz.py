"""Inputs the fuzzer (``tests/fuzz.py``) found, replayed: each must now give its clear
error (or a report), through what ``sampeff score`` runs, on both OBJ engines.

Several findings were slow (minutes, or for ever): what bounds their work is
asserted as work, not seconds (the grid the coverage was measured on, or that it
gave up), here and in ``test_charts.py``; a wall-clock limit would fail on a slow
or busy machine, or on the run that pays numba's first compilation.

The files under ``tests/data/fuzz/`` are the fuzzer's own findings (minimal, as
found); the inline cases rebuild findings whose files were not kept.  A short
run of the fuzzer itself checks that it still works (``pytest -m fuzz`` and
``python tests/fuzz.py --format ... --minutes 10`` are the long runs).
"""

import json
import re
import struct
from pathlib import Path

import pytest
from io_helpers import small_gltf

import fuzz
from sampeff import api
from sampeff.errors import InvalidMeshError, MeshFormatError
from sampeff.io import _obj, load_mesh
from sampeff.report import json_safe

DATA = Path(__file__).resolve().parent / "data" / "fuzz"

#: file -> (exception or None for a report, message fragment); what each used to do
FOUND = {
    "obj-index-overflow.obj": (InvalidMeshError, "vertex index 299999999999999999999999 out of "
                               "range"),  # OverflowError in the line parser
    "obj-vt-index-overflow.obj": (InvalidMeshError, "index"),  # OverflowError, vt index
    "ply-unicode-digit-count.ply": (MeshFormatError, "bad element line"),  # int('³')
    "ply-huge-first-list.ply": (MeshFormatError, "data end early"),  # dtype too big
    "glb-zero-accessor-2e31.glb": (MeshFormatError, "expected at most 16777216 elements in an "
                                   "accessor without a bufferView"),  # 24 GiB np.zeros
    "obj-wrapping-uv-raster.obj": (None, 512),  # 300 MB per rasterized triangle, 25 s
    "glb-unhashable-children.glb": (MeshFormatError, r"node 0: children must be node indices, "
                                    r"got \[0, 1\]"),  # TypeError: unhashable type: 'list'
    # one face over 280,000 tiles (its own texture): its 7e7 pixel tests in one block of
    # numpy arrays, 1.5 GB and 3 s; now compiled on the 16² grid the test budget allows
    "glb-one-face-over-280k-tiles.glb": (None, [512, 512, 16]),
}  # fmt: skip


def run(path):
    """What ``sampeff score --json`` does with a file: the report as strict JSON."""
    mesh = load_mesh(path)
    report = api.score_mesh(mesh)
    json.dumps(json_safe(report.to_dict()), allow_nan=False)
    return report


@pytest.mark.parametrize("engine", ["numpy", "numba"])
@pytest.mark.parametrize("name", sorted(FOUND))
def test_fuzz_findings_stay_fixed(tmp_path, monkeypatch, name, engine):
    monkeypatch.setattr(_obj, "_NUMBA_MIN_BYTES", 1 << 62 if engine == "numpy" else 0)
    error, message = FOUND[name]
    path = tmp_path / name
    path.write_bytes((DATA / name).read_bytes())
    replay(path, error, message)


def replay(path, error, message):
    """The finding gives its error, or a report measured on the coverage grid ``message``
    (the asked 512², or 0: the tiles are too many to measure, for ever before; a list:
    the grid of each texture)."""
    if error is not None:
        with pytest.raises(error, match=message):
            run(path)
        return
    report = run(path)
    grids = message if isinstance(message, list) else [message] * len(report.textures)
    assert [t.coverage_grid for t in report.textures] == grids


def _glb_with_uv(value):
    g = small_gltf()
    acc = g.doc["accessors"][1]
    start = g.doc["bufferViews"][acc["bufferView"]]["byteOffset"]
    g.bin[start + 8 : start + 12] = struct.pack("<f", value)
    return g


INLINE = {
    "uv-1e301.obj": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1e301 0\nvt 0 1\nf 1/1 2/2 3/3\n",
                     InvalidMeshError, r"uv\[1\] = \[1e\+301, 0\.0\] is out of range"),
    "uv-wraps-1e9.obj": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1150650714 0\nvt 0 1\n"
                         b"f 1/1 2/2 3/3\n", None, 0),
    "uv-wraps-1e9-both-ways.obj": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1062739850 1\n"
                                   b"vt 0 -1063334100\nf 1/1 2/2 3/3\n", None, 0),  # int64
    # overflow in the rasterizer's test count: 5.5 GB and minutes, now 3 ms
    "flat-material.obj": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                          b"usemtl a\nf 1/1 2/2 3/3\nusemtl b\nf 1/1 2/2 4/3\n", None, 512),
    "index-5000-digits.obj": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/"
                              + b"9" * 5000 + b"\n", InvalidMeshError, r"index 9{40} out of range"),
    "count-19-digits.ply": (b"ply\nformat ascii 1.0\nelement vertex 1234567890123456789\n"
                            b"property float x\nend_header\n", MeshFormatError,
                            r"bad element line"),
    "deep.gltf": (b"[" * 100_000, MeshFormatError, r"invalid glTF JSON \(maximum recursion"),
    "huge-int.gltf": (b'{"asset": ' + b"9" * 5000 + b"}", MeshFormatError,
                      r"invalid glTF JSON \(Exceeds the limit"),
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(INLINE))
def test_inline_fuzz_findings(tmp_path, name):
    data, error, message = INLINE[name]
    path = tmp_path / name
    path.write_bytes(data)
    replay(path, error, message)


def test_glb_uv_beyond_range_is_refused_not_cast(tmp_path):
    """A float32 UV of 1.6e32 made the UDIM tile cast warn (invalid value in cast)."""
    path = _glb_with_uv(1.6e32).save_glb(tmp_path / "uv.glb")
    with pytest.raises(InvalidMeshError, match=r"uv\[\d\] = .* is out of range"):
        run(path)


def test_fuzzer_runs(tmp_path, capsys):
    """60 executions of the built-in mutation engine (seeded: the same inputs on every
    machine, however fast): seeds score, nothing escapes."""
    code = fuzz.main(["--format", "obj", "--execs", "60", "--seed", "1", "--slow", "0",
                      "--memory-gb", "0", "--crashes", str(tmp_path / "crashes")])  # fmt: skip
    out = capsys.readouterr().out
    runs = re.search(r"fuzz obj: (\d+) executions", out)
    assert runs and int(runs[1]) > 60 and "0 findings" in out, out  # the seeds, then 60
    assert code == 0


@pytest.mark.parametrize("fmt", fuzz.FORMATS)
def test_the_path_escape_generator_opens_nothing_outside_the_root(tmp_path, fmt):
    """Every escape of :data:`fuzz.ESCAPES` in the reference each format carries, on each
    seed: the harness watches every file opened, and none outside the asset folder is."""
    import random

    folder = fuzz.outside_files(tmp_path)
    harness = fuzz.Harness(fmt, folder, tmp_path / "crashes", slow=60)
    seeds = fuzz._seed_folder(fmt, folder)
    rng = random.Random(7)
    inputs = [fuzz.escape_reference(s, fmt, rng, str(tmp_path)) for s in seeds for _ in range(12)]
    for data in inputs:
        harness(data)
    assert harness.findings == {}, harness.kinds
    assert harness.loaded + harness.refused == len(inputs)
    escaped = [d for d in inputs if b"outside" in d or b"passwd" in d or b"escape" in d]
    assert len(escaped) > len(inputs) // 2  # most point outside
    # the oracle would see an escape: the same harness flags a file opened outside
    with fuzz._opens() as opened:
        (tmp_path / "outside.bin").read_bytes()
    harness._check_opens(b"probe", opened)
    assert list(harness.findings) == ["opened outside the root: outside.bin"]
