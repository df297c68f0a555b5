"""The paper's tables recomputed: Figure 1 and the platonic gnomonic sets, plus later maps.

Each row pairs the values Snyder & Mitchell printed with the ones recomputed
here by dense analytic evaluation (:func:`sphere.evaluate.evaluate`), at two
densities to show convergence.  Every figure comes on two domains, one per
key: ``M``, ``M_2`` and their bounds on the paper's own (each component
charged its embedding area at its own worst-case stretch; ``M`` is the
requirement compared with the paper), ``M_packed``, ``M_2_packed`` and theirs
on the single packed texture, which is what ``sampeff score`` reports for the
tessellated sphere.  So ``M_2 ≤ M`` within each pair.  The domains differ only
where the packing wastes texture (the conformal polar-capped map; triangles
packed in strips).

The two "optimal" rows of Figure 1 are theoretical limits, not maps: an
isometric map would need ``M = 4π`` (the sphere's area), and hexagonal
sampling lowers any requirement by ``k = 2√3/3`` at best, ``M ≥ 4π/k``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .catalog import EXTRA, get_map
from .evaluate import evaluate

__all__ = [
    "PaperRow",
    "FIGURE1_PAPER",
    "PLATONIC_PAPER",
    "printed_value",
    "printed_decimals",
    "matches_printed",
    "recompute_row",
    "recompute_tables",
]

_K = 2 * np.sqrt(3.0) / 3


@dataclass(frozen=True)
class PaperRow:
    """One row as the paper prints it.

    ``map`` is the catalog name, or ``None`` for a theoretical limit, whose
    closed-form values are ``limit`` (requirement, isotropy).
    """

    label: str
    map: str | None
    requirement: str
    isotropy: str
    components: str
    limit: tuple[float, float] | None = None


#: Figure 1, "Summary of Spherical Map Properties", as printed
FIGURE1_PAPER = (
    PaperRow("OpenGL", "opengl", "inf", "0", "1"),
    PaperRow("Cube", "cube", "24", "0.58", "6"),
    PaperRow("Dual Stereographic", "dual-stereographic", "32", "1", "2"),
    PaperRow("Lat/Long", "latlong", "19.7", "0", "1"),
    PaperRow("Dual Equidistant*", "dual-equidistant", "19.7", "0.64", "2"),
    PaperRow("Low Distortion Area Preserving*", "ldea", "19.7", "0.29", "1"),
    PaperRow("Polar-Capped* (stretch invariant)", "polar-capped-stretch-invariant", "14.8", "0.71", "3"),
    PaperRow("Polar-Capped* (conformal)", "polar-capped-conformal", "16.5", "1", "3"),
    PaperRow(
        "Polar-Capped* (hexagonally reparameterized)", "polar-capped-hexagonal", "13.5", "0.58", "3"
    ),
    PaperRow("Optimal Isometric**", None, "12.57", "1", "inf", (4 * np.pi, 1.0)),
    PaperRow("Optimal**", None, "10.9", "0.58", "inf", (4 * np.pi / _K, 1 / np.sqrt(3.0))),
)  # fmt: skip

#: the table of gnomonic map sets of the platonic solids (Sec. 3.1), as printed
PLATONIC_PAPER = (
    PaperRow("tetrahedron", "gnomonic-tetrahedron", "41.57", "0.33", "4"),
    PaperRow("cube", "cube", "24", "0.58", "6"),
    PaperRow("octahedron", "gnomonic-octahedron", "20.78", "0.58", "8"),
    PaperRow("dodecahedron", "gnomonic-dodecahedron", "16.65", "0.79", "12"),
    PaperRow("icosahedron", "gnomonic-icosahedron", "15.16", "0.79", "20"),
)


def printed_value(text):
    """The number a printed table cell stands for (``"inf"`` → ∞).

    Examples
    --------
    >>> printed_value("19.7"), printed_value("inf")
    (19.7, inf)
    """
    return float("inf") if text == "inf" else float(text)


def printed_decimals(text):
    """Decimals printed in a table cell (the paper's precision).

    Examples
    --------
    >>> printed_decimals("0.58"), printed_decimals("24"), printed_decimals("inf")
    (2, 0, 0)
    """
    return len(text.split(".")[1]) if "." in text else 0


def matches_printed(value, text):
    """Does ``value`` round to the printed cell ``text`` (``inf`` must be infinite)?

    Examples
    --------
    >>> matches_printed(19.739, "19.7"), matches_printed(0.2864, "0.29"), matches_printed(24.6, "24")
    (True, True, False)
    """
    target = printed_value(text)
    if np.isinf(target):
        return bool(np.isinf(value))
    if not np.isfinite(value):
        return False
    d = printed_decimals(text)
    return bool(abs(round(float(value), d) - target) < 0.5 * 10.0**-d)


def _change(a, b):
    if not (np.isfinite(a) and np.isfinite(b)):
        return 0.0 if a == b else float("inf")
    return abs(b - a) / abs(b) if b else abs(b - a)


def recompute_row(name, density=96, tessellate_level=None):
    """Analytic figures of one catalog map, at ``density/2`` and ``density``.

    Parameters
    ----------
    name : str
        Catalog name (see :func:`sphere.catalog.get_map`).
    density : int
        Nodes per texture height of the final evaluation.
    tessellate_level : int, optional
        Also tessellate at this level and score the mesh.

    Returns
    -------
    dict
        ``M``, ``M_2``, ``M_bound``, ``M_2_bound`` (the paper's domain: the
        components' own areas), ``M_packed``, ``M_2_packed``,
        ``M_packed_bound``, ``M_2_packed_bound`` (the packed texture),
        ``min_isotropy``, ``components``, ``aspect``, ``coverage``,
        ``density``, ``n_samples``, ``change`` (relative change of each figure
        from the half density), ``seconds``, and ``tessellated`` when asked.

    Examples
    --------
    >>> r = recompute_row("cube", density=16)
    >>> round(r["M"], 12), round(r["min_isotropy"], 4), r["components"], r["change"]["M"] < 1e-12
    (24.0, 0.5774, 6, True)
    """
    t0 = time.perf_counter()
    m = get_map(name)
    coarse = evaluate(m, max(4, density // 2))
    e = evaluate(m, density)
    keys = {
        "M": "M_components", "M_2": "M_2_components", "M_bound": "M_components_bound",
        "M_2_bound": "M_2_components_bound", "M_packed": "M_inf", "M_2_packed": "M_2",
        "M_packed_bound": "M_inf_bound", "M_2_packed_bound": "M_2_bound",
        "min_isotropy": "min_isotropy",
    }  # fmt: skip
    row = {"map": m.name, "title": m.title}
    row.update({k: getattr(e, v) for k, v in keys.items()})
    row.update(
        components=len(m.components), aspect=m.aspect, coverage=e.coverage, density=e.density,
        n_samples=e.n_samples, params=m.params,
        change={k: _change(getattr(coarse, v), getattr(e, v)) for k, v in keys.items()},
    )  # fmt: skip
    if tessellate_level:
        from .tessellate import mesh_figures, tessellate

        t1 = time.perf_counter()
        mesh = tessellate(m, tessellate_level)
        fig = mesh_figures(mesh)
        fig["level"] = int(tessellate_level)
        fig["texture_size"] = list(mesh.textures[0].size)
        fig["error_inf"] = _change(e.M_inf, fig["M_inf"]) if np.isfinite(e.M_inf) else None
        fig["error_2"] = _change(e.M_2, fig["M_2"])
        fig["seconds"] = time.perf_counter() - t1
        row["tessellated"] = fig
    row["seconds"] = time.perf_counter() - t0
    return row


def _with_paper(paper, density, tessellate_level):
    out = []
    for p in paper:
        if p.map is None:
            req, iso = p.limit
            row = {"map": None, "title": p.label, "M": req, "min_isotropy": iso, "limit": True}
        else:
            row = recompute_row(p.map, density, tessellate_level)
        row["label"] = p.label
        row["paper"] = {"M": p.requirement, "min_isotropy": p.isotropy, "components": p.components}
        row["agrees"] = {
            "M": matches_printed(row["M"], p.requirement),
            "min_isotropy": matches_printed(row["min_isotropy"], p.isotropy),
            "components": p.map is None or str(row["components"]) == p.components,
        }
        out.append(row)
    return out


def recompute_tables(maps=None, density=96, tessellate_level=None):
    """Figure 1, the platonic table and the extra maps, recomputed.

    Parameters
    ----------
    maps : sequence of str, optional
        Only these catalog names (rows of the paper's tables keep their
        printed values); default: both tables and :data:`sphere.catalog.EXTRA`.
    density : int
    tessellate_level : int, optional

    Returns
    -------
    dict
        ``{"figure1": [...], "platonic": [...], "extra": [...], "density": ...}``.
    """
    if maps:
        from .catalog import ALIASES

        wanted = [ALIASES.get(n.partition(":")[0], n.partition(":")[0]) for n in maps]
        params = {w: n for w, n in zip(wanted, maps)}
        fig1 = [p for p in FIGURE1_PAPER if p.map in wanted and ":" not in params[p.map]]
        plat = [p for p in PLATONIC_PAPER if p.map in wanted and ":" not in params[p.map]]
        in_tables = {p.map for p in fig1 + plat}
        extra = [n for w, n in zip(wanted, maps) if w not in in_tables]
    else:
        fig1, plat, extra = FIGURE1_PAPER, PLATONIC_PAPER, list(EXTRA)
    return {
        "density": int(density),
        "figure1": _with_paper(fig1, density, tessellate_level),
        "platonic": _with_paper(plat, density, tessellate_level),
        "extra": [recompute_row(n, density, tessellate_level) for n in extra],
    }
