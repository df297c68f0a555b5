"""Wavefront OBJ (+ MTL): a vectorized reader and a writer.

The reader takes the file in slices of about 4 MB cut at line ends.  In each
slice numpy classifies the lines by their first bytes, joins the lines of one
kind (``v``, ``vt``, ``f``) into one byte string and parses all their numbers
with one ``np.fromstring`` call; token positions (from byte masks) tie every
number to its line and every index to its face corner.  A slice whose lines
do not fit the fast path (comments after data, odd tokens, errors) is parsed
again line by line, which also produces the error messages, so both paths give
the same arrays and the same errors.  Small slices keep the temporaries in
reused memory: on these machines first-touch page faults cost more than the
arithmetic.  Files of ``_NUMBA_MIN_BYTES`` and more go through the compiled
byte-level kernels of :mod:`._objnb` instead of the numpy block parsers (same
slices, same fallbacks, same results, about 2.5 times faster).
"""

from __future__ import annotations

import os
import re
import warnings

import numpy as np

from ..errors import InvalidMeshError, MeshFormatError, MissingUVError, TooLargeError
from ..mesh import UVMesh, make_uvmesh
from ._common import (
    MaterialRef,
    check_face_count,
    checked_size,
    fan_triangles,
    group_textures,
    open_input,
    read_bytes,
    write_staged,
)
from ._root import AssetRoot

__all__ = ["load_obj", "load_obj_geometry", "obj_references", "save_obj"]

_CHUNK = 1 << 22
#: files from this size on are parsed by the compiled kernels of ``_objnb``.  Measured on
#: the project's 2-core machines: numpy parses about 55 MB/s, the kernels 120 MB/s, and
#: importing numba and loading the cached kernels costs 0.3-0.5 s, so a bare load breaks
#: even near 45 MB; but scoring a mesh of 50k faces or more imports numba anyway
#: (sampeff._stretchnb), which makes any size a gain there.  24 MB splits the difference.
_NUMBA_MIN_BYTES = _NUMBA_MIN_BYTES_DEFAULT = 24 << 20
#: ... and from this size on for plain files (the whole-file C loops cost no import) and for
#: the reader when numba is imported already (then its block kernels cost ~10 ms to load)
_NUMBA_MIN_BYTES_WARM = 1 << 20
_BOM = b"\xef\xbb\xbf"
#: face indices of this magnitude or more are out of range for any file (int64-safe bound)
_HUGE_INDEX = 10**18
_BLANK_V = bytes.maketrans(b"v", b" ")
_BLANK_VT = bytes.maketrans(b"vt", b"  ")
_BLANK_F = bytes.maketrans(b"f", b" ")
_BLANK_FS = bytes.maketrans(b"f/", b"  ")
_FACE_CHARS = b"0123456789-/f \t\r\n\x0b\x0c"
_FLOAT_RE = re.compile(
    rb"[-+]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|nan|inf|infinity)", re.IGNORECASE
)
_COMMENT_RE = re.compile(rb"(?:^|\s)#.*")  # a comment after a statement
_CORNER_RE = re.compile(rb"(-?\d+)(?:/(-?\d+)?(?:/(-?\d+))?)?")
_MAP_OPTIONS = {
    b"-blendu": 1,
    b"-blendv": 1,
    b"-bm": 1,
    b"-boost": 1,
    b"-cc": 1,
    b"-clamp": 1,
    b"-imfchan": 1,
    b"-mm": 2,
    b"-o": -3,
    b"-s": -3,
    b"-t": -3,
    b"-texres": 1,
    b"-type": 1,
}  # fmt: skip  (negative: up to that many numbers)


def load_obj(path, *, uv_set=0, root=None) -> UVMesh:
    """Load a Wavefront OBJ file, with its MTL materials and texture sizes.

    Parameters
    ----------
    path : str or os.PathLike
    uv_set : int
        Must be 0: OBJ has one set of texture coordinates.
    root : str or os.PathLike, optional
        The asset root material libraries and images must lie in (default: the
        file's folder); those outside are not read (a note, an unknown size).

    Returns
    -------
    mesh : UVMesh
        ``v`` and ``vt`` rows exactly as stored (nothing welded or split);
        polygons fan-triangulated; faces without ``vt`` left out and counted.

    Raises
    ------
    FileNotFoundError
        No such file.
    MeshFormatError
        A line that cannot be parsed, a face with fewer than 3 corners or with
        corners both with and without ``vt`` (the message gives file, line and face).
    InvalidMeshError
        An index out of range or zero, a NaN or Inf coordinate (file, line, face).
    MissingUVError
        No ``vt`` lines, or no face uses them.
    TooLargeError
        More triangles (after fan triangulation) than ``SAMPEFF_MAX_FACES``,
        counted before they are allocated.

    Notes
    -----
    Handles ``v`` (extra w or colour values ignored), ``vt`` (w ignored), faces
    with ``v``, ``v/vt``, ``v/vt/vn`` and ``v//vn`` corners and negative
    (relative) indices, ``usemtl`` and ``mtllib`` (several files, relative to
    the OBJ), ``map_Kd`` with options and spaces in file names, comments, CRLF,
    tabs, a UTF-8 BOM, leading blanks and ``\\`` line continuations.  ``vn``,
    ``o``, ``g``, ``s``, ``l``, ``p`` and unknown statements are ignored.  The
    ``face`` numbers in messages count ``f`` statements from 0; line numbers
    count from 1.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "quad.obj"
    >>> _ = p.write_text("v 0 0 0\\nv 1 0 0\\nv 1 1 0\\nv 0 1 0\\n"
    ...                  "vt 0 0\\nvt 1 0\\nvt 1 1\\nvt 0 1\\nf 1/1 2/2 3/3 4/4\\n")
    >>> m = load_obj(p)
    >>> m.faces.tolist(), m.n_polygons, m.notes
    ([[0, 1, 2], [0, 2, 3]], 1, ('1 polygon fan-triangulated into 2 triangles',))
    """
    src = os.fspath(path)
    if uv_set != 0:
        raise MissingUVError(
            f"{src}: uv_set={uv_set}: OBJ files have a single set of texture coordinates (0)"
        )
    size = checked_size(src)  # a regular file within the size limit, before anything is read
    if _compiled(size, plain=True):
        mesh = _load_plain(src, root)
        if mesh is not None:
            return mesh
    return _ObjReader(read_bytes(src, text="OBJ"), src, root=AssetRoot(src, root)).mesh()


