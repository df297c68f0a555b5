"""One row per file (or per texture): the summary line, CSV and JSON lines of ``score``.

Rows are built from the plain data of :meth:`sampeff.Report.to_dict`, one as each file
is scored, so that a long run can be streamed to a spreadsheet or a log processor.
The summary's columns are fixed in width (the names are known before scoring starts),
so that its lines align without waiting for the last file.
"""

from __future__ import annotations

import csv
import io as _io
import json
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

from .errors import printable
from .report import format_number, json_safe
from .aggregate import SCORE_NAMES

__all__ = [
    "FILE_COLUMNS",
    "FORMATS",
    "SUMMARY_COLUMNS",
    "TEXTURE_COLUMNS",
    "RowWriter",
    "file_row",
    "texture_rows",
]

#: the output formats of ``sampeff score --format``
FORMATS = ("table", "summary", "csv", "jsonl")

#: columns of a file row (CSV, JSON lines)
FILE_COLUMNS = (
    "path", "status", "n_faces", "n_textures", *SCORE_NAMES, "M_2_top_share", "surface_area",
    "surface_area_unscored", "n_charts", "n_foldovers", "n_degenerate_uv", "n_degenerate_3d",
    "required_texels_inf", "required_texels_p99", "gate", "n_gate_failures", "error",
)  # fmt: skip

#: columns of a texture row (``--per-texture``)
TEXTURE_COLUMNS = (
    "path", "texture", "status", "width", "height", "size_source", "n_scored", *SCORE_NAMES,
    "M_2_top_share", "surface_area", "n_charts", "n_foldovers", "required_size_inf",
    "required_size_p99", "n_below_density_p99", "below_density_p99_share",
    "below_density_p99_faces", "gate", "n_gate_failures", "error",
)  # fmt: skip

#: columns of a summary line: (key, header, width)
SUMMARY_COLUMNS = (
    ("n_faces", "faces", 9),
    ("M_inf", "M_inf", 10),
    ("M_2", "M_2", 10),
    ("M_p99", "M_p99", 10),
    ("efficiency_2", "eff_2", 7),
    ("density_p01", "dens_p01", 10),
)


#: longest texture name in a summary line (longer ones lose their middle; CSV and JSON lines
#: keep the whole name), so that the columns stay aligned without knowing the names first
_TEXTURE_CHARS = 24


def _shortened(text, n=_TEXTURE_CHARS):
    """``text`` cut to ``n`` characters in the middle.

    Examples
    --------
    >>> _shortened("dutch_ship_medium_sails_diff-dutch_ship_medium_sails_alpha")
    'dutch_ship_…_sails_alpha'
    >>> _shortened("hull")
    'hull'
    """
    if len(text) <= n:
        return text
    head = (n - 1) // 2
    return text[:head] + "…" + text[len(text) - (n - 1 - head):]


def _gate_cells(failures, gated, path, texture=None):
    """``(gate, n_gate_failures)`` of a file or texture: ``pass``/``fail``, or None when no
    gate was asked for."""
    if not gated:
        return None, None
    mine = [f for f in failures if f["path"] == path
            and (texture is None or f["texture"] in (None, texture))]  # fmt: skip
    return ("fail" if mine else "pass"), len(mine)


def file_row(result: Mapping[str, Any], *, failures=(), gated=False) -> dict[str, Any]:
    """The row of one scored file (``result``: :meth:`Report.to_dict`); ``failures``: the
    quality gate's failures (:func:`sampeff.report.quality_gate`) of the run."""
    row = {k: result.get(k) for k in FILE_COLUMNS}
    row.update(path=result["source"], status="ok", n_textures=len(result.get("textures", ())),
               error=None)  # fmt: skip
    row["gate"], row["n_gate_failures"] = _gate_cells(failures, gated, result["source"])
    return row


