"""Command-line interface: parsing and formatting only; the work is in the library.

Subcommands are imported only when invoked, so ``sampeff score`` on a small
file does not pay for the imports of unwrapping or plotting.
"""

from __future__ import annotations

import contextlib
import importlib
import json
import math
import os
import re
import sys

import click

from . import __version__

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

#: subcommand name -> (module, attribute), imported on first use
_LAZY_COMMANDS = {
    "batch": ("sampeff.batch.command", "batch_command"),
    "db": ("sampeff.batch.command", "db_group"),
    "score": ("sampeff.cli", "score_command"),
    "bake-test": ("sampeff.bake.command", "bake_test_command"),
    "sphere": ("sphere.cli", "sphere_command"),
    "blender-addon": ("sampeff.blender.command", "blender_addon_command"),
    "optimize": ("sampeff.optimize.command", "optimize_command"),
}


class _LazyGroup(click.Group):
    def list_commands(self, ctx):
        return sorted(set(super().list_commands(ctx)) | set(_LAZY_COMMANDS))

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


def _stderr_console():
    from rich.console import Console

    return Console(stderr=True, highlight=False, markup=False)  # names are not markup


def _stdout_console():
    from rich.console import Console

    return Console(highlight=False, markup=False, soft_wrap=False,
                   width=max(120, _terminal_width()))  # fmt: skip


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
    if w <= 0 or h <= 0:
        raise click.BadParameter(f"expected positive sizes, got {shown}")
    if max(w, h) > _MAX_SIZE:
        raise click.BadParameter(f"expected sizes up to {_MAX_SIZE}, got {shown}")
    return w, h


#: largest width or height accepted for a texture or a picture (pixels)
_MAX_SIZE = 2**31 - 1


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


def _error_entry(path, err):
    from .errors import SampeffError

    if isinstance(err, FileNotFoundError):
        code = "not_found"
    elif isinstance(err, MemoryError):  # (drawing, writing: the library converts its own)
        code = "out_of_memory"
    elif isinstance(err, SampeffError):
        code = err.code
    elif isinstance(err, OSError):
        code = "os_error"
    else:
        code = "internal"
    return {"code": code, "path": str(path), "message": _error_message(path, err)}


def _error_message(path, err):
    """One line naming the file: ``path: what went wrong`` (control characters escaped)."""
    from .errors import printable

    if isinstance(err, OSError) and err.strerror:
        return printable(f"{err.filename or path}: {err.strerror.lower()}")
    if isinstance(err, MemoryError):
        return printable(f"{path}: out of memory")
    name, text = str(path), str(err)
    # runs of white space in the message become one space (a multi-line library message),
    # but not in the file name, whose newlines or tabs are escaped
    parts = [re.sub(r"\s+", " ", part) for part in (text.split(name) if name else [text])]
    text = name.join(parts).strip()
    return printable(text if name in text else f"{name}: {text}")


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
    from .errors import printable

    return printable(text)


def _print_json(doc):
    from .report import json_safe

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

    from .io import references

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
    # start numba single-threaded (sampeff._numba), without paying for scipy.linalg
    with Progress(console=_stderr_console(), transient=True, auto_refresh=False) as bar:
        task = bar.add_task(escape(_printable(description)), total=total)
        bar.refresh()

        def step(done, _total):
            bar.update(task, completed=done)
            bar.refresh()

        yield step


def _fail(path, err, debug):
    """Print one line about an error on ``path``; return the exit code it stands for."""
    from .errors import SampeffError

    if isinstance(err, SampeffError | OSError | MemoryError):  # a file too big is bad input
        click.echo(f"sampeff: {_error_message(path, err)}", err=True)
        return EXIT_INPUT
    if debug:
        raise err
    from .errors import printable

    click.echo(
        printable(f"sampeff: internal error on {path}: {type(err).__name__}: {err}")
        + " (re-run with --debug for the traceback)",
        err=True,
    )
    return EXIT_INTERNAL


