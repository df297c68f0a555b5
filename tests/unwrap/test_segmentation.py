"""Cutting charts into disks, on closed forms: a cube (its six faces, or the whole closed
surface) and an open cylinder, whose counts and seams are known exactly."""

import numpy as np
import pytest

from sampeff.unwrap._segment import (
    disk_charts,
    face_components,
    mesh_topology,
    path_cut_flags,
    uv_seam_length,
)

#: the cube's quads, counter-clockwise seen from outside; vertex i is (i & 1, i >> 1 & 1, i >> 2)
CUBE_QUADS = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]


def cube(side=1.0):
    """The closed cube: 8 vertices, 12 triangles (two per side, in the order of the quads)."""
    i = np.arange(8)
    vertices = side * np.stack([i & 1, i >> 1 & 1, i >> 2], axis=1).astype(np.float64)
    quads = np.array(CUBE_QUADS)
    faces = np.stack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], axis=1).reshape(-1, 3)
    return vertices, faces


def tube(n_around=8, rows=4, height=2.0):
    """An open cylinder of radius 1 (no caps) and its UV layout cut along phi = 0: the UV
    grid has a column more than the 3D one, so that the first column is also u = 1."""
    phi = 2 * np.pi * np.arange(n_around) / n_around
    z = height * np.arange(rows + 1) / rows
    zz, pp = np.meshgrid(z, phi, indexing="ij")
    vertices = np.stack([np.cos(pp), np.sin(pp), zz], -1).reshape(-1, 3)
    r, c = np.meshgrid(np.arange(rows), np.arange(n_around), indexing="ij")

    def cells(width, wrap):
        a = r * width + c
        b = r * width + ((c + 1) % width if wrap else c + 1)
        d, e = a + width, b + width
        return np.stack([np.stack([a, b, e], -1), np.stack([a, e, d], -1)], 2).reshape(-1, 3)

    uu, vv = np.meshgrid(np.arange(n_around + 1) / n_around, z / height)
    uv = np.stack([uu, vv], -1).reshape(-1, 2)
    return vertices, cells(n_around, True), uv, cells(n_around + 1, False)


def test_the_closed_cube_is_a_sphere_and_one_component():
    v, f = cube()
    t = mesh_topology(f)
    assert (t.n_vertices, t.n_edges, t.n_faces, t.euler) == (8, 18, 12, 2)
    assert (t.n_boundary_loops, t.n_nonmanifold_edges) == (0, 0)
    assert t.is_closed_sphere and not t.is_disk
    labels, n = face_components(f)
    assert n == 1 and labels.tolist() == [0] * 12
    # one side: two triangles, a disk
    side = mesh_topology(f[:2])
    assert (side.n_vertices, side.n_edges, side.euler, side.n_boundary_loops) == (4, 5, 1, 1)
    assert side.is_disk


def test_a_cube_with_split_sides_is_six_components():
    """Vertices split at the cube's edges (as files split them at normal seams): every side
    is a component of its own, numbered by its first face."""
    faces = (4 * np.arange(6)[:, None, None] + np.array([[0, 1, 2], [0, 2, 3]])).reshape(-1, 3)
    labels, n = face_components(faces)
    assert n == 6 and labels.tolist() == np.repeat(np.arange(6), 2).tolist()


def test_the_six_sides_of_a_cube_are_six_uncut_disks():
    v, f = cube()
    labels = np.repeat(np.arange(6), 2)
    result = disk_charts(v, f, labels)
    assert result.failed == [] and len(result.disks) == 6
    assert (result.n_path_cuts, result.n_disk_cuts) == (0, 0)
    for k, disk in enumerate(result.disks):
        assert disk.cut == "none"
        assert sorted(disk.faces.tolist()) == [2 * k, 2 * k + 1]
        assert sorted(disk.vertex_ids.tolist()) == sorted(CUBE_QUADS[k])
        # the local faces are the input faces, renumbered
        np.testing.assert_array_equal(disk.vertex_ids[disk.local_faces], f[disk.faces])
        assert mesh_topology(disk.local_faces).is_disk


