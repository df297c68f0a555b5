"""The spherical-map protocol on every catalog map: inverse, Jacobian, ownership, texture coordinates."""

import numpy as np
import pytest

from sphere.catalog import get_map, map_names
from sphere.maps import Disk, Rect, Sector, Triangles, pack_row, pack_strip

ALL = map_names()


def _interior_samples(comp, shrink=1e-6):
    """Quadrature points of the region (strictly inside), with their branches."""
    u0, u1, v0, v1 = comp.region.bounds
    pts, _, br = comp.region.quadrature(0.07 * max(u1 - u0, v1 - v0))
    return pts, br


@pytest.mark.parametrize("name", ALL)
def test_inverse_of_forward_is_identity_on_every_component(name):
    m = get_map(name)
    for comp in m.components:
        uv, br = _interior_samples(comp)
        back = comp.inverse(comp.forward(uv, br))
        np.testing.assert_allclose(back, uv, rtol=0, atol=1e-12, err_msg=f"{name}/{comp.name}")


@pytest.mark.parametrize("name", ALL)
def test_forward_lands_on_the_unit_sphere_and_keeps_orientation(name):
    m = get_map(name)
    for comp in m.components:
        uv, br = _interior_samples(comp)
        xyz = comp.forward(uv, br)
        np.testing.assert_allclose(np.linalg.norm(xyz, axis=1), 1.0, rtol=0, atol=1e-14)
        jac = comp.jacobian(uv, br)
        ok = np.isfinite(jac).all(axis=(1, 2))
        det = np.linalg.det(np.concatenate([jac, xyz[:, :, None]], axis=2))[ok]
        assert (det > 0).all(), f"{name}/{comp.name}: chart reverses orientation"
        assert comp.owns(xyz).all(), f"{name}/{comp.name}: does not own its own image"


@pytest.mark.parametrize("name", ALL)
def test_analytic_jacobian_matches_central_differences(name):
    m = get_map(name)
    step = 1e-6
    for comp in m.components:
        uv, br = _interior_samples(comp)
        jac = comp.jacobian(uv, br)
        fd = np.stack(
            [
                (comp.forward(uv + [step, 0], br) - comp.forward(uv - [step, 0], br)) / (2 * step),
                (comp.forward(uv + [0, step], br) - comp.forward(uv - [0, step], br)) / (2 * step),
            ],
            axis=2,
        )
        ok = np.isfinite(jac).all(axis=(1, 2))
        np.testing.assert_allclose(jac[ok], fd[ok], rtol=1e-6, atol=1e-7, err_msg=f"{name}/{comp.name}")


@pytest.mark.parametrize("name", ALL)
def test_texture_coordinates_round_trip(name):
    m = get_map(name)
    rng = np.random.default_rng(7)
    xyz = rng.normal(size=(4000, 3))
    xyz /= np.linalg.norm(xyz, axis=1, keepdims=True)
    tex, which = m.from_sphere(xyz)
    covered = which >= 0
    if name == "mercator":  # a band: exactly the points with |latitude| <= the cut-off
        lat = np.arcsin(xyz[:, 2])
        np.testing.assert_array_equal(covered, np.abs(lat) <= m.params["max_latitude"])
    else:
        assert covered.all()
    t = tex[covered]
    assert ((t >= 0) & (t <= 1)).all()
    back, _ = m.to_sphere(t)
    np.testing.assert_allclose(back, xyz[covered], rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ALL)
def test_texels_of_a_piece_map_back_to_the_same_texel(name):
    m = get_map(name)
    size = np.asarray(m.size)
    for k, pl in enumerate(m.placements):
        uv, _, _ = pl.piece.quadrature(0.1 * max(np.ptp(pl.piece.bounds[:2]), np.ptp(pl.piece.bounds[2:])))
        tex = pl.to_layout(uv) / size
        xyz, which = m.to_sphere(tex)
        assert (which == k).all()
        again, _ = m.from_sphere(xyz)
        np.testing.assert_allclose(again, tex, rtol=0, atol=1e-12, err_msg=f"{name} piece {k}")


