"""Command-line interface: parsing and formatting only; the work is in the library.

Subcommands are imported only when invoked, so ``sampeff score`` on a small
file does not pay for the imports of unwrapping or plotting.
"""

from __future__ import annotations

import importlib
import json
import os
import sys

import click

from . import __version__

__all__ = ["main", "cli", "EXIT_OK", "EXIT_QUALITY", "EXIT_USAGE", "EXIT_INPUT", "EXIT_INTERNAL"]

#: every file scored, every gate passed
EXIT_OK = 0
#: a quality gate failed: --fail-below, or --strict with defects found
EXIT_QUALITY = 1
#: bad command line (click's own code)
EXIT_USAGE = 2
#: a bad input file (unreadable, malformed, no UVs...), even for one file of a batch
EXIT_INPUT = 3
#: an internal error (a bug): please report it; --debug shows the traceback
EXIT_INTERNAL = 4

EXIT_CODES_HELP = (
    "\b\nExit codes:\n"
    f"  {EXIT_OK}  ok\n"
    f"  {EXIT_QUALITY}  quality gate failed (--fail-below, or --strict with defects)\n"
    f"  {EXIT_USAGE}  usage error\n"
    f"  {EXIT_INPUT}  bad input file (the others of a batch are still scored)\n"
    f"  {EXIT_INTERNAL}  internal error"
)

#: subcommand name -> (module, attribute), imported on first use
_LAZY_COMMANDS = {
    "score": ("sampeff.cli", "score_command"),
    "sphere": ("sphere.cli", "sphere_command"),
}


class _LazyGroup(click.Group):
    def list_commands(self, ctx):
        return sorted(set(super().list_commands(ctx)) | set(_LAZY_COMMANDS))

    def get_command(self, ctx, name):
        cmd = super().get_command(ctx, name)
        if cmd is not None or name not in _LAZY_COMMANDS:
            return cmd
        module, attr = _LAZY_COMMANDS[name]
        try:
            return getattr(importlib.import_module(module), attr)
        except ImportError as err:  # pragma: no cover - depends on the install
            raise click.ClickException(f"command {name!r} is unavailable: {err}") from err


@click.group(cls=_LazyGroup, epilog=EXIT_CODES_HELP)
@click.version_option(__version__, prog_name="sampeff")
def cli():
    """sampeff: how many texels does a UV layout need? Sampling-efficiency analysis
    of surface parameterisations (Snyder & Mitchell's spectral stretch on any mesh)."""


def _stderr_console():
    from rich.console import Console

    return Console(stderr=True, highlight=False)


def _stdout_console():
    from rich.console import Console

    return Console(highlight=False, soft_wrap=False, width=max(120, _terminal_width()))


def _terminal_width():
    try:
        return os.get_terminal_size().columns
    except OSError:
        return 120


def _parse_size(ctx, param, value):
    if value is None:
        return None
    text = value.lower().replace("×", "x")
    try:
        w, h = (int(x) for x in text.split("x"))
    except ValueError:
        raise click.BadParameter(f"expected WxH, e.g. 2048x1024, got {value!r}") from None
    if w <= 0 or h <= 0:
        raise click.BadParameter(f"expected positive sizes, got {value!r}")
    return w, h


def _show_progress(quiet, no_progress):
    return sys.stderr.isatty() and not (quiet or no_progress)


def _error_entry(path, err):
    from .errors import SampeffError

    if isinstance(err, FileNotFoundError):
        code = "not_found"
    elif isinstance(err, SampeffError):
        code = err.code
    elif isinstance(err, OSError):
        code = "os_error"
    else:
        code = "internal"
    return {"code": code, "path": str(path), "message": _error_message(path, err)}


def _error_message(path, err):
    text = str(err)
    if isinstance(err, FileNotFoundError) and str(path) not in text:
        return f"{path}: no such file"
    if isinstance(err, OSError) and err.strerror and str(path) not in text:
        return f"{path}: {err.strerror}"
    return text


def _print_json(doc):
    from .report import json_safe

    click.echo(json.dumps(json_safe(doc), allow_nan=False, indent=2))


