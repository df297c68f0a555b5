"""What every command shares: exit codes, options, output checks, progress, errors, JSON.

One JSON envelope (:func:`_json_doc`: schema and sampeff versions, status, results,
errors), one error entry per failed file (:func:`_error_entry`), one line on stderr
per error (:func:`_fail`), the state an interrupt must still print (:data:`_RUN`),
the asset-root and scoring options, and the checks of outputs before any work.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys

import click

from ..errors import error_entry as _error_entry  # noqa: F401 - the commands import it here
from ..errors import error_message as _error_message

from .. import __version__

__all__ = [
    "EXIT_INPUT",
    "EXIT_INTERNAL",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_QUALITY",
    "EXIT_USAGE",
]  # fmt: skip

#: every file scored, every gate passed
EXIT_OK = 0
#: a quality gate failed: --fail-below, or --strict with defects found
EXIT_QUALITY = 1
#: bad command line (click's own code)
EXIT_USAGE = 2
#: a bad input file (unreadable, malformed, no UVs...), even for one file of a batch
EXIT_INPUT = 3
#: an internal error (a bug): please report it; --debug shows the traceback
EXIT_INTERNAL = 4
#: interrupted (Ctrl-C): outputs are written whole or not at all, so none is left half-written
EXIT_INTERRUPTED = 130

EXIT_CODES_HELP = (
    "\b\nExit codes:\n"
    f"  {EXIT_OK}  ok\n"
    f"  {EXIT_QUALITY}  quality gate failed (--fail-below, or --strict with defects)\n"
    f"  {EXIT_USAGE}  usage error\n"
    f"  {EXIT_INPUT}  bad input file (the others of a batch are still scored), or an output\n"
    "     that could not be written\n"
    f"  {EXIT_INTERNAL}  internal error\n"
    f"  {EXIT_INTERRUPTED}  interrupted (no partial output is left)"
)

#: the exit codes of the commands that have no quality gate (all but score)
EXIT_CODES_NO_GATE_HELP = "\n".join(
    line for line in EXIT_CODES_HELP.split("\n") if not line.startswith(f"  {EXIT_QUALITY} ")
)


def _stderr_console():
    from rich.console import Console

    return Console(stderr=True, highlight=False, markup=False)  # names are not markup


#: width of the console when stdout is not a terminal: lines are never wrapped there, and
#: tables take the width they need
_PIPE_WIDTH = 100_000


def _stdout_console(*, markup=False):
    """The console of results: at a terminal, its width (at least 120); piped, no wrapping
    (a line is one line however long, for grep and log processors).  ``markup``: the text
    printed holds rich markup (names never do: they are printed as they are)."""
    from rich.console import Console

    if sys.stdout.isatty():
        return Console(highlight=False, markup=markup, soft_wrap=False,
                       width=max(120, _terminal_width()))  # fmt: skip
    return Console(highlight=False, markup=markup, soft_wrap=True, width=_PIPE_WIDTH)


def _terminal_width():
    try:
        return os.get_terminal_size().columns
    except OSError:
        return 120


def _parse_size(ctx, param, value):
    if value is None:
        return None
    text = value.lower().replace("×", "x")
    shown = repr(value) if len(value) <= 40 else repr(value[:37] + "...")
    try:
        w, h = (int(x) for x in text.split("x"))
    except ValueError:
        raise click.BadParameter(f"expected WxH, e.g. 2048x1024, got {shown}") from None
    from ..mesh import MAX_TEXTURE_SIZE, check_texture_size  # numpy: not at start-up

    if check_texture_size((w, h)) is None:
        raise click.BadParameter(f"expected positive sizes up to {MAX_TEXTURE_SIZE}, got {shown}")
    return w, h


def _finite(value, *, positive=False):
    """A number option's value checked: finite (and positive), else a usage error."""
    if value is None:
        return None
    if not math.isfinite(value) or (positive and value <= 0):
        raise click.BadParameter(
            f"expected a {'positive ' if positive else ''}finite number, got {value!r}"
        )
    return value


def _show_progress(quiet, no_progress):
    return sys.stderr.isatty() and not (quiet or no_progress)


class _Run:
    """What the running command has done so far, for the one JSON document an interrupt
    must still print: ``partial()`` gives ``(results, errors)``; ``current`` is the file at
    work; ``done()``, when set, words what was done (default: the number of results);
    ``printed`` says the document is out already."""

    def __init__(self):
        self.partial = None
        self.done = None
        self.current = None
        self.printed = False
        self.signal = "SIGINT"


_RUN = _Run()


@contextlib.contextmanager
def _signals_held():
    """SIGINT and SIGTERM held back (delivered afterwards) while a document is written, so
    that it is never cut short."""
    import signal
    import threading

    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _printable(text):
    from ..errors import printable

    return printable(text)


