"""The command line, in process (click) plus one subprocess smoke test."""

import csv
import os
import io
import json
import subprocess
import sys

import numpy as np
import pytest

import sampeff
from sampeff.cli import EXIT_INPUT, EXIT_OK, EXIT_QUALITY, EXIT_USAGE, main

# a 2x1 quad strip: the left square isometric, the right one stretched 2x in 3D
OBJ = """\
# two quads, one seam
mtllib none.mtl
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
usemtl mat
f 1/1 2/2 5/5 4/4
f 2/2 3/3 6/6 5/5
"""


@pytest.fixture
def strip(tmp_path):
    p = tmp_path / "strip.obj"
    p.write_text(OBJ)
    return p


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_table_output(capsys, strip):
    code, out, err = run(capsys, "score", str(strip), "--texture-size", "4x4")
    assert code == EXIT_OK
    assert "strip.obj" in out and "M_inf" in out and "efficiency_inf" in out
    assert "2 polygons" in err or "triangulated" in err  # loader note on stderr


def test_json_carries_every_score_name(capsys, strip):
    code, out, _ = run(capsys, "score", str(strip), "--json", "--texture-size", "4x4")
    assert code == EXIT_OK
    doc = json.loads(out)
    assert doc["schema_version"] == sampeff.SCHEMA_VERSION
    assert doc["status"] == "ok" and doc["errors"] == []
    (res,) = doc["results"]
    tex = res["textures"][0]
    for name in sampeff.SCORE_NAMES:
        assert name in res and name in tex, name
    # closed form: Γ_max = 2/2 world units per texel on the stretched square (texel = 0.5 UV/4)
    # left square: 1 world unit over 2 texels -> Γ = 0.5; right: 2 over 2 -> Γ = 1 (along x)
    assert res["M_inf"] == pytest.approx(16 * 1.0)
    assert res["M_2"] == pytest.approx(16 * (1 * 0.25 + 2 * 1.0) / 3)
    assert res["n_polygons"] == 2 and res["n_faces"] == 4
    assert res["utilization"] == pytest.approx(0.5)


def test_exit_codes(capsys, strip, tmp_path):
    assert run(capsys, "score", str(strip), "--fail-below", "0.99")[0] == EXIT_QUALITY
    assert run(capsys, "score", str(strip), "--fail-below", "0.01")[0] == EXIT_OK
    assert run(capsys, "score", str(strip), "--texture-size", "4y4")[0] == EXIT_USAGE
    assert run(capsys, "score")[0] == EXIT_USAGE
    code, out, err = run(capsys, "score", str(tmp_path / "missing.obj"))
    assert code == EXIT_INPUT and "missing.obj" in err
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    code, out, err = run(capsys, "score", str(bad))
    assert code == EXIT_INPUT and "bad.obj" in err and "texture coordinates" in err


def test_batch_keeps_going_and_json_reports_partial(capsys, strip, tmp_path):
    missing = tmp_path / "nope.obj"
    code, out, err = run(capsys, "score", str(missing), str(strip), "--json")
    assert code == EXIT_INPUT
    doc = json.loads(out)
    assert doc["status"] == "partial"
    assert [e["code"] for e in doc["errors"]] == ["not_found"]
    assert doc["errors"][0]["path"] == str(missing)
    assert len(doc["results"]) == 1 and doc["results"][0]["source"] == str(strip)


#: one face of every class: corners (3D, UV) and the class the per-face file must name
FACE_CLASS_OBJ = """\
v 0 0 0
v 2 0 0
v 2 1 0
v 0 1 0
v 3 0 0
v 0 0 1
v 1e-17 0 1
v 0.1 0 0.99
v 0 0 2
v 1 0 2
v 3 0 2
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vt 0.5 0
vt 0.25 0.75
f 1/1 2/2 3/3
f 1/1 3/3 4/6
f 2/2 5/5 3/3
f 1/1 2/2 4/5
f 9/1 10/2 11/4
f 6/1 7/2 8/4
f 9/1 10/2 11/5
"""
FACE_CLASS_WANT = ["ok", "ok", "ok", "degenerate_uv", "degenerate_3d", "noise_3d",
                   "degenerate_both"]  # fmt: skip


