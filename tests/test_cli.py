"""The command line, in process (click) plus one subprocess smoke test."""

import csv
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
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["results"][0]["n_faces"] == 4
