"""A results database as CSV, JSON lines or Parquet, streamed a batch of rows at a time."""

from __future__ import annotations

import csv
import io
import json
import math

from ..errors import InvalidOptionError
from ._db import REFERENCE_COLUMNS, RESULT_COLUMNS, RUN_COLUMNS, TEXTURE_COLUMNS, connect_readonly
from ._summary import rows_filter

__all__ = ["EXPORT_FORMATS", "EXPORT_TABLES", "export"]

#: formats of :func:`export`
EXPORT_FORMATS = ("csv", "jsonl", "parquet")
#: tables :func:`export` writes, and their columns
EXPORT_TABLES = {
    "results": RESULT_COLUMNS,
    "textures": TEXTURE_COLUMNS,
    "referenced_files": REFERENCE_COLUMNS,
    "runs": RUN_COLUMNS,
}
#: columns holding JSON text, written as nested values in JSON lines
_JSON_COLUMNS = ("options", "timings", "report")
_BATCH = 5000


def _arrow_type(sql_type, pa):
    head = sql_type.split()[0]
    return {"INTEGER": pa.int64(), "REAL": pa.float64(), "BLOB": pa.binary()}.get(head,
                                                                                 pa.string())


def _query(table, columns, options_hash):
    names = ", ".join(f'"{c}"' for c in columns)
    if table == "results":
        where, params = rows_filter(options_hash)
        order = " ORDER BY path, path_bytes, options_hash"
        return f"SELECT {names} FROM results{where}{order}", params
    if options_hash is None or table == "runs":
        return f'SELECT {names} FROM "{table}" ORDER BY rowid', ()
    names = ", ".join(f't."{c}"' for c in columns)
    sql = (f'SELECT {names} FROM "{table}" t JOIN results r USING (result_id) '
           "WHERE r.options_hash = ? ORDER BY t.rowid")  # fmt: skip
    return sql, (options_hash,)


def _csv_cell(value):
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, bytes):  # a <name>_bytes column: hex, as the JSON documents write it
        return value.hex()
    return value


def _json_row(columns, row):
    from ..report import json_safe

    out = {}
    for name, value in zip(columns, row, strict=True):
        if name in _JSON_COLUMNS and isinstance(value, str):
            value = json.loads(value)
        elif isinstance(value, bytes):
            value = value.hex()
        out[name] = value
    return json_safe(out)


def export(db, fh, *, format="csv", table="results", options_hash=None, with_report=False):
    """Write a table of a results database to a binary file object.

    Parameters
    ----------
    db : str or os.PathLike
    fh : binary file object
    format : {"csv", "jsonl", "parquet"}
        CSV (a header, then one line per row; infinities as ``inf``, NULL empty), JSON
        lines (one object per row, JSON columns nested, infinities ``"inf"``), or
        Parquet (column types from the SQL ones; needs ``pyarrow``).  The
        ``<name>_bytes`` columns (the exact bytes of a name that is not UTF-8) are hex
        in CSV and JSON lines, binary in Parquet.
    table : {"results", "textures", "referenced_files", "runs"}
    options_hash : str, optional
        Only the rows of this option set.
    with_report : bool
        Include the ``report`` column (the full JSON document of each result).

    Returns
    -------
    int
        Rows written.

    Raises
    ------
    InvalidOptionError
        Unknown format or table, or Parquet without pyarrow (the message says how to
        install it).
    """
    if format not in EXPORT_FORMATS:
        raise InvalidOptionError(f"format: expected one of {', '.join(EXPORT_FORMATS)}, "
                                 f"got {format!r}")  # fmt: skip
    if table not in EXPORT_TABLES:
        raise InvalidOptionError(f"table: expected one of {', '.join(EXPORT_TABLES)}, "
                                 f"got {table!r}")  # fmt: skip
    if format == "parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise InvalidOptionError(
                "--format parquet needs pyarrow: pip install 'sampeff[parquet]' (or pyarrow)"
            ) from None
    spec = [c for c in EXPORT_TABLES[table] if with_report or c[0] != "report"]
    columns = [c[0] for c in spec]
    con = connect_readonly(db)
    n = 0
    try:
        sql, params = _query(table, columns, options_hash)
        cursor = con.execute(sql, params)
        if format == "parquet":
            schema = pa.schema([(name, _arrow_type(t, pa)) for name, t, _ in spec])
            with pq.ParquetWriter(fh, schema) as writer:
                while rows := cursor.fetchmany(_BATCH):
                    arrays = [pa.array([r[i] for r in rows], type=schema.field(i).type)
                              for i in range(len(columns))]  # fmt: skip
                    writer.write_table(pa.Table.from_arrays(arrays, schema=schema))
                    n += len(rows)
                if n == 0:
                    writer.write_table(schema.empty_table())
            return n
        text = io.TextIOWrapper(fh, encoding="utf-8", newline="")
        try:
            if format == "csv":
                out = csv.writer(text, lineterminator="\n")
                out.writerow(columns)
                while rows := cursor.fetchmany(_BATCH):
                    out.writerows([_csv_cell(v) for v in r] for r in rows)
                    n += len(rows)
            else:
                while rows := cursor.fetchmany(_BATCH):
                    for r in rows:
                        text.write(json.dumps(_json_row(columns, tuple(r)), allow_nan=False))
                        text.write("\n")
                    n += len(rows)
            text.flush()
        finally:
            text.detach()
    finally:
        con.close()
    return n
