"""The results database: SQLite (stdlib ``sqlite3``), versioned, WAL, one writer at a time.

Tables (the README's "Scoring a library" lists every column):

- ``results``: one row per scored (file, options), unique on the path and ``options_hash``:
  the file's size, mtime and SHA-256, the digest of the files it references, the
  options, the sampeff version, the status, the headline scores as columns, and
  the full JSON document of the report;
- ``textures``: one row per texture domain of a result;
- ``referenced_files``: one row per file a result's mesh references (MTL, image,
  buffer) with its status and SHA-256;
- ``runs``: one row per batch; ``meta``: the schema version and who made the file.

Every column that holds a file name is TEXT, always valid UTF-8: a name that is
not UTF-8 (bytes that :func:`os.fsdecode` keeps as surrogate escapes) has each
undecodable byte written ``\\xNN``, as sampeff's messages write it, and its
exact bytes in the column ``<name>_bytes`` beside it (a BLOB, NULL for every
UTF-8 name): :func:`name_text`, :func:`name_bytes`, :func:`exact_name`.  The JSON
documents write the same names as ``<key>_bytes`` hex.

The layout's version is ``PRAGMA user_version`` (and ``meta.schema_version``); the
file is marked as sampeff's by ``PRAGMA application_id``.  Each result is committed
as it arrives (WAL, ``synchronous=FULL``), with its textures and references in the
same transaction, so a crash or a kill loses at most the files in flight.  One
batch writes a database at a time: it holds an exclusive lock (``flock`` on
``<db>.lock`` beside it) for its whole run; another batch waits up to ``wait``
seconds, then refuses with the holder's process id and start time.  Readers
(``db summary``, ``export``, ``diff``, ``pandas.read_sql``) never wait for it.
"""

from __future__ import annotations

import datetime
import json
import os
import socket
import sqlite3
import time
import urllib.parse

from ..errors import SampeffError

__all__ = [
    "DB_SCHEMA_VERSION",
    "REFERENCE_COLUMNS",
    "RESULT_COLUMNS",
    "RUN_COLUMNS",
    "STATUSES",
    "TEXTURE_COLUMNS",
    "DatabaseBusyError",
    "DatabaseError",
    "ResultsWriter",
    "connect_readonly",
    "exact_name",
    "name_bytes",
    "name_text",
]

#: version of the database layout (``PRAGMA user_version``); bumped on any change of it
DB_SCHEMA_VERSION = 1
#: ``PRAGMA application_id`` of a sampeff results database ("spef")
APPLICATION_ID = 0x73706566
#: what can happen to a file: scored, refused (bad input), killed at the timeout, crashed
#: its worker, ran out of its memory budget
STATUSES = ("ok", "error", "timeout", "crashed", "memory")

#: what became of a file a mesh references (:class:`sampeff.mesh.Reference`'s statuses)
REFERENCE_STATUSES = ("read", "found", "missing", "outside", "unreadable")
_BYTES = "exact bytes of `{}` when the name is not UTF-8; NULL otherwise"

#: the Scores fields stored as columns: the DESIGN §2 names and their context
#: (fixed here, not taken from SCORE_NAMES: a new score is a new layout, DB_SCHEMA_VERSION + 1)
_SCORE_FIELDS = (
    "M_inf", "M_2", "M_inf_bound", "M_2_bound", "M_p99", "M_bilinear", "efficiency_inf",
    "efficiency_2", "min_isotropy", "density_min", "density_p01", "density_mean",
    "utilization", "sander_L2", "sander_Linf", "surface_area", "M_2_top_share", "n_scored",
)  # fmt: skip
_DEFECT_FIELDS = ("n_charts", "n_mirrored_charts", "n_foldovers", "n_degenerate_uv",
                  "n_degenerate_3d", "n_uv_outside_unit")  # fmt: skip


def _score_type(name):
    return "INTEGER" if name == "n_scored" else "REAL"


