"""Per-polygon values and heatmap colours from sampeff's per-triangle arrays (numpy only).

A Blender polygon shows its worst triangle: the largest Γ (so the smallest
texel density), the smallest isotropy, a fold-over if any triangle is one.
Colours follow ``sampeff show``: viridis for density (dark = few texels),
cividis for isotropy, on a scale between the 0.5 % and 99.5 % area-weighted
quantiles (log when it spans a decade, at least a factor 1.5 wide);
fold-overs magenta, degenerate faces red.  On a triangle mesh the colours are
those of ``sampeff.viz.render.metric_field``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .figures import format_number

__all__ = [
    "METRICS",
    "PolygonValues",
    "Scale",
    "heatmap_colors",
    "legend",
    "linear_from_srgb",
    "polygon_values",
    "weighted_quantile",
]

#: what the heatmap can show
METRICS = ("density", "isotropy", "fold")
#: colour map of each continuous metric (as sampeff.viz.render.COLORMAPS)
_COLORMAP = {"density": "viridis", "isotropy": "cividis"}
#: sRGB colours of the markers and of the fold map (as sampeff.viz.render)
FOLD_COLOR = (1.0, 0.0, 1.0)
DEGENERATE_COLOR = (1.0, 0.0, 0.0)
_PLAIN_COLOR = (0xC9 / 255, 0xC9 / 255, 0xC9 / 255)
_MIRRORED_COLOR = (0x8F / 255, 0xA8 / 255, 0xC8 / 255)
#: area-weighted quantiles bounding a colour scale; the smallest span vmax / vmin
_RANGE_QUANTILES = (0.005, 0.995)
_MIN_SPAN = 1.5
#: legend rows of a continuous scale
_LEGEND_STEPS = 6
#: what each metric's legend says it shows
LABELS = {
    "density": "texel density 1/Γ (texels per world unit)",
    "isotropy": "isotropy λ2/λ1 (1 = square texels)",
    "fold": "fold-overs",
}


class PolygonValues(NamedTuple):
    """Per-polygon figures of a scored mesh (each polygon: its worst triangle)."""

    gamma: np.ndarray  #: largest Γ of its triangles (world units per texel)
    density: np.ndarray  #: 1 / gamma (texels per world unit)
    isotropy: np.ndarray  #: smallest λ2/λ1 (NaN when no triangle has one)
    foldover: np.ndarray  #: a triangle is a fold-over
    degenerate: np.ndarray  #: a triangle has zero UV area, or all have zero 3D area
    mirrored: np.ndarray  #: its first triangle's chart is mirrored
    chart: np.ndarray  #: chart of its first triangle
    area: np.ndarray  #: 3D area (sum of its triangles')


class Scale(NamedTuple):
    """A colour scale: ``vmin``..``vmax``, log or linear."""

    vmin: float
    vmax: float
    log: bool

    def normalize(self, values):
        """Position of ``values`` on the scale, clipped to [0, 1].

        Examples
        --------
        >>> Scale(1.0, 100.0, True).normalize([1.0, 10.0, 1000.0])
        array([0. , 0.5, 1. ])
        """
        x = np.asarray(values, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.log:
                t = (np.log(x) - math.log(self.vmin)) / math.log(self.vmax / self.vmin)
            else:
                t = (x - self.vmin) / (self.vmax - self.vmin)
        return np.clip(t, 0.0, 1.0)


def polygon_values(face_arrays, tri_polygon, starts, mirrored_chart) -> PolygonValues:
    """Reduce sampeff's per-triangle arrays to Blender's polygons.

    Parameters
    ----------
    face_arrays : mapping of (n_triangles,) arrays
        ``gamma``, ``isotropy``, ``area_3d``, ``foldover``, ``chart``,
        ``degenerate_uv_mask``, ``degenerate_3d_mask`` (``sampeff score
        --per-face``).
    tri_polygon : (n_triangles,) int array
        Polygon of each triangle, ascending.
    starts : (n_polygons,) int array
        First triangle of each polygon.
    mirrored_chart : (n_charts,) bool array

    Examples
    --------
    >>> fa = {"gamma": np.array([1.0, 4.0, 2.0]), "isotropy": np.array([1.0, 0.5, np.nan]),
    ...       "area_3d": np.ones(3), "foldover": np.array([False, True, False]),
    ...       "chart": np.zeros(3, int), "degenerate_uv_mask": np.zeros(3, bool),
    ...       "degenerate_3d_mask": np.zeros(3, bool)}
    >>> p = polygon_values(fa, np.array([0, 0, 1]), np.array([0, 2]), np.array([False]))
    >>> p.gamma.tolist(), p.density.tolist(), p.isotropy.tolist(), p.foldover.tolist()
    ([4.0, 2.0], [0.25, 0.5], [0.5, nan], [True, False])
    """
    gamma = np.asarray(face_arrays["gamma"], dtype=np.float64)
    area = np.asarray(face_arrays["area_3d"], dtype=np.float64)
    iso = np.asarray(face_arrays["isotropy"], dtype=np.float64)
    deg_uv = np.asarray(face_arrays["degenerate_uv_mask"], dtype=bool)
    deg_3d = np.asarray(face_arrays["degenerate_3d_mask"], dtype=bool)
    fold = np.asarray(face_arrays["foldover"], dtype=bool)
    chart = np.asarray(face_arrays["chart"], dtype=np.int64)
    with np.errstate(invalid="ignore"):
        g = np.fmax.reduceat(gamma, starts)
        iso_p = np.fmin.reduceat(iso, starts)
    with np.errstate(divide="ignore"):
        density = 1.0 / g
    degenerate = np.logical_or.reduceat(deg_uv, starts) | np.logical_and.reduceat(deg_3d, starts)
    chart_p = chart[starts]
    mirrored = np.asarray(mirrored_chart, dtype=bool)[chart_p]
    return PolygonValues(
        gamma=g, density=density, isotropy=iso_p,
        foldover=np.logical_or.reduceat(fold, starts) & ~degenerate, degenerate=degenerate,
        mirrored=mirrored, chart=chart_p, area=np.add.reduceat(area, starts),
    )  # fmt: skip


def weighted_quantile(values, weights, q):
    """Smallest value whose faces, with all smaller ones, hold a share ``q`` of the weight.

    ``sampeff.aggregate.area_weighted_quantile`` (its sorting branch).

    Examples
    --------
    >>> weighted_quantile([1.0, 2.0, 3.0], [1.0, 1.0, 98.0], 0.01)
    1.0
    """
    values = np.asarray(values, dtype=np.float64)
    weights = np.asarray(weights, dtype=np.float64)
    keep = weights > 0
    values, weights = values[keep], weights[keep]
    if len(values) == 0:
        return math.nan
    order = np.argsort(values, kind="stable")
    cum = np.cumsum(weights[order])
    k = int(np.searchsorted(cum, q * cum[-1], side="left"))
    return float(values[order[min(k, len(order) - 1)]])


def _scale(values, area):
    """The scale of ``sampeff show`` for positive values (``sampeff.viz.render._scale``)."""
    ok = np.isfinite(values) & (values > 0) & (area > 0)
    if not ok.any():
        return Scale(1.0 / _MIN_SPAN, _MIN_SPAN, False)
    lo = weighted_quantile(values[ok], area[ok], _RANGE_QUANTILES[0])
    hi = weighted_quantile(values[ok], area[ok], _RANGE_QUANTILES[1])
    if hi < lo * _MIN_SPAN:
        widen = math.sqrt(_MIN_SPAN * lo / hi)
        lo, hi = lo / widen, hi * widen
    return Scale(float(lo), float(hi), bool(hi / lo >= 10.0))


def _lookup(colormap, t):
    """matplotlib's ``Colormap(t)`` for t in [0, 1]: the LUT entry ``floor(t · N)``."""
    lut = np.asarray(colormap, dtype=np.float64)
    n = len(lut)
    t = np.asarray(t, dtype=np.float64)
    t = np.where(np.isnan(t), 0.0, t)  # no value (a degenerate face): painted over later
    index = np.minimum((t * n).astype(np.int64), n - 1)
    return lut[index]


