"""The bake test: a band-limited signal baked into the layout, reconstructed, and measured.

Every score sampeff prints is a prediction from sampling theory: a face of
stretch Γ (world units per texel) holds circularly band-limited signals up
to ``f = 1/(2Γ)`` cycles per world unit, so a texture of
``N = (2f)²·M_inf`` texels holds ``f`` everywhere (paper §2.2, DESIGN §8).
:func:`bake_test` checks it on pixels:

1. a signal of band limit ``f`` on the surface (:mod:`._signal`: plane
   waves, unit RMS);
2. baked into each texture at every size of a sweep, point-sampled at the
   texel centres (:mod:`._bake`);
3. read back at random points of the surface through the layout's UVs with
   a filter (:mod:`._reconstruct`), with ``ideal`` seams (the face continued
   beyond its edges: what the theory models) and ``dilate`` seams (what a
   baker gives), reported apart (:mod:`._seams`);
4. compared with the exact signal: global and per-face errors, rank
   correlations of per-face error with ``f·Γ``, ``f·λ1`` and the RMS singular
   value, and the sizes the scores predict (:mod:`._analysis`).

=========================  ====================================================
:func:`bake_test`          the whole test on a mesh: a :class:`BakeTest`
:class:`Signal`            a sum of plane waves; :func:`make_signal`
:func:`bake_texture`       one signal baked at one set of texture sizes
=========================  ====================================================
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ..mesh import UVMesh
from ._analysis import (
    FACE_PREDICTORS,
    MIN_FACE_POINTS,
    error_summary,
    face_predictors,
    face_rms,
    rank_correlation,
)
from ._bake import bake_domain, face_frames
from ._reconstruct import FILTERS
from ._seams import DEFAULT_GUTTER, SEAM_MODES
from ._signal import SIGNAL_KINDS, Signal, make_signal
from ._sweep import (
    DEFAULT_BASE_TEXELS,
    DEFAULT_FACTORS,
    MAX_TEXELS,
    Requirements,
    check_options,
    default_frequency,
    draw_realizations,
    layout_domains,
    measure_size,
    n_faces_over_a_repeat,
    plan_sizes,
)

__all__ = [
    "DEFAULT_BASE_TEXELS",
    "DEFAULT_FACTORS",
    "DEFAULT_GUTTER",
    "FILTERS",
    "MAX_TEXELS",
    "SEAM_MODES",
    "SIGNAL_KINDS",
    "BakeEntry",
    "BakeTest",
    "Signal",
    "bake_test",
    "bake_texture",
    "make_signal",
]

#: default signal realizations the points are pooled over
DEFAULT_REALIZATIONS = 4

#: the scene scores a :class:`BakeTest` keeps, of its first size
_SCORES_SHOWN = ("M_inf", "M_inf_bound", "M_2", "M_2_bound", "M_p99", "M_bilinear",
                 "sander_L2", "sander_Linf", "density_mean", "density_min", "efficiency_inf",
                 "efficiency_2", "utilization")  # fmt: skip


@dataclasses.dataclass(frozen=True)
class BakeEntry:
    """The errors of one texture size and one seam treatment."""

    #: texels of all textures together
    texels: int
    #: (W, H) of each texture domain
    size: list[tuple[int, int]]
    seams: str
    rms_error: float
    p999_error: float
    max_error: float
    #: texels / the M_inf prediction: the factor k of N = k·(2f)²·M_inf
    k: float
    #: texels each score says the band limit needs, at this size's aspect
    predicted_texels: dict[str, float]
    #: ideal seams: share of the filter's texel reads replaced by the continuation
    replaced_share: float | None
    #: Spearman ρ of per-face RMS error with each per-face predictor
    face_correlations: dict[str, float]
    #: faces with enough points to enter the correlations
    n_faces_correlated: int

    def to_dict(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out["size"] = [list(s) for s in self.size]
        return out


@dataclasses.dataclass(frozen=True, eq=False)
class BakeTest:
    """What :func:`bake_test` measured.

    ``entries`` holds one :class:`BakeEntry` per size and seam treatment (sizes
    outer, in the order given).  The per-face arrays (``face_error``,
    ``face_points``: one ``(n_faces,)`` array per entry; ``predictors``: one
    dict per size) and the scoring ``report`` of the first size are kept for
    pictures; :meth:`to_dict` leaves them out.
    """

    source: str
    n_faces: int
    signal: str
    n_waves: int
    #: band limit, cycles per world unit
    frequency: float
    #: how the frequency was chosen
    frequency_source: str
    filter: str
    points: int
    realizations: int
    seed: int
    gutter: int
    #: the scorer's texture domain mode ("unit": UVs wrap; "udim": one domain per tile)
    domain: str
    #: name of each texture domain
    domains: list[str]
    #: scene scores at the first size (M_inf, M_2, their bounds, Sander's, densities)
    scores: dict[str, float]
    entries: list[BakeEntry]
    notes: list[str]
    timings: dict[str, float]
    face_error: list[np.ndarray] = dataclasses.field(default_factory=list, repr=False)
    face_points: list[np.ndarray] = dataclasses.field(default_factory=list, repr=False)
    predictors: list[dict[str, np.ndarray]] = dataclasses.field(default_factory=list, repr=False)
    report: Any = dataclasses.field(default=None, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (NaN stays a float: :func:`sampeff.json_safe` makes it JSON)."""
        out = {
            k: getattr(self, k)
            for k in (
                "source", "n_faces", "signal", "n_waves", "frequency", "frequency_source",
                "filter", "points", "realizations", "seed", "gutter", "domain",
            )
        }  # fmt: skip
        out["domains"] = list(self.domains)
        out["scores"] = dict(self.scores)
        out["entries"] = [e.to_dict() for e in self.entries]
        out["notes"] = list(self.notes)
        out["timings"] = dict(self.timings)
        return out


