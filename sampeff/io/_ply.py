"""Stanford PLY (ascii, binary little and big endian): a reader and a writer.

Binary elements are read with one structured dtype when their records have a
fixed size (no lists, or lists whose lengths are all the same, e.g. only
triangles); otherwise one pass over the records finds where each starts and
the values are gathered with vectorized indexing.  ASCII bodies are parsed as
one float64 array, which is exact for every integer index a mesh can have.
"""

from __future__ import annotations

import os
import re
import struct
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidMeshError, MeshFormatError, MissingUVError
from ..mesh import UVMesh, make_uvmesh
from ._common import (
    MaterialRef,
    check_face_count,
    fan_triangles,
    group_textures,
    read_bytes,
    read_head,
    write_staged,
)
from ._root import AssetRoot

__all__ = ["load_ply", "load_ply_geometry", "ply_references", "save_ply"]

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip
#: bytes read first: a PLY header must end within them to bound the body read
_HEAD_BYTES = 1 << 16
_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
_UV_NAMES = (("s", "t"), ("u", "v"), ("texture_u", "texture_v"), ("texture_s", "texture_t"))
_FACE_LISTS = ("vertex_indices", "vertex_index")


@dataclass
class _Property:
    name: str
    code: str  # numpy type code of the value (list items for lists)
    count_code: str | None = None  # numpy type code of the list length; None = scalar


@dataclass
class _Element:
    name: str
    count: int
    props: list[_Property] = field(default_factory=list)


def load_ply(path, *, uv_set=0, root=None) -> UVMesh:
    """Load a PLY file with per-vertex or per-face (wedge) texture coordinates.

    Parameters
    ----------
    path : str or os.PathLike
    uv_set : int
        Must be 0: PLY has one set of texture coordinates.
    root : str or os.PathLike, optional
        The asset root texture images must lie in (default: the file's folder).

    Returns
    -------
    mesh : UVMesh
        Per-vertex UVs (``s,t``, ``u,v``, ``texture_u,texture_v`` or
        ``texture_s,texture_t``) share the vertex indices; a per-face
        ``texcoord`` list (2 floats per corner) gives one UV per corner and
        wins over per-vertex UVs.  Polygons are fan-triangulated.

    Raises
    ------
    FileNotFoundError
        No such file.
    MeshFormatError
        A bad header, truncated data (the message names element and row), a
        ``texcoord`` list of the wrong length.
    InvalidMeshError
        A face with fewer than 3 corners or an index out of range.
    MissingUVError
        No texture coordinates.
    TooLargeError
        More faces declared, or triangles after fan triangulation, than
        ``SAMPEFF_MAX_FACES``.

    Notes
    -----
    ``comment TextureFile <name>`` lines name the texture images (relative to
    the PLY); a per-face ``texnumber`` picks one of them, as MeshLab writes it.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "tri.ply"
    >>> _ = p.write_text("ply\\nformat ascii 1.0\\nelement vertex 3\\nproperty float x\\n"
    ...   "property float y\\nproperty float z\\nproperty float s\\nproperty float t\\n"
    ...   "element face 1\\nproperty list uchar int vertex_indices\\nend_header\\n"
    ...   "0 0 0 0 0\\n1 0 0 1 0\\n0 1 0 0 1\\n3 0 1 2\\n")
    >>> m = load_ply(p)
    >>> m.faces.tolist(), m.uv[m.uv_faces[0]].tolist()
    ([[0, 1, 2]], [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    """
    src = os.fspath(path)
    if uv_set != 0:
        raise MissingUVError(
            f"{src}: uv_set={uv_set}: PLY files have a single set of texture coordinates (0)"
        )
    return _assemble(*_read(src), src, root=AssetRoot(src, root))


def load_ply_geometry(path):
    """``(vertices, faces)`` of a PLY file, with or without texture coordinates.

    Polygons are fan-triangulated.  For unwrapping a mesh that has no UV
    layout yet.
    """
    src = os.fspath(path)
    return _assemble(*_read(src), src, geometry=True)


