"""Conic equidistant projection (Sec. 3.3, Figures 13-14)."""

import numpy as np
import pytest

from sampeff.stretch import singular_values
from sphere.conic import ConicCap, conic_equidistant, intrinsic_requirement
from sphere.evaluate import evaluate


def _hemisphere(rho, density=24):
    return evaluate(conic_equidistant(rho, dual=False), density=density)


def test_domain_radii_and_sector_angle():
    rho = np.pi / 4
    cap = ConicCap(rho)
    assert cap.region.r1 == pytest.approx(np.tan(rho) - rho)
    assert cap.region.r2 == pytest.approx(np.tan(rho) + np.pi / 2 - rho)
    assert cap.region.phi1 - cap.region.phi0 == pytest.approx(2 * np.pi * np.cos(rho))
    # the tangent parallel ρ is the arc of radius tan ρ, and it is mapped isometrically
    uv = np.tan(rho) * np.array([[0.0, 1.0]])
    assert np.arccos(cap.forward(uv)[0, 2]) == pytest.approx(rho)
    np.testing.assert_allclose(singular_values(cap.jacobian(uv)), [[1.0, 1.0]], rtol=1e-12)


@pytest.mark.parametrize("rho", [0.2, 0.6, 1.0, 1.4])
def test_stretch_invariant(rho):
    cap = ConicCap(rho)
    pts, _, _ = cap.region.quadrature(0.05)
    sig = singular_values(cap.jacobian(pts))
    np.testing.assert_allclose(sig[:, 0], 1.0, rtol=1e-12)  # λ1 = 1: radial isometry
    assert (sig[:, 1] <= 1 + 1e-12).all()  # sec ρ sin θ / r <= 1


@pytest.mark.parametrize("rho", [0.3, np.pi / 4, 1.2])
def test_intrinsic_area_requirement(rho):
    e = _hemisphere(rho)
    region = conic_equidistant(rho, dual=False).components[0].region
    assert region.area == pytest.approx(float(intrinsic_requirement(rho)), rel=1e-12)
    assert e.components[0].gamma_max == pytest.approx(1.0, rel=1e-12)


def test_section_3_3_numbers():
    # intrinsic area: best at ρ = 45° with π²√2/2 ≈ 6.98; limits 7.75 (azimuthal) and π² (plane)
    grid = np.linspace(0.01, np.pi / 2 - 0.01, 400)
    vals = intrinsic_requirement(grid)
    assert grid[np.argmin(vals)] == pytest.approx(np.pi / 4, abs=np.pi / 400)
    assert round(float(intrinsic_requirement(np.pi / 4)), 2) == 6.98
    assert round(float(intrinsic_requirement(1e-9)), 2) == round(np.pi**2 * np.pi / 4, 2) == 7.75
    assert intrinsic_requirement(np.pi / 2) == pytest.approx(np.pi**2)


def test_square_embedding_at_45_degrees_is_12_75_not_12_57():
    # the paper: "(2 r_s)² = 4(1 + π/4)² ≈ 12.57"; the formula gives 12.75 (digits transposed)
    r2 = ConicCap(np.pi / 4).region.r2
    assert (2 * r2) ** 2 == pytest.approx(4 * (1 + np.pi / 4) ** 2)
    assert round((2 * r2) ** 2, 2) == 12.75
    # the tight bounding rectangle of the 254.6° sector is smaller still: 2 r2 × r2(1 + cos(π - π cos ρ))
    e = _hemisphere(np.pi / 4)
    half = np.pi * np.cos(np.pi / 4)
    assert e.M_inf == pytest.approx(2 * r2 * r2 * (1 - np.cos(half)), rel=1e-12)


def test_figure14_no_tangent_parallel_beats_the_twin_minima():
    # with its rectangular embedding, no 0 < ρ < 90° improves on the azimuthal / plane chart π²
    for rho in np.radians([2, 15, 30, 45, 60, 75, 88]):
        assert _hemisphere(rho, density=16).M_inf > np.pi**2
    assert _hemisphere(np.radians(0.5), density=16).M_inf == pytest.approx(np.pi**2, rel=1e-4)
    assert _hemisphere(np.radians(89.9), density=16).M_inf == pytest.approx(np.pi**2, rel=1e-2)


def test_rejects_degenerate_cones():
    with pytest.raises(ValueError, match="rho"):
        ConicCap(0.0)
    with pytest.raises(ValueError, match="rho"):
        ConicCap(np.pi / 2)
