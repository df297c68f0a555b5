"""Optimised layouts in a ranking: how much of each method's loss was packing and scale.

:func:`optimized_ranking` takes a ranking of :func:`sampeff.compare` and adds,
for each layout it made, that layout's charts run through
:func:`~sampeff.optimize.optimize` (in a worker process, like the methods: a
crash is a failed entry, the others go on), labelled ``<label>+optimize`` and
ranked with the others.
"""

from __future__ import annotations

from collections.abc import Callable

from ..errors import InvalidOptionError, SampeffError
from ..unwrap import DEFAULT_TIMEOUT, Entry, Ranking, rank_entries, run_jobs, score_entry

__all__ = ["OPTIMIZED_SUFFIX", "OPTIMIZE_OBJECTIVE", "optimized_ranking"]

#: the objective of :func:`sampeff.optimize` each rank key asks for (the others: ``p99``)
OPTIMIZE_OBJECTIVE = {
    "efficiency_inf": "inf",
    "M_inf": "inf",
    "density_min": "inf",
    "efficiency_2": "2",
    "M_2": "2",
    "M_p99": "p99",
    "density_p01": "p99",
}

#: suffix of the label of a method's optimised layout
OPTIMIZED_SUFFIX = "+optimize"


def optimized_ranking(
    ranking: Ranking,
    optimize=True,
    *,
    score_options=None,
    timeout: float = DEFAULT_TIMEOUT,
    jobs: int = 1,
    progress: Callable[[str, int, int], None] | None = None,
) -> Ranking:
    """A ranking with, for each layout made, the optimised layout of its charts.

    Parameters
    ----------
    ranking : Ranking
        From :func:`sampeff.compare` (or :func:`sampeff.unwrap.rank_layouts`).
    optimize : bool or dict
        ``True``, or :func:`~sampeff.optimize.optimize`'s options; the
        objective follows the ranking's key unless given
        (:data:`OPTIMIZE_OBJECTIVE`), and one atlas shape is packed.
    score_options : dict, optional
        The options the ranking's layouts were scored with.
    timeout : float
        Seconds per optimisation before its worker is killed (0: no limit).
    jobs : int
        Workers run at once.
    progress : callable(label, done, total), optional
        Called when an optimisation starts (``0, 0``) and ends (``1, 1``).

    Returns
    -------
    Ranking
        The entries of ``ranking`` and an entry ``<label>+optimize`` for each
        successful one (``optimized_from``, ``optimize_info``; its ``time`` the
        method's seconds plus the optimisation's), ranked together.  An
        optimised layout is never worse than its input on the objective.

    Raises
    ------
    InvalidOptionError
        An option :func:`~sampeff.optimize.optimize` does not take, or out of
        its range (before any worker starts).
    """
    options = _optimize_options(optimize, ranking.rank_by)
    entries = [e for e in ranking.entries if e.optimized_from is None]
    entries += _optimized_entries(entries, options, dict(score_options or {}), timeout=timeout,
                                  jobs=jobs, progress=progress)  # fmt: skip
    return Ranking(ranking.source, ranking.n_faces, ranking.rank_by,
                   rank_entries(entries, ranking.rank_by))  # fmt: skip


def _optimize_options(optimize, rank_by):
    """The options every optimised layout gets: the objective from the rank key unless
    given, one atlas shape; checked before any worker starts."""
    from . import checked_options

    if optimize is True:
        optimize = {}
    if not isinstance(optimize, dict):
        raise InvalidOptionError(
            f"optimize: expected True or a dict of sampeff.optimize's options, got {optimize!r}"
        )
    opts = {"objective": OPTIMIZE_OBJECTIVE.get(rank_by, "p99"), **optimize}
    opts.setdefault("other_aspect", False)  # a ranking has one layout per entry
    return checked_options(opts)


def _optimized_entries(entries, options, score_options, *, timeout, jobs, progress):
    """For every layout that was made: its charts optimised (in worker processes) and scored."""
    from . import optimize

    made = [e for e in entries if e.status == "ok"]
    specs = [(e.label + OPTIMIZED_SUFFIX, optimize, options, "xatlas", e.mesh) for e in made]
    results = run_jobs(None, specs, timeout=timeout, jobs=jobs, progress=progress)
    out = []
    for e, res in zip(made, results, strict=True):
        label = e.label + OPTIMIZED_SUFFIX
        if res[0] != "ok":
            out.append(Entry(label, e.method, dict(e.options), "failed", reason=res[1],
                             time=None, optimized_from=e.label))  # fmt: skip
            continue
        mesh, info, seconds = res[1], res[2], res[3]
        o = Entry(label, e.method, dict(e.options), "ok", mesh=mesh,
                  time=None if e.time is None else e.time + seconds, n_charts=e.n_charts,
                  atlas_size=tuple(mesh.textures[0].size) if mesh.textures else None,
                  n_fallback_charts=e.n_fallback_charts, xatlas_scale=e.xatlas_scale,
                  notes=tuple(info.notes), optimized_from=e.label,
                  optimize_info=info)  # fmt: skip
        try:
            score_entry(o, score_options)
        except SampeffError as err:
            o.status, o.reason, o.report = "failed", f"scoring failed: {err}", None
        out.append(o)
    return out
