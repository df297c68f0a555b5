"""Comparing UV layouts of one mesh: unwrapping methods in worker processes, ranked by score.

:func:`compare` runs unwrapping methods on a mesh, each in its own worker
process (``multiprocessing``, spawn context): libigl and MeshLab can take a
process down with a segfault, or hang, so every method has a timeout and a
method that crashes, hangs or raises is reported as failed, with the exit
signal or the error, while the others go on.  :func:`rank_layouts` does the
same ranking for existing layouts (several files, or several UV sets of one
file) after checking that they share the same geometry.

Ranking
-------
Layouts are sorted by one score, :data:`DEFAULT_RANK_BY` (``efficiency_inf``)
unless told otherwise: the surface area over the texels needed to guarantee
the layout's worst texel density everywhere (DESIGN §2), so 1.0 is an
isometric, fully packed layout.  It is what "how many texels does this
layout need" asks, and it is scale-invariant, so atlases of different sizes
compare.  It is also set by the single worst triangle; ``efficiency_2`` or
``M_p99`` are the robust alternatives (:data:`RANK_KEYS` lists the keys and
whether higher or lower is better).  Ties go to ``efficiency_2``, then to the
label; layouts whose key is NaN come after the others, failed methods last.
Given the same options the ranking is deterministic (xatlas is).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..errors import (
    GeometryMismatchError,
    InvalidOptionError,
    MethodFailedError,
    SampeffError,
    printable,
)
from ..geometry import match_faces, mesh_geometry
from ..mesh import UVMesh
from ..aggregate import HIGHER_IS_BETTER
from ._worker import DEFAULT_TIMEOUT, run_isolated, run_jobs

__all__ = [
    "DEFAULT_RANK_BY",
    "DEFAULT_TIMEOUT",
    "RANK_KEYS",
    "Entry",
    "Ranking",
    "check_same_geometry",
    "compare",
    "match_faces",
    "method_specs",
    "parse_method_spec",
    "rank_entries",
    "rank_layouts",
    "ranking_lines",
    "ranking_table",
    "run_isolated",
    "run_jobs",
    "score_entry",
]

#: the score layouts are ranked by, unless told otherwise
DEFAULT_RANK_BY = "efficiency_inf"

#: rank keys: True where higher is better (:data:`sampeff.aggregate.HIGHER_IS_BETTER`; a layout's
#: seam length and its method's time: lower)
RANK_KEYS = {key: HIGHER_IS_BETTER.get(key, False) for key in (
    "efficiency_inf", "efficiency_2", "M_inf", "M_2", "M_p99", "min_isotropy", "density_min",
    "density_p01", "density_mean", "utilization", "sander_L2", "sander_Linf", "seam_length",
    "n_charts", "n_foldovers", "time",
)}  # fmt: skip


def _check_rank_by(rank_by):
    if rank_by not in RANK_KEYS:
        raise InvalidOptionError(
            f"rank_by: expected one of {', '.join(RANK_KEYS)}, got {rank_by!r}"
        )


@dataclass
class Entry:
    """One layout of a comparison: a method's result, or an existing UV layout."""

    label: str
    #: method name, or None for an existing layout
    method: str | None
    options: dict[str, Any]
    #: "ok" or "failed"
    status: str
    #: why it failed (error message, crash signal, timeout)
    reason: str | None = None
    #: seconds the method took in its worker (None for existing layouts)
    time: float | None = None
    mesh: UVMesh | None = None
    report: Any = None
    seam_length: float = math.nan
    n_charts: int | None = None
    atlas_size: tuple[int, int] | None = None
    n_fallback_charts: int = 0
    #: factor the mesh was scaled by for xatlas's segmentation (1: as given), or None
    xatlas_scale: float | None = None
    notes: tuple[str, ...] = ()
    rank: int | None = None
    #: for an optimised layout (:func:`sampeff.optimize.compare.optimized_ranking`): the label of the
    #: layout it was made from
    optimized_from: str | None = None
    #: for an optimised layout: what :func:`sampeff.optimize` did (its ``OptimizeInfo``)
    optimize_info: Any = None

    def value(self, key) -> float:
        """The entry's value of a rank key (NaN when unknown)."""
        if self.status != "ok" or self.report is None:
            return math.nan
        if key == "seam_length":
            return float(self.seam_length)
        if key == "time":
            return math.nan if self.time is None else float(self.time)
        if key in ("n_charts", "n_foldovers"):
            return float(self.report.defects[key])
        return float(getattr(self.report.scores, key))

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "label": self.label,
            "method": self.method,
            "rank": self.rank,
            "status": self.status,
            "reason": self.reason,
            "time": self.time,
            "options": dict(self.options),
            "n_charts": self.n_charts,
            "atlas_size": list(self.atlas_size) if self.atlas_size else None,
            "n_fallback_charts": self.n_fallback_charts,
            "xatlas_scale": self.xatlas_scale,
            "seam_length": self.seam_length,
            "notes": list(self.notes),
            "optimized_from": self.optimized_from,
            "optimize": _optimize_summary(self.optimize_info),
        }
        if self.report is not None:
            out["scores"] = self.report.scores.as_dict()
            out["defects"] = dict(self.report.defects)
            out["textures"] = [t.to_dict() for t in self.report.textures]
        return out


