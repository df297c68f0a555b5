"""``sampeff bench``: generated seamed meshes, timed stage by stage against baselines.

What is measured, and how:

- **files**: :func:`seamed_mesh_arrays` at each size (10k to 4M triangles),
  written once as OBJ (``%.6f`` decimals, ``v/vt`` corners, an MTL naming a
  1024² PNG), GLB (float32, the PNG as base-colour image) and PLY (binary,
  per-face ``texcoord``) into the bench folder, and reused while the
  generator version and the file sizes stay the same;
- **end to end**: ``python -m sampeff score FILE --json -q`` in a fresh
  process: wall time, and peak memory as that process's high-water resident
  set (``VmHWM`` from ``/proc``, which is what ``ru_maxrss`` reports for a
  process started from a small shell; interpreter and numba included);
- **stages**: in a fresh worker process, after a warm-up on a tiny mesh (so
  numba's cached code is loaded, not timed), load, charts, the per-face kernel
  (Jacobian, λ1, λ2, α and exact Γ of every face, fused), the exact Γ alone,
  the λ1 bound alone, the early-exit exact L∞ (:func:`sampeff.stretch.max_gamma`),
  coverage, aggregation and the report (JSON and text);
- **baselines**, in the same run on the same files: ``trimesh.load(path,
  process=False)`` in a fresh process (the call's time; its peak memory), and for
  the kernel a naive numpy version (``V[F]`` gathers, ``np.linalg.solve``,
  ``np.linalg.svd``, the reference lattice reduction) and a C loop of the same
  arithmetic as the numba kernel (``gcc -O3``, single thread, loaded with
  ctypes; skipped without gcc);
- **first run**: ``sampeff score`` with an empty numba cache folder
  (``NUMBA_CACHE_DIR``), then again with it filled: the difference is the
  compilation, paid once per installation.

Every figure is the median over ``repeat`` runs, with min and max.  Timings
are wall-clock on a shared machine: the document records the load average
before and after.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import time

import numpy as np

__all__ = [
    "SIZES",
    "FORMATS",
    "GENERATOR_VERSION",
    "BENCH_SCHEMA",
    "parse_sizes",
    "seamed_mesh_arrays",
    "seamed_mesh",
    "bench_files",
    "naive_face_metrics",
    "run_benchmark",
    "format_tables",
]

#: size labels of ``--sizes`` and their triangle counts
SIZES = {"10k": 10_000, "100k": 100_000, "1m": 1_000_000, "4m": 4_000_000}
#: file formats the benchmark writes and reads
FORMATS = ("obj", "glb", "ply")
#: bumped when the generated meshes change (cached files are keyed by it)
GENERATOR_VERSION = 1
#: version of the JSON document of :func:`run_benchmark`
BENCH_SCHEMA = 2

#: default folder of generated files (never inside the repository)
DEFAULT_FOLDER = os.path.join(os.environ.get("TMPDIR", "/tmp"), "sampeff-bench")


#: largest benchmark mesh: 50M triangles write about 4 GB of OBJ and need ~10 GB to score
MAX_TRIANGLES = 50_000_000


def parse_sizes(text):
    """``"10k,1m"`` -> ``[("10k", 10000), ("1m", 1000000)]``; any ``<n>[k|m]`` works.

    Examples
    --------
    >>> parse_sizes("10k, 2.5M")
    [('10k', 10000), ('2.5m', 2500000)]
    """
    out = []
    for word in text.replace(" ", "").lower().split(","):
        if not word:
            continue
        scale = {"k": 1_000, "m": 1_000_000}.get(word[-1], 1)
        number = word[:-1] if scale > 1 else word
        try:
            n = round(float(number) * scale)
        except (ValueError, OverflowError):  # "abc", "inf", "nan"
            raise ValueError(f"sizes: expected numbers like 10k or 1m, got {word!r}") from None
        if n < 100:
            raise ValueError(f"sizes: expected at least 100 triangles, got {word!r}")
        if n > MAX_TRIANGLES:  # the generated files and the run must fit this machine
            raise ValueError(
                f"sizes: expected at most {MAX_TRIANGLES // 1_000_000}m triangles, got {word!r}"
            )
        out.append((word, n))
    if not out:
        raise ValueError("sizes: expected at least one size")
    return out


def seamed_mesh_arrays(n_triangles, seed=0):
    """A wavy height field cut into square UV charts, about ``n_triangles`` triangles.

    Parameters
    ----------
    n_triangles : int
        Target triangle count (the result has ``2 (k b)²`` triangles for
        ``k × k`` charts of ``b × b`` quads, the nearest such count).
    seed : int
        Seed of the small 3D jitter and the chart placements.

    Returns
    -------
    vertices : (n_vertices, 3) float64 array
    faces : (n_faces, 3) int64 array
    uv : (n_uv, 2) float64 array
    uv_faces : (n_faces, 3) int64 array

    Notes
    -----
    Every chart is a block of the grid with its own UV corners (so ``uv``
    is indexed apart from ``vertices``, and corners on chart borders are
    seams), rotated by its own angle in its cell of the atlas (so Γ < λ1 on
    most faces), scaled unequally along its two axes, and every third chart
    is mirrored.  Faces are stored chart by chart, row by row inside each
    chart, as exporters write them: neighbouring faces are near in memory.

    Examples
    --------
    >>> v, f, uv, ft = seamed_mesh_arrays(1000)
    >>> len(f), len(v) < len(uv), bool((f != ft).any())
    (968, True, True)
    """
    rng = np.random.default_rng(seed)
    side = max(2.0, math.sqrt(n_triangles / 2.0))
    k = int(min(24, max(2, round(side / 40))))  # charts per side
    b = max(2, round(side / k))  # quads per chart side
    n = k * b
    # 3D: a smooth wavy sheet with a jitter of a tenth of a cell
    xs = np.linspace(0.0, 1.0, n + 1)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    z = 0.15 * np.sin(3.0 * np.pi * gx) * np.cos(2.0 * np.pi * gy) + 0.3 * gx * gy
    z = z + rng.random(z.shape) * (0.1 / n)
    vertices = np.stack([gx.ravel(), gy.ravel(), z.ravel()], axis=1)

    # quads chart by chart, row-major inside each chart
    chart = np.repeat(np.arange(k * k), b * b)
    li = np.tile(np.repeat(np.arange(b), b), k * k)
    lj = np.tile(np.arange(b), k * k * b)
    gi = (chart // k) * b + li
    gj = (chart % k) * b + lj

    def vid(di, dj):
        return (gi + di) * (n + 1) + (gj + dj)

    def tid(di, dj):
        return chart * (b + 1) ** 2 + (li + di) * (b + 1) + (lj + dj)

    quad_v = [vid(0, 0), vid(1, 0), vid(1, 1), vid(0, 1)]
    quad_t = [tid(0, 0), tid(1, 0), tid(1, 1), tid(0, 1)]
    faces = np.empty((2 * chart.size, 3), dtype=np.int64)
    uv_faces = np.empty_like(faces)
    for out, q in ((faces, quad_v), (uv_faces, quad_t)):
        out[0::2] = np.stack([q[0], q[1], q[2]], axis=1)
        out[1::2] = np.stack([q[0], q[2], q[3]], axis=1)

    # UVs: each chart's (b+1)² grid, centred, mirrored (every third), scaled, rotated
    c = np.arange(k * k)
    theta = rng.uniform(0.0, 0.5 * np.pi, k * k)
    sx = rng.uniform(0.75, 1.0, k * k)
    sy = rng.uniform(0.75, 1.0, k * k)
    mirror = np.where(c % 3 == 2, -1.0, 1.0)
    fit = 0.95 / (np.abs(np.cos(theta)) + np.abs(np.sin(theta))) / k
    cu = ((c // k) + 0.5) / k
    cv = ((c % k) + 0.5) / k
    ti = np.repeat(np.arange(b + 1), b + 1) / b - 0.5
    tj = np.tile(np.arange(b + 1), b + 1) / b - 0.5
    pu = ti[None, :] * (sx * mirror * fit)[:, None]
    pv = tj[None, :] * (sy * fit)[:, None]
    cos, sin = np.cos(theta)[:, None], np.sin(theta)[:, None]
    u = cu[:, None] + cos * pu - sin * pv
    v = cv[:, None] + sin * pu + cos * pv
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    return vertices, faces, uv, uv_faces


def seamed_mesh(n_triangles, seed=0, *, image=None):
    """:func:`seamed_mesh_arrays` as a :class:`~sampeff.mesh.UVMesh` with one 1024² texture.

    ``image`` is the texture's file (recorded, not read).
    """
    from ..mesh import Texture, make_uvmesh

    v, f, uv, ft = seamed_mesh_arrays(n_triangles, seed)
    tex = Texture("atlas", image, (1024, 1024), ("atlas",))
    return make_uvmesh(v, f, uv, ft, textures=(tex,), source=f"<seamed {len(f)}>")


def _write_obj(path, mesh, mtl_name):
    """OBJ as exporters write it: ``%.6f`` decimals, ``v/vt`` corners, one material."""
    from ..io import write_atomic

    def write(fh):
        fh.write(f"# sampeff bench mesh, generator {GENERATOR_VERSION}\n".encode())
        fh.write(f"mtllib {mtl_name}\nusemtl atlas\n".encode())
        for fmt, rows in (("v %.6f %.6f %.6f\n", mesh.vertices), ("vt %.6f %.6f\n", mesh.uv)):
            for i in range(0, len(rows), 1 << 16):
                fh.write(
                    "".join([fmt % tuple(r) for r in rows[i : i + (1 << 16)].tolist()]).encode()
                )
        corners = np.stack([mesh.faces + 1, mesh.uv_faces + 1], axis=2).reshape(-1, 6)
        for i in range(0, len(corners), 1 << 16):
            block = corners[i : i + (1 << 16)].tolist()
            fh.write("".join(["f {}/{} {}/{} {}/{}\n".format(*r) for r in block]).encode())

    write_atomic(path, write)


def bench_files(folder, n_triangles, formats=FORMATS, *, seed=0):
    """The benchmark files of one size in ``folder``, written when missing: ``{format: path}``."""
    from ..io import save_mesh, write_atomic

    os.makedirs(folder, exist_ok=True)
    image = os.path.join(folder, "atlas.png")
    if not os.path.exists(image):
        from PIL import Image

        buf = __import__("io").BytesIO()
        Image.new("RGB", (1024, 1024), (150, 150, 150)).save(buf, "PNG")
        write_atomic(image, buf.getvalue())
    stem = os.path.join(folder, f"seamed-{n_triangles}-g{GENERATOR_VERSION}-s{seed}")
    paths = {fmt: f"{stem}.{fmt}" for fmt in formats}
    missing = [fmt for fmt, p in paths.items() if not os.path.exists(p)]
    if missing:
        mesh = seamed_mesh(n_triangles, seed, image=image)
        for fmt in missing:
            if fmt == "obj":
                mtl = f"{os.path.basename(stem)}.mtl"
                write_atomic(os.path.join(folder, mtl), "newmtl atlas\nmap_Kd atlas.png\n")
                _write_obj(paths[fmt], mesh, mtl)
            else:
                save_mesh(mesh, paths[fmt])
    return paths


# --------------------------------------------------------------------------- kernels


def naive_face_metrics(vertices, faces, uv, uv_faces, texture_size=(1024.0, 1024.0)):
    """The per-face kernel written the naive numpy way (the benchmark's baseline).

    ``V[F]`` gathers into ``(n, 3, 3)`` corner arrays, ``np.linalg.solve`` for
    the Jacobian, ``np.linalg.svd`` for λ1 ≥ λ2, and the reference lattice
    reduction (:func:`sampeff.lattice.reduce_basis`) for Γ.  No degenerate-face
    handling: it is only run on the generated meshes, which have none.

    Returns
    -------
    lambda1, lambda2, isotropy, gamma, area_3d, uv_area : (n_faces,) float64 arrays
    """
    from ..lattice import reduce_basis

    p = vertices[faces]  # (n, 3, 3)
    q = uv[uv_faces] * np.asarray(texture_size, dtype=np.float64)  # (n, 3, 2)
    e3 = p[:, 1:] - p[:, :1]  # (n, 2, 3)
    e2 = q[:, 1:] - q[:, :1]  # (n, 2, 2)
    jac = np.linalg.solve(e2, e3).transpose(0, 2, 1)  # e2 @ J.T = e3
    sig = np.linalg.svd(jac, compute_uv=False)
    ru, rv, _ = reduce_basis(jac[:, :, 0], jac[:, :, 1])
    tau = np.linalg.norm(np.cross(ru, rv), axis=1)
    gamma = tau / np.linalg.norm(ru, axis=1)
    area_3d = 0.5 * np.linalg.norm(np.cross(e3[:, 0], e3[:, 1]), axis=1)
    uv_area = 0.5 * np.linalg.det(e2)
    return sig[:, 0], sig[:, 1], sig[:, 1] / sig[:, 0], gamma, area_3d, uv_area


#: the numba kernel's arithmetic as a C loop: the reference a compiled loop can reach
C_KERNEL = r"""
#include <math.h>
#include <stdint.h>
#define SPLIT 134217729.0
static inline void two_product(double a, double b, double *p, double *e) {
    *p = a * b;
    double ca = SPLIT * a, ah = ca - (ca - a), al = a - ah;
    double cb = SPLIT * b, bh = cb - (cb - b), bl = b - bh;
    *e = ((ah * bh - *p) + ah * bl + al * bh) + al * bl;
}
void face_kernel(int64_t n, const double *V, const int64_t *F, const double *T,
                 const int64_t *FT, double w, double h, double *lam1o, double *lam2o,
                 double *iso, double *gamma, double *area3, double *uvarea, uint8_t *deg) {
    const double rtol = 1e-14;
    for (int64_t i = 0; i < n; i++) {
        const double *p0 = V + 3 * F[3 * i], *p1 = V + 3 * F[3 * i + 1], *p2 = V + 3 * F[3 * i + 2];
        double e1x = p1[0] - p0[0], e1y = p1[1] - p0[1], e1z = p1[2] - p0[2];
        double e2x = p2[0] - p0[0], e2y = p2[1] - p0[1], e2z = p2[2] - p0[2];
        const double *q0 = T + 2 * FT[3 * i], *q1 = T + 2 * FT[3 * i + 1], *q2 = T + 2 * FT[3 * i + 2];
        double d1s = (q1[0] - q0[0]) * w, d1t = (q1[1] - q0[1]) * h;
        double d2s = (q2[0] - q0[0]) * w, d2t = (q2[1] - q0[1]) * h;
        double det = d1s * d2t - d1t * d2s;
        double uvn = sqrt(d1s * d1s + d1t * d1t) * sqrt(d2s * d2s + d2t * d2t);
        int deg_uv = !(fabs(det) > rtol * uvn);
        double cx = e1y * e2z - e1z * e2y, cy = e1z * e2x - e1x * e2z, cz = e1x * e2y - e1y * e2x;
        double cn = sqrt(cx * cx + cy * cy + cz * cz);
        double n3 = sqrt(e1x * e1x + e1y * e1y + e1z * e1z) * sqrt(e2x * e2x + e2y * e2y + e2z * e2z);
        int deg_3d = !(cn > rtol * n3);
        area3[i] = 0.5 * cn;
        uvarea[i] = 0.5 * det;
        deg[i] = (uint8_t)((deg_uv && !deg_3d) | (deg_3d << 1));
        if (deg_uv || deg_3d) {
            double g = deg_3d ? 0.0 : INFINITY;
            gamma[i] = g; lam1o[i] = g; lam2o[i] = deg_3d ? 0.0 : NAN; iso[i] = NAN;
            continue;
        }
        double inv = 1.0 / det;
        double sx = (e1x * d2t - e2x * d1t) * inv, sy = (e1y * d2t - e2y * d1t) * inv;
        double sz = (e1z * d2t - e2z * d1t) * inv;
        double tx = (e2x * d1s - e1x * d2s) * inv, ty = (e2y * d1s - e1y * d2s) * inv;
        double tz = (e2z * d1s - e1z * d2s) * inv;
        double a = sx * sx + sy * sy + sz * sz, b = sx * tx + sy * ty + sz * tz;
        double c = tx * tx + ty * ty + tz * tz;
        double ux = sx, uy = sy, uz = sz, vx = tx, vy = ty, vz = tz, uu = a, vv = c, t;
        if (vv < uu) {
            t = ux; ux = vx; vx = t; t = uy; uy = vy; vy = t; t = uz; uz = vz; vz = t;
            t = uu; uu = vv; vv = t;
        }
        if (uu > 0.0 && isfinite(uu) && isfinite(vv)) {
            for (int k = 0; k < 200; k++) {
                double dot = ux * vx + uy * vy + uz * vz;
                if (2.0 * fabs(dot) <= uu) break;
                double mu = rint(dot / uu), p, e;
                if (mu == 0.0) break;
                two_product(mu, ux, &p, &e); vx = (vx - p) - e;
                two_product(mu, uy, &p, &e); vy = (vy - p) - e;
                two_product(mu, uz, &p, &e); vz = (vz - p) - e;
                vv = vx * vx + vy * vy + vz * vz;
                if (vv < uu) {
                    t = ux; ux = vx; vx = t; t = uy; uy = vy; vy = t; t = uz; uz = vz; vz = t;
                    t = uu; uu = vv; vv = t;
                } else break;
            }
        }
        double rx = uy * vz - uz * vy, ry = uz * vx - ux * vz, rz = ux * vy - uy * vx;
        double tau = sqrt(rx * rx + ry * ry + rz * rz);
        double d = a - c;
        double r = (fabs(d) < 1e150 && fabs(b) < 1e150) ? sqrt(d * d + 4.0 * (b * b))
                                                         : hypot(d, 2.0 * b);
        double l1 = sqrt(0.5 * ((a + c) + r));
        double l2 = l1 > 0.0 ? fmin(tau / l1, l1) : 0.0;
        lam1o[i] = l1; lam2o[i] = l2; iso[i] = l1 > 0.0 ? l2 / l1 : NAN;
        gamma[i] = tau / sqrt(uu);
    }
}
"""


def _c_kernel(folder):
    """The C reference loop compiled into ``folder`` (ctypes function), or None without gcc."""
    import ctypes
    import shutil

    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        return None, "no C compiler (gcc or cc) on PATH"
    os.makedirs(folder, exist_ok=True)
    src = os.path.join(folder, "face_kernel.c")
    lib = os.path.join(folder, f"face_kernel-{os.getpid()}.so")
    with open(src, "w") as fh:
        fh.write(C_KERNEL)
    cmd = [cc, "-O3", "-shared", "-fPIC", "-o", lib, src, "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode:
        return None, f"{' '.join(cmd)} failed: {proc.stderr.strip()[:200]}"
    fn = ctypes.CDLL(lib).face_kernel
    os.remove(lib)
    ptr = ctypes.c_void_p
    fn.argtypes = [ctypes.c_int64, ptr, ptr, ptr, ptr, ctypes.c_double, ctypes.c_double] + [
        ptr
    ] * 7
    fn.restype = None
    return fn, " ".join(cmd)


def _stats(times):
    t = sorted(float(x) for x in times)
    return {"median": float(np.median(t)), "min": t[0], "max": t[-1], "n": len(t)}


def _timed(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return _stats(times)


# --------------------------------------------------------------------------- workers
# Each measurement that reports memory runs in a fresh interpreter: ``python -m
# sampeff.perf.bench --worker KIND PATH REPEAT FOLDER`` prints one JSON object.


def _worker_trimesh(path, repeat, folder):
    import trimesh

    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        trimesh.load(path, process=False)
        times.append(time.perf_counter() - t)
    return {"load": _stats(times), "maxrss_mb": _rss_mb()}


def _rss_mb():
    """Peak resident memory of this process, MB: ``VmHWM`` (Linux), else ``ru_maxrss``.

    ``ru_maxrss`` of a child also counts its parent's resident set at the fork
    (Linux keeps the pre-exec high-water mark), so it overstates small children
    of a large benchmark process; ``VmHWM`` belongs to the process's own memory.
    """
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return r / (1 << 20) if sys.platform == "darwin" else r / 1024.0


#: runs ``python -m sampeff ARGS...`` and writes the process's peak memory to $SAMPEFF_BENCH_RSS
_CLI_WRAPPER = (
    "import atexit, os, runpy, sys\n"
    "def _report():\n"
    "    hwm = 'nan'\n"
    "    if os.path.exists('/proc/self/status'):\n"
    "        for line in open('/proc/self/status'):\n"
    "            if line.startswith('VmHWM:'):\n"
    "                hwm = repr(int(line.split()[1]) / 1024.0)\n"
    "    with open(os.environ['SAMPEFF_BENCH_RSS'], 'w') as fh:\n"
    "        fh.write(hwm)\n"
    "atexit.register(_report)\n"
    "sys.argv = ['sampeff'] + sys.argv[1:]\n"
    "runpy.run_module('sampeff', run_name='__main__', alter_sys=True)\n"
)


def _warm_up(n_faces):
    """Load the compiled functions a mesh of ``n_faces`` uses (from numba's cache), untimed."""
    from .. import _stretchnb as kernels
    from .. import api, stretch

    mesh = seamed_mesh(60_000 if n_faces >= 50_000 else 1_000)
    api.score_mesh(mesh)
    stretch.max_gamma(mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, (1024, 1024),
                      backend="compiled")  # fmt: skip
    kernels.face_gammas(mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces,
                        np.array([[1024.0, 1024.0]]), mesh.face_texture, np.eye(2), [0])  # fmt: skip


def _worker_stages(path, repeat, folder):
    import io as _io

    from rich.console import Console

    from .. import _stretchnb as kernels
    from .. import api, report, stretch
    from ..errors import printable
    from ..io import load_mesh

    first = load_mesh(path)  # the OBJ kernels too, for files that use them
    _warm_up(first.n_faces)
    del first
    out = {k: [] for k in ("load", "charts", "kernel", "coverage", "aggregate", "report",
                           "score_total", "gamma", "bound", "max_gamma")}  # fmt: skip
    info = {}
    for _ in range(repeat):
        t = time.perf_counter()
        mesh = load_mesh(path)
        out["load"].append(time.perf_counter() - t)
        t = time.perf_counter()
        rep = api.score_mesh(mesh)
        out["score_total"].append(time.perf_counter() - t)
        for k, name in (("charts", "charts"), ("kernel", "face_metrics"),
                        ("coverage", "coverage"), ("aggregate", "aggregate")):  # fmt: skip
            out[k].append(rep.timings[name])
        t = time.perf_counter()
        json.dumps(report.json_safe(rep.to_dict()), allow_nan=False)
        text = Console(file=_io.StringIO(), width=120)  # the table as `sampeff score` prints it
        text.print(report.report_header(rep), markup=False)
        text.print(report.score_table(rep))
        for line in report.report_lines(rep):
            text.print(printable(line), markup=False)
        out["report"].append(time.perf_counter() - t)
        size = np.array([rep.textures[0].size], dtype=np.float64)
        args = (mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, size, mesh.face_texture)
        t = time.perf_counter()
        kernels.face_gammas(*args, np.eye(2), np.arange(mesh.n_faces))
        out["gamma"].append(time.perf_counter() - t)
        t = time.perf_counter()
        kernels.face_bounds(*args)
        out["bound"].append(time.perf_counter() - t)
        t = time.perf_counter()
        mg = stretch.max_gamma(mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces, size,
                               face_texture=mesh.face_texture)  # fmt: skip
        out["max_gamma"].append(time.perf_counter() - t)
        info = {"n_faces": mesh.n_faces, "n_vertices": mesh.n_vertices, "n_uv": len(mesh.uv),
                "n_charts": rep.defects["n_charts"], "M_inf": rep.scores.M_inf,
                "max_gamma_exact_faces": mg.n_exact,
                "max_gamma_equal": bool(mg.gamma ** 2 * size[0, 0] * size[0, 1] == rep.scores.M_inf)}  # fmt: skip
        del mesh, rep
    return {"stages": {k: _stats(v) for k, v in out.items()}, "info": info,
            "maxrss_mb": _rss_mb()}  # fmt: skip


def _worker_kernel(path, repeat, folder):
    from .. import _stretchnb as kernels
    from ..io import load_mesh

    mesh = load_mesh(path)
    v, f, uv, ft = mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces
    n = mesh.n_faces
    size = np.array([[1024.0, 1024.0]])
    tex = np.zeros(1, dtype=np.int32)
    basis = np.eye(2)
    res = {"n_faces": n}
    # numba: the fused kernel into preallocated rows (as the C loop), and as the library calls it
    args = kernels._prepare(v, f, uv, ft, size, tex)
    rows = [np.empty(n) for _ in kernels.ROWS] + [np.empty(n, dtype=bool) for _ in range(2)]
    empty = [np.empty(0)] * 4

    def numba_run():
        kernels._metrics_kernel(*args, basis, True, *rows, *empty)

    numba_run()  # load from the cache
    res["numba"] = _timed(numba_run, repeat)
    res["numba_with_alloc"] = _timed(
        lambda: kernels.fused_face_metrics(v, f, uv, ft, size, tex, basis, full=False), repeat
    )
    # naive numpy, fewer repeats at large sizes (it is slow)
    naive_repeat = max(1, min(repeat, int(3e6 // max(n, 1))))
    naive = naive_face_metrics(v, f, uv, ft)
    res["numpy_naive"] = _timed(lambda: naive_face_metrics(v, f, uv, ft), naive_repeat)
    ref = dict(zip(kernels.ROWS, rows))
    res["numpy_naive_max_rel_diff_gamma"] = float(np.max(np.abs(naive[3] / ref["gamma"] - 1)))
    fn, how = _c_kernel(folder)
    res["c_compiler"] = how
    if fn is not None:
        outs = [np.empty(n) for _ in range(6)] + [np.empty(n, dtype=np.uint8)]
        ptrs = [o.ctypes.data for o in outs]
        fa, fta = np.ascontiguousarray(f, dtype=np.int64), np.ascontiguousarray(ft, dtype=np.int64)

        def c_run():
            fn(n, v.ctypes.data, fa.ctypes.data, uv.ctypes.data, fta.ctypes.data, 1024.0, 1024.0,
               *ptrs)  # fmt: skip

        c_run()
        res["c"] = _timed(c_run, repeat)
        res["c_equals_numba_gamma"] = bool(np.array_equal(outs[3], ref["gamma"]))
    res["maxrss_mb"] = _rss_mb()
    return res


_WORKERS = {"trimesh": _worker_trimesh, "stages": _worker_stages, "kernel": _worker_kernel}


def _child_env():
    from .. import _backend

    env = dict(os.environ)
    # bytecode caches as an installed package has them (a warm run reads them); the first
    # runs get a copy of sampeff without bytecode (_fresh_copy)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    if _backend.HUGEPAGE_ENV_SET:  # the command's own setting: children decide for themselves
        env.pop("NUMPY_MADVISE_HUGEPAGE", None)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _worker(kind, path, repeat, folder, env):
    argv = [sys.executable, "-m", "sampeff.perf.bench", "--worker", kind, path, str(repeat), folder]
    _, _, code, out, err = _run_wait(argv, env)
    if code != 0:
        raise RuntimeError(f"bench worker {kind} {path} failed ({code}): {err.strip()[-500:]}")
    return json.loads(out)


def _run_wait(argv, env, cwd=None):
    """Run a child: ``(wall s, ru_maxrss MB or None, returncode, stdout, stderr)``.

    The child is reaped with ``os.wait4`` for its resource usage where that
    exists (not on Windows: there ``ru_maxrss`` is None).
    """
    t = time.perf_counter()
    if not hasattr(os, "wait4"):  # pragma: no cover - Windows
        proc = subprocess.run(argv, capture_output=True, env=env, check=False)
        return (time.perf_counter() - t, None, proc.returncode, proc.stdout.decode(),
                proc.stderr.decode())  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            cwd=cwd)  # fmt: skip
    out_chunks, err_chunks = [], []
    # read both pipes to the end, then reap the child ourselves to get its rusage
    import selectors

    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ, out_chunks)
    sel.register(proc.stderr, selectors.EVENT_READ, err_chunks)
    while sel.get_map():
        for key, _ in sel.select():
            data = key.fileobj.read1(1 << 16)
            if data:
                key.data.append(data)
            else:
                sel.unregister(key.fileobj)
    sel.close()
    proc.stdout.close()
    proc.stderr.close()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t
    proc.returncode = os.waitstatus_to_exitcode(status)
    maxrss = usage.ru_maxrss / (1 << 20) if sys.platform == "darwin" else usage.ru_maxrss / 1024
    return (
        wall,
        maxrss,
        proc.returncode,
        b"".join(out_chunks).decode(),
        b"".join(err_chunks).decode(),
    )


def _cli_runs(path, repeat, env, folder, extra=()):
    """``sampeff score PATH --json -q`` ``repeat`` times: wall time and peak memory (VmHWM)."""
    rss_file = os.path.join(folder, f"rss-{os.getpid()}.txt")
    argv = [sys.executable, "-c", _CLI_WRAPPER, "score", path, "--json", "-q", *extra]
    env = dict(env, SAMPEFF_BENCH_RSS=rss_file)
    walls, rss = [], []
    for _ in range(repeat):
        wall, _, code, _, err = _run_wait(argv, env)
        if code != 0:
            raise RuntimeError(f"sampeff score {path} failed ({code}): {err.strip()[-500:]}")
        walls.append(wall)
        with open(rss_file) as fh:
            rss.append(float(fh.read()))
    os.remove(rss_file)
    return {"wall": _stats(walls), "maxrss_mb": max(rss)}


def _trimesh_process(path, repeat, env):
    """``python -c "import trimesh; trimesh.load(path)"``: the whole process, as a user runs it."""
    code = f"import trimesh; trimesh.load({path!r})"
    walls = [_run_wait([sys.executable, "-c", code], env)[0] for _ in range(repeat)]
    return _stats(walls)


def _fresh_copy(cache):
    """A copy of this sampeff (its sources and compiled loops, no bytecode) in ``cache``,
    as a fresh clone has it after ``pip install -e .``: the folder to put on PYTHONPATH."""
    import shutil

    package = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    src = os.path.join(cache, "src")
    shutil.copytree(package, os.path.join(src, "sampeff"),
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))  # fmt: skip
    return src


def _first_run(path, env, folder, repeat):
    """``sampeff score`` as in a fresh environment, then warm.

    Fresh: an empty numba cache, and this sampeff copied without bytecode (a
    fresh clone after ``pip install -e .``, whose installer compiled the
    dependencies' bytecode); warm: the same copy and cache after one run.
    """
    import shutil
    import statistics
    import tempfile

    argv = [sys.executable, "-m", "sampeff", "score", os.path.abspath(path), "--json", "-q"]

    def fresh_env(cache):
        src = _fresh_copy(cache)
        return dict(env, NUMBA_CACHE_DIR=os.path.join(cache, "numba"),
                    PYTHONPATH=src + os.pathsep + env.get("PYTHONPATH", ""))  # fmt: skip

    def run(run_env):  # in the copy's folder: `python -m` puts the working folder first
        return _run_wait(argv, run_env, cwd=run_env["PYTHONPATH"].split(os.pathsep)[0])[0]

    cold, loads, n_files = [], [], 0
    for _ in range(repeat):
        cache = tempfile.mkdtemp(prefix="first-run-", dir=folder)
        try:
            run_env = fresh_env(cache)
            loads.append(_load_average())
            cold.append(run(run_env))
            n_files = sum(len(f) for _, _, f in os.walk(os.path.join(cache, "numba")))
        finally:
            shutil.rmtree(cache, ignore_errors=True)
    cache = tempfile.mkdtemp(prefix="first-run-", dir=folder)
    try:
        run_env = fresh_env(cache)
        run(run_env)
        warm = []
        for _ in range(repeat):
            loads.append(_load_average())
            warm.append(run(run_env))
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    cold_s, warm_s = statistics.median(cold), statistics.median(warm)
    return {
        "file": path,
        "cold": _stats(cold),
        "warm": _stats(warm),
        "cold_s": cold_s,
        "warm_s": warm_s,
        "first_run_extra_s": cold_s - warm_s,
        "jit_cache_files": n_files,
        "caches": "NUMBA_CACHE_DIR: a fresh temporary folder; sampeff copied without bytecode",
        "load_average": loads,
    }


#: a real glTF scene for the first-run row, read when the project's shared meshes are
#: beside the repository (never needed: the row is left out without it)
SHARED_GLTF = os.path.join("..", "shared", "meshes", "polyhaven_dutch_ship",
                           "dutch_ship_medium_1k.gltf")  # fmt: skip


def _shared_gltf():
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    path = os.path.normpath(os.path.join(root, SHARED_GLTF))
    return path if os.path.isfile(path) else None


def _first_runs(files, sizes, env, folder, repeat, say):
    """:func:`_first_run` of the 1M files (else the largest generated) and of the shared
    glTF scene when it is there."""
    label = "1m" if "1m" in files else sizes[-1][0]
    paths = [files[label][f] for f in ("glb", "obj") if f in files[label]]
    if _shared_gltf():
        paths.append(_shared_gltf())
    out = []
    for path in paths:
        say(f"first run: {os.path.basename(path)}")
        out.append(_first_run(path, env, folder, min(repeat, 3)))
    return out


def _start_up(repeat, env):
    """``import sampeff.cli`` (in-process time, fresh interpreters) and ``sampeff --help``."""
    code = ("import time; t = time.perf_counter(); import sampeff.cli; "
            "print(time.perf_counter() - t)")  # fmt: skip
    imports, helps = [], []
    for _ in range(repeat):
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True)  # fmt: skip
        imports.append(float(out.stdout.strip()))
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "sampeff", "--help"], env=env,
                       capture_output=True, check=True)  # fmt: skip
        helps.append(time.perf_counter() - t)
    return {"import_cli": _stats(imports), "help": _stats(helps)}