def test_negative_labels_are_left_out():
    v, f = cube()
    labels = np.repeat(np.arange(6), 2)
    labels[:4] = -1
    result = disk_charts(v, f, labels)
    assert len(result.disks) == 4
    assert sorted(np.concatenate([d.faces for d in result.disks]).tolist()) == list(range(4, 12))


def test_the_closed_cube_is_cut_open_along_one_path():
    """One open path of k edges cuts the closed cube into a disk: its k - 1 inner vertices
    are doubled (V = 8 + k - 1, E = 18 + k, F = 12: V - E + F = 1)."""
    v, f = cube(side=2.0)
    flags = path_cut_flags(v, f)
    assert flags.shape == (12, 3) and flags.sum() % 2 == 0  # each cut edge on its two faces
    k = int(flags.sum()) // 2
    assert k >= 2
    result = disk_charts(v, f, np.zeros(12, dtype=int))
    (disk,) = result.disks
    assert disk.cut == "path" and result.n_path_cuts == 1 and result.failed == []
    t = mesh_topology(disk.local_faces)
    assert t.is_disk and (t.n_vertices, t.n_edges, t.n_faces) == (8 + k - 1, 18 + k, 12)
    assert sorted(disk.faces.tolist()) == list(range(12))
    assert set(disk.vertex_ids.tolist()) == set(range(8))
    np.testing.assert_array_equal(disk.vertex_ids[disk.local_faces], f[disk.faces])


@pytest.mark.parametrize("side", [1.0, 2.0])
def test_a_cube_with_a_uv_island_per_side_has_every_edge_a_seam(side):
    """Each side on its own UV square: the 12 edges of the cube are seams, the diagonals
    inside the sides are not; seam length 12 · side, exactly."""
    v, f = cube(side)
    uv_faces = (4 * np.arange(6)[:, None, None] + np.array([[0, 1, 2], [0, 2, 3]])).reshape(-1, 3)
    square = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
    uv = np.concatenate([square + [1.5 * k, 0] for k in range(6)])
    assert uv_seam_length(v, f, uv, uv_faces) == 12 * side
    # one UV corner per 3D vertex: no seam
    assert uv_seam_length(v, f, v[:, :2], f) == 0.0


def test_the_open_cylinder_is_cut_to_a_disk():
    """An annulus (Euler characteristic 0, two boundary loops) is cut along a path from one
    rim to the other: every vertex of the path is doubled, the faces stay."""
    n, rows = 8, 4
    v, f, _, _ = tube(n, rows)
    t = mesh_topology(f)
    assert (t.n_vertices, t.n_edges) == (n * (rows + 1), n * (3 * rows + 1))
    assert t.n_faces == 2 * n * rows
    assert (t.euler, t.n_boundary_loops) == (0, 2) and not t.is_disk
    result = disk_charts(v, f, np.zeros(len(f), dtype=int))
    (disk,) = result.disks
    assert disk.cut == "cut_to_disk" and result.n_disk_cuts == 1 and result.failed == []
    after = mesh_topology(disk.local_faces)
    assert after.is_disk and after.n_faces == len(f)
    np.testing.assert_array_equal(disk.vertex_ids[disk.local_faces], f[disk.faces])
    ids, count = np.unique(disk.vertex_ids, return_counts=True)
    assert ids.tolist() == list(range(len(v)))
    doubled = ids[count == 2]
    assert (count <= 2).all() and len(doubled) == after.n_vertices - len(v) >= 2
    assert (v[doubled, 2] == 0).any() and (v[doubled, 2] == 2.0).any()  # rim to rim


def test_the_cylinder_seam_is_its_height():
    """The tube's UVs are cut along phi = 0: the seam is the line of vertical edges there,
    4 edges of 0.5, the height; the rims are open boundaries, not seams."""
    v, f, uv, uv_faces = tube(8, 4, height=2.0)
    assert uv_seam_length(v, f, uv, uv_faces) == 2.0
