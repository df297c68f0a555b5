"""Independent writers and decoders of OBJ, glTF and PLY files for the loader tests
(tests/io/), the fuzzer and the other tests that need a file of a given format."""

import base64
import json
import struct

import numpy as np
from PIL import Image
from scipy.spatial.transform import Rotation


def corners(mesh):
    """Per-corner positions (n, 3, 3) and UVs (n, 3, 2) of a loaded mesh."""
    return mesh.vertices[mesh.faces], mesh.uv[mesh.uv_faces]


def assert_same_corners(mesh, positions, uvs):
    got_p, got_uv = corners(mesh)
    assert got_p.shape == np.shape(positions)
    assert np.array_equal(got_p, positions)
    assert np.array_equal(got_uv, uvs)


def seamed_grid(n, rng):
    """An n×n grid cut into 4 UV charts: vt indexed differently from v (seams)."""
    xs = np.linspace(0.0, 1.0, n + 1)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    v = np.stack([gx.ravel(), gy.ravel(), rng.random(gx.size)], axis=1)
    vid = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    half = n // 2
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    chart = (i >= half) * 2 + (j >= half)
    vt_id = np.full((4, n + 1, n + 1), -1)
    vt, base = [], 0
    for c in range(4):
        r = np.arange(0, half + 1) if c < 2 else np.arange(half, n + 1)
        s = np.arange(0, half + 1) if c % 2 == 0 else np.arange(half, n + 1)
        ii, jj = np.meshgrid(r, s, indexing="ij")
        vt_id[c, ii, jj] = base + np.arange(ii.size).reshape(ii.shape)
        vt.append(
            np.stack(
                [ii.ravel() / n + 0.01 * c, jj.ravel() / n * 0.9 + rng.random(ii.size) * 1e-3], 1
            )
        )
        base += ii.size
    quad = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
    f = np.stack([vid[a, b] for a, b in quad], -1).reshape(-1, 4)
    ft = np.stack([vt_id[chart, a, b] for a, b in quad], -1).reshape(-1, 4)
    return v, np.concatenate(vt), f, ft


def fmt_float(x):
    return repr(float(x))


def streamed_obj(v, vt, faces, face_vt, rng, *, negative=0.5, mtl=None, materials=None, styles=2):
    """OBJ text that emits v/vt lines just before the faces that need them, with a
    random share of negative (relative) indices and random corner formats."""
    lines = [f"mtllib {mtl}"] if mtl else []
    n_v = n_vt = 0
    current = None
    for k, (f, ft) in enumerate(zip(faces, face_vt)):
        while n_v <= max(f):
            lines.append("v " + " ".join(map(fmt_float, v[n_v])))
            n_v += 1
        if ft is not None:
            while n_vt <= max(ft):
                lines.append("vt " + " ".join(map(fmt_float, vt[n_vt])))
                n_vt += 1
        if materials is not None and materials[k] != current:
            current = materials[k]
            lines.append(f"usemtl {current}")
        rel = rng.random() < negative
        vi = [a - n_v if rel else a + 1 for a in f]
        if ft is None:
            style = rng.integers(2)
            cs = [f"{a}" if style == 0 else f"{a}//{a}" for a in vi]
        else:
            ti = [b - n_vt if rel else b + 1 for b in ft]
            style = rng.integers(styles)
            cs = [f"{a}/{b}" if style == 0 else f"{a}/{b}/1" for a, b in zip(vi, ti)]
        lines.append("f " + " ".join(cs))
    lines.append("vn 0 0 1")
    return "\n".join(lines) + "\n"