def _load_average():
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def _measure_file(label, fmt, path, repeat, env, folder, one_thread, with_trimesh, say):
    """One file's entry of ``results``: the command, the stages (and on one thread), trimesh."""
    say(f"{label} {fmt}: sampeff score")
    cli = _cli_runs(path, repeat, env, folder)
    say(f"{label} {fmt}: stages")
    stages = _worker("stages", path, repeat, folder, env)
    say(f"{label} {fmt}: trimesh")
    tri = _worker("trimesh", path, repeat, folder, env) if with_trimesh else None
    entry = {"size": label, "format": fmt, "path": path, "n_faces": stages["info"]["n_faces"],
             "sampeff_score": cli, "stages": stages["stages"], "info": stages["info"],
             "stages_maxrss_mb": stages["maxrss_mb"], "trimesh": tri}  # fmt: skip
    if tri:
        t_load = tri["load"]["median"]
        in_process = stages["stages"]["load"]["median"] + stages["stages"]["score_total"]["median"]
        entry["ratios"] = {
            "score_cli_over_trimesh_load": cli["wall"]["median"] / t_load,
            "load_and_score_over_trimesh_load": in_process / t_load,
            "load_over_trimesh_load": stages["stages"]["load"]["median"] / t_load,
            "maxrss_over_trimesh": cli["maxrss_mb"] / tri["maxrss_mb"],
        }  # fmt: skip
    if one_thread:
        say(f"{label} {fmt}: stages on one thread")
        single = _worker("stages", path, repeat, folder, {**env, "SAMPEFF_THREADS": "1"})
        entry["stages_one_thread"] = single["stages"]
        entry.setdefault("ratios", {})["threads"] = {
            k: single["stages"][k]["median"] / v["median"]
            for k, v in stages["stages"].items() if v["median"] > 0
        }  # fmt: skip
    return entry


