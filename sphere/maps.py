"""The spherical-map protocol: components, their parameter regions, and their packing.

A spherical map (Snyder & Mitchell, Sec. 2) is a set of **components**.  Each
component is a chart ``S(u, v)`` from a **region** of its own parameter plane
to the unit sphere, with its inverse (the texture-coordinate generation of the
paper's "inverse map" rows) and its analytic Jacobian.  A map packs its
components into one texture rectangle: every **placement** puts a piece of a
component's region into the texture with a similarity transform

    layout = origin + scale · R(rotation) · (uv − anchor)

where ``scale`` is the component's worst-case spectral stretch Γ* (parameter
units).  Then Γ measured in layout units is at most 1 on every component: the
texel densities equalize the components' worst-case stretch, as the paper does
for the 6:1 polar-capped layout.  Texture coordinates in ``[0, 1]²`` are
``layout / (W, H)`` for the layout rectangle ``W × H``.

Regions know how to sample themselves (nodes including their boundary, and a
quadrature) and how to triangulate themselves; a region can be a union of
triangular **patches** when the chart is only piecewise smooth (the concentric
and octahedral maps): each patch carries a ``branch`` id that selects the
formula, so creases are sampled from both sides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sampeff.geometry import uv_areas

__all__ = [
    "Region",
    "Rect",
    "Disk",
    "Sector",
    "Triangles",
    "Component",
    "Reparameterized",
    "Placement",
    "SphereMap",
    "pack_row",
    "pack_strip",
    "normalize",
]

_GL2 = np.array([0.5 - 0.5 / np.sqrt(3.0), 0.5 + 0.5 / np.sqrt(3.0)])  # 2-point Gauss, [0, 1]


def normalize(p):
    """Rows of ``p`` scaled to unit length.

    Examples
    --------
    >>> normalize([[3.0, 0.0, 4.0]])
    array([[0.6, 0. , 0.8]])
    """
    p = np.asarray(p, dtype=np.float64)
    return p / np.linalg.norm(p, axis=-1, keepdims=True)


# --------------------------------------------------------------------------- regions


class Region:
    """A closed region of a component's parameter plane.

    Subclasses provide ``bounds`` ``(u0, u1, v0, v1)``, ``area`` (intrinsic),
    ``embedding_area`` (what the paper charges: the bounding square of a disk,
    the intrinsic area of a triangle), and the sampling methods below.  ``h``
    is always a target spacing in parameter units.
    """

    bounds: tuple[float, float, float, float]
    area: float

    @property
    def embedding_area(self) -> float:
        u0, u1, v0, v1 = self.bounds
        return (u1 - u0) * (v1 - v0)

    def contains(self, uv, tol=1e-9):  # pragma: no cover - interface
        raise NotImplementedError

    def nodes(self, h):  # pragma: no cover - interface
        """Sample points covering the closed region (boundary included) and their branches."""
        raise NotImplementedError

    def quadrature(self, h):  # pragma: no cover - interface
        """Points, weights (summing to the area) and branches of a quadrature rule."""
        raise NotImplementedError

    def clip(self, uv, branch):  # pragma: no cover - interface
        """Project points into the closed patch ``branch`` (used by local maximum searches)."""
        raise NotImplementedError

    def tessellate(self, h, **hints):  # pragma: no cover - interface
        """Triangulate: ``(points (m, 2), triangles (t, 3), branch (m,))``, counter-clockwise.

        Vertices on a crease between patches are repeated, one per patch, with
        that patch's branch: where the chart is continuous they weld again in
        3D, where it is not (a seam) they stay apart.
        """
        raise NotImplementedError


def _grid_counts(length, h):
    return max(1, int(np.ceil(length / h - 1e-9)))


@dataclass(frozen=True)
class Rect(Region):
    """Axis-aligned rectangle ``[u0, u1] × [v0, v1]``.

    Examples
    --------
    >>> r = Rect(-0.5, 0.5, -0.25, 0.25)
    >>> r.area, r.nodes(0.25)[0].shape, round(float(r.quadrature(0.1)[1].sum()), 12)
    (0.5, (15, 2), 0.5)
    """

    u0: float
    u1: float
    v0: float
    v1: float

    @property
    def bounds(self):
        return (self.u0, self.u1, self.v0, self.v1)

    @property
    def area(self):
        return (self.u1 - self.u0) * (self.v1 - self.v0)

    def _axes(self, h):
        nu = _grid_counts(self.u1 - self.u0, h)
        nv = _grid_counts(self.v1 - self.v0, h)
        return np.linspace(self.u0, self.u1, nu + 1), np.linspace(self.v0, self.v1, nv + 1)

    def contains(self, uv, tol=1e-9):
        uv = np.asarray(uv, dtype=np.float64)
        u, v = uv[:, 0], uv[:, 1]
        return (
            (u >= self.u0 - tol) & (u <= self.u1 + tol) & (v >= self.v0 - tol) & (v <= self.v1 + tol)
        )

    def nodes(self, h):
        us, vs = self._axes(h)
        uu, vv = np.meshgrid(us, vs, indexing="ij")
        pts = np.stack([uu.ravel(), vv.ravel()], axis=1)
        return pts, np.zeros(len(pts), dtype=np.int64)

    def quadrature(self, h):
        us, vs = self._axes(h)
        du, dv = np.diff(us), np.diff(vs)
        qu = (us[:-1, None] + du[:, None] * _GL2).ravel()
        qv = (vs[:-1, None] + dv[:, None] * _GL2).ravel()
        wu = np.repeat(du / 2, 2)
        wv = np.repeat(dv / 2, 2)
        uu, vv = np.meshgrid(qu, qv, indexing="ij")
        w = np.outer(wu, wv).ravel()
        pts = np.stack([uu.ravel(), vv.ravel()], axis=1)
        return pts, w, np.zeros(len(pts), dtype=np.int64)

    def clip(self, uv, branch):
        uv = np.array(uv, dtype=np.float64)
        uv[:, 0] = np.clip(uv[:, 0], self.u0, self.u1)
        uv[:, 1] = np.clip(uv[:, 1], self.v0, self.v1)
        return uv

    def tessellate(self, h, surface=None, **hints):
        """Grid cells split into two triangles each.

        Every cell is split along its diagonal ``(i, j)–(i+1, j+1)``, or, when
        ``surface`` (a function of parameter points) is given, along the
        diagonal that is shorter on the surface (ties: the first one): a
        sheared chart then gets its near-equilateral triangles.
        """
        us, vs = self._axes(h)
        nu, nv = len(us), len(vs)
        uu, vv = np.meshgrid(us, vs, indexing="ij")
        pts = np.stack([uu.ravel(), vv.ravel()], axis=1)
        idx = np.arange(nu * nv).reshape(nu, nv)
        a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
        c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
        other = np.zeros(len(a), dtype=bool)
        if surface is not None:
            xyz = surface(pts)
            ac = np.linalg.norm(xyz[c] - xyz[a], axis=1)
            bd = np.linalg.norm(xyz[d] - xyz[b], axis=1)
            other = bd < ac * (1 - 1e-9)
        first = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
        second = np.concatenate([np.stack([a, b, d], 1), np.stack([b, c, d], 1)])
        tris = np.where(np.concatenate([other, other])[:, None], second, first)
        return pts, tris, np.zeros(len(pts), dtype=np.int64)


@dataclass(frozen=True)
class Disk(Region):
    """Disk of radius ``radius`` about the origin, embedded in its bounding square.

    The paper charges a disk domain the area ``4 r²`` of its bounding square
    (Sec. 3.1): texels must be indexed in a rectangle.

    Examples
    --------
    >>> d = Disk(1.0)
    >>> d.embedding_area, round(float(d.quadrature(0.05)[1].sum() / np.pi), 12)
    (4.0, 1.0)
    """

    radius: float

    @property
    def bounds(self):
        r = self.radius
        return (-r, r, -r, r)

    @property
    def area(self):
        return np.pi * self.radius**2

    def contains(self, uv, tol=1e-9):
        uv = np.asarray(uv, dtype=np.float64)
        return np.hypot(uv[:, 0], uv[:, 1]) <= self.radius * (1 + tol) + tol

    def nodes(self, h):
        m = _grid_counts(self.radius, h)
        radii = np.linspace(0.0, self.radius, m + 1)
        pts = [np.zeros((1, 2))]
        for r in radii[1:]:
            n = max(8, int(np.ceil(2 * np.pi * r / h)))
            phi = 2 * np.pi * np.arange(n) / n
            pts.append(r * np.stack([np.cos(phi), np.sin(phi)], axis=1))
        pts = np.concatenate(pts)
        return pts, np.zeros(len(pts), dtype=np.int64)

    def quadrature(self, h):
        m = _grid_counts(self.radius, h)
        edges = np.linspace(0.0, self.radius, m + 1)
        pts, ws = [], []
        for r0, r1 in zip(edges[:-1], edges[1:]):
            n = max(8, int(np.ceil(2 * np.pi * r1 / h)))
            phi = 2 * np.pi * (np.arange(n) + 0.5) / n
            for g in _GL2:
                r = r0 + g * (r1 - r0)
                pts.append(r * np.stack([np.cos(phi), np.sin(phi)], axis=1))
                ws.append(np.full(n, r * (r1 - r0) / 2 * 2 * np.pi / n))
        pts = np.concatenate(pts)
        return pts, np.concatenate(ws), np.zeros(len(pts), dtype=np.int64)

    def clip(self, uv, branch):
        uv = np.array(uv, dtype=np.float64)
        r = np.hypot(uv[:, 0], uv[:, 1])
        over = r > self.radius
        uv[over] *= (self.radius / r[over])[:, None]
        return uv

    def tessellate(self, h, boundary_angles=None, **hints):
        """Concentric rings zipped together; the centre is a vertex (the exact pole).

        ``boundary_angles`` fixes the outer ring (so it can share vertices with
        a neighbouring component); otherwise it has ``≈ 2πR/h`` equal steps.
        """
        m = _grid_counts(self.radius, h)
        if boundary_angles is None:
            n_out = max(8, int(round(2 * np.pi * self.radius / h)))
            outer = 2 * np.pi * np.arange(n_out) / n_out
        else:
            a = np.mod(np.asarray(boundary_angles, dtype=np.float64), 2 * np.pi)
            a[a > 2 * np.pi - 1e-12] = 0.0
            outer = np.unique(np.round(a, 12))
            n_out = len(outer)
        phase = outer[0]
        rings = []
        for i in range(1, m):
            n_i = max(6, int(round(n_out * i / m)))
            rings.append((self.radius * i / m, phase + 2 * np.pi * np.arange(n_i) / n_i))
        rings.append((self.radius, outer))
        pts = [np.zeros((1, 2))]
        starts, offset = [], 1
        for r, ang in rings:
            pts.append(r * np.stack([np.cos(ang), np.sin(ang)], axis=1))
            starts.append(offset)
            offset += len(ang)
        tris = []
        n1 = len(rings[0][1])
        i1 = starts[0] + np.arange(n1)
        tris.append(np.stack([np.zeros(n1, dtype=np.int64), i1, np.roll(i1, -1)], 1))
        for k in range(len(rings) - 1):
            tris.append(_zip_rings(rings[k][1], starts[k], rings[k + 1][1], starts[k + 1]))
        pts = np.concatenate(pts)
        return pts, np.concatenate(tris).astype(np.int64), np.zeros(len(pts), dtype=np.int64)


def _zip_rings(inner, i0, outer, o0):
    """Triangles between two closed rings of increasing angles (counter-clockwise)."""
    p, q = len(inner), len(outer)
    a = np.concatenate([inner, inner[:1] + 2 * np.pi])
    b = np.concatenate([outer, outer[:1] + 2 * np.pi])
    # align the starts: both rings begin at (nearly) the same angle by construction
    i = j = 0
    out = []
    while i < p or j < q:
        adv_inner = j >= q or (i < p and a[i + 1] < b[j + 1])
        if adv_inner:
            out.append((i0 + i % p, o0 + j % q, i0 + (i + 1) % p))
            i += 1
        else:
            out.append((i0 + i % p, o0 + j % q, o0 + (j + 1) % q))
            j += 1
    return np.array(out, dtype=np.int64)


@dataclass(frozen=True)
class Sector(Region):
    """Annular sector ``r1 ≤ r ≤ r2``, ``phi0 ≤ φ ≤ phi1`` about the origin.

    It is embedded in its tight bounding rectangle (the conic projection's
    "rectangular embedding", paper Fig. 14).

    Examples
    --------
    >>> s = Sector(1.0, 2.0, 0.0, np.pi / 2)
    >>> s.bounds, round(s.area, 12) == round(3 * np.pi / 4, 12)
    ((0.0, 2.0, 0.0, 2.0), True)
    """

    r1: float
    r2: float
    phi0: float
    phi1: float

    @property
    def bounds(self):
        cand = [self.phi0, self.phi1]
        k = np.arange(np.ceil(self.phi0 / (np.pi / 2)), np.floor(self.phi1 / (np.pi / 2)) + 1)
        cand += list(k * np.pi / 2)
        phi = np.array(cand)
        pts = np.concatenate([r * np.stack([np.cos(phi), np.sin(phi)], 1) for r in (self.r1, self.r2)])
        pts = np.where(np.abs(pts) < 1e-15, 0.0, pts)
        return (
            float(pts[:, 0].min()), float(pts[:, 0].max()),
            float(pts[:, 1].min()), float(pts[:, 1].max()),
        )  # fmt: skip

    @property
    def area(self):
        return 0.5 * (self.phi1 - self.phi0) * (self.r2**2 - self.r1**2)

    def contains(self, uv, tol=1e-9):
        uv = np.asarray(uv, dtype=np.float64)
        r = np.hypot(uv[:, 0], uv[:, 1])
        phi = self._angle(uv)
        return (
            (r >= self.r1 - tol) & (r <= self.r2 + tol)
            & (phi >= self.phi0 - tol) & (phi <= self.phi1 + tol)
        )  # fmt: skip

    def _angle(self, uv):
        mid = 0.5 * (self.phi0 + self.phi1)
        phi = np.arctan2(uv[:, 1], uv[:, 0])
        return mid + np.mod(phi - mid + np.pi, 2 * np.pi) - np.pi

    def _polar(self, h):
        m = _grid_counts(self.r2 - self.r1, h)
        return np.linspace(self.r1, self.r2, m + 1)

    def nodes(self, h):
        pts = []
        for r in self._polar(h):
            n = _grid_counts(max(r, 1e-300) * (self.phi1 - self.phi0), h)
            phi = np.linspace(self.phi0, self.phi1, n + 1)
            pts.append(r * np.stack([np.cos(phi), np.sin(phi)], axis=1))
        pts = np.concatenate(pts)
        return pts, np.zeros(len(pts), dtype=np.int64)

    def quadrature(self, h):
        edges = self._polar(h)
        pts, ws = [], []
        dphi_total = self.phi1 - self.phi0
        for r0, r1 in zip(edges[:-1], edges[1:]):
            n = _grid_counts(r1 * dphi_total, h)
            pe = np.linspace(self.phi0, self.phi1, n + 1)
            phi = (pe[:-1, None] + np.diff(pe)[:, None] * _GL2).ravel()
            wphi = np.full(2 * n, dphi_total / n / 2)
            for g in _GL2:
                r = r0 + g * (r1 - r0)
                pts.append(r * np.stack([np.cos(phi), np.sin(phi)], axis=1))
                ws.append(wphi * r * (r1 - r0) / 2)
        pts = np.concatenate(pts)
        return pts, np.concatenate(ws), np.zeros(len(pts), dtype=np.int64)

    def clip(self, uv, branch):
        uv = np.asarray(uv, dtype=np.float64)
        r = np.clip(np.hypot(uv[:, 0], uv[:, 1]), self.r1, self.r2)
        phi = np.clip(self._angle(uv), self.phi0, self.phi1)
        return r[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)

    def tessellate(self, h, **hints):
        radii = self._polar(h)
        n = max(_grid_counts(self.r2 * (self.phi1 - self.phi0), h), 1)
        phi = np.linspace(self.phi0, self.phi1, n + 1)
        rr, pp = np.meshgrid(radii, phi, indexing="ij")
        pts = np.stack([(rr * np.cos(pp)).ravel(), (rr * np.sin(pp)).ravel()], axis=1)
        idx = np.arange(rr.size).reshape(rr.shape)
        a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
        c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
        tris = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
        return pts, tris, np.zeros(len(pts), dtype=np.int64)


class Triangles(Region):
    """Union of triangular patches, each with the ``branch`` id of its formula.

    A single triangle is a region of its own (a gnomonic face of a
    tetrahedron); a pentagon is the fan of five; a piecewise chart (concentric
    or octahedral maps of the square) lists its smooth pieces.  The paper
    charges triangles their intrinsic area ("triangular sampling arrays").

    Parameters
    ----------
    triangles : (n, 3, 2) array-like
        Corners of each patch, counter-clockwise.
    branches : (n,) int array-like, optional
        Formula id of each patch (default ``0`` for all).

    Examples
    --------
    >>> t = Triangles([[[0, 0], [1, 0], [0, 1]]])
    >>> t.area, t.embedding_area, t.nodes(0.5)[0].shape
    (0.5, 0.5, (10, 2))
    """

    def __init__(self, triangles, branches=None):
        tri = np.array(triangles, dtype=np.float64).reshape(-1, 3, 2)
        self.triangles = tri
        self.branches = (
            np.zeros(len(tri), dtype=np.int64)
            if branches is None
            else np.asarray(branches, dtype=np.int64).reshape(len(tri))
        )
        self._areas = uv_areas(tri.reshape(-1, 2), np.arange(3 * len(tri)).reshape(-1, 3))
        if (self._areas <= 0).any():
            raise ValueError("Triangles: patches must be counter-clockwise with positive area")

    def __repr__(self):
        return f"Triangles({len(self.triangles)} patches)"

    @property
    def bounds(self):
        p = self.triangles.reshape(-1, 2)
        return (float(p[:, 0].min()), float(p[:, 0].max()), float(p[:, 1].min()), float(p[:, 1].max()))

    @property
    def area(self):
        return float(self._areas.sum())

    @property
    def embedding_area(self):
        return self.area

    def _bary(self, uv, k):
        t = self.triangles[k]
        e1, e2 = t[1] - t[0], t[2] - t[0]
        d = np.asarray(uv) - t[0]
        det = e1[0] * e2[1] - e1[1] * e2[0]
        b1 = (d[:, 0] * e2[1] - d[:, 1] * e2[0]) / det
        b2 = (e1[0] * d[:, 1] - e1[1] * d[:, 0]) / det
        return 1 - b1 - b2, b1, b2

    def patch_of(self, uv, tol=1e-9):
        """Index of the first patch containing each point (``-1`` outside)."""
        uv = np.asarray(uv, dtype=np.float64)
        out = np.full(len(uv), -1, dtype=np.int64)
        for k in range(len(self.triangles)):
            b0, b1, b2 = self._bary(uv, k)
            inside = (out < 0) & (b0 >= -tol) & (b1 >= -tol) & (b2 >= -tol)
            out[inside] = k
        return out

    def contains(self, uv, tol=1e-9):
        return self.patch_of(uv, tol) >= 0

    def _subdivisions(self, h):
        t = self.triangles
        edges = np.linalg.norm(t - np.roll(t, 1, axis=1), axis=2)
        return _grid_counts(edges.max(), h)

    @staticmethod
    def _lattice(n):
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = i + j <= n
        return i[keep], j[keep]

    def nodes(self, h):
        n = self._subdivisions(h)
        i, j = self._lattice(n)
        pts, br = [], []
        for t, b in zip(self.triangles, self.branches):
            p = t[0] + np.outer(i / n, t[1] - t[0]) + np.outer(j / n, t[2] - t[0])
            pts.append(p)
            br.append(np.full(len(p), b))
        return np.concatenate(pts), np.concatenate(br)

    def _subtriangles(self, n):
        i, j = self._lattice(n)
        index = -np.ones((n + 1, n + 1), dtype=np.int64)
        index[i, j] = np.arange(len(i))
        ui, uj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        up = ui + uj <= n - 1
        a, b, c = index[ui[up], uj[up]], index[ui[up] + 1, uj[up]], index[ui[up], uj[up] + 1]
        tris = [np.stack([a, b, c], 1)]
        dn = ui + uj <= n - 2
        a, b = index[ui[dn] + 1, uj[dn]], index[ui[dn] + 1, uj[dn] + 1]
        c = index[ui[dn], uj[dn] + 1]
        tris.append(np.stack([a, b, c], 1))
        return i, j, np.concatenate(tris)

    def quadrature(self, h):
        n = self._subdivisions(h)
        i, j, sub = self._subtriangles(n)
        rule = np.array([[2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]])
        pts, ws, br = [], [], []
        for t, b, area in zip(self.triangles, self.branches, self._areas):
            p = t[0] + np.outer(i / n, t[1] - t[0]) + np.outer(j / n, t[2] - t[0])
            corners = p[sub]  # (m, 3, 2)
            q = np.einsum("kc,mcd->mkd", rule, corners).reshape(-1, 2)
            pts.append(q)
            ws.append(np.full(len(q), area / n**2 / 3))
            br.append(np.full(len(q), b))
        return np.concatenate(pts), np.concatenate(ws), np.concatenate(br)

    def clip(self, uv, branch):
        uv = np.asarray(uv, dtype=np.float64)
        out = uv.copy()
        best = np.full(len(uv), np.inf)
        branch = np.broadcast_to(np.asarray(branch), (len(uv),))
        # nearest clamped-barycentric projection onto the patches of each point's branch
        for k, t in enumerate(self.triangles):
            sel = np.flatnonzero(branch == self.branches[k])
            if sel.size == 0:
                continue
            b0, b1, b2 = (np.clip(x, 0, None) for x in self._bary(uv[sel], k))
            s = b0 + b1 + b2
            proj = (b0[:, None] * t[0] + b1[:, None] * t[1] + b2[:, None] * t[2]) / s[:, None]
            dist = np.linalg.norm(proj - uv[sel], axis=1)
            better = dist < best[sel]
            best[sel[better]] = dist[better]
            out[sel[better]] = proj[better]
        return out

    def tessellate(self, h, **hints):
        n = self._subdivisions(h)
        i, j, sub = self._subtriangles(n)
        pts, tris, br, offset = [], [], [], 0
        for t, b in zip(self.triangles, self.branches):
            pts.append(t[0] + np.outer(i / n, t[1] - t[0]) + np.outer(j / n, t[2] - t[0]))
            tris.append(sub + offset)
            br.append(np.full(len(i), b))
            offset += len(i)
        return np.concatenate(pts), np.concatenate(tris), np.concatenate(br)


# --------------------------------------------------------------------------- components


class Component:
    """One chart of a spherical map: ``S(u, v)`` on a parameter region.

    Subclasses implement the chart in a local frame (``_forward``,
    ``_jacobian``, ``_inverse``, ``_owns``); ``frame`` rotates it into place
    (``world = frame @ local``), so the same code serves the north and south
    caps or the six faces of a cube.

    Parameters
    ----------
    name : str
    region : Region
        Parameter domain of the chart.
    frame : (3, 3) array-like, optional
        Proper rotation, local → world (identity by default).
    gamma_max : float or None
        Closed-form worst-case spectral stretch Γ* on the region, in world
        units per parameter unit (``None``: not known in closed form).
    """

    def __init__(self, name, region, frame=None, gamma_max=None):
        self.name = name
        self.region = region
        self.frame = np.eye(3) if frame is None else np.asarray(frame, dtype=np.float64)
        self.gamma_max = gamma_max

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}, {self.region!r})"

    # local chart, implemented by subclasses
    def _forward(self, uv, branch):  # pragma: no cover - interface
        raise NotImplementedError

    def _jacobian(self, uv, branch):  # pragma: no cover - interface
        raise NotImplementedError

    def _inverse(self, xyz):  # pragma: no cover - interface
        raise NotImplementedError

    def _owns(self, xyz):  # pragma: no cover - interface
        raise NotImplementedError

    # world versions
    def forward(self, uv, branch=None):
        """Points ``S(u, v)`` on the unit sphere, ``(n, 3)``."""
        uv = np.atleast_2d(np.asarray(uv, dtype=np.float64))
        return self._forward(uv, branch) @ self.frame.T

    def jacobian(self, uv, branch=None):
        """Analytic Jacobian ``[S_u, S_v]``, ``(n, 3, 2)``, in world coordinates."""
        uv = np.atleast_2d(np.asarray(uv, dtype=np.float64))
        return np.einsum("ij,njk->nik", self.frame, self._jacobian(uv, branch))

    def local_jacobian(self, uv, branch=None):
        """Jacobian in the component's own frame (same singular values, cheaper)."""
        return self._jacobian(np.atleast_2d(np.asarray(uv, dtype=np.float64)), branch)

    def inverse(self, xyz):
        """Parameters ``(u, v)`` of sphere points (texture-coordinate generation)."""
        xyz = np.atleast_2d(np.asarray(xyz, dtype=np.float64))
        return self._inverse(xyz @ self.frame)

    def owns(self, xyz):
        """Mask of the sphere points this component is responsible for."""
        xyz = np.atleast_2d(np.asarray(xyz, dtype=np.float64))
        return self._owns(xyz @ self.frame)


