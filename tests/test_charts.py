import numpy as np
import pytest

from conftest import grid_mesh
import sampeff
from sampeff.charts import chart_orientation, uv_charts, weld_by_value
from sampeff.domain import udim_tiles, uv_coverage, uv_outside_unit_mask
from sampeff.mesh import make_uvmesh


def two_islands():
    """A 2x1 grid (4 faces) whose right half is cut along x = 0.5 into its own UV island."""
    v = [[0.0, 0, 0], [0.5, 0, 0], [1, 0, 0], [0, 1, 0], [0.5, 1, 0], [1, 1, 0]]
    f = [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]]
    uv = [[0.0, 0], [0.4, 0], [0, 0.8], [0.4, 0.8],  # left island
          [0.5, 0], [0.9, 0], [0.5, 0.8], [0.9, 0.8]]  # right island (seam at x = 0.5)
    ft = [[0, 1, 3], [0, 3, 2], [4, 5, 7], [4, 7, 6]]
    return v, f, uv, ft


def test_seam_splits_charts():
    v, f, uv, ft = two_islands()
    ch = uv_charts(v, f, uv, ft)
    assert ch.n_charts == 2
    assert ch.labels.tolist() == [0, 0, 1, 1]
    assert not ch.mirrored.any() and not ch.foldover_mask.any()


def test_split_vertices_are_welded_by_value():
    # the same square, stored glTF-style: one vertex per corner (no shared indices)
    v, f, uv, ft = two_islands()
    v, uv = np.asarray(v), np.asarray(uv)
    corners_v = v[np.asarray(f)].reshape(-1, 3)
    corners_t = uv[np.asarray(ft)].reshape(-1, 2)
    idx = np.arange(12).reshape(4, 3)
    ch = uv_charts(corners_v, idx, corners_t, idx)
    assert ch.labels.tolist() == [0, 0, 1, 1]


def test_mirrored_chart_is_not_a_foldover_but_a_flipped_face_is():
    v, f, uv, ft = two_islands()
    uv = np.asarray(uv)
    uv[4:, 0] = 1.4 - uv[4:, 0]  # mirror the right island in u
    ch = uv_charts(v, f, uv, ft)
    assert ch.mirrored.tolist() == [False, True]
    assert not ch.foldover_mask.any()
    # now flip one face of a 3-face chart: a fold-over
    mesh = grid_mesh(3, 1)
    t = mesh.uv.copy()
    t[5] = [1 / 3, -0.5]  # pull a top corner below the bottom edge: two faces flip
    ch = uv_charts(mesh.vertices, mesh.faces, t, mesh.uv_faces)
    flipped = np.sign(sampeff.face_metrics(mesh.vertices, mesh.faces, t, mesh.uv_faces).uv_area) < 0
    assert flipped.sum() == 2
    np.testing.assert_array_equal(ch.foldover_mask, flipped)


def test_groups_keep_charts_apart():
    mesh = grid_mesh(2, 1)
    ch = uv_charts(mesh.vertices, mesh.faces, mesh.uv, mesh.uv_faces,
                   face_group=np.array([0, 1, 0, 1]))  # cell k = faces k and k + 2
    assert ch.n_charts == 2


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_chart_orientation_tie_breaks_by_area_then_unmirrored(backend):
    """Majority by face count, then by UV area, then the unmirrored orientation."""
    one = np.zeros(2, int)
    mirrored, fold = chart_orientation(one, 1, np.array([1.0, -3.0]), backend=backend)
    assert mirrored.tolist() == [True] and fold.tolist() == [True, False]
    mirrored, fold = chart_orientation(one, 1, np.array([-3.0, 1.0]), backend=backend)
    assert mirrored.tolist() == [True] and fold.tolist() == [False, True]
    for area in ([2.0, -2.0], [-2.0, 2.0]):  # a tie in both: not mirrored, whatever the order
        mirrored, fold = chart_orientation(one, 1, np.array(area), backend=backend)
        assert mirrored.tolist() == [False] and fold.tolist() == [a < 0 for a in area]
    mirrored, _ = chart_orientation(np.zeros(3, int), 1, np.array([-1.0, -1.0, 5.0]),
                                    backend=backend)  # fmt: skip
    assert mirrored.tolist() == [True]  # by count first: two small mirrored faces win


