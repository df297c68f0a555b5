"""sampeff.compare and the unwrap / compare / rank commands: workers, crashes, ranking."""

import json
import math
import re
import types

import numpy as np
import pytest
import shapes

import sampeff
from sampeff.cli import EXIT_INPUT, EXIT_OK, EXIT_USAGE, main
from sampeff.cli.unwrap import _save_layout
from sampeff.unwrap import (
    RANK_KEYS,
    Entry,
    check_same_geometry,
    compare,
    parse_method_spec,
    rank_entries,
    rank_layouts,
)
from sampeff.errors import GeometryMismatchError, InvalidOptionError
from sampeff.io import load_mesh, save_mesh
from sampeff.unwrap import unwrap


@pytest.fixture(scope="module")
def cylinder():
    return shapes.capped_cylinder(24, 6)


@pytest.fixture
def cylinder_obj(tmp_path, cylinder):
    # a layout to replace (unwrap ignores it)
    path = tmp_path / "cylinder.obj"
    save_mesh(shapes.with_planar_uv(*cylinder), path)
    return path


def test_unwrap_and_compare_take_a_mesh_without_uvs(capsys, tmp_path, cylinder):
    vertices, faces = cylinder
    bare = tmp_path / "bare.obj"
    bare.write_text("".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in vertices.tolist())
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces.tolist()))
    with pytest.raises(sampeff.MissingUVError, match="try `sampeff unwrap`"):
        load_mesh(bare)
    out_path = tmp_path / "bare_lscm.obj"
    code, out, err = run(capsys, "unwrap", bare, "-m", "lscm", "-o", out_path, "--json")
    assert code == EXIT_OK, err
    m = load_mesh(out_path)
    np.testing.assert_array_equal(m.vertices[m.faces], vertices[faces])  # same geometry, in order
    assert m.uv.min() >= 0 and m.uv.max() <= 1
    code, out, err = run(capsys, "compare", bare, "--methods", "xatlas,lscm", "--json")
    assert code == EXIT_OK, err
    result = json.loads(out)["results"][0]
    assert result["source"] == str(bare)  # named after the file, not "<arrays>"
    entries = result["entries"]
    assert {e["label"] for e in entries} == {"xatlas", "lscm"} and all(
        e["status"] == "ok" for e in entries
    )
    huge = tmp_path / "huge.obj"
    huge.write_text("v 0 0 0\nv 1e300 0 0\nv 0 1 0\nf 1 2 3\n")
    code, _, err = run(capsys, "unwrap", huge, "-o", tmp_path / "h.obj")
    assert code == EXIT_INPUT and "out of range" in err and err.count("\n") == 1


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_a_crashing_method_is_reported_and_the_others_go_on(cylinder):
    ranking = compare(
        cylinder,
        ["xatlas", ("segfault", shapes.crash_segfault), ("exit", shapes.crash_exit),
         ("raise", shapes.fail_raise), "lscm"],
        timeout=600, jobs=2,
    )  # fmt: skip
    by = {e.label: e for e in ranking.entries}
    assert by["xatlas"].status == by["lscm"].status == "ok"
    assert {by["xatlas"].rank, by["lscm"].rank} == {1, 2}
    assert by["segfault"].status == "failed" and "SIGSEGV" in by["segfault"].reason
    assert by["exit"].status == "failed" and "code 3" in by["exit"].reason
    assert "ValueError: the test method refuses this mesh" in by["raise"].reason
    assert [e.status for e in ranking.entries] == ["ok", "ok", "failed", "failed", "failed"]
    assert all(e.rank is None for e in ranking.entries[2:])


def test_a_hanging_method_is_killed_at_its_timeout(cylinder):
    (entry,) = compare(cylinder, [("hang", shapes.hang)], timeout=3).entries
    # killed by the timeout (only that path says so), never before it; how long the kill
    # and the clean-up take after it is the machine's business
    assert entry.status == "failed" and "timed out after 3 s (killed)" in entry.reason
    assert entry.time >= 3


def test_progress_reports_start_and_end(cylinder):
    seen = []
    compare(
        cylinder, ["xatlas"], progress=lambda label, done, total: seen.append((label, done, total))
    )
    assert seen[0] == ("xatlas", 0, 0) and seen[-1] == ("xatlas", 1, 1)
    assert any(t > 1 for _, _, t in seen)  # the method's own steps came through the pipe


