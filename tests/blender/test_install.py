"""The "Install sampeff into Blender's Python" button: Blender's pip, and what it says when
it cannot reach the package index.  No test downloads anything: the wheel inside the
add-on is installed without its dependencies, and the offline case asks a closed port of
this machine."""

import os
import shutil
import subprocess
import sys

import bpy
import pytest
from scenes import preferences


@pytest.fixture
def target(addon):
    path = addon.library.site_packages()
    shutil.rmtree(path, ignore_errors=True)
    yield path
    shutil.rmtree(path, ignore_errors=True)
    addon.library.forget()


def contents(path):
    return sorted(os.listdir(path)) if os.path.isdir(path) else []


def test_installs_the_wheel_inside_the_add_on(scene, addon, target, capsys):
    preferences().pip_options = "--isolated --no-index --no-deps"
    assert bpy.ops.sampeff.install() == {"FINISHED"}
    assert f"installed into {target}" in capsys.readouterr().out
    for name in ("sampeff/__init__.py", "sampeff/io/_obj.py", "sphere/__init__.py",
                 "sampeff-0.1.0.dist-info/METADATA", "bin/sampeff"):  # fmt: skip
        assert os.path.isfile(os.path.join(target, name)), name
    # the installed copy imports on its own (every subpackage is in the wheel)
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import sampeff, sampeff.io, "
            "sampeff.blender, sphere.cli; print(sampeff.__file__)")  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", code, target], capture_output=True,
                          text=True, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == os.path.join(target, "sampeff", "__init__.py")
    assert target in sys.path  # at the end: Blender's own numpy stays first
    assert sys.path.index(target) > sys.path.index(os.path.dirname(os.__file__))


def run_error():
    with pytest.raises(RuntimeError) as info:
        bpy.ops.sampeff.install()
    message = str(info.value)
    assert "Traceback" not in message
    return message


def test_offline_is_a_clear_message(scene, target):
    # a closed port of this machine stands for an unreachable index
    preferences().pip_options = ("--isolated --index-url http://127.0.0.1:9/simple "
                                 "--retries 1 --timeout 2")  # fmt: skip
    message = run_error()
    assert "could not reach the package index (offline?)" in message
    assert "--no-index --find-links FOLDER" in message  # what to do instead
    assert contents(target) == []  # nothing half-installed


def test_a_missing_dependency_is_named(scene, target):
    preferences().pip_options = "--isolated --no-index"  # the wheel, but not its dependencies
    message = run_error()
    assert "pip found no versions of sampeff's dependencies that fit" in message
    assert "sampeff 0.1.0 depends on numpy>=1.24" in message
    assert contents(target) == []


def test_a_bad_package_source_is_named(scene, target, tmp_path):
    preferences().install_source = str(tmp_path / "no-such-sampeff")
    message = run_error()
    assert message.startswith("Error: pip failed: ") and "no-such-sampeff" in message