#: columns of ``results``: (name, SQL type, meaning)
RESULT_COLUMNS = (
    ("result_id", "INTEGER PRIMARY KEY", "row id"),
    ("path", "TEXT NOT NULL", "absolute path of the mesh file (symlinks kept)"),
    ("path_bytes", "BLOB", _BYTES.format("path")),
    ("relpath", "TEXT NOT NULL", "the path relative to `root`"),
    ("relpath_bytes", "BLOB", _BYTES.format("relpath")),
    ("root", "TEXT NOT NULL", "asset root: the folder named on the command line, or --root"),
    ("root_bytes", "BLOB", _BYTES.format("root")),
    ("size", "INTEGER", "bytes of the file"),
    ("mtime", "REAL", "modification time, seconds since 1970-01-01 UTC"),
    ("sha256", "TEXT", "SHA-256 of the file (hex)"),
    ("refs_sha256", "TEXT",
     "SHA-256 over the paths, statuses and hashes of the files it references"),
    ("options_hash", "TEXT NOT NULL", "16 hex digits identifying `options`"),
    ("options", "TEXT NOT NULL",
     "scoring options, JSON: texture_size, uv_set, domain, lattice, strict"),
    ("sampeff_version", "TEXT NOT NULL", "version that scored it"),
    ("schema_version", "INTEGER NOT NULL", "version of the JSON document in `report`"),
    ("status", f"TEXT NOT NULL CHECK (status IN {STATUSES!r})",
     "ok, error (bad input), timeout, crashed (its worker), memory (budget)"),
    ("error_code", "TEXT",
     "stable code of the failure (score --json's codes, or timeout, crashed, memory)"),
    ("message", "TEXT", "one line naming the file and what went wrong"),
    ("n_faces", "INTEGER", "triangles scored"),
    ("n_textures", "INTEGER", "texture domains (rows in `textures`)"),
    *((name, _score_type(name), "scene score, as in score --json") for name in _SCORE_FIELDS),
    *((name, "INTEGER", "count, as in score --json") for name in _DEFECT_FIELDS),
    ("seconds", "REAL", "time the worker spent on the file (hash, load, score)"),
    ("timings", "TEXT", "seconds per stage, JSON"),
    ("scored_at", "TEXT NOT NULL", "when the row was written (ISO 8601, UTC)"),
    ("run_id", "INTEGER REFERENCES runs(run_id)", "the batch that wrote it"),
    ("worker", "TEXT", "host:pid of the worker process"),
    ("report", "TEXT",
     "the full JSON document of the report (score --json's, without timings); NULL unless ok"),
)  # fmt: skip

#: columns of ``textures``: (name, SQL type, meaning)
TEXTURE_COLUMNS = (
    ("result_id", "INTEGER NOT NULL REFERENCES results(result_id) ON DELETE CASCADE", ""),
    ("texture", "INTEGER NOT NULL", "index in the report's textures"),
    ("name", "TEXT", "texture (material) name, with [tile] for a UDIM tile"),
    ("image", "TEXT", "image path, if any"),
    ("image_bytes", "BLOB", _BYTES.format("image")),
    ("width", "INTEGER", "texels"),
    ("height", "INTEGER", "texels"),
    ("size_source", "TEXT", "image, option or assumed"),
    ("tile", "INTEGER", "UDIM tile number, or NULL"),
    *((name, _score_type(name), "score of the domain") for name in _SCORE_FIELDS),
    ("n_charts", "INTEGER", ""),
    ("n_foldovers", "INTEGER", ""),
    ("overlap", "REAL", "share of covered pixels covered twice or more"),
)