def bake_texture(mesh, signal, texture_sizes=None):
    """Bake ``signal`` into every texture domain of ``mesh``.

    Parameters
    ----------
    mesh : UVMesh
    signal : Signal
    texture_sizes : sequence of (int, int), optional
        ``(W, H)`` of each of ``mesh.textures`` (default: their own sizes).

    Returns
    -------
    list of (values, owner, Domain)
        Per texture domain: the ``(H, W)`` float32 texels, the ``(H, W)`` int32
        face each texel holds (-1: none), and the domain.

    Examples
    --------
    >>> import sampeff
    >>> sq = sampeff.make_uvmesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]],
    ...                          [[0, 1, 2], [0, 2, 3]], [[0, 0], [1, 0], [1, 1], [0, 1]])
    >>> s = Signal.from_waves([[1.0, 0, 0]], [0.0], [1.0])
    >>> values, owner, _ = bake_texture(sq, s, [(4, 1)])[0]
    >>> values.astype(float).round(4).tolist(), owner.tolist()
    ([[0.7071, -0.7071, -0.7071, 0.7071]], [[1, 1, 0, 0]])
    """
    req = Requirements(mesh)
    sizes = req.native if texture_sizes is None else [tuple(int(x) for x in s)
                                                        for s in texture_sizes]  # fmt: skip
    domains = layout_domains(mesh, req.report(sizes))
    frames = face_frames(mesh, domains)
    return [(*bake_domain(frames, d, signal), d) for d in domains]


