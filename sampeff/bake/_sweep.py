"""The sweep of a bake test: its sizes, its signals and points, and the errors at one size.

Private to :mod:`sampeff.bake`, whose :func:`~sampeff.bake.bake_test` strings these
together: check the options, plan the texture sizes (and the default band
limit), draw the seeded signals and sample points once, then at each size bake
every realization into every texture domain, reconstruct at the points with
each seam treatment and collect the errors.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..errors import InvalidOptionError
from ..mesh import check_texture_size
from ._analysis import predicted_texels
from ._bake import Domain, bake_domain, face_frames
from ._reconstruct import FILTERS, reconstruct, sample_points
from ._seams import SEAM_MODES, dilated, dilation_source
from ._signal import SIGNAL_KINDS, Signal, make_signal, signal_values

__all__ = [
    "DEFAULT_BASE_TEXELS",
    "DEFAULT_FACTORS",
    "MAX_TEXELS",
    "Requirements",
    "SeamErrors",
    "check_options",
    "default_frequency",
    "draw_realizations",
    "n_faces_over_a_repeat",
    "layout_domains",
    "measure_size",
    "plan_sizes",
]

#: default sweep: these multiples of the smallest size (texel counts)
DEFAULT_FACTORS = (1, 4, 16, 64)
#: default smallest size: the layout's own texel count, at most this many texels
DEFAULT_BASE_TEXELS = 256 * 256
#: most texels of one size of a sweep (about 5800²; ~1 GB of bake and filter state)
MAX_TEXELS = 1 << 25


def check_options(frequency, texels, sizes, signal, seams, filter, points, realizations, seed,
                     gutter):  # fmt: skip
    if frequency is not None:
        if isinstance(frequency, bool) or not isinstance(frequency, int | float | np.number):
            raise InvalidOptionError(f"frequency: expected a positive number, got {frequency!r}")
        if not (math.isfinite(frequency) and frequency > 0):
            raise InvalidOptionError(
                f"frequency: expected a positive finite number, got {frequency!r}"
            )
    if texels is not None and sizes is not None:
        raise InvalidOptionError("texels and sizes: give one or the other")
    if texels is not None:
        texels = [texels] if isinstance(texels, int | np.integer) else list(texels)
        if not texels or not all(
            isinstance(n, int | np.integer) and not isinstance(n, bool) and 1 <= n <= MAX_TEXELS
            for n in texels
        ):
            raise InvalidOptionError(
                f"texels: expected texel counts from 1 to {MAX_TEXELS}, got {texels!r}"
            )
        texels = [int(n) for n in texels]
    if sizes is not None:
        sizes = list(sizes)
        checked = [check_texture_size(s) for s in sizes]
        if not checked or None in checked:
            raise InvalidOptionError(
                f"sizes: expected (W, H) pairs of positive integers, got {sizes!r}"
            )
        sizes = checked
    if not isinstance(signal, Signal) and signal not in SIGNAL_KINDS:
        raise InvalidOptionError(
            f"signal: expected one of {', '.join(SIGNAL_KINDS)} or a Signal, got {signal!r}"
        )
    seams = (seams,) if isinstance(seams, str) else tuple(seams)
    if not seams or any(s not in SEAM_MODES for s in seams) or len(set(seams)) < len(seams):
        raise InvalidOptionError(
            f"seams: expected some of {', '.join(SEAM_MODES)} (each once), got {seams!r}"
        )
    if filter not in FILTERS:
        raise InvalidOptionError(f"filter: expected one of {', '.join(FILTERS)}, got {filter!r}")
    for name, value, low in (("points", points, 1), ("realizations", realizations, 1),
                             ("seed", seed, 0), ("gutter", gutter, 0)):  # fmt: skip
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise InvalidOptionError(f"{name}: expected an integer >= {low}, got {value!r}")
    if points < realizations:
        raise InvalidOptionError(
            f"points: expected at least one point per realization ({realizations}), got {points}"
        )
    return texels, sizes, seams


def _with_sizes(mesh, texture_sizes):
    """``mesh`` with its textures resized (no copy of the arrays)."""
    textures = tuple(dataclasses.replace(t, size=s) for t, s in zip(mesh.textures, texture_sizes))
    return dataclasses.replace(mesh, textures=textures)


def _native_sizes(mesh):
    from ..api import DEFAULT_TEXTURE_SIZE

    return [tuple(t.size) if t.size is not None else DEFAULT_TEXTURE_SIZE for t in mesh.textures]


def _scaled_sizes(native, texels, tiles_per_texture):
    """Texture sizes scaled together so that all domains hold about ``texels`` texels."""
    total = sum(w * h * n for (w, h), n in zip(native, tiles_per_texture))
    scale = math.sqrt(texels / total)
    return [(max(1, round(w * scale)), max(1, round(h * scale))) for w, h in native]


def layout_domains(mesh, report):
    """The bake's :class:`Domain` of each of the report's texture domains."""
    from ..domain import uv_outside_unit_mask

    face_domain = np.asarray(report.face_arrays["domain"])
    outside = uv_outside_unit_mask(mesh.uv, mesh.uv_faces)
    mode = report.options["domain"]
    order = np.argsort(face_domain, kind="stable")
    bounds = np.searchsorted(face_domain[order], np.arange(len(report.textures) + 1))
    out = []
    for d, tex in enumerate(report.textures):
        faces = np.sort(order[bounds[d] : bounds[d + 1]])
        offset = np.zeros(2)
        if tex.tile is not None:
            t = tex.tile - 1001
            offset = np.array([t % 10, t // 10], dtype=np.float64)
        wrap = mode == "unit" and bool(outside[faces].any())
        out.append(Domain(faces, int(tex.size[0]), int(tex.size[1]), wrap, offset))
    return out


def n_faces_over_a_repeat(mesh, domains):
    """Faces of wrapping domains whose UVs span a whole texture repeat (or more)."""
    n = 0
    for d in domains:
        if d.wrap and len(d.faces):
            corners = mesh.uv[mesh.uv_faces[d.faces]]
            n += int((np.ptp(corners, axis=1) >= 1.0).any(axis=1).sum())
    return n




class Requirements:
    """The scoring reports of a mesh at the sizes of a sweep (each scored once), and the
    texel counts the scores predict there."""

    def __init__(self, mesh):
        self.mesh = mesh
        self.native = _native_sizes(mesh)
        self._reports = {}
        base = self.report(self.native)
        self.domains = layout_domains(mesh, base)
        #: domains per texture: UDIM tiles are domains of one texture, each W×H texels
        self.tiles = np.bincount(
            [int(mesh.face_texture[d.faces[0]]) for d in self.domains if len(d.faces)],
            minlength=len(mesh.textures),
        ).tolist()
        self.base = base

    def report(self, texture_sizes, coverage=0):
        """``score_mesh`` with per-face arrays at these texture sizes (``coverage``: the
        utilization grid; requirements do not need it)."""
        from ..api import score_mesh

        key = (tuple(tuple(s) for s in texture_sizes), coverage)
        if key not in self._reports:
            self._reports[key] = score_mesh(_with_sizes(self.mesh, list(key[0])), per_face=True,
                                            worst=0, coverage_resolution=coverage)  # fmt: skip
        return self._reports[key]

    def predictions(self, texture_sizes, frequency):
        """``(predicted_texels(...), report)`` at these sizes for band limit ``frequency``."""
        rep = self.report(texture_sizes)
        counts = [t.size[0] * t.size[1] for t in rep.textures]
        return predicted_texels([t.scores for t in rep.textures], counts, frequency), rep

    def texels(self, texture_sizes):
        return sum(w * h * t for (w, h), t in zip(texture_sizes, self.tiles))


def plan_sizes(req, texels, sizes, frequency):
    """The texture sizes of each step of the sweep (one ``(W, H)`` per texture), checked
    against :data:`MAX_TEXELS`."""
    base, factors, most = DEFAULT_BASE_TEXELS, DEFAULT_FACTORS, MAX_TEXELS
    native, tiles = req.native, req.tiles
    if sizes is not None:
        plan = [[s] * len(native) for s in sizes]
    elif texels is not None:
        plan = [_scaled_sizes(native, n, tiles) for n in texels]
    elif frequency is None:
        n0 = min(req.texels(native), base)
        plan = [_scaled_sizes(native, k * n0, tiles) for k in factors]
    else:
        inf_texels = req.predictions(native, frequency)[0]["M_inf"]
        plan = [_scaled_sizes(native, k * inf_texels, tiles) for k in factors]
    for s in plan:
        if req.texels(s) > most:
            shown = ", ".join(f"{w}x{h}" for w, h in s)
            raise InvalidOptionError(
                f"sizes: expected at most {most} texels per size, got {req.texels(s)} "
                f"({shown}); give a lower --frequency or smaller --texels / --sizes"
            )
    return plan


def default_frequency(req, texture_sizes):
    """The band limit ``M_inf`` says these sizes hold everywhere: ``½·√(N / M_inf)``."""
    m_inf = req.predictions(texture_sizes, 0.5)[0]["M_inf"]  # (2f)² = 1
    if not (math.isfinite(m_inf) and m_inf > 0):
        raise InvalidOptionError(
            f"{req.mesh.source}: frequency: M_inf is {m_inf:g}: no default band limit; give one"
        )
    return 0.5 * math.sqrt(req.texels(texture_sizes) / m_inf)


def draw_realizations(mesh, signal, frequency, points, realizations, seed, area, usable):
    """The signals, sample points and exact values of each realization (seeded): the same
    at every size.  Returns ``(signals, samples, exact)``, one entry per realization."""
    streams = np.random.SeedSequence(seed).spawn(2 * realizations)
    per = [points // realizations + (r < points % realizations) for r in range(realizations)]
    signals, samples, exact = [], [], []
    for r in range(realizations):
        sig = signal if isinstance(signal, Signal) else make_signal(
            signal, frequency, np.random.default_rng(streams[2 * r])
        )  # fmt: skip
        pts = sample_points(area, usable, per[r], np.random.default_rng(streams[2 * r + 1]))
        xyz = np.einsum("nk,nkd->nd", pts.barycentric, mesh.vertices[mesh.faces[pts.face]])
        signals.append(sig)
        samples.append(pts)
        exact.append(signal_values(sig, xyz))
    return signals, samples, exact


@dataclasses.dataclass
class SeamErrors:
    """The errors of one seam treatment at one size, pooled over the realizations."""

    #: (n_points,) float32 |error| of every point
    abs_error: np.ndarray
    #: Σ error², float64
    sum_sq: float
    #: (n_faces,) Σ error² per face
    face_sum_sq: np.ndarray
    #: footprint texels the ideal treatment replaced
    replaced: int = 0


def measure_size(mesh, rep, draws, seams, filter, gutter, timings, tick=None):
    """Bake every realization at the sizes of ``rep`` and reconstruct it at its points.

    Parameters
    ----------
    mesh : UVMesh
    rep : Report
        The scoring report at this size (its domains and texture sizes).
    draws : (signals, samples, exact)
        From :func:`draw_realizations`.
    seams : tuple of str
    filter : str
    gutter : int
    timings : dict
        ``bake``, ``dilate`` and ``reconstruct`` seconds are added to it.
    tick : callable(r), optional
        Called after each realization.

    Returns
    -------
    dict of SeamErrors
        By seam treatment.
    """
    signals, samples, exact = draws
    n_points = sum(len(p.face) for p in samples)
    domains = layout_domains(mesh, rep)
    frames = face_frames(mesh, domains)
    domain_of = np.asarray(rep.face_arrays["domain"])
    out = {s: SeamErrors(np.empty(n_points, dtype=np.float32), 0.0, np.zeros(mesh.n_faces))
           for s in seams}  # fmt: skip
    sources = {}  # dilation sources per domain: the coverage is the same for every signal
    offset = 0
    for r, (pts, sig) in enumerate(zip(samples, signals)):
        xy = np.einsum("nk,nkd->nd", pts.barycentric, frames.texel_corners[pts.face])
        err = {s: np.empty(len(pts.face)) for s in seams}
        for d, dom in enumerate(domains):
            on = np.flatnonzero(domain_of[pts.face] == d)
            t = time.perf_counter()
            values, owner = bake_domain(frames, dom, sig)
            timings["bake"] += time.perf_counter() - t
            if not len(on):
                continue
            sub = type(pts)(pts.face[on], pts.barycentric[on])
            for s in seams:
                texture = values
                if s == "dilate":
                    t = time.perf_counter()
                    if d not in sources:
                        sources[d] = dilation_source(owner, gutter)
                    texture = dilated(values, sources[d])
                    timings["dilate"] += time.perf_counter() - t
                t = time.perf_counter()
                got, n_rep = reconstruct(texture, owner, frames, dom, sub, xy[on], sig,
                                         filter=filter, ideal=s == "ideal")  # fmt: skip
                timings["reconstruct"] += time.perf_counter() - t
                err[s][on] = got - exact[r][on]
                out[s].replaced += n_rep
        for s in seams:
            e = err[s]
            out[s].abs_error[offset : offset + len(e)] = np.abs(e)
            out[s].sum_sq += float(np.dot(e, e))
            out[s].face_sum_sq += np.bincount(pts.face, weights=e * e, minlength=mesh.n_faces)
        offset += len(pts.face)
        if tick is not None:
            tick(r)
    return out
