"""Exception and warning classes of sampeff.

Every error a user can cause derives from :class:`SampeffError`; its message
names the file or argument, the element and the index at fault.  A missing
file stays :class:`FileNotFoundError`.
"""

__all__ = [
    "SampeffError",
    "InvalidMeshError",
    "MissingUVError",
    "DegenerateMeshError",
    "MeshFormatError",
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
