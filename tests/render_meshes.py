"""Small scenes with known answers for the picture tests (test_render, test_html)."""

import numpy as np
from PIL import Image

from sampeff.io import save_mesh
from sampeff.mesh import Texture, make_uvmesh

#: texture size of the single-texture scene
OBJ_TEXTURE = (256, 256)
#: the isometric square chart: 3D side and UV square (lower-left corner, side)
SQUARE_SIDE = 0.5
SQUARE_UV = ((0.05, 0.05), 0.4)


class Scene:
    """Arrays being assembled into a mesh; each ``add`` returns its face ids."""

    def __init__(self):
        self.v, self.uv, self.f, self.tex = [], [], [], []

    def add(self, xyz, uv, faces, texture=0):
        nv = sum(len(x) for x in self.v)
        self.v.append(np.asarray(xyz, float))
        self.uv.append(np.asarray(uv, float))
        first = sum(len(x) for x in self.f)
        self.f.append(np.asarray(faces, np.int64) + nv)
        self.tex.append(np.full(len(faces), texture))
        return np.arange(first, first + len(faces))

    def mesh(self, textures, source):
        v, uv = np.concatenate(self.v), np.concatenate(self.uv)
        f = np.concatenate(self.f)
        return make_uvmesh(v, f, uv, f, np.concatenate(self.tex), textures, source=source)


def grid(nx, ny, uv_lo, uv_hi, xyz_fn):
    """A grid chart over a UV rectangle: (xyz, uv, faces)."""
    u, v = np.meshgrid(np.linspace(uv_lo[0], uv_hi[0], nx + 1),
                       np.linspace(uv_lo[1], uv_hi[1], ny + 1))  # fmt: skip
    u, v = u.ravel(), v.ravel()
    i = (np.arange(ny)[:, None] * (nx + 1) + np.arange(nx)[None, :]).ravel()
    faces = np.r_[np.c_[i, i + 1, i + nx + 2], np.c_[i, i + nx + 2, i + nx + 1]]
    return xyz_fn(u, v), np.c_[u, v], faces


def obj_scene():
    """One texture: an isometric square, a fold-over, a zero-3D-area face, stretched charts.

    Returns ``(mesh, ids)`` with ``ids`` naming the faces: ``square`` (2 faces),
    ``fold`` (the fold-over), ``flat`` (zero 3D area), ``zero_uv`` (zero UV area),
    ``stretched`` (the faces that hold the worst ones).
    """
    s = Scene()
    (u0, v0), side = SQUARE_UV
    ids = {}
    ids["square"] = s.add(
        [[0, 0, 0], [SQUARE_SIDE, 0, 0], [SQUARE_SIDE, SQUARE_SIDE, 0], [0, SQUARE_SIDE, 0]],
        [[u0, v0], [u0 + side, v0], [u0 + side, v0 + side], [u0, v0 + side]],
        [[0, 1, 2], [0, 2, 3]],
    )
    # a strip of two faces and a third whose UV corner is mirrored across the shared edge
    strip = s.add(
        [[1, 0, 0], [2, 0, 0], [1, 1, 0], [2, 1, 0], [1.5, 2, 0]],
        [[0.55, 0.05], [0.95, 0.05], [0.55, 0.45], [0.95, 0.45], [0.75, 0.05]],
        [[0, 1, 3], [0, 3, 2], [2, 3, 4]],
    )
    ids["fold"] = strip[2]
    ids["flat"] = s.add(
        [[7, 0, 0], [8, 0, 0], [9, 0, 0]], [[0.55, 0.55], [0.95, 0.55], [0.75, 0.95]], [[0, 1, 2]]
    )[0]
    ids["zero_uv"] = s.add(
        [[7, 1, 0], [8, 1, 0], [7, 2, 0]], [[0.6, 0.98], [0.7, 0.98], [0.8, 0.98]], [[0, 1, 2]]
    )[0]
    xyz, uv, faces = grid(3, 3, (0.05, 0.55), (0.45, 0.95),
                          lambda u, v: np.c_[10 * u ** 2, v, np.zeros_like(u)])  # fmt: skip
    ids["stretched"] = s.add(xyz, uv, faces)
    return s.mesh((Texture("checker", "checker.png", OBJ_TEXTURE),), "scene.obj"), ids


def two_texture_scene():
    """Two textures of different sizes, one chart each (as a GLB with two materials)."""
    s = Scene()
    xyz, uv, faces = grid(4, 4, (0.1, 0.1), (0.9, 0.9), lambda u, v: np.c_[u, v, 0.2 * u * v])
    s.add(xyz, uv, faces, texture=0)
    xyz, uv, faces = grid(3, 2, (0.2, 0.3), (0.8, 0.7),
                          lambda u, v: np.c_[u + 2, np.sin(v), np.cos(v)])  # fmt: skip
    s.add(xyz, uv, faces, texture=1)
    textures = (Texture("body", None, (512, 512)), Texture("wheels", None, (256, 128)))
    return s.mesh(textures, "truck.glb")


def udim_scene():
    """Two charts in UDIM tiles 1001 and 1002 of one texture set."""
    s = Scene()
    xyz, uv, faces = grid(4, 4, (0.1, 0.1), (0.9, 0.9), lambda u, v: np.c_[u, v, 0 * u])
    s.add(xyz, uv, faces)
    xyz, uv, faces = grid(2, 2, (1.2, 0.2), (1.8, 0.8),
                          lambda u, v: np.c_[u, 0 * u, 2 * v])  # fmt: skip
    tile2 = s.add(xyz, uv, faces)
    textures = (Texture("skin.<UDIM>.png", "skin.<UDIM>.png", (512, 512)),)
    return s.mesh(textures, "head_udim.obj"), tile2


def write_scenes(folder):
    """The three scenes as files: OBJ + MTL + PNG, GLB with two textures, UDIM OBJ."""
    for name, size in (("checker.png", OBJ_TEXTURE), ("body.png", (512, 512)),
                       ("wheels.png", (256, 128))):  # fmt: skip
        Image.new("RGB", size, (128, 128, 128)).save(folder / name)
    obj = obj_scene()[0]
    obj = obj.replace(textures=(Texture("checker", str(folder / "checker.png")),))
    glb = two_texture_scene()
    glb = glb.replace(
        textures=tuple(Texture(t.name, str(folder / f"{t.name}.png")) for t in glb.textures)
    )
    udim = udim_scene()[0]
    return {
        "obj": save_mesh(obj, folder / "scene.obj"),
        "glb": save_mesh(glb, folder / "truck.glb"),
        "udim": save_mesh(udim, folder / "head_udim.obj"),
    }
