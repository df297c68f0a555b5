"""Cut the texels a layout needs: a per-chart affine map on the texel lattice, repacked.

:func:`optimize` keeps a layout's charts (the same faces, the same UV
connectivity, no new seams, no fold-over created) and gives each chart ``c``
an affine map ``A_c`` (det > 0) and a place in a new atlas:

1. per chart, the det-1 map that minimizes the objective's statistic of Γ²
   times the chart's bounding box on the texel lattice
   (:mod:`~sampeff.optimize._affine`): a general affine map, a similarity
   (``keep_shape``) or none (``transform="scale"``); in an atlas of fixed
   shape, a chart that dominates it is judged by its span too (the
   atlas-shaped box around it);
2. scales across charts (:mod:`~sampeff.optimize._scales`): equal p99 Γ
   (``p99``, the default: robust where one sliver chart would take the
   texels), equal worst Γ (``inf``, the paper's matched spectral radii) or
   the L² optimum (``2``);
3. repacking with xatlas's packer at the largest scale that fits the atlas
   (:mod:`~sampeff.optimize._pack`), its per-axis stretch undone, each chart
   given to it as its outline, its faces or its hull (whatever holds it
   together);
4. the maps judged after packing: the simpler families (similarity,
   scale-only) are packed as well, each as it would be alone, and every
   texture keeps the best.

:mod:`sampeff.optimize.compare` adds the optimised layouts to a ranking of
:func:`sampeff.compare` (``sampeff compare --optimize``).

The result is never worse than the input on the objective optimized: a
texture whose repacked layout needs more texels than its input keeps its
input layout, and the info says so.  The figures reported are those of
:func:`sampeff.api.score_mesh` on the result.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import charts as _charts
from ..api import DEFAULT_TEXTURE_SIZE, score_mesh
from ..errors import InvalidMeshError, InvalidOptionError, SampeffError
from ..jacobian import face_jacobians
from ..mesh import Texture, UVMesh, make_uvmesh
from ..aggregate import area_weighted_quantile, domain_scores
from ..stretch import face_metrics
from ._affine import OBJECTIVES, TRANSFORMS, ChartMaps, chart_hull, chart_maps
from ._pack import NoFitError, chart_corners, fit_scale, pack_at
from ._scales import chart_scales, predicted_requirement

__all__ = [
    "ASPECTS",
    "OBJECTIVES",
    "TRANSFORMS",
    "OptimizeInfo",
    "checked_options",
    "optimize",
]

#: atlas shapes: the texture's own (or the asked size), or the rectangle xatlas finds
ASPECTS = ("keep", "free")
#: default texels between charts
DEFAULT_PADDING = 2
#: the score each objective optimizes
OBJECTIVE_SCORE = {"p99": "M_p99", "inf": "M_inf", "2": "M_2"}
#: share of a free atlas the charts are expected to fill, to size it from a texel budget
_FREE_FILL = 0.8
#: largest atlas side (texels) optimize packs into
MAX_SIDE = 16384


@dataclass(frozen=True, eq=False)
class OptimizeInfo:
    """What :func:`optimize` did and what it won.

    Attributes
    ----------
    objective, transform, aspect : str
    padding : int
    before, after : dict
        Scene scores (:meth:`sampeff.aggregate.Scores.as_dict`) of the input and
        of the result; with a ``density``, ``required_texels`` too.
    textures : list of dict
        Per texture: sizes before and after, the objective's requirement
        before, predicted (scale-only and with the maps, at the input's
        utilization) and achieved, utilizations, and whether the input
        layout was kept.
    charts : list of dict
        Per chart: its map (scale, angle, anisotropy, stretch direction),
        the gain of its map, its share of the atlas before and after.
    other_aspect : dict or None
        With no size given: the scores of the other atlas shape.
    notes : list of str
        Which charts moved most and why, and anything kept as it was.
    """

    objective: str
    transform: str
    aspect: str
    padding: int
    before: dict[str, Any]
    after: dict[str, Any]
    textures: list[dict[str, Any]]
    charts: list[dict[str, Any]]
    other_aspect: dict[str, Any] | None = None
    notes: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def score_name(self) -> str:
        """The score the objective optimizes (``M_p99``, ``M_inf`` or ``M_2``)."""
        return OBJECTIVE_SCORE[self.objective]

    @property
    def gain(self) -> float:
        """The objective's requirement before over after (> 1: fewer texels needed)."""
        a = self.after.get(self.score_name, math.nan)
        b = self.before.get(self.score_name, math.nan)
        return b / a if a > 0 else math.nan

    def to_dict(self) -> dict[str, Any]:
        """Plain data (NaN and inf as floats: :func:`sampeff.json_safe` makes it JSON)."""
        return {
            "objective": self.objective,
            "score": self.score_name,
            "transform": self.transform,
            "aspect": self.aspect,
            "padding": self.padding,
            "gain": self.gain,
            "before": dict(self.before),
            "after": dict(self.after),
            "textures": [dict(t) for t in self.textures],
            "charts": [dict(c) for c in self.charts],
            "other_aspect": None if self.other_aspect is None else dict(self.other_aspect),
            "notes": list(self.notes),
            "timings": dict(self.timings),
        }


# --------------------------------------------------------------------------- options


def _choice(name, value, choices):
    if value not in choices:
        raise InvalidOptionError(f"{name}: expected one of {', '.join(choices)}, got {value!r}")
    return value


def _checked_size(texture_size):
    if texture_size is None:
        return None
    try:
        w, h = (int(x) for x in texture_size)
        ok = all(float(x) == int(x) for x in texture_size)
    except (TypeError, ValueError):
        ok = False
    if not ok or not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE):
        raise InvalidOptionError(
            f"texture_size: expected (W, H), two integers from 1 to {MAX_SIDE}, got "
            f"{texture_size!r}"
        )
    return w, h


