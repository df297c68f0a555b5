"""Command-line interface: parsing and formatting only; the work is in the library.

One module per command group (``score``; ``show``/``report``; ``unwrap``/
``compare``/``rank``; ``bench``/``tradeoff``; ``batch``/``db``; ``bake-test``;
``blender-addon``; ``sphere`` lives in :mod:`sphere.cli`), each imported only
when its command is invoked, so ``sampeff score`` on a small file does not pay
for the imports of unwrapping or plotting.  What the commands share (exit
codes, options, the JSON envelope, errors) is in :mod:`._common`.
"""

from __future__ import annotations

import importlib
import sys

import click

from .. import __version__
from .._backend import small_pages as _small_pages
from ._common import (
    _RUN,
    EXIT_CODES_HELP,
    EXIT_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_QUALITY,
    EXIT_USAGE,
    _compile_notice,
    _interrupted_document,
    _json_doc,
    _print_json,
    _printable,
    _signals_held,
)

__all__ = [
    "EXIT_INPUT",
    "EXIT_INTERNAL",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_QUALITY",
    "EXIT_USAGE",
    "cli",
    "main",
]  # fmt: skip

#: subcommand name -> (module, attribute), imported on first use
_LAZY_COMMANDS = {
    "batch": ("sampeff.cli.batch", "batch_command"),
    "db": ("sampeff.cli.batch", "db_group"),
    "score": ("sampeff.cli.score", "score_command"),
    "show": ("sampeff.cli.show", "show_command"),
    "report": ("sampeff.cli.show", "report_command"),
    "unwrap": ("sampeff.cli.unwrap", "unwrap_command"),
    "compare": ("sampeff.cli.unwrap", "compare_command"),
    "rank": ("sampeff.cli.unwrap", "rank_command"),
    "bench": ("sampeff.cli.perf", "bench_command"),
    "tradeoff": ("sampeff.cli.perf", "tradeoff_command"),
    "bake-test": ("sampeff.cli.bake", "bake_test_command"),
    "sphere": ("sphere.cli", "sphere_command"),
    "blender-addon": ("sampeff.cli.blender", "blender_addon_command"),
    "optimize": ("sampeff.cli.optimize", "optimize_command"),
}


#: the first sentence of each command's help, for ``sampeff --help`` without importing the
#: commands (their modules import numpy, numba, scipy...); a test checks they agree
_LAZY_SUMMARIES = {
    "bake-test": "Bake a band-limited signal into MESH's layout, read it back, and measure the "
                 "error.",
    "batch": "Score every mesh of PATHS (files, folders searched recursively, globs) into a "
             "database.",
    "bench": "Time sampeff on generated seamed meshes, stage by stage, against trimesh and "
             "naive numpy.",
    "blender-addon": "Build the Blender add-on (a Blender 4.2+ extension zip with sampeff's "
                     "wheel inside): a panel in the 3D viewport and the UV editor with "
                     "sampeff's scores, a texel-density heatmap, worst-face selection and "
                     "chart-scale optimisation.",
    "compare": "Unwrap MESH with several methods and rank the layouts by their scores.",
    "db": "Read a results database: summary, export, diff, html.",
    "rank": "Rank existing UV layouts of one mesh: several FILES, or several UV sets.",
    "report": "Write one HTML page about each MESH: scores, pictures, worst faces, charts.",
    "score": (
        "Score the UV layout of each MESH (OBJ, glTF/GLB, PLY; a folder: every mesh file "
        "under it)."
    ),
    "show": "Draw the UV layout and 3D views of MESH coloured by a metric.",
    "sphere": "Recompute Snyder & Mitchell's Figure 1 and platonic-solid table beside the "
              "printed values.",
    "tradeoff": "Time and error of the cheaper ways to MESH's requirements, against exact "
                "float64.",
    "unwrap": "Write MESH with a new UV layout to OUTPUT: same geometry, new UVs, one atlas.",
}  # fmt: skip


class _LazyGroup(click.Group):
    def list_commands(self, ctx):
        return sorted(set(super().list_commands(ctx)) | set(_LAZY_COMMANDS))

    def format_commands(self, ctx, formatter):
        """The command list, with the lazy commands' summaries from :data:`_LAZY_SUMMARIES`
        (the list would otherwise import every command's module)."""
        rows = []
        for name in self.list_commands(ctx):
            if name in _LAZY_SUMMARIES and name not in self.commands:
                rows.append((name, click.Command(name, help=_LAZY_SUMMARIES[name])))
                continue
            cmd = self.get_command(ctx, name)
            if cmd is not None and not cmd.hidden:
                rows.append((name, cmd))
        if rows:
            width = formatter.width - 6 - max(len(n) for n, _ in rows)
            with formatter.section("Commands"):
                formatter.write_dl([(n, c.get_short_help_str(width)) for n, c in rows])

    def get_command(self, ctx, name):
        cmd = super().get_command(ctx, name)
        if cmd is not None or name not in _LAZY_COMMANDS:
            return cmd
        module, attr = _LAZY_COMMANDS[name]
        try:
            return getattr(importlib.import_module(module), attr)
        except ImportError as err:  # pragma: no cover - depends on the install
            raise click.ClickException(f"command {name!r} is unavailable: {err}") from err


@click.group(cls=_LazyGroup, epilog=EXIT_CODES_HELP)
@click.version_option(__version__, prog_name="sampeff")
def cli():
    """sampeff: how many texels does a UV layout need? Sampling-efficiency analysis
    of surface parameterisations (Snyder & Mitchell's spectral stretch on any mesh)."""


def _terminated(signum, frame):
    _RUN.signal = "SIGTERM"
    raise KeyboardInterrupt  # unwinds like Ctrl-C: temporary outputs are removed


def main(argv=None):
    """Entry point of the ``sampeff`` command (and ``python -m sampeff``).

    SIGTERM is handled like Ctrl-C while it runs: whatever was being written is
    discarded (outputs appear whole or not at all) and the exit code is 130.
    """
    import signal
    import threading

    _small_pages()
    if threading.current_thread() is not threading.main_thread():
        return _main(argv)
    previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        return _main(argv)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _main(argv):
    _RUN.__init__()  # in place: the command modules hold the object
    args = sys.argv[1:] if argv is None else [str(a) for a in argv]
    quiet = any(a in ("-q", "--quiet") for a in args)
    try:
        with _compile_notice(quiet):  # numba compiling in this process: say so, once
            code = cli.main(args=argv, prog_name="sampeff", standalone_mode=False)
    except (click.exceptions.Abort, KeyboardInterrupt):  # Ctrl-C (click says Abort), SIGTERM
        with _signals_held():
            click.echo(_printable(f"sampeff: interrupted ({_RUN.signal})"), err=True)
        if "--json" in args and "--help" not in args and not _RUN.printed:
            try:
                _print_json(_interrupted_document())
            except KeyboardInterrupt:  # a second signal once the document is out
                pass
        return EXIT_INTERRUPTED
    except click.exceptions.ClickException as err:  # usage errors
        err.message = _printable(err.message)  # names in it stay on their line
        err.show()
        if "--json" in args and "--help" not in args:  # still one document on stdout
            _print_json(_json_doc("error", [], [
                {"code": "usage", "path": None, "message": " ".join(err.format_message().split())}
            ]))  # fmt: skip
        return err.exit_code
    except SystemExit as exc:
        code = exc.code
        if code is None:
            code = 0
        elif not isinstance(code, int):
            code = EXIT_USAGE
        return code
    return code if isinstance(code, int) else EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