# --------------------------------------------------------------------------- packing


@dataclass(frozen=True, eq=False)
class Placement:
    """A piece of a component's region, placed in the texture layout.

    ``layout = origin + scale · R(rotation) · (uv − anchor)``.
    """

    component: int
    piece: Region
    scale: float
    anchor: tuple[float, float]
    origin: tuple[float, float]
    rotation: float = 0.0

    @property
    def linear(self) -> np.ndarray:
        """The 2×2 matrix ``scale · R`` (parameter → layout)."""
        c, s = np.cos(self.rotation), np.sin(self.rotation)
        m = self.scale * np.array([[c, -s], [s, c]])
        return np.where(np.abs(m) < 1e-15 * self.scale, 0.0, m)

    def to_layout(self, uv):
        return (np.asarray(uv) - np.asarray(self.anchor)) @ self.linear.T + np.asarray(self.origin)

    def from_layout(self, xy):
        inv = np.linalg.inv(self.linear)
        return (np.asarray(xy) - np.asarray(self.origin)) @ inv.T + np.asarray(self.anchor)


def pack_row(pieces, scales):
    """Pieces side by side in their (scaled) bounding boxes, centred vertically.

    Parameters
    ----------
    pieces : sequence of (int, Region)
        Component index and the region piece to place.
    scales : sequence of float
        Layout units per parameter unit of each component.

    Returns
    -------
    placements : tuple of Placement
    size : (float, float)
        Width and height of the layout rectangle.

    Examples
    --------
    >>> pl, size = pack_row([(0, Rect(0, 1, 0, 1)), (1, Rect(0, 2, 0, 0.5))], [1.0, 2.0])
    >>> size, pl[1].origin
    ((5.0, 1.0), (1.0, 0.0))
    """
    dims = []
    for comp, region in pieces:
        u0, u1, v0, v1 = region.bounds
        dims.append(((u1 - u0) * scales[comp], (v1 - v0) * scales[comp], (u0, v0)))
    height = max(d[1] for d in dims)
    x, out = 0.0, []
    for (comp, region), (w, hgt, anchor) in zip(pieces, dims):
        out.append(Placement(comp, region, scales[comp], anchor, (x, (height - hgt) / 2)))
        x += w
    return tuple(out), (x, height)