def load_obj_geometry(path):
    """``(vertices, faces)`` of an OBJ file, with or without texture coordinates.

    Every face is kept (polygons fan-triangulated); ``vt`` and materials are
    not needed.  For unwrapping a mesh that has no UV layout yet.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "quad.obj"
    >>> _ = p.write_text("v 0 0 0\\nv 1 0 0\\nv 1 1 0\\nv 0 1 0\\nf 1 2 3 4\\n")
    >>> load_obj_geometry(p)[1].tolist()
    [[0, 1, 2], [0, 2, 3]]
    """
    src = os.fspath(path)
    return _ObjReader(read_bytes(src, text="OBJ"), src, geometry=True).mesh()


def _compiled(size, *, plain=False):
    """Whether a file of ``size`` bytes is parsed by the compiled kernels: the whole-file C
    loops (``plain``: nothing to import or compile) or the reader's numba block parsers."""
    import sys

    from .._native import available

    if plain and not available():
        return False
    if size >= _NUMBA_MIN_BYTES:
        return True
    # C loops, or numba loaded anyway; not when _NUMBA_MIN_BYTES was raised to keep numpy
    return (
        (plain or "numba" in sys.modules)
        and size >= _NUMBA_MIN_BYTES_WARM
        and _NUMBA_MIN_BYTES <= _NUMBA_MIN_BYTES_DEFAULT
    )


#: what :func:`_fill_plain` returns first for a file with too many triangles
_TOO_MANY = object()
#: bytes per slice of the whole-file path (pages of a slice are dropped once it is read)
_PLAIN_SLICE = 32 << 20


def _slices(buf, start):
    """``(a, b)`` ranges of whole lines of about ``_PLAIN_SLICE`` bytes."""
    out, a, n = [], start, len(buf)
    while a < n:
        b = min(a + _PLAIN_SLICE, n)
        if b < n:
            nl = np.flatnonzero(buf[b - 1 : min(b - 1 + (1 << 20), n)] == 10)
            b = b + int(nl[0]) if nl.size else n  # a line of a megabyte: one slice to the end
        out.append((a, b))
        a = b
    return out


def _load_plain(src, root=None):
    """The mesh of a plain OBJ file through the whole-file kernels, or None to use the reader.

    The file is memory-mapped, not read: each slice is parsed where the page cache
    holds it and its pages are released afterwards, so the file costs no copy and
    almost no resident memory.  Two passes: :func:`._objnb.scan` counts the lines,
    :func:`._objnb.fill` parses them into arrays of the final size.  Whatever the
    kernels do not accept goes to :class:`_ObjReader` (same numbers, same errors).
    """
    import mmap

    from . import _objnb

    fh, size = open_input(src)
    with fh:
        if size == 0:
            return None
        mm = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    try:
        if mm.find(b"\0") >= 0:
            return None  # binary data: the reader's NUL check words the error
        mesh = _parse_plain(mm, src, _objnb, root)
    finally:
        mm.close()
    if isinstance(mesh, tuple):  # too many triangles (an error raised with the map open
        check_face_count(src, mesh[1], "holds", mesh[2])  # would hold views of it)
    return mesh


def _release(mm, a, b):
    """Drop the pages of ``mm[a:b]`` from this process (the page cache keeps them)."""
    import mmap

    if hasattr(mm, "madvise") and hasattr(mmap, "MADV_DONTNEED"):
        lo = a - a % mmap.PAGESIZE
        mm.madvise(mmap.MADV_DONTNEED, lo, b - lo)


def _each_slice(fn, slices):
    """``[fn(k, a, b) for (a, b) in slices]``, the slices on the cores (the compiled kernels
    release the GIL; each slice writes only its own rows)."""
    from .._native import threads

    n = min(threads(), len(slices))
    if n <= 1:
        return [fn(k, a, b) for k, (a, b) in enumerate(slices)]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(n) as pool:
        return list(pool.map(lambda k: fn(k, *slices[k]), range(len(slices))))


