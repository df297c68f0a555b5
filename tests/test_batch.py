"""sampeff.batch: the results database, incremental runs, worker faults, Dask, reading results."""

import hashlib
import io
import json
import os
import re
import shutil
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from batch_library import grid_mesh, make_library, write_png

import sampeff
from sampeff import batch
from sampeff.batch._db import (
    DB_SCHEMA_VERSION,
    REFERENCE_COLUMNS,
    RESULT_COLUMNS,
    RUN_COLUMNS,
    TEXTURE_COLUMNS,
    DatabaseBusyError,
    DatabaseError,
    ResultsWriter,
)  # fmt: skip
from sampeff.cli import EXIT_INPUT, EXIT_OK, EXIT_QUALITY, EXIT_USAGE, main
from sampeff.errors import InvalidOptionError

TESTS = Path(__file__).resolve().parent
#: columns that say when and where a row was made, not what it holds
CIRCUMSTANCES = {"result_id", "seconds", "timings", "scored_at", "run_id", "worker"}


@pytest.fixture
def hooked(monkeypatch):
    """Workers call batch_library.hook on each file (crash, hang, hog, slow by name)."""
    path = os.environ.get("PYTHONPATH", "")
    monkeypatch.setenv("PYTHONPATH", str(TESTS) + (os.pathsep + path if path else ""))
    monkeypatch.setenv(batch.HOOK_VARIABLE, "batch_library:hook")


def rows(db, where=""):
    """Every row of ``results`` without its circumstances, by path."""
    con = sqlite3.connect(db)
    try:
        names = [r[1] for r in con.execute("PRAGMA table_info(results)")]
        keep = [n for n in names if n not in CIRCUMSTANCES]
        sql = f"SELECT {', '.join(repr(n) for n in keep)} FROM results {where} ORDER BY path"
        return [dict(zip(keep, r, strict=True)) for r in con.execute(sql.replace("'", '"'))]
    finally:
        con.close()


def running(pid):
    """True while process ``pid`` exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def by_path(db):
    return {r["path"]: r for r in rows(db)}


# --------------------------------------------------------------------------- schema


def test_schema_tables_columns_and_versions(tmp_path):
    lib = tmp_path / "lib"
    make_library(lib, n=4)
    db = tmp_path / "r.sqlite"
    batch.run([lib], db=db, jobs=1)
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA user_version").fetchone()[0] == DB_SCHEMA_VERSION == 1
    assert con.execute("PRAGMA application_id").fetchone()[0] == 0x73706566
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert dict(con.execute("SELECT key, value FROM meta"))["schema_version"] == "1"
    for table, spec in (("results", RESULT_COLUMNS), ("textures", TEXTURE_COLUMNS),
                        ("referenced_files", REFERENCE_COLUMNS), ("runs", RUN_COLUMNS)):  # fmt: skip
        info = con.execute(f"PRAGMA table_info({table})").fetchall()
        assert [r[1] for r in info] == [c[0] for c in spec]
        assert [r[2] for r in info] == [c[1].split()[0] for c in spec]
    with pytest.raises(sqlite3.IntegrityError, match="CHECK"):
        con.execute("UPDATE results SET status = 'fine'")
    con.close()


def test_rows_hold_what_score_reports(tmp_path):
    """Every headline column equals sampeff.score on the same file, bit for bit; the JSON
    document is score --json's result without its timings; textures and references too."""
    lib = tmp_path / "lib"
    paths = make_library(lib, n=6)
    db = tmp_path / "r.sqlite"
    s = batch.run([lib], db=db, jobs=2, texture_size=(512, 256))
    assert (s.n_files, s.n_scored, s.statuses) == (7, 7, {"ok": 6, "error": 1})
    got = by_path(db)
    assert sorted(got) == paths
    for path, row in got.items():
        if path.endswith("broken.obj"):
            assert (row["status"], row["error_code"]) == ("error", "missing_uv")
            assert row["message"].startswith(f"{path}: no texture coordinates")
            assert row["report"] is None and row["M_inf"] is None
            assert row["sha256"] == hashlib.sha256(Path(path).read_bytes()).hexdigest()
            continue
        report = sampeff.score(path, texture_size=(512, 256))
        assert row["status"] == "ok" and row["error_code"] is None
        for name in sampeff.SCORE_NAMES:
            assert row[name] == getattr(report.scores, name), name
        assert row["n_faces"] == report.n_faces and row["n_charts"] == report.defects["n_charts"]
        doc = sampeff.json_safe(report.to_dict())
        del doc["timings"]
        assert json.loads(row["report"]) == doc
        assert json.loads(row["options"]) == {"texture_size": [512, 256], "uv_set": 0,
                                              "domain": "auto", "lattice": "rect",
                                              "strict": False}  # fmt: skip
        assert row["size"] == os.path.getsize(path)
        assert row["sha256"] == hashlib.sha256(Path(path).read_bytes()).hexdigest()
        assert row["relpath"] == os.path.relpath(path, lib) and row["root"] == str(lib)
        assert (row["sampeff_version"], row["schema_version"]) == (sampeff.__version__, 1)
    con = sqlite3.connect(db)
    n_tex = con.execute("SELECT count(*) FROM textures").fetchone()[0]
    assert n_tex == 6  # one texture domain per scored file
    refs = con.execute(
        "SELECT r.path, f.path, f.kind, f.status, f.sha256 FROM referenced_files f "
        "JOIN results r USING (result_id) ORDER BY r.path, f.path"
    ).fetchall()
    con.close()
    objs = [p for p in paths if p.endswith(".obj") and "broken" not in p]
    assert {r[0] for r in refs} == set(objs)  # GLB and PLY reference nothing here
    for obj, ref, kind, status, sha in refs:
        assert status == "read" and sha == hashlib.sha256(Path(ref).read_bytes()).hexdigest()
        assert kind in ("mtl", "image")
        if kind == "mtl":
            assert ref == obj[:-4] + ".mtl"


