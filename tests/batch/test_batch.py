"""sampeff.batch: the results database, incremental runs, worker faults, Dask, reading results.

Most tests score on one pool of two warm workers (the ``pool`` fixture), whose workers
call ``batch_library.hook`` on each file: a file named ``crash...`` aborts its worker,
``hang...`` sleeps, ``hog...`` allocates 8 GiB (see tests/batch_library.py).
"""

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
from sampeff.cli import EXIT_INPUT, EXIT_INTERRUPTED, EXIT_OK, EXIT_QUALITY, EXIT_USAGE, main
from sampeff.errors import InvalidOptionError

TESTS = Path(__file__).resolve().parent.parent
#: columns that say when and where a row was made, not what it holds
CIRCUMSTANCES = {"result_id", "seconds", "timings", "scored_at", "run_id", "worker"}
#: what makes a worker call batch_library.hook on each file
HOOK_ENV = {
    "PYTHONPATH": os.pathsep.join(filter(None, [str(TESTS), os.environ.get("PYTHONPATH")])),
    batch.HOOK_VARIABLE: "batch_library:hook",
}
#: a hang guard for the subprocesses (never a measure of speed)
HANG = 600


@pytest.fixture(scope="module")
def pool():
    """Two warm workers for the whole module, with the fault-injection hook."""
    with batch.Pool(2, env=HOOK_ENV) as workers:
        yield workers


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


def query(db, sql, params=()):
    con = sqlite3.connect(db)
    try:
        return con.execute(sql, params).fetchall()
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


def sha(path):
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


@pytest.fixture(scope="module")
def scored(tmp_path_factory, pool):
    """A library of 9 meshes and a broken file, scored once for the tests that read it."""
    tmp = tmp_path_factory.mktemp("scored")
    lib = tmp / "lib"
    paths = make_library(lib, n=9)
    db = tmp / "r.sqlite"
    batch.run([lib], db=db, pool=pool)
    return lib, paths, db


# --------------------------------------------------------------------------- schema


def test_schema_tables_columns_and_versions(scored):
    db = scored[2]
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA user_version").fetchone()[0] == DB_SCHEMA_VERSION == 1
    assert con.execute("PRAGMA application_id").fetchone()[0] == 0x73706566
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert dict(con.execute("SELECT key, value FROM meta"))["schema_version"] == "1"
    tables = (("results", RESULT_COLUMNS), ("textures", TEXTURE_COLUMNS),
              ("referenced_files", REFERENCE_COLUMNS), ("runs", RUN_COLUMNS))  # fmt: skip
    for table, spec in tables:
        info = con.execute(f"PRAGMA table_info({table})").fetchall()
        assert [r[1] for r in info] == [c[0] for c in spec]
        assert [r[2] for r in info] == [c[1].split()[0] for c in spec]
    with pytest.raises(sqlite3.IntegrityError, match="CHECK"):
        con.execute("UPDATE results SET status = 'fine'")
    # one row per file and option set: the same path twice is refused
    (rid,) = con.execute("SELECT result_id FROM results ORDER BY path LIMIT 1").fetchone()
    with pytest.raises(sqlite3.IntegrityError, match="UNIQUE"):
        con.execute("INSERT INTO results (path, path_bytes, relpath, root, options_hash, "
                    "options, sampeff_version, schema_version, status, scored_at) "
                    "SELECT path, path_bytes, relpath, root, options_hash, options, "
                    "sampeff_version, schema_version, status, scored_at FROM results "
                    "WHERE result_id = ?", (rid,))  # fmt: skip
    con.rollback()
    con.close()


def test_the_layout_holds_every_score():
    """Every score of sampeff.score is a column of results and textures: a new score changes
    the layout, which needs a new DB_SCHEMA_VERSION (this test then fails until it has one)."""
    from sampeff.batch._db import _SCORE_FIELDS

    assert DB_SCHEMA_VERSION == 1
    assert _SCORE_FIELDS == (*sampeff.SCORE_NAMES, "surface_area", "M_2_top_share", "n_scored")
    columns = {c[0] for c in RESULT_COLUMNS} & {c[0] for c in TEXTURE_COLUMNS}
    assert set(_SCORE_FIELDS) <= columns
    assert set(batch._summary.SCORE_KEYS) - {"n_foldovers", "n_charts", "n_degenerate_uv"} == (
        set(sampeff.SCORE_NAMES) | {"M_2_top_share"})


