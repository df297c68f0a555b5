"""Gnomonic platonic sets, the equi-angular cube, the octahedral maps and the LDEA map."""

import numpy as np
import pytest

from sampeff.stretch import singular_values, spectral_stretch
from sphere.evaluate import evaluate, local_metrics
from sphere.ldea import LowDistortionEqualArea, concentric_disk, ldea_map
from sphere.octahedral import ConcentricOctahedral, Octahedral, concentric_octahedral_map, octahedral_map
from sphere.polyhedral import SOLIDS, equiangular_cube_map, gnomonic_set, solid_faces, surface_area

FACES = {"tetrahedron": (4, 3), "cube": (6, 4), "octahedron": (8, 3), "dodecahedron": (12, 5),
         "icosahedron": (20, 3)}  # fmt: skip


@pytest.mark.parametrize("solid", SOLIDS)
def test_solids_have_inradius_one_and_regular_faces(solid):
    normals, polys = solid_faces(solid)
    n_faces, n_corners = FACES[solid]
    assert len(polys) == n_faces and {len(p) for p in polys} == {n_corners}
    for n, p in zip(normals, polys):
        np.testing.assert_allclose(p @ n, 1.0, atol=1e-14)  # the face plane is tangent to the sphere
        edges = np.linalg.norm(p - np.roll(p, 1, axis=0), axis=1)
        np.testing.assert_allclose(edges, edges[0], rtol=1e-12)
        assert np.cross(p[1] - p[0], p[2] - p[1]) @ n > 0  # counter-clockwise from outside
    # the faces tile the sphere: the gnomonic set covers 4π (checked by the map's quadrature)
    e = evaluate(gnomonic_set(solid), density=16)
    assert e.area == pytest.approx(4 * np.pi, rel=1e-6)
    # requirement = surface area of the polyhedron; isotropy = inradius / circumradius
    assert e.M_components == pytest.approx(surface_area(solid), rel=1e-12)
    assert e.min_isotropy == pytest.approx(1 / np.linalg.norm(polys[0][0]), rel=1e-12)


def test_gnomonic_stretch_is_largest_at_the_tangent_point():
    m = gnomonic_set("cube")
    face = m.components[0]
    jac = face.jacobian([[0.0, 0.0], [0.5, 0.2], [1.0, 1.0]])
    sig = singular_values(jac)
    np.testing.assert_allclose(sig[0], [1.0, 1.0])
    r2 = np.array([0.0, 0.29, 2.0])
    np.testing.assert_allclose(sig[:, 0], 1 / np.sqrt(1 + r2))  # λ1 = cos θ
    np.testing.assert_allclose(sig[:, 1], 1 / (1 + r2))  # λ2 = cos² θ


def test_equiangular_cube_map():
    m = equiangular_cube_map()
    face = m.components[0]
    # constant stretch π/4 along the face's axes (the point of the equi-angular parameterization)
    t = np.linspace(-1, 1, 21)
    axis = np.stack([t, np.zeros_like(t)], axis=1)
    jac = face.jacobian(axis)
    np.testing.assert_allclose(np.linalg.norm(jac[:, :, 0], axis=1), np.pi / 4, rtol=1e-12)
    np.testing.assert_allclose(spectral_stretch(jac[10:11]), np.pi / 4)
    e = evaluate(m, density=32)
    assert e.M_inf == pytest.approx(24 * (np.pi / 4) ** 2, rel=1e-12)  # = 3π²/2, like polar-capped
    assert e.M_inf_bound > e.M_inf * 1.3  # λ1 is larger off the axes
    assert e.min_isotropy == pytest.approx(1 / np.sqrt(3), rel=1e-9)  # the cube corners


def test_octahedral_map_worst_case_closed_form():
    # on the diagonal of an outer triangle, at |u| = |v| = 2/3, p ∝ (1, 1, −1): the columns
    # (0, −1, −1) and (−1, 0, −1) are tangent, |p| = 1/√3, so a = c = 6, b = 3: Γ² = 27/6 = 9/2
    comp = Octahedral()
    jac = comp.jacobian([[2 / 3, 2 / 3]])
    g, l1, _ = local_metrics(jac)
    assert g[0] ** 2 == pytest.approx(4.5) and l1[0] ** 2 == pytest.approx(9.0)
    e = evaluate(octahedral_map(), density=48)
    assert e.M_inf == pytest.approx(4 * 4.5, rel=1e-9)  # the dense search finds no larger value
    assert e.M_inf_bound == pytest.approx(4 * 9.0, rel=1e-9)
    assert e.area == pytest.approx(4 * np.pi, rel=1e-6)


