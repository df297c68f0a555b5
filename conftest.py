import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent
#: folders that need Blender's ``bpy`` module: collected only when named on the command line
#: (``pytest tests/blender sampeff/blender/addon``, in the venv of README's "Blender" section),
#: never by the default suite
BLENDER_ONLY = (ROOT / "tests" / "blender", ROOT / "sampeff" / "blender" / "addon")


def _named(folder, config):
    for arg in config.args:
        path = Path(arg.split("::", 1)[0]).resolve()
        if path == folder or folder in path.parents:
            return True
    return False


def pytest_configure(config):
    """Blender's user folders (preferences, extensions) go to a temporary folder, set before
    ``bpy`` is first imported, so that the add-on's tests never touch the user's Blender."""
    named = any(_named(folder, config) for folder in BLENDER_ONLY)
    if named and "BLENDER_USER_RESOURCES" not in os.environ:
        folder = tempfile.mkdtemp(prefix="sampeff-blender-user-")
        os.environ["BLENDER_USER_RESOURCES"] = folder
        config.add_cleanup(lambda: shutil.rmtree(folder, ignore_errors=True))


def pytest_ignore_collect(collection_path, config):
    for folder in BLENDER_ONLY:
        if collection_path == folder or folder in collection_path.parents:
            return None if _named(folder, config) else True
    return None


@pytest.fixture(autouse=True)
def _doctest_namespace(doctest_namespace):
    doctest_namespace["np"] = np
