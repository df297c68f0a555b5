"""Quality gates: conditions on scores (``efficiency_2>=0.3``), checked per texture and per file.

A gate is ``<score><op><value>`` with ``op`` one of ``>=``, ``<=``, ``>``, ``<``, ``==``,
``!=``.  Scores that a texture domain has (every score of DESIGN §2, ``M_2_top_share``,
``n_charts``, ``n_foldovers``, ``overlap``, ...) are checked on each texture domain of a
file; scores that only a file has (``n_degenerate_uv``, ``n_faces``, ...) on the file.  A
value that is undefined (NaN: a texture with no scored surface) fails every gate, since it
meets none.  ``--fail-below EFF`` is the gate ``efficiency_inf>=EFF``: the L∞ gate.

The evaluation works on the plain data of :meth:`sampeff.Report.to_dict`, so that rows
read back from a results database can be gated the same way.
"""

from __future__ import annotations

import math
import operator
import re
from collections.abc import Iterable, Mapping
from typing import Any, NamedTuple

from .errors import InvalidOptionError
from .score import SCORE_NAMES

__all__ = [
    "FILE_GATE_SCORES",
    "GATE_ALIASES",
    "TEXTURE_GATE_SCORES",
    "Gate",
    "evaluate_gates",
    "gate_message",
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
_NEGATED = {">=": "<", "<=": ">", "==": "!=", "!=": "==", ">": "<=", "<": ">="}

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


def evaluate_gates(gates: Iterable[Gate], results: Iterable[Mapping[str, Any]]) -> dict:
    """Check gates on scored files.

    Parameters
    ----------
    gates : iterable of Gate
    results : iterable of dict
        Reports as :meth:`sampeff.Report.to_dict` gives them (``source``, the file's
        scores and ``textures``).

    Returns
    -------
    dict
        ``{"passed": bool, "gates": [text...], "failures": [...]}``, one failure per
        (file, texture, gate) not met, in the order of the files, then their textures,
        then the gates: ``path``, ``texture`` (the domain's name; None for a file-level
        score), ``score``, ``op``, ``threshold``, ``value`` (None: undefined), ``gate``
        (the text) and ``reason`` (the failure in words, as on stderr).

    Examples
    --------
    >>> doc = {"source": "a.obj", "n_degenerate_uv": 0,
    ...        "textures": [{"name": "body", "efficiency_2": 0.25}]}
    >>> out = evaluate_gates([parse_gate("efficiency_2>=0.3")], [doc])
    >>> out["passed"], out["failures"][0]["texture"], out["failures"][0]["value"]
    (False, 'body', 0.25)
    """
    gates = list(gates)
    failures = []
    for res in results:
        for scope, where in [("file", res)] + [("texture", t) for t in res.get("textures", ())]:
            for g in gates:
                if g.scope != scope:
                    continue
                value = where.get(g.score)
                if g.passes(value):
                    continue
                if value is not None and math.isnan(_as_float(value)):
                    value = None  # undefined
                failure = {
                    "path": res.get("source"),
                    "texture": where.get("name") if scope == "texture" else None,
                    "score": g.score,
                    "op": g.op,
                    "threshold": g.threshold,
                    "value": None if value is None else _as_float(value),
                    "gate": g.text,
                }
                failure["reason"] = _reason(failure)
                failures.append(failure)
    return {"passed": not failures, "gates": [g.text for g in gates], "failures": failures}


def _reason(failure: Mapping[str, Any]) -> str:
    """What was missed, in words: ``texture 'body': efficiency_2 0.25 < 0.3``."""
    from .report import format_number

    value = failure["value"]
    where = f"texture {failure['texture']!r}: " if failure.get("texture") is not None else ""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return f"{where}{failure['score']} is undefined (no scored surface), gate {failure['gate']}"
    return (f"{where}{failure['score']} {format_number(value)} {_NEGATED[failure['op']]} "
            f"{format_number(failure['threshold'])}")  # fmt: skip


def gate_message(failure: Mapping[str, Any]) -> str:
    """One line about a failure, for an artist: what, where, how far off.

    Examples
    --------
    >>> gate_message({"path": "a.obj", "texture": "body", "score": "efficiency_2",
    ...               "op": ">=", "threshold": 0.3, "value": 0.25, "gate": "efficiency_2>=0.3"})
    "a.obj: quality gate failed: texture 'body': efficiency_2 0.25 < 0.3"
    """
    return f"{failure['path']}: quality gate failed: {_reason(failure)}"
