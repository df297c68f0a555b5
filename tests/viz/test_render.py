import io

import matplotlib
import numpy as np
import pytest
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from PIL import Image
from render_meshes import (
    OBJ_TEXTURE,
    SQUARE_SIDE,
    SQUARE_UV,
    grid,
    obj_scene,
    two_texture_scene,
    udim_scene,
    write_scenes,
)  # fmt: skip

import sampeff
from sampeff.viz import render
from sampeff.mesh import make_uvmesh
from sampeff.aggregate import area_weighted_quantile

#: tolerance of a sampled pixel against the expected colour, 0..255 per channel
TOL = 3


def decode(png):
    image = Image.open(io.BytesIO(png))
    assert image.format == "PNG"
    return np.asarray(image.convert("RGBA"))


def axes(fig, label):
    (ax,) = [a for a in fig.axes if a.get_label() == label]
    return ax


def pixel(img, ax, xy):
    """RGBA of the image pixel under data point ``xy`` of ``ax``."""
    x, y = ax.transData.transform(xy)
    return img[int(img.shape[0] - y), int(x)].astype(int)


def rgba255(color):
    return (np.asarray(to_rgba(color)) * 255).round().astype(int)


@pytest.fixture(scope="module")
def obj():
    mesh, ids = obj_scene()
    return mesh, ids, sampeff.score(mesh, per_face=True)


def test_scene_has_what_the_tests_rely_on(obj):
    _, ids, rep = obj
    fa, fm = rep.face_arrays, rep.face_metrics
    assert np.flatnonzero(fa["foldover"]).tolist() == [ids["fold"]]
    assert fm.degenerate_3d_mask[ids["flat"]] and fm.degenerate_uv_mask[ids["zero_uv"]]
    assert {w["face"] for w in rep.worst_faces} <= set(ids["stretched"])


@pytest.mark.parametrize("metric", render.METRICS)
def test_obj_picture_has_the_requested_size(obj, metric):
    mesh, _, rep = obj
    fig = render.show_figure(mesh, rep, metric=metric, size=(640, 480), dpi=80)
    assert decode(render.png_bytes(fig)).shape == (480, 640, 4)


def test_default_picture_is_readme_wide(obj):
    mesh, _, rep = obj
    img = decode(render.png_bytes(render.show_figure(mesh, rep)))
    assert img.shape[1] == render.DEFAULT_WIDTH and 400 < img.shape[0] < img.shape[1]


def test_face_of_known_density_has_the_colormap_colour(obj):
    mesh, ids, rep = obj
    (u0, v0), side = SQUARE_UV
    density = side * OBJ_TEXTURE[0] / SQUARE_SIDE  # isometric: texels per world unit
    field = render.metric_field(rep, "density")
    np.testing.assert_allclose(field.values[ids["square"]], density, rtol=1e-12)
    expected = np.asarray(matplotlib.colormaps[field.cmap](field.normalize(density))) * 255
    fig = render.show_figure(mesh, rep, metric="density", view="uv", size=(700, 600))
    img = decode(render.png_bytes(fig))
    centre = (u0 + 0.7 * side, v0 + 0.3 * side)  # inside face 0 of the square, away from edges
    np.testing.assert_allclose(pixel(img, axes(fig, "uv:0"), centre), expected, atol=TOL)


def test_gamma_is_relative_to_the_area_median(obj):
    _, _, rep = obj
    field = render.metric_field(rep, "gamma")
    fm = rep.face_metrics
    ok = np.isfinite(field.values)
    assert area_weighted_quantile(field.values[ok], fm.area_3d[ok], 0.5) == pytest.approx(1.0)
    np.testing.assert_allclose(field.values[ok] / field.values[ok][0],
                               fm.gamma[ok] / fm.gamma[ok][0])  # fmt: skip
    assert "median" in field.label and field.vmin <= 1.0 <= field.vmax


