"""Spherical maps as UV-mapped triangle meshes: uniform and adaptive tessellation, OBJ export.

:func:`tessellate` turns any :class:`~sphere.maps.SphereMap` into a
:class:`sampeff.mesh.UVMesh` of the unit sphere: every piece of the packing is
triangulated on its component's regular grid (rectangles as grids, disks as
concentric rings around the exact pole, triangles by barycentric
subdivision, conforming to the creases of piecewise charts), its vertices
are ``S(u, v)`` and its texture coordinates are the packed ones in
``[0, 1]²``.  3D vertices shared by neighbouring pieces are welded (the
seams keep separate UVs), and the texture has the packing's aspect ratio,
e.g. 6:1 for the polar-capped map.  The mesh is then scored exactly like a
user's mesh.

Level ``n`` is the number of grid cells along the texture's height; the
piecewise-linear mesh converges to the analytic figures as ``n`` grows
(:func:`convergence` measures the error, its observed order and the time).
:func:`tessellate_adaptive` refines only the triangles whose stretch still
differs from the analytic one where it matters (near the worst case for
``M_inf``, by area-weighted contribution for ``M_2``), by conforming
longest-edge bisection inside each piece.

Run ``python -m sphere.tessellate --write meshes/`` to write the sample
meshes (OBJ + MTL through :func:`sampeff.io.save_mesh`, and a small PNG
whose size carries the texture's aspect).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from sampeff.mesh import Texture, make_uvmesh
from sampeff.stretch import face_metrics

from .evaluate import evaluate, local_metrics
from .maps import Disk

__all__ = [
    "tessellate",
    "triangle_count",
    "tessellate_adaptive",
    "mesh_figures",
    "convergence",
    "ConvergenceRow",
    "texture_image",
    "SAMPLE_MESHES",
    "write_samples",
]

#: default texture height (texels) of tessellated maps; M does not depend on it
TEXTURE_HEIGHT = 512


# --------------------------------------------------------------------------- uniform


def _piece_meshes(sphere_map, h_layout):
    """Triangulate every placement: list of (placement, param points, triangles, branches)."""
    out = [None] * len(sphere_map.placements)
    order = sorted(
        range(len(sphere_map.placements)),
        key=lambda k: isinstance(sphere_map.placements[k].piece, Disk),
    )
    done_xyz = []
    for k in order:
        pl = sphere_map.placements[k]
        comp = sphere_map.components[pl.component]
        h = h_layout / pl.scale
        hints = {"surface": comp.forward}
        if isinstance(pl.piece, Disk) and done_xyz:
            # share the boundary ring with a neighbour already triangulated (band or other cap)
            xyz = np.concatenate(done_xyz)
            uv = comp.inverse(xyz)
            r = np.hypot(uv[:, 0], uv[:, 1])
            on = np.abs(r - pl.piece.radius) <= 1e-9 * max(pl.piece.radius, 1.0)
            if on.sum() >= 8:
                hints["boundary_angles"] = np.arctan2(uv[on, 1], uv[on, 0])
        pts, tris, br = pl.piece.tessellate(h, **hints)
        out[k] = (k, pts, tris, br)
        done_xyz.append(comp.forward(pts, br))
    return out


#: vertices closer than this are one vertex (square roots at a map's rim amplify rounding to ~1e-8)
WELD_TOLERANCE = 1e-7


def _weld(points, tol=WELD_TOLERANCE):
    """Indices merging points closer than ``tol`` (first of each cluster kept)."""
    pairs = cKDTree(points).query_pairs(tol, output_type="ndarray")
    n = len(points)
    if len(pairs) == 0:
        return np.arange(n), points
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    return inverse, points[first]


def _assemble(sphere_map, pieces, texture_height, source):
    verts, uvs, faces = [], [], []
    offset = 0
    size = np.asarray(sphere_map.size)
    for k, pts, tris, br in pieces:
        pl = sphere_map.placements[k]
        comp = sphere_map.components[pl.component]
        verts.append(comp.forward(pts, br))
        uvs.append(np.clip(pl.to_layout(pts) / size, 0.0, 1.0))
        faces.append(tris + offset)
        offset += len(pts)
    xyz = np.concatenate(verts)
    uv = np.concatenate(uvs)
    corners = np.concatenate(faces)
    index, welded = _weld(xyz)
    faces3d = index[corners]
    # one texture coordinate per (3D vertex, UV position): shared across creases, split at seams
    key = np.concatenate([index[:, None].astype(np.float64), np.round(uv * 2**40)], axis=1)
    _, first, uv_index = np.unique(key, axis=0, return_index=True, return_inverse=True)
    uv = uv[first]
    uv_faces = uv_index.reshape(-1)[corners]
    keep = (
        (faces3d[:, 0] != faces3d[:, 1])
        & (faces3d[:, 1] != faces3d[:, 2])
        & (faces3d[:, 2] != faces3d[:, 0])
    )
    tex = Texture(sphere_map.name, None, sphere_map.texture_size(texture_height))
    return make_uvmesh(
        welded, faces3d[keep], uv, uv_faces[keep], textures=[tex], source=source,
        notes=(f"tessellated {sphere_map.title}",),
    )  # fmt: skip


def tessellate(sphere_map, n=32, *, texture_height=TEXTURE_HEIGHT):
    """A UV-mapped triangle mesh of the unit sphere from a spherical map.

    Parameters
    ----------
    sphere_map : SphereMap
    n : int
        Level: grid cells along the texture's height (every piece uses the
        same spacing in texture space).
    texture_height : int
        Texel height of the texture; the width follows the packing's aspect.

    Returns
    -------
    UVMesh
        One texture, ``size = sphere_map.texture_size(texture_height)``.

    Examples
    --------
    >>> from sphere.cylindrical import plane_chart
    >>> mesh = tessellate(plane_chart(), 8)
    >>> mesh.n_faces, mesh.n_vertices, mesh.textures[0].size
    (224, 114, (1024, 512))
    """
    if int(n) < 1:
        raise ValueError(f"n: expected a positive level, got {n}")
    h_layout = sphere_map.size[1] / int(n)
    pieces = _piece_meshes(sphere_map, h_layout)
    return _assemble(sphere_map, pieces, texture_height, f"sphere:{sphere_map.name}@{n}")


def triangle_count(sphere_map, n):
    """Triangles of ``tessellate(sphere_map, n)`` before welding (a few more than after).

    The count grows as ``n²`` (2 to 4 triangles a cell of the ``n``-high grid);
    a tessellated and scored mesh takes about 280 bytes a triangle.

    Examples
    --------
    >>> from sphere.cylindrical import plane_chart
    >>> triangle_count(plane_chart(), 8), tessellate(plane_chart(), 8).n_faces
    (256, 224)
    """
    if int(n) < 1:
        raise ValueError(f"n: expected a positive level, got {n}")
    pieces = _piece_meshes(sphere_map, sphere_map.size[1] / int(n))
    return sum(len(tris) for _, _, tris, _ in pieces)


# --------------------------------------------------------------------------- scoring


def mesh_figures(mesh, texture_size=None):
    """The figures ``sampeff.score`` gives a mesh, as a plain dict.

    Parameters
    ----------
    mesh : UVMesh
    texture_size : (int, int), optional
        Overrides the mesh's texture size (only the aspect ratio matters).

    Returns
    -------
    dict
        ``M_inf``, ``M_2``, ``M_inf_bound``, ``M_2_bound``, ``min_isotropy``,
        ``area`` (surface area), ``utilization`` and ``n_faces``.

    Examples
    --------
    >>> from sphere.cylindrical import plane_chart
    >>> f = mesh_figures(tessellate(plane_chart(), 16))
    >>> round(f["M_inf"], 3), f["n_faces"]
    (19.674, 960)
    """
    import sampeff

    s = sampeff.score(mesh, texture_size=texture_size).scores
    keys = ("M_inf", "M_2", "M_inf_bound", "M_2_bound", "min_isotropy", "utilization")
    out = {k: float(getattr(s, k)) for k in keys}
    out["area"] = float(s.surface_area)
    out["n_faces"] = int(mesh.n_faces)
    return out


# --------------------------------------------------------------------------- convergence


def _near_exact_size(sphere_map, height=1 << 20):
    """An integer texture size whose aspect matches the packing's to < 1e-6."""
    return (max(1, int(round(sphere_map.aspect * height))), height)


