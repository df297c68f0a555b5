"""What a results database holds: counts by status, the worst files, distributions."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidOptionError, printable
from ..aggregate import HIGHER_IS_BETTER
from ._db import STATUSES, connect_readonly, exact_name

__all__ = ["SCORE_KEYS", "LibrarySummary", "check_score_key", "rows_filter", "summary"]

#: score columns of ``results`` a library is judged by: True where higher is better
SCORE_KEYS = dict(HIGHER_IS_BETTER)
#: the distributions a summary shows
DISTRIBUTION_KEYS = ("efficiency_inf", "efficiency_2", "M_p99", "density_p01", "min_isotropy",
                     "utilization", "n_faces")  # fmt: skip
_QUANTILES = (("min", 0), ("p10", 10), ("p50", 50), ("p90", 90), ("max", 100))


def check_score_key(key, option="--by") -> str:
    if key not in SCORE_KEYS:
        raise InvalidOptionError(f"{option}: expected one of {', '.join(SCORE_KEYS)}, got {key!r}")
    return key


def rows_filter(options_hash=None):
    """``(WHERE clause, parameters)`` selecting the rows of one option set (or all)."""
    if options_hash is None:
        return "", ()
    return " WHERE options_hash = ?", (options_hash,)


@dataclass(frozen=True)
class LibrarySummary:
    """A results database at a glance (:func:`summary`)."""

    db: str
    n_rows: int
    statuses: dict[str, int]
    error_codes: dict[str, int]
    option_sets: list[dict[str, Any]]
    versions: dict[str, int]
    by: str
    higher_is_better: bool
    worst: list[dict[str, Any]]
    distributions: dict[str, dict[str, float | None]]
    failures: list[dict[str, Any]]

    def to_dict(self) -> dict[str, Any]:
        return {
            "db": self.db, "n_rows": self.n_rows, "statuses": dict(self.statuses),
            "error_codes": dict(self.error_codes), "option_sets": list(self.option_sets),
            "sampeff_versions": dict(self.versions), "by": self.by,
            "higher_is_better": self.higher_is_better, "worst": list(self.worst),
            "distributions": dict(self.distributions), "failures": list(self.failures),
        }  # fmt: skip

    def to_text(self) -> str:
        from ..report import format_number

        lines = [printable(f"{self.db}: {self.n_rows} file{'s' * (self.n_rows != 1)}")]
        lines.append("  status: " + ", ".join(f"{s} {n}" for s, n in self.statuses.items()))
        if self.error_codes:
            lines.append("  failures by code: "
                         + ", ".join(f"{c} {n}" for c, n in self.error_codes.items()))  # fmt: skip
        if len(self.option_sets) > 1:
            lines.append(f"  {len(self.option_sets)} option sets (pick one with --options HASH):")
        for o in self.option_sets if len(self.option_sets) > 1 else ():
            lines.append(f"    {o['options_hash']}  {o['n_rows']} rows  {o['options']}")
        if self.distributions:
            lines.append("")
            head = f"  {'score':<16}" + "".join(f"{q:>11}" for q, _ in _QUANTILES) + f"{'n':>8}"
            lines.append(head)
            for key, d in self.distributions.items():
                cells = "".join(f"{format_number(d[q]):>11}" for q, _ in _QUANTILES)
                lines.append(f"  {key:<16}{cells}{d['n']:>8}")
        if self.worst:
            order = "lowest" if self.higher_is_better else "highest"
            lines += ["", f"  worst {len(self.worst)} by {self.by} ({order} first):"]
            for w in self.worst:
                lines.append(f"  {format_number(w[self.by]):>11}  {printable(w['path'])}")
        if self.failures:
            n_failed = sum(self.statuses.get(s, 0) for s in STATUSES[1:])
            lines += ["", f"  failed ({n_failed}, first {len(self.failures)}):"]
            for f in self.failures:
                lines.append(f"  {f['status']:>8}  {printable(f['message'] or f['path'])}")
        return "\n".join(lines)


def _exact(row) -> dict:
    """A row as a dict, its ``path`` the exact name (``path_bytes`` left to the JSON)."""
    out = dict(row)
    out["path"] = exact_name(out["path"], out.pop("path_bytes"))
    return out


def _quantiles(values) -> dict[str, float | None]:
    a = np.asarray([v for v in values if v is not None], dtype=np.float64)
    out: dict[str, Any] = {"n": int(a.size)}
    for name, q in _QUANTILES:
        out[name] = float(np.percentile(a, q, method="linear")) if a.size else None
    finite = a[np.isfinite(a)]
    out["mean"] = float(finite.mean()) if finite.size else None
    return out


def summary(db, *, by="efficiency_inf", worst=10, options_hash=None, failures=10):
    """Counts by status, the ``worst`` files by a score, and distributions of the scores.

    Parameters
    ----------
    db : str or os.PathLike
    by : str
        A key of :data:`SCORE_KEYS`; the worst files are its lowest (highest for
        requirements) values, ties by path.
    worst, failures : int
        Files listed: worst scored, and failed ones (by path).
    options_hash : str, optional
        Only the rows of this option set.

    Returns
    -------
    LibrarySummary
    """
    check_score_key(by)
    con = connect_readonly(db)
    try:
        where, params = rows_filter(options_hash)
        n_rows = con.execute(f"SELECT count(*) FROM results{where}", params).fetchone()[0]
        statuses = dict(con.execute(
            f"SELECT status, count(*) FROM results{where} GROUP BY status", params,
        ).fetchall())  # fmt: skip
        statuses = {s: statuses[s] for s in STATUSES if s in statuses}
        ok = (where + " AND" if where else " WHERE") + " status = 'ok'"
        bad = (where + " AND" if where else " WHERE") + " status != 'ok'"
        codes = con.execute(
            f"SELECT error_code, count(*) AS n FROM results{bad} GROUP BY error_code "
            "ORDER BY n DESC, error_code", params).fetchall()  # fmt: skip
        option_sets = [
            {"options_hash": h, "options": json.loads(o), "n_rows": n}
            for h, o, n in con.execute(
                f"SELECT options_hash, options, count(*) FROM results{where} "
                "GROUP BY options_hash ORDER BY count(*) DESC, options_hash", params)
        ]  # fmt: skip
        versions = dict(con.execute(
            f"SELECT sampeff_version, count(*) FROM results{where} GROUP BY sampeff_version "
            "ORDER BY sampeff_version", params).fetchall())  # fmt: skip
        higher = SCORE_KEYS[by]
        rows = con.execute(
            f'SELECT path, path_bytes, options_hash, n_faces, "{by}" FROM results{ok} '
            f'AND "{by}" IS NOT NULL ORDER BY "{by}" {"ASC" if higher else "DESC"}, path, '
            "path_bytes LIMIT ?", (*params, int(worst)),
        ).fetchall()  # fmt: skip
        worst_rows = [_exact(r) for r in rows]
        distributions = {}
        if statuses.get("ok"):
            for key in dict.fromkeys((by, *DISTRIBUTION_KEYS)):
                values = [r[0] for r in con.execute(f'SELECT "{key}" FROM results{ok}', params)]
                distributions[key] = _quantiles(values)
        failed = [_exact(r) for r in con.execute(
            f"SELECT path, path_bytes, status, error_code, message FROM results{bad} "
            "ORDER BY path, path_bytes LIMIT ?", (*params, int(failures)))]  # fmt: skip
    finally:
        con.close()
    return LibrarySummary(
        db=os.fspath(db), n_rows=n_rows, statuses=statuses,
        error_codes={c or "?": n for c, n in codes}, option_sets=option_sets,
        versions=versions, by=by, higher_is_better=higher, worst=worst_rows,
        distributions=distributions, failures=failed,
    )  # fmt: skip
