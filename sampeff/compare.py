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
import multiprocessing
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import GeometryMismatchError, InvalidOptionError, MethodFailedError, SampeffError
from .mesh import UVMesh

__all__ = [
    "DEFAULT_RANK_BY",
    "DEFAULT_TIMEOUT",
    "RANK_KEYS",
    "Entry",
    "Ranking",
    "check_same_geometry",
    "compare",
    "parse_method_spec",
    "rank_entries",
    "rank_layouts",
    "run_isolated",
    "ranking_table",
    "ranking_lines",
]

#: the score layouts are ranked by, unless told otherwise
DEFAULT_RANK_BY = "efficiency_inf"
#: seconds a method may run in its worker before it is killed
DEFAULT_TIMEOUT = 600.0

#: rank keys: True where higher is better
RANK_KEYS = {
    "efficiency_inf": True,
    "efficiency_2": True,
    "M_inf": False,
    "M_2": False,
    "M_p99": False,
    "min_isotropy": True,
    "density_min": True,
    "density_p01": True,
    "density_mean": True,
    "utilization": True,
    "sander_L2": False,
    "sander_Linf": False,
    "seam_length": False,
    "n_charts": False,
    "n_foldovers": False,
    "time": False,
}

#: modules a worker imports before its clock starts, by method family
_FAMILY_IMPORTS = {"xatlas": ("xatlas",), "libigl": ("xatlas", "igl"), "pymeshlab": ("xatlas", "igl", "pymeshlab")}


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
    notes: tuple[str, ...] = ()
    rank: int | None = None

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
            "seam_length": self.seam_length,
            "notes": list(self.notes),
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
    from .unwrap import METHODS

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
# the worker


def _worker(conn, method, mesh, options, family, log_path):
    """Run one method in a worker process; report progress and the result through ``conn``.

    The worker's stdout and stderr (native libraries print there) go to
    ``log_path``: the caller's stdout carries results only, and the log's
    tail explains a crash.
    """
    import importlib
    import os
    import sys

    log = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(log, 1)
    os.dup2(log, 2)
    os.close(log)
    try:
        for name in _FAMILY_IMPORTS.get(family, ()):
            importlib.import_module(name)
        from .unwrap import unwrap_with_info

        def tick(done, total):
            conn.send(("progress", int(done), int(total)))

        t0 = time.perf_counter()
        if callable(method):
            out, info = method(mesh, **options), None
        else:
            out, info = unwrap_with_info(mesh, method, progress=tick, **options)
        seconds = time.perf_counter() - t0
        conn.send(("ok", out, info, seconds))
    except SampeffError as err:
        conn.send(("error", f"{err}"))
    except Exception as err:  # a method's own failure, reported with its type
        conn.send(("error", f"{type(err).__name__}: {err}"))
    finally:
        conn.close()


def _exit_reason(code):
    if code is None:
        return "worker vanished"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"crashed ({name}, exit signal {-code})"
    return f"worker exited with code {code} before reporting a result"


def _log_tail(path, n=300):
    try:
        with open(path, "rb") as fh:
            fh.seek(0, 2)
            size = fh.tell()
            fh.seek(max(0, size - 4 * n))
            text = fh.read().decode("utf-8", "replace")
    except OSError:
        return ""
    lines = [" ".join(x.split()) for x in text.splitlines() if x.strip()]
    tail = " | ".join(lines[-4:])
    return tail[-n:]