def test_rows_hold_what_score_reports(scored, tmp_path, pool):
    """Every headline column equals sampeff.score on the same file (same root), bit for bit;
    the JSON document is score --json's result without its timings; textures and references
    too, each referenced file hashed as the loader read it."""
    from sampeff.io import files_read, load_mesh

    lib, paths, _ = scored
    db = tmp_path / "r.sqlite"
    s = batch.run([lib], db=db, pool=pool, texture_size=(512, 256))
    assert (s.n_files, s.n_scored, s.statuses, s.jobs) == (10, 10, {"ok": 9, "error": 1}, 2)
    got = by_path(db)
    assert sorted(got) == paths
    for path, row in got.items():
        if path.endswith("broken.obj"):
            assert (row["status"], row["error_code"]) == ("error", "missing_uv")
            assert row["message"].startswith(f"{path}: no texture coordinates")
            assert row["report"] is None and row["M_inf"] is None
            assert row["sha256"] == sha(path)
            continue
        report = sampeff.score(path, root=lib, texture_size=(512, 256))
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
        assert row["size"] == os.path.getsize(path) and row["sha256"] == sha(path)
        assert row["relpath"] == os.path.relpath(path, lib) and row["root"] == str(lib)
        assert row["path_bytes"] is row["relpath_bytes"] is row["root_bytes"] is None
        assert (row["sampeff_version"], row["schema_version"]) == (sampeff.__version__, 1)
    assert query(db, "SELECT count(*) FROM textures") == [(9,)]  # one domain per scored file
    refs = query(db, "SELECT r.path, f.kind, f.name, f.referrer, f.status, f.path, f.size, "
                     "f.sha256 FROM referenced_files f JOIN results r USING (result_id) "
                     "ORDER BY r.path, f.kind")  # fmt: skip
    objs = [p for p in paths if p.endswith(".obj") and "broken" not in p]
    assert sorted({r[0] for r in refs}) == objs  # GLB and PLY reference nothing here
    for obj in objs:
        mine = [r[1:] for r in refs if r[0] == obj]
        (mtl,) = [r for r in mine if r[0] == "mtllib"]
        assert mtl[1:5] == (os.path.basename(obj)[:-4] + ".mtl", obj, "read", obj[:-4] + ".mtl")
        (image,) = [r for r in mine if r[0] == "map_Kd"]
        assert image[2:4] == (mtl[4], "read")
        read = files_read(load_mesh(obj, root=lib))  # what the loader reads: each one hashed
        assert read == (obj, mtl[4], image[4])
        for _, _, _, _, ref, size, digest in mine:
            assert (size, digest) == (os.path.getsize(ref), sha(ref))


def test_results_load_into_pandas_style_readers_without_sampeff(tmp_path, pool):
    """A plain sqlite3 reader in another process gets the rows (infinite scores included)."""
    lib = tmp_path / "lib"
    lib.mkdir()
    # a zero-UV-area face with strict: M_inf is infinite
    mesh = grid_mesh(3)
    uv = mesh.uv.copy()
    uv[mesh.uv_faces[0, 1]] = uv[mesh.uv_faces[0, 0]]
    sampeff.io.save_mesh(mesh.replace(uv=uv), lib / "flat.obj")
    db = tmp_path / "r.sqlite"
    batch.run([lib], db=db, pool=pool, strict=True)
    code = ("import sqlite3, sys; con = sqlite3.connect(sys.argv[1]); "
            "print(con.execute('SELECT M_inf, n_degenerate_uv FROM results').fetchall())")
    out = subprocess.run([sys.executable, "-S", "-c", code, str(db)], capture_output=True,
                         text=True, check=True, env={"PATH": os.environ["PATH"]},
                         timeout=HANG)  # fmt: skip
    assert out.stdout.strip() == "[(inf, 1)]"


