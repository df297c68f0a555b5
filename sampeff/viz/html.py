"""The self-contained HTML page of ``sampeff report``.

One page, no external resources: styles inline, pictures embedded as
base64 PNG data URIs.  The page holds the score table (every name of
:data:`sampeff.SCORE_NAMES`, per texture domain and per mesh), then per
mesh its pictures, defects, worst faces and the per-chart table sorted
worst first.  Everything here formats data it is given; the pictures come
from :mod:`sampeff.viz.render` and the caller writes the page.
"""

from __future__ import annotations

import base64
import html as _html
import os
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ..report import format_number, format_share
from ..aggregate import SCORE_NAMES

__all__ = [
    "CHART_COLUMNS",
    "COMPARE_COLUMNS",
    "MAX_CHART_ROWS",
    "PAGE_TEXELS",
    "PageEntry",
    "Picture",
    "chart_table",
    "compare_section",
    "data_uri",
    "ranking_page",
    "report_page",
    "score_table",
]

#: per-chart columns of the page: (key of Report.charts, header, tooltip)
CHART_COLUMNS = (
    ("gamma_max", "Γ max", "largest spectral stretch, world units per texel"),
    ("gamma_rms", "Γ rms", "area-weighted RMS stretch"),
    ("density_min", "density min", "1 / Γ max, texels per world unit"),
    ("efficiency_inf", "eff_inf", "the chart's own L∞ efficiency"),
    ("efficiency_2", "eff_2", "the chart's own L² efficiency"),
    ("min_isotropy", "min isotropy", "smallest λ2/λ1"),
    ("n_faces", "faces", ""),
    ("area_3d", "3D area", "world units²"),
    ("uv_area", "UV area", "texels²"),
    ("texture", "texture", "texture index"),
    ("mirrored", "mirrored", ""),
    ("n_foldovers", "fold-overs", ""),
    ("n_degenerate_uv", "zero UV area", "faces of zero UV area"),
)
#: charts listed per mesh (the worst ones); the rest are counted
MAX_CHART_ROWS = 50

_STYLE = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 1.5em auto; max-width: 1400px;
       padding: 0 1em; color: #1a1a1a; }
