"""Named spherical maps: the paper's (Figure 1 and the platonic table) and a few later ones.

A name may carry the family's parameter in degrees after a colon:
``conic:30`` (tangent parallel ρ), ``mercator:80`` (cut-off latitude),
``polar-capped-conformal:46.5`` (transition angle), ``cyl-equal-area:70``.

Examples
--------
>>> bool(get_map("conic:30").params["rho"] == np.radians(30))
True
>>> "cube" in map_names()
True
"""

from __future__ import annotations

import numpy as np

from .azimuthal import azimuthal_map
from .conic import conic_equidistant
from .cylindrical import equal_area, mercator, plane_chart
from .ldea import ldea_map
from .octahedral import concentric_octahedral_map, octahedral_map
from .polar_capped import polar_capped
from .polyhedral import equiangular_cube_map, gnomonic_set

__all__ = ["FIGURE1", "PLATONIC", "EXTRA", "map_names", "get_map", "ALIASES"]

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
_PARAMETERIZED = {
    "conic", "mercator", "cyl-equal-area",
    "polar-capped-stretch-invariant", "polar-capped-conformal", "polar-capped-hexagonal",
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


def get_map(name):
    """Build the map called ``name`` (``name:degrees`` sets its parameter).

    Raises
    ------
    KeyError
        Unknown name (the message lists the known ones).
    ValueError
        A parameter on a map that has none, or an invalid one.

    Examples
    --------
    >>> get_map("polar-capped").name
    'polar-capped-stretch-invariant'
    """
    base, _, arg = str(name).partition(":")
    base = ALIASES.get(base, base)
    if base not in _FACTORIES:
        raise KeyError(f"unknown map {name!r}; known: {', '.join(map_names())}")
    params = []
    if arg:
        if base not in _PARAMETERIZED:
            raise ValueError(f"map {base!r} takes no parameter, got {arg!r}")
        try:
            params = [np.radians(float(arg))]
        except ValueError:
            raise ValueError(f"{name}: parameter must be an angle in degrees, got {arg!r}") from None
    return _FACTORIES[base](params)