def test_weld_by_value():
    ids, n = weld_by_value([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0], [0.0, 0.0, -0.0], [0, 0, 0]])
    assert n == 2 and ids.tolist() == [0, 0, 1, 1]


def test_udim_tiles():
    uv = np.array([[0.1, 0.1], [0.9, 0.1], [0.5, 0.9]])
    ft = np.array([[0, 1, 2]])
    for du, dv, tile in [(0, 0, 1001), (3, 0, 1004), (1, 2, 1022)]:
        t, valid, _ = udim_tiles(uv + [du, dv], ft, np.array([0]))
        assert valid and t.tolist() == [tile]
    t, valid, bad = udim_tiles(uv + [0.5, 0], ft, np.array([0]))
    assert not valid and bad == 0
    t, valid, bad = udim_tiles(uv + [-1, 0], ft, np.array([0]))
    assert not valid


def test_outside_unit_mask():
    uv = np.array([[0.0, 0], [1, 1], [1.0000001, 0.5], [-0.1, 0]])
    assert uv_outside_unit_mask(uv, [[0, 1, 0], [0, 1, 2], [3, 0, 1]]).tolist() == [False, True, True]


def test_coverage_of_a_watertight_grid_is_exact_and_overlap_free():
    mesh = grid_mesh(7, 5)
    corners = mesh.uv[mesh.uv_faces]
    for res in (16, 64, 100):
        cov = uv_coverage(corners, res)
        assert cov.covered == 1.0 and cov.overlap == 0.0 and cov.multiplicity == 1.0
    half = corners * 0.5 + 0.25
    cov = uv_coverage(half, 64)
    assert cov.covered == pytest.approx(0.25) and cov.overlap == 0.0
    # wrapping: the same layout shifted by whole tiles covers the same pixels
    assert uv_coverage(half + [3.0, -2.0], 64) == cov
    # a layout shifted by half a tile wraps around the border and still covers a quarter
    assert uv_coverage(half + 0.5, 64).covered == pytest.approx(0.25)


def test_utilization_counts_overlaps_once():
    mesh = grid_mesh(4, 4)
    half = make_uvmesh(mesh.vertices, mesh.faces, mesh.uv * 0.5, mesh.uv_faces)
    r = sampeff.score(half, texture_size=(64, 64))
    assert r.scores.utilization == pytest.approx(0.25)
    # stack a second copy of the chart on the first: same texels used
    n = len(mesh.vertices)
    stacked = make_uvmesh(
        np.r_[mesh.vertices, mesh.vertices + [0, 0, 1]],
        np.r_[mesh.faces, mesh.faces + n], mesh.uv * 0.5, np.r_[mesh.uv_faces, mesh.uv_faces],
    )
    r = sampeff.score(stacked, texture_size=(64, 64))
    assert r.scores.utilization == pytest.approx(0.25)
    assert r.textures[0].overlap == 1.0
    assert r.defects["n_charts"] == 2


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_utilization_never_exceeds_one(backend):
    """A full layout with one more face on top: the exact UV area over the rasterized
    multiplicity overshoots 1 by the raster's error, and is capped at 1."""
    from sampeff.aggregate import domain_and_scene_scores
    from sampeff.stretch import face_metrics

    mesh = grid_mesh(4, 4)  # fills the unit square
    extra = np.array([[0.3, 0.3], [0.31, 0.3], [0.3, 0.3137]])
    n_uv = len(mesh.uv)
    full = make_uvmesh(
        np.r_[mesh.vertices, [[0, 0, 1], [0.01, 0, 1], [0, 0.0137, 1]]],
        np.r_[mesh.faces, [[len(mesh.vertices) + k for k in range(3)]]],
        np.r_[mesh.uv, extra], np.r_[mesh.uv_faces, [[n_uv, n_uv + 1, n_uv + 2]]],
    )
    r = sampeff.score(full, texture_size=(64, 64))
    assert 0 < r.textures[0].overlap < 0.01 and r.scores.utilization == 1.0
    m = face_metrics(full.vertices, full.faces, full.uv, full.uv_faces, (64, 64))
    uv_sum = float(np.abs(m.uv_area).sum())
    over = uv_sum / (64 * 64) / 1.00001  # a multiplicity that leaves the ratio above 1
    assert over > 1
    domains, scene = domain_and_scene_scores(m, None, 1, [64 * 64], [1.00001], backend=backend)
    assert domains[0].utilization == 1.0 and scene.utilization == 1.0
    domains, _ = domain_and_scene_scores(m, None, 1, [64 * 64], [float("nan")], backend=backend)
    assert np.isnan(domains[0].utilization)


