"""Budgets: small files whose content is costly answer in near-linear time, within memory.

No test here reads a clock.  Linearity is asserted on work the kernels count
(pair tests, merge-sort comparisons, union-find steps, hash probes), and the
hostile files of ``tests/fuzz.py`` (:data:`fuzz.HOSTILE`) go through
``sampeff score --json`` in a subprocess under a 4 GB address-space limit with a
generous timeout: each answered in minutes before, in about a second now.
"""

import json
import math
import os
import resource
import subprocess
import sys

import fuzz
import numpy as np
import pytest

from sampeff import api
from sampeff._chartsnb import chart_components as compiled_components
from sampeff._chartsnb import weld_rows
from sampeff.charts import chart_components, weld_by_value
from sampeff.cli import EXIT_INPUT, EXIT_OK, main
from sampeff.errors import MeshFormatError, OutOfMemoryError, TooLargeError
from sampeff.io import _gltf, load_mesh
from sampeff.io._common import MAX_FACES, check_face_count
from sampeff.report import report_lines

# --------------------------------------------------------------------------- charts


def coincident(n):
    """``n`` copies of one triangle."""
    v, uv = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0.0, 0], [1, 0], [0, 1]])
    f = np.tile([0, 1, 2], (n, 1))
    return v, f, uv, f


def fan(n):
    """``n`` faces around one apex, every edge shared by two faces."""
    k = np.arange(n + 1)
    ring = np.c_[np.cos(k / n * 6.283), np.sin(k / n * 6.283)]
    v = np.r_[[[0.0, 0, 1]], np.c_[ring, np.zeros(n + 1)]]
    f = np.c_[np.zeros(n, int), 1 + np.arange(n), 2 + np.arange(n)]
    return v, f, np.r_[[[0.5, 0.5]], 0.5 + 0.4 * ring], f


def one_edge(n):
    """``n`` faces on one edge (same corners, same UVs), each with a vertex of its own."""
    v = np.r_[[[0.0, 0, 0], [1, 0, 0]], np.c_[np.full(n, 0.5), np.ones(n), np.arange(n)]]
    uv = np.r_[[[0.0, 0], [1, 0]], np.c_[np.linspace(0, 1, n), np.ones(n)]]
    f = np.c_[np.zeros(n, int), np.ones(n, int), 2 + np.arange(n)]
    return v, f, uv, f


def one_position(n):
    """``n`` faces whose corners all sit at one position, with distinct UVs: no chart joins."""
    f = np.arange(3 * n).reshape(n, 3)
    return np.zeros((3 * n, 3)), f, np.random.default_rng(3).random((3 * n, 2)), f


def grid(n):
    """A regular grid of about ``n`` triangles (the ordinary case)."""
    k = int(math.sqrt(n / 2))
    u, w = np.meshgrid(np.linspace(0, 1, k + 1), np.linspace(0, 1, k + 1))
    u, w = u.ravel(), w.ravel()
    i = (np.arange(k)[:, None] * (k + 1) + np.arange(k)[None, :]).ravel()
    f = np.r_[np.c_[i, i + 1, i + k + 2], np.c_[i, i + k + 2, i + k + 1]]
    return np.c_[u, w, 0 * u], f, np.c_[u, w], f


def chart_work(mesh):
    v, f, uv, ft = mesh
    vid, n_v = weld_by_value(v, backend="compiled")
    work = np.zeros(3, dtype=np.int64)
    labels, n_charts = compiled_components(vid, n_v, uv, f, ft, None, work=work)
    return labels, n_charts, int(work.sum())


@pytest.mark.parametrize("build, n_charts", [(coincident, lambda n: 1), (fan, lambda n: 1),
                                             (one_edge, lambda n: 1), (one_position, lambda n: n),
                                             (grid, lambda n: 1)])  # fmt: skip
