"""Cylindrical projections (paper Sec. 3.2, Figure 10): plane chart, equal area, Mercator.

    S(u, v) = (cos 2πu cos θ(v), sin 2πu cos θ(v), sin θ(v)),   u ∈ [−1/2, 1/2],

with latitude ``θ(v)``: ``2πv`` (plane chart = latitude/longitude),
``asin v`` (equal area), ``asin(tanh 2πv)`` (Mercator).  The Jacobian is

    S_u = 2π cos θ (−sin 2πu, cos 2πu, 0),   S_v = θ'(v) (−cos 2πu sin θ, −sin 2πu sin θ, cos θ),

orthogonal everywhere, so the exact lattice stretch Γ equals λ1 pointwise.

A component is a **band** of latitudes ``[lat0, lat1]``.  The full sphere needs
the band ``[−90°, 90°]``: finite for the plane chart (``v ∈ [−1/4, 1/4]``), of
unbounded stretch at the poles for the equal-area map (``λ1 = 1/cos θ``) and of
unbounded domain for Mercator, which therefore takes a cut-off latitude.

Inverse maps (Fig. 10): ``u = atan2(y, x)/(2π)``; ``v = asin(z)/(2π)``,
``z`` or ``atanh(z)/(2π)``, evaluated as ``atan2(z, ρ)/(2π)`` and
``asinh(z/ρ)/(2π)`` (same values, accurate near the poles).
"""

from __future__ import annotations

import numpy as np

from .maps import Component, Rect, SphereMap

__all__ = [
    "KINDS",
    "CylindricalBand",
    "band_map",
    "plane_chart",
    "equal_area",
    "mercator",
    "v_of_latitude",
    "requirement_theta",
    "WEB_MERCATOR_LATITUDE",
]

KINDS = ("plane", "equal_area", "mercator")
_TWO_PI = 2 * np.pi

#: cut-off latitude of Web Mercator, ``atan(sinh π)`` ≈ 85.05°: the map is then square
WEB_MERCATOR_LATITUDE = float(np.arctan(np.sinh(np.pi)))


def _check_kind(kind):
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {KINDS}, got {kind!r}")


def v_of_latitude(kind, lat):
    """Domain coordinate ``v(θ)`` of latitude ``θ`` (radians), Fig. 10.

    Examples
    --------
    >>> [round(float(v_of_latitude(k, np.pi / 4)), 6) for k in KINDS]
    [0.125, 0.707107, 0.140275]
    """
    _check_kind(kind)
    lat = np.asarray(lat, dtype=np.float64)
    if kind == "plane":
        return lat / _TWO_PI
    if kind == "equal_area":
        return np.sin(lat)
    with np.errstate(divide="ignore"):
        return np.arctanh(np.sin(lat)) / _TWO_PI


def requirement_theta(kind, theta):
    """Fig. 10's ``M_S(θ) = v(θ) λ1*(θ)²`` for the band from the equator to latitude ``θ``.

    Examples
    --------
    >>> round(float(requirement_theta("plane", np.pi / 2)), 4)   # hemisphere: π²
    9.8696
    """
    t = np.asarray(theta, dtype=np.float64)
    with np.errstate(divide="ignore"):
        if kind == "plane":
            return _TWO_PI * t
        if kind == "equal_area":
            return np.maximum(1 / np.cos(t) ** 2, 4 * np.pi**2) * np.sin(t)
        return _TWO_PI * np.arctanh(np.sin(t))


def _latitude_functions(kind, v):
    """``cos θ``, ``sin θ`` and ``θ'(v)``."""
    if kind == "plane":
        a = _TWO_PI * v
        return np.cos(a), np.sin(a), np.full_like(v, _TWO_PI)
    if kind == "equal_area":
        c = np.sqrt(np.clip(1 - v * v, 0.0, None))
        with np.errstate(divide="ignore"):
            return c, v, 1 / c
    a = _TWO_PI * v
    sech = 1 / np.cosh(a)
    return sech, np.tanh(a), _TWO_PI * sech


