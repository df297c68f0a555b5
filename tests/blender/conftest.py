"""Fixtures of the Blender add-on's tests: headless ``bpy`` with the built add-on installed.

These tests need the ``bpy`` module (``pip install -e '.[test,blender]'``, Python 3.11)
and run only when named: ``pytest tests/blender sampeff/blender/addon``.  Blender's
user folders (preferences, extensions) go to a temporary folder, set before ``bpy``
is imported (here, or by the root conftest for the add-on's doctests), so nothing of
the user's Blender is read or changed.
"""

import os
import shutil
import sys
import tempfile

if not os.environ.get("BLENDER_USER_RESOURCES"):
    _USER = tempfile.mkdtemp(prefix="sampeff-blender-user-")
    os.environ["BLENDER_USER_RESOURCES"] = _USER
else:
    _USER = None

import bpy  # after the user folder is set
import pytest
from scenes import MODULE, clear_scene

from sampeff.blender import build_addon


def pytest_sessionfinish(session, exitstatus):
    if _USER is not None:
        shutil.rmtree(_USER, ignore_errors=True)


@pytest.fixture(scope="session")
def addon_zip(tmp_path_factory):
    return build_addon(tmp_path_factory.mktemp("addon") / "sampeff_blender.zip")


@pytest.fixture(scope="session")
def addon(addon_zip):
    """The add-on, installed from its zip as a user would (Install from Disk) and enabled."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.extensions.package_install_files(
        filepath=addon_zip, repo="user_default", enable_on_install=True
    )
    assert result == {"FINISHED"}
    assert MODULE in bpy.context.preferences.addons
    yield sys.modules[MODULE]


@pytest.fixture
def scene(addon):
    clear_scene()
    yield bpy.context.scene
    if bpy.context.object is not None and bpy.context.object.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")
    clear_scene()