def test_chart_work_is_n_log_n_whatever_the_mesh(build, n_charts):
    # the compiled charts compared every pair of faces at a shared vertex: 60k copies of one
    # triangle took 57 s, 120k 214 s
    n = 1 << 13
    small, large = build(n), build(2 * n)
    labels, count, work = chart_work(small)
    _, count_2, work_2 = chart_work(large)
    f = len(small[1])
    assert count == n_charts(f) and count_2 == n_charts(len(large[1]))
    assert work <= 24 * f * math.log2(f)  # (the edges of one bucket sorted in 6 passes)
    assert work_2 <= 2.3 * work  # doubling the faces doubles the work (and a log)
    ref, ref_count = chart_components(*small, backend="numpy")
    assert ref_count == count
    np.testing.assert_array_equal(labels, ref)


def test_charts_are_numbered_by_their_smallest_face(rng):
    # a soup of random faces over few vertices: many charts of scattered faces
    v = rng.integers(0, 4, size=(60, 3)).astype(float)
    uv = rng.integers(0, 3, size=(60, 2)).astype(float)
    f, ft = rng.integers(0, 60, size=(3000, 3)), rng.integers(0, 60, size=(3000, 3))
    for backend in ("numpy", "compiled"):
        labels, n = chart_components(v, f, uv, ft, backend=backend)
        first = np.full(n, len(f))
        np.minimum.at(first, labels, np.arange(len(f)))
        assert n > 10 and (np.diff(first) > 0).all()  # chart k starts before chart k + 1
        np.testing.assert_array_equal(labels[first], np.arange(n))


# --------------------------------------------------------------------------- welds

_MUL, _MIX = 0x9E3779B97F4A7C15, 0xBF58476D1CE4E5B9


def colliding_rows(n, seed=0):
    """``n`` distinct rows of 2 floats in [1e-3, 1e3] that all hash to slot 0 of the weld's
    table: the hash (``sampeff._chartsnb._weld_kernel``) is invertible, so the second
    number of each row is solved for, given the first."""
    rng = np.random.default_rng(seed)
    size = np.uint64(1 << max(4, int(2 * n - 1).bit_length()))
    mul_inv, mix_inv = (np.uint64(pow(m, -1, 1 << 64)) for m in (_MUL, _MIX))
    first = np.arange(n) + 1.0
    with np.errstate(over="ignore"):
        h = first.view(np.uint64) * np.uint64(_MUL)
        h = (h ^ (h >> np.uint64(30))) * np.uint64(_MIX)
        second = np.empty(n)
        todo = np.arange(n)
        while todo.size:  # a target hash ending in slot 0, until the number solved for is sane
            x = rng.integers(0, 1 << 62, size=todo.size, dtype=np.uint64) * size
            x = x ^ (x >> np.uint64(27)) ^ (x >> np.uint64(54))
            x = x * mix_inv
            x = (x ^ (x >> np.uint64(30)) ^ (x >> np.uint64(60))) * mul_inv
            value = (x ^ h[todo]).view(np.float64)
            ok = np.isfinite(value) & (np.abs(value) > 1e-3) & (np.abs(value) < 1e3)
            second[todo[ok]] = value[ok]
            todo = todo[~ok]
    return np.c_[first, second]


def test_a_weld_of_rows_crafted_to_collide_stops_hashing_and_sorts():
    # all in one probe chain, the i-th row probed i slots: 50k rows took 9 s, 10^6 hours
    n = 20_000
    rows = colliding_rows(n)
    work = np.zeros(1, dtype=np.int64)
    ids, n_distinct = weld_rows(rows, work=work)
    budget = 16 * n + (1 << 16)
    assert budget <= work[0] <= budget + 1 + n * n.bit_length()  # the probes reached the budget
    ref = weld_by_value(rows, backend="numpy")
    assert n_distinct == ref[1] == n
    np.testing.assert_array_equal(ids, ref[0])
    # ordinary rows stay well within it
    work[0] = 0
    weld_rows(np.random.default_rng(1).random((n, 2)), work=work)
    assert work[0] <= 3 * n


