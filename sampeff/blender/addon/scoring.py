"""Score a Blender object with sampeff: the document of ``sampeff score --json``, per-face arrays.

Two paths give the same figures on the same arrays:

- the library in Blender's Python: the arrays go to ``sampeff.make_uvmesh`` and
  ``sampeff.score`` directly;
- the ``sampeff`` command: the arrays are exported to a temporary PLY (exact:
  doubles and Blender's float32 UVs) and scored by ``sampeff score --json
  --per-face``; the document's file names are then replaced by the object's
  and its textures' names.

Either way the document gets a ``blender`` entry: the object, the UV map,
whether modifiers were applied, and which sampeff scored it.
"""

from __future__ import annotations

import os
import tempfile
from typing import NamedTuple

import numpy as np

from . import export, library
from .meshdata import MeshArrays, evaluated_mesh, mesh_arrays, sampeff_arrays

__all__ = ["ScoreResult", "ScoringError", "Settings", "read_arrays", "score_arrays"]


class ScoringError(RuntimeError):
    """Scoring failed on bad input or a missing sampeff: the message is for the user."""


class Settings(NamedTuple):
    """What the panel asks of a scoring run."""

    apply_modifiers: bool = True
    #: (W, H) for every texture, or None for the images' own sizes
    texture_size: tuple[int, int] | None = None
    #: target texel density (texels per world unit), for the required texture sizes
    density: float | None = None
    pow2: bool = False


class ScoreResult(NamedTuple):
    #: the JSON document of ``sampeff score --json`` (NaN as null, infinities as "inf")
    document: dict
    #: per-triangle arrays (``sampeff score --per-face``)
    face_arrays: dict
    #: (n_charts,) bool: charts whose majority is mirrored
    mirrored_chart: np.ndarray
    arrays: MeshArrays
    backend: library.Backend


def read_arrays(context, obj, *, apply_modifiers) -> MeshArrays:
    """The object's mesh as :class:`MeshArrays` (call in Object mode: edit-mode data is stale)."""
    depsgraph = context.evaluated_depsgraph_get()
    with evaluated_mesh(obj, depsgraph, apply_modifiers=apply_modifiers) as (read_obj, mesh):
        return mesh_arrays(read_obj, mesh, name=obj.name)


def _blender_entry(obj, arrays, settings, backend):
    return {
        "object": obj.name,
        "uv_map": arrays.uv_map,
        "modifiers_applied": bool(settings.apply_modifiers),
        "coordinates": "world",
        "n_polygons": arrays.n_polygons,
        "n_loops": len(arrays.loop_uv),
        "sampeff": backend.kind,
        "sampeff_detail": backend.detail,
        "texture_size": list(settings.texture_size) if settings.texture_size else None,
        "density": settings.density,
        "pow2": bool(settings.pow2),
    }


def _score_library(obj, arrays, settings, progress):
    try:
        sampeff = library.import_library()
        from sampeff.charts import weld_by_value
    except ImportError as err:
        raise ScoringError(f"sampeff cannot be imported in Blender's Python: {err}") from err
    uv, uv_faces = sampeff_arrays(arrays, weld_by_value)
    textures = tuple(
        sampeff.Texture(t.name, t.image, t.size, t.materials) for t in arrays.textures
    )
    try:
        mesh = sampeff.make_uvmesh(
            arrays.vertices, arrays.faces, uv, uv_faces, arrays.face_texture, textures,
            source=obj.name, n_polygons=arrays.n_ngons, notes=arrays.notes,
        )  # fmt: skip
        report = sampeff.score(
            mesh, texture_size=settings.texture_size, density=settings.density,
            pow2=settings.pow2, per_face=True, progress=progress,
        )  # fmt: skip
    except sampeff.SampeffError as err:
        raise ScoringError(str(err)) from err
    doc = {
        "schema_version": sampeff.SCHEMA_VERSION,
        "sampeff_version": sampeff.__version__,
        "status": "ok",
        "results": [report.to_dict()],
        "errors": [],
    }
    return sampeff.json_safe(doc), dict(report.face_arrays), np.asarray(report.charts["mirrored"])


def _score_command(obj, arrays, settings, backend, tick):
    options = []
    if settings.texture_size:
        options += ["--texture-size", "{}x{}".format(*settings.texture_size)]
    if settings.density:
        options += ["--density", repr(float(settings.density))]
    if settings.pow2:
        options.append("--pow2")
    with tempfile.TemporaryDirectory(prefix="sampeff-blender-") as folder:
        path = export.write_export(folder, arrays)
        try:
            doc, face_arrays = export.run_score(
                backend.where, path, os.path.join(folder, "faces.npz"), options, tick=tick
            )
        except export.CommandError as err:
            raise ScoringError(str(err).replace(path, obj.name)) from err
    result = doc["results"][0]
    files = {}
    for i, tex in enumerate(arrays.textures):
        files[export.texture_file_name(i, tex)] = tex.name
        files[f"texture_{i}_size_unknown.png"] = tex.name
    for entry, tex in zip(result["textures"], arrays.textures):
        name = entry["name"]
        tile = name[name.rindex(" [") :] if name.endswith("]") and " [" in name else ""
        entry["name"], entry["image"] = tex.name + tile, tex.image
    notes = []
    for note in result.get("notes", ()):
        for file, name in files.items():
            note = note.replace(file, name)
        notes.append(note)
    result.update(source=obj.name, notes=list(arrays.notes) + notes, n_polygons=arrays.n_ngons)
    result["options"].pop("uv_set", None)  # the temporary file's, not a Blender UV map
    result["references"] = []  # the temporary export's files, gone; the library path reads none
    mirrored = np.array([bool(c["mirrored"]) for c in result.get("charts", ())], dtype=bool)
    return doc, face_arrays, mirrored


def score_arrays(obj, arrays, settings, backend, *, progress=None) -> ScoreResult:
    """Score the arrays read from ``obj`` with the given sampeff.

    Parameters
    ----------
    obj : bpy.types.Object
        Names the result.
    arrays : MeshArrays
    settings : Settings
    backend : library.Backend
    progress : callable(done, total), optional

    Raises
    ------
    ScoringError
        sampeff is missing or failed, or the mesh cannot be scored.
    """
    if backend.kind == "library":
        doc, face_arrays, mirrored = _score_library(obj, arrays, settings, progress)
    elif backend.kind == "command":
        ticks = [0]

        def tick():
            ticks[0] = min(ticks[0] + 1, 99)
            if progress is not None:
                progress(ticks[0], 100)

        doc, face_arrays, mirrored = _score_command(obj, arrays, settings, backend, tick)
    else:
        raise ScoringError(
            f"{backend.detail}: install it from the sampeff panel or the add-on's preferences, "
            "or set the sampeff command there"
        )
    doc["blender"] = _blender_entry(obj, arrays, settings, backend)
    return ScoreResult(doc, face_arrays, mirrored, arrays, backend)
