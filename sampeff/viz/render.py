"""Pictures of a scored UV layout: UV heat maps, shaded 3D views, a density histogram.

Everything here draws from a :class:`~sampeff.mesh.UVMesh` and the
:class:`~sampeff.report.Report` that :func:`sampeff.score` made of it with
``per_face=True``; nothing parses arguments or writes files (``png_bytes``
returns the encoded image).  Matplotlib's object API and the Agg renderer are
used directly, so no display and no pyplot state are involved.

Each face is filled with one colour: its metric value on a perceptual colour
map (:data:`COLORMAPS`; log scale where the values span a decade or more),
except for the faces that no value describes, which carry fixed marker
colours:

- :data:`FOLD_COLOR` (magenta) -- fold-overs: faces whose UV orientation
  differs from their chart's majority (drawn on top of their neighbours);
- :data:`DEGENERATE_COLOR` (red) -- zero-UV-area faces (Γ = ∞, drawn as
  crosses in UV where they have no area, filled in 3D) and zero-3D-area
  faces (filled in UV);
- :data:`WORST_COLOR` (cyan) -- rings around the worst faces of the report
  (``Report.worst_faces``), numbered worst first.

Triangles are drawn with ``draw_gouraud_triangles`` (one call per panel, the
three corners of a face in the same colour): a million faces take well
under a second per panel, with no seams between faces.  3D views are
orthographic, sorted back to front (painter's order) and shaded with a
two-sided headlight, so their colours are the metric colours darkened by up to
:data:`SHADE_MIN`.
"""

from __future__ import annotations

import io as _io
import math
import os
from typing import NamedTuple

import matplotlib
import numpy as np
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm, Normalize, to_rgba
from matplotlib.figure import Figure

from ..charts import weld_by_value
from ..domain import domain_corners
from ..report import format_number
from ..aggregate import area_weighted_quantile

__all__ = [
    "COLORMAPS",
    "DEGENERATE_COLOR",
    "FIELD_METRICS",
    "FOLD_COLOR",
    "METRICS",
    "SHADE_MIN",
    "VIEWS",
    "VIEW_DIRECTIONS",
    "WORST_COLOR",
    "WORST_ZOOM",
    "MetricField",
    "before_after_figure",
    "chart_outline",
    "domain_uv",
    "draw_3d",
    "draw_density_histogram",
    "draw_uv",
    "face_normals",
    "metric_field",
    "png_bytes",
    "show_figure",
    "value_field",
    "view_basis",
]

