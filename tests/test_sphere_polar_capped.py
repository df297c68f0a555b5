"""Polar-capped maps (Sec. 4): the three variants, their transition angles and layouts."""

import numpy as np
import pytest
from scipy.optimize import brentq

from sampeff.stretch import singular_values, spectral_stretch
from sphere.evaluate import evaluate
from sphere.polar_capped import (
    CONFORMAL_THETA,
    HEX_MATRIX,
    K_HEX,
    optimal_transition,
    polar_capped,
    requirement_closed_form,
)


@pytest.mark.parametrize("variant", ["stretch-invariant", "conformal", "hexagonal"])
@pytest.mark.parametrize("theta", [0.55, np.pi / 4, 0.95])
def test_requirement_as_a_function_of_the_transition_angle(variant, theta):
    e = evaluate(polar_capped(variant, theta), density=24)
    assert e.M_components == pytest.approx(float(requirement_closed_form(variant, theta)), rel=1e-10)


def test_stretch_invariant_layout_and_isotropy():
    m = polar_capped("stretch-invariant")
    # caps 1/δ × 1/δ, band 4/δ × 1/δ: one 6:1 rectangle (Fig. 15)
    widths = [pl.piece.bounds[1] - pl.piece.bounds[0] for pl in m.placements]
    heights = [(pl.piece.bounds[3] - pl.piece.bounds[2]) * pl.scale for pl in m.placements]
    assert m.aspect == pytest.approx(6.0)
    assert np.ptp(heights) == pytest.approx(0.0, abs=1e-12)
    assert widths[1] * m.placements[1].scale / heights[1] == pytest.approx(4.0)
    assert [pl.scale for pl in m.placements] == pytest.approx([np.pi / 2, 2 * np.pi, np.pi / 2])
    e = evaluate(m, density=32)
    # Γ equalized across components (in texture units), so texel densities differ 4:1
    assert [c.gamma_max / s for c, s in zip(e.components, m.scales)] == pytest.approx([1, 1, 1])
    assert e.min_isotropy == pytest.approx(np.sqrt(2) / 2)  # at the 45° parallel of the band
    assert e.M_inf == pytest.approx(1.5 * np.pi**2) == e.M_components
    # orthogonal band, azimuthal caps: the λ1 bound gives the same worst case
    assert e.M_inf_bound == pytest.approx(e.M_inf)
    # Sec. 4.1 text: 54 % better than dual stereographic, 38 % than the cube, 25 % than lat/long
    assert [round(100 * (1 - e.M_inf / m_), 0) for m_ in (32, 24, 2 * np.pi**2)] == [54, 38, 25]
    icosahedron = 120 * np.sqrt(3) / (7 + 3 * np.sqrt(5))
    assert round(100 * (1 - e.M_inf / icosahedron), 1) == 2.4  # "a slight improvement (2.4%)"


def test_conformal_variant():
    assert np.degrees(CONFORMAL_THETA) == pytest.approx(47.8, abs=0.05)
    e = evaluate(polar_capped("conformal"), density=32)
    assert e.M_components == pytest.approx(2 * np.pi * (1 + np.log(16 / np.pi)))
    assert round(e.M_components / 2, 2) == 8.26  # the hemisphere's π(1 + ln(16/π))
    assert e.min_isotropy == pytest.approx(1.0)


def test_hexagonal_band_keeps_gamma_but_not_lambda1():
    band = polar_capped("hexagonal").components[1]
    lat = np.linspace(-np.pi / 4, np.pi / 4, 31)
    u = np.linspace(-0.5 / K_HEX, 0.5 / K_HEX, 31)
    uv = np.stack([u, lat / (2 * np.pi)], axis=1)
    jac = band.jacobian(uv)
    # Γ is the plane chart's 2π everywhere; λ1 is not (the bound is not preserved)
    np.testing.assert_allclose(spectral_stretch(jac), 2 * np.pi, rtol=1e-12)
    sig = singular_values(jac)
    assert (sig[:, 0] > 2 * np.pi * (1 + 1e-3)).all()
    # at the equator: λ1 = 2√2 π and isotropy 1/√3 (footnote 5: the worst is at the equator)
    eq = np.argmin(np.abs(lat))
    assert sig[eq, 0] == pytest.approx(2 * np.sqrt(2) * np.pi)
    iso = sig[:, 1] / sig[:, 0]
    assert iso[eq] == pytest.approx(1 / np.sqrt(3)) and iso.min() == pytest.approx(1 / np.sqrt(3))
    # Sec. 4.3 says compressing u "actually improves anisotropy" at the 45° parallel: with the
    # shear of V it does not: α(45°) = √6/4 ≈ 0.61 < the plane chart's √2/2 ≈ 0.71
    assert iso[0] == pytest.approx(np.sqrt(6) / 4)
    assert iso[0] < np.sqrt(2) / 2
    # a pure scaling of u by k would improve it: α = cos 45° · k = √(2/3)
    sig_scaled = singular_values(np.diag([2 * np.pi * np.cos(np.pi / 4) * K_HEX, 2 * np.pi, 0])[None, :, :2])
    assert sig_scaled[0, 1] / sig_scaled[0, 0] == pytest.approx(np.sqrt(2 / 3))
    # and compressing v instead, V' = [[1, 0], [k/2, k]], is worse still: (13 − √73)/(13 + √73)
    j45 = np.diag([2 * np.pi * np.cos(np.pi / 4), 2 * np.pi]) @ [[1, 0], [K_HEX / 2, K_HEX]]
    sv = singular_values(np.vstack([j45, [0, 0]])[None])
    assert (sv[0, 1] / sv[0, 0]) ** 2 == pytest.approx((13 - np.sqrt(73)) / (13 + np.sqrt(73)))
    assert sv[0, 1] / sv[0, 0] < iso[0]


