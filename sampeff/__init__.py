"""sampeff: sampling-efficiency analysis of UV parameterisations.

Snyder & Mitchell's sampling spectral stretch Γ, its λ1 bound and the
sampling requirement ``M = domain area × max Γ²``, applied to any UV-mapped
triangle mesh.

>>> import sampeff
>>> m = sampeff.make_uvmesh([[0, 0, 0], [2, 0, 0], [0, 1, 0]], [[0, 1, 2]],
...                         [[0, 0], [1, 0], [0, 1]])
>>> sampeff.face_metrics(m.vertices, m.faces, m.uv, m.uv_faces).gamma
array([2.])
"""

import importlib
import sys
import types

#: where each public name lives; imported at its first use, so ``import sampeff`` (and the
#: command line's start-up, ``import sampeff.cli``) costs no numpy and no pipeline modules
_PUBLIC = {
    "load": "api", "score": "api", "score_file": "api", "score_mesh": "api",
    "DegenerateMeshError": "errors", "InvalidMeshError": "errors", "MeshFormatError": "errors",
    "MissingUVError": "errors", "SampeffError": "errors", "SampeffWarning": "errors",
    "Texture": "mesh", "UVMesh": "mesh", "make_uvmesh": "mesh",
    "SCHEMA_VERSION": "report", "Report": "report", "json_safe": "report",
    "SCORE_NAMES": "aggregate", "Scores": "aggregate",
    "compare": "unwrap", "load_geometry": "io",
    "FaceMetrics": "stretch", "face_metrics": "stretch", "max_gamma": "stretch",
    "unwrap": "unwrap",
    "OptimizeInfo": "optimize", "optimize": "optimize",
}  # fmt: skip
#: public functions named like a submodule: the package attribute stays the function when
#: the submodule is imported (sampeff.score, the former name of sampeff.aggregate, stays a
#: module for one version: importlib.import_module("sampeff.score"))
_SHADOWED = ("optimize", "score", "unwrap")


class _Package(types.ModuleType):
    """The package module: public names resolved at first use (PEP 562 style)."""

    def __getattr__(self, name):
        where = _PUBLIC.get(name)
        if where is None:
            raise AttributeError(f"module 'sampeff' has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{__name__}.{where}"), name)
        types.ModuleType.__setattr__(self, name, value)
        return value

    def __setattr__(self, name, value):
        if name in _SHADOWED and isinstance(value, types.ModuleType):
            return  # an import of the submodule: the attribute stays the function
        types.ModuleType.__setattr__(self, name, value)

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(_PUBLIC))


sys.modules[__name__].__class__ = _Package

__version__ = "0.1.0"

__all__ = [
    "DegenerateMeshError",
    "FaceMetrics",
    "InvalidMeshError",
    "MeshFormatError",
    "MissingUVError",
    "OptimizeInfo",
    "Report",
    "SCHEMA_VERSION",
    "SCORE_NAMES",
    "SampeffError",
    "SampeffWarning",
    "Scores",
    "Texture",
    "UVMesh",
    "compare",
    "face_metrics",
    "json_safe",
    "load",
    "load_geometry",
    "make_uvmesh",
    "max_gamma",
    "optimize",
    "score",
    "score_file",
    "score_mesh",
    "unwrap",
]
