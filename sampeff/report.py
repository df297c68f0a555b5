"""What a scoring run found, as data: the :class:`Report`, its JSON form and its table.

The JSON document is versioned by :data:`SCHEMA_VERSION`; its per-file and
per-texture objects use the score names of DESIGN §2 (:data:`SCORE_NAMES`)
as keys.  NaN and infinities become ``null`` / strings so that the document
is strict JSON.  Images live in :mod:`sampeff.viz.render`.
"""

from __future__ import annotations

import io as _io
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import printable
from .aggregate import SCORE_NAMES, Scores

__all__ = [
    "SCHEMA_VERSION",
    "TextureReport",
    "Report",
    "json_safe",
    "per_face_bytes",
    "format_number",
    "format_share",
    "report_header",
    "score_table",
    "report_lines",
    "required_size_lines",
    "size_text",
    "quality_gate",
    "gate_message",
]

#: former names, importable for one version with a DeprecationWarning: old -> new
_RENAMED = {"report_table": "score_table"}


def __getattr__(name):
    if name in _RENAMED:
        import warnings

        new = _RENAMED[name]
        warnings.warn(f"sampeff.report.{name} is sampeff.report.{new}", DeprecationWarning,
                      stacklevel=2)  # fmt: skip
        return globals()[new]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: version of the JSON document layout; bumped on incompatible changes
SCHEMA_VERSION = 1


@dataclass(frozen=True)
class TextureReport:
    """Scores of one texture domain (a texture, or one UDIM tile of it)."""

    name: str
    image: str | None
    #: (W, H) texels of the texture
    size: tuple[int, int]
    #: where the size came from: "image", "option" or "assumed"
    size_source: str
    #: (width, height) of the domain in texels (W·H for a texture, a tile, or the UV bbox)
    domain_size: tuple[float, float]
    #: UDIM tile number, or None
    tile: int | None
    scores: Scores
    n_charts: int
    n_foldovers: int
    #: share of covered domain pixels covered twice or more
    overlap: float
    #: requirements if every chart were rescaled to equal stretch (DESIGN §2)
    M_inf_chart_optimal: float
    M_2_chart_optimal: float
    #: (texels, width, height) for the requested density everywhere (from M_inf), or None
    required_size: tuple[float, int, int] | None = None
    #: (texels, width, height) for the requested density on 99 % of the surface (M_p99)
    required_size_p99: tuple[float, int, int] | None = None
    #: the faces that miss the density at the p99 size (:class:`sampeff.aggregate.BelowDensity`)
    below_density_p99: Any = None
    #: side of the grid overlaps and utilization were measured on (coarser than asked when
    #: the UV triangles need more pixel tests than the budget; 0: not measured), or None
    #: when not asked
    coverage_grid: int | None = None
    #: why the grid is coarser than asked (or 0), from the case that applies; else None
    coverage_reason: str | None = None

    def to_dict(self) -> dict[str, Any]:
        out = {
            "name": self.name,
            "image": self.image,
            "size": list(self.size),
            "size_source": self.size_source,
            "domain_size": list(self.domain_size),
            "tile": self.tile,
        }
        out.update(self.scores.as_dict())
        out.update(
            n_charts=self.n_charts,
            n_foldovers=self.n_foldovers,
            overlap=self.overlap,
            M_inf_chart_optimal=self.M_inf_chart_optimal,
            M_2_chart_optimal=self.M_2_chart_optimal,
            coverage_grid=self.coverage_grid,
            coverage_reason=self.coverage_reason,
        )
        if self.required_size is not None:
            n, w, h = self.required_size
            # the older form, kept one schema version for the tools that read it
            out["required_size"] = {  # null sizes: no finite texture reaches the density
                "texels": n, "width": w if w > 0 else None, "height": h if h > 0 else None,
            }
            for tail, req in (("inf", self.required_size), ("p99", self.required_size_p99)):
                n, w, h = req
                out[f"required_texels_{tail}"] = n
                out[f"required_size_{tail}"] = [w, h] if w > 0 else None
            below = self.below_density_p99
            out["n_below_density_p99"] = None if below is None else below.n_faces
            out["below_density_p99_share"] = None if below is None else below.area_share
            out["below_density_p99_faces"] = (None if below is None
                                              else [int(i) for i in below.worst])  # fmt: skip
        return out


