"""The low-distortion area-preserving map of the paper (Sec. 3.4): sphere → unit square.

Its inverse (sphere → square) composes three area-preserving bijections:

1. each hemisphere → the unit disk by Lambert's azimuthal map, ``(x, y)/√(1 + |z|)``;
2. disk → half disk, ``(r, ψ) ↦ (r, ψ/2)``: the north hemisphere to the upper
   half (``φ ∈ [0, π)``), the south one to the lower half (``φ = π + ψ/2``);
3. the joined disk → the square ``[−1, 1]²`` by Shirley & Chiu's concentric map.

Both poles map to the centre of the square (the north pole from above, the
south pole from below), the equator to the square's boundary.  The south
hemisphere is the north construction rotated by π about the x axis, so the
map keeps its orientation; the paper's "roll halfway" (a cyclic shift of the
texture putting the poles on opposite edges) moves seams but changes no local
quantity, and is not applied.

The square is eight triangular patches (octants of the angle): the concentric
map has creases along the diagonals and the hemisphere seam along ``b = 0``.
Analytically its worst-case stretch is at the poles, along the axes:
``Γ* = π/√2`` (Lambert's ``√2`` times the concentric map's angular ``π/4``
doubled by the half-disk), so ``M_S = 4 Γ*² = 2π² ≈ 19.74`` — the paper's
"about 19.7" is exactly the plane chart's ``2π²``.  Along the diagonals at
the poles the map is sheared: there Γ < λ1, and the λ1 bound is far larger.
"""

from __future__ import annotations

import numpy as np

from .maps import Component, SphereMap, Triangles

__all__ = ["LDEA_PATCHES", "concentric_disk", "LowDistortionEqualArea", "ldea_map"]

#: octant patches of the square, counter-clockwise from the +u axis
LDEA_PATCHES = np.array(
    [
        [[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]],
        [[0, 0], [0, 1], [-1, 1]], [[0, 0], [-1, 1], [-1, 0]],
        [[0, 0], [-1, 0], [-1, -1]], [[0, 0], [-1, -1], [0, -1]],
        [[0, 0], [0, -1], [1, -1]], [[0, 0], [1, -1], [1, 0]],
    ],
    dtype=np.float64,
)  # fmt: skip
_REGION_OF_OCTANT = np.array([0, 1, 1, 2, 2, 3, 3, 0])  # Shirley-Chiu regions R1..R4 -> 0..3
_Q = np.pi / 4
_SOUTH = np.array([1.0, -1.0, -1.0])


def _octant(ab, branch):
    if branch is not None:
        return np.broadcast_to(np.asarray(branch, dtype=np.int64), (len(ab),)).copy()
    ang = np.mod(np.arctan2(ab[:, 1], ab[:, 0]), 2 * np.pi)
    return np.clip(np.floor(ang / _Q).astype(np.int64), 0, 7)


def concentric_disk(ab, branch=None):
    """Shirley–Chiu concentric map of ``[−1, 1]²`` to the unit disk, with its derivatives.

    Parameters
    ----------
    ab : (n, 2) float array
    branch : int or (n,) int array, optional
        Octant patch (see :data:`LDEA_PATCHES`); by default from the point.

    Returns
    -------
    r, phi : (n,) float64 arrays
        Polar coordinates, ``phi ∈ [0, 2π)``.
    dr, rdphi : (n, 2) float64 arrays
        Gradients of ``r`` and of ``r φ``'s angle part, ``r ∇φ`` (bounded at the centre).
    octant : (n,) int64 array

    Examples
    --------
    >>> r, phi, *_ = concentric_disk(np.array([[1.0, 1.0], [0.0, -0.5]]))
    >>> r.tolist(), (phi / np.pi).tolist()
    ([1.0, 0.5], [0.25, 1.5])
    """
    ab = np.asarray(ab, dtype=np.float64)
    a, b = ab[:, 0], ab[:, 1]
    octant = _octant(ab, branch)
    reg = _REGION_OF_OCTANT[octant]
    num = np.where(reg % 2 == 0, b, a)  # t = b/a in R1, R3; a/b in R2, R4
    den = np.where(reg % 2 == 0, a, b)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(den != 0, num / np.where(den != 0, den, 1.0), 0.0)
    r = np.choose(reg, [a, b, -a, -b])
    phi = _Q * np.choose(reg, [t, 2 - t, 4 + t, 6 - t])
    phi = np.where(octant == 7, phi + 2 * np.pi, phi)
    one, zero = np.ones_like(a), np.zeros_like(a)
    dr = np.stack([np.choose(reg, [one, zero, -one, zero]), np.choose(reg, [zero, one, zero, -one])], 1)
    rdphi = _Q * np.stack(
        [np.choose(reg, [-t, -one, t, one]), np.choose(reg, [one, t, -one, -t])], axis=1
    )
    return r, phi, dr, rdphi, octant


