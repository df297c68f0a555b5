"""``sampeff bake-test``: parse the options, run :func:`sampeff.bake.bake_test`, print it."""

from __future__ import annotations

import contextlib
import os
import sys

import click

from . import EXIT_USAGE
from ._common import (
    EXIT_CODES_NO_GATE_HELP,
    _check_output,
    _check_suffix,
    _debug_option,
    _error_entry,
    _fail,
    _finite,
    _json_doc,
    _parse_size,
    _print_json,
    _quiet_options,
    _show_progress,
    _stderr_console,
    _stdout_console,
)

__all__ = ["bake_test_command"]


def _parse_texels(ctx, param, value):
    if value is None:
        return None
    out = []
    for item in value.split(","):
        item = item.strip().replace("_", "")
        if not item.isdigit() or int(item) < 1:
            raise click.BadParameter(
                f"expected positive texel counts, e.g. 65536,262144, got {value!r}"
            )
        out.append(int(item))
    return out


def _parse_sizes(ctx, param, value):
    if value is None:
        return None
    return [_parse_size(ctx, param, item.strip()) for item in value.split(",")]


@contextlib.contextmanager
def _progress(show, description):
    """A transient progress bar on stderr, refreshed by its ``progress(done, total)``."""
    if not show:
        yield None
        return
    from rich.markup import escape
    from rich.progress import Progress

    with Progress(console=_stderr_console(), transient=True, auto_refresh=False) as bar:
        task = bar.add_task(escape(description), total=None)
        bar.refresh()

        def step(done, total):
            bar.update(task, completed=done, total=total)
            bar.refresh()

        yield step


def _format(x, digits=4):
    from ..report import format_number

    return format_number(x, digits)


def _print_result(result, quiet):
    from rich.table import Table

    console = _stdout_console()
    console.print(
        f"{result.source}: {result.n_faces} faces; signal {result.signal} ({result.n_waves} "
        f"plane waves), band limit f = {_format(result.frequency)} cycles per world unit "
        f"({result.frequency_source}); {result.filter} filter; {result.points} points over "
        f"{result.realizations} realization{'s' * (result.realizations > 1)}"
    )
    s = result.scores
    console.print(
        f"scores: M_inf {_format(s['M_inf'])}  M_inf_bound {_format(s['M_inf_bound'])}  "
        f"M_2 {_format(s['M_2'])}  M_2_bound {_format(s['M_2_bound'])}  "
        f"M_bilinear {_format(s['M_bilinear'])}"
    )
    table = Table(show_edge=False, pad_edge=False)
    for col in ("texels", "size", "seams", "k", "rms", "p99.9", "max", "replaced",
                "ρ(f·Γ)", "ρ(f·λ1)", "ρ(f·σ_rms)"):  # fmt: skip
        table.add_column(col, justify="left" if col in ("size", "seams") else "right")
    for e in result.entries:
        c = e.face_correlations
        table.add_row(
            str(e.texels), ", ".join(f"{w}x{h}" for w, h in e.size), e.seams, _format(e.k, 3),
            _format(e.rms_error, 3), _format(e.p999_error, 3), _format(e.max_error, 3),
            "-" if e.replaced_share is None else f"{100 * e.replaced_share:.2f}%",
            _format(c["gamma"], 2), _format(c["lambda1"], 2), _format(c["rms_singular"], 2),
        )  # fmt: skip
    console.print(table)
    pred = result.entries[0].predicted_texels
    console.print(
        "predicted texels (N = (2f)²·M): "
        + "  ".join(f"{name} {_format(n, 4)}" for name, n in pred.items())
    )
    console.print(
        "k = texels / the M_inf prediction; errors are absolute on a unit-RMS signal; "
        "ρ: rank correlation of per-face RMS error with the per-face predictor"
    )
    if not quiet:
        for note in result.notes:
            click.echo(f"note: {result.source}: {note}", err=True)


