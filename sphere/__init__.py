"""sphere: Snyder & Mitchell's analytic spherical maps, evaluated exactly and as meshes.

Each map (:mod:`sphere.catalog`) is a set of charts packed into one texture
rectangle (:mod:`sphere.maps`); :func:`evaluate` finds its sampling
requirements from the analytic Jacobians, :func:`tessellate` turns it into a
UV-mapped sphere for ``sampeff.score``, and :func:`recompute_tables` rebuilds
the paper's Figure 1 and platonic-solid table (``python -m sphere``).

>>> import sphere
>>> round(sphere.evaluate(sphere.get_map("cube"), density=16).M_inf, 9)
24.0
"""

from .catalog import get_map, map_names
from .evaluate import Evaluation, evaluate
from .maps import Component, SphereMap
from .tables import recompute_tables
from .tessellate import tessellate, tessellate_adaptive

__all__ = [
    "Component",
    "Evaluation",
    "SphereMap",
    "evaluate",
    "get_map",
    "map_names",
    "recompute_tables",
    "tessellate",
    "tessellate_adaptive",
]
