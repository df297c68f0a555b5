"""Files of a batch: what a result stands for (the mesh file and every file it references).

A scored result stands for the bytes of a mesh file *and* of the files it
references: an OBJ's material libraries and their images, a glTF's buffers and
images, a PLY's ``TextureFile`` images.  The loaders resolve every reference
against the asset root (:mod:`sampeff.io._root`); :func:`sampeff.io.references`
lists them without loading the mesh, so a later batch can tell whether a row
still holds by reading only the mesh file's references, never by loading it.

The identity of a file (:func:`file_identity`) is its SHA-256 and one digest
(:func:`references_digest`) over every file it references, each with its state:
its SHA-256 when it lies inside the root (read or found), else ``missing``,
``outside`` (never opened) or ``unreadable``.  Any change of content or of state
(a texture that appears, a root that now holds an image) scores the mesh again.
"""

from __future__ import annotations

import hashlib
import os
from typing import NamedTuple

__all__ = [
    "ReferenceRow",
    "file_identity",
    "file_sha256",
    "loader_references",
    "references_digest",
]

_BLOCK = 1 << 20


class ReferenceRow(NamedTuple):
    """A file a mesh refers to, as the results database keeps it (``referenced_files``)."""

    #: the statement or field holding it: "mtllib", "map_Kd", "buffer 0", "TextureFile"...
    kind: str
    #: the reference as the file writes it
    name: str
    #: the file holding it (the mesh, or its MTL)
    referrer: str
    #: "read" (by the loader; an MTL also when only its references are listed), "found"
    #: (inside the root, not needed), "missing", "outside" the root, "unreadable"
    status: str
    #: the file (absolute, symlinks resolved) when it lies inside the root; else None
    path: str | None = None
    size: int | None = None
    sha256: str | None = None


def file_sha256(path) -> tuple[str, int]:
    """``(hex SHA-256, size in bytes)`` of a file, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    size = 0
    with open(path, "rb") as fh:
        while block := fh.read(_BLOCK):
            digest.update(block)
            size += len(block)
    return digest.hexdigest(), size


def _row(ref) -> ReferenceRow:
    """The row of one :class:`sampeff.mesh.Reference`, hashed when it lies inside the root."""
    if ref.path is None or ref.status not in ("read", "found"):
        return ReferenceRow(ref.kind, ref.name, ref.referrer, ref.status)
    try:
        sha, size = file_sha256(ref.path)
    except OSError:  # the loader notes it; the next batch looks again
        return ReferenceRow(ref.kind, ref.name, ref.referrer, "unreadable", ref.path)
    return ReferenceRow(ref.kind, ref.name, ref.referrer, ref.status, ref.path, size, sha)


def _state(row: ReferenceRow) -> str:
    """What the digest keeps of a row: its content where it was hashed, else its status
    (``read`` and ``found`` are one state: a file inside the root)."""
    return f"sha256:{row.sha256}" if row.sha256 is not None else row.status


def references_digest(rows, extra=()) -> str:
    """One SHA-256 over the references' kinds, names, referrers and states.

    ``extra`` holds what a loader met beyond what :func:`sampeff.io.references`
    listed (a file it read that the listing missed, a reference whose state changed
    between the listing and the read): it joins the digest, which a later listing
    then never matches, so the file is scored again rather than skipped on a part of
    what it was scored from.
    """
    digest = hashlib.sha256()
    keys = sorted((r.referrer, r.kind, r.name, _state(r)) for r in rows)
    for key in keys + [("", "loader", x, "") for x in sorted(extra)]:
        digest.update("\0".join(key).encode("utf-8", "surrogateescape") + b"\n")
    return digest.hexdigest()


def file_identity(path: str, root: str) -> dict:
    """What a result stands for: the file's ``size``, ``mtime`` and ``sha256``, its ``refs``
    (:class:`ReferenceRow`, one per file :func:`sampeff.io.references` lists, hashed
    where inside ``root``) and their ``refs_sha256`` (:func:`references_digest`).

    The mesh file is hashed before its references are listed and before a loader
    reads it, so a file that changes meanwhile is scored again by the next batch.

    Raises
    ------
    OSError
        The file cannot be read.
    """
    from ..errors import MeshFormatError
    from ..io import references

    st = os.stat(path)
    sha, size = file_sha256(path)
    try:
        refs = [_row(r) for r in references(path, root=root)]
    except MeshFormatError:  # a suffix no loader reads: the loader's error is the row's
        refs = []
    return {"size": size, "mtime": st.st_mtime, "sha256": sha, "refs": refs,
            "refs_sha256": references_digest(refs)}  # fmt: skip


def loader_references(identity: dict, mesh) -> tuple[list[ReferenceRow], str]:
    """The rows of a scored file's references, and its ``refs_sha256``.

    ``identity`` is :func:`file_identity` taken before ``mesh`` was loaded: its rows
    take the loader's status where the loader met the reference (``read`` for every
    file :func:`sampeff.io.files_read` names).  What the listing did not see as the
    loader did (a file read that it missed, a file found that the loader missed or the
    reverse: one that changed in between) is hashed now where needed, kept, and makes
    the digest one that no later listing matches.
    """
    from ..io import files_read

    met = {(r.kind, r.name, r.referrer): r for r in mesh.references}
    inside = ("read", "found")
    rows, seen, extra = [], set(), []
    for row in identity["refs"]:
        key = (row.kind, row.name, row.referrer)
        seen.add(key)
        ref = met.get(key)
        if ref is not None and ref.status != row.status:
            if (ref.status in inside) != (row.sha256 is not None):
                extra.append("\0".join((*key, ref.status)))
            row = row._replace(status=ref.status)
        rows.append(row)
    for key, ref in met.items():
        if key not in seen:
            rows.append(_row(ref))
            extra.append("\0".join((*key, ref.status)))
    hashed = {r.path for r in identity["refs"] if r.sha256 is not None}
    mesh_file = os.path.realpath(mesh.source)
    extra += [p for p in files_read(mesh) if p not in hashed and p != mesh_file]
    return rows, references_digest(identity["refs"], extra)
