"""Conic equidistant projection (paper Sec. 3.3, Figures 13–14).

A cone tangent to the sphere along the parallel at angle ``ρ`` from the pole
is unrolled isometrically onto an annular sector of angle ``φ* = 2π cos ρ``:

    S(u, v) = (cos λ sin θ, sin λ sin θ, cos θ),
    θ = r − (tan ρ − ρ),   λ = (φ − π/2) sec ρ,   (r, φ) the polar coordinates of (u, v).

(The paper writes ``λ = φ sec ρ`` with ``φ`` measured from the sector's
axis; here the sector is centred on the ``+v`` axis.)  Radially the map is
isometric; along parallels it stretches by ``sec ρ sin θ / r ≤ 1`` (tangent
line of ``sin`` at ``ρ``), so ``λ1 = 1`` everywhere: the map is
stretch-invariant.  A hemispherical cap is the sector ``r1 ≤ r ≤ r2`` with
``r1 = tan ρ − ρ`` (the pole) and ``r2 = tan ρ + π/2 − ρ`` (the equator).
Its intrinsic area is ``(π²/2)(2 sin ρ + (π/2 − 2ρ) cos ρ)``, smallest at
``ρ = 45°`` where it is ``π²√2/2 ≈ 6.98`` (the paper's number); the paper's
"rectangular embedding" (Fig. 14) uses the sector's bounding rectangle.

Inverse: ``θ = atan2(√(x² + y²), z)``, ``λ = atan2(y, x)``,
``(u, v) = (θ + r1) (cos φ, sin φ)`` with ``φ = π/2 + λ cos ρ``.
"""

from __future__ import annotations

import numpy as np

from .azimuthal import SOUTH
from .maps import Component, Sector, SphereMap

__all__ = ["ConicCap", "conic_equidistant", "intrinsic_requirement"]


def intrinsic_requirement(rho):
    """Intrinsic-area sampling requirement ``A Γ*²`` of a conic hemisphere (closed form).

    Examples
    --------
    >>> round(float(intrinsic_requirement(np.pi / 4)), 4), round(float(np.pi**2 * np.sqrt(2) / 2), 4)
    (6.9789, 6.9789)
    """
    rho = np.asarray(rho, dtype=np.float64)
    return np.pi**2 / 2 * (2 * np.sin(rho) + (np.pi / 2 - 2 * rho) * np.cos(rho))


class ConicCap(Component):
    """Conic equidistant chart of the cap ``θ ≤ theta_max`` with tangent parallel ``rho``.

    Parameters
    ----------
    rho : float
        Angle of the tangent parallel from the pole, ``0 < rho < π/2``.
    theta_max : float
        Angular radius of the cap (``π/2``: hemisphere).
    frame : (3, 3) array-like, optional
    name : str, optional

    Examples
    --------
    >>> cap = ConicCap(np.pi / 4)
    >>> round(cap.region.r1, 6), round(cap.region.r2, 6), cap.gamma_max
    (0.214602, 1.785398, 1.0)
    """

    def __init__(self, rho, theta_max=np.pi / 2, frame=None, name=None):
        if not 0 < rho < np.pi / 2:
            raise ValueError(
                f"rho: the tangent parallel must lie strictly between 0° and 90° from the pole "
                f"(0 < rho < pi/2 radians), got {np.degrees(rho):.6g}°"
            )
        self.rho = float(rho)
        self.theta_max = float(theta_max)
        self.r1 = float(np.tan(rho) - rho)
        self.cos_rho = float(np.cos(rho))
        half = np.pi * self.cos_rho
        region = Sector(self.r1, self.r1 + theta_max, np.pi / 2 - half, np.pi / 2 + half)
        super().__init__(name or "conic", region, frame, 1.0)

    def _angles(self, uv):
        r = np.hypot(uv[:, 0], uv[:, 1])
        phi = np.arctan2(uv[:, 1], uv[:, 0])
        phi = np.where(phi < -np.pi / 2, phi + 2 * np.pi, phi)  # continuous about +v
        return r, phi, r - self.r1, (phi - np.pi / 2) / self.cos_rho

    def _forward(self, uv, branch):
        _, _, theta, lam = self._angles(uv)
        st = np.sin(theta)
        return np.stack([np.cos(lam) * st, np.sin(lam) * st, np.cos(theta)], axis=1)

    def _jacobian(self, uv, branch):
        r, phi, theta, lam = self._angles(uv)
        st, ct, sl, cl = np.sin(theta), np.cos(theta), np.sin(lam), np.cos(lam)
        d_r = np.stack([cl * ct, sl * ct, -st], axis=1)
        d_phi = np.stack([-sl * st, cl * st, np.zeros_like(st)], axis=1) / self.cos_rho
        cp, sp = np.cos(phi), np.sin(phi)
        jac = np.empty((len(uv), 3, 2))
        jac[:, :, 0] = cp[:, None] * d_r - (sp / r)[:, None] * d_phi
        jac[:, :, 1] = sp[:, None] * d_r + (cp / r)[:, None] * d_phi
        return jac

    def _inverse(self, xyz):
        x, y, z = xyz.T
        theta = np.arctan2(np.hypot(x, y), z)
        phi = np.pi / 2 + np.arctan2(y, x) * self.cos_rho
        r = theta + self.r1
        return np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)

    def _owns(self, xyz):
        return xyz[:, 2] >= np.cos(self.theta_max) - 1e-15


def conic_equidistant(rho=np.pi / 4, dual=True):
    """Dual conic equidistant map (two hemispherical sectors), or one hemisphere.

    Parameters
    ----------
    rho : float
        Tangent parallel, angle from the pole.
    dual : bool
        Both hemispheres (a map of the sphere) or the northern one only.

    Examples
    --------
    >>> m = conic_equidistant(np.pi / 4)
    >>> [c.name for c in m.components], round(m.size[0] * m.size[1], 4)
    (['north', 'south'], 20.4736)
    """
    comps = [ConicCap(rho, name="north")]
    if dual:
        comps.append(ConicCap(rho, frame=SOUTH, name="south"))
    deg = np.degrees(rho)
    return SphereMap(
        f"conic-{deg:.4g}" if dual else f"conic-hemisphere-{deg:.4g}",
        f"{'Dual conic' if dual else 'Conic'} equidistant (rho = {deg:.4g}°)", comps,
        params={"rho": float(rho)},
        notes="each hemisphere is an annular sector in its bounding rectangle",
    )  # fmt: skip
