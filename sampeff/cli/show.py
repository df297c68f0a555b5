"""``sampeff show`` and ``sampeff report``: pictures of a scored mesh, an HTML page of several."""

from __future__ import annotations

import os
import sys

import click

from ._common import (
    _PICTURE_METRICS,
    _RUN,
    EXIT_CODES_NO_GATE_HELP,
    EXIT_OK,
    _check_output,
    _check_suffix,
    _error_entry,
    _fail,
    _json_doc,
    _json_option,
    _parse_size,
    _print_json,
    _printable,
    _quiet_options,
    _refuse_overwrites,
    _scoring_options,
    _show_progress,
    _stage_progress,
)


def _picture_options(func):
    """Options that ``show`` and ``report`` share: the scoring options, 3D up axis, DPI."""
    options = [
        click.option(
            "--up", type=click.Choice(["y", "z"]), default="y", show_default=True,
            help="Up axis of the mesh, for the 3D views.",
        ),
        click.option(
            "--dpi", type=click.FloatRange(min=10, max=1200), default=100.0, show_default=True,
            help="Pixels per inch: scales text and lines against the picture size.",
        ),
    ]  # fmt: skip
    for option in reversed(options):
        func = option(func)
    return _scoring_options(func)


def _load_and_score(path, uv_set, root, **options):
    """``(mesh, report)`` with per-face arrays, the load time in the report's timings."""
    from .. import api

    return api.load_and_score(path, uv_set=uv_set, root=root, per_face=True, **options)



#: picture sides accepted by show --size (pixels): legible panels, and a PNG that fits memory
_PICTURE_MIN, _PICTURE_MAX = 100, 16384


@click.command("show", epilog=EXIT_CODES_NO_GATE_HELP)
@click.argument("mesh", type=click.Path(dir_okay=False))
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), metavar="OUT.png",
    help="Picture to write (default: MESH's name + the metric, .png, in the current folder).",
)  # fmt: skip
@click.option(
    "--metric", type=click.Choice(list(_PICTURE_METRICS)), default="gamma", show_default=True,
    help="Face colours: stretch relative to the median, texel density, isotropy, "
    "fold-overs, or charts.",
)  # fmt: skip
@click.option(
    "--view", type=click.Choice(["uv", "3d", "both"]), default="both", show_default=True,
    help="UV layout (one square per texture or UDIM tile), 3D views, or both.",
)  # fmt: skip
@click.option(
    "--size", callback=_parse_size, metavar="WxH",
    help="Picture size in pixels, 100 to 16384 a side (default: 1200 wide, as tall as the "
    "panels need).",
)  # fmt: skip
@click.option("--no-histogram", is_flag=True, help="Leave out the density histogram.")
@click.option(
    "--export-colored", type=click.Path(dir_okay=False), metavar="OUT.ply|OUT.glb",
    help="Also write the mesh with the metric's colours as face colours (PLY) or vertex "
    "colours split per face (GLB), for viewing in other tools.",
)  # fmt: skip
@_json_option
@_quiet_options
@_picture_options
def show_command(
    mesh, output, metric, view, size, no_histogram, export_colored, as_json, quiet, no_progress,
    texture_size, uv_set, domain, lattice, strict, up, dpi, debug, root,
):  # fmt: skip
    """Draw the UV layout and 3D views of MESH coloured by a metric.

    Faces are filled on a perceptual colour map (log scale where the values
    span a decade); fold-overs are magenta, degenerate faces red (crosses in
    UV where they have no area), the worst faces ringed in cyan.  The
    picture also has a histogram of texel density over surface area.  Prints
    the path of each file written (the picture, then the coloured mesh).
    """
    _check_suffix("--output", output, (".png",))
    _check_suffix("--export-colored", export_colored, (".ply", ".glb"))
    if output is None:
        output = f"{os.path.splitext(os.path.basename(mesh))[0]}-{metric}.png"
    _check_output("--output", output)
    _check_output("--export-colored", export_colored)
    outputs = [("--output", output)]
    if export_colored:
        outputs.append(("--export-colored", export_colored))
        if export_colored.lower().endswith(".obj"):  # pragma: no cover - refused above
            outputs.append(("--export-colored", os.path.splitext(export_colored)[0] + ".mtl"))
    _refuse_overwrites(outputs, [mesh], root)
    if size is not None and not (_PICTURE_MIN <= min(size) and max(size) <= _PICTURE_MAX):
        raise click.BadParameter(
            f"expected {_PICTURE_MIN} to {_PICTURE_MAX} pixels a side, got {size[0]}x{size[1]}",
            param_hint="--size",
        )
    _RUN.current = mesh
    try:
        import dataclasses

        from ..io import mesh_writers, write_staged
        from ..viz import render

        with _stage_progress(_show_progress(quiet, no_progress),
                             f"scoring {os.path.basename(mesh)}", 5) as tick:  # fmt: skip
            uv_mesh, report = _load_and_score(
                mesh, uv_set, root, texture_size=texture_size, domain=domain, lattice=lattice,
                strict=strict, progress=tick,
            )  # fmt: skip
        fig = render.show_figure(
            uv_mesh, report, metric=metric, view=view, up=up, size=size, dpi=dpi,
            histogram=not no_histogram,
        )  # fmt: skip
        png = render.png_bytes(fig)
        writers = [(os.path.abspath(output), lambda fh: fh.write(png))]
        if export_colored:
            # no texture images: viewers would multiply them with the colours
            plain = tuple(dataclasses.replace(t, image=None) for t in uv_mesh.textures)
            colors = render.metric_field(report, metric).colors
            writers += mesh_writers(uv_mesh.replace(textures=plain), export_colored,
                                    face_colors=colors)  # fmt: skip
        write_staged(writers)  # the picture and the coloured mesh together, or neither
        written = [os.path.abspath(output)] + ([os.path.abspath(export_colored)]
                                               if export_colored else [])  # fmt: skip
        if as_json:
            _print_json(_json_doc("ok", [{"source": str(mesh), "metric": metric, "view": view,
                                          "outputs": written}], []))  # fmt: skip
        else:
            for path in written:
                click.echo(_printable(path))
        if not quiet:
            for note in report.notes:
                click.echo(_printable(f"note: {mesh}: {note}"), err=True)
    except Exception as err:  # noqa: BLE001 - sorted into input and internal errors
        code = _fail(mesh, err, debug)
        if as_json:
            _print_json(_json_doc("error", [], [_error_entry(mesh, err)]))
        sys.exit(code)


