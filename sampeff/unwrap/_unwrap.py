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
    xatlas's own segmentation, parameterization and packing, on the mesh as
    given (the layout plain ``xatlas.parametrize`` makes) unless xatlas's
    absolute epsilon would drop faces (``normalize="auto"``; ``"true"``,
    ``"false"``: :func:`sampeff.unwrap._xatlas.xatlas_input_scale`); its
    ``ChartOptions`` and ``PackOptions`` are options, numeric ones within
    :data:`OPTION_RANGES` (``resolution``, ``max_chart_size`` 0-16384,
    ``padding`` 0-32, ``max_iterations`` 1-100, weights and ``max_cost``
    0-1000, lengths and areas >= 0; ``texels_per_unit`` >= 0 and at most
    an atlas of 16384 texels a side on the mesh's surface area).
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
process down) are not caught here: :mod:`sampeff.unwrap._compare` runs methods in
worker processes.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from ..errors import InvalidMeshError, InvalidOptionError, MethodFailedError
from ..geometry import mesh_geometry as _geometry
from ..mesh import UVMesh
from ..pack import (
    MAX_ATLAS_RESOLUTION,
    OPTION_RANGES,
    PACK_OPTIONS,
    Layout,
    Packed,
    atlas_result,
    check_atlas_side,
    pack_layout,
    packed_mesh,
    uv_areas,
    welded,
)
from ._meshlab import whole_mesh_method
from ._xatlas import (
    CHART_OPTIONS,
    NORMALIZE_CHOICES,
    XATLAS_EPSILON,
    xatlas_atlas,
    xatlas_input_scale,
)

__all__ = [
    "CHART_OPTIONS",
    "DEFAULT_METHODS",
    "MAX_ATLAS_RESOLUTION",
    "METHODS",
    "OPTION_RANGES",
    "PACK_OPTIONS",
    "Method",
    "UnwrapInfo",
    "method_options",
    "pack",
    "resolve_options",
    "unwrap",
    "unwrap_with_info",
]


_SEGMENT_OPTIONS = {"charts": "xatlas"}
_SEGMENTATIONS = ("xatlas", "cut_to_disk", "input")
#: how xatlas gets the mesh (:func:`sampeff.unwrap._xatlas.xatlas_input_scale`): as given unless its
#: absolute epsilon would drop faces (auto), always scaled to a mean face area of 1, never
_SCALE_OPTIONS = {"normalize": "auto"}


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


#: allowed ``(low, high, what)`` of numeric options (integers: ``(0, None)`` otherwise;
#: floats: any finite value otherwise); xatlas's come from :data:`OPTION_RANGES`
_RANGES = {
    **{k: (1, None, "") for k in ("k", "regionnum", "textdim", "convergencespeed")},
    **OPTION_RANGES,
}


def _check_range(where, key, number, value, kind):
    """Raise when ``number`` is outside the option's range (:data:`_RANGES`)."""
    if key not in _RANGES and kind != "an integer":
        return
    low, high, what = _RANGES.get(key, (0, None, ""))
    if number >= low and (high is None or number <= high):
        return
    bounds = f">= {low:g}" if high is None else f"in [{low:g}, {high:g}]"
    why = f" ({what})" if what else ""
    raise InvalidOptionError(f"{where}: expected {kind} {bounds}{why}, got {value!r}")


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
        _check_range(where, key, int(number), value, "an integer")
        return int(number)
    if isinstance(default, float):
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if not math.isfinite(number) or isinstance(value, bool):
            raise InvalidOptionError(f"{where}: expected a finite number, got {value!r}")
        _check_range(where, key, number, value, "a number")
        return number
    value = str(value)
    if key in choices and value not in choices[key]:
        raise InvalidOptionError(
            f"{where}: expected one of {', '.join(choices[key])}, got {value!r}"
        )
    return value