@dataclass
class Ranking:
    """Entries sorted by rank (failed ones last), and how they were ranked."""

    source: str
    n_faces: int
    rank_by: str
    entries: list[Entry] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "n_faces": self.n_faces,
            "rank_by": self.rank_by,
            "higher_is_better": RANK_KEYS[self.rank_by],
            "entries": [e.to_dict() for e in self.entries],
        }


# ---------------------------------------------------------------------------
# method specs


def parse_method_spec(spec):
    """Split ``name:key=value:key=value`` into a label, a method and its options.

    Parameters
    ----------
    spec : str

    Returns
    -------
    label : str
        The spec itself, stripped.
    method : str
    options : dict of str

    Raises
    ------
    InvalidOptionError
        Unknown method, or an option without ``=``.

    Examples
    --------
    >>> parse_method_spec("slim:energy=arap:iterations=40")
    ('slim:energy=arap:iterations=40', 'slim', {'energy': 'arap', 'iterations': '40'})
    """
    from ._unwrap import METHODS

    label = str(spec).strip()
    name, *parts = label.split(":")
    if name not in METHODS:
        raise InvalidOptionError(f"method: expected one of {', '.join(METHODS)}, got {name!r}")
    options = {}
    for part in parts:
        key, eq, value = part.partition("=")
        if not eq or not key:
            raise InvalidOptionError(f"{label}: expected key=value after ':', got {part!r}")
        options[key.strip()] = value.strip()
    return label, name, options


# ---------------------------------------------------------------------------
# comparison and ranking


def score_entry(entry, score_options):
    """Score an entry's layout (``report``, ``seam_length``, ``n_charts`` set in place)."""
    from ..api import score_mesh
    from ._segment import uv_seam_length

    m = entry.mesh
    entry.report = score_mesh(m, **score_options)
    entry.seam_length = uv_seam_length(m.vertices, m.faces, m.uv, m.uv_faces)
    if entry.n_charts is None:
        entry.n_charts = int(entry.report.defects["n_charts"])


def rank_entries(entries, rank_by=DEFAULT_RANK_BY):
    """Sort entries by a rank key and number them 1, 2, ... (failed ones last, unranked).

    Parameters
    ----------
    entries : list of Entry
    rank_by : str
        One of :data:`RANK_KEYS`.

    Returns
    -------
    entries : list of Entry
        Sorted; ``rank`` set on every successful entry.

    Raises
    ------
    InvalidOptionError
        Unknown rank key.
    """
    _check_rank_by(rank_by)
    sign = -1.0 if RANK_KEYS[rank_by] else 1.0

    def key(e):
        v, tie = e.value(rank_by), e.value("efficiency_2")
        return (
            e.status != "ok",
            math.isnan(v),
            sign * v if not math.isnan(v) else 0.0,
            -tie if not math.isnan(tie) else 0.0,
            e.label,
        )

    ordered = sorted(entries, key=key)
    rank = 0
    for e in ordered:
        if e.status == "ok":
            rank += 1
            e.rank = rank
        else:
            e.rank = None
    return ordered


