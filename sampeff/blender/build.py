"""Build the Blender add-on: one zip that Blender 4.2 and later install from disk.

The zip is a Blender *extension* (``blender_manifest.toml`` at its root, the
add-on's ``__init__.py`` beside it), the packaging Blender 4.2 introduced;
Preferences → Add-ons → Install from Disk accepts it, and so does
``bpy.ops.extensions.package_install_files``.  Legacy ``bl_info`` add-ons are
still accepted by 4.2+, but only as a fallback and not for 5.x's new add-ons
list, so the zip carries no ``bl_info``.

Inside:

- the add-on's modules (``sampeff/blender/addon/*.py``);
- ``_build.py``: the sampeff version and the name of the bundled wheel;
- ``_colormaps.py``: the 256-entry colour maps of ``sampeff show``
  (matplotlib's viridis and cividis), so the heatmap matches its pictures
  without matplotlib in Blender;
- ``dist/sampeff-<version>-py3-none-any.whl``: this sampeff as a wheel, which
  the add-on's "Install sampeff into Blender's Python" button installs with
  Blender's own pip (its dependencies come from the package index).

The zip is written atomically and is reproducible: the same sources give
the same bytes.
"""

from __future__ import annotations

import base64
import hashlib
import importlib
import importlib.metadata
import io
import os
import zipfile
from pathlib import Path

__all__ = [
    "ADDON_ID",
    "BLENDER_VERSION_MIN",
    "addon_files",
    "addon_zip_bytes",
    "build_addon",
    "manifest_text",
    "wheel_bytes",
    "wheel_name",
]

#: the extension's id: Blender imports the add-on as ``bl_ext.<repository>.sampeff_blender``
ADDON_ID = "sampeff_blender"
#: the oldest Blender the add-on installs into (the first with extensions)
BLENDER_VERSION_MIN = "4.2.0"
#: the packages the wheel holds: the library and the paper's spherical maps
_WHEEL_PACKAGES = ("sampeff", "sphere")
#: every zip entry gets this time stamp, so that builds are reproducible
_EPOCH = (1980, 1, 1, 0, 0, 0)
#: the colour maps the heatmap uses, by sampeff.viz.render's metric names
_COLORMAPS = ("viridis", "cividis")
_ADDON_SOURCES = Path(__file__).resolve().parent / "addon"


def manifest_text(version: str) -> str:
    """``blender_manifest.toml`` of the add-on for sampeff ``version``.

    Examples
    --------
    >>> print(manifest_text("0.1.0").splitlines()[1])
    id = "sampeff_blender"
    """
    return f'''schema_version = "1.0.0"
id = "{ADDON_ID}"
version = "{version}"
name = "sampeff"
tagline = "Texels a UV layout needs: lattice stretch, heatmap, fixes"
maintainer = "sampeff developers"
type = "add-on"
blender_version_min = "{BLENDER_VERSION_MIN}"
license = ["SPDX:MIT"]
tags = ["UV", "Mesh"]

[permissions]
network = "Install sampeff and its dependencies with pip"
files = "Export a temporary mesh for the sampeff command"
'''


def wheel_name(version: str) -> str:
    """File name of sampeff's wheel: pure Python, any platform.

    Examples
    --------
    >>> wheel_name("0.1.0")
    'sampeff-0.1.0-py3-none-any.whl'
    """
    return f"sampeff-{version}-py3-none-any.whl"


def _distribution():
    try:
        return importlib.metadata.distribution("sampeff")
    except importlib.metadata.PackageNotFoundError:
        raise RuntimeError(
            "sampeff is not installed as a distribution (pip install -e .): the add-on's "
            "wheel takes its metadata (version, dependencies) from it"
        ) from None


def _package_files(package):
    """``(archive name, path)`` of every source file of an importable package, sorted."""
    root = Path(importlib.import_module(package).__file__).resolve().parent
    out = []
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root.parent)
        if path.is_dir() or "__pycache__" in rel.parts:
            continue
        if path.suffix in (".py", ".typed"):
            out.append((rel.as_posix(), path))
    return out


