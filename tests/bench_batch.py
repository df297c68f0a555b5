"""Throughput of ``sampeff batch``: one machine, a Dask cluster, reruns, and kills.

    python tests/bench_batch.py [--files 500] [--sources DIR] [--dir DIR] [--loop 40] [--json OUT]

Generates ``--files`` meshes of 1k-20k triangles from the UV-mapped meshes found
under ``--sources`` (default: the sample meshes of ``../shared/meshes``; a region of faces around a random vertex of
a random mesh, a random rotation, anisotropic scale and translation, and a
random affine map, a mirror or a jitter of the UVs; OBJ with a shared texture,
GLB or PLY) into ``DIR/library`` (default ``$TMPDIR/sampeff-bench-batch``), then
measures, each in a fresh database:

- files per second with ``--jobs 1`` and ``--jobs 2``, and for a loop of
  ``sampeff score FILE --json -q`` processes over the first ``--loop`` files;
- the per-file overhead of a warm worker on a 1k-triangle file: a batch of 200
  copies through one worker, its wall time per file (less one worker start-up)
  against the time each file took inside the worker (what the pipes, the
  coordinator and the database commit add), and :func:`sampeff.batch._task.score_task`
  in this process for reference;
- the same files through a Dask scheduler and two workers started as separate
  processes on 127.0.0.1 (``dask scheduler``, ``dask worker``): rows identical to
  ``--jobs 2`` (every column but row id, run, time, timings, worker), and its rate;
- a rerun with nothing changed (``--jobs 2``), against the first run;
- a worker killed (SIGKILL) and then the coordinating process killed mid-run:
  what the database holds, and the rerun that completes it.

The machine's load average is recorded with the numbers: compare within one run.
"""

import argparse
import glob
import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time

import numpy as np

SHARED = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "meshes")
CIRCUMSTANCES = {"result_id", "seconds", "timings", "scored_at", "run_id", "worker"}


def say(text):
    print(f"bench: {text}", file=sys.stderr, flush=True)


def sources(folder=SHARED):
    """The meshes under ``folder`` with at least 1000 UV-mapped triangles."""
    import sampeff

    out = []
    for path in sorted(glob.glob(os.path.join(folder, "**", "*"), recursive=True)):
        if os.path.splitext(path)[1].lower() not in (".obj", ".glb", ".gltf", ".ply"):
            continue
        try:
            mesh = sampeff.load(path)
        except (sampeff.SampeffError, OSError) as err:  # not a source
            say(f"left out {path}: {err}")
        else:
            if mesh.n_faces >= 1000:
                out.append(mesh)
    return out


def region(mesh, k, rng):
    """About ``k`` faces around a random face (by distance of the face centres), compacted."""
    from sampeff.mesh import make_uvmesh

    centres = mesh.vertices[mesh.faces].mean(axis=1)
    seed = centres[rng.integers(len(centres))]
    keep = np.sort(np.argsort(np.linalg.norm(centres - seed, axis=1), kind="stable")[:k])
    f, ft = mesh.faces[keep], mesh.uv_faces[keep]
    vi, f = np.unique(f, return_inverse=True)
    ti, ft = np.unique(ft, return_inverse=True)
    return make_uvmesh(mesh.vertices[vi], f.reshape(-1, 3), mesh.uv[ti], ft.reshape(-1, 3))


def edited(mesh, rng, texture):
    """A random rotation, anisotropic scale and translation; a random UV edit."""
    from sampeff.mesh import Texture

    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    v = mesh.vertices @ (q * rng.uniform(0.3, 3.0, 3)) + rng.normal(size=3) * 10
    uv = mesh.uv.copy()
    kind = rng.integers(4)
    if kind == 0:  # an affine map of the layout, kept inside the unit square
        a = np.eye(2) + rng.normal(scale=0.25, size=(2, 2))
        uv = uv @ a.T
    elif kind == 1:  # mirrored
        uv[:, 0] = 1 - uv[:, 0]
    elif kind == 2:  # jittered
        uv = uv + rng.normal(scale=2e-4, size=uv.shape)
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    uv = (uv - lo) / np.maximum(hi - lo, 1e-12) * 0.98 + 0.01
    return mesh.replace(vertices=v, uv=uv, textures=(Texture("skin", image=texture),))