#: metrics a picture can show
METRICS = ("gamma", "density", "isotropy", "fold", "chart")
#: what :func:`metric_field` can also colour by: ``requirement`` (scale-invariant, for
#: pictures that compare layouts, such as ``sampeff optimize --picture``)
FIELD_METRICS = (*METRICS, "requirement")
#: what ``show_figure`` draws: the UV layout, the 3D views, or both
VIEWS = ("uv", "3d", "both")
#: standard 3D views: name -> (direction to the viewer, screen up) in a frame whose
#: up axis is +y; ``"worst"`` (the worst face's side) is computed per mesh
VIEW_DIRECTIONS = {
    "front": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "back": ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
    "right": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "left": ((-1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "top": ((0.0, 1.0, 0.0), (0.0, 0.0, -1.0)),
    "bottom": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    # three-quarter view from front-right, above
    "iso": ((0.6, 0.5, 0.6245), (0.0, 1.0, 0.0)),
}
#: default 3D views of ``show_figure``
DEFAULT_VIEWS = ("front", "right", "iso", "worst")
#: colour map of each continuous metric (perceptual, readable in grey and by
#: colour-blind readers); dark = bad for density and isotropy, bright = bad for Γ.
#: Each ends in a saturated colour, never in near-white (which reads as a hole)
COLORMAPS = {"gamma": "plasma", "density": "viridis", "isotropy": "cividis",
             "requirement": "plasma"}
#: fill of fold-over faces
FOLD_COLOR = "#ff00ff"
#: fill (or cross) of degenerate faces: zero UV area or zero 3D area
DEGENERATE_COLOR = "#ff0000"
#: rings around the worst faces
WORST_COLOR = "#00e5ff"
#: outline of UV charts and of the texture square
OUTLINE_COLOR = "#202020"
#: faces of the ``fold`` map: normal and mirrored charts
_PLAIN_COLOR, _MIRRORED_COLOR = "#c9c9c9", "#8fa8c8"
#: half-width of the ``"worst"`` 3D view, as a share of the bounding-box diagonal
WORST_ZOOM = 0.15
#: darkest shade of a 3D face seen edge-on (1 = facing the viewer)
SHADE_MIN = 0.45
#: area-weighted quantiles that bound a colour scale (the rest saturates)
_RANGE_QUANTILES = (0.005, 0.995)
#: smallest ratio vmax / vmin of a colour scale
_MIN_SPAN = 1.5
#: default width of ``show_figure`` in pixels
DEFAULT_WIDTH = 1200
#: tallest row of panels of a default-sized picture, as a share of its width
_MAX_ROW = 0.65
#: tallest density histogram of a default-sized picture, inches (at 100 dpi: 220 pixels)
_MAX_HISTOGRAM = 2.2


class MetricField(NamedTuple):
    """The values a picture shows per face, their colours and their scale.

    ``colors`` are final: marker colours are already applied.  For the
    continuous metrics, the colour of a value ``x`` is
    ``matplotlib.colormaps[cmap](normalize(x))``.
    """

    metric: str
    #: (n_faces,) value shown (NaN where none: degenerate faces, markers, categories)
    values: np.ndarray
    #: (n_faces, 4) RGBA in [0, 1]
    colors: np.ndarray
    #: colour-map name, or None for the categorical maps (fold, chart)
    cmap: str | None
    vmin: float
    vmax: float
    log: bool
    #: colour-bar label, with the unit
    label: str
    #: (n_faces,) faces filled with FOLD_COLOR
    fold_mask: np.ndarray
    #: (n_faces,) faces drawn in DEGENERATE_COLOR
    degenerate_mask: np.ndarray

    def normalize(self, values):
        """Position of ``values`` on the colour scale, clipped to [0, 1].

        Examples
        --------
        >>> f = MetricField("density", np.array([1.0]), np.zeros((1, 4)), "viridis",
        ...                 1.0, 100.0, True, "", np.zeros(1, bool), np.zeros(1, bool))
        >>> f.normalize([1.0, 10.0, 1000.0])
        array([0. , 0.5, 1. ])
        """
        x = np.asarray(values, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.log:
                t = (np.log(x) - math.log(self.vmin)) / math.log(self.vmax / self.vmin)
            else:
                t = (x - self.vmin) / (self.vmax - self.vmin)
        return np.clip(t, 0.0, 1.0)

    def norm(self):
        """The matplotlib norm of the colour bar (None for categorical maps)."""
        if self.cmap is None:
            return None
        return (LogNorm if self.log else Normalize)(vmin=self.vmin, vmax=self.vmax)

    def extend(self):
        """Colour-bar ``extend``: which ends hold saturated values."""
        ok = np.isfinite(self.values)
        lo = bool((self.values[ok] < self.vmin).any())
        hi = bool((self.values[ok] > self.vmax).any())
        return {(False, False): "neither", (True, False): "min", (False, True): "max"}.get(
            (lo, hi), "both"
        )


def _require_faces(report):
    if report.face_metrics is None or report.face_arrays is None:
        raise ValueError(
            f"{report.source}: the report has no per-face arrays; score with per_face=True"
        )


def _scale(values, area, *, include=None):
    """(vmin, vmax, log) of a colour scale for positive ``values``.

    The scale spans at least a factor ``_MIN_SPAN`` so that a near-constant
    field (rounding noise) shows as one colour, not as stripes.
    """
    ok = np.isfinite(values) & (values > 0) & (area > 0)
    if not ok.any():
        return 1.0 / _MIN_SPAN, _MIN_SPAN, False
    lo = area_weighted_quantile(values[ok], area[ok], _RANGE_QUANTILES[0])
    hi = area_weighted_quantile(values[ok], area[ok], _RANGE_QUANTILES[1])
    if include is not None:
        lo, hi = min(lo, include), max(hi, include)
    if hi < lo * _MIN_SPAN:
        widen = math.sqrt(_MIN_SPAN * lo / hi)
        lo, hi = lo / widen, hi * widen
    return float(lo), float(hi), bool(hi / lo >= 10.0)


def _chart_palette():
    """tab20 without the colours a marker colour could be mistaken for (18 of 20 stay)."""
    palette = np.asarray(matplotlib.colormaps["tab20"].colors)
    markers = np.array([to_rgba(c)[:3] for c in (FOLD_COLOR, DEGENERATE_COLOR, WORST_COLOR)])
    distance = np.linalg.norm(palette[:, None, :] - markers[None, :, :], axis=2).min(axis=1)
    return palette[distance > 0.5]


def density_at_texels(report, texels):
    """Per-face texel density ``1/Γ`` if each texture had ``texels`` texels (its own
    proportions kept): ``(1/Γ) · sqrt(texels / (W·H))``, since Γ scales as ``1/sqrt(W·H)``.
    NaN on degenerate faces.  Layouts of one mesh compare on it at equal texture budgets.

    Examples
    --------
    >>> import sampeff
    >>> m = sampeff.make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]],
    ...                         [[0, 0], [1, 0], [0, 1]])
    >>> density_at_texels(sampeff.score(m, per_face=True, texture_size=(4, 4)), 64**2)
    array([64.])
    """
    _require_faces(report)
    fm, fa = report.face_metrics, report.face_arrays
    sizes = np.array([t.size for t in report.textures], dtype=np.float64).reshape(-1, 2)
    own = (sizes[:, 0] * sizes[:, 1])[np.asarray(fa["domain"], dtype=np.int64)]
    deg = fm.degenerate_uv_mask | fm.degenerate_3d_mask
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(deg, np.nan, np.sqrt(float(texels) / own) / fm.gamma)


def shared_scale(values, areas):
    """``(vmin, vmax, log)``: one colour scale for several layouts' per-face values (each
    with its 3D face areas), from the area-weighted quantiles of them all together.

    Examples
    --------
    >>> shared_scale([np.array([1.0, 1.0]), np.array([100.0])], [np.ones(2), np.ones(1)])
    (1.0, 100.0, True)
    """
    v = np.concatenate([np.asarray(x, dtype=np.float64).ravel() for x in values])
    a = np.concatenate([np.asarray(x, dtype=np.float64).ravel() for x in areas])
    return _scale(v, a)


def metric_field(report, metric="gamma", *, scale=None, texels=None, limits=None) -> MetricField:
    """Per-face values and colours of one metric of a scored mesh.

    Parameters
    ----------
    report : Report
        From :func:`sampeff.score` with ``per_face=True``.
    metric : {"gamma", "density", "isotropy", "fold", "chart"}
        ``gamma``: Γ relative to the surface-area median of the mesh (log
        scale when it spans a decade); ``density``: 1/Γ in texels per world
        unit; ``isotropy``: λ2/λ1 on [0, 1]; ``fold``: fold-overs against
        normal and mirrored charts; ``chart``: one colour per chart;
        ``requirement``: ``Γ² W H / A`` (``W H`` the face's texture domain,
        ``A`` its surface area), the requirement over efficiency 1 if every
        face were sampled like this one: scale-invariant, so layouts of
        different sizes share a colour scale.
    scale : (vmin, vmax, log), optional
        The colour scale of ``gamma`` or ``density`` (default: from this mesh's
        values): one scale shared by several pictures (:func:`shared_scale`).
    texels : float, optional
        ``density`` at this many texels per texture (:func:`density_at_texels`) rather
        than at the textures' own sizes.
    limits : (vmin, vmax, log), optional
        The colour scale of a continuous metric, instead of the one fitted
        to this report (to draw several layouts on one scale).

    Returns
    -------
    MetricField

    Raises
    ------
    ValueError
        Unknown metric, or a report without per-face arrays.

    Notes
    -----
    The colour scale runs between the 0.5 % and 99.5 % area-weighted
    quantiles of the values (faces beyond saturate, the colour bar shows an
    arrow), so a single sliver cannot flatten the picture.

    Examples
    --------
    >>> import sampeff
    >>> m = sampeff.make_uvmesh([[0, 0, 0], [2, 0, 0], [0, 1, 0], [2, 1, 0]],
    ...                         [[0, 1, 2], [1, 3, 2]], [[0, 0], [1, 0], [0, 1], [1, 1]])
    >>> f = metric_field(sampeff.score(m, per_face=True, texture_size=(4, 4)), "density")
    >>> f.values, f.label
    (array([2., 2.]), 'texel density 1/Γ\\n(texels per world unit)')
    """
    if metric not in FIELD_METRICS:
        raise ValueError(f"metric: expected one of {', '.join(FIELD_METRICS)}, got {metric!r}")
    _require_faces(report)
    fm, fa = report.face_metrics, report.face_arrays
    n = fm.n_faces
    area = fm.area_3d
    deg = fm.degenerate_uv_mask | fm.degenerate_3d_mask
    fold = np.asarray(fa["foldover"], dtype=bool) & ~deg
    values = np.full(n, np.nan)
    cmap = None
    vmin, vmax, log = 0.0, 1.0, False
    colors = np.empty((n, 4))
    if metric == "gamma":
        ok = ~deg
        median = area_weighted_quantile(fm.gamma[ok], area[ok], 0.5) if ok.any() else math.nan
        with np.errstate(divide="ignore", invalid="ignore"):
            values = np.where(ok, fm.gamma / median, np.nan)
        vmin, vmax, log = _scale(values, area, include=1.0) if scale is None else scale
        cmap = COLORMAPS[metric]
        label = f"Γ / median Γ\n(median {format_number(median)} world units per texel)"
    elif metric == "density":
        if texels is None:
            with np.errstate(divide="ignore"):
                values = np.where(deg, np.nan, 1.0 / fm.gamma)
            label = "texel density 1/Γ\n(texels per world unit)"
        else:
            values = density_at_texels(report, texels)
            side = math.isqrt(int(texels))
            budget = f"{side}²" if side * side == int(texels) else format_number(texels)
            label = f"texel density 1/Γ at {budget} texels\n(texels per world unit)"
        vmin, vmax, log = _scale(values, area) if scale is None else scale
        cmap = COLORMAPS[metric]
    elif metric == "requirement":
        values = _face_requirement(report, deg)
        vmin, vmax, log = _scale(values, area, include=1.0)
        cmap = COLORMAPS[metric]
        label = "Γ² · texels / surface area\n(1 = isometric, fully packed)"
    elif metric == "isotropy":
        values = np.where(deg, np.nan, fm.isotropy)
        vmin, vmax = 0.0, 1.0
        cmap = COLORMAPS[metric]
        label = "isotropy λ2/λ1\n(1 = square texels)"
    elif metric == "fold":
        mirrored = np.asarray(report.charts["mirrored"], dtype=bool)[fa["chart"]]
        colors[:] = to_rgba(_PLAIN_COLOR)
        colors[mirrored] = to_rgba(_MIRRORED_COLOR)
        label = "fold-overs"
    else:  # chart
        palette = _chart_palette()
        # a stride co-prime with the palette's length keeps consecutive chart ids apart
        colors[:, :3] = palette[(np.asarray(fa["chart"]) * 7) % len(palette)]
        colors[:, 3] = 1.0
        label = f"charts ({report.defects['n_charts']})"
    if cmap is not None and limits is not None:
        vmin, vmax, log = (float(limits[0]), float(limits[1]), bool(limits[2]))
    if cmap is not None:
        field = MetricField(metric, values, colors, cmap, vmin, vmax, log, label, fold, deg)
        colors[:] = matplotlib.colormaps[cmap](field.normalize(values))
    colors[fold] = to_rgba(FOLD_COLOR)
    colors[deg] = to_rgba(DEGENERATE_COLOR)
    return MetricField(metric, values, colors, cmap, vmin, vmax, log, label, fold, deg)


def value_field(values, area, *, label, cmap="magma", metric="value") -> MetricField:
    """A :class:`MetricField` of any positive per-face values (a measured error, ...).

    The colour scale is that of the metrics (area-weighted 0.5–99.5 %
    quantiles, log when they span a decade); faces without a value (NaN)
    are grey.

    Examples
    --------
    >>> f = value_field(np.array([1.0, 2.0, np.nan]), np.ones(3), label="error")
    >>> f.values.tolist()[:2], f.colors[2].tolist()
    ([1.0, 2.0], [0.75, 0.75, 0.75, 1.0])
    """
    values = np.asarray(values, dtype=np.float64)
    n = len(values)
    vmin, vmax, log = _scale(values, np.asarray(area, dtype=np.float64))
    none = np.zeros(n, dtype=bool)
    field = MetricField(metric, values, np.empty((n, 4)), cmap, vmin, vmax, log, label, none,
                        none)  # fmt: skip
    colors = matplotlib.colormaps[cmap](field.normalize(values))
    colors[~np.isfinite(values)] = (0.75, 0.75, 0.75, 1.0)
    return field._replace(colors=colors)


def _face_requirement(report, deg):
    """Per face ``Γ² · W H / A`` of its texture domain (NaN on degenerate faces)."""
    fm, fa = report.face_metrics, report.face_arrays
    dom = np.asarray(fa["domain"], dtype=np.int64)
    texels = np.array([t.domain_size[0] * t.domain_size[1] for t in report.textures])
    surface = np.bincount(dom, weights=np.where(deg, 0.0, fm.area_3d), minlength=len(texels))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        per = texels / surface
        return np.where(deg, np.nan, fm.gamma * fm.gamma * per[dom] / fm.sample_area)


def domain_uv(mesh, report, domain):
    """UV corners of the faces of one texture domain, in that domain's unit square.

    UDIM tiles are moved to the first tile; with the ``unit`` domain UVs
    wrap (each face moves by the integer part of its centroid, as a
    repeating texture samples it); with ``bbox`` the box is scaled to the
    unit square.

    Parameters
    ----------
    mesh : UVMesh
    report : Report
        With per-face arrays.
    domain : int
        Index into ``report.textures``.

    Returns
    -------
    faces : (k,) int64 array
        Face ids of the domain.
    corners : (k, 3, 2) float64 array

    Examples
    --------
    >>> import sampeff
    >>> m = sampeff.make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]],
    ...                         [[2.0, 0.0], [3.0, 0.0], [2.0, 1.0]])
    >>> domain_uv(m, sampeff.score(m, per_face=True), 0)[1][0].tolist()
    [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
    """
    _require_faces(report)
    ids = np.flatnonzero(np.asarray(report.face_arrays["domain"]) == domain)
    mode = report.options.get("domain", "unit")
    corners, _ = domain_corners(mesh.uv[mesh.uv_faces[ids]], mode, report.textures[domain].tile)
    if mode == "unit":
        corners = corners - np.floor(corners.mean(axis=1))[:, None, :]
    return ids, corners


def chart_outline(uv, uv_faces, face_group=None):
    """Boundary edges of the UV charts: edges that no other face shares in UV.

    UV corners are welded by value first, so split and shared UV indexing
    give the same outline.

    Parameters
    ----------
    uv : (n_uv, 2) float array
    uv_faces : (n_faces, 3) int array
    face_group : (n_faces,) int array, optional
        Faces of different groups (textures) never share an edge.

    Returns
    -------
    face : (n_edges,) int64 array
        Face each boundary edge belongs to.
    corner : (n_edges, 2) int64 array
        Its two corners, as positions 0..2 in the face.

    Examples
    --------
    Two triangles of a square: the diagonal is shared, the four sides are not.

    >>> uv = [[0.0, 0], [1, 0], [1, 1], [0, 1]]
    >>> face, corner = chart_outline(uv, [[0, 1, 2], [0, 2, 3]])
    >>> face.tolist(), corner.tolist()
    ([0, 0, 1, 1], [[0, 1], [1, 2], [1, 2], [2, 0]])
    """
    uv_faces = np.asarray(uv_faces, dtype=np.int64)
    tid, n_t = weld_by_value(uv)
    c = tid[uv_faces]  # (n, 3)
    a, b = c.ravel(), c[:, [1, 2, 0]].ravel()
    key = np.minimum(a, b) * np.int64(max(n_t, 1)) + np.maximum(a, b)
    if face_group is not None:
        _, g = np.unique(np.asarray(face_group), return_inverse=True)
        key = key * np.int64(g.max() + 1 if len(g) else 1) + np.repeat(g.ravel(), 3)
    # an edge is on the outline when its key occurs once: compare sorted neighbours
    order = np.argsort(key)
    ks = key[order]
    differs = np.ones(len(ks) + 1, dtype=bool)
    differs[1:-1] = ks[1:] != ks[:-1]
    edge = np.sort(order[differs[:-1] & differs[1:]])
    k = edge % 3
    return edge // 3, np.stack([k, (k + 1) % 3], axis=1)


class _FlatTriangles(Artist):
    """Triangles of one colour each, drawn in array order in one renderer call."""

    def __init__(self, corners, colors, *, zorder=1):
        super().__init__()
        self.set_zorder(zorder)
        self._corners = np.ascontiguousarray(corners, dtype=np.float64)
        self._colors = np.asarray(colors, dtype=np.float64)

    def draw(self, renderer):
        if not self.get_visible() or not len(self._corners):
            return
        renderer.open_group("flat_triangles", gid=self.get_gid())
        gc = renderer.new_gc()
        self._set_gc_clip(gc)
        # a view: the renderer makes the (n, 3, 4) copy only when it really draws
        corner_colors = np.broadcast_to(self._colors[:, None, :], (len(self._colors), 3, 4))
        renderer.draw_gouraud_triangles(
            gc, self._corners, corner_colors, self.axes.transData.frozen()
        )
        gc.restore()
        renderer.close_group("flat_triangles")


def _segments_patch(segments, **kwargs):
    """All ``(k, 2, 2)`` segments as one PathPatch (one path, fast at any k)."""
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path

    verts = np.asarray(segments, dtype=np.float64).reshape(-1, 2)
    codes = np.tile(np.array([Path.MOVETO, Path.LINETO], dtype=Path.code_type), len(segments))
    return PathPatch(Path(verts, codes), fill=False, **kwargs)


def _worst_ids(report):
    return [int(w["face"]) for w in report.worst_faces]


def draw_uv(ax, mesh, report, field, domain=0, *, outlines=True, worst=True):
    """Draw one texture domain's UV layout, faces filled by ``field``.

    Parameters
    ----------
    ax : matplotlib Axes
    mesh : UVMesh
    report : Report
        With per-face arrays.
    field : MetricField
        From :func:`metric_field`.
    domain : int
        Index into ``report.textures``.
    outlines : bool
        Draw chart outlines.
    worst : bool
        Ring the report's worst faces that lie in this domain.

    Notes
    -----
    The axes show ``u`` and ``v`` of the domain's unit square, with the
    texture's aspect ratio.  Fold-overs are drawn last, over the faces they
    overlap; zero-UV-area faces are crosses at their centroid.
    """
    from matplotlib.patches import Rectangle

    ids, corners = domain_uv(mesh, report, domain)
    tex = report.textures[domain]
    square = Rectangle((0.0, 0.0), 1.0, 1.0, transform=ax.transData)
    order = np.argsort(field.fold_mask[ids], kind="stable")  # fold-overs on top
    src, tris = _wrapped(corners[order])
    faces = _FlatTriangles(tris, field.colors[ids[order][src]], zorder=1)
    ax.add_artist(faces)
    faces.set_clip_path(square)
    if outlines and len(ids):
        group = np.asarray(report.face_arrays["texture"])[ids]
        face, corner = chart_outline(mesh.uv, mesh.uv_faces[ids], group)
        _, seg = _wrapped(corners[face[:, None], corner])  # (k, 2, 2)
        line = _segments_patch(seg, edgecolor=OUTLINE_COLOR, linewidth=0.5, zorder=2)
        ax.add_patch(line)
        line.set_clip_path(square)
    ax.add_patch(
        _segments_patch(
            [[(0, 0), (1, 0)], [(1, 0), (1, 1)], [(1, 1), (0, 1)], [(0, 1), (0, 0)]],
            edgecolor="#808080", linewidth=0.8, linestyle="--", zorder=0,
        )
    )  # fmt: skip
    deg_uv = report.face_metrics.degenerate_uv_mask[ids]
    if deg_uv.any():
        c = corners[deg_uv].mean(axis=1)
        ax.scatter(c[:, 0], c[:, 1], s=18, marker="x", color=DEGENERATE_COLOR, linewidths=1.0,
                   zorder=3)  # fmt: skip
    if worst:
        rings = []  # [centre, ranks]: worst faces closer than _RING_MERGE share a ring
        for rank, f in enumerate(_worst_ids(report), start=1):
            i = np.searchsorted(ids, f)  # ids are sorted
            if i < len(ids) and ids[i] == f:
                c = corners[i].mean(axis=0)
                near = [r for r in rings if np.hypot(*(r[0] - c)) < _RING_MERGE]
                if near:
                    near[0][1].append(rank)
                else:
                    rings.append([c, [rank]])
        for c, ranks in rings:
            run = len(ranks) > 2 and ranks == list(range(ranks[0], ranks[-1] + 1))
            label = f"{ranks[0]}–{ranks[-1]}" if run else ",".join(map(str, ranks))
            _ring(ax, c, label, inward=(0.0, 1.0, 0.0, 1.0))
    w, h = tex.domain_size
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.02, 1.02)
    ax.set_aspect(h / w if w > 0 and h > 0 else 1.0)
    ax.set_xticks([0, 0.5, 1])
    ax.set_yticks([0, 0.5, 1])
    ax.tick_params(labelsize=7, length=2)
    s = tex.scores
    ax.set_title(
        f"{_shorten(tex.name, _TITLE_CHARS)}\n{tex.size[0]}×{tex.size[1]}"
        f"{'?' if tex.size_source == 'assumed' else ''}  "
        f"M_inf {format_number(s.M_inf, 3)}  eff {format_number(s.efficiency_inf, 2)}"
        f" / {format_number(s.efficiency_2, 2)}",
        fontsize=7.5,
    )


#: longest texture name in a UV panel's title (a quarter of the default width)
_TITLE_CHARS = 40


def _shorten(text, n):
    """``text`` cut to ``n`` characters in the middle.

    Examples
    --------
    >>> _shorten("dutch_ship_medium_sails_diff-dutch_ship_medium_sails_alpha", 24)
    'dutch_ship_…_sails_alpha'
    """
    text = str(text)
    if len(text) <= n:
        return text
    head = (n - 1) // 2
    return text[:head] + "…" + text[len(text) - (n - 1 - head) :]


#: most copies per axis of one shape that wraps around the texture square
_MAX_WRAPS = 32


def _wrapped(shapes):
    """Shapes ``(k, m, 2)`` plus their copies shifted by whole texture squares.

    A shape that sticks out of the unit square reappears on the other side,
    as it does on a repeating texture; the caller clips to the square.

    Returns
    -------
    source : (k2,) int64 array
        Row of ``shapes`` each output shape is a copy of (originals first).
    shapes : (k2, m, 2) float64 array
    """
    shapes = np.asarray(shapes, dtype=np.float64)
    src = [np.arange(len(shapes))]
    out = [shapes]
    out_of = np.flatnonzero(((shapes < 0.0) | (shapes > 1.0)).any(axis=(1, 2)))
    if out_of.size:
        kmin = np.zeros((len(shapes), 2), dtype=np.int64)
        kmax = np.zeros((len(shapes), 2), dtype=np.int64)
        lo, hi = shapes[out_of].min(axis=1), shapes[out_of].max(axis=1)  # (k, 2)
        # shift k on an axis keeps the shape on the square when lo + k < 1 and hi + k > 0
        kmin[out_of] = np.maximum(np.floor(-hi) + 1, -_MAX_WRAPS)
        kmax[out_of] = np.minimum(np.ceil(1 - lo) - 1, _MAX_WRAPS)
        out_of = out_of[((kmin[out_of] != 0) | (kmax[out_of] != 0)).any(axis=1)]
        if out_of.size:
            for dx in range(int(kmin[out_of, 0].min()), int(kmax[out_of, 0].max()) + 1):
                for dy in range(int(kmin[out_of, 1].min()), int(kmax[out_of, 1].max()) + 1):
                    if dx == 0 and dy == 0:
                        continue
                    sel = out_of[
                        (kmin[out_of, 0] <= dx) & (dx <= kmax[out_of, 0])
                        & (kmin[out_of, 1] <= dy) & (dy <= kmax[out_of, 1])
                    ]  # fmt: skip
                    src.append(sel)
                    out.append(shapes[sel] + np.array([dx, dy], dtype=np.float64))
    return np.concatenate(src), np.concatenate(out)


#: worst faces closer than this in UV (texture widths) are ringed once
_RING_MERGE = 0.06


def _ring(ax, xy, rank, *, inward=None):
    """Ring ``xy`` and label it; ``inward`` (x0, x1, y0, y1) keeps the label inside."""
    ax.scatter([xy[0]], [xy[1]], s=260, facecolors="none", edgecolors="black", linewidths=2.6,
               zorder=4)  # fmt: skip
    ax.scatter([xy[0]], [xy[1]], s=260, facecolors="none", edgecolors=WORST_COLOR,
               linewidths=1.4, zorder=5)  # fmt: skip
    dx = dy = 8
    if inward is not None:
        x0, x1, y0, y1 = inward
        dx = -16 if xy[0] > x0 + 0.85 * (x1 - x0) else 8
        dy = -16 if xy[1] > y0 + 0.85 * (y1 - y0) else 8
    ax.annotate(
        str(rank), xy, xytext=(dx, dy), textcoords="offset points", fontsize=7,
        color="black", zorder=6,
        bbox={"boxstyle": "round,pad=0.15", "fc": WORST_COLOR, "ec": "none", "alpha": 0.9},
    )  # fmt: skip


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def _up_frame(up):
    """Rotation taking the +y-up frame of VIEW_DIRECTIONS to the mesh's frame."""
    if up == "y":
        return np.eye(3)
    if up == "z":  # y -> z, z -> -y: "front" looks along +y, from -y
        return np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    raise ValueError(f"up: expected 'y' or 'z', got {up!r}")


def view_basis(view, up="y", *, mesh=None, face=None):
    """Orthonormal screen basis of a 3D view.

    Parameters
    ----------
    view : str or (3,) array
        A name of :data:`VIEW_DIRECTIONS`, ``"worst"`` (looking at ``face``
        along its normal, from outside the mesh), or a direction towards the
        viewer.
    up : {"y", "z"}
        The mesh's up axis.
    mesh : UVMesh, optional
        Needed for ``"worst"``.
    face : int, optional
        Needed for ``"worst"``.

    Returns
    -------
    (3, 3) float64 array
        Rows: screen right, screen up, towards the viewer.

    Examples
    --------
    >>> view_basis("front")
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    >>> view_basis("front", up="z")[2]
    array([ 0., -1.,  0.])
    """
    frame = _up_frame(up)
    if isinstance(view, str) and view in VIEW_DIRECTIONS:
        d, u = (frame @ np.array(x) for x in VIEW_DIRECTIONS[view])
    elif isinstance(view, str) and view != "worst":
        raise ValueError(
            f"view: expected one of {', '.join([*VIEW_DIRECTIONS, 'worst'])}, got {view!r}"
        )
    else:
        d = None
        if isinstance(view, str):  # worst
            d = _outward_normal(mesh, face) if mesh is not None and face is not None else None
            d = frame @ np.array([0.0, 0.0, 1.0]) if d is None else d
        else:
            d = view
        u = frame @ np.array([0.0, 1.0, 0.0])
    d = _unit(d)
    u = u - np.dot(u, d) * d  # screen up: the world's up, square to the view direction
    if np.linalg.norm(u) < 1e-6:  # looking straight up or down
        u = frame @ np.array([0.0, 0.0, -1.0])
        u = u - np.dot(u, d) * d
    u = _unit(u)
    right = np.cross(u, d)
    return np.array([right, u, d]) + 0.0


def _outward_normal(mesh, face):
    p = mesh.vertices[mesh.faces[face]]
    n = _unit(np.cross(p[1] - p[0], p[2] - p[0]))
    if not np.any(n):
        return None
    centre = 0.5 * (mesh.vertices.min(axis=0) + mesh.vertices.max(axis=0))
    radial = p.mean(axis=0) - centre
    if np.dot(n, radial) < 0:
        n = -n
    # lean towards the radial direction so that the face is rarely hidden by its own mesh
    return _unit(n + 0.5 * _unit(radial))


def face_normals(mesh):
    """Unit normal of each face (NaN where the face has no area).

    Examples
    --------
    >>> import sampeff
    >>> m = sampeff.make_uvmesh([[0, 0, 0], [2, 0, 0], [0, 2, 0]], [[0, 1, 2]],
    ...                         [[0, 0], [1, 0], [0, 1]])
    >>> face_normals(m)
    array([[0., 0., 1.]])
    """
    v, f = mesh.vertices, mesh.faces
    v0 = v[f[:, 0]]
    normal = np.cross(v[f[:, 1]] - v0, v[f[:, 2]] - v0)
    norm = np.linalg.norm(normal, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norm > 0, normal / norm, np.nan)


def draw_3d(
    ax, mesh, field, view="front", *, up="y", highlight=None, title=None, zoom=None, normals=None
):
    """Draw the mesh from one direction, faces coloured by ``field`` and shaded.

    Parameters
    ----------
    ax : matplotlib Axes
    mesh : UVMesh
    field : MetricField
    view : str or (3,) array
        See :func:`view_basis`; ``"worst"`` looks at ``highlight[0]``.
    up : {"y", "z"}
        The mesh's up axis.
    highlight : sequence of int, optional
        Faces to ring (worst first); only the first is ringed, in the
        ``"worst"`` view, where it faces the viewer.
    title : str, optional
    zoom : float, optional
        Show only a window around ``highlight[0]`` whose half-width is this
        share of the mesh's bounding-box diagonal, cutting away the faces
        that lie more than that in front of it.  Default: :data:`WORST_ZOOM`
        in the ``"worst"`` view, the whole mesh otherwise.
    normals : (n_faces, 3) float array, optional
        :func:`face_normals` of the mesh, when drawing several views.

    Notes
    -----
    Orthographic projection; faces are sorted by the depth of their centroid
    and drawn back to front, shaded ``SHADE_MIN + (1 - SHADE_MIN)·|n·d|``
    (two-sided, so inconsistent winding does not matter).
    """
    highlight = list(highlight or [])
    is_worst = isinstance(view, str) and view == "worst" and bool(highlight)
    if zoom is None and is_worst:
        zoom = WORST_ZOOM
    basis = view_basis(view, up, mesh=mesh, face=highlight[0] if highlight else None)
    faces = mesh.faces
    # einsum, not BLAS: threaded OpenBLAS on a (n, 3) x (3, 3) product stalls on busy cores
    p = np.einsum("ij,kj->ik", mesh.vertices, basis)  # screen x, y, depth per vertex
    normal = face_normals(mesh) if normals is None else normals
    keep = np.isfinite(normal[:, 0])
    facing = np.nan_to_num(np.abs(np.einsum("ij,j->i", normal, basis[2])))
    used = np.zeros(len(p), dtype=bool)
    used[faces.ravel()] = True
    if used.any():
        lo, hi = p[used, :2].min(axis=0), p[used, :2].max(axis=0)
    else:
        lo, hi = np.zeros(2), np.ones(2)
    if zoom and highlight:
        centre = p[faces[highlight[0]]].mean(axis=0)
        diag = float(np.linalg.norm(np.ptp(mesh.vertices[used], axis=0)))
        edge = float(np.ptp(p[faces[highlight[0]]], axis=0).max())
        # the window shows the face and its surroundings, never more than the whole mesh
        r = min(max(zoom * diag, 0.75 * edge), 0.5 * float((hi - lo).max()))
        r = max(r, 1e-12)
        px, py, pz = (p[:, k][faces] for k in range(3))  # (n, 3) each
        keep &= pz.min(axis=1) <= centre[2] + r  # cut away what lies in front
        keep &= (px.max(axis=1) >= centre[0] - r) & (px.min(axis=1) <= centre[0] + r)
        keep &= (py.max(axis=1) >= centre[1] - r) & (py.min(axis=1) <= centre[1] + r)
        lo, hi = centre[:2] - r, centre[:2] + r
    order = np.flatnonzero(keep)
    kept = faces[order]
    back_to_front = np.argsort(p[:, 2][kept].sum(axis=1))
    order, kept = order[back_to_front], kept[back_to_front]
    colors = field.colors[order]
    colors[:, :3] *= (SHADE_MIN + (1.0 - SHADE_MIN) * facing[order])[:, None]
    ax.add_artist(_FlatTriangles(np.ascontiguousarray(p[:, :2])[kept], colors, zorder=1))
    pad = 0.04 * max(float((hi - lo).max()), 1e-12)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_axis_off()
    if is_worst:
        _ring(ax, p[faces[highlight[0]], :2].mean(axis=0), 1)
    if title:
        ax.set_title(title, fontsize=8)


def draw_density_histogram(ax, report, *, bins=60):
    """Histogram of texel density over surface area, with min, p01 and mean marked.

    Parameters
    ----------
    ax : matplotlib Axes
    report : Report
        With per-face arrays.
    bins : int

    Notes
    -----
    Bars are shares of the scored surface area (degenerate faces left out);
    the x axis is logarithmic when densities span a decade.  A minimum far
    below the bulk is drawn at the left edge with its value.
    """
    _require_faces(report)
    fm = report.face_metrics
    s = report.scores
    with np.errstate(divide="ignore"):
        dens = 1.0 / fm.gamma
    ok = np.isfinite(dens) & (dens > 0) & (fm.area_3d > 0)
    d, a = dens[ok], fm.area_3d[ok]
    if not len(d):
        ax.text(0.5, 0.5, "no scored faces", ha="center", va="center", transform=ax.transAxes)
        return
    lo = area_weighted_quantile(d, a, 0.001)
    hi = float(d.max())
    log = hi / lo >= 10.0
    if log:
        lo, hi = lo / 1.2, hi * 1.2
    else:
        span = max(hi - lo, 0.2 * hi)
        lo, hi = max(0.5 * (lo + hi) - 0.55 * span, 0.0), 0.5 * (lo + hi) + 0.55 * span
    edges = np.geomspace(lo, hi, bins + 1) if log else np.linspace(lo, hi, bins + 1)
    share, _ = np.histogram(np.clip(d, lo, hi), bins=edges, weights=a / a.sum() * 100.0)
    ax.stairs(share, edges, fill=True, color="#9a9a9a", edgecolor="#6a6a6a", linewidth=0.5)
    if log:
        ax.set_xscale("log")
    ax.set_xlim(lo, hi)
    marks = (
        ("min", s.density_min, DEGENERATE_COLOR, "-"),
        ("p01", s.density_p01, "#e08000", "-"),
        ("mean", s.density_mean, "black", "--"),
    )
    for name, x, color, style in marks:
        if not (x is not None and math.isfinite(x) and x > 0):
            continue
        text = f"{name} {format_number(x)}"
        if x < lo:  # off-scale: pin to the edge and say so
            x, text = lo * 1.01 if log else lo, f"◀ {text} (off scale)"
        ax.axvline(x, color=color, linestyle=style, linewidth=1.2, label=text)
    ax.legend(fontsize=7, loc="upper right", frameon=False)
    sizes = {tuple(t.size) for t in report.textures}
    unit = "texels per world unit" + ("" if len(sizes) <= 1 else ", each face in its own texture")
    ax.set_xlabel(f"texel density 1/Γ ({unit})", fontsize=8)
    ax.set_ylabel("% of surface area", fontsize=8)
    ax.tick_params(labelsize=7)


def _legend_handles(field, report):
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = []
    if field.metric == "fold":
        handles += [Patch(color=_PLAIN_COLOR, label="chart"),
                    Patch(color=_MIRRORED_COLOR, label="mirrored chart")]  # fmt: skip
    n_fold = int(field.fold_mask.sum())
    if n_fold or field.metric == "fold":
        handles.append(Patch(color=FOLD_COLOR, label=f"fold-over ({n_fold})"))
    n_deg = int(field.degenerate_mask.sum())
    if n_deg:
        handles.append(Patch(color=DEGENERATE_COLOR, label=f"degenerate face ({n_deg})"))
    if report.worst_faces:
        handles.append(
            Line2D([], [], marker="o", linestyle="none", markersize=9, markerfacecolor="none",
                   markeredgecolor=WORST_COLOR, markeredgewidth=1.5,
                   label=f"worst faces (1 = Γ {format_number(report.worst_faces[0]['gamma'])})")
        )  # fmt: skip
    return handles


def show_figure(
    mesh,
    report,
    *,
    metric="gamma",
    view="both",
    views=DEFAULT_VIEWS,
    up="y",
    histogram=True,
    size=None,
    dpi=100,
    scale=None,
    texels=None,
):
    """The picture of ``sampeff show``: UV layout, 3D views and density histogram.

    Parameters
    ----------
    mesh : UVMesh
    report : Report
        ``sampeff.score(mesh, per_face=True)``.
    metric : {"gamma", "density", "isotropy", "fold", "chart"}
        See :func:`metric_field`.
    view : {"uv", "3d", "both"}
        UV panels (one per texture domain), 3D panels, or both.
    views : sequence of str
        3D directions (:func:`view_basis` names).
    up : {"y", "z"}
        The mesh's up axis.
    histogram : bool
        Add the density histogram.
    size : (int, int), optional
        ``(width, height)`` in pixels; by default 1200 pixels wide and as tall
        as the panels need.
    dpi : float
        Pixels per inch: scales the text and lines against the pixels.
    scale, texels
        The colour scale and the texel budget of the metric (see :func:`metric_field`).

    Returns
    -------
    matplotlib.figure.Figure
        With an Agg canvas; its UV axes are labelled ``"uv:<domain>"`` and its
        3D axes ``"3d:<view>"``.

    Examples
    --------
    >>> import sampeff
    >>> m = sampeff.make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]],
    ...                         [[0, 0], [1, 0], [0, 1]])
    >>> fig = show_figure(m, sampeff.score(m, per_face=True), size=(400, 300))
    >>> fig.canvas.get_width_height(), sorted(a.get_label() for a in fig.axes)[:2]
    ((400, 300), ['3d:front', '3d:iso'])
    """
    if view not in VIEWS:
        raise ValueError(f"view: expected one of {', '.join(VIEWS)}, got {view!r}")
    if not dpi > 0:
        raise ValueError(f"dpi: expected a positive number, got {dpi!r}")
    field = metric_field(report, metric, scale=scale, texels=texels)
    n_dom = len(report.textures) if view != "3d" else 0
    n_3d = len(views) if view != "uv" else 0
    beside, grid_rows, grid_cols, heights = _panel_grid(n_dom, n_3d)
    hist_h = 0.55 if histogram else 0.0
    if size is None:
        width_in = DEFAULT_WIDTH / 100.0
        # a row of panels at most _MAX_ROW of the width tall, the histogram at most
        # _MAX_HISTOGRAM inches: one UV square alone does not make a picture taller than wide
        cell = min(width_in / grid_cols, _MAX_ROW * width_in)
        hist_in = min(hist_h * cell, _MAX_HISTOGRAM)
        hist_h = hist_in / cell
        height_in = cell * (sum(heights) + hist_h) + 1.0
        figsize = (width_in, height_in)
    else:
        w, h = (int(x) for x in size)
        if w <= 0 or h <= 0:
            raise ValueError(f"size: expected positive (width, height) in pixels, got {size!r}")
        figsize = (w / dpi, h / dpi)
    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(
        grid_rows + (1 if histogram else 0), grid_cols,
        height_ratios=heights + ([hist_h] if histogram else []),
    )  # fmt: skip
    panels = []
    worst = _worst_ids(report)
    if beside:
        slots_uv = [gs[0:2, 0:2]]
        slots_3d = [gs[0, 2], gs[0, 3], gs[1, 2], gs[1, 3]]
    else:
        slots = [gs[r, c] for r in range(grid_rows) for c in range(grid_cols)]
        slots_uv = slots[:n_dom]
        first_3d = (math.ceil(n_dom / grid_cols) * grid_cols) if n_dom else 0
        slots_3d = slots[first_3d : first_3d + n_3d]
    for d, slot in enumerate(slots_uv):
        ax = fig.add_subplot(slot, label=f"uv:{d}")
        draw_uv(ax, mesh, report, field, d)
        panels.append(ax)
    normals = face_normals(mesh) if slots_3d else None
    for v, slot in zip(views, slots_3d):
        ax = fig.add_subplot(slot, label=f"3d:{v}")
        title = v if v != "worst" or not worst else f"worst face {worst[0]} (cut-away)"
        draw_3d(ax, mesh, field, v, up=up, highlight=worst, title=title, normals=normals)
        panels.append(ax)
    if histogram:
        ax = fig.add_subplot(gs[-1, :], label="histogram")
        draw_density_histogram(ax, report)
    if field.cmap is not None and panels:
        _add_colorbar(fig, field, panels)
    handles = _legend_handles(field, report)
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), fontsize=8,
                   frameon=False)  # fmt: skip
    fig.suptitle(_figure_title(report), fontsize=9)
    return fig