def method_specs(methods, options):
    """Resolve method specs and shared options into what the workers run.

    Parameters
    ----------
    methods : sequence
        Specs (``name`` or ``name:key=value:...``) or ``(label, function)`` pairs.
    options : dict or None
        Options for every method that accepts them (a spec's own win).

    Returns
    -------
    specs : list of (label, method, options, family, name)
        ``method`` is the name or the function; ``name`` is None for functions.

    Raises
    ------
    InvalidOptionError
        Unknown method or option, a label listed twice, or a shared option
        that no listed method accepts.

    Examples
    --------
    >>> [s[:3] for s in method_specs(["xatlas", "slim:iterations=5"], {"padding": 2})][1][2]["iterations"]
    5
    """
    from ._unwrap import METHODS, method_options, resolve_options

    specs, seen = [], set()
    common = dict(options or {})
    used = set()
    for m in methods:
        if isinstance(m, tuple) and callable(m[1]):
            label, fn = m
            specs.append((str(label), fn, {}, "custom", None))
            continue
        label, name, own = parse_method_spec(m)
        if label in seen:
            raise InvalidOptionError(f"methods: {label!r} is listed twice")
        seen.add(label)
        accepted = method_options(name)
        shared = {k: v for k, v in common.items() if k in accepted}
        used.update(shared)
        opts = resolve_options(name, {**shared, **own})
        specs.append((label, name, opts, METHODS[name].family, name))
    unknown = set(common) - used
    if unknown and specs and all(s[4] is not None for s in specs):
        raise InvalidOptionError(
            f"option {min(unknown)!r} is accepted by none of the methods "
            f"{', '.join(s[0] for s in specs)}"
        )
    return specs


def _check_score_options(score_options):
    """Refuse score options that :func:`sampeff.api.score_mesh` does not take, before the
    workers run (they would fail only when the layouts are scored)."""
    import inspect

    from ..api import score_mesh

    params = inspect.signature(score_mesh).parameters
    known = {k for k, p in params.items() if p.kind == p.KEYWORD_ONLY or k != "mesh"}
    unknown = sorted(set(score_options or {}) - known - {"mesh"})
    if unknown:
        raise InvalidOptionError(
            f"score_options: unknown {', '.join(map(repr, unknown))}; expected some of "
            f"{', '.join(sorted(known - {'mesh', 'progress'}))}"
        )


