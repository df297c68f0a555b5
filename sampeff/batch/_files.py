"""Files of a batch: the meshes to score, their content hashes, and the files they reference.

A scored result stands for the bytes of a mesh file *and* of every file its
loading reads: an OBJ's material libraries and their ``map_Kd`` images, a glTF's
external buffers and images, a PLY's ``TextureFile`` images.  Each reference is
recorded with its status: ``read`` (with its size and SHA-256), ``missing``, or
``outside`` the asset root (never read; absolute paths and URI schemes are always
outside, DESIGN §7).  A later batch re-checks the
same references the same way: any change of content or of status means the mesh
is scored again: the references are found again in the file (whose hash matched),
and each is looked at again under the current asset root.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import struct
import urllib.parse
from typing import NamedTuple

__all__ = [
    "Reference",
    "file_identity",
    "file_sha256",
    "inside_root",
    "references_digest",
]

_BLOCK = 1 << 20


class Reference(NamedTuple):
    """A file a mesh refers to, as the batch found it."""

    #: absolute, normalised path (symlinks kept)
    path: str
    #: "mtl", "image" or "buffer"
    kind: str
    #: "read", "missing" or "outside" (the asset root)
    status: str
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


def inside_root(path: str, root: str) -> bool:
    """True when ``path``, symlinks resolved, lies inside the folder ``root`` (resolved too).

    Examples
    --------
    >>> inside_root("/lib/a/../b/x.png", "/lib"), inside_root("/lib/../x.png", "/lib")
    (True, False)
    """
    target, top = os.path.realpath(path), os.path.realpath(root)
    return target == top or target.startswith(top.rstrip(os.sep) + os.sep)


def _reference(path: str, kind: str, root: str) -> Reference:
    """The status of one referenced file (and its hash when it is read)."""
    path = os.path.normpath(os.path.abspath(path))
    if not inside_root(path, root):
        return Reference(path, kind, "outside")
    if not os.path.isfile(path):
        return Reference(path, kind, "missing")
    try:
        sha, size = file_sha256(path)
    except OSError:  # unreadable: the loader notes it, the batch re-checks it next time
        return Reference(path, kind, "missing")
    return Reference(path, kind, "read", size, sha)


def file_identity(path: str, root: str) -> dict:
    """What a result stands for: the file's ``size``, ``mtime`` and ``sha256``, its ``refs``
    (:class:`Reference` tuples) and their ``refs_sha256`` (:func:`references_digest`).

    Raises
    ------
    OSError
        The file cannot be read.
    """
    st = os.stat(path)
    with open(path, "rb") as fh:
        data = fh.read()
    refs = _referenced_files(path, data, root)
    return {"size": len(data), "mtime": st.st_mtime, "sha256": hashlib.sha256(data).hexdigest(),
            "refs": [tuple(r) for r in refs], "refs_sha256": references_digest(refs)}  # fmt: skip


def references_digest(refs) -> str:
    """One SHA-256 over the references' paths, statuses and hashes, in path order."""
    digest = hashlib.sha256()
    for ref in sorted(refs, key=lambda r: (r.path, r.kind)):
        digest.update(f"{ref.path}\0{ref.kind}\0{ref.status}\0{ref.sha256 or ''}\n".encode(
            "utf-8", "surrogateescape"))  # fmt: skip
    return digest.hexdigest()


# --------------------------------------------------------------------------- references
# What the loaders read beside the mesh file, found the way they find it.  The loaders
# will report the files they referenced themselves (the asset-root rule); until then
# this parses the references out of the file.


def _uri_path(uri: str, folder: str) -> str | None:
    """The local path of a glTF URI relative to ``folder``; None for a URI scheme (never a
    local file) or an absolute path (outside any root)."""
    if re.match(r"^[A-Za-z][A-Za-z0-9+.-]+:", uri):
        return None
    name = urllib.parse.unquote(uri)
    if os.path.isabs(name):
        return None
    return os.path.join(folder, name)


def _gltf_document(data: bytes, suffix: str):
    if suffix == ".glb":
        if len(data) < 20 or data[:4] != b"glTF":
            return None
        size, kind = struct.unpack_from("<II", data, 12)
        if kind != 0x4E4F534A:  # "JSON"
            return None
        data = data[20 : 20 + size]
    try:
        doc = json.loads(data.decode("utf-8-sig"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        return None
    return doc if isinstance(doc, dict) else None


def _gltf_references(data, suffix, folder, root):
    doc = _gltf_document(data, suffix)
    if doc is None:  # the loader reports what is wrong with the file
        return []
    refs = []
    for key, kind in (("buffers", "buffer"), ("images", "image")):
        items = doc.get(key)
        for item in items if isinstance(items, list) else ():
            uri = item.get("uri") if isinstance(item, dict) else None
            if not isinstance(uri, str) or uri.startswith("data:"):
                continue
            path = _uri_path(uri, folder)
            if path is None:  # a URI scheme, or an absolute path: outside any root
                refs.append(Reference(uri, kind, "outside"))
            else:
                refs.append(_reference(path, kind, root))
    return refs


_MTLLIB = re.compile(rb"(?m)^[ \t]*mtllib[ \t]+([^\r\n#]*)")


def _obj_references(data, folder, root):
    from ..io._obj import _find, _parse_mtl

    refs = []
    for match in _MTLLIB.finditer(data):
        whole = os.fsdecode(match.group(1).strip())
        if not whole:
            continue
        names = [whole] if _find(folder, whole) else whole.split()
        for name in names:
            if os.path.isabs(name):  # outside any root (DESIGN §7)
                refs.append(Reference(os.path.normpath(name), "mtl", "outside"))
                continue
            path = _find(folder, name) or os.path.join(folder, name)
            ref = _reference(path, "mtl", root)
            refs.append(ref)
            if ref.status != "read":
                continue
            try:
                images = _parse_mtl(path)
            except Exception:  # noqa: BLE001 - an unreadable MTL is the loader's note
                images = {}
            mtl_folder = os.path.dirname(path)
            for image in images.values():
                if image and os.path.isabs(image):
                    refs.append(Reference(os.path.normpath(image), "image", "outside"))
                elif image:
                    found = _find(mtl_folder, image) or os.path.join(mtl_folder, image)
                    refs.append(_reference(found, "image", root))
    return refs


def _ply_references(data, folder, root):
    end = data.find(b"end_header")
    if end < 0:
        return []
    refs = []
    for line in data[:end].splitlines():
        words = line.strip().split(None, 2)
        if len(words) == 3 and words[0] == b"comment" and words[1] == b"TextureFile":
            name = os.fsdecode(words[2].strip())
            if os.path.isabs(name):
                refs.append(Reference(os.path.normpath(name), "image", "outside"))
            else:
                refs.append(_reference(os.path.join(folder, name), "image", root))
    return refs


def _referenced_files(path: str, data: bytes, root: str) -> list[Reference]:
    """The files the loader reads beside ``path`` (whose bytes are ``data``), deduplicated,
    in path order."""
    folder = os.path.dirname(os.path.abspath(path))
    suffix = os.path.splitext(path)[1].lower()
    if suffix in (".gltf", ".glb"):
        refs = _gltf_references(data, suffix, folder, root)
    elif suffix == ".obj":
        refs = _obj_references(data, folder, root)
    elif suffix == ".ply":
        refs = _ply_references(data, folder, root)
    else:
        refs = []
    unique = {(r.path, r.kind): r for r in refs}
    return [unique[k] for k in sorted(unique)]