def ply_references(src, root: AssetRoot):
    """Record in ``root`` the image of every ``TextureFile`` comment of a PLY header (read
    from the header alone, the images not opened)."""
    n = 1 << 16
    while True:
        head = read_head(src, n)
        end = head.find(b"end_header")
        if end >= 0 or len(head) < n:
            break
        n *= 4
    header = head if end < 0 else head[:end]
    for m in re.finditer(rb"TextureFile[ \t]+([^\r\n]*)", header):
        name = m.group(1).decode("latin-1").strip()  # as the header reader decodes it
        if name:
            root.record(root.locate("TextureFile", name, src, fallbacks=True))


def _read(src):
    """``(values, elements, comments)`` of a PLY file, its body read as far as the header allows."""
    data = _read_ply_bytes(src)
    fmt, elements, comments, body = _header(data, src)
    for el in elements:  # every row of an element with properties takes a byte or more
        if el.props and el.count > len(data) - body:
            raise MeshFormatError(
                f"{src}: element {el.name!r}: expected at most {len(data) - body} rows (the "
                f"bytes after the header), got {el.count} declared"
            )
        if el.name == "face":  # every face is a triangle or more: refuse before reading
            check_face_count(src, el.count, "declares")
    values = _read_body(data, body, fmt, elements, src)
    return values, elements, comments


def _read_ply_bytes(src: str) -> bytes:
    """The bytes of a PLY file that its header can account for.

    Garbage fails on the first bytes; an ascii body must be text (no NUL); a
    binary body is read only up to the most its declared elements can take
    (list lengths at their type's maximum), so trailing bytes, however many,
    are never read.
    """
    head = read_head(src, _HEAD_BYTES)
    if not head.startswith(b"ply"):
        raise MeshFormatError(f"{src}: not a PLY file (it does not start with 'ply')")
    if re.search(rb"(?:^|\n)end_header[ \t]*\r?\n", head) is None:
        return read_bytes(src)  # a header longer than the head: read it all
    fmt, elements, _, body = _header(head, src)
    if fmt == "ascii":
        return read_bytes(src, text="ascii PLY")
    most = body
    for el in elements:
        row = 0
        for p in el.props:
            item = np.dtype(p.code).itemsize
            if p.count_code is None:
                row += item
                continue
            count = np.dtype(p.count_code)
            longest = np.iinfo(count).max if count.kind in "iu" else 1 << 62
            row += count.itemsize + longest * item
        most += row * el.count
    return read_bytes(src, limit=most)


def _header(data: bytes, src: str):
    if not data.startswith(b"ply"):
        raise MeshFormatError(f"{src}: not a PLY file (it does not start with 'ply')")
    end = re.search(rb"(?:^|\n)end_header[ \t]*\r?\n", data)
    if end is None:
        raise MeshFormatError(f"{src}: PLY header has no end_header line")
    fmt, elements, comments = None, [], []
    element_names, prop_names = set(), set()  # sets: a header of 10^5 lines stays linear
    for n, raw in enumerate(data[: end.start()].decode("latin-1").splitlines()[1:], start=2):
        words = raw.split()
        if not words:
            continue
        key = words[0]
        if key == "format":
            if len(words) < 2 or words[1] not in _FORMATS:
                raise MeshFormatError(f"{src}:{n}: unknown PLY format {raw.strip()!r}")
            fmt = _FORMATS[words[1]] or "ascii"
        elif key == "element":
            if len(words) != 3 or not re.fullmatch(r"[0-9]{1,18}", words[2]):
                raise MeshFormatError(f"{src}:{n}: bad element line {raw.strip()!r}")
            if words[1] in element_names:
                raise MeshFormatError(f"{src}:{n}: element {words[1]!r} defined twice")
            element_names.add(words[1])
            prop_names = set()
            elements.append(_Element(words[1], int(words[2])))
        elif key == "property":
            if not elements:
                raise MeshFormatError(f"{src}:{n}: property before any element")
            if (
                len(words) == 5
                and words[1] == "list"
                and words[2] in _TYPES
                and words[3] in _TYPES
            ):
                prop = _Property(words[4], _TYPES[words[3]], _TYPES[words[2]])
            elif len(words) == 3 and words[1] in _TYPES:
                prop = _Property(words[2], _TYPES[words[1]])
            else:
                raise MeshFormatError(f"{src}:{n}: bad property line {raw.strip()!r}")
            if prop.name in prop_names:
                raise MeshFormatError(
                    f"{src}:{n}: property {prop.name!r} defined twice in element "
                    f"{elements[-1].name!r}"
                )
            prop_names.add(prop.name)
            elements[-1].props.append(prop)
        elif key in ("comment", "obj_info"):
            comments.append(raw.split(None, 1)[1] if len(words) > 1 else "")
        else:
            raise MeshFormatError(f"{src}:{n}: unknown PLY header line {raw.strip()!r}")
    if fmt is None:
        raise MeshFormatError(f"{src}: PLY header has no format line")
    return fmt, elements, comments, end.end()


