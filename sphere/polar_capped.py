"""Polar-capped maps (paper Sec. 4): two azimuthal caps and a cylindrical equatorial band.

Three variants, each with the transition angle ``θ`` (from the pole, where
the cap meets the band) as a parameter:

- **stretch-invariant**: azimuthal equidistant caps (Γ* = π/2) and a plane
  chart band (Γ* = 2π).  ``M(θ) = 2 (4θ² + 2π(π/2 − θ))``, smallest at
  ``θ = 45°``: ``3π²/2 ≈ 14.80``.  The band's texels are 4× denser than the
  caps' so that the worst-case stretch is equal; caps ``1 × 1`` and band
  ``4 × 1`` then share their height: the 6:1 texture of Figure 15.
- **conformal**: stereographic caps (Γ* = 2) and a Mercator band (Γ* = 2π).
  ``M(θ) = 2 (16 tan²(θ/2) + π ln((1 + cos θ)/(1 − cos θ)))``, smallest at
  ``cos θ = (1 − π/16)/(1 + π/16)`` (47.8°): ``2π(1 + ln(16/π)) ≈ 16.51``.
- **hexagonal**: the stretch-invariant map with only its band reparameterized
  by the sampling matrix ``V = [[k, k/2], [0, 1]]``, ``k = 2√3/3``
  (:class:`~sphere.maps.Reparameterized`): the band's domain shrinks to
  ``[−1/(2k), 1/(2k)] × [v0, v1]`` with Γ unchanged (2π), so at ``θ = 45°``
  ``M = (3π²/2)(2/(3k) + 1/3) ≈ 13.48``.  The λ1 bound is *not* preserved:
  ``λ1 = 2√2 π`` at the equator, so the bound doubles the band's share.

Two optima.  Summing the components' own requirements (the paper's
convention, ``M_components``) the stretch-invariant map is best at 45°, the
conformal one at 47.8° and the hexagonal one at ``θ = π/(4k) = π√3/8 ≈ 38.97°``
with ``π²(√3 − 3/8) ≈ 13.39`` — not at the 45° the paper uses.  Packed into
one rectangle (caps and band in a row, the height is the tallest piece) every
variant whose pieces differ in height wastes texture: the packed optimum of
the two stretch-invariant variants is exactly 45°, where the heights agree.
:func:`optimal_transition` finds either optimum numerically.
"""

from __future__ import annotations

import numpy as np

from .azimuthal import SOUTH, AzimuthalCap
from .cylindrical import CylindricalBand
from .maps import Rect, Reparameterized, SphereMap

__all__ = [
    "VARIANTS",
    "K_HEX",
    "HEX_MATRIX",
    "CONFORMAL_THETA",
    "polar_capped",
    "requirement_closed_form",
    "optimal_transition",
]

VARIANTS = ("stretch-invariant", "conformal", "hexagonal")

#: k = 2√3/3, the density ratio of rectangular to hexagonal sampling (Sec. 2.3)
K_HEX = 2 * np.sqrt(3.0) / 3
#: the paper's hexagonal sampling matrix for the equatorial band (Sec. 4.3)
HEX_MATRIX = np.array([[K_HEX, K_HEX / 2], [0.0, 1.0]])
#: optimal transition of the conformal map, ``acos((1 − π/16)/(1 + π/16))``
CONFORMAL_THETA = float(np.arccos((1 - np.pi / 16) / (1 + np.pi / 16)))


def _check_variant(variant):
    if variant not in VARIANTS:
        raise ValueError(f"variant: expected one of {VARIANTS}, got {variant!r}")


def requirement_closed_form(variant, theta):
    """The paper's ``M_components(θ)`` for the whole sphere (twice the hemisphere's).

    Examples
    --------
    >>> round(float(requirement_closed_form("stretch-invariant", np.pi / 4)), 4)
    14.8044
    >>> round(float(requirement_closed_form("conformal", CONFORMAL_THETA)), 4)
    16.5113
    """
    _check_variant(variant)
    t = np.asarray(theta, dtype=np.float64)
    if variant == "conformal":
        c = np.cos(t)
        return 2 * (16 * np.tan(t / 2) ** 2 + np.pi * np.log((1 + c) / (1 - c)))
    band = 2 * np.pi * (np.pi / 2 - t)
    if variant == "hexagonal":
        band = band / K_HEX
    return 2 * (4 * t**2 + band)