def make_files(folder, n, seed=2026, source_folder=SHARED):
    """Write ``n`` meshes of 1k-20k faces into ``folder``; reuse them when already there."""
    from PIL import Image

    from sampeff.io import save_mesh

    marker = os.path.join(folder, f".complete-{n}-{seed}")
    if os.path.exists(marker):
        return sorted(p for p in glob.glob(os.path.join(folder, "**", "*.*"), recursive=True)
                      if p.endswith((".obj", ".glb", ".ply")))  # fmt: skip
    shutil.rmtree(folder, ignore_errors=True)
    os.makedirs(folder)
    texture = os.path.join(folder, "texture.png")
    Image.new("RGB", (1024, 512), (120, 120, 120)).save(texture)
    meshes = sources(source_folder)
    if not meshes:
        raise SystemExit(f"bench: no UV-mapped meshes of 1000 triangles or more in {source_folder}")
    rng = np.random.default_rng(seed)
    paths = []
    for i in range(n):
        src = meshes[rng.integers(len(meshes))]
        k = int(min(src.n_faces, rng.integers(1000, 20001)))
        suffix = (".obj", ".obj", ".glb", ".ply")[i % 4]
        mesh = edited(region(src, k, rng), rng, texture if suffix == ".obj" else None)
        sub = os.path.join(folder, f"set{i % 10}")
        os.makedirs(sub, exist_ok=True)
        path = os.path.join(sub, f"asset{i:04d}{suffix}")
        save_mesh(mesh, path)
        paths.append(path)
    with open(marker, "w"):
        pass
    return sorted(paths)


def rows(db):
    con = sqlite3.connect(db)
    names = [r[1] for r in con.execute("PRAGMA table_info(results)")]
    keep = [n for n in names if n not in CIRCUMSTANCES]
    sql = "SELECT " + ", ".join(f'"{n}"' for n in keep) + " FROM results ORDER BY path"
    out = [tuple(r) for r in con.execute(sql)]
    con.close()
    return out


def fresh(path):
    for p in glob.glob(path + "*"):
        os.unlink(p)
    return path


def timed_run(paths, db, **kw):
    import sampeff.batch

    t0 = time.perf_counter()
    s = sampeff.batch.run(paths, db=db, **kw)
    return s, time.perf_counter() - t0


def process_loop(paths):
    t0 = time.perf_counter()
    for p in paths:
        subprocess.run([sys.executable, "-m", "sampeff", "score", p, "--json", "-q"],
                       stdout=subprocess.DEVNULL, check=False)  # fmt: skip
    return len(paths) / (time.perf_counter() - t0)


def overhead(folder, n=200, source_folder=SHARED):
    """Per-file time of a warm worker on a 1k-face file, against scoring it in-process."""
    from sampeff.batch._task import checked_options, score_task
    from sampeff.io import save_mesh

    sub = os.path.join(folder, "overhead")
    shutil.rmtree(sub, ignore_errors=True)
    os.makedirs(sub)
    rng = np.random.default_rng(5)
    mesh = None
    for src in sources(source_folder):
        if src.n_faces >= 1000:
            mesh = edited(region(src, 1000, rng), rng, None)
            break
    first = os.path.join(sub, "m0000.obj")
    save_mesh(mesh, first)
    for i in range(1, n):
        shutil.copy(first, os.path.join(sub, f"m{i:04d}.obj"))
        shutil.copy(first[:-4] + ".mtl", os.path.join(sub, f"m{i:04d}.mtl"))
    task = {"path": first, "root": sub, "options": checked_options({})}
    for _ in range(5):
        score_task(task)
    t0 = time.perf_counter()
    for i in range(n):
        score_task(dict(task, path=os.path.join(sub, f"m{i:04d}.obj")))
    inproc = (time.perf_counter() - t0) / n
    db = fresh(os.path.join(folder, "overhead.sqlite"))
    startup = worker_startup()
    s, seconds = timed_run([sub], db, jobs=1)
    con = sqlite3.connect(db)
    (in_worker,) = con.execute("SELECT avg(seconds) FROM results").fetchone()
    con.close()
    # the batch's wall time, less one worker's start-up, per file; against the time each file
    # took inside its worker in the same run (hash, load, score, JSON): what the pool, the
    # pipes and the database add
    per_file = (seconds - startup) / s.n_scored
    return {"faces": int(mesh.n_faces), "files": n, "in_process_ms": 1e3 * inproc,
            "in_worker_ms": 1e3 * in_worker, "batch_ms": 1e3 * per_file,
            "overhead_ms": 1e3 * (per_file - in_worker), "worker_startup_s": startup}  # fmt: skip