@cli.command("score", epilog=EXIT_CODES_HELP)
@click.argument("meshes", nargs=-1, required=True, type=click.Path(dir_okay=True))
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document (schema-versioned).")
@_scoring_options(gate=True)
@click.option(
    "--density", type=float, metavar="RHO", callback=lambda c, p, v: _finite(v, positive=True),
    help="Target texel density (texels per world unit): report the texture size it needs.",
)  # fmt: skip
@click.option("--pow2", is_flag=True, help="Round required texture sizes up to powers of two.")
@click.option(
    "--per-face", "per_face", type=click.Path(dir_okay=False), metavar="OUT.npz|OUT.csv",
    help="Write per-face arrays; with several meshes, put {stem} in the name.",
)  # fmt: skip
@click.option(
    "--fail-below", type=float, metavar="EFF", callback=lambda c, p, v: _finite(v),
    help="Exit 1 if efficiency_inf < EFF.",
)  # fmt: skip
@click.option("-q", "--quiet", is_flag=True, help="No notes or progress on stderr.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
def score_command(
    meshes, as_json, texture_size, uv_set, domain, density, pow2, lattice, strict, per_face,
    fail_below, quiet, no_progress, debug, root,
):  # fmt: skip
    """Score the UV layout of each MESH (OBJ, glTF/GLB, PLY).

    Prints, per file and per texture, the sampling requirements M_inf (worst
    case, exact lattice stretch) and M_2 (area-weighted), their lambda1
    bounds, M_p99, efficiencies (1 = isometric and fully packed), minimum
    isotropy, texel densities (texels per world unit), utilization and
    Sander's stretch norms, plus charts, fold-overs and degenerate faces.
    """
    from . import api
    from .io import write_atomic
    from .report import SCHEMA_VERSION, per_face_bytes

    if per_face and len(meshes) > 1 and "{stem}" not in per_face:
        raise click.UsageError("--per-face with several meshes needs {stem} in the file name")
    if per_face and os.path.splitext(per_face)[1].lower() not in (".npz", ".csv"):
        raise click.UsageError(f"--per-face: expected a .npz or .csv path, got {per_face!r}")
    seen = {}  # one output per mesh: none may overwrite another's
    for path in meshes if per_face else ():
        out = per_face.replace("{stem}", _stem(path))
        key = os.path.abspath(out)
        if key in seen:
            raise click.UsageError(f"--per-face: {seen[key]} and {path} would both write {key}")
        seen[key] = path
        _check_output("--per-face", out)
    if per_face:
        outs = [("--per-face", per_face.replace("{stem}", _stem(p))) for p in meshes]
        _refuse_overwrites(list(dict.fromkeys(outs)), meshes, root)
    show = _show_progress(quiet, no_progress)
    reports, errors = [], []
    _RUN.partial = lambda: ([r.to_dict() for r in reports], errors)
    internal = False
    for path in meshes:
        _RUN.current = path
        try:
            with _stage_progress(show, f"scoring {os.path.basename(path)}", 5) as tick:
                report = api.score_file(
                    path, uv_set=uv_set, root=root, texture_size=texture_size, domain=domain,
                    lattice=lattice, strict=strict, density=density, pow2=pow2,
                    per_face=bool(per_face), progress=tick,
                )  # fmt: skip
        except Exception as err:  # noqa: BLE001 - bad input, reported; a bug too, unless --debug
            internal |= _fail(path, err, debug) == EXIT_INTERNAL
            errors.append(_error_entry(path, err))
            continue
        reports.append(report)
        if per_face:
            out = per_face.replace("{stem}", _stem(path))
            try:
                suffix = os.path.splitext(out)[1].lower()
                write_atomic(out, per_face_bytes(report.face_arrays, suffix))
            except OSError as err:  # the output, not the mesh: the scores stand
                _fail(out, err, debug)
                errors.append(dict(_error_entry(out, err), code="write_failed"))
    _RUN.current = None
    status = "error" if not reports else "partial" if errors else "ok"
    gate = _quality_gate(reports, fail_below, strict)
    if as_json:
        doc = {
            "schema_version": SCHEMA_VERSION,
            "sampeff_version": __version__,
            "status": status,
            "results": [r.to_dict() for r in reports],
            "errors": errors,
        }
        if gate is not None:
            doc["quality_gate"] = gate
        _print_json(doc)
    else:
        from .report import print_reports

        print_reports(reports, _stdout_console(), notes=not quiet)
    for failure in (gate or {}).get("failures", ()):
        click.echo(_printable(f"sampeff: {failure['path']}: quality gate failed: "
                              f"{failure['reason']}"), err=True)  # fmt: skip
    if internal:
        sys.exit(EXIT_INTERNAL)
    if errors:
        sys.exit(EXIT_INPUT)
    if gate is not None and not gate["passed"]:
        sys.exit(EXIT_QUALITY)


def _quality_gate(reports, fail_below, strict):
    """``{"passed", "failures": [{"path", "reason"}]}`` of --fail-below and --strict (None
    without either)."""
    from .report import format_number

    if fail_below is None and not strict:
        return None
    failures = []
    for r in reports:
        reasons = []
        eff = r.scores.efficiency_inf
        if fail_below is not None and not eff >= fail_below:
            reasons.append(f"efficiency_inf {format_number(eff)} < {format_number(fail_below)}")
        if strict:
            n_uv, n_fold = r.defects["n_degenerate_uv"], r.defects["n_foldovers"]
            if n_uv:
                reasons.append(f"{n_uv} zero-UV-area face{'s' * (n_uv > 1)} (--strict)")
            if n_fold:
                reasons.append(f"{n_fold} fold-over{'s' * (n_fold > 1)} (--strict)")
        if reasons:
            failures.append({"path": r.source, "reason": "; ".join(reasons)})
    return {"passed": not failures, "failures": failures}


# --------------------------------------------------------------------------- pictures

#: metrics of ``show`` and ``report`` and what they show (the names are
#: sampeff.render.METRICS, which imports matplotlib: kept here so that the CLI starts fast)
_PICTURE_METRICS = {
    "gamma": "spectral stretch Γ relative to the mesh's median",
    "density": "texel density 1/Γ, texels per world unit",
    "isotropy": "isotropy λ2/λ1 of the texels on the surface",
    "fold": "fold-overs against normal and mirrored charts",
    "chart": "one colour per UV chart",
}


def _picture_options(func):
    """Options that ``show`` and ``report`` share: the scoring options, 3D up axis, DPI."""
    options = [
        click.option(
            "--up", type=click.Choice(["y", "z"]), default="y", show_default=True,
            help="Up axis of the mesh, for the 3D views.",
        ),
        click.option(
            "--dpi", type=click.FloatRange(min=10, max=1200), default=100.0, show_default=True,
            help="Pixels per inch: scales text and lines against the picture size.",
        ),
    ]  # fmt: skip
    for option in reversed(options):
        func = option(func)
    return _scoring_options(func)


def _load_and_score(path, uv_set, root, **options):
    """``(mesh, report)`` with per-face arrays, the load time in the report's timings."""
    from . import api

    return api.load_and_score(path, uv_set=uv_set, root=root, per_face=True, **options)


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


#: picture sides accepted by show --size (pixels): legible panels, and a PNG that fits memory
_PICTURE_MIN, _PICTURE_MAX = 100, 16384


@cli.command("show", epilog=EXIT_CODES_NO_GATE_HELP)
@click.argument("mesh", type=click.Path(dir_okay=False))
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), metavar="OUT.png",
    help="Picture to write (default: MESH's name + the metric, .png, in the current folder).",
)  # fmt: skip
@click.option(
    "--metric", type=click.Choice(list(_PICTURE_METRICS)), default="gamma", show_default=True,
    help="Face colours: stretch relative to the median, texel density, isotropy, "
    "fold-overs, or charts.",
)  # fmt: skip
@click.option(
    "--view", type=click.Choice(["uv", "3d", "both"]), default="both", show_default=True,
    help="UV layout (one square per texture or UDIM tile), 3D views, or both.",
)  # fmt: skip
@click.option(
    "--size", callback=_parse_size, metavar="WxH",
    help="Picture size in pixels, 100 to 16384 a side (default: 1200 wide, as tall as the "
    "panels need).",
)  # fmt: skip
@click.option("--no-histogram", is_flag=True, help="Leave out the density histogram.")
@click.option(
    "--export-colored", type=click.Path(dir_okay=False), metavar="OUT.ply|OUT.glb",
    help="Also write the mesh with the metric's colours as face colours (PLY) or vertex "
    "colours split per face (GLB), for viewing in other tools.",
)  # fmt: skip
@_picture_options
def show_command(
    mesh, output, metric, view, size, no_histogram, export_colored, texture_size, uv_set,
    domain, lattice, strict, up, dpi, debug, root,
):  # fmt: skip
    """Draw the UV layout and 3D views of MESH coloured by a metric.

    Faces are filled on a perceptual colour map (log scale where the values
    span a decade); fold-overs are magenta, degenerate faces red (crosses in
    UV where they have no area), the worst faces ringed in cyan.  The
    picture also has a histogram of texel density over surface area.  Prints
    the path of each file written (the picture, then the coloured mesh).
    """
    _check_suffix("--output", output, (".png",))
    _check_suffix("--export-colored", export_colored, (".ply", ".glb"))
    if output is None:
        output = f"{os.path.splitext(os.path.basename(mesh))[0]}-{metric}.png"
    _check_output("--output", output)
    _check_output("--export-colored", export_colored)
    outputs = [("--output", output)]
    if export_colored:
        outputs.append(("--export-colored", export_colored))
        if export_colored.lower().endswith(".obj"):  # pragma: no cover - refused above
            outputs.append(("--export-colored", os.path.splitext(export_colored)[0] + ".mtl"))
    _refuse_overwrites(outputs, [mesh], root)
    if size is not None and not (_PICTURE_MIN <= min(size) and max(size) <= _PICTURE_MAX):
        raise click.BadParameter(
            f"expected {_PICTURE_MIN} to {_PICTURE_MAX} pixels a side, got {size[0]}x{size[1]}",
            param_hint="--size",
        )
    try:
        import dataclasses

        from . import render
        from .io import mesh_writers, write_staged

        uv_mesh, report = _load_and_score(
            mesh, uv_set, root, texture_size=texture_size, domain=domain, lattice=lattice,
            strict=strict,
        )  # fmt: skip
        fig = render.show_figure(
            uv_mesh, report, metric=metric, view=view, up=up, size=size, dpi=dpi,
            histogram=not no_histogram,
        )  # fmt: skip
        png = render.png_bytes(fig)
        writers = [(os.path.abspath(output), lambda fh: fh.write(png))]
        if export_colored:
            # no texture images: viewers would multiply them with the colours
            plain = tuple(dataclasses.replace(t, image=None) for t in uv_mesh.textures)
            colors = render.metric_field(report, metric).colors
            writers += mesh_writers(uv_mesh.replace(textures=plain), export_colored,
                                    face_colors=colors)  # fmt: skip
        write_staged(writers)  # the picture and the coloured mesh together, or neither
        click.echo(_printable(os.path.abspath(output)))
        if export_colored:
            click.echo(_printable(os.path.abspath(export_colored)))
    except Exception as err:  # noqa: BLE001 - sorted into input and internal errors
        sys.exit(_fail(mesh, err, debug))