def compare(
    mesh,
    methods=None,
    *,
    options=None,
    rank_by=DEFAULT_RANK_BY,
    timeout=DEFAULT_TIMEOUT,
    jobs=None,
    score_options=None,
    progress: Callable[[str, int, int], None] | None = None,
    source: str | None = None,
) -> Ranking:
    """Unwrap a mesh with several methods, each in a worker process, score and rank them.

    Parameters
    ----------
    mesh : UVMesh or (vertices, faces)
    methods : sequence, optional
        Method specs ``name`` or ``name:key=value:...`` (see
        :func:`parse_method_spec`); default :data:`sampeff.unwrap.DEFAULT_METHODS`.
        An entry may also be a ``(label, function)`` pair, ``function(mesh,
        **options) -> UVMesh`` importable by the worker (for experiments and
        tests).
    options : dict, optional
        Options given to every method that accepts them (pack options reach
        all methods, so the comparison stays fair); a spec's own options win.
    rank_by : str
        One of :data:`RANK_KEYS`.
    timeout : float
        Seconds per method before its worker is killed (0: no limit).
    jobs : int, optional
        Workers run at once (default: the CPUs this process may use).  Each
        method's layout and scores are the same whatever the number.
    score_options : dict, optional
        Keyword options of :func:`sampeff.api.score_mesh` (``strict``,
        ``lattice``, ...).
    progress : callable(label, done, total), optional
        Called when a method starts (``0, 0``), as it advances, and when it
        ends (``1, 1``).
    source : str, optional
        Name of the mesh in the ranking (default: the UVMesh's source, or
        ``"<arrays>"`` for plain arrays).

    Returns
    -------
    Ranking

    Raises
    ------
    InvalidOptionError
        Unknown method, option, rank key or score option (before any worker
        starts).
    MethodFailedError
        The calling script has no ``if __name__ == "__main__":`` guard.

    Notes
    -----
    Workers are started with ``multiprocessing``'s spawn method, which runs
    the calling script again in each worker: a script that calls this function
    needs the ``if __name__ == "__main__":`` guard (without it the first
    worker exits at once and this function raises a ``MethodFailedError``
    that says so).  The timeout covers a worker's start-up; a worker that dies
    while it starts is a failed method.
    """
    from ._unwrap import DEFAULT_METHODS

    _check_rank_by(rank_by)
    _, faces, base = mesh_geometry(mesh)
    _check_score_options(score_options)
    specs = method_specs(list(methods) if methods is not None else DEFAULT_METHODS, options)
    results = run_jobs(mesh, [s[:4] for s in specs], timeout=timeout, jobs=jobs, progress=progress)
    entries = []
    for (label, _, opts, _, name), res in zip(specs, results):
        if res[0] == "ok":
            out, info, seconds = res[1], res[2], res[3]
            e = Entry(label, name, opts, "ok", time=seconds, mesh=out, notes=out.notes)
            if info is not None:
                e.n_charts, e.atlas_size = info.n_charts, tuple(info.atlas_size)
                e.n_fallback_charts = info.n_fallback_charts
                e.xatlas_scale = info.xatlas_scale
            try:
                score_entry(e, dict(score_options or {}))
            except SampeffError as err:
                e.status, e.reason, e.report = "failed", f"scoring failed: {err}", None
        else:
            e = Entry(label, name, opts, "failed", reason=res[1], time=res[2])
        entries.append(e)
    if source is None:
        source = base.source if base is not None else "<arrays>"
    return Ranking(source, len(faces), rank_by, rank_entries(entries, rank_by))


def _optimize_summary(info):
    """The JSON of an optimised entry's :class:`~sampeff.optimize.OptimizeInfo`: what was
    optimised and won (the scores are the entry's own)."""
    if info is None:
        return None
    d = info.to_dict()
    return {
        "objective": d["objective"],
        "score": d["score"],
        "transform": d["transform"],
        "padding": d["padding"],
        "gain": d["gain"],
        "textures": [
            {k: t[k] for k in ("name", "size_before", "size_after", "transform", "kept_input")}
            for t in d["textures"]
        ],
        "notes": d["notes"],
    }


def check_same_geometry(reference, other, *, rtol=1e-6):
    """Raise unless two meshes have the same triangles (any order, any vertex numbering).

    Vertices are welded by position; positions match within ``rtol`` times
    the reference's bounding-box diagonal (float32 storage and text
    rounding); faces match as vertex sets, so winding and corner order do not
    matter.

    Parameters
    ----------
    reference, other : UVMesh
    rtol : float

    Raises
    ------
    GeometryMismatchError
        Different triangle counts, a vertex with no match, or a triangle of
        one that the other does not have; the message names both sources.

    Examples
    --------
    >>> from sampeff.mesh import make_uvmesh
    >>> a = make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], [[0, 0], [1, 0], [0, 1]], source="a.obj")
    >>> b = make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 2, 0]], [[0, 1, 2]], [[0, 0], [1, 0], [0, 1]], source="b.obj")
    >>> check_same_geometry(a, a)
    >>> check_same_geometry(a, b)
    Traceback (most recent call last):
    ...
    sampeff.errors.GeometryMismatchError: b.obj: geometry differs from a.obj: vertex 2 at [0.0, 2.0, 0.0] is at no vertex of the reference (within 1.53e-06; 1 such)
    """
    try:
        match_faces(reference.vertices, reference.faces, other.vertices, other.faces, rtol=rtol)
    except MethodFailedError as err:
        raise GeometryMismatchError(
            f"{other.source}: geometry differs from {reference.source}: {err}"
        ) from None


