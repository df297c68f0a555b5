"""Pieces every loader and writer shares: file reading, texture domains, fan
triangulation and atomic writes."""

from __future__ import annotations

import io
import os
import stat
import tempfile
import threading
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import BinaryIO

import numpy as np

from ..errors import MeshFormatError, OutOfMemoryError, TooLargeError
from ..mesh import Texture

__all__ = [
    "MAX_FILE_BYTES", "MAX_FACES", "BYTES_PER_FACE", "BYTES_PER_VERTEX", "max_file_bytes",
    "max_faces", "memory_limit", "check_face_count", "out_of_memory", "read_bytes", "read_head",
    "write_atomic",
]  # fmt: skip


#: largest file sampeff reads, in bytes, unless the environment variable
#: ``SAMPEFF_MAX_FILE_BYTES`` says otherwise: parsing takes a few times the file's size
#: in memory, so a larger file is refused before any byte is read
MAX_FILE_BYTES = 4 << 30
#: bytes a text file's head and tail are checked for NUL before the whole file is read
_SNIFF = 1 << 16


def max_file_bytes() -> int:
    """:data:`MAX_FILE_BYTES`, or ``SAMPEFF_MAX_FILE_BYTES`` when that is set."""
    env = os.environ.get("SAMPEFF_MAX_FILE_BYTES", "").strip()
    if not env:
        return MAX_FILE_BYTES
    try:
        value = int(float(env))
    except (ValueError, OverflowError):
        raise MeshFormatError(
            f"SAMPEFF_MAX_FILE_BYTES: expected a number of bytes, got {env!r}"
        ) from None
    return value


#: most triangles a file may instantiate (glTF: over every node instance of every
#: primitive; OBJ, PLY: after fan triangulation) unless ``SAMPEFF_MAX_FACES`` says
#: otherwise; checked before the triangles are allocated
MAX_FACES = 100_000_000
#: memory loading and scoring take per triangle and per vertex at their peak (a 4M-triangle
#: OBJ: 704 MB; 10^7 instanced glTF triangles: 1.6 GB), for the estimate before allocating
BYTES_PER_FACE = 180
BYTES_PER_VERTEX = 100


def _env_count(name: str, default: int) -> int:
    env = os.environ.get(name, "").strip()
    if not env:
        return default
    try:
        value = int(float(env))
    except (ValueError, OverflowError):
        raise MeshFormatError(f"{name}: expected a number, got {env!r}") from None
    return value


def max_faces() -> int:
    """:data:`MAX_FACES`, or ``SAMPEFF_MAX_FACES`` when that is set."""
    return _env_count("SAMPEFF_MAX_FACES", MAX_FACES)


def memory_limit() -> tuple[int, str] | None:
    """``(bytes, what)``: the most memory this process can still get, by the tightest of
    its address-space limit (``ulimit -v``, less what it has mapped), a cgroup limit and the
    physical memory; None when none is known."""
    limits = []
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY:
            with open("/proc/self/statm") as fh:
                mapped = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
            limits.append((soft - mapped, f"an address-space limit of {_size(soft)}"))
    except (ImportError, OSError, ValueError, IndexError):
        pass
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(path) as fh:
                text = fh.read().strip()
        except OSError:
            continue
        if text.isdigit() and int(text) < 1 << 60:
            limits.append((int(text), f"a cgroup memory limit of {_size(int(text))}"))
        break
    try:
        physical = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
        limits.append((physical, f"{_size(physical)} of physical memory"))
    except (ValueError, OSError, AttributeError):
        pass
    return min(limits) if limits else None


