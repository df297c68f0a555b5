"""Where sampeff comes from: the library in Blender's Python, or the ``sampeff`` command.

Blender's Python finds sampeff on its own path or in the add-on's user folder
(``site-packages`` beside the extension's user data), where the "Install
sampeff into Blender's Python" button puts it with Blender's own pip.  When
sampeff cannot be imported there, the add-on runs the ``sampeff`` command named
in its preferences on a temporary export of the mesh.  The preference
"Use" forces one of the two.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import importlib.util
import os
import re
import subprocess
import sys
from shutil import which
from typing import NamedTuple

import bpy

__all__ = [
    "Backend",
    "add_site_packages",
    "backend",
    "bundled_wheel",
    "forget",
    "import_library",
    "pip_command",
    "pip_failure",
    "preferences",
    "site_packages",
]

#: the add-on's package (``bl_ext.<repo>.sampeff_blender`` once installed)
ADDON = __package__
#: what pip prints when it cannot reach the package index
_OFFLINE = (
    "NewConnectionError", "Failed to establish a new connection",
    "Temporary failure in name resolution", "Name or service not known",
    "Network is unreachable", "No route to host", "ConnectTimeoutError", "ProxyError",
    "getaddrinfo failed", "Connection refused",
)  # fmt: skip


class Backend(NamedTuple):
    """The sampeff the add-on uses."""

    #: "library" (imported into Blender's Python), "command" (a temporary export) or "missing"
    kind: str
    #: sampeff's version, or None when unknown
    version: str | None
    #: the library's folder or the command's path
    where: str | None
    #: one line for the panel: which path, and why
    detail: str


def preferences(context=None):
    """The add-on's preferences, or None when it is not enabled as an add-on."""
    context = context or bpy.context
    addon = context.preferences.addons.get(ADDON)
    return addon.preferences if addon is not None else None


def site_packages() -> str:
    """The folder the install button puts sampeff and its dependencies in."""
    try:
        return bpy.utils.extension_path_user(ADDON, path="site-packages", create=False)
    except ValueError:  # loaded as a plain module, not as an installed extension
        return os.path.join(bpy.utils.user_resource("DATAFILES"), "sampeff_blender",
                            "site-packages")  # fmt: skip


def add_site_packages():
    """Put :func:`site_packages` at the end of ``sys.path`` (Blender's own numpy stays first)."""
    path = site_packages()
    if os.path.isdir(path) and path not in sys.path:
        sys.path.append(path)
        importlib.invalidate_caches()


_cache: dict[str, object] = {}


def forget():
    """Drop what :func:`backend` found (after an install, or a change of preferences)."""
    _cache.clear()
    importlib.invalidate_caches()


def _library_found():
    if "library" not in _cache:
        spec = importlib.util.find_spec("sampeff")
        where = None
        if spec is not None and spec.origin:
            where = os.path.dirname(spec.origin)
        try:
            version = importlib.metadata.version("sampeff") if where else None
        except importlib.metadata.PackageNotFoundError:  # a source folder on the path
            version = None
        _cache["library"] = (where, version)
    return _cache["library"]


def _command_found(command):
    key = "command:" + command
    if key not in _cache:
        path = which(command) if command else None
        version = None
        if path:
            try:
                out = subprocess.run([path, "--version"], capture_output=True, text=True,
                                     timeout=60, check=False)  # fmt: skip
                match = re.search(r"version\s+(\S+)", out.stdout)
                version = match.group(1) if match else None
            except (OSError, subprocess.SubprocessError):
                path = None
        _cache[key] = (path, version)
    return _cache[key]


