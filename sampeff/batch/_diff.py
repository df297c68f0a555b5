"""Two results databases compared: the files that got worse, for a CI gate."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

from ..errors import InvalidOptionError, printable
from ._db import connect_readonly, exact_name
from ._summary import SCORE_KEYS, check_score_key

__all__ = ["DIFF_KEYS", "Diff", "diff"]

#: how rows of the two databases are matched: the absolute path, or the path relative to
#: the asset root (a library scored in another folder or on another machine)
DIFF_KEYS = ("path", "relpath")


@dataclass(frozen=True)
class Diff:
    """What changed between two results databases (:func:`diff`).

    ``worse`` lists the files whose score got worse by more than the threshold, worst
    first; ``failed`` those scored before and failing now; ``fixed`` the reverse.
    """

    old: str
    new: str
    score: str
    threshold: float
    key: str
    higher_is_better: bool
    n_compared: int
    n_better: int
    n_within_threshold: int
    worse: list[dict[str, Any]]
    failed: list[dict[str, Any]]
    fixed: list[dict[str, Any]]
    added: list[str]
    removed: list[str]
    n_incomparable: int

    @property
    def regressed(self) -> bool:
        """True when a file got worse or fails now: what makes ``db diff`` exit 1."""
        return bool(self.worse or self.failed)

    def to_dict(self) -> dict[str, Any]:
        return {
            "old": self.old, "new": self.new, "score": self.score, "threshold": self.threshold,
            "key": self.key, "higher_is_better": self.higher_is_better,
            "regressed": self.regressed, "n_compared": self.n_compared,
            "n_worse": len(self.worse), "n_better": self.n_better,
            "n_within_threshold": self.n_within_threshold, "n_failed": len(self.failed),
            "n_fixed": len(self.fixed), "n_added": len(self.added),
            "n_removed": len(self.removed), "n_incomparable": self.n_incomparable,
            "worse": list(self.worse), "failed": list(self.failed), "fixed": list(self.fixed),
            "added": list(self.added), "removed": list(self.removed),
        }  # fmt: skip

    def to_text(self, limit=50) -> str:
        from ..report import format_number

        direction = "higher" if self.higher_is_better else "lower"
        lines = [
            f"{self.score} ({direction} is better), worse by more than "
            f"{format_number(100 * self.threshold)} %: {len(self.worse)} of {self.n_compared} "
            f"files compared ({self.n_better} better, {self.n_within_threshold} within the "
            "threshold"
            + (f", {self.n_incomparable} without a value" if self.n_incomparable else "") + ")"
        ]
        for w in self.worse[:limit]:
            lines.append(f"  worse   {format_number(w['old']):>10} -> "
                         f"{format_number(w['new']):<10}"
                         f" ({format_number(-100 * w['worse_by'])} %)  "
                         f"{printable(w[self.key])}")  # fmt: skip
        if len(self.worse) > limit:
            lines.append(f"  ... {len(self.worse) - limit} more (--json lists them all)")
        for f in self.failed[:limit]:
            lines.append(f"  failed  {f['status']}: {printable(f['message'] or f[self.key])}")
        for f in self.fixed[:limit]:
            lines.append(f"  fixed   {printable(f[self.key])} (was {f['old_status']})")
        if self.added or self.removed:
            lines.append(printable(f"  {len(self.added)} files only in {self.new}, "
                                   f"{len(self.removed)} only in {self.old}"))  # fmt: skip
        return "\n".join(lines)


def _rows(db, score, key, options_hash):
    con = connect_readonly(db)
    try:
        sql = (f'SELECT "{key}", "{key}_bytes", options_hash, status, message, "{score}" '
               "FROM results")  # fmt: skip
        params = ()
        if options_hash is not None:
            sql += " WHERE options_hash = ?"
            params = (options_hash,)
        return {(exact_name(r[0], r[1]), r[2]): tuple(r[3:]) for r in con.execute(sql, params)}
    finally:
        con.close()


def _worse_by(old, new, higher) -> float:
    """How much worse ``new`` is than ``old``, as a fraction of ``|old|`` (negative: better);
    an absolute difference when ``old`` is 0."""
    if old == new:
        return 0.0
    if math.isinf(old) or math.isinf(new):
        bad = (new < old) if higher else (new > old)
        return math.inf if bad else -math.inf
    change = (old - new) if higher else (new - old)
    return change / abs(old) if old != 0 else change


def diff(old, new, *, score="efficiency_2", threshold=0.05, key="path", options_hash=None):
    """The files whose ``score`` got worse by more than ``threshold`` from ``old`` to ``new``.

    Parameters
    ----------
    old, new : str or os.PathLike
        Results databases.
    score : str
        A key of :data:`~._summary.SCORE_KEYS` (its direction: higher is better for
        efficiencies, densities, isotropy, utilization; lower for requirements).
    threshold : float
        Relative change counted as worse: ``0.05`` flags an efficiency that fell by more
        than 5 % of its old value, or a requirement that rose by more than 5 % (an
        absolute change where the old value is 0).
    key : {"path", "relpath"}
        How files are matched, together with the options they were scored with.
    options_hash : str, optional
        Only this option set.

    Returns
    -------
    Diff
        ``regressed`` is True when a file got worse, or failed in ``new`` where it was
        scored in ``old``.
    """
    check_score_key(score, "--score")
    if key not in DIFF_KEYS:
        raise InvalidOptionError(f"--key: expected one of {', '.join(DIFF_KEYS)}, got {key!r}")
    if isinstance(threshold, bool) or not isinstance(threshold, int | float) or not (
        math.isfinite(threshold) and threshold >= 0
    ):
        raise InvalidOptionError(f"--threshold: expected a number >= 0, got {threshold!r}")
    higher = SCORE_KEYS[score]
    before = _rows(old, score, key, options_hash)
    after = _rows(new, score, key, options_hash)
    worse, failed, fixed = [], [], []
    n_better = n_same = n_none = n_compared = 0
    for k in sorted(set(before) & set(after)):
        (s0, _, v0), (s1, m1, v1) = before[k], after[k]
        if s0 == "ok" and s1 != "ok":
            failed.append({key: k[0], "options_hash": k[1], "status": s1, "message": m1})
            continue
        if s0 != "ok" and s1 == "ok":
            fixed.append({key: k[0], "options_hash": k[1], "old_status": s0})
            continue
        if s0 != "ok":
            continue
        if v0 is None or v1 is None:
            n_none += 1
            continue
        n_compared += 1
        by = _worse_by(float(v0), float(v1), higher)
        if by > threshold:
            worse.append({key: k[0], "options_hash": k[1], "old": v0, "new": v1, "worse_by": by})
        elif by < 0:
            n_better += 1
        else:
            n_same += 1
    worse.sort(key=lambda w: (-w["worse_by"], w[key]))
    return Diff(
        old=os.fspath(old), new=os.fspath(new), score=score, threshold=float(threshold),
        key=key, higher_is_better=higher, n_compared=n_compared, n_better=n_better,
        n_within_threshold=n_same, worse=worse, failed=failed, fixed=fixed,
        added=sorted(k[0] for k in set(after) - set(before)),
        removed=sorted(k[0] for k in set(before) - set(after)), n_incomparable=n_none,
    )  # fmt: skip
