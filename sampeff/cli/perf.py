"""``sampeff bench`` and ``sampeff tradeoff``: timings, and the cheaper ways to the scores."""

from __future__ import annotations

import sys

import click

from ._common import (
    _RUN,
    EXIT_CODES_NO_GATE_HELP,
    _debug_option,
    _error_entry,
    _error_message,
    _fail,
    _json_doc,
    _parse_size,
    _print_json,
    _quiet_options,
    _root_option,
)

# --------------------------------------------------------------------------- performance


@click.command("bench")
@click.option(
    "--sizes", default="10k,100k,1m,4m", show_default=True, metavar="LIST",
    help="Triangle counts of the generated meshes (k = thousand, m = million).",
)  # fmt: skip
@click.option(
    "--formats", default="obj,glb,ply", show_default=True, metavar="LIST",
    help="File formats to write and read.",
)  # fmt: skip
@click.option("--repeat", type=click.IntRange(min=1), default=5, show_default=True,
              help="Runs per measurement (median, min, max).")  # fmt: skip
@click.option(
    "--dir", "folder", type=click.Path(file_okay=False), default=None, metavar="DIR",
    help="Folder of the generated files, reused between runs (default: $TMPDIR/sampeff-bench).",
)  # fmt: skip
@click.option(
    "--small", type=click.Path(dir_okay=False, exists=True), metavar="MESH",
    help="Small file for the start-up comparison with python -c 'import trimesh; "
    "trimesh.load(...)' (default: the smallest generated OBJ).",
)  # fmt: skip
@click.option("--no-kernel", is_flag=True, help="Skip the kernel comparison (numpy, C).")
@click.option("--no-first-run", is_flag=True, help="Skip the empty-cache (JIT) measurement.")
@click.option("--no-one-thread", is_flag=True,
              help="Skip the stages on one thread (SAMPEFF_THREADS=1) against all threads.")
@click.option("--json", "as_json", is_flag=True, help="Print the measurements as one JSON document.")
@_quiet_options
@_debug_option
def bench_command(
    sizes, formats, repeat, folder, small, no_kernel, no_first_run, no_one_thread, as_json, quiet,
    no_progress, debug,
):  # fmt: skip
    """Time sampeff on generated seamed meshes, stage by stage, against trimesh and naive numpy.

    Writes each mesh (UV charts, some mirrored, v and vt indexed apart) as OBJ,
    GLB and PLY once, then measures in fresh processes: `sampeff score` end to
    end with its peak memory (ru_maxrss), each stage, trimesh.load(process=False)
    on the same files, and the per-face kernel against a naive numpy version and
    a C loop (gcc), and the stages again on one thread.  Medians of --repeat
    runs; noisy on a loaded machine (the load average is recorded).
    """
    from ..perf import bench

    try:
        size_list = bench.parse_sizes(sizes)
    except ValueError as err:
        raise click.BadParameter(str(err), param_hint="--sizes") from None
    fmt_list = [f.strip().lower() for f in formats.split(",") if f.strip()]
    bad = [f for f in fmt_list if f not in bench.FORMATS]
    if bad or not fmt_list:
        raise click.BadParameter(
            f"expected some of {', '.join(bench.FORMATS)}, got {formats!r}", param_hint="--formats"
        )
    if small is not None:  # before the long runs: the start-up comparison must score it
        from ..api import load
        from ..errors import SampeffError

        try:
            load(small)
        except (SampeffError, OSError) as err:
            raise click.BadParameter(_error_message(small, err), param_hint="--small") from None
    say = None if quiet or no_progress else (lambda text: click.echo(f"bench: {text}", err=True))
    try:
        doc = bench.run_benchmark(
            size_list, fmt_list, repeat=repeat, folder=folder or bench.DEFAULT_FOLDER,
            kernel=not no_kernel, first_run=not no_first_run, one_thread=not no_one_thread,
            small=small, progress=say,
        )  # fmt: skip
    except Exception as err:  # noqa: BLE001 - a folder it cannot write (3), or a bug (4)
        code = _fail(folder or bench.DEFAULT_FOLDER, err, debug)
        if as_json:
            _print_json(_json_doc("error", [], [_error_entry(folder or "bench", err)]))
        sys.exit(code)
    if as_json:
        _print_json(doc)
    else:
        click.echo(bench.format_tables(doc))


@click.command("tradeoff", epilog=EXIT_CODES_NO_GATE_HELP.replace(  # one mesh, nothing written
    " (the others of a batch are still scored), or an output\n     that could not be written", ""))
@click.argument("mesh", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True,
              help="Print the rows as one JSON document (with status and errors, as score's).")
@click.option("--repeat", type=click.IntRange(min=1), default=5, show_default=True,
              help="Timed runs per method (median).")  # fmt: skip
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the face samples.")
@click.option("--texture-size", callback=_parse_size, metavar="WxH",
              help="Texture size for every texture (default: the image's size, else 1024x1024).")
@click.option("--uv-set", type=click.IntRange(0), default=0, show_default=True,
              help="glTF TEXCOORD_n set to use.")
@click.option("--lattice", type=click.Choice(["rect", "hex"]), default="rect", show_default=True,
              help="Sampling lattice.")  # fmt: skip
@_quiet_options
@_debug_option
@_root_option
def tradeoff_command(
    mesh, as_json, repeat, seed, texture_size, uv_set, lattice, quiet, no_progress, debug, root,
):  # fmt: skip
    """Time and error of the cheaper ways to MESH's requirements, against exact float64.

    Rows: exact Gamma vs the lambda1 bound, the early-exit exact L-inf, float32
    vs float64, and M_2 from a random 1% and 10% of the faces (--seed) with a
    95% confidence interval.  Each row's time is the per-face pass alone (median
    of --repeat runs); its error is relative to the exact float64 result.

    The interval is the normal one: the estimate +- 1.96 standard errors of the
    ratio estimator, its lower end clipped at 0 (M_2 is never negative).  A
    sampled row needs at least 30 faces in its sample (1% of 3000 faces, 10% of
    300): below that it gives no value, only the reason (JSON: null and
    "reason").  A sample whose faces all have the same stretch gives its value
    but no interval: its zero spread says nothing about the faces not sampled.
    """
    _RUN.current = mesh
    try:
        from .. import api
        from ..perf import tradeoff

        uv_mesh = api.load(mesh, uv_set=uv_set, root=root)
        doc = tradeoff.tradeoff_rows(uv_mesh, repeat=repeat, texture_size=texture_size,
                                     lattice=lattice, seed=seed)  # fmt: skip
    except Exception as err:  # noqa: BLE001 - sorted into input and internal errors
        code = _fail(mesh, err, debug)
        if as_json:  # one document all the same, as score --json prints
            _print_json(_json_doc("error", [], [_error_entry(mesh, err)]))
        sys.exit(code)
    if as_json:
        head = _json_doc("ok", [], [])
        del head["results"]  # the rows are the document's own keys
        _print_json({**head, **doc})
    else:
        click.echo(tradeoff.format_tradeoff(doc))