@dataclass(frozen=True)
class ConvergenceRow:
    """Figures of a tessellation at one level against the analytic ones."""

    n: int
    n_faces: int
    M_inf: float
    M_2: float
    #: relative errors against the analytic M_inf and M_2
    error_inf: float
    error_2: float
    #: observed order of the M_inf / M_2 error from the previous level: log2(e(n/2)/e(n))
    order_inf: float
    order_2: float
    seconds_tessellate: float
    seconds_score: float


def convergence(sphere_map, levels=(8, 16, 32, 64), analytic=None):
    """Error of tessellated figures against the analytic ones as the level doubles.

    Parameters
    ----------
    sphere_map : SphereMap
    levels : sequence of int
        Increasing levels (doubling gives the observed order directly).
    analytic : Evaluation, optional
        Reference figures (default: :func:`sphere.evaluate.evaluate` at density 128).

    Returns
    -------
    list of ConvergenceRow

    Notes
    -----
    The meshes are scored by ``sampeff.score`` on a texture ``2²⁰`` texels
    high, so that rounding the packing's aspect ratio to whole texels costs
    less than ``1e-6`` and the error is the tessellation's alone.  The
    mesh's own ``Texture.size`` (512 high) rounds the aspect more: e.g.
    ``2798 × 512`` for the hexagonal polar-capped map's ``2 + 2√3`` adds
    ``+1.4e-4`` to M.

    Examples
    --------
    >>> from sphere.polyhedral import cube_map
    >>> rows = convergence(cube_map(), (8, 16))
    >>> round(rows[1].order_inf, 1)
    2.0
    """
    ref = analytic or evaluate(sphere_map, 128)
    rows, prev = [], None
    for n in levels:
        t0 = time.perf_counter()
        mesh = tessellate(sphere_map, n)
        t1 = time.perf_counter()
        fig = mesh_figures(mesh, texture_size=_near_exact_size(sphere_map))
        t2 = time.perf_counter()
        e_inf = abs(fig["M_inf"] - ref.M_inf) / ref.M_inf
        e_2 = abs(fig["M_2"] - ref.M_2) / ref.M_2
        ratio = float(n / prev.n) if prev else np.nan
        o_inf = np.log(prev.error_inf / e_inf) / np.log(ratio) if prev and e_inf > 0 else np.nan
        o_2 = np.log(prev.error_2 / e_2) / np.log(ratio) if prev and e_2 > 0 else np.nan
        prev = ConvergenceRow(
            n, fig["n_faces"], fig["M_inf"], fig["M_2"], e_inf, e_2, float(o_inf), float(o_2),
            t1 - t0, t2 - t1,
        )  # fmt: skip
        rows.append(prev)
    return rows