# --------------------------------------------------------------------------- hostile files

#: (file, generator, expected exit code, JSON checks): each answered in seconds to minutes
#: before (or gigabytes), under a second now
HOSTILE = [
    ("coincident.obj", lambda: fuzz.obj_coincident(100_000), EXIT_OK,
     {"n_faces": 100_000, "n_charts": 1}),  # 214 s at 120k faces
    ("fan.obj", lambda: fuzz.obj_fan(100_000), EXIT_OK, {"n_faces": 100_000, "n_charts": 1}),
    ("one-edge.obj", lambda: fuzz.obj_nonmanifold(100_000), EXIT_OK,
     {"n_faces": 100_000, "n_charts": 1}),
    ("polygon.obj", lambda: fuzz.obj_polygon(100_000), EXIT_OK, {"n_faces": 99_998}),
    ("coincident.ply", lambda: fuzz.ply_coincident(100_000), EXIT_OK,
     {"n_faces": 100_000, "n_charts": 1}),
    # 17 s of CPU at 20k properties, over 60 s at 100k
    ("properties.ply", lambda: fuzz.ply_properties(200_000), EXIT_OK, {"n_faces": 1}),
    ("binary-properties.ply", lambda: fuzz.ply_properties(200_000, "binary_little_endian"),
     EXIT_OK, {"n_faces": 1}),
    ("elements.ply", lambda: fuzz.ply_elements(100_000), EXIT_OK, {"n_faces": 1}),
    ("chain.glb", lambda: fuzz.gltf_bytes(fuzz.gltf_chain(100_000), "glb"), EXIT_OK,
     {"n_faces": 100_000, "n_charts": 1}),  # minutes
    ("wide.gltf", lambda: fuzz.gltf_bytes(fuzz.gltf_wide(100_000, spread=False), "gltf"),
     EXIT_OK, {"n_faces": 100_000, "n_charts": 1}),
    ("cycle.glb", lambda: fuzz.gltf_bytes(fuzz.gltf_cycle(100_000), "glb"), EXIT_INPUT,
     {"code": "bad_format", "message": "node hierarchy has a cycle"}),
    ("shared.glb", lambda: fuzz.gltf_bytes(fuzz.gltf_shared(60), "glb"), EXIT_INPUT,
     {"code": "bad_format", "message": "nodes with several parents"}),  # 2^60 paths
    # 1.5 MB that instantiate 2e8 triangles: MemoryError ("internal error") under 6 GB
    ("instances.glb", lambda: fuzz.gltf_bytes(fuzz.gltf_instances(20_000, 10_000), "glb"),
     EXIT_INPUT, {"code": "too_large", "message": "instantiates 200,000,000 triangles, more "
                  "than SAMPEFF_MAX_FACES=100000000 allows"}),
    # 5e7 triangles: within SAMPEFF_MAX_FACES, but not within 4 GB (refused before reading)
    ("instances-5e7.glb", lambda: fuzz.gltf_bytes(fuzz.gltf_instances(5_000, 10_000), "glb"),
     EXIT_INPUT, {"code": "too_large", "message": "more than this process can have (an "
                  "address-space limit of 4.0 GiB)"}),
]  # fmt: skip


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))


def score_in_subprocess(paths, timeout, env=None):
    """``sampeff score --json`` on ``paths`` in a process limited to 4 GB of address space."""
    proc = subprocess.run(
        [sys.executable, "-m", "sampeff", "score", "--json", "-q", *map(str, paths)],
        capture_output=True, text=True, timeout=timeout, preexec_fn=_limit_memory, check=False,
        env=dict(os.environ, **(env or {})),
    )  # fmt: skip
    return proc.returncode, json.loads(proc.stdout), proc.stderr


