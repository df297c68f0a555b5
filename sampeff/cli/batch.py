"""``sampeff batch`` and ``sampeff db``: parsing and formatting; the work is in sampeff.batch."""

from __future__ import annotations

import os
import re
import sys
import time

import click

from ..errors import printable
from . import (
    EXIT_INPUT,
    EXIT_INTERNAL,
    EXIT_OK,
    EXIT_QUALITY,
)
from ._common import (
    EXIT_CODES_NO_GATE_HELP,
    _check_output,
    _check_suffix,
    _error_entry,
    _error_message,
    _finite,
    _json_doc,
    _print_json,
    _scoring_options,
    _show_progress,
    _stderr_console,
)

__all__ = ["batch_command", "db_group"]

_BATCH_EXIT_HELP = EXIT_CODES_NO_GATE_HELP.replace(
    "bad input file (the others of a batch are still scored), or an output\n     that could "
    "not be written",
    "a file failed (error, timeout, crash, memory; now or unchanged since an\n     earlier "
    "batch), the database is busy or not a results database",
)
_DIFF_EXIT_HELP = EXIT_CODES_NO_GATE_HELP.replace(
    "  2  usage error", f"  {EXIT_QUALITY}  a file got worse, or fails where it was scored\n"
    "  2  usage error",
).replace(" (the others of a batch are still scored), or an output\n     that could not be "
          "written", ": a database missing or not a results database")  # fmt: skip

_UNITS = {"": 1, "k": 1 << 10, "m": 1 << 20, "g": 1 << 30, "t": 1 << 40}


def _parse_bytes(ctx, param, value):
    """``--max-memory``: bytes, or a number with K, M, G, T (binary units, ``GiB`` too)."""
    if value is None:
        return None
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*([kmgt]?)(i?b)?\s*", value.lower())
    if not m:
        raise click.BadParameter(f"expected a size such as 2G, 512M or 1073741824, got {value!r}")
    n = int(float(m.group(1)) * _UNITS[m.group(2)])
    if n < 1 << 20:
        raise click.BadParameter(f"expected at least 1M, got {value!r}")
    return n


def _read_list(source):
    """Paths of a ``--from-list`` file (``-``: standard input): one per line; blank lines and
    lines starting with ``#`` are left out."""
    if source == "-":
        lines = sys.stdin.read().splitlines()
    else:
        try:
            with open(source, encoding="utf-8", errors="surrogateescape") as fh:
                lines = fh.read().splitlines()
        except OSError as err:
            raise click.BadParameter(_error_message(source, err),
                                     param_hint="--from-list") from None  # fmt: skip
    return [line.strip() for line in lines if line.strip() and not line.lstrip().startswith("#")]


class _Progress:
    """A rich bar (counts, rate, ETA) on a terminal; otherwise a line per ``every`` files."""

    def __init__(self, mode, every):
        self.mode, self.every = mode, every
        self.bar = self.task = None
        self.t0 = time.monotonic()
        self.last = 0.0

    def __enter__(self):
        if self.mode == "bar":
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,  # fmt: skip
                TimeRemainingColumn,
            )

            self.bar = Progress(
                TextColumn("scoring"), BarColumn(), MofNCompleteColumn(),
                TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("ETA"),
                TimeRemainingColumn(), console=_stderr_console(), transient=True,
                auto_refresh=False,
            )  # fmt: skip
            self.bar.__enter__()
            self.task = self.bar.add_task("scoring", total=None, rate="")
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.__exit__(*exc)

    def __call__(self, done, total):
        now = time.monotonic()
        rate = done / (now - self.t0) if now > self.t0 else 0.0
        if self.mode == "bar":
            self.bar.update(self.task, completed=done, total=total, rate=f"{rate:.1f} files/s")
            if now - self.last > 0.1 or done == total:
                self.bar.refresh()
                self.last = now
        elif self.mode == "lines" and (done % self.every == 0 or done == total):
            eta = f", ETA {(total - done) / rate:.0f} s" if done < total and rate > 0 else ""
            click.echo(f"batch: {done}/{total} files, {rate:.1f} files/s{eta}", err=True)


def _failure_entries(summary):
    """The ``errors`` of batch --json: one per file whose status is not ok."""
    keys = ("code", "path", "message", "status", "earlier")
    return [{k: f[k] for k in keys} for f in summary.failures]


