"""The scoring pipeline other tools and the CLI call.

``load → face metrics → charts → texture domains → scores → Report``
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import time
from collections.abc import Callable

import numpy as np

from . import charts as _charts
from . import domain as _domain
from . import score as _score
from .errors import DegenerateMeshError, InvalidMeshError
from .mesh import UVMesh, check_scorable_range
from .domain import (
    DEFAULT_TEXTURE_SIZE,
    _face_domains,
    _resolve_domain,
    _texture_sizes,
)
from .report import Report, TextureReport
from .stretch import face_metrics_by_texture

__all__ = ["DEFAULT_TEXTURE_SIZE", "load", "load_and_score", "score", "score_mesh", "score_file"]


#: OBJ files from this size on (about 50k triangles) get scored by the compiled kernels,
#: so :func:`load_and_score` imports numba first and the OBJ parser uses its kernels too
_OBJ_COMPILED = 3 << 20




def load(path, *, uv_set=0, root=None) -> UVMesh:
    """Load a UV-mapped mesh (OBJ, glTF/GLB, PLY) as a :class:`UVMesh`.

    Files the mesh file references are read only inside ``root`` (default: the
    file's folder).  See :func:`sampeff.io.load_mesh`.

    Parameters
    ----------
    path : str or os.PathLike
        A mesh file (OBJ, glTF/GLB, PLY).
    uv_set : int
        glTF ``TEXCOORD_n`` set to read.
    root : str or os.PathLike, optional
        Asset root (default: the file's folder).

    Returns
    -------
    UVMesh
    """
    from .io import load_mesh

    return load_mesh(path, uv_set=uv_set, root=root)


def score(mesh_or_path, **options) -> Report:
    """Score a mesh or a file: the sampling requirements of its UV layout.

    Parameters
    ----------
    mesh_or_path : UVMesh, str or os.PathLike
    **options
        ``uv_set`` and ``root`` (files only: see :func:`load`) and the keyword
        options of :func:`score_mesh`.

    Returns
    -------
    Report

    Examples
    --------
    An isometric unit square, fully packed, on a 256² texture:

    >>> from sampeff.mesh import make_uvmesh
    >>> sq = make_uvmesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]],
    ...                  [[0, 0], [1, 0], [1, 1], [0, 1]])
    >>> r = score(sq, texture_size=(256, 256))
    >>> r.scores.efficiency_inf, r.scores.efficiency_2, r.scores.density_min
    (1.0, 1.0, 256.0)
    """
    if isinstance(mesh_or_path, UVMesh):
        options.pop("uv_set", None)
        options.pop("root", None)
        return score_mesh(mesh_or_path, **options)
    return score_file(mesh_or_path, **options)


def score_file(path, *, uv_set=0, root=None, progress=None, **options) -> Report:
    """Load ``path`` and score it; the report's timings include loading.

    Parameters
    ----------
    path : str or os.PathLike
        A mesh file (OBJ, glTF/GLB, PLY).
    uv_set : int
        glTF ``TEXCOORD_n`` set to score.
    root : str or os.PathLike, optional
        Asset root: referenced files are read only inside it (see :func:`load`).
    progress : callable, optional
        ``progress(done, total)`` after each stage.
    **options
        Options of :func:`score_mesh`.

    Returns
    -------
    Report
    """
    return load_and_score(path, uv_set=uv_set, root=root, progress=progress, **options)[1]


def load_and_score(path, *, uv_set=0, root=None, progress=None, **options):
    """Load ``path`` and score it: ``(mesh, report)``, for callers that need both."""
    t0 = time.perf_counter()
    path = os.fspath(path)
    if path.lower().endswith(".obj") and os.path.isfile(path) and os.path.getsize(path) >= _OBJ_COMPILED:
        import numba  # noqa: F401  - scoring will need it: the OBJ parser may as well use it
    mesh = load(path, uv_set=uv_set, root=root)
    t_load = time.perf_counter() - t0
    report = score_mesh(mesh, progress=progress, **options)
    report.timings["load"] = t_load
    report.options["uv_set"] = uv_set
    return mesh, report


def _checked_texture_size(texture_size):
    """``(W, H)`` as two positive ints (None stays None); integral floats are accepted."""
    if texture_size is None:
        return None
    try:
        w, h = (float(x) for x in texture_size)
    except (TypeError, ValueError):
        raise InvalidMeshError(
            f"texture_size: expected (W, H), two positive integers, got {texture_size!r}"
        ) from None
    if not all(math.isfinite(x) and x >= 1 and x == int(x) and x < 2**31 for x in (w, h)):
        raise InvalidMeshError(
            f"texture_size: expected (W, H), two positive integers below 2**31, got "
            f"{texture_size!r}"
        )
    return int(w), int(h)


def _checked_number(name, value):
    """A positive finite real option as a float (None stays None)."""
    if value is None:
        return None
    if isinstance(value, bool | str) or not isinstance(value, int | float | np.integer | np.floating):
        raise InvalidMeshError(f"{name}: expected a positive number, got {value!r}")
    value = float(value)
    if not (value > 0 and math.isfinite(value)):
        raise InvalidMeshError(f"{name}: expected a positive finite number, got {value!r}")
    return value


def _checked_mesh(mesh):
    """A UVMesh built directly (not by make_uvmesh or a loader) gets make_uvmesh's checks:
    the numpy kernels would wrap a -1 index, or fail on lists."""
    from .mesh import make_uvmesh

    arrays = (mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, mesh.face_texture)
    if all(isinstance(a, np.ndarray) for a in arrays) and _well_formed(mesh):
        return mesh
    return make_uvmesh(
        mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, mesh.face_texture, mesh.textures,
        source=mesh.source, n_polygons=mesh.n_polygons,
        n_faces_without_uv=mesh.n_faces_without_uv, notes=mesh.notes,
        references=mesh.references,
    )  # fmt: skip


def _well_formed(mesh):
    """The cheap part of make_uvmesh's checks (dtypes, shapes, index ranges): a few min/max
    reductions, ~20 ms at 4M faces; finite values are checked by check_scorable_range."""
    v, f, uv, ft, tex = mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, mesh.face_texture
    if not (v.ndim == 2 and v.shape[1] == 3 and uv.ndim == 2 and uv.shape[1] == 2
            and f.ndim == 2 and f.shape[1] == 3 and ft.shape == f.shape
            and tex.shape == (len(f),)):  # fmt: skip
        return False
    if not all(np.issubdtype(a.dtype, np.integer) for a in (f, ft, tex)):
        return False
    if not all(np.issubdtype(a.dtype, np.floating) for a in (v, uv)):
        return False
    if len(f) == 0:
        return True
    return bool(
        f.min() >= 0 and f.max() < len(v) and ft.min() >= 0 and ft.max() < len(uv)
        and tex.min() >= 0 and tex.max() < len(mesh.textures)
    )  # fmt: skip


def _only_textures(mesh, textures):
    """``mesh`` restricted to the faces of some textures (given by name or index)."""
    names = [t.name for t in mesh.textures]
    index_of = {}
    for i, name in enumerate(names):
        index_of.setdefault(name, i)
    keep = []
    for t in textures:
        if isinstance(t, str):
            if t not in index_of:
                more = f" and {len(names) - 20} more" if len(names) > 20 else ""
                have = ", ".join(names[:20]) + more
                raise InvalidMeshError(
                    f"{mesh.source}: textures: no texture named {t!r} (have {have})"
                )
            keep.append(index_of[t])
        elif isinstance(t, int | np.integer) and 0 <= int(t) < len(names):
            keep.append(int(t))
        else:
            raise InvalidMeshError(
                f"{mesh.source}: textures: expected names or indices below {len(names)}, got {t!r}"
            )
    if sorted(set(keep)) == list(range(len(names))):
        return mesh
    index = np.full(len(names), -1, dtype=np.int32)
    kept = sorted(set(keep))
    index[kept] = np.arange(len(kept), dtype=np.int32)
    face_mask = index[mesh.face_texture] >= 0
    sub = mesh.subset(face_mask)
    return dataclasses.replace(
        sub, face_texture=index[sub.face_texture], textures=tuple(mesh.textures[k] for k in kept)
    )


#: grid pixels the overlap measurement may use over all texture domains together (256
#: domains at 512²): a file with more textures gets coarser grids, so that the coverage stage
#: stays linear in the number of faces whatever the number of materials
_COVERAGE_PIXELS = 1 << 26
#: texture domains past which every per-domain stage runs compiled
_MANY_DOMAINS = 64
#: most texture domains (textures, or UDIM tiles of them: each a row of the report) a mesh
#: may have unless ``SAMPEFF_MAX_TEXTURES`` says otherwise: each costs about 0.4 ms of CPU
#: and a kilobyte and a half of JSON, where a material per face takes 27 bytes of OBJ
MAX_TEXTURES = 4096


def max_textures() -> int:
    """:data:`MAX_TEXTURES`, or ``SAMPEFF_MAX_TEXTURES`` when that is set."""
    from .io._common import _env_count

    return _env_count("SAMPEFF_MAX_TEXTURES", MAX_TEXTURES)


def _check_domain_count(mesh, n, what):
    cap = max_textures()
    if n > cap:
        from .errors import TooLargeError

        raise TooLargeError(
            f"{mesh.source}: the mesh has {n:,} {what}, more than SAMPEFF_MAX_TEXTURES={cap} "
            "allows (each is scored and reported on its own); set SAMPEFF_MAX_TEXTURES to "
            "score them"
        )


def _coverage_resolution(resolution, n_domains):
    """The grid of every domain's coverage: ``resolution``, halved (down to 16) while the
    domains' grids together pass :data:`_COVERAGE_PIXELS`."""
    while resolution > 16 and n_domains * resolution * resolution > _COVERAGE_PIXELS:
        resolution //= 2
    return resolution