def worker_startup():
    """Seconds from spawning a worker to its "ready" (imports and warm-up)."""
    import select

    from sampeff.batch._pool import Worker

    t0 = time.perf_counter()
    w = Worker()
    while not w.ready:
        select.select([w.from_worker], [], [], 5)
        w.handle(w.reader.read_available())
    seconds = time.perf_counter() - t0
    w.stop()
    return seconds


def dask_cluster(folder, paths, reference_db):
    """A scheduler and two workers as separate processes on 127.0.0.1."""
    dask = os.path.join(os.path.dirname(sys.executable), "dask")
    info = os.path.join(folder, "scheduler.json")
    if os.path.exists(info):
        os.unlink(info)
    logs = open(os.path.join(folder, "dask.log"), "w")  # noqa: SIM115 - closed in finally
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", info],
                              stdout=logs, stderr=logs)]  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not os.path.exists(info) and time.monotonic() < deadline:
            time.sleep(0.1)
        with open(info) as fh:
            address = json.load(fh)["address"]
        for _ in range(2):
            procs.append(subprocess.Popen([dask, "worker", address, "--nworkers", "1",
                                           "--nthreads", "1", "--host", "127.0.0.1",
                                           "--no-dashboard"], stdout=logs, stderr=logs))  # fmt: skip
        from distributed import Client

        with Client(address) as client:
            client.wait_for_workers(2, timeout=120)
        db = fresh(os.path.join(folder, "dask.sqlite"))
        s, seconds = timed_run(paths, db, scheduler=address, jobs=2)
        same = rows(db) == rows(reference_db)
        return {"address": address, "seconds": seconds, "files_per_second": s.n_files / seconds,
                "statuses": s.statuses, "rows_identical_to_jobs_2": same}  # fmt: skip
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                p.kill()
        logs.close()


