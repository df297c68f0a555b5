"""``sampeff unwrap``, ``compare`` and ``rank``: new UV layouts and rankings of layouts."""

from __future__ import annotations

import contextlib
import os
import sys

import click

from ._common import (
    _RUN,
    EXIT_CODES_NO_GATE_HELP,
    EXIT_INPUT,
    EXIT_INTERNAL,
    EXIT_OK,
    _check_output,
    _check_suffix,
    _debug_option,
    _error_entry,
    _fail,
    _finite,
    _json_doc,
    _json_option,
    _parse_size,
    _print_json,
    _printable,
    _quiet_options,
    _refuse_overwrites,
    _root_option,
    _same_file,
    _show_progress,
    _stderr_console,
    _stdout_console,
)

# ---------------------------------------------------------------------------
# unwrap, compare, rank: new UV layouts and rankings of layouts

_METHOD_EXIT_HELP = EXIT_CODES_NO_GATE_HELP.replace(
    "bad input file (the others of a batch are still scored)",
    "bad input file, no method produced a layout",
)


def _parse_key_values(values, what="-O"):
    out = {}
    for item in values:
        key, eq, value = str(item).partition("=")
        if not eq or not key.strip():
            raise click.UsageError(f"{what}: expected KEY=VALUE, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def _list_methods(ctx, param, value):
    if not value or ctx.resilient_parsing:
        return
    from ..unwrap import DEFAULT_METHODS, METHODS, PACK_OPTIONS, method_options

    for name, m in METHODS.items():
        default = "" if name in DEFAULT_METHODS else "  (not in compare's default set)"
        click.echo(f"{name}  [{m.family}]  {m.summary}{default}")
        own = {k: v for k, v in method_options(name).items() if k not in PACK_OPTIONS}
        click.echo("    " + ", ".join(f"{k}={v}" for k, v in own.items()))
    click.echo("pack options (every method): " + ", ".join(f"{k}={v}" for k, v in PACK_OPTIONS.items()))
    ctx.exit(EXIT_OK)


def _html_option(func):
    """--html, on the commands that rank layouts."""
    return click.option("--html", "html_out", type=click.Path(dir_okay=False), metavar="OUT.html",
                        help="Also write an HTML page: the ranked table and each layout's UV "
                             "picture.")(func)  # fmt: skip


def _json_and_list_methods(func):
    """--json and --list-methods, as unwrap and compare have them."""
    func = click.option("--list-methods", is_flag=True, is_eager=True, expose_value=False,
                        callback=_list_methods,
                        help="List the methods and their options, then exit.")(func)  # fmt: skip
    return click.option("--json", "as_json", is_flag=True,
                        help="Print one JSON document (schema-versioned).")(func)  # fmt: skip


def _load_for_unwrap(path, uv_set, root):
    """The mesh to unwrap: a UVMesh, or ``(vertices, faces)`` of a file without UVs."""
    from .. import io as _io
    from ..errors import MissingUVError
    from ..mesh import check_coordinate_range

    try:
        mesh = _io.load_mesh(path, uv_set=uv_set, root=root)
    except MissingUVError:
        mesh = _io.load_geometry(path, root=root)
        check_coordinate_range(mesh[0], source=str(path))
    else:
        check_coordinate_range(mesh.vertices, source=mesh.source)
    return mesh


def _check_output_suffix(path):
    from ..io import WRITABLE_SUFFIXES

    suffix = os.path.splitext(path)[1].lower()
    if suffix not in WRITABLE_SUFFIXES:
        raise click.UsageError(
            f"-o: expected a {', '.join(WRITABLE_SUFFIXES)} file, got {path!r}"
        )


def _method_progress(show, err_console):
    """A rich progress display for method workers (or a no-op), and its callback."""
    import contextlib

    if not show:
        return contextlib.nullcontext(), None
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(
        TextColumn("{task.description}", markup=False), BarColumn(),
        TextColumn("{task.fields[state]}", markup=False),
        TimeElapsedColumn(), console=err_console, transient=True,
    )  # fmt: skip
    tasks = {}

    def tick(label, done, total):
        if label not in tasks:
            tasks[label] = bar.add_task(label, total=None, state="running")
        task = tasks[label]
        if done == total == 1:
            bar.update(task, total=1, completed=1, state="done")
        elif total:
            bar.update(task, total=total, completed=done)

    return bar, tick



def _print_ranking(ranking, quiet):
    from ..unwrap import ranking_lines, ranking_table

    console = _stdout_console()  # the tables fit 100 columns; piped, no line is wrapped
    console.print(ranking_table(ranking))
    for line in ranking_lines(ranking):
        console.print(line, markup=False)
    if not quiet:
        for e in ranking.entries:
            for note in e.notes:
                click.echo(_printable(f"note: {e.label}: {note}"), err=True)


def _safe_label(label):
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in label)