def _entry(label, eff_inf, eff_2=0.5, status="ok"):
    class Scores:
        efficiency_inf = eff_inf
        efficiency_2 = eff_2
        M_inf = 1.0 / eff_inf if eff_inf else math.inf

    class Report:
        scores = Scores()
        defects = types.MappingProxyType({"n_charts": 1, "n_foldovers": 0})

    return Entry(label, "x", {}, status, report=Report() if status == "ok" else None)


def test_rank_entries_order_nan_failures_ties():
    entries = [
        _entry("a", 0.5), _entry("b", 0.9), _entry("nan", math.nan), _entry("dead", 0, status="failed"),
        _entry("tie-low", 0.7, eff_2=0.1), _entry("tie-high", 0.7, eff_2=0.6),
    ]  # fmt: skip
    ordered = rank_entries(entries, "efficiency_inf")
    assert [e.label for e in ordered] == ["b", "tie-high", "tie-low", "a", "nan", "dead"]
    assert [e.rank for e in ordered] == [1, 2, 3, 4, 5, None]
    lower = rank_entries(entries, "M_inf")  # lower is better
    assert [e.label for e in lower][:4] == ["b", "tie-high", "tie-low", "a"]
    assert RANK_KEYS["M_inf"] is False and RANK_KEYS["efficiency_inf"] is True
    with pytest.raises(InvalidOptionError, match="rank_by: expected one of"):
        rank_entries(entries, "beauty")


def test_method_specs():
    assert parse_method_spec(" slim:energy=arap ") == (
        "slim:energy=arap",
        "slim",
        {"energy": "arap"},
    )
    with pytest.raises(InvalidOptionError, match="expected key=value"):
        parse_method_spec("slim:arap")
    with pytest.raises(InvalidOptionError, match="method: expected one of"):
        parse_method_spec("maya")


def test_compare_json_ranking_follows_the_scores(capsys, cylinder_obj):
    code, out, err = run(
        capsys, "compare", cylinder_obj, "--json", "-O", "padding=1",
        "--methods", "xatlas,lscm,harmonic,arap:energy=spokes",
    )  # fmt: skip
    assert code == EXIT_OK, err
    doc = json.loads(out)
    assert doc["schema_version"] == sampeff.SCHEMA_VERSION and doc["status"] == "partial"
    (res,) = doc["results"]
    assert res["rank_by"] == "efficiency_inf" and res["higher_is_better"] is True
    entries = res["entries"]
    ok = [e for e in entries if e["status"] == "ok"]
    assert [e["rank"] for e in ok] == [1, 2, 3]
    effs = [e["scores"]["efficiency_inf"] for e in ok]
    assert effs == sorted(effs, reverse=True)
    assert all(e["options"]["padding"] == 1 for e in entries)
    assert all(e["time"] > 0 and e["seam_length"] > 0 for e in ok)
    assert all(e["atlas_size"] == e["textures"][0]["size"] for e in ok)
    # xatlas's segmentation took the mesh as given (no method here uses other charts)
    assert [e["xatlas_scale"] for e in ok] == [1.0, 1.0, 1.0]
    (failed,) = [e for e in entries if e["status"] == "failed"]
    assert failed["label"] == "arap:energy=spokes" and "crashes libigl" in failed["reason"]
    (error,) = doc["errors"]
    assert error["code"] == "method_failed" and error["method"] == "arap:energy=spokes"


def test_compare_table_rows_are_in_rank_order(capsys, cylinder_obj):
    code, out, _ = run(capsys, "compare", cylinder_obj, "--methods", "lscm,xatlas,slim",
                       "--rank-by", "M_2")  # fmt: skip
    assert code == EXIT_OK
    assert "ranked by M_2 (lower is better)" in out
    rows = [line for line in out.splitlines() if re.match(r"^\W*\d+\W+(lscm|xatlas|slim)\b", line)]
    assert len(rows) == 3  # the headline table (the detail table's rows are named by rank)
    cells = [[c.strip() for c in re.split(r"\s{2,}", row) if c.strip()] for row in rows]
    assert [c[0] for c in cells] == ["1", "2", "3"]
    m2 = [float(c[3]) for c in cells]  # rank, layout, size, M_2 (the ranking key), M_inf...
    assert m2 == sorted(m2)
    assert "time: the method's seconds in its worker" in " ".join(out.split())


def test_compare_usage_errors(capsys, cylinder_obj):
    assert run(capsys, "compare", cylinder_obj, "--methods", "blender")[0] == EXIT_USAGE
    code, _, err = run(capsys, "compare", cylinder_obj, "--methods", "xatlas", "-O", "energy=arap")
    assert code == EXIT_USAGE and "accepted by none" in err
    assert run(capsys, "compare", cylinder_obj, "--rank-by", "beauty")[0] == EXIT_USAGE
    assert run(capsys, "compare", cylinder_obj, "-O", "padding")[0] == EXIT_USAGE


