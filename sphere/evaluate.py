"""Analytic evaluation of a spherical map: M_S (L∞), the L² requirement, minimum isotropy.

The Jacobian of every component is evaluated densely over its region (nodes
that include the region's boundary, corners and centre, then a local zoom
search around the worst samples), converted to **layout units** (the packed
texture rectangle, in which the components' texel densities are equalized),
and reduced with :mod:`sampeff.stretch` exactly as a mesh would be:

- ``M_inf = W H max Γ² / |det L|`` — the paper's sampling requirement ``M_S``
  for the packed texture ``W × H`` (DESIGN §2 ``M_inf``);
- ``M_2 = W H ∫ Γ² dA / ∫ dA / |det L|`` over the sphere (DESIGN §2 ``M_2``),
  by a quadrature of ``Γ² τ`` over the parameter regions;
- the same two with the bound ``λ1`` in place of Γ (``*_bound``);
- ``min_isotropy = min λ2/λ1``;
- ``M_components = Σ_c A_c Γ*_c²``: the paper's own convention, each
  component charged its embedding area ``A_c`` (bounding square of a disk,
  intrinsic area of a triangle) at its own worst-case stretch.  It equals
  ``M_inf`` whenever the packing wastes no texture (all Figure 1 maps except
  the conformal polar-capped one, whose caps and band differ in height);
- ``M_2_components``: ``M_2`` on the same domain, each component scaled as
  ``M_components`` scales it (its worst Γ brought to one common value):
  ``M_components · Σ_c ∫_c (Γ/Γ*_c)² dA / ∫ dA``, so ``M_2_components ≤
  M_components`` as ``M_2 ≤ M_inf`` (components of unbounded Γ*: the packed
  texture's own scales instead).

A Jacobian that is not finite at a sample (OpenGL's map at the antipode, the
cylindrical equal-area map at the poles) makes Γ infinite there: the
requirement is unbounded.  ``L`` is the sampling lattice in texel units
(``"rect"`` by default); with ``L`` the sample count is ``W H / |det L|``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from sampeff.lattice import lattice_bound_factor, sampling_lattice
from sampeff.stretch import singular_values, spectral_stretch

__all__ = [
    "Evaluation", "ComponentFigures", "evaluate", "evaluate_converged", "local_metrics",
    "largest_piece_samples",
]  # fmt: skip


@dataclass(frozen=True)
class ComponentFigures:
    """Worst-case figures of one component, in its own parameter units."""

    name: str
    #: max Γ over the component (world units per parameter unit)
    gamma_max: float
    #: max λ1 over the component
    lambda1_max: float
    min_isotropy: float
    #: the paper's domain area for this component (bounding square of a disk, ...)
    embedding_area: float
    #: intrinsic area of the parameter region
    region_area: float
    #: surface area the component covers
    area_3d: float
    #: where Γ is largest, parameter coordinates
    argmax: tuple[float, float]


@dataclass(frozen=True)
class Evaluation:
    """Sampling figures of a spherical map from dense analytic evaluation.

    All requirements are in world units² (unit sphere: surface area 4π).
    """

    map: str
    M_inf: float
    M_2: float
    M_inf_bound: float
    M_2_bound: float
    min_isotropy: float
    M_components: float
    M_components_bound: float
    #: M_2 and its λ1 bound on the components' own areas, scaled as M_components scales them
    M_2_components: float
    M_2_components_bound: float
    #: surface area covered (quadrature of τ); 4π for a map of the whole sphere
    area: float
    #: nodes per texture height used for the maxima (before the zoom search)
    density: int
    n_samples: int
    #: W / H of the packed texture
    aspect: float
    components: tuple[ComponentFigures, ...] = field(default_factory=tuple)

    @property
    def coverage(self) -> float:
        """Fraction of the sphere's area the map covers."""
        return self.area / (4 * np.pi)

    def as_dict(self) -> dict:
        out = asdict(self)
        out["coverage"] = self.coverage
        return out


def local_metrics(jacobian, lattice=None):
    """Γ, λ1 and isotropy of many Jacobians; non-finite Jacobians give Γ = λ1 = ∞.

    Parameters
    ----------
    jacobian : (n, 3, 2) float array
    lattice : {"rect", "hex"}, (2, 2) array-like or None

    Returns
    -------
    gamma, lambda1, isotropy : (n,) float64 arrays
        ``gamma`` is NaN where the Jacobian is finite but singular (a pole
        of the plane chart: the mapped lattice is one-dimensional there).

    Examples
    --------
    >>> g, l1, iso = local_metrics([[[2.0, 0.0], [0.0, 1.0], [0.0, 0.0]]])
    >>> g, l1, iso
    (array([2.]), array([2.]), array([0.5]))
    """
    jac = np.asarray(jacobian, dtype=np.float64)
    n = len(jac)
    finite = np.isfinite(jac).all(axis=(1, 2))
    gamma = np.full(n, np.inf)
    lam1 = np.full(n, np.inf)
    iso = np.full(n, np.nan)
    if finite.any():
        jf = jac[finite]
        sig = singular_values(jf)
        with np.errstate(divide="ignore", invalid="ignore"):
            gamma[finite] = spectral_stretch(jf, lattice)
            iso[finite] = np.where(sig[:, 0] > 0, sig[:, 1] / sig[:, 0], np.nan)
        lam1[finite] = sig[:, 0]
    iso[~finite] = 0.0
    return gamma, lam1, iso


