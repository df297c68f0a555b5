"""Statements of the paper's text checked against their own definitions (see sphere/README.md)."""

import numpy as np
import pytest

from sampeff.stretch import singular_values
from sphere.polar_capped import CONFORMAL_THETA, K_HEX, requirement_closed_form

M_SI = 1.5 * np.pi**2
M_CONF = float(requirement_closed_form("conformal", CONFORMAL_THETA))
M_HEX = 1.5 * np.pi**2 * (2 / (3 * K_HEX) + 1 / 3)


def test_tangent_frame_t2_as_printed_is_not_unit_length():
    # Sec. 2.2 prints T2 = ((Su·Su) Sv − (Su·Sv) Su) / ‖Su‖²; its length is τ/‖Su‖, not 1.
    # Dividing by ‖Su‖ τ instead gives the orthonormal frame that yields the printed K.
    rng = np.random.default_rng(2)
    su, sv = rng.normal(size=3), rng.normal(size=3)
    a, b, c = su @ su, su @ sv, sv @ sv
    tau = np.sqrt(a * c - b * b)
    printed = (a * sv - b * su) / a
    assert np.linalg.norm(printed) == pytest.approx(tau / np.sqrt(a))
    t1, t2 = su / np.sqrt(a), (a * sv - b * su) / (np.sqrt(a) * tau)
    assert np.linalg.norm(t2) == pytest.approx(1.0) and t1 @ t2 == pytest.approx(0.0, abs=1e-12)
    k = np.array([t1, t2]) @ np.stack([su, sv], axis=1)
    np.testing.assert_allclose(k, np.array([[a, b], [0, tau]]) / np.sqrt(a), atol=1e-12)


def test_sampling_densities_are_printed_as_areas_per_sample():
    # Sec. 2.1 defines d = 1/|det V| but prints d_rect = δ² and d_hex = (2√3/3) δ²: those are
    # |det V|, the area per sample; hexagonal sampling needs 1/k = 86.6 % of the samples
    delta = 0.3
    v_rect = np.eye(2) * delta
    v_hex = np.array([[np.sqrt(3) / 3, np.sqrt(3) / 3], [1, -1]]) * delta
    assert abs(np.linalg.det(v_rect)) == pytest.approx(delta**2)
    assert abs(np.linalg.det(v_hex)) == pytest.approx(K_HEX * delta**2)
    assert round(100 * (1 - 1 / K_HEX), 1) == 13.4  # "13.4% fewer samples"
    # both sample spacings give the same spectral radius π/δ: shortest lattice vector / |det V|
    short_hex = min(np.linalg.norm(v_hex @ n) for n in ([1, 0], [0, 1], [1, 1], [1, -1]))
    assert np.pi * short_hex / abs(np.linalg.det(v_hex)) == pytest.approx(np.pi / delta)


def test_savings_quoted_in_figure_1_caption():
    assert round(100 * (1 - M_HEX / 24)) == 44  # over the cube map
    assert round(100 * (1 - M_CONF / 32)) == 48  # over dual stereographic, conformal
    assert round(100 * (1 - 2 * np.pi**2 / 32)) == 38  # dual equidistant over dual stereographic


def test_conformal_increase_is_11_5_not_11_6_percent():
    # Sec. 4.2: "16.51, an 11.6% increase over the stretch-invariant polar-capped map"
    assert round(100 * (M_CONF / M_SI - 1), 1) == 11.5
    assert round(100 * (16.51 / 14.80 - 1), 1) == 11.6  # only from the rounded figures


def test_limit_claim_of_the_conclusion():
    # "no map ... can exceed its efficiency by more than 26%": the hexagonal limit 4π/k saves 26.5 %
    saving = 1 - (4 * np.pi / K_HEX) / M_SI
    assert round(100 * saving, 1) == 26.5


def test_isotropy_of_a_sheared_texel_lattice_is_one_over_root_three():
    # the "Optimal" row's 0.58: V = [[k, k/2], [0, 1]] applied to an isometry
    sig = singular_values(np.vstack([[[K_HEX, K_HEX / 2], [0, 1]], [[0, 0]]])[None])
    assert sig[0, 1] / sig[0, 0] == pytest.approx(1 / np.sqrt(3))