# --------------------------------------------------------------------------- incremental


def test_unchanged_files_are_skipped_and_changes_rescored(tmp_path, pool, monkeypatch):
    lib = tmp_path / "lib"
    paths = make_library(lib, n=6)
    db = tmp_path / "r.sqlite"
    first = batch.run([lib], db=db, pool=pool)
    before = by_path(db)
    # a skip reads the files and their references, never loads a mesh
    def no_load(path, **kwargs):
        raise AssertionError(f"{path} loaded")

    with monkeypatch.context() as m:
        for suffix in sampeff.io.SUPPORTED_SUFFIXES:
            m.setitem(sampeff.io._LOADERS, suffix, no_load)
        again = batch.run([lib], db=db, pool=pool)
    assert (again.n_scored, again.n_skipped) == (0, 7)
    assert again.statuses == first.statuses == {"ok": 6, "error": 1}
    assert [f["earlier"] for f in again.failures] == [True]
    assert by_path(db) == before
    # the mtime alone changes: still skipped
    obj = next(p for p in paths if p.endswith("asset00.obj"))
    os.utime(obj, (1e9, 1e9))
    assert batch.run([lib], db=db, pool=pool).n_scored == 0
    # new content of one file, and a new size of the image that others reference: those
    sql = ("SELECT r.path FROM referenced_files f JOIN results r USING (result_id) "
           "WHERE f.path = ?")
    users = [p for (p,) in query(db, sql, (str(lib / "skin.png"),))]
    assert obj in users and len(users) >= 3
    sampeff.io.save_mesh(grid_mesh(5, stretch=4.0), obj)  # no texture now
    write_png(lib / "skin.png", (128, 128))
    s = batch.run([lib], db=db, pool=pool)
    assert (s.n_scored, s.n_skipped) == (len(users), 7 - len(users))
    after = by_path(db)
    assert after[obj]["sha256"] != before[obj]["sha256"]
    assert after[obj]["efficiency_inf"] < before[obj]["efficiency_inf"]
    widths = dict(query(db, "SELECT r.path, t.width FROM textures t JOIN results r "
                            "USING (result_id)"))  # fmt: skip
    assert widths[obj] == 1024 and all(widths[p] == 128 for p in users if p != obj)
    # --retry-failed: the failed one
    s = batch.run([lib], db=db, pool=pool, retry_failed=True)
    assert (s.n_scored, s.n_skipped) == (1, 6)
    # other options: new rows beside the old ones
    s = batch.run([lib], db=db, pool=pool, lattice="hex")
    assert s.n_scored == 7
    assert query(db, "SELECT count(DISTINCT options_hash), count(*) FROM results") == [(2, 14)]


def test_a_reference_that_appears_or_changes_rescores_the_file(tmp_path, pool):
    """A missing texture that appears, and a bump map (named, never read to score) that
    changes: each changes what the file stands for."""
    lib = tmp_path / "lib"
    lib.mkdir()
    sampeff.io.save_mesh(grid_mesh(4, texture=str(lib / "later.png")), lib / "a.obj")
    with open(lib / "a.mtl", "a") as fh:
        fh.write("bump bump.png\n")
    write_png(lib / "bump.png", (8, 8))
    db = tmp_path / "r.sqlite"
    batch.run([lib], db=db, pool=pool)
    sql = "SELECT kind, name, status, sha256 IS NOT NULL FROM referenced_files ORDER BY kind"
    assert query(db, sql) == [("bump", "bump.png", "found", 1),
                              ("map_Kd", "later.png", "missing", 0),
                              ("mtllib", "a.mtl", "read", 1)]  # fmt: skip
    assert query(db, "SELECT width FROM textures") == [(1024,)]  # assumed
    assert batch.run([lib], db=db, pool=pool).n_scored == 0
    write_png(lib / "later.png", (64, 32))
    assert batch.run([lib], db=db, pool=pool).n_scored == 1
    assert query(db, "SELECT width, height FROM textures") == [(64, 32)]
    assert query(db, sql)[1] == ("map_Kd", "later.png", "read", 1)
    assert batch.run([lib], db=db, pool=pool).n_scored == 0
    write_png(lib / "bump.png", (16, 16))
    assert batch.run([lib], db=db, pool=pool).n_scored == 1
    assert batch.run([lib], db=db, pool=pool, force=True).n_scored == 1  # --force: every file


