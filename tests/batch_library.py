"""A small synthetic asset library for the batch tests, the fault-injection hook, and the
picture of the batch page that the README shows.

    python tests/batch_library.py meshes/batch-page.png     # the README's screenshot

``hook`` is what ``SAMPEFF_BATCH_HOOK=batch_library:hook`` makes every worker call
before it scores a file: a name containing ``crash`` aborts the worker (as a
segfault in a native library would end it), ``hang`` sleeps for an hour,
``hog`` allocates 8 GiB, ``oom`` fails as a loader that ran out of memory does, ``slow`` sleeps ``SAMPEFF_TEST_SLOW`` seconds, and any
file waits while the file ``SAMPEFF_TEST_HOLD`` names exists.
"""

import os
import shutil
import sys
import time

import numpy as np
from PIL import Image

from sampeff.io import save_mesh
from sampeff.mesh import Texture, make_uvmesh

#: Chromium flags that work in containers without a GPU or a network
CHROMIUM_ARGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
)  # fmt: skip
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or "/usr/bin/chromium"


def hook(path):
    name = os.path.basename(path)
    hold = os.environ.get("SAMPEFF_TEST_HOLD")
    while hold and os.path.exists(hold):
        time.sleep(0.05)
    if "crash" in name:
        os.abort()
    if "hang" in name:
        time.sleep(3600)
    if "hog" in name:
        block = bytearray(8 << 30)
        del block
    if "oom" in name:
        from sampeff.errors import OutOfMemoryError

        raise OutOfMemoryError(f"{path}: out of memory while reading the file")
    if "slow" in name:
        time.sleep(float(os.environ.get("SAMPEFF_TEST_SLOW", "0.3")))


def grid_mesh(n, *, stretch=1.0, shear=0.0, bump=0.1, seed=0, textures=None, texture=None):
    """An n x n grid (2 n² triangles) over a bumpy patch; UVs stretched and sheared."""
    rng = np.random.default_rng(seed)
    u, v = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    u, v = u.ravel(), v.ravel()
    z = bump * np.sin(3 * u + rng.uniform(0, 6)) * np.cos(2 * v)
    xyz = np.c_[u * stretch + shear * v, v, z]
    i = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]).ravel()
    faces = np.r_[np.c_[i, i + 1, i + n + 2], np.c_[i, i + n + 2, i + n + 1]]
    return make_uvmesh(xyz, faces, np.c_[u, v] * 0.98 + 0.01,
                       textures=textures or (Texture("skin", image=texture),))  # fmt: skip


def write_png(path, size):
    Image.new("RGB", size, (128, 128, 128)).save(path)


def make_library(folder, n=12, *, seed=1, bad=True, extra_names=()):
    """Write ``n`` meshes (OBJ with MTL and texture, GLB, PLY) under ``folder`` (some in
    ``props/`` and ``props/small/``), plus a file without UVs when ``bad``; return the
    mesh paths, sorted."""
    rng = np.random.default_rng(seed)
    os.makedirs(os.path.join(folder, "props", "small"), exist_ok=True)
    write_png(os.path.join(folder, "skin.png"), (256, 256))
    write_png(os.path.join(folder, "props", "wide.png"), (512, 256))
    paths = []
    names = [f"asset{k:02d}" for k in range(n)] + list(extra_names)
    for k, name in enumerate(names):
        sub = ("", "props", os.path.join("props", "small"))[k % 3]
        suffix = (".obj", ".obj", ".glb", ".ply")[k % 4]
        image = os.path.join(folder, "props", "wide.png") if k % 5 == 1 else (
            os.path.join(folder, "skin.png"))  # fmt: skip
        mesh = grid_mesh(int(rng.integers(4, 12)), stretch=float(rng.uniform(0.5, 3.0)),
                         shear=float(rng.uniform(0, 1.0)), seed=k,
                         texture=image if suffix == ".obj" else None)  # fmt: skip
        path = os.path.join(folder, sub, name + suffix)
        save_mesh(mesh, path)
        paths.append(path)
    if bad:
        path = os.path.join(folder, "props", "broken.obj")
        with open(path, "w") as fh:
            fh.write("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
        paths.append(path)
    return sorted(paths)


def open_page(playwright, html_path, profile):
    """A Chromium page on ``html_path``, and the console errors and requests it made."""
    context = playwright.chromium.launch_persistent_context(
        str(profile), executable_path=CHROMIUM, headless=True, args=list(CHROMIUM_ARGS),
        viewport={"width": 1280, "height": 900},
    )  # fmt: skip
    page = context.new_page()
    errors, requests = [], []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: requests.append(r.url))
    page.goto(f"file://{os.path.abspath(html_path)}")
    page.wait_for_load_state("load")
    return context, page, errors, requests


def main(argv):
    """Write the README's picture of the batch page: a synthetic library, scored."""
    import tempfile

    from playwright.sync_api import sync_playwright

    import sampeff.batch
    from sampeff.io import write_atomic

    out = os.path.abspath(argv[1] if len(argv) > 1 else "meshes/batch-page.png")
    with tempfile.TemporaryDirectory() as tmp:
        lib = os.path.join(tmp, "library")
        make_library(lib, n=60, seed=7)
        db = os.path.join(tmp, "results.sqlite")
        summary = sampeff.batch.run([lib], db=db, jobs=2)
        html = os.path.join(tmp, "page.html")
        write_atomic(html, sampeff.batch.page(db, result_ids=summary.result_ids, worst=3,
                                              title="sampeff: library"))  # fmt: skip
        with sync_playwright() as p:
            context, page, errors, _ = open_page(p, html, os.path.join(tmp, "profile"))
            page.fill("#f-text", "props/")
            page.wait_for_timeout(200)
            png = page.screenshot(full_page=False)
            context.close()
        if errors:
            raise SystemExit(f"console errors: {errors}")
        write_atomic(out, png)
    print(out)


if __name__ == "__main__":
    main(sys.argv)
