"""A batch: find the files, skip the unchanged, score the rest in workers, write each result.

The coordinating process (this one) is the database's only writer.  It walks
the files in order; a file whose row matches (same content hash, same
referenced files, same options, same sampeff version) is skipped, every other
one is handed to the next idle worker, of the local pool or of a Dask cluster,
and its result is committed the moment it comes back.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..errors import InvalidOptionError
from ._db import STATUSES, ResultsWriter
from ._files import file_identity
from ._task import checked_options, options_hash

__all__ = ["DEFAULT_TIMEOUT", "BatchInterrupted", "Summary", "default_jobs", "run"]

#: seconds one file may take in its worker before the worker is killed
DEFAULT_TIMEOUT = 600.0


def default_jobs() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class BatchInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM under the command line) stopped a batch; ``summary`` says what it did.

    Every result that came back before is committed, the run is marked ``interrupted``
    in the ``runs`` table, and the next batch skips the files already scored.
    """

    def __init__(self, summary):
        super().__init__("batch interrupted")
        self.summary = summary


@dataclass(frozen=True)
class Summary:
    """What a batch did.

    Attributes
    ----------
    db : str
        The results database.
    run_id : int
        This batch's row in the ``runs`` table.
    n_files, n_scored, n_skipped : int
        Files of the batch; scored now; skipped (unchanged since their row).
    statuses : dict of str to int
        Status of every file of the batch (scored now, or as its row says).
    failures : list of dict
        ``{path, status, code, message, earlier}`` of the files whose status is not
        ``ok``; ``earlier``: recorded by an earlier batch, unchanged since.
    skipped_paths : list of (str, str)
        Entries left out while searching folders (symlinks out of them, loops).
    result_ids : list of int
        Rows of the batch's files in ``results``.
    interrupted : bool
        Ctrl-C or SIGTERM stopped the batch (:class:`BatchInterrupted` carries this summary
        of what it did); the rows committed stay, and a rerun goes on from them.
    """

    db: str
    run_id: int
    n_files: int
    n_scored: int
    n_skipped: int
    statuses: dict[str, int]
    failures: list[dict[str, Any]]
    skipped_paths: list[tuple[str, str]]
    result_ids: list[int]
    seconds: float
    scheduler: str
    jobs: int
    options: dict[str, Any]
    options_hash: str
    interrupted: bool = False

    @property
    def n_failed(self) -> int:
        return sum(n for s, n in self.statuses.items() if s != "ok")

    def to_dict(self) -> dict[str, Any]:
        return {
            "db": self.db, "run_id": self.run_id, "n_files": self.n_files,
            "n_scored": self.n_scored, "n_skipped": self.n_skipped,
            "n_failed": self.n_failed, "statuses": dict(self.statuses),
            "seconds": self.seconds, "files_per_second": (
                self.n_scored / self.seconds if self.seconds > 0 else None),
            "scheduler": self.scheduler, "jobs": self.jobs, "options": dict(self.options),
            "options_hash": self.options_hash, "interrupted": self.interrupted,
            "failures": [dict(f) for f in self.failures],
            "skipped_paths": [{"path": p, "reason": r} for p, r in self.skipped_paths],
        }  # fmt: skip


def _checked_limits(jobs, timeout, max_memory):
    if jobs is None:
        jobs = default_jobs()
    if isinstance(jobs, bool) or not isinstance(jobs, int) or not 1 <= jobs <= 1024:
        raise InvalidOptionError(f"jobs: expected an integer from 1 to 1024, got {jobs!r}")
    if timeout is None:
        timeout = 0.0
    if isinstance(timeout, bool) or not isinstance(timeout, int | float) or not (
        math.isfinite(timeout) and timeout >= 0
    ):
        raise InvalidOptionError(f"timeout: expected seconds >= 0 (0: no limit), got {timeout!r}")
    if max_memory is not None and (
        isinstance(max_memory, bool) or not isinstance(max_memory, int) or max_memory <= 0
    ):
        raise InvalidOptionError(f"max_memory: expected a positive number of bytes, got "
                                 f"{max_memory!r}")  # fmt: skip
    return jobs, float(timeout), max_memory


def _identity(path, root) -> dict:
    """:func:`~._files.file_identity` of a file whose worker reported nothing (it crashed or
    timed out), so that a rerun can tell whether it changed; empty if it cannot be read."""
    from ..errors import SampeffError

    try:
        return file_identity(path, root)
    except (OSError, SampeffError):
        return {}


def _unchanged(path, root, row) -> bool:
    """True when the file and the files it references are what ``row`` was scored from:
    the file's SHA-256, and the digest of what :func:`sampeff.io.references` lists now
    (no mesh is loaded)."""
    if row["sha256"] is None or row["refs_sha256"] is None:
        return False
    now = _identity(path, root)
    return now.get("sha256") == row["sha256"] and now["refs_sha256"] == row["refs_sha256"]