def test_unwrap_command_writes_the_geometry_with_new_uvs(capsys, tmp_path, cylinder_obj, cylinder):
    out_path = tmp_path / "out.obj"
    code, out, err = run(capsys, "unwrap", cylinder_obj, "-m", "slim", "-o", out_path, "--json")
    assert code == EXIT_OK, err
    (res,) = json.loads(out)["results"]
    m = load_mesh(out_path)
    check_same_geometry(load_mesh(cylinder_obj), m)
    assert m.uv.min() >= 0 and m.uv.max() <= 1
    before = load_mesh(cylinder_obj)
    assert not np.allclose(m.uv[m.uv_faces], before.uv[before.uv_faces])
    w, h = res["atlas_size"]
    assert res["xatlas_scale"] == 1.0 and res["options"]["normalize"] == "auto"
    # the atlas PNG carries the size: the file scores as the library's mesh did
    assert m.textures[0].size == (w, h) and (tmp_path / "out_atlas.png").exists()
    rescored = sampeff.score(m).scores
    assert rescored.efficiency_inf == pytest.approx(res["scores"]["efficiency_inf"], rel=1e-5)
    code, out, _ = run(
        capsys, "unwrap", cylinder_obj, "-o", tmp_path / "x.glb", "--no-atlas-image"
    )
    assert code == EXIT_OK and "--texture-size {}x{}".format(*load_size(out)) in out
    assert not (tmp_path / "x_atlas.png").exists()


@pytest.mark.parametrize(
    ("option", "message"),
    [("padding=1e9", "option padding: expected an integer in [0, 32]"),
     ("resolution=100000", "option resolution: expected an integer in [0, 16384]"),
     ("max_iterations=1e9", "option max_iterations: expected an integer in [1, 100]"),
     ("max_chart_area=-1", "option max_chart_area: expected a number >= 0")],
)  # fmt: skip
def test_unwrap_command_refuses_pointless_options_quickly(capsys, tmp_path, option, message):
    tri3 = tmp_path / "tri3.obj"
    tri3.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 3 4\nf 2 5 3\n")
    out = tmp_path / "u.obj"
    # --timeout: before the bounds these ran xatlas for minutes (the worker is killed)
    code, _, err = run(capsys, "unwrap", tri3, "-o", out, "-O", option, "--timeout", "20")
    assert code == EXIT_USAGE and message in err, err
    assert not out.exists()


def test_unwrap_command_refuses_a_texels_per_unit_too_fine_for_the_mesh(capsys, tmp_path):
    tri3 = tmp_path / "tri3.obj"
    tri3.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 3 4\nf 2 5 3\n")
    out = tmp_path / "u.obj"
    code, _, err = run(
        capsys, "unwrap", tri3, "-o", out, "-O", "texels_per_unit=1e9", "--timeout", "20"
    )
    # the check needs the mesh: made once it is loaded, before the worker starts
    assert code == EXIT_USAGE, err
    assert "largest atlas side is 16384, so expected texels_per_unit <= 1.159e+04" in err
    assert "xatlas: xatlas:" not in err
    assert not out.exists()


def load_size(text):
    w, h = re.search(r"atlas (\d+)x(\d+)", text).groups()
    return int(w), int(h)


def test_unwrap_command_errors(capsys, tmp_path, cylinder_obj):
    assert run(capsys, "unwrap", cylinder_obj, "-o", tmp_path / "x.stl")[0] == EXIT_USAGE
    assert (
        run(capsys, "unwrap", cylinder_obj, "-o", tmp_path / "x.obj", "-O", "k=2")[0] == EXIT_USAGE
    )
    code, _, err = run(capsys, "unwrap", cylinder_obj, "-o", tmp_path / "x.obj", "-m", "arap",
                       "-O", "energy=spokes")  # fmt: skip
    assert code == EXIT_INPUT and "crashes libigl" in err
    code, _, err = run(capsys, "unwrap", tmp_path / "none.obj", "-o", tmp_path / "x.obj")
    assert code == EXIT_INPUT and "none.obj" in err
    assert not (tmp_path / "x.obj").exists()


@pytest.fixture(scope="module")
def two_layouts(cylinder):
    return unwrap(cylinder, "xatlas"), unwrap(cylinder, "harmonic")


