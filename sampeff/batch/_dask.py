"""A batch on a Dask distributed cluster (the optional extra ``sampeff[dask]``).

The same per-file task as the local pool is submitted to the cluster, a bounded
window of futures at a time; results stream back to the coordinating process,
which alone writes the database.  On each Dask worker the task runs in a
long-lived sampeff worker process of its own (:class:`._pool.Worker`), so a
file that crashes, hangs or runs out of memory is recorded as on one machine
and the Dask worker survives it.  A Dask worker that is lost (its machine, or
its own process) has its files rescheduled by Dask, up to the scheduler's
``distributed.scheduler.allowed-failures`` times; then they are recorded as
``crashed``.  Workers read the files by the paths the coordinator found: every
worker must see the library at the same paths.
"""

from __future__ import annotations

import itertools
import logging
import threading

from ..errors import InvalidOptionError, SampeffError
from ._task import failure

__all__ = ["ClusterError", "check_available", "dask_results"]

_local = threading.local()


class ClusterError(SampeffError, RuntimeError):
    """The Dask cluster failed in a way that is not about a file (a worker without sampeff,
    an unreachable scheduler)."""

    code = "cluster_error"


def check_available():
    """Raise a clear error when ``distributed`` is not installed."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise InvalidOptionError(
            "--scheduler needs Dask distributed: pip install 'sampeff[dask]'"
        ) from None


def score_on_worker(task, timeout, max_memory):
    """Run ``task`` in this Dask worker thread's sampeff worker process (started once)."""
    from ._pool import Worker

    worker = getattr(_local, "worker", None)
    if worker is None or worker.closed or worker.proc.poll() is not None:
        worker = _local.worker = Worker()
    try:
        result = worker.run(task, timeout=timeout or None, max_memory=max_memory)
    except BaseException:
        worker.stop()
        _local.worker = None
        raise
    if result["status"] in ("crashed", "timeout", "memory"):
        worker.stop()  # a fresh one for the next file
        _local.worker = None
    return result


def _client(scheduler, jobs):
    from distributed import Client, LocalCluster

    if scheduler == "dask":
        cluster = LocalCluster(
            n_workers=jobs, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address=None, silence_logs=logging.ERROR,
        )  # fmt: skip
        return Client(cluster), cluster
    try:
        return Client(scheduler, timeout="30s"), None
    except (OSError, TimeoutError, ValueError) as err:
        raise ClusterError(
            f"--scheduler {scheduler}: cannot reach the Dask scheduler ({err})"
        ) from None


def dask_results(tasks, scheduler, *, jobs, timeout, max_memory):
    """Results of ``tasks`` from a Dask cluster, in the order they finish (one per task).

    ``scheduler`` is ``"dask"`` (a ``LocalCluster`` of ``jobs`` worker processes on
    127.0.0.1) or a scheduler address.
    """
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    pending = iter(tasks)
    first = next(pending, None)
    if first is None:  # nothing to score: no cluster to start
        return
    pending = itertools.chain([first], pending)
    client, cluster = _client(scheduler, jobs)
    futures = {}
    try:
        threads = sum(client.nthreads().values()) or jobs
        window = 2 * threads
        done = as_completed()

        def submit_next():
            task = next(pending, None)
            if task is None:
                return False
            future = client.submit(score_on_worker, task, timeout, max_memory, pure=False)
            futures[future] = task
            done.add(future)
            return True

        for _ in range(window):
            if not submit_next():
                break
        for future in done:
            task = futures.pop(future)
            try:
                result = future.result()
            except KilledWorker as err:
                result = failure(
                    "crashed", "crashed",
                    f"{task['path']}: lost its Dask worker every time it ran ({err})",
                    path=task["path"], worker=None,
                )  # fmt: skip
            except Exception as err:
                raise ClusterError(
                    f"Dask worker failed on {task['path']}: {type(err).__name__}: {err} "
                    "(is sampeff installed on every worker, with the same version?)"
                ) from err
            yield result
            submit_next()
    finally:
        for future in futures:
            future.cancel()
        client.close()
        if cluster is not None:
            cluster.close()