def _fill_plain(mm, buf, slices, kernels, corners, src):
    """Scan and fill every slice: the arrays, None (not plain) or 2 (polygons: count corners).

    Each slice is scanned on its own, so its first row, face, corner and u/m line are
    known before it is filled: slices fill side by side into the final arrays, with the
    same arrays as one pass over the file.
    """
    per_slice = np.zeros((len(slices), 5), dtype=np.int64)

    def scan(k, a, b):
        ok = kernels.scan(buf, a, b, per_slice[k], corners)
        _release(mm, a, b)
        return ok

    if not all(_each_slice(scan, slices)):
        return None
    counts = per_slice.sum(axis=0)
    n_v, n_vt, n_f, n_c, n_s = (int(x) for x in counts)
    if not n_f or not n_vt:
        return None  # the reader says which
    try:  # before the arrays are allocated
        check_face_count(src, n_c - 2 * n_f, "holds", n_v)
    except TooLargeError:
        return _TOO_MANY, n_c - 2 * n_f, n_v  # raised once the map is closed
    if max(n_v, n_vt) > 2**31:
        return None  # indices past int32: the reader's int64 arrays
    vertices = np.empty((n_v, 3))
    uv = np.empty((n_vt, 2))
    v_idx = np.empty(n_c, dtype=np.int32)  # the meshes' index dtype: no copy later
    vt_idx = np.empty(n_c, dtype=np.int32)
    n_corners = np.empty(0 if n_c == 3 * n_f else n_f, dtype=np.int64)
    special = np.empty((n_s, 2), dtype=np.int64)
    big = np.iinfo(np.int64).max
    # each slice's state starts where the slices before it end (v, vt, f, corners, u/m)
    starts = np.zeros((len(slices), 6), dtype=np.int64)
    starts[1:, :5] = np.cumsum(per_slice, axis=0)[:-1]
    ends = starts[:, 3] + per_slice[:, 3]

    def fill(k, a, b):
        hard = np.empty((1024, 5), dtype=np.int64)
        while True:
            state = starts[k].copy()
            bounds = np.array([big, -1, big, -1], dtype=np.int64)
            # the corner arrays end at this slice's last corner: more corners than the scan
            # assumed (polygons) stop at its end instead of running into the next slice's
            code = kernels.fill(buf, a, b, state, vertices, uv, v_idx[: ends[k]],
                                vt_idx[: ends[k]], n_corners, special, hard, bounds)  # fmt: skip
            if code != 1:
                return code, None
            if state[5] <= len(hard):
                break
            hard = np.empty((int(state[5]), 5), dtype=np.int64)
        _release(mm, a, b)
        return code, (state, bounds, hard[: int(state[5])])

    results = _each_slice(fill, slices)
    codes = [code for code, _ in results]
    if 0 in codes:
        return None
    if 2 in codes:
        return 2
    state = np.zeros(6, dtype=np.int64)
    for k, (_, (st, _, _)) in enumerate(results):
        if not np.array_equal(st[:5], starts[k, :5] + per_slice[k]):
            return None  # a slice did not end where its scan said (the reader decides)
        state[5] += st[5]
    state[:5] = counts
    hard = np.concatenate([h for _, (_, _, h) in results])
    bs = np.array([b for _, (_, b, _) in results])
    bounds = np.array([bs[:, 0].min(), bs[:, 1].max(), bs[:, 2].min(), bs[:, 3].max()])
    return (vertices, uv, v_idx, vt_idx, None if n_c == 3 * n_f else n_corners, special, hard,
            state, bounds, counts)  # fmt: skip


def _parse_plain(mm, src, kernels, root=None):
    buf = np.frombuffer(mm, np.uint8)
    try:
        if buf[-1] != 10:
            return None  # the kernels need a final newline as their sentinel
        start = 3 if mm[:3] == _BOM else 0
        slices = _slices(buf, start)
        parsed = None
        for corners in (False, True):  # triangles assumed first; polygons need a count
            parsed = _fill_plain(mm, buf, slices, kernels, corners, src)
            if parsed != 2:
                break
        if parsed is None or parsed == 2:
            return None
        if parsed[0] is _TOO_MANY:
            return parsed
        vertices, uv, v_idx, vt_idx, n_corners, special, hard, state, bounds, counts = parsed
        n_v, n_vt, n_f, n_c, _ = (int(x) for x in counts)
        triangles = n_corners is None
        if state[0] != n_v or state[1] != n_vt or state[2] != n_f or state[3] != n_c:
            return None
        n_hard = int(state[5])
        for kind, row, col, a, b in hard[:n_hard].tolist():
            (vertices if kind == 0 else uv)[row, col] = float(mm[a:b])
        if bounds[0] < 0 or bounds[1] >= n_v or bounds[2] < 0 or bounds[3] >= n_vt:
            return None  # an index out of range: the reader names its line
        if not (np.isfinite(vertices.sum()) and np.isfinite(uv.sum())):
            return None  # huge exponents: the reader names the line
        reader = _ObjReader(b"", src, root=AssetRoot(src, root))
        starts, ids = [0], [-1]
        for pos, before in special.tolist():
            text = mm[pos : mm.find(b"\n", pos)]
            words = _COMMENT_RE.sub(b"", text).split(None, 1)
            rest = words[1].strip() if len(words) > 1 else b""
            if words and words[0] == b"usemtl":
                starts.append(before)
                ids.append(reader._material_id(rest))
            elif words and words[0] == b"mtllib" and rest:
                reader.mtllibs.append(rest)
    finally:
        del buf
    lengths = np.diff(np.r_[starts, n_f])
    used = {i for i, k in zip(ids, lengths.tolist()) if k > 0}
    if len(used) == 1:
        face_material = used.pop()
    else:
        face_material = np.repeat(np.asarray(ids, dtype=np.int32), lengths)
    notes = []
    n_polygons = 0
    if triangles:
        faces, uv_faces = v_idx.reshape(-1, 3), vt_idx.reshape(-1, 3)
    else:
        n_polygons = int(np.count_nonzero(n_corners > 3))
        tri, tri_face = fan_triangles(n_corners)
        faces, uv_faces = v_idx[tri], vt_idx[tri]
        if np.ndim(face_material):
            face_material = face_material[tri_face]
        notes.append(
            f"{n_polygons} polygon{'s' if n_polygons > 1 else ''} fan-triangulated "
            f"into {int((n_corners[n_corners > 3] - 2).sum())} triangles"
        )
    textures, face_texture, tex_notes = reader._textures(face_material, len(faces))
    notes.extend(tex_notes)
    return make_uvmesh(
        vertices, faces, uv, uv_faces, face_texture, textures,
        source=src, n_polygons=n_polygons, n_faces_without_uv=0, notes=notes,
        references=reader.root.references,
    )  # fmt: skip


class _LineNumbers:
    """Maps a line index of the joined text to its 1-based line in the file."""

    def __init__(self, continued=None):
        self._continued = continued  # sorted logical indices of lines that end in '\'

    def __call__(self, index) -> int:
        index = int(index)
        if self._continued is None:
            return index + 1
        return index + 1 + int(np.searchsorted(self._continued, index, side="left"))


def _newlines(data: bytes) -> np.ndarray:
    """Positions of every ``\\n``, computed in cache-sized slices."""
    out = [
        np.flatnonzero(np.frombuffer(data, np.uint8, min(_CHUNK, len(data) - a), a) == 10) + a
        for a in range(0, len(data), _CHUNK)
    ]
    return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


