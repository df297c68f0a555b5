"""Long-lived worker processes: each imports sampeff once and scores many files.

A worker is ``python -m sampeff.batch._worker`` with two pipes (tasks in,
results out) as its only channel; its stdout and stderr, where native libraries
print, go to an unnamed scratch file whose tail explains a crash.  Workers run
in their own session (Ctrl-C reaches the coordinating process only, which then
stops them) and die with it (``PR_SET_PDEATHSIG`` on Linux, and end-of-file on
their task pipe everywhere).

A file that kills its worker (a segfault or abort in a native library) is
recorded as ``crashed`` with the signal, one that runs past the timeout as
``timeout`` (the worker is killed), one that runs out of its memory budget as
``memory``; each time a fresh worker takes the worker's place and the batch
goes on.  :class:`Pool` runs many workers for one machine; :class:`Worker`
alone runs tasks one at a time for a caller that blocks (a Dask task).
"""

from __future__ import annotations

import itertools
import os
import pickle
import selectors
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Iterator

from ..errors import SampeffError, exit_signal
from ._task import failure

__all__ = ["FrameReader", "Pool", "Worker", "WorkerStartError", "write_frame"]

_HEADER = struct.Struct(">Q")
#: thread pools of the numeric libraries: one thread per worker, the pool is the parallelism
_ONE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
               "NUMBA_NUM_THREADS")  # fmt: skip
#: seconds a worker may take to import sampeff and say it is ready
_START_TIMEOUT = 120.0


class WorkerStartError(SampeffError, RuntimeError):
    """A worker process could not start (it exited before it was ready)."""

    code = "worker_failed"