@cli.command("report", epilog=EXIT_CODES_NO_GATE_HELP)
@click.argument("meshes", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), metavar="OUT.html", required=True,
    help="HTML page to write (self-contained: pictures are embedded).",
)  # fmt: skip
@click.option(
    "--metric", "metrics", type=click.Choice(list(_PICTURE_METRICS)), multiple=True,
    help="Metric of a picture per mesh; repeat for several (default: gamma and density).",
)  # fmt: skip
@click.option("--title", default="sampeff report", show_default=True, help="Page title.")
@_picture_options
def report_command(
    meshes, output, metrics, title, texture_size, uv_set, domain, lattice, strict, up, dpi,
    debug, root,
):  # fmt: skip
    """Write one HTML page about each MESH: scores, pictures, worst faces, charts.

    The score table lists every score per texture domain; each mesh gets its
    pictures (UV layout, 3D views, density histogram), its defects, its worst
    faces and its charts sorted worst first.  A mesh that cannot be read is
    listed under Errors and the others are still reported (exit code 3).
    """
    import dataclasses

    from . import __version__ as version
    from . import html, render
    from .io import write_atomic

    _check_suffix("--output", output, (".html", ".htm"))
    _check_output("--output", output)
    _refuse_overwrites([("--output", output)], meshes, root)
    metrics = metrics or ("gamma", "density")
    entries, errors, code = [], [], EXIT_OK
    for path in meshes:
        try:
            uv_mesh, report = _load_and_score(
                path, uv_set, root, texture_size=texture_size, domain=domain, lattice=lattice,
                strict=strict,
            )  # fmt: skip
            pictures = []
            for k, metric in enumerate(metrics):
                fig = render.show_figure(
                    uv_mesh, report, metric=metric, up=up, dpi=dpi, histogram=k == 0
                )
                caption = f"{metric}: {_PICTURE_METRICS[metric]}"
                pictures.append(html.Picture(render.png_bytes(fig), caption))
            # the page needs the tables only: let the per-face arrays go
            report = dataclasses.replace(report, face_metrics=None, face_arrays=None)
            entries.append(html.PageEntry(report, pictures))
        except Exception as err:  # noqa: BLE001 - sorted into input and internal errors
            code = max(code, _fail(path, err, debug))
            errors.append(_error_entry(path, err))
    page = html.report_page(entries, title=title, errors=errors, generator=f"sampeff {version}")
    click.echo(_printable(write_atomic(output, page)))
    if code:
        sys.exit(code)


# ---------------------------------------------------------------------------
# unwrap, compare, rank: new UV layouts and rankings of layouts

_METHOD_EXIT_HELP = EXIT_CODES_NO_GATE_HELP.replace(
    "bad input file (the others of a batch are still scored)",
    "bad input file, no method produced a layout",
)