def resolve_options(method, options=None, *, mesh=None) -> dict[str, Any]:
    """Validate options against a method's and fill in the defaults.

    Values may be strings (as from a command line): they are converted to the
    default's type.  Numeric xatlas options must lie in their range
    (:data:`OPTION_RANGES`: e.g. ``resolution`` and ``max_chart_size`` in
    [0, 16384], ``padding`` in [0, 32], ``max_iterations`` in [1, 100],
    weights and ``max_cost`` in [0, 1000], lengths and areas >= 0).

    Parameters
    ----------
    method : str
    options : dict, optional
    mesh : UVMesh or (vertices, faces), optional
        The mesh the options are for: also checks what depends on it, the
        atlas side ``texels_per_unit`` makes on its surface area
        (:func:`sampeff.pack.check_atlas_side`; :func:`unwrap` always does).

    Returns
    -------
    options : dict
        Every option of the method.

    Raises
    ------
    InvalidOptionError
        Unknown method or option, a value of the wrong type or out of its
        range, or (with ``mesh``) an atlas wider than
        :data:`MAX_ATLAS_RESOLUTION`.

    Examples
    --------
    >>> resolve_options("xatlas", {"padding": "2"})["padding"]
    2
    >>> resolve_options("xatlas", {"energy": "arap"})
    Traceback (most recent call last):
    ...
    sampeff.errors.InvalidOptionError: xatlas: unknown option 'energy'; options: max_chart_area, max_boundary_length, normal_deviation_weight, roundness_weight, straightness_weight, normal_seam_weight, texture_seam_weight, max_cost, max_iterations, use_input_mesh_uvs, fix_winding, normalize, resolution, padding, texels_per_unit, bilinear, block_align, brute_force, rotate_charts, rotate_charts_to_axis, max_chart_size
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
    if mesh is not None:
        vertices, faces, _ = _geometry(mesh)
        check_atlas_side(vertices, faces, out, m.name)
    return out


# ---------------------------------------------------------------------------
# packing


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

    Raises
    ------
    InvalidOptionError
        Unknown option, a value out of its range, or a ``texels_per_unit``
        that would make an atlas wider than :data:`MAX_ATLAS_RESOLUTION`.

    Examples
    --------
    Two unit squares stacked on the same UV square come out side by side:

    >>> from sampeff.mesh import make_uvmesh
    >>> v = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]]
    >>> f = [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]]
    >>> t = [[0, 0], [1, 0], [1, 1], [0, 1]]
    >>> m = pack(make_uvmesh(v, f, t, [[0, 1, 2], [0, 2, 3], [0, 1, 2], [0, 2, 3]]), padding=1)
    >>> from sampeff.domain import uv_coverage
    >>> uv_coverage(m.uv[m.uv_faces], 64).overlap
    0.0
    """
    if not isinstance(mesh, UVMesh):
        raise InvalidMeshError(f"pack: expected a UVMesh, got {type(mesh).__name__}")
    unknown = set(options) - set(PACK_OPTIONS)
    if unknown:
        raise InvalidOptionError(
            f"pack: unknown option {min(unknown)!r}; options: {', '.join(PACK_OPTIONS)}"
        )
    opts = {k: _coerce("pack", k, options.get(k, d), d, {}) for k, d in PACK_OPTIONS.items()}
    check_atlas_side(mesh.vertices, mesh.faces, opts, "pack")
    from ..charts import uv_charts

    ch = uv_charts(mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, face_group=mesh.face_texture)
    packed = pack_layout(
        mesh.vertices, mesh.faces, Layout(mesh.uv, mesh.uv_faces, ch.labels, ()), opts
    )
    return packed_mesh(mesh.vertices, mesh.faces, mesh, packed, ("repacked by xatlas",))


# ---------------------------------------------------------------------------
# xatlas


def _run_xatlas(vertices, faces, base, opts, tick):
    tick(0, 2)
    atlas, xref, scale_note = xatlas_atlas(vertices, faces, base, opts)
    tick(1, 2)
    uv, uv_faces, face_atlas = atlas_result(atlas, faces, xref)
    bad = ~np.isfinite(uv).all(axis=1)
    if bad.any():  # xatlas's absolute epsilons dropped the faces of a mesh in small units
        raise MethodFailedError(
            f"xatlas returned non-finite UVs for {int(bad.sum())} of {len(uv)} vertices: "
            f"faces below its absolute epsilon {XATLAS_EPSILON:.3g} get none "
            f"(normalize={opts.get('normalize', 'auto')}; normalize=true scales the mesh first)"
        )
    packed = Packed(
        uv, uv_faces, face_atlas, (int(atlas.width), int(atlas.height)),
        max(int(atlas.atlas_count), 1), int(atlas.chart_count),
    )  # fmt: skip
    tick(2, 2)
    return packed, ("unwrapped by xatlas", *([scale_note] if scale_note else [])), 0


