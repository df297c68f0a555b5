"""``sampeff score``: the scores of each mesh, as text or one JSON document; the quality gate."""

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
    _refuse_overwrites,
    _scoring_options,
    _show_progress,
    _stage_progress,
    _stdout_console,
    _stem,
)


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
    "--fail-below", type=float, metavar="EFF", callback=lambda c, p, v: _finite(v),
    help="Exit 1 if efficiency_inf < EFF.",
)  # fmt: skip
@click.option("-q", "--quiet", is_flag=True, help="No notes or progress on stderr.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
def score_command(
    meshes, as_json, texture_size, uv_set, domain, density, pow2, lattice, strict, per_face,
    fail_below, quiet, no_progress, debug, root,
):  # fmt: skip
    """Score the UV layout of each MESH (OBJ, glTF/GLB, PLY).

    Prints, per file and per texture, the sampling requirements M_inf (worst
    case, exact lattice stretch) and M_2 (area-weighted), their lambda1
    bounds, M_p99, efficiencies (1 = isometric and fully packed), minimum
    isotropy, texel densities (texels per world unit), utilization and
    Sander's stretch norms, plus charts, fold-overs and degenerate faces.
    """
    from .. import api
    from ..io import write_atomic
    from ..report import SCHEMA_VERSION, per_face_bytes

    if per_face and len(meshes) > 1 and "{stem}" not in per_face:
        raise click.UsageError("--per-face with several meshes needs {stem} in the file name")
    if per_face and os.path.splitext(per_face)[1].lower() not in (".npz", ".csv"):
        raise click.UsageError(f"--per-face: expected a .npz or .csv path, got {per_face!r}")
    seen = {}  # one output per mesh: none may overwrite another's
    for path in meshes if per_face else ():
        out = per_face.replace("{stem}", _stem(path))
        key = os.path.abspath(out)
        if key in seen:
            raise click.UsageError(f"--per-face: {seen[key]} and {path} would both write {key}")
        seen[key] = path
        _check_output("--per-face", out)
    if per_face:
        outs = [("--per-face", per_face.replace("{stem}", _stem(p))) for p in meshes]
        _refuse_overwrites(list(dict.fromkeys(outs)), meshes, root)
    show = _show_progress(quiet, no_progress)
    reports, errors = [], []
    _RUN.partial = lambda: ([r.to_dict() for r in reports], errors)
    internal = False
    for path in meshes:
        _RUN.current = path
        try:
            with _stage_progress(show, f"scoring {os.path.basename(path)}", 5) as tick:
                report = api.score_file(
                    path, uv_set=uv_set, root=root, texture_size=texture_size, domain=domain,
                    lattice=lattice, strict=strict, density=density, pow2=pow2,
                    per_face=bool(per_face), progress=tick,
                )  # fmt: skip
        except Exception as err:  # noqa: BLE001 - bad input, reported; a bug too, unless --debug
            internal |= _fail(path, err, debug) == EXIT_INTERNAL
            errors.append(_error_entry(path, err))
            continue
        reports.append(report)
        if per_face:
            out = per_face.replace("{stem}", _stem(path))
            try:
                suffix = os.path.splitext(out)[1].lower()
                write_atomic(out, per_face_bytes(report.face_arrays, suffix))
            except OSError as err:  # the output, not the mesh: the scores stand
                _fail(out, err, debug)
                errors.append(dict(_error_entry(out, err), code="write_failed"))
    _RUN.current = None
    status = "error" if not reports else "partial" if errors else "ok"
    from ..report import quality_gate

    gate = quality_gate(reports, fail_below, strict)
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
    else:
        from ..report import print_reports

        print_reports(reports, _stdout_console(), notes=not quiet)
    for failure in (gate or {}).get("failures", ()):
        click.echo(_printable(f"sampeff: {failure['path']}: quality gate failed: "
                              f"{failure['reason']}"), err=True)  # fmt: skip
    if internal:
        sys.exit(EXIT_INTERNAL)
    if errors:
        sys.exit(EXIT_INPUT)
    if gate is not None and not gate["passed"]:
        sys.exit(EXIT_QUALITY)
