"""Mesh files in and out: the only part of sampeff that opens files.

Loaders return a :class:`~sampeff.mesh.UVMesh` with 3D corners and texture
corners indexed exactly as the file stores them (nothing welded, nothing
split), texture domains grouped by the image they sample, and notes on
whatever the loader did (triangulation, v flip, skipped primitives, faces
without UVs left out).  Writers and :func:`write_atomic` never leave a partial
file behind.

=========================  ===========================================================
:func:`load_mesh`          dispatch on the suffix (``SUPPORTED_SUFFIXES``)
:func:`load_obj`           Wavefront OBJ + MTL (vectorized parser)
:func:`load_gltf`          glTF 2.0, ``.gltf`` and ``.glb``, Draco via DracoPy
:func:`load_ply`           PLY ascii / binary, per-vertex or per-face UVs
:func:`save_mesh`          ``.obj`` (+ ``.mtl``), ``.glb``, ``.ply``
:func:`save_layout`        an unwrapped mesh with its atlas size (GLB: embedded image)
:func:`write_atomic`       any output file (reports, images, exports), atomically
:func:`references`         the files a mesh file references, before it is loaded
:func:`files_read`         the files a loaded mesh was read from
:func:`find_mesh_files`    the mesh files that files, folders and glob patterns name
=========================  ===========================================================

Every file a mesh file references is read only inside its asset root (see
:mod:`._root`): the folder of the named file, or ``root``.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from ..errors import InvalidOptionError, MeshFormatError
from ..mesh import UVMesh
from ._common import blank_png, check_face_colors, out_of_memory, write_atomic, write_staged
from ._discover import SUPPORTED_SUFFIXES, FoundFiles, MeshFile, find_mesh_files
from ._gltf import gltf_references, load_gltf, load_gltf_geometry, save_glb
from ._obj import load_obj, load_obj_geometry, obj_references, save_obj
from ._ply import load_ply, load_ply_geometry, ply_references, save_ply
from ._root import AssetRoot, files_read

__all__ = [
    "SUPPORTED_SUFFIXES",
    "WRITABLE_SUFFIXES",
    "FoundFiles",
    "MeshFile",
    "atlas_image_paths",
    "check_face_colors",
    "files_read",
    "find_mesh_files",
    "layout_writers",
    "load_geometry",
    "load_gltf",
    "load_mesh",
    "load_obj",
    "load_ply",
    "mesh_writers",
    "references",
    "save_layout",
    "save_mesh",
    "write_atomic",
    "write_staged",
]

_LOADERS = dict(zip(SUPPORTED_SUFFIXES, (load_obj, load_gltf, load_gltf, load_ply), strict=True))
_GEOMETRY_LOADERS = {
    ".obj": load_obj_geometry, ".gltf": load_gltf_geometry, ".glb": load_gltf_geometry,
    ".ply": load_ply_geometry,
}  # fmt: skip
_REFERENCES = {".obj": obj_references, ".gltf": gltf_references, ".glb": gltf_references,
               ".ply": ply_references}  # fmt: skip
_WRITERS = {".obj": save_obj, ".glb": save_glb, ".ply": save_ply}
#: writers that take ``face_colors``
_COLOR_WRITERS = (".glb", ".ply")

#: file suffixes :func:`save_mesh` writes
WRITABLE_SUFFIXES = tuple(_WRITERS)


def _suffix(path, table, what) -> str:
    if os.fspath(path) == "-":
        raise MeshFormatError("-: meshes are not read from standard input; give a file path")
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix not in table:
        raise MeshFormatError(
            f"{os.fspath(path)}: unsupported {what} {suffix or '(no suffix)'!r}; "
            f"expected one of {', '.join(table)}"
        )
    return suffix


def _checked_root(root):
    if root is None:
        return None
    root = os.fspath(root)
    if not os.path.isdir(root):
        raise InvalidOptionError(f"root: expected a folder, got {root!r}")
    return root


def load_mesh(path, *, uv_set=0, root=None) -> UVMesh:
    """Load a UV-mapped triangle mesh from an OBJ, glTF/GLB or PLY file.

    Parameters
    ----------
    path : str or os.PathLike
        The suffix (``.obj``, ``.gltf``, ``.glb``, ``.ply``) picks the reader.
    uv_set : int
        Texture coordinate set: ``TEXCOORD_<uv_set>`` in glTF; OBJ and PLY
        have only set 0.
    root : str or os.PathLike, optional
        The asset root: files the mesh file references (material libraries,
        images, buffers) are read only when they lie inside it (symlinks
        resolved).  Default: the folder of ``path``.

    Returns
    -------
    mesh : UVMesh
        ``source`` is ``path``; ``notes`` says what the loader did;
        ``references`` lists the files it references and what became of each.

    Raises
    ------
    FileNotFoundError
        No such file.
    MeshFormatError
        Unknown suffix, a directory, or a file that cannot be parsed (the
        message names the file and the line, element or accessor at fault).
    InvalidMeshError
        Indices out of range, NaN or Inf coordinates, nothing triangular.
    MissingUVError
        No texture coordinates (try ``sampeff unwrap``).
    OutsideRootError
        A buffer the mesh needs lies outside the asset root (it is not read).
    InvalidOptionError
        ``root`` is not a folder.
    TooLargeError
        More triangles than ``SAMPEFF_MAX_FACES`` (glTF: over every node
        instance), refused before they are allocated; ``OutOfMemoryError``
        (a subclass) when memory ran out all the same.

    See Also
    --------
    load_obj, load_gltf, load_ply : the readers, with what each handles.

    Examples
    --------
    >>> load_mesh("model.stl")
    Traceback (most recent call last):
    ...
    sampeff.errors.MeshFormatError: model.stl: unsupported mesh format '.stl'; expected one of .obj, .gltf, .glb, .ply
    """
    suffix = _suffix(path, _LOADERS, "mesh format")
    if isinstance(uv_set, bool) or not isinstance(uv_set, int | np.integer) or uv_set < 0:
        raise InvalidOptionError(f"uv_set: expected a non-negative integer, got {uv_set!r}")
    root = _checked_root(root)
    os.stat(path)  # missing, a symlink loop, no permission: the OSError names the path
    try:
        return _LOADERS[suffix](path, uv_set=int(uv_set), root=root)
    except MemoryError:  # (a loader that knows what the file instantiates says so itself)
        raise out_of_memory(os.fspath(path), "loading it") from None


def references(path, *, root=None):
    """Every file a mesh file references, resolved against the asset root, without loading it.

    What a command must not write over: ``mtllib`` and every ``map_*``,
    ``bump``, ``disp``... of the material libraries inside the root; glTF
    buffer and image URIs (data URIs aside); PLY ``TextureFile`` comments.  A
    superset of what :func:`load_mesh` reads (a name is listed even where the
    loader would not follow it, e.g. ``mtllib`` inside a comment); nothing
    outside the root is opened.  A file that cannot be parsed lists what was
    found before the fault.

    Parameters
    ----------
    path : str or os.PathLike
    root : str or os.PathLike, optional
        As for :func:`load_mesh`.

    Returns
    -------
    references : tuple of Reference
        Status ``found``, ``missing`` or ``outside`` (``read`` for material
        libraries, which are read to find their images).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "m.mtl").write_text("newmtl a\\nmap_Kd tex.png\\nbump ../bump.png\\n")
    >>> _ = (d / "m.obj").write_text("mtllib m.mtl\\n")
    >>> [(r.kind, r.name, r.status) for r in references(d / "m.obj")]
    [('mtllib', 'm.mtl', 'read'), ('bump', '../bump.png', 'outside'), ('map_Kd', 'tex.png', 'missing')]
    """
    suffix = _suffix(path, _LOADERS, "mesh format")
    asset_root = AssetRoot(path, _checked_root(root))
    try:
        _REFERENCES[suffix](os.fspath(path), asset_root)
    except (OSError, MeshFormatError, ValueError, RecursionError, MemoryError):
        pass  # the loader words the fault; what was found so far stands
    return tuple(asset_root.references)


def load_geometry(path, *, root=None):
    """``(vertices, faces)`` of a mesh file, whether or not it has a UV layout.

    Every triangle the file holds (polygons fan-triangulated, glTF node
    transforms applied, primitives and faces without texture coordinates
    kept); what ``sampeff unwrap`` needs from a mesh that has no UVs yet.

    Parameters
    ----------
    path : str or os.PathLike
    root : str or os.PathLike, optional
        The asset root (glTF buffers must lie in it), as for :func:`load_mesh`.

    Returns
    -------
    vertices : (n_vertices, 3) float64 array
    faces : (n_faces, 3) int64 array

    Raises
    ------
    FileNotFoundError, MeshFormatError, InvalidMeshError
        As :func:`load_mesh`, except that missing texture coordinates are fine.
    """
    suffix = _suffix(path, _GEOMETRY_LOADERS, "mesh format")
    root = _checked_root(root)
    path = os.fspath(path)
    loader = _GEOMETRY_LOADERS[suffix]
    try:
        vertices, faces = loader(path, root=root) if suffix in (".gltf", ".glb") else loader(path)
    except MemoryError:
        raise out_of_memory(path, "loading it") from None
    return np.ascontiguousarray(vertices, dtype=np.float64), np.ascontiguousarray(faces, np.int64)


def save_mesh(mesh: UVMesh, path, *, face_colors=None) -> str:
    """Write a mesh as ``.obj`` (+ ``.mtl``), ``.glb`` or ``.ply``, atomically.

    Parameters
    ----------
    mesh : UVMesh
    path : str or os.PathLike
        The suffix picks the format; the folder must exist.
    face_colors : (n_faces, 3) or (n_faces, 4) float array, optional
        sRGB(A) colour of each face in [0, 1], for ``.ply`` (face ``red``,
        ``green``, ``blue``, ``alpha`` bytes) and ``.glb`` (``COLOR_0`` per
        vertex, corners split where the colours of their faces differ).  A
        coloured PLY is for viewing: its texcoords are written as float32,
        the type MeshLab reads.

    Returns
    -------
    path : str
        The absolute path written.

    Raises
    ------
    MeshFormatError
        Unsupported suffix, or face colours for ``.obj`` (which has none).
    ValueError
        ``face_colors`` of the wrong shape, or not finite.
    OSError
        The folder is missing or not writable (nothing is left behind).

    Notes
    -----
    Loading what was saved gives the same corner positions and UVs: exactly for
    OBJ (shortest round-trip decimals) and PLY (double coordinates; texcoords
    as float32 when they are float32 values, double otherwise); GLB stores
    float32, so it is exact only for values float32 holds (its faces come back
    grouped by texture).  Coloured outputs are exact in positions only.  Each output goes to a temporary file in the target folder
    that is renamed into place; OBJ and its MTL appear together or not at all.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from sampeff.mesh import make_uvmesh
    >>> m = make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], [[0, 0], [1, 0], [0, 1]])
    >>> out = save_mesh(m, pathlib.Path(tempfile.mkdtemp()) / "tri.obj")
    >>> load_mesh(out).uv_faces.tolist()
    [[0, 1, 2]]
    """
    writers = []
    out = _mesh_writers(mesh, path, face_colors, writers)
    write_staged(writers)
    return out


def mesh_writers(mesh: UVMesh, path, *, face_colors=None):
    """What :func:`save_mesh` writes, not written: ``[(path, callback(fh))]`` for
    :func:`write_staged`, so that a command writes its outputs all together or none.

    Examples
    --------
    >>> from sampeff.mesh import make_uvmesh
    >>> m = make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], [[0, 0], [1, 0], [0, 1]])
    >>> [os.path.basename(p) for p, _ in mesh_writers(m, "out/tri.obj")]
    ['tri.mtl', 'tri.obj']
    """
    writers = []
    _mesh_writers(mesh, path, face_colors, writers)
    return writers


def _mesh_writers(mesh, path, face_colors, stage):
    suffix = _suffix(path, _WRITERS, "output format")
    path = os.path.abspath(os.fspath(path))
    if face_colors is None:
        return _WRITERS[suffix](mesh, path, stage=stage)
    if suffix not in _COLOR_WRITERS:
        raise MeshFormatError(
            f"{path}: {suffix} has no face colours; expected one of {', '.join(_COLOR_WRITERS)}"
        )
    colors = check_face_colors(face_colors, mesh.n_faces)
    if suffix == ".ply":
        return save_ply(mesh, path, face_colors=colors, float_uv=True, stage=stage)
    return _WRITERS[suffix](mesh, path, face_colors=colors, stage=stage)


def atlas_image_paths(mesh: UVMesh, path) -> tuple[str | None, ...]:
    """The side files :func:`save_layout` writes for ``mesh`` saved as ``path``, one per texture.

    ``None`` for a GLB (its images are embedded) and for a texture without a
    size.  Otherwise, beside ``path`` and named after its stem: for ``.obj``,
    ``<stem>_atlas.png`` (``<stem>_<texture>.png`` with several atlases); for
    ``.ply``, ``<stem>_atlas.ply.png`` (``<stem>_<texture>.ply.png``).  The
    OBJ and the PLY of one stem thus never share an image, and no name of
    one format can be a name of the other.

    Examples
    --------
    >>> from sampeff.mesh import Texture, make_uvmesh
    >>> m = make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], [[0, 0], [1, 0], [0, 1]],
    ...                 textures=(Texture("atlas", size=(64, 32)),))
    >>> [os.path.basename(p) for p in atlas_image_paths(m, "out/c.obj") + atlas_image_paths(m, "out/c.ply")]
    ['c_atlas.png', 'c_atlas.ply.png']
    >>> atlas_image_paths(m, "out/c.glb")
    (None,)
    """
    suffix = _suffix(path, _WRITERS, "output format")
    stem = os.path.splitext(os.path.abspath(os.fspath(path)))[0]
    tail = {".obj": ".png", ".ply": ".ply.png"}.get(suffix)
    several = len(mesh.textures) > 1
    return tuple(
        None if tail is None or tex.size is None
        else f"{stem}_{tex.name if several else 'atlas'}{tail}"
        for tex in mesh.textures
    )  # fmt: skip


def save_layout(mesh: UVMesh, path, *, atlas_image=True) -> tuple[str, tuple[str, ...]]:
    """Write an unwrapped mesh so that its atlas size travels with the file.

    The mesh formats have no field for a texture's size, and an unwrapped
    atlas is rarely square: a blank W x H image per atlas, referenced by the
    material, carries it (loaders read the size back from the image).  A
    ``.glb`` embeds its images (glTF images with a ``bufferView``, PNG) and is
    self-contained; ``.obj`` and ``.ply`` reference a PNG beside the file,
    named by :func:`atlas_image_paths` so that outputs of the same stem in
    different formats do not overwrite each other's.

    Parameters
    ----------
    mesh : UVMesh
        Typically from :func:`sampeff.unwrap.unwrap`: textures with a size.
    path : str or os.PathLike
        ``.obj`` (+ ``.mtl``), ``.glb`` or ``.ply``.
    atlas_image : bool
        False: write the mesh alone (score it with the atlas size given
        explicitly).

    Returns
    -------
    path : str
        The absolute path of the mesh written.
    images : tuple of str
        The side images written (none for a GLB).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from sampeff.mesh import Texture, make_uvmesh
    >>> m = make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], [[0, 0], [1, 0], [0, 1]],
    ...                 textures=(Texture("atlas", size=(64, 32)),))
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> out, images = save_layout(m, folder / "c.glb")
    >>> images, load_mesh(out).textures[0].size, sorted(p.name for p in folder.iterdir())
    ((), (64, 32), ['c.glb'])
    >>> out, images = save_layout(m, folder / "c.ply")
    >>> [os.path.basename(p) for p in images], load_mesh(out).textures[0].size
    (['c_atlas.ply.png'], (64, 32))
    """
    writers = []
    out = layout_writers(mesh, path, atlas_image=atlas_image, stage=writers)
    write_staged(writers)
    return out


def layout_writers(mesh: UVMesh, path, *, atlas_image=True, stage=None):
    """What :func:`save_layout` writes, not written: ``(path, images)`` as it returns them,
    and the ``(path, callback)`` pairs appended to ``stage`` (a list) for :func:`write_staged`:
    the mesh, its MTL and its atlas images then appear together or not at all."""
    if not isinstance(mesh, UVMesh):
        raise TypeError(f"save_layout: expected a UVMesh, got {type(mesh).__name__}")
    suffix = _suffix(path, _WRITERS, "output format")
    stage = [] if stage is None else stage
    if not atlas_image:
        return _mesh_writers(mesh, path, None, stage), ()
    pngs = [None if tex.size is None else blank_png(*tex.size) for tex in mesh.textures]
    if suffix == ".glb":
        return save_glb(mesh, os.path.abspath(os.fspath(path)), embedded_images=pngs,
                        stage=stage), ()  # fmt: skip
    names = atlas_image_paths(mesh, path)
    written = [(name, png) for name, png in zip(names, pngs, strict=True) if name is not None]
    stage.extend((name, _writer(png)) for name, png in written)
    textures = tuple(
        tex if name is None else dataclasses.replace(tex, image=name)
        for tex, name in zip(mesh.textures, names, strict=True)
    )
    out = _mesh_writers(mesh.replace(textures=textures), path, None, stage)
    return out, tuple(n for n, _ in written)


def _writer(data):
    return lambda fh: fh.write(data)