def test_fold_over_and_degenerate_faces_carry_the_marker_colours(obj):
    mesh, ids, rep = obj
    fig = render.show_figure(mesh, rep, metric="gamma", view="uv", size=(700, 600))
    img = decode(render.png_bytes(fig))
    ax = axes(fig, "uv:0")

    def uv(f):
        return mesh.uv[mesh.uv_faces[f]].mean(axis=0)

    np.testing.assert_allclose(pixel(img, ax, uv(ids["fold"])), rgba255(render.FOLD_COLOR),
                               atol=TOL)  # fmt: skip
    np.testing.assert_allclose(pixel(img, ax, uv(ids["flat"])),
                               rgba255(render.DEGENERATE_COLOR), atol=TOL)  # fmt: skip
    field = render.metric_field(rep, "gamma")
    assert field.fold_mask.sum() == 1 and field.degenerate_mask.sum() == 2
    np.testing.assert_array_equal(field.colors[ids["fold"]], to_rgba(render.FOLD_COLOR))
    np.testing.assert_array_equal(field.colors[ids["zero_uv"]], to_rgba(render.DEGENERATE_COLOR))


def test_fold_over_is_marked_in_3d(obj):
    mesh, ids, rep = obj
    fig = render.show_figure(mesh, rep, metric="fold", view="3d", views=("front",),
                             size=(600, 400), histogram=False)  # fmt: skip
    img = decode(render.png_bytes(fig))
    ax = axes(fig, "3d:front")
    centre = mesh.vertices[mesh.faces[ids["fold"]]].mean(axis=0)[:2]  # front view: x right, y up
    got = pixel(img, ax, centre)
    fold = rgba255(render.FOLD_COLOR)
    # facing the viewer, the face is not darkened by the shading
    np.testing.assert_allclose(got, fold, atol=TOL)


def test_two_textures_give_one_panel_each():
    mesh = two_texture_scene()
    rep = sampeff.score(mesh, per_face=True)
    fig = render.show_figure(mesh, rep, metric="isotropy", size=(900, 700))
    img = decode(render.png_bytes(fig))
    assert img.shape == (700, 900, 4)
    labels = sorted(a.get_label() for a in fig.axes)
    assert {"uv:0", "uv:1", "histogram"} <= set(labels)
    assert sum(label.startswith("3d:") for label in labels) == len(render.DEFAULT_VIEWS)
    # the second panel has the 2:1 texture's aspect
    assert axes(fig, "uv:1").get_aspect() == pytest.approx(128 / 256)


def test_udim_tiles_are_drawn_in_their_own_square():
    mesh, tile2 = udim_scene()
    rep = sampeff.score(mesh, per_face=True)
    assert rep.options["domain"] == "udim" and [t.tile for t in rep.textures] == [1001, 1002]
    fig = render.show_figure(mesh, rep, metric="density", view="uv", size=(800, 500))
    img = decode(render.png_bytes(fig))
    assert img.shape == (500, 800, 4)
    field = render.metric_field(rep, "density")
    f = tile2[0]
    centre = mesh.uv[mesh.uv_faces[f]].mean(axis=0) - [1.0, 0.0]  # tile 1002 -> its square
    expected = np.asarray(matplotlib.colormaps[field.cmap](field.normalize(field.values[f])))
    np.testing.assert_allclose(pixel(img, axes(fig, "uv:1"), centre), expected * 255, atol=TOL)


def test_uvs_wrap_across_the_texture_square():
    # one face from u = 0.6 to 1.4: on a repeating texture it also covers u in [0, 0.4)
    mesh = make_uvmesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]],
                       [[0.6, 0.1], [1.4, 0.1], [0.6, 0.9]])  # fmt: skip
    rep = sampeff.score(mesh, per_face=True)
    assert rep.options["domain"] == "unit"
    fig = render.show_figure(mesh, rep, metric="chart", view="uv", size=(500, 500),
                             histogram=False)  # fmt: skip
    img = decode(render.png_bytes(fig))
    ax = axes(fig, "uv:0")
    colour = np.asarray(render.metric_field(rep, "chart").colors[0]) * 255
    np.testing.assert_allclose(pixel(img, ax, (0.05, 0.2)), colour, atol=TOL)  # wrapped part
    np.testing.assert_allclose(pixel(img, ax, (0.7, 0.2)), colour, atol=TOL)
    np.testing.assert_allclose(pixel(img, ax, (0.3, 0.8)), [255, 255, 255, 255], atol=TOL)