def _normalize(data: bytes):
    """Strip a BOM and join ``\\`` continuations, keeping track of line numbers."""
    if data.startswith(_BOM):
        data = data[3:]
    numbers = _LineNumbers()
    if b"\\" in data and (b"\\\n" in data or b"\\\r\n" in data):
        pattern = re.compile(rb"\\\r?\n")
        pos = np.fromiter((m.start() for m in pattern.finditer(data)), dtype=np.int64)
        physical = np.searchsorted(_newlines(data), pos)
        numbers = _LineNumbers(physical - np.arange(len(pos)))
        data = pattern.sub(b" ", data)
    return data, numbers


def _fromstring(text: bytes, dtype):
    """All whitespace-separated numbers of ``text``, or None if one does not parse."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        try:
            return np.fromstring(text, dtype=dtype, sep=" ")
        except (ValueError, DeprecationWarning):
            return None


def _token_starts(ws: np.ndarray) -> np.ndarray:
    """Positions where a token starts (``ws[0]`` must be True)."""
    return np.flatnonzero(ws[:-1] & ~ws[1:]) + 1


def _parse_coords(block: bytes, off: np.ndarray, table: bytes, letters: bytes, width: int):
    """The first ``width`` numbers of each ``v``/``vt`` line, or None (use the slow path)."""
    if any(block.count(bytes([c])) != len(off) for c in letters):  # letters only in keywords
        return None
    text = block.translate(table)
    tok = _token_starts(np.frombuffer(text, np.uint8) <= 32)
    if not tok.size:
        return None
    vals = _fromstring(text, np.float64)
    if vals is None or vals.size != tok.size:
        return None
    first = np.searchsorted(tok, off)
    count = np.diff(first, append=tok.size)
    if (count == width).all():
        return vals.reshape(-1, width)
    if (count < width).any():
        return None
    return vals[first[:, None] + np.arange(width)]


def _parse_faces(block: bytes, off: np.ndarray):
    """Corners of each ``f`` line: ``(n_corners, v, vt, has_vt)``, or None (slow path)."""
    if block.count(b"f") != len(off) or block.translate(None, _FACE_CHARS):
        return None
    text = block.translate(_BLANK_F)
    arr = np.frombuffer(text, np.uint8)
    ws = arr <= 32
    slash = arr == 47
    corner = _token_starts(ws)
    number = _token_starts(ws | slash)
    if not corner.size or slash[corner].any() or (slash[:-1] & ws[1:]).any() or slash[-1]:
        return None
    vals = _fromstring(block.translate(_BLANK_FS), np.int64)
    if vals is None or vals.size != number.size or not vals.all():
        return None
    if ((vals >= _HUGE_INDEX) | (vals <= -_HUGE_INDEX)).any():  # maybe saturated: slow path
        return None
    first = np.searchsorted(number, corner)
    k = np.diff(first, append=number.size)
    if k.max() > 3:
        return None
    second = np.minimum(first + 1, number.size - 1)
    double = (k >= 2) & (arr[number[second] - 2] == 47)
    if (double & (arr[number[second] - 3] == 47)).any():  # '///'
        return None
    if k.max() == 3:
        third = np.minimum(first + 2, number.size - 1)
        if ((k == 3) & (double | (arr[number[third] - 2] == 47))).any():
            return None
    has_vt = (k == 3) | ((k == 2) & ~double)
    n_corners = np.diff(np.searchsorted(corner, off), append=corner.size)
    if n_corners.min() < 3:
        return None
    face_start = np.cumsum(n_corners) - n_corners
    n_vt = np.add.reduceat(has_vt.astype(np.int64), face_start)
    if ((n_vt != 0) & (n_vt != n_corners)).any():
        return None
    return n_corners, vals[first], np.where(has_vt, vals[second], 0), has_vt


def _gather(chunk: bytes, lines, idx):
    """The lines ``idx`` of a slice joined into bytes, and each line's offset there."""
    starts, nexts = lines
    brk = np.flatnonzero(np.diff(idx) != 1) + 1
    first = np.r_[0, brk]
    last = np.r_[brk, idx.size] - 1
    run_start, run_end = starts[idx[first]], nexts[idx[last]]
    if first.size == 1:
        return chunk[run_start[0] : run_end[0]], starts[idx] - run_start[0]
    mv = memoryview(chunk)
    block = b"".join([mv[s:e] for s, e in zip(run_start.tolist(), run_end.tolist())])
    run_len = run_end - run_start
    shift = run_start - (np.cumsum(run_len) - run_len)
    return block, starts[idx] - np.repeat(shift, last - first + 1)


def _line_starts(chunk: bytes):
    """Start of each line of a slice, and the start of the line after it."""
    nl = np.flatnonzero(np.frombuffer(chunk, np.uint8) == 10)
    starts = np.r_[0, nl + 1]
    if starts[-1] == len(chunk):
        starts = starts[:-1]
    return starts, np.r_[starts[1:], len(chunk)]


class _Slice:
    """One slice of the file: its bytes, line boundaries and first line index."""

    def __init__(self, chunk: bytes, line0: int):
        self.line0 = line0
        self.lines = _line_starts(chunk)
        self.c0 = self._byte(chunk, 0)
        if ((self.c0 == 32) | (self.c0 == 9)).any():  # indented lines: drop the blanks
            chunk = re.sub(rb"\n[ \t]+", b"\n", chunk.lstrip(b" \t"))
            self.lines = _line_starts(chunk)
            self.c0 = self._byte(chunk, 0)
        self.chunk = chunk

    def _byte(self, chunk, k):
        starts, nexts = self.lines
        arr = np.frombuffer(chunk, np.uint8)
        pos = starts + k
        return np.where(pos < nexts, arr[np.minimum(pos, len(chunk) - 1)], 10)

    def byte(self, k):
        return self._byte(self.chunk, k)

    def text(self, i) -> bytes:
        starts, nexts = self.lines
        return self.chunk[starts[i] : nexts[i]]

    def gather(self, idx):
        return _gather(self.chunk, self.lines, idx)


def _terminated(block: bytes) -> np.ndarray:
    """The block as bytes ending in a newline, the sentinel the compiled kernels need."""
    return np.frombuffer(block if block.endswith(b"\n") else block + b"\n", np.uint8)