@pytest.mark.parametrize("name", ALL)
def test_pieces_do_not_overlap_in_the_texture(name):
    m = get_map(name)
    size = np.asarray(m.size)
    s, t = np.meshgrid((np.arange(300) + 0.5) / 300, (np.arange(100) + 0.5) / 100)
    xy = np.stack([s.ravel(), t.ravel()], axis=1) * size
    hits = np.zeros(len(xy), dtype=int)
    for pl in m.placements:
        hits += pl.piece.contains(pl.from_layout(xy), tol=-1e-9)
    assert hits.max() <= 1


def test_region_quadratures_integrate_area_and_nodes_reach_the_boundary():
    for region in (Rect(-1, 2, 0, 0.5), Disk(0.7), Sector(0.3, 1.2, 0.5, 4.0),
                   Triangles([[[0, 0], [2, 0], [0, 1]], [[2, 0], [2, 1], [0, 1]]])):  # fmt: skip
        _, w, _ = region.quadrature(0.05)
        assert w.sum() == pytest.approx(region.area, rel=1e-12)
        pts, br = region.nodes(0.05)
        assert region.contains(pts).all()
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        np.testing.assert_allclose([lo[0], hi[0], lo[1], hi[1]], region.bounds, atol=2e-3)
    assert Disk(0.5).embedding_area == 1.0  # the paper's bounding square, 4 r²
    assert Triangles([[[0, 0], [1, 0], [0, 1]]]).embedding_area == 0.5  # triangular array


def test_sector_bounds_include_axis_extremes():
    # a sector of 270° centred on +v reaches r2 on both sides and below the apex
    s = Sector(1.0, 2.0, np.pi / 2 - 3 * np.pi / 4, np.pi / 2 + 3 * np.pi / 4)
    u0, u1, v0, v1 = s.bounds
    assert (u0, u1, v1) == pytest.approx((-2.0, 2.0, 2.0))
    assert v0 == pytest.approx(-2.0 * np.sqrt(2) / 2)


def test_triangles_reject_clockwise_patches():
    with pytest.raises(ValueError, match="counter-clockwise"):
        Triangles([[[0, 0], [0, 1], [1, 0]]])


def test_packings():
    pl, size = pack_row([(0, Rect(0, 1, 0, 1)), (1, Rect(0, 4, 0, 1))], [2.0, 0.5])
    assert size == (4.0, 2.0)
    assert pl[1].origin == (2.0, 0.75)  # centred vertically: (2 - 0.5) / 2
    s = np.sqrt(3) / 2
    tri = Triangles([[[0, 0], [1, 0], [0.5, s]]])
    pl, size = pack_strip([(0, tri)] * 5, [1.0], rows=1)
    assert size == pytest.approx((3.0, s))  # (m + 1) b / 2
    pl, size = pack_strip([(0, tri)] * 6, [1.0], rows=2)
    assert size == pytest.approx((2.0, 2 * s))


def test_unknown_map_and_bad_parameters():
    with pytest.raises(KeyError, match="unknown map 'nope'"):
        get_map("nope")
    with pytest.raises(ValueError, match="takes no parameter"):
        get_map("cube:30")
    with pytest.raises(ValueError, match="tangent parallel ρ in degrees"):
        get_map("conic:abc")
    with pytest.raises(ValueError, match="must be from 1 to 89 degrees"):
        get_map("conic:95")
    with pytest.raises(ValueError, match="empty parameter"):
        get_map("conic:")


def test_component_checks_speak_in_degrees():
    from sphere.conic import ConicCap
    from sphere.cylindrical import CylindricalBand
    from sphere.polar_capped import polar_capped

    with pytest.raises(ValueError, match=r"rho: .* from the pole .* got 114\.592°"):
        ConicCap(2.0)
    with pytest.raises(ValueError, match=r"latitudes: .* got -95°, 95°"):
        CylindricalBand("mercator", np.radians(-95), np.radians(95))
    with pytest.raises(ValueError, match=r"theta: .* got 100°"):
        polar_capped("hexagonal", np.radians(100))
    with pytest.raises(ValueError, match="Mercator band on the pole"):
        polar_capped("conformal", 1e-300)