def test_colour_scale_is_logarithmic_only_where_values_span_decades():
    even = grid(4, 4, (0.1, 0.1), (0.9, 0.9), lambda u, v: np.c_[u, v, 0 * u])
    steep = grid(8, 2, (0.1, 0.1), (0.9, 0.9), lambda u, v: np.c_[np.exp(8 * u), v, 0 * u])
    for (xyz, uv, faces), log in ((even, False), (steep, True)):
        rep = sampeff.score(make_uvmesh(xyz, faces, uv), per_face=True)
        field = render.metric_field(rep, "density")
        assert field.log is log
        assert (field.vmax / field.vmin >= 10) is log
        assert field.norm().__class__.__name__ == ("LogNorm" if log else "Normalize")


def test_histogram_marks_min_p01_and_mean(obj):
    _, _, rep = obj
    fig = Figure()
    ax = fig.add_subplot()
    render.draw_density_histogram(ax, rep)
    labels = [line.get_label() for line in ax.get_lines()]
    s = rep.scores
    for name, value in (("min", s.density_min), ("p01", s.density_p01), ("mean", s.density_mean)):
        assert any(lab.startswith(f"{name} {sampeff.report.format_number(value)}")
                   for lab in labels), labels  # fmt: skip
    heights = ax.patches[0].get_data()[0]
    assert heights.sum() == pytest.approx(100.0)  # shares of the scored surface area


def test_worst_faces_are_ringed(obj):
    mesh, _, rep = obj
    fig = render.show_figure(mesh, rep, view="uv", size=(600, 500), histogram=False)
    ax = axes(fig, "uv:0")
    ringed = [t.get_text() for t in ax.texts]
    ranks = []
    for label in ringed:  # "1", "2,4" or "1–3"
        for part in label.split(","):
            lo, _, hi = part.partition("–")
            ranks += list(range(int(lo), int(hi or lo) + 1))
    assert ranks == list(range(1, len(rep.worst_faces) + 1))  # each once, worst first


def test_chart_outline_ignores_how_uvs_are_indexed():
    _, uv, faces = grid(3, 2, (0, 0), (1, 1), lambda u, v: np.c_[u, v, 0 * u])
    shared = render.chart_outline(uv, faces)
    split_uv = uv[faces].reshape(-1, 2)
    split = render.chart_outline(split_uv, np.arange(3 * len(faces)).reshape(-1, 3))
    assert len(shared[0]) == 2 * (3 + 2)  # the grid's perimeter edges
    np.testing.assert_array_equal(shared[0], split[0])
    np.testing.assert_array_equal(shared[1], split[1])


def test_view_basis_is_a_rotation():
    mesh, ids = obj_scene()
    for view in (*render.VIEW_DIRECTIONS, "worst", (1.0, 2.0, 3.0)):
        for up in ("y", "z"):
            b = render.view_basis(view, up, mesh=mesh, face=ids["fold"])
            np.testing.assert_allclose(b @ b.T, np.eye(3), atol=1e-12)
            assert np.linalg.det(b) == pytest.approx(1.0)


def test_bad_arguments_raise(obj):
    mesh, _, rep = obj
    with pytest.raises(ValueError, match="metric: expected one of gamma"):
        render.metric_field(rep, "stretch")
    with pytest.raises(ValueError, match="view: expected one of uv"):
        render.show_figure(mesh, rep, view="side")
    with pytest.raises(ValueError, match="size: expected positive"):
        render.show_figure(mesh, rep, size=(0, 100))
    with pytest.raises(ValueError, match="dpi: expected a positive number"):
        render.show_figure(mesh, rep, dpi=0)
    with pytest.raises(ValueError, match="view: expected one of front"):
        render.view_basis("sideways")
    with pytest.raises(ValueError, match="up: expected 'y' or 'z'"):
        render.view_basis("front", up="x")
    with pytest.raises(ValueError, match="no per-face arrays; score with per_face=True"):
        render.metric_field(sampeff.score(mesh), "gamma")


# ---------------------------------------------------------------- files and sampeff show


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    return write_scenes(tmp_path_factory.mktemp("scenes"))