def test_rank_follows_the_scores_and_accepts_other_vertex_orders(capsys, tmp_path, two_layouts):
    a, b = two_layouts
    pa, pb = tmp_path / "a.obj", tmp_path / "b.glb"  # GLB: float32, vertices split per corner
    _save_layout(a, pa)
    _save_layout(b, pb)
    code, out, err = run(capsys, "rank", pb, pa, "--json")
    assert code == EXIT_OK, err
    entries = json.loads(out)["results"][0]["entries"]
    effs = [e["scores"]["efficiency_inf"] for e in entries]
    assert effs == sorted(effs, reverse=True)
    assert [e["label"] for e in entries] == [str(pa), str(pb)]  # xatlas beats harmonic here
    ranking = rank_layouts([b, a], ["harmonic", "xatlas"])
    assert [e.label for e in ranking.entries] == ["xatlas", "harmonic"]
    assert ranking.entries[0].value("efficiency_inf") == pytest.approx(effs[0], rel=1e-4)
    code, out, err = run(capsys, "rank", pb, pa)  # the table: no method ran, so no time note
    flat = " ".join(out.split())
    assert code == EXIT_OK and "seams in world units" in flat and "in its worker" not in flat


def test_rank_refuses_other_geometry(capsys, tmp_path, two_layouts, cylinder):
    a, _ = two_layouts
    moved = a.replace(
        vertices=a.vertices + np.where(np.arange(len(a.vertices))[:, None] == 5, 0.01, 0)
    )
    other = unwrap(shapes.capped_cylinder(24, 7), "xatlas")
    paths = [tmp_path / n for n in ("a.obj", "moved.obj", "other.obj")]
    for m, p in zip((a, moved, other), paths):
        _save_layout(m, p)
    code, out, err = run(capsys, "rank", *paths, "--json")
    assert code == EXIT_INPUT
    doc = json.loads(out)
    assert doc["status"] == "partial"
    assert [e["code"] for e in doc["errors"]] == ["geometry_mismatch", "geometry_mismatch"]
    assert "moved.obj: geometry differs from" in doc["errors"][0]["message"]
    assert (
        "other.obj" in doc["errors"][1]["message"] and "triangles" in doc["errors"][1]["message"]
    )
    assert [e["label"] for e in doc["results"][0]["entries"]] == [str(paths[0])]
    code, out, err = run(capsys, "rank", paths[0], paths[2])
    assert code == EXIT_INPUT and "geometry differs" in err
    with pytest.raises(GeometryMismatchError, match="geometry differs"):
        rank_layouts([a, moved])


def test_check_same_geometry_tolerates_float32_and_renumbering(cylinder):
    a = unwrap(cylinder, "xatlas")
    perm = np.random.default_rng(3).permutation(a.n_vertices)
    inv = np.argsort(perm)
    b = a.replace(vertices=a.vertices[perm].astype(np.float32).astype(np.float64),
                  faces=inv[a.faces][:, ::-1], uv_faces=a.uv_faces[:, ::-1])  # fmt: skip
    check_same_geometry(a, b)
    with pytest.raises(GeometryMismatchError, match="triangles"):
        check_same_geometry(a, a.subset(np.arange(a.n_faces) > 0))


def test_rank_several_uv_sets_refuses_a_missing_one(capsys, tmp_path, two_layouts):
    path = tmp_path / "a.obj"
    _save_layout(two_layouts[0], path)
    code, out, _ = run(capsys, "rank", path, "--uv-set", "0", "--uv-set", "1", "--json")
    assert code == EXIT_INPUT
    doc = json.loads(out)
    assert [e["code"] for e in doc["errors"]] == ["missing_uv"]  # OBJ has one UV set
    assert [e["label"] for e in doc["results"][0]["entries"]] == [f"{path} [uv 0]"]


def test_unknown_score_options_are_refused_before_any_worker(cylinder, monkeypatch):
    import sys

    def no_workers(*args, **kwargs):
        raise AssertionError("a worker started")

    monkeypatch.setattr(sys.modules["sampeff.unwrap._compare"], "run_jobs", no_workers)
    with pytest.raises(InvalidOptionError, match="score_options: unknown 'bogus'"):
        compare(cylinder, ["xatlas"], score_options={"bogus": 1})
    a = unwrap(cylinder, "xatlas")
    with pytest.raises(InvalidOptionError, match="score_options: unknown 'bogus'"):
        rank_layouts([a], score_options={"bogus": 1})


# --------------------------------------------------------------------------- start-up


