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

from .api import load, score, score_file, score_mesh
from .errors import (
    DegenerateMeshError,
    InvalidMeshError,
    MeshFormatError,
    MissingUVError,
    SampeffError,
    SampeffWarning,
)
from .mesh import Texture, UVMesh, make_uvmesh
from .report import SCHEMA_VERSION, Report
from .score import SCORE_NAMES, Scores
from .unwrap import compare  # the functions; the modules stay importlib.import_module(...)
from .io import load_geometry
from .report import json_safe
from .stretch import FaceMetrics, face_metrics, max_gamma
from .unwrap import unwrap
from .optimize import OptimizeInfo, optimize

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