def test_hexagonal_variant_figures():
    m = polar_capped("hexagonal")
    assert m.aspect == pytest.approx(2 + 4 / K_HEX)  # the band shrinks by k
    e = evaluate(m, density=32)
    assert e.M_inf == pytest.approx(1.5 * np.pi**2 * (2 / (3 * K_HEX) + 1 / 3))
    assert round(e.M_inf, 2) == 13.48
    # the λ1 bound doubles the band's share: caps π²/2, band (1/(4k)) (2√2π)² = 2π²/k
    assert e.M_components == pytest.approx(np.pi**2 / 2 + np.pi**2 / K_HEX)
    assert e.M_components_bound == pytest.approx(np.pi**2 / 2 + 2 * np.pi**2 / K_HEX)
    # same texture, bound densities: the packed bound is W H max λ1² = 2 M
    assert e.M_inf_bound == pytest.approx(2 * e.M_inf)


def test_hex_matrix_is_the_papers_sampling_matrix():
    np.testing.assert_allclose(HEX_MATRIX, [[2 * np.sqrt(3) / 3, np.sqrt(3) / 3], [0, 1]])
    assert np.linalg.det(HEX_MATRIX) == pytest.approx(K_HEX)


def test_optimal_transition_angles():
    # stretch-invariant: 45° both ways
    t, m = optimal_transition("stretch-invariant", "components")
    assert np.degrees(t) == pytest.approx(45.0, abs=1e-4) and m == pytest.approx(1.5 * np.pi**2)
    t, m = optimal_transition("stretch-invariant", "packed")
    assert np.degrees(t) == pytest.approx(45.0, abs=1e-4)
    # conformal: the paper's acos((1 − π/16)/(1 + π/16)) for the components ...
    t, m = optimal_transition("conformal", "components")
    assert t == pytest.approx(CONFORMAL_THETA, abs=1e-5)
    # ... but one rectangle is best where caps and band are equally tall: 2 tan(θ/2) = atanh(cos θ)
    t, m = optimal_transition("conformal", "packed")
    equal = brentq(lambda x: 2 * np.tan(x / 2) - np.arctanh(np.cos(x)), 0.5, 1.2)
    assert t == pytest.approx(equal, abs=1e-5)
    cap = 4 * np.tan(equal / 2)
    assert m == pytest.approx((2 * cap + 2 * np.pi) * cap, rel=1e-8)
    assert round(m, 2) == 16.53  # vs 17.42 packed at 47.8°
    # hexagonal: the components' optimum is π/(4k) = π√3/8 ≈ 38.97°, not the paper's 45° ...
    t, m = optimal_transition("hexagonal", "components")
    assert t == pytest.approx(np.pi / (4 * K_HEX), abs=1e-5)
    assert m == pytest.approx(np.pi**2 * (np.sqrt(3) - 3 / 8), rel=1e-8)
    assert round(m, 2) == 13.39
    # ... while one rectangle is best at 45°, where caps and band are equally tall: 13.48
    t, m = optimal_transition("hexagonal", "packed")
    assert np.degrees(t) == pytest.approx(45.0, abs=1e-4)
    assert m == pytest.approx(1.5 * np.pi**2 * (2 / (3 * K_HEX) + 1 / 3), rel=1e-8)


def test_invalid_arguments():
    with pytest.raises(ValueError, match="variant"):
        polar_capped("hexagon")
    with pytest.raises(ValueError, match="theta"):
        polar_capped("conformal", 1.6)
    with pytest.raises(ValueError, match="objective"):
        optimal_transition("conformal", "best")