@pytest.mark.parametrize("suffixes", [(".obj",), (".ply",), (".glb", ".gltf")])
def test_hostile_files_answer_in_seconds_within_4_gb(tmp_path, suffixes):
    cases = [c for c in HOSTILE if c[0].endswith(suffixes)]
    for name, make, _, _ in cases:
        (tmp_path / name).write_bytes(make())
    # one batch per format; the timeout is a hang guard, 20 times what they take now
    code, doc, err = score_in_subprocess([tmp_path / c[0] for c in cases], timeout=300)
    results = {os.path.basename(r["source"]): r for r in doc["results"]}
    errors = {os.path.basename(e["path"]): e for e in doc["errors"]}
    assert "internal error" not in err and code == max(c[2] for c in cases)
    for name, _, expected, checks in cases:
        if expected == EXIT_OK:
            r = results[name]
            assert r["n_faces"] == checks["n_faces"], name
            if "n_charts" in checks:
                assert r["n_charts"] == checks["n_charts"], name
        else:
            e = errors[name]
            assert e["code"] == checks["code"] and checks["message"] in e["message"], name


# --------------------------------------------------------------------------- SAMPEFF_MAX_FACES


def test_the_scene_estimate_refuses_before_decoding_anything(tmp_path, monkeypatch):
    path = tmp_path / "i.glb"
    path.write_bytes(fuzz.gltf_bytes(fuzz.gltf_instances(20_000, 10_000), "glb"))

    def no_decoding(*args, **kwargs):
        raise AssertionError("a primitive was decoded")

    monkeypatch.setattr(_gltf._GltfReader, "_primitive", no_decoding)
    # 2e8 triangles at 180 bytes, 20,000 x 72^2 vertices (a 71 x 71 grid) at 100 bytes
    need = (200_000_000 * 180 + 20_000 * 72**2 * 100) / 2**30
    with pytest.raises(TooLargeError, match=r"i\.glb: the file instantiates 200,000,000 "
                       r"triangles, more than SAMPEFF_MAX_FACES=100000000 allows \(scoring them "
                       rf"takes about {need:.1f} GiB\); set SAMPEFF_MAX_FACES"):  # fmt: skip
        load_mesh(path)
    assert MAX_FACES == 100_000_000


@pytest.mark.parametrize("limit, refused", [(99_999, True), (100_000, False)])
def test_sampeff_max_faces_counts_every_instance(tmp_path, monkeypatch, limit, refused):
    path = tmp_path / "i.gltf"
    path.write_bytes(fuzz.gltf_bytes(fuzz.gltf_instances(100, 1000), "gltf"))
    monkeypatch.setenv("SAMPEFF_MAX_FACES", str(limit))
    if refused:
        with pytest.raises(TooLargeError, match=r"instantiates 100,000 triangles, more than "
                           r"SAMPEFF_MAX_FACES=99999"):  # fmt: skip
            load_mesh(path)
    else:
        assert load_mesh(path).n_faces == 100_000


@pytest.mark.parametrize("name, data, what", [
    ("c.obj", fuzz.obj_coincident(1000), "holds 1,000 triangles"),
    ("p.obj", fuzz.obj_polygon(1002), "holds 1,000 triangles"),
    ("c.ply", fuzz.ply_coincident(1000), "declares 1,000 triangles"),
])  # fmt: skip
@pytest.mark.parametrize("engine", ["numpy", "compiled"])
def test_sampeff_max_faces_applies_to_obj_and_ply(tmp_path, monkeypatch, name, data, what,
                                                   engine):  # fmt: skip
    from sampeff.io import _obj

    monkeypatch.setattr(_obj, "_NUMBA_MIN_BYTES", 0 if engine == "compiled" else 1 << 62)
    path = tmp_path / name
    path.write_bytes(data)
    monkeypatch.setenv("SAMPEFF_MAX_FACES", "999")
    with pytest.raises(TooLargeError, match=f"{name}: the file {what}, more than "):
        load_mesh(path)
    monkeypatch.setenv("SAMPEFF_MAX_FACES", "1000")
    assert load_mesh(path).n_faces == 1000