def _parse_key_values(values, what="-O"):
    out = {}
    for item in values:
        key, eq, value = str(item).partition("=")
        if not eq or not key.strip():
            raise click.UsageError(f"{what}: expected KEY=VALUE, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def _list_methods(ctx, param, value):
    if not value or ctx.resilient_parsing:
        return
    from .unwrap import DEFAULT_METHODS, METHODS, PACK_OPTIONS, method_options

    for name, m in METHODS.items():
        default = "" if name in DEFAULT_METHODS else "  (not in compare's default set)"
        click.echo(f"{name}  [{m.family}]  {m.summary}{default}")
        own = {k: v for k, v in method_options(name).items() if k not in PACK_OPTIONS}
        click.echo("    " + ", ".join(f"{k}={v}" for k, v in own.items()))
    click.echo("pack options (every method): " + ", ".join(f"{k}={v}" for k, v in PACK_OPTIONS.items()))
    ctx.exit(EXIT_OK)


def _json_and_list_methods(func):
    """--json and --list-methods, as unwrap and compare have them."""
    func = click.option("--list-methods", is_flag=True, is_eager=True, expose_value=False,
                        callback=_list_methods,
                        help="List the methods and their options, then exit.")(func)  # fmt: skip
    return click.option("--json", "as_json", is_flag=True,
                        help="Print one JSON document (schema-versioned).")(func)  # fmt: skip


def _load_for_unwrap(path, uv_set, root):
    """The mesh to unwrap: a UVMesh, or ``(vertices, faces)`` of a file without UVs."""
    from . import io as _io
    from .errors import MissingUVError
    from .mesh import check_coordinate_range

    try:
        mesh = _io.load_mesh(path, uv_set=uv_set, root=root)
    except MissingUVError:
        mesh = _io.load_geometry(path, root=root)
        check_coordinate_range(mesh[0], source=str(path))
    else:
        check_coordinate_range(mesh.vertices, source=mesh.source)
    return mesh


def _check_output_suffix(path):
    from .io import WRITABLE_SUFFIXES

    suffix = os.path.splitext(path)[1].lower()
    if suffix not in WRITABLE_SUFFIXES:
        raise click.UsageError(
            f"-o: expected a {', '.join(WRITABLE_SUFFIXES)} file, got {path!r}"
        )


def _method_progress(show, err_console):
    """A rich progress display for method workers (or a no-op), and its callback."""
    import contextlib

    if not show:
        return contextlib.nullcontext(), None
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(
        TextColumn("{task.description}", markup=False), BarColumn(),
        TextColumn("{task.fields[state]}", markup=False),
        TimeElapsedColumn(), console=err_console, transient=True,
    )  # fmt: skip
    tasks = {}

    def tick(label, done, total):
        if label not in tasks:
            tasks[label] = bar.add_task(label, total=None, state="running")
        task = tasks[label]
        if done == total == 1:
            bar.update(task, total=1, completed=1, state="done")
        elif total:
            bar.update(task, total=total, completed=done)

    return bar, tick


def _json_doc(status, results, errors):
    from .report import SCHEMA_VERSION

    return {
        "schema_version": SCHEMA_VERSION,
        "sampeff_version": __version__,
        "status": status,
        "results": results,
        "errors": errors,
    }


def _print_ranking(ranking, quiet):
    from rich.console import Console

    from .compare import ranking_lines, ranking_table

    # a ranking has 16 columns: wider than _stdout_console, or rich squeezes them illegible
    console = Console(highlight=False, markup=False, soft_wrap=False,
                      width=max(200, _terminal_width()))  # fmt: skip
    console.print(ranking_table(ranking))
    for line in ranking_lines(ranking):
        console.print(line, markup=False)
    if not quiet:
        for e in ranking.entries:
            for note in e.notes:
                click.echo(_printable(f"note: {e.label}: {note}"), err=True)


def _safe_label(label):
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in label)


def _layout_outputs(option, path, atlas_image=True):
    """``(option, path)`` of every file :func:`_save_layout` may write for ``path``: the mesh,
    an OBJ's MTL, the atlas images (a ``*`` pattern: one or several)."""
    stem, suffix = os.path.splitext(os.fspath(path))
    out = [(option, os.fspath(path))]
    if suffix.lower() == ".obj":
        out.append((f"{option} (its material library)", stem + ".mtl"))
    tail = {".obj": ".png", ".ply": ".ply.png"}.get(suffix.lower())
    if atlas_image and tail:
        out.append((f"{option} (its atlas image)", f"{stem}_atlas*{tail}"))
    return out


def _save_layout(mesh, path, *, atlas_image=True):
    """Write an unwrapped mesh with its atlas image(s): :func:`sampeff.io.save_layout`."""
    from .io import save_layout

    return save_layout(mesh, path, atlas_image=atlas_image)


@cli.command("unwrap", epilog=_METHOD_EXIT_HELP)
@click.argument("mesh", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="Output mesh: .obj (+ .mtl), .glb or .ply.")  # fmt: skip
@click.option("-m", "--method", default="xatlas", show_default=True,
              help="Unwrapping method (see --list-methods).")  # fmt: skip
@click.option("-O", "--option", "options", multiple=True, metavar="KEY=VALUE",
              help="A method or pack option, e.g. -O padding=2 (repeatable).")  # fmt: skip
@click.option("--uv-set", type=click.IntRange(0), default=0, show_default=True,
              help="glTF TEXCOORD_n set to read.")
@click.option("--timeout", type=click.FloatRange(min=0), default=600.0, show_default=True,
              callback=lambda c, p, v: _finite(v),
              help="Seconds before the method's worker is killed (0: no limit).")  # fmt: skip
@click.option("--atlas-image/--no-atlas-image", default=True, show_default=True,
              help="Also write a blank W x H PNG per atlas, referenced by the material "
                   "(embedded in a .glb), so that the atlas size travels with the file.")  # fmt: skip
