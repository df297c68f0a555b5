"""Octahedral maps of the whole sphere onto one square (beyond the paper).

Both maps unfold the octahedron ``|x| + |y| + |z| = 1`` onto ``[−1, 1]²``:
the upper hemisphere is the diamond ``|u| + |v| ≤ 1`` and each lower octant
folds out into a corner triangle.  The square is therefore eight triangular
patches (quadrant × inside/outside the diamond), and the charts are smooth on
each patch only.

- **octahedral** (the "oct" unit-vector encoding; Cigolle et al. 2014):
  ``S = p/‖p‖`` with ``p = (u, v, 1 − |u| − |v|)`` inside the diamond and
  ``p = ((1 − |v|) sgn u, (1 − |u|) sgn v, 1 − |u| − |v|)`` outside.
  Inverse: ``p = x/‖x‖₁``, folded back where ``z < 0``.
- **concentric octahedral** (Clarberg 2008, "Fast equal-area mapping of the
  (hemi)sphere using SIMD"; pbrt-v4's ``EqualAreaSquareToSphere``): with
  ``r = 1 − |1 − |u| − |v||`` and ``φ = (π/4)((|v| − |u|)/r + 1)``,
  ``S = (sgn u cos φ · r√(2 − r²), sgn v sin φ · r√(2 − r²), ±(1 − r²))``.
  It is area-preserving (τ = π).

Patch ``2q + o`` is quadrant ``q`` (counter-clockwise from ``u, v ≥ 0``) and
``o = 1`` outside the diamond; the Jacobians below take the signs from the
patch, so creases are evaluated from both sides.
"""

from __future__ import annotations

import numpy as np

from .maps import Component, SphereMap, Triangles

__all__ = [
    "OCTANT_PATCHES",
    "octant_region",
    "octant_branch",
    "Octahedral",
    "ConcentricOctahedral",
    "octahedral_map",
    "concentric_octahedral_map",
]

_Q_SIGNS = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=np.float64)

#: the eight triangles (counter-clockwise) of the square, patch ``2q + outside``
OCTANT_PATCHES = np.array(
    [
        [[0, 0], [1, 0], [0, 1]], [[1, 0], [1, 1], [0, 1]],
        [[0, 0], [0, 1], [-1, 0]], [[0, 1], [-1, 1], [-1, 0]],
        [[0, 0], [-1, 0], [0, -1]], [[-1, 0], [-1, -1], [0, -1]],
        [[0, 0], [0, -1], [1, 0]], [[0, -1], [1, -1], [1, 0]],
    ],
    dtype=np.float64,
)  # fmt: skip


def octant_region():
    """``[−1, 1]²`` as the eight octant patches.

    Examples
    --------
    >>> octant_region().area
    4.0
    """
    return Triangles(OCTANT_PATCHES, np.arange(8))