#: columns of ``referenced_files``: (name, SQL type, meaning)
REFERENCE_COLUMNS = (
    ("result_id", "INTEGER NOT NULL REFERENCES results(result_id) ON DELETE CASCADE", ""),
    ("kind", "TEXT NOT NULL",
     ("the statement or field holding it: mtllib, map_Kd (any map_*), buffer N, image N, "
      "TextureFile")),
    ("name", "TEXT NOT NULL", "the reference as the file writes it"),
    ("name_bytes", "BLOB", _BYTES.format("name")),
    ("referrer", "TEXT NOT NULL", "the file holding it: the mesh file, or its MTL"),
    ("referrer_bytes", "BLOB", _BYTES.format("referrer")),
    ("status", f"TEXT NOT NULL CHECK (status IN {REFERENCE_STATUSES!r})",
     ("read (by the loader), found (inside the root, not needed to score), missing, outside "
      "the asset root (never opened), unreadable")),
    ("path", "TEXT", "the file, absolute with symlinks resolved, when inside the root"),
    ("path_bytes", "BLOB", _BYTES.format("path")),
    ("size", "INTEGER", "bytes, when read"),
    ("sha256", "TEXT", "SHA-256, when read"),
)

#: columns of ``runs``: (name, SQL type, meaning)
RUN_COLUMNS = (
    ("run_id", "INTEGER PRIMARY KEY", ""),
    ("started_at", "TEXT NOT NULL", "ISO 8601, UTC"),
    ("finished_at", "TEXT", "ISO 8601, UTC; NULL while running or if it was killed"),
    ("status", "TEXT NOT NULL", "running, done, interrupted (Ctrl-C, or found unfinished)"),
    ("sampeff_version", "TEXT NOT NULL", ""),
    ("options_hash", "TEXT NOT NULL", ""),
    ("options", "TEXT NOT NULL", "JSON"),
    ("scheduler", "TEXT NOT NULL", "local, or the Dask scheduler's address"),
    ("jobs", "INTEGER", "worker processes (local)"),
    ("host", "TEXT", "host of the writing process"),
    ("pid", "INTEGER", "its process id"),
    ("n_files", "INTEGER", "files of the batch"),
    ("n_scored", "INTEGER", "files scored in this run"),
    ("n_skipped", "INTEGER", "files unchanged since their row"),
    ("n_failed", "INTEGER", "files scored in this run whose status is not ok"),
    ("seconds", "REAL", "wall time"),
)

_CREATE = (
    "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)",
    "CREATE TABLE runs (" + ", ".join(f'"{n}" {t}' for n, t, _ in RUN_COLUMNS) + ")",
    "CREATE TABLE results (" + ", ".join(f'"{n}" {t}' for n, t, _ in RESULT_COLUMNS)
    + ")",
    # one row per file and option set; a name that is not UTF-8 by its exact bytes
    "CREATE UNIQUE INDEX results_file ON results (path, ifnull(path_bytes, x''), options_hash)",
    "CREATE INDEX results_status ON results (status)",
    "CREATE INDEX results_sha256 ON results (sha256)",
    "CREATE TABLE textures (" + ", ".join(f'"{n}" {t}' for n, t, _ in TEXTURE_COLUMNS)
    + ", PRIMARY KEY (result_id, texture))",
    "CREATE TABLE referenced_files ("
    + ", ".join(f'"{n}" {t}' for n, t, _ in REFERENCE_COLUMNS)
    + ")",
    "CREATE INDEX referenced_files_result ON referenced_files (result_id)",
)  # fmt: skip


class DatabaseError(SampeffError):
    """A file that is not a sampeff results database, or one of an unknown layout."""

    code = "bad_database"


class DatabaseBusyError(DatabaseError):
    """Another batch is writing the database."""

    code = "database_busy"


def name_bytes(name) -> bytes | None:
    """The exact bytes of a file name that is not UTF-8 (None for a UTF-8 name, or None).

    Examples
    --------
    >>> name_bytes("caf\\u00e9.obj"), name_bytes("bad\\udcffname.obj")
    (None, b'bad\\xffname.obj')
    """
    if name is None:
        return None
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        try:
            return os.fsencode(name)
        except UnicodeEncodeError:  # a lone surrogate that stands for no byte
            return name.encode("utf-8", "surrogatepass")
    return None


