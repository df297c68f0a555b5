"""numba, started without importing ``scipy.linalg``: ``njit`` for the compiled modules.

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

import numba
from numba import njit

__all__ = ["njit"]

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


_start_target()
del numba
