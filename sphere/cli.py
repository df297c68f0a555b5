"""``sampeff sphere``: the paper's tables recomputed, beside the printed values.

``sphere_command`` is a :class:`click.Command`; the lead registers it as
``sampeff sphere`` and ``python -m sphere`` runs it on its own::

    python -m sphere                      # Figure 1, the platonic table, later maps
    python -m sphere cube ldea conic:30   # only these maps
    python -m sphere --json               # one JSON document
    python -m sphere --tessellate 32      # also tessellate each map and score the mesh

Tables go to stdout (rich); nothing else is printed.  In JSON, NaN becomes
``null`` and an unbounded requirement the string ``"inf"``.
"""

from __future__ import annotations

import math
import time

import click

__all__ = ["sphere_command", "format_number", "limits", "MAX_PIECE_SAMPLES", "MAX_TRIANGLES"]

#: the most samples ``--density`` may ask of one piece of a map: :func:`sphere.evaluate.evaluate`
#: works a piece at a time at about 400 bytes a sample, so about 4 GB
MAX_PIECE_SAMPLES = 10_000_000
#: the most triangles ``--tessellate`` may ask of one map: about 280 bytes each once scored,
#: so about 3.5 GB
MAX_TRIANGLES = 12_000_000
#: the coarse density / level whose counts, scaled by ``(N / ESTIMATE_AT)²``, estimate N's
ESTIMATE_AT = 32


def format_number(x, digits=4):
    """A table cell: ``∞`` for infinity, ``-`` for missing, else ``digits`` decimals.

    Examples
    --------
    >>> format_number(float("inf")), format_number(None), format_number(19.7392088)
    ('∞', '-', '19.7392')
    """
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if isinstance(x, float) and math.isinf(x):
        return "∞" if x > 0 else "-∞"
    return f"{x:.{digits}f}"


def _paper_cell(text):
    return "∞" if text == "inf" else text


#: relative change from half the density above which a figure is flagged as not converged
UNCONVERGED = 1e-3


def _m2_cell(r, key="M_2"):
    cell = format_number(r[key])
    return cell + "†" if r.get("change", {}).get(key, 0.0) > UNCONVERGED else cell


def _mark(ok):
    return "[green]yes[/green]" if ok else "[red]NO[/red]"


def _paper_table(title, rows, tessellated):
    from rich.table import Table

    t = Table(title=title, title_justify="left")
    for col in ("map", "paper M", "M", "M_2", "M packed", "M_2 packed", "M (λ1 bound)",
                "paper α*", "α*", "comps", "agrees"):  # fmt: skip
        t.add_column(col, justify="left" if col == "map" else "right")
    if tessellated:
        t.add_column("mesh M", justify="right")
        t.add_column("mesh err", justify="right")
    for r in rows:
        limit = r.get("limit", False)
        agree = all(r["agrees"].values())
        cells = [
            r["label"], _paper_cell(r["paper"]["M"]), format_number(r["M"]),
            "-" if limit else _m2_cell(r),
            "-" if limit else format_number(r["M_packed"]),
            "-" if limit else _m2_cell(r, "M_2_packed"),
            "-" if limit else format_number(r["M_bound"]),
            r["paper"]["min_isotropy"], format_number(r["min_isotropy"]),
            r["paper"]["components"] if limit else str(r["components"]), _mark(agree),
        ]  # fmt: skip
        if tessellated:
            tes = r.get("tessellated")
            cells += [
                format_number(tes["M_inf"]) if tes else "-",
                format_number(tes["error_inf"], 5) if tes and tes["error_inf"] is not None else "-",
            ]
        t.add_row(*cells)
    return t


def _extra_table(rows, tessellated):
    from rich.table import Table

    t = Table(title="Beyond the paper's tables", title_justify="left")
    for col in ("map", "M", "M_2", "M packed", "M_2 packed", "M (λ1 bound)", "α*", "comps",
                "aspect", "coverage"):  # fmt: skip
        t.add_column(col, justify="left" if col == "map" else "right")
    if tessellated:
        t.add_column("mesh M", justify="right")
    for r in rows:
        cells = [
            r["title"], format_number(r["M"]), _m2_cell(r), format_number(r["M_packed"]),
            _m2_cell(r, "M_2_packed"), format_number(r["M_bound"]),
            format_number(r["min_isotropy"]), str(r["components"]),
            format_number(r["aspect"], 3), format_number(r["coverage"], 4),
        ]  # fmt: skip
        if tessellated:
            tes = r.get("tessellated")
            cells.append(format_number(tes["M_inf"]) if tes else "-")
        t.add_row(*cells)
    return t


