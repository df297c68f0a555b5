"""The report as data and as text: to_dict's keys, the schema version, json_safe and the
formatting of the lines under the table."""

import dataclasses
import json
import math

import numpy as np
import pytest

import sampeff
from sampeff import report as report_module
from sampeff.mesh import make_uvmesh
from sampeff.report import (
    SCHEMA_VERSION,
    format_number,
    format_share,
    json_safe,
    report_header,
    report_lines,
)
from sampeff.aggregate import SCORE_NAMES, Scores

#: the scores' fields, in the order to_dict writes them (every score name among them)
SCORE_FIELDS = [f.name for f in dataclasses.fields(Scores)]

#: the keys of Report.to_dict around the scores and the defect counts, in order
HEAD_KEYS = ["source", "n_faces", "n_vertices", "n_uv", "n_polygons", "n_faces_without_uv",
             "notes", "options"]  # fmt: skip
DEFECT_KEYS = ["n_charts", "n_mirrored_charts", "n_foldovers", "n_degenerate_uv",
               "n_degenerate_3d", "n_uv_outside_unit"]  # fmt: skip
TAIL_KEYS = ["worst_faces", "textures", "charts", "references", "timings"]
TEXTURE_KEYS = ["name", "image", "size", "size_source", "domain_size", "tile", *SCORE_FIELDS,
                "n_charts", "n_foldovers", "overlap", "M_inf_chart_optimal",
                "M_2_chart_optimal", "coverage_grid", "coverage_reason"]  # fmt: skip


def strip_mesh():
    """Two unit-height quads side by side: the left one isometric to its UV square of half a
    texture, the right one twice as wide in 3D over the same UV width."""
    v = [[0.0, 0, 0], [1, 0, 0], [3, 0, 0], [0, 1, 0], [1, 1, 0], [3, 1, 0]]
    uv = [[0.0, 0], [0.5, 0], [1, 0], [0, 0.5], [0.5, 0.5], [1, 0.5]]
    f = [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]]
    return make_uvmesh(v, f, uv, f, source="strip")


@pytest.fixture
def strip_report():
    return sampeff.score(strip_mesh(), texture_size=(4, 4))


def test_to_dict_keys_in_order(strip_report):
    d = strip_report.to_dict()
    assert list(d) == HEAD_KEYS + SCORE_FIELDS + DEFECT_KEYS + TAIL_KEYS
    assert list(d["textures"][0]) == TEXTURE_KEYS
    assert set(SCORE_NAMES) <= set(SCORE_FIELDS)
    assert set(d["worst_faces"][0]) == {"face", "gamma", "lambda1", "uv_area", "area_3d",
                                        "chart", "texture"}  # fmt: skip
    assert list(d["charts"][0])[0] == "id" and len(d["charts"]) == d["n_charts"] == 1
    assert "charts" not in strip_report.to_dict(charts=False)
    density = sampeff.score(strip_mesh(), texture_size=(4, 4), density=8.0).to_dict()
    keys = list(density)
    assert keys[keys.index("worst_faces") + 1] == "required_texels"
    assert set(density["textures"][0]["required_size"]) == {"texels", "width", "height"}


def test_to_dict_values_are_the_closed_form(strip_report):
    """Texels of 1/8 UV: the left square samples 1 world unit over 2 texels (Γ = 0.5), the
    right one 2 units over 2 texels along x (Γ = 1); M = W·H·Γ_max², M_2 area-weighted."""
    d = strip_report.to_dict()
    assert d["M_inf"] == pytest.approx(16.0, rel=1e-12)
    assert d["M_2"] == pytest.approx(16 * (1 * 0.25 + 2 * 1.0) / 3, rel=1e-12)
    assert d["surface_area"] == pytest.approx(3.0, rel=1e-12)
    assert d["utilization"] == pytest.approx(0.5, rel=1e-12)
    assert (d["n_faces"], d["n_vertices"], d["n_uv"], d["n_charts"]) == (4, 6, 6, 1)
    assert d["options"]["texture_size"] == [4, 4] and d["options"]["lattice"] == "rect"
    tex = d["textures"][0]
    assert tex["size"] == [4, 4] and tex["size_source"] == "option"
    assert tex["domain_size"] == [4.0, 4.0] and tex["tile"] is None
    assert {w["gamma"] for w in d["worst_faces"]} == {1.0, 0.5}


def test_to_dict_is_a_new_copy_each_call(strip_report):
    d = strip_report.to_dict()
    d["options"]["lattice"] = "changed"
    d["notes"].append("changed")
    d["textures"][0]["name"] = "changed"
    again = strip_report.to_dict()
    assert again["options"]["lattice"] == "rect" and again["notes"] == []
    assert again["textures"][0]["name"] == "default"


