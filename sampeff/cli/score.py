"""``sampeff score``: the scores of each mesh (a folder: every mesh under it), as tables, one
row per file or texture, or one JSON document; the quality gates."""

from __future__ import annotations

import os
import sys

import click

from .. import __version__
from ._common import (
    _RUN,
    EXIT_CODES_HELP,
    EXIT_INPUT,
    EXIT_INTERNAL,
    EXIT_QUALITY,
    _check_output,
    _error_entry,
    _fail,
    _finite,
    _print_json,
    _printable,
    _quiet_options,
    _refuse_overwrites,
    _scoring_options,
    _show_progress,
    _stage_progress,
    _stdout_console,
    _stem,
)


def _parse_gates(ctx, param, values):
    from ..errors import InvalidOptionError
    from ..gate import parse_gate

    try:
        return tuple(parse_gate(v) for v in values)
    except InvalidOptionError as err:
        raise click.BadParameter(str(err)) from None


@click.command("score", epilog=EXIT_CODES_HELP)
@click.argument("meshes", nargs=-1, required=True, type=click.Path(dir_okay=True))
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document (schema-versioned).")
@_scoring_options(gate=True)
@click.option(
    "--density", type=float, metavar="RHO", callback=lambda c, p, v: _finite(v, positive=True),
    help="Target texel density (texels per world unit): report the texture size it needs.",
)  # fmt: skip
@click.option("--pow2", is_flag=True, help="Round required texture sizes up to powers of two.")
@click.option(
    "--per-face", "per_face", type=click.Path(dir_okay=False), metavar="OUT.npz|OUT.csv",
    help="Write per-face arrays; with several meshes, put {stem} in the name.",
)  # fmt: skip
@click.option(
    "--gate", "gates", multiple=True, metavar="SCORE<OP>VALUE", callback=_parse_gates,
    help="Exit 1 unless SCORE<OP>VALUE holds, per texture (file-only scores per file), e.g. "
    "'efficiency_2>=0.3', 'M_p99<=2e6', 'foldovers==0'; OP: >= <= > < == != (repeatable).",
)  # fmt: skip
@click.option(
    "--fail-below", type=float, metavar="EFF", callback=lambda c, p, v: _finite(v),
    help="The L-inf gate: exit 1 if efficiency_inf < EFF (--gate 'efficiency_inf>=EFF').",
)  # fmt: skip
@click.option(
    "--format", "fmt", type=click.Choice(["table", "summary", "csv", "jsonl"]), default="table",
    show_default=True,
    help="table: a table per file; summary: one aligned line per file; csv, jsonl: one row "
    "per file, streamed (--json: one document).",
)  # fmt: skip
@click.option("--per-texture", is_flag=True,
              help="summary, csv, jsonl: one row per texture rather than per file.")
@click.option("--glob", metavar="PATTERN",
              help="In folders, only files matching PATTERN (on the name; on the path below "
              "the folder when it holds a '/').")  # fmt: skip
