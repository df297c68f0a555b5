"""The self-contained HTML page of a results database: distribution, filters, worst files.

One file, no network: the styles and the script are inline, the rows are a JSON
block in the page, the UV pictures of the worst files are PNG data URIs.  The
script draws the histogram of a chosen score over the files that pass the filters
(path text, status, score range) and lists those files, sortable by any column.
"""

from __future__ import annotations

import html as _html
import json
import os

from ..errors import printable
from ._db import connect_readonly, exact_name
from ._summary import SCORE_KEYS, check_score_key

__all__ = ["PAGE_COLUMNS", "page"]

#: columns of the page's table (and of its JSON rows), after path and status
PAGE_COLUMNS = ("efficiency_inf", "efficiency_2", "M_p99", "density_p01", "min_isotropy",
                "utilization", "n_faces", "n_charts", "n_foldovers")  # fmt: skip
#: side of each worst file's UV picture, pixels
_PICTURE_SIDE = 400

_STYLE = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 1.2em auto; max-width: 1400px;
       padding: 0 1em; color: #1a1a1a; }
h1 { font-size: 1.45em; margin-bottom: 0.2em; } h2 { font-size: 1.2em; margin-top: 1.6em;
     border-bottom: 1px solid #ccc; }
.note { color: #555; } .bad { color: #a00000; }
.counts span { margin-right: 1.2em; }
.filters { display: flex; flex-wrap: wrap; gap: 0.8em 1.4em; align-items: end; margin: 0.8em 0;
           padding: 0.6em 0.8em; background: #f5f5f5; border-radius: 6px; }
.filters label { display: flex; flex-direction: column; font-size: 0.85em; color: #444; }
.filters input, .filters select { font: inherit; padding: 2px 4px; }
.filters input[type=search] { width: 18em; } .filters input[type=number] { width: 7em; }
#histogram { width: 100%; height: 220px; display: block; }
#histogram rect.bar { fill: #3b75af; } #histogram text { font-size: 11px; fill: #333; }
#histogram line { stroke: #888; }
.scroll { overflow-x: auto; max-height: 34em; overflow-y: auto; }
table { border-collapse: collapse; font-variant-numeric: tabular-nums; }
th, td { padding: 2px 8px; border-bottom: 1px solid #e4e4e4; text-align: right;
         white-space: nowrap; }
th { background: #f0f0f0; position: sticky; top: 0; cursor: pointer; user-select: none; }
td.name, th.name { text-align: left; } tr.failed td { color: #a00000; }
.worst { display: flex; flex-wrap: wrap; gap: 1em; }
.worst figure { margin: 0; width: 400px; } .worst img { width: 100%; height: auto; }
.worst figcaption { font-size: 0.85em; color: #444; overflow-wrap: anywhere; }
"""

_SCRIPT = r"""
(function () {
  "use strict";
  var data = JSON.parse(document.getElementById("rows").textContent);
  var rows = data.rows, columns = data.columns, better = data.higher_is_better;
  var sortKey = data.by, sortUp = better[data.by];
  var el = function (id) { return document.getElementById(id); };
  var text = el("f-text"), status = el("f-status"), score = el("f-score");
  var lo = el("f-min"), hi = el("f-max");

  function fmt(x) {
    if (x === null || x === undefined) { return "-"; }
    if (typeof x === "string") { return x; }
    if (Number.isInteger(x)) { return String(x); }
    var a = Math.abs(x);
    if (a !== 0 && (a >= 1e6 || a < 1e-3)) { return x.toExponential(3); }
    return String(Number(x.toPrecision(4)));
  }
  function num(v) { return v === "inf" ? Infinity : (v === "-inf" ? -Infinity : v); }

  function selected() {
    var needle = text.value.trim().toLowerCase(), want = status.value, key = score.value;
    var a = lo.value === "" ? null : Number(lo.value);
    var b = hi.value === "" ? null : Number(hi.value);
    return rows.filter(function (r) {
      if (needle && r.path.toLowerCase().indexOf(needle) < 0) { return false; }
      if (want && r.status !== want) { return false; }
      var v = num(r[key]);
      if ((a !== null || b !== null) && (v === null || v === undefined)) { return false; }
      if (a !== null && v < a) { return false; }
      if (b !== null && v > b) { return false; }
      return true;
    });
  }

  function histogram(list) {
    var svg = el("histogram"), key = score.value, ns = "http://www.w3.org/2000/svg";
    while (svg.firstChild) { svg.removeChild(svg.firstChild); }
    var values = list.map(function (r) { return num(r[key]); })
      .filter(function (v) { return typeof v === "number" && isFinite(v); });
    var W = svg.clientWidth || 800, H = 220, left = 48, bottom = 34, top = 12;
    function add(tag, attrs, content) {
      var node = document.createElementNS(ns, tag);
      Object.keys(attrs).forEach(function (k) { node.setAttribute(k, attrs[k]); });
      if (content !== undefined) { node.textContent = content; }
      svg.appendChild(node);
      return node;
    }
    el("hist-caption").textContent = values.length + " files with a finite " + key +
      (values.length < list.length ? " (" + (list.length - values.length) + " without)" : "");
    if (!values.length) { return; }
    var min = Math.min.apply(null, values), max = Math.max.apply(null, values);
    if (min === max) { min -= 0.5; max += 0.5; }
    var bins = Math.min(40, Math.max(8, Math.ceil(Math.sqrt(values.length)))), counts = [];
    for (var i = 0; i < bins; i++) { counts.push(0); }
    values.forEach(function (v) {
      counts[Math.min(bins - 1, Math.floor((v - min) / (max - min) * bins))] += 1;
    });
    var peak = Math.max.apply(null, counts), bw = (W - left - 8) / bins, h = H - bottom - top;
    counts.forEach(function (c, k) {
      var bar = add("rect", {"class": "bar", x: left + k * bw + 1, width: Math.max(1, bw - 2),
        y: top + h - h * c / peak, height: h * c / peak});
      var t = document.createElementNS(ns, "title");
      t.textContent = c + " files in [" + fmt(min + k * (max - min) / bins) + ", " +
        fmt(min + (k + 1) * (max - min) / bins) + ")";
      bar.appendChild(t);
    });
    add("line", {x1: left, x2: W - 8, y1: top + h, y2: top + h});
    add("text", {x: left, y: H - 16}, fmt(min));
    add("text", {x: W - 8, y: H - 16, "text-anchor": "end"}, fmt(max));
    add("text", {x: (left + W) / 2, y: H - 2, "text-anchor": "middle"}, key);
    add("text", {x: left - 6, y: top + 10, "text-anchor": "end"}, String(peak));
    add("text", {x: left - 6, y: top + h, "text-anchor": "end"}, "0");
  }

  function table(list) {
    var body = el("files").tBodies[0], limit = data.max_rows;
    var key = sortKey, sign = sortUp ? 1 : -1;
    list = list.slice().sort(function (p, q) {
      var a = num(p[key]), b = num(q[key]);
      if (a === b) { return p.relpath < q.relpath ? -1 : (p.relpath > q.relpath ? 1 : 0); }
      if (a === null || a === undefined) { return 1; }
      if (b === null || b === undefined) { return -1; }
      return (a < b ? -1 : 1) * sign;
    });
    var html = [];
    list.slice(0, limit).forEach(function (r) {
      var cells = ["<td class=\"name\" title=\"" + esc(r.path) + "\">" + esc(r.relpath) +
        "</td>", "<td class=\"name\">" + esc(r.status) + "</td>"];
      columns.forEach(function (c) { cells.push("<td>" + esc(fmt(r[c])) + "</td>"); });
      cells.push("<td class=\"name\">" + esc(r.message || "") + "</td>");
      html.push("<tr" + (r.status !== "ok" ? " class=\"failed\"" : "") + ">" + cells.join("") +
        "</tr>");
    });
    body.innerHTML = html.join("");
    el("shown").textContent = list.length;
    el("more").textContent = list.length > limit ?
      "(the first " + limit + " listed, sorted by " + key + ")" : "";
  }
  function esc(s) {
    return String(s).replace(/&/g, "&amp;").replace(/</g, "&lt;").replace(/>/g, "&gt;")
      .replace(/"/g, "&quot;");
  }

  function update() {
    var list = selected();
    histogram(list);
    table(list);
  }
  Array.prototype.forEach.call(document.querySelectorAll("#files th[data-key]"), function (th) {
    th.addEventListener("click", function () {
      var key = th.getAttribute("data-key");
      sortUp = key === sortKey ? !sortUp : (better[key] === undefined ? true : better[key]);
      sortKey = key;
      table(selected());
    });
  });
  [text, status, score, lo, hi].forEach(function (input) {
    input.addEventListener("input", update);
    input.addEventListener("change", update);
  });
  window.addEventListener("resize", function () { histogram(selected()); });
  el("total").textContent = rows.length;
  update();
})();
"""


def _esc(text) -> str:
    return _html.escape(str(text), quote=True)


def _json_for_script(doc) -> str:
    """JSON that cannot end the ``<script>`` element it sits in."""
    from ..report import json_safe

    text = json.dumps(json_safe(doc), allow_nan=False, separators=(",", ":"))
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _rows(con, result_ids, options_hash):
    """The page's rows: names exact (``path``, ``relpath``, ``root``) and as shown
    (``path_text``, ``relpath_text``: control characters and undecodable bytes escaped)."""
    names = ", ".join(f'"{c}"' for c in (
        "result_id", "path", "path_bytes", "relpath", "relpath_bytes", "root", "root_bytes",
        "status", "error_code", "message", *PAGE_COLUMNS))  # fmt: skip
    order = " ORDER BY path, path_bytes"
    if result_ids is not None:
        ids = sorted({int(i) for i in result_ids})
        con.execute("CREATE TEMP TABLE IF NOT EXISTS page_ids (result_id INTEGER PRIMARY KEY)")
        con.execute("DELETE FROM page_ids")
        con.executemany("INSERT INTO page_ids VALUES (?)", [(i,) for i in ids])
        cursor = con.execute(f"SELECT {names} FROM results JOIN page_ids USING (result_id)"
                             + order)  # fmt: skip
    else:
        sql, params = f"SELECT {names} FROM results", ()
        if options_hash is not None:
            sql, params = sql + " WHERE options_hash = ?", (options_hash,)
        cursor = con.execute(sql + order, params)
    rows = []
    for r in cursor:
        row = dict(r)
        for key in ("path", "relpath", "root"):
            row[key] = exact_name(row[key], row.pop(f"{key}_bytes"))
        rows.append(row)
    return rows


def _picture(path, root, options):
    """PNG bytes of a file's UV layout coloured by stretch, or ``(None, reason)``; its
    references are read only inside ``root``, as when it was scored."""
    from ..api import load_and_score
    from ..viz.render import png_bytes, show_figure

    try:
        opts = {k: v for k, v in options.items() if k != "uv_set"}
        mesh, report = load_and_score(path, uv_set=options.get("uv_set", 0), root=root,
                                      per_face=True, **opts)  # fmt: skip
        fig = show_figure(mesh, report, metric="gamma", view="uv", histogram=False,
                          size=(_PICTURE_SIDE, _PICTURE_SIDE), dpi=64)  # fmt: skip
        return png_bytes(fig), None
    except Exception as err:  # noqa: BLE001 - the page says why a picture is missing
        return None, printable(f"{type(err).__name__}: {err}")


def page(db, *, result_ids=None, by="efficiency_inf", worst=6, options_hash=None, title=None,
         max_rows=1000, pictures=True) -> str:
    """The HTML page of a results database (or of some of its rows).

    Parameters
    ----------
    db : str or os.PathLike
    result_ids : iterable of int, optional
        Rows to show (a batch's files); default: every row (of ``options_hash``).
    by : str
        Score of the histogram at first, and the one the worst files are picked by
        (a key of :data:`~._summary.SCORE_KEYS`).
    worst : int
        Worst files shown with their UV pictures (stretch Γ relative to each file's
        median; the files are loaded and scored again to draw them).
    title : str, optional
    max_rows : int
        Rows the table lists at most (the filters and the histogram use every row).
    pictures : bool
        Draw the worst files' UV pictures.

    Returns
    -------
    str
        The page; write it with :func:`sampeff.io.write_atomic`.
    """
    from .. import __version__
    from ..viz.html import data_uri
    from ..report import format_number

    check_score_key(by)
    con = connect_readonly(db)
    try:
        rows = _rows(con, result_ids, options_hash)
        ok_rows = [r for r in rows if r["status"] == "ok" and r.get(by) is not None]
        higher = SCORE_KEYS[by]
        ok_rows.sort(key=lambda r: (r[by] if higher else -r[by], os.fsencode(r["path"])))
        chosen = ok_rows[: max(0, int(worst))]
        options_of = {}
        for r in chosen:
            row = con.execute("SELECT options FROM results WHERE result_id = ?",
                              (r["result_id"],)).fetchone()  # fmt: skip
            options_of[r["result_id"]] = json.loads(row[0])
    finally:
        con.close()
    counts = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    title = printable(title or f"sampeff: {os.path.basename(os.fspath(db))}")
    keys = [k for k in PAGE_COLUMNS if k in SCORE_KEYS]
    shown = ("path", "relpath", "message")
    doc = {
        "rows": [{k: printable(v) if k in shown and v is not None else v
                  for k, v in r.items() if k not in ("result_id", "root")} for r in rows],
        "columns": list(PAGE_COLUMNS), "by": by, "max_rows": int(max_rows),
        "higher_is_better": {k: SCORE_KEYS[k] for k in keys} | {"n_faces": False},
    }  # fmt: skip
    tip = "path relative to the asset root; the full path in each cell's tooltip"
    head_cells = [f'<th class="name" data-key="relpath" title="{_esc(tip)}">file</th>',
                  '<th class="name" data-key="status">status</th>']  # fmt: skip
    head_cells += [f'<th data-key="{_esc(c)}">{_esc(c)}</th>' for c in PAGE_COLUMNS]
    head_cells.append('<th class="name">message</th>')
    options = "".join(
        f'<option value="{_esc(k)}"{" selected" if k == by else ""}>{_esc(k)}</option>'
        for k in (*keys, "n_faces")
    )
    statuses = "".join(f'<option value="{_esc(s)}">{_esc(s)} ({n})</option>'
                       for s, n in counts.items())  # fmt: skip
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f'<meta name="generator" content="sampeff {_esc(__version__)}">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_esc(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{_esc(title)}</h1>",
        '<p class="counts">' + f"<span><b>{len(rows)}</b> files</span>"
        + "".join(f'<span class="{"bad" if s != "ok" else ""}">{_esc(s)} {n}</span>'
                  for s, n in counts.items()) + "</p>",
        ('<p class="note">Efficiencies: 1 = isometric and fully packed texels (higher is '
         "better); M in world units² (lower is better); densities in texels per world unit.</p>"),
        '<div class="filters">',
        '<label>path contains<input type="search" id="f-text" placeholder="e.g. props/"></label>',
        (f'<label>status<select id="f-status"><option value="">any</option>{statuses}'
         "</select></label>"),
        f'<label>score<select id="f-score">{options}</select></label>',
        '<label>min<input type="number" id="f-min" step="any"></label>',
        '<label>max<input type="number" id="f-max" step="any"></label>',
        ('<span class="note"><b id="shown">0</b> of <b id="total">0</b> files shown '
         '<span id="more"></span></span>'),
        "</div>",
        '<h2>Distribution</h2><svg id="histogram" role="img" aria-label="histogram"></svg>',
        '<p class="note" id="hist-caption"></p>',
        '<h2>Files</h2><div class="scroll"><table id="files"><thead><tr>'
        + "".join(head_cells) + "</tr></thead><tbody></tbody></table></div>",
    ]  # fmt: skip
    if chosen:
        order = "lowest" if higher else "highest"
        parts.append(f"<h2>The {len(chosen)} worst files by {_esc(by)} ({order} first)</h2>")
        parts.append('<p class="note">UV layouts coloured by spectral stretch Γ relative to '
                     "each file's median; fold-overs magenta, degenerate faces red, the "
                     "worst faces ringed.</p>")  # fmt: skip
        parts.append('<div class="worst">')
        for r in chosen:
            png, why = (_picture(r["path"], r["root"], options_of[r["result_id"]]) if pictures
                        else (None, None))  # fmt: skip
            caption = f"{format_number(r[by])} {by}: {printable(r['relpath'])}"
            img = (f'<img src="{data_uri(png)}" alt="{_esc(caption)}">' if png is not None
                   else f'<p class="note">no picture{": " + _esc(why) if why else ""}</p>')
            parts.append(f"<figure>{img}<figcaption>{_esc(caption)}</figcaption></figure>")
        parts.append("</div>")
    parts += [
        f'<script type="application/json" id="rows">{_json_for_script(doc)}</script>',
        f"<script>{_SCRIPT}</script>",
        (f'<p class="note">Made by sampeff {_esc(__version__)} from '
         f"{_esc(printable(os.fspath(db)))}.</p>"),
        "</body></html>",
    ]
    return "\n".join(parts) + "\n"
