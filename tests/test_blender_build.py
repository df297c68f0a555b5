"""The Blender add-on's zip, without Blender: what the builder puts in it, and its command.

The add-on itself runs in tests/blender (with the ``bpy`` module).
"""

import ast
import email.parser
import hashlib
import importlib.metadata
import io
import subprocess
import sys
import zipfile
from base64 import urlsafe_b64encode
from pathlib import Path

import pytest

from sampeff.blender import ADDON_ID, BLENDER_VERSION_MIN, addon_files, build_addon
from sampeff.blender.build import addon_zip_bytes, manifest_text, wheel_bytes
from sampeff.cli import EXIT_OK, EXIT_USAGE, main

ADDON_SOURCES = Path(__file__).resolve().parent.parent / "sampeff" / "blender" / "addon"
VERSION = importlib.metadata.version("sampeff")


def constants(source):
    """The constants a generated module assigns (it holds literals only)."""
    tree = ast.parse(source)
    return {node.targets[0].id: ast.literal_eval(node.value)
            for node in tree.body if isinstance(node, ast.Assign)}  # fmt: skip


@pytest.fixture(scope="module")
def files():
    return dict(addon_files())


def test_zip_holds_the_manifest_the_sources_and_the_wheel(files):
    sources = sorted(p.name for p in ADDON_SOURCES.glob("*.py"))
    assert sorted(files) == sorted(
        ["blender_manifest.toml", "_build.py", "_colormaps.py",
         f"dist/sampeff-{VERSION}-py3-none-any.whl", *sources]
    )  # fmt: skip
    for name in sources:  # the sources as they are
        assert files[name] == (ADDON_SOURCES / name).read_bytes()
    assert "__init__.py" in sources
    build = constants(files["_build.py"])
    assert build["SAMPEFF_VERSION"] == VERSION
    assert build["WHEEL"] == f"dist/sampeff-{VERSION}-py3-none-any.whl"


def test_manifest_fields():
    text = manifest_text("1.2.3")
    lines = dict(
        line.split(" = ", 1) for line in text.splitlines() if " = " in line
    )  # flat TOML: key = value
    assert lines["id"] == f'"{ADDON_ID}"'
    assert lines["version"] == '"1.2.3"'
    assert lines["type"] == '"add-on"'
    assert lines["blender_version_min"] == f'"{BLENDER_VERSION_MIN}"' == '"4.2.0"'
    assert lines["license"] == '["SPDX:MIT"]'
    assert "[permissions]" in text.splitlines()
    # Blender's strict validator: taglines and permission reasons of at most 64 characters
    for key in ("tagline", "network", "files"):
        assert 0 < len(lines[key].strip('"')) <= 64, key


def test_colormaps_are_matplotlibs(files):
    import matplotlib

    for name in ("viridis", "cividis"):
        lut = constants(files["_colormaps.py"])["COLORMAPS"][name]
        expected = matplotlib.colormaps[name](range(256))[:, :3].tolist()
        assert [list(rgb) for rgb in lut] == expected


def test_wheel_is_installable_metadata_and_every_module(files):
    name = f"dist/sampeff-{VERSION}-py3-none-any.whl"
    wheel = zipfile.ZipFile(io.BytesIO(files[name]))
    names = set(wheel.namelist())
    info = f"sampeff-{VERSION}.dist-info"
    # every module of both packages, subpackages included (a plain setuptools package list
    # once left sampeff.io out)
    root = ADDON_SOURCES.parent.parent.parent
    for package in ("sampeff", "sphere"):
        for path in (root / package).rglob("*.py"):
            if "__pycache__" not in path.parts:
                assert path.relative_to(root).as_posix() in names
    assert "sampeff/io/_obj.py" in names and "sampeff/blender/addon/meshdata.py" in names
    assert not any("__pycache__" in n or n.endswith((".pyc", ".nbi", ".nbc")) for n in names)
    metadata = email.parser.Parser().parsestr(wheel.read(f"{info}/METADATA").decode())
    assert metadata["Name"] == "sampeff" and metadata["Version"] == VERSION
    assert set(metadata.get_all("Requires-Dist")) == set(importlib.metadata.requires("sampeff"))
    assert "sampeff = sampeff.cli:main" in wheel.read(f"{info}/entry_points.txt").decode()
    wheel_meta = wheel.read(f"{info}/WHEEL").decode()
    assert "Root-Is-Purelib: true" in wheel_meta and "Tag: py3-none-any" in wheel_meta
    # RECORD: every other file, with its sha256 and size
    record = {}
    for line in wheel.read(f"{info}/RECORD").decode().splitlines():
        path, digest, size = line.rsplit(",", 2)
        record[path] = (digest, size)
    assert set(record) == names
    for path in names - {f"{info}/RECORD"}:
        data = wheel.read(path)
        digest = urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
        assert record[path] == (f"sha256={digest}", str(len(data)))


def test_builds_are_reproducible():
    assert addon_zip_bytes() == addon_zip_bytes()
    assert wheel_bytes() == wheel_bytes()


def test_build_addon_writes_the_zip(tmp_path, files):
    path = build_addon(tmp_path / "a.zip")
    assert path == str(tmp_path / "a.zip")
    with zipfile.ZipFile(path) as zf:
        assert zf.namelist() == list(files)  # the manifest first
        assert zf.testzip() is None


def test_command_builds_the_zip(tmp_path, capsys):
    out = tmp_path / "sampeff_blender.zip"
    assert main(["blender-addon", "-o", str(out)]) == EXIT_OK
    printed = capsys.readouterr().out
    assert printed.startswith(f"{out}: Blender add-on, ") and "files" in printed
    assert zipfile.ZipFile(out).read("blender_manifest.toml") == manifest_text(VERSION).encode()


@pytest.mark.parametrize(
    ("output", "message"),
    [("addon.tar", "expected a .zip path"), ("missing/addon.zip", "does not exist")],
)
def test_command_refuses_bad_outputs(tmp_path, capsys, output, message):
    assert main(["blender-addon", "-o", str(tmp_path / output)]) == EXIT_USAGE
    assert message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_command_refuses_a_folder(tmp_path, capsys):
    folder = tmp_path / "x.zip"
    folder.mkdir()
    assert main(["blender-addon", "-o", str(folder)]) == EXIT_USAGE
    assert "is a directory" in capsys.readouterr().err


def test_python_m_sampeff_blender_build(tmp_path):
    out = tmp_path / "b.zip"
    proc = subprocess.run(
        [sys.executable, "-m", "sampeff.blender", "build", "-o", str(out)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert zipfile.ZipFile(out).read("blender_manifest.toml") == manifest_text(VERSION).encode()
    help_text = subprocess.run(
        [sys.executable, "-m", "sampeff", "--help"], capture_output=True, text=True, check=False
    ).stdout
    assert "blender-addon" in help_text