def _figure_title(report):
    """The title of :func:`show_figure`: the file, its faces, charts and domain, its scores."""
    s = report.scores
    return (
        f"{os.path.basename(report.source)}: {report.n_faces} faces, "
        f"{report.defects['n_charts']} charts, domain {report.options.get('domain')}\n"
        f"M_inf {format_number(s.M_inf)}  eff_inf {format_number(s.efficiency_inf, 3)}  "
        f"eff_2 {format_number(s.efficiency_2, 3)}  density p01 {format_number(s.density_p01)}"
    )


def _panel_grid(n_dom, n_3d):
    """``(beside, rows, columns, row heights)`` of the panels of :func:`show_figure`:
    ``n_dom`` UV panels, then ``n_3d`` 3D ones, up to 4 a row; ``beside``: one big UV
    square beside a 2x2 block of views."""
    beside = n_dom == 1 and n_3d == 4  # one big UV square beside a 2x2 block of views
    if beside:
        grid_rows, grid_cols, heights = 2, 4, [1.0, 1.0]
    else:
        uv_cols = min(max(n_dom, 1), 4)
        cols = max(uv_cols, min(n_3d, 4), 1)
        uv_rows = math.ceil(n_dom / cols) if n_dom else 0
        rows_3d = math.ceil(n_3d / cols) if n_3d else 0
        grid_rows, grid_cols = uv_rows + rows_3d, cols
        heights = [1.0] * grid_rows
    return beside, grid_rows, grid_cols, heights