def test_loaded_obj_shows_density_and_fold_colours(files):
    from sampeff.io import load_mesh

    mesh = load_mesh(files["obj"])
    _, ids = obj_scene()  # the OBJ keeps the face order
    rep = sampeff.score(mesh, per_face=True)
    assert rep.textures[0].size == OBJ_TEXTURE and rep.textures[0].size_source == "image"
    field = render.metric_field(rep, "density")
    fig = render.show_figure(mesh, rep, metric="density", view="uv", size=(700, 600))
    img = decode(render.png_bytes(fig))
    ax = axes(fig, "uv:0")
    (u0, v0), side = SQUARE_UV
    density = side * OBJ_TEXTURE[0] / SQUARE_SIDE
    expected = np.asarray(matplotlib.colormaps[field.cmap](field.normalize(density))) * 255
    got = pixel(img, ax, (u0 + 0.7 * side, v0 + 0.3 * side))
    np.testing.assert_allclose(got, expected, atol=TOL)
    fold = mesh.uv[mesh.uv_faces[ids["fold"]]].mean(axis=0)
    np.testing.assert_allclose(pixel(img, ax, fold), rgba255(render.FOLD_COLOR), atol=TOL)


def test_loaded_glb_and_udim_keep_their_domains(files):
    from sampeff.io import load_mesh

    glb = sampeff.score(load_mesh(files["glb"]), per_face=True)
    assert [t.size for t in glb.textures] == [(512, 512), (256, 128)]
    udim = sampeff.score(load_mesh(files["udim"]), per_face=True)
    assert udim.options["domain"] == "udim" and [t.tile for t in udim.textures] == [1001, 1002]


@pytest.mark.parametrize("kind", ["obj", "glb", "udim"])
def test_show_writes_a_png_of_the_requested_size(files, tmp_path, capsys, kind):
    from sampeff.cli import main

    out = tmp_path / "out.png"
    code = main(["show", files[kind], "-o", str(out), "--size", "500x400", "--metric", "density"])
    assert code == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert decode(out.read_bytes()).shape == (400, 500, 4)
    assert [p.name for p in tmp_path.iterdir()] == ["out.png"]  # no temporary file left


def test_show_draws_what_the_library_draws(files, tmp_path):
    from sampeff.cli import main
    from sampeff.io import load_mesh

    out = tmp_path / "cli.png"
    assert main(["show", files["glb"], "-o", str(out), "--metric", "chart", "--up", "z"]) == 0
    mesh = load_mesh(files["glb"])
    fig = render.show_figure(mesh, sampeff.score(mesh, per_face=True), metric="chart", up="z")
    np.testing.assert_array_equal(decode(out.read_bytes()), decode(render.png_bytes(fig)))


def test_show_names_its_output_after_the_mesh_and_metric(files, tmp_path, monkeypatch):
    from sampeff.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["show", files["obj"], "--metric", "fold", "--view", "uv", "--dpi", "50"]) == 0
    assert decode((tmp_path / "scene-fold.png").read_bytes()).shape[1] == 600  # 12 in at 50 dpi


def _ply_face_colors(data):
    """Face colours of a binary PLY written by sampeff, decoded from its header alone."""
    head, body = data.split(b"end_header\n", 1)
    lines = head.decode().splitlines()
    n_vertex = int(next(x for x in lines if x.startswith("element vertex")).split()[-1])
    n_face = int(next(x for x in lines if x.startswith("element face")).split()[-1])
    face_props = lines[next(i for i, x in enumerate(lines) if x.startswith("element face")) + 1 :]
    types = {"uchar": "u1", "int": "<i4", "float": "<f4", "double": "<f8"}
    fields = []
    for line in face_props:
        parts = line.split()
        if parts[1] == "list":  # fixed-size lists: 3 indices, 6 texcoords
            k = 3 if parts[4] == "vertex_indices" else 6
            fields += [(parts[4] + "_n", types[parts[2]]), (parts[4], types[parts[3]], (k,))]
        else:
            fields.append((parts[2], types[parts[1]]))
    faces = np.frombuffer(body[n_vertex * 24 :], dtype=np.dtype(fields), count=n_face)
    return np.stack([faces[c] for c in ("red", "green", "blue", "alpha")], axis=1)