def rank_layouts(meshes, labels=None, *, rank_by=DEFAULT_RANK_BY, score_options=None) -> Ranking:
    """Rank existing UV layouts of one mesh (several files, or UV sets of one file).

    Parameters
    ----------
    meshes : sequence of UVMesh
        Layouts of the same geometry (checked with :func:`check_same_geometry`).
    labels : sequence of str, optional
        Names of the layouts (default: each mesh's source).
    rank_by : str
        One of :data:`RANK_KEYS`.
    score_options : dict, optional
        Keyword options of :func:`sampeff.api.score_mesh`.

    Returns
    -------
    Ranking

    Raises
    ------
    GeometryMismatchError
        A layout's geometry differs from the first one's.
    InvalidOptionError
        Unknown rank key, no layout, or labels of the wrong length.
    """
    meshes = list(meshes)
    if not meshes:
        raise InvalidOptionError("rank_layouts: expected at least one layout, got none")
    _check_rank_by(rank_by)
    _check_score_options(score_options)
    labels = [m.source for m in meshes] if labels is None else [str(x) for x in labels]
    if len(labels) != len(meshes):
        raise InvalidOptionError(f"labels: expected {len(meshes)}, got {len(labels)}")
    if len(set(labels)) != len(labels):
        labels = [f"{lab} #{i}" for i, lab in enumerate(labels)]
    for m in meshes[1:]:
        check_same_geometry(meshes[0], m)
    entries = []
    for label, m in zip(labels, meshes):
        e = Entry(label, None, {}, "ok", mesh=m, notes=m.notes)
        score_entry(e, dict(score_options or {}))
        entries.append(e)
    return Ranking(meshes[0].source, meshes[0].n_faces, rank_by, rank_entries(entries, rank_by))


# ---------------------------------------------------------------------------
# the table

#: columns of the ranking table: (key, header)
TABLE_COLUMNS = (
    ("M_inf", "M_inf"),
    ("M_2", "M_2"),
    ("M_p99", "M_p99"),
    ("efficiency_inf", "eff_inf"),
    ("efficiency_2", "eff_2"),
    ("min_isotropy", "min_iso"),
    ("density_min", "dens_min"),
    ("density_p01", "dens_p01"),
    ("n_charts", "charts"),
    ("seam_length", "seams"),
    ("utilization", "util"),
    ("n_foldovers", "folds"),
    ("time", "time_s"),
)

#: the columns of the ranking's first table (the ranking key is added when it is not one);
#: the others go to the detail table under it, so that each fits :data:`TABLE_WIDTH`
HEADLINE_COLUMNS = ("M_inf", "M_p99", "efficiency_inf", "efficiency_2", "time")

#: columns a ranking table fits in, whatever the terminal (labels longer than their column
#: are folded onto several lines)
TABLE_WIDTH = 100

#: widest layout label column
_LABEL_WIDTH = 24


def _cell(entry, key):
    from ..report import format_number

    v = entry.value(key)
    if key in ("n_charts", "n_foldovers"):
        return "-" if math.isnan(v) else str(int(v))
    if key == "time":
        return "-" if math.isnan(v) else f"{v:.2f}"
    return format_number(v)


