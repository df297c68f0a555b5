"""Exception and warning classes of sampeff.

Every error a user can cause derives from :class:`SampeffError`; its message
names the file or argument, the element and the index at fault.  A missing
file stays :class:`FileNotFoundError`.
"""

__all__ = [
    "DegenerateMeshError",
    "GeometryMismatchError",
    "InvalidMeshError",
    "InvalidOptionError",
    "MeshFormatError",
    "MethodFailedError",
    "MissingUVError",
    "SampeffError",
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


class SampeffWarning(UserWarning):
    """Degenerate faces, excluded faces and other findings in non-strict mode."""
