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

from ..errors import InvalidOptionError
from ..mesh import UVMesh
from ._analysis import (
    FACE_PREDICTORS,
    MIN_FACE_POINTS,
    error_summary,
    face_predictors,
    face_rms,
    predicted_texels,
    rank_correlation,
)
from ._bake import Domain, bake_domain, face_frames
from ._reconstruct import FILTERS, reconstruct, sample_points
from ._seams import DEFAULT_GUTTER, SEAM_MODES, dilated, dilation_source
from ._signal import SIGNAL_KINDS, Signal, make_signal, signal_values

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

#: default sweep: these multiples of the smallest size (texel counts)
DEFAULT_FACTORS = (1, 4, 16, 64)
#: default smallest size: the layout's own texel count, at most this many texels
DEFAULT_BASE_TEXELS = 256 * 256
#: most texels of one size of a sweep (about 5800²; ~1 GB of bake and filter state)
MAX_TEXELS = 1 << 25
#: default signal realizations the points are pooled over
DEFAULT_REALIZATIONS = 4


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


def _checked_options(frequency, texels, sizes, signal, seams, filter, points, realizations, seed,
                     gutter):  # fmt: skip
    if frequency is not None:
        if isinstance(frequency, bool) or not isinstance(frequency, int | float | np.number):
            raise InvalidOptionError(f"frequency: expected a positive number, got {frequency!r}")
        if not (math.isfinite(frequency) and frequency > 0):
            raise InvalidOptionError(
                f"frequency: expected a positive finite number, got {frequency!r}"
            )
    if texels is not None and sizes is not None:
        raise InvalidOptionError("texels and sizes: give one or the other")
    if texels is not None:
        texels = [texels] if isinstance(texels, int | np.integer) else list(texels)
        if not texels or not all(
            isinstance(n, int | np.integer) and not isinstance(n, bool) and 1 <= n <= MAX_TEXELS
            for n in texels
        ):
            raise InvalidOptionError(
                f"texels: expected texel counts from 1 to {MAX_TEXELS}, got {texels!r}"
            )
        texels = [int(n) for n in texels]
    if sizes is not None:
        sizes = list(sizes)
        good = bool(sizes)
        for s in sizes:
            try:
                w, h = s
                good &= all(isinstance(x, int | np.integer) and not isinstance(x, bool) and x >= 1
                            for x in (w, h))  # fmt: skip
            except (TypeError, ValueError):
                good = False
        if not good:
            raise InvalidOptionError(
                f"sizes: expected (W, H) pairs of positive integers, got {sizes!r}"
            )
        sizes = [(int(w), int(h)) for w, h in sizes]
    if not isinstance(signal, Signal) and signal not in SIGNAL_KINDS:
        raise InvalidOptionError(
            f"signal: expected one of {', '.join(SIGNAL_KINDS)} or a Signal, got {signal!r}"
        )
    seams = (seams,) if isinstance(seams, str) else tuple(seams)
    if not seams or any(s not in SEAM_MODES for s in seams) or len(set(seams)) < len(seams):
        raise InvalidOptionError(
            f"seams: expected some of {', '.join(SEAM_MODES)} (each once), got {seams!r}"
        )
    if filter not in FILTERS:
        raise InvalidOptionError(f"filter: expected one of {', '.join(FILTERS)}, got {filter!r}")
    for name, value, low in (("points", points, 1), ("realizations", realizations, 1),
                             ("seed", seed, 0), ("gutter", gutter, 0)):  # fmt: skip
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise InvalidOptionError(f"{name}: expected an integer >= {low}, got {value!r}")
    if points < realizations:
        raise InvalidOptionError(
            f"points: expected at least one point per realization ({realizations}), got {points}"
        )
    return texels, sizes, seams


def _with_sizes(mesh, texture_sizes):
    """``mesh`` with its textures resized (no copy of the arrays)."""
    textures = tuple(dataclasses.replace(t, size=s) for t, s in zip(mesh.textures, texture_sizes))
    return dataclasses.replace(mesh, textures=textures)


