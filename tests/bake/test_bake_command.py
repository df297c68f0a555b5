"""``sampeff bake-test`` in process: output, JSON document, pictures, errors and exit codes."""

import json

import pytest

from sampeff.cli import EXIT_INPUT, EXIT_OK, EXIT_USAGE, main

MESH = "meshes/sphere-cube.obj"
SMALL = ["--texels", "4096,16384", "--points", "4000", "--realizations", "2"]


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_has_one_entry_per_size_and_seam_mode(capsys):
    code, out, err = run(capsys, "bake-test", MESH, *SMALL, "--json")
    assert code == EXIT_OK
    doc = json.loads(out)
    assert doc["status"] == "ok" and doc["errors"] == [] and doc["schema_version"] >= 1
    (result,) = doc["results"]
    assert result["signal"] == "waves" and result["filter"] == "bilinear"
    assert result["points"] == 4000 and result["realizations"] == 2
    entries = result["entries"]
    assert [(e["texels"], e["seams"]) for e in entries] == [
        (4082, "ideal"), (4082, "dilate"), (16328, "ideal"), (16328, "dilate")
    ]  # 1536x256 scaled to 157x26 and 314x52  # fmt: skip
    for e in entries:
        assert {"size", "rms_error", "p999_error", "max_error", "k", "face_correlations"} <= set(e)
        assert set(e["predicted_texels"]) == {"M_inf", "M_inf_bound", "M_2", "M_2_bound",
                                              "M_bilinear"}  # fmt: skip
        assert 0 < e["rms_error"] <= e["p999_error"] <= e["max_error"]
    assert entries[0]["k"] == pytest.approx(1.0)
    assert entries[0]["size"] == [[157, 26]]


def test_table_and_picture(capsys, tmp_path):
    out_png = tmp_path / "errors.png"
    code, out, err = run(capsys, "bake-test", MESH, *SMALL, "--seams", "ideal", "--filter",
                         "lanczos", "-o", str(out_png))  # fmt: skip
    assert code == EXIT_OK
    assert "texels" in out and "p99.9" in out and "predicted texels" in out
    assert "dilate" not in out.split("predicted")[0].split("seams")[-1]
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"wrote {out_png}" in err


@pytest.mark.parametrize(
    "args, message",
    [
        (["--texels", "4096", "--sizes", "64x64"], "give one or the other"),
        (["--texels", "4k"], "expected positive texel counts"),
        (["--sizes", "0x4"], "expected positive sizes"),
        (["--frequency", "-2"], "positive finite number"),
        (["--seams", "none"], "Invalid value for '--seams'"),
        (["-o", "x.jpg"], "expected a .png path"),
        (["--sizes", "8192x8192"], "at most 33554432 texels"),
    ],
)
def test_usage_errors(capsys, args, message):
    code, out, err = run(capsys, "bake-test", MESH, "--points", "100", *args)
    assert code == EXIT_USAGE
    assert message in " ".join(err.split())


def test_usage_error_under_json_is_one_document(capsys):
    code, out, err = run(capsys, "bake-test", MESH, "--texels", "x", "--json")
    assert code == EXIT_USAGE
    doc = json.loads(out)
    assert doc["status"] == "error" and doc["errors"][0]["code"] == "usage"


def test_bad_input_is_one_line_and_exit_3(capsys, tmp_path):
    code, out, err = run(capsys, "bake-test", str(tmp_path / "gone.obj"), "--json")
    assert code == EXIT_INPUT
    assert json.loads(out)["errors"][0]["code"] == "not_found"
    assert err.count("\n") == 1 and "gone.obj" in err
    flat = tmp_path / "flat.obj"
    flat.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    code, out, err = run(capsys, "bake-test", str(flat))
    assert code == EXIT_INPUT and "no texture coordinates" in err


def test_listed_in_help(capsys):
    code, out, _ = run(capsys, "--help")
    assert code == EXIT_OK and "bake-test" in out