def _summary_line(s):
    files = f"{s.n_files} file{'s' * (s.n_files != 1)}"
    parts = [f"{s.db}: {files}: {s.n_scored} scored, {s.n_skipped} skipped (unchanged)"]
    if s.statuses:
        parts.append(", ".join(f"{k} {n}" for k, n in s.statuses.items()))
    where = (f"{s.jobs} worker{'s' * (s.jobs != 1)}" if s.scheduler == "local"
             else f"Dask ({s.scheduler})")  # fmt: skip
    rate = f" ({s.n_scored / s.seconds:.1f} files/s)" if s.n_scored and s.seconds > 0 else ""
    parts.append(f"{s.seconds:.1f} s{rate} on {where}")
    return printable("; ".join(parts))


@click.command("batch", epilog=_BATCH_EXIT_HELP)
@click.argument("paths", nargs=-1, type=click.Path())
@click.option("--db", "db", required=True, type=click.Path(dir_okay=False), metavar="FILE",
              help="SQLite results database (created when missing).")  # fmt: skip
@click.option("--from-list", "from_list", metavar="FILE",
              help="Also read paths from FILE, one per line ('-': standard input).")
@click.option("--glob", metavar="PATTERN",
              help="Only files in folders matching PATTERN (on the name; on the path "
                   "below the folder when it holds a '/').")  # fmt: skip
@click.option("-j", "--jobs", type=click.IntRange(1, 1024), metavar="N",
              help="Worker processes (default: the cores); with --scheduler dask, the local "
                   "cluster's workers.")  # fmt: skip
@click.option("--scheduler", metavar="dask|ADDRESS",
              help="Score on Dask: 'dask' for a local cluster, or a scheduler address "
                   "(tcp://host:8786) whose workers read the same paths.")  # fmt: skip
@click.option("--timeout", type=float, default=600.0, show_default=True, metavar="SECONDS",
              callback=lambda c, p, v: _finite(v),
              help="Seconds a file may take before its worker is killed (0: no limit).",
              )  # fmt: skip
@click.option("--max-memory", callback=_parse_bytes, metavar="SIZE",
              help="Memory a file may take in its worker, e.g. 4G (default: no limit).")
@click.option("--force", is_flag=True, help="Score every file, even the unchanged ones.")
@click.option("--retry-failed", is_flag=True,
              help="Score again the unchanged files whose row is not ok.")
@click.option("--wait", type=float, default=0.0, metavar="SECONDS",
              callback=lambda c, p, v: _finite(v),
              help="Wait this long for another batch writing the database (default: refuse).")
@click.option("--html", "html_out", type=click.Path(dir_okay=False), metavar="OUT.html",
              help="Also write a self-contained HTML page of the batch's files.")
@click.option("--html-worst", type=click.IntRange(0, 200), default=6, show_default=True,
              metavar="N", help="Worst files (by efficiency_inf) drawn on the --html page.")
@click.option("--json", "as_json", is_flag=True,
              help="Print one JSON document (schema-versioned).")
@_scoring_options(root_default="the folder each file was found under, or its own folder")
@click.option("--log-every", type=click.IntRange(1), default=100, show_default=True,
              metavar="N", help="Without a terminal, a progress line every N files.")