def oracle_obj(path):
    """A slow, independent OBJ reader: per-triangle corner positions, UVs and material.

    Returns (positions (n,3,3), uvs (n,3,2), materials list, n_polygons, n_faces_without_uv).
    """
    text = path.read_bytes().decode("utf-8")
    text = text.lstrip("\ufeff").replace("\\\r\n", " ").replace("\\\n", " ")
    v, vt, pending, material = [], [], [], None
    for raw in text.splitlines():
        words = raw.split("#")[0].split()
        if not words:
            continue
        if words[0] == "v":
            v.append([float(x) for x in words[1:4]])
        elif words[0] == "vt":
            vt.append([float(x) for x in words[1:3]])
        elif words[0] == "usemtl":
            material = " ".join(words[1:]) or None
        elif words[0] == "f":
            face = []
            for c in words[1:]:
                parts = c.split("/")
                a = int(parts[0])
                b = int(parts[1]) if len(parts) > 1 and parts[1] else None
                a = a - 1 if a > 0 else len(v) + a
                if b is not None:
                    b = b - 1 if b > 0 else len(vt) + b
                face.append((a, b))
            pending.append((face, material))
    pos, uvs, mats, n_poly, n_without = [], [], [], 0, 0
    for face, material in pending:
        if face[0][1] is None:
            n_without += 1
            continue
        n_poly += len(face) > 3
        for k in range(1, len(face) - 1):
            tri = (face[0], face[k], face[k + 1])
            pos.append([v[a] for a, _ in tri])
            uvs.append([vt[b] for _, b in tri])
            mats.append(material)
    return np.array(pos), np.array(uvs), mats, n_poly, n_without


def write(path, text):
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return path


def face_material_names(mesh):
    return [mesh.textures[t].materials[0] if mesh.textures[t].materials else None
            for t in mesh.face_texture]  # fmt: skip


MESSY_OBJ = (
    "\ufeff# exported by hand\r\n"
    "mtllib none.mtl\r\n"
    "o thing\r\n"
    "g group one\r\n"
    "v 0 0 0 1\r\n"  # w ignored
    "v\t1.5\t0\t0\r\n"  # tabs
    "  v 1 1 0 0.5 0.5 0.5\r\n"  # indented, vertex colours
    "v 0 1 \\\r\n 0\r\n"  # continuation
    "v 2e0 1E+0 -0.0   # trailing comment\r\n"
    "vt 0 0 0\r\n"
    "vt 1 0\r\n"
    "vt 1 1\r\n"
    "vt 0 1\r\n"
    "vn 0 0 1\r\n"
    "vp 0.5\r\n"
    "s 1\r\n"
    "usemtl first\r\n"
    "f 1/1/1 2/2/1 3/3/1 4/4/1\r\n"
    "\r\n"
    "l 1 2\r\n"
    "p 3\r\n"
    "f -4/-4 -3/-3 \\\r\n -1/-2\r\n"
    "something unknown 1 2 3\r\n"
    "s off\r\n"
    "f 1//1 2//1 5//1\r\n"  # no vt: left out
    "\tf 2/2 5/3 3/3 # comment\r\n"
    "usemtl\r\n"
    "f 3/3 4/4 1/1"  # no final newline, back to no material
)


def make_png(path, size, color=(255, 0, 0)):
    Image.new("RGB", size, color).save(path)
    return path


HEAD = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"


_PACK = {5126: "f", 5121: "B", 5123: "H", 5125: "I", 5120: "b", 5122: "h"}


_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}


