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
    "required_texture_size",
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


def required_texture_size(m, density, aspect=1.0, *, pow2=False):
    """``(texels, width, height)`` reaching ``density`` where the requirement ``m`` holds.

    ``N = ρ² · m`` texels split with the aspect ratio ``W/H``: the formula of
    ``sampeff.score.required_texture_size`` (``m`` = M_inf: everywhere; ``m`` =
    M_p99: on 99 % of the surface).  Width and height are -1 when no finite
    texture reaches the density.

    Examples
    --------
    >>> required_texture_size(24.0, 512.0, aspect=6.0)
    (6291456.0, 6144, 1024)
    >>> required_texture_size(24.0, 500.0, pow2=True)[1:]
    (4096, 4096)
    """
    n = float(density) * float(density) * float(m)
    if not math.isfinite(n):
        return n, -1, -1
    w = math.sqrt(n * aspect)
    h = math.sqrt(n / aspect)
    wi, hi = max(1, math.ceil(w - 1e-9 * w)), max(1, math.ceil(h - 1e-9 * h))
    if pow2:
        wi, hi = 1 << max(wi - 1, 0).bit_length(), 1 << max(hi - 1, 0).bit_length()
    return n, int(wi), int(hi)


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


def texture_rows(result, density, *, pow2=False):
    """Per texture: ``(name, size text, required size, required size at p99)``.

    The worst-case size is the document's ``required_size`` (from M_inf);
    the p99 one is computed here from ``M_p99`` with the same formula.
    """
    rows = []
    for tex in result.get("textures", ()):
        w, h = tex["size"]
        size = f"{w}x{h}" + (" (assumed)" if tex.get("size_source") == "assumed" else "")
        req = tex.get("required_size")
        worst = _size_text(req.get("width"), req.get("height")) if req else "-"
        p99 = "-"
        if density:
            _, pw, ph = required_texture_size(_number(tex.get("M_p99")), density, w / h,
                                              pow2=pow2)  # fmt: skip
            p99 = _size_text(pw, ph)
        rows.append((tex["name"], size, worst, p99))
    return rows