def default_theta(variant):
    """The transition angle the paper uses (45°, or 47.8° for the conformal map)."""
    _check_variant(variant)
    return CONFORMAL_THETA if variant == "conformal" else np.pi / 4


def polar_capped(variant="stretch-invariant", theta=None):
    """A polar-capped map: north cap, equatorial band, south cap, packed N | E | S.

    Parameters
    ----------
    variant : {"stretch-invariant", "conformal", "hexagonal"}
    theta : float, optional
        Transition angle from the pole, radians (default: the paper's).

    Returns
    -------
    SphereMap

    Examples
    --------
    >>> m = polar_capped()
    >>> [c.name for c in m.components], m.aspect
    (['north', 'equator', 'south'], 6.0)
    >>> round(polar_capped("hexagonal").aspect, 6)   # 2 + 4/k
    5.464102
    """
    _check_variant(variant)
    theta = default_theta(variant) if theta is None else float(theta)
    if not 0 < theta < np.pi / 2:
        raise ValueError(
            f"theta: the transition angle must lie strictly between 0° and 90° from the pole "
            f"(0 < theta < pi/2 radians), got {np.degrees(theta):.6g}°"
        )
    if variant == "conformal" and np.cos(theta) >= 1.0:  # atanh(cos θ), the band, is infinite
        raise ValueError(
            f"theta: a conformal transition angle of {np.degrees(theta):.6g}° puts the Mercator "
            "band on the pole (an unbounded domain); take a larger angle"
        )
    cap_kind = "stereographic" if variant == "conformal" else "equidistant"
    band_kind = "mercator" if variant == "conformal" else "plane"
    north = AzimuthalCap(cap_kind, theta, name="north")
    south = AzimuthalCap(cap_kind, theta, frame=SOUTH, name="south")
    lat = np.pi / 2 - theta
    band = CylindricalBand(band_kind, -lat, lat, name="equator")
    if variant == "hexagonal":
        v0, v1 = band.region.v0, band.region.v1
        region = Rect(-0.5 / K_HEX, 0.5 / K_HEX, v0, v1)
        band = Reparameterized(
            band, HEX_MATRIX, region, period=1.0, gamma_max=band.gamma_max, name="equator"
        )
    deg = np.degrees(theta)
    title = {
        "stretch-invariant": "Polar-capped (stretch invariant)",
        "conformal": "Polar-capped (conformal)",
        "hexagonal": "Polar-capped (hexagonally reparameterized)",
    }[variant]
    return SphereMap(
        f"polar-capped-{variant}", title, [north, band, south],
        params={"theta": theta, "theta_deg": float(deg)},
        notes=f"{cap_kind} caps to {deg:.4g}° from the poles, {band_kind} band",
    )  # fmt: skip


def optimal_transition(variant, objective="components", density=12, bounds=(0.35, 1.2)):
    """Transition angle minimizing the evaluated requirement, found numerically.

    Parameters
    ----------
    variant : {"stretch-invariant", "conformal", "hexagonal"}
    objective : {"components", "packed"}
        ``"components"``: the paper's sum of component requirements
        (``Evaluation.M_components``); ``"packed"``: the requirement of the
        one-rectangle texture (``Evaluation.M_inf``).
    density : int
        Evaluation density (the maxima are found by zoom search, so a modest
        density suffices).
    bounds : (float, float)
        Search interval, radians.

    Returns
    -------
    theta : float
        Radians.
    requirement : float
        The minimized requirement.

    Examples
    --------
    >>> t, m = optimal_transition("stretch-invariant")
    >>> round(float(np.degrees(t)), 3), round(m, 3)
    (45.0, 14.804)
    """
    from scipy.optimize import minimize_scalar

    from .evaluate import evaluate

    if objective not in ("components", "packed"):
        raise ValueError(f"objective: expected 'components' or 'packed', got {objective!r}")
    attr = "M_components" if objective == "components" else "M_inf"

    def cost(t):
        return getattr(evaluate(polar_capped(variant, t), density=density), attr)

    res = minimize_scalar(cost, bounds=bounds, method="bounded", options={"xatol": 1e-7})
    return float(res.x), float(res.fun)
