"""``python -m sampeff.blender build -o sampeff_blender.zip``: build the add-on."""

import sys

import click

from ..cli.blender import _HELP_EPILOG, build, build_options


@click.group()
def main():
    """The sampeff Blender add-on."""


@main.command("build", epilog=_HELP_EPILOG)
@build_options
def build_command(output):
    """Build the add-on zip (the same as ``sampeff blender-addon``)."""
    build(output)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(prog_name="python -m sampeff.blender"))
