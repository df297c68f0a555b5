"""glTF 2.0 (``.gltf`` + ``.bin`` or data URIs, and ``.glb``): a reader and a GLB writer.

Read with ``json`` and numpy, not trimesh: trimesh drops texture coordinates
when the material has no image and flips v in float32 (DESIGN §3, §6).  Here
every accessor is decoded exactly (component types, ``normalized``, byte
offsets and strides, sparse substitution), promoted to float64, and only then
is v flipped to the project's v-up convention (``v' = 1 - v``).
"""

from __future__ import annotations

import base64
import binascii
import json
import math
import os
import struct
import urllib.parse

import numpy as np

from ..errors import InvalidMeshError, MeshFormatError, MissingUVError, OutsideRootError
from ..mesh import UVMesh, make_uvmesh
from ._common import (
    MaterialRef, check_face_count, group_textures, out_of_memory, read_bytes, read_head,
    write_staged,
)
from ._root import AssetRoot

__all__ = ["gltf_references", "load_gltf", "load_gltf_geometry", "save_glb"]

_GLB_MAGIC = b"glTF"
_CHUNK_JSON = 0x4E4F534A
_CHUNK_BIN = 0x004E4942
_COMPONENT = {5120: "i1", 5121: "u1", 5122: "i2", 5123: "u2", 5125: "u4", 5126: "f4"}
_NORMALIZE = {"i1": 127.0, "u1": 255.0, "i2": 32767.0, "u2": 65535.0, "u4": 4294967295.0}
_N_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
_MODES = {0: "POINTS", 1: "LINES", 2: "LINE_LOOP", 3: "LINE_STRIP", 4: "TRIANGLES",
          5: "TRIANGLE_STRIP", 6: "TRIANGLE_FAN"}  # fmt: skip
_DRACO = "KHR_draco_mesh_compression"
#: elements an accessor without a bufferView (all zeros, maybe sparse) may declare: its
#: count is not backed by any data, so it is bounded (2^24: 400 MB as float64 VEC3)
_MAX_ZERO_ELEMENTS = 1 << 24
#: extensions that change how geometry is stored: without them the file cannot be read
_GEOMETRY_EXTENSIONS = {"EXT_meshopt_compression", "KHR_meshopt_compression"}


def load_gltf(path, *, uv_set=0, root=None) -> UVMesh:
    """Load a glTF 2.0 file (``.gltf`` or ``.glb``): every triangle the scene shows.

    Parameters
    ----------
    path : str or os.PathLike
    uv_set : int
        Which ``TEXCOORD_n`` to read.
    root : str or os.PathLike, optional
        The asset root buffers and images must lie in (default: the file's folder).

    Returns
    -------
    mesh : UVMesh
        One block of vertices per primitive instance, positions in world space
        (node transforms composed down the hierarchy), v flipped to v-up.

    Raises
    ------
    FileNotFoundError
        No such file.
    MeshFormatError
        A broken container, JSON, buffer, accessor or index (the message names
        the file, mesh, primitive and accessor); a Draco primitive without DracoPy.
    OutsideRootError
        A buffer outside the asset root (not read).
    MissingUVError
        No triangle primitive has ``TEXCOORD_<uv_set>`` (the message lists the
        sets that exist).
    InvalidMeshError
        Nothing triangular to read, or non-finite values.
    TooLargeError
        The scene instantiates more triangles than ``SAMPEFF_MAX_FACES``, or
        more memory than the process can have: counted over every node
        instance from the accessors' counts, before anything is decoded.

    Notes
    -----
    The scene is the default ``scene``, else scene 0, else every root node; a
    file without nodes contributes each mesh once.  The hierarchy is walked
    with a stack (any depth) and a node reached more than about 4 times per
    node (a cycle, or shared children) is an error.  Skinned meshes keep their
    bind pose (the node transform is ignored, as the spec says).  A mirroring
    node transform (negative determinant) reverses the winding, so UV
    orientation relative to the surface is kept.  Modes 5 and 6 (strip, fan)
    become triangles; points and lines are skipped with a note.  Texture
    domains are the base-colour images: materials sampling one image share it,
    named by the image's ``name`` or URI.  Buffer and image URIs are
    percent-decoded and read only inside the asset root (an image outside gets a
    note and an unknown size).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "tri.glb"
    >>> from sampeff.mesh import make_uvmesh
    >>> _ = save_glb(make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]],
    ...                          [[0, 0], [1, 0], [0, 0.25]]), p)
    >>> m = load_gltf(p)
    >>> m.uv[m.uv_faces[0]].tolist(), m.notes
    ([[0.0, 0.0], [1.0, 0.0], [0.0, 0.25]], ('glTF v flipped to v-up (v = 1 - v)',))
    """
    src = os.fspath(path)
    if not isinstance(uv_set, int) or uv_set < 0:
        raise ValueError(f"uv_set: expected a non-negative integer, got {uv_set!r}")
    return _GltfReader(_read_gltf_bytes(src), src, uv_set, root=AssetRoot(src, root)).mesh()


def _read_gltf_bytes(src: str) -> bytes:
    """A GLB up to the length its header declares (bytes after it are never read), or a
    text glTF whole; garbage in a ``.glb`` fails on its first 12 bytes."""
    head = read_head(src, 12)
    if head[:4] == _GLB_MAGIC or src.lower().endswith(".glb"):
        if len(head) < 12 or head[:4] != _GLB_MAGIC:
            return head  # _parse_glb says what is wrong
        return read_bytes(src, limit=max(12, struct.unpack_from("<I", head, 8)[0]))
    return read_bytes(src, text="glTF JSON")


