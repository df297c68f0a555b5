"""sampeff.gate: quality gates on any score, per texture and per file; and score --gate."""

import json
import math

import pytest

import sampeff
from sampeff.cli import EXIT_OK, EXIT_QUALITY, EXIT_USAGE, main
from sampeff.errors import InvalidOptionError
from sampeff.gate import Gate, parse_gate
from sampeff.mesh import Texture, make_uvmesh
from sampeff.report import gate_message, quality_gate

# two quads side by side; the left isometric, the right stretched 2x along x in 3D
# (texels: 0.5 of u is 2 texels at 4x4): Γ = 0.5 on the left, 1 on the right
TWO_QUADS = """\
v 0 0 0
v 1 0 0
v 3 0 0
v 0 1 0
v 1 1 0
v 3 1 0
vt 0 0
vt 0.5 0
vt 1 0
vt 0 0.5
vt 0.5 0.5
vt 1 0.5
usemtl {left}
f 1/1 2/2 5/5 4/4
usemtl {right}
f 2/2 3/3 6/6 5/5
"""


@pytest.fixture
def strip(tmp_path):
    p = tmp_path / "strip.obj"
    p.write_text(TWO_QUADS.format(left="mat", right="mat"))
    return p


@pytest.fixture
def two_textures(tmp_path):
    p = tmp_path / "two.obj"
    p.write_text(TWO_QUADS.format(left="left", right="right"))
    return p


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_parse_accepts_every_operator_spaces_and_the_aliases():
    assert parse_gate("efficiency_2>=0.3") == Gate("efficiency_2", ">=", 0.3, "texture")
    assert parse_gate(" M_p99 <= 2e6 ") == Gate("M_p99", "<=", 2e6, "texture")
    assert parse_gate("density_p01>256").op == ">" and parse_gate("M_inf<1").op == "<"
    assert parse_gate("foldovers==0") == Gate("n_foldovers", "==", 0.0, "texture")
    assert parse_gate("n_degenerate_uv!=3") == Gate("n_degenerate_uv", "!=", 3.0, "file")
    assert parse_gate("M_inf<=inf").threshold == math.inf


@pytest.mark.parametrize("text, message", [
    ("efficency_2>=0.3", r"gate 'efficency_2>=0.3': unknown score 'efficency_2'; expected one "
                         r"of M_inf, M_2, .*n_uv_outside_unit$"),
    ("efficiency_2=>0.3", r"expected <score><op><value> with op one of >=, <=, ==, !=, >, <"),
    ("efficiency_2", r"expected <score><op><value>"),
    ("efficiency_2>=", r"expected <score><op><value>"),
    ("efficiency_2>=abc", r"expected a number after '>=', got 'abc'"),
    ("efficiency_2>=nan", r"expected a number after '>=', got 'nan'"),
    ("2>=efficiency_2", r"expected <score><op><value>"),
])  # fmt: skip
def test_parse_refuses_bad_gates_with_one_clear_line(text, message):
    with pytest.raises(InvalidOptionError, match=message) as info:
        parse_gate(text)
    assert "\n" not in str(info.value)


def test_gates_are_checked_on_each_texture_and_file_scores_on_the_file():
    results = [
        {"source": "a.obj", "n_degenerate_uv": 2, "textures": [
            {"name": "body", "efficiency_2": 0.25, "M_p99": 1e6},
            {"name": "head", "efficiency_2": 0.5, "M_p99": 3e6},
            {"name": "empty", "efficiency_2": float("nan"), "M_p99": None},
        ]},
        {"source": "b.obj", "n_degenerate_uv": 0, "textures": [
            {"name": "x", "efficiency_2": 0.3, "M_p99": "inf"}]},
    ]  # fmt: skip
    gates = [parse_gate(g) for g in ("efficiency_2>=0.3", "M_p99<=2e6", "n_degenerate_uv==0")]
    out = quality_gate(results, gates)
    assert out["passed"] is False
    assert out["gates"] == ["efficiency_2>=0.3", "M_p99<=2000000", "n_degenerate_uv==0"]
    got = [(f["path"], f["texture"], f["score"], f["value"]) for f in out["failures"]]
    assert got == [
        ("a.obj", None, "n_degenerate_uv", 2.0),
        ("a.obj", "body", "efficiency_2", 0.25),
        ("a.obj", "head", "M_p99", 3e6),
        ("a.obj", "empty", "efficiency_2", None),  # undefined: meets no gate
        ("a.obj", "empty", "M_p99", None),
        ("b.obj", "x", "M_p99", math.inf),  # 0.3 >= 0.3 passes
    ]
    first = out["failures"][1]
    assert (first["op"], first["threshold"], first["gate"]) == (">=", 0.3, "efficiency_2>=0.3")
    assert first["reason"] == "texture 'body': efficiency_2 0.25 < 0.3"  # the older key
    assert gate_message(first) == "a.obj: quality gate failed: texture 'body': efficiency_2 0.25 < 0.3"
    assert gate_message(out["failures"][0]) == "a.obj: quality gate failed: n_degenerate_uv 2 != 0"
    assert "undefined" in gate_message(out["failures"][3])
    assert quality_gate(results[1:], gates[:1]) == {
        "passed": True, "gates": ["efficiency_2>=0.3"], "failures": []}