_DIES_AT_IMPORT = '''
import multiprocessing, os, signal, time

if multiprocessing.current_process().name != "MainProcess":  # in a worker, while it starts
    if os.environ.get("HOW") == "kill":
        os.kill(os.getpid(), signal.SIGKILL)
    elif os.environ.get("HOW") == "hang":
        time.sleep(600)
    else:
        os._exit(9)


def method(mesh, **options):
    raise AssertionError("never runs")
'''

_COMPARE_SCRIPT = '''
import json, sys, time
sys.path.insert(0, sys.argv[1])
import dies_at_import
import shapes
from sampeff import compare

if __name__ == "__main__":
    v, f = shapes.capped_cylinder(200, 100)  # 40k faces: megabytes, more than a pipe holds
    t0 = time.perf_counter()
    ranking = compare((v, f), [("dies", dies_at_import.method)], timeout=float(sys.argv[2]))
    (e,) = ranking.entries
    print(json.dumps({"status": e.status, "reason": e.reason, "faces": len(f),
                      "seconds": time.perf_counter() - t0}))
'''


def _run_script(tmp_path, text, *args, env=None, timeout=120):
    import os
    import subprocess
    import sys
    from pathlib import Path

    (tmp_path / "dies_at_import.py").write_text(_DIES_AT_IMPORT)
    script = tmp_path / "script.py"
    script.write_text(text)
    tests = str(Path(__file__).resolve().parent.parent)
    environ = dict(os.environ, PYTHONPATH=tests, **(env or {}))
    argv = [sys.executable, str(script), str(tmp_path), *args]
    return subprocess.run(argv, env=environ, capture_output=True, text=True, timeout=timeout,
                          check=False)  # fmt: skip


@pytest.mark.parametrize("how, reason", [("exit", "exited with code 9"),
                                         ("kill", "SIGKILL"), ("hang", "timed out after 5 s")])
def test_a_worker_that_dies_or_hangs_while_it_starts_is_a_failed_method(tmp_path, how, reason):
    # the mesh (megabytes) used to go through the pipe that starts the worker: a worker that
    # died before reading it left the caller blocked in that write for good, --timeout or not
    proc = _run_script(tmp_path, _COMPARE_SCRIPT, "5", env={"HOW": how})
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["faces"] > 20_000 and out["status"] == "failed" and reason in out["reason"]
    if how == "hang":
        assert "timed out after 5 s" in out["reason"]


def test_compare_from_a_script_without_the_main_guard_raises_a_clear_error(tmp_path):
    # spawn runs the main script again in each worker; without the guard that used to
    # start workers from workers, and the caller waited for ever
    unguarded = (_COMPARE_SCRIPT.replace('if __name__ == "__main__":', "if True:")
                 .replace("import dies_at_import\n", "")
                 .replace('("dies", dies_at_import.method)', '("raise", shapes.fail_raise)'))
    assert "dies_at_import" not in unguarded
    proc = _run_script(tmp_path, unguarded, "600")
    assert proc.returncode == 1 and proc.stdout == ""
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("sampeff.errors.MethodFailedError: the worker processes re-ran ")
    assert "script.py, which calls sampeff.compare when it is imported" in last
    assert 'if __name__ == "__main__":' in last


def test_rank_tables_fit_100_columns_with_long_names_and_large_numbers(tmp_path, capsys):
    from sampeff.cli import main

    obj = ("v 0 0 0\nv 10000 0 0\nv 30000 0 0\nv 0 10000 0\nv 10000 10000 0\nv 30000 10000 0\n"
           "vt 0 0\nvt 0.5 0\nvt 1 0\nvt 0 0.5\nvt 0.5 0.5\nvt 1 0.5\n"
           "f 1/1 2/2 5/5 4/4\nf 2/2 3/3 6/6 5/5\n")  # fmt: skip
    names = [tmp_path / ("a-very-long-layout-name-from-a-pipeline-" + c + ".obj") for c in "xy"]
    for n in names:
        n.write_text(obj)
    for extra in ([], ["--rank-by", "sander_L2"]):
        assert main(["rank", *map(str, names), "-q", "--texture-size", "16384x16384", *extra]) == 0
        out = capsys.readouterr().out
        title, *table = [line for line in out.splitlines()
                         if not line.startswith("M in world units")]  # fmt: skip
        assert title.startswith(f"{names[0]}: 4 triangles; ranked by ")
        assert max(len(line) for line in table) <= 100, out
        assert "1.600e+09" in out  # M_inf = 16 · 10000²: the widest numbers fit too
        assert all("│" not in line for line in table)
