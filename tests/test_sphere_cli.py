"""`sampeff sphere` refuses bad maps and oversized runs: one line, exit code 2, no traceback.

Run in process through ``sampeff.cli.main``, the way a user reaches the command.
Nothing here evaluates a map: every refusal happens before any work, and the
accepted cases run against a stub of ``recompute_tables``.
"""

import pytest

import sphere.tables
import sphere.catalog
import sphere.cli
from sampeff.cli import EXIT_USAGE, main


def run(capsys, *args):
    code = main(["sphere", *args])
    out, err = capsys.readouterr()
    return code, out, err


def usage_error(capsys, *args):
    """Run, check the exit code and the shape of the message; return its line."""
    code, out, err = run(capsys, *args)
    assert code == EXIT_USAGE, (code, out, err)
    assert "Traceback" not in err and out == ""
    last = err.strip().splitlines()[-1]
    assert last.startswith("Error: "), err
    return last


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if the command gets as far as computing anything."""

    def refuse(*args, **kwargs):  # pragma: no cover - reached only by a regression
        raise AssertionError("the tables were computed before the arguments were checked")

    monkeypatch.setattr(sphere.tables, "recompute_tables", refuse)


@pytest.fixture
def stub_tables(monkeypatch):
    """Record the calls to ``recompute_tables`` and return an empty document."""
    calls = []

    def stub(maps=None, density=96, tessellate_level=None):
        calls.append((maps, density, tessellate_level))
        return {"density": density, "figure1": [], "platonic": [], "extra": []}

    monkeypatch.setattr(sphere.tables, "recompute_tables", stub)
    return calls


# --------------------------------------------------------------------------- map parameters


@pytest.mark.parametrize(
    "arg, words",
    [
        ("conic:abc", ["map 'conic:abc'", "tangent parallel ρ", "degrees", "from 1 to 89",
                       "e.g. conic:30", "got 'abc'"]),
        ("conic:30:40", ["map 'conic:30:40'", "tangent parallel ρ", "one number", "got '30:40'"]),
        ("latlong:30", ["map 'latlong' takes no parameter", "got '30'", "write 'latlong'",
                        "conic, mercator"]),
        ("plane-chart:", ["map 'plane-chart' takes no parameter", "write 'plane-chart' (no colon)"]),
        ("mercator:95", ["map 'mercator:95'", "cut-off latitude", "from 1 to 89 degrees",
                         "got 95"]),
        ("mercator:0", ["map 'mercator:0'", "cut-off latitude", "got 0"]),
        ("cyl-equal-area:91", ["map 'cyl-equal-area:91'", "cut-off latitude",
                               "from 1 to 90 degrees", "got 91"]),
        ("conic:100", ["map 'conic:100'", "tangent parallel ρ", "from 1 to 89 degrees",
                       "from the pole", "got 100"]),
        ("conic:nan", ["map 'conic:nan'", "from 1 to 89 degrees", "got nan"]),
        ("polar-capped-conformal:1e-300", ["map 'polar-capped-conformal:1e-300'",
                                           "transition angle θ", "from 1 to 89 degrees",
                                           "from the pole", "got 1e-300"]),
        ("polar-capped-stretch-invariant:90", ["transition angle θ", "got 90"]),
        ("polar-capped-hexagonal:-5", ["transition angle θ", "got -5"]),
        ("polar-capped:inf", ["map 'polar-capped:inf'", "transition angle θ", "got inf"]),
        ("conic:", ["map 'conic:' has an empty parameter", "tangent parallel ρ",
                    "from 1 to 89", "write 'conic' for the default (45)"]),
        ("mercator: ", ["map 'mercator: ' has an empty parameter", "cut-off latitude"]),
    ],
)  # fmt: skip
def test_bad_map_parameters_are_refused_in_the_users_terms(capsys, no_work, arg, words):
    line = usage_error(capsys, "cube", arg)
    assert line.startswith("Error: Invalid value for MAP: map ")
    for w in words:
        assert w in line, (w, line)
    # degrees and the map's own words, never radians or internal names
    for internal in ("pi/2", "rad", "lat0", "rho:", "theta:", "Mercator band"):
        assert internal not in line, (internal, line)
    assert line.count("'") % 2 == 0  # every quote closed


def test_unknown_map_message_keeps_its_quotes(capsys, no_work):
    line = usage_error(capsys, "nope")
    assert "unknown map 'nope'; known: opengl, cube" in line


def test_maps_within_their_range_run(capsys, stub_tables):
    code, _, err = run(capsys, "conic:1", "mercator:89", "cyl-equal-area:90",
                       "polar-capped-conformal:89", "--json")  # fmt: skip
    assert code == 0, err
    assert stub_tables[0][0] == ["conic:1", "mercator:89", "cyl-equal-area:90",
                                 "polar-capped-conformal:89"]  # fmt: skip


def test_help_states_the_parameter_ranges(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == 0
    text = " ".join(out.split())
    for base, spec in sphere.catalog.PARAMETERS.items():
        assert f"{base}:" in text
        assert f"{spec.low:g} to {spec.high:g}" in text


# --------------------------------------------------------------------------- size limits


def test_limits_bound_the_estimated_counts():
    from sphere.evaluate import largest_piece_samples
    from sphere.tessellate import triangle_count

    cli = sphere.cli
    assert (cli.MAX_PIECE_SAMPLES, cli.MAX_TRIANGLES) == (10_000_000, 12_000_000)
    m = sphere.catalog.get_map("latlong")
    density, level = cli.limits("latlong")
    assert (density, level) == (995, 1732)
    # the counts grow as N²: the one at ESTIMATE_AT, scaled, bounds the real one at N
    samples = largest_piece_samples(m, cli.ESTIMATE_AT)
    assert samples * (density / cli.ESTIMATE_AT) ** 2 <= cli.MAX_PIECE_SAMPLES
    assert samples * ((density + 1) / cli.ESTIMATE_AT) ** 2 > cli.MAX_PIECE_SAMPLES
    for n in (64, 128):
        assert largest_piece_samples(m, n) <= samples * (n / cli.ESTIMATE_AT) ** 2
        assert triangle_count(m, n) == pytest.approx(
            triangle_count(m, cli.ESTIMATE_AT) * (n / cli.ESTIMATE_AT) ** 2, rel=0.05
        )


def test_huge_density_is_refused_before_any_work(capsys, no_work):
    line = usage_error(capsys, "cube", "--density", "100000000")
    assert "Invalid value for '--density'" in line
    assert "map 'cube'" in line and "about 5.06e+16 samples" in line
    assert "limit of 10,000,000" in line and "4 GB" in line
    assert "--density 1405 or less" in line


def test_huge_tessellation_level_is_refused_before_any_work(capsys, no_work):
    line = usage_error(capsys, "cube", "--tessellate", "100000000")
    assert "Invalid value for '--tessellate'" in line
    assert "map 'cube'" in line and "about 1.2e+17 triangles" in line
    assert "limit of 12,000,000" in line and "3.5 GB" in line
    assert "--tessellate 1000 or less" in line


def test_the_default_set_is_limited_by_its_most_demanding_map(capsys, no_work):
    line = usage_error(capsys, "--density", "100000000")
    assert "map 'polar-capped-stretch-invariant'" in line and "--density 704 or less" in line
    line = usage_error(capsys, "--tessellate", "1" + "0" * 400)  # beyond any float
    assert "a 401-digit N" in line and "more than 1e+300 triangles" in line
    assert "map 'gnomonic-dodecahedron'" in line and "--tessellate 894 or less" in line


def test_an_elongated_parameterised_map_has_a_lower_limit(capsys, no_work):
    line = usage_error(capsys, "latlong", "mercator:1", "--density", "200")
    assert "map 'mercator:1'" in line and "--density 105 or less" in line


def test_the_limit_itself_is_accepted(capsys, stub_tables):
    code, out, err = run(capsys, "cube", "--density", "1405", "--tessellate", "1000", "--json")
    assert code == 0, err
    assert stub_tables == [(["cube"], 1405, 1000)]
    for args, bound in ((["--density", "1406"], "--density 1405"),
                        (["--tessellate", "1001"], "--tessellate 1000")):  # fmt: skip
        code, _, err = run(capsys, "cube", *args)
        assert code == EXIT_USAGE and f"{bound} or less" in err
    assert len(stub_tables) == 1


def test_help_states_the_limits_the_code_applies(capsys):
    from sphere.catalog import EXTRA, FIGURE1, PLATONIC

    code, out, _ = run(capsys, "--help")
    assert code == 0
    text = " ".join(out.split())
    assert "At most 10,000,000 samples in a map's largest piece (about 4 GB)" in text
    assert "At most 12,000,000 triangles a map (about 3.5 GB)" in text
    table = {n: sphere.cli.limits(n) for n in dict.fromkeys(FIGURE1 + PLATONIC + EXTRA)}
    density = min(d for d, _ in table.values())
    level = min(t for _, t in table.values())
    (d_ldea, _), (d_latlong, t_latlong), (d_cube, t_cube) = (
        table["ldea"], table["latlong"], table["cube"]
    )
    assert (
        f"N <= {level} for the default set, {t_cube} for the cube, {t_latlong} for lat/long"
        in text
    )
    assert (
        f"N <= {density} for the default set, {d_ldea} for ldea, {d_latlong} for lat/long, "
        f"{d_cube} for the cube" in text
    )


def test_every_accepted_parameter_fits_the_default_density():
    for base, spec in sphere.catalog.PARAMETERS.items():
        for deg in (spec.low, spec.high):
            name = f"{base}:{deg:g}"
            sphere.catalog.get_map(name)  # both ends of the range build
            assert sphere.cli.limits(name)[0] >= 96, name