@cli.command("score", epilog=EXIT_CODES_HELP)
@click.argument("meshes", nargs=-1, required=True, type=click.Path(dir_okay=True))
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document (schema-versioned).")
@click.option(
    "--texture-size", callback=_parse_size, metavar="WxH",
    help="Texture size for every texture (default: the image's size, else 1024x1024).",
)  # fmt: skip
@click.option("--uv-set", default=0, show_default=True, help="glTF TEXCOORD_n set to score.")
@click.option(
    "--domain", type=click.Choice(["auto", "unit", "udim", "bbox"]), default="auto",
    show_default=True,
    help="Texture domain: stored texture with wrapping UVs, UDIM tiles, or the UV bounding box.",
)  # fmt: skip
@click.option(
    "--density", type=float, metavar="RHO",
    help="Target texel density (texels per world unit): report the texture size it needs.",
)  # fmt: skip
@click.option("--pow2", is_flag=True, help="Round required texture sizes up to powers of two.")
@click.option(
    "--lattice", type=click.Choice(["rect", "hex"]), default="rect", show_default=True,
    help="Sampling lattice: the texel grid, or hexagonal samples.",
)  # fmt: skip
@click.option("--strict", is_flag=True, help="Zero-UV-area faces make M_inf infinite; defects exit 1.")
@click.option(
    "--per-face", "per_face", type=click.Path(dir_okay=False), metavar="OUT.npz|OUT.csv",
    help="Write per-face arrays; with several meshes, put {stem} in the name.",
)  # fmt: skip
@click.option("--fail-below", type=float, metavar="EFF", help="Exit 1 if efficiency_inf < EFF.")
@click.option("-q", "--quiet", is_flag=True, help="No notes or progress on stderr.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@click.option("--debug", is_flag=True, help="Re-raise internal errors with a traceback.")
def score_command(
    meshes, as_json, texture_size, uv_set, domain, density, pow2, lattice, strict, per_face,
    fail_below, quiet, no_progress, debug,
):  # fmt: skip
    """Score the UV layout of each MESH (OBJ, glTF/GLB, PLY).

    Prints, per file and per texture, the sampling requirements M_inf (worst
    case, exact lattice stretch) and M_2 (area-weighted), their lambda1
    bounds, M_p99, efficiencies (1 = isometric and fully packed), minimum
    isotropy, texel densities (texels per world unit), utilization and
    Sander's stretch norms, plus charts, fold-overs and degenerate faces.
    """
    from . import api
    from .errors import SampeffError
    from .io import write_atomic
    from .report import SCHEMA_VERSION, per_face_bytes

    if per_face and len(meshes) > 1 and "{stem}" not in per_face:
        raise click.UsageError("--per-face with several meshes needs {stem} in the file name")
    if per_face and os.path.splitext(per_face)[1].lower() not in (".npz", ".csv"):
        raise click.UsageError(f"--per-face: expected a .npz or .csv path, got {per_face!r}")
    err_console = _stderr_console()
    show = _show_progress(quiet, no_progress)
    reports, errors = [], []
    internal = False
    for path in meshes:
        try:
            if show:
                from rich.progress import Progress

                with Progress(console=err_console, transient=True) as bar:
                    task = bar.add_task(f"scoring {os.path.basename(path)}", total=5)
                    report = api.score_file(
                        path, uv_set=uv_set, texture_size=texture_size, domain=domain,
                        lattice=lattice, strict=strict, density=density, pow2=pow2,
                        per_face=bool(per_face),
                        progress=lambda done, total: bar.update(task, completed=done),
                    )  # fmt: skip
            else:
                report = api.score_file(
                    path, uv_set=uv_set, texture_size=texture_size, domain=domain,
                    lattice=lattice, strict=strict, density=density, pow2=pow2,
                    per_face=bool(per_face),
                )  # fmt: skip
            if per_face:
                out = per_face.replace("{stem}", os.path.splitext(os.path.basename(path))[0])
                suffix = os.path.splitext(out)[1].lower()
                write_atomic(out, per_face_bytes(report.face_arrays, suffix))
            reports.append(report)
        except (SampeffError, OSError) as err:
            errors.append(_error_entry(path, err))
            click.echo(f"sampeff: {_error_message(path, err)}", err=True)
        except Exception as err:  # a bug: report it, keep going unless --debug
            if debug:
                raise
            internal = True
            errors.append(_error_entry(path, err))
            click.echo(
                f"sampeff: internal error on {path}: {type(err).__name__}: {err} "
                "(re-run with --debug for the traceback)",
                err=True,
            )
    status = "error" if not reports else "partial" if errors else "ok"
    if as_json:
        _print_json(
            {
                "schema_version": SCHEMA_VERSION,
                "sampeff_version": __version__,
                "status": status,
                "results": [r.to_dict() for r in reports],
                "errors": errors,
            }
        )
    else:
        from .report import print_reports

        print_reports(reports, _stdout_console(), notes=not quiet)
    if internal:
        sys.exit(EXIT_INTERNAL)
    if errors:
        sys.exit(EXIT_INPUT)
    low = fail_below is not None and any(
        not (r.scores.efficiency_inf >= fail_below) for r in reports
    )
    defective = strict and any(
        r.defects["n_degenerate_uv"] or r.defects["n_foldovers"] for r in reports
    )
    if low or defective:
        sys.exit(EXIT_QUALITY)


def main(argv=None):
    """Entry point of the ``sampeff`` command (and ``python -m sampeff``)."""
    try:
        cli.main(args=argv, prog_name="sampeff", standalone_mode=True)
    except SystemExit as exc:
        code = exc.code
        if code is None:
            code = 0
        elif not isinstance(code, int):
            code = EXIT_USAGE
        return code
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