def pack_strip(pieces, scales, rows=None, max_aspect=8.0):
    """Congruent isosceles triangles in strips of alternating up/down triangles.

    Each piece is a one-patch :class:`Triangles` whose first edge is the base
    and whose third corner is the apex.  A strip of ``m`` triangles with base
    ``b`` and height ``h`` fills a ``(m + 1) b / 2 × h`` rectangle, wasting one
    triangle.  Strips are stacked in ``rows`` rows (default: the fewest rows
    giving an aspect ratio of at most ``max_aspect``).

    Returns
    -------
    placements : tuple of Placement
    size : (float, float)

    Examples
    --------
    >>> s = np.sqrt(3) / 2
    >>> tri = Triangles([[[0, 0], [1, 0], [0.5, s]]])
    >>> pl, size = pack_strip([(0, tri)] * 4, [1.0])
    >>> np.round(size, 6).tolist(), [p.rotation for p in pl][:2]
    ([2.5, 0.866025], [0.0, 3.141592653589793])
    """
    n = len(pieces)
    geo = []
    for comp, region in pieces:
        p0, p1, p2 = region.triangles[0]
        base = p1 - p0
        b = np.linalg.norm(base)
        ang = float(-np.arctan2(base[1], base[0])) + 0.0
        c, s = np.cos(ang), np.sin(ang)
        apex = np.array([[c, -s], [s, c]]) @ (p2 - p0)
        geo.append((b * scales[comp], apex[1] * scales[comp], ang))
    b = max(g[0] for g in geo)
    h = max(g[1] for g in geo)
    if rows is None:
        rows = 1
        while rows < n and (np.ceil(n / rows) + 1) * b / 2 / (rows * h) > max_aspect:
            rows += 1
    per_row = int(np.ceil(n / rows))
    out = []
    for k, ((comp, region), (_, _, ang)) in enumerate(zip(pieces, geo)):
        row, slot = divmod(k, per_row)
        y0 = (rows - 1 - row) * h
        p0 = tuple(region.triangles[0][0])
        if slot % 2 == 0:
            out.append(Placement(comp, region, scales[comp], p0, (slot * b / 2, y0), ang + 0.0))
        else:
            origin = (slot * b / 2 + b, y0 + h)
            out.append(Placement(comp, region, scales[comp], p0, origin, ang + np.pi))
    return tuple(out), ((per_row + 1) * b / 2, rows * h)