def load_gltf_geometry(path, *, root=None):
    """``(vertices, faces)`` of every triangle a glTF scene shows, with or without UVs.

    Node transforms are applied as in :func:`load_gltf`; primitives without
    texture coordinates are kept.  For unwrapping a mesh that has no UV
    layout yet.
    """
    src = os.fspath(path)
    reader = _GltfReader(_read_gltf_bytes(src), src, 0, geometry=True, root=AssetRoot(src, root))
    return reader.mesh()


def gltf_references(src, root: AssetRoot):
    """Record in ``root`` every buffer and image URI of a glTF (``data:`` URIs aside), read
    from its JSON alone (a GLB's first chunk), none of them opened."""
    head = read_head(src, 20)
    if head[:4] == _GLB_MAGIC:
        if len(head) < 20:
            return
        length = struct.unpack_from("<I", head, 12)[0]
        doc = _parse_json(read_head(src, 20 + length)[20:], src)
    else:
        doc = _parse_json(read_bytes(src, text="glTF JSON"), src)
    for kind in ("buffers", "images"):
        items = doc.get(kind)
        for i, item in enumerate(items if isinstance(items, list) else ()):
            uri = item.get("uri") if isinstance(item, dict) else None
            if isinstance(uri, str) and not uri.startswith("data:"):
                root.record(root.locate(f"{kind[:-1]} {i}", uri, src, uri=True))


def _parse_glb(data: bytes, src: str):
    """``(json document, BIN chunk or None)`` of a GLB container."""
    if len(data) < 12:
        raise MeshFormatError(f"{src}: truncated GLB header ({len(data)} bytes)")
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    if magic != _GLB_MAGIC:
        raise MeshFormatError(f"{src}: not a GLB file (magic {magic!r}, expected b'glTF')")
    if version != 2:
        raise MeshFormatError(f"{src}: GLB version {version}; sampeff reads glTF 2.0")
    if length > len(data):
        raise MeshFormatError(
            f"{src}: truncated GLB: header says {length} bytes, file has {len(data)}"
        )
    pos, doc, binary = 12, None, None
    view = memoryview(data)  # chunks are views, not copies (the BIN chunk is most of the file)
    while pos + 8 <= length:
        size, kind = struct.unpack_from("<II", data, pos)
        body = view[pos + 8 : pos + 8 + size]
        if len(body) < size or pos + 8 + size > length:
            raise MeshFormatError(
                f"{src}: truncated GLB chunk at byte {pos} ({size} bytes declared)"
            )
        if doc is None:
            if kind != _CHUNK_JSON:
                raise MeshFormatError(f"{src}: the first GLB chunk is not JSON (type {kind:#x})")
            doc = _parse_json(bytes(body), src)
        elif kind == _CHUNK_BIN and binary is None:
            binary = body
        pos += 8 + size
    if doc is None:
        raise MeshFormatError(f"{src}: GLB without a JSON chunk")
    return doc, binary


def _parse_json(text: bytes, src: str):
    try:
        doc = json.loads(text.decode("utf-8-sig"))
    except (UnicodeDecodeError, ValueError, RecursionError) as err:  # JSONDecodeError, too big
        raise MeshFormatError(f"{src}: invalid glTF JSON ({err})") from None
    if not isinstance(doc, dict):
        raise MeshFormatError(f"{src}: invalid glTF JSON (expected an object)")
    return doc


def _data_uri(uri: str):
    """The bytes of a ``data:`` URI, or None if ``uri`` is not one."""
    if not uri.startswith("data:"):
        return None
    head, _, payload = uri.partition(",")
    if head.endswith(";base64"):
        return base64.b64decode(payload, validate=False)
    return urllib.parse.unquote_to_bytes(payload)