def test_results_load_into_pandas_style_readers_without_sampeff(tmp_path):
    """A plain sqlite3 reader in another process gets the rows (infinite scores included)."""
    lib = tmp_path / "lib"
    lib.mkdir()
    # a zero-UV-area face with strict: M_inf is infinite
    mesh = grid_mesh(3)
    uv = mesh.uv.copy()
    uv[mesh.uv_faces[0, 1]] = uv[mesh.uv_faces[0, 0]]
    sampeff.io.save_mesh(mesh.replace(uv=uv), lib / "flat.obj")
    db = tmp_path / "r.sqlite"
    batch.run([lib], db=db, jobs=1, strict=True)
    code = ("import sqlite3, sys; con = sqlite3.connect(sys.argv[1]); "
            "print(con.execute('SELECT M_inf, n_degenerate_uv FROM results').fetchall())")  # fmt: skip
    out = subprocess.run([sys.executable, "-S", "-c", code, str(db)], capture_output=True,
                         text=True, check=True, env={"PATH": os.environ["PATH"]})  # fmt: skip
    assert out.stdout.strip() == "[(inf, 1)]"


# --------------------------------------------------------------------------- incremental


def test_unchanged_files_are_skipped_and_changes_rescored(tmp_path):
    lib = tmp_path / "lib"
    paths = make_library(lib, n=6)
    db = tmp_path / "r.sqlite"
    first = batch.run([lib], db=db, jobs=2)
    before = by_path(db)
    again = batch.run([lib], db=db, jobs=2)
    assert (again.n_scored, again.n_skipped) == (0, 7)
    assert again.statuses == first.statuses == {"ok": 6, "error": 1}
    assert [f["earlier"] for f in again.failures] == [True]
    assert by_path(db) == before
    # the mtime alone changes: still skipped
    obj = next(p for p in paths if p.endswith("asset00.obj"))
    os.utime(obj, (1e9, 1e9))
    assert batch.run([lib], db=db, jobs=1).n_scored == 0
    # new content of one file, and a new size of the image that others reference: those
    con = sqlite3.connect(db)
    users = [p for (p,) in con.execute(
        "SELECT r.path FROM referenced_files f JOIN results r USING (result_id) "
        "WHERE f.path = ?", (str(lib / "skin.png"),))]  # fmt: skip
    con.close()
    assert obj in users and len(users) >= 3
    sampeff.io.save_mesh(grid_mesh(5, stretch=4.0), obj)  # no texture now
    write_png(lib / "skin.png", (128, 128))
    s = batch.run([lib], db=db, jobs=2)
    assert (s.n_scored, s.n_skipped) == (len(users), 7 - len(users))
    after = by_path(db)
    assert after[obj]["sha256"] != before[obj]["sha256"]
    assert after[obj]["efficiency_inf"] < before[obj]["efficiency_inf"]
    con = sqlite3.connect(db)
    widths = dict(con.execute("SELECT r.path, t.width FROM textures t JOIN results r "
                              "USING (result_id)").fetchall())  # fmt: skip
    con.close()
    assert widths[obj] == 1024 and all(widths[p] == 128 for p in users if p != obj)
    # --retry-failed: the failed one
    s = batch.run([lib], db=db, jobs=1, retry_failed=True)
    assert (s.n_scored, s.n_skipped) == (1, 6)
    # other options: new rows beside the old ones
    s = batch.run([lib], db=db, jobs=2, lattice="hex")
    assert s.n_scored == 7
    con = sqlite3.connect(db)
    assert con.execute("SELECT count(DISTINCT options_hash), count(*) FROM results").fetchone() == (2, 14)
    con.close()


