"""``sampeff optimize``: parse, call :func:`sampeff.optimize.optimize`, write, format.

The output set (the mesh, an OBJ's MTL, the atlas images, the picture) is
known before any work; none of it may be the input or a file the input
references (its MTL libraries, its texture images, its buffers), and it is
written all or nothing (:func:`sampeff.io.layout_writers` and
:func:`sampeff.io.write_staged`, as ``unwrap`` writes).  The figures printed under
``after`` are those of the written file, scored as ``sampeff score`` scores
it.
"""

from __future__ import annotations

import math
import os
import re
import sys

import click

from . import _common as _cli
from .unwrap import _check_output_suffix, _layout_outputs

__all__ = ["optimize_command"]

_OBJECTIVE_HELP = (
    "Requirement to cut: M_p99 (equal 99th-percentile stretch on every chart; robust to "
    "slivers), M_inf (equal worst stretch) or M_2 (the L2 optimum)."
)

#: rows of the before/after table: (score key, label)
_ROWS = (
    ("M_inf", "M_inf"),
    ("M_2", "M_2"),
    ("M_p99", "M_p99"),
    ("efficiency_inf", "efficiency_inf"),
    ("efficiency_2", "efficiency_2"),
    ("min_isotropy", "min_isotropy"),
    ("utilization", "utilization"),
    ("density_min", "density_min (texels/unit)"),
    ("density_p01", "density_p01"),
    ("required_texels", "texels for --density"),
)


def _parse_lock(ctx, param, value):
    if value is None:
        return None
    items = []
    for word in value.split(","):
        word = word.strip()
        if not word:
            continue
        items.append(int(word) if re.fullmatch(r"\d+", word) else word)
    if not items:
        raise click.BadParameter(f"expected chart ids or material names, got {value!r}")
    return items


def _write_all(optimized, output, picture_bytes, picture):
    """Write the layout (and the picture) together: all files appear, or none."""
    from ..io import layout_writers, write_staged

    writers = []
    written, images = layout_writers(optimized, output, stage=writers)
    if picture is not None:
        writers.append((os.path.abspath(picture), lambda fh: fh.write(picture_bytes)))
    write_staged(writers)
    return os.path.abspath(os.fspath(written)), [os.path.abspath(os.fspath(p)) for p in images]


def _written_textures(doc, report):
    """Each texture's figures after, from the written file's report (a glTF file stores
    float32 UVs: a sliver's stretch can move with them, and a note says so)."""
    from ..report import format_number

    if any(tr.tile is not None for tr in report.textures):
        return
    by_name = {}
    for tr in report.textures:
        by_name.setdefault(tr.name, []).append(tr)
    score = doc["score"]
    for t in doc["textures"]:
        found = by_name.get(t["name"], [])
        if len(found) != 1:
            continue
        tr = found[0]
        value = getattr(tr.scores, score)
        if not math.isclose(value, t["after"], rel_tol=1e-2) and not t["kept_input"]:
            doc["notes"].append(
                f"texture {t['name']!r}: {score} {format_number(value)} as written against "
                f"{format_number(t['after'])} before writing: the file stores its UVs in "
                "float32 and a sliver's stretch moved with the rounding (.obj and .ply "
                "keep the UVs exact)"
            )
        t["after"] = value
        t["utilization_after"] = tr.scores.utilization
        t["size_after"] = list(tr.size)