def _numbers(value, n, what) -> np.ndarray:
    """``n`` finite numbers from JSON, or a ValueError saying what was wrong."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (n,) or not np.isfinite(arr).all():
        raise ValueError(f"{what}: expected {n} finite numbers, got {value!r}")
    return arr


def _node_matrix(node, notes) -> np.ndarray | None:
    """The node's local 4×4 transform (``matrix``, or T·R·S), None for a node without
    one (the identity); ValueError if malformed.

    The rotation quaternion is always normalized (a quaternion off unit length is a
    rotation and a scale of its squared length; exporters write them off by ~1e-7),
    with a note when it is off by more than 1e-6.
    """
    if "matrix" in node:
        return _numbers(node["matrix"], 16, "matrix").reshape(4, 4).T
    if "rotation" not in node and "scale" not in node and "translation" not in node:
        return None  # (the defaults give the identity bit for bit: nothing to compose)
    m = np.eye(4)
    if "rotation" in node:
        q = _numbers(node["rotation"], 4, "rotation")
        norm = math.hypot(*q)
        if not norm:
            raise ValueError("rotation: the quaternion is zero")
        if abs(norm - 1.0) > 1e-6:
            notes.append(f"rotation quaternion of length {norm:.6g} normalized")
        x, y, z, w = q / norm
        m[:3, :3] = [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    if "scale" in node:
        m[:3, :3] *= _numbers(node["scale"], 3, "scale")
    if "translation" in node:
        m[:3, 3] = _numbers(node["translation"], 3, "translation")
    return m


_EYE = np.eye(4)
_EYE.flags.writeable = False


def _mirrors(matrix) -> bool:
    """True where the linear part of ``matrix`` has a negative determinant (it reverses
    the winding); written out, as ``np.linalg.det`` costs more than the node itself."""
    (a, b, c), (d, e, f), (g, h, i) = matrix[:3, :3].tolist()
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) < 0


def _lookup(table, key):
    """``table[key]``, None for a missing or unhashable (malformed JSON) key."""
    return table.get(key) if isinstance(key, int | str) else None


def _concatenate(arrays):
    return arrays[0] if len(arrays) == 1 else np.concatenate(arrays)


def _transform(points: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """``points`` under an affine 4×4 ``matrix``; untouched (bit for bit) by the identity.

    Written out per column rather than with ``@``: a (n, 3) × (3, 3) product
    through BLAS costs more in thread start-up than in arithmetic.
    """
    if matrix is None or np.array_equal(matrix, _EYE):
        return points
    m = matrix[:3]
    return points[:, :1] * m[:, 0] + points[:, 1:2] * m[:, 1] + points[:, 2:3] * m[:, 2] + m[:, 3]


def _triangles(index: np.ndarray, mode: int) -> np.ndarray:
    """Triangle list of a TRIANGLES, TRIANGLE_STRIP or TRIANGLE_FAN index sequence."""
    if mode == 4:
        return index.reshape(-1, 3)
    n = max(index.size - 2, 0)
    i = np.arange(n)
    if mode == 5:  # spec: {v_i, v_(i+1+i%2), v_(i+2-i%2)}
        return np.stack([index[i], index[i + 1 + i % 2], index[i + 2 - i % 2]], axis=1)
    return np.stack([index[i + 1], index[i + 2], np.full(n, index[0] if n else 0)], axis=1)


def _listing(items, most=5) -> str:
    """``a, b, c`` -- the first ``most`` items and how many more (notes stay one short line)."""
    if len(items) <= most:
        return ", ".join(items)
    return f"{', '.join(items[:most])} and {len(items) - most} more"


_KINDS = {"int": int, "list": list, "dict": dict, "str": str, "bool": bool}


class _GltfReader:
    def __init__(self, data: bytes, src: str, uv_set: int, *, geometry=False, root=None):
        self.src, self.uv_set = src, uv_set
        self.geometry = geometry  # vertices and triangles only: UVs not needed
        self.root = AssetRoot(src) if root is None else root
        if data[:4] == _GLB_MAGIC or src.lower().endswith(".glb"):
            self.doc, self.glb_bin = _parse_glb(data, src)
        else:
            self.doc, self.glb_bin = _parse_json(data, src), None
        self._buffers: dict[int, bytes] = {}
        self.notes: list[str] = []

    # ----------------------------------------------------------------- json access

    def _field(self, obj, key, kind, where, default=None):
        """``obj[key]`` checked against its JSON type (integers are >= 0), or ``default``."""
        value = obj.get(key, default)
        if value is default:
            return value
        wrong = not isinstance(value, _KINDS[kind]) or (kind == "int" and isinstance(value, bool))
        if wrong or (kind == "int" and value < 0):
            expected = {"int": "a non-negative integer", "list": "an array", "dict": "an object",
                        "str": "a string", "bool": "true or false"}[kind]  # fmt: skip
            raise MeshFormatError(f"{self.src}: {where}: {key} must be {expected}, got {value!r}")
        return value

    def _get(self, kind, i, where):
        items = self._field(self.doc, kind, "list", "document", [])
        if not isinstance(i, int) or isinstance(i, bool) or not 0 <= i < len(items):
            raise MeshFormatError(
                f"{self.src}: {where}: {kind} index {i!r} out of range ({len(items)} {kind})"
            )
        if not isinstance(items[i], dict):
            raise MeshFormatError(f"{self.src}: {where}: {kind}[{i}] is not a JSON object")
        return items[i]

    def _buffer(self, i, where) -> bytes:
        buf = self._get("buffers", i, where)
        if i in self._buffers:
            return self._buffers[i]
        label = f"buffer {i}"
        uri = self._field(buf, "uri", "str", label)
        if uri is None:
            if self.glb_bin is None or i != 0:
                raise MeshFormatError(
                    f"{self.src}: {where}: {label} has no uri and no GLB BIN chunk"
                )
            data = self.glb_bin
        else:
            try:
                data = _data_uri(uri)
            except (binascii.Error, ValueError) as err:
                raise MeshFormatError(f"{self.src}: {label}: bad data URI ({err})") from None
            if data is None:
                ref = self.root.locate(label, uri, self.src, uri=True)
                if ref.status == "outside":
                    self.root.record(ref)
                    why, hint = self.root.why_outside(ref)
                    raise OutsideRootError(f"{self.src}: {label}: {why}" + (f"; {hint}" * bool(hint)))
                if ref.status == "missing":
                    self.root.record(ref)
                    file = ref.candidates[0] if ref.candidates else uri
                    raise MeshFormatError(f"{self.src}: {label}: file {uri!r} not found ({file})")
                # only the declared bytes: a huge or sparse .bin costs nothing more
                limit = self._field(buf, "byteLength", "int", label)
                data = read_bytes(ref.path, limit=limit)
                self.root.record(ref, "read")
        need = self._field(buf, "byteLength", "int", label, len(data))
        if len(data) < need:
            raise MeshFormatError(
                f"{self.src}: {label}: expected {need} bytes (byteLength), got {len(data)}"
            )
        self._buffers[i] = data
        return data

    def _view(self, i, where):
        """``(buffer bytes, offset, length, stride)`` of a bufferView, range-checked."""
        view = self._get("bufferViews", i, where)
        label = f"{where}: bufferView {i}"
        data = self._buffer(view.get("buffer"), label)
        offset = self._field(view, "byteOffset", "int", label, 0)
        length = self._field(view, "byteLength", "int", label, 0)
        if offset + length > len(data):
            raise MeshFormatError(
                f"{self.src}: {where}: bufferView {i} spans bytes [{offset}, {offset + length}) "
                f"of buffer {view.get('buffer')}, which has {len(data)}"
            )
        return data, offset, length, self._field(view, "byteStride", "int", label)

    def _strided(self, view_index, offset, count, code, n_comp, where, *, copy=True):
        """``count`` rows of ``n_comp`` components from a bufferView, range-checked
        (a read-only view of the buffer with ``copy=False``)."""
        data, view_offset, view_length, stride = self._view(view_index, where)
        dtype = np.dtype(code).newbyteorder("<")
        row = dtype.itemsize * n_comp
        stride = stride or row
        end = offset + stride * (count - 1) + row if count else offset
        if end > view_length or stride < row:
            raise MeshFormatError(
                f"{self.src}: {where}: needs bytes [{offset}, {end}) of bufferView "
                f"{view_index}, which has {view_length} (stride {stride}, element {row} bytes)"
            )
        arr = np.ndarray(
            (count, n_comp), dtype=dtype, buffer=data, offset=view_offset + offset,
            strides=(stride, dtype.itemsize),
        )  # fmt: skip
        return np.array(arr) if copy else arr

    def _accessor(self, i, where, *, integer=False) -> np.ndarray:
        """Accessor ``i`` as ``(count, n)`` float64 (normalized applied) or int64 array."""
        acc = self._get("accessors", i, where)
        where = f"{where}: accessor {i}"
        code = _lookup(_COMPONENT, acc.get("componentType"))
        n_comp = _lookup(_N_COMPONENTS, acc.get("type"))
        if code is None or n_comp is None:
            raise MeshFormatError(
                f"{self.src}: {where}: unsupported componentType {acc.get('componentType')!r} "
                f"or type {acc.get('type')!r}"
            )
        count = self._field(acc, "count", "int", where, 0)
        offset = self._field(acc, "byteOffset", "int", where, 0)
        sparse = self._field(acc, "sparse", "dict", where)
        if "bufferView" in acc:  # a view when nothing writes to it: astype below copies once
            arr = self._strided(acc["bufferView"], offset, count, code, n_comp, where,
                                copy=bool(sparse))  # fmt: skip
        elif count > _MAX_ZERO_ELEMENTS:  # no data backs the count: bound it
            raise MeshFormatError(
                f"{self.src}: {where}: expected at most {_MAX_ZERO_ELEMENTS} elements in an "
                f"accessor without a bufferView (zeros), got count {count}"
            )
        else:
            arr = np.zeros((count, n_comp), dtype=code)
        if sparse:
            self._apply_sparse(arr, sparse, code, n_comp, where)
        if integer:
            if code == "f4" or n_comp != 1:
                raise MeshFormatError(
                    f"{self.src}: {where}: indices must be SCALAR integers, "
                    f"got {acc.get('type')} of componentType {acc.get('componentType')}"
                )
            # int32, the meshes' index dtype, unless a uint32 index passes it (out of range
            # of any primitive, reported by the caller)
            wide = code == "u4" and arr.size and int(arr.max()) >= 2**31
            return arr.astype(np.int64 if wide else np.int32)
        with np.errstate(invalid="ignore"):  # a signalling NaN: reported as not finite later
            out = arr.astype(np.float64)
        if self._field(acc, "normalized", "bool", where, False) and code != "f4":
            out /= _NORMALIZE[code]
            if code.startswith("i"):
                np.maximum(out, -1.0, out=out)
        return out

    def _apply_sparse(self, arr, sparse, code, n_comp, where):
        where = f"{where} sparse"
        n = self._field(sparse, "count", "int", where, 0)
        ind = self._field(sparse, "indices", "dict", where, {})
        val = self._field(sparse, "values", "dict", where, {})
        ind_code = _lookup(_COMPONENT, ind.get("componentType"))
        if ind_code not in ("u1", "u2", "u4"):
            raise MeshFormatError(f"{self.src}: {where}: indices must be unsigned integers")
        offset = self._field(ind, "byteOffset", "int", where, 0)
        idx = self._strided(ind.get("bufferView"), offset, n, ind_code, 1, f"{where} indices")
        idx = idx[:, 0].astype(np.int64)
        if idx.size and (idx.max() >= len(arr)):
            raise MeshFormatError(
                f"{self.src}: {where}: index {idx.max()} out of range ({len(arr)} elements)"
            )
        offset = self._field(val, "byteOffset", "int", where, 0)
        arr[idx] = self._strided(val.get("bufferView"), offset, n, code, n_comp, f"{where} values")

    # ----------------------------------------------------------------- scene

    def _instances(self):
        """``(mesh index, 4×4 world matrix or None for the identity, skinned)`` for every
        mesh the scene shows."""
        doc = self.doc
        nodes = self._field(doc, "nodes", "list", "document", [])
        scenes = self._field(doc, "scenes", "list", "document", [])
        if scenes:
            scene = self._get("scenes", doc.get("scene", 0), "scene")
            roots = self._field(scene, "nodes", "list", "scene", [])
        elif nodes:
            children = set()
            for i in range(len(nodes)):
                kids = self._field(self._get("nodes", i, "nodes"), "children", "list",
                                   f"node {i}", [])  # fmt: skip
                bad = [c for c in kids if not isinstance(c, int) or isinstance(c, bool)]
                if bad:
                    raise MeshFormatError(
                        f"{self.src}: node {i}: children must be node indices, got {bad[0]!r}"
                    )
                children.update(kids)
            roots = [i for i in range(len(nodes)) if i not in children]
        else:
            meshes = self._field(doc, "meshes", "list", "document", [])
            if meshes:
                self.notes.append("no nodes: every mesh read once, untransformed")
            return [(m, None, False) for m in range(len(meshes))]
        # depth first, with a stack (no recursion: a chain of 10^5 nodes is fine); a world
        # transform of None is the identity, which costs nothing to compose or apply
        out, stack, visits = [], [(r, None) for r in reversed(roots)], 0
        node_notes: list[str] = []
        while stack:
            i, parent = stack.pop()
            visits += 1
            if visits > len(nodes) * 4 + 16:  # (nodes form trees: each is visited once)
                raise MeshFormatError(
                    f"{self.src}: the node hierarchy has a cycle, or nodes with several "
                    f"parents (more than {visits - 1} visits to {len(nodes)} nodes)"
                )
            node = self._get("nodes", i, "scene")
            try:
                local = _node_matrix(node, node_notes)
            except ValueError as err:
                raise MeshFormatError(f"{self.src}: node {i}: {err}") from None
            world = parent
            if local is not None:
                with np.errstate(over="ignore", invalid="ignore"):
                    world = local if parent is None else parent @ local
                if not np.isfinite(world).all():
                    raise MeshFormatError(f"{self.src}: node {i}: transform overflows")
            if "mesh" in node:
                out.append((node["mesh"], world, "skin" in node))
            children = self._field(node, "children", "list", f"node {i}", [])
            stack.extend((c, world) for c in reversed(children))
        if node_notes:  # one line, however many nodes
            more = len(node_notes) - 1
            tail = f" (and in {more} more node{'s' if more > 1 else ''})" if more else ""
            self.notes.append(node_notes[0] + tail)
        return out

    # ----------------------------------------------------------------- primitives

    def mesh(self) -> UVMesh:
        required = self._field(self.doc, "extensionsRequired", "list", "document", [])
        unsupported = _GEOMETRY_EXTENSIONS & {e for e in required if isinstance(e, str)}
        if unsupported:
            raise MeshFormatError(
                f"{self.src}: requires {', '.join(sorted(unsupported))}, which sampeff cannot decode"
            )
        key = f"TEXCOORD_{self.uv_set}"
        instances = self._instances()
        n_instanced, n_vertices = self._instanced_size(instances)
        check_face_count(self.src, n_instanced, "instantiates", n_vertices)  # before allocating
        try:
            return self._assemble(instances, key)
        except MemoryError:
            raise out_of_memory(self.src, "loading it", n_instanced) from None

    def _instanced_size(self, instances) -> tuple[int, int]:
        """``(triangles, vertices)`` the scene instantiates, from the accessors' declared
        counts (nothing decoded): over every instance of every triangle primitive.
        Malformed entries count 0 here; reading them gives the clear error."""
        per_mesh: dict[int, tuple[int, int]] = {}
        triangles = vertices = 0
        for mesh_index, _, _ in instances:
            if not isinstance(mesh_index, int) or isinstance(mesh_index, bool):
                continue
            if mesh_index not in per_mesh:
                per_mesh[mesh_index] = self._mesh_size(mesh_index)
            triangles += per_mesh[mesh_index][0]
            vertices += per_mesh[mesh_index][1]
        return triangles, vertices

    def _mesh_size(self, mesh_index) -> tuple[int, int]:
        meshes, accessors = self.doc.get("meshes"), self.doc.get("accessors")
        ok = isinstance(meshes, list) and 0 <= mesh_index < len(meshes)
        mesh = meshes[mesh_index] if ok else None
        prims = mesh.get("primitives") if isinstance(mesh, dict) else None
        if not isinstance(prims, list) or not isinstance(accessors, list):
            return 0, 0

        views = self.doc.get("bufferViews")

        def count(ref):
            """An accessor's count, at most what its data can hold (a count its bufferView
            cannot back fails later, with the accessor's own error)."""
            if not isinstance(ref, int) or isinstance(ref, bool) or not 0 <= ref < len(accessors):
                return 0
            acc = accessors[ref]
            n = acc.get("count") if isinstance(acc, dict) else None
            if not isinstance(n, int) or isinstance(n, bool) or n <= 0:
                return 0
            code = _lookup(_COMPONENT, acc.get("componentType"))
            width = _lookup(_N_COMPONENTS, acc.get("type"))
            view = acc.get("bufferView")
            if "bufferView" not in acc:
                return min(n, _MAX_ZERO_ELEMENTS)
            if code is None or width is None or not isinstance(view, int) or not (
                isinstance(views, list) and 0 <= view < len(views) and isinstance(views[view], dict)
            ):  # fmt: skip
                return 0
            length = views[view].get("byteLength")
            if not isinstance(length, int):
                return 0
            stride = views[view].get("byteStride")
            row = np.dtype(code).itemsize * width
            step = stride if isinstance(stride, int) and stride >= row else row
            return min(n, length // step + 1)

        triangles = vertices = 0
        for prim in prims:
            if not isinstance(prim, dict) or prim.get("mode", 4) not in (4, 5, 6):
                continue
            attrs = prim.get("attributes")
            n_pos = count(attrs.get("POSITION")) if isinstance(attrs, dict) else 0
            n_index = count(prim["indices"]) if "indices" in prim else n_pos
            triangles += n_index // 3 if prim.get("mode", 4) == 4 else max(n_index - 2, 0)
            vertices += n_pos
        return triangles, vertices

    def _mesh_primitives(self, mesh, mesh_index, key, sets, skipped):
        """``(where, positions, triangles, uv or None, primitive)`` of each triangle primitive
        of a mesh, decoded; its texture coordinate sets go to ``sets``, its other primitives to
        ``skipped``."""
        name = mesh.get("name")
        label = f"mesh {mesh_index}" + (f" ({name!r})" if name else "")
        out = []
        for p, prim in enumerate(self._field(mesh, "primitives", "list", label, [])):
            where = f"{label} primitive {p}"
            if not isinstance(prim, dict):
                raise MeshFormatError(f"{self.src}: {where} is not a JSON object")
            mode = prim.get("mode", 4)
            if not isinstance(mode, int) or mode not in _MODES:
                raise MeshFormatError(f"{self.src}: {where}: unknown mode {mode!r}")
            if mode < 4:
                skipped[f"mesh {mesh_index} primitive {p} (mode {_MODES[mode]})"] = None
                continue
            pos, tri, tex, attrs = self._primitive(prim, mode, key, where)
            sets.update(a for a in attrs if a.startswith("TEXCOORD_"))
            out.append((where, pos, tri, tex, prim))
        return out

    def _assemble(self, instances, key):
        """The mesh (or the geometry) of every instance, in scene order (a mesh instanced
        several times is decoded once)."""
        vertices, uv, faces, face_material, n_tris = [], [], [], [], []
        n_v = n_without = n_tri = 0
        sets, skinned = set(), set()
        skipped: dict[str, None] = {}  # once per primitive, however often it is instanced
        materials: dict[object, int] = {}
        prepared: dict[int, list] = {}  # a mesh's primitives, checked once for all instances
        for mesh_index, world, is_skinned in instances:
            mesh = None
            if not (isinstance(mesh_index, int) and mesh_index in prepared):
                mesh = self._get("meshes", mesh_index, "node")  # (an index, or a clear error)
            if is_skinned:
                skinned.add(mesh_index)
                world = None
            if mesh is not None:
                prepared[mesh_index] = self._mesh_primitives(mesh, mesh_index, key, sets, skipped)
            for where, pos, tri, tex, prim in prepared[mesh_index]:
                n_tri += len(tri)
                if tex is None:
                    n_without += len(tri)
                    if not self.geometry:
                        continue
                if world is not None:
                    with np.errstate(over="ignore", invalid="ignore"):
                        pos = _transform(pos, world)
                    if not np.isfinite(pos).all():
                        raise InvalidMeshError(
                            f"{self.src}: {where}: positions overflow under the node transform"
                        )
                    if _mirrors(world):
                        tri = tri[:, [0, 2, 1]]
                vertices.append(pos)
                uv.append(tex)
                if n_v + len(pos) > 2**31:  # indices past int32 (instanced past 2**31 vertices)
                    tri = tri.astype(np.int64)
                faces.append(tri + n_v if n_v else tri)
                n_v += len(pos)
                material = self._field(prim, "material", "int", where)
                face_material.append(materials.setdefault(material, len(materials)))
                n_tris.append(len(tri))
        notes = self.notes
        if skipped:
            notes.append(f"{_listing(list(skipped))} skipped: not triangles")
        if not n_tri:
            raise InvalidMeshError(
                f"{self.src}: no triangles (no triangle primitive in the scene)"
            )
        if self.geometry:
            return _concatenate(vertices), _concatenate(faces)
        if not faces:
            have = ", ".join(sorted(sets)) if sets else "none"
            raise MissingUVError(
                f"{self.src}: no primitive has {key} (texture coordinate sets present: {have}); "
                "sampeff needs a UV layout to score (try `sampeff unwrap`)"
            )
        if skinned:
            notes.append(
                f"skinned mesh {_listing([str(m) for m in sorted(skinned)])}: bind pose, node "
                "transform ignored"
            )
        if n_without:
            notes.append(f"{n_without} of {n_tri} triangles have no {key}: left out")
        notes.append("glTF v flipped to v-up (v = 1 - v)")
        refs = [None if m is None else self._material_ref(m) for m in materials]
        textures, index, tex_notes = group_textures(refs, name_by_image=True)
        notes.extend(tex_notes)
        faces = _concatenate(faces)
        return make_uvmesh(
            _concatenate(vertices), faces, _concatenate(uv), faces,
            np.repeat(index[face_material], n_tris), textures,
            source=self.src, n_faces_without_uv=n_without, notes=notes,
            references=self.root.references,
        )  # fmt: skip

    def _primitive(self, prim, mode, key, where):
        """``(positions, triangles, uv or None, attributes)`` of one primitive, in its own
        index space."""
        attrs = self._field(prim, "attributes", "dict", where, {})
        if "POSITION" not in attrs:
            raise MeshFormatError(f"{self.src}: {where}: no POSITION attribute")
        extensions = self._field(prim, "extensions", "dict", where, {})
        draco = self._field(extensions, _DRACO, "dict", where)
        if draco is not None:
            pos, index, tex = self._draco(attrs, draco, key, where)
        else:
            pos = self._accessor(attrs["POSITION"], f"{where}: POSITION")
            if "indices" in prim:
                index = self._accessor(prim["indices"], f"{where}: indices", integer=True)[:, 0]
            else:
                index = np.arange(len(pos), dtype=np.int32 if len(pos) <= 2**31 else np.int64)
            tex = self._accessor(attrs[key], f"{where}: {key}") if key in attrs else None
        if pos.shape[1] != 3:
            raise MeshFormatError(f"{self.src}: {where}: POSITION must be VEC3")
        if mode == 4 and index.size % 3:
            raise MeshFormatError(
                f"{self.src}: {where}: {index.size} indices, not a multiple of 3 (mode TRIANGLES)"
            )
        for values, what in ((pos, "POSITION"), (tex, key)):
            if values is not None and not np.isfinite(values).all():
                row = int(np.flatnonzero(~np.isfinite(values).all(axis=1))[0])
                raise InvalidMeshError(
                    f"{self.src}: {where}: {what}[{row}] = {values[row].tolist()} is not finite"
                )
        if index.size and (index.min() < 0 or index.max() >= len(pos)):
            bad = int(np.flatnonzero((index < 0) | (index >= len(pos)))[0])
            raise MeshFormatError(
                f"{self.src}: {where}: indices[{bad}] = {index[bad]} out of range "
                f"({len(pos)} vertices)"
            )
        if tex is not None:
            if tex.shape != (len(pos), 2):
                raise MeshFormatError(
                    f"{self.src}: {where}: {key} has shape {tex.shape}, expected ({len(pos)}, 2)"
                )
            tex[:, 1] = 1.0 - tex[:, 1]  # float64 first, then the flip (DESIGN §3)
        return pos, _triangles(index, mode), tex, attrs

    def _draco(self, attrs, ext, key, where):
        try:
            import DracoPy
        except ImportError:
            raise MeshFormatError(
                f"{self.src}: {where}: uses {_DRACO}; install the DracoPy package to read it"
            ) from None
        data, offset, length, _ = self._view(ext.get("bufferView"), f"{where}: {_DRACO}")
        try:
            decoded = DracoPy.decode(bytes(data[offset : offset + length]))
        except (DracoPy.FileTypeException, ValueError, RuntimeError, OSError) as err:
            raise MeshFormatError(f"{self.src}: {where}: Draco decoding failed ({err})") from None
        ids = self._field(ext, "attributes", "dict", f"{where}: {_DRACO}", {})

        def attribute(name):
            uid = self._field(ids, name, "int", f"{where}: {_DRACO} attributes")
            att = None if uid is None else decoded.get_attribute_by_unique_id(uid)
            if att is None:
                return None
            values = np.asarray(att["data"])
            values = values.reshape(len(values), -1)
            acc = self._get("accessors", attrs[name], where)
            with np.errstate(invalid="ignore"):
                out = values.astype(np.float64)
            code = values.dtype.str[1:]
            if acc.get("normalized") is True and code in _NORMALIZE:
                out /= _NORMALIZE[code]
            return out

        pos = attribute("POSITION")
        if pos is None:
            raise MeshFormatError(f"{self.src}: {where}: {_DRACO} has no POSITION attribute")
        tex = attribute(key) if key in attrs else None
        index = np.asarray(decoded.faces).reshape(-1)
        index = index.astype(np.int32 if index.size and index.max() < 2**31 else np.int64)
        return pos, index, tex

    # ----------------------------------------------------------------- textures

    def _material_ref(self, m) -> MaterialRef:
        mat = self._get("materials", m, "primitive")
        where = f"material {m}"
        name = mat.get("name") if isinstance(mat.get("name"), str) and mat["name"] else where
        pbr = self._field(mat, "pbrMetallicRoughness", "dict", where, {})
        info = self._field(pbr, "baseColorTexture", "dict", where)
        if info is None:
            ext = self._field(mat, "extensions", "dict", where, {})
            gloss = self._field(ext, "KHR_materials_pbrSpecularGlossiness", "dict", where, {})
            info = self._field(gloss, "diffuseTexture", "dict", where)
        if info is None:
            return MaterialRef(name)
        coord = self._field(info, "texCoord", "int", where, 0)
        if coord != self.uv_set:
            self.notes.append(
                f"material {name!r} samples TEXCOORD_{coord}, but TEXCOORD_{self.uv_set} was read"
            )
        if "KHR_texture_transform" in self._field(info, "extensions", "dict", where, {}):
            self.notes.append(f"material {name!r}: KHR_texture_transform not applied")
        tex = self._get("textures", info.get("index"), where)
        j = self._field(tex, "source", "int", where)
        for ext in self._field(tex, "extensions", "dict", where, {}).values():
            if j is None and isinstance(ext, dict):
                j = self._field(ext, "source", "int", where)
        if j is None:
            return MaterialRef(name)
        image = self._get("images", j, where)
        uri = self._field(image, "uri", "str", f"image {j}")
        label = image.get("name") if isinstance(image.get("name"), str) and image["name"] else None
        path = source = None
        key = ("image", j)
        if uri is not None and not uri.startswith("data:"):
            label = label or os.path.basename(urllib.parse.unquote(uri)) or f"image {j}"
            ref = self.root.locate(f"image {j}", uri, self.src, uri=True)
            if ref.status == "found":
                path = source = ref.path
                key = ref.path  # two image entries, one file: one texture
                self.root.record(ref, "read")
            elif ref.status == "outside":
                self.root.record(ref)
                why, hint = self.root.why_outside(ref)
                self.notes.append(f"texture image {why}: not read, texture size unknown"
                                  + (f" ({hint})" * bool(hint)))  # fmt: skip
                key = ("outside", uri)
            else:
                self.root.record(ref)
                path = source = ref.candidates[0] if ref.candidates else None
                key = ("missing", uri)
        elif uri is not None:
            try:
                source = _data_uri(uri)
            except (binascii.Error, ValueError):
                source = b""  # unreadable: the texture keeps an unknown size, with a note
        else:
            data, offset, length, _ = self._view(image.get("bufferView"), f"image {j}")
            source = data[offset : offset + length]
        return MaterialRef(name, key, label or f"image {j}", path, source)


# --------------------------------------------------------------------------- writer


def _srgb_to_linear(rgba):
    """RGBA bytes (sRGB) as float32 linear RGB and alpha, as glTF's COLOR_0 wants."""
    c = rgba.astype(np.float64) / 255.0
    rgb = c[:, :3]
    c[:, :3] = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    return c.astype(np.float32)


def _pad4(b: bytes, fill: bytes) -> bytes:
    return b + fill * (-len(b) % 4)


_IMAGE_TYPES = ((b"\x89PNG\r\n\x1a\n", "image/png"), (b"\xff\xd8\xff", "image/jpeg"))


def _mime_type(data: bytes, where: str) -> str:
    for magic, mime in _IMAGE_TYPES:
        if bytes(data[: len(magic)]) == magic:
            return mime
    raise ValueError(f"{where}: embedded images must be PNG or JPEG bytes")


def save_glb(mesh: UVMesh, path, *, face_colors=None, embedded_images=None, stage=None) -> str:
    """Write ``mesh`` as a binary glTF, atomically.

    Corners are welded on their (vertex, uv) pair into glTF vertices; one
    primitive per texture (faces ordered by texture, stably), v flipped back
    to v-down.  Positions and UVs are stored as float32, as glTF requires: values
    that float32 cannot hold exactly are rounded.  Texture images are
    referenced by URI relative to the GLB's folder, unless
    ``embedded_images`` (one PNG or JPEG ``bytes`` or None per texture of
    ``mesh.textures``) gives a texture's image: it is then stored in the GLB's
    binary chunk (an image with a ``bufferView`` and a ``mimeType``) and the
    file is self-contained.  ``face_colors`` (``(n_faces, 4)`` sRGB bytes from
    :func:`check_face_colors`) become a linear float ``COLOR_0``, corners
    welded on (vertex, uv, colour).
    """
    path = os.path.abspath(os.fspath(path))
    folder = os.path.dirname(path)
    embedded = list(embedded_images) if embedded_images is not None else []
    if embedded and len(embedded) != len(mesh.textures):
        raise ValueError(
            f"embedded_images: expected one entry per texture ({len(mesh.textures)}), "
            f"got {len(embedded)}"
        )
    embedded += [None] * (len(mesh.textures) - len(embedded))
    chunks, views, accessors, prims = [], [], [], []
    materials, images, textures = [], [], []
    offset = 0

    def add_view(data, **view):
        nonlocal offset
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(data), **view})
        raw = _pad4(data, b"\0")
        chunks.append(raw)
        offset += len(raw)
        return len(views) - 1

    def add(arr, target, acc):
        view = add_view(np.ascontiguousarray(arr).tobytes(), target=target)
        accessors.append({"bufferView": view, "count": len(arr), **acc})
        return len(accessors) - 1

    n_uv = len(mesh.uv)
    for t, tex in enumerate(mesh.textures):
        sel = mesh.face_texture == t
        if not sel.any():
            continue
        key = mesh.faces[sel].astype(np.int64) * n_uv + mesh.uv_faces[sel]
        if face_colors is None:
            pairs, index = np.unique(key.ravel(), return_inverse=True)
        else:  # one glTF vertex per (vertex, uv, colour)
            rgba_face = face_colors[sel]
            color_key = rgba_face.astype(np.int64) @ np.array([1 << 24, 1 << 16, 1 << 8, 1])
            _, color_id = np.unique(color_key, return_inverse=True)
            pair_values, pair_id = np.unique(key.ravel(), return_inverse=True)
            n_colors = np.int64(color_id.max() + 1)
            triples, index = np.unique(
                pair_id * n_colors + np.repeat(color_id.ravel(), 3), return_inverse=True
            )
            pairs = pair_values[triples // n_colors]
            rgba = np.empty((len(pairs), 4), dtype=np.uint8)
            rgba[index] = np.repeat(rgba_face, 3, axis=0)
        pos = mesh.vertices[pairs // n_uv].astype(np.float32)
        tex_uv = mesh.uv[pairs % n_uv].copy()
        tex_uv[:, 1] = 1.0 - tex_uv[:, 1]
        attrs = {
            "POSITION": add(pos, 34962, {"componentType": 5126, "type": "VEC3",
                                         "min": pos.min(0).tolist(), "max": pos.max(0).tolist()}),
            "TEXCOORD_0": add(tex_uv.astype(np.float32), 34962, {"componentType": 5126, "type": "VEC2"}),
        }  # fmt: skip
        if face_colors is not None:
            attrs["COLOR_0"] = add(_srgb_to_linear(rgba), 34962,
                                   {"componentType": 5126, "type": "VEC4"})  # fmt: skip
        prim = {"attributes": attrs, "mode": 4,
                "indices": add(index.astype(np.uint32), 34963, {"componentType": 5125, "type": "SCALAR"})}  # fmt: skip
        data = embedded[t]
        if data is not None or tex.image or tex.name != "default" or tex.materials:
            mat = {"name": tex.name}
            if data is not None:
                mime = _mime_type(data, f"embedded_images[{t}]")
                images.append({"bufferView": add_view(bytes(data)), "mimeType": mime,
                               "name": tex.name})  # fmt: skip
            elif tex.image:
                try:
                    uri = os.path.relpath(os.path.abspath(tex.image), folder).replace(os.sep, "/")
                except ValueError:
                    uri = os.path.abspath(tex.image).replace(os.sep, "/")
                images.append({"uri": urllib.parse.quote(uri), "name": tex.name})
            if data is not None or tex.image:
                textures.append({"source": len(images) - 1})
                mat["pbrMetallicRoughness"] = {"baseColorTexture": {"index": len(textures) - 1}}
            materials.append(mat)
            prim["material"] = len(materials) - 1
        prims.append(prim)
    binary = b"".join(chunks)
    doc = {
        "asset": {"version": "2.0", "generator": "sampeff"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": prims}],
        "buffers": [{"byteLength": len(binary)}], "bufferViews": views, "accessors": accessors,
    }  # fmt: skip
    for name, items in (("materials", materials), ("images", images), ("textures", textures)):
        if items:
            doc[name] = items
    text = _pad4(json.dumps(doc, separators=(",", ":")).encode(), b" ")

    def write(fh):
        fh.write(struct.pack("<4sII", _GLB_MAGIC, 2, 12 + 8 + len(text) + 8 + len(binary)))
        fh.write(struct.pack("<II", len(text), _CHUNK_JSON) + text)
        fh.write(struct.pack("<II", len(binary), _CHUNK_BIN) + binary)

    writers = [(path, write)]
    if stage is not None:  # the caller writes them, with its other outputs (write_staged)
        stage.extend(writers)
        return path
    write_staged(writers)
    return path