class _PerFace:
    """Per-face values gathered slice by slice; a slice of equal values stays a scalar
    (all triangles, all with UVs, one material: the common case costs no array)."""

    def __init__(self, dtype):
        self.dtype = dtype
        self.parts: list = []

    def append(self, values: np.ndarray):
        if values.size and values.min() == values.max():
            self.parts.append((values[0].item(), values.size))
        else:
            self.parts.append(values)

    def constant(self):
        """The value every face has, or None."""
        values = {p[0] if isinstance(p, tuple) else None for p in self.parts}
        return values.pop() if len(values) == 1 else None

    def array(self) -> np.ndarray:
        return np.concatenate(
            [np.full(p[1], p[0], self.dtype) if isinstance(p, tuple) else p for p in self.parts]
        )


class _ObjReader:
    def __init__(self, data: bytes, src: str, *, geometry=False, root=None):
        self.src = src
        self.root = AssetRoot(src) if root is None else root
        self.geometry = geometry  # vertices and triangles only: UVs not needed
        self.data, self.line_no = _normalize(data)
        self.coords = {"v": [], "vt": []}
        self.n_v = self.n_vt = self.n_f = 0
        self.v_idx, self.vt_idx, self.face_line = [], [], []
        self.n_corners = _PerFace(np.int64)
        self.has_uv = _PerFace(bool)
        self.face_material = _PerFace(np.int32)
        self.material_ids: dict[str, int] = {}
        self.material = -1
        self.mtllibs: list[bytes] = []

    def _where(self, line_index, what):
        return f"{self.src}:{self.line_no(line_index)}: {what}"

    # ----------------------------------------------------------------- slices

    def mesh(self) -> UVMesh:
        data = self.data
        if _compiled(len(data)):
            from . import _objnb

            self.kernels = _objnb
        else:
            self.kernels = None
        a, line0 = 0, 0
        while a < len(data):
            b = min(a + _CHUNK, len(data))
            if b < len(data):
                cut = data.rfind(b"\n", a, b)
                if cut < 0:
                    cut = data.find(b"\n", b)
                b = len(data) if cut < 0 else cut + 1
            piece = _Slice(data[a:b], line0)
            self._slice(piece)
            line0 += piece.lines[0].size
            a = b
        return self._finish()

    def _slice(self, piece: _Slice):
        c0, c1 = piece.c0, piece.byte(1)
        is_v = c0 == 118
        i_v = np.flatnonzero(is_v & (c1 <= 32))
        i_vt = np.flatnonzero(is_v & (c1 == 116) & (piece.byte(2) <= 32))
        i_f = np.flatnonzero((c0 == 102) & (c1 <= 32))
        before = (i_v, self.n_v, i_vt, self.n_vt)
        if i_v.size:
            self.n_v += self._coords(piece, i_v, "v", _BLANK_V, b"v", 3, "vertex")
        if i_vt.size:
            self.n_vt += self._coords(piece, i_vt, "vt", _BLANK_VT, b"vt", 2, "texture coordinate")
        use_lines, use_ids = [], []
        for i in np.flatnonzero((c0 == 117) | (c0 == 109)).tolist():
            words = _COMMENT_RE.sub(b"", piece.text(i)).split(None, 1)
            rest = words[1].strip() if len(words) > 1 else b""
            if words[0] == b"usemtl":
                use_lines.append(i)
                use_ids.append(self._material_id(rest))
            elif words[0] == b"mtllib" and rest:
                self.mtllibs.append(rest)
        if i_f.size:
            self._faces(piece, i_f, before, np.array(use_lines, np.int64), use_ids)
        if use_ids:
            self.material = use_ids[-1]

    def _material_id(self, name: bytes) -> int:
        if not name:
            return -1
        return self.material_ids.setdefault(
            name.decode("utf-8", "replace"), len(self.material_ids)
        )

    def _coords(self, piece, idx, kind, table, letters, width, what) -> int:
        first = self.n_v if kind == "v" else self.n_vt
        block, off = piece.gather(idx)
        vals = None
        if self.kernels is not None:
            ok, vals, hard = self.kernels.coord_block(
                _terminated(block), idx.size, len(letters), width
            )
            if not ok or len(hard) > vals.size // 16:
                vals = None  # odd lines, or many 17-digit decimals: np.fromstring is faster
            else:
                for line, col, start, end in hard.tolist():
                    vals[line, col] = float(block[start:end])
        if vals is None:
            vals = _parse_coords(block, off, table, letters, width)
        if vals is None:
            vals = self._coords_slow(piece, idx, width, what, first)
        bad = ~np.isfinite(vals).all(axis=1)
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            raise InvalidMeshError(
                f"{self._where(piece.line0 + idx[j], f'{what} {first + j}')}: "
                f"coordinates {vals[j].tolist()} are not finite"
            )
        self.coords[kind].append(vals)
        return len(vals)

    def _coords_slow(self, piece, idx, width, what, first):
        out = np.empty((idx.size, width))
        for j, i in enumerate(idx.tolist()):
            words = piece.text(i).split(b"#", 1)[0].split()[1:]
            where = self._where(piece.line0 + i, f"{what} {first + j}")
            if len(words) < width:
                raise MeshFormatError(f"{where}: expected {width} numbers, got {len(words)}")
            for w in words[:width]:
                if not _FLOAT_RE.fullmatch(w):
                    raise MeshFormatError(f"{where}: cannot parse {w.decode(errors='replace')!r}")
            out[j] = [float(w) for w in words[:width]]
        return out

    def _faces(self, piece, idx, before, use_lines, use_ids):
        block, off = piece.gather(idx)
        if self.kernels is not None:
            ok, *parsed = self.kernels.face_block(_terminated(block), idx.size)
            parsed = parsed if ok else None
        else:
            parsed = _parse_faces(block, off)
        if parsed is None:
            parsed = self._faces_slow(piece, idx)
        n_corners, v_raw, vt_raw, has_vt = parsed
        i_v, n_v_before, i_vt, n_vt_before = before
        v_idx = self._resolve(v_raw, piece, idx, n_corners, None, i_v, n_v_before, "vertex")
        what = "texture coordinate"
        if has_vt.all():
            vt_idx = self._resolve(vt_raw, piece, idx, n_corners, None, i_vt, n_vt_before, what)
        else:
            vt_idx = np.full(v_idx.size, -1, dtype=np.int64)
            if has_vt.any():
                vt_idx[has_vt] = self._resolve(
                    vt_raw, piece, idx, n_corners, has_vt, i_vt, n_vt_before, what
                )
        k = np.searchsorted(use_lines, idx) - 1
        ids = np.asarray(use_ids + [self.material], dtype=np.int32)
        self.n_corners.append(n_corners)
        self.v_idx.append(v_idx)
        self.vt_idx.append(vt_idx)
        self.has_uv.append(has_vt[np.cumsum(n_corners) - n_corners])
        self.face_material.append(ids[k])  # k = -1 picks the material carried in
        self.face_line.append(piece.line0 + idx)
        self.n_f += idx.size

    def _resolve(self, raw, piece, idx, n_corners, mask, i_kind, n_before_slice, what):
        """0-based indices: negative ones resolved (and checked) here, positive ones later."""
        if mask is not None:
            raw = raw[mask]
        out = raw - 1
        neg = raw < 0
        if neg.any():
            face = np.repeat(np.arange(idx.size), n_corners)
            if mask is not None:
                face = face[mask]
            before = n_before_slice + np.searchsorted(i_kind, idx)  # count so far, per face
            out[neg] = raw[neg] + before[face[neg]]
            bad = np.flatnonzero(neg & (out < 0))
            if bad.size:
                j = face[bad[0]]
                raise InvalidMeshError(
                    f"{self._where(piece.line0 + idx[j], f'face {self.n_f + j}')}: {what} "
                    f"index {raw[bad[0]]} out of range ({before[j]} {_plural(what)} so far)"
                )
        return out

    def _faces_slow(self, piece, idx):
        n_corners, v_raw, vt_raw, has_vt = [], [], [], []
        for j, i in enumerate(idx.tolist()):
            words = piece.text(i).split(b"#", 1)[0].split()[1:]
            where = self._where(piece.line0 + i, f"face {self.n_f + j}")
            if len(words) < 3:
                raise MeshFormatError(f"{where}: expected at least 3 corners, got {len(words)}")
            vts = []
            for w in words:
                m = _CORNER_RE.fullmatch(w)
                if m is None or (m.group(2) is None and m.group(3) is None and b"/" in w):
                    raise MeshFormatError(
                        f"{where}: cannot parse corner {w.decode(errors='replace')!r} "
                        "(expected v, v/vt, v/vt/vn or v//vn with integer indices)"
                    )
                for digits, what in ((m.group(1), "vertex"), (m.group(2), "texture coordinate")):
                    if digits is not None and len(digits.lstrip(b"-")) > 18:  # >= 10^18
                        raise InvalidMeshError(
                            f"{where}: {what} index {digits.decode()[:40]} out of range "
                            "(expected |index| < 10^18)"
                        )
                v, vt = int(m.group(1)), m.group(2)
                if v == 0:
                    raise InvalidMeshError(f"{where}: vertex index 0 (OBJ indices start at 1)")
                if vt is not None and int(vt) == 0:
                    raise InvalidMeshError(
                        f"{where}: texture coordinate index 0 (OBJ indices start at 1)"
                    )
                v_raw.append(v)
                vts.append(vt)
            with_vt = [vt is not None for vt in vts]
            if any(with_vt) and not all(with_vt):
                raise MeshFormatError(
                    f"{where}: mixes corners with and without texture coordinates"
                )
            vt_raw.extend(int(vt) if vt is not None else 0 for vt in vts)
            has_vt.extend(with_vt)
            n_corners.append(len(words))
        return (
            np.array(n_corners, np.int64),
            np.array(v_raw, np.int64),
            np.array(vt_raw, np.int64),
            np.array(has_vt, bool),
        )

    # ----------------------------------------------------------------- assembly

    def _finish(self) -> UVMesh:
        src = self.src
        vertices = np.concatenate(self.coords["v"]) if self.coords["v"] else np.zeros((0, 3))
        if not self.n_f:
            raise InvalidMeshError(f"{src}: no faces (f lines)")
        if self.geometry:
            return self._geometry(vertices)
        if not self.n_vt:
            raise MissingUVError(
                f"{src}: no texture coordinates (vt lines); sampeff needs a UV layout to "
                "score (try `sampeff unwrap`)"
            )
        uv = np.concatenate(self.coords["vt"])
        v_idx = np.concatenate(self.v_idx)
        vt_idx = np.concatenate(self.vt_idx)
        for index, n, what in (
            (v_idx, self.n_v, "vertex"),
            (vt_idx, self.n_vt, "texture coordinate"),
        ):
            if index.max() >= n:
                bad = int(np.flatnonzero(index >= n)[0])
                f = int(np.searchsorted(np.cumsum(self.n_corners.array()), bad, side="right"))
                line = np.concatenate(self.face_line)[f]
                raise InvalidMeshError(
                    f"{self._where(line, f'face {f}')}: {what} index {index[bad] + 1} "
                    f"out of range ({n} {_plural(what)})"
                )
        if self.has_uv.constant() is False:
            raise MissingUVError(
                f"{src}: none of the {self.n_f} faces has texture coordinates (f v/vt ...); "
                "sampeff needs a UV layout to score (try `sampeff unwrap`)"
            )
        notes = []
        n_without = 0
        triangles = self.n_corners.constant() == 3
        material = self.face_material.constant()
        face_material = self.face_material.array() if material is None else material
        n_corners = None if triangles else self.n_corners.array()
        n_tri = self.n_f if n_corners is None else int((n_corners - 2).sum())
        check_face_count(src, n_tri, "holds")  # before the triangles are allocated
        if self.has_uv.constant() is None:
            has_uv = self.has_uv.array()
            n_without = int(has_uv.size - np.count_nonzero(has_uv))
            notes.append(
                f"{n_without} of {has_uv.size} faces have no texture coordinates: left out"
            )
            if n_corners is None:
                n_corners = np.full(has_uv.size, 3, dtype=np.int64)
            keep = np.repeat(has_uv, n_corners)
            v_idx, vt_idx, n_corners = v_idx[keep], vt_idx[keep], n_corners[has_uv]
            if material is None:
                face_material = face_material[has_uv]
        n_polygons = 0 if n_corners is None else int(np.count_nonzero(n_corners > 3))
        if n_polygons:
            tri, tri_face = fan_triangles(n_corners)
            faces, uv_faces = v_idx[tri], vt_idx[tri]
            if material is None:
                face_material = face_material[tri_face]
            notes.append(
                f"{n_polygons} polygon{'s' if n_polygons > 1 else ''} fan-triangulated "
                f"into {int((n_corners[n_corners > 3] - 2).sum())} triangles"
            )
        else:
            faces, uv_faces = v_idx.reshape(-1, 3), vt_idx.reshape(-1, 3)
        textures, face_texture, tex_notes = self._textures(face_material, len(faces))
        notes.extend(tex_notes)
        return make_uvmesh(
            vertices, faces, uv, uv_faces, face_texture, textures,
            source=src, n_polygons=n_polygons, n_faces_without_uv=n_without, notes=notes,
            references=self.root.references,
        )  # fmt: skip

    def _geometry(self, vertices):
        """``(vertices, faces)`` of every face, polygons fan-triangulated."""
        v_idx = np.concatenate(self.v_idx)
        if v_idx.max() >= self.n_v:
            bad = int(np.flatnonzero(v_idx >= self.n_v)[0])
            f = int(np.searchsorted(np.cumsum(self.n_corners.array()), bad, side="right"))
            line = np.concatenate(self.face_line)[f]
            raise InvalidMeshError(
                f"{self._where(line, f'face {f}')}: vertex index {v_idx[bad] + 1} "
                f"out of range ({self.n_v} vertices)"
            )
        if self.n_corners.constant() == 3:
            return vertices, v_idx.reshape(-1, 3)
        n_corners = self.n_corners.array()
        check_face_count(self.src, int((n_corners - 2).sum()), "holds")
        tri, _ = fan_triangles(n_corners)
        return vertices, v_idx[tri]

    def _textures(self, face_material, n_faces):
        """Texture domains and each face's texture; ``face_material`` may be one int."""
        if np.ndim(face_material) == 0:
            used = np.array([face_material])
        elif face_material.min() == face_material.max():
            used = face_material[:1]
        else:
            used, first = np.unique(face_material, return_index=True)
            used = used[np.argsort(first)]
        names = {i: n for n, i in self.material_ids.items()}
        library, notes = self._libraries()
        refs, undefined = [], []
        for m in used.tolist():
            if m < 0:
                refs.append(None)
            elif names[m] in library:
                ref, note = self._image_ref(names[m], *library[names[m]])
                refs.append(ref)
                if note:
                    notes.append(note)
            else:
                undefined.append(names[m])
                refs.append(MaterialRef(names[m]))
        if undefined:
            where = (
                "the material libraries" if self.mtllibs else "any material library (no mtllib)"
            )
            names = ", ".join(map(repr, undefined[:5]))
            if len(undefined) > 5:  # one short line, however many
                names += f" and {len(undefined) - 5} more"
            notes.append(
                f"material{'s' if len(undefined) > 1 else ''} {names} not defined in {where}: "
                "texture size unknown"
            )
        textures, index, tex_notes = group_textures(refs, name_by_image=False)
        if used.size == 1:
            return textures, np.zeros(n_faces, dtype=np.int32), notes + tex_notes
        lookup = np.zeros(int(used.max()) + 2, dtype=np.int32)
        lookup[used + 1] = index
        return textures, lookup[face_material + 1], notes + tex_notes

    def _libraries(self):
        """``{material: (map_Kd or None, mtl path)}`` from every mtllib, and notes."""
        root = self.root
        library, notes, seen = {}, [], set()
        for rest in dict.fromkeys(self.mtllibs):
            whole = os.fsdecode(rest)
            found = root.locate("mtllib", whole, self.src, fallbacks=True)
            names = [whole] if found.status == "found" else whole.split()
            for name in dict.fromkeys(names):
                ref = found if name == whole else root.locate("mtllib", name, self.src,
                                                              fallbacks=True)  # fmt: skip
                if ref.status == "outside":
                    root.record(ref)
                    why, hint = root.why_outside(ref)
                    notes.append(f"material library {why}: not read, texture sizes unknown"
                                 + (f" ({hint})" * bool(hint)))  # fmt: skip
                    continue
                if ref.status == "missing":
                    root.record(ref)
                    notes.append(f"material library {name!r} not found: texture sizes unknown")
                    continue
                if ref.path in seen:
                    continue
                seen.add(ref.path)
                try:
                    materials, others = _parse_mtl(ref.path)
                except (OSError, MeshFormatError) as err:  # the mesh is still fine
                    root.record(ref, "unreadable")
                    reason = err.strerror if isinstance(err, OSError) and err.strerror else err
                    notes.append(
                        f"material library {name!r} unreadable ({reason}): texture sizes unknown"
                    )
                    continue
                root.record(ref, "read")
                for mat, image in materials.items():
                    library.setdefault(mat, (image, ref.path))
                for kind, image in others:  # bump maps...: not read, but the asset's files
                    root.record(root.locate(kind, image, ref.path, fallbacks=True))
        return library, notes

    def _image_ref(self, material, image, mtl_path):
        """``(MaterialRef, note or None)`` of a material's ``map_Kd``."""
        if image is None:
            return MaterialRef(material), None
        root = self.root
        label = os.path.basename(image.replace("\\", "/")) or image
        ref = root.locate("map_Kd", image, mtl_path, fallbacks=True)
        if ref.status == "found":
            root.record(ref, "read")
            return MaterialRef(material, ref.path, label, ref.path, ref.path), None
        root.record(ref)
        if ref.status == "outside":
            why, hint = root.why_outside(ref)
            note = (f"texture image {why}: not read, texture size unknown"
                    + (f" ({hint})" * bool(hint)))  # fmt: skip
            return MaterialRef(material, ("outside", image), label, None, None), note
        path = ref.candidates[0] if ref.candidates else None
        return MaterialRef(material, ("missing", path or image), label, path, path), None