class _Job:
    def __init__(self, ctx, index, label, method, mesh, options, family, timeout):
        import tempfile

        self.index, self.label, self.timeout = index, label, timeout
        fd, self.log_path = tempfile.mkstemp(prefix="sampeff-worker-", suffix=".log")
        import os

        os.close(fd)
        self.recv, send = ctx.Pipe(duplex=False)
        self.proc = ctx.Process(
            target=_worker, args=(send, method, mesh, options, family, self.log_path),
            daemon=True,
        )  # fmt: skip
        self.proc.start()
        send.close()
        self.start = time.perf_counter()
        self.result = None  # ("ok", mesh, info, seconds) or ("failed", reason, seconds)

    def elapsed(self):
        return time.perf_counter() - self.start

    def drain(self, progress):
        """Read what the worker sent; True once a final result is in."""
        try:
            while self.result is None and self.recv.poll():
                msg = self.recv.recv()
                if msg[0] == "progress":
                    if progress:
                        progress(self.label, msg[1], msg[2])
                elif msg[0] == "ok":
                    self.result = msg
                else:
                    self.result = ("failed", msg[1], self.elapsed())
        except (EOFError, OSError):
            self.proc.join(5)
            self.result = ("failed", self._died(), self.elapsed())
        return self.result is not None

    def _died(self):
        reason = _exit_reason(self.proc.exitcode)
        tail = _log_tail(self.log_path)
        return f"{reason}; its last output: {tail}" if tail else reason

    def check(self):
        """Timeouts and silent deaths; True once the job is over."""
        if self.result is not None:
            return True
        if not self.proc.is_alive():
            self.proc.join()
            if not self.drain(None):
                self.result = ("failed", self._died(), self.elapsed())
            return True
        if self.timeout and self.elapsed() > self.timeout:
            self.kill()
            self.result = ("failed", f"timed out after {self.timeout:g} s (killed)", self.elapsed())
            return True
        return False

    def kill(self):
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(5)

    def close(self):
        import os

        self.kill()
        self.recv.close()
        try:
            os.unlink(self.log_path)
        except OSError:
            pass


def _run_jobs(mesh, specs, *, timeout, jobs, progress):
    """Run (label, method, options, family) specs in workers; results in spec order."""
    from multiprocessing.connection import wait

    ctx = multiprocessing.get_context("spawn")
    pending = list(enumerate(specs))
    active, results = [], [None] * len(specs)
    try:
        while pending or active:
            while pending and len(active) < max(int(jobs), 1):
                i, (label, method, options, family) = pending.pop(0)
                if progress:
                    progress(label, 0, 0)
                active.append(_Job(ctx, i, label, method, mesh, options, family, timeout))
            wait([j.recv for j in active] + [j.proc.sentinel for j in active], timeout=0.2)
            for job in list(active):
                job.drain(progress)
                if job.check():
                    results[job.index] = job.result
                    active.remove(job)
                    job.close()
                    if progress:
                        progress(job.label, 1, 1)
    finally:
        for job in active:
            job.close()
    return results


def run_isolated(mesh, method="xatlas", *, timeout=DEFAULT_TIMEOUT, progress=None, **options):
    """:func:`sampeff.unwrap.unwrap_with_info` in a worker process, so a crash cannot take the caller down.

    Parameters
    ----------
    mesh : UVMesh or (vertices, faces)
    method : str
    timeout : float
        Seconds before the worker is killed (0: no limit).
    progress : callable(done, total), optional
    **options
        The method's options.

    Returns
    -------
    mesh : UVMesh
    info : UnwrapInfo
    seconds : float
        Time the method took in the worker.

    Raises
    ------
    MethodFailedError
        The method raised, crashed (the exit signal is named) or timed out.
    InvalidOptionError
        Unknown method or options (checked before a worker starts).
    """
    from .unwrap import METHODS, resolve_options

    resolve_options(method, options)
    tick = None if progress is None else (lambda label, done, total: progress(done, total))
    (res,) = _run_jobs(
        mesh, [(method, method, options, METHODS[method].family)],
        timeout=timeout, jobs=1, progress=tick,
    )  # fmt: skip
    if res[0] != "ok":
        raise MethodFailedError(f"{method}: {res[1]}")
    return res[1], res[2], res[3]


# ---------------------------------------------------------------------------
# comparison and ranking


def _score_entry(entry, score_options):
    from .api import score_mesh
    from .segmentation import uv_seam_length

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
    if rank_by not in RANK_KEYS:
        raise InvalidOptionError(f"rank_by: expected one of {', '.join(RANK_KEYS)}, got {rank_by!r}")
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


def _method_specs(methods, options):
    from .unwrap import METHODS, method_options, resolve_options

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
            f"option {sorted(unknown)[0]!r} is accepted by none of the methods "
            f"{', '.join(s[0] for s in specs)}"
        )
    return specs