def _print_text(result, quiet):
    from rich.table import Table

    from ..report import format_number

    console = _cli._stdout_console()
    info = result["info"]
    table = Table(title=f"{result['source']} -> {result['output']}", title_justify="left")
    table.add_column("score")
    table.add_column("before", justify="right")
    table.add_column("after", justify="right")
    table.add_column("after / before", justify="right")
    for key, label in _ROWS:
        b, a = info["before"].get(key), info["after"].get(key)
        if b is None and a is None:
            continue
        ratio = a / b if isinstance(a, float | int) and isinstance(b, float | int) and b else None
        mark = " *" if key == info["score"] else ""
        table.add_row(label + mark, format_number(b), format_number(a),
                      format_number(ratio, 3) if ratio is not None else "-")  # fmt: skip
    console.print(table)
    s = info["score"]
    for t in info["textures"]:
        sizes = f"{t['size_before'][0]}x{t['size_before'][1]} -> " + (
            f"{t['size_after'][0]}x{t['size_after'][1]}" if t["size_after"] else "-")  # fmt: skip
        kept = "; the input layout is kept" if t["kept_input"] else ""
        tried = ", ".join(
            f"{c['transform']} {format_number(c['after'])}"
            for c in t.get("candidates", [])
            if c["after"] is not None
        )
        if t.get("transform", info["transform"]) != info["transform"]:
            kept += f"; {t['transform']} maps packed best ({tried})"
        elif len(t.get("candidates", [])) > 1:
            kept += f"; packed: {tried}"
        console.print(
            f"{t['name']}: {t['n_charts']} charts, {sizes}; {s} {format_number(t['before'])} "
            f"-> {format_number(t['after'])} (predicted at the input's utilization "
            f"{format_number(t['utilization_before'], 3)}: scale only "
            f"{format_number(t['predicted_scale_only'])}, with the maps "
            f"{format_number(t['predicted'])}; utilization after "
            f"{format_number(t['utilization_after'], 3)}){kept}"
        )
    other = info.get("other_aspect")
    if other:
        sizes = ", ".join(f"{w}x{h}" for w, h in other["sizes"])
        figures = ", ".join(f"{k} {format_number(other['scores'][k])}"
                            for k in ("M_inf", "M_2", "M_p99"))  # fmt: skip
        console.print(f"with --aspect {other['aspect']} ({sizes}): {figures}")
    console.print(
        f"gain on {s}: {format_number(info['gain'], 3)}x fewer texels "
        f"({info['transform']} maps, {info['aspect']} aspect, padding {info['padding']}; "
        f"{format_number(info['timings'].get('total'), 3)} s)"
    )
    if not quiet:
        for note in info["notes"]:
            click.echo(f"note: {note}", err=True)


#: optimize's options, from --output to --json, in the order ``--help`` lists them
_OPTIONS = (
    click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
                 help="Output mesh: .obj (+ .mtl), .glb or .ply, with a blank atlas image per "
                      "texture carrying its size."),
    click.option("--objective", type=click.Choice(["p99", "inf", "2"]), default="p99",
                 show_default=True, help=_OBJECTIVE_HELP),
    click.option(
        "--texture-size",
        callback=_cli._parse_size,
        metavar="WxH",
        help="Atlas size of every texture (default: the input's texture size).",
    ),
    click.option("--density", type=float, metavar="RHO",
                 callback=lambda c, p, v: _cli._finite(v, positive=True),
                 help="Instead of a size: the smallest power-of-two atlas whose objective "
                      "density reaches RHO texels per world unit."),
    click.option(
        "--aspect",
        type=click.Choice(["keep", "free"]),
        default="keep",
        show_default=True,
        help="Pack into the texture's size, or into the rectangle xatlas finds.",
    ),
    click.option("--keep-shape", is_flag=True,
                 help="Similarities only (rotation and uniform scale): painted textures keep "
                      "their aspect."),
    click.option(
        "--scale-only",
        is_flag=True,
        help="Scale only (no rotation or stretch): the scale-only optimum.",
    ),
    click.option(
        "--lock", callback=_parse_lock, metavar="CHARTS",
        help="Comma-separated chart ids (as `sampeff score --json` numbers them) or "
             "material names whose charts keep their map and relative size.",
    ),
    click.option(
        "--padding",
        type=click.IntRange(0, 32),
        default=2,
        show_default=True,
        help="Texels between charts.",
    ),
    click.option("--rotate-charts", is_flag=True,
                 help="Let xatlas transpose charts to pack tighter (Γ is unchanged, but the chart "
                      "is mirrored)."),
    click.option(
        "--picture",
        type=click.Path(dir_okay=False),
        metavar="OUT.png",
        help="Also draw the UV layout before and after on one colour scale.",
    ),
    click.option(
        "--uv-set",
        type=click.IntRange(0),
        default=0,
        show_default=True,
        help="glTF TEXCOORD_n set to read.",
    ),
    click.option(
        "--json", "as_json", is_flag=True, help="Print one JSON document (schema-versioned)."
    ),
)  # fmt: skip


def _optimize_options(func):
    """optimize's options (:data:`_OPTIONS`), as one decorator."""
    for option in reversed(_OPTIONS):
        func = option(func)
    return func