def test_references_outside_the_root_are_recorded_not_read(tmp_path, pool):
    lib = tmp_path / "lib"
    lib.mkdir()
    write_png(tmp_path / "outside.png", (64, 64))
    (lib / "a.mtl").write_text("newmtl m\nmap_Kd ../outside.png\n")
    (lib / "a.obj").write_text("mtllib a.mtl\nusemtl m\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                               "vt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")  # fmt: skip
    db = tmp_path / "r.sqlite"
    batch.run([lib], db=db, pool=pool)
    sql = "SELECT kind, name, status, path, sha256 FROM referenced_files ORDER BY kind"
    mtl = str(lib / "a.mtl")
    assert query(db, sql) == [("map_Kd", "../outside.png", "outside", None, None),
                              ("mtllib", "a.mtl", "read", mtl, sha(mtl))]
    (report,) = query(db, "SELECT report FROM results")
    assert "outside the asset root" in " ".join(json.loads(report[0])["notes"])
    # with the parent as root, the image is inside: its status changes, the file is rescored
    s = batch.run([lib], db=db, pool=pool, root=tmp_path)
    assert s.n_scored == 1
    assert query(db, sql)[0] == ("map_Kd", "../outside.png", "read", str(tmp_path / "outside.png"),
                                 sha(tmp_path / "outside.png"))  # fmt: skip
    assert query(db, "SELECT relpath, root, width FROM results JOIN textures USING (result_id)"
                 ) == [("lib/a.obj", str(tmp_path), 64)]  # fmt: skip
    assert batch.run([lib], db=db, pool=pool, root=tmp_path).n_scored == 0
    assert batch.run([lib], db=db, pool=pool).n_scored == 1  # back to the folder's root


def test_file_identity_lists_every_reference_with_its_state(tmp_path):
    """What a glTF's buffers and images and a PLY's TextureFile comments name, each with its
    state: hashed inside the root, else missing or outside (a URI scheme, ../, absolute);
    the digest a worker stores after loading is the one a later skip recomputes."""
    from types import SimpleNamespace

    from sampeff.batch._files import file_identity, loader_references
    from sampeff.io import load_mesh
    from sampeff.mesh import Reference

    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "m.bin").write_bytes(b"\0" * 8)
    write_png(lib / "tex a.png", (4, 4))
    write_png(tmp_path / "up.png", (4, 4))
    doc = {"asset": {"version": "2.0"},
           "buffers": [{"uri": "m.bin", "byteLength": 8}, {"uri": "data:,x", "byteLength": 1}],
           "images": [{"uri": "tex%20a.png"}, {"uri": "https://example.org/y.png"},
                      {"uri": "../up.png"}, {"uri": "gone.png"},
                      {"uri": str(tmp_path / "up.png")}]}  # fmt: skip
    path = lib / "a.gltf"
    path.write_text(json.dumps(doc))
    ident = file_identity(str(path), str(lib))
    got = {r.name: (r.kind, r.status, r.path) for r in ident["refs"]}
    assert got == {
        "m.bin": ("buffer 0", "found", str(lib / "m.bin")),
        "tex%20a.png": ("image 0", "found", str(lib / "tex a.png")),
        "https://example.org/y.png": ("image 1", "outside", None),
        "../up.png": ("image 2", "outside", None),
        "gone.png": ("image 3", "missing", None),
        str(tmp_path / "up.png"): ("image 4", "outside", None),
    }  # fmt: skip
    hashes = {r.name: r.sha256 for r in ident["refs"]}
    assert hashes["m.bin"] == hashlib.sha256(b"\0" * 8).hexdigest()
    assert ident["sha256"] == sha(path) and ident["size"] == os.path.getsize(path)
    # the digest follows content and state, not times; and the root
    os.utime(lib / "m.bin", (1e9, 1e9))
    assert file_identity(str(path), str(lib))["refs_sha256"] == ident["refs_sha256"]
    write_png(lib / "gone.png", (4, 4))
    assert file_identity(str(path), str(lib))["refs_sha256"] != ident["refs_sha256"]
    os.remove(lib / "gone.png")
    assert file_identity(str(path), str(tmp_path))["refs_sha256"] != ident["refs_sha256"]
    (lib / "m.bin").write_bytes(b"\1" * 8)
    assert file_identity(str(path), str(lib))["refs_sha256"] != ident["refs_sha256"]
    ply = lib / "b.ply"
    ply.write_bytes(b"ply\nformat ascii 1.0\ncomment TextureFile tex a.png\nelement vertex 0\n"
                    b"end_header\n")  # fmt: skip
    (ref,) = file_identity(str(ply), str(lib))["refs"]
    assert (ref.kind, ref.status, ref.path) == ("TextureFile", "found", str(lib / "tex a.png"))
    # after loading: the loader's statuses, and the same digest as the listing's
    sampeff.io.save_mesh(grid_mesh(2, texture=str(lib / "tex a.png")), lib / "c.obj")
    ident = file_identity(str(lib / "c.obj"), str(lib))
    mesh = load_mesh(lib / "c.obj", root=lib)
    refs, digest = loader_references(ident, mesh)
    assert [(r.kind, r.status) for r in refs] == [("mtllib", "read"), ("map_Kd", "read")]
    assert [r.sha256 for r in refs] == [sha(lib / "c.mtl"), sha(lib / "tex a.png")]
    assert digest == ident["refs_sha256"]
    # a file the loader read that the listing missed: a digest no later listing matches
    extra = Reference("map_Kd", "x.png", str(lib / "c.mtl"), "read", str(lib / "tex a.png"))
    odd = SimpleNamespace(source=mesh.source, references=(extra,))
    refs, digest = loader_references({"refs": []}, odd)
    assert [(r.name, r.status, r.sha256) for r in refs] == [
        ("x.png", "read", sha(lib / "tex a.png"))]
    assert digest != file_identity(str(lib / "c.obj"), str(lib))["refs_sha256"]


