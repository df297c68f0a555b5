"""Named spherical maps: the paper's (Figure 1 and the platonic table) and a few later ones.

A name may carry the family's parameter in degrees after a colon:
``conic:30`` (tangent parallel ρ), ``mercator:80`` (cut-off latitude),
``polar-capped-conformal:46.5`` (transition angle), ``cyl-equal-area:70``.
:data:`PARAMETERS` gives each parameter's meaning and accepted range; a
value outside it, a parameter on a map that takes none, or an empty one
(``conic:``) is refused with a message in those terms (degrees, map name).

Examples
--------
>>> bool(get_map("conic:30").params["rho"] == np.radians(30))
True
>>> "cube" in map_names()
True
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .azimuthal import azimuthal_map
from .conic import conic_equidistant
from .cylindrical import equal_area, mercator, plane_chart
from .ldea import ldea_map
from .octahedral import concentric_octahedral_map, octahedral_map
from .polar_capped import polar_capped
from .polyhedral import equiangular_cube_map, gnomonic_set

__all__ = [
    "FIGURE1", "PLATONIC", "EXTRA", "PARAMETERS", "Parameter", "map_names", "get_map", "ALIASES",
]  # fmt: skip

#: Figure 1's maps, in the paper's order
FIGURE1 = (
    "opengl",
    "cube",
    "dual-stereographic",
    "latlong",
    "dual-equidistant",
    "ldea",
    "polar-capped-stretch-invariant",
    "polar-capped-conformal",
    "polar-capped-hexagonal",
)
#: the platonic gnomonic sets, in the paper's order
PLATONIC = (
    "gnomonic-tetrahedron",
    "cube",
    "gnomonic-octahedron",
    "gnomonic-dodecahedron",
    "gnomonic-icosahedron",
)
#: maps beyond the two tables (the paper's other projections and later maps)
EXTRA = (
    "dual-lambert",
    "single-equidistant",
    "cyl-equal-area",
    "mercator",
    "conic",
    "octahedral",
    "eac",
    "clarberg",
)

ALIASES = {
    "lat-long": "latlong",
    "plane-chart": "latlong",
    "cube-map": "cube",
    "hexahedron": "cube",
    "gnomonic-cube": "cube",
    "polar-capped": "polar-capped-stretch-invariant",
    "polar-capped-hex": "polar-capped-hexagonal",
    "equiangular-cube": "eac",
    "concentric-octahedral": "clarberg",
    "lambert": "opengl",
}

_FACTORIES = {
    "opengl": lambda p: azimuthal_map("lambert", dual=False),
    "single-equidistant": lambda p: azimuthal_map("equidistant", dual=False),
    "dual-equidistant": lambda p: azimuthal_map("equidistant"),
    "dual-stereographic": lambda p: azimuthal_map("stereographic"),
    "dual-lambert": lambda p: azimuthal_map("lambert"),
    "latlong": lambda p: plane_chart(),
    "cyl-equal-area": lambda p: equal_area(*p),
    "mercator": lambda p: mercator(*p),
    "conic": lambda p: conic_equidistant(*(p or [np.pi / 4])),
    "ldea": lambda p: ldea_map(),
    "polar-capped-stretch-invariant": lambda p: polar_capped("stretch-invariant", *p),
    "polar-capped-conformal": lambda p: polar_capped("conformal", *p),
    "polar-capped-hexagonal": lambda p: polar_capped("hexagonal", *p),
    "cube": lambda p: gnomonic_set("cube"),
    "gnomonic-tetrahedron": lambda p: gnomonic_set("tetrahedron"),
    "gnomonic-octahedron": lambda p: gnomonic_set("octahedron"),
    "gnomonic-dodecahedron": lambda p: gnomonic_set("dodecahedron"),
    "gnomonic-icosahedron": lambda p: gnomonic_set("icosahedron"),
    "eac": lambda p: equiangular_cube_map(),
    "octahedral": lambda p: octahedral_map(),
    "clarberg": lambda p: concentric_octahedral_map(),
}


class Parameter(NamedTuple):
    """The parameter a map name may carry after a colon, in degrees."""

    #: what it is, e.g. "tangent parallel ρ"
    meaning: str
    #: how it is measured, e.g. "measured from the pole"
    measured: str
    #: accepted range, degrees, both ends included
    low: float
    high: float
    #: the value used when the name carries none, as text
    default: str
    #: an example value
    example: str


_LATITUDE = ("cut-off latitude", "the map covers |latitude| up to it")
_TRANSITION = ("transition angle θ between caps and band", "measured from the pole")
#: the parameterised maps: meaning and accepted range of the parameter (degrees).  The
#: ranges keep every map finite and well conditioned, and its texture's aspect ratio
#: below 200:1 (a Mercator band cut off at 1° is 180:1); near 0° the band or the caps
#: vanish (or the cone is a plane), near 90° a Mercator band reaches the pole (its
#: domain is unbounded), the cone becomes a cylinder.
PARAMETERS = {
    "conic": Parameter("tangent parallel ρ", "measured from the pole", 1.0, 89.0, "45", "30"),
    "mercator": Parameter(*_LATITUDE, 1.0, 89.0, "85.05, Web Mercator", "80"),
    "cyl-equal-area": Parameter(*_LATITUDE, 1.0, 90.0, "90, the whole sphere", "70"),
    "polar-capped-stretch-invariant": Parameter(*_TRANSITION, 1.0, 89.0, "45", "40"),
    "polar-capped-conformal": Parameter(*_TRANSITION, 1.0, 89.0, "47.8", "46.5"),
    "polar-capped-hexagonal": Parameter(*_TRANSITION, 1.0, 89.0, "45", "39"),
}  # fmt: skip


def map_names():
    """Every known map name (aliases excluded), tables first.

    Examples
    --------
    >>> map_names()[:2]
    ('opengl', 'cube')
    """
    seen = dict.fromkeys(FIGURE1 + PLATONIC + EXTRA)
    seen.update(dict.fromkeys(_FACTORIES))
    return tuple(seen)


def _parameter_value(name, base, arg):
    """The parameter of ``name`` (``base:arg``) in radians, or ValueError in the user's terms."""
    spec = PARAMETERS[base]
    takes = (
        f"the parameter of {base} is the {spec.meaning} in degrees ({spec.measured}), one "
        f"number from {spec.low:g} to {spec.high:g}, e.g. {base}:{spec.example}"
    )
    if not arg.strip():
        raise ValueError(
            f"map {name!r} has an empty parameter: {takes}; or write {base!r} for the default "
            f"({spec.default})"
        )
    try:
        deg = float(arg)
    except ValueError:
        raise ValueError(f"map {name!r}: {takes}; got {arg!r}") from None
    if not (math.isfinite(deg) and spec.low <= deg <= spec.high):
        raise ValueError(
            f"map {name!r}: the {spec.meaning} must be from {spec.low:g} to {spec.high:g} degrees "
            f"({spec.measured}), got {arg.strip()}"
        )
    return float(np.radians(deg))