def _glb_corner_colors(data):
    """COLOR_0 of each triangle corner of a GLB (one primitive), decoded with struct/numpy."""
    import json
    import struct

    n_json = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + n_json])
    binary = data[20 + n_json + 8 :]
    prim = doc["meshes"][0]["primitives"][0]

    def accessor(i, dtype, width):
        acc = doc["accessors"][i]
        view = doc["bufferViews"][acc["bufferView"]]
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        return np.frombuffer(binary, dtype, acc["count"] * width, start).reshape(-1, width)

    assert doc["accessors"][prim["attributes"]["COLOR_0"]]["type"] == "VEC4"
    color = accessor(prim["attributes"]["COLOR_0"], "<f4", 4)
    index = accessor(prim["indices"], "<u4", 1).reshape(-1, 3)
    return color[index]  # (n_faces, 3, 4)


@pytest.mark.parametrize("suffix", [".ply", ".glb"])
def test_show_exports_the_metric_as_face_colours(files, tmp_path, capsys, suffix):
    from sampeff.cli import main
    from sampeff.io import load_mesh

    out, mesh_out = tmp_path / "p.png", tmp_path / f"coloured{suffix}"
    args = ["show", files["obj"], "-o", str(out), "--metric", "isotropy", "--view", "uv"]
    assert main([*args, "--export-colored", str(mesh_out)]) == 0
    assert capsys.readouterr().out.split() == [str(out), str(mesh_out)]
    mesh = load_mesh(files["obj"])
    expected = render.metric_field(sampeff.score(mesh, per_face=True), "isotropy").colors
    expected8 = np.round(expected * 255).astype(np.uint8)
    data = mesh_out.read_bytes()
    if suffix == ".ply":
        np.testing.assert_array_equal(_ply_face_colors(data), expected8)
    else:
        corners = _glb_corner_colors(data)
        c = expected8[:, :3] / 255.0
        linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
        for k in range(3):  # every corner of a face carries the face's colour
            np.testing.assert_allclose(corners[:, k, :3], linear, atol=1e-6)
    back = load_mesh(mesh_out)  # still a mesh our own loader reads, with the same geometry
    assert back.n_faces == mesh.n_faces
    np.testing.assert_allclose(back.vertices[back.faces], mesh.vertices[mesh.faces], atol=1e-6)


def test_show_reports_bad_input_and_bad_usage(files, tmp_path, capsys):
    from sampeff.cli import EXIT_INPUT, EXIT_USAGE, main

    no_uv = tmp_path / "nouv.obj"
    no_uv.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    out = tmp_path / "x.png"
    assert main(["show", str(no_uv), "-o", str(out)]) == EXIT_INPUT
    assert "nouv.obj" in capsys.readouterr().err
    assert main(["show", str(tmp_path / "missing.obj"), "-o", str(out)]) == EXIT_INPUT
    assert "missing.obj" in capsys.readouterr().err
    assert not out.exists()
    assert main(["show", files["obj"], "-o", str(tmp_path / "x.jpg")]) == EXIT_USAGE
    assert "--output: expected a .png path" in capsys.readouterr().err
    assert main(["show", files["obj"], "--export-colored", "x.obj"]) == EXIT_USAGE
    assert "--export-colored: expected a .ply or .glb path" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nouv.obj"]


def test_cli_offers_exactly_the_metrics_render_draws():
    from sampeff.cli import _common as cli

    assert tuple(cli._PICTURE_METRICS) == render.METRICS


def test_chart_colours_stay_clear_of_the_marker_colours():
    mesh = two_texture_scene()
    xyz, uv, faces = grid(6, 6, (0, 0), (1, 1), lambda u, v: np.c_[u, v, 0 * u])
    corners = uv[faces]  # shrunk towards their centroids: every face its own chart
    corners = corners.mean(axis=1, keepdims=True) + 0.9 * (
        corners - corners.mean(axis=1, keepdims=True)
    )
    split = make_uvmesh(xyz, faces, corners.reshape(-1, 2), np.arange(faces.size).reshape(-1, 3))
    for m in (mesh, split):
        rep = sampeff.score(m, per_face=True)
        field = render.metric_field(rep, "chart")
        plain = ~(field.fold_mask | field.degenerate_mask)
        for marker in (render.FOLD_COLOR, render.DEGENERATE_COLOR, render.WORST_COLOR):
            distance = np.linalg.norm(field.colors[plain, :3] - to_rgba(marker)[:3], axis=1)
            assert distance.min() > 0.5
    assert rep.defects["n_charts"] == split.n_faces  # every palette entry was used