def _stat(pid):
    """``(state, parent)`` of a process, or None when it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return fields[0], int(fields[1])


def running(pid):
    stat = _stat(pid)
    return stat is not None and stat[0] != "Z"


def children(pid):
    pids = [int(p.split("/")[2]) for p in glob.glob("/proc/[0-9]*")]
    return sorted(p for p in pids if (st := _stat(p)) is not None and st == (st[0], pid)
                  and st[0] != "Z")  # fmt: skip


def count(db):
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        n = con.execute("SELECT count(*), sum(status = 'ok') FROM results").fetchone()
        con.close()
        return n[0], n[1] or 0
    except sqlite3.Error:
        return 0, 0


def kills(folder, lib, n_files):
    """Kill a worker, then the coordinator, mid-run; then rerun."""
    db = fresh(os.path.join(folder, "kill.sqlite"))
    proc = subprocess.Popen([sys.executable, "-m", "sampeff", "batch", lib, "--db", db,
                             "-j", "2", "-q"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)  # fmt: skip
    out = {}
    while count(db)[0] < n_files // 5:
        time.sleep(0.05)
    workers = children(proc.pid)
    os.kill(workers[0], signal.SIGKILL)
    out["worker_killed_after_rows"] = count(db)[0]
    while count(db)[0] < n_files // 2:
        time.sleep(0.05)
    seen = count(db)[0]
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    time.sleep(0.5)
    con = sqlite3.connect(db)
    statuses = dict(con.execute("SELECT status, count(*) FROM results GROUP BY status"))
    message = con.execute("SELECT message FROM results WHERE status = 'crashed'").fetchall()
    integrity = con.execute("PRAGMA integrity_check").fetchone()[0]
    con.close()
    out.update(rows_seen_before_kill=seen, rows_after_kill=sum(statuses.values()),
               statuses_after_kill=statuses, crashed_messages=[m for (m,) in message],
               integrity=integrity, workers_left=[p for p in workers if running(p)])
    s, seconds = timed_run([lib], db, jobs=2, retry_failed=True)
    out.update(rerun_scored=s.n_scored, rerun_skipped=s.n_skipped, rerun_statuses=s.statuses,
               rerun_seconds=seconds)  # fmt: skip
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--files", type=int, default=500)
    ap.add_argument("--loop", type=int, default=40, help="files for the process loop")
    ap.add_argument("--sources", default=SHARED, help="folder of UV-mapped meshes to draw from")
    ap.add_argument("--dir", default=os.path.join(tempfile.gettempdir(), "sampeff-bench-batch"))
    ap.add_argument("--json", help="also write the numbers here")
    ap.add_argument("--skip", default="", help="comma-separated parts to skip: loop,dask,kill")
    args = ap.parse_args(argv)
    skip = set(filter(None, args.skip.split(",")))
    os.makedirs(args.dir, exist_ok=True)
    lib = os.path.join(args.dir, "library")
    say(f"generating {args.files} files in {lib}")
    paths = make_files(lib, args.files, source_folder=args.sources)
    import sampeff

    faces = [sampeff.load(p).n_faces for p in paths[:: max(1, len(paths) // 50)]]
    doc = {"files": len(paths), "faces_sampled": [int(min(faces)), int(max(faces))],
           "bytes": sum(os.path.getsize(p) for p in paths), "load_before": os.getloadavg(),
           "cores": os.cpu_count()}  # fmt: skip
    for jobs in (1, 2):
        db = fresh(os.path.join(args.dir, f"jobs{jobs}.sqlite"))
        say(f"--jobs {jobs}")
        s, seconds = timed_run([lib], db, jobs=jobs)
        doc[f"jobs_{jobs}"] = {"seconds": seconds, "files_per_second": len(paths) / seconds,
                               "statuses": s.statuses, "load": os.getloadavg()}  # fmt: skip
    doc["speedup_2_over_1"] = doc["jobs_2"]["files_per_second"] / doc["jobs_1"]["files_per_second"]
    say("rerun, nothing changed")
    s, seconds = timed_run([lib], os.path.join(args.dir, "jobs2.sqlite"), jobs=2)
    doc["rerun"] = {"seconds": seconds, "skipped": s.n_skipped,
                    "share_of_first_run": seconds / doc["jobs_2"]["seconds"]}  # fmt: skip
    if "loop" not in skip:
        say(f"a loop of sampeff score processes over {args.loop} files")
        rate = process_loop(paths[: args.loop])
        doc["process_loop"] = {"files": args.loop, "files_per_second": rate,
                               "load": os.getloadavg()}  # fmt: skip
        doc["speedup_2_over_loop"] = doc["jobs_2"]["files_per_second"] / rate
    say("per-file overhead in a warm worker")
    doc["overhead"] = overhead(args.dir, source_folder=args.sources)
    if "dask" not in skip:
        say("Dask: a scheduler and two workers on 127.0.0.1")
        doc["dask"] = dask_cluster(args.dir, [lib], os.path.join(args.dir, "jobs2.sqlite"))
        doc["dask"]["overhead_vs_jobs_2"] = (
            doc["dask"]["seconds"] / doc["jobs_2"]["seconds"] - 1)  # fmt: skip
    if "kill" not in skip:
        say("kill a worker, then the coordinator")
        doc["kill"] = kills(args.dir, lib, len(paths))
    doc["load_after"] = os.getloadavg()
    text = json.dumps(doc, indent=2)
    print(text)
    if args.json:
        with open(args.json, "w") as fh:
            fh.write(text + "\n")


if __name__ == "__main__":
    main()