def _native_sizes(mesh):
    from ..api import DEFAULT_TEXTURE_SIZE

    return [tuple(t.size) if t.size is not None else DEFAULT_TEXTURE_SIZE for t in mesh.textures]


def _scaled_sizes(native, texels, tiles_per_texture):
    """Texture sizes scaled together so that all domains hold about ``texels`` texels."""
    total = sum(w * h * n for (w, h), n in zip(native, tiles_per_texture))
    scale = math.sqrt(texels / total)
    return [(max(1, round(w * scale)), max(1, round(h * scale))) for w, h in native]


def _domains(mesh, report):
    """The bake's :class:`Domain` of each of the report's texture domains."""
    from ..charts import uv_outside_unit_mask

    face_domain = np.asarray(report.face_arrays["domain"])
    outside = uv_outside_unit_mask(mesh.uv, mesh.uv_faces)
    mode = report.options["domain"]
    order = np.argsort(face_domain, kind="stable")
    bounds = np.searchsorted(face_domain[order], np.arange(len(report.textures) + 1))
    out = []
    for d, tex in enumerate(report.textures):
        faces = np.sort(order[bounds[d] : bounds[d + 1]])
        offset = np.zeros(2)
        if tex.tile is not None:
            t = tex.tile - 1001
            offset = np.array([t % 10, t // 10], dtype=np.float64)
        wrap = mode == "unit" and bool(outside[faces].any())
        out.append(Domain(faces, int(tex.size[0]), int(tex.size[1]), wrap, offset))
    return out


def _n_faces_over_a_repeat(mesh, domains):
    """Faces of wrapping domains whose UVs span a whole texture repeat (or more)."""
    n = 0
    for d in domains:
        if d.wrap and len(d.faces):
            corners = mesh.uv[mesh.uv_faces[d.faces]]
            n += int((np.ptp(corners, axis=1) >= 1.0).any(axis=1).sum())
    return n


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
    from ..api import score_mesh

    if texture_sizes is not None:
        mesh = _with_sizes(mesh, [tuple(int(x) for x in s) for s in texture_sizes])
    report = score_mesh(mesh, per_face=True, coverage_resolution=0, worst=0)
    domains = _domains(mesh, report)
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
    from ..api import load, score_mesh

    t_start = time.perf_counter()
    if not isinstance(mesh, UVMesh):
        mesh = load(mesh, uv_set=uv_set)
    texels, sizes, seams = _checked_options(frequency, texels, sizes, signal, seams, filter,
                                            points, realizations, seed, gutter)  # fmt: skip
    if isinstance(signal, Signal):
        realizations = 1
    notes = []
    native = _native_sizes(mesh)
    # requirements do not need the coverage raster (only utilization does: the first size's)
    base_report = score_mesh(_with_sizes(mesh, native), per_face=True, worst=0,
                             coverage_resolution=0)  # fmt: skip
    base_domains = _domains(mesh, base_report)
    # domains per texture: UDIM tiles are domains of one texture, each W×H texels
    tiles = np.bincount(
        [int(mesh.face_texture[d.faces[0]]) for d in base_domains if len(d.faces)],
        minlength=len(mesh.textures),
    ).tolist()

    reports = {}

    def report_at(texture_sizes, coverage=0):
        key = (tuple(texture_sizes), coverage)
        if key not in reports:
            reports[key] = score_mesh(_with_sizes(mesh, list(key[0])), per_face=True, worst=0,
                                      coverage_resolution=coverage)  # fmt: skip
        return reports[key]

    def predictions(texture_sizes, f):
        rep = report_at(texture_sizes)
        counts = [t.size[0] * t.size[1] for t in rep.textures]
        return predicted_texels([t.scores for t in rep.textures], counts, f), rep

    if sizes is not None:
        size_list = [[s] * len(mesh.textures) for s in sizes]
    elif texels is not None:
        size_list = [_scaled_sizes(native, n, tiles) for n in texels]
    elif frequency is None:
        n0 = min(sum(w * h * t for (w, h), t in zip(native, tiles)), DEFAULT_BASE_TEXELS)
        size_list = [_scaled_sizes(native, k * n0, tiles) for k in DEFAULT_FACTORS]
    else:
        inf_texels = predictions(native, frequency)[0]["M_inf"]
        size_list = [_scaled_sizes(native, k * inf_texels, tiles) for k in DEFAULT_FACTORS]
    counts = [sum(w * h * t for (w, h), t in zip(s, tiles)) for s in size_list]
    for n, s in zip(counts, size_list):
        if n > MAX_TEXELS:
            shown = ", ".join(f"{w}x{h}" for w, h in s)
            raise InvalidOptionError(
                f"sizes: expected at most {MAX_TEXELS} texels per size, got {n} ({shown}); "
                "give a lower --frequency or smaller --texels / --sizes"
            )
    if frequency is None:
        first = predictions(size_list[0], 1.0)[0]["M_inf"]  # (2f)²·M_inf at f = 1
        if not (math.isfinite(first) and first > 0):
            raise InvalidOptionError(
                f"{mesh.source}: frequency: M_inf is {first / 4.0:g}: no default band limit; "
                "give one"
            )
        frequency = 0.5 * math.sqrt(counts[0] / (first / 4.0))
        frequency_source = (
            "default: the band limit M_inf says the smallest size holds, ½·√(N/M_inf)"
        )
    else:
        frequency = float(frequency)
        frequency_source = "given"
    if isinstance(signal, Signal):
        frequency_source = "the given signal's band limit"
        frequency = signal.frequency

    # the sample points and signals of each realization: the same at every size
    area = base_report.face_metrics.area_3d
    usable = ~(base_report.face_metrics.degenerate_uv_mask
               | base_report.face_metrics.degenerate_3d_mask)  # fmt: skip
    n_left = int((~usable & (area > 0)).sum())
    if n_left:
        notes.append(f"{n_left} faces of zero UV area left out of the sample points")
    n_wide = _n_faces_over_a_repeat(mesh, base_domains)
    if n_wide:
        notes.append(f"{n_wide} faces span a whole repeat of their texture: not baked (one "
                     "texel would hold several of their points); their points read what the "
                     "other faces baked")  # fmt: skip
    streams = np.random.SeedSequence(seed).spawn(2 * realizations)
    per = [points // realizations + (r < points % realizations) for r in range(realizations)]
    signals, samples, exact = [], [], []
    for r in range(realizations):
        sig = signal if isinstance(signal, Signal) else make_signal(
            signal, frequency, np.random.default_rng(streams[2 * r])
        )  # fmt: skip
        pts = sample_points(area, usable, per[r], np.random.default_rng(streams[2 * r + 1]))
        xyz = np.einsum("nk,nkd->nd", pts.barycentric, mesh.vertices[mesh.faces[pts.face]])
        signals.append(sig)
        samples.append(pts)
        exact.append(signal_values(sig, xyz))
    face_of = np.concatenate([p.face for p in samples])

    timings = {"setup": time.perf_counter() - t_start, "bake": 0.0, "dilate": 0.0,
               "reconstruct": 0.0}  # fmt: skip
    tick = progress or (lambda done, total: None)
    total_steps = len(size_list) * realizations
    entries, face_errors, face_counts, predictor_list = [], [], [], []
    taps = {"bilinear": 2, "bicubic": 4, "lanczos": 6}[filter] ** 2
    report = None
    for i_size, texture_sizes in enumerate(size_list):
        pred, rep = predictions(texture_sizes, frequency)
        if report is None:  # the scores shown: with utilization
            report = report_at(texture_sizes, 512)
        domains = _domains(mesh, rep)
        frames = face_frames(mesh, domains)
        domain_of = np.asarray(rep.face_arrays["domain"])
        abs_err = {s: np.empty(points, dtype=np.float32) for s in seams}
        sum_sq = dict.fromkeys(seams, 0.0)
        face_sq = {s: np.zeros(mesh.n_faces) for s in seams}
        replaced = dict.fromkeys(seams, 0)
        sources = {}
        offset = 0
        for r in range(realizations):
            pts, sig = samples[r], signals[r]
            xy = np.einsum("nk,nkd->nd", pts.barycentric, frames.texel_corners[pts.face])
            err = {s: np.empty(len(pts.face)) for s in seams}
            for d, dom in enumerate(domains):
                on = np.flatnonzero(domain_of[pts.face] == d)
                t = time.perf_counter()
                values, owner = bake_domain(frames, dom, sig)
                timings["bake"] += time.perf_counter() - t
                if not len(on):
                    continue
                sub = type(pts)(pts.face[on], pts.barycentric[on])
                for s in seams:
                    texture = values
                    if s == "dilate":
                        t = time.perf_counter()
                        if d not in sources:
                            sources[d] = dilation_source(owner, gutter)
                        texture = dilated(values, sources[d])
                        timings["dilate"] += time.perf_counter() - t
                    t = time.perf_counter()
                    got, n_rep = reconstruct(texture, owner, frames, dom, sub, xy[on], sig,
                                             filter=filter, ideal=s == "ideal")  # fmt: skip
                    timings["reconstruct"] += time.perf_counter() - t
                    err[s][on] = got - exact[r][on]
                    replaced[s] += n_rep
            for s in seams:
                e = err[s]
                abs_err[s][offset : offset + len(e)] = np.abs(e)
                sum_sq[s] += float(np.dot(e, e))
                face_sq[s] += np.bincount(pts.face, weights=e * e, minlength=mesh.n_faces)
            offset += len(pts.face)
            tick(i_size * realizations + r + 1, total_steps)
        count = np.bincount(face_of, minlength=mesh.n_faces)
        preds = face_predictors(rep.face_metrics, frequency)
        predictor_list.append(preds)
        enough = count >= MIN_FACE_POINTS
        for s in seams:
            rms, p999, worst = error_summary(sum_sq[s], abs_err[s])
            per_face = face_rms(face_sq[s], count)
            face_errors.append(per_face)
            face_counts.append(count)
            entries.append(BakeEntry(
                texels=int(counts[i_size]),
                size=[tuple(int(x) for x in t.size) for t in rep.textures],
                seams=s, rms_error=rms, p999_error=p999, max_error=worst,
                k=counts[i_size] / pred["M_inf"] if pred["M_inf"] > 0 else math.inf,
                predicted_texels=pred,
                replaced_share=replaced[s] / (points * taps) if s == "ideal" else None,
                face_correlations={
                    name: rank_correlation(per_face[enough], preds[name][enough])
                    for name in FACE_PREDICTORS
                },
                n_faces_correlated=int(enough.sum()),
            ))  # fmt: skip
    timings["total"] = time.perf_counter() - t_start
    wanted = ("M_inf", "M_inf_bound", "M_2", "M_2_bound", "M_p99", "M_bilinear", "sander_L2",
              "sander_Linf", "density_mean", "density_min", "efficiency_inf", "efficiency_2",
              "utilization")  # fmt: skip
    return BakeTest(
        source=mesh.source, n_faces=mesh.n_faces,
        signal=signal.kind if isinstance(signal, Signal) else signal,
        n_waves=signals[0].n_waves, frequency=float(frequency),
        frequency_source=frequency_source, filter=filter, points=int(points),
        realizations=int(realizations), seed=int(seed), gutter=int(gutter),
        domain=report.options["domain"], domains=[t.name for t in report.textures],
        scores={k: getattr(report.scores, k) for k in wanted},
        entries=entries, notes=notes + list(mesh.notes), timings=timings,
        face_error=face_errors, face_points=face_counts, predictors=predictor_list,
        report=report,
    )  # fmt: skip