def check_face_count(src: str, n_faces: int, what: str = "holds", n_vertices: int = 0) -> None:
    """Refuse a file past :func:`max_faces`, or whose estimated memory passes
    :func:`memory_limit`, before its triangles are allocated.

    ``what`` completes ``"<src>: the file <what> N triangles"`` (``"holds"``,
    ``"declares"``, ``"instantiates"``...).
    """
    cap = max_faces()
    need = n_faces * BYTES_PER_FACE + n_vertices * BYTES_PER_VERTEX
    if n_faces > cap:
        raise TooLargeError(
            f"{src}: the file {what} {n_faces:,} triangles, more than SAMPEFF_MAX_FACES="
            f"{cap} allows (scoring them takes about {_size(need)}); set SAMPEFF_MAX_FACES "
            "to read larger meshes"
        )
    limit = memory_limit() if need > 1 << 28 else None  # (256 MB: always there, never asked)
    if limit is not None and need > limit[0]:
        vertices = f" and {n_vertices:,} vertices" if n_vertices else ""
        raise TooLargeError(
            f"{src}: the file {what} {n_faces:,} triangles{vertices}: scoring them takes about "
            f"{_size(need)}, more than this process can have ({limit[1]})"
        )


def out_of_memory(src: str, stage: str, n_faces: int | None = None) -> OutOfMemoryError:
    """The clear error that stands for a MemoryError while ``stage`` (``"loading it"``...)."""
    what = "" if n_faces is None else (
        f"; the file instantiates {n_faces:,} triangles (scoring them takes about "
        f"{_size(n_faces * BYTES_PER_FACE)})"
    )  # fmt: skip
    return OutOfMemoryError(f"{src}: out of memory while {stage}{what}")


def _size(n: int) -> str:
    for unit, step in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= step:
            return f"{n / step:.1f} {unit}"
    return f"{n} bytes"


def _check_stat(path, st, limit=None) -> int:
    if stat.S_ISDIR(st.st_mode):
        raise MeshFormatError(f"{path}: is a directory, expected a mesh file")
    if not stat.S_ISREG(st.st_mode):
        raise MeshFormatError(
            f"{path}: expected a regular file, got a device, pipe or socket"
        )
    size = st.st_size if limit is None else min(st.st_size, limit)
    cap = max_file_bytes()
    if size > cap:
        raise MeshFormatError(
            f"{path}: expected at most {_size(cap)} (SAMPEFF_MAX_FILE_BYTES={cap}), got "
            f"{_size(size)} ({size} bytes); set SAMPEFF_MAX_FILE_BYTES to read larger files"
        )
    return size


def checked_size(path: str, limit=None) -> int:
    """Bytes to read from ``path``: a regular file within the size limit, or a clear error."""
    return _check_stat(path, os.stat(path), limit)  # FileNotFoundError... name the path


def open_input(path, limit=None) -> tuple[BinaryIO, int]:
    """``(binary file, bytes to read)`` of an input file: the one way sampeff opens one.

    Opened without blocking (a FIFO or a device put in a file's place after a
    check cannot stall the reader), then checked on the open file as
    :func:`checked_size` does: a regular file within the size limit.
    """
    path = os.fspath(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags)  # FileNotFoundError / PermissionError name the path
    try:
        size = _check_stat(path, os.fstat(fd), limit)
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb"), size
    except BaseException:
        os.close(fd)
        raise


def _nul_error(path, offset, text):
    return MeshFormatError(
        f"{path}: byte {offset}: expected a text {text} file, got binary data (a NUL byte)"
    )


def read_bytes(path, *, text=None, limit=None) -> bytes:
    """The whole file (or its first ``limit`` bytes), or a clear error.

    Parameters
    ----------
    path : str or os.PathLike
    text : str, optional
        Name of the text format the file must be (``"OBJ"``...): a NUL byte
        anywhere is an error.  The first and last 64 KiB are checked before
        the rest is read, so binary garbage or a sparse file fails at once.
    limit : int, optional
        Read at most this many bytes (containers that declare their length).

    Raises
    ------
    FileNotFoundError, PermissionError
        No such file, or no right to read it.
    MeshFormatError
        A directory, a device or pipe, a file larger than :func:`max_file_bytes`,
        or a NUL byte in a text file.
    """
    path = os.fspath(path)
    checked_size(path, limit)  # a directory or a pipe fails here, before it is opened
    fh, size = open_input(path, limit)
    with fh:
        if text is not None and size > 2 * _SNIFF:
            for at in (0, size - _SNIFF):
                fh.seek(at)
                nul = fh.read(_SNIFF).find(b"\0")
                if nul >= 0:
                    raise _nul_error(path, at + nul, text)
            fh.seek(0)
        data = fh.read(size) if limit is not None else fh.read()
    if text is not None:
        nul = data.find(b"\0")
        if nul >= 0:
            raise _nul_error(path, nul, text)
    return data


