"""The per-file task of a batch, and the scoring options that identify its results.

:func:`score_task` runs in a worker process (of the local pool, or under a Dask
worker): it hashes the mesh file and the files it references, loads and scores
it, and returns everything the results database stores as plain data, the
report already encoded as JSON.  It never raises for a bad file: the result's
``status`` says what happened.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import time

__all__ = ["HOOK_VARIABLE", "SCORE_OPTIONS", "checked_options", "options_hash", "score_task"]

#: the scoring options of ``sampeff score`` that a batch takes, with their defaults: these
#: (and only these) make a result's ``options_hash``
SCORE_OPTIONS = {
    "texture_size": None,
    "uv_set": 0,
    "domain": "auto",
    "lattice": "rect",
    "strict": False,
}

#: environment variable naming a ``module:function`` that workers call with each file's
#: path before scoring it: the fault-injection hook of the tests (a crash, a hang)
HOOK_VARIABLE = "SAMPEFF_BATCH_HOOK"


def checked_options(options) -> dict:
    """The scoring options with their defaults filled in, checked, in canonical form.

    Raises
    ------
    InvalidOptionError
        An unknown option, or a value the option does not take.

    Examples
    --------
    >>> checked_options({"texture_size": (2048, 1024), "lattice": "hex"})["texture_size"]
    [2048, 1024]
    >>> checked_options({})
    {'texture_size': None, 'uv_set': 0, 'domain': 'auto', 'lattice': 'rect', 'strict': False}
    """
    from ..api import _checked_texture_size
    from ..domain import DOMAINS
    from ..errors import InvalidMeshError, InvalidOptionError

    unknown = sorted(set(options) - set(SCORE_OPTIONS))
    if unknown:
        raise InvalidOptionError(
            f"unknown scoring option{'s' * (len(unknown) > 1)} {', '.join(unknown)}; "
            f"expected some of {', '.join(SCORE_OPTIONS)}"
        )
    out = {**SCORE_OPTIONS, **options}
    try:
        size = _checked_texture_size(out["texture_size"])
    except InvalidMeshError as err:
        raise InvalidOptionError(str(err)) from None
    out["texture_size"] = None if size is None else list(size)
    uv_set = out["uv_set"]
    if isinstance(uv_set, bool) or not isinstance(uv_set, int) or uv_set < 0:
        raise InvalidOptionError(f"uv_set: expected a non-negative integer, got {uv_set!r}")
    if out["domain"] not in DOMAINS:
        raise InvalidOptionError(
            f"domain: expected one of {', '.join(DOMAINS)}, got {out['domain']!r}"
        )
    if out["lattice"] not in ("rect", "hex"):
        raise InvalidOptionError(f"lattice: expected 'rect' or 'hex', got {out['lattice']!r}")
    if not isinstance(out["strict"], bool):
        raise InvalidOptionError(f"strict: expected True or False, got {out['strict']!r}")
    return out


def options_hash(options) -> str:
    """16 hex digits of the SHA-256 of the canonical JSON of :func:`checked_options`.

    Examples
    --------
    >>> options_hash({}) == options_hash({"domain": "auto", "strict": False})
    True
    """
    text = json.dumps(checked_options(options), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _hook():
    spec = os.environ.get(HOOK_VARIABLE, "").strip()
    if not spec:
        return None
    import importlib

    module, _, name = spec.partition(":")
    return getattr(importlib.import_module(module), name or "hook")


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def failure(status, code, message, *, seconds=0.0, **known) -> dict:
    """The result of a file that could not be scored (``status`` error, timeout, crashed or
    memory), with what is ``known`` of it (``path``, ``worker``, its hash...)."""
    from ..errors import printable

    return {**known, "status": status, "error_code": code, "message": printable(message),
            "seconds": seconds}  # fmt: skip


def score_task(task: dict, *, hook=None) -> dict:
    """Hash, load and score one mesh file: the result row of the results database.

    Parameters
    ----------
    task : dict
        ``path`` and ``root`` (absolute), ``options`` (:func:`checked_options`).
    hook : callable(path), optional
        Called before the file is read (see :data:`HOOK_VARIABLE`).

    Returns
    -------
    dict
        ``status`` ("ok", "error" or "memory"), ``error_code``, ``message``, the file's
        ``size``, ``mtime``, ``sha256``, ``refs`` (:class:`~._files.ReferenceRow`) and
        ``refs_sha256``, and when scored ``n_faces``, ``scores``, ``defects``,
        ``textures`` (dicts), ``report`` and ``timings`` (JSON text), ``seconds`` and
        ``worker``.

    Notes
    -----
    The file and every file it references (:func:`sampeff.io.references`) are hashed
    before the file is loaded; the rows of its references then say what the loader
    read (:func:`sampeff.io.files_read`).  References are read only inside ``root``.
    """
    from ..api import load_and_score
    from ..errors import error_entry as _error_entry
    from ..errors import OutOfMemoryError
    from ..report import SCHEMA_VERSION, json_safe
    from ._files import file_identity, loader_references

    t0 = time.perf_counter()
    path, root = task["path"], task["root"]
    out = {"path": path, "worker": worker_name(), "schema_version": SCHEMA_VERSION}
    try:
        if hook is not None:
            hook(path)
        identity = file_identity(path, root)
        out.update(identity)
        mesh, report = load_and_score(path, root=root, **task["options"])
        out["refs"], out["refs_sha256"] = loader_references(identity, mesh)
        del mesh
    except (MemoryError, OutOfMemoryError):  # the loaders turn a MemoryError into the latter
        limit = task.get("max_memory")
        said = f" (--max-memory {_bytes(limit)})" if limit else ""
        return failure("memory", "memory", f"{path}: out of memory{said}",
                       seconds=time.perf_counter() - t0, **out)  # fmt: skip
    except Exception as err:  # noqa: BLE001 - every failure is a result, with its code
        entry = _error_entry(path, err)
        message = entry["message"]
        if entry["code"] == "internal":
            message = f"{path}: internal error: {type(err).__name__}: {err}"
        return failure("error", entry["code"], message, seconds=time.perf_counter() - t0, **out)
    doc = json_safe(report.to_dict())
    timings = doc.pop("timings")
    out.update(
        status="ok", error_code=None, message=None,
        n_faces=report.n_faces, n_textures=len(report.textures),
        scores=report.scores.as_dict(), defects=dict(report.defects),
        textures=[_texture_row(t) for t in report.textures],
        report=json.dumps(doc, allow_nan=False, separators=(",", ":")),
        timings=json.dumps(timings, allow_nan=False, separators=(",", ":")),
    )  # fmt: skip
    out["seconds"] = time.perf_counter() - t0
    return out


def _texture_row(tex) -> dict:
    row = {
        "name": tex.name, "image": tex.image, "width": tex.size[0], "height": tex.size[1],
        "size_source": tex.size_source, "tile": tex.tile, "n_charts": tex.n_charts,
        "n_foldovers": tex.n_foldovers, "overlap": tex.overlap,
    }  # fmt: skip
    row.update(tex.scores.as_dict())
    return row


def _bytes(n) -> str:
    for unit, step in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= step:
            return f"{n / step:.3g} {unit}"
    return f"{n} bytes"
