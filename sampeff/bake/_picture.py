"""The picture of a bake test: errors against texels, per-face errors, error and Γ heat maps.

Drawn with :mod:`sampeff.viz.render` (matplotlib's object API, Agg), from a
:class:`~sampeff.bake.BakeTest` and its mesh; nothing here writes files.
"""

from __future__ import annotations

import math
import os

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..viz import render
from ..report import format_number
from ._analysis import FACE_PREDICTORS, MIN_FACE_POINTS

__all__ = ["bake_figure", "picture_entry"]

#: line style of each error statistic, colour of each seam treatment
_STAT_STYLE = {"rms_error": "-", "p999_error": "--", "max_error": ":"}
_SEAM_COLOR = {"ideal": "#1f5fa8", "dilate": "#c0392b"}
#: colour of each predicted size and per-face predictor
_PRED_COLOR = {"M_inf": "#222222", "M_inf_bound": "#7f7f7f", "M_2": "#2a9d5b",
               "M_2_bound": "#9ccc65", "M_bilinear": "#b8860b"}  # fmt: skip
_FACE_COLOR = {"gamma": "#e07b00", "lambda1": "#6a3d9a", "rms_singular": "#1f9e89"}


def picture_entry(result):
    """Index of the entry the per-face panels show: the ideal-seam (else first) entry of the
    middle size of the sweep."""
    sizes = sorted({e.texels for e in result.entries})
    middle = sizes[(len(sizes) - 1) // 2]
    for want in ("ideal", "dilate"):
        for i, e in enumerate(result.entries):
            if e.texels == middle and e.seams == want:
                return i
    return 0


def _errors_panel(ax, result):
    for seams in dict.fromkeys(e.seams for e in result.entries):
        rows = sorted((e for e in result.entries if e.seams == seams), key=lambda e: e.texels)
        x = [e.texels for e in rows]
        for stat, style in _STAT_STYLE.items():
            ax.plot(x, [getattr(e, stat) for e in rows], style, marker="o", markersize=3,
                    color=_SEAM_COLOR[seams], label=f"{seams} {stat.split('_')[0]}")  # fmt: skip
    for name, n in result.entries[0].predicted_texels.items():
        if math.isfinite(n) and n > 0:
            ax.axvline(n, color=_PRED_COLOR[name], linewidth=1.0, alpha=0.8)
            ax.annotate(name, (n, 1.0), xycoords=("data", "axes fraction"), rotation=90,
                        fontsize=6, va="top", ha="right", color=_PRED_COLOR[name])  # fmt: skip
    marks = [n for n in result.entries[0].predicted_texels.values() if math.isfinite(n) and n > 0]
    xs = [e.texels for e in result.entries] + marks
    ax.set_xlim(min(xs) / 1.5, max(xs) * 1.5)
    for level in (0.05, 0.01):
        ax.axhline(level, color="#bbbbbb", linewidth=0.8, linestyle="-.")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("texels (all textures)", fontsize=8)
    ax.set_ylabel("|error| (signal RMS = 1)", fontsize=8)
    ax.set_title("error against texels; vertical: N = (2f)²·M; dash-dot: 5 %, 1 %", fontsize=8)
    ax.legend(fontsize=6, ncols=2, frameon=False, loc="lower left")
    ax.tick_params(labelsize=7)


def _faces_panel(ax, result, i):
    entry = result.entries[i]
    error = result.face_error[i]
    enough = result.face_points[i] >= MIN_FACE_POINTS
    preds = result.predictors[sorted({e.texels for e in result.entries}).index(entry.texels)]
    for name, color in _FACE_COLOR.items():
        x = preds[name][enough]
        ax.scatter(x, error[enough], s=3, alpha=0.35, color=color, linewidths=0,
                   label=f"{FACE_PREDICTORS[name].split(',')[0]}  "
                         f"ρ = {format_number(entry.face_correlations[name], 3)}")  # fmt: skip
    ax.axvline(0.5, color="#444444", linewidth=0.8, linestyle="--")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("per-face predictor (cycles per texel; ½ = the alias-free limit)", fontsize=8)
    ax.set_ylabel("per-face RMS error", fontsize=8)
    ax.set_title(f"per face, {entry.texels} texels, {entry.seams} seams", fontsize=8)
    ax.legend(fontsize=6, frameon=False, loc="upper left", markerscale=3)
    ax.tick_params(labelsize=7)


def _colorbar(fig, axes, field):
    from matplotlib.cm import ScalarMappable

    bar = fig.colorbar(ScalarMappable(norm=field.norm(), cmap=field.cmap), ax=axes,
                       shrink=0.8, aspect=25, pad=0.01, extend=field.extend())  # fmt: skip
    bar.set_label(field.label, fontsize=7)
    bar.ax.tick_params(labelsize=6, which="both")


def bake_figure(mesh, result, *, up="y", width=1400, dpi=100):
    """The bake test's picture.

    Parameters
    ----------
    mesh : UVMesh
        The mesh ``result`` was measured on.
    result : BakeTest
    up : {"y", "z"}
        Up axis of the mesh, for the 3D views.
    width : int
        Pixels.
    dpi : float

    Returns
    -------
    matplotlib.figure.Figure
        Panels: errors against texels with the predicted sizes marked; per-face
        RMS error against ``f·Γ``, ``f·λ1`` and ``f·σ_rms``; per-face error and
        Γ on the UV layout (the first texture) and on the surface.
    """
    i = picture_entry(result)
    report = result.report
    fig = Figure(figsize=(width / dpi, width / dpi * 1.05), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(3, 2, height_ratios=[0.8, 1.0, 0.8])
    _errors_panel(fig.add_subplot(gs[0, 0], label="errors"), result)
    _faces_panel(fig.add_subplot(gs[0, 1], label="faces"), result, i)
    entry = result.entries[i]
    error = render.value_field(
        result.face_error[i], report.face_metrics.area_3d, cmap="magma",
        label=f"per-face RMS error\n({entry.texels} texels, {entry.seams} seams)",
    )  # fmt: skip
    gamma = render.metric_field(report, "gamma")
    more = f" (texture 1 of {len(report.textures)})" if len(report.textures) > 1 else ""
    axes_error, axes_gamma = [], []
    for col, field, store in ((0, error, axes_error), (1, gamma, axes_gamma)):
        ax = fig.add_subplot(gs[1, col], label=f"uv:{field.metric}")
        render.draw_uv(ax, mesh, report, field, 0, worst=False)
        ax.set_title(("error" if col == 0 else "Γ") + " on the UV layout" + more, fontsize=8)
        store.append(ax)
        ax = fig.add_subplot(gs[2, col], label=f"3d:{field.metric}")
        render.draw_3d(ax, mesh, field, "iso", up=up,
                       title=("error" if col == 0 else "Γ") + " on the surface")  # fmt: skip
        store.append(ax)
    _colorbar(fig, axes_error, error)
    _colorbar(fig, axes_gamma, gamma)
    fig.suptitle(
        f"bake test of {os.path.basename(result.source)}: {result.signal}, f = "
        f"{format_number(result.frequency)} cycles per world unit, {result.filter}, "
        f"{result.points} points",
        fontsize=9,
    )
    return fig
