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
from typing import NamedTuple

import numpy as np

from . import charts as _charts
from . import domain as _domain
from . import aggregate as _aggregate
from .errors import DegenerateMeshError, InvalidMeshError
from .mesh import MAX_TEXTURE_SIZE, UVMesh, check_scorable_range, check_texture_size
from .domain import (
    DEFAULT_TEXTURE_SIZE,
    _face_domains,
    _resolve_domain,
    _texture_sizes,
)
from .report import Report, TextureReport
from .stretch import face_metrics_by_texture

__all__ = ["DEFAULT_TEXTURE_SIZE", "load", "load_and_score", "score", "score_mesh", "score_file"]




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
    mesh_or_path : UVMesh, str, os.PathLike or tuple of arrays
        A mesh, a file, or the arrays ``(vertices, faces, uv)`` or ``(vertices, faces, uv,
        uv_faces)`` that :func:`sampeff.make_uvmesh` takes.
    **options
        ``uv_set`` and ``root`` (files only: see :func:`load`) and the keyword
        options of :func:`score_mesh`.

    Returns
    -------
    Report

    Raises
    ------
    TypeError
        ``mesh_or_path`` is none of these (the message says what is accepted).

    Examples
    --------
    An isometric unit square, fully packed, on a 256² texture:

    >>> from sampeff.mesh import make_uvmesh
    >>> sq = make_uvmesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]],
    ...                  [[0, 0], [1, 0], [1, 1], [0, 1]])
    >>> r = score(sq, texture_size=(256, 256))
    >>> r.scores.efficiency_inf, r.scores.efficiency_2, r.scores.density_min
    (1.0, 1.0, 256.0)

    The same square as arrays:

    >>> score((sq.vertices, sq.faces, sq.uv, sq.uv_faces), texture_size=(256, 256)).scores.M_inf
    1.0
    """
    if isinstance(mesh_or_path, tuple) and len(mesh_or_path) in (3, 4):
        from .mesh import make_uvmesh

        mesh_or_path = make_uvmesh(*mesh_or_path)
    if isinstance(mesh_or_path, UVMesh):
        options.pop("uv_set", None)
        options.pop("root", None)
        return score_mesh(mesh_or_path, **options)
    if not isinstance(mesh_or_path, str | bytes | os.PathLike):
        shown = type(mesh_or_path).__name__
        if isinstance(mesh_or_path, tuple):
            shown = f"a tuple of {len(mesh_or_path)}"
        raise TypeError(
            "mesh_or_path: expected a UVMesh, a file path, or a tuple (vertices, faces, uv"
            f"[, uv_faces]) of arrays (see sampeff.make_uvmesh), got {shown}"
        )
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
    size = check_texture_size(texture_size, integral_floats=True)
    if size is None:
        raise InvalidMeshError(
            f"texture_size: expected (W, H), two positive integers up to {MAX_TEXTURE_SIZE}, "
            f"got {texture_size!r}"
        )
    return size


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

    mesh, texture_size, density, worst, coverage_resolution = _checked_options(
        mesh, texture_size, density, worst, coverage_resolution, textures
    )
    timings = {}
    tick = progress or (lambda done, total: None)
    basis = sampling_lattice(lattice)
    check_scorable_range(mesh)
    _check_domain_count(mesh, len(mesh.textures), "textures")
    sizes, size_sources = _texture_sizes(mesh, texture_size)

    metrics, ch, (mode, reason, tiles, outside) = _metrics_and_charts(
        mesh, sizes, basis, domain, strict, per_face, timings, tick
    )
    t = time.perf_counter()
    domains = _texture_domains(mesh, tiles, ch, mode, sizes, coverage_resolution)
    timings["coverage"] = time.perf_counter() - t
    tick(3, _STAGES)

    t = time.perf_counter()
    scored = np.ones(mesh.n_faces, dtype=bool) if strict else ~metrics.degenerate_uv_mask
    table, scene, texture_reports = _scores_and_texture_reports(
        mesh, metrics, ch, domains, sizes, size_sources, strict, density, pow2,
        scored=scored, basis=basis, worst=worst,
    )  # fmt: skip
    worst_list = _worst_face_records(mesh, metrics, ch, scored, worst)
    defects = _defect_counts(metrics, ch, outside)
    timings["aggregate"] = time.perf_counter() - t
    tick(4, _STAGES)

    options = {
        "lattice": (lattice if isinstance(lattice, str)
                    else "rect" if lattice is None else "custom"),
        "domain": mode,
        "domain_reason": reason,
        "strict": bool(strict),
        "texture_size": list(texture_size) if texture_size is not None else None,  # ints
        "density": density,
        "pow2": bool(pow2),
        "coverage_resolution": int(coverage_resolution),
    }  # fmt: skip
    face_arrays = (_face_arrays(mesh, metrics, ch, sizes, scored, domains.face_domain)
                   if per_face else None)  # fmt: skip
    report = _report(mesh, options, scene, texture_reports, table, defects, worst_list,
                     timings, metrics if per_face else None, face_arrays, density)  # fmt: skip
    tick(5, _STAGES)
    return report


#: progress stages of :func:`score_mesh`
_STAGES = 5


def _checked_options(mesh, texture_size, density, worst, coverage_resolution, textures):
    """:func:`score_mesh`'s options checked: ``(mesh, texture_size, density, worst,
    coverage_resolution)``, the mesh restricted to ``textures`` when they are given."""
    if not isinstance(mesh, UVMesh):
        raise InvalidMeshError(
            f"mesh: expected a UVMesh (see make_uvmesh), got {type(mesh).__name__}"
        )
    texture_size = _checked_texture_size(texture_size)
    density = _checked_number("density", density)
    for name, value, low in (("worst", worst, 0), ("coverage_resolution", coverage_resolution, 0)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise InvalidMeshError(f"{name}: expected an integer >= {low}, got {value!r}")
    if textures is not None:
        if isinstance(textures, str | int | np.integer):
            textures = [textures]  # one texture, by name or index
        textures = list(textures)
        if not textures:
            raise InvalidMeshError(f"{mesh.source}: textures: expected at least one texture")
        mesh = _only_textures(mesh, textures)
    return mesh, texture_size, density, int(worst), int(coverage_resolution)


def _metrics_and_charts(mesh, sizes, basis, domain, strict, per_face, timings, tick):
    """The face metrics, the UV charts and the texture domain mode: ``(metrics, charts,
    (mode, reason, tiles, outside))``, the time of each in ``timings``."""
    # charts first: their temporaries are the largest, and are gone before the metrics exist
    t = time.perf_counter()
    labels, n_charts = _charts.chart_components(
        mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, mesh.face_texture
    )
    timings["charts"] = time.perf_counter() - t
    tick(1, _STAGES)

    t = time.perf_counter()
    metrics = face_metrics_by_texture(
        mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, sizes, mesh.face_texture, basis,
        full=per_face,
    )  # fmt: skip
    timings["face_metrics"] = time.perf_counter() - t
    _check_scorable(mesh, metrics, strict)
    tick(2, _STAGES)

    t = time.perf_counter()
    mirrored, foldover = _charts.chart_orientation(labels, n_charts, metrics.uv_area)
    ch = _charts.ChartLabels(labels, n_charts, mirrored, foldover)
    resolved = _resolve_domain(mesh, domain, ch.labels)
    timings["charts"] += time.perf_counter() - t
    return metrics, ch, resolved


class _DomainRecord(NamedTuple):
    """One texture domain (a texture, or a UDIM tile of it) and its measured coverage."""

    #: its faces (None: every face of the mesh)
    ids: np.ndarray | None
    texture: int
    tile: int | None
    #: (width, height) in texels
    size: tuple[float, float]
    texels: float
    coverage: object
    coverage_reason: str | None


class _TextureDomains(NamedTuple):
    """The texture domains of a mesh: ``(texture, tile)`` keys and the faces of each."""

    keys: list
    #: domain of every face (None: one domain)
    face_domain: np.ndarray | None
    #: charts of every domain (None: one domain)
    chart_groups: list | None
    records: list[_DomainRecord]
    #: coverage measured (``coverage_resolution`` > 0)
    measured: bool
    backend: str


def _gamma_at_sizes(mesh, face_domain, domain_tex, required, sizes, basis):
    """Γ of every face at its domain's texture size ``required[d]`` (``(texels, W, H)``; a
    domain with no finite size keeps its texture's size): one pass over the faces, so a
    size rounded to other proportions is judged exactly."""
    at_size = np.array([(w, h) if w > 0 and h > 0 else sizes[t]
                        for (_, w, h), t in zip(required, domain_tex, strict=True)],
                       dtype=np.float64).reshape(-1, 2)  # fmt: skip
    domain = np.zeros(mesh.n_faces, np.int64) if face_domain is None else face_domain
    return face_metrics_by_texture(mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, at_size,
                                   domain, basis, full=False).gamma  # fmt: skip


def _texture_domains(mesh, tiles, ch, mode, sizes, coverage_resolution):
    """Group the faces and charts by texture domain and measure each domain's coverage."""
    keys, face_domain = _face_domains(mesh.face_texture, len(mesh.textures), tiles)
    _check_domain_count(mesh, len(keys), "texture domains (UDIM tiles of its textures)")
    chart_domain = np.zeros(ch.n_charts, dtype=np.int64)
    if face_domain is not None:
        chart_domain[ch.labels] = face_domain
    # faces and charts of each domain from one sort: a mask per domain would cost
    # n_faces x n_domains (a file with a material per face)
    face_groups = (_aggregate.domain_faces(face_domain, len(keys)) if face_domain is not None
                   else None)  # fmt: skip
    chart_groups = _aggregate.domain_faces(chart_domain, len(keys)) if len(keys) > 1 else None
    resolution = _coverage_resolution(coverage_resolution, len(keys))
    # many domains: the compiled stages, whatever the number of faces (numpy's per-call
    # overhead, ~1 ms a domain, would dominate; numba is imported anyway past a few)
    from ._native import available

    backend = "compiled" if len(keys) > _MANY_DOMAINS and available() else "auto"
    records = []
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
        reason = None
        if cov is not None and cov.resolution < coverage_resolution:  # say why, from the case
            if cov.resolution == resolution < coverage_resolution:
                reason = (f"the mesh's {len(keys)} texture domains share one grid budget "
                          f"({_COVERAGE_PIXELS} pixels)")  # fmt: skip
            else:
                reason = _domain.coarse_grid_reason(mesh.uv, mesh.uv_faces, ids, mode, tile,
                                                    coverage_resolution)  # fmt: skip
        records.append(_DomainRecord(ids, tex_i, tile, (dom_w, dom_h), dom_w * dom_h, cov,
                                     reason))  # fmt: skip
    return _TextureDomains(keys, face_domain, chart_groups, records, bool(coverage_resolution),
                           backend)  # fmt: skip


