"""sampeff for Blender: the texels a UV layout needs, where artists unwrap.

A panel in the 3D viewport's and the UV editor's sidebar (N) scores the
active object's active UV map with sampeff (exact lattice stretch Γ,
requirements, efficiencies, densities, charts, fold-overs and the texture
size a target density needs), paints a heatmap of texel density on the mesh,
selects the worst faces and, with a sampeff that has ``optimize``, rescales
the charts into a new UV map.

This package is the add-on as Blender loads it (``bl_ext.<repo>.sampeff_blender``
once installed); it imports ``bpy`` and never imports sampeff at load time, so
that it loads, and offers to install sampeff, where sampeff is missing.
"""

from . import library, operators, panels, preferences, properties

_MODULES = (preferences, properties, operators, panels)


def register():
    library.add_site_packages()
    for module in _MODULES:
        module.register()


def unregister():
    for module in reversed(_MODULES):
        module.unregister()