# --------------------------------------------------------------------------- adaptive


def _edge_keys(a, b, n_max):
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    return lo * n_max + hi


def _bisect_marked(pts, tris, branch, marked, forward_layout):
    """Conforming longest-edge bisection of the marked triangles (Rivara closure).

    ``pts`` are parameter points; edge lengths are measured in layout units
    through ``forward_layout`` (a linear map), so pieces of different texel
    density refine alike.  A midpoint takes the branch (patch) of its edge.
    Returns the new points, triangles and branches.
    """
    pts = [np.asarray(pts, dtype=np.float64)]
    branch = [np.asarray(branch, dtype=np.int64)]
    n_pts = len(pts[0])
    tris = np.asarray(tris, dtype=np.int64)
    big = np.int64(1) << 31
    mid_keys = np.zeros(0, dtype=np.int64)
    mid_index = np.zeros(0, dtype=np.int64)
    marked = np.asarray(marked, dtype=bool)
    while marked.any():
        allp = np.concatenate(pts) if len(pts) > 1 else pts[0]
        allb = np.concatenate(branch) if len(branch) > 1 else branch[0]
        pts, branch = [allp], [allb]
        t = tris[marked]
        lay = allp @ forward_layout.T
        e = np.stack(
            [
                np.linalg.norm(lay[t[:, 1]] - lay[t[:, 0]], axis=1),
                np.linalg.norm(lay[t[:, 2]] - lay[t[:, 1]], axis=1),
                np.linalg.norm(lay[t[:, 0]] - lay[t[:, 2]], axis=1),
            ],
            axis=1,
        )
        longest = np.argmax(e + 1e-12 * np.arange(3), axis=1)  # deterministic ties
        a = t[np.arange(len(t)), longest]
        b = t[np.arange(len(t)), (longest + 1) % 3]
        c = t[np.arange(len(t)), (longest + 2) % 3]
        keys = _edge_keys(a, b, big)
        ukeys, inv = np.unique(keys, return_inverse=True)
        pos = np.searchsorted(mid_keys, ukeys)
        known = np.zeros(len(ukeys), dtype=bool)
        if len(mid_keys):
            known = (pos < len(mid_keys)) & (mid_keys[np.minimum(pos, len(mid_keys) - 1)] == ukeys)
        m_idx = np.empty(len(ukeys), dtype=np.int64)
        m_idx[known] = mid_index[pos[known]]
        new = ~known
        if new.any():
            lo, hi = ukeys[new] // big, ukeys[new] % big
            pts.append(0.5 * (allp[lo] + allp[hi]))
            branch.append(allb[lo])
            m_idx[new] = n_pts + np.arange(new.sum())
            n_pts += int(new.sum())
            order = np.argsort(np.concatenate([mid_keys, ukeys[new]]))
            mid_keys = np.concatenate([mid_keys, ukeys[new]])[order]
            mid_index = np.concatenate([mid_index, m_idx[new]])[order]
        m = m_idx[inv]
        children = np.concatenate([np.stack([a, m, c], 1), np.stack([m, b, c], 1)])
        tris = np.concatenate([tris[~marked], children])
        # hanging nodes: any edge whose midpoint exists must be split
        ek = np.concatenate(
            [
                _edge_keys(tris[:, 0], tris[:, 1], big),
                _edge_keys(tris[:, 1], tris[:, 2], big),
                _edge_keys(tris[:, 2], tris[:, 0], big),
            ]
        )
        hit = np.isin(ek, mid_keys).reshape(3, -1).any(axis=0)
        marked = hit
    return np.concatenate(pts), tris, np.concatenate(branch)