def compare(
    mesh,
    methods=None,
    *,
    options=None,
    rank_by=DEFAULT_RANK_BY,
    timeout=DEFAULT_TIMEOUT,
    jobs=1,
    score_options=None,
    progress: Callable[[str, int, int], None] | None = None,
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
    jobs : int
        Workers run at once.
    score_options : dict, optional
        Keyword options of :func:`sampeff.api.score_mesh` (``strict``,
        ``lattice``, ...).
    progress : callable(label, done, total), optional
        Called when a method starts (``0, 0``), as it advances, and when it
        ends (``1, 1``).

    Returns
    -------
    Ranking

    Raises
    ------
    InvalidOptionError
        Unknown method, option or rank key (before any worker starts).
    """
    from .unwrap import DEFAULT_METHODS, _geometry

    if rank_by not in RANK_KEYS:
        raise InvalidOptionError(f"rank_by: expected one of {', '.join(RANK_KEYS)}, got {rank_by!r}")
    vertices, faces, base = _geometry(mesh)
    specs = _method_specs(list(methods) if methods is not None else DEFAULT_METHODS, options)
    results = _run_jobs(
        mesh, [s[:4] for s in specs], timeout=timeout, jobs=jobs, progress=progress
    )
    entries = []
    for (label, _, opts, _, name), res in zip(specs, results):
        if res[0] == "ok":
            out, info, seconds = res[1], res[2], res[3]
            e = Entry(label, name, opts, "ok", time=seconds, mesh=out, notes=out.notes)
            if info is not None:
                e.n_charts, e.atlas_size = info.n_charts, tuple(info.atlas_size)
                e.n_fallback_charts = info.n_fallback_charts
            try:
                _score_entry(e, dict(score_options or {}))
            except SampeffError as err:
                e.status, e.reason, e.report = "failed", f"scoring failed: {err}", None
        else:
            e = Entry(label, name, opts, "failed", reason=res[1], time=res[2])
        entries.append(e)
    source = base.source if base is not None else "<arrays>"
    return Ranking(source, int(len(faces)), rank_by, rank_entries(entries, rank_by))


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
    from .unwrap import match_faces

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
    if rank_by not in RANK_KEYS:
        raise InvalidOptionError(f"rank_by: expected one of {', '.join(RANK_KEYS)}, got {rank_by!r}")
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
        _score_entry(e, dict(score_options or {}))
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


def _cell(entry, key):
    from .report import format_number

    v = entry.value(key)
    if key in ("n_charts", "n_foldovers"):
        return "-" if math.isnan(v) else str(int(v))
    if key == "time":
        return "-" if math.isnan(v) else f"{v:.2f}"
    return format_number(v)


def ranking_table(ranking):
    """A rich Table of a ranking: one row per layout, best first; failed rows dimmed."""
    from rich.table import Table

    better = "higher" if RANK_KEYS[ranking.rank_by] else "lower"
    title = (
        f"{ranking.source}: {ranking.n_faces} triangles; ranked by {ranking.rank_by} "
        f"({better} is better)"
    )
    table = Table(title=title, title_justify="left", pad_edge=False)
    table.add_column("#", justify="right")
    table.add_column("layout", overflow="fold", max_width=36)
    table.add_column("size")
    for key, header in TABLE_COLUMNS:
        style = "bold" if key == ranking.rank_by else None
        table.add_column(header, justify="right", style=style)
    for e in ranking.entries:
        if e.status != "ok":
            cells = ["-", e.label, "failed"] + ["-"] * (len(TABLE_COLUMNS) - 1)
            cells.append("-" if e.time is None else f"{e.time:.2f}")
            table.add_row(*cells, style="dim")
            continue
        tex = e.report.textures
        size = f"{tex[0].size[0]}x{tex[0].size[1]}" + (f"+{len(tex) - 1}" if len(tex) > 1 else "")
        table.add_row(str(e.rank), e.label, size, *[_cell(e, k) for k, _ in TABLE_COLUMNS])
    return table


def ranking_lines(ranking):
    """Lines under the table: the failures with their reasons, fallbacks, units."""
    lines = []
    for e in ranking.entries:
        if e.status != "ok":
            lines.append(f"failed: {e.label}: {e.reason}")
        elif e.n_fallback_charts:
            fb = [n for n in e.notes if "fell back" in n]
            lines.append(f"note: {e.label}: {fb[0] if fb else e.n_fallback_charts}")
    lines.append(
        "M in world units squared (texels needed at one texel per world unit); densities in "
        "texels per world unit at each layout's own atlas size; seams in world units"
    )
    return lines
