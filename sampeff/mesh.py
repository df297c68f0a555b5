"""The validated UV-mapped triangle mesh that every stage of sampeff consumes.

:class:`UVMesh` keeps 3D corners and texture corners indexed separately
(libigl's ``V, F, TC, FTC``), so UV seams stay visible and no corner is ever
moved.  Loaders in :mod:`sampeff.io` build it; so can other tools, from plain
arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .errors import InvalidMeshError, MissingUVError

__all__ = [
    "MAX_COORDINATE",
    "MIN_SCALE",
    "MAX_UV_COORDINATE",
    "Reference",
    "Texture",
    "UVMesh",
    "check_points",
    "check_index_array",
    "index_dtype",
    "make_uvmesh",
    "check_scorable_range",
    "check_coordinate_range",
    "check_texture_size",
    "MAX_TEXTURE_SIZE",
]


#: largest |vertex coordinate| accepted: scores multiply up to four lengths (3D area · Γ²),
#: which stays finite in float64 up to about 1e75
MAX_COORDINATE = 1e60
#: smallest largest-|vertex coordinate| of a mesh that is not all zeros: below it squared
#: texel-space lengths underflow float64
MIN_SCALE = 1e-60
#: largest |texture coordinate| accepted (in texture repeats): tile numbers and wrapped
#: positions stay exact in int64 / float64 far beyond any real layout
MAX_UV_COORDINATE = 1e12
#: largest texture width or height, in texels
MAX_TEXTURE_SIZE = 2**31 - 1


@dataclass(frozen=True)
class Texture:
    """One texture domain: the W×H texel rectangle a group of faces samples.

    Parameters
    ----------
    name : str
        Material name, or the image's name when several materials share it.
    image : str or None
        Path of the image as the file references it (resolved when possible).
    size : (int, int) or None
        ``(width, height)`` in texels where the image could be read.
    materials : tuple of str
        Every material whose faces sample this texture.
    """

    name: str
    image: str | None = None
    size: tuple[int, int] | None = None
    materials: tuple[str, ...] = ()


@dataclass(frozen=True)
class Reference:
    """A file that a mesh file references (a material library, a texture, a buffer).

    Parameters
    ----------
    kind : str
        The statement or field that holds the reference, as the file writes it:
        ``"mtllib"``, ``"map_Kd"`` (any ``map_*``, ``bump``, ``disp``...),
        ``"buffer 0"``, ``"image 2"``, ``"TextureFile"``.
    name : str
        The reference as written (a glTF URI before percent-decoding).
    referrer : str
        The file that holds it (the mesh, or its MTL).
    status : str
        ``"read"`` (sampeff read it), ``"found"`` (a file inside the asset root
        that sampeff does not need, e.g. a bump map), ``"outside"`` (outside the
        asset root: a path that leaves it, an absolute path or a URI with a
        scheme; never opened), ``"missing"`` or ``"unreadable"``.
    path : str or None
        The file read or found (absolute, symlinks resolved); None otherwise.
    candidates : tuple of str
        Every local path the name stands for, in lookup order (absolute; as
        joined and with symlinks resolved), whether inside the root or not: the
        files an output must not replace.  Empty for a URI with a scheme.
    """

    kind: str
    name: str
    referrer: str
    status: str
    path: str | None = None
    candidates: tuple[str, ...] = ()

    @property
    def what(self) -> str:
        """``"material library"``, ``"buffer"`` or ``"texture"``."""
        if self.kind == "mtllib":
            return "material library"
        return "buffer" if self.kind.startswith("buffer") else "texture"


@dataclass(frozen=True, eq=False)
class UVMesh:
    """A triangle mesh with a UV layout, corners indexed separately.

    Parameters
    ----------
    vertices : (n_vertices, 3) float64 array
    faces : (n_faces, 3) int32 array
        int64 only past ``2**31`` vertices (:func:`index_dtype`).
    uv : (n_uv, 2) float64 array
        Texture coordinates, v up (OpenGL / OBJ convention).
    uv_faces : (n_faces, 3) int32 array
        Row ``i`` indexes the UV corners of face ``i`` (int64 past ``2**31`` UVs).
    face_texture : (n_faces,) int32 array
        Index into ``textures`` of the texture each face samples.
    textures : tuple of Texture
        At least one.
    source : str
        File the mesh was read from, or ``"<arrays>"``.
    n_polygons : int
        Polygons of more than three corners that the loader fan-triangulated.
    n_faces_without_uv : int
        Faces of the file that carry no texture coordinates and were left out.
    notes : tuple of str
        What the loader did that a user should know (triangulation, v flip, ...).
    references : tuple of Reference
        Every file the mesh file references, with what became of it (read,
        outside the asset root, missing...); see :func:`sampeff.io.files_read`.

    Raises
    ------
    MissingUVError
        No texture coordinates at all.
    InvalidMeshError
        Wrong shapes or dtypes, indices out of range, NaN or Inf values: every
        mesh is checked on construction (the checks cost a few reductions over
        the arrays), whoever builds it.

    Notes
    -----
    Array-likes are converted once, to C-contiguous float64 / int32 (int32
    ``face_texture``; index arrays are int64 only when their targets pass
    ``2**31`` rows: half the memory of int64 at every real size);
    :func:`make_uvmesh` adds the defaults (one UV per vertex, one texture).
    """

    vertices: np.ndarray
    faces: np.ndarray
    uv: np.ndarray
    uv_faces: np.ndarray
    face_texture: np.ndarray
    textures: tuple[Texture, ...] = (Texture("default"),)
    source: str = "<arrays>"
    n_polygons: int = 0
    n_faces_without_uv: int = 0
    notes: tuple[str, ...] = field(default_factory=tuple)
    references: tuple[Reference, ...] = ()

    def __post_init__(self):
        checked = _checked_fields(
            self.vertices, self.faces, self.uv, self.uv_faces, self.face_texture, self.textures,
            source=self.source, references=self.references,
        )  # fmt: skip
        for name, value in checked.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, "n_polygons", int(self.n_polygons))
        object.__setattr__(self, "n_faces_without_uv", int(self.n_faces_without_uv))
        object.__setattr__(self, "notes", tuple(self.notes))

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    def replace(self, **changes) -> UVMesh:
        """A copy with some fields replaced (and the result validated)."""
        fields = {k: getattr(self, k) for k in self.__dataclass_fields__}
        fields.update(changes)
        return make_uvmesh(**fields)

    def subset(self, face_mask) -> UVMesh:
        """The mesh restricted to some faces (vertices and UVs are kept whole)."""
        face_mask = np.asarray(face_mask)
        return replace(
            self,
            faces=self.faces[face_mask],
            uv_faces=self.uv_faces[face_mask],
            face_texture=self.face_texture[face_mask],
        )


def check_points(name, points, dim, *, source="<arrays>"):
    """Validate a point array: shape ``(n, dim)``, finite values; return float64.

    Raises
    ------
    InvalidMeshError
        Wrong shape, or a NaN / Inf value (the message gives the first bad row).

    Examples
    --------
    >>> check_points("uv", [[0, 0], [1, 0.5]], 2).dtype
    dtype('float64')
    >>> check_points("uv", [[0, float("nan")]], 2)
    Traceback (most recent call last):
    ...
    sampeff.errors.InvalidMeshError: <arrays>: uv[0] = [0.0, nan] is not finite; bad rows: 1
    """
    arr = np.asarray(points)
    if (arr.ndim != 2 or arr.shape[1] != dim or not np.issubdtype(arr.dtype, np.number)
            or np.iscomplexobj(arr)):  # fmt: skip
        raise InvalidMeshError(
            f"{source}: {name}: expected a numeric array of shape (n, {dim}), "
            f"got {arr.dtype} array of shape {arr.shape}"
        )
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    # one reduction, no temporaries: the sum of finite values is finite unless it
    # overflows, and any NaN or Inf makes it NaN or Inf
    if arr.size and np.isfinite(arr.sum()):
        return arr
    finite = np.isfinite(arr).all(axis=1)
    if not finite.all():
        bad = np.flatnonzero(~finite)
        raise InvalidMeshError(
            f"{source}: {name}[{bad[0]}] = {arr[bad[0]].tolist()} is not finite; "
            f"bad rows: {bad.size}"
        )
    return arr


def index_dtype(n_targets):
    """The dtype of an index array into ``n_targets`` rows: int32 when every index fits
    (``n_targets <= 2**31``), int64 past that.

    Examples
    --------
    >>> index_dtype(3), index_dtype(2**31 + 1)
    (<class 'numpy.int32'>, <class 'numpy.int64'>)
    """
    return np.int32 if n_targets <= 2**31 else np.int64


def check_index_array(name, index, n_targets, target_name, *, source="<arrays>"):
    """Validate an ``(n_faces, 3)`` index array against ``n_targets`` rows; return it as
    :func:`index_dtype` (int32 unless ``n_targets`` passes ``2**31``).

    Raises
    ------
    InvalidMeshError
        Wrong shape or dtype, or an index out of ``[0, n_targets)``.

    Examples
    --------
    >>> check_index_array("faces", [[0, 1, 2]], 3, "vertices").dtype
    dtype('int32')
    >>> check_index_array("faces", [[0, 1, 3]], 3, "vertices")
    Traceback (most recent call last):
    ...
    sampeff.errors.InvalidMeshError: <arrays>: faces[0] = [0, 1, 3] is out of range for vertices (3 rows); bad rows: 1
    """
    arr = np.asarray(index)
    if arr.size == 0 and arr.ndim <= 2:
        return np.zeros((0, 3), dtype=index_dtype(n_targets))  # no faces ([] reads as float64)
    if arr.ndim != 2 or arr.shape[1] != 3 or not np.issubdtype(arr.dtype, np.integer):
        raise InvalidMeshError(
            f"{source}: {name}: expected an integer array of shape (n_faces, 3), "
            f"got {arr.dtype} array of shape {arr.shape}"
        )
    if arr.size == 0 or (arr.min() >= 0 and arr.max() < n_targets):
        return np.ascontiguousarray(arr, dtype=index_dtype(n_targets))
    bad_mask = (arr < 0).any(axis=1) | (arr >= n_targets).any(axis=1)
    if bad_mask.any():
        bad = np.flatnonzero(bad_mask)
        raise InvalidMeshError(
            f"{source}: {name}[{bad[0]}] = {arr[bad[0]].tolist()} is out of range "
            f"for {target_name} ({n_targets} rows); bad rows: {bad.size}"
        )
    return np.ascontiguousarray(arr, dtype=index_dtype(n_targets))


def check_face_texture(face_texture, n_faces, n_textures, target_name, *, source="<arrays>"):
    """Validate the texture index of each face: shape ``(n_faces,)``, integers in
    ``[0, n_textures)``; return it as an array (dtype kept).

    Examples
    --------
    >>> check_face_texture([0, 2], 2, 2, "textures")
    Traceback (most recent call last):
    ...
    sampeff.errors.InvalidMeshError: <arrays>: face_texture[1] = 2 is out of range for textures (2 entries); bad rows: 1
    """
    face_texture = np.asarray(face_texture)
    if face_texture.shape != (n_faces,) or not np.issubdtype(face_texture.dtype, np.integer):
        raise InvalidMeshError(
            f"{source}: face_texture: expected an integer array of shape ({n_faces},), "
            f"got {face_texture.dtype} array of shape {face_texture.shape}"
        )
    bad = np.flatnonzero((face_texture < 0) | (face_texture >= n_textures))
    if bad.size:
        raise InvalidMeshError(
            f"{source}: face_texture[{bad[0]}] = {face_texture[bad[0]]} is out of range "
            f"for {target_name} ({n_textures} entries); bad rows: {bad.size}"
        )
    return face_texture


def check_texture_size(size, *, integral_floats=False):
    """A texture size ``(W, H)`` as two ints, or None when it is not one.

    Parameters
    ----------
    size : object
        The candidate: two integers from 1 to :data:`MAX_TEXTURE_SIZE` (bools are not
        integers here).
    integral_floats : bool
        Accept floats with an integral value too (``2048.0``).

    Returns
    -------
    tuple of two int, or None
        None when ``size`` is not a texture size; the caller names it in its error.

    Examples
    --------
    >>> check_texture_size((2048, 1024)), check_texture_size((0, 4))
    ((2048, 1024), None)
    >>> check_texture_size((512.0, 256), integral_floats=True)
    (512, 256)
    """
    numbers = (int, np.integer, float, np.floating) if integral_floats else (int, np.integer)
    try:
        w, h = size
    except (TypeError, ValueError):
        return None
    for x in (w, h):
        if isinstance(x, bool) or not isinstance(x, numbers):
            return None
        if isinstance(x, float | np.floating) and not (math.isfinite(x) and x == int(x)):
            return None
        if not 1 <= x <= MAX_TEXTURE_SIZE:
            return None
    return int(w), int(h)


def make_uvmesh(
    vertices,
    faces,
    uv,
    uv_faces=None,
    face_texture=None,
    textures=None,
    *,
    source="<arrays>",
    n_polygons=0,
    n_faces_without_uv=0,
    notes=(),
    references=(),
) -> UVMesh:
    """Build a validated :class:`UVMesh` from array-likes.

    Parameters
    ----------
    vertices : (n_vertices, 3) float array
    faces : (n_faces, 3) int array
    uv : (n_uv, 2) float array
    uv_faces : (n_faces, 3) int array, optional
        Defaults to ``faces`` (one UV per vertex).
    face_texture : (n_faces,) int array, optional
        Defaults to every face on texture 0.
    textures : sequence of Texture, optional
        Defaults to one texture of unknown size.
    source : str
        Name used in error messages.
    n_polygons, n_faces_without_uv : int
        Loader counts carried into the report.
    notes : sequence of str
        Loader notes carried into the report.
    references : sequence of Reference
        Files the mesh file references (loaders fill it).

    Returns
    -------
    mesh : UVMesh

    Raises
    ------
    MissingUVError
        No texture coordinates at all.
    InvalidMeshError
        Wrong shapes, indices out of range, NaN or Inf values.

    Examples
    --------
    >>> m = make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], [[0, 0], [1, 0], [0, 1]])
    >>> m.n_faces, m.uv_faces.tolist(), m.textures[0].name
    (1, [[0, 1, 2]], 'default')
    """
    if uv_faces is None:
        _check_uv(uv, source)
        vertices = check_points("vertices", vertices, 3, source=source)
        uv = check_points("uv", uv, 2, source=source)
        faces = check_index_array("faces", faces, len(vertices), "vertices", source=source)
        if len(uv) != len(vertices):
            raise InvalidMeshError(
                f"{source}: uv_faces omitted, so uv must have one row per vertex: "
                f"expected {len(vertices)} rows, got {len(uv)}"
            )
        uv_faces = faces
    textures = tuple(textures) if textures else (Texture("default"),)
    if face_texture is None:
        face_texture = np.zeros(len(faces), dtype=np.int32)
    return UVMesh(
        vertices=vertices,
        faces=faces,
        uv=uv,
        uv_faces=uv_faces,
        face_texture=face_texture,
        textures=textures,
        source=str(source),
        n_polygons=n_polygons,
        n_faces_without_uv=n_faces_without_uv,
        notes=notes,
        references=references,
    )


def _check_uv(uv, source):
    if uv is None or np.size(uv) == 0:
        raise MissingUVError(
            f"{source}: no texture coordinates; sampeff needs a UV layout to score "
            "(try `sampeff unwrap`)"
        )


def _checked_fields(vertices, faces, uv, uv_faces, face_texture, textures, *, source,
                    references):  # fmt: skip
    """The arrays and records of a :class:`UVMesh`, checked and converted once.

    The checks cost a few reductions over the arrays (one sum for finite values, a min
    and a max per index array), so every mesh gets them, however it was built.
    """
    source = str(source)
    _check_uv(uv, source)
    shared = uv_faces is faces  # one index array for both (glTF): checked once
    vertices = check_points("vertices", vertices, 3, source=source)
    uv = check_points("uv", uv, 2, source=source)
    faces = check_index_array("faces", faces, len(vertices), "vertices", source=source)
    if shared and len(uv) == len(vertices):
        uv_faces = faces
    else:
        uv_faces = check_index_array("uv_faces", uv_faces, len(uv), "uv", source=source)
    if uv_faces.shape[0] != faces.shape[0]:
        raise InvalidMeshError(
            f"{source}: uv_faces: expected {faces.shape[0]} rows (one per face), "
            f"got {uv_faces.shape[0]}"
        )
    textures = tuple(textures) if textures else (Texture("default"),)
    for t in textures:
        if not isinstance(t, Texture):
            raise InvalidMeshError(f"{source}: textures: expected Texture objects, got {t!r}")
        if t.size is not None and check_texture_size(t.size) is None:
            raise InvalidMeshError(
                f"{source}: texture {t.name!r}: size must be two positive integers, got {t.size}"
            )
    face_texture = check_face_texture(face_texture, len(faces), len(textures), "textures",
                                      source=source)  # fmt: skip
    return {
        "vertices": vertices,
        "faces": faces,
        "uv": uv,
        "uv_faces": uv_faces,
        "face_texture": np.ascontiguousarray(face_texture, dtype=np.int32),
        "textures": textures,
        "source": source,
        "references": _checked_references(references, source),
    }


def _checked_references(references, source):
    references = tuple(references)
    for r in references:
        if not isinstance(r, Reference):
            raise InvalidMeshError(
                f"{source}: references: expected Reference objects, got {r!r}"
            )
    return references


def check_scorable_range(mesh: UVMesh) -> None:
    """Check that a mesh's coordinates are in the range scoring can handle in float64.

    Loaders keep any finite value; scoring needs vertex coordinates within
    :data:`MAX_COORDINATE` (and, unless all zero, some of magnitude
    :data:`MIN_SCALE` or more) and texture coordinates within
    :data:`MAX_UV_COORDINATE`.  Scores are scale-invariant or scale as a power
    of the length, so a mesh outside this range only needs rescaling.

    Raises
    ------
    InvalidMeshError
        The first vertex or texture coordinate out of range, or a mesh too small.

    Examples
    --------
    >>> m = make_uvmesh([[0, 0, 0], [1e300, 0, 0], [0, 1, 0]], [[0, 1, 2]], [[0, 0], [1, 0], [0, 1]])
    >>> check_scorable_range(m)
    Traceback (most recent call last):
    ...
    sampeff.errors.InvalidMeshError: <arrays>: vertices[1] = [1e+300, 0.0, 0.0] is out of range: expected |values| <= 1e+60 (rescale the mesh); bad rows: 1
    """
    check_coordinate_range(mesh.vertices, mesh.uv, source=mesh.source)


def check_coordinate_range(vertices, uv=None, *, source="<arrays>") -> None:
    """:func:`check_scorable_range` on arrays (``uv`` optional: a mesh to unwrap has none)."""
    checks = [("vertices", vertices, MAX_COORDINATE)]
    if uv is not None:
        checks.append(("uv", uv, MAX_UV_COORDINATE))
    scale = 0.0
    for name, arr, limit in checks:
        # the largest magnitude from the extremes: no |arr| copy of a large mesh
        biggest = max(float(arr.max()), -float(arr.min())) if arr.size else 0.0
        if name == "vertices":
            scale = biggest
        if biggest > limit:
            bad = np.flatnonzero((np.abs(arr) > limit).any(axis=1))
            raise InvalidMeshError(
                f"{source}: {name}[{bad[0]}] = {arr[bad[0]].tolist()} is out of range: "
                f"expected |values| <= {limit:g} (rescale the mesh); bad rows: {bad.size}"
            )
    if 0.0 < scale < MIN_SCALE:
        raise InvalidMeshError(
            f"{source}: vertices: expected coordinates of magnitude {MIN_SCALE:g} or more, "
            f"got none above {scale:g} (squared lengths underflow float64; rescale the mesh)"
        )