def test_names_that_are_not_utf8_or_hold_controls(tmp_path, pool, capsys):
    """A name that is not UTF-8 is TEXT with \\xNN plus its exact bytes in <column>_bytes,
    found again on a rerun; one that looks the same written out (a real backslash) is another
    file; messages and tables escape what would break a line."""
    lib = tmp_path / "lib"
    lib.mkdir()
    folder = os.fsencode(lib)
    mesh = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3\n"
    raw = folder + b"/bad\xffname.obj"
    with open(raw, "wb") as fh:
        fh.write(b"mtllib bad\xffname.mtl\n" + mesh)
    with open(folder + b"/bad\xffname.mtl", "wb") as fh:
        fh.write(b"newmtl m\nmap_Kd tex\xfe.png\n")
    write_png(folder + b"/tex\xfe.png", (32, 16))
    (lib / "bad\\xffname.obj").write_bytes(mesh)  # the same text, another file
    (lib / "line\nbreak.obj").write_bytes(mesh)
    db = tmp_path / "r.sqlite"
    s = batch.run([lib], db=db, pool=pool)
    assert s.statuses == {"ok": 3}
    got = query(db, "SELECT relpath, relpath_bytes, path_bytes, root_bytes FROM results "
                    "ORDER BY relpath, relpath_bytes")  # fmt: skip
    assert got == [("bad\\xffname.obj", None, None, None),
                   ("bad\\xffname.obj", b"bad\xffname.obj", raw, None),
                   ("line\nbreak.obj", None, None, None)]  # fmt: skip
    refs = query(db, "SELECT kind, name, name_bytes, referrer_bytes, status, path_bytes, sha256 "
                     "FROM referenced_files ORDER BY kind")  # fmt: skip
    mtl, tex = folder + b"/bad\xffname.mtl", folder + b"/tex\xfe.png"
    assert refs == [("map_Kd", "tex\\xfe.png", b"tex\xfe.png", mtl, "read", tex, sha(tex)),
                    ("mtllib", "bad\\xffname.mtl", b"bad\xffname.mtl", raw, "read", mtl,
                     sha(mtl))]  # fmt: skip
    assert query(db, "SELECT image_bytes, width FROM textures WHERE image_bytes IS NOT NULL"
                 ) == [(tex, 32)]  # fmt: skip
    again = batch.run([lib], db=db, pool=pool)  # each found again by its exact name
    assert (again.n_skipped, again.n_scored) == (3, 0)
    exact = os.fsdecode(raw)
    assert exact in {r["path"] for r in batch.summary(db).worst}
    # JSON: the exact name and its bytes in hex; text: one line each, escaped
    assert main(["db", "summary", str(db), "--json"]) == EXIT_OK
    worst = json.loads(capsys.readouterr().out)["results"][0]["worst"]
    assert [w.get("path_bytes") for w in worst if w["path"] == exact] == [raw.hex()]
    assert main(["db", "summary", str(db)]) == EXIT_OK
    out = capsys.readouterr().out
    assert "bad\\xffname.obj" in out and "line\\nbreak.obj" in out and "line\nbreak" not in out
    buf = io.BytesIO()
    batch.export(db, buf, format="csv")
    assert raw.hex() in buf.getvalue().decode()
    assert batch.diff(db, db, key="relpath").n_compared == 3
    page = batch.page(db, worst=0)
    assert "line\\\\nbreak.obj" in page and "\udcff" not in page  # escaped in the JSON rows


