"""Flattening one topological disk: the per-chart parameterizations of libigl and MeshLab.

Every function here takes a disk ``(vertices, faces)`` in its own vertex
numbering (see :mod:`sampeff.unwrap._segment`) and returns one UV per vertex, at
whatever scale the method produces: the packer rescales each chart to its 3D
area.  Fixed-boundary methods map the boundary loop to the unit circle with
spacing proportional to the boundary edge lengths.

libigl 2.6 facts these wrappers respect (DESIGN §6, measured again): ARAP
with the ``spokes`` or ``spokes_and_rims`` energy on 3D vertices with
``dim=2`` crashes the process (segfault), so only ``elements`` is accepted;
ARAP with no constraints and no dynamics has a singular system, so one
vertex is pinned (see :func:`arap_uv`); SLIM needs a flip-free start, which
the uniform-weight Tutte embedding guarantees for a disk with a convex
(circular) boundary.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from ..errors import MethodFailedError
from ..geometry import face_areas, uv_areas

__all__ = [
    "ARAP_ENERGIES",
    "SLIM_ENERGIES",
    "arap_uv",
    "boundary_circle",
    "harmonic_uv",
    "lscm_uv",
    "meshlab_uv",
    "slim_uv",
    "tutte_uv",
]

#: SLIM's energies (``igl.MappingEnergyType``), by sampeff's option value
SLIM_ENERGIES = {
    "symmetric_dirichlet": "SYMMETRIC_DIRICHLET",
    "exp_symmetric_dirichlet": "EXP_SYMMETRIC_DIRICHLET",
    "arap": "ARAP",
    "log_arap": "LOG_ARAP",
    "conformal": "CONFORMAL",
    "exp_conformal": "EXP_CONFORMAL",
}

#: ARAP energies: usable ones map to ``igl.ARAPEnergyType`` names, others to the reason
ARAP_ENERGIES = {
    "elements": "ARAP_ENERGY_TYPE_ELEMENTS",
    "spokes": None,
    "spokes_and_rims": None,
}


def _boundary(faces):
    import igl

    bnd = np.asarray(igl.boundary_loop(np.ascontiguousarray(faces, dtype=np.int64)))
    if len(bnd) < 3:
        raise MethodFailedError(f"chart has no boundary loop of 3 or more vertices ({len(bnd)})")
    return bnd.astype(np.int64)


def boundary_circle(vertices, loop):
    """Positions on the unit circle for a boundary loop, spaced by edge length.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    loop : (k,) int array
        Vertex ids in loop order.

    Returns
    -------
    uv : (k, 2) float64 array
        Counter-clockwise, starting at ``(1, 0)``.

    Examples
    --------
    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    >>> boundary_circle(v, [0, 1, 2, 3]).round(6).tolist()
    [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [-0.0, -1.0]]
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    loop = np.asarray(loop, dtype=np.int64)
    seg = np.linalg.norm(vertices[np.roll(loop, -1)] - vertices[loop], axis=1)
    total = seg.sum()
    if not total > 0:
        seg, total = np.ones(len(loop)), float(len(loop))
    angle = 2 * np.pi * np.concatenate([[0.0], np.cumsum(seg)[:-1]]) / total
    return np.stack([np.cos(angle), np.sin(angle)], axis=1)


def _positive(uv, faces):
    """Mirror a layout whose total signed area is negative (SLIM needs det > 0)."""
    if uv_areas(uv, faces).sum() < 0:
        uv = uv * np.array([-1.0, 1.0])
    return uv


def _finite(uv, what):
    if not np.isfinite(uv).all():
        raise MethodFailedError(f"{what} returned non-finite UVs on this chart")
    return np.ascontiguousarray(uv, dtype=np.float64)


