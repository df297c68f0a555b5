"""The unwrapping wing: new UV layouts, and rankings of layouts of one mesh.

:func:`unwrap` makes a layout with one of :data:`METHODS` (xatlas, libigl,
MeshLab; :mod:`sampeff.unwrap._unwrap`); :func:`compare` runs several methods,
each in a worker process, and ranks their layouts; :func:`rank_layouts` ranks
existing layouts (:mod:`sampeff.unwrap._compare`).  Every method's charts are
packed by the one packer, :mod:`sampeff.pack`.

Private modules: ``_xatlas`` (xatlas's segmentation and input scale),
``_flatten`` (per-chart flattenings), ``_segment`` (charts cut to disks),
``_meshlab`` (MeshLab's whole-mesh filters), ``_worker`` (methods in worker
processes), ``_compare`` (comparisons and rankings).
"""

from ._compare import (
    DEFAULT_RANK_BY,
    DEFAULT_TIMEOUT,
    RANK_KEYS,
    Entry,
    Ranking,
    check_same_geometry,
    compare,
    match_faces,
    method_specs,
    parse_method_spec,
    rank_entries,
    rank_layouts,
    ranking_lines,
    ranking_table,
    run_isolated,
    run_jobs,
    score_entry,
)
from ._unwrap import (
    CHART_OPTIONS,
    DEFAULT_METHODS,
    MAX_ATLAS_RESOLUTION,
    METHODS,
    OPTION_RANGES,
    PACK_OPTIONS,
    Method,
    UnwrapInfo,
    method_options,
    pack,
    resolve_options,
    unwrap,
    unwrap_with_info,
)

__all__ = [
    "CHART_OPTIONS",
    "DEFAULT_METHODS",
    "DEFAULT_RANK_BY",
    "DEFAULT_TIMEOUT",
    "MAX_ATLAS_RESOLUTION",
    "METHODS",
    "OPTION_RANGES",
    "PACK_OPTIONS",
    "RANK_KEYS",
    "Entry",
    "Method",
    "Ranking",
    "UnwrapInfo",
    "check_same_geometry",
    "compare",
    "match_faces",
    "method_options",
    "method_specs",
    "pack",
    "parse_method_spec",
    "rank_entries",
    "rank_layouts",
    "ranking_lines",
    "ranking_table",
    "resolve_options",
    "run_isolated",
    "run_jobs",
    "score_entry",
    "unwrap",
    "unwrap_with_info",
]