class GltfBuilder:
    """Writes glTF buffers with struct, independently of the loader's numpy decoding."""

    def __init__(self):
        self.bin = bytearray()
        self.doc = {"asset": {"version": "2.0"}, "buffers": [{}], "bufferViews": [],
                    "accessors": [], "meshes": [], "nodes": [], "scenes": [], "scene": 0}  # fmt: skip

    def view(self, raw, stride=None):
        self.bin += b"\0" * (-len(self.bin) % 4)
        view = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(raw)}
        if stride:
            view["byteStride"] = stride
        self.bin += raw
        self.doc["bufferViews"].append(view)
        return len(self.doc["bufferViews"]) - 1

    def accessor(self, rows, ctype, atype, *, normalized=False, stride=None, view=True, **extra):
        n = _NCOMP[atype]
        acc = {"componentType": ctype, "type": atype, "count": len(rows), **extra}
        if normalized:
            acc["normalized"] = True
        if view:
            size = struct.calcsize("<" + _PACK[ctype] * n)
            raw = b"".join(struct.pack("<" + _PACK[ctype] * n, *(r if n > 1 else [r]))
                           + b"\0" * ((stride or size) - size) for r in rows)  # fmt: skip
            acc["bufferView"] = self.view(raw, stride)
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def image(self, name, *, uri=None, png=None):
        images = self.doc.setdefault("images", [])
        image = {"name": name}
        if uri is not None:
            image["uri"] = uri
        else:
            image["bufferView"], image["mimeType"] = self.view(png), "image/png"
        images.append(image)
        self.doc.setdefault("textures", []).append({"source": len(images) - 1})
        return len(self.doc["textures"]) - 1

    def material(self, name, texture=None):
        mat = {"name": name}
        if texture is not None:
            mat["pbrMetallicRoughness"] = {"baseColorTexture": {"index": texture}}
        self.doc.setdefault("materials", []).append(mat)
        return len(self.doc["materials"]) - 1

    def save_gltf(self, path, bin_name="mesh.bin", *, data_uri=False):
        doc = json.loads(json.dumps(self.doc))
        doc["buffers"][0]["byteLength"] = len(self.bin)
        if data_uri:
            doc["buffers"][0]["uri"] = (
                "data:application/octet-stream;base64," + base64.b64encode(self.bin).decode()
            )
        else:
            (path.parent / bin_name).write_bytes(self.bin)
            doc["buffers"][0]["uri"] = bin_name.replace(" ", "%20")
        path.write_text(json.dumps(doc))
        return path

    def save_glb(self, path, byte_length=None):
        doc = json.loads(json.dumps(self.doc))
        doc["buffers"][0]["byteLength"] = len(self.bin) if byte_length is None else byte_length
        path.write_bytes(pack_glb(doc, bytes(self.bin)))
        return path


def pack_glb(doc, binary):
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text
    body += struct.pack("<II", len(binary), 0x004E4942) + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def f32(x):
    return np.asarray(x, dtype=np.float32).astype(np.float64)


def png_bytes(size):
    import io

    buf = io.BytesIO()
    Image.new("RGB", size).save(buf, format="PNG")
    return buf.getvalue()