@pytest.mark.parametrize("strict", [False, True])
@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_per_face_file_reproduces_the_figures(capsys, tmp_path, strict, suffix):
    """Every face's class is in the per-face file, and with it the JSON's figures follow:
    M = W·H · max Γ² and Σ A Γ² / Σ A over the scored faces, min_isotropy over the ok
    ones, surface_area and surface_area_unscored."""
    mesh = tmp_path / "classes.obj"
    mesh.write_text(FACE_CLASS_OBJ)
    out = tmp_path / f"faces{suffix}"
    code, text, _ = run(capsys, "score", str(mesh), "--per-face", str(out), "--json",
                        "--texture-size", "64x32", *(["--strict"] if strict else []))  # fmt: skip
    assert code == (1 if strict else EXIT_OK)
    doc = json.loads(text)["results"][0]
    if suffix == ".csv":
        rows = list(csv.DictReader(io.StringIO(out.read_text())))
        col = {k: np.array([r[k] for r in rows]) for k in rows[0]}
        face_class, scored = col["face_class"], col["scored"] == "1"
        gamma, area, iso = (col[k].astype(float) for k in ("gamma", "area_3d", "isotropy"))
    else:
        with np.load(out) as data:
            face_class, scored = data["face_class"], data["scored"]
            gamma, area, iso = data["gamma"], data["area_3d"], data["isotropy"]
    assert face_class.tolist() == FACE_CLASS_WANT
    assert scored.tolist() == [strict or c != "degenerate_uv" for c in face_class]
    assert doc["n_degenerate_uv"] == 1 and doc["n_degenerate_3d"] == 3
    w, h = doc["textures"][0]["domain_size"]
    g, a = gamma[scored], area[scored]
    if strict:  # the zero-UV-area face is scored, with Γ = ∞
        assert np.isinf(g.max()) and doc["M_inf"] == doc["M_2"] == "inf"
    else:
        assert w * h * g.max() ** 2 == pytest.approx(doc["M_inf"], rel=1e-12)
        assert w * h * (a * g * g).sum() / a.sum() == pytest.approx(doc["M_2"], rel=1e-12)
    assert iso[face_class == "ok"].min() == doc["min_isotropy"]
    assert np.isnan(iso[face_class != "ok"]).all()
    assert a.sum() == pytest.approx(doc["surface_area"], rel=1e-12)
    assert area[~scored].sum() == pytest.approx(doc["surface_area_unscored"], abs=0)
    assert doc["surface_area_unscored"] == (0.0 if strict else 1.0)  # the zero-UV-area face


def test_a_sliver_carrying_m_2_is_said_beside_m_2(capsys, tmp_path):
    """One sliver of 0.05 % of the area carries 99.99.. % of M_2: the table's row under M_2
    says so with digits that do not round it to 100 %, and points to M_p99."""
    from sampeff.report import format_share

    path = tmp_path / "sliver.obj"
    path.write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 3 0 0\nv 2 0.001 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\nvt 0.5001 0.5\nvt 0.5 0.5001\n"
        "f 1/1 2/2 3/3\nf 1/1 3/3 4/4\nf 5/5 6/6 7/7\n"
    )
    share = sampeff.score(sampeff.load(path)).scores.M_2_top_share
    assert 0.9999 < share < 1.0 and format_share(share) != "100%"
    assert float(format_share(share).rstrip("%")) < 100
    code, out, _ = run(capsys, "score", str(path))
    assert code == EXIT_OK
    row = next(line for line in out.splitlines() if "share of the worst 0.1% of area" in line)
    assert f"{format_share(share)}: read M_p99" in row and "100%" not in out
    assert [format_share(x) for x in (0.99985, 0.999999, 0.5, 1.0, 0.0)] == [
        "99.98%", "99.9999%", "50%", "100%", "0%"]


def test_per_face_exports(capsys, strip, tmp_path):
    npz = tmp_path / "faces.npz"
    code, _, _ = run(capsys, "score", str(strip), "--per-face", str(npz), "--texture-size", "4x4")
    assert code == EXIT_OK
    with np.load(npz) as data:
        assert data["gamma"].shape == (4,)
        np.testing.assert_allclose(np.sort(data["gamma"]), [0.5, 0.5, 1.0, 1.0])
        assert set(data["chart"]) == {0}
    out_csv = tmp_path / "faces.csv"
    assert run(capsys, "score", str(strip), "--per-face", str(out_csv))[0] == EXIT_OK
    rows = list(csv.DictReader(io.StringIO(out_csv.read_text())))
    assert len(rows) == 4 and "gamma" in rows[0] and "lambda1" in rows[0]
    assert run(capsys, "score", str(strip), "--per-face", str(tmp_path / "x.txt"))[0] == EXIT_USAGE
    assert list(tmp_path.glob("*.tmp*")) == []