def tutte_uv(vertices, faces):
    """Tutte's embedding: boundary on a circle, each inner vertex at its neighbours' mean.

    Uniform weights make it injective on a disk with a convex boundary
    (Floater 1997), whatever the triangles' shapes: the flip-free start of
    SLIM and the fallback when a method fails on a chart.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (n_faces, 3) int array
        A topological disk.

    Returns
    -------
    uv : (n_vertices, 2) float64 array
        Positively oriented (counter-clockwise triangles).

    Examples
    --------
    A square fan around a centre vertex: the centre lands at the origin.

    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]])
    >>> f = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]])
    >>> bool(np.abs(tutte_uv(v, f)[0]).max() < 1e-12)
    True
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    n = len(vertices)
    bnd = _boundary(faces)
    uv = np.zeros((n, 2))
    uv[bnd] = boundary_circle(vertices, bnd)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    adj = sp.coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
                        shape=(n, n)).tocsr()  # fmt: skip
    deg = np.asarray(adj.sum(axis=1)).ravel()
    inner = np.ones(n, dtype=bool)
    inner[bnd] = False
    ii = np.flatnonzero(inner)
    if len(ii):
        lap = (sp.diags(deg) - adj).tocsr()
        a = lap[ii][:, ii].tocsc()
        rhs = -(lap[ii][:, bnd] @ uv[bnd])
        sol = spsolve(a, rhs)
        uv[ii] = np.asarray(sol).reshape(-1, 2)
    return _positive(_finite(uv, "Tutte embedding"), faces)


def harmonic_uv(vertices, faces, *, k=1):
    """libigl's ``harmonic`` map (cotangent weights) with the boundary on a circle.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (n_faces, 3) int array
    k : int
        Order: 1 harmonic, 2 biharmonic, ...

    Returns
    -------
    uv : (n_vertices, 2) float64 array

    Examples
    --------
    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]])
    >>> f = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]])
    >>> bool(np.abs(harmonic_uv(v, f)[0]).max() < 1e-12)
    True
    """
    import igl

    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    bnd = _boundary(faces)
    bc = boundary_circle(vertices, bnd)
    uv = igl.harmonic(vertices, faces, bnd, bc, int(k))
    return _finite(uv, "igl.harmonic")


def lscm_uv(vertices, faces):
    """libigl's least-squares conformal map, two boundary vertices pinned.

    The pinned pair (the first boundary vertex and the boundary vertex
    farthest from it) only fixes the similarity that LSCM leaves free.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (n_faces, 3) int array

    Returns
    -------
    uv : (n_vertices, 2) float64 array

    Examples
    --------
    A flat right triangle is mapped to itself up to a similarity:

    >>> v = np.array([[0.0, 0, 0], [2, 0, 0], [0, 1, 0]])
    >>> uv = lscm_uv(v, np.array([[0, 1, 2]]))
    >>> d = np.linalg.norm(uv[[1, 2]] - uv[0], axis=1)
    >>> round(float(d[0] / d[1]), 6)
    2.0
    """
    import igl

    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    bnd = _boundary(faces)
    far = bnd[np.argmax(np.linalg.norm(vertices[bnd] - vertices[bnd[0]], axis=1))]
    b = np.array([bnd[0], far], dtype=np.int64)
    scale = float(np.linalg.norm(vertices[far] - vertices[bnd[0]])) or 1.0
    uv, _ = igl.lscm(vertices, faces, b, np.array([[0.0, 0.0], [scale, 0.0]]))
    return _finite(uv, "igl.lscm")


def _check_energy(method, energy, energies):
    """Refuse an energy ``method`` does not know, naming the ones it does."""
    if energy not in energies:
        raise MethodFailedError(
            f"{method}: energy: expected one of {', '.join(energies)}, got {energy!r}"
        )


def arap_uv(
    vertices, faces, *, iterations=100, energy="elements", with_dynamics=False, init="harmonic"
):
    """libigl's as-rigid-as-possible parameterization, free boundary.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (n_faces, 3) int array
    iterations : int
        Local-global iterations (``ARAPData.max_iter``).
    energy : {"elements"}
        ``spokes`` and ``spokes_and_rims`` crash libigl 2.6 with 2D output and
        are refused.
    with_dynamics : bool
        libigl's dynamics term.  Without it one vertex is pinned at its
        starting position (ARAP leaves translation free, and the system is
        singular otherwise: ``arap_precomputation`` fails on about half of
        xatlas's charts of spot); with it nothing is pinned, but the solve
        converges slowly (a developable strip stalls at isotropy 0.94).
    init : {"harmonic", "tutte", "lscm"}
        Starting layout.

    Returns
    -------
    uv : (n_vertices, 2) float64 array

    Raises
    ------
    MethodFailedError
        A refused energy or a failed solve.

    Examples
    --------
    A flat right triangle is flattened rigidly:

    >>> v = np.array([[0.0, 0, 0], [2, 0, 0], [0, 1, 0], [2, 1, 0]])
    >>> uv = arap_uv(v, np.array([[0, 1, 2], [1, 3, 2]]))
    >>> round(float(np.linalg.norm(uv[1] - uv[0])), 6)
    2.0
    """
    import igl

    _check_energy("arap", energy, ARAP_ENERGIES)
    if ARAP_ENERGIES[energy] is None:
        raise MethodFailedError(
            f"arap: energy {energy!r} crashes libigl 2.6 (segfault in arap_precomputation with "
            "3D vertices and dim=2); use energy='elements'"
        )
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    start = np.ascontiguousarray(_initial(vertices, faces, init))
    data = igl.ARAPData()
    data.energy = getattr(igl.ARAPEnergyType, ARAP_ENERGIES[energy])
    data.with_dynamics = bool(with_dynamics)
    data.max_iter = int(iterations)
    pinned = np.zeros(0, dtype=np.int32) if with_dynamics else np.array([faces[0, 0]], np.int32)
    try:
        igl.arap_precomputation(vertices, faces, 2, pinned, data)
        uv = igl.arap_solve(np.ascontiguousarray(start[pinned]), data, start)
    except (RuntimeError, ValueError) as err:
        raise MethodFailedError(f"igl.arap: {err}") from None
    return _finite(uv, "igl.arap_solve")


def slim_uv(vertices, faces, *, energy="symmetric_dirichlet", iterations=100, tolerance=1e-4,
            init="tutte"):  # fmt: skip
    """libigl's SLIM (scalable locally injective maps), free boundary.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (n_faces, 3) int array
    energy : str
        One of :data:`SLIM_ENERGIES` (symmetric Dirichlet by default).
    iterations : int
        Most SLIM iterations, run in blocks of 5.
    tolerance : float
        Stop when a block moves no vertex by more than ``tolerance`` times the
        chart's size (0: always run ``iterations``).
    init : {"tutte", "harmonic", "lscm"}
        Starting layout; only ``tutte`` is guaranteed flip-free.

    Returns
    -------
    uv : (n_vertices, 2) float64 array

    Examples
    --------
    A flat square stays isometric (up to a rigid motion):

    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    >>> uv = slim_uv(v, np.array([[0, 1, 2], [0, 2, 3]]))
    >>> round(float(np.linalg.norm(uv[2] - uv[0])), 4)
    1.4142
    """
    import igl

    _check_energy("slim", energy, SLIM_ENERGIES)
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    start = _positive(_initial(vertices, faces, init), faces)
    # SLIM's energies are not scale-invariant: start at the chart's 3D area
    area_uv = abs(uv_areas(start, faces).sum())
    area_3d = face_areas(vertices, faces).sum()
    if area_uv > 0 and area_3d > 0:
        start = start * np.sqrt(area_3d / area_uv)
    data = igl.slim_precompute(
        np.asfortranarray(vertices),
        np.asfortranarray(faces, dtype=np.int32),
        np.asfortranarray(start),
        getattr(igl.MappingEnergyType, SLIM_ENERGIES[energy]),
        np.zeros(0, dtype=np.int32),
        np.zeros((0, 2), order="F"),
        0.0,
    )
    size = float(np.linalg.norm(np.ptp(start, axis=0))) or 1.0
    uv, done = start, 0
    while done < int(iterations):
        block = min(5, int(iterations) - done)
        new = np.asarray(igl.slim_solve(data, block))[:, :2]
        done += block
        moved = float(np.abs(new - uv).max()) if len(new) else 0.0
        uv = new
        if not np.isfinite(moved) or moved <= tolerance * size:
            break
    return _finite(uv, "igl.slim_solve")


def _initial(vertices, faces, init):
    if init == "tutte":
        return tutte_uv(vertices, faces)
    if init == "harmonic":
        return harmonic_uv(vertices, faces)
    if init == "lscm":
        return lscm_uv(vertices, faces)
    raise MethodFailedError(f"init: expected tutte, harmonic or lscm, got {init!r}")


def meshlab_uv(vertices, faces, filter_name, **params):
    """Run a per-vertex MeshLab parameterization filter on one disk.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (n_faces, 3) int array
    filter_name : str
        A pymeshlab filter that writes per-vertex texture coordinates, e.g.
        ``compute_texcoord_parametrization_least_squares_conformal_maps``.
    **params
        The filter's parameters.

    Returns
    -------
    uv : (n_vertices, 2) float64 array

    Raises
    ------
    MethodFailedError
        The filter raised, or changed the vertex count.
    """
    import pymeshlab

    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(
        pymeshlab.Mesh(vertex_matrix=vertices, face_matrix=np.asarray(faces, dtype=np.int32))
    )
    try:
        getattr(ms, filter_name)(**params)
    except pymeshlab.PyMeshLabException as err:
        raise MethodFailedError(f"{filter_name}: {str(err).strip()}") from None
    m = ms.current_mesh()
    if m.vertex_number() != len(vertices) or not m.has_vertex_tex_coord():
        raise MethodFailedError(
            f"{filter_name}: expected per-vertex UVs on {len(vertices)} vertices, got "
            f"{m.vertex_number()} vertices (has UVs: {m.has_vertex_tex_coord()})"
        )
    return _finite(m.vertex_tex_coord_matrix(), filter_name)