def _scores_and_texture_reports(mesh, metrics, ch, domains, sizes, size_sources, strict,
                                density, pow2, *, scored, basis, worst):  # fmt: skip
    """The chart figures, the scene's scores and a :class:`TextureReport` per domain (with a
    density: its sizes everywhere and on 99 % of the surface, and the faces short at the
    latter)."""
    table = _aggregate.chart_figures(
        metrics, ch.labels, ch.n_charts,
        foldover_mask=ch.foldover_mask, mirrored=ch.mirrored,
        face_texture=mesh.face_texture, strict=strict,
    )  # fmt: skip
    records = domains.records
    multiplicity = [r.coverage.multiplicity for r in records] if domains.measured else None
    dom_scores, scene = _aggregate.domain_and_scene_scores(
        metrics, domains.face_domain, len(domains.keys), [r.texels for r in records],
        multiplicity, strict=strict, backend=domains.backend,
    )  # fmt: skip
    if density is not None:  # the robust size of each domain, and Γ of its faces at it
        p99_sizes = [
            _aggregate.required_texture_size(
                s.M_p99, density, sizes[r.texture][0] / sizes[r.texture][1], pow2=pow2
            )
            for s, r in zip(dom_scores, records, strict=True)
        ]  # fmt: skip
        gamma_p99 = _gamma_at_sizes(mesh, domains.face_domain, [r.texture for r in records],
                                    p99_sizes, sizes, basis)  # fmt: skip
    reports = []
    for d, rec in enumerate(records):
        s = dom_scores[d]
        chart_groups = domains.chart_groups
        chart_mask = chart_groups[d] if chart_groups is not None else np.ones(ch.n_charts, bool)
        m_inf_opt, m_2_opt = _aggregate.chart_optimal_requirements(
            table, chart_mask, s.utilization, metrics.sample_area
        )
        tex = mesh.textures[rec.texture]
        w, h = sizes[rec.texture]
        required = required_p99 = below = None
        if density is not None:
            required = _aggregate.required_texture_size(s.M_inf, density, w / h, pow2=pow2)
            required_p99 = p99_sizes[d]
            if required_p99[1] > 0:
                ids = rec.ids
                sel = slice(None) if ids is None else ids
                below = _aggregate.faces_below_density(
                    gamma_p99[sel], metrics.area_3d[sel], scored[sel], density,
                    face_ids=None if ids is None else ids, k=worst,
                )  # fmt: skip
        fold = ch.foldover_mask if rec.ids is None else ch.foldover_mask[rec.ids]
        cov = rec.coverage
        reports.append(
            TextureReport(
                name=tex.name if rec.tile is None else f"{tex.name} [{rec.tile}]",
                image=tex.image,
                size=(w, h),
                size_source=size_sources[rec.texture],
                domain_size=rec.size,
                tile=rec.tile,
                scores=s,
                n_charts=ch.n_charts if chart_groups is None else len(chart_mask),
                n_foldovers=int(np.count_nonzero(fold)),
                overlap=cov.overlap if cov is not None else math.nan,
                M_inf_chart_optimal=m_inf_opt,
                M_2_chart_optimal=m_2_opt,
                required_size=required,
                required_size_p99=required_p99,
                below_density_p99=below,
                coverage_grid=cov.resolution if cov is not None else None,
                coverage_reason=rec.coverage_reason,
            )
        )
    return table, scene, reports


