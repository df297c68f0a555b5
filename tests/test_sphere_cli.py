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
