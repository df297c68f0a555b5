"""Cylindrical projections: the rows of the paper's Figure 10 and the numbers of Sec. 3.2."""

import numpy as np
import pytest

from sampeff.stretch import singular_values, spectral_stretch
from sphere.cylindrical import (
    WEB_MERCATOR_LATITUDE,
    CylindricalBand,
    band_map,
    mercator,
    plane_chart,
    requirement_theta,
    v_of_latitude,
)
from sphere.evaluate import evaluate

THETA = np.linspace(-1.4, 1.4, 11)
C = np.cos(THETA)
TWO_PI = 2 * np.pi

#: Figure 10's rows: θ(v) inverted as v(θ), λ1(θ), λ2(θ), τ(θ)
FIGURE10 = {
    "plane": dict(v=THETA / TWO_PI, l1=np.full_like(C, TWO_PI), l2=TWO_PI * C, tau=4 * np.pi**2 * C),
    "equal_area": dict(v=np.sin(THETA), l1=np.maximum(1 / C, TWO_PI * C),
                       l2=np.minimum(1 / C, TWO_PI * C), tau=np.full_like(C, TWO_PI)),
    "mercator": dict(v=np.log((1 + np.sin(THETA)) / (1 - np.sin(THETA))) / (4 * np.pi),
                     l1=TWO_PI * C, l2=TWO_PI * C, tau=4 * np.pi**2 * C**2),
}  # fmt: skip


@pytest.mark.parametrize("kind", list(FIGURE10))
def test_figure10_rows(kind):
    row = FIGURE10[kind]
    np.testing.assert_allclose(v_of_latitude(kind, THETA), row["v"], rtol=1e-12, atol=1e-15)
    band = CylindricalBand(kind, -1.45, 1.45)
    uv = np.stack([np.linspace(-0.5, 0.5, len(THETA)), row["v"]], axis=1)
    jac = band.jacobian(uv)
    sig = singular_values(jac)
    np.testing.assert_allclose(sig[:, 0], row["l1"], rtol=1e-12)
    np.testing.assert_allclose(sig[:, 1], row["l2"], rtol=1e-12)
    np.testing.assert_allclose(sig[:, 0] * sig[:, 1], row["tau"], rtol=1e-12)
    # orthogonal parameterization: the exact lattice stretch is λ1 (Sec. 3.2)
    np.testing.assert_allclose(spectral_stretch(jac), sig[:, 0], rtol=1e-12)
    np.testing.assert_allclose(np.arcsin(band.forward(uv)[:, 2]), THETA, rtol=1e-12)


@pytest.mark.parametrize("kind", list(FIGURE10))
def test_figure10_requirement_from_the_equator(kind):
    for t in (0.3, 0.7, 1.1):
        e = evaluate(band_map(kind, 0.0, t), density=16)
        # M_S(θ) = v(θ) λ1*(θ)²: the table's formula; the text's v(θ) λ1*(θ) lacks the square
        assert e.M_components == pytest.approx(float(requirement_theta(kind, t)), rel=1e-10)
        l1_star = {"plane": TWO_PI, "mercator": TWO_PI}.get(kind, max(1 / np.cos(t), TWO_PI))
        assert e.M_components == pytest.approx(float(v_of_latitude(kind, t)) * l1_star**2)
        assert e.M_components != pytest.approx(float(v_of_latitude(kind, t)) * l1_star)


def test_section_3_2_numbers():
    # plane chart hemisphere 2π(π/2) ≈ 9.87, the same as the azimuthal equidistant
    assert round(float(requirement_theta("plane", np.pi / 2)), 2) == 9.87
    e = evaluate(band_map("plane", 0.0, np.pi / 2), density=16)
    assert e.M_inf == pytest.approx(np.pi**2)
    # isotropy of the plane chart at 45°: √2/2 ≈ 0.71
    band = CylindricalBand("plane", -1.5, 1.5)
    sig = singular_values(band.jacobian([[0.0, 1 / 8]]))
    assert sig[0, 1] / sig[0, 0] == pytest.approx(np.sqrt(2) / 2)
    # the equal-area map is isotropic only at acos(1/√(2π)) ≈ 66.5°
    t = np.arccos(1 / np.sqrt(TWO_PI))
    assert round(np.degrees(t), 1) == 66.5
    band = CylindricalBand("equal_area", -1.5, 1.5)
    sig = singular_values(band.jacobian([[0.1, np.sin(t)]]))
    assert sig[0, 1] / sig[0, 0] == pytest.approx(1.0)
    # and its sampling requirement is unbounded over the whole sphere
    assert np.isinf(evaluate(band_map("equal_area", -np.pi / 2, np.pi / 2), density=8).M_inf)


def test_mercator_cut_off():
    with pytest.raises(ValueError, match="unbounded domain"):
        CylindricalBand("mercator", 0.0, np.pi / 2)
    m = mercator()
    assert m.aspect == pytest.approx(1.0)  # Web Mercator: atan(sinh π) makes the map square
    assert np.degrees(WEB_MERCATOR_LATITUDE) == pytest.approx(85.0511, abs=1e-4)
    e = evaluate(m, density=16)
    assert e.M_inf == pytest.approx(4 * np.pi**2) and e.min_isotropy == pytest.approx(1.0)
    assert e.coverage == pytest.approx(np.sin(WEB_MERCATOR_LATITUDE), rel=1e-6)  # band area / 4π
    # a cut-off of φ gives M = 2 · 2π atanh(sin φ)
    e = evaluate(mercator(np.radians(60)), density=16)
    assert e.M_inf == pytest.approx(4 * np.pi * np.arctanh(np.sin(np.radians(60))))


def test_plane_chart_layout():
    m = plane_chart()
    assert m.aspect == 2.0 and m.texture_size(256) == (512, 256)
    with pytest.raises(ValueError, match="latitudes"):
        CylindricalBand("plane", 1.0, 0.5)