def run_benchmark(sizes, formats=FORMATS, *, repeat=5, folder=DEFAULT_FOLDER, kernel=True,
                  first_run=True, one_thread=True, small=None, progress=None):  # fmt: skip
    """Generate (or reuse) the files and measure everything; the JSON-ready document.

    Parameters
    ----------
    sizes : list of (label, n_triangles)
        As :func:`parse_sizes` returns.
    formats : sequence of {"obj", "glb", "ply"}
    repeat : int
        Runs per measurement (median, min, max).
    folder : str
        Where the generated files live (created; never the repository).
    kernel : bool
        Measure the per-face kernel against naive numpy and C at every size.
    first_run : bool
        Measure the first run in a fresh environment against a warm one (see
        :func:`_first_runs`).
    one_thread : bool
        Measure the stages again on one thread (``SAMPEFF_THREADS=1``):
        ``stages_one_thread`` and ``ratios["threads"]``, each stage's time on
        one thread over its time on all.
    small : str, optional
        A small OBJ for the start-up comparison with ``python -c "import trimesh;
        trimesh.load(...)"`` (default: the smallest generated OBJ).
    progress : callable(str), optional
        Told what is being measured.

    Returns
    -------
    dict
        ``schema``, ``machine``, ``settings``, ``files``, ``results`` (one per
        size and format), ``kernel`` (one per size), ``startup`` (``sampeff score``
        of a small file against trimesh, ``import sampeff.cli``, ``sampeff --help``),
        ``first_run`` (one per file); times in seconds, memory in MB.  The
        threads of the run are ``machine["threads"]``.
    """
    from .. import _native

    say = progress or (lambda text: None)
    env = _child_env()
    doc = {
        "schema": BENCH_SCHEMA,
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average_start": _load_average(),
            "threads": _native.threads(),  # the children inherit the environment
        },
        "settings": {
            "sizes": [s for s, _ in sizes],
            "formats": list(formats),
            "repeat": repeat,
            "folder": folder,
            "generator": GENERATOR_VERSION,
        },
        "files": [],
        "results": [],
        "kernel": [],
    }
    import numba

    doc["machine"].update(numpy=np.__version__, numba=numba.__version__)
    try:
        import trimesh

        doc["machine"]["trimesh"] = trimesh.__version__
    except ImportError:  # pragma: no cover - a required dependency
        trimesh = None
    files = {}
    for label, n in sizes:
        say(f"files {label}")
        files[label] = bench_files(folder, n, formats)
        for fmt, path in files[label].items():
            doc["files"].append({"size": label, "format": fmt, "path": path,
                                 "mb": os.path.getsize(path) / 1e6})  # fmt: skip
    for label, _ in sizes:
        for fmt in formats:
            doc["results"].append(_measure_file(label, fmt, files[label][fmt], repeat, env, folder,
                                                one_thread, trimesh is not None, say))  # fmt: skip
        if kernel:
            src = files[label].get("glb") or next(iter(files[label].values()))
            say(f"{label}: kernel")
            k = _worker("kernel", src, repeat, folder, env)
            k["size"] = label
            r = {"numpy_naive_over_numba": k["numpy_naive"]["median"] / k["numba"]["median"]}
            if "c" in k:
                r["numba_over_c"] = k["numba"]["median"] / k["c"]["median"]
                r["numba_with_alloc_over_c"] = k["numba_with_alloc"]["median"] / k["c"]["median"]
            k["ratios"] = r
            doc["kernel"].append(k)
    obj_paths = [files[label]["obj"] for label, _ in sizes if "obj" in files[label]]
    first_files = [next(iter(files[label].values())) for label, _ in sizes]
    small = small or (obj_paths[0] if obj_paths else first_files[0])
    if small:
        say("start-up")
        cli = _cli_runs(small, repeat, env, folder)
        doc["startup"] = {"file": small, "sampeff_score": cli["wall"],
                          "python_c_trimesh_load": _trimesh_process(small, repeat, env)}  # fmt: skip
        doc["startup"]["ratio"] = (doc["startup"]["sampeff_score"]["median"]
                                   / doc["startup"]["python_c_trimesh_load"]["median"])  # fmt: skip
    say("start-up: import sampeff.cli, sampeff --help")
    doc.setdefault("startup", {}).update(_start_up(repeat, env))
    if first_run:
        doc["first_run"] = _first_runs(files, sizes, env, folder, repeat, say)
    doc["machine"]["load_average_end"] = _load_average()
    return doc


