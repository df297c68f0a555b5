"""sampeff.rows and score --format summary|csv|jsonl, --per-texture; folders as arguments."""

import csv
import io
import json
import os

import pytest
from test_gate import TWO_QUADS

from sampeff.cli import EXIT_INPUT, EXIT_OK, EXIT_QUALITY, EXIT_USAGE, main


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def assets(tmp_path):
    """assets/a.obj (one texture), assets/sub/b.obj (two), notes, a symlink out of it."""
    top = tmp_path / "assets"
    (top / "sub").mkdir(parents=True)
    (top / "a.obj").write_text(TWO_QUADS.format(left="mat", right="mat"))
    (top / "sub" / "b.obj").write_text(TWO_QUADS.format(left="left", right="right"))
    (top / "notes.txt").write_text("not a mesh")
    outside = tmp_path / "outside.obj"
    outside.write_text(TWO_QUADS.format(left="mat", right="mat"))
    os.symlink(outside, top / "link.obj")
    return top


# the strip at 4x4: M_inf = 16 (Γ 1 on the stretched quad), M_2 = 16 (0.25 + 2) / 3 = 12,
# M_p99 = 16, efficiency_2 = 3 / 12, density_p01 = 1 texel per unit
A = {"n_faces": 4, "M_inf": 16.0, "M_2": 12.0, "M_p99": 16.0, "efficiency_2": 0.25,
     "density_p01": 1.0}  # fmt: skip


def test_a_folder_scores_its_mesh_files_sorted_and_says_how_many(capsys, assets):
    code, out, err = run(capsys, "score", assets, "--texture-size", "4x4", "--json")
    assert code == EXIT_OK, err
    doc = json.loads(out)
    assert [r["source"] for r in doc["results"]] == [str(assets / "a.obj"),
                                                     str(assets / "sub" / "b.obj")]  # fmt: skip
    assert f"sampeff: {assets}: 2 mesh files found" in err
    assert f"note: {assets / 'link.obj'}: skipped: symlink leads out of {assets}" in err
    code, out, err = run(capsys, "score", assets, "--glob", "b.*", "--json", "-q")
    assert [r["source"] for r in json.loads(out)["results"]] == [str(assets / "sub" / "b.obj")]
    assert err == ""


def test_a_folder_without_mesh_files_is_bad_input_in_one_line(capsys, tmp_path):
    (tmp_path / "empty").mkdir()
    code, out, err = run(capsys, "score", tmp_path / "empty")
    assert code == EXIT_INPUT and out == ""
    assert err.strip().splitlines() == [
        f"sampeff: {tmp_path / 'empty'}: is a directory, expected a mesh file; no .obj, .gltf, "
        ".glb, .ply files found under it"]


def test_summary_is_one_aligned_line_per_file_with_the_gate(capsys, assets):
    code, out, err = run(capsys, "score", assets, "--texture-size", "4x4", "--format", "summary",
                         "-q", "--gate", "efficiency_2>=0.2")  # fmt: skip
    assert code == EXIT_QUALITY  # b.obj's right texture: efficiency_2 = 2 / 16
    head, *lines = out.splitlines()
    assert head.split() == ["file", "faces", "M_inf", "M_2", "M_p99", "eff_2", "dens_p01", "gate"]
    assert len(lines) == 2
    assert lines[0].split() == [str(assets / "a.obj"), "4", "16", "12", "16", "0.25", "1", "pass"]
    # b.obj: left Γ 0.5 and right Γ 1 on two 4x4 textures: M_inf 4 + 16, M_2 = 4 + 16,
    # M_p99 = 4 + 16, efficiency_2 = 3 / 20
    assert lines[1].split() == [str(assets / "sub" / "b.obj"), "4", "20", "20", "20", "0.15",
                                "1", "FAIL", "(1)"]  # fmt: skip
    # aligned: the columns end where the header's do
    assert [head.index("M_inf") + 5, head.index("gate")] == [
        lines[0].index(" 16 ") + 3, lines[0].index("pass")]


