"""The asset root: where the files a mesh file references may lie, and what became of them.

A mesh file names other files: an OBJ its material libraries (``mtllib``) and
their images (``map_Kd`` and the other ``map_*``), a glTF its buffers and
images (``uri``), a PLY its images (``comment TextureFile``).  Each name is
resolved against the folder of the file that holds it (a glTF URI is
percent-decoded first), its symlinks are resolved (``os.path.realpath``), and
the file is read only when the result lies inside the *asset root*: the folder
of the mesh file as the user named it (a symlinked mesh: the link's folder), or
the root given (``--root``, ``root=``).  Absolute paths and URIs with a scheme
(``file:``, ``http:``, ``C:``...) are outside whatever the root; ``data:`` URIs
are part of the file.  A name outside the root is never opened, so no byte of
it can reach a score, an error message or an output.
"""

from __future__ import annotations

import dataclasses
import os
import re
import urllib.parse

from ..mesh import Reference

__all__ = ["AssetRoot", "files_read"]

#: a URI scheme (RFC 3986), which also catches Windows drive letters (``C:``)
_SCHEME = re.compile(r"[A-Za-z][A-Za-z0-9+.\-]*:")


@dataclasses.dataclass(frozen=True)
class _Lookup:
    """One way to read a name: the path as joined, with symlinks resolved, and whether it
    may be read (None: a URI with a scheme, no local path at all)."""

    joined: str | None
    real: str | None
    inside: bool
    why: str | None = None  # "scheme", "absolute", "outside", "name" when not inside


class AssetRoot:
    """The root a mesh file's references must lie in, and the references met so far.

    Parameters
    ----------
    mesh_path : str or os.PathLike
        The file the user named.  It is read whatever the root (it was named).
    root : str or os.PathLike, optional
        The asset root; default the folder of ``mesh_path`` (the folder that
        holds the name as given, so a symlinked mesh file's references are
        resolved beside the link).
    """

    def __init__(self, mesh_path, root=None):
        self.mesh = os.fspath(mesh_path)
        self.folder = os.path.dirname(os.path.abspath(self.mesh))
        self.root = os.path.realpath(self.folder if root is None else os.fspath(root))
        self.references: list[Reference] = []
        self._why: dict[tuple[str, str, str], str | None] = {}
        self._recorded: set[tuple[str, str, str]] = set()

    def contains(self, real: str) -> bool:
        """Whether a resolved path lies inside the root."""
        return real == self.root or real.startswith(os.path.join(self.root, ""))

    def _lookup(self, variant: str, base: str, raw: str) -> _Lookup:
        if "\0" in variant:
            return _Lookup(None, None, False, "name")
        scheme = _SCHEME.match(raw) or _SCHEME.match(variant)
        if scheme:
            if scheme.group().lower() == "file:":  # where it would point, to protect it
                local = urllib.parse.unquote(urllib.parse.urlparse(variant).path)
                if local.startswith("/") and "\0" not in local:
                    return _Lookup(os.path.normpath(local), os.path.realpath(local), False,
                                   "scheme")  # fmt: skip
            return _Lookup(None, None, False, "scheme")
        if os.path.isabs(variant) or variant.startswith("\\"):
            local = os.path.normpath(variant.replace("\\", "/"))
            return _Lookup(local, os.path.realpath(local), False, "absolute")
        joined = os.path.normpath(os.path.join(base, variant))
        real = os.path.realpath(os.path.join(base, variant))
        inside = self.contains(real)
        return _Lookup(joined, real, inside, None if inside else "outside")

    def locate(self, kind, name, referrer, *, uri=False, fallbacks=False) -> Reference:
        """Resolve a reference; return it with status ``found``, ``outside`` or ``missing``.

        Parameters
        ----------
        kind : str
            The statement or field holding it (``"mtllib"``, ``"map_Kd"``, ``"buffer 0"``).
        name : str
            The reference as written.
        referrer : str
            The file holding it: the name is resolved against its folder.
        uri : bool
            A glTF URI: percent-decoded, no other reading.
        fallbacks : bool
            An OBJ/MTL file name: also tried with ``/`` for ``\\``, percent-decoded,
            and by its base name beside the referrer (exporters write absolute or
            Windows paths); each reading must lie inside the root.

        The result is not recorded: see :meth:`record`.
        """
        base = os.path.dirname(os.path.abspath(referrer))
        variants = [urllib.parse.unquote(name) if uri else name]
        if fallbacks:
            slashed = name.replace("\\", "/")
            variants += [slashed, urllib.parse.unquote(name), os.path.basename(slashed)]
        candidates, found, first = [], None, None
        for variant in dict.fromkeys(v for v in variants if v):
            look = self._lookup(variant, base, name if uri else variant)
            first = first or look
            for p in (look.joined, look.real):
                if p is not None and p not in candidates:
                    candidates.append(p)
            if look.inside and found is None and os.path.isfile(look.real):
                found = look.real
        if found is not None:
            status = "found"
        elif first is not None and not first.inside:
            status = "outside"
        else:
            status = "missing"
        ref = Reference(kind, name, os.fspath(referrer), status, found, tuple(candidates))
        self._why[(ref.kind, ref.name, ref.referrer)] = None if first is None else first.why
        return ref

    def why_outside(self, ref: Reference) -> tuple[str, str]:
        """``("'<name>' is outside...", hint)`` for a reference of status ``outside``; the
        hint (``"pass --root to widen it"``) is empty where no root would help."""
        why = self._why.get((ref.kind, ref.name, ref.referrer))
        if why == "scheme":
            return f"{ref.name!r} is a URI with a scheme, outside the asset root ({self.root})", ""
        if why == "absolute":
            return f"{ref.name!r} is an absolute path, outside the asset root ({self.root})", ""
        if why == "name":
            return f"{ref.name!r} is not a file name (it holds a NUL character)", ""
        return f"{ref.name!r} is outside the asset root ({self.root})", "pass --root to widen it"

    def record(self, ref: Reference, status: str | None = None) -> Reference:
        """Keep ``ref`` (with a new status: ``read``, ``unreadable``) in :attr:`references`."""
        if status is not None:
            ref = dataclasses.replace(ref, status=status)
        key = (ref.kind, ref.name, ref.referrer)
        if key not in self._recorded:
            self._recorded.add(key)
            self.references.append(ref)
        return ref


def files_read(mesh) -> tuple[str, ...]:
    """The files a loaded mesh was made from: its own file and every referenced file read.

    Parameters
    ----------
    mesh : UVMesh
        From :func:`sampeff.io.load_mesh`.

    Returns
    -------
    paths : tuple of str
        Absolute paths, symlinks resolved, the mesh file first, each once: what a
        cache must hash to know whether a result still holds.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from sampeff.io import load_mesh
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "m.mtl").write_text("newmtl a\\n")
    >>> _ = (d / "m.obj").write_text("mtllib m.mtl\\nv 0 0 0\\nv 1 0 0\\nv 0 1 0\\n"
    ...                              "vt 0 0\\nvt 1 0\\nvt 0 1\\nusemtl a\\nf 1/1 2/2 3/3\\n")
    >>> [pathlib.Path(p).name for p in files_read(load_mesh(d / "m.obj"))]
    ['m.obj', 'm.mtl']
    """
    paths = [os.path.realpath(mesh.source)] if mesh.source != "<arrays>" else []
    paths += [r.path for r in mesh.references if r.status == "read" and r.path]
    return tuple(dict.fromkeys(paths))