@dataclass(frozen=True, eq=False)
class Report:
    """Everything :func:`sampeff.score` found about one mesh.

    Attributes
    ----------
    scores : Scores
        Scene figures (requirements summed over texture domains).
    textures : list of TextureReport
        One per texture domain.
    charts : dict of (n_charts,) arrays
        Per-chart figures (see :func:`sampeff.aggregate.chart_figures`).
    defects : dict
        Counts: charts, mirrored charts, fold-overs, degenerate faces, UVs
        outside the unit square.
    face_metrics : FaceMetrics or None
        Per-face arrays, kept only when asked for (``per_face=True``).
    references : tuple of Reference
        The files the mesh file names and what became of each (the mesh's own).
    """

    source: str
    n_faces: int
    n_vertices: int
    n_uv: int
    n_polygons: int
    n_faces_without_uv: int
    notes: tuple[str, ...]
    options: dict[str, Any]
    scores: Scores
    textures: list[TextureReport]
    charts: dict[str, np.ndarray]
    defects: dict[str, int]
    worst_faces: list[dict[str, Any]]
    timings: dict[str, float] = field(default_factory=dict)
    face_metrics: Any = None
    face_arrays: dict[str, np.ndarray] | None = None
    required_texels: float | None = None
    references: tuple = ()
    #: texels for the density on 99 % of each texture's surface, summed over the textures
    required_texels_p99: float | None = None

    def to_dict(self, *, charts=True) -> dict[str, Any]:
        """The report as plain data, a new copy each call: what ``--json`` prints once
        :func:`json_safe` has written NaN as None and inf as ``"inf"`` (here they are
        floats, so ``json.dumps(allow_nan=False)`` wants ``json_safe`` first)."""
        out: dict[str, Any] = {
            "source": self.source,
            "n_faces": self.n_faces,
            "n_vertices": self.n_vertices,
            "n_uv": self.n_uv,
            "n_polygons": self.n_polygons,
            "n_faces_without_uv": self.n_faces_without_uv,
            "notes": list(self.notes),
            "options": dict(self.options),
        }
        out.update(self.scores.as_dict())
        out.update(self.defects)
        out["worst_faces"] = [dict(w) for w in self.worst_faces]
        if self.required_texels is not None:
            out["required_texels"] = self.required_texels
            out["required_texels_p99"] = self.required_texels_p99
        out["textures"] = [t.to_dict() for t in self.textures]
        if charts:
            keys = list(self.charts)
            n = len(self.charts[keys[0]]) if keys else 0
            out["charts"] = [
                {"id": i, **{k: _scalar(self.charts[k][i]) for k in keys}} for i in range(n)
            ]
        out["references"] = [
            {"kind": r.kind, "name": r.name, "referrer": r.referrer, "status": r.status,
             "path": r.path}
            for r in self.references
        ]  # fmt: skip
        out["timings"] = dict(self.timings)
        return out


def _scalar(x):
    if isinstance(x, np.bool_ | bool):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    return float(x)