def get_map(name):
    """Build the map called ``name`` (``name:degrees`` sets its parameter).

    Raises
    ------
    KeyError
        Unknown name (the message lists the known ones).
    ValueError
        A parameter on a map that has none, an empty one, or one outside
        :data:`PARAMETERS` (the message names the map and speaks in degrees).

    Examples
    --------
    >>> get_map("polar-capped").name
    'polar-capped-stretch-invariant'
    >>> try:
    ...     get_map("mercator:95")
    ... except ValueError as err:
    ...     print(str(err).partition(" (")[0])
    map 'mercator:95': the cut-off latitude must be from 1 to 89 degrees
    """
    typed, colon, arg = str(name).partition(":")
    base = ALIASES.get(typed, typed)
    if base not in _FACTORIES:
        raise KeyError(f"unknown map {name!r}; known: {', '.join(map_names())}")
    params = []
    if colon:
        if base not in PARAMETERS and not arg:
            raise ValueError(f"map {typed!r} takes no parameter: write {typed!r} (no colon)")
        if base not in PARAMETERS:
            raise ValueError(
                f"map {typed!r} takes no parameter, got {arg!r} (write {typed!r}; the maps that "
                f"take one, in degrees: {', '.join(PARAMETERS)})"
            )
        params = [_parameter_value(name, base, arg)]
    return _FACTORIES[base](params)
