"""The worker process of a batch: ``python -m sampeff.batch._worker TASKS_FD RESULTS_FD PARENT``.

It imports sampeff once, says it is ready, then scores one task at a time
(:func:`sampeff.batch._task.score_task`) until its task pipe closes.  It dies
with its parent, ignores Ctrl-C (the parent decides), writes no core dump, and
gives each task at most ``max_memory`` bytes of address space on top of what
it holds already.
"""

from __future__ import annotations

import os
import signal
import sys


def _die_with_parent(parent: int) -> None:
    """Ask Linux to kill this process when its parent dies; exit if it already has."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux: end-of-file on the task pipe stops it
        pass
    if os.getppid() != parent:
        os._exit(0)


def _address_space() -> int:
    """Bytes of address space the process holds now (its virtual size)."""
    try:
        with open("/proc/self/statm", "rb") as fh:
            return int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


def _limit_memory(resource, max_memory, start):
    """Limit the address space to what is held now plus ``max_memory``; ``None``: back to
    the ``start`` limits."""
    if max_memory is None:
        resource.setrlimit(resource.RLIMIT_AS, start)
        return
    soft, hard = start
    limit = _address_space() + int(max_memory)
    if soft != resource.RLIM_INFINITY:
        limit = min(limit, soft)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))


def _warm_up() -> None:
    """Pay once, before the first file, for what scoring imports on first use (scipy's sparse
    graphs, the image readers, the error entries)."""
    import PIL.Image
    import PIL.PngImagePlugin

    import sampeff.errors  # noqa: F401
    from sampeff.api import score_mesh
    from sampeff.mesh import make_uvmesh

    PIL.Image.init()
    score_mesh(make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]],
                           [[0, 0], [1, 0], [0, 1]]))  # fmt: skip


def main(argv) -> int:
    tasks_fd, results_fd, parent = (int(x) for x in argv[1:4])
    _die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import resource

    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    start = resource.getrlimit(resource.RLIMIT_AS)
    _warm_up()
    from sampeff.batch._pool import FrameReader, write_frame
    from sampeff.batch._task import _hook, score_task

    hook = _hook()
    reader = FrameReader(tasks_fd)
    write_frame(results_fd, ("ready", os.getpid()))
    while True:
        msg = reader.read_blocking()
        if msg is None or msg[0] == "stop":
            return 0
        task = msg[1]
        try:  # each task's output alone: the tail explains a crash
            os.ftruncate(1, 0)
            os.lseek(1, 0, os.SEEK_SET)
        except OSError:
            pass
        _limit_memory(resource, task.get("max_memory"), start)
        try:
            result = score_task(task, hook=hook)
        finally:
            _limit_memory(resource, None, start)
        write_frame(results_fd, ("result", result))
        if result["status"] == "memory":
            return 0  # a fresh worker takes over


if __name__ == "__main__":
    sys.exit(main(sys.argv))