@click.command("optimize", epilog=_cli.EXIT_CODES_NO_GATE_HELP)
@click.argument("mesh", type=click.Path(dir_okay=False))
@_optimize_options
@_cli._quiet_options
@_cli._debug_option
@_cli._root_option
def optimize_command(
    mesh, output, objective, texture_size, density, aspect, keep_shape, scale_only, lock,
    padding, rotate_charts, picture, uv_set, as_json, quiet, no_progress, debug, root,
):  # fmt: skip
    """Cut the texels MESH's layout needs: map each chart by the best affine map on the
    texel lattice for the objective, scale the charts to equal stretch, repack them.

    Charts stay charts (same faces, same UV connectivity, no new seams or
    fold-overs).  The result is never worse than the input on the objective:
    a texture whose repacked layout would need more texels keeps its input
    layout.  Prints the scores before and after (those of the written file),
    the optimum predicted with scale alone and with the maps, and which
    charts moved most and why.
    """
    from .. import api
    from ..errors import InvalidOptionError
    from ..optimize import optimize

    _check_output_suffix(output)
    _cli._check_output("--output", output)
    _cli._check_suffix("--picture", picture, (".png",))
    _cli._check_output("--picture", picture)
    if texture_size is not None and density is not None:
        raise click.UsageError("--texture-size and --density: give one of them, not both")
    if keep_shape and scale_only:
        raise click.UsageError("--keep-shape and --scale-only: give one of them, not both")
    transform = "scale" if scale_only else "similarity" if keep_shape else "affine"
    outputs = _layout_outputs("--output", output)
    if picture is not None:
        import fnmatch

        for option, path in outputs:  # the picture may not be one of the layout's files
            if _cli._same_file(path, picture) or fnmatch.fnmatch(
                os.path.abspath(picture), os.path.abspath(path)
            ):
                raise click.UsageError(
                    f"--picture {picture}: {option} would write it too; choose another name"
                )
        outputs.append(("--picture", picture))
    _cli._refuse_overwrites(outputs, [mesh], root)
    errors, results = [], []
    _cli._RUN.partial, _cli._RUN.current = (lambda: (results, errors)), mesh
    try:
        source = api.load(mesh, uv_set=uv_set, root=root)
        show = _cli._show_progress(quiet, no_progress)
        with _cli._stage_progress(show, f"optimizing {os.path.basename(mesh)}", 6) as tick:
            try:
                optimized, info = optimize(
                    source, objective=objective, texture_size=texture_size, density=density,
                    aspect=aspect, transform=transform, lock=lock, padding=padding,
                    rotate_charts=rotate_charts, progress=tick,
                )  # fmt: skip
            except InvalidOptionError as err:
                raise click.UsageError(str(err)) from None
        picture_bytes = None
        if picture is not None:
            from ..viz import render

            fig = render.before_after_figure(
                (source, api.score_mesh(source, per_face=True)),
                (optimized, api.score_mesh(optimized, per_face=True)),
            )  # fmt: skip
            picture_bytes = render.png_bytes(fig)
        written, images = _write_all(optimized, output, picture_bytes, picture)
        report = api.score_file(written, density=density, pow2=True)
        doc = info.to_dict()
        after = report.scores.as_dict()
        if density is not None:
            after["required_texels"] = report.required_texels
        doc["after"] = after  # the written file's figures, as `sampeff score` gives them
        _written_textures(doc, report)
        before = doc["before"].get(doc["score"])
        doc["gain"] = before / after[doc["score"]] if after[doc["score"]] > 0 else float("nan")
        results.append({
            "source": str(mesh), "output": written, "atlas_images": images,
            "picture": os.path.abspath(picture) if picture else None, "info": doc,
        })  # fmt: skip
    except click.UsageError:
        raise
    except Exception as err:  # noqa: BLE001 - bad input, or a bug (re-raised with --debug)
        errors.append(_cli._error_entry(mesh, err))
        if _cli._fail(mesh, err, debug) == _cli.EXIT_INTERNAL:
            if as_json:
                _cli._print_json(_cli._json_doc("error", results, errors))
            sys.exit(_cli.EXIT_INTERNAL)
    if as_json:
        flat = [{"source": r["source"], "output": r["output"], "atlas_images": r["atlas_images"],
                 "picture": r["picture"], **r["info"]} for r in results]  # fmt: skip
        _cli._print_json(_cli._json_doc("ok" if results else "error", flat, errors))
    elif results:
        _print_text(results[0], quiet)
    if errors:
        sys.exit(_cli.EXIT_INPUT)
