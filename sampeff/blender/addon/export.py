"""The temporary export the ``sampeff`` command scores when the library is not in Blender.

The mesh goes out as binary PLY: vertices as doubles (the world-space values
the add-on computed), triangles with their per-corner UVs as floats (Blender's
own float32 values, so nothing is rounded), ``texnumber`` per face and one
``comment TextureFile`` per texture naming a blank PNG of the texture's size
(sampeff reads only its header), so ``sampeff score`` sees the same arrays and
sizes as the library would.  Everything lives in a private temporary folder
that is removed afterwards.  This is the only module of the add-on that writes
files: those exports, and the constraints file of the install button's pip.
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import zlib

import numpy as np

__all__ = [
    "CommandError", "blank_png", "run_score", "texture_file_name", "write_constraints",
    "write_export",
]  # fmt: skip


class CommandError(RuntimeError):
    """The ``sampeff`` command failed: the message is its own, or says how it ended."""


def blank_png(width: int, height: int) -> bytes:
    """A 1-bit PNG of ``width`` x ``height`` texels (small: its rows compress to nothing)."""

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    row = bytes(1 + (width + 7) // 8)
    rows_per_block = max(1, (1 << 20) // len(row))
    z = zlib.compressobj(9)
    parts = [z.compress(row * min(rows_per_block, height - start))
             for start in range(0, height, rows_per_block)]  # fmt: skip
    parts.append(z.flush())
    header = struct.pack(">IIBBBBB", width, height, 1, 3, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"PLTE", bytes([128] * 3))
        + chunk(b"IDAT", b"".join(parts)) + chunk(b"IEND", b"")
    )  # fmt: skip


def write_constraints(folder, pins) -> str:
    """Write pip's constraints file ``folder/constraints.txt`` (``name==version`` lines)."""
    path = os.path.join(folder, "constraints.txt")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("".join(f"{name}=={version}\n" for name, version in pins.items()))
    return path


def texture_file_name(i, texture):
    """Name of texture ``i``'s image in the export (a UDIM token for tiled images)."""
    return f"texture_{i}.1001.png" if texture.tiled else f"texture_{i}.png"


def write_export(folder, arrays) -> str:
    """Write ``arrays`` (:class:`~.meshdata.MeshArrays`) as ``folder/mesh.ply``; return its path.

    Textures of known size get a blank PNG of that size; the others a name
    with no file (sampeff then assumes its default size, with a note).
    """
    names = []
    for i, tex in enumerate(arrays.textures):
        name = texture_file_name(i, tex)
        if tex.size is not None:
            with open(os.path.join(folder, name), "wb") as fh:
                fh.write(blank_png(*tex.size))
        else:
            name = f"texture_{i}_size_unknown.png"
        names.append(name)
    several = len(arrays.textures) > 1
    n_v, n_f = len(arrays.vertices), len(arrays.faces)
    header = ["ply", "format binary_little_endian 1.0", "comment written by sampeff for Blender"]
    header += [f"comment TextureFile {name}" for name in names]
    header += [
        f"element vertex {n_v}", "property double x", "property double y", "property double z",
        f"element face {n_f}", "property list uchar int vertex_indices",
        "property list uchar float texcoord",
    ]  # fmt: skip
    fields = [("n", "u1"), ("v", "<i4", (3,)), ("m", "u1"), ("t", "<f4", (6,))]
    if several:
        header.append("property int texnumber")
        fields.append(("tex", "<i4"))
    header.append("end_header\n")
    rec = np.zeros(n_f, dtype=np.dtype(fields))
    rec["n"], rec["m"] = 3, 6
    rec["v"] = arrays.faces
    rec["t"] = arrays.loop_uv[arrays.tri_loops].reshape(-1, 6)
    if several:
        rec["tex"] = arrays.face_texture
    path = os.path.join(folder, "mesh.ply")
    with open(path, "wb") as fh:
        fh.write("\n".join(header).encode())
        fh.write(np.ascontiguousarray(arrays.vertices, dtype="<f8").tobytes())
        fh.write(rec.tobytes())
    return path


def run_score(command, mesh_path, per_face_path, options, *, tick=None):
    """Run ``command score MESH --json --per-face NPZ ...``: ``(document, per-face arrays)``.

    Parameters
    ----------
    command : str
        The ``sampeff`` executable.
    options : list of str
        More ``score`` options (``--density``, ``--texture-size``, ...).
    tick : callable(), optional
        Called about five times a second while the command runs.

    Raises
    ------
    CommandError
        The command could not start, printed no document, or reported an error.
    """
    argv = [command, "score", mesh_path, "--json", "--per-face", per_face_path,
            "--no-progress", *options]  # fmt: skip
    try:
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                stdin=subprocess.DEVNULL)  # fmt: skip
    except OSError as err:
        raise CommandError(f"cannot run {command}: {err}") from err
    while True:
        try:
            out, err = proc.communicate(timeout=0.2)
            break
        except subprocess.TimeoutExpired:
            if tick is not None:
                tick()
    try:
        doc = json.loads(out.decode("utf-8"))
    except ValueError:
        lines = err.decode("utf-8", "replace").strip().splitlines()
        raise CommandError(
            f"{command} exited with {proc.returncode} and no JSON document"
            + (f": {lines[-1]}" if lines else "")
        ) from None
    if doc.get("errors") or not doc.get("results"):
        message = (doc.get("errors") or [{}])[0].get("message") or f"exit {proc.returncode}"
        raise CommandError(f"sampeff: {message}")
    with np.load(per_face_path) as npz:
        arrays = {key: npz[key] for key in npz.files}
    return doc, arrays