def _locked_charts(lock, mesh, labels, n_charts):
    """(n_charts,) mask of the charts ``lock`` names: chart ids, or material/texture names."""
    out = np.zeros(n_charts, dtype=bool)
    if lock is None:
        return out
    if isinstance(lock, str | int | np.integer):
        lock = [lock]
    for item in lock:
        if isinstance(item, bool):
            raise InvalidOptionError(f"lock: expected chart ids or material names, got {item!r}")
        if isinstance(item, int | np.integer):
            if not 0 <= int(item) < n_charts:
                raise InvalidOptionError(
                    f"lock: chart {int(item)} is out of range ({n_charts} charts)"
                )
            out[int(item)] = True
            continue
        if not isinstance(item, str):
            raise InvalidOptionError(f"lock: expected chart ids or material names, got {item!r}")
        hits = [i for i, t in enumerate(mesh.textures) if item == t.name or item in t.materials]
        if not hits:
            names = sorted({t.name for t in mesh.textures} | {
                m for t in mesh.textures for m in t.materials})  # fmt: skip
            raise InvalidOptionError(
                f"lock: no material or texture named {item!r}; expected one of "
                f"{', '.join(map(repr, names))}"
            )
        out[np.unique(labels[np.isin(mesh.face_texture, hits)])] = True
    return out


# --------------------------------------------------------------------------- stages


def _hulls(uv_texel, uv_faces, labels, n_charts):
    order = np.argsort(labels, kind="stable")
    bounds = np.searchsorted(labels[order], np.arange(n_charts + 1))
    hulls = []
    for c in range(n_charts):
        ids = uv_faces[order[bounds[c] : bounds[c + 1]]].ravel()
        hulls.append(chart_hull(uv_texel[np.unique(ids)]))
    return hulls


def _objective_stat(gamma, area, objective):
    """The objective's statistic of Γ over some faces (max, p99, rms)."""
    if len(gamma) == 0 or not area.sum() > 0:
        return math.nan
    if objective == "inf":
        return float(gamma.max())
    if objective == "p99":
        return float(area_weighted_quantile(gamma, area, 0.99))
    return math.sqrt(float((area * gamma * gamma).sum() / area.sum()))


def _pow2(x):
    return 1 << max(0, math.ceil(math.log2(max(x, 1))))


class _Domain:
    """One texture's charts, mapped and scaled, ready to pack."""

    def __init__(self, t, charts_of, local, faces, chart_of, lam_density, predicted, bound):
        self.t = t
        self.charts_of = charts_of  # global chart ids of this texture, in local order
        self.local, self.faces, self.chart_of = local, faces, chart_of
        self.lam_density = lam_density
        self.predicted = predicted
        self.bound = bound  # the requirement no packing of these charts can beat


def _pack_domain(dom, aspect, size, padding, rotate, keep, progress):
    """Pack one texture's charts (its :class:`_Domain`) for an atlas shape and size."""
    n = len(dom.charts_of)
    if aspect == "free" and size is None:
        raise AssertionError("free packing needs a texel budget")  # pragma: no cover
    if size == "density":
        lam = dom.lam_density
        if aspect == "free":
            p = pack_at(dom.local, dom.faces, dom.chart_of, n, lam, padding=padding,
                        rotate=rotate, keep=keep)  # fmt: skip
            w, h = (_pow2(x) for x in p.size)
        else:
            side = _pow2(math.sqrt(float(np.abs(_area(dom.local * lam, dom.faces)).sum())))
            while True:
                if side > MAX_SIDE:
                    raise InvalidOptionError(
                        f"density: the layout would need an atlas over {MAX_SIDE} texels a side"
                    )
                try:
                    return fit_scale(dom.local, dom.faces, dom.chart_of, n, (side, side),
                                     padding=padding, rotate=rotate, lower=lam, keep=keep,
                                     progress=progress, strict_lower=True)  # fmt: skip
                except NoFitError:
                    side *= 2
        return fit_scale(dom.local, dom.faces, dom.chart_of, n, (w, h), padding=padding,
                         rotate=rotate, lower=lam, keep=keep, progress=progress)  # fmt: skip
    if aspect == "free":
        w, h = size
        area = float(np.abs(_area(dom.local, dom.faces)).sum())
        lam = math.sqrt(_FREE_FILL * w * h / area) if area > 0 else 1.0
        return pack_at(dom.local, dom.faces, dom.chart_of, n, lam, padding=padding,
                       rotate=rotate, keep=keep)  # fmt: skip
    return fit_scale(dom.local, dom.faces, dom.chart_of, n, size, padding=padding,
                     rotate=rotate, keep=keep, progress=progress)  # fmt: skip


def _area(points, faces):
    from ..geometry import uv_areas

    return uv_areas(points, faces)


def _checked_options(objective, texture_size, density, aspect, keep_shape, transform, padding):
    """:func:`optimize`'s options checked: ``(transform, size, density, padding)``."""
    _choice("objective", objective, OBJECTIVES)
    _choice("aspect", aspect, ASPECTS)
    if transform is None:
        transform = "similarity" if keep_shape else "affine"
    _choice("transform", transform, TRANSFORMS)
    size = _checked_size(texture_size)
    if density is not None:
        if size is not None:
            raise InvalidOptionError("texture_size and density: give one of them, not both")
        if (
            isinstance(density, bool)
            or not isinstance(density, int | float | np.number)
            or not (math.isfinite(density) and density > 0)
        ):
            raise InvalidOptionError(f"density: expected a positive number, got {density!r}")
        density = float(density)
    if (
        isinstance(padding, bool)
        or not isinstance(padding, int | np.integer)
        or not (0 <= padding <= 32)
    ):
        raise InvalidOptionError(f"padding: expected an integer from 0 to 32, got {padding!r}")
    return transform, size, density, int(padding)


