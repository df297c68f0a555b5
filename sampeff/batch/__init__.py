"""Scoring a library: many mesh files into a results database, incrementally, in parallel.

A batch, from a script (run it under ``if __name__ == "__main__":``)::

    import sampeff.batch

    summary = sampeff.batch.run(["assets/"], db="results.sqlite", jobs=2)
    summary.n_scored, summary.n_skipped, summary.statuses    # (480, 20, {"ok": 497, ...})

=======================  ===========================================================
:func:`run`              score files, folders and globs into a database (skips the
                         unchanged; a local pool of workers, or a Dask cluster)
:func:`summary`          counts by status, worst files, distributions of a database
:func:`export`           the results as CSV, JSON lines or Parquet bytes
:func:`diff`             the files that got worse between two databases
:func:`page`             the self-contained HTML page of a database
:class:`Pool`            worker processes kept warm from one batch to the next
=======================  ===========================================================

The database is plain SQLite: ``pandas.read_sql("SELECT * FROM results", con)``
or DuckDB read it without sampeff.  The layout is described in :mod:`._db`
and in the README ("Scoring a library").

>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> summary = run([folder / "missing.obj"], db=folder / "r.sqlite", jobs=1)
>>> summary.statuses, summary.failures[0]["code"]
({'error': 1}, 'not_found')
"""

from ._db import DB_SCHEMA_VERSION, STATUSES, DatabaseBusyError, DatabaseError
from ._diff import Diff, diff
from ._export import EXPORT_FORMATS, export
from ._page import page
from ._pool import Pool
from ._run import DEFAULT_TIMEOUT, BatchInterrupted, Summary, run
from ._summary import LibrarySummary, summary
from ._task import HOOK_VARIABLE, SCORE_OPTIONS, options_hash

__all__ = [
    "DB_SCHEMA_VERSION",
    "DEFAULT_TIMEOUT",
    "EXPORT_FORMATS",
    "HOOK_VARIABLE",
    "SCORE_OPTIONS",
    "STATUSES",
    "BatchInterrupted",
    "DatabaseBusyError",
    "DatabaseError",
    "Diff",
    "LibrarySummary",
    "Pool",
    "Summary",
    "diff",
    "export",
    "options_hash",
    "page",
    "run",
    "summary",
]
