"""The Blender add-on: sampeff's scores, a heatmap and the chart-scale fix inside Blender.

``addon/`` holds the add-on's sources, which import ``bpy`` and run inside
Blender (they are not imported here); :mod:`~sampeff.blender.build` packs them
with a wheel of this sampeff into the zip Blender installs::

    sampeff blender-addon -o sampeff_blender.zip
    python -m sampeff.blender build -o sampeff_blender.zip
"""

from .build import ADDON_ID, BLENDER_VERSION_MIN, addon_files, build_addon

__all__ = ["ADDON_ID", "BLENDER_VERSION_MIN", "addon_files", "build_addon"]