def obj_references(src, root: AssetRoot):
    """Record in ``root`` every file an OBJ references: each ``mtllib`` name (wherever the
    word stands, so a superset of what the reader follows) and the files its libraries
    inside the root name.  The OBJ is memory-mapped and searched, not parsed."""
    import mmap

    fh, size = open_input(src)
    with fh:
        if size == 0:
            return
        mm = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    try:
        rests, at = [], mm.find(b"mtllib")
        while at >= 0:
            end = at
            while True:  # the logical line: ``\`` continuations joined, as the reader does
                end = mm.find(b"\n", end)
                if end < 0:
                    end = len(mm)
                    break
                if not mm[max(at, end - 2) : end].rstrip(b"\r").endswith(b"\\"):
                    break
                end += 1
            text = re.sub(rb"\\\r?\n", b" ", mm[at + 6 : end])
            rests.append(_COMMENT_RE.sub(b"", text).strip())
            at = mm.find(b"mtllib", end)
    finally:
        mm.close()
    reader = _ObjReader(b"", src, root=root)
    reader.mtllibs = [r for r in dict.fromkeys(rests) if r]
    library, _ = reader._libraries()
    for image, mtl_path in library.values():
        if image is not None:
            root.record(root.locate("map_Kd", image, mtl_path, fallbacks=True))