def scene_fixture(tmp_path, rng):
    """Two primitives (indexed + interleaved, normalized UVs), three instances of
    mesh 0 (matrix parent × TRS child, plain) and a mirrored instance of mesh 1."""
    g = GltfBuilder()
    p0 = rng.normal(size=(5, 3)).tolist()
    uv0 = rng.random((5, 2)).tolist()
    idx0 = [0, 1, 2, 2, 3, 4, 4, 1, 0]
    p1 = rng.normal(size=(3, 3)).tolist()
    uv1 = [(0, 65535), (32768, 1), (65535, 12345)]
    make_png(tmp_path / "albedo.png", (32, 16))
    tex_file = g.image("albedo", uri="albedo.png")
    tex_again = g.image("albedo again", uri="albedo.png")  # another image entry, same file
    tex_embedded = g.image("decal", png=png_bytes((8, 4)))
    mat_a, mat_b = g.material("A", tex_file), g.material("B", tex_again)
    mat_c = g.material("C", tex_embedded)
    prim0 = {"attributes": {"POSITION": g.accessor(p0, 5126, "VEC3"),
                            "TEXCOORD_0": g.accessor(uv0, 5126, "VEC2")},
             "indices": g.accessor(idx0, 5123, "SCALAR"), "material": mat_a}  # fmt: skip
    # interleaved: positions and uvs in one bufferView with byteStride 16
    raw = b"".join(struct.pack("<3f", *p) + struct.pack("<2H", *t) for p, t in zip(p1, uv1))
    view = g.view(raw, stride=16)
    g.doc["accessors"] += [
        {"bufferView": view, "componentType": 5126, "type": "VEC3", "count": 3},
        {"bufferView": view, "byteOffset": 12, "componentType": 5123, "type": "VEC2",
         "count": 3, "normalized": True},
    ]  # fmt: skip
    n = len(g.doc["accessors"])
    prim1 = {"attributes": {"POSITION": n - 2, "TEXCOORD_0": n - 1}, "material": mat_b}
    prim2 = {"attributes": {"POSITION": g.accessor(p1, 5126, "VEC3"),
                            "TEXCOORD_0": g.accessor(uv0[:3], 5126, "VEC2")}, "material": mat_c}  # fmt: skip
    g.doc["meshes"] = [{"name": "body", "primitives": [prim0, prim1]}, {"primitives": [prim2]}]
    parent = np.array([[0, -2, 0, 1], [2, 0, 0, 2], [0, 0, 2, 3], [0, 0, 0, 1.0]])
    q = Rotation.random(random_state=7).as_quat()  # x, y, z, w
    g.doc["nodes"] = [
        {"matrix": parent.T.reshape(-1).tolist(), "children": [1]},
        {"mesh": 0, "rotation": q.tolist(), "translation": [0.5, -1, 2], "scale": [1, 3, 0.5]},
        {"mesh": 0},
        {"mesh": 1, "scale": [-1, 1, 1]},
    ]
    g.doc["scenes"] = [{"nodes": [0, 2, 3]}]
    child = np.eye(4)
    child[:3, :3] = Rotation.from_quat(q).as_matrix() @ np.diag([1, 3, 0.5])
    child[:3, 3] = [0.5, -1, 2]
    world = [parent @ child, np.eye(4)]
    # expected per-corner arrays, computed from the values written
    tri0 = np.array(idx0).reshape(-1, 3)
    uv0e = f32(uv0) * [1, -1] + [0, 1]
    uv1e = np.array(uv1) / 65535.0 * [1, -1] + [0, 1]
    exp_p, exp_uv, exp_tex = [], [], []
    for w in world:
        for pts, tri, uv, tex in (
            (p0, tri0, uv0e, "albedo"),
            (p1, np.array([[0, 1, 2]]), uv1e, "albedo"),
        ):
            xyz = f32(pts) @ w[:3, :3].T + w[:3, 3]
            exp_p.append(xyz[tri])
            exp_uv.append(uv[tri])
            exp_tex += [tex] * len(tri)
    mirrored = np.array([[0, 2, 1]])  # winding reversed under the mirror
    exp_p.append((f32(p1) * [-1, 1, 1])[mirrored])
    exp_uv.append((f32(uv0[:3]) * [1, -1] + [0, 1])[mirrored])
    exp_tex.append("decal")
    return g, np.concatenate(exp_p), np.concatenate(exp_uv), exp_tex


