"""The speed/accuracy trade, measured on one mesh (``sampeff tradeoff``).

Each way of getting a mesh's sampling requirements cheaper is timed and
compared with the exact float64 answer on the same mesh:

- **λ1 bound** instead of the exact lattice stretch Γ (``M_inf_bound``,
  ``M_2_bound``): no lattice reduction, always ≥ the exact value;
- **early-exit exact L∞** (:func:`sampeff.stretch.max_gamma`): exact Γ only
  where the λ1 bound could still beat the best Γ found — the same ``M_inf``,
  bit for bit;
- **float32** arithmetic (inputs rounded to float32, as a GLB stores them);
- **sampled L²**: ``M_2`` estimated from a uniform random sample of faces
  (1 % and 10 %), with a 95 % confidence interval (:func:`sampled_m2`); a
  sample of fewer than :data:`MIN_SAMPLE_FACES` faces gives no row.

The reference is :func:`sampeff.api.score_mesh`'s exact float64 result.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

__all__ = ["MIN_SAMPLE_FACES", "M2Estimate", "format_tradeoff", "sampled_m2", "tradeoff_rows"]

#: two-sided 95 % normal quantile
_Z95 = 1.959963984540054

#: fewest faces a sample of a share of the faces must have (``round(fraction · n_faces)``)
#: for its interval, and in :func:`tradeoff_rows` for its row: below it the normal
#: approximation of the ratio estimator, and a "1 %" label, mean nothing
MIN_SAMPLE_FACES = 30

#: sampled faces whose Γ² agree to this relative spread count as all equal
_SAME_STRETCH_RTOL = 1e-9


class M2Estimate(NamedTuple):
    """A sampled estimate of ``M_2`` with its 95 % confidence interval.

    ``low`` and ``high`` are NaN when the sample gives no interval, and
    ``reason`` then says why (else it is None).
    """

    value: float
    low: float
    high: float
    #: faces sampled (over all domains)
    n_sampled: int
    #: why there is no interval (None when there is one)
    reason: str | None = None


def _too_few_faces(fraction, n_faces):
    """Why a ``fraction`` sample of ``n_faces`` faces is too small to mean anything, or None."""
    nominal = round(fraction * n_faces)
    if nominal >= MIN_SAMPLE_FACES or nominal >= n_faces:  # big enough, or every face
        return None
    return (
        f"too few faces for a {100 * fraction:g}% sample: {n_faces} faces give {nominal}, "
        f"at least {MIN_SAMPLE_FACES} are needed"
    )


def _domain_ratio(gamma, area, n_pop):
    """Ratio estimate of ``Σ A Γ² / Σ A`` from a simple random sample, its variance, and
    whether that variance means nothing (the sampled faces with an area all have one Γ²,
    or fewer than two have an area, while some faces are not sampled)."""
    y = area * gamma * gamma
    m = len(area)
    if m == 0 or not area.sum() > 0:
        return math.nan, math.nan, m < n_pop
    r = float(y.sum() / area.sum())
    if m >= n_pop:  # every face: exact
        return r, 0.0, False
    g2 = (gamma * gamma)[area > 0]
    same = len(g2) < 2 or bool(np.ptp(g2) <= _SAME_STRETCH_RTOL * np.max(g2))
    if m < 2:
        return r, math.inf, same
    d = y - r * area
    x_bar = float(area.mean())
    var = (1.0 - m / n_pop) * float((d * d).sum() / (m - 1)) / (m * x_bar * x_bar)
    return r, var, same


def sampled_m2(mesh, fraction, *, seed=0, texture_size=None, lattice=None, face_domain=None,
               domain_samples=None, strict=False, backend="auto"):  # fmt: skip
    """``M_2`` estimated from a random ``fraction`` of the faces, with a 95 % interval.

    Parameters
    ----------
    mesh : UVMesh
    fraction : float in (0, 1]
        Share of each texture domain's faces to evaluate (at least 2 per domain).
    seed : int
        Seed of the sample (``np.random.default_rng``).
    texture_size : (int, int), optional
        As in :func:`sampeff.api.score_mesh`.
    lattice : {"rect", "hex"}, (2, 2) array-like or None
    face_domain : (n_faces,) int array, optional
        Texture domain of each face (default: its texture).
    domain_samples : sequence of float, optional
        Samples of each domain, ``domain texels / |det L|`` (default: the
        texture's ``W·H``).
    strict : bool
        Count zero-UV-area faces (then any sampled one makes the estimate ∞).
    backend : {"auto", "numpy", "compiled"}
        Kernel for the sampled faces (``auto``: compiled from 50 000 faces on).

    Returns
    -------
    M2Estimate
        With no interval (``low``, ``high`` NaN and a ``reason``) when
        ``round(fraction · n_faces)`` is below :data:`MIN_SAMPLE_FACES` (and
        not every face), or when, in a domain not sampled whole, the sampled
        faces all have the same Γ (or fewer than two have an area).

    Notes
    -----
    Per domain, the ratio estimator ``R = Σ_s A Γ² / Σ_s A`` over the sampled
    faces ``s`` (simple random sampling without replacement); its variance is
    the usual linearization ``(1 - f) s_d² / (m x̄²)`` with ``d = A Γ² - R A``
    and ``f = m / N``.  Domains are independent strata: the estimates and
    variances add up.  The interval is the normal one, ``± 1.96 σ``, with its
    lower end clipped at 0 (``M_2`` is never negative): it is honest for
    layouts whose ``M_2`` is spread over many faces, and misleading for those
    where a few slivers carry it (``M_2_top_share`` near 1): a 1 % sample
    misses them, and the interval with them.  A sample whose faces all have
    the same Γ has ``s_d = 0``: that says nothing about the faces not sampled,
    so it gives no interval rather than one of no width.  A domain sampled
    whole is exact (``f = 1``).

    Examples
    --------
    On a uniformly stretched grid every face has the same Γ, so the estimate
    is exact; but the sample cannot tell, so it gives no interval:

    >>> from sampeff.mesh import make_uvmesh
    >>> u, v = np.meshgrid(np.linspace(0, 1, 11), np.linspace(0, 1, 11))
    >>> i = (np.arange(10)[:, None] * 11 + np.arange(10)).ravel()
    >>> f = np.r_[np.c_[i, i + 1, i + 12], np.c_[i, i + 12, i + 11]]
    >>> grid = make_uvmesh(np.c_[2 * u.ravel(), v.ravel(), 0 * u.ravel()], f, np.c_[u.ravel(), v.ravel()])
    >>> est = sampled_m2(grid, 0.2, texture_size=(4, 4))
    >>> round(est.value, 9), est.n_sampled, math.isnan(est.low), est.reason[:40]
    (4.0, 40, True, 'no interval: the 40 faces sampled (of 20')

    Every face sampled, the estimate is exact and its interval has no width:

    >>> est = sampled_m2(grid, 1.0, texture_size=(4, 4))
    >>> round(est.value, 9), round(est.high - est.low, 9), est.n_sampled, est.reason
    (4.0, 0.0, 200, None)
    """
    from ..lattice import sampling_lattice

    if not 0 < fraction <= 1:
        raise ValueError(f"fraction: expected a number in (0, 1], got {fraction!r}")
    basis = sampling_lattice(lattice)
    det = abs(float(np.linalg.det(basis)))
    sizes = [tuple(texture_size) if texture_size is not None else (t.size or (1024, 1024))
             for t in mesh.textures]  # fmt: skip
    tex_size = np.asarray(sizes, dtype=np.float64)
    if face_domain is None:
        face_domain = mesh.face_texture
        domain_samples = [w * h / det for w, h in sizes]
    face_domain = np.asarray(face_domain)
    rng = np.random.default_rng(seed)
    total, var, n_sampled = 0.0, 0.0, 0
    degenerate = None  # (faces sampled, faces) of a domain whose sample has no spread
    compiled = backend == "compiled" or (backend == "auto" and mesh.n_faces >= 50_000)
    for d, samples in enumerate(domain_samples):
        ids = np.flatnonzero(face_domain == d) if len(domain_samples) > 1 else None
        n_pop = mesh.n_faces if ids is None else len(ids)
        if n_pop == 0:
            continue
        m = min(n_pop, max(2, round(fraction * n_pop)))
        pick = np.sort(rng.choice(n_pop, size=m, replace=False))
        faces = pick if ids is None else ids[pick]
        gamma, area = _sampled_gammas_areas(mesh, faces, tex_size, basis, compiled=compiled,
                                            strict=strict)  # fmt: skip
        with np.errstate(invalid="ignore", over="ignore"):
            r, v, same = _domain_ratio(gamma, area, n_pop)
        total += samples * r
        var += samples * samples * v
        n_sampled += m
        if same and degenerate is None:
            degenerate = (m, n_pop)
    return _estimate(total, var, n_sampled, degenerate, _too_few_faces(fraction, mesh.n_faces))


def _sampled_gammas_areas(mesh, faces, tex_size, basis, *, compiled, strict):
    """Γ and 3D area of the sampled ``faces``; unless ``strict``, both 0 on the faces of no
    UV area (unscored faces are part of the population with A = 0)."""
    from .._stretchnb import face_gammas_areas
    from ..stretch import face_metrics_by_texture

    if compiled:
        gamma, area, deg_uv = face_gammas_areas(
            mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, tex_size, mesh.face_texture,
            basis, faces,
        )  # fmt: skip
    else:
        fm = face_metrics_by_texture(
            mesh.vertices, mesh.faces[faces], mesh.uv, mesh.uv_faces[faces], tex_size,
            mesh.face_texture[faces], basis, full=False,
        )  # fmt: skip
        gamma, area, deg_uv = fm.gamma, fm.area_3d, fm.degenerate_uv_mask
    if not strict:  # unscored faces are part of the population with A = 0
        area = np.where(deg_uv, 0.0, area)
        gamma = np.where(deg_uv, 0.0, gamma)
    return gamma, area


def _estimate(total, var, n_sampled, degenerate, too_few):
    """The :class:`M2Estimate` of a sampled ``total`` and its variance ``var``: no interval
    when the sample is too small (``too_few`` says why), or a ``degenerate`` domain's
    ``(faces sampled, faces)`` have no spread, or there is no variance."""
    if not math.isfinite(total):  # ∞: a sampled face needs it (strict); NaN: no area
        reason = None if total > 0 else "no interval: the sampled faces have no 3D area"
        return M2Estimate(total, total, total, n_sampled, reason)
    reason = too_few
    if reason is None and degenerate is not None:
        reason = (
            f"no interval: the {degenerate[0]} faces sampled (of {degenerate[1]}) all have the "
            "same stretch, which says nothing about the faces not sampled"
        )
    if reason is None and not math.isfinite(var):
        reason = "no interval: the sample gives no variance"
    if reason is not None:
        return M2Estimate(total, math.nan, math.nan, n_sampled, reason)
    half = _Z95 * math.sqrt(var)
    return M2Estimate(total, max(0.0, total - half), total + half, n_sampled)


def _timed(fn, repeat):
    times, result = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t)
    times.sort()
    return result, {"median": float(np.median(times)), "min": times[0], "max": times[-1]}


def tradeoff_rows(mesh, *, repeat=3, texture_size=None, lattice=None, fractions=(0.01, 0.1),
                  seed=0, backend="compiled"):  # fmt: skip
    """Time and result of each cheaper way to the requirements, against exact float64.

    Parameters
    ----------
    mesh : UVMesh
    repeat : int
        Timed runs per method (median, min, max).
    texture_size, lattice
        As in :func:`sampeff.api.score_mesh`.
    fractions : sequence of float
        Shares of faces for the sampled ``M_2``.  A share whose sample,
        ``round(fraction · n_faces)``, has fewer than :data:`MIN_SAMPLE_FACES`
        faces (and is not every face) gives a row with no value, and why.
    seed : int
        Seed of the samples.
    backend : {"compiled", "numpy", "auto"}
        Backend of the float64 rows (float32 has only the compiled kernel, so
        the default compares compiled with compiled at any size).

    Returns
    -------
    dict
        ``reference`` (the exact float64 figures and ``M_2_top_share``) and
        ``rows``: ``method``, ``metric``, ``value``, ``exact``, ``rel_error``,
        ``ci`` (sampled only: the 95 % interval, lower end clipped at 0),
        ``contains_exact``, ``reason`` (why ``value`` or ``ci`` is None, else
        None), ``faces_evaluated``, ``time_s`` (median, min, max) and
        ``speedup`` against the exact float64 pass.  A sampled row too small
        to mean anything has ``value``, ``rel_error``, ``time_s`` and
        ``speedup`` None and 0 ``faces_evaluated``; one whose sample gives no
        interval (see :func:`sampled_m2`) has ``ci`` None.
    """
    from .. import api
    from ..lattice import lattice_bound_factor, sampling_lattice

    ref = api.score_mesh(mesh, texture_size=texture_size, lattice=lattice, per_face=True)
    basis = sampling_lattice(lattice)
    det = abs(float(np.linalg.det(basis)))
    tex_size = np.asarray([tuple(texture_size) if texture_size is not None else
                           (t.size or api.DEFAULT_TEXTURE_SIZE) for t in mesh.textures],
                          dtype=np.float64)  # fmt: skip
    compiled = backend == "compiled" or (backend == "auto" and mesh.n_faces >= 50_000)
    run = _Passes(
        mesh=mesh, tex_size=tex_size, basis=basis, lattice=lattice, repeat=repeat,
        compiled=compiled, backend="compiled" if compiled else "numpy",
        scored=~ref.face_metrics.degenerate_uv_mask, face_domain=ref.face_arrays["domain"],
        samples=np.array([t.domain_size[0] * t.domain_size[1] / det for t in ref.textures]),
    )  # fmt: skip
    exact_inf, exact_2 = ref.scores.M_inf, ref.scores.M_2
    bound_inf, bound_2 = ref.scores.M_inf_bound, ref.scores.M_2_bound
    rows, t_exact = _exact_rows(run, exact_inf, exact_2)
    rows += _bound_rows(run, bound_inf, bound_2, exact_inf, exact_2, t_exact)
    rows += _early_exit_rows(run, exact_inf, t_exact)
    rows += _float32_rows(run, lattice_bound_factor(basis), exact_inf, exact_2, bound_inf,
                          bound_2, t_exact)  # fmt: skip
    rows += _sampled_rows(run, fractions, exact_2, t_exact, seed=seed,
                          texture_size=texture_size)  # fmt: skip
    return {
        "source": mesh.source,
        "n_faces": mesh.n_faces,
        "lattice": ref.options["lattice"],
        "reference": {"M_inf": exact_inf, "M_2": exact_2, "M_inf_bound": bound_inf,
                      "M_2_bound": bound_2, "M_2_top_share": ref.scores.M_2_top_share},
        "repeat": repeat,
        "rows": rows,
    }  # fmt: skip


@dataclass(frozen=True)
class _Passes:
    """What every timed pass of :func:`tradeoff_rows` runs on: the mesh, its textures'
    sizes, the lattice, the scored faces and the texture domains of the reference."""

    mesh: Any
    tex_size: np.ndarray
    basis: np.ndarray
    lattice: Any
    repeat: int
    compiled: bool
    backend: str
    scored: np.ndarray
    face_domain: np.ndarray
    samples: np.ndarray

    @property
    def arrays(self):
        """``(vertices, faces, uv, uv_faces)`` of the mesh."""
        m = self.mesh
        return m.vertices, m.faces, m.uv, m.uv_faces

    def requirements(self, gamma, area, use):
        """(M_inf, M_2) summed over domains from per-face Γ (or a bound) and areas."""
        face_domain, samples, n_dom = self.face_domain, self.samples, len(self.samples)
        g = np.where(use, gamma, 0.0).astype(np.float64)
        a = np.where(use, area, 0.0).astype(np.float64)
        with np.errstate(invalid="ignore", over="ignore"):
            gmax = np.full(n_dom, -np.inf)
            np.maximum.at(gmax, face_domain, np.where(use, g, -np.inf))
            s_a = np.bincount(face_domain, weights=a, minlength=n_dom)
            s_g2 = np.bincount(face_domain, weights=np.where(a > 0, a * g * g, 0.0),
                               minlength=n_dom)  # fmt: skip
            m_inf = float((samples * gmax * gmax).sum())
            m_2 = float((samples * s_g2 / s_a).sum())
        return m_inf, m_2


def _row(method, metric, value, exact, timing, base, n_eval, ci=None, reason=None):
    """One row of :func:`tradeoff_rows`: ``value`` against ``exact``, ``timing`` against
    ``base``; ``value`` None when not given (``reason`` says why)."""
    if value is None:  # not given: ``reason`` says why
        err = speedup = None
    else:
        with np.errstate(invalid="ignore", divide="ignore"):
            err = abs(value / exact - 1.0) if exact not in (0.0,) and math.isfinite(exact) \
                else (0.0 if value == exact else math.inf)  # fmt: skip
        speedup = base["median"] / timing["median"] if timing["median"] > 0 else math.nan
    return {
        "method": method, "metric": metric, "value": value, "exact": exact,
        "rel_error": err, "ci": ci,
        "contains_exact": None if ci is None else bool(ci[0] <= exact <= ci[1]),
        "reason": reason, "faces_evaluated": int(n_eval), "time_s": timing,
        "speedup": speedup,
    }  # fmt: skip


def _exact_rows(run, exact_inf, exact_2):
    """The exact float64 pass over every face, and its timing (the base of every speedup)."""
    from ..stretch import face_metrics_by_texture

    v, f, uv, ft = run.arrays

    def exact64():
        return face_metrics_by_texture(v, f, uv, ft, run.tex_size, run.mesh.face_texture,
                                       run.basis, backend=run.backend, full=False)  # fmt: skip

    fm, t_exact = _timed(exact64, run.repeat)
    m_inf, m_2 = run.requirements(fm.gamma, fm.area_3d, run.scored)
    return [
        _row("exact Γ, float64 (every face)", "M_inf", m_inf, exact_inf, t_exact, t_exact, len(f)),
        _row("exact Γ, float64 (every face)", "M_2", m_2, exact_2, t_exact, t_exact, len(f)),
    ], t_exact


def _bound_rows(run, bound_inf, bound_2, exact_inf, exact_2, t_exact):
    """The λ1 bound in float64: its pass timed, its values those of the reference."""
    from .. import _stretchnb as kernels
    from ..stretch import face_metrics_by_texture

    v, f, uv, ft = run.arrays
    tex_size, tex_of_face = run.tex_size, run.mesh.face_texture
    if run.compiled:

        def bounds64():
            return kernels.face_bounds(v, f, uv, ft, tex_size, tex_of_face)
    else:

        def bounds64():
            return face_metrics_by_texture(v, f, uv, ft, tex_size, tex_of_face, run.basis,
                                           backend="numpy", full=False).lambda1  # fmt: skip

    lam1, t_bound = _timed(bounds64, run.repeat)
    del lam1
    return [
        _row("λ1 bound, float64", "M_inf", bound_inf, exact_inf, t_bound, t_exact, len(f)),
        _row("λ1 bound, float64", "M_2", bound_2, exact_2, t_bound, t_exact, len(f)),
    ]


def _early_exit_rows(run, exact_inf, t_exact):
    """Exact L∞ computed only where the λ1 bound could still beat the best Γ found."""
    from ..stretch import max_gamma, max_gamma_per_domain

    v, f, uv, ft = run.arrays
    tex_size, tex_of_face, n_dom = run.tex_size, run.mesh.face_texture, len(run.samples)

    def early_exit():
        if n_dom == 1:
            return [max_gamma(v, f, uv, ft, tex_size, run.lattice, face_mask=run.scored,
                              face_texture=tex_of_face, backend=run.backend)]  # fmt: skip
        return max_gamma_per_domain(
            v, f, uv, ft, tex_size, run.lattice, face_domain=run.face_domain, n_domains=n_dom,
            face_mask=run.scored, face_texture=tex_of_face, backend=run.backend,
        )  # fmt: skip

    mg, t_mg = _timed(early_exit, run.repeat)
    m_inf_mg = float(sum(run.samples[d] * r.gamma * r.gamma for d, r in enumerate(mg)
                         if r.face >= 0))  # fmt: skip
    return [_row("exact L∞ by the λ1 bound (early exit)", "M_inf", m_inf_mg, exact_inf, t_mg,
                 t_exact, sum(r.n_exact for r in mg))]  # fmt: skip


def _float32_rows(run, factor, exact_inf, exact_2, bound_inf, bound_2, t_exact):
    """Γ and the λ1 bound in float32 (exact Γ only on the rectangular lattice)."""
    from .. import _stretchnb as kernels

    v, f, uv, ft = run.arrays
    tex_size, tex_of_face, scored = run.tex_size, run.mesh.face_texture, run.scored
    s32, t_32 = _timed(lambda: kernels.face_stretch32(v, f, uv, ft, tex_size, tex_of_face),
                       run.repeat)  # fmt: skip
    g32 = s32[0].astype(np.float64)
    l32 = s32[1].astype(np.float64) * factor
    a32 = s32[2].astype(np.float64)
    use32 = scored if run.lattice in (None, "rect") else np.zeros(len(f), dtype=bool)
    rows = []
    if use32.any():
        m_inf32, m_2_32 = run.requirements(g32, a32, use32)
        rows.append(_row("exact Γ, float32", "M_inf", m_inf32, exact_inf, t_32, t_exact, len(f)))
        rows.append(_row("exact Γ, float32", "M_2", m_2_32, exact_2, t_32, t_exact, len(f)))
    b_inf32, b_2_32 = run.requirements(l32, a32, scored)
    rows.append(_row("λ1 bound, float32", "M_inf", b_inf32, bound_inf, t_32, t_exact, len(f)))
    rows.append(_row("λ1 bound, float32", "M_2", b_2_32, bound_2, t_32, t_exact, len(f)))
    return rows


def _sampled_rows(run, fractions, exact_2, t_exact, *, seed, texture_size):
    """``M_2`` from a random share of the faces, one row per share in ``fractions``."""
    rows = []
    for frac in fractions:
        label = f"sampled L², {frac:.0%} of faces"
        too_few = _too_few_faces(frac, run.mesh.n_faces)
        if too_few is not None:
            rows.append(_row(label, "M_2", None, exact_2, None, t_exact, 0, reason=too_few))
            continue
        est, t_s = _timed(lambda frac=frac: sampled_m2(
            run.mesh, frac, seed=seed, texture_size=texture_size, lattice=run.lattice,
            face_domain=run.face_domain, domain_samples=run.samples, backend=run.backend),
            run.repeat)  # fmt: skip
        ci = None if est.reason is not None else [est.low, est.high]
        rows.append(_row(label, "M_2", est.value, exact_2, t_s, t_exact, est.n_sampled, ci=ci,
                         reason=est.reason))  # fmt: skip
    return rows

def format_tradeoff(doc):
    """The rows of :func:`tradeoff_rows` as a plain-text table."""
    from ..report import format_number, format_share

    ref = doc["reference"]
    lines = [
        (
            f"{doc['source']}: {doc['n_faces']} triangles, lattice {doc['lattice']}; exact float64: "
            f"M_inf {format_number(ref['M_inf'])}, M_2 {format_number(ref['M_2'])}; the worst 0.1% "
            f"of the surface carries {format_share(ref['M_2_top_share'])} of M_2"
        ),
        "",
        (
            f"{'method':<40} {'metric':<6} {'value':>11} {'rel. error':>10} {'95% interval':>25} "
            f"{'faces':>9} {'ms':>8} {'speedup':>7}"
        ),
    ]
    lines.append("-" * len(lines[-1]))
    notes = []
    for r in doc["rows"]:
        if r["value"] is None:
            lines.append(f"{r['method']:<40} {r['metric']:<6} not given: {r['reason']}")
            continue
        ci = ""
        if r["ci"] is not None:
            ci = f"[{format_number(r['ci'][0])}, {format_number(r['ci'][1])}]"
            ci += "" if r["contains_exact"] else " miss"
        elif r.get("reason"):
            notes.append(f"{r['method']}: {r['reason']}.")
            ci = f"none ({len(notes)})"
        lines.append(
            f"{r['method']:<40} {r['metric']:<6} {format_number(r['value']):>11} "
            f"{format_number(r['rel_error'], 2):>10} {ci:>25} {r['faces_evaluated']:>9} "
            f"{r['time_s']['median'] * 1e3:>8.2f} {r['speedup']:>7.1f}"
        )
    lines.append("")
    lines.extend(f"({i}) {note}" for i, note in enumerate(notes, 1))
    lines.append("rel. error: against exact float64 (the λ1-bound rows of float32 against the "
                 "float64 bound); ms: median of the per-face pass alone; speedup: against the "
                 "exact float64 pass.")  # fmt: skip
    lines.append(f"95% interval: the normal one, ±1.96 standard errors of the sampled ratio "
                 f"estimator, its lower end clipped at 0 (none from a sample of under "
                 f"{MIN_SAMPLE_FACES} faces, or of faces all of one stretch).")  # fmt: skip
    return "\n".join(lines)