def octant_branch(uv, branch=None):
    """Signs ``(sx, sy)`` and the outside flag of each point's patch.

    Examples
    --------
    >>> sx, sy, outside = octant_branch(np.array([[0.9, -0.8], [-0.1, 0.2]]))
    >>> sx.tolist(), sy.tolist(), outside.tolist()
    ([1.0, -1.0], [-1.0, 1.0], [True, False])
    """
    if branch is None:
        sx = np.where(uv[:, 0] >= 0, 1.0, -1.0)
        sy = np.where(uv[:, 1] >= 0, 1.0, -1.0)
        outside = np.abs(uv[:, 0]) + np.abs(uv[:, 1]) > 1
        return sx, sy, outside
    b = np.broadcast_to(np.asarray(branch, dtype=np.int64), (len(uv),))
    signs = _Q_SIGNS[b // 2]
    return signs[:, 0], signs[:, 1], (b % 2) == 1


def _sgn(t):
    return np.where(t >= 0, 1.0, -1.0)


class Octahedral(Component):
    """The octahedral unit-vector encoding on ``[−1, 1]²``.

    Examples
    --------
    >>> Octahedral().forward([[0.0, 0.0], [1.0, 1.0]]).round(12) + 0.0
    array([[ 0.,  0.,  1.],
           [ 0.,  0., -1.]])
    """

    def __init__(self, name="sphere"):
        super().__init__(name, octant_region())

    def _p(self, uv, branch):
        u, v = uv[:, 0], uv[:, 1]
        sx, sy, out = octant_branch(uv, branch)
        au, av = sx * u, sy * v
        z = 1 - au - av
        x = np.where(out, (1 - av) * sx, u)
        y = np.where(out, (1 - au) * sy, v)
        dp = np.zeros((len(uv), 3, 2))
        dp[:, 0, 0] = np.where(out, 0.0, 1.0)
        dp[:, 0, 1] = np.where(out, -sx * sy, 0.0)
        dp[:, 1, 0] = np.where(out, -sx * sy, 0.0)
        dp[:, 1, 1] = np.where(out, 0.0, 1.0)
        dp[:, 2, 0] = -sx
        dp[:, 2, 1] = -sy
        return np.stack([x, y, z], axis=1), dp

    def _forward(self, uv, branch):
        p, _ = self._p(uv, branch)
        return p / np.linalg.norm(p, axis=1, keepdims=True)

    def _jacobian(self, uv, branch):
        p, dp = self._p(uv, branch)
        w = np.linalg.norm(p, axis=1)
        n = p / w[:, None]
        proj = np.eye(3)[None] - n[:, :, None] * n[:, None, :]
        return proj @ dp / w[:, None, None]

    def _inverse(self, xyz):
        p = xyz / np.abs(xyz).sum(axis=1, keepdims=True)
        px, py, pz = p.T
        u = np.where(pz >= 0, px, (1 - np.abs(py)) * _sgn(px))
        v = np.where(pz >= 0, py, (1 - np.abs(px)) * _sgn(py))
        return np.stack([u, v], axis=1)

    def _owns(self, xyz):
        return np.ones(len(xyz), dtype=bool)


class ConcentricOctahedral(Component):
    """Clarberg's equal-area concentric octahedral map on ``[−1, 1]²``.

    Examples
    --------
    >>> c = ConcentricOctahedral()
    >>> c.forward([[0.5, 0.0]]).round(12)   # r = 1/2, φ = 0
    array([[0.66143783, 0.        , 0.75      ]])
    """

    def __init__(self, name="sphere"):
        super().__init__(name, octant_region())

    def _polar(self, uv, branch):
        sx, sy, out = octant_branch(uv, branch)
        au, av = sx * uv[:, 0], sy * uv[:, 1]
        r = np.where(out, 2 - au - av, au + av)
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.where(r > 0, (av - au) / np.where(r > 0, r, 1.0), 0.0)
        phi = np.pi / 4 * (t + 1)
        return sx, sy, out, r, t, phi

    def _forward(self, uv, branch):
        sx, sy, out, r, _, phi = self._polar(uv, branch)
        f = r * np.sqrt(np.clip(2 - r * r, 0.0, None))
        z = np.where(out, -1.0, 1.0) * (1 - r * r)
        return np.stack([sx * np.cos(phi) * f, sy * np.sin(phi) * f, z], axis=1)

    def _jacobian(self, uv, branch):
        sx, sy, out, r, t, phi = self._polar(uv, branch)
        sigma = np.where(out, -1.0, 1.0)
        dr = sigma  # dr/d|u| = dr/d|v|: +1 inside the diamond, -1 outside
        s2 = np.sqrt(np.clip(2 - r * r, 0.0, None))
        with np.errstate(divide="ignore", invalid="ignore"):
            fprime = (2 - 2 * r * r) / s2
        c, s = np.cos(phi), np.sin(phi)
        d_r = np.stack([sx * c * fprime, sy * s * fprime, -2 * sigma * r], axis=1)
        d_phi_f = np.stack([-sx * s * s2, sy * c * s2, np.zeros_like(r)], axis=1)  # (∂P/∂φ)/r
        # r ∂φ/∂|u| = (π/4)(−1 − t dr),  r ∂φ/∂|v| = (π/4)(1 − t dr)
        rphi_u = np.pi / 4 * (-1 - t * dr)
        rphi_v = np.pi / 4 * (1 - t * dr)
        jac = np.empty((len(uv), 3, 2))
        jac[:, :, 0] = (d_r * dr[:, None] + d_phi_f * rphi_u[:, None]) * sx[:, None]
        jac[:, :, 1] = (d_r * dr[:, None] + d_phi_f * rphi_v[:, None]) * sy[:, None]
        return jac

    def _inverse(self, xyz):
        x, y, z = xyz.T
        az = np.abs(z)
        rho2 = x * x + y * y
        r = np.sqrt(rho2 / (1 + az))  # √(1 − |z|) without cancellation
        phin = 2 / np.pi * np.arctan2(np.abs(y), np.abs(x))
        v = phin * r
        u = r - v
        lower = z < 0
        u, v = np.where(lower, 1 - v, u), np.where(lower, 1 - u, v)
        return np.stack([u * _sgn(x), v * _sgn(y)], axis=1)

    def _owns(self, xyz):
        return np.ones(len(xyz), dtype=bool)


def octahedral_map():
    """The octahedral encoding of the sphere (one square).

    Examples
    --------
    >>> octahedral_map().aspect
    1.0
    """
    return SphereMap(
        "octahedral", "Octahedral", [Octahedral()],
        notes="full-sphere octahedral encoding, p/|p| of the unfolded octahedron",
    )  # fmt: skip


def concentric_octahedral_map():
    """Clarberg's equal-area concentric octahedral map (one square).

    Examples
    --------
    >>> concentric_octahedral_map().name
    'clarberg'
    """
    return SphereMap(
        "clarberg", "Concentric octahedral (Clarberg)", [ConcentricOctahedral()],
        notes="equal-area octahedral layout with concentric rings (Clarberg 2008)",
    )  # fmt: skip
