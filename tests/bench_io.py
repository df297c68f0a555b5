"""Load-time benchmark of sampeff.io against trimesh and libigl (not a test).

Run from the repository root::

    python tests/bench_io.py [--triangles 1000000] [--repeat 3] [--shared DIR]

It writes the tests' seamed grid (4 UV charts, so vt is indexed apart from v) of about
``--triangles`` triangles as OBJ ("%.6f", like most exporters) and as GLB into
a temporary folder, and times, best of ``--repeat`` in one process:
``sampeff.io`` (both OBJ engines: numpy and compiled), ``igl.readOBJ``,
``trimesh.load(path, process=False)``; plus one cold start of the sampeff
loader in a fresh interpreter (imports included).  With ``--shared DIR`` (the
folder of real meshes, when present) it also times every mesh there and
prints its face counts.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np


def seamed_grid(n_triangles, seed=0):
    """Vertices, UVs and triangles of the tests' seamed grid (4 charts), about ``n_triangles``."""
    from io_helpers import seamed_grid as quads_grid  # tests/ is on sys.path in both uses

    n = max(2, round((n_triangles / 2) ** 0.5))
    vertices, uv, q, qt = quads_grid(n, np.random.default_rng(seed))
    faces = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    uv_faces = np.concatenate([qt[:, [0, 1, 2]], qt[:, [0, 2, 3]]])
    return vertices, uv, faces, uv_faces


def write_obj(path, vertices, uv, faces, uv_faces):
    with open(path, "w") as fh:
        fh.write("# seamed grid\n")
        fh.writelines(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in vertices.tolist())
        fh.writelines(f"vt {u:.6f} {v:.6f}\n" for u, v in uv.tolist())
        corners = np.stack([faces + 1, uv_faces + 1], axis=2).reshape(-1, 6)
        fh.writelines("f {}/{} {}/{} {}/{}\n".format(*r) for r in corners.tolist())


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def best_or_nan(fn, repeat):
    """Like best(), NaN when the reader fails on the file (libigl on mixed polygons)."""
    try:
        return best(fn, repeat)
    except (RuntimeError, ValueError):
        return float("nan")


def cold(path):
    code = f"from sampeff.io import load_mesh; load_mesh({path!r})"
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, env={**os.environ, "PYTHONPATH": "."})
    return time.perf_counter() - t


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--triangles", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--shared", default=None, help="folder of real meshes to time too")
    args = parser.parse_args(argv)

    import igl
    import trimesh

    from sampeff.io import _obj, load_mesh, save_mesh
    from sampeff.mesh import make_uvmesh

    folder = tempfile.mkdtemp(prefix="sampeff-bench-")
    v, uv, f, ft = seamed_grid(args.triangles)
    obj, glb = os.path.join(folder, "grid.obj"), os.path.join(folder, "grid.glb")
    write_obj(obj, v, uv, f, ft)
    save_mesh(make_uvmesh(v, f, uv, ft), glb)
    mb = os.path.getsize(obj) / 1e6
    print(
        f"{len(f)} triangles, {len(v)} v, {len(uv)} vt; OBJ {mb:.1f} MB, GLB {os.path.getsize(glb) / 1e6:.1f} MB"
    )

    limit = _obj._NUMBA_MIN_BYTES
    rows = []
    for engine, threshold in (("numpy", 1 << 62), ("compiled", 0)):
        _obj._NUMBA_MIN_BYTES = threshold
        load_mesh(obj)  # warm: numba import and cache load happen once per process
        rows.append(
            (f"sampeff load_mesh OBJ ({engine})", best(lambda: load_mesh(obj), args.repeat))
        )
    _obj._NUMBA_MIN_BYTES = limit
    rows.append(("igl.readOBJ", best(lambda: igl.readOBJ(obj), args.repeat)))
    rows.append(
        (
            "trimesh.load(process=False) OBJ",
            best(lambda: trimesh.load(obj, process=False), args.repeat),
        )
    )
    rows.append(("sampeff load_mesh GLB", best(lambda: load_mesh(glb), args.repeat)))
    rows.append(
        (
            "trimesh.load(process=False) GLB",
            best(lambda: trimesh.load(glb, process=False), args.repeat),
        )
    )
    rows.append(("sampeff OBJ, fresh interpreter (imports included)", cold(obj)))
    for name, seconds in rows:
        print(f"{name:52s} {seconds:7.3f} s")

    if args.shared and os.path.isdir(args.shared):
        print(f"\nmeshes in {args.shared}:")
        for root, _, files in sorted(os.walk(args.shared)):
            for name in sorted(files):
                if os.path.splitext(name)[1].lower() not in (".obj", ".gltf", ".glb", ".ply"):
                    continue
                path = os.path.join(root, name)
                t = best(lambda path=path: load_mesh(path), args.repeat)
                t_tri = best_or_nan(
                    lambda path=path: trimesh.load(path, process=False), args.repeat
                )
                t_igl = (best_or_nan(lambda path=path: igl.readOBJ(path), args.repeat)
                         if name.lower().endswith(".obj") else float("nan"))  # fmt: skip
                m = load_mesh(path)
                print(
                    f"{os.path.relpath(path, args.shared):50s} sampeff {t * 1e3:7.1f} ms  "
                    f"trimesh {t_tri * 1e3:7.1f} ms  igl {t_igl * 1e3:7.1f} ms  F={m.n_faces} "
                    f"without UV={m.n_faces_without_uv} polygons={m.n_polygons}"
                )


if __name__ == "__main__":
    main()