def _print_json(doc):
    from ..report import json_safe

    text = json.dumps(json_safe(doc), allow_nan=False, indent=2)
    with _signals_held():
        click.echo(text)
        sys.stdout.flush()
        _RUN.printed = True


def _interrupted_document():
    """The document of a --json command stopped by Ctrl-C or SIGTERM: what was done, and an
    ``interrupted`` error."""
    results, errors = ([], []) if _RUN.partial is None else _RUN.partial()
    where = f" while reading {_RUN.current}" if _RUN.current is not None else ""
    done = (_RUN.done() if _RUN.done is not None
            else f"{len(results)} result{'s' * (len(results) != 1)} done")  # fmt: skip
    entry = {"code": "interrupted", "path": None if _RUN.current is None else str(_RUN.current),
             "message": f"interrupted by {_RUN.signal}{where}; {done}"}  # fmt: skip
    return _json_doc("error", list(results), [*errors, entry])


def _quiet_options(func):
    """-q/--quiet and --no-progress: the same on every command that has them."""
    func = click.option("--no-progress", is_flag=True, help="No progress bar.")(func)
    return click.option("-q", "--quiet", is_flag=True,
                        help="No notes or progress on stderr.")(func)  # fmt: skip


def _json_option(func):
    """--json, on every command that has a result to give."""
    return click.option("--json", "as_json", is_flag=True,
                        help="Print one JSON document (schema-versioned).")(func)  # fmt: skip


def _debug_option(func):
    """--debug, on every command."""
    return click.option("--debug", is_flag=True,
                        help="Re-raise internal errors with a traceback.")(func)  # fmt: skip


def _compile_notice(quiet):
    """Within the block, say on stderr (unless ``quiet``) when numba starts compiling in
    this process (the first time only: :mod:`sampeff._compile`)."""
    from .._compile import COMPILE_SECONDS, compile_notice

    def say():
        if not quiet:
            click.echo(f"sampeff: compiling kernels, once (~{COMPILE_SECONDS} s); later runs "
                       "load them from numba's cache", err=True)  # fmt: skip

    return compile_notice(say)


def _root_option(func, *, default="each mesh's folder"):
    """--root, on every command that reads meshes."""
    return click.option(
        "--root", type=click.Path(exists=True, file_okay=False), metavar="DIR",
        help="Asset root: files a mesh references (material libraries, textures, buffers) "
        f"are read only inside it (default: {default}).",
    )(func)  # fmt: skip


def _scoring_options(func=None, *, gate=False, root_default="each mesh's folder"):
    """Options of every command that scores a mesh: texture, UV set, domain, lattice, strict,
    debug, root (``gate``: the command's --strict is also a quality gate; ``root_default``:
    what --root's help says the default root is)."""
    if func is None:
        return lambda f: _scoring_options(f, gate=gate, root_default=root_default)
    options = [
        click.option(
            "--texture-size", callback=_parse_size, metavar="WxH",
            help="Texture size for every texture (default: the image's size, else 1024x1024).",
        ),
        click.option("--uv-set", type=click.IntRange(0), default=0, show_default=True,
                     help="glTF TEXCOORD_n set to score."),
        click.option(
            "--domain", type=click.Choice(["auto", "unit", "udim", "bbox"]), default="auto",
            show_default=True,
            help="Texture domain: the stored texture with wrapping UVs, UDIM tiles, or the UV "
            "bounding box (auto: UDIM when a texture name carries a UDIM token).",
        ),
        click.option(
            "--lattice", type=click.Choice(["rect", "hex"]), default="rect", show_default=True,
            help="Sampling lattice: the texel grid, or hexagonal samples.",
        ),
        click.option(
            "--strict", is_flag=True,
            help="Zero-UV-area faces make M_inf infinite"
            + ("; zero-UV-area faces or fold-overs exit 1." if gate else "."),
        ),
        click.option("--debug", is_flag=True, help="Re-raise internal errors with a traceback."),
    ]  # fmt: skip
    for option in reversed(options):
        func = option(func)
    return _root_option(func, default=root_default)


def _same_file(a, b):
    """Whether writing ``a`` would replace ``b``: the same name, the same file once symlinks
    are resolved, or two names (hard links) of one file."""
    if os.path.abspath(a) == os.path.abspath(b) or os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):  # either missing
        return False