def name_text(name) -> str | None:
    """A file name as the database's TEXT holds it: valid UTF-8, each byte that is not UTF-8
    written ``\\xNN``.

    Examples
    --------
    >>> name_text("bad\\udcffname.obj")
    'bad\\\\xffname.obj'
    """
    raw = name_bytes(name)
    return name if raw is None else raw.decode("utf-8", "backslashreplace")


def exact_name(text, raw) -> str | None:
    """The name a ``(TEXT, BLOB)`` column pair stands for, as :func:`os.fsdecode` gives it.

    Examples
    --------
    >>> exact_name("bad\\\\xffname.obj", b"bad\\xffname.obj") == "bad\\udcffname.obj"
    True
    """
    return text if raw is None else os.fsdecode(bytes(raw))


def _names(**names) -> dict:
    """``{key: text, key_bytes: bytes}`` of file names, for the columns that hold them."""
    out = {}
    for key, value in names.items():
        out[key], out[f"{key}_bytes"] = name_text(value), name_bytes(value)
    return out


def now() -> str:
    """The current time, ISO 8601 in UTC, to the millisecond."""
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="milliseconds")


def _check_layout(con, path):
    """Raise unless ``con`` is a sampeff results database this version can read; True when
    it is empty (a new file)."""
    try:
        app = con.execute("PRAGMA application_id").fetchone()[0]
        version = con.execute("PRAGMA user_version").fetchone()[0]
        tables = [r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")]
    except sqlite3.DatabaseError as err:
        raise DatabaseError(f"{path}: not an SQLite database ({err})") from None
    if not tables and app == 0:
        return True
    if app != APPLICATION_ID or "results" not in tables:
        raise DatabaseError(
            f"{path}: not a sampeff results database (an SQLite file with tables "
            f"{', '.join(sorted(tables)) or 'none'})"
        )
    if version > DB_SCHEMA_VERSION:
        raise DatabaseError(
            f"{path}: database schema {version} was made by a newer sampeff; this one reads "
            f"schema {DB_SCHEMA_VERSION} (upgrade sampeff)"
        )
    if version < DB_SCHEMA_VERSION:  # pragma: no cover - no older layout exists yet
        raise DatabaseError(f"{path}: database schema {version}: no migration to "
                            f"{DB_SCHEMA_VERSION}; score into a new database")  # fmt: skip
    return False


def connect_readonly(path) -> sqlite3.Connection:
    """A read-only connection to a results database (checked), rows as ``sqlite3.Row``.

    Raises
    ------
    FileNotFoundError
        No such file.
    DatabaseError
        Not a sampeff results database, or a newer layout.
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(2, "No such file or directory", path)
    if os.path.isdir(path):
        raise DatabaseError(f"{path}: is a directory, expected a results database")
    uri = "file:" + urllib.parse.quote(os.fsencode(os.path.abspath(path))) + "?mode=ro"
    try:
        con = sqlite3.connect(uri, uri=True, timeout=30)
    except sqlite3.Error as err:
        raise DatabaseError(f"{path}: cannot open ({err})") from None
    if _check_layout(con, path):
        con.close()
        raise DatabaseError(f"{path}: not a sampeff results database (an empty SQLite file)")
    con.row_factory = sqlite3.Row
    return con


class _WriterLock:
    """An exclusive ``flock`` on ``<db>.lock``, held by the one process writing ``db``."""

    def __init__(self, db_path: str, wait: float):
        import fcntl

        self.path = db_path + ".lock"
        deadline = time.monotonic() + max(0.0, wait)
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _holder(fd)
                os.close(fd)
                if time.monotonic() >= deadline:
                    waited = f" (waited {wait:g} s)" if wait > 0 else ""
                    raise DatabaseBusyError(
                        f"{db_path}: another batch is writing this database ({holder}){waited}; "
                        "wait for it to finish (--wait SECONDS), or use another --db"
                    ) from None
                time.sleep(0.2)
                continue
            try:  # the holder before may have removed the file: lock the one at the path
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if not same:
                os.close(fd)
                continue
            self.fd = fd
            os.ftruncate(fd, 0)
            info = f"pid {os.getpid()} on {socket.gethostname()}, since {now()}"
            os.write(fd, info.encode())
            return

    def release(self):
        try:
            os.unlink(self.path)  # while still held: a waiting batch re-checks the inode
        except OSError:
            pass
        os.close(self.fd)


def _holder(fd) -> str:
    try:
        text = os.pread(fd, 200, 0).decode("utf-8", "replace").strip()
    except OSError:
        text = ""
    return text or "a process holds its lock"


class ResultsWriter:
    """The one connection that writes a results database during a batch.

    Parameters
    ----------
    path : str or os.PathLike
        Created (with its folder's permission) when missing.
    wait : float
        Seconds to wait for another batch writing it (0: refuse at once).

    Raises
    ------
    DatabaseBusyError
        Another batch holds the database past ``wait``.
    DatabaseError
        Not a sampeff results database, or a layout this version does not read.
    """

    def __init__(self, path, *, wait: float = 0.0):
        self.path = os.fspath(path)
        folder = os.path.dirname(os.path.abspath(self.path))
        if not os.path.isdir(folder):
            raise FileNotFoundError(2, "No such file or directory (its folder)", self.path)
        if os.path.isdir(self.path):
            raise DatabaseError(f"{self.path}: is a directory, expected a results database")
        self.lock = _WriterLock(self.path, wait)
        try:
            self.con = sqlite3.connect(self.path, timeout=60, isolation_level=None)
            try:
                self._open()
            except BaseException:
                self.con.close()
                raise
        except sqlite3.Error as err:
            self.lock.release()
            raise DatabaseError(f"{self.path}: cannot write ({err})") from None
        except BaseException:
            self.lock.release()
            raise

    def _open(self):
        con = self.con
        empty = _check_layout(con, self.path)
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=FULL")  # each result on disk when committed
        con.execute("PRAGMA foreign_keys=ON")
        if empty:
            from .. import __version__

            con.execute("BEGIN IMMEDIATE")
            for statement in _CREATE:
                con.execute(statement)
            con.executemany("INSERT INTO meta VALUES (?, ?)", [
                ("schema_version", str(DB_SCHEMA_VERSION)), ("created_at", now()),
                ("created_by", f"sampeff {__version__}"),
            ])  # fmt: skip
            con.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            con.execute(f"PRAGMA user_version = {DB_SCHEMA_VERSION}")
            con.execute("COMMIT")
        # runs left "running" were killed: this process holds the lock now
        con.execute("UPDATE runs SET status = 'interrupted' WHERE status = 'running'")

    # ---------------------------------------------------------------------- runs

    def begin_run(self, *, options_hash, options, scheduler, jobs, n_files) -> int:
        from .. import __version__

        cur = self.con.execute(
            "INSERT INTO runs (started_at, status, sampeff_version, options_hash, options, "
            "scheduler, jobs, host, pid, n_files) VALUES (?, 'running', ?, ?, ?, ?, ?, ?, ?, ?)",
            (now(), __version__, options_hash, json.dumps(options), name_text(scheduler), jobs,
             socket.gethostname(), os.getpid(), n_files),
        )  # fmt: skip
        return cur.lastrowid

    def finish_run(self, run_id, *, status, n_scored, n_skipped, n_failed, seconds):
        self.con.execute(
            "UPDATE runs SET finished_at = ?, status = ?, n_scored = ?, n_skipped = ?, "
            "n_failed = ?, seconds = ? WHERE run_id = ?",
            (now() if status == "done" else None, status, n_scored, n_skipped, n_failed,
             seconds, run_id),
        )  # fmt: skip

    # ---------------------------------------------------------------------- results

    def existing(self, path, options_hash):
        """The row of ``path`` under these options (what a skip compares), or None."""
        row = self.con.execute(
            "SELECT result_id, sha256, refs_sha256, sampeff_version, schema_version, status, "
            "root, root_bytes FROM results "
            "WHERE path = ? AND path_bytes IS ? AND options_hash = ?",
            (name_text(path), name_bytes(path), options_hash),
        ).fetchone()
        if row is None:
            return None
        keys = ("result_id", "sha256", "refs_sha256", "sampeff_version", "schema_version",
                "status")  # fmt: skip
        out = dict(zip(keys, row[:6], strict=True))
        out["root"] = exact_name(row[6], row[7])
        return out

    def failure(self, result_id) -> dict:
        """``{path, status, code, message}`` of a row (a failure an earlier batch recorded)."""
        text, raw, status, code, message = self.con.execute(
            "SELECT path, path_bytes, status, error_code, message FROM results "
            "WHERE result_id = ?", (result_id,),
        ).fetchone()  # fmt: skip
        return {"path": exact_name(text, raw), "status": status, "code": code,
                "message": message}  # fmt: skip

    def write(self, result, *, run_id, options_hash, options_json, relpath, root) -> int:
        """Replace the row of ``result["path"]`` under these options (with its textures and
        references), in one committed transaction; the new row id."""
        from .. import __version__
        from ..errors import printable
        from ..report import SCHEMA_VERSION

        scores = result.get("scores") or {}
        defects = result.get("defects") or {}
        message = result.get("message")
        values = {
            **_names(path=result["path"], relpath=relpath, root=root),
            "size": result.get("size"), "mtime": result.get("mtime"),
            "sha256": result.get("sha256"), "refs_sha256": result.get("refs_sha256"),
            "options_hash": options_hash, "options": options_json,
            "sampeff_version": __version__,
            "schema_version": result.get("schema_version", SCHEMA_VERSION),
            "status": result["status"], "error_code": result.get("error_code"),
            "message": None if message is None else printable(message),
            "n_faces": result.get("n_faces"), "n_textures": result.get("n_textures"),
            **{k: scores.get(k) for k in _SCORE_FIELDS},
            **{k: defects.get(k) for k in _DEFECT_FIELDS},
            "seconds": result.get("seconds"), "timings": result.get("timings"),
            "scored_at": now(), "run_id": run_id, "worker": name_text(result.get("worker")),
            "report": result.get("report"),
        }  # fmt: skip
        names = list(values)
        textures = [{**t, **_names(image=t.get("image"))} for t in result.get("textures") or ()]
        tex_names = [n for n, _, _ in TEXTURE_COLUMNS[2:]]
        ref_names = [n for n, _, _ in REFERENCE_COLUMNS[1:]]
        refs = [{**r._asdict(), **_names(name=r.name, referrer=r.referrer, path=r.path)}
                for r in result.get("refs") or ()]  # fmt: skip
        con = self.con
        con.execute("BEGIN IMMEDIATE")
        try:
            con.execute("DELETE FROM results WHERE path = ? AND path_bytes IS ? "
                        "AND options_hash = ?",
                        (values["path"], values["path_bytes"], options_hash))  # fmt: skip
            cur = con.execute(
                f"INSERT INTO results ({', '.join(f'{chr(34)}{n}{chr(34)}' for n in names)}) "
                f"VALUES ({', '.join('?' * len(names))})",
                [values[n] for n in names],
            )
            rid = cur.lastrowid
            con.executemany(
                f"INSERT INTO textures (result_id, texture, {', '.join(tex_names)}) "
                f"VALUES ({', '.join('?' * (len(tex_names) + 2))})",
                [(rid, i, *(t.get(n) for n in tex_names)) for i, t in enumerate(textures)],
            )
            con.executemany(
                f"INSERT INTO referenced_files (result_id, {', '.join(ref_names)}) "
                f"VALUES ({', '.join('?' * (len(ref_names) + 1))})",
                [(rid, *(r[n] for n in ref_names)) for r in refs],
            )
            con.execute("COMMIT")
        except BaseException:
            if con.in_transaction:  # an interrupt after the commit leaves nothing to undo
                con.execute("ROLLBACK")
            raise
        return rid

    def close(self):
        try:
            self.con.close()
        finally:
            self.lock.release()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
