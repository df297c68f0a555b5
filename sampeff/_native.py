"""The compiled loops of ``_native_loops.c``, loaded with ctypes.

The package's build (``pip install -e .``, or building a wheel) compiles
``sampeff/_native_loops.c`` into the extension ``sampeff._native_loops`` with
the platform's C compiler.  Nothing is compiled at run time, so the first run
in a fresh environment is as fast as any other (the numba kernels these loops
replace compiled for 12-17 s on the first run of each environment).

ctypes releases the GIL around each call: :func:`split` runs disjoint face
ranges of a per-face loop on several threads (results bit-identical to one
thread, every face being written by exactly one call).  The coverage and
aggregation loops start their own threads (POSIX threads; the number given by
:func:`thread_count`); those that reduce floats do so over fixed blocks of
:data:`BLOCK` items combined in block order, so their results are the same bits
for any number of threads.

:func:`available` is False when the extension was not built (a source tree
used without installing it); the callers then use their numpy paths.
"""

from __future__ import annotations

import ctypes
import os

import numpy as np

__all__ = [
    "BLOCK", "MeshArgs", "available", "index32", "lib", "map_ranges", "ptr", "split",
    "thread_count", "threads",
]  # fmt: skip

_LIB = None
_ERROR = None

_P = ctypes.c_void_p
_I = ctypes.c_int64
_D = ctypes.c_double

#: argument and result types of every exported function
_SIGNATURES = {
    "sampeff_metrics": ([_P, _I, _I, _P, _P, _P], _I),
    "sampeff_bounds": ([_P, _I, _I, _P], _I),
    "sampeff_gammas": ([_P, _P, _I, _I, _P, _P, _P], _I),
    "sampeff_weld": ([_P, _I, _I, _P, _P, _I, _I, _P], _I),
    "sampeff_corners": ([_P, _I, _P, _I, _I, _P], _I),
    "sampeff_edge_count": ([_P, _P, _P, _I, _I, _I, _P], None),
    "sampeff_edge_file": ([_P, _P, _P, _I, _I, _I, _P, _P], None),
    "sampeff_edge_join": ([_P, _P, _P, _P, _P, _P, _I, _I, _P, _P], _I),
    "sampeff_chart_labels": ([_P, _I, _P, _P], _I),
    "sampeff_orientation": ([_P, _I, _I, _P, _P, _P], _I),
    "sampeff_raster": ([_P, _P, _I, _P, _I, _P, _P, _I, _P, _D, _P, _I, _P, _P, _I], _I),
    "sampeff_candidate_tests": ([_P, _P, _I, _P, _I, _P, _P, _I, _P, _I, _I], _D),
    "sampeff_corner_bounds": ([_P, _P, _P, _I, _P, _P, _I, _I], _I),
    "sampeff_outside": ([_P, _I, _P, _I, _P, _I], _I),
    "sampeff_udim_tiles": ([_P, _P, _I, _D, _P, _P, _I], None),
    "sampeff_quantiles": ([_P, _P, _P, _I, _D, _D, _D, _P, _P, _P, _I, _I], _I),
    "sampeff_face_sums": ([_P, _I] + [_P] * 8 + [_I, _P, _I, _I, _I], _I),
    "sampeff_chart_sums": ([_P, _I, _I] + [_P] * 17 + [_I], None),
    "sampeff_top_k": ([_P, _I, _P, _I, _P, _P, _I, _I], _I),
    "sampeff_group_order": ([_P, _I, _I, _P, _P], _I),
    "sampeff_obj_scan": ([_P, _I, _I, _P, _I], _I),
    "sampeff_obj_fill": ([_P, _I, _I, _P, _P, _P, _P, _P, _I, _P, _I, _P, _P, _I, _P], _I),
}


def _load():
    global _LIB, _ERROR
    try:
        from . import _native_loops
    except ImportError as exc:  # a source tree used without building it
        _ERROR = exc
        return None
    lib = ctypes.CDLL(_native_loops.__file__)
    for name, (args, res) in _SIGNATURES.items():
        fn = getattr(lib, name)
        fn.argtypes = args
        fn.restype = res
    _LIB = lib
    return lib


def available() -> bool:
    """Whether the compiled loops were built (``pip install -e .`` builds them)."""
    return (_LIB or _load()) is not None