def test_sampeff_max_faces_must_be_a_number(tmp_path, monkeypatch):
    path = tmp_path / "c.obj"
    path.write_bytes(fuzz.obj_coincident(3))
    monkeypatch.setenv("SAMPEFF_MAX_FACES", "many")
    with pytest.raises(MeshFormatError, match=r"SAMPEFF_MAX_FACES: expected a number, got 'many'"):
        load_mesh(path)


def test_the_memory_estimate_names_the_limit(monkeypatch):
    from sampeff.io import _common

    limit = (1 << 30, "a cgroup memory limit of 1 GiB")
    monkeypatch.setattr(_common, "memory_limit", lambda: limit)
    check_face_count("m.glb", 5_000_000, "instantiates", 1_000_000)  # 0.99 GB: fits
    with pytest.raises(TooLargeError, match=r"m\.glb: the file instantiates 6,000,000 triangles "
                       r"and 1,000,000 vertices: scoring them takes about 1\.1 GiB, more than "
                       r"this process can have \(a cgroup memory limit of 1 GiB\)"):  # fmt: skip
        check_face_count("m.glb", 6_000_000, "instantiates", 1_000_000)


def test_many_textures_are_refused_past_sampeff_max_textures(tmp_path, monkeypatch):
    # a material per face: every texture domain costs ~0.3 ms and a kilobyte of JSON
    path = tmp_path / "m.obj"
    path.write_bytes(fuzz.obj_materials(300))
    monkeypatch.setenv("SAMPEFF_MAX_TEXTURES", "299")
    with pytest.raises(TooLargeError, match=r"m\.obj: the mesh has 300 textures, more than "
                       r"SAMPEFF_MAX_TEXTURES=299 allows"):  # fmt: skip
        api.score_file(path)
    monkeypatch.setenv("SAMPEFF_MAX_TEXTURES", "300")
    report = api.score_file(path)
    assert "materials 'm0', 'm1', 'm2', 'm3', 'm4' and 295 more not defined in any material " \
        "library (no mtllib): texture size unknown" in report.notes  # one line, not 300 names
    # 300 domains share the coverage grid budget: 256² each, said once
    assert len(report.textures) == 300
    assert {t.coverage_grid for t in report.textures} == {256}
    notes = [n for n in report_lines(report) if "grid" in n]
    assert len(notes) == 1 and "300 textures: overlaps and utilization measured on grids of " \
        "256², not 512²" in notes[0]  # fmt: skip


def test_domain_faces_group_in_one_sort():
    from sampeff.aggregate import domain_faces

    groups = domain_faces(np.array([2, 0, 2, 1, 0, 2]), 4)
    assert [g.tolist() for g in groups] == [[1, 4], [3], [0, 2, 5], []]


# --------------------------------------------------------------------------- notes stay short


def test_notes_of_many_nodes_stay_one_line(tmp_path):
    doc = fuzz.gltf_wide(2000)
    for node in doc["nodes"][1:]:
        node["rotation"] = [0, 0, 0, 2]  # not of unit length
    doc["meshes"].append({"primitives": [{"attributes": {"POSITION": 0}, "mode": 0}]})
    doc["nodes"][0]["children"] += [len(doc["nodes"]) + i for i in range(500)]
    doc["nodes"] += [{"mesh": 1}] * 500
    path = tmp_path / "n.gltf"
    path.write_bytes(fuzz.gltf_bytes(doc, "gltf"))
    notes = load_mesh(path).notes
    assert "rotation quaternion of length 2 normalized (and in 1999 more nodes)" in notes
    assert "mesh 1 primitive 0 (mode POINTS) skipped: not triangles" in notes  # once


# --------------------------------------------------------------------------- MemoryError


def _raise_memory_error(*args, **kwargs):
    raise MemoryError


