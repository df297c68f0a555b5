"""The add-on as Blender sees it: the zip installs from disk, registers and unregisters."""

import json
import os
import subprocess
import sys
import textwrap
import zipfile

import addon_utils
import bpy
from scenes import MODULE

from sampeff.blender import ADDON_ID

OPERATORS = ("score", "heatmap", "select_worst", "optimize", "install")
PANELS = ("SAMPEFF_PT_view3d", "SAMPEFF_PT_uv")


def _registered():
    return {
        "operators": [hasattr(bpy.types, f"SAMPEFF_OT_{name}") for name in OPERATORS],
        "panels": [hasattr(bpy.types, name) for name in PANELS],
        "settings": hasattr(bpy.types.Scene, "sampeff"),
        "legend": hasattr(bpy.types.Object, "sampeff_legend"),
        "preferences": MODULE in bpy.context.preferences.addons,
    }


def test_enabled_add_on_registers_everything(addon):
    assert _registered() == {
        "operators": [True] * len(OPERATORS), "panels": [True] * len(PANELS),
        "settings": True, "legend": True, "preferences": True,
    }  # fmt: skip
    assert addon.__name__ == MODULE
    assert bpy.context.preferences.addons[MODULE].preferences.command == "sampeff"


def test_disable_unregisters_and_enable_registers_again(addon):
    addon_utils.disable(MODULE, default_set=True)
    try:
        assert _registered() == {
            "operators": [False] * len(OPERATORS), "panels": [False] * len(PANELS),
            "settings": False, "legend": False, "preferences": False,
        }  # fmt: skip
    finally:
        addon_utils.enable(MODULE, default_set=True)
    assert all(_registered()["operators"]) and _registered()["preferences"]


def test_panels_draw(scene, addon):
    """Both panels' draw code runs (on a scored object and on none) without an error."""
    from scenes import quad

    class Layout:  # records what draw() asks of a layout
        def __init__(self, log):
            self.log = log

        def __getattr__(self, name):
            def call(*args, **kwargs):
                self.log.append((name, args, kwargs.get("text")))
                return Layout(self.log)

            return call

        def __setattr__(self, name, value):
            object.__setattr__(self, name, value)

    panels = addon.panels
    log = []
    bpy.context.view_layer.objects.active = None
    panels.draw_panel(Layout(log), bpy.context)
    assert ("label", (), "Select a mesh object") in log
    quad([(0, 0), (1, 0), (1, 1), (0, 1)])
    assert bpy.ops.sampeff.score() == {"FINISHED"}
    log.clear()
    panels.draw_panel(Layout(log), bpy.context)
    labels = [text for name, _, text in log if name == "label"]
    assert "M_inf" in labels and "required_size_p99" in labels and "fold-overs" in labels


def test_manifest_passes_blenders_strict_validation(addon_zip):
    script = os.path.join(bpy.utils.system_resource("SCRIPTS"), "addons_core", "bl_pkg", "cli",
                          "blender_ext.py")  # fmt: skip
    proc = subprocess.run([sys.executable, script, "validate", addon_zip],
                          capture_output=True, text=True, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Success" in proc.stdout


def test_zip_is_an_extension_not_a_legacy_add_on(addon_zip):
    with zipfile.ZipFile(addon_zip) as zf:
        names = zf.namelist()
        assert names[0] == "blender_manifest.toml" and "__init__.py" in names
        assert not any(b"bl_info" in zf.read(n) for n in names if n.endswith(".py"))


def test_installs_from_disk_in_a_fresh_blender(addon_zip, tmp_path):
    """A new Blender (its own user folder) installs the zip, enables it and scores a cube."""
    script = textwrap.dedent(f"""
        import json, os, sys
        os.environ["BLENDER_USER_RESOURCES"] = {str(tmp_path / "user")!r}
        import bpy
        bpy.ops.wm.read_factory_settings(use_empty=True)
        result = bpy.ops.extensions.package_install_files(
            filepath={addon_zip!r}, repo="user_default", enable_on_install=True)
        bpy.ops.mesh.primitive_cube_add()
        scored = bpy.ops.sampeff.score()
        doc = json.loads(bpy.context.active_object["sampeff_scores"])
        print(json.dumps({{"install": sorted(result), "score": sorted(scored),
                          "enabled": {MODULE!r} in bpy.context.preferences.addons,
                          "folder": os.path.isdir(os.path.join(
                              {str(tmp_path / "user")!r}, "extensions", "user_default",
                              {ADDON_ID!r})),
                          "M_inf": doc["results"][0]["M_inf"]}}))
    """)
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env=env, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    # the default cube: faces of 2x2 world units, each a 0.25x0.25 square of the 1024²
    # texture (256² texels): Γ = 2/256 world units per texel, M_inf = 1024² Γ² = 64
    assert out == {"install": ["FINISHED"], "score": ["FINISHED"], "enabled": True,
                   "folder": True, "M_inf": 64.0}  # fmt: skip