# --- compiled paths against the numpy reference ------------------------------------------------


def seamed_split(n_triangles, seed=0):
    """A generated seamed mesh, and the same mesh stored one vertex per corner (glTF-style)."""
    from sampeff.perf.bench import seamed_mesh_arrays

    v, f, uv, ft = seamed_mesh_arrays(n_triangles, seed)
    idx = np.arange(3 * len(f)).reshape(-1, 3)
    return (v, f, uv, ft), (v[f].reshape(-1, 3), idx, uv[ft].reshape(-1, 2), idx)


def assert_same_charts(a, b):
    assert a.n_charts == b.n_charts
    for name in ("labels", "mirrored", "foldover_mask"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_compiled_weld_matches_numpy(rng):
    pts = rng.integers(0, 6, size=(4000, 3)).astype(float) - 2.0  # many duplicates
    pts[::7, 1] = -0.0
    for data in (pts, pts[:, :2], rng.random((3000, 2)), np.zeros((0, 3))):
        ref = weld_by_value(data, backend="numpy")
        fast = weld_by_value(data, backend="compiled")
        np.testing.assert_array_equal(fast[0], ref[0])
        assert fast[1] == ref[1]


@pytest.mark.parametrize("split", [False, True])
def test_compiled_charts_match_numpy_on_a_seamed_mesh(split):
    shared, corners = seamed_split(3000)
    v, f, uv, ft = corners if split else shared
    ref = uv_charts(v, f, uv, ft, backend="numpy")
    fast = uv_charts(v, f, uv, ft, backend="compiled")
    assert ref.n_charts == 4 and ref.mirrored.sum() == 1  # the generator's layout: 2x2, one mirrored
    assert_same_charts(fast, ref)
    # face groups keep charts apart, in both
    group = (np.arange(len(f)) // 7) % 3
    assert_same_charts(uv_charts(v, f, uv, ft, face_group=group, backend="compiled"),
                       uv_charts(v, f, uv, ft, face_group=group, backend="numpy"))  # fmt: skip


def test_compiled_charts_match_numpy_on_random_soups_and_fans(rng):
    # random triangles over few vertices: non-manifold edges, repeated corners, huge buckets
    for n_v, n_f in ((6, 400), (40, 300), (300, 600)):
        v = rng.integers(0, 3, size=(n_v, 3)).astype(float)  # duplicates to weld
        uv = rng.integers(0, 2, size=(n_v, 2)).astype(float)
        f = rng.integers(0, n_v, size=(n_f, 3))
        ft = rng.integers(0, n_v, size=(n_f, 3))
        group = rng.integers(0, 2, size=n_f)
        for g in (None, group):
            assert_same_charts(uv_charts(v, f, uv, ft, face_group=g, backend="compiled"),
                               uv_charts(v, f, uv, ft, face_group=g, backend="numpy"))  # fmt: skip
    # a fan of 300 faces around one apex (a bucket past the pairwise limit), cut in two
    k = 300
    ring = np.c_[np.cos(np.arange(k) * 2 * np.pi / k), np.sin(np.arange(k) * 2 * np.pi / k), 0 * np.arange(k)]
    v = np.r_[[[0.0, 0, 1]], ring]
    f = np.c_[np.zeros(k, int), 1 + np.arange(k), 1 + (np.arange(k) + 1) % k]
    uv = np.r_[[[0.5, 0.5]], 0.5 + 0.4 * ring[:, :2], [[0.5, 0.5]]]
    ft = f.copy()
    ft[k // 2 :, 0] = len(uv) - 1  # a second apex UV: a seam through the apex only
    for a, b in ((f, ft), (f, f)):
        assert_same_charts(uv_charts(v, a, uv, b, backend="compiled"),
                           uv_charts(v, a, uv, b, backend="numpy"))  # fmt: skip


def test_charts_on_threads_are_those_of_one_thread_and_of_numpy(rng, monkeypatch):
    """The vertices cut in ranges, one per thread, joined at once in one union-find: the
    same labels (and work that stays linear) whatever the thread count."""
    from sampeff import _native
    from sampeff._chartsnb import chart_components as compiled_components

    monkeypatch.setattr(_native, "_MIN_PER_THREAD", 7)
    shared, corners = seamed_split(3000)
    # soups over few vertices: non-manifold edges, buckets past the pairwise limit, charts
    # joined across the ranges of several threads
    v = rng.integers(0, 3, size=(40, 3)).astype(float)
    soup = (v, rng.integers(0, 40, size=(600, 3)), rng.integers(0, 2, size=(40, 2)) * 1.0,
            rng.integers(0, 40, size=(600, 3)))  # fmt: skip
    for mesh in (shared, corners, soup):
        mv, f, uv, ft = mesh
        for group in (None, (np.arange(len(f)) // 7) % 3):
            ref = uv_charts(mv, f, uv, ft, face_group=group, backend="numpy")
            vid, n_v = weld_by_value(mv, backend="compiled")
            runs = []
            for threads in (1, 2, 5):
                work = np.zeros(3, dtype=np.int64)
                labels, n = compiled_components(vid, n_v, uv, f, ft, group, work=work,
                                                n_threads=threads)  # fmt: skip
                runs.append(labels)
                assert n == ref.n_charts
                # pair tests and sort comparisons are the same work; the finds stay few
                assert work[2] <= 4 * len(f)
            for labels in runs:
                np.testing.assert_array_equal(labels, ref.labels)
            monkeypatch.setenv("SAMPEFF_THREADS", "5")
            assert_same_charts(uv_charts(mv, f, uv, ft, face_group=group, backend="compiled"),
                               ref)  # fmt: skip
            monkeypatch.delenv("SAMPEFF_THREADS")


def test_compiled_orientation_and_outside_match_numpy(rng):
    labels = rng.integers(0, 20, size=2000)
    area = rng.normal(size=2000)
    area[::9] = 0.0
    area[labels == 3] = np.abs(area[labels == 3])
    ref = chart_orientation(labels, 20, area, backend="numpy")
    fast = chart_orientation(labels, 20, area, backend="compiled")
    for a, b in zip(fast, ref):
        np.testing.assert_array_equal(a, b)
    uv = rng.uniform(-0.2, 1.2, size=(500, 2))
    ft = rng.integers(0, 500, size=(900, 3))
    np.testing.assert_array_equal(uv_outside_unit_mask(uv, ft, backend="compiled"),
                                  uv_outside_unit_mask(uv, ft, backend="numpy"))  # fmt: skip


@pytest.mark.parametrize("mode, shift", [("unit", (0.0, 0.0)), ("unit", (0.37, -2.6)),
                                         ("udim", (3.0, 1.0)), ("bbox", (0.2, 0.1))])
def test_compiled_coverage_matches_numpy(rng, mode, shift):
    from sampeff.domain import domain_coverage

    (_, _, uv, ft), _ = seamed_split(3000)
    uv = uv * (0.9 if mode != "bbox" else 0.3) + shift
    # a second copy of a few faces on top: overlaps; and one zero-area face
    ft = np.r_[ft, ft[:40], [[0, 0, 1]]]
    ids = np.arange(len(ft))
    tile = 1014 if mode == "udim" else None
    for res, cap in ((512, 60_000_000), (300, 60_000_000), (512, 20_000)):  # the last one coarsens
        a = domain_coverage(uv, ft, ids, mode, tile, res, max_candidates=cap, backend="compiled")
        b = domain_coverage(uv, ft, ids, mode, tile, res, max_candidates=cap, backend="numpy")
        assert a[0] == b[0]
        np.testing.assert_array_equal(a[1], b[1])
    assert b[0].resolution < 512 and a[0].overlap > 0


def test_big_and_small_triangles_rasterize_alike_and_watertight(monkeypatch):
    import sampeff.domain as charts

    coarse = grid_mesh(1, 2)  # two big cells on the left half
    fine = grid_mesh(32, 64)  # many small ones on the right half
    corners = np.concatenate([
        coarse.uv[coarse.uv_faces] * [0.5, 1.0],
        fine.uv[fine.uv_faces] * [0.5, 1.0] + [0.5, 0.0],
    ])  # fmt: skip
    by_face = uv_coverage(corners, 256)
    monkeypatch.setattr(charts, "_BIG_FACE", 10**18)  # every triangle through the chunks
    gathered = uv_coverage(corners, 256)
    assert by_face == gathered
    assert by_face.covered == 1.0 and by_face.overlap == 0.0 and by_face.multiplicity == 1.0


def test_a_big_triangle_is_rasterized_in_bounded_blocks(monkeypatch):
    """One triangle's pixel block was one array: a triangle over many tiles took gigabytes.
    In blocks of any size it counts the same pixels."""
    import sampeff.domain as charts

    corners = np.array([[[0.1, 0.2], [7.3, 0.9], [0.4, 5.6]], [[0.0, 0.0], [0.5, 0.0], [0, 0.5]]])
    whole = uv_coverage(corners, 64)
    for chunk in (1000, 37, 1):  # blocks of rows, of part of a row, of one pixel
        monkeypatch.setattr(charts, "_RASTER_CHUNK", chunk)
        assert uv_coverage(corners, 64) == whole
    # every pixel covered, each as often as the triangles' UV area in tiles: 19.335 + 0.125
    assert whole.resolution == 64 and whole.covered == 1.0
    assert whole.multiplicity == pytest.approx((7.2 * 5.4 - 0.7 * 0.3) / 2 + 0.125, rel=2e-3)


def test_few_faces_wrapping_over_many_tiles_keep_the_asked_grid():
    """200 faces whose UVs wrap over 100 tiles: 5e7 pixel tests, too many for numpy's grid
    (it would coarsen), so they are rasterized compiled on the grid asked for, and the
    report says which grid it used."""
    mesh = grid_mesh(10, 10)
    wrapped = make_uvmesh(mesh.vertices, mesh.faces, mesh.uv * 10.0, mesh.uv_faces)
    r = sampeff.score(wrapped, texture_size=(64, 64), domain="unit")
    tex = r.textures[0]
    assert tex.coverage_grid == 512 and r.to_dict()["textures"][0]["coverage_grid"] == 512
    assert tex.scores.utilization == pytest.approx(1.0) and tex.overlap == pytest.approx(1.0)
    small = sampeff.score(mesh, texture_size=(64, 64), coverage_resolution=128)
    assert small.textures[0].coverage_grid == 128
    assert sampeff.score(mesh, coverage_resolution=0).textures[0].coverage_grid is None


def test_a_coarser_grid_says_why_from_the_case_that_applies(tmp_path, capsys):
    """800 triangles each over the whole texture, UVs all in [0, 1]: 2.1e8 pixel tests at
    512², beyond the budget, so the grid is halved once (numpy's own rule would have gone
    to 16²); the note says the UVs lie in one tile, not that they wrap.  The same faces
    shifted over 3 tiles say they wrap."""
    from sampeff.cli import main

    n = 800
    lines = ["v 0 0 0", "v 1 0 0", "v 0 1 0", "vt 0 0", "vt 1 0", "vt 0 1"]
    lines += [f"v {k} 0 1\nv {k + 1} 0 1\nv {k} 1 1" for k in range(n)]
    lines += [f"f {3 * k + 4}/1 {3 * k + 5}/2 {3 * k + 6}/3" for k in range(n)]
    path = tmp_path / "stack.obj"
    path.write_text("\n".join(lines) + "\n")
    rep = sampeff.score(sampeff.load(path), texture_size=(64, 64))
    tex = rep.textures[0]
    assert rep.defects["n_uv_outside_unit"] == 0 and tex.coverage_grid == 256
    assert tex.overlap == 1.0 and tex.scores.utilization == pytest.approx(0.5, abs=0.01)
    assert tex.coverage_reason.startswith("its UVs lie in one tile, but the bounding boxes")
    assert "2.1e+08 pixel tests on the 512² grid" in tex.coverage_reason
    assert rep.to_dict()["textures"][0]["coverage_reason"] == tex.coverage_reason
    assert main(["score", str(path), "--texture-size", "64x64"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "measured on a 256² grid, not 512², because its UVs lie in one tile" in out
    assert "wrap" not in out
    wide = sampeff.load(path)
    shifted = wide.uv + [2.0, 0.0]
    shifted[0] = [0.0, 0.0]  # the corners span [0, 3): three tiles
    rep = sampeff.score(sampeff.make_uvmesh(wide.vertices, wide.faces, shifted, wide.uv_faces))
    assert rep.textures[0].coverage_reason.startswith("its UVs span 3x1 tiles, which wrap")
    assert sampeff.score(sampeff.load(path), coverage_resolution=128).textures[0].coverage_reason \
        is None  # 128² fits the budget: measured as asked


def test_compiled_coverage_gives_up_on_triangles_over_billions_of_tiles():
    """The compiled rasterizer counted its tests in int64 (a triangle over 10^9 tiles wraps
    it) and had no give-up at 16x16: it ran for ever.  Now both say 'not measured'."""
    from sampeff.domain import domain_coverage

    uv = np.array([[0.0, 0], [1e9, 1], [0, -1e9]])
    faces = np.zeros((2, 3), dtype=np.int64) + [0, 1, 2]
    for backend in ("numpy", "compiled"):
        cov, _ = domain_coverage(uv, faces, None, "unit", None, 512, backend=backend)
        assert cov.resolution == 0 and np.isnan(cov.covered) and np.isnan(cov.overlap)


@pytest.mark.parametrize("mode, shift", [("unit", (0.0, 0.0)), ("bbox", (0.2, 0.1)),
                                         ("udim", (3.0, 1.0))])  # fmt: skip
def test_threaded_coverage_is_bit_identical_to_one_thread(rng, monkeypatch, mode, shift):
    """The coverage loops on 1, 2 and 5 threads (blocks of 64 faces, so that a small mesh
    really splits): the same hit counts, pixel-test counts, corner bounds and outside mask,
    and the numpy reference's coverage."""
    from sampeff import _chartsnb, _native
    from sampeff.domain import domain_coverage

    (_, _, uv, ft), _ = seamed_split(3000)
    uv = uv * (0.9 if mode != "bbox" else 0.3) + shift
    ft = np.r_[ft, ft[:40], [[0, 0, 1]]]  # overlaps, and a zero-area face
    ids = np.arange(len(ft))[::-1].copy()  # faces in another order: the same pixels
    tile = 1014 if mode == "udim" else None
    speculative = _chartsnb.SPECULATIVE_TESTS
    monkeypatch.setattr(_native, "_MIN_PER_THREAD", 7)
    monkeypatch.setattr(_native, "BLOCK", 64)
    runs = []
    for threads in ("1", "2", "5"):
        monkeypatch.setenv("SAMPEFF_THREADS", threads)
        run = []
        # the second cap coarsens; a first pass that stops rasterizing early, then the same
        for res, cap, first in ((512, 60_000_000, None), (512, 20_000, None),
                                (512, 60_000_000, 500)):  # fmt: skip
            if first is not None:
                monkeypatch.setattr(_chartsnb, "SPECULATIVE_TESTS", first)
            cov, extent = domain_coverage(uv, ft, ids, mode, tile, res, max_candidates=cap,
                                          backend="compiled")  # fmt: skip
            hits, got_res = _chartsnb.coverage_hits(uv, ft, ids, np.zeros(2), np.ones(2), res,
                                                    cap)  # fmt: skip
            run += [np.array([*cov, *extent]), hits, np.array([got_res])]
        monkeypatch.setattr(_chartsnb, "SPECULATIVE_TESTS", speculative)
        has = np.empty(len(ft), dtype=np.uint8)
        tests = _chartsnb._candidate_tests(uv, ft, ids, False, np.zeros(2), np.ones(2), 512,
                                           has)  # fmt: skip
        run += [np.array([tests]), has, *_chartsnb.corner_bounds(uv, ft, ids),
                _chartsnb.outside_unit(uv, ft)]  # fmt: skip
        runs.append(run)
    for other in runs[1:]:
        for a, b in zip(runs[0], other, strict=True):
            assert a.tobytes() == b.tobytes()
    for a, b in zip(runs[0][:3], runs[0][6:9], strict=True):  # rasterized in a second pass
        assert a.tobytes() == b.tobytes()
    for res, cap in ((512, 60_000_000), (512, 20_000)):  # the numpy reference
        want = domain_coverage(uv, ft, ids, mode, tile, res, max_candidates=cap, backend="numpy")
        got = domain_coverage(uv, ft, ids, mode, tile, res, max_candidates=cap,
                              backend="compiled")  # fmt: skip
        assert got[0] == want[0]
        np.testing.assert_array_equal(got[1], want[1])
    corners = uv[ft[ids]].reshape(-1, 2)
    np.testing.assert_array_equal(runs[0][-3], corners.min(axis=0))
    np.testing.assert_array_equal(runs[0][-2], corners.max(axis=0))
    np.testing.assert_array_equal(runs[0][-1], uv_outside_unit_mask(uv, ft, backend="numpy"))
    # the pixel tests: the faces' bounding boxes of pixel centres, counted one by one
    p = uv[ft] * 512
    lo = np.floor(p.min(axis=1) - 0.5) + 1
    hi = np.floor(p.max(axis=1) - 0.5)
    span = np.clip(hi - lo + 1, 0, None)
    assert runs[0][-5][0] == (span[:, 0] * span[:, 1]).sum()
    np.testing.assert_array_equal(runs[0][-4], (span > 0).all(axis=1)[ids])


def test_compiled_udim_tiles_match_numpy(rng, monkeypatch):
    """Faces in tiles, on their borders (within and past the tolerance), outside u 0..10 or
    below v 0, and charts across tiles: the same tiles, verdict and first straddling chart
    on 1 and 3 threads as in numpy."""
    from sampeff import _native

    n = 3000
    base = np.c_[rng.integers(-1, 11, n), rng.integers(-1, 4, n)].astype(np.float64)
    uv = (base[:, None, :] + rng.uniform(0, 1, size=(n, 3, 2))).reshape(-1, 2)
    uv[::7] = np.round(uv[::7])  # corners on tile borders
    uv[1::13] += rng.choice([-1e-7, 1e-7, -1e-5], size=(len(uv[1::13]), 1))
    ft = np.arange(3 * n).reshape(-1, 3)
    inside = np.flatnonzero((base[:, 0] >= 0) & (base[:, 0] <= 9) & (base[:, 1] >= 0))
    monkeypatch.setattr(_native, "_MIN_PER_THREAD", 7)
    for labels in (np.arange(n) // 5, np.arange(n)):
        for faces in (ft, ft[inside]):
            lab = labels[: len(faces)]
            want = udim_tiles(uv, faces, lab, backend="numpy")
            for threads in ("1", "3"):
                monkeypatch.setenv("SAMPEFF_THREADS", threads)
                got = udim_tiles(uv, faces, lab, backend="compiled")
                np.testing.assert_array_equal(got[0], want[0])
                assert got[1:] == want[1:]
    # each face's tile is that of its centroid
    tiles = udim_tiles(uv, ft[inside], np.arange(len(inside)), backend="compiled")[0]
    np.testing.assert_array_equal(tiles, 1001 + np.floor(uv[ft[inside]].mean(axis=1)) @ [1, 10])


@pytest.mark.parametrize("span", [4, 10**6, 2 * 10**18])
def test_texture_domains_are_numbered_as_the_sorted_rows(rng, span):
    """(texture, tile) rows numbered by texture, then tile, as np.unique(rows, axis=0):
    tiles in a short range (counted), far apart (sorted) and past int64 products."""
    from sampeff.domain import _face_domains

    n = 5000
    tex = rng.integers(0, 3, n).astype(np.int32)
    tiles = 1001 + rng.choice(rng.integers(0, span, 6), n)
    keys, face_domain = _face_domains(tex, 3, tiles)
    want_keys, want = np.unique(np.c_[tex.astype(np.int64), tiles], axis=0, return_inverse=True)
    np.testing.assert_array_equal(keys, want_keys)
    np.testing.assert_array_equal(face_domain, want.ravel())
    assert keys.dtype == np.int64 and face_domain.dtype == np.int64