def heatmap_colors(values: PolygonValues, metric, colormaps):
    """``(rgb, scale)``: (n_polygons, 3) sRGB colours of one metric, and its scale.

    Parameters
    ----------
    values : PolygonValues
    metric : {"density", "isotropy", "fold"}
    colormaps : mapping of str to (256, 3) sequences
        The add-on's ``_colormaps.COLORMAPS``.

    Returns
    -------
    rgb : (n_polygons, 3) float64 array in [0, 1]
    scale : Scale or None
        None for the fold map (no continuous scale).
    """
    if metric not in METRICS:
        raise ValueError(f"metric: expected one of {', '.join(METRICS)}, got {metric!r}")
    n = len(values.area)
    deg = values.degenerate
    rgb = np.empty((n, 3))
    scale = None
    if metric == "density":
        shown = np.where(deg, np.nan, values.density)
        scale = _scale(shown, values.area)
    elif metric == "isotropy":
        shown = np.where(deg, np.nan, values.isotropy)
        scale = Scale(0.0, 1.0, False)
    if scale is not None:
        rgb[:] = _lookup(colormaps[_COLORMAP[metric]], scale.normalize(shown))
    else:
        rgb[:] = _PLAIN_COLOR
        rgb[values.mirrored] = _MIRRORED_COLOR
    rgb[values.foldover] = FOLD_COLOR
    rgb[deg] = DEGENERATE_COLOR
    return rgb, scale


def legend(metric, scale, colormaps):
    """Legend rows ``(sRGB colour, text)`` of a heatmap, low values first.

    Examples
    --------
    >>> cmaps = {"viridis": [(0.0, 0.0, 0.0), (1.0, 1.0, 1.0)]}
    >>> [text for _, text in legend("density", Scale(10.0, 1000.0, True), cmaps)][:3]
    ['10', '25.12', '63.1']
    """
    rows = []
    if scale is not None:
        t = np.linspace(0.0, 1.0, _LEGEND_STEPS)
        if scale.log:
            x = scale.vmin * (scale.vmax / scale.vmin) ** t
        else:
            x = scale.vmin + (scale.vmax - scale.vmin) * t
        colors = _lookup(colormaps[_COLORMAP[metric]], t)
        rows = [(tuple(float(c) for c in colors[i]), format_number(x[i]))
                for i in range(_LEGEND_STEPS)]  # fmt: skip
    else:
        rows = [(_PLAIN_COLOR, "normal chart"), (_MIRRORED_COLOR, "mirrored chart")]
    rows.append((FOLD_COLOR, "fold-over"))
    rows.append((DEGENERATE_COLOR, "zero UV or 3D area"))
    return rows


def linear_from_srgb(rgb):
    """sRGB in [0, 1] to linear light (Blender's colour attributes store linear values).

    Examples
    --------
    >>> linear_from_srgb(np.array([0.0, 0.5, 1.0])).round(4).tolist()
    [0.0, 0.214, 1.0]
    """
    rgb = np.asarray(rgb, dtype=np.float64)
    return np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
