"""sampeff.optimize.compare.optimized_ranking and compare --optimize: each method's layout optimised,
ranked beside it."""

import json
import re

import numpy as np
import pytest
import shapes

import sampeff
from sampeff.cli import EXIT_OK, EXIT_USAGE, main
from sampeff.errors import InvalidOptionError
from sampeff.io import load_mesh, save_mesh
from sampeff.optimize.compare import optimized_ranking
from sampeff.unwrap import Entry, Ranking, compare


@pytest.fixture(scope="module")
def cylinder():
    return shapes.capped_cylinder(24, 6)


@pytest.fixture
def cylinder_obj(tmp_path, cylinder):
    path = tmp_path / "cylinder.obj"
    save_mesh(shapes.with_planar_uv(*cylinder), path)
    return path


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err



def _optimized_pairs(ranking):
    by = {e.label: e for e in ranking.entries}
    return [(by[e.optimized_from], e) for e in ranking.entries if e.optimized_from]


def test_optimized_layouts_of_a_4_to_1_chart_have_the_closed_forms(cylinder):
    # affine: stretched to a square, the chart fills the atlas at isometric density (M_inf
    # 16 -> 1 up to xatlas's raster); scale alone gains nothing in a square atlas
    method = [("square", shapes.stretched_square)]
    ranking = optimized_ranking(compare(cylinder, method), {"padding": 0})
    ((made, opt),) = _optimized_pairs(ranking)
    assert (made.label, opt.label) == ("square", "square+optimize")
    assert made.report.scores.M_inf == pytest.approx(16.0, rel=1e-12)
    assert opt.optimize_info.objective == "inf"  # from rank_by efficiency_inf
    assert 1.0 <= opt.report.scores.M_inf <= 16.0 / 12
    assert [e.label for e in ranking.entries] == ["square+optimize", "square"]
    np.testing.assert_array_equal(opt.mesh.faces, made.mesh.faces)  # charts stay charts
    assert opt.n_charts == made.n_charts == 1 and opt.report.defects["n_foldovers"] == 0
    scale = optimized_ranking(compare(cylinder, method), {"padding": 0, "transform": "scale"})
    ((made, opt),) = _optimized_pairs(scale)
    assert opt.report.scores.M_inf == pytest.approx(16.0, rel=1e-9)


def test_an_optimized_layout_is_never_worse_on_its_objective_and_repeats(cylinder):
    runs = [optimized_ranking(compare(cylinder, ["xatlas", "lscm"], rank_by="M_p99", jobs=2),
                              jobs=2) for _ in range(2)]  # fmt: skip
    pairs = _optimized_pairs(runs[0])
    assert sorted(o.label for _, o in pairs) == ["lscm+optimize", "xatlas+optimize"]
    for made, opt in pairs:
        assert opt.status == "ok" and opt.optimize_info.objective == "p99"
        assert opt.report.scores.M_p99 <= made.report.scores.M_p99
        # what sampeff.optimize reports is what the ranking scored
        assert opt.optimize_info.after["M_p99"] == opt.report.scores.M_p99
        assert opt.time > made.time
    first, second = ({e.label: e.report.scores.as_dict() for e in r.entries} for r in runs)
    assert json.dumps(first, sort_keys=True) == json.dumps(second, sort_keys=True)
    assert [e.label for e in runs[0].entries] == [e.label for e in runs[1].entries]


def test_optimize_options_are_checked_before_any_worker():
    hanging = Ranking("x", 1, "efficiency_inf", [Entry("hang", None, {}, "ok")])
    with pytest.raises(InvalidOptionError, match="optimize: no option 'objectve'"):
        optimized_ranking(hanging, {"objectve": "inf"})
    with pytest.raises(InvalidOptionError, match="padding: expected an integer from 0 to 32"):
        optimized_ranking(hanging, {"padding": 40})
    with pytest.raises(InvalidOptionError, match="optimize: expected True or a dict"):
        optimized_ranking(hanging, "inf")


def test_compare_command_optimize(capsys, tmp_path, cylinder_obj):
    code, _, err = run(capsys, "compare", cylinder_obj, "--objective", "inf")
    assert code == EXIT_USAGE and "only with --optimize" in err
    out_dir = tmp_path / "layouts"
    code, out, err = run(capsys, "compare", cylinder_obj, "--methods", "xatlas", "--optimize",
                         "--objective", "2", "--keep-shape", "--output-dir", out_dir,
                         "--json")  # fmt: skip
    assert code == EXIT_OK, err
    entries = {e["label"]: e for e in json.loads(out)["results"][0]["entries"]}
    opt = entries["xatlas+optimize"]
    assert opt["optimized_from"] == "xatlas" and entries["xatlas"]["optimized_from"] is None
    assert opt["optimize"]["objective"] == "2" and opt["optimize"]["transform"] == "similarity"
    assert opt["scores"]["M_2"] <= entries["xatlas"]["scores"]["M_2"]
    assert opt["optimize"]["gain"] == pytest.approx(
        entries["xatlas"]["scores"]["M_2"] / opt["scores"]["M_2"], rel=1e-12)
    written = load_mesh(out_dir / "cylinder.xatlas_optimize.obj")
    assert sampeff.score(written).scores.M_2 == pytest.approx(opt["scores"]["M_2"], rel=1e-6)
    code, out, err = run(capsys, "compare", cylinder_obj, "--methods", "xatlas", "--optimize")
    assert code == EXIT_OK, err
    assert re.search(r"optimize: xatlas: M_inf \S+ -> \S+ \(", out)