def read_head(path, n: int) -> bytes:
    """The first ``n`` bytes of a file (fewer if it is shorter), with the checks of
    :func:`read_bytes`."""
    path = os.fspath(path)
    checked_size(path, n)
    fh, _ = open_input(path, n)
    with fh:
        return fh.read(n)


# --------------------------------------------------------------------------- textures

_PIL_LOCK = threading.Lock()


def image_size(image, label) -> tuple[tuple[int, int] | None, str | None]:
    """``((W, H), None)`` from an image file path or its bytes; ``(None, note)`` if unreadable.

    Only the header is read.  Pillow's decompression-bomb limit is lifted for
    the call: a 16k texture is legitimate and its pixels are never decoded.
    """
    if image is None:
        return None, None
    if isinstance(image, str) and not os.path.isfile(image):
        where = repr(label) if os.path.basename(image) == label else f"{label!r} ({image})"
        return None, f"texture image {where} not found: texture size unknown"
    if isinstance(image, str):
        try:
            src, _ = open_input(image)
        except (OSError, MeshFormatError) as err:
            reason = err.strerror if isinstance(err, OSError) and err.strerror else err
            return None, f"texture image {label!r} unreadable ({reason}): texture size unknown"
        with src:
            return _image_header_size(src, label)
    return _image_header_size(io.BytesIO(image), label)


def _image_header_size(src, label):
    from PIL import Image, UnidentifiedImageError

    with _PIL_LOCK:
        limit, Image.MAX_IMAGE_PIXELS = Image.MAX_IMAGE_PIXELS, None
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                with Image.open(src) as im:
                    width, height = im.size
        except (OSError, UnidentifiedImageError, ValueError, SyntaxError) as err:
            return None, f"texture image {label!r} unreadable ({err}): texture size unknown"
        finally:
            Image.MAX_IMAGE_PIXELS = limit
    if width <= 0 or height <= 0:
        return None, f"texture image {label!r} has size {width}x{height}: texture size unknown"
    return (int(width), int(height)), None


@dataclass(frozen=True)
class MaterialRef:
    """What a loader knows about one material: the image it samples, if any.

    ``image_key`` identifies the image (materials with equal keys share one
    texture domain); ``image_source`` is a path or the image's bytes, for its size.
    """

    name: str
    image_key: object = None
    image_label: str | None = None
    image_path: str | None = None
    image_source: object = None


def group_textures(materials: Sequence[MaterialRef | None], *, name_by_image: bool):
    """Texture domains for the materials faces use, in order of first use.

    Parameters
    ----------
    materials : sequence of MaterialRef or None
        One entry per distinct material the faces use; ``None`` stands for faces
        without a material (they go to a texture named ``"default"``).
    name_by_image : bool
        Name image-backed domains after the image even when one material uses it
        (glTF, whose materials are often unnamed); otherwise after the material,
        and after the image only when several materials share it (OBJ).

    Returns
    -------
    textures : tuple of Texture
    index : (len(materials),) int32 array
        Texture of each material.
    notes : list of str

    Examples
    --------
    >>> a, b = MaterialRef("a", "img", "img.png"), MaterialRef("b", "img", "img.png")
    >>> tex, index, notes = group_textures([a, b, MaterialRef("plain"), None], name_by_image=False)
    >>> [(t.name, t.materials) for t in tex], index.tolist()
    ([('img.png', ('a', 'b')), ('plain', ('plain',)), ('default', ())], [0, 0, 1, 2])
    """
    groups: dict[object, list[int]] = {}
    for i, mat in enumerate(materials):
        if mat is None:
            key = ("default",)
        elif mat.image_key is None:
            key = ("material", i)
        else:
            key = ("image", mat.image_key)
        groups.setdefault(key, []).append(i)
    textures, notes = [], []
    index = np.empty(len(materials), dtype=np.int32)
    for t, (key, members) in enumerate(groups.items()):
        index[members] = t
        if key[0] == "default":
            textures.append(Texture("default"))
            continue
        mats = [materials[i] for i in members]
        names = tuple(dict.fromkeys(m.name for m in mats))
        first = mats[0]
        if key[0] == "material":
            textures.append(Texture(first.name, None, None, names))
            continue
        size, note = image_size(first.image_source, first.image_label)
        if note:
            notes.append(note)
        shared = name_by_image or len(names) > 1
        name = first.image_label if shared else first.name
        textures.append(Texture(name, first.image_path, size, names))
    return tuple(textures), index, notes


