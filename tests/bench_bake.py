"""Do the numbers hold?  The bake-test measurements of the README, regenerated (not a test).

Run from the repository root::

    python tests/bench_bake.py [--part rank|faces|factor|all] [--layouts DIR] [--quick]

Parts (markdown tables on stdout, progress on stderr; ``--json OUT`` also writes the raw rows):

- ``rank``: at one texel count and one band limit per mesh, the errors of the project's
  sphere meshes (``meshes/sphere-*.obj``) and of the layouts in ``--layouts DIR`` (the
  ``<mesh>.<method>.obj`` files that ``sampeff compare MESH --output-dir DIR`` writes; the
  benchmark reads a folder of real meshes only when it is given), with the rank
  correlations of the errors with the scores;
- ``faces``: which per-face quantity (f·Γ, f·λ1, f·σ_rms) per-face error follows, per
  filter, on LDEA, the hexagonal band and a uniform 4:1 chart rotated 0°, 22.5° and 45°
  against the texel grid;
- ``factor``: for each signal kind, p99.9 error against ``k`` in ``N = k·(2f)²·M_inf``,
  and the ``k`` that 5 % and 1 % need, with the same ``k`` expressed against other
  requirements (the one whose ``k`` varies least across layouts predicts filtered error).

``--quick`` uses fewer points, realizations and sizes (a smoke run of a few minutes).
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import sys
import time

import numpy as np

SPHERES = ["cube", "latlong", "dual-equidistant", "ldea", "polar-capped-stretch-invariant",
           "polar-capped-hexagonal"]  # fmt: skip
#: scores the rank correlations are taken with: (score, error statistic)
RANK_PAIRS = [("M_inf", "p999"), ("M_inf_bound", "p999"), ("M_p99", "p999"),
              ("M_bilinear", "p999"), ("M_bilinear", "rms"),
              ("M_2", "rms"), ("M_2_bound", "rms"), ("sander_L2", "rms"),
              ("sander_Linf", "p999"), ("density_mean", "rms"),
              ("density_mean", "p999")]  # fmt: skip


def say(text):
    print(f"bench_bake: {text}", file=sys.stderr, flush=True)


def sphere_mesh(name):
    from sampeff import load

    return load(os.path.join("meshes", f"sphere-{name}.obj"))


def rotated_chart(degrees, n=16):
    """A flat unit square, stretched 4:1 in UV (λ1 = 4 λ2 everywhere) and rotated by
    ``degrees`` against the texel grid, in the middle of a square texture (the same texel
    size in world units at every angle; 2·n² faces)."""
    from sampeff.mesh import Texture, make_uvmesh

    g = np.linspace(0.0, 1.0, n + 1)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    i = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]).ravel()
    faces = np.r_[np.c_[i, i + 1, i + n + 2], np.c_[i, i + n + 2, i + n + 1]]
    t = math.radians(degrees)
    rot = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    uv = 0.5 + (np.c_[(x - 0.5) / 4.0, y - 0.5]) @ rot.T
    v = np.c_[x, y, np.zeros_like(x)]
    tex = Texture(f"chart-4x1-{degrees:g}", size=(1024, 1024))
    return make_uvmesh(v, faces, uv, textures=[tex])


def requirements(result):
    """Requirements of the first size's layout: the scores plus candidates from other
    per-face quantities (single texture domain): ``W·H·q²`` at the max, the 99.9th and 99th
    area percentiles and the area mean, for q = Γ, λ1, σ_rms."""
    from sampeff.aggregate import area_weighted_quantile

    rep = result.report
    out = {k: result.scores[k]
           for k in ("M_inf", "M_inf_bound", "M_2", "M_2_bound", "M_p99", "M_bilinear")}
    if len(rep.textures) != 1:
        return out
    w, h = rep.textures[0].domain_size
    fm = rep.face_metrics
    ok = ~(fm.degenerate_uv_mask | fm.degenerate_3d_mask)
    area = fm.area_3d[ok]
    qs = {"gamma": fm.gamma[ok], "lambda1": fm.lambda1[ok],
          "rms_singular": np.sqrt(0.5 * (fm.lambda1[ok] ** 2 + fm.lambda2[ok] ** 2))}  # fmt: skip
    for name, q in qs.items():
        q2 = q * q
        out[f"{name}:max"] = w * h * float(q2.max())
        out[f"{name}:p999"] = w * h * area_weighted_quantile(q2, area, 0.999)
        out[f"{name}:p99"] = w * h * area_weighted_quantile(q2, area, 0.99)
        out[f"{name}:mean"] = w * h * float((area * q2).sum() / area.sum())
    return out


def run(mesh, label, **options):
    from sampeff.bake import bake_test

    t = time.perf_counter()
    r = bake_test(mesh, **options)
    say(f"{label}: {len(r.entries)} entries in {time.perf_counter() - t:.1f} s")
    return r


def spearman(x, y):
    from sampeff.bake._analysis import rank_correlation

    return rank_correlation(x, y)


def fmt(x, digits=3):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


# --------------------------------------------------------------------------- rank


def layout_sets(layout_dir, originals=()):
    """``{group: [(label, mesh)]}``: the spheres, and each mesh's layouts in ``layout_dir``
    (with the file it was unwrapped from, from ``originals``, as "original")."""
    from sampeff import load

    groups = {"spheres": [(name, sphere_mesh(name)) for name in SPHERES]}
    if layout_dir:
        for path in sorted(glob.glob(os.path.join(layout_dir, "*.obj"))):
            stem, method = os.path.basename(path)[:-4].rsplit(".", 1)
            groups.setdefault(stem, []).append((method, load(path)))
    for path in originals:
        stem = os.path.splitext(os.path.basename(path))[0]
        groups.setdefault(stem, []).append(("original", load(path)))
    return groups


def part_rank(args, out):
    from sampeff.bake import bake_test

    texels = args.texels
    for group, layouts in layout_sets(args.layouts, args.originals).items():
        # one band limit per group: the first layout (cube, xatlas) at k_2 = 16 for M_2
        ref = dict(layouts).get("xatlas", layouts[0][1])
        probe = bake_test(ref, texels=[texels], points=1000, realizations=1, seams="ideal")
        m_2 = probe.entries[0].predicted_texels["M_2"] / (2 * probe.frequency) ** 2
        f = 0.5 * math.sqrt(texels / (16.0 * m_2))
        rows = []
        for label, mesh in layouts:
            r = run(mesh, f"{group}/{label}", frequency=f, texels=[texels], points=args.points,
                    realizations=args.realizations, seed=1)  # fmt: skip
            e = {x.seams: x for x in r.entries}
            req = requirements(r)
            rows.append({
                **{f"req {k}": v for k, v in req.items() if ":" in k},
                "layout": label, "frequency": f, "texels": e["ideal"].texels,
                **{k: r.scores[k] for k in ("M_inf", "M_inf_bound", "M_p99", "M_bilinear", "M_2",
                                            "M_2_bound", "sander_L2", "sander_Linf",
                                            "density_mean", "utilization")},
                "k_inf": e["ideal"].k,
                **{f"{s}_{stat}": getattr(e[s], f"{stat}_error") for s in e
                   for stat in ("rms", "p999", "max")},
            })  # fmt: skip
        out.setdefault("rank", {})[group] = rows
        print(f"\n### {group}: {rows[0]['texels']} texels, f = {fmt(f, 4)}\n")
        cols = ["layout", "M_inf", "M_inf_bound", "M_p99", "M_bilinear", "M_2", "M_2_bound",
                "sander_L2",
                "sander_Linf", "density_mean", "k_inf", "ideal_rms", "ideal_p999",
                "ideal_max", "dilate_rms", "dilate_p999", "dilate_max"]  # fmt: skip
        print(table(cols, [[row[c] for c in cols] for row in rows]))
        corr = []
        for score, stat in RANK_PAIRS:
            for seams in ("ideal", "dilate"):
                corr.append([score, f"{seams} {stat}", spearman(
                    [row[score] for row in rows], [row[f"{seams}_{stat}"] for row in rows])])
        for key in [c for c in rows[0] if c.startswith("req ")]:
            for stat in ("p999", "rms"):
                corr.append([key[4:], f"ideal {stat}", spearman(
                    [row[key] for row in rows], [row[f"ideal_{stat}"] for row in rows])])
        out.setdefault("rank_correlations", {})[group] = corr
        print(f"\nSpearman ρ over {len(rows)} layouts:\n")
        print(table(["score", "error", "ρ"], corr))


# --------------------------------------------------------------------------- faces


def part_faces(args, out):
    from sampeff.bake import bake_test
    from sampeff.bake._analysis import MIN_FACE_POINTS

    layouts = [("ldea", sphere_mesh("ldea")),
               ("hexagonal band", sphere_mesh("polar-capped-hexagonal"))]  # fmt: skip
    layouts += [(f"4:1 chart {d:g}°", rotated_chart(d)) for d in (0, 22.5, 45)]
    rows, pooled = [], {}
    for filt in ("bilinear", "bicubic", "lanczos"):
        pool = {"error": [], "gamma": [], "lambda1": [], "rms_singular": []}
        for label, mesh in layouts:
            if label.startswith("4:1"):  # λ1 = 4/1024 world units per texel: f·λ1 = 1/8
                opts = {"frequency": 0.125 * 1024 / 4, "sizes": [(1024, 1024)]}
            else:
                probe = bake_test(mesh, texels=[args.texels], points=1000, realizations=1,
                                  seams="ideal")  # fmt: skip
                opts = {"frequency": probe.frequency / 4.0, "texels": [args.texels]}  # k = 16
            r = run(mesh, f"{label} {filt}", filter=filt, seams="ideal", points=args.points,
                    realizations=args.realizations, seed=2, **opts)  # fmt: skip
            e = r.entries[0]
            enough = r.face_points[0] >= MIN_FACE_POINTS
            p = r.predictors[0]
            med = {k: float(np.median(v[enough])) for k, v in p.items()}
            rows.append([filt, label, med["gamma"], med["lambda1"], med["rms_singular"],
                         e.rms_error, e.p999_error, e.face_correlations["gamma"],
                         e.face_correlations["lambda1"], e.face_correlations["rms_singular"]])
            pool["error"].append(r.face_error[0][enough])
            for k in ("gamma", "lambda1", "rms_singular"):
                pool[k].append(p[k][enough])
        err = np.concatenate(pool["error"])
        pooled[filt] = {k: spearman(np.concatenate(pool[k]), err)
                        for k in ("gamma", "lambda1", "rms_singular")}  # fmt: skip
    out["faces"] = rows
    out["faces_pooled"] = pooled
    print("\n### per-face error against per-face predictors (ideal seams)\n")
    print(table(["filter", "layout", "median f·Γ", "median f·λ1", "median f·σ_rms", "rms",
                 "p99.9", "ρ Γ", "ρ λ1", "ρ σ_rms"], rows))  # fmt: skip
    print("\nPooled over the five layouts (faces of all):\n")
    print(table(["filter", "ρ Γ", "ρ λ1", "ρ σ_rms"],
                [[k, v["gamma"], v["lambda1"], v["rms_singular"]] for k, v in pooled.items()]))


# --------------------------------------------------------------------------- factor


def part_factor(args, out):
    from sampeff.bake import bake_test
    from sampeff.bake._analysis import required_factor

    factors = args.factors
    layouts = [(name, sphere_mesh(name)) for name in SPHERES]
    for group, items in layout_sets(args.layouts, args.originals).items():
        if group != "spheres":
            layouts += [(f"{group}/{label}", m) for label, m in items
                        if label in ("xatlas", "original")]  # fmt: skip
    results = []
    for kind in args.signals:
        for label, mesh in layouts:
            probe = bake_test(mesh, texels=[1 << 16], points=1000, realizations=1,
                              seams="ideal")  # fmt: skip
            pred = probe.entries[0].predicted_texels
            scale = (2 * probe.frequency) ** 2
            m_inf = pred["M_inf"] / scale
            # the sweep is in k against M_inf on the spheres; on real meshes, whose M_inf one
            # sliver sets, against M_2 (k against every requirement follows below)
            ref = "M_inf" if label in SPHERES else "M_2"
            m_ref = pred[ref] / scale
            # the largest size has args.max_texels: f from the largest factor
            f = 0.5 * math.sqrt(args.max_texels / (max(factors) * m_ref))
            texels = [max(16, round(k * (2 * f) ** 2 * m_ref)) for k in factors]
            r = run(mesh, f"{kind} {label}", signal=kind, frequency=f, texels=texels,
                    points=args.points, realizations=args.realizations, seed=3)  # fmt: skip
            req = requirements(r)
            for seams in ("ideal", "dilate"):
                es = [e for e in r.entries if e.seams == seams]
                ks = [e.k * m_inf / m_ref for e in es]
                p999 = [e.p999_error for e in es]
                rms = [e.rms_error for e in es]
                k5, k1 = required_factor(ks, p999, 0.05), required_factor(ks, p999, 0.01)
                n5 = k5 * (2 * f) ** 2 * m_ref
                n1 = k1 * (2 * f) ** 2 * m_ref
                results.append({
                    "signal": kind, "layout": label, "seams": seams, "frequency": f,
                    "against": ref, "k": ks, "p999": p999, "rms": rms, "k5": k5, "k1": k1,
                    "k5_by": {name: n5 / ((2 * f) ** 2 * m) for name, m in req.items()},
                    "k1_by": {name: n1 / ((2 * f) ** 2 * m) for name, m in req.items()},
                })  # fmt: skip
    out["factor"] = results
    print("\n### p99.9 error against k = N / ((2f)²·M), M = M_inf (spheres) or M_2\n")
    head = ["signal", "layout", "seams", "M"] + [f"k={k:g}" for k in factors]
    head += ["k 5 %", "k 1 %", "k 5 % by M_inf", "k 1 % by M_inf"]
    print(table(head, [[x["signal"], x["layout"], x["seams"], x["against"], *x["p999"],
                        x["k5"], x["k1"], x["k5_by"]["M_inf"], x["k1_by"]["M_inf"]]
                       for x in results]))  # fmt: skip
    # which requirement makes the needed factor most uniform across layouts
    names = list(results[0]["k5_by"]) if results else []
    rows = []
    for kind in args.signals:
        for target in ("k5_by", "k1_by"):
            sel = [x for x in results if x["signal"] == kind and x["seams"] == "ideal"]
            for name in names:
                v = np.array([x[target][name] for x in sel if name in x[target]])
                v = v[np.isfinite(v) & (v > 0)]
                if len(v) < 2:
                    continue
                spread = float(np.exp(np.std(np.log(v))))
                rows.append([kind, target[:2].replace("k5", "5 %").replace("k1", "1 %"), name,
                             float(np.median(v)), float(v.min()), float(v.max()), spread])
    out["factor_by_requirement"] = rows
    print("\n### the factor k needed, against each requirement (ideal seams; spread: geometric"
          " standard deviation across layouts, 1 = the same k everywhere)\n")
    print(table(["signal", "p99.9 target", "requirement", "median k", "min k", "max k",
                 "spread"], rows))  # fmt: skip


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--part", choices=["rank", "faces", "factor", "all"], default="all")
    p.add_argument("--layouts", metavar="DIR",
                   help="folder of <mesh>.<method>.obj layouts (sampeff compare --output-dir)")
    p.add_argument("--originals", nargs="*", default=[], metavar="MESH",
                   help="the meshes the layouts were unwrapped from (their own UVs join the "
                        "ranking as 'original')")
    p.add_argument("--texels", type=int, default=1 << 20)
    p.add_argument("--points", type=int, default=10**6)
    p.add_argument("--realizations", type=int, default=4)
    p.add_argument("--signals", default="waves,broad,noise")
    p.add_argument("--factors", default="4,8,16,32,64,128,256,512,1024")
    p.add_argument("--max-texels", type=int, default=1 << 24)
    p.add_argument("--quick", action="store_true")
    p.add_argument("--json", metavar="OUT")
    args = p.parse_args(argv)
    args.signals = args.signals.split(",")
    args.factors = [float(x) for x in args.factors.split(",")]
    if args.quick:
        args.points, args.realizations, args.texels = 200_000, 2, 1 << 18
        args.max_texels = 1 << 21
    out = {"options": {k: v for k, v in vars(args).items()}}
    t = time.perf_counter()
    for part, func in (("rank", part_rank), ("faces", part_faces), ("factor", part_factor)):
        if args.part in (part, "all"):
            func(args, out)
    say(f"done in {time.perf_counter() - t:.0f} s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=float)


if __name__ == "__main__":
    main()