@click.command("report", epilog=EXIT_CODES_NO_GATE_HELP)
@click.argument("meshes", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), metavar="OUT.html", required=True,
    help="HTML page to write (self-contained: pictures are embedded).",
)  # fmt: skip
@click.option(
    "--metric", "metrics", type=click.Choice(list(_PICTURE_METRICS)), multiple=True,
    help="Metric of a picture per mesh; repeat for several (default: gamma and density).",
)  # fmt: skip
@click.option("--title", default="sampeff report", show_default=True, help="Page title.")
@_json_option
@_quiet_options
@_picture_options
def report_command(
    meshes, output, metrics, title, as_json, quiet, no_progress, texture_size, uv_set, domain,
    lattice, strict, up, dpi, debug, root,
):  # fmt: skip
    """Write one HTML page about each MESH: scores, pictures, worst faces, charts.

    The score table lists every score per texture domain; each mesh gets its
    pictures (UV layout, 3D views, density histogram), its defects, its worst
    faces and its charts sorted worst first.  A mesh that cannot be read is
    listed under Errors and the others are still reported (exit code 3).
    """
    import dataclasses

    from .. import __version__ as version
    from ..io import write_atomic
    from ..viz import html, render

    _check_suffix("--output", output, (".html", ".htm"))
    _check_output("--output", output)
    _refuse_overwrites([("--output", output)], meshes, root)
    metrics = metrics or ("gamma", "density")
    entries, errors, code = [], [], EXIT_OK
    _RUN.partial = lambda: ([], errors)
    show = _show_progress(quiet, no_progress)
    for path in meshes:
        _RUN.current = path
        try:
            with _stage_progress(show, f"scoring {os.path.basename(path)}", 5) as tick:
                uv_mesh, report = _load_and_score(
                    path, uv_set, root, texture_size=texture_size, domain=domain,
                    lattice=lattice, strict=strict, progress=tick,
                )  # fmt: skip
            pictures = []
            for k, metric in enumerate(metrics):
                fig = render.show_figure(
                    uv_mesh, report, metric=metric, up=up, dpi=dpi, histogram=k == 0
                )
                caption = f"{metric}: {_PICTURE_METRICS[metric]}"
                pictures.append(html.Picture(render.png_bytes(fig), caption))
            # the page needs the tables only: let the per-face arrays go
            report = dataclasses.replace(report, face_metrics=None, face_arrays=None)
            entries.append(html.PageEntry(report, pictures))
            if not quiet:
                for note in report.notes:
                    click.echo(_printable(f"note: {path}: {note}"), err=True)
        except Exception as err:  # noqa: BLE001 - sorted into input and internal errors
            code = max(code, _fail(path, err, debug))
            errors.append(_error_entry(path, err))
    _RUN.current = None
    page = html.report_page(entries, title=title, errors=errors, generator=f"sampeff {version}")
    written = write_atomic(output, page)
    if as_json:
        status = "error" if not entries else "partial" if errors else "ok"
        _print_json(_json_doc(status, [{"output": written, "sources": [e.report.source
                                                                       for e in entries]}],
                              errors))  # fmt: skip
    else:
        click.echo(_printable(written))
    if code:
        sys.exit(code)
