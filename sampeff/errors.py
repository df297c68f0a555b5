"""Exception and warning classes of sampeff, and the escaping of what messages quote.

Every error a user can cause derives from :class:`SampeffError`; its message
names the file or argument, the element and the index at fault.  A missing
file stays :class:`FileNotFoundError`.
"""

import re

__all__ = [
    "exit_signal",
    "printable",
    "error_entry",
    "error_message",
    "SampeffError",
    "InvalidMeshError",
    "MissingUVError",
    "DegenerateMeshError",
    "MeshFormatError",
    "OutsideRootError",
    "MethodFailedError",
    "InvalidOptionError",
    "GeometryMismatchError",
    "TooLargeError",
    "OutOfMemoryError",
    "SampeffWarning",
]


class SampeffError(Exception):
    """Base class of every error sampeff raises on bad input."""

    #: stable machine-readable code used in JSON error reports
    code = "error"


class InvalidMeshError(SampeffError, ValueError):
    """Arrays of the wrong shape or dtype, indices out of range, NaN or Inf values."""

    code = "invalid_mesh"


class MissingUVError(InvalidMeshError):
    """The mesh has no texture coordinates (nothing to score)."""

    code = "missing_uv"


class DegenerateMeshError(InvalidMeshError):
    """Every face is degenerate (zero 3D or UV area): there is nothing to score."""

    code = "degenerate_mesh"


class MeshFormatError(SampeffError, ValueError):
    """A file that cannot be read: unknown format, corrupt or truncated data."""

    code = "bad_format"


class OutsideRootError(MeshFormatError):
    """A file the mesh needs (a glTF buffer) lies outside the asset root: it is not read."""

    code = "outside_root"


class MethodFailedError(SampeffError, RuntimeError):
    """An unwrapping method failed or crashed its worker process."""

    code = "method_failed"


class InvalidOptionError(SampeffError, ValueError):
    """An unknown method, an unknown option or an option value of the wrong type."""

    code = "invalid_option"


class GeometryMismatchError(InvalidMeshError):
    """Layouts to be ranked against each other do not share the same geometry."""

    code = "geometry_mismatch"


class TooLargeError(SampeffError):
    """A file that instantiates more triangles than sampeff reads (``SAMPEFF_MAX_FACES``)."""

    code = "too_large"


class OutOfMemoryError(TooLargeError):
    """Loading, scoring or drawing a file ran out of memory (a MemoryError, made a clear error)."""

    code = "out_of_memory"


class SampeffWarning(UserWarning):
    """Degenerate faces, excluded faces and other findings in non-strict mode."""


#: what a message or a table cell must not print as is: C0 and C1 controls (newline, CR,
#: ESC...), DEL, Unicode line and paragraph separators, bidirectional overrides and marks
#: (text that reorders what follows it), and the lone surrogates that stand for the bytes
#: of a file name that is not UTF-8
_UNPRINTABLE = re.compile("[\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u2028\u2029"
                          "\u202a-\u202e\u2066-\u2069\ud800-\udfff]")
_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _escape(match):
    c = match.group()
    code = ord(c)
    if c in _NAMED:
        return _NAMED[c]
    if 0xDC80 <= code <= 0xDCFF:  # os.fsdecode's stand-in for the byte code - 0xDC00
        return f"\\x{code - 0xDC00:02x}"
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def exit_signal(code) -> str:
    """How a process killed by a signal (exit code ``code`` < 0) is told: the signal's name and
    number.

    Examples
    --------
    >>> exit_signal(-9)
    'SIGKILL, exit signal 9'
    """
    import signal

    try:
        name = signal.Signals(-code).name
    except ValueError:
        name = f"signal {-code}"
    return f"{name}, exit signal {-code}"


def printable(text) -> str:
    """``text`` with every control character escaped, for one line of a message or a cell.

    Newline, CR and tab become ``\\n``, ``\\r``, ``\\t``; other C0/C1 controls,
    DEL, U+2028/U+2029 and the bidirectional controls become ``\\xNN`` / ``\\uNNNN``;
    the bytes of a file name that is not UTF-8 (surrogate escapes) become ``\\xNN``.
    So a file named ``x\\nsampeff: ok.obj: PASSED`` stays on its line and forges none.
    Backslashes are left as they are (Windows paths stay legible): JSON output keeps the
    exact names.

    Examples
    --------
    >>> printable("x\\nsampeff: ok.obj: PASSED")
    'x\\\\nsampeff: ok.obj: PASSED'
    >>> printable("bad\\udcffname\\x1b[2J.obj")
    'bad\\\\xffname\\\\x1b[2J.obj'
    """
    text = str(text)
    return _UNPRINTABLE.sub(_escape, text) if _UNPRINTABLE.search(text) else text


def error_entry(path, err):
    """The JSON error entry of ``err`` on ``path``: ``{"code", "path", "message"}``.

    ``code`` is the error's own (``SampeffError.code``), else ``not_found``,
    ``out_of_memory``, ``os_error`` or ``internal``.

    Examples
    --------
    >>> error_entry("a.obj", FileNotFoundError(2, "No such file or directory", "a.obj"))
    {'code': 'not_found', 'path': 'a.obj', 'message': 'a.obj: no such file or directory'}
    """
    if isinstance(err, FileNotFoundError):
        code = "not_found"
    elif isinstance(err, MemoryError):  # (drawing, writing: the library converts its own)
        code = "out_of_memory"
    elif isinstance(err, SampeffError):
        code = err.code
    elif isinstance(err, OSError):
        code = "os_error"
    else:
        code = "internal"
    return {"code": code, "path": str(path), "message": error_message(path, err)}


def error_message(path, err):
    """One line naming the file: ``path: what went wrong`` (control characters escaped)."""
    if isinstance(err, OSError) and err.strerror:
        return printable(f"{err.filename or path}: {err.strerror.lower()}")
    if isinstance(err, MemoryError):
        return printable(f"{path}: out of memory")
    name, text = str(path), str(err)
    # runs of white space in the message become one space (a multi-line library message),
    # but not in the file name, whose newlines or tabs are escaped
    parts = [re.sub(r"\s+", " ", part) for part in (text.split(name) if name else [text])]
    text = name.join(parts).strip()
    return printable(text if name in text else f"{name}: {text}")