@_json_and_list_methods
@click.option("-q", "--quiet", is_flag=True, help="No notes or progress on stderr.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@click.option("--debug", is_flag=True, help="Re-raise internal errors with a traceback.")
@_root_option
def unwrap_command(
    mesh, output, method, options, uv_set, timeout, atlas_image, as_json, quiet, no_progress, debug,
    root,
):  # fmt: skip
    """Write MESH with a new UV layout to OUTPUT: same geometry, new UVs, one atlas.

    The method runs in a worker process, so a crash inside a native library is
    reported, not fatal.  Every method's charts are packed by xatlas; the
    atlas is W x H texels (rarely square) and the UVs are normalized by each:
    a blank image of that size carries it: embedded in a .glb, beside the file
    for .obj (OUTPUT_atlas.png) and .ply (OUTPUT_atlas.ply.png); or, with
    --no-atlas-image, score the output with --texture-size WxH as printed.
    """
    from .api import score_mesh
    from .errors import InvalidOptionError
    from .unwrap import resolve_options
    from .worker import run_isolated

    _check_output_suffix(output)
    _check_output("--output", output)
    _refuse_overwrites(_layout_outputs("--output", output, atlas_image), [mesh], root)
    opts = _parse_key_values(options)
    try:
        resolved = resolve_options(method, opts)
    except InvalidOptionError as err:
        raise click.UsageError(str(err)) from None
    err_console = _stderr_console()
    errors, results = [], []
    _RUN.partial, _RUN.current = (lambda: (results, errors)), mesh
    try:
        source = _load_for_unwrap(mesh, uv_set, root)
        try:  # options that depend on the mesh (texels_per_unit against its area)
            resolve_options(method, opts, mesh=source)
        except InvalidOptionError as err:
            raise click.UsageError(str(err)) from None
        bar, tick = _method_progress(_show_progress(quiet, no_progress), err_console)
        with bar:
            progress = None if tick is None else (lambda d, t: tick(method, d, t))
            out, info, seconds = run_isolated(
                source, method, timeout=timeout, progress=progress, **opts
            )
        written, images = _save_layout(out, output, atlas_image=atlas_image)
        report = score_mesh(out)
        w, h = info.atlas_size
        results.append({
            "source": str(mesh), "output": written, "method": method, "options": resolved,
            "time": seconds, "n_faces": out.n_faces, "n_charts": info.n_charts,
            "atlas_size": [w, h], "n_atlases": info.n_atlases,
            "n_fallback_charts": info.n_fallback_charts, "xatlas_scale": info.xatlas_scale,
            "notes": list(out.notes),
            "scores": report.scores.as_dict(), "defects": dict(report.defects),
        })  # fmt: skip
    except click.UsageError:
        raise
    except Exception as err:  # noqa: BLE001 - bad input, or a bug (re-raised with --debug)
        errors.append(_error_entry(mesh, err))
        if _fail(mesh, err, debug) == EXIT_INTERNAL:
            if as_json:
                _print_json(_json_doc("error", results, errors))
            sys.exit(EXIT_INTERNAL)
    if as_json:
        _print_json(_json_doc("ok" if results else "error", results, errors))
    elif results:
        from .report import format_number

        r = results[0]
        s = r["scores"]
        carried = ", ".join(os.path.basename(p) for p in images) or "the image embedded in it"
        where = (
            f"its size carried by {carried}" if atlas_image
            else f"score it with --texture-size {w}x{h}"
        )  # fmt: skip
        click.echo(_printable(
            f"{r['output']}: {method} in {r['time']:.2f} s, {r['n_charts']} charts, atlas "
            f"{w}x{h} ({where}); efficiency_inf "
            f"{format_number(s['efficiency_inf'])}, efficiency_2 {format_number(s['efficiency_2'])}, "
            f"M_inf {format_number(s['M_inf'])}, utilization {format_number(s['utilization'])}"
        ))
        if not quiet:
            for note in r["notes"]:
                click.echo(_printable(f"note: {mesh}: {note}"), err=True)
    if errors:
        sys.exit(EXIT_INPUT)


def _compare_optimize_options(func):
    """compare's --optimize, --objective and --keep-shape."""
    func = click.option(
        "--keep-shape", is_flag=True,
        help="With --optimize: similarities only (painted textures keep their aspect).",
    )(func)  # fmt: skip
    func = click.option(
        "--objective", type=click.Choice(["p99", "inf", "2"]), default=None,
        help="With --optimize: the requirement to cut (default: the one --rank-by measures, "
        "inf for efficiency_inf; p99 for keys without one).",
    )(func)  # fmt: skip
    return click.option(
        "--optimize", "optimize_layouts", is_flag=True,
        help="Also rank each method's layout optimised by `sampeff optimize` "
        "(<method>+optimize): how much of its loss was packing and scale.",
    )(func)  # fmt: skip


def _compare_optimize_request(optimize_layouts, objective, keep_shape):
    """sampeff.compare's ``optimize`` from compare's options (None: not asked)."""
    if not optimize_layouts:
        if objective is not None or keep_shape:
            raise click.UsageError("--objective and --keep-shape: only with --optimize")
        return None
    return {"keep_shape": keep_shape, **({"objective": objective} if objective else {})}


@cli.command("compare", epilog=_METHOD_EXIT_HELP)
@click.argument("mesh", type=click.Path(dir_okay=False))
@click.option("--methods", "methods", metavar="LIST",
              help="Comma-separated methods, each NAME or NAME:KEY=VALUE:...; 'all' for every "
                   "method (default: all but meshlab-iso, which is not deterministic).")  # fmt: skip
@click.option("-O", "--option", "options", multiple=True, metavar="KEY=VALUE",
              help="An option for every method that has it, e.g. -O padding=2 (repeatable).")  # fmt: skip
@click.option("--rank-by", default="efficiency_inf", show_default=True, metavar="KEY",
              help="Score to rank by: efficiency_inf, efficiency_2, M_inf, M_2, M_p99, "
                   "min_isotropy, density_min, density_p01, utilization, seam_length, n_charts, "
                   "n_foldovers, time, ...")  # fmt: skip
@click.option("--timeout", type=click.FloatRange(min=0), default=600.0, show_default=True,
              callback=lambda c, p, v: _finite(v),
              help="Seconds per method before its worker is killed (0: no limit).")  # fmt: skip
@click.option("-j", "--jobs", type=click.IntRange(1, 64), default=1, show_default=True,
              help="Methods run at once, each in its own process.")  # fmt: skip
@click.option("--uv-set", type=click.IntRange(0), default=0, show_default=True,
              help="glTF TEXCOORD_n set to read.")
@click.option("--strict", is_flag=True, help="Zero-UV-area faces make M_inf infinite.")
@click.option("--output-dir", type=click.Path(file_okay=False), metavar="DIR",
              help="Also write each layout as DIR/<mesh>.<method>.obj (+ its atlas PNG).")  # fmt: skip
@click.option("--html", "html_out", type=click.Path(dir_okay=False), metavar="OUT.html",
              help="Also write an HTML page: the ranked table and each layout's UV picture.")  # fmt: skip
@_compare_optimize_options
@_json_and_list_methods
@click.option("-q", "--quiet", is_flag=True, help="No notes or progress on stderr.")
@click.option("--no-progress", is_flag=True, help="No progress bars.")
@click.option("--debug", is_flag=True, help="Re-raise internal errors with a traceback.")
@_root_option
def compare_command(
    mesh, methods, options, rank_by, timeout, jobs, uv_set, strict, output_dir, html_out,
    optimize_layouts, objective, keep_shape, as_json, quiet, no_progress, debug, root,
):  # fmt: skip
    """Unwrap MESH with several methods and rank the layouts by their scores.

    Each method runs in its own worker process with a timeout: one that
    fails, crashes (the exit signal is reported) or hangs is listed as failed
    and the others go on.  All charts are packed by xatlas with the same
    pack options.  Rows are sorted by --rank-by (efficiency_inf by default:
    surface area over the texels needed for the layout's worst-case density,
    1 = isometric and fully packed); ties go to efficiency_2.
    """
    from .compare import RANK_KEYS, compare
    from .errors import InvalidOptionError
    from .unwrap import DEFAULT_METHODS, METHODS

    if rank_by not in RANK_KEYS:
        raise click.UsageError(f"--rank-by: expected one of {', '.join(RANK_KEYS)}, got {rank_by!r}")
    _check_suffix("--html", html_out, (".html", ".htm"))
    _check_output("--html", html_out)
    _check_output("--output-dir", output_dir, folder=True)
    if methods is None:
        specs = list(DEFAULT_METHODS)
    elif methods.strip() == "all":
        specs = list(METHODS)
    else:
        specs = [m for m in (x.strip() for x in methods.split(",")) if m]
        if not specs:
            raise click.UsageError("--methods: expected at least one method")
    opts = _parse_key_values(options)
    err_console = _stderr_console()
    try:
        from .compare import method_specs

        labels = [spec[0] for spec in method_specs(specs, opts)]  # unknown: usage errors
    except InvalidOptionError as err:
        raise click.UsageError(str(err)) from None
    optimize = _compare_optimize_request(optimize_layouts, objective, keep_shape)
    if optimize is not None:
        from .compare import OPTIMIZED_SUFFIX

        labels += [label + OPTIMIZED_SUFFIX for label in labels]
    stem = os.path.splitext(os.path.basename(mesh))[0]
    outputs = [("--html", html_out)] if html_out else []
    for label in labels if output_dir else ():
        name = os.path.join(output_dir, f"{stem}.{_safe_label(label)}.obj")
        outputs += _layout_outputs("--output-dir", name)
    _refuse_overwrites(outputs, [mesh], root)
    errors = []
    ranking = None
    _RUN.partial, _RUN.current = (lambda: ([], errors)), mesh
    try:
        source = _load_for_unwrap(mesh, uv_set, root)
        bar, tick = _method_progress(_show_progress(quiet, no_progress), err_console)
        with bar:
            ranking = compare(
                source, specs, options=opts, rank_by=rank_by, timeout=timeout, jobs=jobs,
                score_options={"strict": strict}, optimize=optimize, progress=tick,
                source=str(mesh),
            )  # fmt: skip
    except Exception as err:  # noqa: BLE001 - bad input, or a bug (re-raised with --debug)
        errors.append(_error_entry(mesh, err))
        if _fail(mesh, err, debug) == EXIT_INTERNAL:
            if as_json:
                _print_json(_json_doc("error", [], errors))
            sys.exit(EXIT_INTERNAL)
    unwritten = False
    if ranking is not None and (output_dir or html_out):
        try:
            _write_ranking_outputs(ranking, stem, output_dir, html_out, strict=strict)
        except OSError as err:  # the outputs, not the mesh: the ranking stands
            unwritten = True
            target = err.filename or html_out or output_dir
            _fail(target, err, debug)
            errors.append(dict(_error_entry(target, err), code="write_failed"))
    failed = [] if ranking is None else [e for e in ranking.entries if e.status != "ok"]
    for e in failed:
        errors.append({"code": "method_failed", "path": str(mesh), "method": e.label,
                       "message": f"{e.label}: {e.reason}"})  # fmt: skip
    n_ok = 0 if ranking is None else len(ranking.entries) - len(failed)
    status = "error" if not n_ok else "partial" if failed or unwritten else "ok"
    if as_json:
        _print_json(_json_doc(status, [ranking.to_dict()] if ranking else [], errors))
    elif ranking is not None:
        _print_ranking(ranking, quiet)
    if not n_ok or unwritten:
        sys.exit(EXIT_INPUT)


@cli.command("rank", epilog=EXIT_CODES_NO_GATE_HELP)
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--uv-set", "uv_sets", multiple=True, type=click.IntRange(0), metavar="N",
              help="UV set(s) to rank, repeatable (glTF TEXCOORD_N; default 0).")  # fmt: skip