@click.option("-q", "--quiet", is_flag=True, help="No progress or failure lines on stderr.")
@click.option("--no-progress", is_flag=True, help="No progress bar or lines.")
def batch_command(
    paths, db, from_list, glob, root, jobs, scheduler, timeout, max_memory, force, retry_failed,
    wait, html_out, html_worst, as_json, texture_size, uv_set, domain, lattice, strict, debug,
    log_every, quiet, no_progress,
):  # fmt: skip
    """Score every mesh of PATHS (files, folders searched recursively, globs) into a database.

    A file already in the database with the same content, the same referenced
    files (MTL, images, buffers), the same options and the same sampeff version
    is skipped.  Each result is committed as it arrives, so an interrupted batch
    resumes where it stopped.  Workers are long-lived processes: a file that
    crashes one, or passes --timeout or --max-memory, is recorded with that
    status and a fresh worker goes on.
    """
    from .. import cli
    from ..batch import BatchInterrupted, page, run
    from ..errors import InvalidOptionError, SampeffError
    from ..io import write_atomic

    paths = list(paths) + (_read_list(from_list) if from_list else [])
    if not paths:
        raise click.UsageError("expected PATH arguments or --from-list")
    _check_suffix("--html", html_out, (".html", ".htm"))
    _check_output("--html", html_out)
    _check_output("--db", db)
    show = _show_progress(quiet, no_progress)
    mode = "bar" if show else ("lines" if not (quiet or no_progress) else None)
    try:
        with _Progress(mode, log_every) as progress:
            summary = run(
                paths, db=db, jobs=jobs, scheduler=scheduler, root=root, force=force,
                retry_failed=retry_failed, timeout=timeout, max_memory=max_memory, glob=glob,
                wait=wait, progress=progress if mode else None, texture_size=texture_size,
                uv_set=uv_set, domain=domain, lattice=lattice, strict=strict,
            )  # fmt: skip
    except BatchInterrupted as err:  # the one --json document says what was done
        done = err.summary
        cli._RUN.partial = lambda: ([done.to_dict()], _failure_entries(done))
        cli._RUN.done = lambda: (f"{done.n_scored} scored and {done.n_skipped} skipped of "
                                 f"{done.n_files} files, committed to {printable(db)}")
        raise
    except InvalidOptionError as err:
        raise click.UsageError(str(err)) from None
    except (SampeffError, OSError) as err:
        click.echo(f"sampeff: {_error_message(db, err)}", err=True)
        if as_json:
            _print_json(_json_doc("error", [], [_error_entry(db, err)]))
        sys.exit(EXIT_INPUT)
    except Exception as err:
        if debug:
            raise
        click.echo(printable(f"sampeff: internal error: {type(err).__name__}: {err} (re-run "
                             "with --debug for the traceback)"), err=True)  # fmt: skip
        sys.exit(EXIT_INTERNAL)
    errors = _failure_entries(summary)
    if not quiet:
        for path, reason in summary.skipped_paths:
            click.echo(printable(f"note: {path}: left out ({reason})"), err=True)
        for f in summary.failures:
            if not f["earlier"]:
                click.echo(f"sampeff: {printable(f['message'])}", err=True)
        earlier = sum(1 for f in summary.failures if f["earlier"])
        if earlier:
            click.echo(f"sampeff: {earlier} unchanged file{'s' * (earlier > 1)} failed in an "
                       "earlier batch (sampeff db summary lists them; --retry-failed scores "
                       "them again)", err=True)  # fmt: skip
    if html_out:
        try:
            text = page(db, result_ids=summary.result_ids, worst=html_worst)
            click.echo(printable(f"wrote {write_atomic(html_out, text)}"), err=True)
        except (SampeffError, OSError) as err:
            click.echo(f"sampeff: {_error_message(html_out, err)}", err=True)
            errors.append(dict(_error_entry(html_out, err), code="write_failed"))
    if as_json:
        status = "ok" if not errors else ("error" if not summary.statuses.get("ok") else "partial")
        _print_json(_json_doc(status, [summary.to_dict()], errors))
    else:
        click.echo(_summary_line(summary))
    if errors:
        sys.exit(EXIT_INPUT)


# --------------------------------------------------------------------------- db


@click.group("db", epilog=EXIT_CODES_NO_GATE_HELP)
def db_group():
    """Read a results database: summary, export, diff, html."""


def _options_hash_option(func):
    return click.option("--options", "options_hash", metavar="HASH",
                        help="Only the rows scored with this options_hash.")(func)  # fmt: skip


def _fail_db(path, err, as_json=False):
    from ..errors import InvalidOptionError, SampeffError

    if isinstance(err, InvalidOptionError):
        raise click.UsageError(str(err)) from None
    if isinstance(err, SampeffError | OSError):
        click.echo(f"sampeff: {_error_message(path, err)}", err=True)
        if as_json:
            _print_json(_json_doc("error", [], [_error_entry(path, err)]))
        sys.exit(EXIT_INPUT)
    raise err


@db_group.command("summary", epilog=EXIT_CODES_NO_GATE_HELP)
@click.argument("db", type=click.Path(dir_okay=False))
@click.option("--by", default="efficiency_inf", show_default=True, metavar="SCORE",
              help="Score the worst files are picked by (efficiency_inf, efficiency_2, M_p99, "
                   "density_p01, min_isotropy, utilization, ...).")  # fmt: skip
@click.option("--worst", type=click.IntRange(0), default=10, show_default=True,
              help="Worst files listed.")