def _layout_outputs(option, path, atlas_image=True):
    """``(option, path)`` of every file :func:`_save_layout` may write for ``path``: the mesh,
    an OBJ's MTL, the atlas images (a ``*`` pattern: one or several)."""
    stem, suffix = os.path.splitext(os.fspath(path))
    out = [(option, os.fspath(path))]
    if suffix.lower() == ".obj":
        out.append((f"{option} (its material library)", stem + ".mtl"))
    tail = {".obj": ".png", ".ply": ".ply.png"}.get(suffix.lower())
    if atlas_image and tail:
        out.append((f"{option} (its atlas image)", f"{stem}_atlas*{tail}"))
    return out


def _save_layout(mesh, path, *, atlas_image=True):
    """Write an unwrapped mesh with its atlas image(s): :func:`sampeff.io.save_layout`."""
    from ..io import save_layout

    return save_layout(mesh, path, atlas_image=atlas_image)


@click.command("unwrap", epilog=_METHOD_EXIT_HELP)
@click.argument("mesh", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="Output mesh: .obj (+ .mtl), .glb or .ply.")  # fmt: skip
@click.option("-m", "--method", default="xatlas", show_default=True,
              help="Unwrapping method (see --list-methods).")  # fmt: skip
@click.option("-O", "--option", "options", multiple=True, metavar="KEY=VALUE",
              help="A method or pack option, e.g. -O padding=2 (repeatable).")  # fmt: skip
@click.option("--uv-set", type=click.IntRange(0), default=0, show_default=True,
              help="glTF TEXCOORD_n set to read.")
@click.option("--timeout", type=click.FloatRange(min=0), default=600.0, show_default=True,
              callback=lambda c, p, v: _finite(v),
              help="Seconds before the method's worker is killed (0: no limit).")  # fmt: skip
@click.option("--atlas-image/--no-atlas-image", default=True, show_default=True,
              help="Also write a blank W x H PNG per atlas, referenced by the material "
                   "(embedded in a .glb), so that the atlas size travels with the file.")  # fmt: skip
@_json_and_list_methods
@_quiet_options
@_debug_option
@_root_option
def unwrap_command(
    mesh, output, method, options, uv_set, timeout, atlas_image, as_json, quiet, no_progress, debug,
    root,
):  # fmt: skip
    """Write MESH with a new UV layout to OUTPUT: same geometry, new UVs, one atlas.

    The method runs in a worker process, so a crash inside a native library is
    reported, not fatal.  Every method's charts are packed by xatlas; the
    atlas is W x H texels (rarely square) and the UVs are normalized by each:
    a blank image of that size carries it: embedded in a .glb, beside the file
    for .obj (OUTPUT_atlas.png) and .ply (OUTPUT_atlas.ply.png); or, with
    --no-atlas-image, score the output with --texture-size WxH as printed.
    """
    from ..api import score_mesh
    from ..errors import InvalidOptionError
    from ..unwrap import resolve_options
    from ..unwrap._worker import run_isolated

    _check_output_suffix(output)
    _check_output("--output", output)
    _refuse_overwrites(_layout_outputs("--output", output, atlas_image), [mesh], root)
    opts = _parse_key_values(options)
    try:
        resolved = resolve_options(method, opts)
    except InvalidOptionError as err:
        raise click.UsageError(str(err)) from None
    err_console = _stderr_console()
    errors, results = [], []
    _RUN.partial, _RUN.current = (lambda: (results, errors)), mesh
    try:
        source = _load_for_unwrap(mesh, uv_set, root)
        try:  # options that depend on the mesh (texels_per_unit against its area)
            resolve_options(method, opts, mesh=source)
        except InvalidOptionError as err:
            raise click.UsageError(str(err)) from None
        bar, tick = _method_progress(_show_progress(quiet, no_progress), err_console)
        with bar:
            progress = None if tick is None else (lambda d, t: tick(method, d, t))
            out, info, seconds = run_isolated(
                source, method, timeout=timeout, progress=progress, **opts
            )
        written, images = _save_layout(out, output, atlas_image=atlas_image)
        report = score_mesh(out)
        w, h = info.atlas_size
        results.append({
            "source": str(mesh), "output": written, "method": method, "options": resolved,
            "time": seconds, "n_faces": out.n_faces, "n_charts": info.n_charts,
            "atlas_size": [w, h], "n_atlases": info.n_atlases,
            "n_fallback_charts": info.n_fallback_charts, "xatlas_scale": info.xatlas_scale,
            "notes": list(out.notes),
            "scores": report.scores.as_dict(), "defects": dict(report.defects),
        })  # fmt: skip
    except click.UsageError:
        raise
    except Exception as err:  # noqa: BLE001 - bad input, or a bug (re-raised with --debug)
        errors.append(_error_entry(mesh, err))
        if _fail(mesh, err, debug) == EXIT_INTERNAL:
            if as_json:
                _print_json(_json_doc("error", results, errors))
            sys.exit(EXIT_INTERNAL)
    if as_json:
        _print_json(_json_doc("ok" if results else "error", results, errors))
    elif results:
        from ..report import format_number

        r = results[0]
        s = r["scores"]
        carried = ", ".join(os.path.basename(p) for p in images) or "the image embedded in it"
        where = (
            f"its size carried by {carried}" if atlas_image
            else f"score it with --texture-size {w}x{h}"
        )  # fmt: skip
        click.echo(_printable(
            f"{r['output']}: {method} in {r['time']:.2f} s, {r['n_charts']} charts, atlas "
            f"{w}x{h} ({where}); efficiency_inf "
            f"{format_number(s['efficiency_inf'])}, efficiency_2 {format_number(s['efficiency_2'])}, "
            f"M_inf {format_number(s['M_inf'])}, utilization {format_number(s['utilization'])}"
        ))
        if not quiet:
            for note in r["notes"]:
                click.echo(_printable(f"note: {mesh}: {note}"), err=True)
    if errors:
        sys.exit(EXIT_INPUT)