def _plural(what):
    return "vertices" if what == "vertex" else f"{what}s"


def _parse_mtl(path):
    """``({material: map_Kd file name or None}, [(statement, file name)])`` of one MTL file:
    the second list holds the other files it names (``map_Ks``, ``bump``, ``disp``...)."""
    data = read_bytes(path, text="MTL")
    if data.startswith(_BOM):
        data = data[3:]
    data = re.sub(rb"\\\r?\n", b" ", data)
    out: dict[str, str | None] = {}
    others: list[tuple[str, str]] = []
    current = None
    for line in data.splitlines():
        words = _COMMENT_RE.sub(b"", line).strip().split(None, 1)
        if not words:
            continue
        key, rest = words[0].lower(), (words[1] if len(words) > 1 else b"")
        if key == b"newmtl":
            current = rest.strip().decode("utf-8", "replace")
            out.setdefault(current, None)
        elif key == b"map_kd" and current is not None:
            out[current] = _map_file_name(rest)
        elif key.startswith(b"map_") or key in _MTL_FILE_STATEMENTS:
            name = _map_file_name(rest)
            if name:
                others.append((os.fsdecode(words[0]), name))
    return out, others


#: MTL statements besides ``map_*`` whose argument is a file
_MTL_FILE_STATEMENTS = {b"bump", b"disp", b"decal", b"refl", b"norm"}


