"""Bounded-time fuzzing of the mesh loaders, and of scoring whatever they load.

    python tests/fuzz.py --format obj --minutes 10          # atheris if installed
    python tests/fuzz.py --format glb --minutes 10 --engine mutate
    python tests/fuzz.py --format ply --seconds 30 --crashes /tmp/ply-crashes

Formats: ``obj`` (both OBJ engines, numpy and compiled, alternately), ``mtl``
(a fixed OBJ, mutated material library), ``ply`` (ascii, binary little and big
endian seeds), ``glb`` (raw bytes, the JSON chunk, or one JSON value replaced,
container kept valid) and ``gltf`` (JSON text beside an external ``.bin``).

Every input is written to a file and goes through what ``sampeff score --json``
does: ``load_mesh``, ``score_mesh``, ``Report.to_dict`` and strict JSON, and
``sampeff.io.references``.  A path-escape mutation points the references each
format carries (glTF buffer and image URIs, OBJ ``mtllib``, MTL ``map_*``, PLY
``TextureFile``) outside the asset folder (climbs, percent-encoded climbs,
absolute paths, ``file:`` and ``http:`` URIs, symlinks that leave it) at files
that exist there: every file the process opens meanwhile is watched (an audit
hook), and one opened outside the asset folder is a finding.  The
allowed outcomes are a report, a :class:`~sampeff.errors.SampeffError` or an
``OSError``; anything else (including a numpy warning, which the tests'
configuration turns into an error, and a MemoryError) is a finding: the input
and its traceback are saved under ``--crashes`` (default ``fuzz-crashes/``),
one file per distinct place in the code, and the run goes on.

The budget: an input of ``n`` bytes that instantiates ``t`` triangles in ``d``
texture domains must answer within ``3 s + 10 s/MB · n + 2 s per million
triangles + 2 s per thousand domains`` of CPU time (and ``--slow`` seconds of
wall time, 30), and raise the peak memory by at most ``1 GB + 400 B · (n +
t)``, under an address-space limit of 4 GB (``--memory-gb``, as ``ulimit
-v``); the fuzzer sets ``SAMPEFF_MAX_FACES`` to 10^6, so ``t`` is bounded too
(the loaders refuse more before allocating), as ``SAMPEFF_MAX_TEXTURES``
bounds ``d``.  An input over its budget is a finding (``slow:`` or
``memory:``); ``--slow 0`` times nothing.  These constants are 5-50 times what
sampeff needs; a quadratic stage passes them at a few hundred kilobytes.  A
share of the inputs (``--hostile``, 2 %) comes from generators of small files
with costly content (:data:`HOSTILE`: coincident faces, fans, faces on one
edge, duplicate vertices, a material per face, huge polygons, PLY headers of
many properties or elements, glTF chains, wide trees, cycles, shared nodes and
instancing), of a size log-uniform up to ``--hostile-max``.
``--execs N`` (mutate engine) stops after N inputs instead of a time: with
``--seed`` the same inputs on every machine, as the default test suite needs.

Engines: ``atheris`` (coverage-guided libFuzzer, ``pip install -e '.[fuzz]'``)
with a custom mutator that mixes libFuzzer's byte mutations with the
format-aware ones below; ``mutate`` (no dependency) applies the format-aware
mutations to random seeds.  Either way the run ends after the time given and
prints one line: executions, findings, distinct findings.  Keep each finding
as a regression input under ``tests/data/fuzz/`` once it is fixed
(``tests/test_fuzz.py`` replays them all in the default suite).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import random
import resource
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import traceback
import urllib.parse
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
FORMATS = ("obj", "mtl", "ply", "glb", "gltf")
SUFFIX = {"obj": ".obj", "mtl": ".obj", "ply": ".ply", "glb": ".glb", "gltf": ".gltf"}

# --------------------------------------------------------------------------- dictionaries

_NUMBERS = [
    b"0", b"-0", b"1", b"-1", b"2", b"3", b"-4", b"nan", b"NaN", b"inf", b"-inf", b"Infinity",
    b"1e309", b"-1e309", b"1e-320", b"4.9e-324", b"1e30", b"1e-30", b"1e300", b"1e155",
    b"2147483647", b"2147483648", b"-2147483649", b"4294967295", b"4294967296",
    b"9223372036854775807", b"9223372036854775808", b"99999999999999999999999", b"0x10",
    b"1_0", b"+1", b"1.", b".5", b"1e", b"e5", b"--1", b"1e+", b"0.30000000000000004",
]  # fmt: skip
TOKENS = {
    "obj": _NUMBERS + [
        b"v ", b"vt ", b"vn ", b"f ", b"l ", b"p ", b"o ", b"g ", b"s 1", b"usemtl ", b"usemtl m",
        b"mtllib ", b"mtllib mat.mtl", b"/", b"//", b"///", b"1/1", b"-1/-1", b"1//1", b"1/1/1",
        b"\\\n", b"\\\r\n", b"\\", b"\r\n", b"\r", b"\n", b"\t", b" ", b"#", b"# c\n",
        b"\xef\xbb\xbf", b"\x00", b"\x0b", b"\x0c", b"\xff", b"\xc3\xa9", b"f 1/1 2/2 3/3\n",
        b"v 1e30 0 0\n", b"vt 1e30 0\n", b"f -1/-1 -2/-2 -3/-3\n", b"vt 0 0\n", b"v 0 0 0\n",
    ],
    "ply": _NUMBERS + [
        b"ply\n", b"format ascii 1.0\n", b"format binary_little_endian 1.0\n",
        b"format binary_big_endian 1.0\n", b"element vertex ", b"element face ",
        b"element edge 1\n", b"element vertex 4294967295\n", b"element face 99999999999\n",
        b"property float x\n", b"property double s\n", b"property float t\n",
        b"property uchar texnumber\n", b"property int texnumber\n",
        b"property list uchar int vertex_indices\n", b"property list uint int vertex_indices\n",
        b"property list int uint vertex_index\n", b"property list uchar float texcoord\n",
        b"property list float float texcoord\n", b"end_header\n", b"end_header\r\n",
        b"comment TextureFile tex.png\n", b"comment TextureFile missing.png\n", b"obj_info x\n",
        b"\xff\xff\xff\xff", b"\xff\xff\xff\x7f", b"\x00\x00\x00\x80", b"\x00\x00\x80\x7f",
        b"\x00\x00\xc0\x7f", b"\x00\x00\x80\xff", b"\x7f\xf0\x00\x00\x00\x00\x00\x01", b"\x00",
        b"\x03", b"\x04", b"\xfd", b"\x06",
    ],
    "glb": _NUMBERS + [
        b'"count":', b'"byteOffset":', b'"byteStride":', b'"byteLength":', b'"bufferView":',
        b'"buffer":', b'"componentType":5126', b"5125", b"5123", b"5121", b"5120", b"5122",
        b"5124", b'"type":"VEC3"', b'"type":"VEC2"', b'"type":"SCALAR"', b'"type":"MAT4"',
        b'"mode":', b'"indices":', b'"material":', b'"TEXCOORD_1"', b'"POSITION"',
        b'"KHR_draco_mesh_compression"', b'"sparse":{"count":1,"indices":{"bufferView":0,'
        b'"componentType":5125},"values":{"bufferView":0}}', b'"normalized":true', b'"uri":"',
        b'"data:application/octet-stream;base64,AAAA"', b'"matrix":[0,0,0,0,0,0,0,0,0,0,0,0,0,0,'
        b'0,0]', b'"rotation":[0,0,0,0]', b'"scale":[1e308,1e308,1e308]', b'"children":[0]',
        b"null", b"[]", b"{}", b"true", b'""', b"glTF", b"JSON", b"BIN\x00", b"\xff\xff\xff\xff",
        b"\x00\x00\x80\x7f", b"\x00\x00\xc0\x7f", b"\x00",
    ],
}  # fmt: skip
TOKENS["mtl"] = TOKENS["obj"] + [
    b"newmtl ", b"newmtl m\n", b"map_Kd ", b"map_Kd tex.png\n", b"map_Kd missing.png\n",
    b"map_Kd -s 1 1 1 -o 0 0 tex.png\n", b"-bm", b"-clamp on", b"-mm 0 1", b"-texres",
    b"map_Kd broken.png\n", b"map_Kd ..\\tex.png\n", b"map_Kd /dev/null\n", b"map_Kd .\n",
]  # fmt: skip
TOKENS["gltf"] = TOKENS["glb"] + [b'"uri":"mesh.bin"', b'"uri":"missing.bin"', b'"uri":"."']

#: JSON values a structural glTF mutation puts anywhere in the document
JSON_VALUES = [
    None, True, False, 0, 1, 2, 3, 4, 5, 6, 7, -1, 2**31, 2**32, 2**64, -(2**40), 0.5, 1e308,
    -1e308, 1e-320, "", "x", "VEC3", "SCALAR", "MAT4", "data:,", "missing.bin", [], [0], [0, 1],
    [-1], [0] * 16, [1e308] * 16, {}, {"index": 0}, {"index": 9}, {"source": 0}, {"uri": "x"},
    5126, 5125, 5123, 5121, 5120, 5122, 5124,
]  # fmt: skip


# --------------------------------------------------------------------------- seeds


def _seed_folder(fmt: str, folder: Path) -> list[bytes]:
    """Write the side files an input needs (MTL, images, .bin) into ``folder``; return seeds."""
    sys.path.insert(0, str(HERE))
    import io_helpers as t  # the tests' independent writers

    from PIL import Image

    rng = np.random.default_rng(5)
    Image.new("RGB", (16, 8)).save(folder / "tex.png")
    (folder / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 20)
    seeds = []
    if fmt in ("obj", "mtl"):
        (folder / "mat.mtl").write_text("newmtl m\nmap_Kd -s 1 1 1 tex.png\nnewmtl n\n")
        seeds += [
            (t.MESSY_OBJ + t.HEAD).encode(),
            t.HEAD.encode(),
            b"mtllib mat.mtl\nusemtl m\n" + t.HEAD.encode() + b"usemtl n\nf 3/3 2/2 1/1\n",
        ]
        v, vt, f, ft = t.seamed_grid(4, rng)
        text = t.streamed_obj(v, vt, f, ft, rng, mtl="mat.mtl", materials=["m"] * 8 + ["n"] * 8)
        seeds.append(text.encode())
        if fmt == "mtl":
            obj = b"mtllib mat.mtl\nusemtl m\n" + t.HEAD.encode() + b"usemtl n\nf 3/3 2/2 1/1\n"
            (folder / "mesh.obj").write_bytes(obj)
            seeds = [
                (folder / "mat.mtl").read_bytes(),
                b"# x\r\nnewmtl m\r\n\tmap_Kd -bm 0.5 -o 0 0 tex.png # c\r\nnewmtl n\r\n",
                b"\xef\xbb\xbfnewmtl m\nmap_Kd \\\ntex.png\n",
            ]
    elif fmt == "ply":
        for per_face in (False, True):
            for fmt_name in ("ascii", "binary_little_endian", "binary_big_endian"):
                elements, _, _ = t.ply_fixture(rng, per_face=per_face, polygons=per_face)
                seeds.append(t.write_ply(folder / "seed.ply", fmt_name, elements).read_bytes())
        pos = rng.random((4, 3)).tolist()
        elements = [
            ("vertex", [("x", "double"), ("y", "double"), ("z", "double"), ("texture_u", "float"),
                        ("texture_v", "float")], [tuple(p) + (0.25, 0.5) for p in pos]),
            ("face", [("vertex_index", ("uchar", "uint")), ("texnumber", "int")],
             [((0, 1, 2), 1), ((0, 2, 3), 0), ((1, 2, 3), 1)]),
        ]  # fmt: skip
        for fmt_name in ("ascii", "binary_little_endian"):
            comments = ["TextureFile tex.png", "TextureFile b.png"]
            path = t.write_ply(folder / "seed.ply", fmt_name, elements, comments)
            seeds.append(path.read_bytes())
        (folder / "seed.ply").unlink()
    else:
        g, *_ = t.scene_fixture(folder, rng)
        (folder / "tex.png").unlink()
        Image.new("RGB", (16, 8)).save(folder / "tex.png")
        small = t.small_gltf()
        if fmt == "glb":
            seeds.append(g.save_glb(folder / "seed.glb").read_bytes())
            seeds.append(small.save_glb(folder / "seed.glb").read_bytes())
            seeds.append(t.draco_glb(folder, rng, "seed.glb")[0].read_bytes())
            (folder / "seed.glb").unlink()
        else:
            seeds.append(g.save_gltf(folder / "seed.gltf", "mesh.bin").read_bytes())
            seeds.append(small.save_gltf(folder / "seed.gltf", "small.bin").read_bytes())
            seeds.append(small.save_gltf(folder / "seed.gltf", data_uri=True).read_bytes())
            (folder / "seed.gltf").unlink()
    return seeds


# --------------------------------------------------------------------------- hostile inputs
#
# Small files whose content, not their size, used to cost minutes or gigabytes: the budget
# class.  Each generator takes a size ``n`` (faces, nodes, properties...) and returns the
# bytes of one input; the fuzzer draws them now and then (``--hostile``), and
# tests/test_budgets.py runs them at fixed sizes.


def _obj(v, vt, faces, head=b""):
    lines = [head] if head else []
    lines += [b"v %r %r %r\n" % tuple(map(float, p)) for p in v]
    lines += [b"vt %r %r\n" % tuple(map(float, t)) for t in vt]
    lines += [b"f " + b" ".join(b"%d/%d" % (a + 1, b + 1) for a, b in f) + b"\n" for f in faces]
    return b"".join(lines)


def obj_coincident(n):
    """``n`` copies of one triangle: every edge is shared by ``n`` faces."""
    return b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n" + b"f 1/1 2/2 3/3\n" * n


def obj_fan(n):
    """One apex vertex (and UV) shared by ``n`` faces around it."""
    k = np.arange(n + 1)
    ring = np.c_[np.cos(k / n * 6.283), np.sin(k / n * 6.283)]
    v = np.r_[[[0.0, 0, 1]], np.c_[ring, np.zeros(n + 1)]]
    vt = np.r_[[[0.5, 0.5]], 0.5 + 0.4 * ring]
    faces = [((0, 0), (i + 1, i + 1), (i + 2, i + 2)) for i in range(n)]
    return _obj(v, vt, faces)


def obj_nonmanifold(n):
    """``n`` faces on one edge (same corners and UVs), each with its own third vertex."""
    v = np.r_[[[0.0, 0, 0], [1, 0, 0]], np.c_[np.full(n, 0.5), np.ones(n), np.arange(n)]]
    vt = np.r_[[[0.0, 0], [1, 0]], np.c_[np.linspace(0, 1, n), np.ones(n)]]
    return _obj(v, vt, [((0, 0), (1, 1), (i + 2, i + 2)) for i in range(n)])


def obj_duplicates(n):
    """``n`` faces whose vertices are all one position, each stored anew, with distinct UVs."""
    v = np.zeros((3 * n, 3))
    vt = np.random.default_rng(0).random((3 * n, 2))
    return _obj(v, vt, [((3 * i + k, 3 * i + k) for k in range(3)) for i in range(n)])


def obj_materials(n):
    """``n`` triangles, each with a material of its own (``n`` textures)."""
    head = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
    return head + b"".join(b"usemtl m%d\nf 1/1 2/2 3/3\n" % i for i in range(n))


def obj_polygon(n):
    """One face of ``n`` corners (a fan of ``n - 2`` triangles) on a circle."""
    k = np.arange(n) / n * 6.283
    ring = np.c_[np.cos(k), np.sin(k)]
    return _obj(np.c_[ring, np.zeros(n)], 0.5 + 0.4 * ring, [[(i, i) for i in range(n)]])


def mtl_materials(n):
    """A material library of ``n`` materials, each with an image of its own (missing)."""
    return b"".join(b"newmtl m%d\nmap_Kd t%d.png\n" % (i, i) for i in range(n))


def ply_properties(n, fmt="ascii"):
    """A vertex element with ``n`` extra properties (a header of ``n`` lines)."""
    head = ["ply", f"format {fmt} 1.0", "element vertex 3", "property float x",
            "property float y", "property float z", "property float s", "property float t"]
    head += [f"property uchar p{i}" for i in range(n)]
    head += ["element face 1", "property list uchar int vertex_indices", "end_header", ""]
    rows = [[0, 0, 0, 0, 0], [1, 0, 0, 1, 0], [0, 1, 0, 0, 1]]
    if fmt == "ascii":
        body = "".join(" ".join(map(str, r)) + " 0" * n + "\n" for r in rows) + "3 0 1 2\n"
        return "\n".join(head).encode() + body.encode()
    body = b"".join(struct.pack("<5f", *r) + bytes(n) for r in rows)
    return "\n".join(head).encode() + body + struct.pack("<B3i", 3, 0, 1, 2)


def ply_elements(n):
    """``n`` empty elements between the vertices and the faces (a header of ``2 n`` lines)."""
    head = ["ply", "format ascii 1.0", "element vertex 3", "property float x",
            "property float y", "property float z", "property float s", "property float t"]
    head += [f"element e{i} 0\nproperty float a" for i in range(n)]
    head += ["element face 1", "property list uchar int vertex_indices", "end_header", ""]
    return ("\n".join(head) + "0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n").encode()


def ply_coincident(n):
    """``n`` copies of one triangle, binary."""
    head = ("ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
            "property float y\nproperty float z\nproperty float s\nproperty float t\n"
            f"element face {n}\nproperty list uchar int vertex_indices\nend_header\n")
    verts = struct.pack("<15f", 0, 0, 0, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1)
    return head.encode() + verts + struct.pack("<B3i", 3, 0, 1, 2) * n


def _gltf_doc(n_faces, nodes, scenes):
    """A glTF document of one mesh of ``n_faces`` triangles (a grid), its buffer in a data URI,
    and the given nodes and scenes."""
    import base64

    k = max(1, int(np.ceil(np.sqrt(n_faces / 2))))
    xs, ys = np.meshgrid(np.arange(k + 1), np.arange(k + 1))
    pos = np.c_[xs.ravel(), ys.ravel(), np.zeros(xs.size)].astype(np.float32) / k
    uv = np.ascontiguousarray(pos[:, :2])
    i = (np.arange(k)[None, :] + (k + 1) * np.arange(k)[:, None]).ravel()
    tri = np.r_[np.c_[i, i + 1, i + k + 2], np.c_[i, i + k + 2, i + k + 1]][:n_faces]
    tri = tri.astype(np.uint32)
    data = pos.tobytes() + uv.tobytes() + tri.tobytes()
    views = [(0, pos.nbytes), (pos.nbytes, uv.nbytes), (pos.nbytes + uv.nbytes, tri.nbytes)]
    return {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": scenes, "nodes": nodes,
        "buffers": [{"byteLength": len(data), "uri": "data:application/octet-stream;base64,"
                     + base64.b64encode(data).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": a, "byteLength": b} for a, b in views],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(pos), "type": "VEC3"},
            {"bufferView": 1, "componentType": 5126, "count": len(uv), "type": "VEC2"},
            {"bufferView": 2, "componentType": 5125, "count": tri.size, "type": "SCALAR"},
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1},
                                    "indices": 2}]}],
    }  # fmt: skip


def gltf_chain(n):
    """A chain of ``n`` nodes, each a child of the one before, each showing the mesh."""
    nodes = [{"mesh": 0, "children": [i + 1]} for i in range(n - 1)] + [{"mesh": 0}]
    return _gltf_doc(1, nodes, [{"nodes": [0]}])


def gltf_wide(n, spread=True):
    """One root with ``n`` children, each showing the mesh (moved apart, or coincident)."""
    nodes = [{"children": list(range(1, n + 1))}]
    nodes += [{"mesh": 0, "translation": [i, 0, 0]} if spread else {"mesh": 0} for i in range(n)]
    return _gltf_doc(1, nodes, [{"nodes": [0]}])


def gltf_cycle(n):
    """A chain of ``n`` nodes whose last node points back to the first."""
    nodes = [{"mesh": 0, "children": [(i + 1) % n]} for i in range(n)]
    return _gltf_doc(1, nodes, [{"nodes": [0]}])


def gltf_shared(n):
    """``n`` levels, each node listing the next one twice (a DAG: 2^n paths)."""
    nodes = [{"mesh": 0, "children": [i + 1, i + 1]} for i in range(n - 1)] + [{"mesh": 0}]
    return _gltf_doc(1, nodes, [{"nodes": [0]}])


def gltf_instances(n_nodes, n_faces):
    """``n_nodes`` nodes showing one mesh of ``n_faces`` triangles: a few bytes per node,
    ``n_nodes x n_faces`` triangles once instantiated."""
    nodes = [{"mesh": 0, "translation": [i, 0, 0]} for i in range(n_nodes)]
    return _gltf_doc(n_faces, nodes, [{"nodes": list(range(n_nodes))}])


def gltf_bytes(doc, fmt):
    """A document as ``.gltf`` text or as a ``.glb``."""
    text = json.dumps(doc, separators=(",", ":")).encode()
    return text if fmt == "gltf" else _pack_glb(text, b"")


#: the hostile generators of each format, by name (size ``n`` in faces, nodes, lines...)
HOSTILE = {
    "obj": {"coincident": obj_coincident, "fan": obj_fan, "nonmanifold": obj_nonmanifold,
            "duplicates": obj_duplicates, "materials": obj_materials, "polygon": obj_polygon},
    "mtl": {"materials": mtl_materials},
    "ply": {"properties": ply_properties, "binary-properties":
            lambda n: ply_properties(n, "binary_little_endian"), "elements": ply_elements,
            "coincident": ply_coincident},
    "glb": {"chain": gltf_chain, "wide": gltf_wide, "cycle": gltf_cycle,
            "shared": gltf_shared, "instances": lambda n: gltf_instances(n, 64)},
}  # fmt: skip
HOSTILE["gltf"] = HOSTILE["glb"]


def hostile(fmt: str, rng: random.Random, largest: int) -> bytes:
    """One hostile input of ``fmt`` from a random generator, its size log-uniform up to
    ``largest``."""
    name = rng.choice(sorted(HOSTILE[fmt]))
    n = max(2, round(math.exp(rng.uniform(0, math.log(largest)))))
    data = HOSTILE[fmt][name](n)
    return gltf_bytes(data, fmt) if isinstance(data, dict) else data


# --------------------------------------------------------------------------- mutations


def _glb_parts(data: bytes):
    """``(json document, bin chunk)`` of a well-formed GLB, or None."""
    if len(data) < 20 or data[:4] != b"glTF":
        return None
    n = struct.unpack_from("<I", data, 12)[0]
    try:
        doc = json.loads(data[20 : 20 + n])
    except (ValueError, UnicodeDecodeError):
        return None
    rest = data[20 + n :]
    binary = rest[8 : 8 + struct.unpack_from("<I", rest, 0)[0]] if len(rest) >= 8 else b""
    return doc if isinstance(doc, dict) else None, binary


def _pack_glb(text: bytes, binary: bytes) -> bytes:
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text
    if binary:
        body += struct.pack("<II", len(binary), 0x004E4942) + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def _json_slots(node, out):
    if isinstance(node, dict):
        items = node.items()
    else:
        items = enumerate(node) if isinstance(node, list) else ()
    for key, value in items:
        out.append((node, key))
        _json_slots(value, out)
    return out


def _mutate_json(doc, rng: random.Random):
    doc = json.loads(json.dumps(doc))
    for _ in range(rng.randint(1, 3)):
        slots = _json_slots(doc, [])
        if not slots:
            break
        container, key = rng.choice(slots)
        r = rng.random()
        if r < 0.6:
            container[key] = json.loads(json.dumps(rng.choice(JSON_VALUES)))
        elif r < 0.8 and isinstance(container[key], int | float) and not isinstance(
            container[key], bool
        ):
            container[key] = container[key] + rng.choice([-1, 1, 2, 3, 4, 7, 8, -4, 100])
        elif isinstance(container, dict):
            del container[key]
        else:
            container.append(json.loads(json.dumps(container[key])))
    return doc


#: references that leave the asset folder (``{base}``: the folder above it, where files named
#: ``outside.*`` exist and a read would succeed), and some that stay inside
ESCAPES = [
    "../outside.bin", "../outside.png", "../outside.mtl", "..%2Foutside.bin", "%2E%2E/outside.png",
    "%2e%2e%2foutside.mtl", "{base}/outside.bin", "{base}/outside.png", "file://{base}/outside.bin",
    "file:///etc/passwd", "http://127.0.0.1:9/outside.bin", "https://example.invalid/x.png",
    "..\\outside.png", "C:\\outside.png", "C:outside.bin", "escape.png", "escape-dir/outside.mtl",
    "escape-dir/asset/tex.png", "/etc/passwd", "../../../../../../../../etc/passwd",
    "sub/../../outside.png", "./../outside.bin", "tex.png",
]  # fmt: skip


def escape_reference(data: bytes, fmt: str, rng: random.Random, base: str) -> bytes:
    """``data`` with one of its file references (or a new one) pointed at an :data:`ESCAPES`
    name: a glTF buffer or image URI, an OBJ ``mtllib``, an MTL ``map_*``, a PLY
    ``TextureFile``."""
    name = rng.choice(ESCAPES).replace("{base}", base)
    if fmt in ("glb", "gltf"):
        if fmt == "glb":
            parts = _glb_parts(data)
            if not parts or parts[0] is None:
                return data
            doc, binary = parts
        else:
            try:
                doc, binary = json.loads(data), None
            except (ValueError, UnicodeDecodeError, RecursionError):
                return data
            if not isinstance(doc, dict):
                return data
        uri = urllib.parse.quote(name, safe="/:%") if rng.random() < 0.5 else name
        if rng.random() < 0.5 and isinstance(doc.get("buffers"), list) and doc["buffers"]:
            buf = rng.choice(doc["buffers"])
            if isinstance(buf, dict):
                buf["uri"] = uri
        else:  # an image, and a material sampling it on every primitive
            doc["images"] = [{"uri": uri}]
            doc["textures"] = [{"source": 0}]
            doc["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
            meshes = doc.get("meshes")
            for mesh in meshes if isinstance(meshes, list) else ():
                prims = mesh.get("primitives") if isinstance(mesh, dict) else None
                for prim in prims if isinstance(prims, list) else ():
                    if isinstance(prim, dict):
                        prim["material"] = 0
        text = json.dumps(doc).encode()
        return _pack_glb(text, binary) if fmt == "glb" else text
    line = name.encode("utf-8", "surrogateescape")
    if fmt == "obj":
        return b"mtllib " + line + b"\n" + data
    if fmt == "mtl":
        key = rng.choice([b"map_Kd ", b"map_Kd -s 1 1 1 ", b"map_Bump ", b"bump ", b"disp "])
        return data.replace(b"newmtl m\n", b"newmtl m\n" + key + line + b"\n", 1)
    head, sep, rest = data.partition(b"\n")  # after "ply": the first header line
    return head + sep + b"comment TextureFile " + line + b"\n" + rest


def mutate(data: bytes, fmt: str, rng: random.Random, seeds: list[bytes], base=None) -> bytes:
    """One format-aware mutation of ``data`` (several byte edits, tokens, splices...); with
    ``base`` (the folder above the asset folder), sometimes a path escape."""
    if base is not None and rng.random() < 0.15:
        return escape_reference(data, fmt, rng, base)
    if fmt in ("glb", "gltf") and rng.random() < 0.5:
        if fmt == "glb":
            parts = _glb_parts(data)
            if parts and parts[0] is not None:
                doc, binary = parts
                if rng.random() < 0.7:
                    text = json.dumps(_mutate_json(doc, rng), allow_nan=True).encode()
                else:
                    text = json.dumps(doc).encode()
                    binary = mutate(binary, "ply", rng, [binary]) if binary else binary
                return _pack_glb(text, binary)
        else:
            try:
                doc = json.loads(data)
            except (ValueError, UnicodeDecodeError, RecursionError):
                doc = None
            if isinstance(doc, dict):
                return json.dumps(_mutate_json(doc, rng), allow_nan=True).encode()
    buf = bytearray(data)
    tokens = TOKENS[fmt]
    for _ in range(rng.choice([1, 1, 2, 3, 4, 8])):
        n = len(buf)
        pos = rng.randrange(n + 1)
        r = rng.random()
        if r < 0.15 and n:
            buf[min(pos, n - 1)] = rng.randrange(256)
        elif r < 0.25 and n:
            buf[min(pos, n - 1)] ^= 1 << rng.randrange(8)
        elif r < 0.40 and n:
            del buf[pos : pos + rng.choice([1, 1, 2, 4, 8, 64])]
        elif r < 0.65:
            buf[pos:pos] = rng.choice(tokens)
        elif r < 0.75:
            tok = rng.choice(tokens)
            buf[pos : pos + len(tok)] = tok
        elif r < 0.82 and n:
            a = rng.randrange(n)
            buf[pos:pos] = buf[a : a + rng.choice([1, 4, 16, 64, 256])]
        elif r < 0.88 and n >= 4:
            at = rng.randrange(0, n - 3) & ~3
            value = rng.choice([0, 1, 2, 3, 0x7FFFFFFF, 0x80000000, 0xFFFFFFFF, 0xFFFF, 255])
            buf[at : at + 4] = struct.pack(rng.choice("<>") + "I", value)
        elif r < 0.93:
            other = rng.choice(seeds)
            a = rng.randrange(len(other) + 1)
            buf = buf[:pos] + other[a : a + rng.randrange(1, 512)] + buf[pos:]
        elif n:
            del buf[rng.randrange(n) :]  # truncate
    return bytes(buf)


# --------------------------------------------------------------------------- the oracle


@dataclass(frozen=True)
class Budget:
    """What one input may cost: linear in its bytes and in the triangles it instantiates
    (which ``SAMPEFF_MAX_FACES`` bounds; the fuzzer sets it to :data:`FUZZ_MAX_FACES`).

    ``seconds = base + per_mb * MB + per_mface * million triangles + per_ktexture *
    thousand texture domains`` of CPU time (not wall time: a loaded machine does not make
    an input slow; ``SAMPEFF_MAX_TEXTURES`` bounds the domains), and ``per_mb_memory``
    MB of peak memory per MB of input and per million triangles, beyond a constant
    allowance of ``Harness.memory_step``.  The defaults are 20-50 times what sampeff
    needs; a super-linear stage passes them at a few hundred kilobytes.
    """

    base: float = 3.0
    per_mb: float = 10.0
    per_mface: float = 2.0
    per_ktexture: float = 2.0
    per_mb_memory: float = 400.0

    def seconds(self, n_bytes: int, n_faces: int, n_textures: int = 0) -> float:
        return (self.base + self.per_mb * n_bytes / 1e6 + self.per_mface * n_faces / 1e6
                + self.per_ktexture * n_textures / 1e3)  # fmt: skip

    def megabytes(self, n_bytes: int, n_faces: int) -> float:
        return self.per_mb_memory * (n_bytes + n_faces) / 1e6


BUDGET = Budget()
#: triangles an input may instantiate in a fuzz run (a few bytes of glTF can ask for 10^9)
FUZZ_MAX_FACES = 1_000_000


class Harness:
    """Runs one input through load + score + JSON and sorts the outcome."""

    def __init__(self, fmt: str, folder: Path, crashes: Path, slow: float, budget=BUDGET):
        from sampeff import api
        from sampeff.errors import SampeffError, SampeffWarning
        from sampeff.io import _obj, load_mesh
        from sampeff.report import json_safe

        self.fmt, self.folder, self.crashes = fmt, folder, crashes
        self.slow, self.budget = slow, budget
        from sampeff.io import references

        self.api, self.load_mesh, self.json_safe, self._obj = api, load_mesh, json_safe, _obj
        self.references = references
        self.root = os.path.realpath(folder)
        self.base = os.path.dirname(self.root)  # where the outside.* files are
        _watch_opens()
        self.allowed = (SampeffError, OSError)
        self.warning_ok = SampeffWarning
        self.path = folder / ("mat.mtl" if fmt == "mtl" else "input" + SUFFIX[fmt])
        self.mesh_path = folder / "mesh.obj" if fmt == "mtl" else self.path
        self.execs = self.loaded = self.refused = self.hostile = 0
        self.score_options = {"coverage_resolution": 32} if fmt == "mtl" else {}
        self.peak = 1 << 30  # MB; set after the seeds
        self.memory_step = 1024  # one UV rasterizer chunk takes ~400 MB (bounded)
        self.findings: dict[str, int] = {}
        self.kinds: dict[str, str] = {}

    def __call__(self, data: bytes):
        self.execs += 1
        default = self._obj._NUMBA_MIN_BYTES
        if self.fmt == "obj":  # both engines
            self._obj._NUMBA_MIN_BYTES = 0 if self.execs % 2 else 1 << 62
        try:
            self._run(data)
        finally:
            self._obj._NUMBA_MIN_BYTES = default

    def _run(self, data: bytes):
        self.path.write_bytes(data)
        # CPU time for the budget: other processes on the machine do not count
        t0, wall0 = time.process_time(), time.perf_counter()
        n_faces = n_textures = 0
        try:
            with warnings.catch_warnings(), _opens() as opened:
                warnings.simplefilter("error")
                warnings.simplefilter("default", self.warning_ok)
                try:
                    scanned = self.references(self.mesh_path)
                    mesh = self.load_mesh(self.mesh_path)
                    n_faces = mesh.n_faces
                    # an MTL only sets texture sizes: a coarse overlap grid keeps its runs fast
                    report = self.api.score_mesh(mesh, **self.score_options)
                    n_textures = len(report.textures)
                    json.dumps(self.json_safe(report.to_dict()), allow_nan=False)
                finally:
                    self._check_opens(data, opened)
            missed = {(r.kind, r.name) for r in mesh.references} - {
                (r.kind, r.name) for r in scanned}  # fmt: skip
            if missed:
                self._record(data, "references() missed", f"not listed: {sorted(missed)}")
            self.loaded += 1
        except self.allowed as err:
            self.refused += 1
            if not str(err).strip():
                self._record(data, "empty message", f"{type(err).__name__} with no message")
        except Exception as err:  # noqa: BLE001 - the findings
            self._record(data, _signature(err), traceback.format_exc())
        took, wall = time.process_time() - t0, time.perf_counter() - wall0
        size = len(data) + (self.mesh_path.stat().st_size if self.fmt == "mtl" else 0)
        limit = self.budget.seconds(size, n_faces, n_textures)
        if self.slow and (took > limit or wall > self.slow):
            why = (f"took {took:.1f} s of CPU ({wall:.1f} s), over its budget of {limit:.1f} s "
                   f"({size} bytes, {n_faces} triangles, {n_textures} textures)")  # fmt: skip
            self._record(data, f"slow:{len(data) // 1024}k", why)
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss >> 10
        grew = peak - self.peak
        if grew > self.memory_step + self.budget.megabytes(size, n_faces):
            text = f"peak RSS {self.peak} -> {peak} MB on a {len(data)}-byte input"
            self._record(data, f"memory:{hashlib.sha1(data).hexdigest()[:6]}", text)
        self.peak = max(self.peak, peak)

    def _check_opens(self, data, opened):
        """A file opened outside the asset folder (where the escapes point) is a finding."""
        for path in opened:
            real = os.path.realpath(path)
            if real == "/etc/passwd" or (real.startswith(self.base + os.sep)
                                         and not real.startswith(self.root + os.sep)):  # fmt: skip
                self._record(data, f"opened outside the root: {os.path.basename(real)}",
                             f"opened {path} (resolves to {real}), outside {self.root}")

    def _record(self, data, sig, text):
        self.findings[sig] = self.findings.get(sig, 0) + 1
        if self.findings[sig] > 1:
            return
        self.kinds[sig] = text.strip().splitlines()[-1]
        name = f"{self.fmt}-{hashlib.sha1(sig.encode()).hexdigest()[:10]}"
        self.crashes.mkdir(parents=True, exist_ok=True)
        suffix = ".mtl" if self.fmt == "mtl" else SUFFIX[self.fmt]
        (self.crashes / (name + suffix)).write_bytes(data)
        (self.crashes / (name + ".txt")).write_text(f"{sig}\n\n{text}\n")
        print(f"finding {name}: {self.kinds[sig]}", file=sys.stderr, flush=True)

    def state(self) -> dict:
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss >> 10
        return {"execs": self.execs, "loaded": self.loaded, "refused": self.refused,
                "hostile": self.hostile, "findings": self.findings, "kinds": self.kinds,
                "rss_mb": rss}  # fmt: skip


def _signature(err: BaseException) -> str:
    """Exception type and the innermost sampeff frame: one finding per place in the code."""
    frames = traceback.extract_tb(err.__traceback__)
    ours = [f for f in frames if "sampeff" in f.filename] or frames
    where = f"{os.path.basename(ours[-1].filename)}:{ours[-1].lineno}" if ours else "?"
    return f"{type(err).__name__}@{where}"


_OPENED: list | None = None


def _watch_opens():
    """An audit hook that records the files this process opens while :func:`_opens` runs
    (once per process; idle otherwise)."""
    global _OPENED
    if _OPENED is None:
        _OPENED = [None]

        def hook(event, args):
            if event == "open" and _OPENED[-1] is not None and isinstance(args[0], str | bytes):
                _OPENED[-1].append(os.fsdecode(args[0]))

        sys.addaudithook(hook)


class _opens:  # a context manager, named for its use: with _opens() as opened
    def __enter__(self):
        _OPENED.append([])
        return _OPENED[-1]

    def __exit__(self, *exc):
        _OPENED.pop()
        return False


def outside_files(base: Path):
    """Files outside the asset folder ``base/asset`` for the escapes to point at, and links
    inside it that leave it (``escape.png``, ``escape-dir/``)."""
    from PIL import Image

    folder = base / "asset"
    folder.mkdir(exist_ok=True)
    (base / "outside.bin").write_bytes(bytes(range(256)) * 64)
    Image.new("RGB", (40, 20)).save(base / "outside.png")
    (base / "outside.mtl").write_text("newmtl m\nmap_Kd outside.png\n")
    (folder / "escape.png").symlink_to(base / "outside.png")
    (folder / "escape-dir").symlink_to(base, target_is_directory=True)
    return folder


# --------------------------------------------------------------------------- engines


def _summary(fmt, state, seconds, runs=1):
    n = sum(state["findings"].values())
    return (
        f"fuzz {fmt}: {state['execs']} executions in {seconds:.0f} s"
        + (f" ({runs} atheris runs)" if runs > 1 else "")
        + f" ({state.get('hostile', 0)} hostile)"
        + f"; {state['loaded']} scored, {state['refused']} refused with a clear error; "
        f"{n} findings, {len(state['findings'])} distinct; peak RSS {state['rss_mb']} MB"
    )


def run_hostile(harness: Harness, rng, largest: int):
    """One hostile input (:data:`HOSTILE`), mutated once in three."""
    data = hostile(harness.fmt, rng, largest)
    if rng.random() < 1 / 3:
        data = mutate(data, harness.fmt, rng, [data])
    harness.hostile += 1
    harness(data)


def run_mutate(harness: Harness, seeds, seconds, rng, stats: Path, execs=None, hostile_rate=0.0,
               largest=100_000):  # fmt: skip
    pool = list(seeds)
    t0 = last = time.monotonic()
    end = t0 + seconds
    stop = math.inf if execs is None else harness.execs + execs
    while time.monotonic() < end and harness.execs < stop:
        if time.monotonic() - last > 5:
            last = time.monotonic()
            stats.write_text(json.dumps(harness.state()))
        if rng.random() < hostile_rate:
            run_hostile(harness, rng, largest)
            continue
        data = rng.choice(pool)
        for _ in range(rng.choice([1, 1, 1, 2, 3])):
            data = mutate(data, harness.fmt, rng, seeds, harness.base)
        harness(data)
        if len(pool) < 400 and rng.random() < 0.05:
            pool.append(data)  # stack mutations on some inputs (no coverage: blind)
    stats.write_text(json.dumps(harness.state()))


def run_atheris(harness: Harness, seeds, seconds, rng, stats: Path, corpus: Path,
                hostile_rate=0.0, largest=100_000):  # fmt: skip
    """One libFuzzer run; never returns (libFuzzer exits), stats go to ``stats``."""
    import atexit

    import atheris

    if not any(corpus.iterdir()):
        for k, s in enumerate(seeds):
            (corpus / f"seed{k}").write_bytes(s)
    start = time.monotonic()
    last = [start]

    def one_input(data: bytes):
        harness(data)
        if rng.random() < hostile_rate:  # beside libFuzzer's inputs: too big for its max_len
            run_hostile(harness, rng, largest)
        now = time.monotonic()
        if now - start >= seconds:  # the end of the run, counted exactly: libFuzzer's own
            stats.write_text(json.dumps(harness.state()))  # exit skips atexit handlers
            os._exit(0)
        if now - last[0] > 5:
            last[0] = now
            stats.write_text(json.dumps(harness.state()))

    def custom_mutator(data, max_size, seed):
        r = random.Random(seed)
        if r.random() < 0.4:
            return atheris.Mutate(data, max_size)
        return mutate(data, harness.fmt, r, seeds, harness.base)[:max_size]

    max_len = max(4096, 2 * max(len(s) for s in seeds))
    argv = [
        sys.argv[0], str(corpus), f"-max_total_time={int(seconds) + 30}", f"-max_len={max_len}",
        "-rss_limit_mb=6144", "-timeout=120", f"-artifact_prefix={harness.crashes}/",
        "-report_slow_units=600",  # wall time, and hostile inputs share a unit: the harness
        # checks each input against its CPU-time budget instead
        f"-seed={rng.randrange(1, 1 << 31)}", "-print_final_stats=1",
    ]  # fmt: skip
    atexit.register(lambda: stats.write_text(json.dumps(harness.state())))
    atheris.Setup(argv, one_input, custom_mutator=custom_mutator)
    atheris.Fuzz()


def _merge(total, part):
    for key in ("execs", "loaded", "refused", "hostile"):
        total[key] += part.get(key, 0)
    total["rss_mb"] = max(total["rss_mb"], part["rss_mb"])
    for sig, n in part["findings"].items():
        total["findings"][sig] = total["findings"].get(sig, 0) + n
    total["kinds"].update(part["kinds"])


def run_segments(args, seconds, crashes):
    """atheris in runs of ``--segment`` seconds sharing one corpus: the instrumented
    process grows by megabytes a second, so each run is a fresh process."""
    corpus = Path(tempfile.mkdtemp(prefix=f"sampeff-corpus-{args.format}-"))
    total = {"execs": 0, "loaded": 0, "refused": 0, "hostile": 0, "findings": {}, "kinds": {},
             "rss_mb": 0}  # fmt: skip
    t0 = time.monotonic()
    runs = 0
    try:
        while (left := seconds - (time.monotonic() - t0)) > 1:
            runs += 1
            stats = corpus.parent / f"{corpus.name}.run{runs}.json"
            cmd = [sys.executable, __file__, "--format", args.format, "--engine", "atheris",
                   "--seconds", str(min(args.segment, left)), "--crashes", str(crashes),
                   "--slow", str(args.slow), "--budget-base", str(args.budget_base),
                   "--budget-per-mb",
                   str(args.budget_per_mb), "--budget-per-mface", str(args.budget_per_mface),
                   "--budget-per-ktexture", str(args.budget_per_ktexture),
                   "--hostile", str(args.hostile), "--hostile-max", str(args.hostile_max),
                   "--memory-gb", str(args.memory_gb),
                   "--corpus", str(corpus), "--stats", str(stats),
                   "--seed", str(random.Random(args.seed).randrange(1 << 30) + runs)]  # fmt: skip
            log = open(crashes / f"atheris-{args.format}.log", "ab")
            with log:
                code = subprocess.run(cmd, stdout=log, stderr=log).returncode
            if stats.exists():
                _merge(total, json.loads(stats.read_text()))
                stats.unlink()
            if code not in (0, 1):  # a libFuzzer artifact (oom-, crash-, timeout-)
                sig = f"libFuzzer exit {code} (artifact in {crashes})"
                total["findings"][sig] = total["findings"].get(sig, 0) + 1
                total["kinds"][sig] = sig
    finally:
        shutil.rmtree(corpus, ignore_errors=True)
    return total, time.monotonic() - t0, runs


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--format", choices=FORMATS, required=True)
    p.add_argument("--minutes", type=float, default=0.0)
    p.add_argument("--seconds", type=float, default=0.0)
    p.add_argument("--engine", choices=["auto", "atheris", "mutate"], default="auto")
    p.add_argument("--crashes", type=Path, default=Path("fuzz-crashes"))
    p.add_argument("--slow", type=float, default=30.0,
                   help="wall seconds that make an input a finding (0: inputs are not timed)")
    p.add_argument("--budget-base", type=float, default=BUDGET.base,
                   help="CPU seconds any input may take (the budget's constant)")
    p.add_argument("--budget-per-mb", type=float, default=BUDGET.per_mb,
                   help="CPU seconds more per MB of input")
    p.add_argument("--budget-per-mface", type=float, default=BUDGET.per_mface,
                   help="CPU seconds more per million triangles the input instantiates")
    p.add_argument("--budget-per-ktexture", type=float, default=BUDGET.per_ktexture,
                   help="CPU seconds more per thousand texture domains scored")
    p.add_argument("--hostile", type=float, default=0.02,
                   help="share of inputs drawn from the hostile generators (HOSTILE)")
    p.add_argument("--hostile-max", type=int, default=100_000,
                   help="largest size (faces, nodes, header lines) of a hostile input")
    p.add_argument("--execs", type=int, default=None,
                   help="stop after this many inputs (mutate engine; no time limit)")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--segment", type=float, default=30.0, help="seconds per atheris process")
    p.add_argument("--memory-gb", type=float, default=4.0, help="address-space limit (0: none)")
    p.add_argument("--corpus", type=Path, help=argparse.SUPPRESS)  # one atheris run
    p.add_argument("--stats", type=Path, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    seconds = args.minutes * 60 + args.seconds or (math.inf if args.execs else 60.0)
    engine = "mutate" if args.execs else args.engine
    if engine == "auto":
        try:
            import atheris  # noqa: F401

            engine = "atheris"
        except ImportError:
            engine = "mutate"
    rng = random.Random(args.seed)
    # a few bytes of glTF can instantiate 10^9 triangles: the budget counts them, bounded
    # (restored at the end: tests call main() in their own process)
    own_limit = "SAMPEFF_MAX_FACES" not in os.environ
    os.environ.setdefault("SAMPEFF_MAX_FACES", str(FUZZ_MAX_FACES))
    try:
        return _run(args, seconds, engine, rng)
    finally:
        if own_limit:
            os.environ.pop("SAMPEFF_MAX_FACES", None)


def _run(args, seconds, engine, rng):
    budget = Budget(args.budget_base, args.budget_per_mb, args.budget_per_mface,
                    args.budget_per_ktexture)  # fmt: skip
    crashes = args.crashes.resolve()
    crashes.mkdir(parents=True, exist_ok=True)
    if engine == "atheris" and args.corpus is None:
        total, took, runs = run_segments(args, seconds, crashes)
        print(_summary(args.format, total, took, runs), flush=True)
        for sig, kind in total["kinds"].items():
            print(f"  {total['findings'][sig]} x {sig}: {kind}", flush=True)
        return 1 if total["findings"] else 0
    if args.memory_gb > 0:  # a runaway allocation is a MemoryError finding
        limit = int(args.memory_gb * (1 << 30))
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    base = Path(tempfile.mkdtemp(prefix=f"sampeff-fuzz-{args.format}-"))
    folder = outside_files(base)  # the asset folder, with files outside it to escape to
    stats = args.stats or crashes / f"fuzz-{args.format}.json"
    try:
        if engine == "atheris":  # instrument sampeff before anything imports it
            import atheris

            with atheris.instrument_imports(include=["sampeff"]):
                harness = Harness(args.format, folder, crashes, args.slow, budget)
        else:
            harness = Harness(args.format, folder, crashes, args.slow, budget)
        seeds = _seed_folder(args.format, folder)
        for s in seeds:  # the seeds themselves must score
            harness(s)
        harness.peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss >> 10
        amount = f"{args.execs} executions" if args.execs else f"{seconds:.0f} s"
        print(f"fuzz {args.format}: engine {engine}, {len(seeds)} seeds, {amount}",
              file=sys.stderr, flush=True)  # fmt: skip
        t0 = time.monotonic()
        if engine == "atheris":
            run_atheris(harness, seeds, seconds, rng, stats, args.corpus, args.hostile,
                        args.hostile_max)  # fmt: skip
        run_mutate(harness, seeds, seconds, rng, stats, args.execs, args.hostile,
                   args.hostile_max)  # fmt: skip
        state = harness.state()
        print(_summary(args.format, state, time.monotonic() - t0), flush=True)
        for sig, kind in state["kinds"].items():
            print(f"  {state['findings'][sig]} x {sig}: {kind}", flush=True)
    finally:
        shutil.rmtree(base, ignore_errors=True)
    return 1 if harness.findings else 0


if __name__ == "__main__":
    sys.exit(main())