# --------------------------------------------------------------------------- maps


class SphereMap:
    """A spherical map: components packed into one texture rectangle.

    Parameters
    ----------
    name : str
        Short identifier (``"cube"``, ``"latlong"``, ...).
    title : str
        Human-readable name, as in the paper's tables.
    components : sequence of Component
    pieces : sequence of (int, Region), optional
        What to place: default one piece per component (its whole region).
    layout : {"row", "strip"}
        Packing of the pieces (:func:`pack_row`, :func:`pack_strip`).
    scales : sequence of float, optional
        Layout units per parameter unit for each component.  Default: the
        components' closed-form ``gamma_max`` when all have one (equalizing
        their worst-case stretch), else 1 for all (congruent components).
    notes : str
        What a reader should know about conventions and parameters.
    params : dict
        The map's parameters (transition angle, cut-off latitude, ...).

    Examples
    --------
    >>> from sphere.cylindrical import plane_chart
    >>> m = plane_chart()
    >>> m.size, m.texture_size(256)
    ((6.283185307179586, 3.141592653589793), (512, 256))
    """

    def __init__(
        self, name, title, components, pieces=None, layout="row", scales=None, notes="",
        params=None, rows=None,
    ):  # fmt: skip
        self.name = name
        self.title = title
        self.components = tuple(components)
        self.notes = notes
        self.params = dict(params or {})
        if pieces is None:
            pieces = [(i, c.region) for i, c in enumerate(self.components)]
        if scales is None:
            if all(c.gamma_max is not None for c in self.components):
                scales = [float(c.gamma_max) for c in self.components]
            else:
                scales = [1.0] * len(self.components)
        self.scales = tuple(float(s) for s in scales)
        if layout == "row":
            self.placements, self.size = pack_row(pieces, self.scales)
        elif layout == "strip":
            self.placements, self.size = pack_strip(pieces, self.scales, rows=rows)
        else:
            raise ValueError(f"layout: expected 'row' or 'strip', got {layout!r}")
        self.size = (float(self.size[0]), float(self.size[1]))
        self.layout = layout

    def __repr__(self):
        return f"SphereMap({self.name!r}, {len(self.components)} components)"

    @property
    def aspect(self) -> float:
        """Width / height of the texture rectangle."""
        return float(self.size[0] / self.size[1])

    def texture_size(self, height=256):
        """Integer ``(W, H)`` texels with the layout's aspect ratio (W rounded)."""
        return (max(1, int(round(self.aspect * height))), int(height))

    def placement_of(self, comp_index, uv):
        """Index of the placement holding each parameter point of a component (-1: none)."""
        uv = np.asarray(uv, dtype=np.float64)
        out = np.full(len(uv), -1, dtype=np.int64)
        for k, p in enumerate(self.placements):
            if p.component != comp_index:
                continue
            free = out < 0
            if free.any():
                hit = p.piece.contains(uv[free])
                idx = np.flatnonzero(free)[hit]
                out[idx] = k
        return out

    def from_sphere(self, xyz):
        """Texture coordinates in ``[0, 1]²`` of unit vectors (NaN where not covered).

        Returns
        -------
        tex : (n, 2) float64 array
        placement : (n,) int64 array
            Which placement (piece) each point went to, ``-1`` if none.
        """
        xyz = np.atleast_2d(np.asarray(xyz, dtype=np.float64))
        tex = np.full((len(xyz), 2), np.nan)
        which = np.full(len(xyz), -1, dtype=np.int64)
        todo = np.ones(len(xyz), dtype=bool)
        for ci, comp in enumerate(self.components):
            idx = np.flatnonzero(todo)
            if idx.size == 0:
                break
            mine = idx[comp.owns(xyz[idx])]
            if mine.size == 0:
                continue
            uv = comp.inverse(xyz[mine])
            pl = self.placement_of(ci, uv)
            ok = pl >= 0
            for k in np.unique(pl[ok]):
                sel = pl == k
                tex[mine[sel]] = self.placements[k].to_layout(uv[sel]) / np.asarray(self.size)
                which[mine[sel]] = k
            todo[mine[ok]] = False
        return tex, which

    def to_sphere(self, tex):
        """Unit vectors of texture coordinates in ``[0, 1]²`` (NaN in unused texture space).

        Returns
        -------
        xyz : (n, 3) float64 array
        placement : (n,) int64 array
        """
        tex = np.atleast_2d(np.asarray(tex, dtype=np.float64))
        xy = tex * np.asarray(self.size)
        out = np.full((len(tex), 3), np.nan)
        which = np.full(len(tex), -1, dtype=np.int64)
        for k, p in enumerate(self.placements):
            free = np.flatnonzero(which < 0)
            if free.size == 0:
                break
            uv = p.from_layout(xy[free])
            hit = p.piece.contains(uv)
            idx = free[hit]
            if idx.size:
                out[idx] = self.components[p.component].forward(uv[hit])
                which[idx] = k
        return out, which