def test_schema_version():
    assert SCHEMA_VERSION == 1 and isinstance(SCHEMA_VERSION, int)
    assert sampeff.SCHEMA_VERSION is report_module.SCHEMA_VERSION


def test_json_safe_nan_and_inf():
    doc = {"a": [1.0, math.nan, math.inf, -math.inf], "b": (np.float32(0.5), np.int64(3)),
           "c": np.array([np.nan, 2.0]), "d": {"e": np.float64(-np.inf), 7: None},
           "f": True, "g": "text"}  # fmt: skip
    out = json_safe(doc)
    assert out == {"a": [1.0, None, "inf", "-inf"], "b": [0.5, 3], "c": [None, 2.0],
                   "d": {"e": "-inf", "7": None}, "f": True, "g": "text"}  # fmt: skip
    assert type(out["b"][1]) is int and type(out["b"][0]) is float
    json.dumps(out, allow_nan=False)
    assert doc["a"][1] != doc["a"][1]  # the input is left as it was (NaN)


def test_json_safe_file_names_that_are_not_utf8():
    out = json_safe({"source": "bad\udcffname.obj", "path": "ok.obj"})
    assert out == {"source": "bad\udcffname.obj", "source_bytes": "626164ff6e616d652e6f626a",
                   "path": "ok.obj"}  # fmt: skip
    assert bytes.fromhex(out["source_bytes"]) == b"bad\xffname.obj"
    # a key of that name already there is kept
    assert json_safe({"p": "x\udcff", "p_bytes": "given"}) == {"p": "x\udcff", "p_bytes": "given"}


def test_a_report_with_nan_is_strict_json():
    """No overlap grid: the overlap is NaN, and json_safe makes the report strict JSON."""
    r = sampeff.score(strip_mesh(), texture_size=(4, 4), coverage_resolution=0)
    assert math.isnan(r.textures[0].overlap)
    doc = json.loads(json.dumps(json_safe(r.to_dict()), allow_nan=False))
    assert doc["textures"][0]["overlap"] is None and doc["M_inf"] == pytest.approx(16.0)


@pytest.mark.parametrize(("x", "text"), [
    (19.7392088, "19.74"), (1234567.0, "1.235e+06"), (0.000123456, "1.235e-04"), (0.0, "0"),
    (1e-3, "0.001"), (999999.0, "1e+06"), (math.nan, "-"), (None, "-"), (math.inf, "inf"),
    (-math.inf, "-inf"), (-2.5, "-2.5"),
])  # fmt: skip
def test_format_number(x, text):
    assert format_number(x) == text


@pytest.mark.parametrize(("x", "text"), [
    (0.0924, "9.24%"), (0.99985, "99.98%"), (0.999999, "99.9999%"), (1.0, "100%"),
    (0.0, "0%"), (2e-9, "2e-07%"), (math.nan, "-"), (None, "-"),
    (1 - 2**-53, "99.99999999999999%"),
])  # fmt: skip
def test_format_share(x, text):
    assert format_share(x) == text


def test_report_lines_of_the_strip(strip_report):
    header = report_header(strip_report)
    assert header.startswith("strip: 4 triangles; domain unit (")
    assert header.endswith("); lattice rect")
    lines = report_lines(strip_report)
    assert lines[0] == ("charts 1 (0 mirrored), fold-overs 0, zero-UV-area faces 0, zero-area "
                        "faces 0, faces with UVs outside [0,1] 0")  # fmt: skip
    assert lines[2] == ("surface area 3 over the scored faces, which the efficiencies are "
                        "taken over; unscored 0 (zero-UV-area faces, left out)")  # fmt: skip
    assert lines[3].startswith("worst face ") and "Gamma 1 world units/texel" in lines[3]
    assert "(UV area 2 texels, 3D area 1)" in lines[3]
    assert not any("sizes marked ?" in line for line in lines)  # the size was given
    strict = report_lines(sampeff.score(strip_mesh(), texture_size=(4, 4), strict=True))
    assert strict[2].startswith("surface area 3, every face (--strict scores the zero-UV-area")


def test_report_lines_name_assumed_sizes_and_required_sizes():
    r = sampeff.score(strip_mesh(), density=8.0)  # no image: the default size is assumed
    lines = report_lines(r)
    assert r.textures[0].size_source == "assumed"
    assert ("sizes marked ? are assumed (no readable image): densities scale with it, M does "
            "not") in lines  # fmt: skip
    n, w, h = r.textures[0].required_size
    n99, w99, h99 = r.textures[0].required_size_p99
    assert (n, w, h) == (1024, 32, 32) and (n99, w99, h99) == (1024, 32, 32)  # M_inf = M_p99
    assert (f"default: 8 texels/unit everywhere needs {w}x{h} ({format_number(n)} texels); "
            f"on 99% of the surface {w99}x{h99} ({format_number(n99)} texels)") in lines