# ---------------------------------------------------------------------------
# per-chart methods


def _segment(vertices, faces, base, opts):
    """Chart label of every face (-1: left out) and a sentence on where they came from."""
    how = opts["charts"]
    if how == "xatlas":
        atlas, _, scale_note = xatlas_atlas(vertices, faces, base, opts)
        labels = np.full(len(faces), -1, dtype=np.int64)
        for i in range(atlas.get_mesh_chart_count(0)):
            labels[np.asarray(atlas.get_mesh_chart(0, i).faces, dtype=np.int64)] = i
        return labels, f"{int(labels.max()) + 1} xatlas charts" + (
            f" ({scale_note})" if scale_note else ""
        )
    if how == "cut_to_disk":
        from ._segment import face_components

        labels, n = face_components(welded(vertices, faces)[1])
        return labels, f"{n} connected component(s) cut to disks"
    if how == "input":
        if base is None:
            raise InvalidOptionError("charts='input' needs a mesh with UVs (a UVMesh)")
        from ..charts import uv_charts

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
    area = uv_areas(uv, local_f)
    if not np.abs(area).sum() > 0:
        raise MethodFailedError("all UV triangles collapsed")
    return uv


def _run_per_chart(flatten, label):
    def run(vertices, faces, base, opts, tick):
        from ._flatten import tutte_uv
        from ._segment import disk_charts

        labels, seg_note = _segment(vertices, faces, base, opts)
        vertices, faces = welded(vertices, faces)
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
            (
                f"{label} per chart on {seg_note}: {len(dc.disks)} disks "
                f"({dc.n_path_cuts} closed genus-0 pieces cut along a path, "
                f"{dc.n_disk_cuts} cut by cut_to_disk)"
            )
        ]
        if fallback:
            n_f = sum(x[0] for x in fallback)
            first = fallback[0]
            notes.append(
                f"{len(fallback)} chart(s), {n_f} faces, fell back to "
                f"{'/'.join(sorted({x[2] for x in fallback}))}; first reason: {first[1]}"
            )
        layout = Layout(np.concatenate(uv_parts), uv_faces, chart, tuple(notes))
        return layout, layout.notes, len(fallback)

    return run


# ---------------------------------------------------------------------------
# the registry and the entry point


def _flatteners():
    from . import _flatten as fl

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
        name, family, summary, {**options, **_SEGMENT_OPTIONS, **CHART_OPTIONS, **_SCALE_OPTIONS},
        {"charts": _SEGMENTATIONS, "normalize": NORMALIZE_CHOICES, **(choices or {})}, run=None,
    )  # fmt: skip


