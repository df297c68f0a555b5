"""Dense analytic evaluation: exact lattice Γ against the λ1 bound, sampling lattices, conventions."""

import numpy as np
import pytest

from sampeff.lattice import HEX
from sampeff.stretch import singular_values, spectral_stretch
from sphere.azimuthal import AzimuthalCap, azimuthal_map
from sphere.catalog import get_map
from sphere.cylindrical import CylindricalBand, band_map
from sphere.evaluate import evaluate, evaluate_converged, local_metrics
from sphere.maps import SphereMap
from sphere.polar_capped import HEX_MATRIX, K_HEX, polar_capped


@pytest.mark.parametrize("kind", ["plane", "mercator", "equal_area"])
def test_gamma_equals_lambda1_on_orthogonal_charts(kind):
    band = CylindricalBand(kind, -1.2, 1.2)
    pts, _, _ = band.region.quadrature(0.05)
    jac = band.jacobian(pts)
    a = np.einsum("ij,ij->i", jac[:, :, 0], jac[:, :, 1])
    np.testing.assert_allclose(a, 0.0, atol=1e-12)  # S_u · S_v = 0
    np.testing.assert_allclose(spectral_stretch(jac), singular_values(jac)[:, 0], rtol=1e-12)
    e = evaluate(band_map(kind, -1.2, 1.2), density=24)
    assert e.M_inf == pytest.approx(e.M_inf_bound) and e.M_2 == pytest.approx(e.M_2_bound)


@pytest.mark.parametrize("name", ["latlong", "polar-capped-stretch-invariant", "polar-capped-conformal"])
def test_bound_is_exact_for_orthogonal_bands_with_azimuthal_caps(name):
    e = evaluate(get_map(name), density=24)
    assert e.M_inf_bound == pytest.approx(e.M_inf, rel=1e-12)


def test_azimuthal_caps_differ_pointwise_but_not_in_the_worst_case():
    cap = AzimuthalCap("equidistant", np.pi / 2)
    uv = np.array([[0.4, 0.3], [0.6, 0.0]])
    g, l1, _ = local_metrics(cap.jacobian(uv))
    assert g[0] < l1[0] * (1 - 1e-3)  # off the axes b = uv·d ≠ 0: Γ < λ1
    assert g[1] == pytest.approx(l1[1])  # on an axis they agree (Sec. 3.1)
    e = evaluate(azimuthal_map("equidistant"), density=24)
    assert e.M_inf == pytest.approx(e.M_inf_bound)
    assert e.M_2 < e.M_2_bound * (1 - 1e-3)


@pytest.mark.parametrize("name", ["ldea", "polar-capped-hexagonal"])
def test_gamma_and_bound_differ_where_the_paper_says(name):
    e = evaluate(get_map(name), density=32)
    assert e.M_inf_bound > 1.9 * e.M_inf  # LDEA: 43.9 vs 19.7; hex band: 2× (λ1 = 2√2π vs Γ = 2π)
    assert e.M_2_bound > 1.5 * e.M_2


def _hex_band_map():
    band = polar_capped("hexagonal").components[1]
    return SphereMap("hex-band", "hexagonal band", [band])


def test_a_sampling_lattice_equals_the_reparameterization_it_induces():
    # Ŝ(u, v) = S(V (u, v)') on rectangular texels samples exactly the lattice V of S's texels
    plain = band_map("plane", -np.pi / 4, np.pi / 4)
    e_lattice = evaluate(plain, density=24, lattice=HEX_MATRIX)
    e_reparam = evaluate(_hex_band_map(), density=24)
    assert e_lattice.M_inf == pytest.approx(e_reparam.M_inf, rel=1e-12)
    assert e_lattice.M_inf == pytest.approx(np.pi**2 / K_HEX, rel=1e-12)  # π² / k
    assert e_lattice.M_2 == pytest.approx(e_reparam.M_2, rel=1e-9)
    rect = evaluate(plain, density=24)
    assert rect.M_inf / e_lattice.M_inf == pytest.approx(K_HEX)