def write_frame(fd: int, message) -> None:
    """Send one pickled message through a pipe (blocking until it is all written)."""
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(_HEADER.pack(len(data)) + data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


class FrameReader:
    """Messages read from a pipe as they arrive, without blocking on partial frames."""

    def __init__(self, fd: int):
        self.fd = fd
        self.buffer = bytearray()
        self.eof = False

    def read_available(self) -> list:
        """Read what the pipe holds now (call when it is readable); the complete messages."""
        chunk = os.read(self.fd, 1 << 20)
        if not chunk:
            self.eof = True
        self.buffer += chunk
        out = []
        while len(self.buffer) >= _HEADER.size:
            (n,) = _HEADER.unpack_from(self.buffer)
            if len(self.buffer) < _HEADER.size + n:
                break
            out.append(pickle.loads(bytes(self.buffer[_HEADER.size : _HEADER.size + n])))
            del self.buffer[: _HEADER.size + n]
        return out

    def read_blocking(self):
        """The next message, waiting for it; None at end of file."""
        while True:
            if len(self.buffer) >= _HEADER.size:
                (n,) = _HEADER.unpack_from(self.buffer)
                if len(self.buffer) >= _HEADER.size + n:
                    msg = pickle.loads(bytes(self.buffer[_HEADER.size : _HEADER.size + n]))
                    del self.buffer[: _HEADER.size + n]
                    return msg
            chunk = os.read(self.fd, 1 << 20)
            if not chunk:
                return None
            self.buffer += chunk


def _exit_reason(code) -> str:
    if code is not None and code < 0:
        return f"crashed its worker ({exit_signal(code)})"
    return f"its worker exited with code {code} before reporting a result"


def _environment(extra=None) -> dict:
    env = dict(os.environ)
    for name in _ONE_THREAD:
        env.setdefault(name, "1")
    env.update(extra or {})
    return env


class Worker:
    """One worker process and the task it is running.

    Parameters
    ----------
    env : dict, optional
        Extra environment variables.
    """

    def __init__(self, *, env=None):
        to_worker_r, self.to_worker = os.pipe()
        self.from_worker, from_worker_w = os.pipe()
        self.log = tempfile.TemporaryFile(prefix="sampeff-batch-worker-")  # noqa: SIM115
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "sampeff.batch._worker", str(to_worker_r),
                 str(from_worker_w), str(os.getpid())],
                pass_fds=(to_worker_r, from_worker_w), stdin=subprocess.DEVNULL,
                stdout=self.log, stderr=subprocess.STDOUT, env=_environment(env),
                start_new_session=True,
            )  # fmt: skip
        finally:
            os.close(to_worker_r)
            os.close(from_worker_w)
        self.reader = FrameReader(self.from_worker)
        self.ready = False
        self.spawned = time.monotonic()
        self.task = None
        self.started = None
        self.closed = False

    def send(self, task, max_memory=None) -> bool:
        """Give the worker a task, which may add ``max_memory`` bytes to its address space
        (``RLIMIT_AS``; None: no limit); False if the worker is gone."""
        self.task, self.started = task, time.monotonic()
        try:
            write_frame(self.to_worker, ("task", dict(task, max_memory=max_memory)))
        except OSError:
            return False
        return True

    def handle(self, messages) -> list:
        """The results among ``messages`` (a "ready" message marks the worker ready)."""
        out = []
        for msg in messages:
            if msg[0] == "ready":
                self.ready = True
            elif msg[0] == "result":
                out.append(msg[1])
                self.task = self.started = None
        return out

    def died(self, reason=None) -> dict | None:
        """The failure of the task the worker held when it died or was killed (None if it
        held none); the process is reaped."""
        self.kill()
        task, self.task = self.task, None
        if task is None:
            return None
        seconds = time.monotonic() - self.started
        if reason is None:
            status, code = "crashed", "crashed"
            reason = _exit_reason(self.proc.returncode)
            tail = self.log_tail()
            if tail:
                reason += f"; its last output: {tail}"
        else:
            status = code = "timeout"
        return failure(status, code, f"{task['path']}: {reason}", seconds=seconds,
                       path=task["path"], worker=f"pid {self.proc.pid}")  # fmt: skip

    def log_tail(self, n=300) -> str:
        try:
            self.log.seek(0, 2)
            size = self.log.tell()
            self.log.seek(max(0, size - 4 * n))
            text = self.log.read().decode("utf-8", "replace")
        except (OSError, ValueError):
            return ""
        lines = [" ".join(x.split()) for x in text.splitlines() if x.strip()]
        return " | ".join(lines[-4:])[-n:]

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:  # pragma: no cover - a process that ignores SIGKILL
            pass

    def stop(self):
        """Ask the worker to finish, then make sure it has; release the pipes."""
        if self.closed:
            return
        self.closed = True
        if self.proc.poll() is None and self.task is None:
            try:
                write_frame(self.to_worker, ("stop",))
                self.proc.wait(2)
            except (OSError, subprocess.TimeoutExpired):
                pass
        self.kill()
        for fd in (self.to_worker, self.from_worker):
            try:
                os.close(fd)
            except OSError:
                pass
        self.log.close()

    def start_failure(self) -> WorkerStartError:
        self.kill()
        tail = self.log_tail(600)
        return WorkerStartError(
            f"a batch worker ({sys.executable} -m sampeff.batch._worker) did not start: "
            f"{_exit_reason(self.proc.returncode).replace('before reporting a result', '')}"
            .rstrip() + (f"; its output: {tail}" if tail else "")
        )

    # ------------------------------------------------------------------ blocking use

    def run(self, task, *, timeout=None, max_memory=None) -> dict:
        """Run one task and wait for its result (used where the caller blocks anyway)."""
        import select

        deadline = None
        while not self.ready:
            if not self._wait_readable(select, self.spawned + _START_TIMEOUT):
                raise self.start_failure()
        if not self.send(task, max_memory):
            return self.died()
        if timeout:
            deadline = self.started + timeout
        while True:
            if not self._wait_readable(select, deadline):
                return self.died(f"timed out after {timeout:g} s (killed)")
            results = self.handle(self.reader.read_available())
            if results:
                return results[0]
            if self.reader.eof:
                return self.died()

    def _wait_readable(self, select, deadline) -> bool:
        """Wait for the result pipe; False at the deadline.  Reads "ready" messages."""
        left = None if deadline is None else max(0.0, deadline - time.monotonic())
        readable, _, _ = select.select([self.from_worker], [], [], left)
        if not readable:
            return False
        if not self.ready:
            self.handle(self.reader.read_available())
            if self.reader.eof:
                raise self.start_failure()
        return True


