"""Azimuthal projections: every row of the paper's Figure 6, and the numbers of Sec. 3.1."""

import numpy as np
import pytest

from sampeff.stretch import singular_values, spectral_stretch
from sphere.azimuthal import (
    KINDS,
    AzimuthalCap,
    azimuthal_cap,
    azimuthal_map,
    paper_inverse,
    r_of_theta,
    requirement_theta,
    singular_values_theta,
)
from sphere.evaluate import evaluate

THETA = np.linspace(0.05, np.pi / 2 - 0.05, 9)
SINC = np.sin(THETA) / THETA
C = np.cos(THETA)

#: Figure 6's rows λ1(θ), λ2(θ), α(θ), τ(θ) and r(θ), written out from the table
FIGURE6 = {
    "equidistant": dict(l1=np.full_like(THETA, np.pi / 2), l2=np.pi / 2 * SINC, alpha=SINC,
                        tau=(np.pi / 2) ** 2 * SINC, r=2 * THETA / np.pi),
    "gnomonic": dict(l1=C, l2=C**2, alpha=C, tau=C**3, r=np.tan(THETA)),
    "stereographic": dict(l1=1 + C, l2=1 + C, alpha=np.ones_like(C), tau=(1 + C) ** 2,
                          r=np.tan(THETA / 2)),
    "lambert": dict(l1=2 / np.sqrt(1 + C), l2=np.sqrt(1 + C), alpha=(1 + C) / 2,
                    tau=np.full_like(C, 2.0), r=np.sqrt(1 - C)),
}  # fmt: skip


def _jacobian_on_ray(kind, phi=0.7):
    cap = AzimuthalCap(kind, np.pi / 2 if kind != "gnomonic" else 1.5)
    r = FIGURE6[kind]["r"]
    uv = r[:, None] * [np.cos(phi), np.sin(phi)]
    return cap, uv, cap.jacobian(uv)


@pytest.mark.parametrize("kind", KINDS)
def test_figure6_singular_values_isotropy_and_area_element(kind):
    _, _, jac = _jacobian_on_ray(kind)
    sig = singular_values(jac)
    row = FIGURE6[kind]
    np.testing.assert_allclose(sig[:, 0], row["l1"], rtol=1e-12)
    np.testing.assert_allclose(sig[:, 1], row["l2"], rtol=1e-12)
    np.testing.assert_allclose(sig[:, 1] / sig[:, 0], row["alpha"], rtol=1e-12)
    np.testing.assert_allclose(sig[:, 0] * sig[:, 1], row["tau"], rtol=1e-12)
    l1, l2 = singular_values_theta(kind, THETA)
    np.testing.assert_allclose(l1, row["l1"], rtol=1e-14)
    np.testing.assert_allclose(l2, row["l2"], rtol=1e-14)