@click.command("bake-test", epilog=EXIT_CODES_NO_GATE_HELP)
@click.argument("mesh", type=click.Path(dir_okay=False))
@click.option(
    "--frequency", type=float, metavar="F", callback=lambda c, p, v: _finite(v, positive=True),
    help="Band limit, cycles per world unit (default: the limit M_inf says the smallest size "
    "holds everywhere, ½·√(N/M_inf)).",
)  # fmt: skip
@click.option(
    "--texels", callback=_parse_texels, metavar="N1,N2,...",
    help="Total texel counts to test; every texture is scaled together, keeping its aspect.",
)  # fmt: skip
@click.option(
    "--sizes", callback=_parse_sizes, metavar="WxH,...",
    help="Texture sizes to test (every texture gets each size).  Default: the layout's "
    "texel count (at most 256x256 texels) times 1, 4, 16, 64; with --frequency, "
    "k·(2f)²·M_inf texels for k = 1, 4, 16, 64.",
)  # fmt: skip
@click.option(
    "--signal", type=click.Choice(["waves", "broad", "noise"]), default="waves",
    show_default=True,
    help="64 plane waves: all at |k| = f, |k| uniform in [0, f], or band-limited Gaussian "
    "noise (k uniform in the ball |k| <= f, Rayleigh amplitudes).",
)  # fmt: skip
@click.option(
    "--seams", type=click.Choice(["ideal", "dilate", "both"]), default="both",
    show_default=True,
    help="ideal: faces continued beyond their edges (what the theory models); dilate: a "
    "baker's gutter (what a bake looks like).",
)  # fmt: skip
@click.option(
    "--filter", "filter_", type=click.Choice(["bilinear", "bicubic", "lanczos"]),
    default="bilinear", show_default=True, help="Reconstruction filter.",
)  # fmt: skip
@click.option("--points", type=click.IntRange(1), default=10**6, show_default=True,
              help="Sample points on the surface, in all.")  # fmt: skip
@click.option("--realizations", type=click.IntRange(1, 1000), default=4, show_default=True,
              help="Signal realizations the points are pooled over.")  # fmt: skip
@click.option("--seed", type=click.IntRange(0), default=0, show_default=True,
              help="Seed of the signals and the points.")
@click.option("--gutter", type=click.IntRange(0, 4096), default=16, show_default=True,
              help="Texels of dilation around the charts (dilate seams).")  # fmt: skip
@click.option("--uv-set", type=click.IntRange(0), default=0, show_default=True,
              help="glTF TEXCOORD_n set to bake into.")
@click.option("--json", "as_json", is_flag=True,
              help="Print one JSON document (schema-versioned).")  # fmt: skip
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), metavar="OUT.png",
    help="Also draw the errors: against texels with the predicted sizes, per face against "
    "f·Γ, f·λ1, f·σ_rms, and on the layout and the surface beside Γ.",
)  # fmt: skip
@_quiet_options
@_debug_option
def bake_test_command(
    mesh, frequency, texels, sizes, signal, seams, filter_, points, realizations, seed, gutter,
    uv_set, as_json, output, quiet, no_progress, debug,
):  # fmt: skip
    """Bake a band-limited signal into MESH's layout, read it back, and measure the error.

    The signal (unit RMS, band limit f) is point-sampled at the texel centres
    of each texture at every size of a sweep, read back at random points of
    the surface through the UVs with the filter, and compared with the exact
    signal: RMS, 99.9th percentile and maximum error, per face and in all,
    beside the texel counts the scores predict, N = (2f)²·M.
    """
    from ..errors import InvalidOptionError

    if texels is not None and sizes is not None:
        raise click.UsageError("--texels and --sizes: give one or the other")
    _check_suffix("--output", output, (".png",))
    _check_output("--output", output)
    seam_modes = ("ideal", "dilate") if seams == "both" else (seams,)
    show = _show_progress(quiet, no_progress)
    try:
        from .. import api
        from ..bake import bake_test

        uv_mesh = api.load(mesh, uv_set=uv_set)
        with _progress(show, f"bake test of {os.path.basename(mesh)}") as tick:
            result = bake_test(
                uv_mesh, frequency=frequency, texels=texels, sizes=sizes, signal=signal,
                seams=seam_modes, filter=filter_, points=points, realizations=realizations,
                seed=seed, gutter=gutter, progress=tick,
            )  # fmt: skip
        written = None
        if output:
            from ..bake._picture import bake_figure
            from ..io import write_atomic
            from ..viz.render import png_bytes

            written = write_atomic(output, png_bytes(bake_figure(uv_mesh, result)))
    except InvalidOptionError as err:  # an option that does not fit this mesh
        if as_json:
            _print_json(_json_doc("error", [], [_error_entry(mesh, err)]))
        click.echo(f"sampeff: {err}", err=True)
        sys.exit(EXIT_USAGE)
    except Exception as err:  # noqa: BLE001 - sorted into input and internal errors
        code = _fail(mesh, err, debug)
        if as_json:
            _print_json(_json_doc("error", [], [_error_entry(mesh, err)]))
        sys.exit(code)
    if as_json:
        _print_json(_json_doc("ok", [result.to_dict()], []))
    else:
        _print_result(result, quiet)
    if written:
        click.echo(f"wrote {written}", err=True)

