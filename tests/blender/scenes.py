"""Scenes of the add-on's tests: meshes with known UV layouts, materials with images."""

import os
import shutil
import sys

import bpy
import numpy as np

from sampeff.blender import ADDON_ID

#: the add-on's module once installed into the user repository
MODULE = f"bl_ext.user_default.{ADDON_ID}"


def clear_scene():
    """Remove every object, mesh, material and image; reset the panel's settings."""
    for collection in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.images):
        for item in list(collection):
            collection.remove(item)
    settings = bpy.context.scene.sampeff
    for name in [prop.identifier for prop in settings.bl_rna.properties]:
        if name not in ("rna_type", "name"):
            settings.property_unset(name)
    prefs = bpy.context.preferences.addons[MODULE].preferences
    for name in ("use", "command", "install_source", "pip_options"):
        prefs.property_unset(name)


def image_material(name, size, *, folder=None):
    """A material whose Principled BSDF Base Color is an image of ``size`` (saved in
    ``folder`` as ``<name>.png`` when given, else a generated image)."""
    image = bpy.data.images.new(f"{name}_image", *size)
    if folder is not None:
        image.filepath_raw = os.path.join(os.fspath(folder), f"{name}.png")
        image.file_format = "PNG"
        image.save()
    material = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):  # later ones always use nodes
        material.use_nodes = True
    tree = material.node_tree
    bsdf = next(n for n in tree.nodes if n.type == "BSDF_PRINCIPLED")
    node = tree.nodes.new("ShaderNodeTexImage")
    node.image = image
    tree.links.new(node.outputs["Color"], bsdf.inputs["Base Color"])
    return material


def mesh_object(name, vertices, polygons, loop_uv, *, materials=(), material_index=None):
    """A linked, active, selected mesh object from plain lists; ``loop_uv`` per corner in
    polygon order (None: no UV map)."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(map(float, v)) for v in vertices], [], [tuple(p) for p in polygons])
    if loop_uv is not None:
        layer = mesh.uv_layers.new(name="UVMap")
        layer.data.foreach_set("uv", np.asarray(loop_uv, dtype=np.float32).ravel())
    for material in materials:
        mesh.materials.append(material)
    if material_index is not None:
        mesh.polygons.foreach_set("material_index", np.asarray(material_index, dtype=np.int32))
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return obj


def quad(uv, *, name="quad", **kwargs):
    """The unit square as one quad, its corners' UVs given in order (0,0) (1,0) (1,1) (0,1)."""
    return mesh_object(name, [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], [(0, 1, 2, 3)], uv,
                       **kwargs)  # fmt: skip


def preferences():
    return bpy.context.preferences.addons[MODULE].preferences


def command_path():
    """The ``sampeff`` command of this environment (beside its Python)."""
    return shutil.which("sampeff", path=os.path.dirname(sys.executable))
