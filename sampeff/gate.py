"""Quality gates: conditions on scores (``efficiency_2>=0.3``), checked per texture and per file.

A gate is ``<score><op><value>`` with ``op`` one of ``>=``, ``<=``, ``>``, ``<``, ``==``,
``!=``.  Scores that a texture domain has (every score of DESIGN §2, ``M_2_top_share``,
``n_charts``, ``n_foldovers``, ``overlap``, ...) are checked on each texture domain of a
file; scores that only a file has (``n_degenerate_uv``, ``n_faces``, ...) on the file.  A
value that is undefined (NaN: a texture with no scored surface) fails every gate, since it
meets none.  ``--fail-below EFF`` is the gate ``efficiency_inf>=EFF``: the L∞ gate.

This module is the gates' language (which scores, which operators, where each is
checked); :func:`sampeff.report.quality_gate` judges reports with them.
"""

from __future__ import annotations

import math
import operator
import re
from typing import NamedTuple

from .errors import InvalidOptionError
from .aggregate import SCORE_NAMES

__all__ = [
    "FAILED_OP",
    "FILE_GATE_SCORES",
    "GATE_ALIASES",
    "TEXTURE_GATE_SCORES",
    "Gate",
    "parse_gate",
]

#: scores a gate checks on every texture domain of a file
TEXTURE_GATE_SCORES = (
    *SCORE_NAMES,
    "M_2_top_share",
    "surface_area",
    "surface_area_unscored",
    "n_scored",
    "n_charts",
    "n_foldovers",
    "overlap",
    "M_inf_chart_optimal",
    "M_2_chart_optimal",
    "n_below_density_p99",
    "below_density_p99_share",
)

#: scores a gate checks once per file (they have no per-texture value)
FILE_GATE_SCORES = (
    "n_faces",
    "n_vertices",
    "n_polygons",
    "n_faces_without_uv",
    "n_mirrored_charts",
    "n_degenerate_uv",
    "n_degenerate_3d",
    "n_uv_outside_unit",
)

#: other names accepted for a score (the name artists say -> the report's key)
GATE_ALIASES = {"foldovers": "n_foldovers", "charts": "n_charts"}

_OPERATORS = {
    ">=": operator.ge,
    "<=": operator.le,
    "==": operator.eq,
    "!=": operator.ne,
    ">": operator.gt,
    "<": operator.lt,
}
#: the operator that states a failure of each (shown as "value <op> threshold")
FAILED_OP = {">=": "<", "<=": ">", "==": "!=", "!=": "==", ">": "<=", "<": ">="}

_GATE = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(>=|<=|==|!=|>|<)\s*([^\s=<>!]\S*)\s*$")


class Gate(NamedTuple):
    """One parsed gate: ``score op threshold`` (``text``: as the user wrote it, tidied)."""

    score: str
    op: str
    threshold: float
    #: ``"file"`` or ``"texture"``: where the score is checked
    scope: str

    @property
    def text(self) -> str:
        return f"{self.score}{self.op}{_number(self.threshold)}"

    def passes(self, value) -> bool:
        """Whether ``value`` meets the gate (NaN and None meet none)."""
        if value is None:
            return False
        value = _as_float(value)
        if math.isnan(value):
            return False
        return bool(_OPERATORS[self.op](value, self.threshold))

    @staticmethod
    def value_of(value) -> float | None:
        """A report's value as the gate reads it: a float, or None when undefined (NaN)."""
        if value is None:
            return None
        value = _as_float(value)
        return None if math.isnan(value) else value


def _as_float(value) -> float:
    if isinstance(value, str):  # the JSON form of infinities
        return {"inf": math.inf, "-inf": -math.inf}.get(value, math.nan)
    return float(value)


def _number(x: float) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.12g}"


def parse_gate(text: str) -> Gate:
    """Parse ``"<score><op><value>"``.

    Parameters
    ----------
    text : str
        e.g. ``"efficiency_2>=0.3"``, ``"M_p99<=2e6"``, ``"foldovers==0"``.

    Returns
    -------
    Gate

    Raises
    ------
    InvalidOptionError
        Not of that form, an unknown score (the message lists the known ones), or a
        threshold that is not a number.

    Examples
    --------
    >>> parse_gate("efficiency_2>=0.3")
    Gate(score='efficiency_2', op='>=', threshold=0.3, scope='texture')
    >>> parse_gate("foldovers == 0").text
    'n_foldovers==0'
    >>> parse_gate("n_degenerate_uv<1").scope
    'file'
    """
    shown = repr(text) if len(text) <= 60 else repr(text[:57] + "...")
    match = _GATE.match(text)
    if match is None:
        raise InvalidOptionError(
            f"gate {shown}: expected <score><op><value> with op one of "
            f"{', '.join(_OPERATORS)}, e.g. 'efficiency_2>=0.3'"
        )
    name, op, value = match.groups()
    name = GATE_ALIASES.get(name, name)
    if name in TEXTURE_GATE_SCORES:
        scope = "texture"
    elif name in FILE_GATE_SCORES:
        scope = "file"
    else:
        raise InvalidOptionError(
            f"gate {shown}: unknown score {name!r}; expected one of "
            f"{', '.join(TEXTURE_GATE_SCORES + FILE_GATE_SCORES)}"
        )
    try:
        threshold = float(value)
    except ValueError:
        threshold = math.nan
    if math.isnan(threshold):
        raise InvalidOptionError(f"gate {shown}: expected a number after {op!r}, got {value!r}")
    return Gate(name, op, threshold, scope)
