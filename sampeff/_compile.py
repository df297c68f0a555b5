"""Whether numba compiles on this run: a notice for the first compilation of a process.

numba compiles a kernel on its first call unless its on-disk cache holds it; that takes
seconds (scoring itself runs C loops and compiles nothing; bake-test's loops take about
6.5 CPU seconds, once after installation or an upgrade) while nothing else moves.
:mod:`sampeff._backend` installs a listener on numba's ``numba:compile`` event, which
fires only when a kernel is really compiled (a cache hit loads it without the event),
and calls the callback of :func:`compile_notice` the first time, once per process. This
module does not import numba: a run that never compiles pays nothing.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator

__all__ = ["COMPILE_SECONDS", "compile_notice", "on_compile"]

#: CPU seconds that the largest set of numba kernels a command compiles takes with an empty
#: cache, the "~N s" of the notice (measured, numba 0.68: ``sampeff bake-test`` of
#: meshes/blob.obj 8.3 CPU s cold, 1.8 s warm; ``tradeoff`` 2.8 s cold)
COMPILE_SECONDS = 7

_LOCK = threading.Lock()
_CALLBACKS: list[Callable[[], None]] = []
_SAID = False


def on_compile() -> None:
    """Called by the numba listener on each compilation: the first one of the process runs
    the callbacks that :func:`compile_notice` holds (each once)."""
    global _SAID
    with _LOCK:
        if _SAID or not _CALLBACKS:
            return
        _SAID = True
        callbacks = list(_CALLBACKS)
    for callback in callbacks:
        callback()


@contextlib.contextmanager
def compile_notice(callback: Callable[[], None]) -> Iterator[None]:
    """Within the block, the first numba compilation of the process calls ``callback()``.

    Examples
    --------
    >>> said = []
    >>> with compile_notice(lambda: said.append(1)):
    ...     pass
    >>> said
    []
    """
    with _LOCK:
        _CALLBACKS.append(callback)
    try:
        yield
    finally:
        with _LOCK:
            _CALLBACKS.remove(callback)


def _reset() -> None:
    """Forget that a compilation was seen (tests)."""
    global _SAID
    with _LOCK:
        _SAID = False