def _compare_optimize_options(func):
    """compare's --optimize, --objective and --keep-shape."""
    func = click.option(
        "--keep-shape", is_flag=True,
        help="With --optimize: similarities only (painted textures keep their aspect).",
    )(func)  # fmt: skip
    func = click.option(
        "--objective", type=click.Choice(["p99", "inf", "2"]), default=None,
        help="With --optimize: the requirement to cut (default: the one --rank-by measures, "
        "inf for efficiency_inf; p99 for keys without one).",
    )(func)  # fmt: skip
    return click.option(
        "--optimize", "optimize_layouts", is_flag=True,
        help="Also rank each method's layout optimised by `sampeff optimize` "
        "(<method>+optimize): how much of its loss was packing and scale.",
    )(func)  # fmt: skip


def _compare_optimize_request(optimize_layouts, objective, keep_shape):
    """sampeff.compare's ``optimize`` from compare's options (None: not asked)."""
    if not optimize_layouts:
        if objective is not None or keep_shape:
            raise click.UsageError("--objective and --keep-shape: only with --optimize")
        return None
    return {"keep_shape": keep_shape, **({"objective": objective} if objective else {})}


@click.command("compare", epilog=_METHOD_EXIT_HELP)
@click.argument("mesh", type=click.Path(dir_okay=False))
@click.option("--methods", "methods", metavar="LIST",
              help="Comma-separated methods, each NAME or NAME:KEY=VALUE:...; 'all' for every "
                   "method (default: all but meshlab-iso, which is not deterministic).")  # fmt: skip
@click.option("-O", "--option", "options", multiple=True, metavar="KEY=VALUE",
              help="An option for every method that has it, e.g. -O padding=2 (repeatable).")  # fmt: skip
@click.option("--rank-by", default="efficiency_inf", show_default=True, metavar="KEY",
              help="Score to rank by: efficiency_inf, efficiency_2, M_inf, M_2, M_p99, "
                   "min_isotropy, density_min, density_p01, utilization, seam_length, n_charts, "
                   "n_foldovers, time, ...")  # fmt: skip
@click.option("--timeout", type=click.FloatRange(min=0), default=600.0, show_default=True,
              callback=lambda c, p, v: _finite(v),
              help="Seconds per method before its worker is killed (0: no limit).")  # fmt: skip
@click.option("-j", "--jobs", type=click.IntRange(1, 64), default=None,
              show_default="the CPUs",
              help="Methods run at once, each in its own process.")  # fmt: skip
@click.option("--uv-set", type=click.IntRange(0), default=0, show_default=True,
              help="glTF TEXCOORD_n set to read.")
@click.option("--strict", is_flag=True, help="Zero-UV-area faces make M_inf infinite.")
@click.option("--output-dir", type=click.Path(file_okay=False), metavar="DIR",
              help="Also write each layout as DIR/<mesh>.<method>.obj (+ its atlas PNG).")  # fmt: skip
