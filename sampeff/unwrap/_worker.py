"""Running an unwrapping method in a worker process, so that a crash cannot take the caller down.

libigl and MeshLab can end a process with a segfault, or hang.  Every method
runs here in its own process (``multiprocessing``, spawn context) with a
timeout; it reports its progress and its result through a pipe.  A worker
that crashes, exits or hangs is reported as failed with the exit signal, the
exit code or the timeout, and the tail of what it printed (native libraries
print to stdout and stderr: a worker's go to a log file, so that the
caller's stdout carries results only).

The mesh goes to a worker through a pipe of its own, written by a thread, not
through the pipe that starts the worker: a worker that dies while it starts
(an import that fails, a plugin that exits) or never reads can never leave the
caller blocked in a pipe write (the thread's write fails once the worker is
gone, and a worker that hangs is killed at its timeout), and the timeout
bounds the whole job, start-up included.  A script that calls
:func:`sampeff.compare` without the ``if __name__ == "__main__":`` guard makes
every worker run it again (spawn imports the main script); the worker sees
that and exits at once, and the caller raises a clear error instead of
waiting.  The seconds reported for a method are measured in the worker,
after its libraries are imported.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import tempfile
import threading
import time

from ..errors import MethodFailedError, SampeffError, exit_signal

__all__ = ["DEFAULT_TIMEOUT", "run_isolated", "run_jobs"]

#: seconds a method may run in its worker before it is killed
DEFAULT_TIMEOUT = 600.0

#: modules a worker imports before its clock starts, by method family
_FAMILY_IMPORTS = {
    "xatlas": ("xatlas",),
    "libigl": ("xatlas", "igl"),
    "pymeshlab": ("xatlas", "igl", "pymeshlab"),
}


#: exit code of a worker that finds itself importing a script which calls compare() at import
#: time (no ``__main__`` guard): the caller turns it into a clear error
_EXIT_UNGUARDED = 87


def _worker(conn, mesh_conn, method, options, family, log_path):
    """Run one method in a worker process; report progress and the result through ``conn``.

    The worker's stdout and stderr (native libraries print there) go to
    ``log_path``: the caller's stdout carries results only, and the log's
    tail explains a crash.  The mesh comes through ``mesh_conn``.
    """
    import importlib

    log = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(log, 1)
    os.dup2(log, 2)
    os.close(log)
    try:
        mesh = mesh_conn.recv()
        mesh_conn.close()
        for name in _FAMILY_IMPORTS.get(family, ()):
            importlib.import_module(name)
        from ._unwrap import unwrap_with_info

        def tick(done, total):
            conn.send(("progress", int(done), int(total)))

        t0 = time.perf_counter()
        if callable(method):
            out, info = method(mesh, **options), None
            if isinstance(out, tuple):  # a function may return (mesh, info)
                out, info = out
        else:
            out, info = unwrap_with_info(mesh, method, progress=tick, **options)
        seconds = time.perf_counter() - t0
        conn.send(("ok", out, info, seconds))
    except SampeffError as err:
        conn.send(("error", f"{err}"))
    except Exception as err:  # noqa: BLE001 - a method's own failure, reported with its type
        conn.send(("error", f"{type(err).__name__}: {err}"))
    finally:
        conn.close()


def _send(conn, obj):
    """Write ``obj`` to a worker, in a thread of the caller: it blocks while the worker
    reads, and fails (ends) when the worker is gone."""
    try:
        conn.send(obj)
    except (OSError, ValueError):  # BrokenPipeError: the worker died or was killed
        pass
    finally:
        conn.close()


def _exit_reason(code):
    if code is None:
        return "worker vanished"
    if code < 0:
        return f"crashed ({exit_signal(code)})"
    return f"worker exited with code {code} before reporting a result"


def _log_tail(path, n=300):
    try:
        with open(path, "rb") as fh:
            fh.seek(0, 2)
            size = fh.tell()
            fh.seek(max(0, size - 4 * n))
            text = fh.read().decode("utf-8", "replace")
    except OSError:
        return ""
    lines = [" ".join(x.split()) for x in text.splitlines() if x.strip()]
    tail = " | ".join(lines[-4:])
    return tail[-n:]


class _Job:
    def __init__(self, ctx, index, label, method, mesh, options, family, timeout):
        self.index, self.label, self.timeout = index, label, timeout
        self.start = time.perf_counter()  # the timeout covers start-up too
        self.result = None  # ("ok", mesh, info, seconds) or ("failed", reason, seconds)
        fd, self.log_path = tempfile.mkstemp(prefix="sampeff-worker-", suffix=".log")
        os.close(fd)
        self.recv, send = ctx.Pipe(duplex=False)
        mesh_recv, mesh_send = ctx.Pipe(duplex=False)
        # only small arguments go through the start-up pipe, which start() writes while the
        # worker reads it: the mesh follows through its own pipe, from a thread
        self.proc = ctx.Process(
            target=_worker, args=(send, mesh_recv, method, options, family, self.log_path),
            daemon=True,
        )  # fmt: skip
        self.proc.start()
        send.close()
        mesh_recv.close()
        self.sender = threading.Thread(target=_send, args=(mesh_send, mesh), daemon=True)
        self.sender.start()

    def elapsed(self):
        return time.perf_counter() - self.start

    def drain(self, progress):
        """Read what the worker sent; True once a final result is in."""
        try:
            while self.result is None and self.recv.poll():
                msg = self.recv.recv()
                if msg[0] == "progress":
                    if progress:
                        progress(self.label, msg[1], msg[2])
                elif msg[0] == "ok":
                    self.result = msg
                else:
                    self.result = ("failed", msg[1], self.elapsed())
        except (EOFError, OSError):
            self.proc.join(5)
            self.result = ("failed", self._died(), self.elapsed())
        return self.result is not None

    def _died(self):
        if self.proc.exitcode == _EXIT_UNGUARDED:
            raise MethodFailedError(_unguarded_message())
        reason = _exit_reason(self.proc.exitcode)
        tail = _log_tail(self.log_path)
        return f"{reason}; its last output: {tail}" if tail else reason

    def check(self):
        """Timeouts and silent deaths; True once the job is over."""
        if self.result is not None:
            return True
        if not self.proc.is_alive():
            self.proc.join()
            if not self.drain(None):
                self.result = ("failed", self._died(), self.elapsed())
            return True
        if self.timeout and self.elapsed() > self.timeout:
            self.kill()
            self.result = (
                "failed",
                f"timed out after {self.timeout:g} s (killed)",
                self.elapsed(),
            )
            return True
        return False

    def kill(self):
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(5)

    def close(self):
        self.kill()
        self.sender.join(5)  # (its write fails once the worker is gone)
        self.recv.close()
        try:
            os.unlink(self.log_path)
        except OSError:
            pass


def _unguarded_message():
    main = getattr(sys.modules.get("__main__"), "__file__", None) or "the main script"
    return (
        f"the worker processes re-ran {main}, which calls sampeff.compare when it is "
        "imported: put that call under `if __name__ == \"__main__\":` (workers start with "
        "multiprocessing's spawn method, which imports the main script)"
    )


def _in_bootstrap() -> bool:
    """True in a spawned process that is importing the caller's main script (the only
    time multiprocessing marks the process as inheriting)."""
    return bool(getattr(multiprocessing.current_process(), "_inheriting", False))


def run_jobs(mesh, specs, *, timeout, jobs, progress):
    """Run (label, method, options, family) specs in workers; results in spec order.

    ``jobs`` workers run at once (None: the CPUs this process may use).

    A spec may carry a fifth item, the mesh it runs on instead of ``mesh``.

    Raises
    ------
    MethodFailedError
        The calling script has no ``__main__`` guard: its workers ran it again
        (raised as soon as the first worker exits, instead of a hang).
    """
    from multiprocessing.connection import wait

    if _in_bootstrap():  # a worker re-running an unguarded script: leave, the caller says why
        os._exit(_EXIT_UNGUARDED)
    if jobs is None:
        try:
            jobs = len(os.sched_getaffinity(0))
        except AttributeError:  # not on Linux
            jobs = os.cpu_count() or 1
    ctx = multiprocessing.get_context("spawn")
    pending = list(enumerate(specs))
    active, results = [], [None] * len(specs)
    try:
        while pending or active:
            while pending and len(active) < max(int(jobs), 1):
                i, (label, method, options, family, *own) = pending.pop(0)
                if progress:
                    progress(label, 0, 0)
                job_mesh = own[0] if own else mesh
                active.append(_Job(ctx, i, label, method, job_mesh, options, family, timeout))
            wait([j.recv for j in active] + [j.proc.sentinel for j in active], timeout=0.2)
            for job in list(active):
                job.drain(progress)
                if job.check():
                    results[job.index] = job.result
                    active.remove(job)
                    job.close()
                    if progress:
                        progress(job.label, 1, 1)
    finally:
        for job in active:
            job.close()
    return results


def run_isolated(mesh, method="xatlas", *, timeout=DEFAULT_TIMEOUT, progress=None, **options):
    """:func:`sampeff.unwrap.unwrap_with_info` in a worker process, so a crash cannot take the caller down.

    Parameters
    ----------
    mesh : UVMesh or (vertices, faces)
    method : str
    timeout : float
        Seconds before the worker is killed (0: no limit).
    progress : callable(done, total), optional
    **options
        The method's options.

    Returns
    -------
    mesh : UVMesh
    info : UnwrapInfo
    seconds : float
        Time the method took in the worker.

    Raises
    ------
    MethodFailedError
        The method raised, crashed (the exit signal is named) or timed out.
    InvalidOptionError
        Unknown method or options (checked before a worker starts).
    """
    from ._unwrap import METHODS, resolve_options

    resolve_options(method, options)
    tick = None if progress is None else (lambda label, done, total: progress(done, total))
    (res,) = run_jobs(
        mesh, [(method, method, options, METHODS[method].family)],
        timeout=timeout, jobs=1, progress=tick,
    )  # fmt: skip
    if res[0] != "ok":
        raise MethodFailedError(f"{method}: {res[1]}")
    return res[1], res[2], res[3]