def backend(prefs=None) -> Backend:
    """Which sampeff the add-on uses, by the preferences' "Use" (auto: library, else command)."""
    use = getattr(prefs, "use", "AUTO")
    command = getattr(prefs, "command", "sampeff")
    if use in ("AUTO", "LIBRARY"):
        where, version = _library_found()
        if where:
            return Backend("library", version, where,
                           f"sampeff {version or '(version unknown)'}: library in Blender's "
                           f"Python ({where})")  # fmt: skip
        if use == "LIBRARY":
            return Backend("missing", None, None,
                           "sampeff is not installed in Blender's Python")  # fmt: skip
    path, version = _command_found(command)
    if path:
        detail = f"sampeff {version or '?'}: the command {path} on a temporary export"
        return Backend("command", version, path, detail)
    why = f"no command {command!r} on the PATH" if command else "no command set"
    if use == "AUTO":
        why = f"not in Blender's Python, and {why}"
    return Backend("missing", None, None, f"sampeff not found: {why}")


def import_library():
    """The sampeff module (importing it on first use).

    Raises
    ------
    ImportError
        sampeff, or one of its dependencies, cannot be imported.
    """
    add_site_packages()
    return importlib.import_module("sampeff")


def bundled_wheel() -> str | None:
    """The sampeff wheel inside the add-on, or None when it was built without one."""
    try:
        from . import _build
    except ImportError:  # the add-on's sources, not a built add-on
        return None
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), _build.WHEEL)
    return path if os.path.isfile(path) else None


def pip_command(source, target, *, constraints, options=()) -> list[str]:
    """Blender's own pip, installing ``source`` into ``target``.

    Parameters
    ----------
    source : str
        Anything pip installs: the bundled wheel, a sampeff source folder,
        ``sampeff`` from the package index.
    target : str
        The add-on's :func:`site_packages`.
    constraints : str
        A constraints file pinning Blender's own numpy (:func:`.export.write_constraints`),
        so that the dependencies pip picks work with the numpy Blender imports (its own,
        first on the path).
    options : sequence of str
        More pip options (a local index: ``--no-index --find-links DIR``).
    """
    return [
        sys.executable, "-m", "pip", "install", "--upgrade", "--disable-pip-version-check",
        "--target", target, "--constraint", constraints, *options, source,
    ]  # fmt: skip


def pip_failure(output: str) -> str:
    """One line saying why pip failed, from what it printed.

    Examples
    --------
    >>> pip_failure("WARNING: Retrying ... NewConnectionError(...)\\nERROR: No matching "
    ...             "distribution found for numba")[:40]
    'could not reach the package index (offli'
    >>> pip_failure("ERROR: No matching distribution found for sampeff")[:27]
    "pip found no 'sampeff' for "
    """
    if any(text in output for text in _OFFLINE):
        return (
            "could not reach the package index (offline?): sampeff's dependencies (numpy, "
            "numba, scipy, ...) come from it. Connect and retry, give pip a local index in the "
            "add-on's preferences (pip options: --no-index --find-links FOLDER), or set the "
            "sampeff command there instead"
        )
    if "ResolutionImpossible" in output:
        cause = re.search(r"The conflict is caused by:\n((?:[ \t]+\S.*\n?)+)", output)
        lines = [" ".join(x.split()) for x in cause.group(1).splitlines()] if cause else []
        py = f"{sys.version_info.major}.{sys.version_info.minor}"
        return (
            f"pip found no versions of sampeff's dependencies that fit this Blender's Python "
            f"{py} and its own numpy (the index may lack them)"
            + (": " + "; ".join(lines) if lines else "")
        )
    match = re.search(r"No matching distribution found for (\S+)", output)
    if match:
        py = f"{sys.version_info.major}.{sys.version_info.minor}"
        return (
            f"pip found no {match.group(1)!r} for this Blender's Python {py}: check the package "
            "source in the add-on's preferences"
        )
    errors = [line.strip() for line in output.splitlines() if line.startswith("ERROR")]
    if errors:
        return "pip failed: " + errors[-1].removeprefix("ERROR:").strip()
    lines = [line.strip() for line in output.splitlines() if line.strip()]
    return "pip failed: " + (lines[-1] if lines else "no output")