# --- one colour scale for several layouts; picture proportions; assumed sizes ---------------


def _square_layout(scale_uv):
    """An isometric-ish unit square (2 faces) whose UVs fill ``scale_uv`` of the texture."""
    v = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    uv = [[0, 0], [scale_uv, 0], [scale_uv, scale_uv], [0, scale_uv]]
    return sampeff.make_uvmesh(v, [[0, 1, 2], [0, 2, 3]], uv)


def test_layouts_share_one_absolute_colour_scale_at_a_stated_texel_budget():
    from sampeff.viz import render

    big, small = _square_layout(1.0), _square_layout(1 / 6)
    # each at its own texture size: densities at an equal budget of 256² texels
    rb = sampeff.score(big, per_face=True, texture_size=(512, 512))
    rs = sampeff.score(small, per_face=True, texture_size=(64, 32))
    db, ds = render.density_at_texels(rb, 256**2), render.density_at_texels(rs, 256**2)
    np.testing.assert_allclose(db, [256.0, 256.0])
    # 1/6 of a 64x32 texture's u and v: Γ = max(6/64, 6/32); at 256² texels with the same
    # 2:1 proportions (362x181): Γ scaled by sqrt(64·32 / 256²)
    np.testing.assert_allclose(ds, 1 / (6 / 32) * np.sqrt(256**2 / (64 * 32)))
    scale = render.shared_scale([db, ds], [rb.face_metrics.area_3d, rs.face_metrics.area_3d])
    # 8.5x apart: under a decade, a linear scale
    assert scale == (pytest.approx(ds[0]), pytest.approx(256.0), False)
    fb = render.metric_field(rb, "density", scale=scale, texels=256**2)
    fs = render.metric_field(rs, "density", scale=scale, texels=256**2)
    assert (fb.vmin, fb.vmax) == (fs.vmin, fs.vmax) == scale[:2]
    # on the shared scale the two layouts are the two ends of the colour map; each on its own
    # scale both would be the same middle colour
    np.testing.assert_allclose(fb.normalize(fb.values), [1.0, 1.0])
    np.testing.assert_allclose(fs.normalize(fs.values), [0.0, 0.0])
    own_b, own_s = render.metric_field(rb, "density"), render.metric_field(rs, "density")
    np.testing.assert_allclose(own_b.normalize(own_b.values), own_s.normalize(own_s.values))
    assert "at 256² texels" in fb.label


def test_rank_html_draws_every_layout_on_one_stated_scale(tmp_path, capsys):
    from sampeff.cli import main

    for name, s in (("full.obj", 1.0), ("small.obj", 1 / 6)):
        (tmp_path / name).write_text(
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
            f"vt 0 0\nvt {s} 0\nvt {s} {s}\nvt 0 {s}\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"
        )
    page = tmp_path / "rank.html"
    assert main(["rank", str(tmp_path / "full.obj"), str(tmp_path / "small.obj"), "-q",
                 "--html", str(page)]) == 0  # fmt: skip
    text = page.read_text()
    # 1024² texels: 1024 texels per unit on the full square, 1024 / 6 on the small one
    assert ("every layout at 1024x1024 texels (its own proportions kept), on one colour scale "
            "for all layouts (170.7 to 1024)") in text
    assert text.count("texel density</figcaption>") == 2


def test_a_uv_picture_is_not_taller_than_wide_and_keeps_the_assumed_size_mark():
    from sampeff.viz import render

    mesh = _square_layout(1.0)
    rep = sampeff.score(mesh, per_face=True)  # no image: 1024x1024 assumed
    fig = render.show_figure(mesh, rep, view="uv")
    w, h = fig.canvas.get_width_height()
    assert w == 1200 and h <= w
    axes = {a.get_label(): a for a in fig.axes}
    uv, hist = axes["uv:0"], axes["histogram"]
    assert hist.get_position().height < 0.4 * uv.get_position().height
    assert "1024×1024?" in uv.get_title()
    rep = sampeff.score(mesh, per_face=True, texture_size=(256, 256))
    assert "256×256  " in render.show_figure(mesh, rep, view="uv").axes[0].get_title()
