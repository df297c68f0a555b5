"""Tessellated spheres: structure, convergence to the analytic figures at the observed order, export."""

import os

import numpy as np
import pytest

import sampeff
from sampeff.io import load_mesh
from sampeff.jacobian import triangle_areas, uv_signed_area
from sphere.catalog import get_map, map_names
from sphere.evaluate import evaluate
from sphere.tessellate import (
    convergence,
    mesh_figures,
    tessellate,
    tessellate_adaptive,
    write_samples,
)


def _edge_counts(faces):
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return counts


@pytest.mark.parametrize("name", map_names())
def test_tessellation_is_a_closed_outward_sphere_with_packed_uvs(name):
    m = get_map(name)
    mesh = tessellate(m, 8)
    counts = _edge_counts(mesh.faces)
    chi = mesh.n_vertices - len(counts) + mesh.n_faces
    if name == "mercator":  # a band: an open cylinder
        assert chi == 0
    else:
        assert (counts == 2).all() and chi == 2
    np.testing.assert_allclose(np.linalg.norm(mesh.vertices, axis=1), 1.0, atol=1e-15)
    assert ((mesh.uv >= 0) & (mesh.uv <= 1)).all()
    assert (uv_signed_area(mesh.uv, mesh.uv_faces) > 0).all()  # counter-clockwise in UV
    p = mesh.vertices[mesh.faces]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert (np.einsum("ij,ij->i", normal, p.mean(axis=1)) > 0).all()  # outward
    assert mesh.textures[0].size == m.texture_size(512)


def test_texture_sizes_follow_the_packing():
    assert tessellate(get_map("polar-capped"), 4).textures[0].size == (3072, 512)  # 6:1
    assert tessellate(get_map("latlong"), 4).textures[0].size == (1024, 512)
    assert tessellate(get_map("cube"), 4).textures[0].size == (3072, 512)
    w, h = tessellate(get_map("polar-capped-hexagonal"), 4).textures[0].size
    assert h == 512 and w == round((2 + 2 * np.sqrt(3)) * 512)


def test_poles_are_vertices_and_seams_keep_separate_uvs():
    mesh = tessellate(get_map("latlong"), 8)
    north = np.flatnonzero(np.all(np.isclose(mesh.vertices, [0, 0, 1], atol=1e-15), axis=1))
    assert len(north) == 1  # one welded vertex ...
    corners = mesh.faces == north[0]
    assert len(np.unique(mesh.uv_faces[corners])) == 16  # ... with one UV per grid column
    # LDEA: both poles sit at the centre of the square, as two distinct vertices
    mesh = tessellate(get_map("ldea"), 8)
    centre = np.flatnonzero(np.all(np.isclose(mesh.uv, 0.5, atol=1e-15), axis=1))
    poles = np.unique(mesh.faces[np.isin(mesh.uv_faces, centre)])
    z = mesh.vertices[poles, 2]
    assert sorted(np.round(z[np.abs(z) > 0.999], 12).tolist()) == [-1.0, 1.0]


@pytest.mark.parametrize("name", ["latlong", "cube", "polar-capped-stretch-invariant"])
def test_converges_to_the_analytic_figures_at_second_order(name):
    m = get_map(name)
    ref = evaluate(m, 64)
    rows = convergence(m, (8, 16, 32), analytic=ref)
    for prev, row in zip(rows, rows[1:]):
        assert row.error_inf < prev.error_inf and row.error_2 < prev.error_2
        # doubling n divides the error by 4: observed order 2
        assert row.order_inf == pytest.approx(2.0, abs=0.15)
        assert row.order_2 == pytest.approx(2.0, abs=0.15)
    assert rows[-1].error_inf < 5e-3


def test_chords_are_short_so_lat_long_and_cube_converge_from_below():
    for name, exact in (("latlong", 2 * np.pi**2), ("cube", 24.0)):
        m = get_map(name)
        for n in (8, 16):
            assert mesh_figures(tessellate(m, n))["M_inf"] < exact


def test_hexagonal_band_converges_at_first_order_only():
    # the sheared band's piecewise-linear Γ exceeds 2π by O(h) along its rows
    m = get_map("polar-capped-hexagonal")
    ref = evaluate(m, 64)
    rows = convergence(m, (16, 32), analytic=ref)
    assert rows[1].order_inf == pytest.approx(1.0, abs=0.2)
    assert rows[0].M_inf > rows[1].M_inf > ref.M_inf  # from above
    assert rows[1].order_2 == pytest.approx(2.0, abs=0.2)  # the mean is still second order


def test_mesh_area_converges_to_the_sphere():
    areas = [mesh_figures(tessellate(get_map("cube"), n))["area"] for n in (8, 16)]
    e1, e2 = (4 * np.pi - a for a in areas)
    assert e1 > e2 > 0 and e1 / e2 == pytest.approx(4.0, rel=0.05)


def test_adaptive_reaches_the_accuracy_with_fewer_triangles():
    m = get_map("cube")
    ref = evaluate(m, 64)
    tol = 1e-3
    mesh = tessellate_adaptive(m, tol, analytic=ref)
    fig = mesh_figures(mesh)
    assert abs(fig["M_inf"] / ref.M_inf - 1) <= tol
    # the first uniform level that reaches tol
    for n in (8, 16, 32, 64, 128):
        uniform = tessellate(m, n)
        if abs(mesh_figures(uniform)["M_inf"] / ref.M_inf - 1) <= tol:
            break
    assert mesh.n_faces * 10 < uniform.n_faces
    # it refined only near the six face centres, where Γ is largest
    area = triangle_areas(mesh.vertices, mesh.faces)
    centre = mesh.vertices[mesh.faces].mean(axis=1)
    fine = area < area.max() / 16
    assert fine.any() and (np.abs(centre[fine]).max(axis=1) > 0.97).all()


def test_adaptive_l2_objective_reaches_its_tolerance():
    m = get_map("latlong")
    ref = evaluate(m, 32)
    mesh = tessellate_adaptive(m, 2e-3, objective="2", analytic=ref)
    assert abs(mesh_figures(mesh)["M_2"] / ref.M_2 - 1) <= 2e-3
    with pytest.raises(ValueError, match="objective"):
        tessellate_adaptive(m, 1e-3, objective="max")
    with pytest.raises(ValueError, match="infinite"):
        tessellate_adaptive(get_map("opengl"), 1e-3)


def test_sample_meshes_load_back_and_score_alike(tmp_path):
    rows = write_samples(tmp_path, samples=(("cube", 8), ("polar-capped", 8)), image_height=16)
    for r in rows:
        for key in ("obj", "png"):
            assert (tmp_path / r[key]).stat().st_size < 1_000_000
        assert not [p for p in os.listdir(tmp_path) if p.startswith(".")]
        mesh = tessellate(get_map(r["map"]), 8)
        loaded = load_mesh(tmp_path / r["obj"])
        np.testing.assert_array_equal(loaded.vertices, mesh.vertices)
        np.testing.assert_array_equal(loaded.uv, mesh.uv)
        np.testing.assert_array_equal(loaded.uv_faces, mesh.uv_faces)
        # the PNG gives the texture's size: 6:1 for both maps here
        assert loaded.textures[0].size == tuple(r["texture_size"]) == (96, 16)
        report = sampeff.score(tmp_path / r["obj"])
        assert report.scores.M_inf == pytest.approx(r["mesh_M_inf"], rel=1e-12)
        assert report.scores.M_inf == pytest.approx(r["analytic_M_inf"], rel=0.05)


def test_rejects_bad_levels():
    with pytest.raises(ValueError, match="level"):
        tessellate(get_map("cube"), 0)