h1 { font-size: 1.5em; } h2 { font-size: 1.25em; margin-top: 2em; border-bottom: 1px solid #ccc; }
h3 { font-size: 1.05em; }
.scroll { overflow-x: auto; }
table { border-collapse: collapse; font-variant-numeric: tabular-nums; margin: 0.5em 0; }
th, td { padding: 2px 8px; border-bottom: 1px solid #e4e4e4; text-align: right;
         white-space: nowrap; }
th { background: #f3f3f3; position: sticky; top: 0; }
td.name, th.name { text-align: left; }
tr.total td { font-weight: 600; }
figure { margin: 1em 0; } figure img { max-width: 100%; height: auto; }
figcaption { color: #555; font-size: 0.9em; }
.side { display: flex; flex-wrap: wrap; gap: 1em; }
.side figure { flex: 1 1 320px; }
.error { color: #a00000; }
.note { color: #555; }
"""


class Picture(NamedTuple):
    """A PNG image and its caption."""

    png: bytes
    caption: str


class PageEntry(NamedTuple):
    """One mesh of the page: its report and its pictures."""

    report: object
    pictures: Sequence[Picture] = ()


def data_uri(png):
    """A ``data:image/png;base64,...`` URI of PNG bytes.

    Raises
    ------
    ValueError
        The bytes are not a PNG.

    Examples
    --------
    >>> data_uri(b"\\x89PNG\\r\\n\\x1a\\n")
    'data:image/png;base64,iVBORw0KGgo='
    """
    png = bytes(png)
    if not png.startswith(b"\x89PNG\r\n\x1a\n"):
        raise ValueError(f"data_uri: expected PNG bytes, got {png[:8]!r}")
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def _esc(text):
    return _html.escape(str(text), quote=True)


def _num(x, digits=4):
    if isinstance(x, bool | np.bool_):
        return "yes" if x else ""
    if isinstance(x, int | np.integer):
        return str(int(x))
    return format_number(x, digits)


def _table(headers, rows, *, name_columns=1, row_classes=None):
    """An HTML table; ``headers`` are (text, tooltip) pairs, cells are already text."""
    out = ['<div class="scroll"><table>', "<thead><tr>"]
    for i, (text, tip) in enumerate(headers):
        cls = ' class="name"' if i < name_columns else ""
        title = f' title="{_esc(tip)}"' if tip else ""
        out.append(f"<th{cls}{title}>{_esc(text)}</th>")
    out.append("</tr></thead><tbody>")
    for r, row in enumerate(rows):
        cls = f' class="{row_classes[r]}"' if row_classes and row_classes[r] else ""
        out.append(f"<tr{cls}>")
        for i, cell in enumerate(row):
            td = '<td class="name">' if i < name_columns else "<td>"
            out.append(f"{td}{_esc(cell)}</td>")
        out.append("</tr>")
    out.append("</tbody></table></div>")
    return "".join(out)


def score_table(reports):
    """HTML table of every score of :data:`SCORE_NAMES`: a row per texture domain.

    Meshes of several domains get a total row (requirements summed, DESIGN §2).

    Examples
    --------
    >>> import sampeff
    >>> sq = sampeff.make_uvmesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]],
    ...                          [[0, 1, 2], [0, 2, 3]], [[0, 0], [1, 0], [1, 1], [0, 1]])
    >>> page = score_table([sampeff.score(sq)])
    >>> all(f">{name}<" in page for name in sampeff.SCORE_NAMES)
    True
    """
    headers = [("mesh", ""), ("texture", ""), ("size", "texels")]
    headers += [(name, "") for name in SCORE_NAMES]
    headers += [("charts", ""), ("fold-overs", "")]
    rows, classes = [], []
    for rep in reports:
        mesh = os.path.basename(rep.source)
        for tex in rep.textures:
            size = f"{tex.size[0]}×{tex.size[1]}" + ("?" if tex.size_source == "assumed" else "")
            cells = [mesh, tex.name, size]
            cells += [_num(getattr(tex.scores, k)) for k in SCORE_NAMES]
            rows.append(cells + [str(tex.n_charts), str(tex.n_foldovers)])
            classes.append("")
        if len(rep.textures) != 1:
            d = rep.defects
            cells = [mesh, "total", ""] + [_num(getattr(rep.scores, k)) for k in SCORE_NAMES]
            rows.append(cells + [str(d["n_charts"]), str(d["n_foldovers"])])
            classes.append("total")
    return _table(headers, rows, name_columns=2, row_classes=classes)


def chart_table(report, *, max_rows=MAX_CHART_ROWS):
    """HTML table of the charts of one report, worst (largest Γ max) first, ties by chart id.

    Returns
    -------
    str
        The table, followed by a line counting the charts left out.

    Examples
    --------
    >>> import sampeff
    >>> tri = sampeff.make_uvmesh([[0, 0, 0], [2, 0, 0], [0, 1, 0]], [[0, 1, 2]],
    ...                           [[0, 0], [1, 0], [0, 1]])
    >>> "<td>1</td>" in chart_table(sampeff.score(tri))
    True
    """
    charts = report.charts
    n = len(charts["gamma_max"]) if charts else 0
    gmax = np.asarray(charts["gamma_max"], dtype=np.float64) if n else np.zeros(0)
    order = np.argsort(-np.nan_to_num(gmax, nan=-np.inf), kind="stable")[:max_rows]
    headers = [("chart", "chart id")] + [(h, tip) for _, h, tip in CHART_COLUMNS]
    rows = [[str(int(i))] + [_num(charts[key][i]) for key, _, _ in CHART_COLUMNS] for i in order]
    out = _table(headers, rows)
    if n > len(order):
        out += f'<p class="note">{n - len(order)} more charts not listed.</p>'
    return out


def _worst_table(report):
    headers = [("rank", ""), ("face", ""), ("Γ", "world units per texel"), ("λ1", ""),
               ("UV area", "texels²"), ("3D area", ""), ("chart", ""), ("texture", "")]  # fmt: skip
    rows = [
        [str(k), str(w["face"])]
        + [_num(w[key]) for key in ("gamma", "lambda1", "uv_area", "area_3d")]
        + [str(w["chart"]), str(w["texture"])]
        for k, w in enumerate(report.worst_faces, start=1)
    ]
    return _table(headers, rows)


def _figure(picture):
    return (
        f'<figure><img src="{data_uri(picture.png)}" alt="{_esc(picture.caption)}">'
        f"<figcaption>{_esc(picture.caption)}</figcaption></figure>"
    )


def _mesh_section(index, entry):
    rep = entry.report
    d, s, o = rep.defects, rep.scores, rep.options
    parts = [f'<section id="mesh-{index}"><h2>{_esc(os.path.basename(rep.source))}</h2>']
    parts.append(
        f"<p>{_esc(rep.source)}: {rep.n_faces} triangles, {rep.n_vertices} vertices, "
        f"{len(rep.textures)} texture domain(s); domain {_esc(o.get('domain'))} "
        f"({_esc(o.get('domain_reason'))}); lattice {_esc(o.get('lattice'))}.</p>"
    )
    parts.append(
        f"<p>charts {d['n_charts']} ({d['n_mirrored_charts']} mirrored), fold-overs "
        f"{d['n_foldovers']}, zero-UV-area faces {d['n_degenerate_uv']}, zero-area faces "
        f"{d['n_degenerate_3d']}, faces with UVs outside [0,1] {d['n_uv_outside_unit']}. "
        f"The worst 0.1% of the surface carries {_esc(format_share(s.M_2_top_share))} of M_2"
        + (", more than half: M_p99 is the robust figure." if s.M_2_top_share > 0.5 else ".")
        + "</p>"
    )
    for note in rep.notes:
        parts.append(f'<p class="note">note: {_esc(note)}</p>')
    parts += [_figure(p) for p in entry.pictures]
    if rep.worst_faces:
        parts.append("<h3>Worst faces</h3>" + _worst_table(rep))
    parts.append("<h3>Charts, worst first</h3>" + chart_table(rep))
    parts.append("</section>")
    return "".join(parts)


#: columns of the comparison table: (key in an entry's scores or the entry, header)
COMPARE_COLUMNS = (
    ("efficiency_inf", "efficiency_inf"),
    ("efficiency_2", "efficiency_2"),
    ("M_p99", "M_p99"),
    ("density_p01", "density_p01"),
    ("min_isotropy", "min_isotropy"),
    ("utilization", "utilization"),
    ("n_charts", "charts"),
    ("n_foldovers", "fold-overs"),
    ("seam_length", "seam length"),
    ("time", "time (s)"),
)


def _entry_value(entry, key):
    for where in (entry.get("scores") or {}, entry.get("defects") or {}, entry):
        if key in where and where[key] is not None:
            return where[key]
    return None


def compare_section(ranking, pictures=None, *, picture_note=None):
    """HTML of a comparison of UV layouts: the ranked table and the UV pictures side by side.

    Parameters
    ----------
    ranking : dict
        A ranking as ``sampeff compare --json`` gives it (``Ranking.to_dict()``):
        ``source``, ``rank_by``, ``higher_is_better`` and ``entries`` sorted by
        rank, each with ``label``, ``rank``, ``status``, ``reason``, ``time``,
        ``seam_length`` and, when it succeeded, ``scores`` and ``defects``.
    pictures : dict of str to Picture, optional
        UV picture of each entry, by label.
    picture_note : str, optional
        A line above the pictures (what their colours show, on which scale).

    Returns
    -------
    str

    Examples
    --------
    >>> doc = {"source": "cow.obj", "rank_by": "efficiency_inf", "higher_is_better": True,
    ...        "entries": [{"label": "xatlas", "rank": 1, "status": "ok",
    ...                     "scores": {"efficiency_inf": 0.31}}]}
    >>> "<td>0.31</td>" in compare_section(doc)
    True
    """
    pictures = pictures or {}
    key = ranking["rank_by"]
    better = "higher" if ranking.get("higher_is_better", True) else "lower"
    columns = [(key, key)] + [c for c in COMPARE_COLUMNS if c[0] != key]
    headers = [("rank", ""), ("layout", "")] + [(h, "") for _, h in columns]
    headers += [("status", ""), ("note", "")]
    rows = []
    for e in ranking["entries"]:
        cells = ["" if e.get("rank") is None else str(e["rank"]), str(e["label"])]
        cells += [_num(_entry_value(e, k)) for k, _ in columns]
        cells += [str(e.get("status", "")), str(e.get("reason") or "")]
        rows.append(cells)
    parts = [
        f"<h2>UV layouts of {_esc(os.path.basename(str(ranking['source'])))} compared</h2>",
        f'<p class="note">Ranked by {_esc(key)} ({better} is better); failed layouts last.</p>',
        _table(headers, rows, name_columns=2),
    ]
    shown = [e for e in ranking["entries"] if e["label"] in pictures]
    if shown:
        if picture_note:
            parts.append(f'<p class="note">{_esc(picture_note)}</p>')
        parts.append('<div class="side">')
        for e in shown:
            rank = f"#{e['rank']} " if e.get("rank") is not None else ""
            caption = f"{rank}{e['label']}: {pictures[e['label']].caption}"
            parts.append(_figure(Picture(pictures[e["label"]].png, caption)))
        parts.append("</div>")
    return "".join(parts)


def report_page(
    entries, *, title="sampeff report", errors=(), generator="sampeff", comparisons=()
):
    """The whole HTML page.

    Parameters
    ----------
    entries : sequence of PageEntry
    title : str
    errors : sequence of dict
        ``{"path", "message"}`` of the inputs that could not be scored.
    comparisons : sequence of str
        Sections made by :func:`compare_section`, placed after the score table.
    generator : str
        Name and version for the page's footer and ``<meta name="generator">``.

    Returns
    -------
    str

    Examples
    --------
    >>> import sampeff
    >>> tri = sampeff.make_uvmesh([[0, 0, 0], [2, 0, 0], [0, 1, 0]], [[0, 1, 2]],
    ...                           [[0, 0], [1, 0], [0, 1]])
    >>> page = report_page([PageEntry(sampeff.score(tri))])
    >>> page.startswith("<!DOCTYPE html>"), "Charts, worst first" in page
    (True, True)
    """
    entries = list(entries)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f'<meta name="generator" content="{_esc(generator)}">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_esc(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{_esc(title)}</h1>",
    ]
    if entries:
        parts.append("<h2>Scores</h2>")
        parts.append(
            '<p class="note">M in world units² (the texels a texture needs, per unit² of '
            "density); efficiencies: 1 = isometric and fully packed; densities in texels "
            "per world unit.</p>"
        )
        parts.append(score_table([e.report for e in entries]))
        parts.append(
            "<ul>"
            + "".join(
                f'<li><a href="#mesh-{i}">{_esc(os.path.basename(e.report.source))}</a></li>'
                for i, e in enumerate(entries)
            )
            + "</ul>"
        )
    parts += list(comparisons)
    if errors:
        parts.append('<h2>Errors</h2><ul class="error">')
        parts += [f"<li>{_esc(e['path'])}: {_esc(e['message'])}</li>" for e in errors]
        parts.append("</ul>")
    parts += [_mesh_section(i, e) for i, e in enumerate(entries)]
    parts.append(f'<p class="note">Made by {_esc(generator)}.</p></body></html>')
    return "\n".join(parts) + "\n"


#: texels per texture at which compare --html and rank --html draw every layout's density
PAGE_TEXELS = 1024 * 1024


def ranking_page(ranking, **score_options):
    """An HTML page of a ranking: its table and each layout's UV picture, on one colour scale.

    The pictures show texel density in texels per world unit, every layout at
    :data:`PAGE_TEXELS` texels a texture (its own proportions kept), all on one colour
    scale, so that equal colours are equal densities; the scale is stated above them.

    Parameters
    ----------
    ranking : sampeff.unwrap.Ranking
        The ranked layouts; those that were unwrapped (``status == "ok"``) get a picture.
    **score_options
        Options of :func:`sampeff.api.score_mesh` for the pictures' scores.

    Returns
    -------
    str
        The page, self-contained (pictures embedded).
    """
    import math

    from .. import __version__ as version
    from ..api import score_mesh
    from . import render

    scored = [(e, score_mesh(e.mesh, per_face=True, **score_options))
              for e in ranking.entries if e.status == "ok" and e.mesh is not None]  # fmt: skip
    scale = render.shared_scale(
        [render.density_at_texels(rep, PAGE_TEXELS) for _, rep in scored],
        [rep.face_metrics.area_3d for _, rep in scored],
    )  # fmt: skip
    pictures = {}
    for e, rep in scored:
        fig = render.show_figure(e.mesh, rep, metric="density", view="uv", histogram=False,
                                 scale=scale, texels=PAGE_TEXELS)  # fmt: skip
        pictures[e.label] = Picture(render.png_bytes(fig), "texel density")  # + its label
    side = math.isqrt(PAGE_TEXELS)
    note = (f"Colours: texel density 1/Γ in texels per world unit, every layout at {side}x{side} "
            "texels (its own proportions kept), on one colour scale for all layouts "
            f"({format_number(scale[0])} to {format_number(scale[1])}"
            f"{', log' if scale[2] else ''}): equal colours are equal densities.")  # fmt: skip
    section = compare_section(ranking.to_dict(), pictures, picture_note=note)
    return report_page(
        [], title=f"sampeff: UV layouts of {os.path.basename(str(ranking.source))}",
        comparisons=[section], generator=f"sampeff {version}",
    )  # fmt: skip