def _zip(entries) -> bytes:
    """A deflated zip of ``(name, bytes)`` entries with fixed time stamps."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in entries:
            info = zipfile.ZipInfo(name, date_time=_EPOCH)
            info.external_attr = 0o644 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, data)
    return buf.getvalue()


def wheel_bytes() -> tuple[str, bytes]:
    """``(file name, bytes)`` of a wheel of the installed sampeff (and ``sphere``).

    The files are the packages' sources; ``METADATA`` and ``entry_points.txt``
    are those of the installed distribution, so the wheel asks for the same
    dependencies and installs the same ``sampeff`` command.

    Raises
    ------
    RuntimeError
        sampeff is importable but not installed as a distribution.
    """
    dist = _distribution()
    version = dist.version
    info_dir = f"sampeff-{version}.dist-info"
    entries = []
    for package in _WHEEL_PACKAGES:
        entries += [(name, path.read_bytes()) for name, path in _package_files(package)]
    wheel_meta = (
        "Wheel-Version: 1.0\nGenerator: sampeff.blender\nRoot-Is-Purelib: true\n"
        "Tag: py3-none-any\n"
    )
    # a source checkout's sampeff.egg-info, found first from its folder, has PKG-INFO: the same
    # core metadata under another name
    metadata = dist.read_text("METADATA") or dist.read_text("PKG-INFO") or ""
    entries.append((f"{info_dir}/METADATA", metadata.encode()))
    entries.append((f"{info_dir}/WHEEL", wheel_meta.encode()))
    scripts = dist.read_text("entry_points.txt")
    if scripts:
        entries.append((f"{info_dir}/entry_points.txt", scripts.encode()))
    entries.append((f"{info_dir}/top_level.txt", "\n".join(_WHEEL_PACKAGES).encode() + b"\n"))
    record = []
    for name, data in entries:
        digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
        record.append(f"{name},sha256={digest},{len(data)}")
    record.append(f"{info_dir}/RECORD,,")
    entries.append((f"{info_dir}/RECORD", ("\n".join(record) + "\n").encode()))
    return wheel_name(version), _zip(entries)


def _colormaps_source() -> str:
    import matplotlib

    lines = [
        '"""The colour maps of ``sampeff show``, 256 sRGB entries each (written by the add-on',
        "builder from matplotlib, so that Blender needs no matplotlib).",
        '"""',
        "",
        "COLORMAPS = {",
    ]
    for name in _COLORMAPS:
        rgb = matplotlib.colormaps[name].resampled(256)(range(256))
        lines.append(f"    {name!r}: (")
        for r, g, b, _ in rgb:
            lines.append(f"        ({float(r)!r}, {float(g)!r}, {float(b)!r}),")
        lines.append("    ),")
    lines.append("}")
    return "\n".join(lines) + "\n"


def addon_files() -> list[tuple[str, bytes]]:
    """``(name in the zip, bytes)`` of every file of the add-on, in zip order.

    Examples
    --------
    >>> names = [name for name, _ in addon_files()]
    >>> names[0], "__init__.py" in names, names[-1].startswith("dist/sampeff-")
    ('blender_manifest.toml', True, True)
    """
    dist = _distribution()
    version = dist.version
    wheel, wheel_data = wheel_bytes()
    files = [("blender_manifest.toml", manifest_text(version).encode())]
    for path in sorted(_ADDON_SOURCES.glob("*.py")):
        files.append((path.name, path.read_bytes()))
    build_info = (
        '"""What the add-on was built from (written by ``sampeff blender-addon``)."""\n\n'
        f"SAMPEFF_VERSION = {version!r}\n"
        f"WHEEL = {'dist/' + wheel!r}\n"
    )
    files.append(("_build.py", build_info.encode()))
    files.append(("_colormaps.py", _colormaps_source().encode()))
    files.append((f"dist/{wheel}", wheel_data))
    return files


def addon_zip_bytes() -> bytes:
    """The add-on zip, as bytes (see :func:`build_addon`)."""
    return _zip(addon_files())


def build_addon(path) -> str:
    """Write the add-on zip to ``path``, atomically; return its absolute path.

    Parameters
    ----------
    path : str or os.PathLike
        The zip to write; its folder must exist.

    Returns
    -------
    str

    Raises
    ------
    OSError
        The zip could not be written (the previous file, if any, is kept).
    RuntimeError
        sampeff is not installed as a distribution.
    """
    from ..io import write_atomic

    return write_atomic(os.fspath(path), addon_zip_bytes())