def _checked_scheduling(pool, scheduler, jobs, timeout, max_memory):
    """``(jobs, timeout, max_memory)`` checked, with a caller's pool setting ``jobs``; a Dask
    ``scheduler`` is checked to be installed."""
    if pool is not None:
        if scheduler is not None:
            raise InvalidOptionError("pool: a local pool and a Dask scheduler exclude each other")
        if jobs is not None and jobs != pool.jobs:
            raise InvalidOptionError(f"jobs: the pool has {pool.jobs} workers, got {jobs!r}")
        jobs = pool.jobs
    jobs, timeout, max_memory = _checked_limits(jobs, timeout, max_memory)
    if scheduler is not None and not isinstance(scheduler, str):
        raise InvalidOptionError(f"scheduler: expected 'dask' or an address, got {scheduler!r}")
    if scheduler is not None:
        from ._dask import check_available

        check_available()
    return jobs, timeout, max_memory


def _batch_files(found, root):
    """``(path, root, path relative to root)`` of every file found, in order, absolute."""
    fixed_root = None if root is None else os.path.abspath(os.fspath(root))
    files = []
    for f in found.files:
        path = os.path.abspath(f.path)
        file_root = fixed_root or os.path.abspath(f.folder)
        files.append((path, file_root, os.path.relpath(path, file_root)))
    return files


def _same_input(row, path, root, retry_failed) -> bool:
    """True when ``row`` stands for the file as it is now: same sampeff and schema version,
    same root, not a failure to retry, and the file and its references unchanged."""
    from .. import __version__
    from ..report import SCHEMA_VERSION

    return (row["sampeff_version"] == __version__
            and row["schema_version"] == SCHEMA_VERSION
            and row["root"] == root
            and not (retry_failed and row["status"] != "ok")
            and _unchanged(path, root, row))  # fmt: skip


def _tasks(files, writer, tally, options, ohash, *, force, retry_failed):
    """The workers' tasks: every file but those whose row stands for them (unless
    ``force``), which ``tally`` counts as skipped as they come."""
    for path, file_root, _ in files:
        known = None if force else writer.existing(path, ohash)
        if known is not None and _same_input(known, path, file_root, retry_failed):
            tally.skipped(known, writer)
            continue
        yield {"path": path, "root": file_root, "options": options}


def _write_result(writer, result, where, tally, **row):
    """Commit one file's ``result`` (with its identity when its worker reported none)."""
    path = result["path"]
    file_root, rel = where[path]
    if "sha256" not in result:
        result.update(_identity(path, file_root))
    rid = writer.write(result, **row, relpath=rel, root=file_root)
    tally.scored(result, rid)


def _results(tasks, scheduler, pool, jobs, timeout, max_memory):
    """``(results, own_pool)``: the results of ``tasks`` from the local pool (a new one,
    ``own_pool``, when the caller gave none) or from a Dask cluster."""
    own_pool = None
    if scheduler is None:
        from ._pool import Pool

        if pool is None:
            pool = own_pool = Pool(jobs)
        return pool.results(tasks, timeout=timeout, max_memory=max_memory), own_pool
    from ._dask import dask_results

    return dask_results(tasks, scheduler, jobs=jobs, timeout=timeout,
                        max_memory=max_memory), own_pool  # fmt: skip


class _Tally:
    """What a batch has done so far: the files scored and skipped, their statuses, failures
    and rows, in the order they came; ``summary`` makes the :class:`Summary` of it."""

    def __init__(self, total, progress, *, t0, skipped_paths, **fixed):
        self.total, self.progress, self.t0 = total, progress, t0
        self.skipped_paths, self.fixed = skipped_paths, fixed
        self.run_id = None
        self.statuses: Counter = Counter()
        self.failures, self.result_ids = [], []
        self.n_done = self.n_scored = self.n_skipped = 0

    def tick(self):
        self.n_done += 1
        if self.progress is not None:
            self.progress(self.n_done, self.total)

    def skipped(self, row, writer):
        """Count a file left out because ``row`` stands for it."""
        self.n_skipped += 1
        self.statuses[row["status"]] += 1
        self.result_ids.append(row["result_id"])
        if row["status"] != "ok":
            self.failures.append({**writer.failure(row["result_id"]), "earlier": True})
        self.tick()

    def scored(self, result, result_id):
        """Count a file's ``result``, written to row ``result_id``."""
        self.result_ids.append(result_id)
        self.statuses[result["status"]] += 1
        self.n_scored += 1
        if result["status"] != "ok":
            self.failures.append({
                "path": result["path"], "status": result["status"],
                "code": result["error_code"], "message": result["message"], "earlier": False,
            })  # fmt: skip
        self.tick()

    def summary(self, stopped):
        return Summary(
            run_id=self.run_id, n_files=self.total, n_scored=self.n_scored,
            n_skipped=self.n_skipped,
            statuses={s: self.statuses[s] for s in STATUSES if self.statuses[s]},
            failures=list(self.failures), skipped_paths=list(self.skipped_paths),
            result_ids=list(self.result_ids), seconds=time.perf_counter() - self.t0,
            interrupted=stopped, **self.fixed,
        )  # fmt: skip