@_quiet_options
def score_command(
    meshes, as_json, texture_size, uv_set, domain, density, pow2, lattice, strict, per_face,
    gates, fail_below, fmt, per_texture, glob, quiet, no_progress, debug, root,
):  # fmt: skip
    """Score the UV layout of each MESH (OBJ, glTF/GLB, PLY; a folder: every mesh file
    under it).

    Prints, per file and per texture, the sampling requirements M_inf (worst
    case, exact lattice stretch) and M_2 (area-weighted), their lambda1
    bounds, M_p99, efficiencies (1 = isometric and fully packed), minimum
    isotropy, texel densities (texels per world unit), utilization and
    Sander's stretch norms, plus charts, fold-overs and degenerate faces.
    """
    from .. import api

    if per_texture and fmt == "table":
        raise click.UsageError("--per-texture: needs --format summary, csv or jsonl")
    meshes, roots, empty_folders = _expand_folders(meshes, glob, quiet)
    _check_per_face(per_face, meshes, root)
    show = _show_progress(quiet, no_progress)
    reports, errors = [], []
    _RUN.partial = lambda: ([r.to_dict() for r in reports], errors)
    internal = False
    gate_list = _score_gates(gates, fail_below, strict)
    stream = None
    if fmt != "table" and not as_json:
        from ..rows import RowWriter

        stream = RowWriter(fmt, per_texture=per_texture, names=[str(m) for m in meshes],
                           gated=bool(gate_list), write=_write_stdout)  # fmt: skip
    for path in meshes:
        _RUN.current = path
        if path in empty_folders:
            click.echo(_printable(f"sampeff: {empty_folders[path]}"), err=True)
            errors.append({"code": "bad_format", "path": path, "message": empty_folders[path]})
            _stream_error(stream, path, errors[-1])
            continue
        try:
            with _stage_progress(show, f"scoring {os.path.basename(path)}", 5) as tick:
                report = api.score_file(
                    path, uv_set=uv_set, root=root or roots.get(path), texture_size=texture_size,
                    domain=domain, lattice=lattice, strict=strict, density=density, pow2=pow2,
                    per_face=bool(per_face), progress=tick,
                )  # fmt: skip
        except Exception as err:  # noqa: BLE001 - bad input, reported; a bug too, unless --debug
            internal |= _fail(path, err, debug) == EXIT_INTERNAL
            errors.append(_error_entry(path, err))
            _stream_error(stream, path, errors[-1])
            continue
        reports.append(report)
        if stream is not None:
            _stream_rows(stream, report, gate_list, per_texture, quiet)
        if per_face:
            error = _write_per_face(per_face, path, report, debug)
            if error is not None:
                errors.append(error)
    _RUN.current = None
    gate = _print_results(reports, errors, gate_list, as_json, stream is None, quiet)
    if internal:
        sys.exit(EXIT_INTERNAL)
    if errors:
        sys.exit(EXIT_INPUT)
    if gate is not None and not gate["passed"]:
        sys.exit(EXIT_QUALITY)


def _check_per_face(per_face, meshes, root):
    """--per-face's checks, before any work: {stem} with several meshes, a .npz or .csv
    name, outputs that overwrite neither each other nor an input."""
    if not per_face:
        return
    if len(meshes) > 1 and "{stem}" not in per_face:
        raise click.UsageError("--per-face with several meshes needs {stem} in the file name")
    if os.path.splitext(per_face)[1].lower() not in (".npz", ".csv"):
        raise click.UsageError(f"--per-face: expected a .npz or .csv path, got {per_face!r}")
    seen = {}  # one output per mesh: none may overwrite another's
    for path in meshes:
        out = per_face.replace("{stem}", _stem(path))
        key = os.path.abspath(out)
        if key in seen:
            raise click.UsageError(f"--per-face: {seen[key]} and {path} would both write {key}")
        seen[key] = path
        _check_output("--per-face", out)
    outs = [("--per-face", per_face.replace("{stem}", _stem(p))) for p in meshes]
    _refuse_overwrites(list(dict.fromkeys(outs)), meshes, root)


def _write_per_face(per_face, path, report, debug):
    """Write a report's per-face arrays; the error entry when the output fails, else None."""
    from ..io import write_atomic
    from ..report import per_face_bytes

    out = per_face.replace("{stem}", _stem(path))
    try:
        suffix = os.path.splitext(out)[1].lower()
        write_atomic(out, per_face_bytes(report.face_arrays, suffix))
    except OSError as err:  # the output, not the mesh: the scores stand
        _fail(out, err, debug)
        return dict(_error_entry(out, err), code="write_failed")
    return None


def _print_results(reports, errors, gates, as_json, tables, quiet):
    """The JSON document, or the tables (``tables``: rows were not streamed), then a line on
    stderr per gate failure; returns the ``quality_gate`` object (None without gates)."""
    from ..report import SCHEMA_VERSION, gate_message, quality_gate

    status = "error" if not reports else "partial" if errors else "ok"
    gate = quality_gate(reports, gates)
    if as_json:
        doc = {
            "schema_version": SCHEMA_VERSION,
            "sampeff_version": __version__,
            "status": status,
            "results": [r.to_dict() for r in reports],
            "errors": errors,
        }
        if gate is not None:
            doc["quality_gate"] = gate
        _print_json(doc)
    elif tables:
        print_reports(reports, _stdout_console(), notes=not quiet)
    for failure in (gate or {}).get("failures", ()):
        click.echo(_printable(f"sampeff: {gate_message(failure)}"), err=True)
    return gate