def test_csv_and_jsonl_give_one_row_per_file_or_per_texture(capsys, assets):
    code, out, _ = run(capsys, "score", assets, "--texture-size", "4x4", "--format", "csv", "-q")
    assert code == EXIT_OK
    rows = list(csv.DictReader(io.StringIO(out)))
    assert [r["path"] for r in rows] == [str(assets / "a.obj"), str(assets / "sub" / "b.obj")]
    for key, value in A.items():
        assert float(rows[0][key]) == pytest.approx(value), key
    assert rows[1]["n_textures"] == "2" and rows[0]["gate"] == ""
    code, out, _ = run(capsys, "score", assets, "--texture-size", "4x4", "--format", "jsonl",
                       "--per-texture", "-q", "--gate", "M_p99<=10", "--density", "2")  # fmt: skip
    assert code == EXIT_QUALITY
    rows = [json.loads(line) for line in out.splitlines()]
    assert [(os.path.basename(r["path"]), r["texture"]) for r in rows] == [
        ("a.obj", "mat"), ("b.obj", "left"), ("b.obj", "right")]
    assert [r["M_p99"] for r in rows] == [pytest.approx(16.0), pytest.approx(4.0),
                                          pytest.approx(16.0)]  # fmt: skip
    assert [r["gate"] for r in rows] == ["fail", "pass", "fail"]
    # 2 texels per unit: 4 · M -> 64 texels (8x8) where Γ is 1, 16 (4x4) where it is 0.5
    assert [r["required_size_p99"] for r in rows] == [[8, 8], [4, 4], [8, 8]]
    assert [r["n_below_density_p99"] for r in rows] == [0, 0, 0]


def test_rows_keep_going_past_a_bad_file(capsys, assets, tmp_path):
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nf 1 2 3\n")
    code, out, err = run(capsys, "score", bad, assets / "a.obj", "--format", "jsonl", "-q")
    assert code == EXIT_INPUT
    first, second = (json.loads(line) for line in out.splitlines())
    assert first["status"] == "error" and first["path"] == str(bad) and "bad.obj" in first["error"]
    assert second["status"] == "ok" and second["n_faces"] == 4
    code, out, err = run(capsys, "score", assets / "a.obj", "--per-texture")
    assert code == EXIT_USAGE and "--per-texture: needs --format summary, csv or jsonl" in err


def test_the_table_shows_both_sizes_and_piped_lines_do_not_wrap(capsys, assets):
    code, out, _ = run(capsys, "score", assets / "a.obj", "--texture-size", "4x4",
                       "--density", "1000", "-q")  # fmt: skip
    assert code == EXIT_OK
    cells = [[c.strip() for c in line.split("│") if c.strip()] for line in out.splitlines()]
    # 1000² · 16 texels: 4000x4000 both ways (Γ is 1 on 2/3 of the surface)
    assert ["size for 1000/unit everywhere", "4000x4000"] in cells
    assert ["size for 1000/unit on 99%", "4000x4000"] in cells
    # piped: the header is one line, however long the path
    assert out.splitlines()[0] == (f"{assets / 'a.obj'}: 4 triangles; domain unit (all UVs "
                                   "inside [0, 1]); lattice rect")  # fmt: skip
    needs = [line for line in out.splitlines() if "texels/unit everywhere needs" in line]
    assert needs == ["mat: 1000 texels/unit everywhere needs 4000x4000 (1.600e+07 texels); "
                     "on 99% of the surface 4000x4000 (1.600e+07 texels)"]  # fmt: skip


def test_per_texture_summary_stays_aligned_with_long_texture_names(capsys, tmp_path):
    long = "a_material_name_far_longer_than_the_column_" * 2
    mesh = tmp_path / "m.obj"
    mesh.write_text(TWO_QUADS.format(left="x", right=long))
    code, out, _ = run(capsys, "score", mesh, "--texture-size", "4x4", "--format", "summary",
                       "--per-texture", "-q")  # fmt: skip
    assert code == EXIT_OK
    head, *lines = out.splitlines()
    assert [len(line) for line in lines] == [len(head)] * 2  # every line as long as the header
    assert lines[0].startswith(f"{mesh} [x] ") and f"{mesh} [a_material_…_the_column_]" in lines[1]
    assert lines[1].split()[-6:] == ["2", "16", "16", "16", "0.125", "1"]  # the stretched quad
