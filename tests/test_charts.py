import numpy as np
import pytest

from conftest import grid_mesh
import sampeff
from sampeff.charts import (
    chart_orientation, udim_tiles, uv_charts, uv_coverage, uv_outside_unit_mask, weld_by_value,
)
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


def test_chart_orientation_tie_breaks_by_area():
    mirrored, fold = chart_orientation(np.zeros(2, int), 1, np.array([1.0, -3.0]))
    assert mirrored.tolist() == [True] and fold.tolist() == [True, False]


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