@click.option("--rank-by", default="efficiency_inf", show_default=True, metavar="KEY",
              help="Score to rank by (see `sampeff compare --help`).")  # fmt: skip
@click.option("--texture-size", callback=_parse_size, metavar="WxH",
              help="Texture size for every layout (default: each image's size, else 1024x1024).")  # fmt: skip
@click.option("--strict", is_flag=True, help="Zero-UV-area faces make M_inf infinite.")
@click.option("--html", "html_out", type=click.Path(dir_okay=False), metavar="OUT.html",
              help="Also write an HTML page: the ranked table and each layout's UV picture.")  # fmt: skip
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document (schema-versioned).")
@click.option("-q", "--quiet", is_flag=True, help="No notes on stderr.")
@click.option("--debug", is_flag=True, help="Re-raise internal errors with a traceback.")
@_root_option
def rank_command(
    files, uv_sets, rank_by, texture_size, strict, html_out, as_json, quiet, debug, root,
):  # fmt: skip
    """Rank existing UV layouts of one mesh: several FILES, or several UV sets.

    Every layout must have the geometry of the first one (same triangles,
    positions matched within float32 rounding); a file that does not, or
    cannot be read, is refused with the reason and the others are ranked.
    """
    from .api import load
    from .compare import RANK_KEYS, check_same_geometry, rank_layouts

    if rank_by not in RANK_KEYS:
        raise click.UsageError(f"--rank-by: expected one of {', '.join(RANK_KEYS)}, got {rank_by!r}")
    _check_suffix("--html", html_out, (".html", ".htm"))
    _check_output("--html", html_out)
    _refuse_overwrites([("--html", html_out)] if html_out else [], files, root)
    for i, a in enumerate(files):  # one layout twice would tie with itself
        for b in files[:i]:
            if _same_file(a, b):
                raise click.UsageError(f"{a} is given twice (as {b})")
    sets = list(uv_sets) or [0]
    if len(set(sets)) < len(sets):
        raise click.UsageError(f"--uv-set: a set is given twice: {', '.join(map(str, sets))}")
    layouts, labels, errors = [], [], []
    _RUN.partial = lambda: ([], errors)
    internal = False
    for path in files:
        _RUN.current = path
        for n in sets:
            label = path if len(sets) == 1 else f"{path} [uv {n}]"
            try:
                m = load(path, uv_set=n, root=root)
                if layouts:
                    check_same_geometry(layouts[0], m)
                layouts.append(m)
                labels.append(label)
            except Exception as err:  # noqa: BLE001 - bad input, or a bug (re-raised with --debug)
                internal |= _fail(path, err, debug) == EXIT_INTERNAL
                errors.append(_error_entry(path, err))
    ranking = None
    _RUN.current = None
    if layouts:
        ranking = rank_layouts(
            layouts, labels, rank_by=rank_by,
            score_options={"strict": strict, "texture_size": texture_size},
        )  # fmt: skip
        if html_out:
            try:
                _write_ranking_outputs(ranking, None, None, html_out, strict=strict,
                                       texture_size=texture_size)  # fmt: skip
            except OSError as err:  # the page, not the layouts: the ranking stands
                _fail(html_out, err, debug)
                errors.append(dict(_error_entry(html_out, err), code="write_failed"))
    status = "error" if ranking is None else "partial" if errors else "ok"
    if as_json:
        _print_json(_json_doc(status, [ranking.to_dict()] if ranking else [], errors))
    elif ranking is not None:
        _print_ranking(ranking, quiet)
    if internal:
        sys.exit(EXIT_INTERNAL)
    if errors:
        sys.exit(EXIT_INPUT)