#: every unwrapping method, by name
METHODS: dict[str, Method] = {
    "xatlas": Method(
        "xatlas",
        "xatlas",
        "xatlas: its segmentation, parameterization and packing",
        {**CHART_OPTIONS, **_SCALE_OPTIONS},
        {"normalize": NORMALIZE_CHOICES},
        run=_run_xatlas,
    ),
    "lscm": _per_chart_method("lscm", "libigl", "libigl least-squares conformal map per chart"),
    "harmonic": _per_chart_method(
        "harmonic", "libigl", "libigl harmonic map per chart, boundary on a circle", {"k": 1}
    ),
    "arap": _per_chart_method(
        "arap",
        "libigl",
        "libigl as-rigid-as-possible per chart, free boundary",
        {"iterations": 100, "energy": "elements", "with_dynamics": False, "init": "harmonic"},
        {
            "energy": ("elements", "spokes", "spokes_and_rims"),
            "init": ("harmonic", "tutte", "lscm"),
        },
    ),
    "slim": _per_chart_method(
        "slim",
        "libigl",
        "libigl SLIM per chart (symmetric Dirichlet by default), free boundary",
        {"energy": "symmetric_dirichlet", "iterations": 100, "tolerance": 1e-4, "init": "tutte"},
        {
            "energy": (
                "symmetric_dirichlet",
                "exp_symmetric_dirichlet",
                "arap",
                "log_arap",
                "conformal",
                "exp_conformal",
            ),
            "init": ("tutte", "harmonic", "lscm"),
        },
    ),
    "meshlab-lscm": _per_chart_method(
        "meshlab-lscm", "pymeshlab", "MeshLab's LSCM filter (libigl inside) per chart"
    ),
    "meshlab-harmonic": _per_chart_method(
        "meshlab-harmonic", "pymeshlab", "MeshLab's harmonic filter (libigl inside) per chart"
    ),
    "meshlab-voronoi": Method(
        "meshlab-voronoi",
        "pymeshlab",
        "MeshLab's Voronoi atlas, repacked",
        {"regionnum": 10, "overlapflag": False},
        run=whole_mesh_method(
            [
                (
                    "generate_voronoi_atlas_parametrization",
                    {"regionnum": "regionnum", "overlapflag": "overlapflag"},
                )
            ],
            "MeshLab Voronoi atlas",
            refines=True,
        ),
    ),
    "meshlab-trivial": Method(
        "meshlab-trivial",
        "pymeshlab",
        "MeshLab's trivial per-triangle parameterization, repacked",
        {"sidedim": 0, "textdim": 1024, "border": 2, "layout": "Space-optimizing"},
        {"layout": ("Basic", "Space-optimizing")},
        run=whole_mesh_method(
            [
                (
                    "compute_texcoord_parametrization_triangle_trivial_per_wedge",
                    {
                        "sidedim": "sidedim",
                        "textdim": "textdim",
                        "border": "border",
                        "method": "layout",
                    },
                )
            ],
            "MeshLab trivial per-triangle",
        ),
    ),
    "meshlab-iso": Method(
        "meshlab-iso",
        "pymeshlab",
        "MeshLab's isoparametrization (watertight manifolds only), atlased and repacked",
        {
            "targetabstractminfacenum": 150,
            "targetabstractmaxfacenum": 200,
            "stopcriteria": "Area + Angle",
            "convergencespeed": 1,
            "doublestep": True,
            "bordersize": 0.1,
        },
        run=whole_mesh_method(
            [
                (
                    "compute_iso_parametrization",
                    {
                        k: k
                        for k in (
                            "targetabstractminfacenum",
                            "targetabstractmaxfacenum",
                            "stopcriteria",
                            "convergencespeed",
                            "doublestep",
                        )
                    },
                ),
                ("generate_iso_parametrization_atlased_mesh", {"bordersize": "bordersize"}),
            ],
            "MeshLab isoparametrization",
            refines=True,
        ),
    ),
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
    #: factor the mesh was scaled by before xatlas segmented it (1: as given, what plain
    #: xatlas.parametrize gets), None when xatlas did not segment it
    xatlas_scale: float | None = None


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
        Unknown method, option or option value, a value out of its range
        (:func:`resolve_options`), or a ``texels_per_unit`` that would make
        an atlas wider than :data:`MAX_ATLAS_RESOLUTION` on this mesh.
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
    check_atlas_side(vertices, faces, opts, m.name)
    if m.name == "arap":
        from ._flatten import ARAP_ENERGIES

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
    scale = None  # what xatlas_atlas will decide, for the caller
    if "normalize" in opts and opts.get("charts", "xatlas") == "xatlas":
        scale = xatlas_input_scale(vertices, faces, opts["normalize"])[0]
    result, notes, n_fallback = runner(vertices, faces, base, opts, tick)
    if isinstance(result, Layout) and result.geometry is not None:
        vertices, faces = result.geometry
    packed = result if isinstance(result, Packed) else pack_layout(vertices, faces, result, opts)
    out = packed_mesh(vertices, faces, base, packed, notes)
    info = UnwrapInfo(m.name, opts, packed.n_charts, packed.size, packed.n_atlases, n_fallback,
                      scale)  # fmt: skip
    return out, info


def _bind(fn, kwargs):
    return lambda v, f: fn(v, f, **kwargs)