def _map_file_name(rest: bytes) -> str | None:
    """The file name of a ``map_Kd`` statement, after its options.

    Examples
    --------
    >>> _map_file_name(b"-s 1 1 1 -o 0 0 -bm 0.5 my texture.png")
    'my texture.png'
    """
    tokens = list(re.finditer(rb"\S+", rest))
    i = 0
    while i < len(tokens) and tokens[i].group().lower() in _MAP_OPTIONS:
        n = _MAP_OPTIONS[tokens[i].group().lower()]
        i += 1
        if n > 0:
            i += n
        else:
            for _ in range(-n):
                if i < len(tokens) - 1 and _FLOAT_RE.fullmatch(tokens[i].group()):
                    i += 1
    if i >= len(tokens):
        return None
    return os.fsdecode(rest[tokens[i].start() :].strip())


# --------------------------------------------------------------------------- writer


def _write_lines(fh, fmt, rows, batch=1 << 16):
    for i in range(0, len(rows), batch):
        fh.write("".join([fmt % tuple(r) for r in rows[i : i + batch]]).encode())


def save_obj(mesh: UVMesh, path, *, stage=None) -> str:
    """Write ``mesh`` as OBJ plus an MTL next to it, atomically (both files or neither).

    ``v`` and ``vt`` are written separately indexed and exactly (shortest
    round-trip decimal), faces keep their order, one ``usemtl`` per run of faces
    on the same texture; the MTL names each texture and its image (relative
    to the OBJ's folder) where known.
    """
    path = os.path.abspath(os.fspath(path))
    folder = os.path.dirname(path)
    mtl_path = os.path.splitext(path)[0] + ".mtl"

    def write_mtl(fh):
        fh.write(b"# written by sampeff\n")
        for tex in mesh.textures:
            fh.write(f"\nnewmtl {tex.name}\n".encode())
            if tex.image:
                try:
                    image = os.path.relpath(os.path.abspath(tex.image), folder)
                except ValueError:  # another drive
                    image = os.path.abspath(tex.image)
                fh.write(f"map_Kd {image}\n".encode())

    def write_obj(fh):
        fh.write(f"# written by sampeff\nmtllib {os.path.basename(mtl_path)}\n".encode())
        _write_lines(fh, "v %r %r %r\n", mesh.vertices.tolist())
        _write_lines(fh, "vt %r %r\n", mesh.uv.tolist())
        corners = np.stack([mesh.faces + 1, mesh.uv_faces + 1], axis=2).reshape(-1, 6)
        change = np.flatnonzero(np.diff(mesh.face_texture)) + 1
        for lo, hi in zip(np.r_[0, change].tolist(), np.r_[change, mesh.n_faces].tolist()):
            fh.write(f"usemtl {mesh.textures[mesh.face_texture[lo]].name}\n".encode())
            _write_lines(fh, "f %d/%d %d/%d %d/%d\n", corners[lo:hi].tolist())

    writers = [(mtl_path, write_mtl), (path, write_obj)]
    if stage is not None:  # the caller writes them, with its other outputs (write_staged)
        stage.extend(writers)
        return path
    write_staged(writers)
    return path