def run(
    paths,
    *,
    db,
    jobs: int | None = None,
    scheduler: str | None = None,
    root=None,
    force: bool = False,
    retry_failed: bool = False,
    timeout: float = DEFAULT_TIMEOUT,
    max_memory: int | None = None,
    glob: str | None = None,
    wait: float = 0.0,
    progress: Callable[[int, int], None] | None = None,
    pool=None,
    **score_options,
) -> Summary:
    """Score many mesh files into a results database, skipping those already scored.

    Parameters
    ----------
    paths : iterable of str or os.PathLike
        Files, folders (searched recursively) and glob patterns
        (:func:`sampeff.io.find_mesh_files`).
    db : str or os.PathLike
        The SQLite results database, created when missing.
    jobs : int, optional
        Worker processes (default: the cores); with ``scheduler="dask"``, the
        local cluster's workers.
    scheduler : str, optional
        ``None``: a pool of worker processes on this machine.  ``"dask"``: a Dask
        ``LocalCluster`` on 127.0.0.1.  An address (``"tcp://host:8786"``): an existing
        Dask cluster, whose workers must be able to read the same paths.
    root : str or os.PathLike, optional
        Asset root of every file: references outside it are never read.  Default:
        the folder each file was found under (or its own folder).
    force : bool
        Score every file, even those unchanged since their row.
    retry_failed : bool
        Score again the unchanged files whose row is not ``ok``.
    timeout : float
        Seconds a file may take in its worker before the worker is killed (0: no limit).
    max_memory : int, optional
        Bytes of memory a file may take in its worker (its address space on top of
        what the worker holds already).
    glob : str, optional
        Pattern the files found in folders must match (see ``find_mesh_files``).
    wait : float
        Seconds to wait for another batch writing ``db`` (0: refuse at once).
    progress : callable(done, total), optional
        Called after each file (skipped or scored).
    pool : Pool, optional
        Warm workers to score on (:class:`Pool`, kept by the caller between batches);
        ``jobs`` is then its size.  Default: a pool of ``jobs`` workers for this batch.
    **score_options
        ``texture_size``, ``uv_set``, ``domain``, ``lattice``, ``strict``: as for
        :func:`sampeff.score`; they make the rows' ``options_hash``.

    Returns
    -------
    Summary

    Raises
    ------
    InvalidOptionError
        Unknown or bad options (before anything is read).
    DatabaseBusyError
        Another batch is writing ``db``.
    DatabaseError
        ``db`` is not a sampeff results database.
    BatchInterrupted
        Ctrl-C (a ``KeyboardInterrupt``): the results committed so far stay, the run is
        marked interrupted, and the exception's ``summary`` says what was done.
    """
    from ..io import find_mesh_files

    if isinstance(paths, str | os.PathLike):
        paths = [paths]
    options = checked_options(score_options)
    ohash = options_hash(options)
    options_json = json.dumps(options, sort_keys=True)
    jobs, timeout, max_memory = _checked_scheduling(pool, scheduler, jobs, timeout, max_memory)
    t0 = time.perf_counter()
    found = find_mesh_files(paths, glob=glob)
    files = _batch_files(found, root)
    where = {path: (file_root, rel) for path, file_root, rel in files}
    tally = _Tally(len(files), progress, t0=t0, db=os.fspath(db), skipped_paths=found.skipped,
                   scheduler=scheduler or "local", jobs=jobs, options=options,
                   options_hash=ohash)  # fmt: skip
    interrupted = False

    with ResultsWriter(db, wait=wait) as writer:
        run_id = tally.run_id = writer.begin_run(
            options_hash=ohash, options=options, scheduler=scheduler or "local",
            jobs=jobs, n_files=len(files),
        )  # fmt: skip

        tasks = _tasks(files, writer, tally, options, ohash, force=force,
                       retry_failed=retry_failed)  # fmt: skip
        results, own_pool = _results(tasks, scheduler, pool, jobs, timeout, max_memory)
        status = "interrupted"
        try:
            for result in results:
                _write_result(writer, result, where, tally, run_id=run_id, options_hash=ohash,
                              options_json=options_json)  # fmt: skip
            status = "done"
        except KeyboardInterrupt:
            interrupted = True
            raise
        finally:
            results.close()
            if own_pool is not None:
                own_pool.close()
            n_failed = sum(1 for f in tally.failures if not f["earlier"])
            writer.finish_run(run_id, status=status, n_scored=tally.n_scored,
                              n_skipped=tally.n_skipped, n_failed=n_failed,
                              seconds=time.perf_counter() - t0)  # fmt: skip
            if interrupted:
                raise BatchInterrupted(tally.summary(True)) from None
    return tally.summary(False)