def test_options_are_checked_before_any_work(tmp_path, pool):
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
    with pytest.raises(InvalidOptionError, match="jobs: the pool has 2 workers, got 3"):
        batch.run([tmp_path], db=db, jobs=3, pool=pool)
    with pytest.raises(InvalidOptionError, match="a local pool and a Dask scheduler"):
        batch.run([tmp_path], db=db, scheduler="dask", pool=pool)
    assert not db.exists()
    assert batch.options_hash({}) == batch.options_hash({"lattice": "rect", "uv_set": 0})
    assert batch.options_hash({}) != batch.options_hash({"lattice": "hex"})


# --------------------------------------------------------------------------- faults


def test_a_crashing_worker_is_recorded_and_the_batch_goes_on(tmp_path, pool):
    lib = tmp_path / "lib"
    make_library(lib, n=5, bad=False, extra_names=["crash_a", "crash_b"])
    db = tmp_path / "r.sqlite"
    s = batch.run([lib], db=db, pool=pool)
    assert s.statuses == {"ok": 5, "crashed": 2}
    got = by_path(db)
    for path, row in got.items():
        if "crash" in os.path.basename(path):
            assert (row["status"], row["error_code"]) == ("crashed", "crashed")
            assert "crashed its worker (SIGABRT, exit signal 6)" in row["message"]
            assert row["sha256"] == sha(path)
        else:
            assert row["status"] == "ok" and row["M_inf"] > 0
    # unchanged: skipped, and reported as an earlier failure
    again = batch.run([lib], db=db, pool=pool)
    assert again.n_skipped == 7 and sum(f["earlier"] for f in again.failures) == 2


def test_a_timeout_kills_the_worker_and_the_batch_goes_on(tmp_path, pool):
    lib = tmp_path / "lib"
    make_library(lib, n=3, bad=False, extra_names=["hang"])
    db = tmp_path / "r.sqlite"
    s = batch.run([lib], db=db, pool=pool, timeout=1)
    assert s.statuses == {"ok": 3, "timeout": 1}
    row = next(r for r in rows(db) if "hang" in os.path.basename(r["path"]))
    assert (row["status"], row["error_code"]) == ("timeout", "timeout")
    assert row["message"].endswith("timed out after 1 s (killed)")


def test_memory_budget(tmp_path, pool):
    lib = tmp_path / "lib"
    make_library(lib, n=2, bad=False, extra_names=["hog", "oom"])
    db = tmp_path / "r.sqlite"
    s = batch.run([lib], db=db, pool=pool, max_memory=512 << 20)
    assert s.statuses == {"ok": 2, "memory": 2}
    row = next(r for r in rows(db) if "hog" in os.path.basename(r["path"]))
    assert row["message"].endswith("out of memory (--max-memory 512 MiB)")


