"""Azimuthal projections (paper Sec. 3.1, Figure 6): equidistant, gnomonic, stereographic, Lambert.

Every azimuthal chart has the form (paper eq. 5)

    S(u, v) = ((u/r) sin θ(r), (v/r) sin θ(r), cos θ(r)),   r = √(u² + v²),

about its pole (+z in the component's frame).  Writing ``s(r) = sin θ / r``,
the Jacobian is

    ∂(x, y)/∂(u, v) = s I + (s'/r) (u, v)ᵀ(u, v),   ∂z/∂(u, v) = −(sin θ θ'/r) (u, v),

and each kind below supplies ``s``, ``s'/r``, ``sin θ θ'/r`` and ``cos θ`` in
forms that stay accurate at the pole (series where needed).

A cap covering the angles ``[0, θ_max]`` from its pole is a :class:`~sphere.maps.Disk`
of radius ``r(θ_max)`` embedded in its bounding square.  Single maps cover the
sphere with one cap (``θ_max = π``: OpenGL's sphere map is the single Lambert
map); dual maps use two hemispheres.  A single gnomonic or stereographic map
would need an unbounded domain (``r(π) = ∞``) and is refused.

Inverse maps: the paper's rows (``u = x/z``, ``x/(1+z)``, ``x/√(1+z)``,
``x/f`` with ``f = (π/2) sinc(acos z)``) are evaluated here in the equivalent
form ``(u, v) = r(θ) (x, y)/ρ`` with ``θ = atan2(ρ, z)``, ``ρ = √(x² + y²)``,
which keeps full relative accuracy near both poles (``acos`` near 1 and
``1 + z`` near the antipode lose digits).
"""

from __future__ import annotations

import numpy as np

from .maps import Component, Disk, SphereMap

__all__ = [
    "KINDS",
    "AzimuthalCap",
    "azimuthal_map",
    "azimuthal_cap",
    "r_of_theta",
    "singular_values_theta",
    "requirement_theta",
    "paper_inverse",
    "SOUTH",
]

KINDS = ("equidistant", "gnomonic", "stereographic", "lambert")

#: frame of a south cap: rotation by π about the x axis (keeps orientation)
SOUTH = np.diag([1.0, -1.0, -1.0])

_HALF_PI = np.pi / 2


def _check_kind(kind):
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {KINDS}, got {kind!r}")


def r_of_theta(kind, theta):
    """Domain radius ``r(θ)`` of the parallel at angle ``θ`` from the pole (Fig. 6).

    Examples
    --------
    >>> [round(float(r_of_theta(k, np.pi / 2)), 12) for k in KINDS[:1] + KINDS[2:]]
    [1.0, 1.0, 1.0]
    """
    _check_kind(kind)
    theta = np.asarray(theta, dtype=np.float64)
    with np.errstate(divide="ignore", over="ignore"):
        if kind == "equidistant":
            return 2 * theta / np.pi
        if kind == "gnomonic":
            return np.where(theta < _HALF_PI, np.tan(np.minimum(theta, _HALF_PI)), np.inf)
        if kind == "stereographic":
            return np.where(theta < np.pi, np.tan(theta / 2), np.inf)
        return np.sqrt(2.0) * np.sin(theta / 2)  # √(1 − cos θ)


def singular_values_theta(kind, theta):
    """Closed-form Tissot axes ``(λ1, λ2)`` at angle ``θ`` from the pole (Fig. 6 rows).

    Examples
    --------
    >>> l1, l2 = singular_values_theta("equidistant", np.pi / 2)
    >>> round(float(l1), 6), round(float(l2 / l1), 6)   # isotropy 2/π at the equator
    (1.570796, 0.63662)
    """
    _check_kind(kind)
    t = np.asarray(theta, dtype=np.float64)
    c = np.cos(t)
    with np.errstate(divide="ignore"):
        if kind == "equidistant":
            return np.full_like(t, _HALF_PI), _HALF_PI * np.sinc(t / np.pi)
        if kind == "gnomonic":
            return c, c * c
        if kind == "stereographic":
            return 1 + c, 1 + c
        return 2 / np.sqrt(1 + c), np.sqrt(1 + c)