def _piece_errors(sphere_map, k, pts, tris, br):
    """Per triangle: PL Γ², 3D area and the analytic Γ² at 7 points (corners, centroid, edge midpoints)."""
    pl = sphere_map.placements[k]
    comp = sphere_map.components[pl.component]
    xyz = comp.forward(pts, br)
    fm = face_metrics(xyz, tris, pl.to_layout(pts), tris)
    # triangles the final mesh drops: two corners welded into one (a pole)
    p3 = xyz[tris]
    edge = np.linalg.norm(p3 - np.roll(p3, 1, axis=1), axis=2).min(axis=1)
    welded = edge < WELD_TOLERANCE
    mesh_g2 = np.where(welded, 0.0, fm.gamma**2)
    area = np.where(welded, 0.0, fm.area_3d)
    corners = pts[tris]  # (m, 3, 2)
    samples = np.concatenate(
        [corners, corners.mean(axis=1, keepdims=True),
         0.5 * (corners + np.roll(corners, -1, axis=1))], axis=1,
    )  # fmt: skip
    flat_br = np.repeat(br[tris[:, 0]], samples.shape[1])
    with np.errstate(invalid="ignore", over="ignore"):
        jl = comp.local_jacobian(samples.reshape(-1, 2), flat_br) @ np.linalg.inv(pl.linear)
    ga = local_metrics(jl)[0].reshape(len(tris), -1) ** 2
    return mesh_g2, area, np.where(np.isnan(ga), 0.0, ga)


def _contains_point(pts, tris, point, tol=1e-12):
    """Triangles (parameter space) whose closure contains ``point``."""
    a, b, c = pts[tris[:, 0]], pts[tris[:, 1]], pts[tris[:, 2]]
    e1, e2, d = b - a, c - a, np.asarray(point) - a
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    s = (d[:, 0] * e2[:, 1] - d[:, 1] * e2[:, 0]) / det
    t = (e1[:, 0] * d[:, 1] - e1[:, 1] * d[:, 0]) / det
    return (s >= -tol) & (t >= -tol) & (s + t <= 1 + tol)