# --------------------------------------------------------------------------- tables


def _ms(stat):
    if stat is None:
        return "-"
    ms = stat["median"] * 1e3
    return f"{ms:.1f}" if ms < 10 else f"{ms:.0f}"


def _s(stat):
    return "-" if stat is None else f"{stat['median']:.2f} [{stat['min']:.2f}, {stat['max']:.2f}]"


def format_tables(doc):
    """The benchmark document as plain-text tables (medians; [min, max] where shown)."""
    lines = []
    m = doc["machine"]
    lines.append(
        f"sampeff bench: {m['cpus']} cpus, python {m['python']}, numpy {m['numpy']}, "
        f"numba {m['numba']}, trimesh {m.get('trimesh', '-')}; load average "
        f"{m['load_average_start']} -> {m.get('load_average_end')}; repeat "
        f"{doc['settings']['repeat']}"
    )
    lines.append("")
    head = (f"{'size':>5} {'fmt':>4} {'faces':>9} {'MB':>6} | {'score s [min, max]':>20} "
            f"{'trimesh s':>9} {'ratio':>6} | {'peak MB':>7} {'tri MB':>7} | "
            f"{'load':>6} {'charts':>6} {'kernel':>6} {'cover':>6} {'aggr':>6} {'report':>6} "
            f"{'Γ only':>6} {'λ1':>6} {'L∞':>6}")  # fmt: skip
    lines.append(head)
    lines.append("-" * len(head))
    mb = {(f["size"], f["format"]): f["mb"] for f in doc["files"]}
    for r in doc["results"]:
        st = r["stages"]
        tri = r["trimesh"]
        ratio = r.get("ratios", {}).get("score_cli_over_trimesh_load")
        lines.append(
            f"{r['size']:>5} {r['format']:>4} {r['n_faces']:>9} {mb[(r['size'], r['format'])]:>6.1f} | "
            f"{_s(r['sampeff_score']['wall']):>20} {tri['load']['median'] if tri else math.nan:>9.2f} "
            f"{ratio if ratio is not None else math.nan:>6.2f} | "
            f"{r['sampeff_score']['maxrss_mb']:>7.0f} {tri['maxrss_mb'] if tri else math.nan:>7.0f} | "
            + " ".join(f"{_ms(st.get(k)):>6}" for k in ("load", "charts", "kernel", "coverage",
                                                          "aggregate", "report", "gamma", "bound",
                                                          "max_gamma"))
        )  # fmt: skip
    lines.append("")
    threaded = [r for r in doc["results"] if r.get("ratios", {}).get("threads")]
    if threaded:
        lines.append("")
        lines.append(f"one thread over {m.get('threads', '?')} threads (stage time ratios):")
        for r in threaded:
            t = r["ratios"]["threads"]
            lines.append(f"{r['size']:>5} {r['format']:>4} | " + " ".join(
                f"{k} {t[k]:.2f}" for k in ("load", "charts", "kernel", "coverage", "aggregate",
                                            "score_total") if k in t))  # fmt: skip
    lines.append("")
    lines.append(
        "score s: `sampeff score FILE --json -q` in a fresh process (wall); trimesh s: "
        "trimesh.load(FILE, process=False), the call alone; ratio = score / trimesh."
    )
    lines.append(
        "peak MB: that process's peak resident memory (VmHWM); tri MB: the trimesh "
        "process's.  Stage columns: ms, medians, in a warm worker (numba code loaded)."
    )
    lines.append(
        "kernel = fused per-face pass (J, λ1, λ2, α, exact Γ); Γ only / λ1 = the exact Γ "
        "and the λ1 bound alone; L∞ = early-exit exact max Γ (max_gamma)."
    )
    if doc.get("kernel"):
        lines.append("")
        head = (f"{'size':>5} {'faces':>9} | {'numba ms':>8} {'+alloc':>7} {'C ms':>7} "
                f"{'numpy ms':>9} | {'numpy/numba':>11} {'numba/C':>8} {'(+alloc)/C':>10}")  # fmt: skip
        lines.append(head)
        lines.append("-" * len(head))
        for k in doc["kernel"]:
            r = k["ratios"]
            lines.append(
                f"{k['size']:>5} {k['n_faces']:>9} | {_ms(k['numba']):>8} "
                f"{_ms(k['numba_with_alloc']):>7} {_ms(k.get('c')):>7} {_ms(k['numpy_naive']):>9} | "
                f"{r['numpy_naive_over_numba']:>11.1f} {r.get('numba_over_c', math.nan):>8.2f} "
                f"{r.get('numba_with_alloc_over_c', math.nan):>10.2f}"
            )  # fmt: skip
        lines.append(
            "numba: the package's compiled loop (sampeff/_native_loops.c, the faces split over "
            "the cores; the key keeps its name) into preallocated rows; C: the reference loop "
            "(gcc -O3, one thread, same arithmetic); +alloc: as the library calls it (fresh "
            "output arrays)."
        )
    if doc.get("startup"):
        s = doc["startup"]
        lines.append("")
        lines.append(
            f"start-up, {os.path.basename(s['file'])}: sampeff score {s['sampeff_score']['median']:.2f} s, "
            f"python -c 'import trimesh; trimesh.load(...)' {s['python_c_trimesh_load']['median']:.2f} s "
            f"(ratio {s['ratio']:.2f})"
        )
    if doc.get("startup", {}).get("import_cli"):
        s = doc["startup"]
        lines.append(
            f"import sampeff.cli {s['import_cli']['median']:.3f} s [{s['import_cli']['min']:.3f}, "
            f"{s['import_cli']['max']:.3f}]; sampeff --help {_s(s['help'])} s (whole process)"
        )
    for f in doc.get("first_run") or ():
        lines.append(
            f"first run (fresh environment: empty numba cache, sampeff without bytecode), "
            f"{os.path.basename(f['file'])}: {_s(f['cold'])} s, warm {_s(f['warm'])} s: "
            f"{f['first_run_extra_s']:+.2f} s"
        )
    lines.extend(_issue_rows(doc))
    return "\n".join(lines)