def _add_colorbar(fig, field, panels):
    """The colour bar of ``field`` beside ``panels``; on a log scale of at most three decades,
    ticks at 1, 2 and 5 of each."""
    from matplotlib.cm import ScalarMappable

    bar = fig.colorbar(
        ScalarMappable(norm=field.norm(), cmap=field.cmap), ax=panels,
        extend=field.extend(), shrink=0.8, aspect=30, pad=0.01,
    )  # fmt: skip
    bar.set_label(field.label, fontsize=8)
    bar.ax.tick_params(labelsize=7, which="both")
    if field.log:
        from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

        if field.vmax / field.vmin <= 1e3:
            bar.ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            bar.ax.yaxis.set_minor_locator(NullLocator())
        bar.ax.yaxis.set_major_formatter(FuncFormatter(lambda x, _: format_number(x, 2)))


def before_after_figure(before, after, *, metric="requirement", size=None, dpi=100,
                        titles=("before", "after")):  # fmt: skip
    """Two UV layouts of one mesh side by side on one colour scale.

    Parameters
    ----------
    before, after : (UVMesh, Report)
        Each report from ``sampeff.score(mesh, per_face=True)``.
    metric : str
        A continuous metric of :func:`metric_field`; ``requirement`` (the
        default) is scale-invariant, so atlases of different sizes compare.
    size : (int, int), optional
        Pixels; by default 1200 wide.
    dpi : float
    titles : (str, str)
        Above each half.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import sampeff
    >>> m = sampeff.make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]],
    ...                         [[0, 0], [1, 0], [0, 1]])
    >>> r = sampeff.score(m, per_face=True)
    >>> fig = before_after_figure((m, r), (m, r), size=(600, 300))
    >>> fig.canvas.get_width_height()
    (600, 300)
    """
    fields = [metric_field(rep, metric) for _, rep in (before, after)]
    if fields[0].cmap is None:
        raise ValueError(f"metric: expected a continuous metric, got {metric!r}")
    values = np.concatenate([f.values for f in fields])
    area = np.concatenate([rep.face_metrics.area_3d for _, rep in (before, after)])
    lo, hi, log = _scale(values, area, include=1.0 if metric in ("gamma", "requirement") else None)
    fields = [metric_field(rep, metric, limits=(lo, hi, log)) for _, rep in (before, after)]
    n = [len(rep.textures) for _, rep in (before, after)]
    cols = n[0] + n[1]
    if size is None:
        figsize = (DEFAULT_WIDTH / 100.0, DEFAULT_WIDTH / 100.0 / cols + 1.2)
    else:
        figsize = (size[0] / dpi, size[1] / dpi)
    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(1, cols)
    panels = []
    col = 0
    for (mesh, rep), field, title, k in zip((before, after), fields, titles, n, strict=True):
        for d in range(k):
            ax = fig.add_subplot(gs[0, col], label=f"{title}:{d}")
            draw_uv(ax, mesh, rep, field, d)
            ax.set_title(f"{title}: {ax.get_title()}", fontsize=7.5)
            panels.append(ax)
            col += 1
    from matplotlib.cm import ScalarMappable

    bar = fig.colorbar(ScalarMappable(norm=fields[0].norm(), cmap=fields[0].cmap), ax=panels,
                       extend="both", shrink=0.8, aspect=30, pad=0.01)  # fmt: skip
    bar.set_label(fields[0].label, fontsize=8)
    bar.ax.tick_params(labelsize=7, which="both")
    return fig


def png_bytes(fig):
    """Encode a figure as PNG bytes at its own size and DPI.

    Examples
    --------
    >>> fig = Figure(figsize=(2, 1), dpi=50)
    >>> png_bytes(fig)[:8]
    b'\\x89PNG\\r\\n\\x1a\\n'
    """
    if fig.canvas is None or not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=fig.dpi, metadata={"Software": "sampeff"})
    return buf.getvalue()