def print_reports(reports, console, *, notes=True):
    """Print each report's table and summary lines (:func:`sampeff.report.report_header`,
    :func:`~sampeff.report.score_table`, :func:`~sampeff.report.report_lines`) on
    ``console``; loader notes go to stderr, one line each."""
    from ..report import report_header, report_lines, score_table

    for i, report in enumerate(reports):
        if i:
            console.print()
        console.print(report_header(report), markup=False)
        console.print(score_table(report))
        for line in report_lines(report):
            console.print(_printable(line), markup=False)
        if notes:
            for note in report.notes:
                click.echo(_printable(f"note: {report.source}: {note}"), err=True)


def _score_gates(gates, fail_below, strict):
    """The gates of a score run: --gate's, --fail-below's (efficiency_inf), --strict's (no
    zero-UV-area faces, no fold-overs)."""
    from ..gate import parse_gate

    out = list(gates)
    if fail_below is not None:
        out.append(parse_gate(f"efficiency_inf>={fail_below!r}"))
    if strict:
        out += [parse_gate("n_degenerate_uv==0"), parse_gate("n_foldovers==0")]
    return list(dict.fromkeys(out))


def _stream_error(stream, path, error):
    """A file that could not be scored: its row, when rows are streamed."""
    if stream is not None:
        from ..rows import error_row

        stream.rows([error_row(path, error, stream.columns)])


def _stream_rows(stream, report, gates, per_texture, quiet):
    """One scored file's rows (summary, CSV, JSON lines), written as soon as it is scored."""
    from ..report import quality_gate
    from ..rows import file_row, texture_rows

    result = report.to_dict(charts=False)
    failures = quality_gate([result], gates)["failures"] if gates else []
    rows = (texture_rows(result, failures=failures, gated=bool(gates)) if per_texture
            else [file_row(result, failures=failures, gated=bool(gates))])  # fmt: skip
    stream.rows(rows)
    if not quiet:
        for note in report.notes:
            click.echo(_printable(f"note: {report.source}: {note}"), err=True)


def _write_stdout(text):
    sys.stdout.write(text)
    sys.stdout.flush()


def _expand_folders(paths, glob, quiet):
    """``(files, roots, errors)``: the mesh files that the arguments name (folders searched
    recursively, sorted, never left through a symlink: :func:`sampeff.io.find_mesh_files`),
    the default asset root of each (the folder it was found under; None for a file named
    directly: its own folder), and an error entry per folder holding none.  Says on stderr
    how many files each folder gave."""
    if glob is None and not any(os.path.isdir(p) for p in paths):
        return list(paths), {}, []
    from ..io import SUPPORTED_SUFFIXES, find_mesh_files

    found = find_mesh_files(paths, glob=glob)
    for path, reason in found.skipped:
        if not quiet:
            click.echo(_printable(f"note: {path}: skipped: {reason}"), err=True)
    empty, files = {}, []
    folders = {os.fspath(p) for p in paths if os.path.isdir(p)}
    for p in paths:
        p = os.fspath(p)
        if not os.path.isdir(p):
            files += [f.path for f in found.files if f.path == p]
            continue
        mine = [f.path for f in found.files if f.folder == p and f.path not in files]
        files += mine
        matching = f" matching {glob!r}" if glob else ""
        if not mine:
            empty[p] = (f"{p}: is a directory, expected a mesh file; no "
                        f"{', '.join(SUPPORTED_SUFFIXES)} files{matching} found under it")  # fmt: skip
            files.append(p)
        elif not quiet:
            click.echo(_printable(f"sampeff: {p}: {len(mine)} mesh file"
                                  f"{'s' * (len(mine) != 1)} found{matching}"), err=True)  # fmt: skip
    roots = {f.path: f.folder for f in found.files if f.folder in folders}
    return files, roots, empty