def _write_ranking_outputs(ranking, stem, output_dir, html_out, **score_options):
    """Write a ranking's layouts (``output_dir``: ``<stem>.<label>.obj`` with MTL and atlas
    images) and its HTML page, all together or none; print the page's path on stderr."""
    from .io import layout_writers, write_staged

    writers = []
    created = output_dir is not None and not os.path.isdir(output_dir)
    if output_dir:
        os.makedirs(output_dir, exist_ok=True)
        for e in ranking.entries:
            if e.mesh is not None:
                name = os.path.join(output_dir, f"{stem}.{_safe_label(e.label)}.obj")
                layout_writers(e.mesh, name, stage=writers)
    if html_out:
        page = _ranking_page(ranking, **score_options).encode("utf-8")
        writers.append((os.path.abspath(html_out), lambda fh: fh.write(page)))
    try:
        write_staged(writers)
    except BaseException:
        if created:
            with contextlib.suppress(OSError):
                os.rmdir(output_dir)
        raise
    if html_out:
        click.echo(_printable(os.path.abspath(html_out)), err=True)


def _ranking_page(ranking, **score_options):
    """An HTML page of a ranking: its table and each layout's UV picture (gamma)."""
    from . import __version__ as version
    from . import html, render
    from .api import score_mesh

    pictures = {}
    for e in ranking.entries:
        if e.status == "ok" and e.mesh is not None:
            rep = score_mesh(e.mesh, per_face=True, **score_options)
            fig = render.show_figure(e.mesh, rep, metric="gamma", view="uv", histogram=False)
            pictures[e.label] = html.Picture(render.png_bytes(fig), f"{e.label}: {_PICTURE_METRICS['gamma']}")
    section = html.compare_section(ranking.to_dict(), pictures)
    return html.report_page(
        [], title=f"sampeff: UV layouts of {os.path.basename(str(ranking.source))}",
        comparisons=[section], generator=f"sampeff {version}",
    )  # fmt: skip


# --------------------------------------------------------------------------- performance


@cli.command("bench")
@click.option(
    "--sizes", default="10k,100k,1m,4m", show_default=True, metavar="LIST",
    help="Triangle counts of the generated meshes (k = thousand, m = million).",
)  # fmt: skip
@click.option(
    "--formats", default="obj,glb,ply", show_default=True, metavar="LIST",
    help="File formats to write and read.",
)  # fmt: skip
@click.option("--repeat", type=click.IntRange(min=1), default=5, show_default=True,
              help="Runs per measurement (median, min, max).")  # fmt: skip