def _name_bytes(text):
    """Hex of the file-name bytes a string stands for, when it is not valid UTF-8 (holds
    :func:`os.fsdecode`'s surrogate escapes); None otherwise."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        try:
            return os.fsencode(text).hex()
        except UnicodeEncodeError:  # a lone surrogate that stands for no byte
            return None
    return None


def json_safe(obj):
    """Replace NaN by ``None`` and ±inf by ``"inf"`` / ``"-inf"``, recursively.

    A string that is a file name holding bytes that are not UTF-8 stays the
    :func:`os.fsdecode` string (its surrogate escapes are written as JSON
    ``\\udcNN`` escapes) and, in an object, gains a ``<key>_bytes`` entry: the hex of
    the name's bytes, from which any tool can find the file again
    (``bytes.fromhex``).

    Parameters
    ----------
    obj : object
        Nested dicts, lists and tuples of numbers, strings and None.

    Returns
    -------
    object
        The same structure, strict-JSON safe.

    Examples
    --------
    >>> json_safe({"a": [1.0, float("nan"), float("inf")]})
    {'a': [1.0, None, 'inf']}
    >>> json_safe({"source": "bad\\udcffname.obj"})
    {'source': 'bad\\udcffname.obj', 'source_bytes': '626164ff6e616d652e6f626a'}
    """
    if isinstance(obj, str):
        return obj
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            out[str(k)] = json_safe(v)
            raw = _name_bytes(v) if isinstance(v, str) else None
            if raw is not None and f"{k}_bytes" not in obj:
                out[f"{k}_bytes"] = raw
        return out
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float):
        if math.isnan(obj):
            return None
        if math.isinf(obj):
            return "inf" if obj > 0 else "-inf"
    return obj


def format_number(x, digits=4):
    """Compact human formatting: 4 significant digits, ``inf``, ``-`` for NaN.

    Examples
    --------
    >>> format_number(19.7392088), format_number(1234567.0), format_number(float("nan"))
    ('19.74', '1.235e+06', '-')
    """
    if x is None:
        return "-"
    x = float(x)
    if math.isnan(x):
        return "-"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x != 0 and (abs(x) >= 10**6 or abs(x) < 10**-3):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


def format_share(x):
    """A share as a percentage, with enough digits never to round a partial share to 100%
    (or a positive one to 0%).

    Examples
    --------
    >>> format_share(0.0924), format_share(0.99985), format_share(0.999999), format_share(1.0)
    ('9.24%', '99.98%', '99.9999%', '100%')
    >>> format_share(float("nan")), format_share(2e-9)
    ('-', '2e-07%')
    """
    if x is None or math.isnan(float(x)):
        return "-"
    x = float(x)
    pct = 100.0 * x
    text = f"{pct:.3g}"
    if 0.0 < x < 1.0:
        digits = 1
        while (float(text) >= 100.0 or float(text) == 0.0) and digits < 17:
            text = f"{pct:.{digits}f}"
            digits += 1
        if float(text) >= 100.0:  # 100 · x rounds to 100 itself
            text = "99.99999999999999"
    return f"{text}%"


def per_face_bytes(arrays, suffix):
    """Serialize per-face arrays as ``.npz`` or ``.csv`` bytes.

    Parameters
    ----------
    arrays : dict of (n_faces,) arrays
    suffix : {".npz", ".csv"}

    Examples
    --------
    >>> per_face_bytes({"gamma": np.array([1.5, np.inf])}, ".csv").decode()
    'face,gamma\\n0,1.5\\n1,inf\\n'
    """
    if suffix == ".npz":
        buf = _io.BytesIO()
        np.savez_compressed(buf, **arrays)
        return buf.getvalue()
    if suffix == ".csv":
        names = list(arrays)
        n = len(arrays[names[0]]) if names else 0
        cols = [np.arange(n).astype(str)]
        for k in names:
            a = np.asarray(arrays[k])
            cols.append(a.astype(np.int64).astype(str) if a.dtype == bool else a.astype(str))
        rows = np.stack(cols, axis=1) if n else np.zeros((0, len(cols)), dtype=str)
        lines = [",".join(["face", *names])] + [",".join(r) for r in rows]
        return ("\n".join(lines) + "\n").encode()
    raise ValueError(f"per-face export: expected a .npz or .csv path, got suffix {suffix!r}")


#: rows of the human table: (score name, label)
TABLE_ROWS = (
    ("M_inf", "M_inf (L-inf requirement, exact Gamma)"),
    ("M_2", "M_2 (L2 requirement)"),
    ("M_p99", "M_p99 (99% of the surface)"),
    ("M_bilinear", "M_bilinear (bilinear filtering, 99%)"),
    ("M_inf_bound", "M_inf_bound (lambda1)"),
    ("efficiency_inf", "efficiency_inf"),
    ("efficiency_2", "efficiency_2"),
    ("min_isotropy", "min_isotropy"),
    ("density_min", "density_min (texels/unit)"),
    ("density_p01", "density_p01"),
    ("density_mean", "density_mean"),
    ("utilization", "utilization"),
    ("sander_L2", "sander_L2"),
    ("sander_Linf", "sander_Linf"),
)
assert all(name in SCORE_NAMES for name, _ in TABLE_ROWS)


def score_table(report):
    """A rich Table of one report: a row per score, a column per texture domain (and total)."""
    from rich.table import Table

    table = Table(pad_edge=False)
    table.add_column("score", no_wrap=True)
    columns = []
    for tex in report.textures:
        size = f"{tex.size[0]}x{tex.size[1]}" + ("?" if tex.size_source == "assumed" else "")
        table.add_column(f"{printable(tex.name)}\n{size}", justify="right", overflow="fold",
                         max_width=28)  # fmt: skip
        columns.append((tex.scores, tex.n_charts, tex.n_foldovers))
    if len(report.textures) > 1:
        table.add_column("total", justify="right", style="bold")
        columns.append((report.scores, report.defects["n_charts"], report.defects["n_foldovers"]))
    for key, label in TABLE_ROWS:
        table.add_row(label, *[format_number(getattr(sc, key)) for sc, _, _ in columns])
        if key == "M_2":  # a few slivers can carry it: say so beside it
            table.add_row("  share of the worst 0.1% of area", *[_top_share_cell(sc)
                                                                 for sc, _, _ in columns])
    table.add_row("charts", *[str(nc) for _, nc, _ in columns])
    table.add_row("fold-overs", *[str(nf) for _, _, nf in columns])
    density = report.options.get("density")
    if density is not None:  # the sizes for the density: worst case, and 99 % of the surface
        rho = format_number(density)
        for label, attr in ((f"size for {rho}/unit everywhere", "required_size"),
                            (f"size for {rho}/unit on 99%", "required_size_p99")):  # fmt: skip
            cells = [size_text(getattr(t, attr)) for t in report.textures]
            table.add_row(label, *cells, *([""] if len(report.textures) > 1 else []))
    return table


def size_text(required):
    """``WxH`` of a required size ``(texels, W, H)``; ``-`` when no finite texture reaches
    the density.

    Examples
    --------
    >>> size_text((6291456.0, 6144, 1024)), size_text((float("inf"), -1, -1))
    ('6144x1024', '-')
    """
    if required is None or required[1] <= 0:
        return "-"
    return f"{required[1]}x{required[2]}"


#: M_2_top_share above which the table says that M_2 is a few faces' figure
TOP_SHARE_WARNING = 0.5


def _top_share_cell(scores):
    """M_2_top_share as a table cell; beyond :data:`TOP_SHARE_WARNING` it points to M_p99."""
    cell = format_share(scores.M_2_top_share)
    return f"{cell}: read M_p99" if scores.M_2_top_share > TOP_SHARE_WARNING else cell


def report_header(report):
    """The line above the table: file, size, domain and lattice."""
    opts = report.options
    return printable(
        f"{report.source}: {report.n_faces} triangles; domain {opts['domain']} "
        f"({opts['domain_reason']}); lattice {opts['lattice']}"
    )


def _surface_line(s, strict):
    """The surface area the efficiencies are taken over, and the area left out beside it."""
    if strict:
        return (f"surface area {format_number(s.surface_area)}, every face (--strict scores the "
                "zero-UV-area faces too); the efficiencies are taken over it")
    return (f"surface area {format_number(s.surface_area)} over the scored faces, which the "
            f"efficiencies are taken over; unscored {format_number(s.surface_area_unscored)} "
            "(zero-UV-area faces, left out)")


def report_lines(report):
    """Plain-text lines under the table: defects, bounds, worst faces, sizes."""
    d, s = report.defects, report.scores
    lines = [
        f"charts {d['n_charts']} ({d['n_mirrored_charts']} mirrored), fold-overs "
        f"{d['n_foldovers']}, zero-UV-area faces {d['n_degenerate_uv']}, zero-area faces "
        f"{d['n_degenerate_3d']}, faces with UVs outside [0,1] {d['n_uv_outside_unit']}",
        f"lambda1 bound: M_inf_bound {format_number(s.M_inf_bound)}, M_2_bound "
        f"{format_number(s.M_2_bound)}",
        _surface_line(s, report.options.get("strict")),
    ]
    if report.worst_faces:
        w = report.worst_faces[0]
        lines.append(
            f"worst face {w['face']}: Gamma {format_number(w['gamma'])} world units/texel "
            f"(UV area {format_number(w['uv_area'])} texels, 3D area {format_number(w['area_3d'])}); "
            f"worst 0.1% of the surface carries {format_share(s.M_2_top_share)} of M_2"
        )
    shared = [
        t for t in report.textures if t.scores.efficiency_inf > 1 or t.scores.efficiency_2 > 1
    ]
    for tex in shared:  # more surface than an isometric, fully packed layout could cover
        why = (
            f"{format_number(100 * tex.overlap, 3)}% of its covered texels are used by "
            "several faces" if tex.overlap > 0 else "its faces share texels"
        )
        lines.append(
            f"{tex.name}: efficiency above 1: {why} (overlapping or repeating UVs), so the "
            "same texels show on several places of the surface"
        )
    asked = report.options.get("coverage_resolution")
    coarse = [t for t in report.textures
              if t.coverage_grid is not None and asked and t.coverage_grid < asked]  # fmt: skip
    if len(coarse) > 5:  # many textures (sharing the grid budget, or wrapping): one line
        grids = sorted({t.coverage_grid for t in coarse})
        why = coarse[0].coverage_reason or "the pixel tests exceed the budget"
        lines.append(
            f"{len(coarse)} textures: overlaps and utilization measured on grids of "
            f"{', '.join(f'{g}²' for g in grids if g)}{' or not at all' if 0 in grids else ''}, "
            f"not {asked}² ({coarse[0].name}: because {why}): utilization is approximate"
        )
        coarse = []
    for tex in coarse:
        why = tex.coverage_reason or "the pixel tests exceed the budget"
        lines.append(
            f"{tex.name}: overlaps and utilization measured on a {tex.coverage_grid}² grid, "
            f"not {asked}², because {why}: utilization is approximate"
            if tex.coverage_grid else
            f"{tex.name}: overlaps not measured, utilization unknown, because {why}"
        )
    if any(t.size_source == "assumed" for t in report.textures):
        lines.append("sizes marked ? are assumed (no readable image): densities scale with it, M does not")
    for tex in report.textures:
        if tex.required_size is not None:
            lines += required_size_lines(tex, report.options["density"])
    return lines


def _needs(required):
    _, w, h = required
    return f"{w}x{h} ({format_number(w * h)} texels)" if w > 0 else "no finite texture"


def required_size_lines(tex, density):
    """What a texture needs for ``density`` texels per world unit, everywhere (M_inf) and on
    99 % of its surface (M_p99), and which faces miss it at the p99 size.

    The texel counts are those of the sizes printed (rounded up to powers of two under
    ``pow2``); the JSON keeps ``ρ² · M`` unrounded as ``required_texels_inf`` / ``_p99``.
    """
    rho = format_number(density)
    lines = [
        f"{tex.name}: {rho} texels/unit everywhere needs {_needs(tex.required_size)}; "
        f"on 99% of the surface {_needs(tex.required_size_p99)}"
    ]
    below = tex.below_density_p99
    if below is not None and below.n_faces:
        _, w, h = tex.required_size_p99
        ids = ", ".join(str(int(i)) for i in below.worst)
        more = f" (of {below.n_faces})" if below.n_faces > len(below.worst) else ""
        lines.append(
            f"{tex.name}: at {w}x{h}, {below.n_faces} face{'s' * (below.n_faces != 1)} "
            f"({format_share(below.area_share)} of the surface) fall short of {rho} "
            f"texels/unit; worst faces {ids}{more}"
        )
    return lines


def quality_gate(reports, gates):
    """The quality gate of ``sampeff score``: each gate checked on every report it applies to.

    A gate on a texture score (:data:`sampeff.gate.TEXTURE_GATE_SCORES`) is checked on each
    texture domain of a file, one on a file score on the file; an undefined value (NaN: a
    texture with no scored surface) meets no gate.  The check works on the plain data of
    :meth:`Report.to_dict`, so that results read back from JSON are judged the same way.

    Parameters
    ----------
    reports : iterable of Report or dict
        Scored files, as reports or as :meth:`Report.to_dict` gives them (``source``, the
        file's scores and ``textures``).
    gates : iterable of sampeff.gate.Gate
        From :func:`sampeff.gate.parse_gate`.

    Returns
    -------
    dict or None
        None without gates; else ``{"passed": bool, "gates": [text...], "failures": [...]}``,
        one failure per (file, texture, gate) not met, in the order of the files, then
        their textures, then the gates: ``path``, ``texture`` (the domain's name; None for
        a file score), ``score``, ``op``, ``threshold``, ``value`` (None: undefined),
        ``gate`` (the text) and ``reason`` (the failure in words, as on stderr).

    Examples
    --------
    >>> from sampeff.gate import parse_gate
    >>> doc = {"source": "a.obj", "n_degenerate_uv": 0,
    ...        "textures": [{"name": "body", "efficiency_2": 0.25}]}
    >>> out = quality_gate([doc], [parse_gate("efficiency_2>=0.3")])
    >>> out["passed"], out["failures"][0]["texture"], out["failures"][0]["reason"]
    (False, 'body', "texture 'body': efficiency_2 0.25 < 0.3")
    """
    gates = list(gates)
    if not gates:
        return None
    failures = []
    for res in reports:
        if isinstance(res, Report):
            res = res.to_dict(charts=False)
        for scope, where in [("file", res)] + [("texture", t) for t in res.get("textures", ())]:
            for g in gates:
                if g.scope != scope or g.passes(where.get(g.score)):
                    continue
                value = g.value_of(where.get(g.score))
                failure = {
                    "path": res.get("source"),
                    "texture": where.get("name") if scope == "texture" else None,
                    "score": g.score,
                    "op": g.op,
                    "threshold": g.threshold,
                    "value": value,
                    "gate": g.text,
                }
                failure["reason"] = _gate_reason(failure)
                failures.append(failure)
    return {"passed": not failures, "gates": [g.text for g in gates], "failures": failures}


def _gate_reason(failure):
    """What was missed, in words: ``texture 'body': efficiency_2 0.25 < 0.3``."""
    from .gate import FAILED_OP

    value = failure["value"]
    where = f"texture {failure['texture']!r}: " if failure.get("texture") is not None else ""
    if value is None:
        return f"{where}{failure['score']} is undefined (no scored surface), gate {failure['gate']}"
    return (f"{where}{failure['score']} {format_number(value)} {FAILED_OP[failure['op']]} "
            f"{format_number(failure['threshold'])}")  # fmt: skip


def gate_message(failure):
    """One line about a failure of :func:`quality_gate`, for an artist: what, where, how far off.

    Parameters
    ----------
    failure : dict
        One of the ``failures`` of :func:`quality_gate`.

    Returns
    -------
    str

    Examples
    --------
    >>> gate_message({"path": "a.obj", "texture": "body", "score": "efficiency_2",
    ...               "op": ">=", "threshold": 0.3, "value": 0.25, "gate": "efficiency_2>=0.3"})
    "a.obj: quality gate failed: texture 'body': efficiency_2 0.25 < 0.3"
    """
    return f"{failure['path']}: quality gate failed: {_gate_reason(failure)}"
