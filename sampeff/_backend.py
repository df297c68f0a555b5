"""The compute backend: when the compiled kernels run, and numba started without ``scipy.linalg``.

:func:`use_compiled` is the one switch of every stage with a compiled twin
(``backend="auto"`` runs it from :data:`COMPILED_MIN_FACES` faces on);
``njit`` is numba's, imported on first use by the compiled modules
(``_<stage>nb.py``), so that ``import sampeff`` does not import numba, and
tells :mod:`sampeff._compile` when numba compiles;
:func:`small_pages` turns off numpy's huge-page hint for the process.

numba's CPU target, when it first starts (at the first compiled call of a
process), imports ``numba.np.arraymath``, which checks that a BLAS exists by
importing ``scipy.linalg.cython_blas`` -- and with it ``scipy.linalg``,
about 0.15-0.2 s on the project's machines, for linear algebra that sampeff's
kernels never use.  Here the target starts once, at import, while a
placeholder module stands in for ``scipy.linalg.cython_blas``; the placeholder
is removed right after, so a later ``np.dot`` in any numba function, and any
``import scipy.linalg``, get the real module.  The placeholder is used only
when the real one exists (so numba's "BLAS available" answer stays true) and
``scipy.linalg`` is not imported yet (otherwise there is nothing to save),
and only while this is the process's one thread: another thread importing
``scipy`` meanwhile would find the placeholder (then numba starts the usual
way, and pays for ``scipy.linalg``).
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
import sys
import threading
import types

__all__ = ["COMPILED_MIN_FACES", "HUGEPAGE_ENV_SET", "njit", "small_pages", "use_compiled"]  # noqa: F822 - njit: __getattr__

#: meshes with at least this many faces use the compiled loops
COMPILED_MIN_FACES = 50_000


def use_compiled(backend, n):
    """Whether a stage of ``n`` faces runs its compiled twin: ``backend`` is ``"compiled"``,
    or ``"auto"`` with ``n`` at least :data:`COMPILED_MIN_FACES` and the package's C loops
    built (``"numpy"``: never).

    Examples
    --------
    >>> use_compiled("auto", COMPILED_MIN_FACES), use_compiled("auto", 1)
    (True, False)
    """
    if backend not in ("auto", "numpy", "compiled"):
        raise ValueError(f"backend: expected 'auto', 'numpy' or 'compiled', got {backend!r}")
    if backend == "compiled":
        return True
    from ._native import available  # "auto" without the built C loops: numpy

    return backend == "auto" and n >= COMPILED_MIN_FACES and available()

_BLAS = "scipy.linalg.cython_blas"


def _has_cython_blas() -> bool:
    spec = importlib.util.find_spec("scipy")  # the package only: scipy.linalg is not run
    if spec is None or not spec.submodule_search_locations:
        return False
    folder = os.path.join(next(iter(spec.submodule_search_locations)), "linalg")
    return any(
        os.path.exists(os.path.join(folder, "cython_blas" + suffix))
        for suffix in importlib.machinery.EXTENSION_SUFFIXES
    )


def _start_target():
    if "scipy.linalg" in sys.modules or _BLAS in sys.modules or not _has_cython_blas():
        return
    if threading.active_count() > 1:  # the placeholder would be seen by the other threads
        return
    sys.modules[_BLAS] = types.ModuleType(_BLAS)
    try:
        from numba.core.registry import cpu_target

        cpu_target.target_context.refresh()
    except Exception:  # noqa: BLE001 - another numba: start the target the usual way, later
        pass
    finally:
        sys.modules.pop(_BLAS, None)


def __getattr__(name):
    """``njit``: numba's, its CPU target started (once) the way the module docstring says."""
    if name != "njit":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    _start_target()
    _install_compile_listener()
    from numba import njit

    globals()["njit"] = njit
    return njit


#: whether :func:`small_pages` set ``NUMPY_MADVISE_HUGEPAGE`` itself (benchmarks' baselines
#: then run without it)
HUGEPAGE_ENV_SET = False


def _install_compile_listener():
    """Tell :mod:`sampeff._compile` when numba compiles (not when it loads from its cache)."""
    from numba.core import event

    from ._compile import on_compile

    class _Listener(event.Listener):
        def on_start(self, ev):
            on_compile()

        def on_end(self, ev):
            pass

    event.register("numba:compile", _Listener())


def small_pages():
    """Turn off numpy's transparent-huge-page hint for this process (the command's own).

    numpy asks for huge pages (``madvise(MADV_HUGEPAGE)``) on every large array;
    where the kernel then compacts memory to find them (``defrag = madvise``, a
    common default), first touches stall.  Measured on the project's machines,
    a 4M-triangle OBJ scores in 2.3 s without the hint and 2.7-3.3 s with it.
    ``NUMPY_MADVISE_HUGEPAGE`` in the environment still decides when set; before
    numpy is imported the variable is set to ``0`` (numpy reads it at its import).
    """
    global HUGEPAGE_ENV_SET
    if "NUMPY_MADVISE_HUGEPAGE" in os.environ:
        return
    if "numpy" not in sys.modules:  # numpy reads the variable at its import: start-up stays
        os.environ["NUMPY_MADVISE_HUGEPAGE"] = "0"  # free of numpy (``sampeff --help``)
        HUGEPAGE_ENV_SET = True
        return
    try:
        from numpy._core.multiarray import _set_madvise_hugepage
    except ImportError:  # pragma: no cover - numpy < 2
        try:
            from numpy.core.multiarray import _set_madvise_hugepage
        except ImportError:
            return
    _set_madvise_hugepage(False)
