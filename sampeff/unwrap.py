"""Unwrapping: new UV layouts from xatlas, libigl and MeshLab behind one signature.

:func:`unwrap` takes a mesh and a method name and returns a :class:`UVMesh`
with the original geometry and new texture coordinates.  Whatever the method,
its charts go through the same packer, xatlas's, with the same pack options,
so that layouts compare fairly:

- each chart is first rescaled to its 3D area (uniform scale, shape kept),
  which is what xatlas does with its own charts;
- the atlas is rarely square and xatlas normalizes ``u`` by its width and
  ``v`` by its height, so the returned mesh carries the atlas size in
  ``Texture(size=(W, H))`` and is scored in texel space.

Methods (:data:`METHODS`, options with defaults in :func:`method_options`):

``xatlas``
    xatlas's own segmentation, parameterization and packing; its
    ``ChartOptions`` and ``PackOptions`` are options.
``lscm``, ``harmonic``, ``arap``, ``slim``
    libigl, applied per chart.  Charts come from xatlas's segmentation
    (``charts="xatlas"``, default, shaped by the chart options), from the
    mesh's connected components cut by ``igl.cut_to_disk``
    (``charts="cut_to_disk"``; closed genus-0 components get a cut of their
    own), or from the input's UV charts (``charts="input"``).
``meshlab-lscm``, ``meshlab-harmonic``
    MeshLab's filters (which wrap libigl's), applied per chart the same way.
``meshlab-voronoi``, ``meshlab-trivial``, ``meshlab-iso``
    MeshLab's Voronoi atlas, trivial per-triangle and isoparametrization
    filters on the whole mesh; their charts are repacked.

A chart that a per-chart method cannot flatten (the solver fails, returns
non-finite or collapsed UVs, or the piece cannot be cut to a disk) falls back
to Tutte's embedding, or to one chart per triangle; the returned mesh's
``notes`` say how many.  Native crashes (libigl and MeshLab can take the
process down) are not caught here: :mod:`sampeff.compare` runs methods in
worker processes.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from .errors import InvalidMeshError, InvalidOptionError, MethodFailedError
from .mesh import Texture, UVMesh, check_index_array, check_points, make_uvmesh

__all__ = [
    "CHART_OPTIONS",
    "PACK_OPTIONS",
    "METHODS",
    "DEFAULT_METHODS",
    "Method",
    "method_options",
    "resolve_options",
    "UnwrapInfo",
    "unwrap",
    "unwrap_with_info",
    "match_faces",
    "pack",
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

#: xatlas ``ChartOptions`` (sampeff name = python-xatlas attribute -> default)
CHART_OPTIONS = {
    "max_chart_area": 0.0,
    "max_boundary_length": 0.0,
    "normal_deviation_weight": 2.0,
    "roundness_weight": 0.01,
    "straightness_weight": 6.0,
    "normal_seam_weight": 4.0,
    "texture_seam_weight": 0.5,
    "max_cost": 2.0,
    "max_iterations": 1,
    "use_input_mesh_uvs": False,
    "fix_winding": False,
}

_SEGMENT_OPTIONS = {"charts": "xatlas"}
_SEGMENTATIONS = ("xatlas", "cut_to_disk", "input")


class _Layout(NamedTuple):
    """Charts before packing: UVs at any per-chart scale."""

    uv: np.ndarray
    uv_faces: np.ndarray
    #: (n_faces,) chart of every face
    labels: np.ndarray
    notes: tuple[str, ...]
    #: (vertices, faces) when the method refined the mesh (same surface, more faces)
    geometry: tuple[np.ndarray, np.ndarray] | None = None


class _Packed(NamedTuple):
    uv: np.ndarray
    uv_faces: np.ndarray
    face_atlas: np.ndarray
    size: tuple[int, int]
    n_atlases: int
    n_charts: int


@dataclass(frozen=True)
class Method:
    """One unwrapping method of :data:`METHODS`."""

    name: str
    #: "xatlas", "libigl" or "pymeshlab"
    family: str
    summary: str
    #: method-specific options and their defaults (pack options come on top)
    options: dict[str, Any]
    #: allowed values of string options
    choices: dict[str, tuple[str, ...]] = field(default_factory=dict)
    run: Callable | None = field(default=None, repr=False)


# ---------------------------------------------------------------------------
# options


def method_options(method) -> dict[str, Any]:
    """Every option of a method with its default (method options, then pack options).

    Parameters
    ----------
    method : str

    Returns
    -------
    options : dict

    Raises
    ------
    InvalidOptionError
        Unknown method.

    Examples
    --------
    >>> opts = method_options("slim")
    >>> opts["energy"], opts["iterations"], opts["charts"], opts["padding"]
    ('symmetric_dirichlet', 100, 'xatlas', 0)
    """
    m = _method(method)
    return {**m.options, **PACK_OPTIONS}


def _method(name) -> Method:
    if isinstance(name, Method):
        return name
    try:
        return METHODS[name]
    except (KeyError, TypeError):
        raise InvalidOptionError(
            f"method: expected one of {', '.join(METHODS)}, got {name!r}"
        ) from None


#: smallest allowed value of integer options (0 otherwise)
_MINIMUM = {"k": 1, "regionnum": 1, "textdim": 1, "convergencespeed": 1}


def _coerce(method, key, value, default, choices):
    where = f"{method}: option {key}"
    if isinstance(default, bool):
        if isinstance(value, str) and value.lower() in ("1", "true", "yes", "on"):
            return True
        if isinstance(value, str) and value.lower() in ("0", "false", "no", "off"):
            return False
        if isinstance(value, bool | np.bool_) or value in (0, 1):
            return bool(value)
        raise InvalidOptionError(f"{where}: expected true or false, got {value!r}")
    if isinstance(default, int):
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if not (math.isfinite(number) and number == int(number)) or isinstance(value, bool):
            raise InvalidOptionError(f"{where}: expected an integer, got {value!r}")
        low = _MINIMUM.get(key, 0)
        if int(number) < low:
            raise InvalidOptionError(f"{where}: expected an integer >= {low}, got {value!r}")
        return int(number)
    if isinstance(default, float):
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if not math.isfinite(number) or isinstance(value, bool):
            raise InvalidOptionError(f"{where}: expected a finite number, got {value!r}")
        return number
    value = str(value)
    if key in choices and value not in choices[key]:
        raise InvalidOptionError(f"{where}: expected one of {', '.join(choices[key])}, got {value!r}")
    return value


def resolve_options(method, options=None) -> dict[str, Any]:
    """Validate options against a method's and fill in the defaults.

    Values may be strings (as from a command line): they are converted to the
    default's type.

    Parameters
    ----------
    method : str
    options : dict, optional

    Returns
    -------
    options : dict
        Every option of the method.

    Raises
    ------
    InvalidOptionError
        Unknown method or option, or a value of the wrong type.

    Examples
    --------
    >>> resolve_options("xatlas", {"padding": "2"})["padding"]
    2
    >>> resolve_options("xatlas", {"energy": "arap"})
    Traceback (most recent call last):
    ...
    sampeff.errors.InvalidOptionError: xatlas: unknown option 'energy'; options: max_chart_area, max_boundary_length, normal_deviation_weight, roundness_weight, straightness_weight, normal_seam_weight, texture_seam_weight, max_cost, max_iterations, use_input_mesh_uvs, fix_winding, resolution, padding, texels_per_unit, bilinear, block_align, brute_force, rotate_charts, rotate_charts_to_axis, max_chart_size
    """
    m = _method(method)
    defaults = method_options(m.name)
    out = dict(defaults)
    for key, value in (options or {}).items():
        if key not in defaults:
            raise InvalidOptionError(
                f"{m.name}: unknown option {key!r}; options: {', '.join(defaults)}"
            )
        out[key] = _coerce(m.name, key, value, defaults[key], m.choices)
    return out


# ---------------------------------------------------------------------------
# geometry helpers


def _geometry(mesh):
    if isinstance(mesh, UVMesh):
        return mesh.vertices, mesh.faces, mesh
    try:
        vertices, faces = mesh
    except (TypeError, ValueError):
        raise InvalidMeshError(
            f"mesh: expected a UVMesh or a (vertices, faces) pair, got {type(mesh).__name__}"
        ) from None
    vertices = check_points("vertices", vertices, 3)
    faces = check_index_array("faces", faces, len(vertices), "vertices")
    return vertices, faces, None


def _face_areas(vertices, faces):
    e1 = vertices[faces[:, 1]] - vertices[faces[:, 0]]
    e2 = vertices[faces[:, 2]] - vertices[faces[:, 0]]
    return 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)


def _uv_areas(uv, uv_faces):
    e1 = uv[uv_faces[:, 1]] - uv[uv_faces[:, 0]]
    e2 = uv[uv_faces[:, 2]] - uv[uv_faces[:, 0]]
    return 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


def _world_scale(vertices, faces):
    """Uniform factor that brings the mean face area to 1.

    xatlas's epsilons are absolute (zero-area faces below 1.2e-7, colocal
    vertices within 1.2e-7): a mesh in small units would lose faces.
    """
    total = float(_face_areas(vertices, faces).sum())
    if not total > 0:
        return 1.0
    return math.sqrt(len(faces) / total)


def _chart_options(opts, scale):
    import xatlas

    co = xatlas.ChartOptions()
    for key in CHART_OPTIONS:
        value = opts[key]
        if key == "max_chart_area":
            value *= scale**2
        elif key == "max_boundary_length":
            value *= scale
        setattr(co, key, value)
    return co


def _pack_options(opts, scale):
    import xatlas

    po = xatlas.PackOptions()
    for key in PACK_OPTIONS:
        value = opts[key]
        if key == "texels_per_unit":
            value /= scale
        setattr(po, _PACK_ATTR.get(key, key), value)
    return po


def _atlas_result(atlas, expected_index, xref_to_corner=None):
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


def _textures(packed):
    w, h = packed.size
    if packed.n_atlases <= 1:
        return (Texture("atlas", size=(w, h)),)
    return tuple(Texture(f"atlas_{i}", size=(w, h)) for i in range(packed.n_atlases))


# ---------------------------------------------------------------------------
# packing


def _pack_layout(vertices, faces, layout, opts) -> _Packed:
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
    a3 = np.bincount(labels, weights=_face_areas(vertices, faces), minlength=n_charts)
    auv = np.bincount(labels, weights=np.abs(_uv_areas(new_uv, new_faces)), minlength=n_charts)
    g = _world_scale(vertices, faces)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where((auv > 0) & (a3 > 0), np.sqrt(a3 / auv), 0.0) * g
    centre = np.zeros((n_charts, 2))
    count = np.bincount(chart_of_uv, minlength=n_charts)
    for d in range(2):
        centre[:, d] = np.bincount(chart_of_uv, weights=new_uv[:, d], minlength=n_charts)
    centre /= np.maximum(count, 1)[:, None]
    new_uv = (new_uv - centre[chart_of_uv]) * s[chart_of_uv, None]
    pack_opts = dict(opts)
    area = float(np.abs(_uv_areas(new_uv, new_faces)).sum())
    if opts["texels_per_unit"] == 0 and area > 0:
        # xatlas halves the area of UV-mesh charts (triangleArea() already has the 1/2 and
        # addUvMeshCharts multiplies by 0.5 again), so its own estimate would give UV
        # layouts sqrt(2) more texels per unit than xatlas's charts: estimate it here, as
        # xatlas does for a mesh (resolution or 1024 at 75% utilization), single atlas
        pack_opts["texels_per_unit"] = (opts["resolution"] or 1024) * math.sqrt(0.75 / area) * g
        pack_opts["resolution"] = 0
    atlas = xatlas.Atlas()
    atlas.add_uv_mesh(
        np.ascontiguousarray(new_uv, dtype=np.float32),
        np.ascontiguousarray(new_faces, dtype=np.uint32),
        np.ascontiguousarray(labels[:, None], dtype=np.uint32),
    )
    atlas.generate(xatlas.ChartOptions(), _pack_options(pack_opts, g))
    out_uv, out_faces, face_atlas = _atlas_result(atlas, new_faces)
    return _Packed(
        out_uv, out_faces, face_atlas, (int(atlas.width), int(atlas.height)),
        max(int(atlas.atlas_count), 1), int(atlas.chart_count),
    )  # fmt: skip


def pack(mesh, **options) -> UVMesh:
    """Repack an existing UV layout with xatlas's packer, each chart at its 3D area.

    Charts are the UV charts of :func:`sampeff.charts.uv_charts`; their shape
    is kept, their scale is set to their 3D area, and they are packed with
    the same pack options every unwrapping method uses.

    Parameters
    ----------
    mesh : UVMesh
    **options
        Pack options (:data:`PACK_OPTIONS`).

    Returns
    -------
    UVMesh
        Same geometry, the packed UVs, ``Texture(size=(W, H))`` of the atlas.

    Examples
    --------
    Two unit squares stacked on the same UV square come out side by side:

    >>> from sampeff.mesh import make_uvmesh
    >>> v = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]]
    >>> f = [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]]
    >>> t = [[0, 0], [1, 0], [1, 1], [0, 1]]
    >>> m = pack(make_uvmesh(v, f, t, [[0, 1, 2], [0, 2, 3], [0, 1, 2], [0, 2, 3]]), padding=1)
    >>> from sampeff.charts import uv_coverage
    >>> uv_coverage(m.uv[m.uv_faces], 64).overlap
    0.0
    """
    if not isinstance(mesh, UVMesh):
        raise InvalidMeshError(f"pack: expected a UVMesh, got {type(mesh).__name__}")
    unknown = set(options) - set(PACK_OPTIONS)
    if unknown:
        raise InvalidOptionError(
            f"pack: unknown option {sorted(unknown)[0]!r}; options: {', '.join(PACK_OPTIONS)}"
        )
    opts = {k: _coerce("pack", k, options.get(k, d), d, {}) for k, d in PACK_OPTIONS.items()}
    from .charts import uv_charts

    ch = uv_charts(mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, face_group=mesh.face_texture)
    packed = _pack_layout(mesh.vertices, mesh.faces, _Layout(mesh.uv, mesh.uv_faces, ch.labels, ()), opts)
    return _result_mesh(mesh.vertices, mesh.faces, mesh, packed, ("repacked by xatlas",))


def _result_mesh(vertices, faces, base, packed, notes):
    w, h = packed.size
    summary = (
        f"{packed.n_charts} charts packed by xatlas into {packed.n_atlases} atlas(es) of {w}x{h}"
    )
    return make_uvmesh(
        vertices, faces, packed.uv, packed.uv_faces,
        face_texture=packed.face_atlas, textures=_textures(packed),
        source=base.source if base is not None else "<arrays>",
        notes=(*notes, summary),
    )  # fmt: skip


# ---------------------------------------------------------------------------
# xatlas


def _xatlas_atlas(vertices, faces, base, opts):
    """Run xatlas on the mesh; return the atlas and the corner map of its input."""
    import xatlas

    g = _world_scale(vertices, faces)
    pos = (vertices - vertices.mean(axis=0)) * g
    atlas = xatlas.Atlas()
    xref_to_vertex = None
    if opts["use_input_mesh_uvs"]:
        if base is None:
            raise InvalidOptionError("xatlas: use_input_mesh_uvs needs a mesh with UVs (a UVMesh)")
        # xatlas takes one UV per vertex: split vertices at UV seams
        corner = faces.astype(np.int64) * np.int64(len(base.uv)) + base.uv_faces
        keys, inv = np.unique(corner.ravel(), return_inverse=True)
        split_faces = inv.reshape(-1, 3)
        xref_to_vertex = (keys // len(base.uv)).astype(np.int64)
        split_uv = base.uv[keys % len(base.uv)]
        atlas.add_mesh(
            np.ascontiguousarray(pos[xref_to_vertex], dtype=np.float32),
            np.ascontiguousarray(split_faces, dtype=np.uint32),
            uvs=np.ascontiguousarray(split_uv, dtype=np.float32),
        )
    else:
        atlas.add_mesh(
            np.ascontiguousarray(pos, dtype=np.float32),
            np.ascontiguousarray(faces, dtype=np.uint32),
        )
    atlas.generate(_chart_options(opts, g), _pack_options(opts, g))
    return atlas, xref_to_vertex


def _run_xatlas(vertices, faces, base, opts, tick):
    tick(0, 2)
    atlas, xref = _xatlas_atlas(vertices, faces, base, opts)
    tick(1, 2)
    uv, uv_faces, face_atlas = _atlas_result(atlas, faces, xref)
    packed = _Packed(
        uv, uv_faces, face_atlas, (int(atlas.width), int(atlas.height)),
        max(int(atlas.atlas_count), 1), int(atlas.chart_count),
    )  # fmt: skip
    tick(2, 2)
    return packed, ("unwrapped by xatlas",), 0


# ---------------------------------------------------------------------------
# per-chart methods


def _segment(vertices, faces, base, opts):
    """Chart label of every face (-1: left out) and a sentence on where they came from."""
    how = opts["charts"]
    if how == "xatlas":
        atlas, _ = _xatlas_atlas(vertices, faces, base, opts)
        labels = np.full(len(faces), -1, dtype=np.int64)
        for i in range(atlas.get_mesh_chart_count(0)):
            labels[np.asarray(atlas.get_mesh_chart(0, i).faces, dtype=np.int64)] = i
        return labels, f"{int(labels.max()) + 1} xatlas charts"
    if how == "cut_to_disk":
        from .segmentation import face_components

        labels, n = face_components(faces)
        return labels, f"{n} connected component(s) cut to disks"
    if how == "input":
        if base is None:
            raise InvalidOptionError("charts='input' needs a mesh with UVs (a UVMesh)")
        from .charts import uv_charts

        ch = uv_charts(vertices, faces, base.uv, base.uv_faces, face_group=base.face_texture)
        return ch.labels, f"{ch.n_charts} input UV charts"
    raise InvalidOptionError(f"charts: expected one of {', '.join(_SEGMENTATIONS)}, got {how!r}")


def _per_triangle(vertices, face_ids, faces):
    """Each face flattened isometrically on its own: the last-resort layout."""
    p = vertices[faces[face_ids]]
    e1 = p[:, 1] - p[:, 0]
    e2 = p[:, 2] - p[:, 0]
    l1 = np.linalg.norm(e1, axis=1)
    x = np.divide(e1, l1[:, None], out=np.zeros_like(e1), where=l1[:, None] > 0)
    a = (e2 * x).sum(axis=1)
    b = np.linalg.norm(e2 - a[:, None] * x, axis=1)
    uv = np.zeros((len(face_ids), 3, 2))
    uv[:, 1, 0] = l1
    uv[:, 2, 0] = a
    uv[:, 2, 1] = b
    return uv.reshape(-1, 2), np.arange(3 * len(face_ids)).reshape(-1, 3)


_FLATTEN_ERRORS = (MethodFailedError, RuntimeError, ValueError, ArithmeticError, MemoryError)


def _flatten_disk(flatten, local_v, local_f):
    from scipy.sparse.linalg import MatrixRankWarning

    with warnings.catch_warnings():
        warnings.simplefilter("error", MatrixRankWarning)
        warnings.simplefilter("error", RuntimeWarning)
        uv = np.asarray(flatten(local_v, local_f), dtype=np.float64)
    if uv.shape != (len(local_v), 2) or not np.isfinite(uv).all():
        raise MethodFailedError("non-finite UVs")
    area = _uv_areas(uv, local_f)
    if not np.abs(area).sum() > 0:
        raise MethodFailedError("all UV triangles collapsed")
    return uv


def _run_per_chart(flatten, label):
    def run(vertices, faces, base, opts, tick):
        from .flattening import tutte_uv
        from .segmentation import disk_charts

        labels, seg_note = _segment(vertices, faces, base, opts)
        dc = disk_charts(vertices, faces, labels)
        total = len(dc.disks) + 1
        uv_parts, n_uv = [], 0
        uv_faces = np.full((len(faces), 3), -1, dtype=np.int64)
        chart = np.full(len(faces), -1, dtype=np.int64)
        fallback = []  # (n_faces, reason, how)
        next_label = len(dc.disks)
        for i, disk in enumerate(dc.disks):
            local_v = vertices[disk.vertex_ids]
            try:
                uv = _flatten_disk(flatten, local_v, disk.local_faces)
            except _FLATTEN_ERRORS as err:
                try:
                    uv = _flatten_disk(tutte_uv, local_v, disk.local_faces)
                    fallback.append((len(disk.faces), str(err), "Tutte"))
                except _FLATTEN_ERRORS as err2:
                    uv = None
                    fallback.append((len(disk.faces), f"{err}; Tutte: {err2}", "per-triangle"))
            if uv is None:
                tri_uv, tri_f = _per_triangle(vertices, disk.faces, faces)
                uv_parts.append(tri_uv)
                uv_faces[disk.faces] = tri_f + n_uv
                chart[disk.faces] = next_label + np.arange(len(disk.faces))  # a chart per face
                next_label += len(disk.faces)
                n_uv += len(tri_uv)
            else:
                uv_parts.append(uv)
                uv_faces[disk.faces] = disk.local_faces + n_uv
                chart[disk.faces] = i
                n_uv += len(uv)
            tick(i + 1, total)
        rest = [(f, reason) for f, reason in dc.failed]
        left_out = np.flatnonzero(labels < 0)
        if len(left_out):
            rest.append((left_out, "not in any chart of the segmentation"))
        for face_ids, reason in rest:
            tri_uv, tri_f = _per_triangle(vertices, face_ids, faces)
            uv_parts.append(tri_uv)
            uv_faces[face_ids] = tri_f + n_uv
            chart[face_ids] = next_label + np.arange(len(face_ids))
            next_label += len(face_ids)
            n_uv += len(tri_uv)
            fallback.append((len(face_ids), reason, "per-triangle"))
        notes = [
            f"{label} per chart on {seg_note}: {len(dc.disks)} disks "
            f"({dc.n_path_cuts} closed genus-0 pieces cut along a path, "
            f"{dc.n_disk_cuts} cut by cut_to_disk)"
        ]
        if fallback:
            n_f = sum(x[0] for x in fallback)
            first = fallback[0]
            notes.append(
                f"{len(fallback)} chart(s), {n_f} faces, fell back to "
                f"{'/'.join(sorted({x[2] for x in fallback}))}; first reason: {first[1]}"
            )
        layout = _Layout(np.concatenate(uv_parts), uv_faces, chart, tuple(notes))
        return layout, layout.notes, len(fallback)

    return run


# ---------------------------------------------------------------------------
# whole-mesh MeshLab methods


def match_faces(vertices, faces, other_vertices, other_faces, *, rtol=1e-6):
    """Which face of another mesh is each face, and which of its corners is each corner.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (n_faces, 3) int array
    other_vertices : (m_vertices, 3) float array
    other_faces : (n_faces, 3) int array
        The same triangles in any order, corners rotated or reversed,
        vertices duplicated or renumbered.
    rtol : float
        Positions match within ``rtol`` times the bounding-box diagonal, plus
        float32 rounding of the largest coordinate (GLB stores float32).

    Returns
    -------
    corner : (n_faces, 3) int64 array
        ``corner[i, k]`` is the flat index ``3 * j + c`` of the other mesh's
        corner that is corner ``k`` of face ``i``.

    Raises
    ------
    MethodFailedError
        The triangles differ (count, a vertex without a match, a missing face);
        the message says how.

    Examples
    --------
    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    >>> match_faces(v, [[0, 1, 2], [1, 3, 2]], v[[3, 2, 1, 0]], [[2, 1, 0], [3, 2, 1]])
    array([[3, 4, 5],
           [0, 2, 1]])
    """
    from scipy.spatial import cKDTree

    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    other_vertices = np.asarray(other_vertices, dtype=np.float64)
    other_faces = np.asarray(other_faces, dtype=np.int64)
    if other_faces.shape != faces.shape:
        raise MethodFailedError(f"{len(other_faces)} triangles instead of {len(faces)}")
    from .charts import weld_by_value

    vid, n_v = weld_by_value(vertices)
    pos = np.zeros((n_v, 3))
    pos[vid] = vertices
    diag = float(np.linalg.norm(np.ptp(vertices, axis=0))) if len(vertices) else 0.0
    big = float(np.abs(vertices).max()) if len(vertices) else 0.0
    tol = rtol * diag + 1.2e-7 * big + 1e-300
    dist, near = cKDTree(pos).query(other_vertices, distance_upper_bound=tol)
    if np.isinf(dist).any():
        bad = int(np.flatnonzero(np.isinf(dist))[0])
        raise MethodFailedError(
            f"vertex {bad} at {other_vertices[bad].tolist()} is at no vertex of the reference "
            f"(within {tol:.3g}; {int(np.isinf(dist).sum())} such)"
        )
    a = np.sort(vid[faces], axis=1)
    mapped = near[other_faces]
    b = np.sort(mapped, axis=1)
    ia = np.lexsort(a.T[::-1])
    ib = np.lexsort(b.T[::-1])
    if not np.array_equal(a[ia], b[ib]):
        n_bad = int((a[ia] != b[ib]).any(axis=1).sum())
        raise MethodFailedError(f"other triangles ({n_bad} of {len(faces)} differ)")
    j = np.empty(len(faces), dtype=np.int64)
    j[ia] = ib
    eq = vid[faces][:, :, None] == mapped[j][:, None, :]  # (n, k, c)
    if not eq.any(axis=2).all():
        raise MethodFailedError("degenerate triangles that the reference does not have")
    return 3 * j[:, None] + eq.argmax(axis=2)


def _same_surface(vertices, faces, new_vertices, new_faces, *, rtol=1e-6):
    """Why a refined mesh is not the same surface (None when it is)."""
    import igl

    a0 = float(_face_areas(vertices, faces).sum())
    a1 = float(_face_areas(new_vertices, new_faces).sum())
    if not abs(a1 - a0) <= rtol * max(a0, 1e-300) * 10:
        return f"surface area {a1:.9g} instead of {a0:.9g}"
    d2, _, _ = igl.point_mesh_squared_distance(
        np.ascontiguousarray(new_vertices), np.ascontiguousarray(vertices), faces
    )
    diag = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    far = float(np.sqrt(np.max(d2))) if len(d2) else 0.0
    if far > rtol * diag:
        return f"a vertex lies {far:.3g} off the surface"
    return None


def _meshlab_whole(steps, label, *, refines=False):
    """A MeshLab method on the whole mesh: run the filters, read the wedge UVs, repack.

    ``steps`` are ``(filter name, {filter parameter: sampeff option})``.  With
    ``refines`` the result may split triangles (same surface, more faces):
    the layout then comes with the refined geometry.
    """

    def run(vertices, faces, base, opts, tick):
        import pymeshlab

        from .charts import uv_charts

        tick(0, 2)
        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=vertices, face_matrix=faces.astype(np.int32)))
        for filter_name, params in steps:
            try:
                getattr(ms, filter_name)(**{k: opts[v] for k, v in params.items()})
            except pymeshlab.PyMeshLabException as err:
                raise MethodFailedError(f"{filter_name}: {' '.join(str(err).split())}") from None
        # filters that make a new layer leave it last
        ids = [i for i in range(ms.mesh_number() + 64) if ms.mesh_id_exists(i)]
        m = ms.mesh(ids[-1])
        if not m.has_wedge_tex_coord():
            raise MethodFailedError(f"{steps[-1][0]}: the result has no per-wedge UVs")
        uv = np.asarray(m.wedge_tex_coord_matrix(), dtype=np.float64)
        if not np.isfinite(uv).all():
            raise MethodFailedError(f"{steps[-1][0]}: non-finite UVs")
        new_v = np.asarray(m.vertex_matrix(), dtype=np.float64)
        new_f = np.asarray(m.face_matrix(), dtype=np.int64)
        geometry = None
        try:
            corner = match_faces(vertices, faces, new_v, new_f)
        except MethodFailedError as err:
            if not refines:
                raise
            why = _same_surface(vertices, faces, new_v, new_f)
            if why is not None:
                raise MethodFailedError(f"{steps[-1][0]}: {err}; not a refinement: {why}") from None
            corner = np.arange(3 * len(new_f)).reshape(-1, 3)
            geometry = (new_v, new_f)
        gv, gf = geometry if geometry is not None else (vertices, faces)
        ch = uv_charts(gv, gf, uv, corner)
        tick(1, 2)
        notes = [f"{label} on the whole mesh: {ch.n_charts} charts (its own packing discarded)"]
        if geometry is not None:
            notes.append(
                f"{label} split triangles along its charts' borders: {len(gf)} triangles instead "
                f"of {len(faces)}, same surface (area and positions checked)"
            )
        return _Layout(uv, corner, ch.labels, tuple(notes), geometry), tuple(notes), 0

    return run


# ---------------------------------------------------------------------------
# the registry and the entry point


def _flatteners():
    from . import flattening as fl

    def meshlab(filter_name):
        return lambda v, f, **kw: fl.meshlab_uv(v, f, filter_name, **kw)

    return {
        "lscm": fl.lscm_uv,
        "harmonic": fl.harmonic_uv,
        "arap": fl.arap_uv,
        "slim": fl.slim_uv,
        "meshlab-lscm": meshlab("compute_texcoord_parametrization_least_squares_conformal_maps"),
        "meshlab-harmonic": meshlab("compute_texcoord_parametrization_harmonic"),
    }


def _per_chart_method(name, family, summary, options=None, choices=None):
    options = dict(options or {})
    return Method(
        name, family, summary, {**options, **_SEGMENT_OPTIONS, **CHART_OPTIONS},
        {"charts": _SEGMENTATIONS, **(choices or {})}, run=None,
    )  # fmt: skip


#: every unwrapping method, by name
METHODS: dict[str, Method] = {
    "xatlas": Method(
        "xatlas", "xatlas", "xatlas: its segmentation, parameterization and packing",
        dict(CHART_OPTIONS), run=_run_xatlas,
    ),  # fmt: skip
    "lscm": _per_chart_method("lscm", "libigl", "libigl least-squares conformal map per chart"),
    "harmonic": _per_chart_method(
        "harmonic", "libigl", "libigl harmonic map per chart, boundary on a circle", {"k": 1}
    ),
    "arap": _per_chart_method(
        "arap", "libigl", "libigl as-rigid-as-possible per chart, free boundary",
        {"iterations": 100, "energy": "elements", "with_dynamics": False, "init": "harmonic"},
        {"energy": ("elements", "spokes", "spokes_and_rims"), "init": ("harmonic", "tutte", "lscm")},
    ),  # fmt: skip
    "slim": _per_chart_method(
        "slim", "libigl", "libigl SLIM per chart (symmetric Dirichlet by default), free boundary",
        {"energy": "symmetric_dirichlet", "iterations": 100, "tolerance": 1e-4, "init": "tutte"},
        {"energy": ("symmetric_dirichlet", "exp_symmetric_dirichlet", "arap", "log_arap",
                    "conformal", "exp_conformal"), "init": ("tutte", "harmonic", "lscm")},
    ),  # fmt: skip
    "meshlab-lscm": _per_chart_method(
        "meshlab-lscm", "pymeshlab", "MeshLab's LSCM filter (libigl inside) per chart"
    ),
    "meshlab-harmonic": _per_chart_method(
        "meshlab-harmonic", "pymeshlab", "MeshLab's harmonic filter (libigl inside) per chart"
    ),
    "meshlab-voronoi": Method(
        "meshlab-voronoi", "pymeshlab", "MeshLab's Voronoi atlas, repacked",
        {"regionnum": 10, "overlapflag": False},
        run=_meshlab_whole(
            [("generate_voronoi_atlas_parametrization",
              {"regionnum": "regionnum", "overlapflag": "overlapflag"})],
            "MeshLab Voronoi atlas", refines=True,
        ),
    ),  # fmt: skip
    "meshlab-trivial": Method(
        "meshlab-trivial", "pymeshlab", "MeshLab's trivial per-triangle parameterization, repacked",
        {"sidedim": 0, "textdim": 1024, "border": 2, "layout": "Space-optimizing"},
        {"layout": ("Basic", "Space-optimizing")},
        run=_meshlab_whole(
            [("compute_texcoord_parametrization_triangle_trivial_per_wedge",
              {"sidedim": "sidedim", "textdim": "textdim", "border": "border",
               "method": "layout"})],
            "MeshLab trivial per-triangle",
        ),
    ),  # fmt: skip
    "meshlab-iso": Method(
        "meshlab-iso", "pymeshlab",
        "MeshLab's isoparametrization (watertight manifolds only), atlased and repacked",
        {"targetabstractminfacenum": 150, "targetabstractmaxfacenum": 200,
         "stopcriteria": "Area + Angle", "convergencespeed": 1, "doublestep": True,
         "bordersize": 0.1},
        run=_meshlab_whole(
            [("compute_iso_parametrization",
              {k: k for k in ("targetabstractminfacenum", "targetabstractmaxfacenum",
                              "stopcriteria", "convergencespeed", "doublestep")}),
             ("generate_iso_parametrization_atlased_mesh", {"bordersize": "bordersize"})],
            "MeshLab isoparametrization", refines=True,
        ),
    ),  # fmt: skip
}

#: the methods ``sampeff compare`` runs by default: all but ``meshlab-iso``, which is not
#: deterministic (its triangle count and success vary from run to run on the same input)
DEFAULT_METHODS = tuple(m for m in METHODS if m != "meshlab-iso")

_FLATTEN_OPTIONS = {
    "harmonic": ("k",),
    "arap": ("iterations", "energy", "with_dynamics", "init"),
    "slim": ("energy", "iterations", "tolerance", "init"),
}


class UnwrapInfo(NamedTuple):
    """What :func:`unwrap_with_info` did, beyond the mesh it returns."""

    method: str
    #: every option, defaults filled in
    options: dict
    n_charts: int
    atlas_size: tuple[int, int]
    n_atlases: int
    #: charts a per-chart method could not flatten (Tutte or per-triangle instead)
    n_fallback_charts: int


def unwrap(mesh, method="xatlas", *, progress=None, **options) -> UVMesh:
    """A new UV layout of a mesh: same geometry, new texture coordinates, packed.

    Parameters
    ----------
    mesh : UVMesh or (vertices, faces)
        Existing UVs are ignored unless an option uses them
        (``charts="input"``, xatlas's ``use_input_mesh_uvs``).
    method : str
        One of :data:`METHODS` (see the module docstring).
    progress : callable(done, total), optional
        Called as the work advances (per chart for per-chart methods).
    **options
        The method's options (:func:`method_options`); strings are accepted
        and converted.  Pack options (:data:`PACK_OPTIONS`) apply to every
        method.

    Returns
    -------
    UVMesh
        The input's vertices and faces (same order), the new ``uv`` and
        ``uv_faces`` normalized by the atlas size, one ``Texture`` per atlas
        with ``size=(W, H)`` (score it in texel space), and ``notes`` on what
        was done (segmentation, cuts, fallbacks, packing).

    Raises
    ------
    InvalidOptionError
        Unknown method, option or option value.
    InvalidMeshError
        Not a mesh, or no faces.
    MethodFailedError
        The method failed on this mesh (the reason is in the message).

    Examples
    --------
    A flat strip of 8 triangles; SLIM keeps it isometric, so the layout needs
    about as many texels as the packing leaves room for:

    >>> v = np.c_[np.repeat(np.arange(5.0), 2), np.tile([0.0, 1.0], 5), np.zeros(10)]
    >>> f = [[2 * i, 2 * i + 2, 2 * i + 3] for i in range(4)] + [[2 * i, 2 * i + 3, 2 * i + 1] for i in range(4)]
    >>> m = unwrap((v, f), "slim")
    >>> m.n_faces, bool(np.isfinite(m.uv).all()), bool((m.uv >= 0).all() and (m.uv <= 1).all())
    (8, True, True)
    >>> from sampeff import score
    >>> s = score(m).scores
    >>> bool(abs(s.efficiency_inf / s.utilization - 1) < 0.01)
    True
    """
    return unwrap_with_info(mesh, method, progress=progress, **options)[0]


def unwrap_with_info(mesh, method="xatlas", *, progress=None, **options):
    """:func:`unwrap`, and an :class:`UnwrapInfo` on charts, atlas and fallbacks.

    Returns
    -------
    mesh : UVMesh
    info : UnwrapInfo
    """
    vertices, faces, base = _geometry(mesh)
    if len(faces) == 0:
        raise InvalidMeshError(f"{base.source if base else '<arrays>'}: no faces to unwrap")
    m = _method(method)
    opts = resolve_options(m, options)
    if m.name == "arap":
        from .flattening import ARAP_ENERGIES

        if ARAP_ENERGIES[opts["energy"]] is None:
            raise MethodFailedError(
                f"arap: energy {opts['energy']!r} crashes libigl 2.6 (segfault in "
                "arap_precomputation with 3D vertices and dim=2); use energy='elements'"
            )
    tick = progress or (lambda done, total: None)
    runner = m.run
    if runner is None:
        flatten = _flatteners()[m.name]
        keys = _FLATTEN_OPTIONS.get(m.name, ())
        if keys:
            flatten = _bind(flatten, {k: opts[k] for k in keys})
        runner = _run_per_chart(flatten, m.name)
    result, notes, n_fallback = runner(vertices, faces, base, opts, tick)
    if isinstance(result, _Layout) and result.geometry is not None:
        vertices, faces = result.geometry
    packed = result if isinstance(result, _Packed) else _pack_layout(vertices, faces, result, opts)
    out = _result_mesh(vertices, faces, base, packed, notes)
    info = UnwrapInfo(m.name, opts, packed.n_charts, packed.size, packed.n_atlases, n_fallback)
    return out, info


def _bind(fn, kwargs):
    return lambda v, f: fn(v, f, **kwargs)