def _check_scorable(mesh, metrics, strict):
    """Raise DegenerateMeshError when no face can be measured (DESIGN §3: zero-UV-area
    faces are left out unless strict, zero-area faces carry no weight)."""
    deg_uv, deg_3d = metrics.degenerate_uv_mask, metrics.degenerate_3d_mask
    measured = ~deg_3d if strict else ~(deg_uv | deg_3d)
    if measured.any():
        return
    n_uv, n_3d = int(deg_uv.sum()), int(deg_3d.sum())
    if mesh.n_faces == 0:
        raise DegenerateMeshError(f"{mesh.source}: nothing to score: the mesh has no faces")
    hint = "; strict mode counts zero-UV-area faces as infinitely stretched" if n_uv else ""
    raise DegenerateMeshError(
        f"{mesh.source}: nothing to score: all {mesh.n_faces} faces are degenerate "
        f"({n_3d} of zero 3D area, {n_uv} of zero UV area){hint}"
    )

def _memory_error_is_input(func):
    """``func(mesh, ...)`` with a MemoryError made an :class:`~sampeff.errors.OutOfMemoryError`
    that names the mesh and its size: a file too big for the machine is bad input (exit 3)."""

    @functools.wraps(func)
    def guarded(mesh, *args, **options):
        try:
            return func(mesh, *args, **options)
        except MemoryError:
            from .io._common import out_of_memory

            source = getattr(mesh, "source", None) or "<mesh>"
            raise out_of_memory(source, "scoring it", getattr(mesh, "n_faces", None)) from None

    return guarded