def _cross_norm(jac):
    return np.linalg.norm(np.cross(jac[:, :, 0], jac[:, :, 1]), axis=1)


class _Extremum:
    """Running extremum of a quantity with its location."""

    def __init__(self, sign):
        self.sign = sign  # +1 max, -1 min
        self.value = -np.inf
        self.where = None

    def update(self, values, points, branches, placement):
        vals = self.sign * np.asarray(values)
        vals = np.where(np.isnan(vals), -np.inf, vals)
        if vals.size == 0:
            return
        k = int(np.argmax(vals))
        if vals[k] > self.value:
            self.value = float(vals[k])
            self.where = (placement, points[k].copy(), int(branches[k]))

    @property
    def result(self):
        return self.sign * self.value


def _zoom(fn, piece, x0, branch, h, rounds=18, shrink=0.35):
    """Local grid search for the maximum of ``fn`` around ``x0`` inside one patch."""
    offs = np.stack(np.meshgrid(np.linspace(-1, 1, 5), np.linspace(-1, 1, 5)), -1).reshape(-1, 2)
    best_x = np.asarray(x0, dtype=np.float64)
    best_f = fn(best_x[None], branch)[0]
    step = h
    for _ in range(rounds):
        cand = piece.clip(best_x + step * offs, branch)
        vals = fn(cand, branch)
        vals = np.where(np.isnan(vals), -np.inf, vals)
        k = int(np.argmax(vals))
        if vals[k] > best_f:
            best_f, best_x = vals[k], cand[k]
        step *= shrink
    return best_f, best_x


def evaluate(sphere_map, density=64, lattice=None, refine=True):
    """Dense analytic evaluation of a spherical map.

    Parameters
    ----------
    sphere_map : SphereMap
    density : int
        Nodes per texture height (every piece is sampled at the same spacing in
        texture space); the quadrature uses 2×2 Gauss points per cell.
    lattice : {"rect", "hex"}, (2, 2) array-like or None
        Sampling lattice in texel units.
    refine : bool
        Refine the extrema by a local zoom search around the worst node.

    Returns
    -------
    Evaluation

    Examples
    --------
    >>> from sphere.cylindrical import plane_chart
    >>> e = evaluate(plane_chart(), density=16)
    >>> round(e.M_inf, 6), round(e.M_2, 6), round(e.min_isotropy, 12), round(e.coverage, 6)
    (19.739209, 19.739209, 0.0, 1.0)
    """
    basis = sampling_lattice(lattice)
    det = abs(np.linalg.det(basis))
    bound = lattice_bound_factor(basis)
    width, height = sphere_map.size
    h_layout = height / int(density)
    comps = sphere_map.components

    g_ext = [_Extremum(+1) for _ in comps]
    l_ext = [_Extremum(+1) for _ in comps]
    i_ext = [_Extremum(-1) for _ in comps]
    area_c = np.zeros(len(comps))
    sums = np.zeros(3)  # ∫Γ²dA, ∫λ1²dA, ∫dA  (layout units)
    sums_c = np.zeros((len(comps), 2))  # ∫Γ²dA, ∫λ1²dA per component (layout units)
    n_samples = 0

    def layout_jac(pl, comp, pts, br):
        jac = comp.local_jacobian(pts, br)
        with np.errstate(invalid="ignore", over="ignore"):
            return jac, jac @ np.linalg.inv(pl.linear)

    for k, pl in enumerate(sphere_map.placements):
        comp = comps[pl.component]
        h = h_layout / pl.scale
        pts, br = pl.piece.nodes(h)
        _, jl = layout_jac(pl, comp, pts, br)
        gam, lam1, iso = local_metrics(jl, basis)
        n_samples += len(pts)
        c = pl.component
        g_ext[c].update(gam, pts, br, k)
        l_ext[c].update(lam1, pts, br, k)
        i_ext[c].update(iso, pts, br, k)

        qp, qw, qb = pl.piece.quadrature(h)
        jp, jl = layout_jac(pl, comp, qp, qb)
        gq, lq, _ = local_metrics(jl, basis)
        dA = qw * _cross_norm(jp)
        area_c[c] += dA.sum()
        with np.errstate(invalid="ignore"):
            piece = [np.nansum(gq**2 * dA), np.sum(lq**2 * dA)]
            sums += [*piece, dA.sum()]
            sums_c[c] += piece
        n_samples += len(qp)

    if refine:
        for exts, metric in ((g_ext, 0), (l_ext, 1), (i_ext, 2)):
            for ext in exts:
                if ext.where is None or not np.isfinite(ext.value):
                    continue
                k, x0, b = ext.where
                pl = sphere_map.placements[k]
                comp = comps[pl.component]

                def fn(pts, br, pl=pl, comp=comp, metric=metric, ext=ext):
                    _, jl = layout_jac(pl, comp, pts, np.full(len(pts), br))
                    m = local_metrics(jl, basis)[metric]
                    return ext.sign * m

                val, x = _zoom(fn, pl.piece, x0, b, h_layout / pl.scale)
                if val > ext.value:
                    ext.value, ext.where = float(val), (k, x, b)

    g_layout = max(e.result for e in g_ext)
    l_layout = max(e.result for e in l_ext)
    figures = []
    m_comp = m_comp_b = 0.0
    for c, comp in enumerate(comps):
        scale = sphere_map.scales[c]
        gmax = g_ext[c].result * scale
        lmax = l_ext[c].result * scale * bound
        region = comp.region
        m_comp += region.embedding_area * gmax**2 / det
        m_comp_b += region.embedding_area * lmax**2 / det
        where = g_ext[c].where[1] if g_ext[c].where is not None else (np.nan, np.nan)
        figures.append(
            ComponentFigures(
                name=comp.name, gamma_max=float(gmax), lambda1_max=float(lmax),
                min_isotropy=float(i_ext[c].result), embedding_area=float(region.embedding_area),
                region_area=float(region.area), area_3d=float(area_c[c]),
                argmax=(float(where[0]), float(where[1])),
            )  # fmt: skip
        )
    wh = width * height / det
    area = sums[2]
    m2_comp = _components_m2(
        [e.result for e in g_ext], sums_c[:, 0], comps, sphere_map.scales, det, area, 1.0
    )
    m2_comp_b = _components_m2(
        [e.result for e in l_ext], sums_c[:, 1], comps, sphere_map.scales, det, area, bound
    )
    return Evaluation(
        map=sphere_map.name,
        M_inf=float(wh * g_layout**2),
        M_2=float(wh * sums[0] / area),
        M_inf_bound=float(wh * (bound * l_layout) ** 2),
        M_2_bound=float(wh * bound**2 * sums[1] / area),
        min_isotropy=float(min(e.result for e in i_ext)),
        M_components=float(m_comp),
        M_components_bound=float(m_comp_b),
        M_2_components=float(m2_comp),
        M_2_components_bound=float(m2_comp_b),
        area=float(area),
        density=int(density),
        n_samples=int(n_samples),
        aspect=float(width / height),
        components=tuple(figures),
    )