@_options_hash_option
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document.")
def summary_command(db, by, worst, options_hash, as_json):
    """Counts by status, the worst files by a score, and the distributions of the scores."""
    from ..batch import summary

    try:
        s = summary(db, by=by, worst=worst, options_hash=options_hash)
    except Exception as err:  # noqa: BLE001 - sorted by _fail_db
        _fail_db(db, err, as_json)
    if as_json:
        _print_json(_json_doc("ok", [s.to_dict()], []))
    else:
        click.echo(s.to_text())


@db_group.command("export", epilog=EXIT_CODES_NO_GATE_HELP)
@click.argument("db", type=click.Path(dir_okay=False))
@click.option("--format", "fmt", type=click.Choice(["csv", "jsonl", "parquet"]), default="csv",
              show_default=True, help="CSV, JSON lines, or Parquet (needs pyarrow).")
@click.option("-o", "--output", type=click.Path(dir_okay=False), metavar="FILE",
              help="File to write (default: standard output; Parquet needs a file).")
@click.option("--table", type=click.Choice(["results", "textures", "referenced_files", "runs"]),
              default="results", show_default=True, help="Table to export.")
@click.option("--with-report", is_flag=True, help="Include the full JSON report of each row.")
@_options_hash_option
def export_command(db, fmt, output, table, with_report, options_hash):
    """Write a table of the database as CSV, JSON lines or Parquet."""
    from ..batch import export
    from ..io import write_atomic

    if fmt == "parquet" and output is None:
        raise click.UsageError("--format parquet: give a file with -o")
    _check_output("--output", output)
    if output is not None and os.path.abspath(output) == os.path.abspath(db):
        raise click.UsageError(f"--output: {output} is the database")

    def write(fh):
        export(db, fh, format=fmt, table=table, options_hash=options_hash,
               with_report=with_report)  # fmt: skip

    try:
        if output is None:
            write(sys.stdout.buffer)
            sys.stdout.buffer.flush()
        else:
            click.echo(printable(f"wrote {write_atomic(output, write)}"), err=True)
    except Exception as err:  # noqa: BLE001 - sorted by _fail_db
        _fail_db(db, err)


@db_group.command("diff", epilog=_DIFF_EXIT_HELP)
@click.argument("old", type=click.Path(dir_okay=False))
@click.argument("new", type=click.Path(dir_okay=False))
@click.option("--score", default="efficiency_2", show_default=True, metavar="SCORE",
              help="Score compared (direction known: efficiencies up, requirements down).")
@click.option("--threshold", type=float, default=0.05, show_default=True,
              callback=lambda c, p, v: _finite(v),
              help="Relative change that counts as worse (0.05: by more than 5 %).")
@click.option("--key", type=click.Choice(["path", "relpath"]), default="path",
              show_default=True,
              help="Match files by absolute path, or by path relative to their asset root.")
@_options_hash_option
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document.")
def diff_command(old, new, score, threshold, key, options_hash, as_json):
    """Files whose SCORE got worse from OLD to NEW (exit 1 when any did, or fails now)."""
    from ..batch import diff

    try:
        d = diff(old, new, score=score, threshold=threshold, key=key, options_hash=options_hash)
    except Exception as err:  # noqa: BLE001 - sorted by _fail_db
        _fail_db(new if os.path.exists(old) else old, err, as_json)
    if as_json:
        _print_json(_json_doc("ok", [d.to_dict()], []))
    else:
        click.echo(d.to_text())
    sys.exit(EXIT_QUALITY if d.regressed else EXIT_OK)


@db_group.command("html", epilog=EXIT_CODES_NO_GATE_HELP)
@click.argument("db", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              metavar="OUT.html", help="Page to write (self-contained).")
@click.option("--by", default="efficiency_inf", show_default=True, metavar="SCORE",
              help="Score of the histogram and of the worst files' pictures.")
@click.option("--worst", type=click.IntRange(0, 200), default=6, show_default=True,
              help="Worst files shown with their UV pictures.")
@click.option("--title", metavar="TEXT", help="Page title.")
@_options_hash_option
def html_command(db, output, by, worst, title, options_hash):
    """Write a self-contained HTML page of the database: distribution, filters, worst files."""
    from ..batch import page
    from ..io import write_atomic

    _check_suffix("--output", output, (".html", ".htm"))
    _check_output("--output", output)
    try:
        text = page(db, by=by, worst=worst, options_hash=options_hash, title=title)
        click.echo(printable(write_atomic(output, text)))
    except Exception as err:  # noqa: BLE001 - sorted by _fail_db
        _fail_db(db, err)
