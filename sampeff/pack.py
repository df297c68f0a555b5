"""The one packer every layout shares: xatlas behind sampeff's types, its pack options.

Every unwrapping method's charts are packed here with the same pack options:
each chart is rescaled to its 3D area (uniform scale, shape kept, which is
what xatlas does with its own charts), then xatlas packs them.  Facts this
module works around, measured on xatlas 0.0.11 (jpcy/xatlas f700c77):

- xatlas's epsilons are absolute (faces below 1.2e-7 area are dropped,
  vertices within 1.2e-7 are welded) and its segmentation is not
  scale-invariant: xatlas runs on the mesh as given, the layout plain
  ``xatlas.parametrize`` makes (``normalize="auto"``), unless that would drop
  faces of positive area; then, or always with ``normalize="true"``, on the
  mesh centred and scaled to a mean face area of 1 (length and area options
  with it), with a note (:func:`xatlas_input_scale`);
- UV-mesh charts get half their area (``triangleArea`` already has the 1/2
  and ``addUvMeshCharts`` multiplies by 0.5 again), so xatlas's own estimate
  of texels per unit would be sqrt(2) too fine for repacked layouts: it is
  estimated here instead, as xatlas does for a mesh;
- overlapping UV charts that share coordinates are merged by xatlas's
  UV-mesh charting unless they carry different materials: each chart gets
  its own;
- the packer stretches every chart to whole texels in x and in y (the ceil
  of its extents), so even an isometric chart loses about 1/extent of
  isotropy;
- UVs come back divided by the atlas width and height separately: the atlas
  size goes into ``Texture(size=(W, H))`` and scores are taken in texel space;
- xatlas takes any option value, and out-of-range ones only make it slow
  (``padding=1e9`` on three triangles ran for minutes; its packing time grows
  with the atlas area and the square of the padding) or mean nothing: numeric
  options are bounded (:data:`OPTION_RANGES`), atlases to
  :data:`MAX_ATLAS_RESOLUTION` texels a side, ``texels_per_unit`` included
  (:func:`check_atlas_side`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .errors import InvalidOptionError, MethodFailedError
from .geometry import face_areas, uv_areas, welded
from .mesh import Texture, make_uvmesh

__all__ = [
    "MAX_ATLAS_RESOLUTION",
    "OPTION_RANGES",
    "PACK_OPTIONS",
    "Layout",
    "Packed",
    "atlas_result",
    "atlas_textures",
    "check_atlas_side",
    "face_areas",
    "pack_layout",
    "pack_options",
    "packed_mesh",
    "uv_areas",
    "welded",
    "world_scale",
]


#: xatlas ``PackOptions`` shared by every method (sampeff name -> default)
PACK_OPTIONS = {
    "resolution": 0,
    "padding": 0,
    "texels_per_unit": 0.0,
    "bilinear": True,
    "block_align": False,
    "brute_force": False,
    "rotate_charts": True,
    "rotate_charts_to_axis": True,
    "max_chart_size": 0,
}


_PACK_ATTR = {"block_align": "blockAlign", "brute_force": "bruteForce"}


#: the largest atlas side, in texels, that the pack options may ask for: ``resolution``
#: and ``max_chart_size`` are at most this, and so is the side that ``texels_per_unit``
#: makes on a given mesh (:func:`check_atlas_side`); 16384 is the largest texture
#: common GPUs take, and the packer's time grows with the atlas area
MAX_ATLAS_RESOLUTION = 16384

#: allowed range ``(low, high, what)`` of every numeric xatlas option (``high`` None: no
#: upper bound); values outside are refused with :class:`InvalidOptionError` before xatlas
#: runs, since out-of-range values only make it slow (``padding=1e9`` on three triangles
#: ran for minutes) or mean nothing (negative weights and lengths)
OPTION_RANGES = {
    "max_chart_area": (0.0, None, "0: no limit"),
    "max_boundary_length": (0.0, None, "0: no limit"),
    "normal_deviation_weight": (0.0, 1000.0, "a chart-growing weight"),
    "roundness_weight": (0.0, 1000.0, "a chart-growing weight"),
    "straightness_weight": (0.0, 1000.0, "a chart-growing weight"),
    "normal_seam_weight": (0.0, 1000.0, "a chart-growing weight"),
    "texture_seam_weight": (0.0, 1000.0, "a chart-growing weight"),
    "max_cost": (0.0, 1000.0, "a chart-growing cost"),
    "max_iterations": (1, 100, "chart-growing iterations; they stop early once seeds settle"),
    "resolution": (0, MAX_ATLAS_RESOLUTION, "atlas side in texels; 0: 1024 or texels_per_unit"),
    "padding": (0, 32, "texels around each chart"),
    "texels_per_unit": (0.0, None, "0: from resolution"),
    "max_chart_size": (0, MAX_ATLAS_RESOLUTION, "texels; 0: no limit"),
}

#: share of the atlas xatlas expects its charts to fill, as in its own estimate of
#: ``texels_per_unit`` from ``resolution``
_UTILIZATION = 0.75


def check_atlas_side(vertices, faces, opts, method="xatlas"):
    """Refuse a ``texels_per_unit`` that would make an atlas wider than :data:`MAX_ATLAS_RESOLUTION`.

    The atlas's side is estimated as xatlas relates the two options:
    ``texels_per_unit * sqrt(area / 0.75)``, the side of a square atlas that
    the mesh's surface area fills to 75%.  With ``resolution`` set as well,
    xatlas makes as many atlases of that side as the charts need, which
    costs as much: the estimate is refused all the same.

    Raises
    ------
    InvalidOptionError
        The estimated side exceeds :data:`MAX_ATLAS_RESOLUTION`; the message
        gives the largest ``texels_per_unit`` this mesh allows.

    Examples
    --------
    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> check_atlas_side(v, np.array([[0, 1, 2]]), {"texels_per_unit": 1e9})
    Traceback (most recent call last):
    ...
    sampeff.errors.InvalidOptionError: xatlas: option texels_per_unit: 1e+09 texels per unit would make an atlas about 8.2e+08 texels wide on this mesh (surface area 0.5, filled to 75%); the largest atlas side is 16384, so expected texels_per_unit <= 2.007e+04 here
    """
    tpu = float(opts.get("texels_per_unit") or 0.0)
    if not tpu > 0:
        return
    area = float(face_areas(np.asarray(vertices, dtype=np.float64), np.asarray(faces)).sum())
    unit_side = math.sqrt(area / _UTILIZATION)
    side = tpu * unit_side
    if side > MAX_ATLAS_RESOLUTION:
        raise InvalidOptionError(
            f"{method}: option texels_per_unit: {tpu:g} texels per unit would make an atlas "
            f"about {side:.2g} texels wide on this mesh (surface area {area:.4g}, filled to "
            f"{_UTILIZATION:.0%}); the largest atlas side is {MAX_ATLAS_RESOLUTION}, so "
            f"expected texels_per_unit <= {MAX_ATLAS_RESOLUTION / unit_side:.4g} here"
        )


class Layout(NamedTuple):
    """Charts before packing: UVs at any per-chart scale."""

    uv: np.ndarray
    uv_faces: np.ndarray
    #: (n_faces,) chart of every face
    labels: np.ndarray
    notes: tuple[str, ...]
    #: (vertices, faces) when the method refined the mesh (same surface, more faces)
    geometry: tuple[np.ndarray, np.ndarray] | None = None


class Packed(NamedTuple):
    uv: np.ndarray
    uv_faces: np.ndarray
    face_atlas: np.ndarray
    size: tuple[int, int]
    n_atlases: int
    n_charts: int


def world_scale(vertices, faces):
    """Uniform factor that brings the mean face area to 1.

    xatlas's epsilons are absolute (zero-area faces below 1.2e-7, colocal
    vertices within 1.2e-7): a mesh in small units would lose faces.
    """
    total = float(face_areas(vertices, faces).sum())
    if not total > 0:
        return 1.0
    return math.sqrt(len(faces) / total)


def pack_options(opts, scale):
    import xatlas

    po = xatlas.PackOptions()
    for key in PACK_OPTIONS:
        value = opts[key]
        if key == "texels_per_unit":
            value /= scale
        setattr(po, _PACK_ATTR.get(key, key), value)
    return po


def atlas_result(atlas, expected_index, xref_to_corner=None):
    """Read mesh 0 of a generated atlas: UVs, faces and atlas of every face."""
    vmap, ind, uv = atlas.get_mesh(0)
    ind = np.asarray(ind, dtype=np.int64)
    vmap = np.asarray(vmap, dtype=np.int64)
    if xref_to_corner is not None:
        vmap = xref_to_corner[vmap]
    if ind.shape != expected_index.shape or not np.array_equal(vmap[ind], expected_index):
        raise MethodFailedError("xatlas returned faces in another order or with other corners")
    atlas_index, _ = atlas.get_mesh_vertex_assignment(0)
    atlas_index = np.asarray(atlas_index).astype(np.uint32).view(np.int32)  # -1: not atlased
    face_atlas = np.maximum(atlas_index[ind[:, 0]], 0)
    return np.asarray(uv, dtype=np.float64), ind, face_atlas


def atlas_textures(packed):
    w, h = packed.size
    if packed.n_atlases <= 1:
        return (Texture("atlas", size=(w, h)),)
    return tuple(Texture(f"atlas_{i}", size=(w, h)) for i in range(packed.n_atlases))


def pack_layout(vertices, faces, layout, opts) -> Packed:
    """Rescale every chart to its 3D area and pack all charts with xatlas."""
    import xatlas

    uv, uv_faces, labels = layout.uv, layout.uv_faces, layout.labels
    # one UV vertex per (chart, uv index): charts never share corners
    _, labels = np.unique(labels, return_inverse=True)
    labels = labels.ravel()
    pair = labels[:, None].repeat(3, axis=1).ravel() * np.int64(len(uv) + 1) + uv_faces.ravel()
    keys, inv = np.unique(pair, return_inverse=True)
    new_faces = inv.reshape(-1, 3).astype(np.int64)
    src = (keys % np.int64(len(uv) + 1)).astype(np.int64)
    chart_of_uv = (keys // np.int64(len(uv) + 1)).astype(np.int64)
    new_uv = uv[src].copy()
    n_charts = int(labels.max()) + 1 if len(labels) else 0
    a3 = np.bincount(labels, weights=face_areas(vertices, faces), minlength=n_charts)
    auv = np.bincount(labels, weights=np.abs(uv_areas(new_uv, new_faces)), minlength=n_charts)
    g = world_scale(vertices, faces)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where((auv > 0) & (a3 > 0), np.sqrt(a3 / auv), 0.0) * g
    centre = np.zeros((n_charts, 2))
    count = np.bincount(chart_of_uv, minlength=n_charts)
    for d in range(2):
        centre[:, d] = np.bincount(chart_of_uv, weights=new_uv[:, d], minlength=n_charts)
    centre /= np.maximum(count, 1)[:, None]
    new_uv = (new_uv - centre[chart_of_uv]) * s[chart_of_uv, None]
    pack_opts = dict(opts)
    area = float(np.abs(uv_areas(new_uv, new_faces)).sum())
    if opts["texels_per_unit"] == 0 and area > 0:
        # xatlas halves the area of UV-mesh charts (triangleArea() already has the 1/2 and
        # addUvMeshCharts multiplies by 0.5 again), so its own estimate would give UV
        # layouts sqrt(2) more texels per unit than xatlas's charts: estimate it here, as
        # xatlas does for a mesh (resolution or 1024 at 75% utilization), single atlas
        side = opts["resolution"] or 1024
        pack_opts["texels_per_unit"] = side * math.sqrt(_UTILIZATION / area) * g
        pack_opts["resolution"] = 0
    # xatlas keeps the pointers of a UV mesh's declaration and takes a later mesh with the
    # same declaration for a copy of it: the arrays stay referenced until it has generated
    arrays = (
        np.ascontiguousarray(new_uv, dtype=np.float32),
        np.ascontiguousarray(new_faces, dtype=np.uint32),
        np.ascontiguousarray(labels[:, None], dtype=np.uint32),
    )
    atlas = xatlas.Atlas()
    atlas.add_uv_mesh(*arrays)
    atlas.generate(xatlas.ChartOptions(), pack_options(pack_opts, g))
    out_uv, out_faces, face_atlas = atlas_result(atlas, new_faces)
    return Packed(
        out_uv, out_faces, face_atlas, (int(atlas.width), int(atlas.height)),
        max(int(atlas.atlas_count), 1), int(atlas.chart_count),
    )  # fmt: skip


def packed_mesh(vertices, faces, base, packed, notes):
    w, h = packed.size
    summary = (
        f"{packed.n_charts} charts packed by xatlas into {packed.n_atlases} atlas(es) of {w}x{h}"
    )
    return make_uvmesh(
        vertices, faces, packed.uv, packed.uv_faces,
        face_texture=packed.face_atlas, textures=atlas_textures(packed),
        source=base.source if base is not None else "<arrays>",
        notes=(*notes, summary),
    )  # fmt: skip
