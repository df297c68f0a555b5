"""Bounded-time fuzzing of the mesh loaders, and of scoring whatever they load.

    python tests/fuzz.py --format obj --minutes 10          # atheris if installed
    python tests/fuzz.py --format glb --minutes 10 --engine mutate
    python tests/fuzz.py --format ply --seconds 30 --crashes /tmp/ply-crashes

Formats: ``obj`` (both OBJ engines, numpy and compiled, alternately), ``mtl``
(a fixed OBJ, mutated material library), ``ply`` (ascii, binary little and big
endian seeds), ``glb`` (raw bytes, the JSON chunk, or one JSON value replaced,
container kept valid) and ``gltf`` (JSON text beside an external ``.bin``).

Every input is written to a file and goes through what ``sampeff score --json``
does: ``load_mesh``, ``score_mesh``, ``Report.to_dict`` and strict JSON.  The
allowed outcomes are a report, a :class:`~sampeff.errors.SampeffError` or an
``OSError``; anything else (including a numpy warning, which the tests'
configuration turns into an error, and a MemoryError) is a finding: the input
and its traceback are saved under ``--crashes`` (default ``fuzz-crashes/``),
one file per distinct place in the code, and the run goes on.  Inputs slower
than ``--slow`` seconds are saved as findings too.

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
import warnings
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
        b'"KHR_draco_mesh_compression"', (b'"sparse":{"count":1,"indices":{"bufferView":0,'
        b'"componentType":5125},"values":{"bufferView":0}}'), b'"normalized":true', b'"uri":"',
        b'"data:application/octet-stream;base64,AAAA"', (b'"matrix":[0,0,0,0,0,0,0,0,0,0,0,0,0,0,'
        b'0,0]'), b'"rotation":[0,0,0,0]', b'"scale":[1e308,1e308,1e308]', b'"children":[0]',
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
    import test_io as t  # the tests' independent writers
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


def mutate(data: bytes, fmt: str, rng: random.Random, seeds: list[bytes]) -> bytes:
    """One format-aware mutation of ``data`` (several byte edits, tokens, splices...)."""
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


class Harness:
    """Runs one input through load + score + JSON and sorts the outcome."""

    def __init__(self, fmt: str, folder: Path, crashes: Path, slow: float):
        from sampeff import api
        from sampeff.errors import SampeffError, SampeffWarning
        from sampeff.io import _obj, load_mesh
        from sampeff.report import json_safe

        self.fmt, self.folder, self.crashes, self.slow = fmt, folder, crashes, slow
        self.api, self.load_mesh, self.json_safe, self._obj = api, load_mesh, json_safe, _obj
        self.allowed = (SampeffError, OSError)
        self.warning_ok = SampeffWarning
        self.path = folder / ("mat.mtl" if fmt == "mtl" else "input" + SUFFIX[fmt])
        self.mesh_path = folder / "mesh.obj" if fmt == "mtl" else self.path
        self.execs = self.loaded = self.refused = 0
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
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                warnings.simplefilter("default", self.warning_ok)
                mesh = self.load_mesh(self.mesh_path)
                # an MTL only sets texture sizes: a coarse overlap grid keeps its runs fast
                report = self.api.score_mesh(mesh, **self.score_options)
                json.dumps(self.json_safe(report.to_dict()), allow_nan=False)
            self.loaded += 1
        except self.allowed as err:
            self.refused += 1
            if not str(err).strip():
                self._record(data, "empty message", f"{type(err).__name__} with no message")
        except Exception as err:  # noqa: BLE001 - the findings
            self._record(data, _signature(err), traceback.format_exc())
        took = time.perf_counter() - t0
        if took > self.slow:
            self._record(data, f"slow:{len(data) // 1024}k", f"took {took:.1f} s")
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss >> 10
        if peak > self.peak + self.memory_step:  # one input took far more memory than any before
            grew = f"peak RSS {self.peak} -> {peak} MB on a {len(data)}-byte input"
            self._record(data, f"memory:{hashlib.sha1(data).hexdigest()[:6]}", grew)
        self.peak = max(self.peak, peak)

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
                "findings": self.findings, "kinds": self.kinds, "rss_mb": rss}  # fmt: skip


def _signature(err: BaseException) -> str:
    """Exception type and the innermost sampeff frame: one finding per place in the code."""
    frames = traceback.extract_tb(err.__traceback__)
    ours = [f for f in frames if "sampeff" in f.filename] or frames
    where = f"{os.path.basename(ours[-1].filename)}:{ours[-1].lineno}" if ours else "?"
    return f"{type(err).__name__}@{where}"


# --------------------------------------------------------------------------- engines


def _summary(fmt, state, seconds, runs=1):
    n = sum(state["findings"].values())
    return (
        f"fuzz {fmt}: {state['execs']} executions in {seconds:.0f} s"
        + (f" ({runs} atheris runs)" if runs > 1 else "")
        + f"; {state['loaded']} scored, {state['refused']} refused with a clear error; "
        f"{n} findings, {len(state['findings'])} distinct; peak RSS {state['rss_mb']} MB"
    )


def run_mutate(harness: Harness, seeds, seconds, rng, stats: Path):
    pool = list(seeds)
    t0 = last = time.monotonic()
    end = t0 + seconds
    while time.monotonic() < end:
        if time.monotonic() - last > 5:
            last = time.monotonic()
            stats.write_text(json.dumps(harness.state()))
        data = rng.choice(pool)
        for _ in range(rng.choice([1, 1, 1, 2, 3])):
            data = mutate(data, harness.fmt, rng, seeds)
        harness(data)
        if len(pool) < 400 and rng.random() < 0.05:
            pool.append(data)  # stack mutations on some inputs (no coverage: blind)
    stats.write_text(json.dumps(harness.state()))


def run_atheris(harness: Harness, seeds, seconds, rng, stats: Path, corpus: Path):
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
        return mutate(data, harness.fmt, r, seeds)[:max_size]

    max_len = max(4096, 2 * max(len(s) for s in seeds))
    argv = [
        sys.argv[0], str(corpus), f"-max_total_time={int(seconds) + 30}", f"-max_len={max_len}",
        "-rss_limit_mb=6144", "-timeout=120", f"-artifact_prefix={harness.crashes}/",
        f"-seed={rng.randrange(1, 1 << 31)}", "-print_final_stats=1",
    ]  # fmt: skip
    atexit.register(lambda: stats.write_text(json.dumps(harness.state())))
    atheris.Setup(argv, one_input, custom_mutator=custom_mutator)
    atheris.Fuzz()


def _merge(total, part):
    for key in ("execs", "loaded", "refused"):
        total[key] += part[key]
    total["rss_mb"] = max(total["rss_mb"], part["rss_mb"])
    for sig, n in part["findings"].items():
        total["findings"][sig] = total["findings"].get(sig, 0) + n
    total["kinds"].update(part["kinds"])


def run_segments(args, seconds, crashes):
    """atheris in runs of ``--segment`` seconds sharing one corpus: the instrumented
    process grows by megabytes a second, so each run is a fresh process."""
    corpus = Path(tempfile.mkdtemp(prefix=f"sampeff-corpus-{args.format}-"))
    total = {"execs": 0, "loaded": 0, "refused": 0, "findings": {}, "kinds": {}, "rss_mb": 0}
    t0 = time.monotonic()
    runs = 0
    try:
        while (left := seconds - (time.monotonic() - t0)) > 1:
            runs += 1
            stats = corpus.parent / f"{corpus.name}.run{runs}.json"
            cmd = [sys.executable, __file__, "--format", args.format, "--engine", "atheris",
                   "--seconds", str(min(args.segment, left)), "--crashes", str(crashes),
                   "--slow", str(args.slow), "--corpus", str(corpus), "--stats", str(stats),
                   "--seed", str(random.Random(args.seed).randrange(1 << 30) + runs)]  # fmt: skip
            with open(crashes / f"atheris-{args.format}.log", "ab") as log:
                code = subprocess.run(cmd, stdout=log, stderr=log, check=False).returncode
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
    p.add_argument("--slow", type=float, default=30.0, help="seconds that make an input a finding")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--segment", type=float, default=30.0, help="seconds per atheris process")
    p.add_argument("--memory-gb", type=float, default=6.0, help="address-space limit (0: none)")
    p.add_argument("--corpus", type=Path, help=argparse.SUPPRESS)  # one atheris run
    p.add_argument("--stats", type=Path, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    seconds = args.minutes * 60 + args.seconds or 60.0
    engine = args.engine
    if engine == "auto":
        try:
            import atheris

            engine = "atheris"
        except ImportError:
            engine = "mutate"
    rng = random.Random(args.seed)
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
    folder = Path(tempfile.mkdtemp(prefix=f"sampeff-fuzz-{args.format}-"))
    stats = args.stats or crashes / f"fuzz-{args.format}.json"
    try:
        if engine == "atheris":  # instrument sampeff before anything imports it
            import atheris

            with atheris.instrument_imports(include=["sampeff"]):
                harness = Harness(args.format, folder, crashes, args.slow)
        else:
            harness = Harness(args.format, folder, crashes, args.slow)
        seeds = _seed_folder(args.format, folder)
        for s in seeds:  # the seeds themselves must score
            harness(s)
        harness.peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss >> 10
        print(f"fuzz {args.format}: engine {engine}, {len(seeds)} seeds, {seconds:.0f} s",
              file=sys.stderr, flush=True)  # fmt: skip
        t0 = time.monotonic()
        if engine == "atheris":
            run_atheris(harness, seeds, seconds, rng, stats, args.corpus)
        run_mutate(harness, seeds, seconds, rng, stats)
        state = harness.state()
        print(_summary(args.format, state, time.monotonic() - t0), flush=True)
        for sig, kind in state["kinds"].items():
            print(f"  {state['findings'][sig]} x {sig}: {kind}", flush=True)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return 1 if harness.findings else 0


if __name__ == "__main__":
    sys.exit(main())
