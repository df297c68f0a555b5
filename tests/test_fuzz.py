"""Inputs the fuzzer (``tests/fuzz.py``) found, replayed: each must now give its clear
error (or a report), through what ``sampeff score`` runs, on both OBJ engines.

The files under ``tests/data/fuzz/`` are the fuzzer's own findings (minimal, as
found); the inline cases rebuild findings whose files were not kept.  A short
run of the fuzzer itself checks that it still works (``pytest -m fuzz`` and
``python tests/fuzz.py --format ... --minutes 10`` are the long runs).
"""

import json
import struct
import time
from pathlib import Path

import fuzz
import pytest
from test_io import small_gltf

from sampeff import api
from sampeff.errors import InvalidMeshError, MeshFormatError
from sampeff.io import _obj, load_mesh
from sampeff.report import json_safe

DATA = Path(__file__).resolve().parent / "data" / "fuzz"

#: file -> (exception or None for a report, message fragment); what each used to do
FOUND = {
    "obj-index-overflow.obj": (InvalidMeshError, ("vertex index 299999999999999999999999 out of "
                               "range")),  # OverflowError in the line parser
    "obj-vt-index-overflow.obj": (InvalidMeshError, "index"),  # OverflowError, vt index
    "ply-unicode-digit-count.ply": (MeshFormatError, "bad element line"),  # int('³')
    "ply-huge-first-list.ply": (MeshFormatError, "data end early"),  # dtype too big
    "glb-zero-accessor-2e31.glb": (MeshFormatError, ("expected at most 16777216 elements in an "
                                   "accessor without a bufferView")),  # 24 GiB np.zeros
    "obj-wrapping-uv-raster.obj": (None, ""),  # 300 MB per rasterized triangle, 25 s
    "glb-unhashable-children.glb": (MeshFormatError, (r"node 0: children must be node indices, "
                                    r"got \[0, 1\]")),  # TypeError: unhashable type: 'list'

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
    t0 = time.perf_counter()
    if error is None:
        run(path)
    else:
        with pytest.raises(error, match=message):
            run(path)
    assert time.perf_counter() - t0 < 10


def _glb_with_uv(value):
    g = small_gltf()
    acc = g.doc["accessors"][1]
    start = g.doc["bufferViews"][acc["bufferView"]]["byteOffset"]
    g.bin[start + 8 : start + 12] = struct.pack("<f", value)
    return g


INLINE = {
    "uv-1e301.obj": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1e301 0\nvt 0 1\nf 1/1 2/2 3/3\n",
                     InvalidMeshError, r"uv\[1\] = \[1e\+301, 0\.0\] is out of range"),
    "uv-wraps-1e9.obj": ((b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1150650714 0\nvt 0 1\n"
                         b"f 1/1 2/2 3/3\n"), None, ""),
    "uv-wraps-1e9-both-ways.obj": ((b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1062739850 1\n"
                                   b"vt 0 -1063334100\nf 1/1 2/2 3/3\n"), None, ""),  # int64
    # overflow in the rasterizer's test count: 5.5 GB and minutes, now 3 ms
    "flat-material.obj": ((b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                          b"usemtl a\nf 1/1 2/2 3/3\nusemtl b\nf 1/1 2/2 4/3\n"), None, ""),
    "index-5000-digits.obj": (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/"
                              + b"9" * 5000 + b"\n", InvalidMeshError, r"index 9{40} out of range"),
    "count-19-digits.ply": ((b"ply\nformat ascii 1.0\nelement vertex 1234567890123456789\n"
                            b"property float x\nend_header\n"), MeshFormatError,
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
    t0 = time.perf_counter()
    if error is None:
        run(path)
    else:
        with pytest.raises(error, match=message):
            run(path)
    assert time.perf_counter() - t0 < 10


def test_glb_uv_beyond_range_is_refused_not_cast(tmp_path):
    """A float32 UV of 1.6e32 made the UDIM tile cast warn (invalid value in cast)."""
    path = _glb_with_uv(1.6e32).save_glb(tmp_path / "uv.glb")
    with pytest.raises(InvalidMeshError, match=r"uv\[\d\] = .* is out of range"):
        run(path)


def test_fuzzer_runs(tmp_path, capsys):
    """Two seconds of the built-in mutation engine: seeds score, nothing escapes."""
    code = fuzz.main(["--format", "obj", "--seconds", "2", "--engine", "mutate", "--seed", "1",
                      "--memory-gb", "0", "--crashes", str(tmp_path / "crashes")])  # fmt: skip
    out = capsys.readouterr().out
    assert "fuzz obj:" in out and "0 findings" in out, out
    assert code == 0