class LowDistortionEqualArea(Component):
    """The paper's low-distortion area-preserving chart on ``[−1, 1]²``.

    Examples
    --------
    >>> m = LowDistortionEqualArea()
    >>> m.forward([[0.0, 0.0], [0.0, -1e-300], [1.0, 0.0]]).round(12) + 0.0
    array([[ 0.,  0.,  1.],
           [ 0.,  0., -1.],
           [ 1.,  0.,  0.]])
    """

    def __init__(self, name="sphere"):
        super().__init__(name, Triangles(LDEA_PATCHES, np.arange(8)))

    @staticmethod
    def _hemisphere(octant, phi):
        north = octant < 4
        psi = np.where(north, 2 * phi, 2 * (phi - np.pi))
        flip = np.where(north[:, None], 1.0, _SOUTH[None, :])
        return psi, flip

    def _forward(self, uv, branch):
        r, phi, _, _, octant = concentric_disk(uv, branch)
        psi, flip = self._hemisphere(octant, phi)
        f = r * np.sqrt(np.clip(2 - r * r, 0.0, None))
        p = np.stack([f * np.cos(psi), f * np.sin(psi), 1 - r * r], axis=1)
        return p * flip

    def _jacobian(self, uv, branch):
        r, phi, dr, rdphi, octant = concentric_disk(uv, branch)
        psi, flip = self._hemisphere(octant, phi)
        s2 = np.sqrt(np.clip(2 - r * r, 0.0, None))
        c, s = np.cos(psi), np.sin(psi)
        with np.errstate(divide="ignore", invalid="ignore"):
            fp = (2 - 2 * r * r) / s2
        d_r = np.stack([fp * c, fp * s, -2 * r], axis=1)
        d_psi = 2 * s2[:, None] * np.stack([-s, c, np.zeros_like(s)], axis=1)  # (∂P/∂ψ)/r · dψ/dφ
        jac = d_r[:, :, None] * dr[:, None, :] + d_psi[:, :, None] * rdphi[:, None, :]
        return jac * flip[:, :, None]

    def _inverse(self, xyz):
        north = xyz[:, 2] >= 0
        q = np.where(north[:, None], xyz, xyz * _SOUTH)
        scale = 1 / np.sqrt(1 + q[:, 2])
        X, Y = q[:, 0] * scale, q[:, 1] * scale
        r = np.hypot(X, Y)
        psi = np.mod(np.arctan2(Y, X), 2 * np.pi)
        phi = np.where(north, psi / 2, psi / 2 + np.pi)
        k = phi / _Q  # in [0, 8)
        a = np.select(
            [k < 1, k < 3, k < 5, k < 7], [r, r * (2 - k), -r, -r * (6 - k)], default=r
        )
        b = np.select(
            [k < 1, k < 3, k < 5, k < 7], [r * k, r, -r * (k - 4), -r], default=r * (k - 8)
        )
        return np.stack([a, b], axis=1)

    def _owns(self, xyz):
        return np.ones(len(xyz), dtype=bool)


def ldea_map():
    """The low-distortion area-preserving map (one square).

    Examples
    --------
    >>> ldea_map().aspect
    1.0
    """
    return SphereMap(
        "ldea", "Low distortion area preserving", [LowDistortionEqualArea()],
        notes="Lambert hemispheres -> half disks -> Shirley-Chiu square; poles at the centre",
    )  # fmt: skip