# --------------------------------------------------------------------------- polygons


def fan_triangles(corners_per_face):
    """Fan triangulation of polygons stored as consecutive corners.

    Parameters
    ----------
    corners_per_face : (n_faces,) int array
        At least 3 each; face ``i`` owns corners ``off[i] : off[i] + n[i]``.

    Returns
    -------
    tri_corners : (n_triangles, 3) int64 array
        Corner indices ``(c0, ck, ck+1)`` of each triangle.
    tri_face : (n_triangles,) int64 array
        The polygon each triangle comes from.

    Examples
    --------
    >>> tri, face = fan_triangles([3, 5])
    >>> tri.tolist(), face.tolist()
    ([[0, 1, 2], [3, 4, 5], [3, 5, 6], [3, 6, 7]], [0, 1, 1, 1])
    """
    n = np.asarray(corners_per_face, dtype=np.int64)
    if n.size and (n == 3).all():
        return np.arange(3 * n.size, dtype=np.int64).reshape(-1, 3), np.arange(n.size)
    offset = np.cumsum(n) - n
    n_tri = n - 2
    tri_face = np.repeat(np.arange(n.size), n_tri)
    k = np.arange(tri_face.size) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri) + 1
    first = offset[tri_face]
    return np.stack([first, first + k, first + k + 1], axis=1), tri_face


# --------------------------------------------------------------------------- face colours


def check_face_colors(face_colors, n_faces) -> np.ndarray:
    """Validate face colours; return them as ``(n_faces, 4)`` RGBA bytes.

    Parameters
    ----------
    face_colors : (n_faces, 3) or (n_faces, 4) float array
        sRGB(A) in [0, 1] (values outside are clipped); alpha defaults to 1.
    n_faces : int

    Raises
    ------
    ValueError
        Wrong shape, or a NaN / Inf value.

    Examples
    --------
    >>> check_face_colors([[1.0, 0.5, 0.0]], 1)
    array([[255, 128,   0, 255]], dtype=uint8)
    """
    c = np.asarray(face_colors, dtype=np.float64)
    if c.ndim != 2 or c.shape[0] != n_faces or c.shape[1] not in (3, 4):
        raise ValueError(
            f"face_colors: expected an array of shape ({n_faces}, 3) or ({n_faces}, 4), "
            f"got shape {c.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(c).all(axis=1))
    if bad.size:
        raise ValueError(f"face_colors[{bad[0]}] = {c[bad[0]].tolist()} is not finite")
    if c.shape[1] == 3:
        c = np.c_[c, np.ones(n_faces)]
    return np.round(np.clip(c, 0.0, 1.0) * 255.0).astype(np.uint8)


# --------------------------------------------------------------------------- atomic writes


class _Staged:
    """Temporary files in their targets' folders, renamed into place together."""

    def __init__(self):
        self._items: list[tuple[str, str]] = []

    def open(self, path) -> BinaryIO:
        path = os.path.abspath(os.fspath(path))
        folder, name = os.path.split(path)
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=folder)
        except OSError as err:  # name the file asked for, not the temporary one
            raise type(err)(err.errno, err.strerror, path) from None
        self._items.append((tmp, path))
        return os.fdopen(fd, "wb")

    def commit(self):
        umask = os.umask(0)
        os.umask(umask)
        for tmp, _ in self._items:
            os.chmod(tmp, 0o666 & ~umask)
        for tmp, path in self._items:
            try:
                os.replace(tmp, path)
            except OSError as err:
                raise type(err)(err.errno, err.strerror, path) from None
        self._items.clear()

    def discard(self):
        for tmp, _ in self._items:
            try:
                os.remove(tmp)
            except FileNotFoundError:
                pass
        self._items.clear()