class CylindricalBand(Component):
    """A cylindrical chart of the latitudes ``[lat0, lat1]`` (radians).

    Parameters
    ----------
    kind : {"plane", "equal_area", "mercator"}
    lat0, lat1 : float
        Latitude range, ``−π/2 ≤ lat0 < lat1 ≤ π/2``.
    name : str, optional

    Examples
    --------
    >>> b = CylindricalBand("plane", -np.pi / 4, np.pi / 4)
    >>> b.region.bounds, round(b.gamma_max, 6)
    ((-0.5, 0.5, -0.125, 0.125), 6.283185)
    """

    def __init__(self, kind, lat0, lat1, name=None):
        _check_kind(kind)
        if not -np.pi / 2 <= lat0 < lat1 <= np.pi / 2:
            raise ValueError(
                f"latitudes: a band needs -90° <= lat0 < lat1 <= 90° (radians: ±pi/2), got "
                f"{np.degrees(lat0):.6g}°, {np.degrees(lat1):.6g}°"
            )
        v0, v1 = (float(v_of_latitude(kind, t)) for t in (lat0, lat1))
        if not (np.isfinite(v0) and np.isfinite(v1)):
            raise ValueError(
                f"a Mercator band reaching a pole needs an unbounded domain: its latitudes "
                f"{np.degrees(lat0):.6g}°, {np.degrees(lat1):.6g}° must stay off ±90° "
                "(in floating point, farther than about 1e-6°)"
            )
        self.kind = kind
        self.lat0, self.lat1 = float(lat0), float(lat1)
        super().__init__(name or kind, Rect(-0.5, 0.5, v0, v1), None, self._gamma_max())

    def _gamma_max(self):
        # λ1 = max(|S_u|, |S_v|), |S_u| = 2π cos θ, |S_v| = θ' cos-weighted per kind
        lat_lo = 0.0 if self.lat0 <= 0 <= self.lat1 else min(abs(self.lat0), abs(self.lat1))
        lat_hi = max(abs(self.lat0), abs(self.lat1))
        if self.kind == "plane":
            return _TWO_PI
        if self.kind == "mercator":
            return _TWO_PI * np.cos(lat_lo)
        if lat_hi >= np.pi / 2:
            return None  # unbounded at the pole
        return float(max(1 / np.cos(lat_hi), _TWO_PI * np.cos(lat_lo)))

    def _forward(self, uv, branch):
        c, s, _ = _latitude_functions(self.kind, uv[:, 1])
        a = _TWO_PI * uv[:, 0]
        return np.stack([np.cos(a) * c, np.sin(a) * c, s], axis=1)

    def _jacobian(self, uv, branch):
        c, s, dt = _latitude_functions(self.kind, uv[:, 1])
        a = _TWO_PI * uv[:, 0]
        ca, sa = np.cos(a), np.sin(a)
        jac = np.empty((len(uv), 3, 2))
        jac[:, 0, 0] = -_TWO_PI * sa * c
        jac[:, 1, 0] = _TWO_PI * ca * c
        jac[:, 2, 0] = 0.0
        with np.errstate(invalid="ignore"):
            jac[:, 0, 1] = -dt * ca * s
            jac[:, 1, 1] = -dt * sa * s
            jac[:, 2, 1] = dt * c
        return jac

    def _inverse(self, xyz):
        x, y, z = xyz.T
        rho = np.hypot(x, y)
        u = np.arctan2(y, x) / _TWO_PI
        u = np.where(u >= 0.5, u - 1.0, u)
        if self.kind == "plane":
            v = np.arctan2(z, rho) / _TWO_PI
        elif self.kind == "equal_area":
            v = z
        else:
            with np.errstate(divide="ignore"):
                v = np.arcsinh(z / rho) / _TWO_PI
        return np.stack([u, v], axis=1)

    def _owns(self, xyz):
        lat = np.arctan2(xyz[:, 2], np.hypot(xyz[:, 0], xyz[:, 1]))
        return (lat >= self.lat0 - 1e-15) & (lat <= self.lat1 + 1e-15)


def band_map(kind, lat0, lat1):
    """A one-band map of the latitudes ``[lat0, lat1]`` (for Fig. 10's ``M_S(θ)``).

    Examples
    --------
    >>> band_map("plane", 0.0, np.pi / 2).size[1] / band_map("plane", 0.0, np.pi / 2).size[0]
    0.25
    """
    band = CylindricalBand(kind, lat0, lat1)
    return SphereMap(
        f"{kind}-band", f"{kind} band [{np.degrees(lat0):.4g}°, {np.degrees(lat1):.4g}°]",
        [band], params={"lat0": float(lat0), "lat1": float(lat1)},
    )  # fmt: skip


def plane_chart():
    """Latitude/longitude (plane chart) map of the whole sphere, 2:1.

    Examples
    --------
    >>> plane_chart().aspect
    2.0
    """
    band = CylindricalBand("plane", -np.pi / 2, np.pi / 2, name="sphere")
    return SphereMap("latlong", "Lat/Long (plane chart)", [band])


def equal_area(max_latitude=np.pi / 2):
    """Cylindrical equal-area map up to ``max_latitude`` (full sphere: unbounded stretch).

    Examples
    --------
    >>> round(equal_area().aspect, 6)
    0.5
    """
    band = CylindricalBand("equal_area", -max_latitude, max_latitude, name="band")
    return SphereMap(
        "cyl-equal-area", "Cylindrical equal area", [band],
        params={"max_latitude": float(max_latitude)},
    )  # fmt: skip


def mercator(max_latitude=WEB_MERCATOR_LATITUDE):
    """Mercator map of the band ``|latitude| ≤ max_latitude`` (default: Web Mercator's 85.05°).

    Examples
    --------
    >>> round(mercator().aspect, 12)
    1.0
    """
    band = CylindricalBand("mercator", -max_latitude, max_latitude, name="band")
    return SphereMap(
        "mercator", f"Mercator (|lat| <= {np.degrees(max_latitude):.4g}°)", [band],
        params={"max_latitude": float(max_latitude)},
        notes="covers only the band |latitude| <= max_latitude",
    )  # fmt: skip