def _components_m2(worst, integral, comps, scales, det, area, factor):
    """M_2 on the components' own areas (see the module notes).

    ``worst`` and ``integral`` are each component's largest stretch and ``∫ stretch² dA``
    in layout units; ``factor`` the lattice bound factor (1 for Γ).  Component ``c`` at
    scale ``s_c`` (layout units) takes ``A_c (scale_c s_c)²`` texels and has stretch
    ``stretch / s_c``: with ``s_c`` its worst stretch, the worst is one everywhere and
    ``Σ_c A_c (scale_c s_c)² · Σ_c ∫_c (stretch/s_c)² dA / ∫dA`` is at most the
    components' M; ``s_c = 1`` (the packed texture's scales) when a worst is unbounded.
    """
    worst = np.asarray(worst, dtype=np.float64)
    s = worst if np.all(np.isfinite(worst) & (worst > 0)) else np.ones(len(comps))
    texels = sum(c.region.embedding_area * (sc * w) ** 2 for c, sc, w in zip(comps, scales, s))
    with np.errstate(invalid="ignore", over="ignore"):
        return float(factor**2 * texels / det * np.sum(np.asarray(integral) / s**2) / area)


def largest_piece_samples(sphere_map, density):
    """Samples (nodes and quadrature points) of the map's largest piece at ``density``.

    :func:`evaluate` works one piece at a time, so this sets its memory: about
    400 bytes a sample (14 GB for the 35 million samples of the LDEA map at
    density 1581).  The count grows as ``density²``; a count at a modest density
    scaled by the square of the ratio slightly overestimates a finer one.

    Examples
    --------
    >>> from sphere.cylindrical import plane_chart
    >>> largest_piece_samples(plane_chart(), 16)   # 33 × 17 nodes + 4 × 32 × 16 Gauss points
    2609
    """
    h_layout = sphere_map.size[1] / int(density)
    counts = []
    for pl in sphere_map.placements:
        h = h_layout / pl.scale
        counts.append(len(pl.piece.nodes(h)[0]) + len(pl.piece.quadrature(h)[0]))
    return max(counts)


def evaluate_converged(sphere_map, densities=(32, 64), lattice=None):
    """Evaluations at increasing densities, to show the figures have converged.

    Returns
    -------
    list of Evaluation
        One per density; the last is the one to report, the relative change
        from the one before measures convergence.

    Examples
    --------
    >>> from sphere.azimuthal import azimuthal_map
    >>> a, b = evaluate_converged(azimuthal_map("stereographic"), (8, 16))
    >>> round(b.M_inf, 9), abs(b.M_2 - a.M_2) / b.M_2 < 1e-3
    (32.0, True)
    """
    return [evaluate(sphere_map, d, lattice=lattice) for d in densities]
