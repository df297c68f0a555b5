"""Repacking mapped charts with xatlas's packer, and undoing what it does to them.

The charts arrive in texel units at a common scale ``λ = 1`` (each already
mapped and scaled, centred on itself).  xatlas packs them at a trial ``λ``;
the largest ``λ`` whose charts fit one atlas of the asked size is found by
bisection (``--aspect keep``), or xatlas picks the rectangle (``free``).
xatlas behaviour handled here (xatlas 0.0.11, measured):

- it stretches every chart per axis to whole texels, by ``ceil(extent) /
  extent`` (up to 1.12 on small charts), which changes Γ and isotropy: each
  chart's transform is refitted from xatlas's output (least squares), its
  stretch dropped, and the UVs rebuilt in float64 from the chart's own
  coordinates, centred where xatlas put the stretched chart (so a chart moves
  by under half a texel inside the raster xatlas reserved for it);
- ``rotate_charts`` is a transpose (Γ unchanged, but the chart is mirrored):
  off unless asked for; ``rotate_charts_to_axis`` rotates arbitrarily and
  changes Γ: always off, the rotation is the optimizer's;
- it treats a UV mesh as a copy of an earlier one when their declarations
  match, data pointers included, so a freed and reused buffer can silently
  duplicate a chart: every array handed to xatlas stays referenced until its
  atlas is generated;
- UV-mesh charts are its connected components by shared vertex: corners are
  welded by value within each chart, and every chart has a material of its
  own so that overlapping charts are never merged; a packing whose chart
  count differs from the charts given is refused;
- its resolution is square: a W×H target is packed in a square of side
  ``max(W, H)`` in which the charts are scaled by ``max/W`` and ``max/H``
  (a packing stays a packing under that affine map).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..atlas import MAX_ATLAS_RESOLUTION, atlas_result, uv_areas
from ..charts import weld_by_value
from ..errors import MethodFailedError

__all__ = ["NoFitError", "Packing", "chart_corners", "fit_scale", "pack_at"]

#: relative precision of the bisection on the largest scale that fits
_FIT_RTOL = 0.004


class NoFitError(MethodFailedError):
    """The charts do not fit the atlas (at the scale asked for, or at any)."""


class Packing(NamedTuple):
    """Charts placed in one atlas."""

    #: (n_uv, 2) float64 UVs in the atlas's unit square
    uv: np.ndarray
    #: (W, H) texels
    size: tuple[int, int]
    #: texels of the atlas per unit of the charts' coordinates
    scale: float
    #: xatlas runs
    n_packs: int
    #: (n_charts,) True where xatlas transposed the chart (``rotate_charts``)
    transposed: np.ndarray


def chart_corners(uv, uv_faces, labels):
    """One UV vertex per (chart, distinct UV value): ``(corner_uv_index, new_faces, chart_of)``.

    Charts never share a UV vertex (so each can move alone), and within a
    chart equal UV values share one (so xatlas sees each chart as one
    connected piece).

    Examples
    --------
    >>> uv = np.array([[0.0, 0], [1, 0], [0, 1], [1, 0]])
    >>> src, faces, chart = chart_corners(uv, np.array([[0, 1, 2], [3, 1, 2]]), np.array([0, 1]))
    >>> src.tolist(), faces.tolist(), chart.tolist()
    ([0, 1, 2, 3, 2], [[0, 1, 2], [3, 3, 4]], [0, 0, 0, 1, 1])
    """
    value, n_values = weld_by_value(uv)
    labels = np.asarray(labels, dtype=np.int64)
    key = labels[:, None] * np.int64(n_values) + value[uv_faces]
    keys, first, inv = np.unique(key.ravel(), return_index=True, return_inverse=True)
    src = np.asarray(uv_faces).ravel()[first].astype(np.int64)
    return src, inv.reshape(-1, 3).astype(np.int64), (keys // n_values).astype(np.int64)


def _pack_options(resolution, padding, rotate):
    import xatlas

    po = xatlas.PackOptions()
    po.resolution = int(resolution)
    po.padding = int(padding)
    po.texels_per_unit = 1.0
    po.bilinear = True
    po.blockAlign = False
    po.bruteForce = False
    po.rotate_charts = bool(rotate)
    po.rotate_charts_to_axis = False
    return po


class _Trial(NamedTuple):
    fits: bool
    atlas: object
    coords: np.ndarray  # float64 chart coordinates handed to xatlas (texels of its frame)


def _run(coords, faces, chart_of_face, resolution, padding, rotate, keep):
    import xatlas

    uv32 = np.ascontiguousarray(coords, dtype=np.float32)
    idx = np.ascontiguousarray(faces, dtype=np.uint32)
    mat = np.ascontiguousarray(chart_of_face[:, None], dtype=np.uint32)
    keep.append((uv32, idx, mat))  # alive until the atlas is generated (and after)
    atlas = xatlas.Atlas()
    atlas.add_uv_mesh(uv32, idx, mat)
    atlas.generate(xatlas.ChartOptions(), _pack_options(resolution, padding, rotate))
    return atlas


def _refit(coords, chart_of, n_charts, out, rotate):
    """Rebuild xatlas's placement of every chart without its per-axis stretch.

    ``coords`` are the chart coordinates given to xatlas, ``out`` what it
    returned (same rows, texels).  Per chart, ``out ≈ M coords + t``;
    ``M`` is a per-axis stretch (a transposed one with ``rotate``).  The
    chart's own coordinates are placed with the orientation of ``M`` and
    the image of their bounding-box centre under the fitted map.
    """
    n = np.bincount(chart_of, minlength=n_charts).astype(np.float64)
    nz = np.maximum(n, 1.0)

    def mean(x):
        return np.stack(
            [np.bincount(chart_of, weights=x[:, d], minlength=n_charts) for d in range(2)], 1
        ) / nz[:, None]

    mx, my = mean(coords), mean(out)
    dx, dy = coords - mx[chart_of], out - my[chart_of]
    cxx = np.zeros((n_charts, 2, 2))
    cyx = np.zeros((n_charts, 2, 2))
    for i in range(2):
        for j in range(2):
            cxx[:, i, j] = np.bincount(chart_of, weights=dx[:, i] * dx[:, j], minlength=n_charts)
            cyx[:, i, j] = np.bincount(chart_of, weights=dy[:, i] * dx[:, j], minlength=n_charts)
    det = cxx[:, 0, 0] * cxx[:, 1, 1] - cxx[:, 0, 1] ** 2
    scale = np.maximum(cxx[:, 0, 0] + cxx[:, 1, 1], 1e-300)
    ok = det > 1e-12 * scale * scale
    m = np.tile(np.eye(2), (n_charts, 1, 1))
    m[ok] = cyx[ok] @ np.linalg.inv(cxx[ok])
    straight = np.abs(m[:, 0, 0]) + np.abs(m[:, 1, 1]) >= np.abs(m[:, 0, 1]) + np.abs(m[:, 1, 0])
    if not rotate and not straight.all():
        raise MethodFailedError("xatlas rotated a chart although rotate_charts was off")
    p = np.zeros((n_charts, 2, 2))
    p[straight, 0, 0] = np.sign(m[straight, 0, 0])
    p[straight, 1, 1] = np.sign(m[straight, 1, 1])
    p[~straight, 0, 1] = np.sign(m[~straight, 0, 1])
    p[~straight, 1, 0] = np.sign(m[~straight, 1, 0])
    p[p.sum(axis=(1, 2)) == 0] = np.eye(2)  # a one-point chart: no orientation to keep
    lo = np.full((n_charts, 2), np.inf)
    hi = np.full((n_charts, 2), -np.inf)
    np.minimum.at(lo, chart_of, coords)
    np.maximum.at(hi, chart_of, coords)
    centre = 0.5 * (lo + hi)
    target = np.einsum("cij,cj->ci", m, centre - mx) + my  # where xatlas put the centre
    rebuilt = np.einsum("fij,fj->fi", p[chart_of], coords - centre[chart_of]) + target[chart_of]
    # per-axis factor xatlas applied (>= 1: its ceil to whole texels; < 1: it shrank the chart)
    stretch = np.where(ok, np.abs(m).max(axis=2).min(axis=1), 1.0)
    return rebuilt, ~straight, stretch


def _trial(local, faces, chart_of_face, frame, resolution, padding, rotate, lam, keep):
    coords = local * (lam * frame)
    atlas = _run(coords, faces, chart_of_face, resolution, padding, rotate, keep)
    fits = int(atlas.atlas_count) <= 1 and (resolution == 0 or (
        int(atlas.width) <= resolution and int(atlas.height) <= resolution))  # fmt: skip
    return _Trial(fits, atlas, coords)


def _placement(trial, faces, chart_of, n_charts, rotate):
    """Rebuilt chart coordinates (texels of xatlas's atlas), transposed charts, and whether
    xatlas kept every chart's size (it shrinks charts larger than its resolution)."""
    atlas = trial.atlas
    if int(atlas.chart_count) != n_charts:
        raise MethodFailedError(
            f"xatlas packed {int(atlas.chart_count)} charts, expected {n_charts}"
        )
    out_uv, _, _ = atlas_result(atlas, faces)
    vmap, _, _ = atlas.get_mesh(0)
    vmap = np.asarray(vmap, dtype=np.int64)
    aw, ah = int(atlas.width), int(atlas.height)
    placed = np.zeros((len(trial.coords), 2))
    placed[vmap] = out_uv * [aw, ah]
    rebuilt, transposed, stretch = _refit(trial.coords, chart_of, n_charts, placed, rotate)
    eps = 1e-3 * max(aw, ah, 1)
    whole = bool((stretch >= 1.0 - 1e-3).all()) and bool(
        (rebuilt >= -eps).all() and (rebuilt[:, 0] <= aw + eps).all()
        and (rebuilt[:, 1] <= ah + eps).all()
    )  # fmt: skip
    return rebuilt, transposed, whole


def _result(trial, placement, size, lam, n_packs):
    rebuilt, transposed, _ = placement
    aw, ah = int(trial.atlas.width), int(trial.atlas.height)
    if size is None:
        return Packing(rebuilt / [aw, ah], (aw, ah), float(lam), n_packs, transposed)
    w, h = size
    # the square frame's unit square is the target's unit square
    return Packing(rebuilt / max(w, h), (int(w), int(h)), float(lam), n_packs, transposed)


def pack_at(local, faces, chart_of, n_charts, lam, *, padding, rotate=False, keep=None):
    """Pack at scale ``lam`` into the rectangle xatlas finds (``--aspect free``)."""
    keep = [] if keep is None else keep
    chart_of_face = chart_of[faces[:, 0]]
    trial = _trial(local, faces, chart_of_face, np.ones(2), 0, padding, rotate, lam, keep)
    w, h = int(trial.atlas.width), int(trial.atlas.height)
    if max(w, h) > MAX_ATLAS_RESOLUTION:
        raise NoFitError(f"the packed atlas would be {w}x{h} texels")
    placement = _placement(trial, faces, chart_of, n_charts, rotate)
    if not placement[2]:
        raise MethodFailedError("xatlas changed the size of a chart")
    return _result(trial, placement, None, lam, 1)


def fit_scale(local, faces, chart_of, n_charts, size, *, padding, rotate=False, lower=None,
              strict_lower=False, progress=None, keep=None):  # fmt: skip
    """Pack at the largest scale whose charts fit one ``size`` atlas (bisection).

    Parameters
    ----------
    local : (n_uv, 2) float array
        Chart coordinates at scale 1, in texels of the target.
    faces : (n_faces, 3) int array
        Indices into ``local``; charts share no vertex.
    chart_of : (n_uv,) int array
    n_charts : int
    size : (W, H)
    padding : int
        Texels between charts.
    rotate : bool
        Let xatlas transpose charts.
    lower : float, optional
        A scale that should fit: the search starts there.
    strict_lower : bool
        Raise :class:`NoFitError` when ``lower`` does not fit (instead of
        searching below it).
    progress : callable(done, total), optional

    Returns
    -------
    Packing

    Raises
    ------
    NoFitError
        Nothing fits (or ``lower`` does not, with ``strict_lower``).
    """
    keep = [] if keep is None else keep
    w, h = size
    side = max(w, h)
    frame = np.array([side / w, side / h])
    pad = int(math.ceil(padding * max(frame)))
    chart_of_face = chart_of[faces[:, 0]]
    area = float(np.abs(uv_areas(local * frame, faces)).sum())
    hi = side / math.sqrt(area) if area > 0 else 1.0  # charts alone fill the atlas
    tick = progress or (lambda done, total: None)
    n_packs = 0

    def attempt(lam):
        nonlocal n_packs
        n_packs += 1
        t = _trial(local, faces, chart_of_face, frame, side, pad, rotate, lam, keep)
        if not t.fits:
            return None
        placement = _placement(t, faces, chart_of, n_charts, rotate)
        return (t, placement) if placement[2] else None

    best, lo = None, lower
    if lo is not None:
        best = attempt(lo)
        if best is None:
            if strict_lower:
                raise NoFitError(f"the charts do not fit a {w}x{h} atlas at scale {lo:.4g}")
            lo = None
        hi = max(hi, lo * (1 + _FIT_RTOL)) if lo is not None else hi
    if lo is None:
        lam = 0.7 * hi
        for _ in range(40):
            best = attempt(lam)
            tick(n_packs, n_packs + 10)
            if best is not None:
                lo = lam
                break
            hi, lam = lam, lam * 0.7
        else:
            raise NoFitError(f"the charts do not fit a {w}x{h} atlas at any scale")
    steps = max(1, math.ceil(math.log(math.log(hi / lo) / _FIT_RTOL, 2))) if hi > lo else 0
    for k in range(steps):
        if hi / lo <= 1 + _FIT_RTOL:
            break
        lam = math.sqrt(lo * hi)
        t = attempt(lam)
        tick(k + 1, steps)
        if t is not None:
            best, lo = t, lam
        else:
            hi = lam
    return _result(best[0], best[1], (w, h), lo, n_packs)