def _wait_rows(db, proc, n):
    """Wait until ``db`` holds ``n`` results while ``proc`` runs (a hang guard, no timing)."""
    deadline = time.monotonic() + HANG
    done = 0
    while done < n and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
        if db.exists():
            try:
                done = query(f"file:{db}?mode=ro", "SELECT count(*) FROM results")[0][0]
            except sqlite3.OperationalError:  # the schema is being created
                pass
    assert proc.poll() is None, proc.stderr.read()
    return done


def test_interrupts_and_kills_lose_only_the_files_in_flight(tmp_path, pool):
    """SIGTERM and Ctrl-C under --json: one document, exit 130, the run marked interrupted;
    a SIGKILL: the workers die with it.  Each time the database stays whole and the next
    batch goes on from what was committed."""
    lib = tmp_path / "lib"
    paths = make_library(lib, n=2, bad=False, extra_names=[f"slow{k}" for k in range(10)])
    db = tmp_path / "r.sqlite"
    env = {**os.environ, **HOOK_ENV, "SAMPEFF_TEST_SLOW": "0.25"}
    cmd = [sys.executable, "-m", "sampeff", "batch", str(lib), "--db", str(db), "-j", "1"]
    committed = 0
    for sig in (signal.SIGTERM, signal.SIGINT):
        proc = subprocess.Popen(cmd + ["--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, env=env)  # fmt: skip
        _wait_rows(db, proc, committed + 2)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=HANG)
        assert proc.returncode == EXIT_INTERRUPTED == 130, err
        doc = json.loads(out)  # exactly one document
        assert doc["status"] == "error" and doc["errors"][-1]["code"] == "interrupted"
        (done,) = doc["results"]
        assert done["interrupted"] is True and done["n_skipped"] == committed
        assert doc["errors"][-1]["message"] == (
            f"interrupted by {sig.name}; {done['n_scored']} scored and {committed} skipped of "
            f"{len(paths)} files, committed to {db}")
        assert f"sampeff: interrupted ({sig.name})" in err
        now = len(rows(db))
        assert now == committed + done["n_scored"] >= committed + 2
        assert query(db, "PRAGMA integrity_check") == [("ok",)]
        assert query(db, "SELECT status, n_scored FROM runs ORDER BY run_id DESC LIMIT 1") == [
            ("interrupted", done["n_scored"])]
        assert not Path(f"{db}.lock").exists()
        committed = now
    proc = subprocess.Popen(cmd + ["-q"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env=env)  # fmt: skip
    _wait_rows(db, proc, committed + 2)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=HANG)
    survived = rows(db)
    assert committed + 2 <= len(survived) < len(paths)
    assert all(r["status"] == "ok" and json.loads(r["report"])["n_faces"] == r["n_faces"]
               for r in survived)  # fmt: skip
    assert query(db, "SELECT status FROM runs ORDER BY run_id")[-1] == ("running",)
    workers = [int(w.split(":")[1]) for (w,) in query(db, "SELECT DISTINCT worker FROM results "
                                                          "WHERE run_id = 3")]  # fmt: skip
    deadline = time.monotonic() + HANG
    while any(running(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert workers and not any(running(pid) for pid in workers)  # died with the coordinator
    s = batch.run([lib], db=db, pool=pool)
    assert (s.n_skipped, s.n_scored) == (len(survived), len(paths) - len(survived))
    assert sorted(by_path(db)) == paths
    assert query(db, "SELECT status FROM runs ORDER BY run_id") == [
        ("interrupted",), ("interrupted",), ("interrupted",), ("done",)]
    assert query(db, "PRAGMA integrity_check") == [("ok",)]


# --------------------------------------------------------------------------- one writer


def test_one_writer_at_a_time_others_refuse_clearly_or_wait(tmp_path, pool):
    lib = tmp_path / "lib"
    make_library(lib, n=2, bad=False)
    db = tmp_path / "r.sqlite"
    holder = ResultsWriter(db)
    # another process: one line naming the holder, exit 3, no work
    cmd = [sys.executable, "-m", "sampeff", "batch", str(lib), "--db", str(db), "-j", "1", "-q"]
    second = subprocess.run(cmd, capture_output=True, text=True, timeout=HANG, check=False)
    assert second.returncode == EXIT_INPUT
    assert f"another batch is writing this database (pid {os.getpid()} on " in second.stderr
    assert second.stderr.count("\n") == 1
    with pytest.raises(DatabaseBusyError, match=rf"another batch is writing this database "
                       rf"\(pid {os.getpid()} on .*, since "):  # fmt: skip
        batch.run([lib], db=db, pool=pool)
    done = []
    waiting = threading.Thread(target=lambda: done.append(batch.run([lib], db=db, pool=pool,
                                                                    wait=HANG)))  # fmt: skip
    waiting.start()
    time.sleep(0.5)
    assert not done  # still waiting for the lock, which it cannot have yet
    holder.close()
    waiting.join(HANG)
    assert done[0].statuses == {"ok": 2}
    assert not Path(f"{db}.lock").exists()
    assert query(db, "PRAGMA integrity_check") == [("ok",)]


def test_not_a_results_database(tmp_path, pool):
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
    assert batch.run([tmp_path / "none.obj"], db=newer, pool=pool).statuses == {"error": 1}
    con = sqlite3.connect(newer)
    con.execute("PRAGMA user_version = 99")
    con.close()
    with pytest.raises(DatabaseError, match="schema 99 was made by a newer sampeff"):
        batch.summary(newer)


# --------------------------------------------------------------------------- Dask


def test_dask_local_cluster_gives_the_rows_of_the_local_pool(tmp_path, pool, monkeypatch):
    """Two Dask worker processes on 127.0.0.1 (the module's one LocalCluster): the same rows,
    scores bit-identical, as two local workers; a crashing file is isolated there too."""
    for name, value in HOOK_ENV.items():  # the cluster's processes inherit the hook
        monkeypatch.setenv(name, value)
    lib = tmp_path / "lib"
    make_library(lib, n=5, extra_names=["crash_me"])
    local, dask = tmp_path / "local.sqlite", tmp_path / "dask.sqlite"
    a = batch.run([lib], db=local, pool=pool)
    b = batch.run([lib], db=dask, jobs=2, scheduler="dask")
    assert a.statuses == b.statuses == {"ok": 5, "error": 1, "crashed": 1}
    assert b.scheduler == "dask"
    ra, rb = rows(local), rows(dask)
    assert len(ra) == 7 and ra == rb
    assert query(dask, "SELECT scheduler, status FROM runs") == [("dask", "done")]


def test_without_dask_scheduler_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(InvalidOptionError, match=r"pip install 'sampeff\[dask\]'"):
        batch.run([tmp_path], db=tmp_path / "r.sqlite", scheduler="dask")


# --------------------------------------------------------------------------- reading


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


def test_diff_flags_files_that_got_worse_or_fail(scored, tmp_path, capsys, pool):
    source = scored[0]
    lib = tmp_path / "lib"
    shutil.copytree(source, lib)
    paths = sorted(str(p) for p in lib.rglob("*") if p.suffix in (".obj", ".glb", ".ply"))
    old, db = tmp_path / "old.sqlite", tmp_path / "new.sqlite"
    batch.run([lib], db=old, pool=pool)
    shutil.copy(old, db)
    d = batch.diff(old, db, score="efficiency_2", threshold=0.05)
    assert not d.regressed and d.n_compared == 9 and d.n_within_threshold == 9
    # one layout stretched further, one file broken, one improved
    objs = [p for p in paths if p.endswith(".obj") and "broken" not in p]
    worse, broken, better = objs[0], objs[1], objs[2]
    sampeff.io.save_mesh(grid_mesh(6, stretch=6.0), worse)
    Path(broken).write_text("v 0 0 0\n")
    sampeff.io.save_mesh(grid_mesh(6, stretch=1.0, shear=0.0, bump=0.0), better)
    batch.run([lib], db=db, pool=pool)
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
