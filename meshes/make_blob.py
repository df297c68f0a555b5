"""Make the sample mesh and the picture of the README.

    python meshes/make_blob.py             # writes meshes/blob.obj, .mtl and .png
    sampeff show meshes/blob.obj -o meshes/blob-gamma.png

``meshes/blob.obj`` is a lumpy sphere with a cube-map UV layout: six
gnomonic charts packed 3×2 on a 3:2 texture, the layout of the paper's cube
map (M = 24 on the unit sphere), with two hand-made flaws for the picture to
point at: one chart squeezed in the middle, one packed at half size.
"""

import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from sampeff.mesh import Texture, make_uvmesh

#: (right, up, out) of each cube face
_FACES = [
    ((0, 0, -1), (0, 1, 0), (1, 0, 0)), ((0, 0, 1), (0, 1, 0), (-1, 0, 0)),
    ((1, 0, 0), (0, 0, -1), (0, 1, 0)), ((1, 0, 0), (0, 0, 1), (0, -1, 0)),
    ((1, 0, 0), (0, 1, 0), (0, 0, 1)), ((-1, 0, 0), (0, 1, 0), (0, 0, -1)),
]  # fmt: skip


def blob_mesh(image="blob.png", n=16):
    """The lumpy cube-mapped sphere: 6·2·n² triangles on a 1536×1024 texture."""
    a = np.linspace(-1.0, 1.0, n + 1)
    s, t = (x.ravel() for x in np.meshgrid(a, a))
    i = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]).ravel()
    quad = np.r_[np.c_[i, i + 1, i + n + 2], np.c_[i, i + n + 2, i + n + 1]]
    verts, uvs, faces = [], [], []
    margin = 0.04
    for k, (r, u, o) in enumerate(_FACES):
        p = np.outer(s, r) + np.outer(t, u) + np.asarray(o, float)
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        lump = 1.0 + 0.12 * np.sin(3 * p[:, 0]) * np.sin(2 * p[:, 1] + 1) + 0.06 * p[:, 2] ** 3
        p *= lump[:, None]
        cu, cv = (s + 1) / 2, (t + 1) / 2
        size = 1.0 - 2 * margin
        if k == 4:  # flaw 1: UVs squeezed in the middle of the chart (2.5x stretch there)
            cu = cu + 0.6 * np.sin(2 * np.pi * cu) / (2 * np.pi)
        if k == 1:  # flaw 2: a chart packed at half the size of the others
            size *= 0.5
        col, row = k % 3, k // 3
        uv = np.c_[(col + margin + size * cu) / 3, (row + margin + size * cv) / 2]
        faces.append(quad + sum(len(v) for v in verts))
        verts.append(p)
        uvs.append(uv)
    v, uv, f = np.concatenate(verts), np.concatenate(uvs), np.concatenate(faces)
    return make_uvmesh(
        v, f, uv, f, textures=(Texture("blob", image, (1536, 1024)),), source="blob.obj"
    )


def checker_png(width=1536, height=1024, cell=64):
    """A grey checker texture as PNG bytes (so that the OBJ's image has a size)."""
    import io

    from PIL import Image

    y, x = np.mgrid[0:height, 0:width]
    grey = np.where((x // cell + y // cell) % 2, 200, 120).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(grey, mode="L").save(buf, format="PNG", optimize=True)
    return buf.getvalue()


if __name__ == "__main__":
    from sampeff.io import save_mesh, write_atomic

    folder = os.path.join(os.path.dirname(HERE), "meshes")
    print(write_atomic(os.path.join(folder, "blob.png"), checker_png()))
    print(save_mesh(blob_mesh(os.path.join(folder, "blob.png")), os.path.join(folder, "blob.obj")))