def test_requirement_does_not_depend_on_the_lattice_scale():
    m = get_map("dual-stereographic")
    a, b = evaluate(m, density=16), evaluate(m, density=16, lattice=2 * np.eye(2))
    assert b.M_inf == pytest.approx(a.M_inf) and b.M_2 == pytest.approx(a.M_2)
    # the unit hexagonal lattice samples an isotropic map better by up to k = 2√3/3
    h = evaluate(m, density=16, lattice=HEX)
    assert a.M_inf / h.M_inf == pytest.approx(K_HEX, rel=1e-9)  # dual stereographic is conformal


def test_every_map_respects_the_hexagonal_limit():
    # Sec. 2.3: no sampling beats isotropic hexagonal sampling, so M_S >= 4π/k (the paper prints ≤)
    for name in ("cube", "latlong", "ldea", "polar-capped-hexagonal", "eac", "octahedral",
                 "gnomonic-icosahedron"):  # fmt: skip
        e = evaluate(get_map(name), density=16)
        assert e.M_inf >= 4 * np.pi / K_HEX and e.M_components >= 4 * np.pi / K_HEX
        assert e.M_2 >= 4 * np.pi / K_HEX


def test_local_metrics_handles_singular_and_infinite_jacobians():
    jac = np.array(
        [
            [[0.0, 0.0], [0.0, 2.0], [0.0, 0.0]],  # pole of the plane chart: 1-D lattice
            [[np.inf, 0.0], [0.0, 1.0], [0.0, 0.0]],  # OpenGL at the antipode
            [[1.0, 1.0], [0.0, 1.0], [0.0, 0.0]],  # a unimodular shear of the unit lattice
        ]
    )
    g, l1, iso = local_metrics(jac)
    assert np.isnan(g[0]) and l1[0] == 2.0 and iso[0] == 0.0
    assert np.isinf(g[1]) and np.isinf(l1[1]) and iso[1] == 0.0
    assert g[2] == pytest.approx(1.0) and l1[2] == pytest.approx((1 + np.sqrt(5)) / 2)


def test_evaluation_reports_density_samples_and_convergence():
    a, b = evaluate_converged(get_map("dual-equidistant"), (16, 32))
    assert (a.density, b.density) == (16, 32) and b.n_samples > 3 * a.n_samples
    assert a.M_inf == b.M_inf == pytest.approx(2 * np.pi**2)
    assert abs(b.M_2 - a.M_2) / b.M_2 < 1e-4
    assert b.coverage == pytest.approx(1.0, abs=1e-7)  # quadrature of τ at density 32
    d = b.as_dict()
    assert d["coverage"] == b.coverage and len(d["components"]) == 2


def test_l2_requirement_of_maps_with_unbounded_stretch():
    # cylindrical equal area: Γ = λ1 = sec θ at the poles, ∫ Γ² dA diverges; on a 1 × 2 domain
    # the quadrature's cut-off halves per doubling, adding 2 · 2π · (ln 2)/2 · 2/(4π) = ln 2
    m = get_map("cyl-equal-area")
    m2 = [evaluate(m, d, refine=False).M_2 for d in (64, 128, 256)]
    np.testing.assert_allclose(np.diff(m2), np.log(2), rtol=5e-3)
    # OpenGL: M_inf = ∞, but the exact Γ² is integrable at the antipode (first-order convergence)
    # while λ1² is not (the bound's M_2 grows by a constant per doubling)
    e = [evaluate(get_map("opengl"), d, refine=False) for d in (128, 256, 512)]
    steps = np.diff([x.M_2 for x in e])
    assert 0 < steps[1] < 0.6 * steps[0]
    bound_steps = np.diff([x.M_2_bound for x in e])
    assert bound_steps[1] == pytest.approx(bound_steps[0], rel=1e-3) and bound_steps[0] > 10