@_html_option
@_compare_optimize_options
@_json_and_list_methods
@_quiet_options
@_debug_option
@_root_option
def compare_command(
    mesh, methods, options, rank_by, timeout, jobs, uv_set, strict, output_dir, html_out,
    optimize_layouts, objective, keep_shape, as_json, quiet, no_progress, debug, root,
):  # fmt: skip
    """Unwrap MESH with several methods and rank the layouts by their scores.

    Each method runs in its own worker process with a timeout: one that
    fails, crashes (the exit signal is reported) or hangs is listed as failed
    and the others go on.  All charts are packed by xatlas with the same
    pack options.  Rows are sorted by --rank-by (efficiency_inf by default:
    surface area over the texels needed for the layout's worst-case density,
    1 = isometric and fully packed); ties go to efficiency_2.
    """
    from ..errors import InvalidOptionError
    from ..unwrap import DEFAULT_METHODS, METHODS, RANK_KEYS, compare

    if rank_by not in RANK_KEYS:
        raise click.UsageError(f"--rank-by: expected one of {', '.join(RANK_KEYS)}, got {rank_by!r}")
    _check_suffix("--html", html_out, (".html", ".htm"))
    _check_output("--html", html_out)
    _check_output("--output-dir", output_dir, folder=True)
    if methods is None:
        specs = list(DEFAULT_METHODS)
    elif methods.strip() == "all":
        specs = list(METHODS)
    else:
        specs = [m for m in (x.strip() for x in methods.split(",")) if m]
        if not specs:
            raise click.UsageError("--methods: expected at least one method")
    opts = _parse_key_values(options)
    err_console = _stderr_console()
    try:
        from ..unwrap import method_specs

        labels = [spec[0] for spec in method_specs(specs, opts)]  # unknown: usage errors
    except InvalidOptionError as err:
        raise click.UsageError(str(err)) from None
    optimize = _compare_optimize_request(optimize_layouts, objective, keep_shape)
    if optimize is not None:
        from ..optimize.compare import OPTIMIZED_SUFFIX, optimized_ranking

        labels += [label + OPTIMIZED_SUFFIX for label in labels]
    stem = os.path.splitext(os.path.basename(mesh))[0]
    outputs = [("--html", html_out)] if html_out else []
    for label in labels if output_dir else ():
        name = os.path.join(output_dir, f"{stem}.{_safe_label(label)}.obj")
        outputs += _layout_outputs("--output-dir", name)
    _refuse_overwrites(outputs, [mesh], root)
    errors = []
    ranking = None
    _RUN.partial, _RUN.current = (lambda: ([], errors)), mesh
    try:
        source = _load_for_unwrap(mesh, uv_set, root)
        bar, tick = _method_progress(_show_progress(quiet, no_progress), err_console)
        with bar:
            ranking = compare(
                source, specs, options=opts, rank_by=rank_by, timeout=timeout, jobs=jobs,
                score_options={"strict": strict}, progress=tick, source=str(mesh),
            )  # fmt: skip
            if optimize is not None:
                ranking = optimized_ranking(ranking, optimize, score_options={"strict": strict},
                                            timeout=timeout, jobs=jobs, progress=tick)  # fmt: skip
    except Exception as err:  # noqa: BLE001 - bad input, or a bug (re-raised with --debug)
        errors.append(_error_entry(mesh, err))
        if _fail(mesh, err, debug) == EXIT_INTERNAL:
            if as_json:
                _print_json(_json_doc("error", [], errors))
            sys.exit(EXIT_INTERNAL)
    unwritten = False
    if ranking is not None and (output_dir or html_out):
        try:
            _write_ranking_outputs(ranking, stem, output_dir, html_out, strict=strict)
        except OSError as err:  # the outputs, not the mesh: the ranking stands
            unwritten = True
            target = err.filename or html_out or output_dir
            _fail(target, err, debug)
            errors.append(dict(_error_entry(target, err), code="write_failed"))
    failed = [] if ranking is None else [e for e in ranking.entries if e.status != "ok"]
    for e in failed:
        errors.append({"code": "method_failed", "path": str(mesh), "method": e.label,
                       "message": f"{e.label}: {e.reason}"})  # fmt: skip
    n_ok = 0 if ranking is None else len(ranking.entries) - len(failed)
    status = "error" if not n_ok else "partial" if failed or unwritten else "ok"
    if as_json:
        _print_json(_json_doc(status, [ranking.to_dict()] if ranking else [], errors))
    elif ranking is not None:
        _print_ranking(ranking, quiet)
    if not n_ok or unwritten:
        sys.exit(EXIT_INPUT)


