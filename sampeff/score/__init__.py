"""Former home of :mod:`sampeff.aggregate`, importable for one version.

``sampeff.score`` is the function that scores a mesh, a file or arrays; the aggregation
of per-face metrics into scores is :mod:`sampeff.aggregate`.  Every public name it had
is still reachable here, each access with a :class:`DeprecationWarning` naming its new
place (two were renamed on the way: see :data:`RENAMED`).
"""

import warnings

__all__: list[str] = []

#: former name -> name in :mod:`sampeff.aggregate`
RENAMED = {"chart_table": "chart_figures", "texture_scores": "domain_and_scene_scores"}


def __getattr__(name):
    from .. import aggregate

    new = RENAMED.get(name, name)
    known = new in aggregate.__all__ or (new.isupper() and hasattr(aggregate, new))
    if not known or name in RENAMED.values():  # the new names were never here
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    warnings.warn(f"sampeff.score.{name} is sampeff.aggregate.{new}", DeprecationWarning,
                  stacklevel=2)  # fmt: skip
    return getattr(aggregate, new)