def lib():
    """The loaded library (``ImportError`` naming the fix when it was not built)."""
    if _LIB is None and _load() is None:
        raise ImportError(
            f"sampeff's compiled loops are not built ({_ERROR}); "
            "reinstall with `pip install -e .` (a C compiler is needed)"
        )
    return _LIB


def ptr(array):
    """The data address of ``array`` (None for None), for a ctypes call."""
    return None if array is None else array.ctypes.data


def index32(index):
    """``index`` as the C loops read index arrays: C-contiguous int32 (no copy when it is).

    An index past int32 (the mesh's int64 arrays of more than ``2**31`` rows, or a bad
    index) becomes -1, which the loops report as out of range.
    """
    arr = np.asarray(index)
    if arr.dtype == np.int32:
        return np.ascontiguousarray(arr)
    wide = arr.astype(np.int64, copy=False)
    out = wide.astype(np.int32)
    out[(wide < -(2**31)) | (wide >= 2**31)] = -1
    return np.ascontiguousarray(out)


def threads() -> int:
    """Threads the per-face loops use: ``SAMPEFF_THREADS``, else the CPUs this process may use."""
    env = os.environ.get("SAMPEFF_THREADS", "").strip()
    if env:
        try:
            return max(1, int(env))
        except ValueError:
            raise ValueError(f"SAMPEFF_THREADS: expected a whole number, got {env!r}") from None
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


#: faces per thread below which one thread does the whole loop (a thread costs ~50 us)
_MIN_PER_THREAD = 1 << 15


def thread_count(n, n_threads=None, min_per_thread=None):
    """Threads for a loop over ``n`` items: :func:`threads` (or ``n_threads``), at most one
    per ``min_per_thread`` items (``2**15`` unless given)."""
    n_threads = threads() if n_threads is None else max(1, int(n_threads))
    least = _MIN_PER_THREAD if min_per_thread is None else max(1, int(min_per_thread))
    return min(n_threads, max(1, n // least))


def map_ranges(fn, n, *, n_threads=None, min_per_thread=None):
    """``[fn(start, stop), ...]`` over ``[0, n)`` cut in contiguous ranges, one per thread
    (:func:`thread_count`), in range order.

    The calling thread runs the first range; when no thread can be started (an
    address-space limit), it runs the ranges of the threads it could not start
    too: the results are the same.  An exception of any range is raised here.
    """
    n_threads = thread_count(n, n_threads, min_per_thread)
    if n_threads == 1:
        return [fn(0, n)]
    import threading

    bounds = np.linspace(0, n, n_threads + 1).astype(np.int64).tolist()
    results = [None] * n_threads
    errors = [None] * n_threads

    def run(k):
        try:
            results[k] = fn(bounds[k], bounds[k + 1])
        except BaseException as exc:  # raised in the caller, below
            errors[k] = exc

    started = []
    for k in range(1, n_threads):
        worker = threading.Thread(target=run, args=(k,), daemon=True)
        try:
            worker.start()
        except RuntimeError:  # can't start new thread: this one does the rest
            break
        started.append(worker)
    run(0)
    for k in range(len(started) + 1, n_threads):
        run(k)
    for worker in started:
        worker.join()
    for exc in errors:
        if exc is not None:
            raise exc
    return results


#: items per block of the C loops that reduce floats over fixed blocks (summed in block
#: order, so that their results do not depend on the number of threads)
BLOCK = 1 << 16


def split(fn, n, *, n_threads=None):
    """Run ``fn(start, stop)`` over ``[0, n)`` in contiguous ranges on threads.

    Returns the smallest non-negative result of the calls (a bad face), or -1.
    """
    bad = [r for r in map_ranges(fn, n, n_threads=n_threads) if r >= 0]
    return min(bad) if bad else -1


class MeshArgs(ctypes.Structure):
    """The ``Mesh`` struct of ``_native_loops.c``: the arrays a per-face loop reads."""

    _fields_ = [
        ("vertices", _P),
        ("n_vertices", ctypes.c_uint64),
        ("faces", _P),
        ("uv", _P),
        ("n_uv", ctypes.c_uint64),
        ("uv_faces", _P),
        ("tex_size", _P),
        ("face_texture", _P),
        ("n_face_texture", _I),
        ("basis", _P),
        ("rect", _I),
        ("tol", _P),
    ]
