"""What the panel shows of a score document, with the names ``sampeff score`` uses.

No numpy, no bpy: the panel draws often, and these are read from the stored
document (``sampeff score --json`` of the mesh) only.
"""

from __future__ import annotations

import math

__all__ = [
    "SCORE_ROWS",
    "format_number",
    "panel_rows",
    "texture_rows",
]

#: the scores the panel lists, by their names in the document (DESIGN §2)
SCORE_ROWS = (
    "M_inf",
    "M_2",
    "M_p99",
    "efficiency_inf",
    "efficiency_2",
    "min_isotropy",
    "density_min",
    "density_p01",
    "density_mean",
    "utilization",
)


def format_number(x, digits=4):
    """Numbers as ``sampeff score`` prints them (``sampeff.report.format_number``).

    Examples
    --------
    >>> format_number(19.7392088), format_number(1234567.0), format_number(float("nan"))
    ('19.74', '1.235e+06', '-')
    >>> format_number("inf"), format_number(None)
    ('inf', '-')
    """
    if x is None:
        return "-"
    if isinstance(x, str):  # the document writes infinities as "inf" / "-inf"
        x = float(x)
    x = float(x)
    if math.isnan(x):
        return "-"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x != 0 and (abs(x) >= 10**6 or abs(x) < 10**-3):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


def _number(value):
    """A document number as a float (``"inf"`` strings and ``null`` included)."""
    if value is None:
        return math.nan
    return float(value)


def panel_rows(result):
    """``(name, text)`` rows of the scene figures of one result of the document.

    Examples
    --------
    >>> rows = panel_rows({"M_inf": 16.0, "M_2": 16.0, "M_p99": 16.0, "efficiency_inf": 0.0625,
    ...     "efficiency_2": 0.0625, "min_isotropy": 0.25, "density_min": 256.0,
    ...     "density_p01": 256.0, "density_mean": 256.0, "utilization": 0.25,
    ...     "n_charts": 1, "n_foldovers": 0})
    >>> rows[0], rows[-2:]
    (('M_inf', '16'), [('charts', '1'), ('fold-overs', '0')])
    """
    rows = [(name, format_number(result.get(name))) for name in SCORE_ROWS]
    rows.append(("charts", str(result.get("n_charts", "-"))))
    rows.append(("fold-overs", str(result.get("n_foldovers", "-"))))
    return rows


def _size_text(width, height):
    return "-" if width is None or height is None or width < 0 else f"{width}x{height}"


def texture_rows(result):
    """Per texture: ``(name, size text, required size, required size at p99)``.

    The sizes are the document's, for its target density: ``required_size_inf``
    (everywhere, from M_inf) and ``required_size_p99`` (on 99 % of the surface,
    from M_p99), each ``[W, H]``; ``-`` when the document has none (no density
    asked, or no finite texture reaches it).

    Examples
    --------
    >>> texture_rows({"textures": [{"name": "body", "size": [256, 128],
    ...     "size_source": "image", "required_size_inf": [1024, 512],
    ...     "required_size_p99": None}]})
    [('body', '256x128', '1024x512', '-')]
    """
    rows = []
    for tex in result.get("textures", ()):
        w, h = tex["size"]
        size = f"{w}x{h}" + (" (assumed)" if tex.get("size_source") == "assumed" else "")
        worst, p99 = (_size_text(*(tex.get(key) or (None, None)))
                      for key in ("required_size_inf", "required_size_p99"))  # fmt: skip
        rows.append((tex["name"], size, worst, p99))
    return rows
