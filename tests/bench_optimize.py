"""Measure ``sampeff optimize`` on real meshes: gains against the input and against xatlas's
area-proportional packing of the same charts, per objective and atlas shape.

    python tests/bench_optimize.py [MESH ...] [--unwrap] [--json OUT.json]

Without meshes, it reads the sample meshes of ``../shared/meshes`` when that folder is
present (it is not part of the project).  ``--unwrap`` also optimizes the xatlas, lscm and
slim unwraps of spot, bob and blub.  For each layout and objective it reports: the input's
requirement, xatlas's repacking of the same charts at their 3D area (``sampeff.pack``'s
shared packer, what unwrap and compare do), and ``optimize`` with scale only, with
similarities and with affine maps (each family packed as it would be alone: one run of the
affine optimizer packs all three), in the input's atlas shape (keep) and in the one xatlas
finds (free); the family kept; the predicted optima beside them; and the run time.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import sys
import time

import numpy as np

import sampeff
from sampeff import charts
from sampeff.pack import PACK_OPTIONS, Layout, pack_layout, packed_mesh
from sampeff.optimize import OBJECTIVE_SCORE, optimize

TRANSFORMS = ("scale", "similarity", "affine")
SHARED = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "meshes")


def _area_packing(mesh):
    """The input's charts rescaled to their 3D area and packed by xatlas (sampeff.pack)."""
    labels, _ = charts.chart_components(mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces,
                                        mesh.face_texture)  # fmt: skip
    opts = dict(PACK_OPTIONS, rotate_charts=False, rotate_charts_to_axis=False, padding=2)
    w, h = mesh.textures[0].size or (1024, 1024)
    opts["resolution"] = max(w, h)
    packed = pack_layout(mesh.vertices, mesh.faces, Layout(mesh.uv, mesh.uv_faces, labels, ()),
                         opts)  # fmt: skip
    return packed_mesh(mesh.vertices, mesh.faces, mesh, packed, ())


def run(path_or_mesh, label, objectives=("p99", "inf", "2")):
    mesh = sampeff.load(path_or_mesh) if isinstance(path_or_mesh, str) else path_or_mesh
    n_charts = charts.chart_components(mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces,
                                       mesh.face_texture)[1]  # fmt: skip
    before = sampeff.score(mesh).scores
    try:
        xatlas_scores = sampeff.score(_area_packing(mesh)).scores
    except sampeff.SampeffError as err:
        print(f"{label}: xatlas area packing failed: {err}", file=sys.stderr)
        xatlas_scores = None
    rows = []
    for objective in objectives:
        key = OBJECTIVE_SCORE[objective]
        row = {"mesh": label, "n_faces": mesh.n_faces, "n_charts": n_charts,
               "objective": objective, "input": getattr(before, key),
               "xatlas_area": getattr(xatlas_scores, key) if xatlas_scores else None}  # fmt: skip
        t = time.perf_counter()
        try:
            _, info = optimize(mesh, objective=objective, transform="affine")
        except sampeff.SampeffError as err:
            print(f"{label} {objective}: {err}", file=sys.stderr)
            rows.append(row)
            continue
        row["time"] = time.perf_counter() - t
        row["timings"] = info.timings
        row["after"] = info.after[key]
        row["after_all"] = {k: info.after[k] for k in ("M_inf", "M_2", "M_p99")}
        row["kept_input"] = any(x["kept_input"] for x in info.textures)
        row["used"] = [x["transform"] for x in info.textures]
        row["packs"] = sum(x["n_packs"] for x in info.textures)
        for name in ("predicted_scale_only", "predicted", "optimum_scale_only", "optimum"):
            row[name] = sum(x[name] for x in info.textures)
        row["other"] = info.other_aspect["scores"][key] if info.other_aspect else None
        row["other_used"] = info.other_aspect["transforms"] if info.other_aspect else None
        # every family is packed as it would be alone: its figure, texture by texture
        for transform in TRANSFORMS:
            keep = [c["after"] for x in info.textures for c in x["candidates"]
                    if c["transform"] == transform]  # fmt: skip
            row[f"{transform}_keep"] = sum(keep) if keep and None not in keep else None
            other = (info.other_aspect or {}).get("candidates") or []
            free = [c["after"] for x in other for c in x if c["transform"] == transform]
            row[f"{transform}_free"] = sum(free) if free and None not in free else None
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def _unwraps():
    out = []
    for name, path in (("spot", "spot/spot_triangulated.obj"), ("bob", "bob/bob_tri.obj"),
                       ("blub", "blub/blub_triangulated.obj")):  # fmt: skip
        full = os.path.join(SHARED, path)
        if not os.path.exists(full):
            continue
        mesh = sampeff.load(full)
        for method in ("xatlas", "lscm", "slim"):
            try:
                out.append((f"{name}+{method}", sampeff.unwrap(mesh, method)))
            except sampeff.SampeffError as err:
                print(f"{name} {method}: {err}", file=sys.stderr)
    return out


def main(argv=None):
    global TRANSFORMS
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("meshes", nargs="*")
    ap.add_argument("--unwrap", action="store_true")
    ap.add_argument("--objectives", default="p99,inf,2")
    ap.add_argument("--transforms", default=",".join(TRANSFORMS))
    ap.add_argument("--json", dest="json_out")
    args = ap.parse_args(argv)
    TRANSFORMS = tuple(args.transforms.split(","))
    paths = args.meshes or sorted(
        p for p in glob.glob(os.path.join(SHARED, "*", "*"))
        if os.path.splitext(p)[1].lower() in (".obj", ".glb", ".gltf", ".ply")
        and "quadrangulated" not in p and "control_mesh" not in p
    )  # fmt: skip
    objectives = tuple(args.objectives.split(","))
    rows = []
    for p in paths:
        try:
            m = sampeff.load(p)
        except sampeff.SampeffError as err:
            print(f"{p}: {err}", file=sys.stderr)
            continue
        n = charts.chart_components(m.vertices, m.faces, m.uv, m.uv_faces, m.face_texture)[1]
        if n < 2:
            continue
        rows += run(m, os.path.relpath(p, SHARED) if p.startswith(SHARED) else p, objectives)
    if args.unwrap:
        for label, mesh in _unwraps():
            rows += run(mesh, label, objectives)
    if args.json_out:
        with open(args.json_out, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    sys.exit(main())