def write_staged(writers: Sequence[tuple[object, Callable[[BinaryIO], None]]]):
    """Write several files atomically: all of them appear, or none (and no temp files).

    ``writers`` holds ``(path, callback)`` pairs; each callback writes one file
    to the binary file object it is given.  Files are renamed in the given order
    once every callback has succeeded.
    """
    staged = _Staged()
    try:
        for path, callback in writers:
            with staged.open(path) as fh:
                try:
                    callback(fh)
                    fh.flush()
                    os.fsync(fh.fileno())
                except OSError as err:  # disk full...: say which output, not the input
                    if err.filename is not None or err.errno is None:
                        raise
                    raise type(err)(err.errno, err.strerror, os.fspath(path)) from err
        staged.commit()
    except BaseException:
        staged.discard()
        raise


def write_atomic(path, data_or_callback) -> str:
    """Write a file atomically: readers see the old file or the whole new one, never a part.

    The data go to a temporary file in the target's folder, which is flushed,
    synced and then renamed over ``path`` (``os.replace``).  If anything fails
    the temporary file is removed and ``path`` is left as it was.

    Parameters
    ----------
    path : str or os.PathLike
        Target file; its folder must exist.
    data_or_callback : bytes, str or callable
        The content (``str`` is written as UTF-8), or ``callback(fh)`` that
        writes it to a binary file object.

    Returns
    -------
    path : str
        The absolute path written.

    Raises
    ------
    OSError
        The folder does not exist or is not writable; any error the callback
        raises propagates after clean-up.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "report.txt"
    >>> _ = write_atomic(out, "M_inf = 24\\n")
    >>> out.read_text()
    'M_inf = 24\\n'
    >>> def broken(fh):
    ...     fh.write(b"half a rep")
    ...     raise RuntimeError("disk on fire")
    >>> write_atomic(out, broken)
    Traceback (most recent call last):
    ...
    RuntimeError: disk on fire
    >>> out.read_text(), sorted(p.name for p in out.parent.iterdir())
    ('M_inf = 24\\n', ['report.txt'])
    """
    if isinstance(data_or_callback, str):
        data_or_callback = data_or_callback.encode("utf-8")
    if isinstance(data_or_callback, bytes | bytearray | memoryview):
        data = data_or_callback

        def callback(fh):
            fh.write(data)

    elif callable(data_or_callback):
        callback = data_or_callback
    else:
        raise TypeError(
            "data_or_callback: expected bytes, str or a callable, "
            f"got {type(data_or_callback).__name__}"
        )
    path = os.path.abspath(os.fspath(path))
    write_staged([(path, callback)])
    return path


def blank_png(width: int, height: int, *, grey: int = 128) -> bytes:
    """A PNG of ``width`` x ``height`` texels, all ``grey`` (a one-colour, 1-bit palette).

    Rows are compressed as they are made (1 bit a texel), so a 16384 x 16384
    image takes a fraction of a second, some 100 kB, and no full-size buffer;
    readers take its size from the header.

    Examples
    --------
    >>> from PIL import Image
    >>> im = Image.open(io.BytesIO(blank_png(300, 20)))
    >>> im.size, im.convert("L").getextrema()
    ((300, 20), (128, 128))
    """
    import struct
    import zlib

    width, height = int(width), int(height)
    if width <= 0 or height <= 0:
        raise ValueError(f"blank_png: expected a positive size, got {width}x{height}")

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    row = bytes(1 + (width + 7) // 8)  # filter type 0, then palette index 0 for every texel
    rows_per_block = max(1, (1 << 20) // len(row))
    z = zlib.compressobj(9)
    parts = [z.compress(row * min(rows_per_block, height - start))
             for start in range(0, height, rows_per_block)]  # fmt: skip
    parts.append(z.flush())
    header = struct.pack(">IIBBBBB", width, height, 1, 3, 0, 0, 0)  # 1-bit, palette
    return (
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"PLTE", bytes([grey] * 3))
        + chunk(b"IDAT", b"".join(parts)) + chunk(b"IEND", b"")
    )  # fmt: skip