class Pool:
    """``jobs`` worker processes scoring tasks as they come; a worker lost to a file is
    replaced.  The workers stay between calls of :meth:`results` until :meth:`close` (or
    the end of a ``with`` block): batches run one after another on warm workers.

    Parameters
    ----------
    jobs : int
    env : dict, optional
        Extra environment variables of the workers.

    Notes
    -----
    ``sampeff.batch.run(..., pool=pool)`` scores on it (a notebook running batch after
    batch pays for the workers' start once); without ``pool=``, each batch starts its
    own pool and stops it at the end.
    """

    def __init__(self, jobs, *, env=None):
        self.jobs = max(1, int(jobs))
        self.env = env
        self.workers: list[Worker] = []
        self.busy = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        """Stop the workers."""
        workers, self.workers = self.workers, []
        for w in workers:
            w.stop()

    def _spawn(self):
        return Worker(env=self.env)

    def results(self, tasks: Iterable[dict], *, timeout=None, max_memory=None) -> Iterator:
        """Results of ``tasks`` in the order they finish (one per task).

        ``tasks`` is consumed lazily, one task per idle worker: a generator can decide
        what to hand out as the batch goes.  ``timeout``: seconds a task may run before
        its worker is killed (None or 0: no limit); ``max_memory``: bytes a task may add
        to its worker's address space.  Closing the iterator (or an exception in the
        caller) kills the workers that hold a task (theirs have no result); the idle ones
        stay for the next call.
        """
        if self.busy:
            raise RuntimeError("Pool.results: the pool is serving another batch")
        timeout = timeout or None
        pending = iter(tasks)
        first = next(pending, None)
        if first is None:  # nothing to score: no worker to start
            return
        pending = itertools.chain([first], pending)
        exhausted = False
        self.busy = True
        workers = self.workers
        workers[:] = [w for w in workers if w.proc.poll() is None and not w.closed]
        workers += [self._spawn() for _ in range(self.jobs - len(workers))]
        sel = selectors.DefaultSelector()
        for w in workers:
            sel.register(w.from_worker, selectors.EVENT_READ, w)

        def replace(old):
            sel.unregister(old.from_worker)
            old.stop()
            new = self._spawn()
            workers[workers.index(old)] = new
            sel.register(new.from_worker, selectors.EVENT_READ, new)

        def feed(w):
            """Give an idle worker the next task; the failure when the worker was gone."""
            nonlocal exhausted
            if exhausted or not w.ready or w.task is not None:
                return None
            task = next(pending, None)
            if task is None:
                exhausted = True
                return None
            if w.send(task, max_memory):
                return None
            lost = w.died()
            replace(w)
            return lost

        try:
            while True:
                for w in list(workers):
                    lost = feed(w)
                    if lost is not None:
                        yield lost
                if exhausted and all(w.task is None for w in workers):
                    return
                now = time.monotonic()
                deadlines = [w.started + timeout for w in workers
                             if timeout and w.task is not None]  # fmt: skip
                wait = min([1.0] + [max(0.0, d - now) for d in deadlines])
                for key, _ in sel.select(wait):
                    w = key.data
                    if w not in workers:
                        continue
                    results = w.handle(w.reader.read_available())
                    if w.reader.eof:
                        yield from results
                        if not w.ready and w.task is None:
                            raise w.start_failure()
                        lost = w.died()
                        if lost is not None:
                            yield lost
                        replace(w)
                    elif any(r.get("status") == "memory" for r in results):
                        yield from results
                        replace(w)  # what a failed allocation left behind goes with it
                    else:
                        lost = feed(w)  # the next file first: it is scored while these are written
                        yield from results
                        if lost is not None:
                            yield lost
                now = time.monotonic()
                for w in list(workers):
                    if timeout and w.task is not None and now - w.started > timeout:
                        yield w.died(f"timed out after {timeout:g} s (killed)")
                        replace(w)
                    elif not w.ready and now - w.spawned > _START_TIMEOUT:
                        raise w.start_failure()
        finally:
            sel.close()
            self.busy = False
            for w in [w for w in workers if w.task is not None]:
                w.stop()  # its task has no result now: a late one must not reach the next batch
                workers.remove(w)
