"""``sampeff blender-addon -o FILE.zip``: build the Blender add-on."""

from __future__ import annotations

import os
import sys
import zipfile

import click

__all__ = ["blender_addon_command", "build_options"]

_HELP_EPILOG = (
    "\b\nInstall it in Blender 4.2 or later: Edit > Preferences > Add-ons > (menu) >\n"
    "Install from Disk, then pick the zip.\n\n"
    "\b\nExit codes:\n  0  ok\n  2  usage error\n  3  the zip could not be written"
)


def _checked_output(ctx, param, value):
    path = os.fspath(value)
    if not path.lower().endswith(".zip"):
        raise click.BadParameter(f"expected a .zip path, got {path!r}")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise click.BadParameter(f"folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise click.BadParameter(f"folder {folder} is not writable")
    return path


def build_options(func):
    """The options of the build command (shared by ``python -m sampeff.blender build``)."""
    return click.option(
        "-o", "--output", required=True, type=click.Path(dir_okay=False),
        callback=_checked_output, metavar="FILE.zip", help="The add-on zip to write.",
    )(func)  # fmt: skip


def build(output):
    """Write the add-on zip; print its path and contents on stdout."""
    from sampeff.cli import EXIT_INPUT

    from ..blender.build import build_addon

    try:
        path = build_addon(output)
    except (OSError, RuntimeError) as err:
        click.echo(f"sampeff: {output}: {err}", err=True)
        sys.exit(EXIT_INPUT)
    size = os.path.getsize(path)
    with zipfile.ZipFile(path) as zf:
        n_files = len(zf.namelist())
    click.echo(f"{path}: Blender add-on, {n_files} files, {size / 1024:.0f} KiB")


@click.command("blender-addon", epilog=_HELP_EPILOG)
@build_options
def blender_addon_command(output):
    """Build the Blender add-on (a Blender 4.2+ extension zip with sampeff's wheel inside):
    a panel in the 3D viewport and the UV editor with sampeff's scores, a texel-density
    heatmap, worst-face selection and chart-scale optimisation."""
    build(output)