def tessellate_adaptive(
    sphere_map, tol=1e-3, *, objective="inf", n0=8, max_faces=1_000_000,
    texture_height=TEXTURE_HEIGHT, analytic=None, max_rounds=80,
):  # fmt: skip
    """A tessellation refined only where it matters, until it reaches a requested accuracy.

    Starting from the uniform level ``n0``, each round scores the mesh (in
    texture-layout units, where the analytic worst case is ``G² = max Γ²``),
    stops once the requested figure is within ``tol`` of the analytic one,
    and otherwise bisects (conforming longest-edge bisection, inside each
    piece):

    - ``objective="inf"`` (``M_inf``): while no triangle reaches
      ``G²(1 − tol)``, the triangles that may carry the worst case (analytic
      Γ² of at least ``G²(1 − tol/2)`` somewhere on them, or holding a
      component's analytic worst point); and any triangle overshooting
      ``G²(1 + tol)``.  Where Γ is far from its maximum the mesh stays
      coarse: it cannot set ``M_inf``.
    - ``objective="2"`` (``M_2``): the triangles carrying half of the sum of
      ``A_T |Γ_T² − mean analytic Γ² on T|``, i.e. where Γ varies across the
      triangle more than the piecewise-linear mesh can follow.

    Parameters
    ----------
    sphere_map : SphereMap
    tol : float
        Requested relative accuracy of ``M_inf`` (or ``M_2``), measured
        against the analytic value.
    objective : {"inf", "2"}
    n0 : int
        Starting uniform level.
    max_faces : int
        Stop refining beyond this many triangles.
    texture_height : int
    analytic : Evaluation, optional
        Reference (default: :func:`sphere.evaluate.evaluate` at density 128).
    max_rounds : int

    Returns
    -------
    UVMesh

    Raises
    ------
    ValueError
        Unknown objective, or a map whose analytic figure is infinite.

    Examples
    --------
    >>> from sphere.polyhedral import cube_map
    >>> mesh = tessellate_adaptive(cube_map(), 1e-3)
    >>> f = mesh_figures(mesh)
    >>> abs(f["M_inf"] / 24 - 1) < 1e-3, f["n_faces"] < tessellate(cube_map(), 32).n_faces
    (True, True)
    """
    if objective not in ("inf", "2"):
        raise ValueError(f"objective: expected 'inf' or '2', got {objective!r}")
    ref = analytic or evaluate(sphere_map, 128)
    target = ref.M_inf if objective == "inf" else ref.M_2
    if not np.isfinite(target):
        raise ValueError(f"{sphere_map.name}: the analytic figure is infinite; nothing to reach")
    width, height = sphere_map.size
    g2 = ref.M_inf / (width * height)  # worst Γ² in layout units
    state = _piece_meshes(sphere_map, height / int(n0))
    for _ in range(max_rounds):
        errs = [_piece_errors(sphere_map, *piece) for piece in state]
        n_faces = sum(len(e[0]) for e in errs)
        best = max(float(np.max(mg)) for mg, _, _ in errs)
        if objective == "inf":
            if abs(best / g2 - 1) <= tol:
                break
            marks = []
            for (k, pts, tris, _), (mg, area, ga) in zip(state, errs):
                near = ga.max(axis=1) >= g2 * (1 - tol / 2)
                worst = ref.components[sphere_map.placements[k].component].argmax
                near |= _contains_point(pts, tris, worst)
                marks.append((near & (best < g2 * (1 - tol)) | (mg > g2 * (1 + tol))) & (area > 0))
        else:
            total = sum(area.sum() for _, area, _ in errs)
            m2 = width * height * sum((area * mg).sum() for mg, area, _ in errs) / total
            if abs(m2 / ref.M_2 - 1) <= tol:
                break
            contrib = [area * np.abs(mg - ga.mean(axis=1)) for mg, area, ga in errs]
            allc = np.sort(np.concatenate(contrib))[::-1]
            cut = allc[np.searchsorted(np.cumsum(allc), 0.5 * allc.sum())]
            marks = [c >= cut for c in contrib]
        if n_faces >= max_faces or not any(m.any() for m in marks):
            break
        state = [
            (k, *_bisect_marked(pts, tris, br, mark, sphere_map.placements[k].linear))
            if mark.any() else (k, pts, tris, br)
            for (k, pts, tris, br), mark in zip(state, marks)
        ]  # fmt: skip
    return _assemble(sphere_map, state, texture_height, f"sphere:{sphere_map.name}@adaptive{tol:g}")


# --------------------------------------------------------------------------- export