@click.option(
    "--dir", "folder", type=click.Path(file_okay=False), default=None, metavar="DIR",
    help="Folder of the generated files, reused between runs (default: $TMPDIR/sampeff-bench).",
)  # fmt: skip
@click.option(
    "--small", type=click.Path(dir_okay=False, exists=True), metavar="MESH",
    help="Small file for the start-up comparison with python -c 'import trimesh; "
    "trimesh.load(...)' (default: the smallest generated OBJ).",
)  # fmt: skip
@click.option("--no-kernel", is_flag=True, help="Skip the kernel comparison (numpy, C).")
@click.option("--no-first-run", is_flag=True, help="Skip the empty-cache (JIT) measurement.")
@click.option("--json", "as_json", is_flag=True, help="Print the measurements as one JSON document.")
@click.option("-q", "--quiet", is_flag=True, help="No progress on stderr.")
def bench_command(sizes, formats, repeat, folder, small, no_kernel, no_first_run, as_json, quiet):
    """Time sampeff on generated seamed meshes, stage by stage, against trimesh and naive numpy.

    Writes each mesh (UV charts, some mirrored, v and vt indexed apart) as OBJ,
    GLB and PLY once, then measures in fresh processes: `sampeff score` end to
    end with its peak memory (ru_maxrss), each stage, trimesh.load(process=False)
    on the same files, and the per-face kernel against a naive numpy version and
    a C loop (gcc).  Medians of --repeat runs; noisy on a loaded machine (the
    load average is recorded).
    """
    from . import bench

    try:
        size_list = bench.parse_sizes(sizes)
    except ValueError as err:
        raise click.BadParameter(str(err), param_hint="--sizes") from None
    fmt_list = [f.strip().lower() for f in formats.split(",") if f.strip()]
    bad = [f for f in fmt_list if f not in bench.FORMATS]
    if bad or not fmt_list:
        raise click.BadParameter(
            f"expected some of {', '.join(bench.FORMATS)}, got {formats!r}", param_hint="--formats"
        )
    if small is not None:  # before the long runs: the start-up comparison must score it
        from .api import load
        from .errors import SampeffError

        try:
            load(small)
        except (SampeffError, OSError) as err:
            raise click.BadParameter(_error_message(small, err), param_hint="--small") from None
    say = None if quiet else (lambda text: click.echo(f"bench: {text}", err=True))
    doc = bench.run_benchmark(
        size_list, fmt_list, repeat=repeat, folder=folder or bench.DEFAULT_FOLDER,
        kernel=not no_kernel, first_run=not no_first_run, small=small, progress=say,
    )  # fmt: skip
    if as_json:
        _print_json(doc)
    else:
        click.echo(bench.format_tables(doc))


@cli.command("tradeoff", epilog=EXIT_CODES_NO_GATE_HELP.replace(  # one mesh, nothing written
    " (the others of a batch are still scored), or an output\n     that could not be written", ""))
@click.argument("mesh", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True,
              help="Print the rows as one JSON document (with status and errors, as score's).")
@click.option("--repeat", type=click.IntRange(min=1), default=5, show_default=True,
              help="Timed runs per method (median).")  # fmt: skip
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the face samples.")
@click.option("--texture-size", callback=_parse_size, metavar="WxH",
              help="Texture size for every texture (default: the image's size, else 1024x1024).")
@click.option("--uv-set", type=click.IntRange(0), default=0, show_default=True,
              help="glTF TEXCOORD_n set to use.")
@click.option("--lattice", type=click.Choice(["rect", "hex"]), default="rect", show_default=True,
              help="Sampling lattice.")  # fmt: skip
@click.option("--debug", is_flag=True, help="Re-raise internal errors with a traceback.")
@_root_option
def tradeoff_command(mesh, as_json, repeat, seed, texture_size, uv_set, lattice, debug, root):
    """Time and error of the cheaper ways to MESH's requirements, against exact float64.

    Rows: exact Gamma vs the lambda1 bound, the early-exit exact L-inf, float32
    vs float64, and M_2 from a random 1% and 10% of the faces (--seed) with a
    95% confidence interval.  Each row's time is the per-face pass alone (median
    of --repeat runs); its error is relative to the exact float64 result.

    The interval is the normal one: the estimate +- 1.96 standard errors of the
    ratio estimator, its lower end clipped at 0 (M_2 is never negative).  A
    sampled row needs at least 30 faces in its sample (1% of 3000 faces, 10% of
    300): below that it gives no value, only the reason (JSON: null and
    "reason").  A sample whose faces all have the same stretch gives its value
    but no interval: its zero spread says nothing about the faces not sampled.
    """
    _RUN.current = mesh
    try:
        from . import api, tradeoff

        uv_mesh = api.load(mesh, uv_set=uv_set, root=root)
        doc = tradeoff.tradeoff_rows(uv_mesh, repeat=repeat, texture_size=texture_size,
                                     lattice=lattice, seed=seed)  # fmt: skip
    except Exception as err:  # noqa: BLE001 - sorted into input and internal errors
        code = _fail(mesh, err, debug)
        if as_json:  # one document all the same, as score --json prints
            _print_json(_json_doc("error", [], [_error_entry(mesh, err)]))
        sys.exit(code)
    if as_json:
        head = _json_doc("ok", [], [])
        del head["results"]  # the rows are the document's own keys
        _print_json({**head, **doc})
    else:
        click.echo(tradeoff.format_tradeoff(doc))


def _small_pages():
    """Turn off numpy's transparent-huge-page hint for this process (the command's own).

    numpy asks for huge pages (``madvise(MADV_HUGEPAGE)``) on every large array;
    where the kernel then compacts memory to find them (``defrag = madvise``, a
    common default), first touches stall.  Measured on the project's machines,
    a 4M-triangle OBJ scores in 2.3 s without the hint and 2.7-3.3 s with it.
    ``NUMPY_MADVISE_HUGEPAGE`` in the environment still decides when set.
    """
    if "NUMPY_MADVISE_HUGEPAGE" in os.environ:
        return
    try:
        from numpy._core.multiarray import _set_madvise_hugepage
    except ImportError:  # pragma: no cover - numpy < 2
        try:
            from numpy.core.multiarray import _set_madvise_hugepage
        except ImportError:
            return
    _set_madvise_hugepage(False)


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
    global _RUN
    _RUN = _Run()
    args = sys.argv[1:] if argv is None else [str(a) for a in argv]
    try:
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