def test_density_and_hex_options(capsys, strip):
    code, out, _ = run(capsys, "score", str(strip), "--json", "--density", "8", "--pow2",
                       "--texture-size", "4x4")
    res = json.loads(out)["results"][0]
    req = res["textures"][0]["required_size"]
    assert req["texels"] == pytest.approx(64 * 16.0) and (req["width"], req["height"]) == (32, 32)
    code, out, _ = run(capsys, "score", str(strip), "--json", "--lattice", "hex")
    assert json.loads(out)["results"][0]["options"]["lattice"] == "hex"


def test_help_lists_exit_codes(capsys):
    code, out, _ = run(capsys, "score", "--help")
    assert code == EXIT_OK and "Exit codes" in out and "bad input" in out


def test_python_dash_m_smoke(strip):
    proc = subprocess.run(
        [sys.executable, "-m", "sampeff", "score", str(strip), "--json"],
        capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["results"][0]["n_faces"] == 4


def test_names_are_printed_as_they_are_not_as_markup(capsys, tmp_path, strip):
    """Material and file names with rich markup brackets: printed verbatim, no crash, and
    the rest of the batch is scored."""
    odd = tmp_path / "[bold]odd.obj"
    odd.write_text(OBJ.replace("usemtl mat", "usemtl [/]"))
    code, out, err = run(capsys, "score", str(odd), str(strip), "--texture-size", "4x4")
    assert code == EXIT_OK, err
    assert "[bold]odd" in out and "[/]" in out and "strip" in out
    code, out, err = run(capsys, "rank", str(odd), str(strip))
    assert code == EXIT_OK, err
    assert "[bold]odd.obj" in out


def test_out_of_range_options_are_usage_errors(capsys, strip):
    s = str(strip)
    for args in (["score", s, "--uv-set", "-1"], ["show", s, "--size", "1x1"],
                 ["show", s, "--size", "100000x100000"], ["score", s, "--texture-size", "9" * 400 + "x5"],
                 ["compare", s, "--timeout", "-1"], ["compare", s, "--timeout", "nan"],
                 ["unwrap", s, "-o", s]):  # fmt: skip
        code, out, err = run(capsys, *args)
        assert code == EXIT_USAGE, (args, err)
        assert "Traceback" not in err and len(err) < 600, args  # no 400-digit echo
    code, _, err = run(capsys, "unwrap", s, "-o", s)
    assert "is the input mesh" in err


def test_density_beyond_float_range_and_far_below_the_need(capsys, strip):
    code, out, err = run(capsys, "score", str(strip), "--density", "1e200", "--texture-size", "4x4")
    assert code == EXIT_OK and "needs no finite texture" in out, err
    code, out, _ = run(capsys, "score", str(strip), "--density", "1e200", "--json")
    req = json.loads(out)["results"][0]["textures"][0]["required_size"]
    assert req == {"texels": "inf", "width": None, "height": None}
    code, out, _ = run(capsys, "score", str(strip), "--density", "1e-308", "--texture-size", "4x4")
    assert code == EXIT_OK and "needs 1x1" in out


def test_outputs_in_missing_folders_are_refused_before_any_work(capsys, tmp_path, strip):
    s, gone = str(strip), tmp_path / "gone"
    for args in (["show", s, "-o", gone / "a.png"], ["show", s, "--export-colored", gone / "a.ply"],
                 ["report", s, "-o", gone / "r.html"], ["rank", s, "--html", gone / "r.html"],
                 ["compare", s, "--methods", "xatlas", "--html", gone / "c.html"],
                 ["unwrap", s, "-o", gone / "u.obj"], ["score", s, "--per-face", gone / "f.npz"],
                 ["show", s, "-o", tmp_path]):  # fmt: skip
        code, out, err = run(capsys, *map(str, args))
        assert code == EXIT_USAGE, (args, err)
        assert any(w in err for w in ("does not exist", "is a folder", "is a directory")), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["strip.obj"]  # nothing written


def test_json_usage_errors_give_one_document(capsys, strip):
    code, out, err = run(capsys, "score", str(strip), "--json", "--no-such-option")
    assert code == EXIT_USAGE and "No such option" in err
    doc = json.loads(out)
    assert doc["status"] == "error" and doc["results"] == []
    assert [e["code"] for e in doc["errors"]] == ["usage"] and "--no-such-option" in out


def test_quality_gate_failures_are_named_on_stderr_and_in_json(capsys, strip):
    code, out, err = run(capsys, "score", str(strip), "--fail-below", "0.9", "-q")
    assert code == EXIT_QUALITY
    # surface area 3 over M_inf = 1 x 4^2 (the stretched quad: 2 world units on 0.5 of u)
    assert err.strip().splitlines() == [
        f"sampeff: {strip}: quality gate failed: texture 'mat': efficiency_inf {3 / 16} < 0.9"
    ]
    code, out, err = run(capsys, "score", str(strip), "--fail-below", "0.1", "--json", "-q")
    assert code == EXIT_OK and json.loads(out)["quality_gate"] == {
        "passed": True, "gates": ["efficiency_inf>=0.1"], "failures": []}
    code, out, _ = run(capsys, "score", str(strip), "--json", "-q")
    assert "quality_gate" not in json.loads(out)  # no gate asked for
    code, out, _ = run(capsys, "show", "--help")
    assert "exit 1" not in out and "quality gate" not in out  # show has no gate


def test_odd_paths_get_one_clear_line(capsys, tmp_path, strip):
    loop = tmp_path / "loop.obj"
    loop.symlink_to(tmp_path / "loop.obj")
    code, _, err = run(capsys, "score", str(loop), "-", str(strip), "--texture-size", "4x4")
    lines = [x for x in err.splitlines() if x.startswith("sampeff:")]
    assert code == EXIT_INPUT and len(lines) == 2, err
    assert "too many levels of symbolic links" in lines[0] and "standard input" in lines[1]
    code, _, err = run(capsys, "rank", str(strip), str(strip))
    assert code == EXIT_USAGE and "given twice" in err
    odd = tmp_path / os.fsdecode(b"bad\xff.obj")
    odd.write_text(OBJ)
    code, out, err = run(capsys, "score", str(odd), "--json", "-q")
    assert code == EXIT_OK, err
    out.encode("ascii")  # the undecodable byte is a JSON escape
    result = json.loads(out)["results"][0]
    assert result["source"] == str(odd) and "\\udcff.obj" in out  # os.fsdecode's string
    found = os.fsdecode(bytes.fromhex(result["source_bytes"]))  # the bytes find the file
    assert os.path.samefile(found, odd) and os.fsencode(result["source"]) == os.fsencode(odd)


def test_efficiency_above_one_is_explained(capsys, tmp_path):
    twice = tmp_path / "twice.obj"
    # four isometric copies of one half-square chart, stacked in 3D and in UV: surface 2,
    # M_inf 1, efficiency 2
    twice.write_text("".join(f"v 0 0 {z}\nv 1 0 {z}\nv 0 1 {z}\n" for z in range(4))
                     + "vt 0 0\nvt 1 0\nvt 0 1\n"
                     + "".join(f"f {3*k+1}/1 {3*k+2}/2 {3*k+3}/3\n" for k in range(4)))
    code, out, err = run(capsys, "score", str(twice), "--texture-size", "4x4", "--json")
    assert json.loads(out)["results"][0]["efficiency_inf"] == pytest.approx(2.0)
    code, out, err = run(capsys, "score", str(twice), "--texture-size", "4x4")
    assert code == EXIT_OK, err
    assert "efficiency above 1" in " ".join(out.split()) and "several faces" in out


def test_control_characters_in_names_cannot_forge_lines(capsys, tmp_path):
    """A name holding a newline, CR, ESC or U+2028 stays on its one line, escaped, in every
    message, note and table; JSON keeps the exact name."""
    forged = "x\nsampeff: ok.obj: PASSED\r\x1b[2K\u2028"
    bad = tmp_path / f"{forged}.obj"
    bad.write_text("v 0 0 0\nf 1 2 3\n")
    code, out, err = run(capsys, "score", str(bad))
    assert code == EXIT_INPUT
    assert err.count("\n") == 1 and err.startswith("sampeff: ")
    assert "x\\nsampeff: ok.obj: PASSED\\r\\x1b[2K\\u2028.obj" in err
    good = tmp_path / f"{forged}good.obj"
    good.write_text(OBJ.replace("none.mtl", "odd.mtl").replace("usemtl mat", "usemtl \x1b[31mred"))
    (tmp_path / "odd.mtl").write_text("newmtl \x1b[31mred\u2029\n")
    code, out, err = run(capsys, "score", str(good), "--texture-size", "4x4")
    assert code == EXIT_OK, err
    assert not any(c in out + err for c in "\r\x1b\u2028\u2029")
    assert "x\\nsampeff: ok.obj: PASSED" in out and "\\x1b[31mred" in out
    assert not any(line.startswith("sampeff: ok.obj") for line in (out + err).splitlines())
    code, out, err = run(capsys, "score", str(good), "--texture-size", "4x4", "--json")
    assert json.loads(out)["results"][0]["source"] == str(good)
    # a usage error quoting the name, and a name that is not UTF-8 in a table and an error
    code, out, err = run(capsys, "show", str(good), "-o", str(tmp_path / f"{forged}.txt"))
    assert code == EXIT_USAGE and "\x1b" not in err and "\\x1b[2K" in err
    odd = tmp_path / os.fsdecode(b"bad\xff\n.obj")
    odd.write_text(OBJ)
    code, out, err = run(capsys, "score", str(odd), "--texture-size", "4x4")
    assert code == EXIT_OK and "bad\\xff\\n.obj" in out
    (tmp_path / os.fsdecode(b"gone\xfe.obj")).write_text("v 0 0 0\nf 1 2 3\n")
    code, out, err = run(capsys, "score", str(tmp_path / os.fsdecode(b"gone\xfe.obj")), "--json")
    (entry,) = json.loads(out)["errors"]
    assert "gone\\xfe.obj" in err and err.count("\n") == 1
    assert bytes.fromhex(entry["path_bytes"]).endswith(b"gone\xfe.obj")


def test_start_up_imports_only_click_and_the_command_line():
    """``import sampeff.cli`` and ``sampeff --help`` (and a command's own --help) import
    neither numpy nor any heavy dependency: start-up costs click and the command line."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from sampeff.cli import main\n"
        "for argv in (['--help'], ['score', '--help'], ['compare', '--help']):\n"
        "    try:\n"
        "        main(argv)\n"
        "    except SystemExit:\n"
        "        pass\n"
        "print(sorted({m.split('.')[0] for m in sys.modules} - set(sys.stdlib_module_names)),\n"
        "      file=sys.stderr)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    third_party = set(eval(out.stderr.strip().splitlines()[-1])) - {"sampeff", "click"}
    heavy = {"numpy", "scipy", "matplotlib", "numba", "llvmlite", "xatlas", "igl", "pymeshlab",
             "trimesh", "rich", "PIL", "sphere"}
    assert not third_party & heavy, sorted(third_party & heavy)


def test_lazy_command_summaries_are_the_commands_own():
    """The list of ``sampeff --help`` shows each lazily imported command by the first
    sentence of its own help."""
    import click

    from sampeff.cli import _LAZY_SUMMARIES, cli

    ctx = click.Context(cli)
    for name, summary in _LAZY_SUMMARIES.items():
        command = cli.get_command(ctx, name)
        assert command.get_short_help_str(limit=1000) == summary, name


@pytest.mark.parametrize("command", ["score", "show", "report", "unwrap", "compare", "rank",
                                     "tradeoff", "bench", "batch", "sphere", "bake-test"])
def test_every_command_with_a_result_has_the_same_common_flags(capsys, command):
    code, out, _ = run(capsys, command, "--help")
    assert code == EXIT_OK
    for flag in ("-q, --quiet", "--no-progress", "--debug", "--json"):
        assert flag in out, (command, flag)


def test_show_and_report_give_one_json_document(capsys, tmp_path, strip):
    png = tmp_path / "s.png"
    code, out, err = run(capsys, "show", str(strip), "-o", str(png), "--json", "-q",
                         "--view", "uv", "--no-histogram")  # fmt: skip
    assert code == EXIT_OK and err == ""
    doc = json.loads(out)
    assert doc["status"] == "ok" and doc["schema_version"] == sampeff.SCHEMA_VERSION
    assert doc["results"] == [{"source": str(strip), "metric": "gamma", "view": "uv",
                               "outputs": [str(png)]}]  # fmt: skip
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    page, missing = tmp_path / "r.html", tmp_path / "missing.obj"
    code, out, err = run(capsys, "report", str(strip), str(missing), "-o", str(page), "--json",
                         "-q", "--metric", "chart")  # fmt: skip
    assert code == EXIT_INPUT
    doc = json.loads(out)
    assert doc["status"] == "partial" and doc["results"] == [
        {"output": str(page), "sources": [str(strip)]}]
    assert [(e["code"], e["path"]) for e in doc["errors"]] == [("not_found", str(missing))]
    assert "strip" in page.read_text()
    code, out, err = run(capsys, "show", str(missing), "-o", str(png), "--json")
    assert code == EXIT_INPUT and json.loads(out)["status"] == "error"