def max_level(count_at_estimate, limit):
    """The largest N whose estimate ``count_at_estimate (N / ESTIMATE_AT)²`` is within ``limit``.

    Examples
    --------
    >>> max_level(4096, 4096), max_level(4096, 4095), max_level(4096, 16384)
    (32, 31, 64)
    """
    return math.isqrt(limit * ESTIMATE_AT**2 // count_at_estimate)


def limits(name):
    """``(largest --density, largest --tessellate)`` for the map called ``name``.

    Examples
    --------
    >>> limits("latlong")
    (995, 1732)
    """
    from .catalog import get_map
    from .evaluate import largest_piece_samples
    from .tessellate import triangle_count

    m = get_map(name)
    samples = largest_piece_samples(m, ESTIMATE_AT)
    triangles = triangle_count(m, ESTIMATE_AT)
    return max_level(samples, MAX_PIECE_SAMPLES), max_level(triangles, MAX_TRIANGLES)


def _about(count):
    return f"about {count:.3g}" if math.isfinite(count) else "more than 1e+300"


def _check_sizes(maps, density, level):
    """Refuse a density or level that would need more memory than the limits for some map.

    Estimated from each map's counts at :data:`ESTIMATE_AT` (a few hundredths of a
    second for all of them) before any evaluation; the most demanding map decides.
    """
    from .catalog import EXTRA, FIGURE1, PLATONIC, get_map
    from .evaluate import largest_piece_samples
    from .tessellate import triangle_count

    names = list(dict.fromkeys(maps or FIGURE1 + PLATONIC + EXTRA))
    checks = [
        ("--density", density, largest_piece_samples, MAX_PIECE_SAMPLES,
         "its largest piece would be evaluated at", "samples", "about 4 GB"),
        ("--tessellate", level, triangle_count, MAX_TRIANGLES,
         "its mesh would have", "triangles", "about 3.5 GB"),
    ]  # fmt: skip
    for option, n, count, limit, would, unit, memory in checks:
        if n is None or n <= ESTIMATE_AT:
            continue
        worst = None
        for name in names:
            at_estimate = count(get_map(name), ESTIMATE_AT)
            top = max_level(at_estimate, limit)
            if n > top and (worst is None or top < worst[1]):
                worst = (name, top, at_estimate)
        if worst is None:
            continue
        name, top, at_estimate = worst
        estimate = at_estimate * (float(n) / ESTIMATE_AT) ** 2 if n < 10**150 else math.inf
        shown = str(n) if n < 10**15 else f"a {len(str(n))}-digit N"
        raise click.BadParameter(
            f"{shown} is too fine for map {name!r}: {would} {_about(estimate)} {unit}, "
            f"above the limit of {limit:,} ({memory}); use {option} {top} or less for this map",
            param_hint=f"'{option}'",
        )


def _max_change(doc):
    worst = 0.0
    for section in ("figure1", "platonic", "extra"):
        for r in doc[section]:
            for key in ("M", "M_packed", "min_isotropy"):
                c = r.get("change", {}).get(key, 0.0)
                if math.isfinite(c):
                    worst = max(worst, c)
    return worst


@click.command(name="sphere", context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("maps", nargs=-1, metavar="[MAP...]")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document instead of tables.")
@click.option(
    "--tessellate", "level", type=click.IntRange(min=1), default=None, metavar="N",
    help="Also tessellate every map at level N (grid cells per texture height) and score the "
    "mesh.  At most 12,000,000 triangles a map (about 3.5 GB), estimated before any work: "
    "N <= 894 for the default set, 1000 for the cube, 1732 for lat/long.",
)  # fmt: skip
@click.option(
    "--density", type=click.IntRange(min=4), default=96, show_default=True, metavar="N",
    help="Analytic sampling density N (nodes per texture height); also evaluated at N/2.  "
    "At most 10,000,000 samples in a map's largest piece (about 4 GB), estimated before any "
    "work: N <= 704 for the default set, 823 for ldea, 995 for lat/long, 1405 for the cube.",
)  # fmt: skip
@click.option("--list", "list_maps", is_flag=True, help="List the known map names and exit.")
@click.option("-q", "--quiet", is_flag=True, help="No notes or progress on stderr.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@click.option("--debug", is_flag=True, help="Re-raise internal errors with a traceback.")
def sphere_command(maps, as_json, level, density, list_maps, quiet, no_progress, debug):
    """Recompute Snyder & Mitchell's Figure 1 and platonic-solid table beside the printed values.

    MAP names select maps (default: both tables and the later maps; --list
    names them).  A map may carry its parameter in degrees after a colon:

    \b
      conic:RHO                    tangent parallel from the pole, 1 to 89 (default 45)
      mercator:LAT                 cut-off latitude, 1 to 89 (default 85.05, Web Mercator)
      cyl-equal-area:LAT           cut-off latitude, 1 to 90 (default 90, the whole sphere)
      polar-capped-stretch-invariant:THETA, polar-capped-conformal:THETA,
      polar-capped-hexagonal:THETA transition angle from the pole, 1 to 89
                                   (default 45; conformal 47.8)

    One domain per column pair: "M" and "M_2" are on the paper's domain (each
    component charged its own embedding area, scaled to its own worst-case
    stretch), "M packed" and "M_2 packed" on the one-rectangle texture that
    `sampeff score` sees on the tessellated sphere; M_2 <= M within each pair.
    """
    from .catalog import get_map, map_names
    from .tables import recompute_tables

    if list_maps:
        click.echo("\n".join(map_names()))
        return
    for name in maps:
        try:
            get_map(name)
        except (KeyError, ValueError) as err:
            raise click.BadParameter(str(err.args[0]), param_hint="MAP") from None
    _check_sizes(maps, density, level)
    from sampeff.cli._common import EXIT_INTERNAL, _json_doc, _print_json, _stdout_console

    t0 = time.perf_counter()
    try:
        doc = recompute_tables(list(maps) or None, density=density, tessellate_level=level)
    except Exception as err:  # a bug: the tables have no input files to be wrong
        if debug:
            raise
        message = f"internal error: {type(err).__name__}: {err}"
        click.echo(f"sampeff: {message} (re-run with --debug for the traceback)", err=True)
        if as_json:
            head = _json_doc("error", [], [{"code": "internal", "path": None, "message": message}])
            del head["results"]
            _print_json(head)
        raise SystemExit(EXIT_INTERNAL) from None
    doc["seconds"] = time.perf_counter() - t0
    doc["max_relative_change"] = _max_change(doc)
    if as_json:
        # the common envelope (schema_version, sampeff_version, status, errors) with the
        # tables as the document's own keys, as tradeoff's rows; "schema" is the key of the
        # older document, kept one schema version for the tools that read it
        head = _json_doc("ok", [], [])
        del head["results"]
        _print_json({**head, "schema": "sampeff-sphere-tables/1", **doc})
        return
    import sys

    from rich.console import Console

    console = (Console(soft_wrap=False, width=max(160, Console().width)) if sys.stdout.isatty()
               else _stdout_console(markup=True))  # piped: nothing wraps  # fmt: skip
    tes = level is not None
    if doc["figure1"]:
        console.print(_paper_table("Figure 1: summary of spherical map properties", doc["figure1"], tes))
    if doc["platonic"]:
        console.print(_paper_table("Gnomonic map sets of the platonic solids", doc["platonic"], tes))
    if doc["extra"]:
        console.print(_extra_table(doc["extra"], tes))
    console.print(
        f"density {density} nodes per texture height (+ zoom search); largest relative change of "
        f"M and α* from density {density // 2}: {doc['max_relative_change']:.1e}; "
        f"{doc['seconds']:.1f} s"
    )
    rows = doc["figure1"] + doc["platonic"] + doc["extra"]
    if any(_m2_cell(r, k).endswith("†") for r in rows if not r.get("limit")
           for k in ("M_2", "M_2_packed")):
        console.print(
            f"† M_2 changes by more than {UNCONVERGED:g} from half the density: it converges "
            "slowly (OpenGL, ≈ 27.87) or diverges (cylindrical equal area, by ln 2 per doubling)."
        )