def _issue_rows(doc):
    """The headline rows: end to end against trimesh at the largest sizes, the stages of the
    largest GLB, start-up and first runs (what the README's speed section quotes)."""
    m = doc["machine"]
    load = f"{m['load_average_start']} -> {m.get('load_average_end')}"
    out = ["", f"headline (medians; load average {load})"]
    by = {(r["size"], r["format"]): r for r in doc["results"]}
    sizes = [s for s in ("4m", "1m") if any(k[0] == s for k in by)]
    for size in sizes or [doc["settings"]["sizes"][-1]]:
        for fmt in ("obj", "glb"):
            r = by.get((size, fmt))
            if r is None or not r.get("trimesh"):
                continue
            out.append(
                f"  {size} {fmt.upper()} end to end: {r['sampeff_score']['wall']['median']:.2f} s, "
                f"{r['sampeff_score']['maxrss_mb']:.0f} MB | trimesh.load "
                f"{r['trimesh']['load']['median']:.2f} s, {r['trimesh']['maxrss_mb']:.0f} MB | "
                f"ratio {r['ratios']['score_cli_over_trimesh_load']:.2f}"
            )  # fmt: skip
    glb = [r for r in doc["results"] if r["format"] == "glb"]
    if glb:
        r = glb[-1]
        st = r["stages"]
        out.append(f"  stages, {r['size']} GLB: " + ", ".join(
            f"{k} {st[k]['median']:.2f} s" for k in ("load", "charts", "kernel", "aggregate",
                                                    "coverage") if k in st))  # fmt: skip
    return out


def _main(argv):
    if len(argv) >= 2 and argv[0] == "--worker":
        from .._backend import small_pages as _small_pages

        _small_pages()  # as the command runs: the stages add up to its time
        kind, path, repeat, folder = argv[1], argv[2], int(argv[3]), argv[4]
        print(json.dumps(_WORKERS[kind](path, repeat, folder)))
        return 0
    raise SystemExit("usage: python -m sampeff.perf.bench --worker KIND PATH REPEAT FOLDER "
                     "(the command is `sampeff bench`)")  # fmt: skip


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