class Reparameterized(Component):
    """A chart read through a constant linear map: ``Ŝ(u, v) = S(V (u, v)ᵀ)`` (paper Sec. 4.3).

    Rectangular texels of ``Ŝ``'s domain are the lattice ``V`` in ``S``'s
    domain, so this is how a sampling matrix (the hexagonal ``[[k, k/2],
    [0, 1]]``) is applied to one component only.  If the base chart is
    periodic in ``u`` with period ``period``, the inverse wraps ``u`` into the
    new region's ``[u0, u0 + period / V[0, 0])``.

    Parameters
    ----------
    base : Component
    matrix : (2, 2) array-like
        ``V``; its first column must be along ``u`` when ``period`` is given.
    region : Region
        Domain of ``Ŝ``.
    period : float or None
        ``u`` period of the base chart (1 for a cylindrical band).
    gamma_max : float or None
        Worst-case spectral stretch of ``Ŝ`` (closed form), if known.
    name : str, optional
    """

    def __init__(self, base, matrix, region, period=None, gamma_max=None, name=None):
        self.base = base
        self.matrix = np.asarray(matrix, dtype=np.float64)
        self.inverse_matrix = np.linalg.inv(self.matrix)
        self.period = period
        super().__init__(name or base.name, region, base.frame, gamma_max)

    def _forward(self, uv, branch):
        return self.base._forward(uv @ self.matrix.T, branch)

    def _jacobian(self, uv, branch):
        return self.base._jacobian(uv @ self.matrix.T, branch) @ self.matrix

    def _inverse(self, xyz):
        uv = self.base._inverse(xyz) @ self.inverse_matrix.T
        if self.period is not None:
            p = self.period / self.matrix[0, 0]
            u0 = self.region.bounds[0]
            uv[:, 0] = u0 + np.mod(uv[:, 0] - u0, p)
        return uv

    def _owns(self, xyz):
        return self.base._owns(xyz)