def checked_options(options):
    """Options of :func:`optimize` checked before it runs (by name and value).

    Parameters
    ----------
    options : dict
        Keyword options of :func:`optimize` (``objective``, ``keep_shape``, ...).

    Returns
    -------
    dict
        The same options.

    Raises
    ------
    InvalidOptionError
        An option :func:`optimize` does not take, or a value out of its range.

    Examples
    --------
    >>> checked_options({"objective": "inf", "padding": 4})
    {'objective': 'inf', 'padding': 4}
    >>> checked_options({"objectve": "inf"})
    Traceback (most recent call last):
    ...
    sampeff.errors.InvalidOptionError: optimize: no option 'objectve'; expected some of aspect, \
density, keep_shape, lock, objective, other_aspect, padding, rotate_charts, texture_size, transform
    """
    import inspect

    params = inspect.signature(optimize).parameters
    known = sorted(k for k, p in params.items() if p.kind == p.KEYWORD_ONLY and k != "progress")
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise InvalidOptionError(
            f"optimize: no option {', '.join(map(repr, unknown))}; expected some of "
            f"{', '.join(known)}"
        )
    get = {k: p.default for k, p in params.items() if k in known}
    get.update(options)
    _checked_options(get["objective"], get["texture_size"], get["density"], get["aspect"],
                     get["keep_shape"], get["transform"], get["padding"])  # fmt: skip
    return dict(options)