@_memory_error_is_input
def score_mesh(
    mesh: UVMesh,
    *,
    texture_size=None,
    domain="auto",
    lattice=None,
    strict=False,
    density=None,
    pow2=False,
    per_face=False,
    coverage_resolution=512,
    worst=5,
    textures=None,
    progress: Callable[[int, int], None] | None = None,
) -> Report:
    """Score a :class:`UVMesh`.

    Parameters
    ----------
    mesh : UVMesh
    texture_size : (int, int), optional
        ``(W, H)`` for every texture, overriding the image sizes; textures of
        unknown size default to :data:`DEFAULT_TEXTURE_SIZE`.  Requirements
        ``M`` do not depend on it (only the aspect ratio matters); densities do.
    domain : {"auto", "unit", "udim", "bbox"}
        Texture domain: the stored texture with wrapping UVs (``unit``), one
        domain per UDIM tile, or the UVs' bounding box.  ``auto`` picks UDIM
        only when a texture name carries a UDIM token.
    lattice : {"rect", "hex"} or (2, 2) array-like, optional
        Sampling lattice in texel units (default: the texel grid).
    strict : bool
        Count zero-UV-area faces as infinitely stretched (``M_inf = inf``).
    density : float, optional
        Target texel density (texels per world unit): adds the required
        texture size per domain.
    pow2 : bool
        Round required sizes up to powers of two.
    per_face : bool
        Keep per-face arrays in the report (``report.face_metrics`` and
        ``report.face_arrays``).
    coverage_resolution : int
        Pixels per side of the grid that measures overlaps for utilization
        (0 disables: utilization is then the UV area sum).
    worst : int
        Number of worst faces to list.
    textures : sequence of str or int, optional
        Score only these textures (names or indices into ``mesh.textures``):
        the faces of the others are left out before anything is computed.
        Default: every texture.
    progress : callable(done, total), optional
        Called after each stage.

    Returns
    -------
    Report

    Raises
    ------
    DegenerateMeshError
        No face has both a positive 3D area and a positive UV area (in strict
        mode: a positive 3D area): nothing can be measured.
    TooLargeError
        More textures (or UDIM tiles) than ``SAMPEFF_MAX_TEXTURES``.
    OutOfMemoryError
        Memory ran out (the message names the mesh and its number of faces).
    InvalidMeshError
        Bad options (domain, lattice, density, an unknown texture in ``textures``), or coordinates outside the range
        float64 scoring handles (:func:`sampeff.mesh.check_scorable_range`).
    """
    from .lattice import sampling_lattice

    if not isinstance(mesh, UVMesh):
        raise InvalidMeshError(f"mesh: expected a UVMesh (see make_uvmesh), got {type(mesh).__name__}")
    mesh = _checked_mesh(mesh)
    texture_size = _checked_texture_size(texture_size)
    density = _checked_number("density", density)
    for name, value, low in (("worst", worst, 0), ("coverage_resolution", coverage_resolution, 0)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise InvalidMeshError(f"{name}: expected an integer >= {low}, got {value!r}")
    worst, coverage_resolution = int(worst), int(coverage_resolution)
    if textures is not None:
        if isinstance(textures, str | int | np.integer):
            textures = [textures]  # one texture, by name or index
        textures = list(textures)
        if not textures:
            raise InvalidMeshError(f"{mesh.source}: textures: expected at least one texture")
        mesh = _only_textures(mesh, textures)

    timings = {}
    stages = 5
    tick = progress or (lambda done, total: None)
    basis = sampling_lattice(lattice)
    lattice_name = lattice if isinstance(lattice, str) else ("rect" if lattice is None else "custom")

    check_scorable_range(mesh)
    _check_domain_count(mesh, len(mesh.textures), "textures")
    sizes, size_sources = _texture_sizes(mesh, texture_size)

    # charts first: their temporaries are the largest, and are gone before the metrics exist
    t = time.perf_counter()
    labels, n_charts = _charts.chart_components(
        mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, mesh.face_texture
    )
    timings["charts"] = time.perf_counter() - t
    tick(1, stages)

    t = time.perf_counter()
    metrics = face_metrics_by_texture(
        mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, sizes, mesh.face_texture, basis,
        full=per_face,
    )  # fmt: skip
    timings["face_metrics"] = time.perf_counter() - t
    _check_scorable(mesh, metrics, strict)
    tick(2, stages)

    t = time.perf_counter()
    mirrored, foldover = _charts.chart_orientation(labels, n_charts, metrics.uv_area)
    ch = _charts.ChartLabels(labels, n_charts, mirrored, foldover)
    mode, reason, tiles, outside = _resolve_domain(mesh, domain, ch.labels)
    timings["charts"] += time.perf_counter() - t

    # texture domains: (texture, tile) pairs
    keys, face_domain = _face_domains(mesh.face_texture, len(mesh.textures), tiles)
    _check_domain_count(mesh, len(keys), "texture domains (UDIM tiles of its textures)")
    chart_domain = np.zeros(ch.n_charts, dtype=np.int64)
    if face_domain is not None:
        chart_domain[ch.labels] = face_domain

    t = time.perf_counter()
    domain_info = []
    # faces and charts of each domain from one sort: a mask per domain would cost
    # n_faces x n_domains (a file with a material per face)
    face_groups = _score.domain_faces(face_domain, len(keys)) if face_domain is not None else None
    chart_groups = _score.domain_faces(chart_domain, len(keys)) if len(keys) > 1 else None
    resolution = _coverage_resolution(coverage_resolution, len(keys))
    # many domains: the compiled stages, whatever the number of faces (numpy's per-call
    # overhead, ~1 ms a domain, would dominate; numba is imported anyway past a few)
    backend = "compiled" if len(keys) > _MANY_DOMAINS else "auto"
    for d, key in enumerate(keys):
        ids = face_groups[d] if face_groups is not None else None
        tex_i = int(key[0]) if tiles is not None else int(key)
        tile = int(key[1]) if tiles is not None else None
        w, h = sizes[tex_i]
        if coverage_resolution:
            cov, extent = _domain.domain_coverage(
                mesh.uv, mesh.uv_faces, ids, mode, tile, resolution, backend=backend
            )
        else:
            cov, extent = None, _domain.domain_extent(mesh.uv, mesh.uv_faces, ids, mode)
        dom_w, dom_h = float(w * extent[0]), float(h * extent[1])
        domain_texels = dom_w * dom_h
        reason = None
        if cov is not None and cov.resolution < coverage_resolution:  # say why, from the case
            if cov.resolution == resolution < coverage_resolution:
                reason = (f"the mesh's {len(keys)} texture domains share one grid budget "
                          f"({_COVERAGE_PIXELS} pixels)")  # fmt: skip
            else:
                reason = _domain.coarse_grid_reason(mesh.uv, mesh.uv_faces, ids, mode, tile,
                                                    coverage_resolution)  # fmt: skip
        domain_info.append([ids, tex_i, tile, (dom_w, dom_h), domain_texels, cov, reason])
    timings["coverage"] = time.perf_counter() - t
    tick(3, stages)

    t = time.perf_counter()
    table = _score.chart_table(
        metrics, ch.labels, ch.n_charts,
        foldover_mask=ch.foldover_mask, mirrored=ch.mirrored,
        face_texture=mesh.face_texture, strict=strict,
    )  # fmt: skip
    covs = [info[5] for info in domain_info]
    overlaps = [cov.overlap if cov is not None else math.nan for cov in covs]
    multiplicity = [cov.multiplicity for cov in covs] if coverage_resolution else None
    dom_scores, scene = _score.texture_scores(
        metrics, face_domain, len(keys), [info[4] for info in domain_info], multiplicity,
        strict=strict, backend=backend,
    )  # fmt: skip
    utils = [s.utilization for s in dom_scores]
    texture_reports = []
    for d, (ids, tex_i, tile, dom_size, _, _, reason) in enumerate(domain_info):
        s = dom_scores[d]
        chart_mask = chart_groups[d] if chart_groups is not None else np.ones(ch.n_charts, bool)
        m_inf_opt, m_2_opt = _score.chart_optimal_requirements(
            table, chart_mask, utils[d], metrics.sample_area
        )
        tex = mesh.textures[tex_i]
        w, h = sizes[tex_i]
        required = None
        if density is not None:
            required = _score.required_texture_size(s.M_inf, density, w / h, pow2=pow2)
        n_fold = int(ch.foldover_mask.sum() if ids is None else ch.foldover_mask[ids].sum())
        texture_reports.append(
            TextureReport(
                name=tex.name if tile is None else f"{tex.name} [{tile}]",
                image=tex.image,
                size=(w, h),
                size_source=size_sources[tex_i],
                domain_size=dom_size,
                tile=tile,
                scores=s,
                n_charts=ch.n_charts if chart_groups is None else len(chart_mask),
                n_foldovers=n_fold,
                overlap=overlaps[d],
                M_inf_chart_optimal=m_inf_opt,
                M_2_chart_optimal=m_2_opt,
                required_size=required,
                coverage_grid=covs[d].resolution if covs[d] is not None else None,
                coverage_reason=reason,
            )
        )
    scored = np.ones(mesh.n_faces, dtype=bool) if strict else ~metrics.degenerate_uv_mask
    worst_ids = _score.worst_faces(metrics, scored, k=worst)
    worst_list = [
        {
            "face": int(i),
            "gamma": float(metrics.gamma[i]),
            "lambda1": float(metrics.lambda1[i]),
            "uv_area": float(abs(metrics.uv_area[i])),
            "area_3d": float(metrics.area_3d[i]),
            "chart": int(ch.labels[i]),
            "texture": int(mesh.face_texture[i]),
        }
        for i in worst_ids
    ]
    defects = {
        "n_charts": ch.n_charts,
        "n_mirrored_charts": int(ch.mirrored.sum()),
        "n_foldovers": int(ch.foldover_mask.sum()),
        "n_degenerate_uv": int(metrics.degenerate_uv_mask.sum()),
        "n_degenerate_3d": int(metrics.degenerate_3d_mask.sum()),
        "n_uv_outside_unit": int(outside.sum()),
    }
    timings["aggregate"] = time.perf_counter() - t
    tick(4, stages)

    face_arrays = None
    if per_face:
        from .jacobian import face_classes

        face_arrays = metrics.as_dict()
        face_arrays["face_class"] = face_classes(
            mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces,
            np.asarray(sizes, dtype=np.float64)[mesh.face_texture],
            metrics.degenerate_uv_mask, metrics.degenerate_3d_mask,
        )  # fmt: skip
        face_arrays["scored"] = scored
        face_arrays["chart"] = ch.labels
        face_arrays["foldover"] = ch.foldover_mask
        face_arrays["texture"] = mesh.face_texture.astype(np.int64)
        face_arrays["domain"] = (np.zeros(mesh.n_faces, dtype=np.int64) if face_domain is None
                                 else face_domain.astype(np.int64))  # fmt: skip
    required_texels = None
    if density is not None:
        required_texels = float(sum(tr.required_size[0] for tr in texture_reports))
    report = Report(
        source=mesh.source,
        n_faces=mesh.n_faces,
        n_vertices=mesh.n_vertices,
        n_uv=int(len(mesh.uv)),
        n_polygons=mesh.n_polygons,
        n_faces_without_uv=mesh.n_faces_without_uv,
        notes=mesh.notes,
        options={
            "lattice": lattice_name,
            "domain": mode,
            "domain_reason": reason,
            "strict": bool(strict),
            "texture_size": list(texture_size) if texture_size is not None else None,  # ints
            "density": density,
            "pow2": bool(pow2),
            "coverage_resolution": int(coverage_resolution),
        },
        scores=scene,
        textures=texture_reports,
        charts=table,
        defects=defects,
        worst_faces=worst_list,
        timings=timings,
        face_metrics=metrics if per_face else None,
        face_arrays=face_arrays,
        required_texels=required_texels,
        references=mesh.references,
    )
    tick(5, stages)
    return report