def requirement_theta(kind, theta):
    """Fig. 6's sampling requirement ``M_S(θ) = 4 r(θ)² λ1*(θ)²`` of a cap ``[0, θ]``.

    Examples
    --------
    >>> [round(float(requirement_theta(k, np.pi / 2)), 4) for k in ("equidistant", "lambert")]
    [9.8696, 16.0]
    """
    t = np.asarray(theta, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        return {
            "equidistant": 4 * t**2,
            "gnomonic": 4 * np.tan(t) ** 2,
            "stereographic": 16 * np.tan(t / 2) ** 2,
            "lambert": 16 * np.tan(t / 2) ** 2,
        }[kind]


def paper_inverse(kind, xyz):
    """The inverse-map row of Fig. 6, verbatim (for cross-checking :meth:`AzimuthalCap.inverse`).

    Examples
    --------
    >>> paper_inverse("gnomonic", [[0.0, 0.6, 0.8]])
    array([[0.  , 0.75]])
    """
    xyz = np.atleast_2d(np.asarray(xyz, dtype=np.float64))
    x, y, z = xyz.T
    if kind == "equidistant":
        f = _HALF_PI * np.sinc(np.arccos(z) / np.pi)
    elif kind == "gnomonic":
        f = z
    elif kind == "stereographic":
        f = 1 + z
    else:
        f = np.sqrt(1 + z)
    return np.stack([x / f, y / f], axis=1)


def _radial_functions(kind, r):
    """``s = sin θ / r``, ``q = s'/r``, ``p = sin θ θ'/r``, ``c = cos θ`` as functions of ``r``."""
    r2 = r * r
    if kind == "equidistant":
        x = _HALF_PI * r
        x2 = x * x
        small = x < 0.05
        xs = np.where(small, 1.0, x)
        g = np.where(
            small,
            -1 / 3 + x2 / 30 - x2**2 / 840 + x2**3 / 45360,
            (xs * np.cos(xs) - np.sin(xs)) / xs**3,
        )
        sinc = np.sinc(x / np.pi)
        return _HALF_PI * sinc, _HALF_PI**3 * g, _HALF_PI**2 * sinc, np.cos(x)
    if kind == "gnomonic":
        w = 1 + r2
        iw = 1 / np.sqrt(w)
        return iw, -iw / w, iw / w, iw
    if kind == "stereographic":
        w = 1 + r2
        return 2 / w, -4 / (w * w), 4 / (w * w), (1 - r2) / w
    t = np.clip(2 - r2, 0.0, None)
    with np.errstate(divide="ignore"):
        return np.sqrt(t), -1 / np.sqrt(t), np.full_like(r, 2.0), 1 - r2


class AzimuthalCap(Component):
    """An azimuthal chart covering the cap ``θ ≤ theta_max`` about its pole.

    Parameters
    ----------
    kind : {"equidistant", "gnomonic", "stereographic", "lambert"}
    theta_max : float
        Angular radius of the cap, radians (``π/2``: a hemisphere, ``π``: the sphere).
    frame : (3, 3) array-like, optional
        Rotation putting the pole in place (identity: north pole).
    name : str, optional

    Examples
    --------
    >>> cap = AzimuthalCap("stereographic", np.pi / 2)
    >>> round(cap.region.radius, 12), cap.gamma_max
    (1.0, 2.0)
    >>> cap.forward([[1.0, 0.0]]).round(12) + 0.0
    array([[1., 0., 0.]])
    """

    def __init__(self, kind, theta_max, frame=None, name=None):
        _check_kind(kind)
        radius = float(r_of_theta(kind, theta_max))
        if not np.isfinite(radius):
            raise ValueError(
                f"{kind} cap of angular radius {theta_max:.4g} rad needs an unbounded domain "
                "(its sampling requirement is infinite)"
            )
        self.kind = kind
        self.theta_max = float(theta_max)
        gamma = {
            "equidistant": _HALF_PI,
            "gnomonic": 1.0,
            "stereographic": 2.0,
            "lambert": float(2 / np.sqrt(1 + np.cos(theta_max))) if theta_max < np.pi else np.inf,
        }[kind]
        super().__init__(name or kind, Disk(radius), frame, gamma if np.isfinite(gamma) else None)

    def _forward(self, uv, branch):
        r = np.hypot(uv[:, 0], uv[:, 1])
        s, _, _, c = _radial_functions(self.kind, r)
        return np.stack([uv[:, 0] * s, uv[:, 1] * s, c], axis=1)

    def _jacobian(self, uv, branch):
        u, v = uv[:, 0], uv[:, 1]
        s, q, p, _ = _radial_functions(self.kind, np.hypot(u, v))
        with np.errstate(invalid="ignore"):
            jac = np.empty((len(uv), 3, 2))
            jac[:, 0, 0] = s + u * u * q
            jac[:, 0, 1] = u * v * q
            jac[:, 1, 0] = u * v * q
            jac[:, 1, 1] = s + v * v * q
            jac[:, 2, 0] = -p * u
            jac[:, 2, 1] = -p * v
        return jac

    def _inverse(self, xyz):
        x, y, z = xyz.T
        rho = np.hypot(x, y)
        theta = np.arctan2(rho, z)
        r = r_of_theta(self.kind, theta)
        with np.errstate(invalid="ignore", divide="ignore"):
            f = np.where(rho > 0, r / np.where(rho > 0, rho, 1.0), 0.0)
        return np.stack([x * f, y * f], axis=1)

    def _owns(self, xyz):
        return xyz[:, 2] >= np.cos(self.theta_max) - 1e-15


def azimuthal_cap(kind, theta_max):
    """A one-cap map covering ``[0, θ_max]`` (for Fig. 6's ``M_S(θ)`` and Fig. 7).

    Examples
    --------
    >>> azimuthal_cap("equidistant", np.pi / 4).size
    (1.5707963267948966, 1.5707963267948966)
    """
    cap = AzimuthalCap(kind, theta_max)
    return SphereMap(
        f"{kind}-cap", f"{kind.capitalize()} cap [0, {np.degrees(theta_max):.4g}°]", [cap],
        params={"theta_max": float(theta_max)},
    )  # fmt: skip


def azimuthal_map(kind, dual=True):
    """The dual (two hemispheres) or single (whole sphere) azimuthal map of a kind.

    Parameters
    ----------
    kind : {"equidistant", "gnomonic", "stereographic", "lambert"}
    dual : bool
        Two hemispherical caps side by side (2:1 texture) or one cap of angular
        radius π.  The single Lambert map is OpenGL's sphere map.

    Returns
    -------
    SphereMap

    Raises
    ------
    ValueError
        A single gnomonic or stereographic map (unbounded domain), or a dual
        gnomonic map (a gnomonic hemisphere is unbounded too).

    Examples
    --------
    >>> m = azimuthal_map("equidistant")
    >>> [c.name for c in m.components], m.aspect
    (['north', 'south'], 2.0)
    """
    _check_kind(kind)
    if dual:
        comps = [
            AzimuthalCap(kind, _HALF_PI, name="north"),
            AzimuthalCap(kind, _HALF_PI, frame=SOUTH, name="south"),
        ]
        return SphereMap(
            f"dual-{kind}", f"Dual {kind}", comps,
            notes="two hemispheres, each a disk of radius r(π/2) in its bounding square",
        )  # fmt: skip
    cap = AzimuthalCap(kind, np.pi, name="sphere")
    name = "opengl" if kind == "lambert" else f"single-{kind}"
    title = "OpenGL (single Lambert)" if kind == "lambert" else f"Single {kind}"
    return SphereMap(name, title, [cap], notes="one disk covering the whole sphere")