def optimize(
    mesh: UVMesh,
    *,
    objective: str = "p99",
    texture_size=None,
    density=None,
    aspect: str = "keep",
    keep_shape: bool = False,
    transform: str | None = None,
    lock: Iterable[int | str] | int | str | None = None,
    padding: int = DEFAULT_PADDING,
    rotate_charts: bool = False,
    other_aspect: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[UVMesh, OptimizeInfo]:
    """Map and repack a layout's charts so that it needs fewer texels.

    Parameters
    ----------
    mesh : UVMesh
    objective : {"p99", "inf", "2"}
        The requirement to cut: ``M_p99`` (equal 99th-percentile Γ on every
        chart), ``M_inf`` (equal worst Γ) or ``M_2`` (the L² optimum).
    texture_size : (W, H), optional
        Atlas size of every texture (default: each texture's own size, or
        :data:`sampeff.api.DEFAULT_TEXTURE_SIZE` where unknown).
    density : float, optional
        Instead of a size: the smallest power-of-two atlas whose objective
        density (texels per world unit: ``density_min`` for ``inf``,
        ``density_p01`` for ``p99``, the rms for ``2``) reaches it.
    aspect : {"keep", "free"}
        Pack into the texture's size (``keep``), or into the rectangle
        xatlas finds for about as many texels (``free``).
    keep_shape : bool
        Restrict the maps to similarities (rotation and uniform scale), for
        painted textures that must keep their aspect.
    transform : {"affine", "similarity", "scale"}, optional
        The family of maps; overrides ``keep_shape``.  ``scale``: no
        rotation, no stretch (the scale-only optimum).
    lock : chart ids or material names, optional
        Charts that keep their map and their size relative to the others
        (an artist gave them less texture on purpose).
    padding : int
        Texels between charts (0-32).
    rotate_charts : bool
        Let xatlas transpose charts to pack better (Γ is unchanged, but the
        chart is mirrored).
    other_aspect : bool
        With no ``texture_size`` or ``density``: also pack the other atlas
        shape and report its scores.
    progress : callable(done, total), optional
        Called after each stage.

    Returns
    -------
    mesh : UVMesh
        The same vertices, faces and face textures; new UVs; each texture an
        atlas of its packed size (no image).
    info : OptimizeInfo

    Raises
    ------
    InvalidOptionError
        An option out of its range, an unknown lock.
    InvalidMeshError, DegenerateMeshError
        As :func:`sampeff.api.score_mesh`.
    MethodFailedError
        xatlas could not pack the charts.

    Examples
    --------
    A uniform 4:1 chart in a square texture: stretched to a square, it
    fills the texture at isometric density, 16 times fewer texels.

    >>> import sampeff
    >>> v = [[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    >>> uv = [[0.0, 0], [1, 0], [1, 0.25], [0, 0.25]]
    >>> m = sampeff.make_uvmesh(v, [[0, 1, 2], [0, 2, 3]], uv, textures=(
    ...     sampeff.Texture("t", size=(64, 64)),))
    >>> out, info = optimize(m, objective="inf", padding=0)
    >>> info.before["M_inf"], round(info.after["M_inf"], 2)
    (16.0, 1.04)
    """
    if not isinstance(mesh, UVMesh):
        raise InvalidMeshError(
            f"mesh: expected a UVMesh (see make_uvmesh), got {type(mesh).__name__}"
        )
    transform, size, density, padding = _checked_options(
        objective, texture_size, density, aspect, keep_shape, transform, padding
    )
    tick = progress or (lambda done, total: None)
    stages = 6
    t0 = time.perf_counter()
    run = _Optimization(objective, size, density, aspect, transform, padding, tick, stages,
                        t0)  # fmt: skip
    _score_input(run, mesh, lock)
    _chart_coordinates(run, rotate_charts)
    out, packs, chosen, tried, maps, scales, domains = _packed(run)
    out, after, kept = _kept_input(run, out, domains)
    other = None
    if other_aspect and size is None and density is None:
        other = _packed_other_aspect(run, domains)
    tick(6, stages)
    info = _info(run, out, after, kept, packs, chosen, tried, maps, scales, domains, other)
    return out, info


class _Optimization:
    """One call of :func:`optimize`: its options, the input's figures and charts, and the
    maps and domains of each family and atlas shape, each computed once, on demand."""

    def __init__(self, objective, size, density, aspect, transform, padding, tick, stages, t0):
        self.objective, self.size, self.density, self.aspect = objective, size, density, aspect
        self.transform, self.padding, self.tick, self.t0 = transform, padding, tick, t0
        self.stages = stages
        self.timings = {}
        self.notes = []

    def target(self, ti):
        """The atlas texture ``ti`` packs into: a size ``(W, H)``, or ``"density"``."""
        density, size, in_sizes = self.density, self.size, self.in_sizes
        if density is not None:
            return "density"
        if size is not None:
            return size
        return tuple(in_sizes[ti])

    def maps_of(self, family, shape):
        """The maps of a family, judged for an atlas of fixed shape (keep) or not."""
        maps_cache, maps_of, timings, fj = self.maps_cache, self.maps_of, self.timings, self.fj
        usable, labels, n_charts, hulls = self.usable, self.labels, self.n_charts, self.hulls
        objective, fixed, shape_bound = self.objective, self.fixed, self.shape_bound
        chart_texture, atlas_shape = self.chart_texture, self.atlas_shape
        key = (family, shape == "keep" and family != "scale")
        if key not in maps_cache:
            start = maps_of(family, "free") if key[1] else None
            t = time.perf_counter()
            maps_cache[key] = chart_maps(
                fj.jacobian, fj.area_3d, usable, labels, n_charts, hulls, objective=objective,
                transform=family, fixed=fixed | shape_bound, group=chart_texture,
                atlas=atlas_shape if key[1] else None, start=start,
            )  # fmt: skip
            timings["maps"] = timings.get("maps", 0.0) + time.perf_counter() - t
        return maps_cache[key]

    def domains_of(self, family, shape):
        """Per texture: the charts' scales, predictions and coordinates at scale 1."""
        prepared, maps_of, timings = self.prepared, self.maps_of, self.timings
        mesh, before, used, tex_rows = self.mesh, self.before, self.used, self.tex_rows
        chart_texture, fixed, usable = self.chart_texture, self.fixed, self.usable
        gamma_in, fj, chart_area_uv = self.gamma_in, self.fj, self.chart_area_uv
        chart_area_3d, objective, density = self.chart_area_3d, self.objective, self.density
        src, new_faces, chart_of = self.src, self.new_faces, self.chart_of
        uv_texel, centre, labels = self.uv_texel, self.centre, self.labels
        key = (family, shape == "keep" and family != "scale")
        if key not in prepared:
            maps = maps_of(family, shape)
            t = time.perf_counter()
            prepared[key] = _domains(
                maps, mesh, before, used, tex_rows, chart_texture, fixed, usable, gamma_in,
                fj.area_3d, chart_area_uv, chart_area_3d, objective, density, src, new_faces,
                chart_of, uv_texel, centre, labels,
            )  # fmt: skip
            timings["scales"] = timings.get("scales", 0.0) + time.perf_counter() - t
        return prepared[key]

    def candidate_value(self, dom, p):
        """The objective's requirement of one packed texture, as :func:`score_mesh` gives
        it for the output (every face it scores: those of zero UV area there left out)."""
        tex_rows, mesh, score = self.tex_rows, self.mesh, self.score
        face_rows = next(f for ti, f, _ in tex_rows if ti == dom.t)
        metrics = face_metrics(mesh.vertices, mesh.faces[face_rows], p.uv, dom.faces, p.size)
        scores = domain_scores(metrics, np.ones(len(face_rows), dtype=bool),
                               float(p.size[0] * p.size[1]), math.nan)  # fmt: skip
        return getattr(scores, score)

    def build(self, shape):
        """Pack every texture with each candidate family; the best packed one wins."""
        src, mesh, tex_rows, target = self.src, self.mesh, self.tex_rows, self.target
        rotate, families, domains_of = self.rotate, self.families, self.domains_of
        padding, keep_alive, new_faces = self.padding, self.keep_alive, self.new_faces
        candidate_value = self.candidate_value
        uv_out = np.zeros((len(src), 2))
        textures = list(mesh.textures)
        packs, chosen, tried = {}, {}, {}
        for ti, _, rows in tex_rows:
            tgt = target(ti)
            if rotate and tgt != "density" and tgt[0] != tgt[1] and shape == "keep":
                raise InvalidOptionError("rotate_charts: only for square atlases")
            best = None
            tried[ti] = []
            for family in families:
                dom = domains_of(family, shape)[0][ti]
                if best is not None and dom.bound * (1 - _BOUND_SLACK) >= best[0]:
                    tried[ti].append({"transform": family, "after": None,
                                      "lower_bound": dom.bound})  # fmt: skip
                    continue
                # each family is packed as it would be on its own (xatlas's fits are not
                # monotone in the scale: one pack at the scale that would beat the best
                # so far is no proof), so the best is never worse than a simpler family
                try:
                    p = _pack_domain(dom, shape, tgt, padding, rotate, keep_alive, None)
                except NoFitError:
                    if best is None and family == families[-1]:
                        raise
                    tried[ti].append({"transform": family, "after": None,
                                      "lower_bound": dom.bound})  # fmt: skip
                    continue
                value = candidate_value(dom, p)
                tried[ti].append({"transform": family, "after": value, "lower_bound": dom.bound})
                if best is None or value < best[0] * (1 - 1e-9):
                    best = (value, family, p)
            if best is None:
                raise NoFitError(f"texture {mesh.textures[ti].name!r}: no candidate packed")
            _, family, p = best
            packs[ti], chosen[ti] = p, family
            uv_out[rows] = p.uv
            old = mesh.textures[ti]
            textures[ti] = Texture(old.name, image=None, size=p.size, materials=old.materials)
        out = make_uvmesh(mesh.vertices, mesh.faces, uv_out, new_faces, mesh.face_texture,
                          tuple(textures), source=mesh.source, n_polygons=mesh.n_polygons,
                          n_faces_without_uv=mesh.n_faces_without_uv,
                          notes=mesh.notes)  # fmt: skip
        return out, packs, chosen, tried


def _score_input(run, mesh, lock):
    """Score the input and find its charts, their areas and which of them stay (stages 1
    and 2)."""
    objective, density, tick, stages = run.objective, run.density, run.tick, run.stages
    timings, t0 = run.timings, run.t0
    before = score_mesh(mesh, density=density, pow2=True)
    mesh = _rescored_mesh(mesh)
    tick(1, stages)
    score = OBJECTIVE_SCORE[objective]
    labels, n_charts = _charts.chart_components(
        mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, mesh.face_texture
    )
    locked = _locked_charts(lock, mesh, labels, n_charts)
    used = np.unique(mesh.face_texture)
    in_sizes = [tex.size if tex.size is not None else DEFAULT_TEXTURE_SIZE
                for tex in mesh.textures]  # fmt: skip
    per_face_size = np.asarray(in_sizes, dtype=np.float64)[mesh.face_texture]
    fj = face_jacobians(mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, per_face_size)
    usable = ~fj.degenerate_uv_mask & ~fj.degenerate_3d_mask & (fj.area_3d > 0)
    uv_texel = (
        mesh.uv * np.asarray(in_sizes, dtype=np.float64)[_uv_texture(mesh)]
    )  # each UV in the texels of its texture
    hulls = _hulls(uv_texel, mesh.uv_faces, labels, n_charts)
    n_usable = np.bincount(labels, weights=usable, minlength=n_charts)
    chart_area_uv = np.bincount(labels, weights=np.abs(fj.uv_area) * usable, minlength=n_charts)
    chart_area_3d = np.bincount(labels, weights=fj.area_3d * usable, minlength=n_charts)
    fixed = locked | (n_usable == 0) | ~(chart_area_uv > 0)
    # charts whose zero-UV-area faces only a scale keeps of zero area: they keep their shape
    shape_bound = _shape_bound_charts(mesh, fj, labels, n_charts)
    timings["score_input"] = time.perf_counter() - t0
    tick(2, stages)
    run.mesh, run.before, run.score, run.labels = mesh, before, score, labels
    run.n_charts, run.locked, run.used, run.in_sizes = n_charts, locked, used, in_sizes
    run.fj, run.usable, run.uv_texel, run.hulls = fj, usable, uv_texel, hulls
    run.chart_area_uv, run.chart_area_3d = chart_area_uv, chart_area_3d
    run.fixed, run.shape_bound = fixed, shape_bound


def _chart_coordinates(run, rotate_charts):
    """Every chart's own UV vertices, centred on itself, and the maps and domains of the
    asked family (stages 3 and 4)."""
    mesh, labels, n_charts, uv_texel = run.mesh, run.labels, run.n_charts, run.uv_texel
    fj, usable, target, tick, stages = run.fj, run.usable, run.target, run.tick, run.stages
    transform, aspect = run.transform, run.aspect
    rotate = bool(rotate_charts)
    keep_alive = []  # every array handed to xatlas, until this call returns
    chart_texture = _chart_texture(labels, mesh.face_texture, n_charts)
    atlas_shape = np.array([(1.0, 1.0) if target(ti) == "density" else target(ti)
                            for ti in range(len(mesh.textures))], dtype=np.float64)  # fmt: skip
    maps_cache = {}
    # chart coordinates: every chart its own UV vertices, centred on itself
    src, new_faces, chart_of = chart_corners(mesh.uv, mesh.uv_faces, labels)
    gamma_in = np.zeros(mesh.n_faces)
    with np.errstate(invalid="ignore"):
        from ..stretch import spectral_stretch

        gamma_in[usable] = spectral_stretch(fj.jacobian[usable])
    tex_rows = []
    for ti in range(len(mesh.textures)):
        cids = np.flatnonzero(chart_texture == ti)
        if len(cids):
            tex_rows.append((ti, np.flatnonzero(mesh.face_texture == ti),
                             np.flatnonzero(np.isin(chart_of, cids))))  # fmt: skip
    centre = np.zeros((n_charts, 2))
    cnt = np.maximum(np.bincount(chart_of, minlength=n_charts), 1)
    for d in range(2):
        centre[:, d] = np.bincount(chart_of, weights=uv_texel[src, d], minlength=n_charts) / cnt
    prepared = {}
    run.rotate, run.keep_alive, run.chart_texture = rotate, keep_alive, chart_texture
    run.atlas_shape, run.maps_cache, run.prepared = atlas_shape, maps_cache, prepared
    run.src, run.new_faces, run.chart_of = src, new_faces, chart_of
    run.gamma_in, run.tex_rows, run.centre = gamma_in, tex_rows, centre
    maps_of, domains_of = run.maps_of, run.domains_of
    families = _FAMILIES[transform]
    run.families = families
    maps_of(transform, aspect)
    tick(3, stages)
    domains_of(transform, aspect)
    tick(4, stages)


def _packed(run):
    """Pack the asked aspect (stage 5): the mesh, packs, chosen families and candidates,
    and the winning family's maps, scales and domains."""
    timings, aspect, transform, notes, mesh = (run.timings, run.aspect, run.transform,
                                               run.notes, run.mesh)  # fmt: skip
    build, maps_of, domains_of = run.build, run.maps_of, run.domains_of
    chart_texture, n_charts, score = run.chart_texture, run.n_charts, run.score
    tick, stages = run.tick, run.stages
    t = time.perf_counter()
    searched = timings["maps"] + timings["scales"]
    out, packs, chosen, tried = build(aspect)
    # the other families' maps are searched on demand: their time is not packing
    timings["pack"] = time.perf_counter() - t - (timings["maps"] + timings["scales"] - searched)
    tick(5, stages)
    # the winning family's maps, scales and domains, texture by texture
    maps, scales, domains = _chosen(maps_of, domains_of, chosen, aspect, chart_texture,
                                    n_charts)  # fmt: skip
    for ti, family in chosen.items():
        if family != transform:
            row = {c["transform"]: c["after"] for c in tried[ti]}
            notes.append(
                f"texture {mesh.textures[ti].name!r}: {family} maps pack better than "
                f"{transform} ones ({score} {_fmt(row[family])} against "
                f"{_fmt(row[transform])} after packing); the {family} maps are used"
            )
    return out, packs, chosen, tried, maps, scales, domains


def _kept_input(run, out, domains):
    """Score the output; a texture whose repacked layout needs more texels keeps its input
    layout: ``(out, after, kept)``."""
    density, used, before, score, mesh = run.density, run.used, run.before, run.score, run.mesh
    tex_rows, src, new_faces, notes = run.tex_rows, run.src, run.new_faces, run.notes
    timings = run.timings
    t = time.perf_counter()
    after = score_mesh(out, density=density, pow2=True)
    # never worse than the input on the objective: a texture that lost keeps its input layout
    kept = []
    comparable = all(_domain_of(r, d.t, used) is not None for r in (before, after)
                     for d in domains)  # fmt: skip
    if comparable:
        for dom in domains:
            b = getattr(_domain_of(before, dom.t, used).scores, score)
            a = getattr(_domain_of(after, dom.t, used).scores, score)
            if not a <= b:
                kept.append(dom.t)
    elif not getattr(after.scores, score) <= getattr(before.scores, score):
        kept = [dom.t for dom in domains]
    if kept:
        out = _with_input_layout(out, mesh, kept, tex_rows, src, new_faces)
        after = score_mesh(out, density=density, pow2=True)
        for ti in kept:
            notes.append(
                f"texture {mesh.textures[ti].name!r}: the input layout is kept: repacked, it "
                f"would need more texels on {score} than it does"
            )
    timings["score_output"] = time.perf_counter() - t
    return out, after, kept


def _packed_other_aspect(run, domains):
    """The other atlas shape, packed and scored (``None`` where it does not pack)."""
    aspect, build, notes, timings = run.aspect, run.build, run.notes, run.timings
    other = None
    t = time.perf_counter()
    shape = "free" if aspect == "keep" else "keep"
    try:
        alt, alt_packs, alt_chosen, alt_tried = build(shape)
        alt_report = score_mesh(alt, pow2=True)
        other = {
            "aspect": shape,
            "sizes": [list(alt_packs[d.t].size) for d in domains],
            "transforms": [alt_chosen[d.t] for d in domains],
            "candidates": [alt_tried[d.t] for d in domains],
            "scores": alt_report.scores.as_dict(),
        }
    except SampeffError as err:
        notes.append(f"aspect {shape}: not packed ({err})")
    timings["other_aspect"] = time.perf_counter() - t
    return other


def _info(run, out, after, kept, packs, chosen, tried, maps, scales, domains, other):
    """The :class:`OptimizeInfo` of one call."""
    mesh, before, used, in_sizes, score = run.mesh, run.before, run.used, run.in_sizes, run.score
    transform, chart_texture, labels, locked = (run.transform, run.chart_texture, run.labels,
                                                run.locked)  # fmt: skip
    fixed, chart_area_uv, n_charts, objective = (run.fixed, run.chart_area_uv, run.n_charts,
                                                 run.objective)  # fmt: skip
    notes, timings, t0, density = run.notes, run.timings, run.t0, run.density
    aspect, padding = run.aspect, run.padding
    textures_info = []
    for dom in domains:
        ti = dom.t
        b = _domain_of(before, ti, used)
        a = _domain_of(after, ti, used)
        p = packs.get(ti)
        textures_info.append(
            {
                "name": mesh.textures[ti].name,
                "size_before": list(in_sizes[ti]),
                "size_after": list(a.size) if a is not None else None,
                "n_charts": len(dom.charts_of),
                "before": getattr(b.scores, score) if b is not None else math.nan,
                "predicted_scale_only": dom.predicted[0],
                "predicted": dom.predicted[1],
                "optimum_scale_only": dom.predicted[2],
                "optimum": dom.predicted[3],
                "bbox_fill_after": (
                    float((scales[dom.charts_of] ** 2 * maps.footprint[dom.charts_of]).sum())
                    * p.scale**2
                    / (p.size[0] * p.size[1])
                    if p is not None and ti not in kept
                    else math.nan
                ),
                "after": getattr(a.scores, score) if a is not None else math.nan,
                "utilization_before": b.scores.utilization if b is not None else math.nan,
                "utilization_after": a.scores.utilization if a is not None else math.nan,
                "scale": p.scale if p is not None and ti not in kept else math.nan,
                "n_packs": p.n_packs if p is not None else 0,
                "transform": chosen.get(ti, transform),
                "candidates": tried.get(ti, []),
                "kept_input": ti in kept,
            }
        )
    chart_rows = _chart_rows(maps, scales, packs, chart_texture, labels, locked, fixed,
                             chart_area_uv, in_sizes, kept, n_charts, before, after)  # fmt: skip
    notes.extend(_moved_most(chart_rows, objective))
    timings["total"] = time.perf_counter() - t0
    scene_before = before.scores.as_dict()
    scene_after = after.scores.as_dict()
    if density is not None:
        scene_before["required_texels"] = before.required_texels
        scene_after["required_texels"] = after.required_texels
    info = OptimizeInfo(
        objective=objective, transform=transform, aspect=aspect, padding=padding,
        before=scene_before, after=scene_after, textures=textures_info, charts=chart_rows,
        other_aspect=other, notes=notes, timings=timings,
    )  # fmt: skip
    return info


#: the families of maps tried for each asked one: the best after packing is kept
_FAMILIES = {
    "affine": ("affine", "similarity", "scale"),
    "similarity": ("similarity", "scale"),
    "scale": ("scale",),
}
#: a candidate whose lower bound is within this of the best packed one is packed all the
#: same (the ``p99`` and ``2`` bounds are estimates)
_BOUND_SLACK = 0.02
#: the largest share of an atlas xatlas's packings fill with their charts' bounding boxes
#: (its rasters follow the charts' outlines, so a little over 1: 1.047 the most seen)
_BOX_FILL_MAX = 1.1


def _fmt(x):
    return "-" if x is None else f"{x:.4g}"


def _domains(maps, mesh, before, used, tex_rows, chart_texture, fixed, usable, gamma_in,
             area_3d, chart_area_uv, chart_area_3d, objective, density, src, new_faces,
             chart_of, uv_texel, centre, labels):  # fmt: skip
    """Per texture (a dict by texture): the :class:`_Domain` of the charts under ``maps``;
    and the (n_charts,) scales."""
    n_charts = len(chart_texture)
    scales = np.ones(n_charts)
    out = {}
    for ti, face_rows, rows in tex_rows:
        cids = np.flatnonzero(chart_texture == ti)
        free_faces = usable & (mesh.face_texture == ti) & ~fixed[labels]
        reference = _objective_stat(gamma_in[free_faces], area_3d[free_faces], objective)
        if not math.isfinite(reference) or not reference > 0:
            reference = 1.0
        a_uv, a_3d = chart_area_uv[cids], chart_area_3d[cids]
        s = chart_scales(maps.stat[cids], a_uv, a_3d, objective, fixed[cids], reference)
        s_id = chart_scales(maps.stat_identity[cids], a_uv, a_3d, objective, fixed[cids],
                            reference)  # fmt: skip
        scales[cids] = s
        dom_before = _domain_of(before, ti, used)
        util = dom_before.scores.utilization if dom_before is not None else math.nan
        pred = predicted_requirement(maps.stat[cids], a_uv, a_3d, s, objective, util)
        pred_id = predicted_requirement(maps.stat_identity[cids], a_uv, a_3d, s_id, objective,
                                        util)  # fmt: skip
        # with the charts' bounding boxes tiling the atlas: the packing-free optimum
        opt = predicted_requirement(maps.stat[cids], maps.footprint[cids], a_3d, s, objective,
                                    1.0)  # fmt: skip
        opt_id = predicted_requirement(maps.stat_identity[cids], maps.footprint_identity[cids],
                                       a_3d, s_id, objective, 1.0)  # fmt: skip
        # no packing does better than the charts' own area filling the atlas, and none
        # xatlas makes fills its charts' bounding boxes past _BOX_FILL_MAX (1.05 seen)
        bound = max(predicted_requirement(maps.stat[cids], a_uv, a_3d, s, objective, 1.0),
                    opt / _BOX_FILL_MAX)  # fmt: skip
        # the layout's objective Γ at scale 1 (input texels), which sets the density's scale
        g_layout = _layout_gamma(maps.stat[cids], s, a_3d, objective)
        local_index = np.full(n_charts, -1, dtype=np.int64)
        local_index[cids] = np.arange(len(cids))
        row_index = np.full(len(src), -1, dtype=np.int64)
        row_index[rows] = np.arange(len(rows))
        c_of = chart_of[rows]
        lin = maps.linear[c_of] * scales[c_of][:, None, None]
        local = np.einsum("rij,rj->ri", lin, uv_texel[src[rows]] - centre[c_of])
        lam_density = density * g_layout if density is not None else None
        out[ti] = _Domain(ti, cids, local, row_index[new_faces[face_rows]], local_index[c_of],
                          lam_density, (pred_id, pred, opt_id, opt), bound)  # fmt: skip
    return out, scales


def _chosen(maps_of, domains_of, chosen, shape, chart_texture, n_charts):
    """The maps, scales and domains of the family each texture packed best with."""
    fields = None
    scales = np.ones(n_charts)
    domains = []
    for ti, family in sorted(chosen.items()):
        m = maps_of(family, shape)
        doms, s = domains_of(family, shape)
        if fields is None:
            fields = [np.array(x, copy=True) for x in m]
        sel = chart_texture == ti
        for k, x in enumerate(m):
            fields[k][sel] = x[sel]
        scales[sel] = s[sel]
        domains.append(doms[ti])
    return ChartMaps(*fields), scales, domains


def _rescored_mesh(mesh):
    """The mesh to optimize: a UVMesh checks itself on construction, so the input as given."""
    return mesh


def _uv_texture(mesh):
    """The texture of each UV row (the first face that uses it)."""
    out = np.zeros(len(mesh.uv), dtype=np.int64)
    out[mesh.uv_faces[::-1].ravel()] = np.repeat(mesh.face_texture[::-1], 3)
    return out


def _domain_of(report, ti, used):
    """The texture report of texture ``ti`` (``used``: the textures faces use, sorted), when
    the report's domains are whole textures (not UDIM tiles); None otherwise."""
    if len(report.textures) != len(used) or any(tr.tile is not None for tr in report.textures):
        return None
    k = int(np.searchsorted(used, ti))
    return report.textures[k] if k < len(used) and used[k] == ti else None


def _layout_gamma(stat, scales, area_3d, objective):
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.where(scales > 0, stat / scales, 0.0)
    if objective in ("inf", "p99"):
        return float(g.max())
    w = area_3d / area_3d.sum()
    return math.sqrt(float((w * g * g).sum()))


def _with_input_layout(out, mesh, kept, tex_rows, src, new_faces):
    """``out`` with the textures ``kept`` back to the input's UVs and sizes."""
    uv = out.uv.copy()
    textures = list(out.textures)
    for ti, _, rows in tex_rows:
        if ti in kept:
            uv[rows] = mesh.uv[src[rows]]
            textures[ti] = mesh.textures[ti]
    return out.replace(uv=uv, textures=tuple(textures))


def _chart_rows(maps, scales, packs, chart_texture, labels, locked, fixed, chart_area_uv,
                in_sizes, kept, n_charts, before, after):  # fmt: skip
    rows = []
    tex_area = {}
    for c in range(n_charts):
        ti = int(chart_texture[c])
        tex_area.setdefault(ti, float(chart_area_uv[chart_texture == ti].sum()))
    for c in range(n_charts):
        ti = int(chart_texture[c])
        p = packs.get(ti)
        moved = p is not None and ti not in kept
        lam = p.scale if moved else 1.0
        a = maps.linear[c] if moved else np.eye(2)
        sv = np.linalg.svd(a, compute_uv=False)
        _t, phi, theta = maps.params[c] if moved else (0.0, 0.0, 0.0)
        s = scales[c] * lam if moved else 1.0
        gain = (maps.stat_identity[c] / maps.stat[c]) ** 2 if maps.stat[c] > 0 and moved else 1.0
        share_b = chart_area_uv[c] / tex_area[ti] if tex_area[ti] > 0 else math.nan
        share_a = (
            share_b * (scales[c] ** 2) / _mean_s2(scales, chart_area_uv, chart_texture, ti)
            if moved
            else share_b
        )
        rows.append({
            "id": c, "texture": ti, "locked": bool(locked[c]),
            "scale": float(s), "angle": math.degrees(theta) if moved else 0.0,
            "anisotropy": float(sv[0] / sv[1]), "stretch_direction": math.degrees(phi),
            "linear": (a * s).tolist(),
            "gamma_before": float(maps.stat_identity[c]),
            "gamma_after": float(maps.stat[c] / s) if s > 0 and moved else float(
                maps.stat_identity[c]),
            "map_gain": float(gain), "share_before": float(share_b), "share_after": float(share_a),
        })  # fmt: skip
    return rows


def _mean_s2(scales, area, chart_texture, ti):
    m = chart_texture == ti
    tot = area[m].sum()
    return float((scales[m] ** 2 * area[m]).sum() / tot) if tot > 0 else 1.0


#: a chart is said to have moved when its share of the atlas changed by this much at least
#: (a chart of 1e-13 of the atlas grown a million times still takes none of it)
_MOVED_SHARE = 1e-3


def _moved_most(rows, objective, k=3):
    """Lines on the charts that gained or lost the most of the atlas, and why."""
    stat = {"inf": "worst", "p99": "99th-percentile", "2": "rms"}[objective]
    out = []
    ranked = sorted(
        (r for r in rows if r["share_before"] > 0 and r["share_after"] > 0),
        key=lambda r: (-abs(r["share_after"] - r["share_before"]), r["id"]),
    )
    for r in ranked[:k]:
        change = r["share_after"] / r["share_before"]
        if abs(r["share_after"] - r["share_before"]) < _MOVED_SHARE:
            break
        if abs(math.log(change)) < math.log(1.05):
            continue
        why = []
        if r["map_gain"] > 1.05:
            why.append(
                f"its map needs {r['map_gain']:.2f}x fewer texels (anisotropy "
                f"{r['anisotropy']:.2f} along {r['stretch_direction']:.0f} deg, turned "
                f"{r['angle']:.0f} deg)"
            )
        why.append(
            f"it was {'under' if change > 1 else 'over'}sampled against the other charts "
            f"({stat} stretch set to match)"
        )
        out.append(
            f"chart {r['id']}: {change:.2f}x its share of the atlas "
            f"({r['share_before']:.3f} -> {r['share_after']:.3f}): {'; '.join(why)}"
        )
    return out


def _shape_bound_charts(mesh, fj, labels, n_charts):
    """(n_charts,) True for the charts that hold a face of zero UV area (and positive 3D
    area) whose three UV corners are distinct: they keep their shape, only their scale is
    set.

    Such a face's corners lie on a line (in practice one of constant u or v).  Any map keeps
    them on one in exact arithmetic, but a rotation or a stretch moves them off it by
    rounding and opens a sliver of enormous stretch, which the output is scored with (a
    scored face Γ ~ 10^4 times the others' on a real truck).  A scale maps equal
    coordinates to equal coordinates and keeps the face of zero area exactly (in a glTF
    file's float32 too).  A face with two equal corners stays of zero area under any map.
    """
    bad = fj.degenerate_uv_mask & ~fj.degenerate_3d_mask & (fj.area_3d > 0)
    out = np.zeros(n_charts, dtype=bool)
    if not bad.any():
        return out
    q = mesh.uv[mesh.uv_faces[bad]]  # (k, 3, 2)
    distinct = np.ones(len(q), dtype=bool)
    for i, j in ((0, 1), (1, 2), (0, 2)):
        distinct &= np.any(q[:, i] != q[:, j], axis=1)
    out[labels[bad][distinct]] = True
    return out


def _chart_texture(labels, face_texture, n_charts):
    out = np.zeros(n_charts, dtype=np.int64)
    out[labels] = face_texture
    return out
