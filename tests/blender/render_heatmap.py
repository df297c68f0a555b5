"""The README's Blender picture: meshes/blob.obj's texel-density heatmap, rendered headless.

    .venv-blender/bin/python tests/blender/render_heatmap.py [-o meshes/blob-blender-heatmap.png]

Builds and installs the add-on into a temporary Blender user folder, imports the OBJ
with Blender's importer, runs ``bpy.ops.sampeff.heatmap()`` and renders two views with
Workbench (Solid shading, attribute colours: what the viewport shows), then adds the
panel's legend beside them with Pillow.  Prints the add-on's scores beside those of
``sampeff score`` on the file.
"""

import argparse
import io
import json
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "-o", "--output", default=str(ROOT / "meshes" / "blob-blender-heatmap.png")
    )
    parser.add_argument("--mesh", default=str(ROOT / "meshes" / "blob.obj"))
    parser.add_argument("--width", type=int, default=560, help="width of each view (pixels)")
    args = parser.parse_args(argv)
    user = tempfile.mkdtemp(prefix="sampeff-blender-user-")
    os.environ["BLENDER_USER_RESOURCES"] = user
    try:
        return _render(args, user)
    finally:
        shutil.rmtree(user, ignore_errors=True)


def _render(args, user):
    import bpy
    from PIL import Image, ImageDraw, ImageFont

    import sampeff
    from sampeff.blender import ADDON_ID, build_addon
    from sampeff.io import write_atomic

    bpy.ops.wm.read_factory_settings(use_empty=True)
    zip_path = build_addon(os.path.join(user, "sampeff_blender.zip"))
    bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default",
                                             enable_on_install=True)  # fmt: skip
    bpy.ops.wm.obj_import(filepath=args.mesh, forward_axis="Y", up_axis="Z")
    obj = bpy.context.selected_objects[0]
    bpy.context.view_layer.objects.active = obj
    assert bpy.ops.sampeff.heatmap(metric="density") == {"FINISHED"}
    ours = json.loads(obj["sampeff_scores"])["results"][0]
    theirs = sampeff.score(args.mesh, density=1024.0, pow2=True).scores
    for name in ("M_inf", "M_2", "M_p99", "density_min", "density_p01", "utilization"):
        print(f"{name:12} add-on {ours[name]:.6g}   sampeff score {getattr(theirs, name):.6g}")

    scene = bpy.context.scene
    scene.render.engine = "BLENDER_WORKBENCH"
    shading = scene.display.shading
    shading.light = "STUDIO"
    items = shading.bl_rna.properties["color_type"].enum_items.keys()
    shading.color_type = "ATTRIBUTE" if "ATTRIBUTE" in items else "VERTEX"
    shading.show_object_outline = False
    scene.view_settings.view_transform = "Standard"
    scene.render.film_transparent = True
    scene.render.resolution_x = scene.render.resolution_y = args.width
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(camera)
    scene.camera = camera
    camera.data.type = "ORTHO"
    camera.data.ortho_scale = 2.6
    views = []
    for azimuth, elevation in ((35.0, 25.0), (215.0, -20.0)):
        a, e = math.radians(azimuth), math.radians(elevation)
        camera.location = (6 * math.cos(e) * math.sin(a), -6 * math.cos(e) * math.cos(a),
                           6 * math.sin(e))  # fmt: skip
        camera.rotation_euler = (math.pi / 2 - e, 0.0, a)
        scene.render.filepath = os.path.join(user, f"view{len(views)}.png")
        bpy.ops.render.render(write_still=True)
        views.append(Image.open(scene.render.filepath).convert("RGBA"))

    legend_width = int(args.width * 0.7)
    page = Image.new("RGBA", (2 * args.width + legend_width, args.width), "white")
    for i, view in enumerate(views):
        page.alpha_composite(view, (i * args.width, 0))
    draw = ImageDraw.Draw(page)
    size = max(12, args.width // 28)
    import matplotlib  # its DejaVu Sans has the legend's Greek letters

    font = ImageFont.truetype(
        os.path.join(matplotlib.get_data_path(), "fonts", "ttf", "DejaVuSans.ttf"), size
    )
    x, y = 2 * args.width + size, args.width // 5
    title = obj.sampeff_legend_title.replace(" (", "\n(")
    draw.multiline_text((x, y), title, fill="black", font=font, spacing=4)
    y += 3 * size + size // 2
    for row in obj.sampeff_legend:
        rgb = tuple(round(255 * c) for c in row.color)
        draw.rectangle((x, y, x + 2 * size, y + size), fill=rgb, outline="black")
        draw.text((x + 3 * size, y - size // 8), row.text, fill="black", font=font)
        y += int(1.6 * size)
    y += size
    summary = (
        f"M_inf {ours['M_inf']:.4g}   M_p99 {ours['M_p99']:.4g}\n"
        f"density_min {ours['density_min']:.4g}\ndensity_p01 {ours['density_p01']:.4g}"
    )
    draw.multiline_text((x, y), summary, fill="black", font=font, spacing=4)
    buf = io.BytesIO()
    page.convert("RGB").save(buf, format="PNG", optimize=True)
    write_atomic(args.output, buf.getvalue())
    print(f"{args.output}: {page.size[0]}x{page.size[1]} ({ADDON_ID} heatmap)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