@click.command("rank", epilog=EXIT_CODES_NO_GATE_HELP)
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--uv-set", "uv_sets", multiple=True, type=click.IntRange(0), metavar="N",
              help="UV set(s) to rank, repeatable (glTF TEXCOORD_N; default 0).")  # fmt: skip
@click.option("--rank-by", default="efficiency_inf", show_default=True, metavar="KEY",
              help="Score to rank by (see `sampeff compare --help`).")  # fmt: skip
@click.option("--texture-size", callback=_parse_size, metavar="WxH",
              help="Texture size for every layout (default: each image's size, else 1024x1024).")  # fmt: skip
@click.option("--strict", is_flag=True, help="Zero-UV-area faces make M_inf infinite.")
@_html_option
@_json_option
@_quiet_options
@_debug_option
@_root_option
def rank_command(
    files, uv_sets, rank_by, texture_size, strict, html_out, as_json, quiet, no_progress, debug,
    root,
):  # fmt: skip
    """Rank existing UV layouts of one mesh: several FILES, or several UV sets.

    Every layout must have the geometry of the first one (same triangles,
    positions matched within float32 rounding); a file that does not, or
    cannot be read, is refused with the reason and the others are ranked.
    """
    from ..api import load
    from ..unwrap import RANK_KEYS, check_same_geometry, rank_layouts

    if rank_by not in RANK_KEYS:
        raise click.UsageError(f"--rank-by: expected one of {', '.join(RANK_KEYS)}, got {rank_by!r}")
    _check_suffix("--html", html_out, (".html", ".htm"))
    _check_output("--html", html_out)
    _refuse_overwrites([("--html", html_out)] if html_out else [], files, root)
    for i, a in enumerate(files):  # one layout twice would tie with itself
        for b in files[:i]:
            if _same_file(a, b):
                raise click.UsageError(f"{a} is given twice (as {b})")
    sets = list(uv_sets) or [0]
    if len(set(sets)) < len(sets):
        raise click.UsageError(f"--uv-set: a set is given twice: {', '.join(map(str, sets))}")
    layouts, labels, errors = [], [], []
    _RUN.partial = lambda: ([], errors)
    internal = False
    for path in files:
        _RUN.current = path
        for n in sets:
            label = path if len(sets) == 1 else f"{path} [uv {n}]"
            try:
                m = load(path, uv_set=n, root=root)
                if layouts:
                    check_same_geometry(layouts[0], m)
                layouts.append(m)
                labels.append(label)
            except Exception as err:  # noqa: BLE001 - bad input, or a bug (re-raised with --debug)
                internal |= _fail(path, err, debug) == EXIT_INTERNAL
                errors.append(_error_entry(path, err))
    ranking = None
    _RUN.current = None
    if layouts:
        ranking = rank_layouts(
            layouts, labels, rank_by=rank_by,
            score_options={"strict": strict, "texture_size": texture_size},
        )  # fmt: skip
        if html_out:
            try:
                _write_ranking_outputs(ranking, None, None, html_out, strict=strict,
                                       texture_size=texture_size)  # fmt: skip
            except OSError as err:  # the page, not the layouts: the ranking stands
                _fail(html_out, err, debug)
                errors.append(dict(_error_entry(html_out, err), code="write_failed"))
    status = "error" if ranking is None else "partial" if errors else "ok"
    if as_json:
        _print_json(_json_doc(status, [ranking.to_dict()] if ranking else [], errors))
    elif ranking is not None:
        _print_ranking(ranking, quiet)
    if internal:
        sys.exit(EXIT_INTERNAL)
    if errors:
        sys.exit(EXIT_INPUT)


def _write_ranking_outputs(ranking, stem, output_dir, html_out, **score_options):
    """Write a ranking's layouts (``output_dir``: ``<stem>.<label>.obj`` with MTL and atlas
    images) and its HTML page, all together or none; print the page's path on stderr."""
    from ..io import layout_writers, write_staged

    writers = []
    created = output_dir is not None and not os.path.isdir(output_dir)
    if output_dir:
        os.makedirs(output_dir, exist_ok=True)
        for e in ranking.entries:
            if e.mesh is not None:
                name = os.path.join(output_dir, f"{stem}.{_safe_label(e.label)}.obj")
                layout_writers(e.mesh, name, stage=writers)
    if html_out:
        from ..viz.html import ranking_page

        page = ranking_page(ranking, **score_options).encode("utf-8")
        writers.append((os.path.abspath(html_out), lambda fh: fh.write(page)))
    try:
        write_staged(writers)
    except BaseException:
        if created:
            with contextlib.suppress(OSError):
                os.rmdir(output_dir)
        raise
    if html_out:
        click.echo(_printable(os.path.abspath(html_out)), err=True)