def _refuse_overwrites(outputs, meshes, root):
    """Refuse, before any work (a usage error naming both), an output that would replace an
    input mesh or a file an input references (its MTL, textures, buffers, bump maps...),
    inside the asset root or not: the asset's files are never written, whether sampeff
    reads them or not.

    ``outputs`` holds ``(option, path)`` pairs; a path whose base name has a ``*`` stands
    for every name it matches (the atlas images of an output, whose count is known only
    after unwrapping).
    """
    import fnmatch

    from ..io import references

    if not outputs:
        return
    names, inodes, patterns = {}, {}, []
    for option, out in outputs:  # each output's names and file, once
        path = os.path.abspath(os.fspath(out))
        folder, base = os.path.split(path)
        found = [path]
        if "*" in base:
            patterns.append((option, out, os.path.realpath(folder), base))
            found = [os.path.join(folder, f) for f in fnmatch.filter(_listdir(folder), base)]
        for p in found:
            for key in (os.path.abspath(p), os.path.realpath(p)):
                names.setdefault(key, (option, out))
            with contextlib.suppress(OSError, ValueError):
                st = os.stat(p)
                inodes.setdefault((st.st_dev, st.st_ino), (option, out))
    for mesh in meshes:
        protected = [(os.fspath(mesh), "is the input mesh")]
        try:
            refs = references(mesh, root=root)
        except Exception:  # noqa: BLE001 - an unreadable mesh is the loader's to report
            refs = ()
        name = os.path.basename(os.fspath(mesh))
        for ref in refs:
            for cand in ref.candidates:
                protected.append((cand, f"is {name}'s {ref.what} ({ref.kind} {ref.name!r})"))
        for path, what in protected:
            hit = names.get(os.path.abspath(path)) or names.get(os.path.realpath(path))
            if hit is None:
                with contextlib.suppress(OSError, ValueError):
                    st = os.stat(path)
                    hit = inodes.get((st.st_dev, st.st_ino))
            for option, out, folder, glob in patterns if hit is None else ():
                if (os.path.realpath(os.path.dirname(path)) == folder
                        and fnmatch.fnmatchcase(os.path.basename(path), glob)):  # fmt: skip
                    hit = (option, out)
            if hit is not None:
                raise click.UsageError(f"{hit[0]} {hit[1]}: {what}; choose another name")


def _listdir(folder):
    try:
        return os.listdir(folder)
    except OSError:
        return []


def _stem(path):
    return os.path.splitext(os.path.basename(path))[0]


@contextlib.contextmanager
def _stage_progress(show, description, total):
    """A transient rich progress bar on stderr; yields its ``progress(done, total)`` or None."""
    if not show:
        yield None
        return
    from rich.markup import escape
    from rich.progress import Progress

    # refreshed on each step, by this thread: no refresh thread, so the compiled modules still
    # start numba single-threaded (sampeff._backend), without paying for scipy.linalg
    with Progress(console=_stderr_console(), transient=True, auto_refresh=False) as bar:
        task = bar.add_task(escape(_printable(description)), total=total)
        bar.refresh()

        def step(done, _total):
            bar.update(task, completed=done)
            bar.refresh()

        yield step


def _fail(path, err, debug):
    """Print one line about an error on ``path``; return the exit code it stands for."""
    from ..errors import SampeffError

    if isinstance(err, SampeffError | OSError | MemoryError):  # a file too big is bad input
        click.echo(f"sampeff: {_error_message(path, err)}", err=True)
        return EXIT_INPUT
    if debug:
        raise err
    from ..errors import printable

    click.echo(
        printable(f"sampeff: internal error on {path}: {type(err).__name__}: {err}")
        + " (re-run with --debug for the traceback)",
        err=True,
    )
    return EXIT_INTERNAL


def _check_suffix(option, path, suffixes):
    if path is not None and os.path.splitext(path)[1].lower() not in suffixes:
        raise click.UsageError(
            f"{option}: expected a {' or '.join(suffixes)} path, got {path!r}"
        )


def _check_output(option, path, *, folder=False):
    """Refuse, before any work, an output the command could not write: its folder missing
    or not writable, a folder where a file is expected (``folder``: the path is a folder,
    created if missing, whose parent must exist)."""
    if path is None:
        return
    path = os.fspath(path)
    parent = os.path.dirname(os.path.abspath(path))
    if folder:
        if os.path.exists(path) and not os.path.isdir(path):
            raise click.UsageError(f"{option}: {path} exists and is not a folder")
        if os.path.isdir(path):
            parent = path
    elif os.path.isdir(path):
        raise click.UsageError(f"{option}: {path} is a folder")
    if not os.path.isdir(parent):
        raise click.UsageError(f"{option}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise click.UsageError(f"{option}: folder {parent} is not writable")


def _json_doc(status, results, errors):
    from ..report import SCHEMA_VERSION

    return {
        "schema_version": SCHEMA_VERSION,
        "sampeff_version": __version__,
        "status": status,
        "results": results,
        "errors": errors,
    }


#: metrics of ``show`` and ``report`` and what they show (the names are
#: sampeff.viz.render.METRICS, which imports matplotlib: kept here so that the CLI starts fast)
_PICTURE_METRICS = {
    "gamma": "spectral stretch Γ relative to the mesh's median",
    "density": "texel density 1/Γ, texels per world unit",
    "isotropy": "isotropy λ2/λ1 of the texels on the surface",
    "fold": "fold-overs against normal and mirrored charts",
    "chart": "one colour per UV chart",
}