def _read_body(data, pos, fmt, elements, src):
    """``{element: {property: array}}``; lists give ``(lengths, flat values)``."""
    if fmt == "ascii":
        return _read_ascii(data, pos, elements, src)
    out = {}
    for el in elements:
        if el.props:  # an element without properties takes no bytes
            out[el.name], pos = _read_binary_element(data, pos, el, fmt, src)
    return out


def _list_length(value, el, row, src) -> int:
    """A list length read from the data: a non-negative integer, or a clear error."""
    if not (np.isfinite(value) and value >= 0 and value == int(value)):
        raise MeshFormatError(f"{src}: element {el.name!r} row {row}: bad list length {value}")
    return int(value)


def _truncated(el, row, src):
    return MeshFormatError(
        f"{src}: element {el.name!r} row {row}: data end early ({el.count} rows declared)"
    )


def _read_binary_element(data, pos, el, endian, src):
    lists = [p for p in el.props if p.count_code]
    lengths = {}
    if lists and el.count:
        # guess every list is as long as in the first row, then check that guess
        cur = pos
        for p in el.props:
            if p.count_code is None:
                cur += np.dtype(p.code).itemsize
                continue
            count_dt = np.dtype(p.count_code).newbyteorder(endian)
            if cur + count_dt.itemsize > len(data):
                raise _truncated(el, 0, src)
            lengths[p.name] = _list_length(np.frombuffer(data, count_dt, 1, cur)[0], el, 0, src)
            cur += count_dt.itemsize + lengths[p.name] * np.dtype(p.code).itemsize
            if cur > len(data):  # the first row's lists alone run past the end
                raise _truncated(el, 0, src)
    fields = []
    for p in el.props:
        if p.count_code is None:
            fields.append((p.name, np.dtype(p.code).newbyteorder(endian)))
        else:
            fields.append((f"{p.name} n", np.dtype(p.count_code).newbyteorder(endian)))
            item = np.dtype(p.code).newbyteorder(endian)
            fields.append((p.name, item, (lengths.get(p.name, 0),)))
    dtype = np.dtype(fields)
    if pos + dtype.itemsize * el.count <= len(data):
        rec = np.frombuffer(data, dtype, el.count, pos)
        if all((rec[f"{p.name} n"] == lengths.get(p.name, 0)).all() for p in lists):
            values = {}
            for p in el.props:  # views where the file's type is native: one copy, later
                if p.count_code is None:
                    values[p.name] = rec[p.name].astype(p.code, copy=False)
                else:
                    flat = rec[p.name].astype(p.code, copy=False).reshape(-1)
                    values[p.name] = (np.full(el.count, lengths.get(p.name, 0), np.int64), flat)
            return values, pos + dtype.itemsize * el.count
    if not lists:
        raise _truncated(el, (len(data) - pos) // dtype.itemsize, src)
    return _walk_binary(data, pos, el, endian, src)


def _walk_binary(data, pos, el, endian, src):
    """Records of varying size: find each field's offset in one pass, then gather."""
    plan = []  # (name, item dtype, count struct or None)
    for p in el.props:
        item = np.dtype(p.code).newbyteorder(endian)
        count = struct.Struct(endian + np.dtype(p.count_code).char) if p.count_code else None
        plan.append((p.name, item, count))
    offsets = {name: [] for name, _, _ in plan}
    counts = {name: [] for name, _, count in plan if count}
    n = len(data)
    for row in range(el.count):
        for name, item, count in plan:
            if count is None:
                offsets[name].append(pos)
                pos += item.itemsize
            else:
                if pos + count.size > n:
                    raise _truncated(el, row, src)
                k = _list_length(count.unpack_from(data, pos)[0], el, row, src)
                pos += count.size
                offsets[name].append(pos)
                counts[name].append(k)
                pos += k * item.itemsize
        if pos > n:
            raise _truncated(el, row, src)
    raw = np.frombuffer(data, np.uint8)
    values = {}
    for name, item, count in plan:
        start = np.asarray(offsets[name], dtype=np.int64)
        if count is None:
            values[name] = _gather_items(raw, start, item)
        else:
            k = np.asarray(counts[name], dtype=np.int64)
            first = np.repeat(start, k)
            rank = np.arange(first.size) - np.repeat(np.cumsum(k) - k, k)
            values[name] = (k, _gather_items(raw, first + rank * item.itemsize, item))
    return values, pos


def _gather_items(raw, offsets, item):
    grabbed = raw[offsets[:, None] + np.arange(item.itemsize)]
    return grabbed.reshape(-1).view(item).astype(item.newbyteorder("="))


def _read_ascii(data, pos, elements, src):
    body = data[pos:]
    tokens = np.zeros(0) if not body.strip() else None
    if tokens is None:
        with warnings.catch_warnings():
            warnings.simplefilter("error", DeprecationWarning)
            try:
                tokens = np.fromstring(body, sep=" ")
            except (ValueError, DeprecationWarning):
                tokens = None
    if tokens is None:
        header_lines = data[:pos].count(b"\n")
        for n, line in enumerate(body.splitlines(), start=header_lines + 1):
            for word in line.split():
                try:
                    float(word)
                except ValueError:
                    raise MeshFormatError(
                        f"{src}:{n}: cannot parse {word.decode(errors='replace')!r} as a number"
                    ) from None
        raise MeshFormatError(f"{src}: cannot parse the ascii PLY data")
    out, cur = {}, 0
    for el in elements:
        if el.props:
            out[el.name], cur = _ascii_element(tokens, cur, el, src)
    return out


def _ascii_element(tokens, cur, el, src):
    if el.count == 0:
        return {p.name: (np.zeros(0, np.int64), np.zeros(0)) if p.count_code else np.zeros(0)
                for p in el.props}, cur  # fmt: skip
    n_tok = tokens.size
    lengths, probe = [], cur
    for p in el.props:  # lengths of the first row's lists
        if p.count_code is None:
            probe += 1
            continue
        if probe >= n_tok:
            raise _truncated(el, 0, src)
        lengths.append(_list_length(tokens[probe], el, 0, src))
        probe += 1 + lengths[-1]
    width = sum(1 + k if p.count_code else 1 for p, k in _zip_lengths(el, lengths))
    if cur + width * el.count <= n_tok:
        table = tokens[cur : cur + width * el.count].reshape(el.count, width)
        col, values, uniform = 0, {}, True
        for p, k in _zip_lengths(el, lengths):
            if p.count_code is None:
                values[p.name] = table[:, col]
                col += 1
            else:
                uniform &= bool((table[:, col] == k).all())
                values[p.name] = (
                    np.full(el.count, k, np.int64),
                    table[:, col + 1 : col + 1 + k].reshape(-1),
                )
                col += 1 + k
        if uniform:
            return values, cur + width * el.count
    elif all(p.count_code is None for p in el.props):
        raise _truncated(el, (n_tok - cur) // width, src)
    return _walk_ascii(tokens, cur, el, src)


def _zip_lengths(el, lengths):
    it = iter(lengths)
    return [(p, next(it) if p.count_code else None) for p in el.props]


def _walk_ascii(tokens, cur, el, src):
    n_tok = tokens.size
    starts = {p.name: [] for p in el.props}
    counts = {p.name: [] for p in el.props if p.count_code}
    for row in range(el.count):
        for p in el.props:
            if cur >= n_tok:
                raise _truncated(el, row, src)
            if p.count_code is None:
                starts[p.name].append(cur)
                cur += 1
            else:
                k = _list_length(tokens[cur], el, row, src)
                starts[p.name].append(cur + 1)
                counts[p.name].append(k)
                cur += 1 + k
        if cur > n_tok:
            raise _truncated(el, row, src)
    values = {}
    for p in el.props:
        start = np.asarray(starts[p.name], dtype=np.int64)
        if p.count_code is None:
            values[p.name] = tokens[start]
        else:
            k = np.asarray(counts[p.name], dtype=np.int64)
            rank = np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k)
            values[p.name] = (k, tokens[np.repeat(start, k) + rank])
    return values, cur


def _as_index(values, what, src) -> np.ndarray:
    """Integer indices from a PLY list or property of any type (ascii gives floats)."""
    if values.dtype.kind == "f":
        bad = np.flatnonzero(~np.isfinite(values) | (values != np.round(values)))
        if bad.size:
            raise MeshFormatError(f"{src}: {what}: value {values[bad[0]]} is not an integer")
    with np.errstate(invalid="ignore"):
        return values.astype(np.int64)


def _assemble(values, elements, comments, src, *, geometry=False, root=None):
    names = {el.name: el for el in elements}
    if "vertex" not in values or "face" not in values:
        raise InvalidMeshError(f"{src}: PLY needs 'vertex' and 'face' elements")
    vert, face = values["vertex"], values["face"]
    missing = [c for c in "xyz" if c not in vert]
    if missing:
        raise MeshFormatError(f"{src}: vertex element has no {', '.join(missing)} property")
    with np.errstate(invalid="ignore"):  # a signalling NaN: reported as not finite below
        vertices = np.stack([np.asarray(vert[c], dtype=np.float64) for c in "xyz"], axis=1)
    bad = np.flatnonzero(~np.isfinite(vertices).all(axis=1))
    if bad.size:
        raise InvalidMeshError(
            f"{src}: vertex {bad[0]} = {vertices[bad[0]].tolist()} is not finite"
        )
    list_name = next((n for n in _FACE_LISTS if isinstance(face.get(n), tuple)), None)
    if list_name is None:
        raise MeshFormatError(f"{src}: face element has no vertex_indices list")
    n_corners, corner_v = face[list_name]
    corner_v = _as_index(corner_v, "face vertex_indices", src)
    n_faces = names["face"].count
    if not n_faces:
        raise InvalidMeshError(f"{src}: no faces (the face element is empty)")
    short = np.flatnonzero(n_corners < 3)
    if short.size:
        raise InvalidMeshError(
            f"{src}: face {short[0]}: expected at least 3 corners, got {n_corners[short[0]]}"
        )
    out = np.flatnonzero((corner_v < 0) | (corner_v >= len(vertices)))
    if out.size:
        f = int(np.searchsorted(np.cumsum(n_corners), out[0], side="right"))
        raise InvalidMeshError(
            f"{src}: face {f}: vertex index {corner_v[out[0]]} out of range "
            f"({len(vertices)} vertices)"
        )
    check_face_count(src, int((n_corners - 2).sum()), "holds")  # before fan triangulation
    if geometry:  # vertices and triangles only: UVs not needed
        if (n_corners == 3).all():
            return vertices, corner_v.reshape(-1, 3)
        tri, _ = fan_triangles(n_corners)
        return vertices, corner_v[tri]
    notes = []
    vertex_uv = next((pair for pair in _UV_NAMES if all(n in vert for n in pair)), None)
    texcoord = face.get("texcoord") if isinstance(face.get("texcoord"), tuple) else None
    if texcoord is not None and not texcoord[0].any():
        texcoord = None
    keep = np.ones(n_faces, dtype=bool)
    if texcoord is not None:
        n_tc, flat = texcoord
        keep = n_tc > 0
        wrong = np.flatnonzero(keep & (n_tc != 2 * n_corners))
        if wrong.size:
            f = wrong[0]
            raise MeshFormatError(
                f"{src}: face {f}: texcoord has {n_tc[f]} values, expected {2 * n_corners[f]} "
                "(2 per corner)"
            )
        with np.errstate(invalid="ignore"):
            uv = flat.astype(np.float64, copy=not flat.flags.writeable).reshape(-1, 2)
        if keep.all():
            corner_uv = np.arange(len(uv))
        else:
            corner_uv = np.full(corner_v.size, -1, dtype=np.int64)
            corner_uv[np.repeat(keep, n_corners)] = np.arange(len(uv))
        if vertex_uv:
            notes.append(f"per-face texcoord used; per-vertex {','.join(vertex_uv)} ignored")
    elif vertex_uv:
        with np.errstate(invalid="ignore"):
            uv = np.stack([np.asarray(vert[n], dtype=np.float64) for n in vertex_uv], axis=1)
        corner_uv = corner_v
    else:
        raise MissingUVError(
            f"{src}: no texture coordinates (vertex s,t / u,v or face texcoord properties); "
            "sampeff needs a UV layout to score (try `sampeff unwrap`)"
        )
    n_without = int(n_faces - np.count_nonzero(keep))
    if n_without == n_faces:
        raise MissingUVError(f"{src}: none of the {n_faces} faces has texture coordinates")
    if n_without:
        notes.append(f"{n_without} of {n_faces} faces have no texcoord: left out")
    if n_without:
        corner_keep = np.repeat(keep, n_corners)
        corner_v, corner_uv, n_kept = corner_v[corner_keep], corner_uv[corner_keep], n_corners[keep]
    else:
        n_kept = n_corners
    n_polygons = int(np.count_nonzero(n_kept > 3))
    if n_polygons:
        tri, tri_face = fan_triangles(n_kept)
        faces, uv_faces = corner_v[tri], corner_uv[tri]
        notes.append(
            f"{n_polygons} polygon{'s' if n_polygons > 1 else ''} fan-triangulated into "
            f"{int((n_kept[n_kept > 3] - 2).sum())} triangles"
        )
    else:
        faces, uv_faces = corner_v.reshape(-1, 3), corner_uv.reshape(-1, 3)
        tri_face = None
    root = AssetRoot(src) if root is None else root
    textures, face_texture, tex_notes = _textures(face, keep, tri_face, comments, src, root)
    notes.extend(tex_notes)
    return make_uvmesh(
        vertices, faces, uv, uv_faces, face_texture, textures,
        source=src, n_polygons=n_polygons, n_faces_without_uv=n_without, notes=notes,
        references=root.references,
    )  # fmt: skip


def _textures(face, keep, tri_face, comments, src, root):
    """Texture domains from the TextureFile comments; ``tri_face`` is None for identity."""
    files = [c.split(None, 1)[1].strip() for c in comments
             if c.split(None, 1)[0] == "TextureFile" and len(c.split(None, 1)) > 1]  # fmt: skip
    n_tri = int(np.count_nonzero(keep)) if tri_face is None else tri_face.size
    if not files:
        return (), np.zeros(n_tri, dtype=np.int32), []
    number = face.get("texnumber")
    notes = []
    if isinstance(number, np.ndarray):
        number = _as_index(number, "face texnumber", src)
        bad = np.flatnonzero(keep & ((number < 0) | (number >= len(files))))
        if bad.size:
            raise InvalidMeshError(
                f"{src}: face {bad[0]}: texnumber {number[bad[0]]} out of range "
                f"({len(files)} TextureFile comments)"
            )
        per_tri = number[keep] if tri_face is None else number[keep][tri_face]
    else:
        if len(files) > 1:
            notes.append(
                f"{len(files)} TextureFile comments and no texnumber: all faces use the first"
            )
        per_tri = np.zeros(n_tri, dtype=np.int64)
    used, first = np.unique(per_tri, return_index=True)
    used = used[np.argsort(first)]
    refs = []
    for k in used.tolist():
        ref = root.locate("TextureFile", files[k], src, fallbacks=True)
        label = os.path.basename(files[k]) or files[k]
        if ref.status == "found":
            root.record(ref, "read")
            refs.append(MaterialRef(label, ref.path, label, ref.path, ref.path))
            continue
        root.record(ref)
        if ref.status == "outside":
            why, hint = root.why_outside(ref)
            notes.append(f"texture image {why}: not read, texture size unknown"
                         + (f" ({hint})" * bool(hint)))  # fmt: skip
            refs.append(MaterialRef(label, ("outside", files[k]), label, None, None))
            continue
        path = ref.candidates[0] if ref.candidates else None
        refs.append(MaterialRef(label, ("missing", path), label, path, path))
    textures, index, tex_notes = group_textures(refs, name_by_image=True)
    lookup = np.zeros(len(files), dtype=np.int32)
    lookup[used] = index
    return textures, lookup[per_tri], notes + tex_notes


# --------------------------------------------------------------------------- writer


def save_ply(mesh: UVMesh, path, *, face_colors=None, float_uv=None, stage=None) -> str:
    """Write ``mesh`` as binary little-endian PLY with a per-face ``texcoord``, atomically.

    Vertices are stored as double (exact), faces as ``vertex_indices`` plus 6
    texcoord values each: ``float`` when ``float_uv`` is True, or when it is
    None and every UV is a float32 value (xatlas's output, a GLB's), so
    nothing is lost; ``double`` otherwise (exact, but MeshLab then ignores the
    texcoords: it reads only ``float`` ones).  Textures with images become
    ``comment TextureFile`` lines; with several textures a per-face
    ``texnumber`` (MeshLab's convention) says which one a face uses.
    ``face_colors`` (``(n_faces, 4)`` bytes from :func:`check_face_colors`)
    add face ``red green blue alpha``.
    """
    path = os.path.abspath(os.fspath(path))
    folder = os.path.dirname(path)
    textures = mesh.textures
    several = len(textures) > 1
    header = ["ply", "format binary_little_endian 1.0", "comment written by sampeff"]
    if several or textures[0].image:
        for tex in textures:
            image = tex.image or tex.name
            try:
                image = os.path.relpath(os.path.abspath(image), folder) if tex.image else image
            except ValueError:
                image = os.path.abspath(image)
            header.append(f"comment TextureFile {image}")
    header += [
        f"element vertex {mesh.n_vertices}",
        "property double x", "property double y", "property double z",
        f"element face {mesh.n_faces}",
        "property list uchar int vertex_indices",
    ]
    corner_uv = mesh.uv[mesh.uv_faces].reshape(-1, 6)
    if float_uv is None:
        float_uv = bool(np.array_equal(corner_uv.astype(np.float32), corner_uv))
    header.append(f"property list uchar {'float' if float_uv else 'double'} texcoord")
    t_type = "<f4" if float_uv else "<f8"
    fields = [("n", "u1"), ("v", "<i4", (3,)), ("m", "u1"), ("t", t_type, (6,))]
    if several:
        header.append("property int texnumber")
        fields.append(("tex", "<i4"))
    if face_colors is not None:
        header += [f"property uchar {c}" for c in ("red", "green", "blue", "alpha")]
        fields.append(("rgba", "u1", (4,)))
    header.append("end_header\n")
    rec = np.zeros(mesh.n_faces, dtype=np.dtype(fields))
    rec["n"], rec["m"] = 3, 6
    rec["v"] = mesh.faces
    rec["t"] = corner_uv
    if several:
        rec["tex"] = mesh.face_texture
    if face_colors is not None:
        rec["rgba"] = face_colors

    def write(fh):
        fh.write("\n".join(header).encode())
        fh.write(mesh.vertices.astype("<f8").tobytes())
        fh.write(rec.tobytes())

    writers = [(path, write)]
    if stage is not None:  # the caller writes them, with its other outputs (write_staged)
        stage.extend(writers)
        return path
    write_staged(writers)
    return path