@pytest.mark.parametrize("kind", KINDS)
def test_figure6_r_of_theta_and_forward_angle(kind):
    # (√(1 − cos θ) as printed cancels near the pole; r_of_theta uses √2 sin(θ/2))
    np.testing.assert_allclose(r_of_theta(kind, THETA), FIGURE6[kind]["r"], rtol=1e-12)
    cap, uv, _ = _jacobian_on_ray(kind)
    np.testing.assert_allclose(np.arccos(cap.forward(uv)[:, 2]), THETA, rtol=1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_figure6_inverse_map_rows(kind):
    rng = np.random.default_rng(3)
    xyz = rng.normal(size=(500, 3))
    xyz[:, 2] = np.abs(xyz[:, 2]) + 0.1  # the open upper hemisphere
    xyz /= np.linalg.norm(xyz, axis=1, keepdims=True)
    cap = AzimuthalCap(kind, 1.5)
    np.testing.assert_allclose(cap.inverse(xyz), paper_inverse(kind, xyz), rtol=1e-11, atol=1e-13)


@pytest.mark.parametrize("kind", KINDS)
def test_max_stretch_over_a_circle_is_the_larger_singular_value(kind):
    # Sec. 3.1: over D_r, Γ is largest at (r, 0) (and (0, r)), where it equals λ1(r)
    cap = AzimuthalCap(kind, 1.2)
    phi = np.linspace(0, 2 * np.pi, 721)
    for r in r_of_theta(kind, np.array([0.3, 0.8, 1.1])):
        uv = r * np.stack([np.cos(phi), np.sin(phi)], axis=1)
        jac = cap.jacobian(uv)
        gamma, l1 = spectral_stretch(jac), singular_values(jac)[:, 0]
        assert gamma[0] == pytest.approx(l1[0], rel=1e-12)
        assert gamma.max() == pytest.approx(l1[0], rel=1e-12)
        assert (gamma <= l1 * (1 + 1e-12)).all()


@pytest.mark.parametrize("kind", KINDS)
def test_figure6_requirement_of_a_cap(kind):
    thetas = [0.3, 0.8, 1.2] + ([np.pi / 2] if kind != "gnomonic" else [])
    for t in thetas:
        e = evaluate(azimuthal_cap(kind, t), density=24)
        assert e.M_components == pytest.approx(float(requirement_theta(kind, t)), rel=1e-10)
        assert e.M_inf == pytest.approx(e.M_components, rel=1e-12)  # one square, no waste


def test_section_3_1_numbers():
    # equidistant hemisphere 4(π/2)² ≈ 9.87; stereographic and equal-area 16
    assert round(float(requirement_theta("equidistant", np.pi / 2)), 2) == 9.87
    assert requirement_theta("stereographic", np.pi / 2) == pytest.approx(16)
    assert requirement_theta("lambert", np.pi / 2) == pytest.approx(16)
    # isotropy of the equidistant map: 2√2/π ≈ 0.9 at 45°, 2/π ≈ 0.64 at the equator
    l1, l2 = singular_values_theta("equidistant", np.array([np.pi / 4, np.pi / 2]))
    assert (l2 / l1).round(2).tolist() == [0.9, 0.64]
    assert (l2 / l1)[0] == pytest.approx(2 * np.sqrt(2) / np.pi)


def test_single_maps_of_the_whole_sphere():
    # the stereographic projection needs the whole plane; the gnomonic cannot reach the equator
    with pytest.raises(ValueError, match="unbounded domain"):
        azimuthal_map("stereographic", dual=False)
    with pytest.raises(ValueError, match="unbounded domain"):
        azimuthal_map("gnomonic")
    # the single Lambert (OpenGL) map has unbounded stretch at the antipode, isotropy 0 there
    e = evaluate(azimuthal_map("lambert", dual=False), density=16)
    assert np.isinf(e.M_inf) and e.min_isotropy == 0.0
    # the single equidistant map covers the sphere in a disk of radius 2: 16 (π/2)² = 4π²
    e = evaluate(azimuthal_map("equidistant", dual=False), density=16)
    assert e.M_inf == pytest.approx(4 * np.pi**2, rel=1e-12)
    assert e.min_isotropy == pytest.approx(0.0, abs=1e-12)  # sinc(π) at the antipode


def test_equidistant_jacobian_is_accurate_at_and_near_the_pole():
    cap = AzimuthalCap("equidistant", np.pi / 2)
    jac = cap.jacobian([[0.0, 0.0]])
    np.testing.assert_allclose(jac[0], [[np.pi / 2, 0], [0, np.pi / 2], [0, 0]], atol=1e-15)
    # both sides of the series / closed-form switch at x = πr/2 = 0.05
    x = np.array([1e-7, 1e-3, 0.0499, 0.0501, 0.3])
    sig = singular_values(cap.jacobian(np.stack([2 * x / np.pi, np.zeros_like(x)], axis=1)))
    np.testing.assert_allclose(sig[:, 0], np.pi / 2, rtol=1e-14)
    np.testing.assert_allclose(sig[:, 1], np.pi / 2 * np.sin(x) / x, rtol=1e-14)