def test_library_reports_gate_the_same_as_their_json():
    # one texture isometric (Γ = 0.5 texel/unit), one stretched 2x: efficiency_2 1/4 and 1
    mesh = make_uvmesh(
        [[0, 0, 0], [1, 0, 0], [3, 0, 0], [0, 1, 0], [1, 1, 0], [3, 1, 0]],
        [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]],
        [[0, 0], [0.5, 0], [1, 0], [0, 0.5], [0.5, 0.5], [1, 0.5]],
        [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]],
        face_texture=[0, 0, 1, 1], textures=[Texture("left"), Texture("right")],
    )  # fmt: skip
    r = sampeff.score(mesh, texture_size=(4, 4))
    out = quality_gate([r], [parse_gate("efficiency_2>=0.3")])
    # left: area 1 over 16 * 0.25 = 4 texels' worth -> 0.25; right: 2 over 16 * 1 -> 0.125
    assert [(f["texture"], f["value"]) for f in out["failures"]] == [
        ("left", pytest.approx(0.25)), ("right", pytest.approx(0.125))]


def test_score_gate_fails_per_texture_with_values_in_json_and_on_stderr(capsys, two_textures):
    code, out, err = run(capsys, "score", two_textures, "--texture-size", "4x4", "--json", "-q",
                         "--gate", "efficiency_2>=0.2", "--gate", "M_p99<=10")  # fmt: skip
    assert code == EXIT_QUALITY
    gate = json.loads(out)["quality_gate"]
    assert gate["passed"] is False and gate["gates"] == ["efficiency_2>=0.2", "M_p99<=10"]
    # left: Γ 0.5 everywhere -> M_p99 = 16 * 0.25 = 4, efficiency_2 = 1 / 4 = 0.25 (passes)
    # right: Γ 1 -> M_p99 = 16, efficiency_2 = 2 / 16 = 0.125
    got = [(f["texture"], f["score"], f["value"], f["threshold"]) for f in gate["failures"]]
    assert got == [("right", "efficiency_2", pytest.approx(0.125), 0.2),
                   ("right", "M_p99", pytest.approx(16.0), 10.0)]  # fmt: skip
    assert all(f["path"] == str(two_textures) for f in gate["failures"])
    assert err.strip().splitlines() == [
        f"sampeff: {two_textures}: quality gate failed: texture 'right': efficiency_2 0.125 < 0.2",
        f"sampeff: {two_textures}: quality gate failed: texture 'right': M_p99 16 > 10",
    ]
    code, _, _ = run(capsys, "score", two_textures, "--texture-size", "4x4", "-q",
                     "--gate", "efficiency_2>=0.1", "--gate", "foldovers==0")  # fmt: skip
    assert code == EXIT_OK


def test_fail_below_is_the_l_inf_gate(capsys, strip):
    a = run(capsys, "score", strip, "--json", "-q", "--fail-below", "0.5")
    b = run(capsys, "score", strip, "--json", "-q", "--gate", "efficiency_inf>=0.5")
    assert a[0] == b[0] == EXIT_QUALITY
    fa, fb = json.loads(a[1])["quality_gate"], json.loads(b[1])["quality_gate"]
    assert fa == fb and fa["failures"][0]["value"] == pytest.approx(3 / 16)
    code, out, _ = run(capsys, "score", "--help")
    assert "The L-inf gate" in " ".join(out.split())


@pytest.mark.parametrize("gate, message", [
    ("effic>=1", "unknown score 'effic'"),
    ("efficiency_2=>1", "expected <score><op><value>"),
])  # fmt: skip
def test_a_bad_gate_is_a_usage_error_in_one_line(capsys, strip, gate, message):
    code, out, err = run(capsys, "score", strip, "--gate", gate)
    assert code == EXIT_USAGE and out == ""
    line = [x for x in err.splitlines() if x.startswith("Error")]
    assert len(line) == 1 and message in line[0] and "'--gate'" in line[0]