def texture_rows(result: Mapping[str, Any], *, failures=(), gated=False) -> list[dict]:
    """The rows of one scored file's texture domains (``--per-texture``)."""
    rows = []
    for tex in result.get("textures", ()):
        row = {k: tex.get(k) for k in TEXTURE_COLUMNS}
        row.update(path=result["source"], texture=tex["name"], status="ok",
                   width=tex["size"][0], height=tex["size"][1], error=None)  # fmt: skip
        row["gate"], row["n_gate_failures"] = _gate_cells(failures, gated, result["source"],
                                                          tex["name"])  # fmt: skip
        rows.append(row)
    return rows


def error_row(path, entry, columns) -> dict[str, Any]:
    """The row of a file that could not be scored: ``status`` error, its message."""
    row = dict.fromkeys(columns)
    row.update(path=str(path), status="error", error=entry["message"])
    return row


def _csv_cell(value):
    if value is None:
        return ""
    if isinstance(value, float):
        if math.isnan(value):
            return ""
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, list | tuple):
        return "x".join(str(v) for v in value) if len(value) == 2 and all(
            isinstance(v, int) for v in value) else " ".join(str(v) for v in value)  # fmt: skip
    return str(value)


class RowWriter:
    """Writes rows of one format (``summary``, ``csv`` or ``jsonl``) as they come.

    Parameters
    ----------
    fmt : {"summary", "csv", "jsonl"}
    per_texture : bool
        One row per texture domain rather than per file.
    names : sequence of str
        The paths that will be scored (their longest name sets the summary's first column).
    gated : bool
        A quality gate was asked for: rows carry its result.
    write : callable(str)
        Receives each line, newline included.
    """

    def __init__(self, fmt: str, *, per_texture: bool, names: Sequence[str], gated: bool,
                 write) -> None:  # fmt: skip
        if fmt not in FORMATS[1:]:
            raise ValueError(f"format: expected one of {', '.join(FORMATS[1:])}, got {fmt!r}")
        self.fmt, self.per_texture, self.gated, self._write = fmt, per_texture, gated, write
        self.columns = TEXTURE_COLUMNS if per_texture else FILE_COLUMNS
        widths = [len(printable(os.fspath(n))) for n in names]
        self._name_width = max([4, *widths]) + (_TEXTURE_CHARS + 3 if per_texture else 0)
        self._started = False

    def _start(self):
        if self._started:
            return
        self._started = True
        if self.fmt == "csv":
            self._csv(list(self.columns))
        elif self.fmt == "summary":
            cells = [f"{'file':<{self._name_width}}"]
            cells += [f"{head:>{w}}" for _, head, w in SUMMARY_COLUMNS]
            self._write("  ".join([*cells, "gate" if self.gated else ""]).rstrip() + "\n")

    def _csv(self, cells):
        buf = _io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(cells)
        self._write(buf.getvalue())

    def rows(self, rows: Sequence[Mapping[str, Any]]) -> None:
        """Write rows (of :func:`file_row`, :func:`texture_rows` or :func:`error_row`)."""
        self._start()
        for row in rows:
            if self.fmt == "csv":
                self._csv([_csv_cell(row.get(k)) for k in self.columns])
            elif self.fmt == "jsonl":
                text = json.dumps(json_safe({k: row.get(k) for k in self.columns}),
                                  allow_nan=False, separators=(",", ":"))  # fmt: skip
                self._write(text + "\n")
            else:
                self._write(self._summary_line(row) + "\n")

    def _summary_line(self, row):
        name = printable(str(row["path"]))
        if self.per_texture and row.get("texture") is not None:
            name = f"{name} [{_shortened(printable(str(row['texture'])))}]"
        cells = [f"{name:<{self._name_width}}"]
        if row["status"] != "ok":
            return "  ".join([*cells, f"error: {printable(str(row['error']))}"])
        for key, _, w in SUMMARY_COLUMNS:
            if key == "n_faces" and self.per_texture:
                key = "n_scored"  # a texture's faces: those it scores
            value = row.get(key)
            count = key in ("n_faces", "n_scored") and value is not None
            text = str(value) if count else format_number(value)
            cells.append(f"{text:>{w}}")
        if self.gated:
            n = row["n_gate_failures"]
            cells.append("pass" if row["gate"] == "pass" else f"FAIL ({n})")
        return "  ".join(cells).rstrip()