def texture_image(sphere_map, size):
    """An RGB image of the packed texture: a 15° latitude/longitude checker, tinted per piece.

    Unused texture space is dark grey.  Returns an ``(H, W, 3)`` uint8 array.

    Examples
    --------
    >>> from sphere.cylindrical import plane_chart
    >>> texture_image(plane_chart(), (8, 4)).shape
    (4, 8, 3)
    """
    w, h = size
    s, t = np.meshgrid((np.arange(w) + 0.5) / w, (np.arange(h) + 0.5) / h)
    tex = np.stack([s.ravel(), 1 - t.ravel()], axis=1)  # image rows go down, v goes up
    xyz, which = sphere_map.to_sphere(tex)
    img = np.full((len(tex), 3), 40, dtype=np.uint8)
    ok = which >= 0
    lat = np.degrees(np.arcsin(np.clip(xyz[ok, 2], -1, 1)))
    lon = np.degrees(np.arctan2(xyz[ok, 1], xyz[ok, 0]))
    checker = ((np.floor(lat / 15) + np.floor(lon / 15)) % 2).astype(bool)
    palette = np.array([[230, 120, 90], [90, 160, 230], [120, 200, 120], [220, 200, 90]])
    base = palette[which[ok] % len(palette)]
    img[ok] = np.where(checker[:, None], base, 255 - (255 - base) // 3)
    return img.reshape(h, w, 3)


#: the meshes ``python -m sphere.tessellate --write DIR`` writes: (map name, level)
SAMPLE_MESHES = (
    ("polar-capped-stretch-invariant", 16),
    ("polar-capped-hexagonal", 16),
    ("cube", 12),
    ("latlong", 24),
    ("dual-equidistant", 16),
    ("ldea", 16),
)


def write_samples(directory, samples=SAMPLE_MESHES, image_height=256):
    """Write tessellated spheres as ``sphere-<map>.obj`` + ``.mtl`` + ``.png`` and return their figures.

    The PNG (:func:`texture_image`, ``image_height`` texels high, the width
    from the packing's aspect) is what tells a loader the texture size; the
    OBJ and MTL are written by :func:`sampeff.io.save_mesh`.

    Returns
    -------
    list of dict
        Per mesh: file names, level, faces, texture size, the analytic
        figures and the mesh's (``sampeff.score`` with that texture size).
    """
    import io

    from PIL import Image

    from sampeff.io import save_mesh, write_atomic
    from sampeff.mesh import Texture

    from .catalog import get_map

    os.makedirs(directory, exist_ok=True)
    out = []
    for name, level in samples:
        m = get_map(name)
        size = m.texture_size(image_height)
        stem = f"sphere-{name}"
        png = os.path.join(directory, f"{stem}.png")
        buf = io.BytesIO()
        Image.fromarray(texture_image(m, size)).save(buf, format="PNG", optimize=True)
        write_atomic(png, buf.getvalue())
        mesh = tessellate(m, level, texture_height=image_height)
        mesh = mesh.replace(textures=(Texture(m.name, png, size, (m.name,)),))
        save_mesh(mesh, os.path.join(directory, f"{stem}.obj"))
        fig = mesh_figures(mesh)
        ana = evaluate(m, 128)
        out.append({
            "map": name, "title": m.title, "level": level, "obj": f"{stem}.obj",
            "png": f"{stem}.png", "texture_size": size, "n_faces": mesh.n_faces,
            "n_vertices": mesh.n_vertices, "analytic_M_inf": ana.M_inf, "mesh_M_inf": fig["M_inf"],
            "analytic_M_2": ana.M_2, "mesh_M_2": fig["M_2"],
        })  # fmt: skip
    return out


def _main(argv=None):
    import argparse
    import json

    parser = argparse.ArgumentParser(
        prog="python -m sphere.tessellate", description="Write the sample tessellated spheres."
    )
    parser.add_argument("--write", metavar="DIR", required=True, help="output directory")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args(argv)
    rows = write_samples(args.write)
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for r in rows:
            print(f"{r['obj']:44s} level {r['level']:3d} {r['n_faces']:6d} faces  texture "
                  f"{r['texture_size'][0]}x{r['texture_size'][1]}  M_inf {r['mesh_M_inf']:.4f} "
                  f"(analytic {r['analytic_M_inf']:.4f})")  # fmt: skip
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(_main())