def test_a_memory_error_while_scoring_is_bad_input(tmp_path, monkeypatch, capsys):
    path = tmp_path / "m.obj"
    path.write_bytes(fuzz.obj_coincident(7))
    monkeypatch.setattr(api, "face_metrics_by_texture", _raise_memory_error)
    message = (r"m\.obj: out of memory while scoring it; the file instantiates 7 triangles "
               r"\(scoring them takes about 1\.2 KiB\)")  # 7 x 180 bytes
    with pytest.raises(OutOfMemoryError, match=message):
        api.score_file(path)
    assert main(["score", "--json", str(path)]) == EXIT_INPUT
    captured = capsys.readouterr()
    (error,) = json.loads(captured.out)["errors"]
    assert error["code"] == "out_of_memory"
    assert "out of memory while scoring it" in error["message"]
    assert captured.err.count("\n") == 1 and "internal error" not in captured.err


@pytest.mark.parametrize("name, data, target, message", [
    ("m.obj", fuzz.obj_coincident(7), (_gltf.__name__.replace("_gltf", "_obj"), "_ObjReader",
                                       "mesh"), r"m\.obj: out of memory while loading it$"),
    ("m.glb", fuzz.gltf_bytes(fuzz.gltf_instances(3, 4), "glb"),
     (_gltf.__name__, "_GltfReader", "_primitive"),
     r"m\.glb: out of memory while loading it; the file instantiates 12 triangles"),
])  # fmt: skip
def test_a_memory_error_while_loading_is_bad_input(tmp_path, monkeypatch, name, data, target,
                                                    message):  # fmt: skip
    module, cls, attr = target
    monkeypatch.setattr(getattr(sys.modules[module], cls), attr, _raise_memory_error)
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(OutOfMemoryError, match=message):
        load_mesh(path)


def test_a_memory_error_while_drawing_is_bad_input(tmp_path, monkeypatch, capsys):
    from sampeff.viz import render

    path = tmp_path / "m.obj"
    path.write_bytes(fuzz.obj_coincident(7))
    monkeypatch.setattr(render, "show_figure", _raise_memory_error)
    code = main(["show", str(path), "-o", str(tmp_path / "m.png")])
    err = capsys.readouterr().err
    assert code == EXIT_INPUT and err == f"sampeff: {path}: out of memory\n"
    assert not (tmp_path / "m.png").exists()


_SCORE_UNDER_A_LIMIT = """
import resource, sys
import numpy as np
from sampeff import api
from sampeff.errors import OutOfMemoryError
from sampeff.io import load_mesh

mesh = load_mesh(sys.argv[1])
api.score_mesh(mesh.subset(np.arange(mesh.n_faces) < 60_000))  # every kernel loaded
with open("/proc/self/statm") as fh:
    mapped = int(fh.read().split()[0]) * resource.getpagesize()
limit = mapped + (16 << 20)  # 16 MB more than the process maps now; scoring needs 100
resource.setrlimit(resource.RLIMIT_AS, (limit, resource.RLIM_INFINITY))
try:
    api.score_mesh(mesh, per_face=True)
except OutOfMemoryError as err:
    print(err)
"""


def test_a_real_memory_error_under_an_address_space_limit_is_bad_input(tmp_path):
    # a mesh that fits the estimates, then a limit it does not fit: numpy's and numba's
    # allocations fail, the pipeline says so in one line
    path = tmp_path / "g.obj"
    v, f, uv, _ = grid(400_000)
    path.write_bytes(fuzz._obj(v, uv, [list(zip(t, t)) for t in f.tolist()]))
    script = tmp_path / "limit.py"
    script.write_text(_SCORE_UNDER_A_LIMIT)
    # one malloc arena: the threads of the warm-up leave no arena of free memory mapped that
    # the limit would not count
    env = {**os.environ, "MALLOC_ARENA_MAX": "1"}
    proc = subprocess.run([sys.executable, str(script), str(path)], capture_output=True,
                          text=True, timeout=300, check=False, env=env)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"{path}: out of memory while scoring it; the file "
                                  f"instantiates {len(f):,} triangles")  # fmt: skip