def ranking_table(ranking):
    """Rich Tables of a ranking, one row per layout, best first, failed rows dimmed: the
    headline scores and the ranking key, then the detail under it.  Each table fits
    :data:`TABLE_WIDTH` columns (no vertical rules, two spaces between columns).

    Returns
    -------
    rich.console.Group
        The title line (file, triangles, ranking key) and the two tables.
    """
    from rich import box
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    better = "higher" if RANK_KEYS[ranking.rank_by] else "lower"
    title = (
        f"{ranking.source}: {ranking.n_faces} triangles; ranked by {ranking.rank_by} "
        f"({better} is better)"
    )
    timed = any(e.time is not None for e in ranking.entries)
    headline = [k for k in HEADLINE_COLUMNS if k != "time" or timed]
    if ranking.rank_by not in headline:
        headline.insert(0, ranking.rank_by)
    detail = [k for k, _ in TABLE_COLUMNS if k not in headline and k != "time"]
    headers = dict(TABLE_COLUMNS)
    tables = []
    for t, keys in enumerate((headline, detail)):
        table = Table(box=box.SIMPLE_HEAD, pad_edge=False, padding=(0, 1, 0, 0))
        table.add_column("#", justify="right")
        if t == 0:  # the detail rows are named by their rank
            table.add_column("layout", overflow="fold", max_width=_LABEL_WIDTH)
            table.add_column("size")
        for key in keys:
            style = "bold" if key == ranking.rank_by else None
            table.add_column(headers.get(key, key), justify="right", style=style)
        for e in ranking.entries:
            if e.status != "ok":
                if t == 0:  # a failed layout has no detail
                    cells = ["-", printable(e.label), "failed"]
                    cells += ["-" if k != "time" or e.time is None else f"{e.time:.2f}"
                              for k in keys]  # fmt: skip
                    table.add_row(*cells, style="dim")
                continue
            cells = [str(e.rank)]
            if t == 0:
                tex = e.report.textures
                cells.append(printable(e.label))
                cells.append(f"{tex[0].size[0]}x{tex[0].size[1]}"
                             + (f"+{len(tex) - 1}" if len(tex) > 1 else ""))  # fmt: skip
            table.add_row(*cells, *[_cell(e, k) for k in keys])
        tables.append(table)
    # the title is a line of its own: it names the file, however long its path
    return Group(Text(printable(title)), *tables)


def ranking_lines(ranking):
    """Lines under the table: the failures with their reasons, fallbacks, units."""
    from ..report import format_number

    lines = []
    by_label = {e.label: e for e in ranking.entries}
    for e in ranking.entries:
        if e.status != "ok":
            lines.append(f"failed: {e.label}: {e.reason}")
        elif e.n_fallback_charts and e.optimized_from is None:
            fb = [n for n in e.notes if "fell back" in n]
            lines.append(f"note: {e.label}: {fb[0] if fb else e.n_fallback_charts}")
    for e in ranking.entries:
        made = by_label.get(e.optimized_from) if e.optimized_from is not None else None
        if e.status != "ok" or made is None or e.optimize_info is None:
            continue
        key = e.optimize_info.score_name
        used = sorted({t["transform"] for t in e.optimize_info.textures if not t["kept_input"]})
        b, a = made.value(key), e.value(key)
        gain = f"{b / a:.3g}x fewer texels" if a > 0 and b / a > 1 else "no gain"
        lines.append(
            f"optimize: {made.label}: {key} {format_number(b)} -> {format_number(a)} ({gain}; "
            f"efficiency_inf {format_number(made.value('efficiency_inf'))} -> "
            f"{format_number(e.value('efficiency_inf'))}): "
            + (f"its charts' {'/'.join(used)} maps and scales, repacked" if used
               else "its input layout kept (repacked, it would need more texels)")
        )  # fmt: skip
    units = (
        "M in world units squared (texels needed at one texel per world unit); densities in "
        "texels per world unit at each layout's own atlas size; seams in world units"
    )
    if any(e.time is not None for e in ranking.entries):  # compare: methods were run
        units += (
            "; time: the method's seconds in its worker (segmentation, flattening and "
            "packing; imports and scoring excluded; an optimised layout's add the "
            "optimisation's)"
        )
    lines.append(units)
    return [printable(line) for line in lines]
