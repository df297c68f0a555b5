"""Mesh files named on a command line: files, folders searched recursively, and glob patterns.

One rule for every command that takes many meshes: a folder yields the mesh files
under it (suffixes of :data:`~sampeff.io.SUPPORTED_SUFFIXES`, or ``glob``), in
sorted order, never leaving the folder through a symlink; a pattern with ``*``,
``?`` or ``[`` that names no existing file is expanded (``**`` crosses folders); any
other path is passed on as it is, so that the command reports a missing file the
way it reports any other bad input.
"""

from __future__ import annotations

import fnmatch
import glob as _glob
import os
from collections.abc import Iterable
from typing import NamedTuple

__all__ = ["SUPPORTED_SUFFIXES", "FoundFiles", "MeshFile", "find_mesh_files"]

#: file suffixes :func:`sampeff.io.load_mesh` reads (case-insensitive): its loaders are
#: filed under them
SUPPORTED_SUFFIXES = (".obj", ".gltf", ".glb", ".ply")


class MeshFile(NamedTuple):
    """A mesh file to read, and the folder the user named it by."""

    #: the path, as given or joined to its folder (not made absolute, symlinks kept)
    path: str
    #: the folder argument (or the fixed head of the pattern) the file was found under;
    #: for a file named directly, its own folder.  The default asset root of the file.
    folder: str


class FoundFiles(NamedTuple):
    """What :func:`find_mesh_files` found."""

    files: list[MeshFile]
    #: ``(path, reason)`` of the entries left out: symlinks leading out of their folder,
    #: unreadable folders
    skipped: list[tuple[str, str]]


def _has_magic(path: str) -> bool:
    return _glob.has_magic(path)


def _fixed_head(pattern: str) -> str:
    """The folder part of a pattern before its first wildcard (``.`` when there is none)."""
    parts = pattern.split(os.sep)
    head = []
    for part in parts[:-1]:
        if _has_magic(part):
            break
        head.append(part)
    joined = os.sep.join(head)
    if pattern.startswith(os.sep) and not joined:
        return os.sep
    return joined or os.curdir


def _inside(path: str, folder: str) -> bool:
    """True when ``path`` (already resolved) lies in ``folder`` (already resolved)."""
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def _wanted(relpath: str, name: str, glob: str | None, suffixes) -> bool:
    if not name.lower().endswith(suffixes):
        return False
    if glob is None:
        return True
    target = relpath.replace(os.sep, "/") if "/" in glob else name
    return fnmatch.fnmatchcase(target, glob)


def _walk(folder: str, glob, suffixes, skipped) -> list[str]:
    """Mesh files under ``folder``, sorted by their path components, each by its real path.

    Symlinks never lead out of ``folder``: one whose target lies outside is left out (and
    listed in ``skipped``).  Every folder inside is searched by its own path, so a symlink to
    one adds nothing, and a symlink to a file inside stands for that file only where its
    own name is the one that matches (``a.obj -> data.bin``); a dangling one is kept, for the
    caller to report as missing.
    """
    top = os.path.realpath(folder)
    files: dict[str, tuple[bool, tuple[str, ...], str]] = {}  # real path -> (link, key, path)
    stack = [(folder, ())]
    while stack:
        here, parts0 = stack.pop()
        try:
            with os.scandir(here) as it:
                entries = list(it)
        except OSError as err:
            skipped.append((here, (err.strerror or str(err)).lower()))
            continue
        for entry in entries:
            parts = (*parts0, entry.name)
            try:
                is_link = entry.is_symlink()
                target = os.path.realpath(entry.path)
                if is_link and not _inside(target, top):
                    skipped.append((entry.path, f"symlink leads out of {folder}"))
                    continue
                is_dir = entry.is_dir()  # follows a link
            except OSError as err:
                skipped.append((entry.path, (err.strerror or str(err)).lower()))
                continue
            if is_dir:
                if not is_link:
                    stack.append((entry.path, parts))
            elif _wanted(os.path.join(*parts), entry.name, glob, suffixes):
                known = files.get(target)
                if known is None or (known[0] and not is_link) or (
                    known[0] == is_link and parts < known[1]
                ):
                    files[target] = (is_link, parts, entry.path)
    return [path for _, _, path in sorted(files.values(), key=lambda item: item[1])]


def find_mesh_files(paths: Iterable, *, glob: str | None = None) -> FoundFiles:
    """The mesh files that command-line paths stand for, in order, each once.

    Parameters
    ----------
    paths : iterable of str or os.PathLike
        Files, folders and glob patterns, in the order given.
    glob : str, optional
        Shell-style pattern the files found *in folders* must match besides a mesh
        suffix: on the file name (``"*_lod0.*"``), or, when it holds a ``/``, on the
        path relative to the folder (``"props/*.glb"``; ``*`` then crosses folders).
        Files named directly are always kept.

    Returns
    -------
    FoundFiles
        ``files``: the files in the order of ``paths``, a folder's sorted by their path
        components; a file reached twice (two arguments, or a symlink to a file already
        found) is kept once.  ``skipped``: what was left out, and why.

    Notes
    -----
    A folder is searched recursively for files whose suffix is one of
    :data:`~sampeff.io.SUPPORTED_SUFFIXES` (case-insensitive).  Symlinks never lead
    out of the folder (those that would are listed in ``skipped``); inside it every
    file is found by its real path, so a symlink to a folder inside adds nothing and
    loops cannot occur.  A pattern that is not an existing
    path is expanded (``**`` matches any depth); the folder it was found under is the
    pattern's fixed head.  Anything else (a file, a missing path, ``-``) is passed on
    unchanged, for the caller to read or to report.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> top = pathlib.Path(tempfile.mkdtemp())
    >>> for name in ("b.obj", "a/c.GLB", "a/notes.txt"):
    ...     (top / name).parent.mkdir(exist_ok=True)
    ...     _ = (top / name).write_text("")
    >>> [os.path.relpath(f.path, top) for f in find_mesh_files([top]).files]
    ['a/c.GLB', 'b.obj']
    >>> [os.path.relpath(f.path, top) for f in find_mesh_files([top], glob="*.obj").files]
    ['b.obj']
    """
    suffixes = SUPPORTED_SUFFIXES
    if isinstance(paths, str | os.PathLike):
        paths = [paths]
    files: list[MeshFile] = []
    skipped: list[tuple[str, str]] = []
    seen: set[str] = set()

    def add(path, folder):
        key = os.path.realpath(path) if os.path.exists(path) else os.path.abspath(path)
        if key not in seen:
            seen.add(key)
            files.append(MeshFile(path, folder))

    for arg in paths:
        path = os.fspath(arg)
        if path != "-" and os.path.isdir(path):
            for found in _walk(path, glob, suffixes, skipped):
                add(found, path)
        elif path != "-" and not os.path.lexists(path) and _has_magic(path):
            matches = sorted(_glob.glob(path, recursive=True))
            if not matches:
                add(path, os.path.dirname(path) or os.curdir)  # reported as missing
                continue
            head = _fixed_head(path)
            top = os.path.realpath(head)
            for match in matches:
                if os.path.isdir(match):
                    for found in _walk(match, glob, suffixes, skipped):
                        add(found, head)
                elif not _inside(os.path.realpath(match), top):
                    skipped.append((match, f"symlink leads out of {head}"))
                elif match.lower().endswith(suffixes):
                    add(match, head)
        else:
            add(path, os.path.dirname(path) or os.curdir)
    return FoundFiles(files, skipped)
