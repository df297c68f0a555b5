"""Figure 1 and the platonic-solid table, recomputed to the paper's printed precision; the CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from sphere.cli import sphere_command
from sphere.tables import (
    FIGURE1_PAPER,
    PLATONIC_PAPER,
    matches_printed,
    printed_decimals,
    recompute_row,
    recompute_tables,
)

K = 2 * np.sqrt(3) / 3
MAP_ROWS = [p for p in FIGURE1_PAPER + PLATONIC_PAPER if p.map is not None]


@pytest.fixture(scope="module")
def rows():
    return {p.map: recompute_row(p.map, density=48) for p in MAP_ROWS}


@pytest.mark.parametrize("paper", MAP_ROWS, ids=lambda p: p.label)
def test_sampling_requirement_matches_the_printed_value(paper, rows):
    r = rows[paper.map]
    assert matches_printed(r["M"], paper.requirement), (paper.label, r["M"], paper.requirement)


@pytest.mark.parametrize("paper", MAP_ROWS, ids=lambda p: p.label)
def test_minimum_isotropy_matches_the_printed_value(paper, rows):
    r = rows[paper.map]
    assert matches_printed(r["min_isotropy"], paper.isotropy), (paper.label, r["min_isotropy"])


@pytest.mark.parametrize("paper", MAP_ROWS, ids=lambda p: p.label)
def test_component_count_and_convergence(paper, rows):
    r = rows[paper.map]
    assert str(r["components"]) == paper.components
    # the figures are converged: density 24 -> 48 changes M and α* by less than 1e-9
    assert r["change"]["M"] < 1e-9 and r["change"]["min_isotropy"] < 1e-9
    assert r["coverage"] == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize(
    "name, closed_form",
    [
        ("cube", 24.0),
        ("dual-stereographic", 32.0),
        ("latlong", 2 * np.pi**2),
        ("dual-equidistant", 2 * np.pi**2),
        ("ldea", 2 * np.pi**2),  # "about 19.7" is exactly 2π²
        ("polar-capped-stretch-invariant", 1.5 * np.pi**2),
        ("polar-capped-conformal", 2 * np.pi * (1 + np.log(16 / np.pi))),
        ("polar-capped-hexagonal", 1.5 * np.pi**2 * (2 / (3 * K) + 1 / 3)),
        ("gnomonic-tetrahedron", 24 * np.sqrt(3)),
        ("gnomonic-octahedron", 12 * np.sqrt(3)),
        # area of the solid of inradius 1, from the edge-length formulas
        ("gnomonic-dodecahedron", 120 * np.sqrt(25 + 10 * np.sqrt(5)) / (25 + 11 * np.sqrt(5))),
        ("gnomonic-icosahedron", 120 * np.sqrt(3) / (7 + 3 * np.sqrt(5))),
    ],
)
def test_requirements_equal_their_closed_forms(name, closed_form, rows):
    # full precision, beyond the paper's rounding
    assert rows[name]["M"] == pytest.approx(closed_form, rel=1e-9)


@pytest.mark.parametrize(
    "name, closed_form",
    [
        ("cube", 1 / np.sqrt(3)),
        ("dual-equidistant", 2 / np.pi),
        ("polar-capped-stretch-invariant", np.sqrt(2) / 2),
        ("polar-capped-hexagonal", 1 / np.sqrt(3)),
        ("gnomonic-tetrahedron", 1 / 3),
        # inradius / circumradius
        ("gnomonic-dodecahedron", (3 * np.sqrt(3) + np.sqrt(15)) / (3 * np.sqrt(10 + 2 * np.sqrt(5)))),
        ("gnomonic-icosahedron", (3 * np.sqrt(3) + np.sqrt(15)) / (3 * np.sqrt(10 + 2 * np.sqrt(5)))),
    ],
)
def test_isotropies_equal_their_closed_forms(name, closed_form, rows):
    assert rows[name]["min_isotropy"] == pytest.approx(closed_form, rel=1e-9)


def test_unbounded_and_degenerate_maps(rows):
    assert np.isinf(rows["opengl"]["M"]) and rows["opengl"]["min_isotropy"] == 0.0
    assert rows["latlong"]["min_isotropy"] == pytest.approx(0.0, abs=1e-15)  # the poles


def test_theoretical_limits_rows():
    fig1 = recompute_tables(["cube"], density=8)  # selecting maps leaves the limits out
    assert [r["label"] for r in fig1["figure1"]] == ["Cube"]
    limits = [p for p in FIGURE1_PAPER if p.map is None]
    assert matches_printed(limits[0].limit[0], "12.57") and limits[0].limit[0] == 4 * np.pi
    assert matches_printed(limits[1].limit[0], "10.9") and limits[1].limit[0] == 4 * np.pi / K
    assert matches_printed(limits[1].limit[1], "0.58")


def test_packed_texture_differs_from_the_paper_convention_only_where_it_wastes(rows):
    for name in ("cube", "latlong", "dual-equidistant", "ldea", "polar-capped-stretch-invariant",
                 "polar-capped-hexagonal"):  # fmt: skip
        assert rows[name]["M_packed"] == pytest.approx(rows[name]["M"], rel=1e-12)
        assert rows[name]["M_2_packed"] == pytest.approx(rows[name]["M_2"], rel=1e-12)
    # conformal polar cap: caps 2·2tan(θ/2) tall, band 2 atanh(cos θ) tall (layout units)
    t = np.arccos((1 - np.pi / 16) / (1 + np.pi / 16))
    cap, band_h = 4 * np.tan(t / 2), 2 * np.arctanh(np.cos(t))
    assert rows["polar-capped-conformal"]["M_packed"] == pytest.approx((2 * cap + 2 * np.pi) * cap)
    # a strip of m triangles wastes one triangle: M_inf = M (m + 1)/m
    assert rows["gnomonic-tetrahedron"]["M_packed"] == pytest.approx(24 * np.sqrt(3) * 5 / 4)
    assert band_h < cap


def test_every_row_puts_m_2_and_m_on_one_domain(rows):
    """M_2 ≤ M within each pair: on the paper's domain (the components' own areas) and on
    the packed texture.  Conformal polar-capped map: M 16.5113 and M_2 14.0021 on the
    components (M_2 was 14.7726, the packed texture's, beside the paper's M); packed
    M 17.4198.  The packed M_2 is the components' times the packing's waste there."""
    for name, r in rows.items():
        if r.get("limit"):
            continue
        assert r["M_2"] <= r["M"] * (1 + 1e-12), name
        assert r["M_2_packed"] <= r["M_packed"] * (1 + 1e-12), name
        assert r["M_2_bound"] <= r["M_bound"] * (1 + 1e-12), name
        assert r["M_2"] <= r["M_2_bound"] * (1 + 1e-12), name
    pc = rows["polar-capped-conformal"]
    assert (round(pc["M"], 4), round(pc["M_2"], 4)) == (16.5113, 14.0021)
    assert (round(pc["M_packed"], 4), round(pc["M_2_packed"], 4)) == (17.4198, 14.7726)
    # its caps and band have one worst Γ in the layout: the domains differ by a factor
    assert pc["M_2_packed"] / pc["M_2"] == pytest.approx(pc["M_packed"] / pc["M"], rel=1e-6)


def test_printed_precision_helpers():
    assert printed_decimals("41.57") == 2
    assert matches_printed(41.5692, "41.57") and not matches_printed(41.58, "41.57")
    assert matches_printed(float("inf"), "inf") and not matches_printed(1e300, "inf")
    assert not matches_printed(float("nan"), "0.58")


# --------------------------------------------------------------------------- CLI


def test_cli_prints_both_tables_beside_the_paper():
    result = CliRunner().invoke(sphere_command, ["--density", "16"])
    assert result.exit_code == 0, result.output
    out = result.output
    assert "Figure 1" in out and "platonic" in out and "Beyond the paper" in out
    assert "Low Distortion Area Preserving*" in out and "19.7392" in out and "41.5692" in out
    assert "NO" not in out  # every row agrees with the printed values


def test_cli_json_is_one_document():
    result = CliRunner().invoke(sphere_command, ["cube", "ldea", "conic:30", "--json", "--density", "16"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.output)
    assert doc["schema"] == "sampeff-sphere-tables/1"
    assert [r["map"] for r in doc["figure1"]] == ["cube", "ldea"]
    assert [r["map"] for r in doc["platonic"]] == ["cube"]
    assert doc["extra"][0]["params"]["rho"] == pytest.approx(np.radians(30))
    assert all(r["agrees"]["M"] for r in doc["figure1"])


def test_cli_json_encodes_infinity_and_tessellates():
    result = CliRunner().invoke(sphere_command, ["opengl", "latlong", "--json", "--tessellate", "8",
                                                 "--density", "16"])  # fmt: skip
    doc = json.loads(result.output)
    opengl, latlong = doc["figure1"]
    assert opengl["M"] == "inf" and opengl["paper"]["M"] == "inf"
    tes = latlong["tessellated"]
    assert tes["level"] == 8 and tes["texture_size"] == [1024, 512]
    # level 8 lat/long is within 2 % of 2π² and below it (chords are shorter than arcs)
    assert 0 < (2 * np.pi**2 - tes["M_inf"]) / (2 * np.pi**2) < 0.02


def test_cli_rejects_unknown_maps_with_usage_error():
    result = CliRunner().invoke(sphere_command, ["nope"])
    assert result.exit_code == 2
    assert "unknown map 'nope'" in result.output


def test_cli_lists_maps():
    result = CliRunner().invoke(sphere_command, ["--list"])
    assert result.exit_code == 0 and "polar-capped-hexagonal" in result.output.split()


def test_python_dash_m_sphere_runs():
    proc = subprocess.run(
        [sys.executable, "-m", "sphere", "cube", "--json", "--density", "8"],
        capture_output=True, text=True, check=False, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["figure1"][0]["M"] == pytest.approx(24.0)


def test_cli_json_has_the_common_envelope_and_keeps_the_old_schema_key():
    import sampeff

    result = CliRunner().invoke(sphere_command, ["cube", "--json", "--density", "16", "-q"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.output)
    assert doc["schema_version"] == sampeff.SCHEMA_VERSION and doc["status"] == "ok"
    assert doc["sampeff_version"] == sampeff.__version__ and doc["errors"] == []
    assert doc["schema"] == "sampeff-sphere-tables/1"  # the older key, one version more
    (row,) = doc["figure1"]
    assert row["map"] == "cube" and row["M"] == pytest.approx(24.0, rel=1e-3)


def test_cli_tables_do_not_wrap_when_piped():
    result = CliRunner().invoke(sphere_command, ["cube", "latlong", "--density", "16"])
    assert result.exit_code == 0, result.output
    line = next(x for x in result.output.splitlines() if x.startswith("density 16 nodes"))
    assert line.endswith(" s") and "largest relative change" in line  # one line, not wrapped
    assert "[green]" not in result.output and "yes" in result.output