def test_ldea_worst_case_is_at_the_poles():
    comp = LowDistortionEqualArea()
    # along an axis at the pole: Lambert √2 radially, √2·2·(π/4) angularly, orthogonal
    jac = comp.jacobian([[0.0, 0.0]], 0)
    np.testing.assert_allclose(singular_values(jac), [[np.pi / np.sqrt(2), np.sqrt(2)]], rtol=1e-12)
    # along the diagonal at the pole the map is sheared: Γ = π/√2 still, λ1 much larger
    jd = comp.jacobian([[1e-9, 1e-9]], 0)
    g, l1, _ = local_metrics(jd)
    assert g[0] == pytest.approx(np.pi / np.sqrt(2), rel=1e-6)
    assert l1[0] ** 2 == pytest.approx(np.pi**2 / 2 + 1 + np.sqrt(np.pi**4 + 4) / 2, rel=1e-6)
    e = evaluate(ldea_map(), density=48)
    assert e.M_inf == pytest.approx(2 * np.pi**2, rel=1e-12)  # the paper's "about 19.7"
    assert e.M_inf_bound == pytest.approx(4 * l1[0] ** 2, rel=1e-6)
    assert round(e.min_isotropy, 2) == 0.29  # "about 0.29"
    # equal area: τ = π everywhere
    pts, _, br = comp.region.quadrature(0.1)
    sig = singular_values(comp.jacobian(pts, br))
    np.testing.assert_allclose(sig[:, 0] * sig[:, 1], np.pi, rtol=1e-12)


def test_concentric_map_is_shirley_chius():
    r, phi, _, _, _ = concentric_disk(np.array([[0.5, 0.25], [-0.2, 0.6], [-1.0, -1.0], [0.3, -0.9]]))
    np.testing.assert_allclose(r, [0.5, 0.6, 1.0, 0.9])
    np.testing.assert_allclose(phi, np.pi / 4 * np.array([0.5, 2 + 1 / 3, 5, 6 + 1 / 3]))
    # area-preserving up to π/4
    comp = LowDistortionEqualArea()
    assert comp.region.area == 4.0


def test_clarberg_is_ldea_under_a_unimodular_shear_of_each_octant():
    # Clarberg's inner triangle (0,0),(1,0),(0,1) composed with A = [[1, 1], [0, 1]] is LDEA's
    # octant (0,0),(1,0),(1,1): same radius u+v, same azimuth (π/2) v/(u+v).  An integer matrix of
    # determinant 1 maps the texel lattice onto itself, so Γ is identical and λ1 is not.
    rng = np.random.default_rng(5)
    uv = rng.uniform(0, 1, size=(400, 2))
    uv = uv[uv.sum(axis=1) < 1]
    a = np.array([[1.0, 1.0], [0.0, 1.0]])
    clar, ldea = ConcentricOctahedral(), LowDistortionEqualArea()
    np.testing.assert_allclose(clar.forward(uv, 0), ldea.forward(uv @ a.T, 0), atol=1e-15)
    jc, jl = clar.jacobian(uv, 0), ldea.jacobian(uv @ a.T, 0)
    np.testing.assert_allclose(jc, jl @ a, atol=1e-12)
    np.testing.assert_allclose(local_metrics(jc)[0], local_metrics(jl)[0], rtol=1e-12)
    assert not np.allclose(local_metrics(jc)[1], local_metrics(jl)[1])
    ec, el = evaluate(concentric_octahedral_map(), 48), evaluate(ldea_map(), 48)
    assert ec.M_inf == pytest.approx(el.M_inf) and ec.M_2 == pytest.approx(el.M_2, rel=1e-12)
    assert ec.M_inf_bound != pytest.approx(el.M_inf_bound)


def test_triangle_faces_pack_in_strips():
    m = gnomonic_set("icosahedron")
    assert m.layout == "strip" and len(m.placements) == 20
    m = gnomonic_set("dodecahedron")
    assert len(m.placements) == 60  # pentagons as fans of five triangles
    assert m.aspect <= 8