def bake_test(
    mesh,
    *,
    frequency=None,
    texels=None,
    sizes=None,
    signal="waves",
    seams=SEAM_MODES,
    filter="bilinear",
    points=10**6,
    realizations=DEFAULT_REALIZATIONS,
    seed=0,
    gutter=DEFAULT_GUTTER,
    uv_set=0,
    progress: Callable[[int, int], None] | None = None,
) -> BakeTest:
    """Bake a band-limited signal into ``mesh``'s layout at several sizes and measure the error.

    Parameters
    ----------
    mesh : UVMesh, str or os.PathLike
    frequency : float, optional
        Band limit f, cycles per world unit.  Default: the limit the smallest
        size holds everywhere by ``M_inf``, ``f = ½·√(N / M_inf)`` (so that
        size is exactly the ``M_inf`` prediction, ``k = 1``).
    texels : int or sequence of int, optional
        Total texel counts of the sweep; every texture is scaled together,
        keeping its aspect.
    sizes : sequence of (int, int), optional
        ``(W, H)`` of every texture, per size of the sweep.  Default (neither
        given): texel counts ``k·N0`` for ``k`` in :data:`DEFAULT_FACTORS`, with
        ``N0`` the layout's own texel count up to :data:`DEFAULT_BASE_TEXELS` --
        or, with ``frequency`` given, ``k·(2f)²·M_inf``.
    signal : {"waves", "broad", "noise"} or Signal
        Test signal (a Signal: one realization, used as given).
    seams : sequence of {"ideal", "dilate"}
    filter : {"bilinear", "bicubic", "lanczos"}
    points : int
        Sample points in all, split evenly over the realizations.
    realizations : int
        Independent signals (seeded) whose errors are pooled.
    seed : int
    gutter : int
        Texels of dilation (``dilate`` seams).
    uv_set : int
        glTF TEXCOORD_n set, when ``mesh`` is a path.
    progress : callable(done, total), optional
        Called after each bake.

    Returns
    -------
    BakeTest

    Raises
    ------
    InvalidOptionError
        Bad options, or a size of more than :data:`MAX_TEXELS` texels.
    DegenerateMeshError
        No face has both a 3D and a UV area.
    """
    from ..api import load

    t_start = time.perf_counter()
    if not isinstance(mesh, UVMesh):
        mesh = load(mesh, uv_set=uv_set)
    texels, sizes, seams = check_options(frequency, texels, sizes, signal, seams, filter,
                                         points, realizations, seed, gutter)  # fmt: skip
    given = isinstance(signal, Signal)
    if given:  # one realization, of the given signal's band limit
        realizations = 1
        frequency = signal.frequency if signal.frequency > 0 else None
    req = Requirements(mesh)
    plan = plan_sizes(req, texels, sizes, frequency)
    frequency, frequency_source = _frequency(req, plan, signal if given else None, frequency)

    fm = req.base.face_metrics
    area, usable = fm.area_3d, ~(fm.degenerate_uv_mask | fm.degenerate_3d_mask)
    notes = _left_out_notes(mesh, req, area, usable)
    draws = draw_realizations(mesh, signal, frequency, points, realizations, seed, area,
                              usable)  # fmt: skip
    face_of = np.concatenate([p.face for p in draws[1]])
    count = np.bincount(face_of, minlength=mesh.n_faces)
    enough = count >= MIN_FACE_POINTS

    timings = {"setup": time.perf_counter() - t_start, "bake": 0.0, "dilate": 0.0,
               "reconstruct": 0.0}  # fmt: skip
    total = len(plan) * realizations
    taps = {"bilinear": 2, "bicubic": 4, "lanczos": 6}[filter] ** 2
    entries, face_errors, face_counts, predictor_list = [], [], [], []
    for i, texture_sizes in enumerate(plan):
        pred, rep = req.predictions(texture_sizes, frequency)
        step = None if progress is None else (
            lambda r, i=i: progress(i * realizations + r + 1, total))  # fmt: skip
        errors = measure_size(mesh, rep, draws, seams, filter, gutter, timings, step)
        preds = face_predictors(rep.face_metrics, frequency)
        predictor_list.append(preds)
        n = req.texels(texture_sizes)
        for s in seams:
            entry, per_face = _entry(n, rep, s, errors[s], pred, preds, count, enough,
                                     replaced_reads=points * taps)  # fmt: skip
            face_errors.append(per_face)
            face_counts.append(count)
            entries.append(entry)
    timings["total"] = time.perf_counter() - t_start
    report = req.report(plan[0], 512)  # the scores shown, with utilization
    return BakeTest(
        source=mesh.source, n_faces=mesh.n_faces,
        signal=signal.kind if given else signal,
        n_waves=draws[0][0].n_waves, frequency=float(frequency),
        frequency_source=frequency_source, filter=filter, points=int(points),
        realizations=int(realizations), seed=int(seed), gutter=int(gutter),
        domain=report.options["domain"], domains=[t.name for t in report.textures],
        scores={k: getattr(report.scores, k) for k in _SCORES_SHOWN},
        entries=entries, notes=notes + list(mesh.notes), timings=timings,
        face_error=face_errors, face_points=face_counts, predictors=predictor_list,
        report=report,
    )  # fmt: skip


def _frequency(req, plan, signal, frequency):
    """``(band limit, how it was chosen)``: the given ``signal``'s, the one given, or the one
    ``M_inf`` says the smallest size of the ``plan`` holds."""
    if signal is not None:
        return signal.frequency, "the given signal's band limit"
    if frequency is None:
        frequency = default_frequency(req, plan[0])
        frequency_source = (
            "default: the band limit M_inf says the smallest size holds, ½·√(N/M_inf)"
        )
        return frequency, frequency_source
    return float(frequency), "given"


def _left_out_notes(mesh, req, area, usable):
    """Notes on the faces the test leaves out: no UV area (no sample points), or too wide
    for their texture (not baked)."""
    notes = []
    n_left = int((~usable & (area > 0)).sum())
    if n_left:
        notes.append(f"{n_left} faces of zero UV area left out of the sample points")
    n_wide = n_faces_over_a_repeat(mesh, req.domains)
    if n_wide:
        notes.append(f"{n_wide} faces span a whole repeat of their texture: not baked (one "
                     "texel would hold several of their points); their points read what the "
                     "other faces baked")  # fmt: skip
    return notes


def _entry(n, rep, s, e, pred, preds, count, enough, *, replaced_reads):
    """The :class:`BakeEntry` of ``n`` texels and seam treatment ``s`` from its errors ``e``,
    and its per-face RMS error; ``replaced_reads``: the filter's texel reads in all."""
    rms, p999, worst = error_summary(e.sum_sq, e.abs_error)
    per_face = face_rms(e.face_sum_sq, count)
    entry = BakeEntry(
        texels=int(n),
        size=[tuple(int(x) for x in t.size) for t in rep.textures],
        seams=s, rms_error=rms, p999_error=p999, max_error=worst,
        k=n / pred["M_inf"] if pred["M_inf"] > 0 else math.inf,
        predicted_texels=pred,
        replaced_share=e.replaced / replaced_reads if s == "ideal" else None,
        face_correlations={
            name: rank_correlation(per_face[enough], preds[name][enough])
            for name in FACE_PREDICTORS
        },
        n_faces_correlated=int(enough.sum()),
    )  # fmt: skip
    return entry, per_face