def _worst_face_records(mesh, metrics, ch, scored, worst):
    """The ``worst`` scored faces of largest Γ, as the report lists them."""
    return [
        {
            "face": int(i),
            "gamma": float(metrics.gamma[i]),
            "lambda1": float(metrics.lambda1[i]),
            "uv_area": float(abs(metrics.uv_area[i])),
            "area_3d": float(metrics.area_3d[i]),
            "chart": int(ch.labels[i]),
            "texture": int(mesh.face_texture[i]),
        }
        for i in _aggregate.worst_faces(metrics, scored, k=worst)
    ]


def _defect_counts(metrics, ch, outside):
    """The report's defect counts: charts, mirrored charts, fold-overs, degenerate faces,
    faces with UVs outside the unit square."""
    return {
        "n_charts": ch.n_charts,
        "n_mirrored_charts": int(np.count_nonzero(ch.mirrored)),
        "n_foldovers": int(np.count_nonzero(ch.foldover_mask)),
        "n_degenerate_uv": int(np.count_nonzero(metrics.degenerate_uv_mask)),
        "n_degenerate_3d": int(np.count_nonzero(metrics.degenerate_3d_mask)),
        "n_uv_outside_unit": int(np.count_nonzero(outside)),
    }


def _face_arrays(mesh, metrics, ch, sizes, scored, face_domain):
    """The per-face arrays of ``per_face=True``: the metrics, each face's class, whether it
    was scored, its chart, fold-over, texture and texture domain."""
    from .jacobian import face_classes

    arrays = metrics.as_dict()
    arrays["face_class"] = face_classes(
        mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces,
        np.asarray(sizes, dtype=np.float64)[mesh.face_texture],
        metrics.degenerate_uv_mask, metrics.degenerate_3d_mask,
    )  # fmt: skip
    arrays["scored"] = scored
    arrays["chart"] = ch.labels
    arrays["foldover"] = ch.foldover_mask
    arrays["texture"] = mesh.face_texture.astype(np.int64)
    arrays["domain"] = (np.zeros(mesh.n_faces, dtype=np.int64) if face_domain is None
                        else face_domain.astype(np.int64))  # fmt: skip
    return arrays


def _report(mesh, options, scene, texture_reports, table, defects, worst_list, timings,
            face_metrics, face_arrays, density):  # fmt: skip
    """The :class:`Report` of one scored mesh."""
    required_texels = required_texels_p99 = None
    if density is not None:
        required_texels = float(sum(tr.required_size[0] for tr in texture_reports))
        required_texels_p99 = float(sum(tr.required_size_p99[0] for tr in texture_reports))
    return Report(
        source=mesh.source,
        n_faces=mesh.n_faces,
        n_vertices=mesh.n_vertices,
        n_uv=int(len(mesh.uv)),
        n_polygons=mesh.n_polygons,
        n_faces_without_uv=mesh.n_faces_without_uv,
        notes=mesh.notes,
        options=options,
        scores=scene,
        textures=texture_reports,
        charts=table,
        defects=defects,
        worst_faces=worst_list,
        timings=timings,
        face_metrics=face_metrics,
        face_arrays=face_arrays,
        required_texels=required_texels,
        required_texels_p99=required_texels_p99,
        references=mesh.references,
    )