def test_a_missing_reference_that_appears_rescores_the_file(tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    sampeff.io.save_mesh(grid_mesh(4, texture=str(lib / "later.png")), lib / "a.obj")
    db = tmp_path / "r.sqlite"
    batch.run([lib], db=db, jobs=1)
    con = sqlite3.connect(db)
    assert con.execute("SELECT kind, status FROM referenced_files ORDER BY kind").fetchall() == [
        ("image", "missing"), ("mtl", "read")]
    assert con.execute("SELECT width FROM textures").fetchone() == (1024,)  # assumed
    assert batch.run([lib], db=db, jobs=1).n_scored == 0
    write_png(lib / "later.png", (64, 32))
    assert batch.run([lib], db=db, jobs=1).n_scored == 1
    assert con.execute("SELECT width, height FROM textures").fetchone() == (64, 32)
    assert batch.run([lib], db=db, jobs=1).n_scored == 0
    assert batch.run([lib], db=db, jobs=1, force=True).n_scored == 1  # --force: every file
    con.close()


def test_references_outside_the_root_are_recorded_not_read(tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    write_png(tmp_path / "outside.png", (64, 64))
    (lib / "a.mtl").write_text("newmtl m\nmap_Kd ../outside.png\n")
    (lib / "a.obj").write_text("mtllib a.mtl\nusemtl m\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                               "vt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")  # fmt: skip
    db = tmp_path / "r.sqlite"
    batch.run([lib], db=db, jobs=1)
    con = sqlite3.connect(db)
    got = con.execute("SELECT path, kind, status, sha256 FROM referenced_files ORDER BY kind")
    assert got.fetchall() == [(str(tmp_path / "outside.png"), "image", "outside", None),
                              (str(lib / "a.mtl"), "mtl", "read",
                               hashlib.sha256((lib / "a.mtl").read_bytes()).hexdigest())]  # fmt: skip
    # with the parent as root, the image is inside: its status changes, the file is rescored
    s = batch.run([lib], db=db, jobs=1, root=tmp_path)
    assert s.n_scored == 1
    assert con.execute("SELECT status FROM referenced_files WHERE kind = 'image'").fetchone() == (
        "read",)
    assert con.execute("SELECT relpath, root FROM results").fetchone() == ("lib/a.obj",
                                                                          str(tmp_path))
    con.close()


def test_options_are_checked_before_any_work(tmp_path):
    db = tmp_path / "r.sqlite"
    with pytest.raises(InvalidOptionError, match="unknown scoring option density"):
        batch.run([tmp_path], db=db, density=3.0)
    with pytest.raises(InvalidOptionError, match="domain: expected one of"):
        batch.run([tmp_path], db=db, domain="tiles")
    with pytest.raises(InvalidOptionError, match="texture_size"):
        batch.run([tmp_path], db=db, texture_size=(0, 4))
    with pytest.raises(InvalidOptionError, match="jobs: expected an integer from 1"):
        batch.run([tmp_path], db=db, jobs=0)
    with pytest.raises(InvalidOptionError, match="timeout: expected seconds >= 0"):
        batch.run([tmp_path], db=db, timeout=float("nan"))
    assert not db.exists()
    assert batch.options_hash({}) == batch.options_hash({"lattice": "rect", "uv_set": 0})
    assert batch.options_hash({}) != batch.options_hash({"lattice": "hex"})


# --------------------------------------------------------------------------- faults


def test_a_crashing_worker_is_recorded_and_the_batch_goes_on(tmp_path, hooked):
    lib = tmp_path / "lib"
    make_library(lib, n=5, bad=False, extra_names=["crash_a", "crash_b"])
    db = tmp_path / "r.sqlite"
    s = batch.run([lib], db=db, jobs=2)
    assert s.statuses == {"ok": 5, "crashed": 2}
    got = by_path(db)
    for path, row in got.items():
        if "crash" in os.path.basename(path):
            assert (row["status"], row["error_code"]) == ("crashed", "crashed")
            assert "crashed its worker (SIGABRT, exit signal 6)" in row["message"]
            assert row["sha256"] == hashlib.sha256(Path(path).read_bytes()).hexdigest()
        else:
            assert row["status"] == "ok" and row["M_inf"] > 0
    # unchanged: skipped, and reported as an earlier failure
    again = batch.run([lib], db=db, jobs=2)
    assert again.n_skipped == 7 and sum(f["earlier"] for f in again.failures) == 2


def test_a_timeout_kills_the_worker_and_the_batch_goes_on(tmp_path, hooked):
    lib = tmp_path / "lib"
    make_library(lib, n=3, bad=False, extra_names=["hang"])
    db = tmp_path / "r.sqlite"
    s = batch.run([lib], db=db, jobs=1, timeout=1)
    assert s.statuses == {"ok": 3, "timeout": 1}
    row = next(r for r in rows(db) if "hang" in os.path.basename(r["path"]))
    assert (row["status"], row["error_code"]) == ("timeout", "timeout")
    assert row["message"].endswith("timed out after 1 s (killed)")


def test_memory_budget(tmp_path, hooked):
    lib = tmp_path / "lib"
    make_library(lib, n=2, bad=False, extra_names=["hog"])
    db = tmp_path / "r.sqlite"
    s = batch.run([lib], db=db, jobs=1, max_memory=512 << 20)
    assert s.statuses == {"ok": 2, "memory": 1}
    row = next(r for r in rows(db) if "hog" in os.path.basename(r["path"]))
    assert row["message"].endswith("out of memory (--max-memory 512 MiB)")


def test_a_killed_batch_resumes_losing_only_the_files_in_flight(tmp_path, hooked, monkeypatch):
    lib = tmp_path / "lib"
    paths = make_library(lib, n=3, bad=False, extra_names=[f"slow{k}" for k in range(6)])
    db = tmp_path / "r.sqlite"
    monkeypatch.setenv("SAMPEFF_TEST_SLOW", "0.3")
    proc = subprocess.Popen(
        [sys.executable, "-m", "sampeff", "batch", str(lib), "--db", str(db), "-j", "1", "-q"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    done = 0
    while done < 5 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
        if db.exists():
            try:
                con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
                done = con.execute("SELECT count(*) FROM results").fetchone()[0]
                con.close()
            except sqlite3.OperationalError:  # the schema is being created
                pass
    assert proc.poll() is None, proc.stderr.read()
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    survived = rows(db)
    assert 5 <= len(survived) < len(paths)
    assert all(r["status"] == "ok" and json.loads(r["report"])["n_faces"] == r["n_faces"]
               for r in survived)  # fmt: skip
    con = sqlite3.connect(db)
    assert con.execute("SELECT status FROM runs").fetchall() == [("running",)]
    workers = [int(w.split(":")[1]) for (w,) in con.execute("SELECT DISTINCT worker FROM results")]
    con.close()
    deadline = time.monotonic() + 10
    while any(running(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert workers and not any(running(pid) for pid in workers)  # died with the coordinator
    s = batch.run([lib], db=db, jobs=2)
    assert (s.n_skipped, s.n_scored) == (len(survived), len(paths) - len(survived))
    assert sorted(by_path(db)) == paths
    con = sqlite3.connect(db)
    assert con.execute("SELECT status FROM runs ORDER BY run_id").fetchall() == [
        ("interrupted",), ("done",)]
    assert con.execute("PRAGMA integrity_check").fetchone() == ("ok",)
    con.close()


# --------------------------------------------------------------------------- one writer


def test_a_second_writer_refuses_clearly_or_waits(tmp_path):
    lib = tmp_path / "lib"
    make_library(lib, n=2, bad=False)
    db = tmp_path / "r.sqlite"
    holder = ResultsWriter(db)
    with pytest.raises(DatabaseBusyError, match=rf"another batch is writing this database "
                       rf"\(pid {os.getpid()} on .*, since "):  # fmt: skip
        batch.run([lib], db=db, jobs=1)
    done = []
    waiting = threading.Thread(target=lambda: done.append(batch.run([lib], db=db, jobs=1,
                                                                    wait=60)))  # fmt: skip
    waiting.start()
    time.sleep(0.5)
    assert not done  # still waiting for the lock
    holder.close()
    waiting.join(120)
    assert done[0].statuses == {"ok": 2}
    assert not Path(f"{db}.lock").exists()


def test_two_batch_processes_at_once_one_refuses(tmp_path, hooked, monkeypatch):
    lib = tmp_path / "lib"
    make_library(lib, n=4, bad=False)
    db = tmp_path / "r.sqlite"
    hold = tmp_path / "hold"
    hold.touch()
    monkeypatch.setenv("SAMPEFF_TEST_HOLD", str(hold))
    cmd = [sys.executable, "-m", "sampeff", "batch", str(lib), "--db", str(db), "-j", "1", "-q"]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # until the first holds the database
        if Path(f"{db}.lock").exists() and db.exists():
            try:
                con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
                if con.execute("SELECT count(*) FROM runs").fetchone()[0]:
                    break
            except sqlite3.OperationalError:
                pass
        time.sleep(0.05)
    second = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    assert second.returncode == EXIT_INPUT
    assert "another batch is writing this database (pid" in second.stderr
    assert second.stderr.count("\n") == 1
    hold.unlink()
    _, err = first.communicate(timeout=120)
    assert first.returncode == EXIT_OK, err
    assert len(rows(db)) == 4
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA integrity_check").fetchone() == ("ok",)
    con.close()


def test_not_a_results_database(tmp_path):
    other = tmp_path / "other.sqlite"
    con = sqlite3.connect(other)
    con.execute("CREATE TABLE t (x)")
    con.commit()
    con.close()
    with pytest.raises(DatabaseError, match=r"not a sampeff results database \(an SQLite file "
                       r"with tables t\)"):  # fmt: skip
        batch.run([tmp_path / "none"], db=other)
    text = tmp_path / "notes.txt"
    text.write_text("hello " * 1000)
    with pytest.raises(DatabaseError, match="notes.txt: not an SQLite database"):
        batch.summary(text)
    newer = tmp_path / "newer.sqlite"
    batch.run([tmp_path / "none.obj"], db=newer)
    con = sqlite3.connect(newer)
    con.execute("PRAGMA user_version = 99")
    con.close()
    with pytest.raises(DatabaseError, match="schema 99 was made by a newer sampeff"):
        batch.summary(newer)


# --------------------------------------------------------------------------- Dask


def test_dask_local_cluster_gives_the_rows_of_the_local_pool(tmp_path, hooked):
    """Two Dask worker processes on 127.0.0.1: the same rows, scores bit-identical, as two
    local workers; a crashing file is isolated there too."""
    lib = tmp_path / "lib"
    make_library(lib, n=5, extra_names=["crash_me"])
    local, dask = tmp_path / "local.sqlite", tmp_path / "dask.sqlite"
    a = batch.run([lib], db=local, jobs=2)
    b = batch.run([lib], db=dask, jobs=2, scheduler="dask")
    assert a.statuses == b.statuses == {"ok": 5, "error": 1, "crashed": 1}
    assert b.scheduler == "dask"
    ra, rb = rows(local), rows(dask)
    assert len(ra) == 7 and ra == rb
    con = sqlite3.connect(dask)
    assert con.execute("SELECT scheduler, status FROM runs").fetchall() == [("dask", "done")]
    con.close()


def test_without_dask_scheduler_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(InvalidOptionError, match=r"pip install 'sampeff\[dask\]'"):
        batch.run([tmp_path], db=tmp_path / "r.sqlite", scheduler="dask")


# --------------------------------------------------------------------------- reading


@pytest.fixture(scope="module")
def scored(tmp_path_factory):
    """A library of 9 meshes and a broken file, scored once for the tests that read it."""
    tmp = tmp_path_factory.mktemp("scored")
    lib = tmp / "lib"
    paths = make_library(lib, n=9)
    db = tmp / "r.sqlite"
    batch.run([lib], db=db, jobs=2)
    return lib, paths, db


def test_summary_counts_worst_and_distributions(scored):
    db = scored[2]
    s = batch.summary(db, by="efficiency_inf", worst=3)
    assert (s.n_rows, s.statuses, s.error_codes) == (10, {"ok": 9, "error": 1}, {"missing_uv": 1})
    ok = sorted((r["efficiency_inf"], r["path"]) for r in rows(db) if r["status"] == "ok")
    assert [(w["efficiency_inf"], w["path"]) for w in s.worst] == ok[:3]
    d = s.distributions["efficiency_inf"]
    assert (d["n"], d["min"], d["max"]) == (9, ok[0][0], ok[-1][0])
    assert d["p50"] == ok[4][0]  # the middle of 9
    s = batch.summary(db, by="M_p99", worst=2)
    m = sorted((-r["M_p99"], r["path"]) for r in rows(db) if r["status"] == "ok")
    assert [w["path"] for w in s.worst] == [p for _, p in m[:2]]
    assert "status: ok 9, error 1" in s.to_text()


def test_export_csv_jsonl_parquet(scored, tmp_path):
    import csv

    import pyarrow.parquet as pq

    db = scored[2]
    want = rows(db)
    buf = io.BytesIO()
    assert batch.export(db, buf, format="csv") == 10
    table = list(csv.DictReader(io.StringIO(buf.getvalue().decode())))
    names = [c[0] for c in RESULT_COLUMNS if c[0] != "report"]
    assert list(table[0]) == names
    assert [r["path"] for r in table] == [r["path"] for r in want]
    assert [float(r["M_inf"]) for r in table if r["status"] == "ok"] == [
        r["M_inf"] for r in want if r["status"] == "ok"]  # shortest repr: exact
    buf = io.BytesIO()
    batch.export(db, buf, format="jsonl", with_report=True)
    lines = [json.loads(x) for x in buf.getvalue().decode().splitlines()]
    assert [x["report"]["n_faces"] for x in lines if x["status"] == "ok"] == [
        r["n_faces"] for r in want if r["status"] == "ok"]
    assert lines[0]["options"]["lattice"] == "rect"
    buf = io.BytesIO()
    batch.export(db, buf, format="parquet", table="textures")
    tex = pq.read_table(io.BytesIO(buf.getvalue()))
    assert tex.num_rows == 9 and tex.schema.field("M_inf").type == "double"
    assert tex.schema.field("width").type == "int64"


def test_parquet_without_pyarrow_says_how_to_install(scored, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    with pytest.raises(InvalidOptionError, match=r"pip install 'sampeff\[parquet\]'"):
        batch.export(scored[2], io.BytesIO(), format="parquet")


def test_diff_flags_files_that_got_worse_or_fail(scored, tmp_path, capsys):
    source = scored[0]
    lib = tmp_path / "lib"
    shutil.copytree(source, lib)
    paths = sorted(str(p) for p in lib.rglob("*") if p.suffix in (".obj", ".glb", ".ply"))
    old, db = tmp_path / "old.sqlite", tmp_path / "new.sqlite"
    batch.run([lib], db=old, jobs=2)
    shutil.copy(old, db)
    d = batch.diff(old, db, score="efficiency_2", threshold=0.05)
    assert not d.regressed and d.n_compared == 9 and d.n_within_threshold == 9
    # one layout stretched further, one file broken, one improved
    objs = [p for p in paths if p.endswith(".obj") and "broken" not in p]
    worse, broken, better = objs[0], objs[1], objs[2]
    sampeff.io.save_mesh(grid_mesh(6, stretch=6.0), worse)
    Path(broken).write_text("v 0 0 0\n")
    sampeff.io.save_mesh(grid_mesh(6, stretch=1.0, shear=0.0, bump=0.0), better)
    batch.run([lib], db=db, jobs=2)
    d = batch.diff(old, db, score="efficiency_2", threshold=0.05)
    assert d.regressed
    assert [w["path"] for w in d.worse] == [worse]
    w = d.worse[0]
    assert w["worse_by"] == pytest.approx((w["old"] - w["new"]) / w["old"], rel=1e-12)
    assert [f["path"] for f in d.failed] == [broken]
    assert d.n_better == 1
    assert main(["db", "diff", str(old), str(db), "--score", "efficiency_2"]) == EXIT_QUALITY
    out = capsys.readouterr().out
    assert "worse" in out and worse in out and broken in out
    assert main(["db", "diff", str(old), str(old), "--json"]) == EXIT_OK
    doc = json.loads(capsys.readouterr().out)
    assert doc["results"][0]["regressed"] is False and doc["results"][0]["n_compared"] == 9
    # a requirement: lower is better; matched by relative path after a move
    d = batch.diff(old, db, score="M_p99", threshold=0.05, key="relpath")
    assert os.path.relpath(worse, lib) in [x["relpath"] for x in d.worse]


# --------------------------------------------------------------------------- command line


def test_cli_batch_json_exit_codes_and_from_list(scored, tmp_path, capsys, monkeypatch):
    lib, paths, db = scored
    code = main(["batch", str(lib), "--db", str(db), "--json", "-j", "1"])
    doc = json.loads(capsys.readouterr().out)
    assert code == EXIT_INPUT  # the broken file, unchanged since the first batch
    assert doc["status"] == "partial" and doc["sampeff_version"] == sampeff.__version__
    (res,) = doc["results"]
    assert (res["n_files"], res["n_skipped"], res["statuses"]) == (10, 10, {"ok": 9, "error": 1})
    broken = next(p for p in paths if "broken" in p)
    (error,) = doc["errors"]
    assert (error["code"], error["path"], error["status"], error["earlier"]) == (
        "missing_uv", broken, "error", True)
    assert error["message"].startswith(f"{broken}: no texture coordinates")
    good = [p for p in paths if "broken" not in p][:3]
    monkeypatch.setattr(sys, "stdin", io.StringIO("# meshes\n" + "\n".join(good) + "\n\n"))
    new = tmp_path / "new.sqlite"
    assert main(["batch", "--from-list", "-", "--db", str(new), "-j", "1"]) == EXIT_OK
    out, err = capsys.readouterr()
    assert out.startswith(f"{new}: 3 files: 3 scored, 0 skipped (unchanged); ok 3;")
    assert "batch: 3/3 files" in err  # a progress line when not on a terminal
    assert main(["batch", "--db", str(new)]) == EXIT_USAGE
    assert main(["batch", str(lib), "--db", str(new), "--max-memory", "lots"]) == EXIT_USAGE
    assert main(["batch", str(lib), "--db", str(tmp_path / "no" / "r.sqlite")]) == EXIT_USAGE
    assert main(["db", "summary", str(tmp_path / "missing.sqlite")]) == EXIT_INPUT
    assert "missing.sqlite: no such file or directory" in capsys.readouterr().err
    out_csv = tmp_path / "r.csv"
    assert main(["db", "export", str(db), "-o", str(out_csv)]) == EXIT_OK
    assert out_csv.read_text().count("\n") == 11
    assert main(["db", "export", str(db), "--format", "parquet"]) == EXIT_USAGE


def test_readme_documents_every_column():
    """The README's schema lists every column of every table (the scores as one range)."""
    from sampeff.batch._db import _SCORE_FIELDS

    text = (TESTS.parent / "README.md").read_text()
    section = text.split("### The results database", 1)[1].split("\n## ", 1)[0]
    assert f"schema version {DB_SCHEMA_VERSION}" in section
    named = set(re.findall(r"`([A-Za-z_0-9]+)`", section))
    scores = set(_SCORE_FIELDS) - {"M_inf", "sander_Linf", "surface_area", "M_2_top_share",
                                   "n_scored"}  # fmt: skip
    for spec in (RESULT_COLUMNS, TEXTURE_COLUMNS, REFERENCE_COLUMNS, RUN_COLUMNS):
        missing = [c[0] for c in spec if c[0] not in named and c[0] not in scores]
        assert missing == []


def test_cli_db_summary_and_html(scored, tmp_path, capsys):
    db = scored[2]
    assert main(["db", "summary", str(db), "--by", "density_p01", "--worst", "2", "--json"]) == 0
    (doc,) = json.loads(capsys.readouterr().out)["results"]
    assert doc["by"] == "density_p01" and len(doc["worst"]) == 2 and doc["n_rows"] == 10
    assert [w["density_p01"] for w in doc["worst"]] == sorted(
        r["density_p01"] for r in rows(db) if r["status"] == "ok")[:2]
    assert main(["db", "summary", str(db), "--by", "nonsense"]) == EXIT_USAGE
    page = tmp_path / "p.html"
    assert main(["db", "html", str(db), "-o", str(page), "--worst", "0"]) == EXIT_OK
    text = page.read_text()
    assert text.startswith("<!DOCTYPE html>") and text.count('"status":"ok"') == 9
    assert main(["db", "html", str(db), "-o", str(tmp_path / "p.txt")]) == EXIT_USAGE


def test_referenced_files_of_gltf_and_ply(tmp_path):
    """What a glTF's buffers and images and a PLY's TextureFile comments name, with their
    status: read (and hashed), missing, or outside the root (a URI scheme, ../, absolute)."""
    from sampeff.batch._files import _referenced_files

    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "m.bin").write_bytes(b"\0" * 8)
    write_png(lib / "tex a.png", (4, 4))
    write_png(tmp_path / "up.png", (4, 4))
    doc = {"asset": {"version": "2.0"},
           "buffers": [{"uri": "m.bin", "byteLength": 8}, {"uri": "data:,x", "byteLength": 1}],
           "images": [{"uri": "tex%20a.png"}, {"uri": "https://example.org/y.png"},
                      {"uri": "../up.png"}, {"uri": "gone.png"}, {"uri": str(tmp_path / "up.png")}]}  # fmt: skip
    path = lib / "a.gltf"
    path.write_text(json.dumps(doc))
    refs = _referenced_files(str(path), path.read_bytes(), str(lib))
    got = {(os.path.relpath(r.path, tmp_path) if os.path.isabs(r.path) else r.path): r.status
           for r in refs}  # fmt: skip
    assert got == {"lib/m.bin": "read", "lib/tex a.png": "read", "up.png": "outside",
                   "lib/gone.png": "missing", "https://example.org/y.png": "outside"}  # fmt: skip
    sha = {r.path: r.sha256 for r in refs}
    assert sha[str(lib / "m.bin")] == hashlib.sha256(b"\0" * 8).hexdigest()
    ply = lib / "b.ply"
    ply.write_bytes(b"ply\nformat ascii 1.0\ncomment TextureFile tex a.png\nelement vertex 0\n"
                    b"end_header\n")  # fmt: skip
    (ref,) = _referenced_files(str(ply), ply.read_bytes(), str(lib))
    assert (ref.path, ref.kind, ref.status) == (str(lib / "tex a.png"), "image", "read")