def draco_glb(tmp_path, rng, name="draco.glb"):
    import DracoPy

    v, _, quads, _ = seamed_grid(4, rng)
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    tex = rng.random((len(v), 2))
    blob = DracoPy.encode(v, faces, tex_coord=tex, quantization_bits=16, preserve_order=True)
    decoded = DracoPy.decode(blob)
    ids = {
        a["attribute_type"]: a["unique_id"] for a in decoded.attributes
    }  # 0 position, 3 texcoord
    g = GltfBuilder()
    view = g.view(blob)
    pos = g.accessor([(0, 0, 0)] * len(v), 5126, "VEC3", view=False)
    uv = g.accessor([(0, 0)] * len(v), 5126, "VEC2", view=False)
    idx = g.accessor([0] * faces.size, 5125, "SCALAR", view=False)
    ext = {"bufferView": view, "attributes": {"POSITION": ids[0], "TEXCOORD_0": ids[3]}}
    g.doc["meshes"] = [{"primitives": [{"attributes": {"POSITION": pos, "TEXCOORD_0": uv}, "indices": idx,
                                        "extensions": {"KHR_draco_mesh_compression": ext}}]}]  # fmt: skip
    g.doc["extensionsUsed"] = g.doc["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    g.doc["nodes"] = [{"mesh": 0}]
    g.doc["scenes"] = [{"nodes": [0]}]
    return g.save_glb(tmp_path / name), decoded, v, tex, faces


def small_gltf():
    g = GltfBuilder()
    prim = {"attributes": {"POSITION": g.accessor([(0, 0, 0), (1, 0, 0), (0, 1, 0)], 5126, "VEC3"),
                           "TEXCOORD_0": g.accessor([(0, 0), (1, 0), (0, 1)], 5126, "VEC2")},
            "indices": g.accessor([0, 1, 2], 5123, "SCALAR")}  # fmt: skip
    g.doc["meshes"] = [{"name": "m", "primitives": [prim]}]
    g.doc["nodes"] = [{"mesh": 0}]
    g.doc["scenes"] = [{"nodes": [0]}]
    return g


_PLY_TYPES = {"float": "f", "double": "d", "uchar": "B", "char": "b", "ushort": "H", "short": "h",
              "int": "i", "uint": "I"}  # fmt: skip


def num(x):
    return str(x) if isinstance(x, int | np.integer) else repr(float(x))


def write_ply(path, fmt, elements, comments=()):
    """PLY writer for tests: ``elements`` = [(name, [(prop, type or (count_t, item_t))], rows)]."""
    head = ["ply", f"format {fmt} 1.0", *[f"comment {c}" for c in comments]]
    for name, props, rows in elements:
        head.append(f"element {name} {len(rows)}")
        for prop, kind in props:
            head.append(f"property list {kind[0]} {kind[1]} {prop}" if isinstance(kind, tuple)
                        else f"property {kind} {prop}")  # fmt: skip
    head.append("end_header")
    out = ("\n".join(head) + "\n").encode()
    end = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(fmt)
    for _, props, rows in elements:
        for row in rows:
            if end is None:
                words = []
                for (_, kind), value in zip(props, row):
                    words += (
                        [str(len(value)), *map(num, value)]
                        if isinstance(kind, tuple)
                        else [num(value)]
                    )
                out += (" ".join(words) + "\n").encode()
                continue
            for (_, kind), value in zip(props, row):
                if isinstance(kind, tuple):
                    out += struct.pack(end + _PLY_TYPES[kind[0]], len(value))
                    out += struct.pack(end + _PLY_TYPES[kind[1]] * len(value), *value)
                else:
                    out += struct.pack(end + _PLY_TYPES[kind], value)
    path.write_bytes(out)
    return path


def ply_fixture(rng, *, per_face, polygons=False):
    """Vertices with normals and colours around the UVs, faces (some quads) and an
    extra element; returns (elements, expected corner positions, expected corner UVs)."""
    n = 9
    pos = f32(rng.normal(size=(n, 3)))
    st = f32(rng.random((n, 2)))
    faces = [[0, 1, 2], [2, 1, 3], [3, 4, 5], [5, 6, 7], [7, 8, 0]]
    if polygons:
        faces[1], faces[3] = [2, 1, 3, 4], [5, 6, 7, 8, 0]
    vprops = [("x", "float"), ("nx", "float"), ("y", "float"), ("z", "double"), ("red", "uchar")]
    vrows = [(p[0], 0.0, p[1], p[2], 7) for p in pos]
    if not per_face:
        vprops += [("s", "float"), ("t", "float")]
        vrows = [r + tuple(uv) for r, uv in zip(vrows, st)]
    fprops = [("flags", "uchar"), ("vertex_indices", ("uchar", "int"))]
    corner_uv = [[tuple(f32(rng.random(2))) for _ in f] for f in faces]
    frows = [(1, tuple(f)) for f in faces]
    if per_face:
        fprops.append(("texcoord", ("uchar", "float")))
        frows = [r + (tuple(x for uv in cu for x in uv),) for r, cu in zip(frows, corner_uv)]
    fprops.append(("quality", "double"))
    frows = [r + (0.5,) for r in frows]
    elements = [("vertex", vprops, vrows), ("face", fprops, frows),
                ("edge", [("vertex1", "int"), ("vertex2", "int")], [(0, 1), (1, 2)])]  # fmt: skip
    exp_p, exp_uv = [], []
    for f, cu in zip(faces, corner_uv):
        for k in range(1, len(f) - 1):
            tri = [0, k, k + 1]
            exp_p.append(pos[[f[i] for i in tri]])
            exp_uv.append(np.array([cu[i] for i in tri]) if per_face else st[[f[i] for i in tri]])
    return elements, np.array(exp_p), np.array(exp_uv)


PLY_V = [("x", "float"), ("y", "float"), ("z", "float"), ("s", "float"), ("t", "float")]


PLY_F = [("vertex_indices", ("uchar", "int"))]
