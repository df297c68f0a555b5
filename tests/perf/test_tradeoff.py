"""The speed/accuracy trade: sampled M_2 against its interval, tradeoff rows and command."""

import json
import math

import numpy as np
import pytest

import sampeff
from sampeff.perf.bench import seamed_mesh
from sampeff.cli import EXIT_INPUT, EXIT_OK, EXIT_USAGE, main
from sampeff.io import save_mesh
from sampeff.mesh import make_uvmesh
from sampeff.perf.tradeoff import MIN_SAMPLE_FACES, format_tradeoff, sampled_m2, tradeoff_rows


def triangles(uv_scales):
    """One congruent right triangle per face (same 3D area), each in its own UV cell, its UV
    legs ``uv_scales[i]`` times the cell: face i's stretch Γ is inversely proportional to it."""
    n = len(uv_scales)
    k = math.ceil(math.sqrt(n))
    corner = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    xyz = np.concatenate([np.c_[corner + [2.0 * i, 0.0], np.zeros(3)] for i in range(n)])
    uv = np.concatenate([(np.array([i % k, i // k]) + s * corner) / k
                         for i, s in enumerate(uv_scales)])  # fmt: skip
    return make_uvmesh(xyz, np.arange(3 * n).reshape(n, 3), uv)


def few_heavy(n=300, heavy=3):
    """``n`` faces, ``heavy`` of them with 64 times the stretch of the others: they carry
    most of M_2, and a 10 % sample often misses them all."""
    return triangles([1 / 64] * heavy + [1.0] * (n - heavy))


def sampled_rows(doc):
    return {r["method"]: r for r in doc["rows"] if r["method"].startswith("sampled")}


def test_sampled_m2_is_within_its_interval_on_a_generated_mesh():
    mesh = seamed_mesh(20_000, seed=4)
    exact = sampeff.score(mesh).scores.M_2
    inside = 0
    for seed in range(20):
        est = sampled_m2(mesh, 0.01, seed=seed)
        assert est.low < est.value < est.high and est.n_sampled == round(0.01 * mesh.n_faces)
        inside += est.low <= exact <= est.high
    assert inside >= 17  # a 95 % interval: 19 of 20 expected
    est = sampled_m2(mesh, 0.1, seed=1)  # a fixed seed: reproducible, and inside
    assert est == sampled_m2(mesh, 0.1, seed=1)
    assert est.low <= exact <= est.high and abs(est.value / exact - 1) < 0.01
    full = sampled_m2(mesh, 1.0)  # every face: exact, no width
    assert full.value == pytest.approx(exact, rel=1e-12) and full.high - full.low < 1e-9 * exact


def test_sampled_m2_refuses_bad_fractions():
    with pytest.raises(ValueError, match=r"fraction: expected a number in \(0, 1\]"):
        sampled_m2(seamed_mesh(1000), 0.0)


def test_tradeoff_rows_compare_each_method_with_exact_float64():
    mesh = seamed_mesh(3200)  # 1 % of it: 32 faces, enough for a row
    doc = tradeoff_rows(mesh, repeat=1)
    ref = sampeff.score(mesh).scores
    assert doc["reference"]["M_inf"] == ref.M_inf and doc["n_faces"] == mesh.n_faces
    rows = {(r["method"], r["metric"]): r for r in doc["rows"]}
    assert rows[("exact Γ, float64 (every face)", "M_inf")]["rel_error"] == 0.0
    early = rows[("exact L∞ by the λ1 bound (early exit)", "M_inf")]
    assert early["value"] == ref.M_inf and early["faces_evaluated"] < mesh.n_faces
    assert rows[("λ1 bound, float64", "M_inf")]["value"] == ref.M_inf_bound >= ref.M_inf
    assert rows[("exact Γ, float32", "M_2")]["rel_error"] < 1e-4
    sampled = [r for r in doc["rows"] if r["ci"] is not None]
    assert len(sampled) == 2 and all(r["contains_exact"] is not None for r in sampled)
    for r in doc["rows"]:
        assert set(r) >= {"value", "exact", "rel_error", "time_s", "speedup", "faces_evaluated"}


def test_tradeoff_command(tmp_path, capsys):
    from sampeff.io import save_mesh

    mesh = seamed_mesh(2000)
    path = save_mesh(mesh, tmp_path / "m.glb")
    assert main(["tradeoff", path, "--json", "--repeat", "1"]) == EXIT_OK
    doc = json.loads(capsys.readouterr().out)
    assert doc["n_faces"] == mesh.n_faces
    assert doc["reference"]["M_inf"] == pytest.approx(sampeff.score(path).scores.M_inf, rel=1e-12)
    assert {r["metric"] for r in doc["rows"]} == {"M_inf", "M_2"}
    assert main(["tradeoff", path, "--repeat", "1"]) == EXIT_OK
    out = capsys.readouterr().out
    assert "sampled L², 1% of faces" in out and "float32" in out
    assert main(["tradeoff", str(tmp_path / "missing.obj")]) == 3


def test_a_sample_of_too_few_faces_gives_no_row_and_says_why(tmp_path, capsys):
    mesh = triangles([1.0, 0.5, 0.25])  # 3 faces of different stretch
    doc = tradeoff_rows(mesh, repeat=1)
    rows = sampled_rows(doc)
    assert set(rows) == {"sampled L², 1% of faces", "sampled L², 10% of faces"}
    for pct, r in zip(("1%", "10%"), rows.values()):
        assert r["value"] is None and r["ci"] is None and r["rel_error"] is None
        assert r["contains_exact"] is None and r["faces_evaluated"] == 0
        assert r["reason"].startswith(f"too few faces for a {pct} sample")
        assert f"at least {MIN_SAMPLE_FACES}" in r["reason"]
    table = format_tradeoff(doc)
    assert (
        "sampled L², 1% of faces                  M_2    not given: too few faces for a 1% "
        in table
    )
    path = save_mesh(mesh, tmp_path / "tri3var.obj")
    assert main(["tradeoff", path, "--json", "--repeat", "1"]) == EXIT_OK
    js = sampled_rows(json.loads(capsys.readouterr().out))
    assert [r["value"] for r in js.values()] == [None, None]
    assert all(r["reason"].startswith("too few faces") for r in js.values())
    # the rule is the sample's size: 10 % of 300 faces is enough, 1 % is not
    rows = sampled_rows(tradeoff_rows(triangles(np.linspace(0.2, 1, 300)), repeat=1))
    assert rows["sampled L², 1% of faces"]["value"] is None
    ten = rows["sampled L², 10% of faces"]
    assert ten["value"] > 0 and ten["ci"] is not None and ten["faces_evaluated"] == 30
    # sampled_m2 itself: an estimate, but no interval; every face: exact
    est = sampled_m2(mesh, 0.5)
    assert est.n_sampled == 2 and math.isnan(est.low) and math.isnan(est.high)
    assert est.reason.startswith("too few faces for a 50% sample")
    exact = sampeff.score(mesh).scores.M_2
    full = sampled_m2(mesh, 1.0)
    assert full.reason is None and full.value == pytest.approx(exact, rel=1e-12)
    assert full.low == pytest.approx(full.high, rel=1e-12)


def test_the_interval_of_m2_never_goes_below_zero():
    mesh = few_heavy()
    exact = sampeff.score(mesh).scores.M_2
    clipped = []
    for seed in range(20):
        est = sampled_m2(mesh, 0.1, seed=seed)
        if est.high > est.value:  # a heavy face sampled: a wide interval
            assert 0.0 <= est.low < est.value
            if est.low == 0.0:  # ±1.96 σ would reach below 0
                clipped.append(seed)
    assert clipped
    rows = sampled_rows(tradeoff_rows(mesh, repeat=1, seed=clipped[0]))
    ci = rows["sampled L², 10% of faces"]["ci"]
    assert ci[0] == 0.0 and ci[1] > 0 and rows["sampled L², 10% of faces"]["contains_exact"]
    assert ci[0] <= exact <= ci[1]


def test_a_sample_of_faces_of_one_stretch_claims_no_certainty(tmp_path, capsys):
    mesh = few_heavy()
    exact = sampeff.score(mesh).scores.M_2
    missed = [s for s in range(20) if sampled_m2(mesh, 0.1, seed=s).reason is not None]
    assert missed  # samples with no heavy face: all 30 of the same stretch
    seed = missed[0]
    est = sampled_m2(mesh, 0.1, seed=seed)
    assert est.n_sampled == 30 and est.value < exact / 10  # far off, and it cannot know
    assert math.isnan(est.low) and math.isnan(est.high)
    assert est.reason == (
        "no interval: the 30 faces sampled (of 300) all have the same stretch, which says "
        "nothing about the faces not sampled"
    )
    row = sampled_rows(tradeoff_rows(mesh, repeat=1, seed=seed))["sampled L², 10% of faces"]
    assert row["value"] == est.value and row["ci"] is None and row["contains_exact"] is None
    assert row["reason"] == est.reason and row["faces_evaluated"] == 30
    path = save_mesh(mesh, tmp_path / "heavy.obj")
    assert main(["tradeoff", path, "--repeat", "1", "--seed", str(seed)]) == EXIT_OK
    out = capsys.readouterr().out
    assert "none (1)" in out and " miss" not in out
    assert "(1) sampled L², 10% of faces: no interval: the 30 faces sampled" in out
    # a uniform mesh sampled in part gets no interval either; sampled whole it is exact
    uniform = triangles([0.5] * 300)
    assert sampled_m2(uniform, 0.1).reason.startswith("no interval: the 30 faces")
    whole = sampled_m2(uniform, 1.0)
    assert whole.reason is None and whole.high - whole.low < 1e-9 * whole.value


def test_tradeoff_seed_must_be_non_negative(tmp_path, capsys):
    path = save_mesh(triangles([1.0, 0.5, 0.25]), tmp_path / "m.obj")
    assert main(["tradeoff", path, "--seed", "-1", "--repeat", "1"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "--seed" in err and "x>=0" in err and "internal error" not in err


@pytest.mark.parametrize(
    "text, code",
    [("", "invalid_mesh"), ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "missing_uv")],
    ids=["empty", "no-uv"],
)  # fmt: skip
def test_tradeoff_json_on_a_bad_mesh_is_one_error_document(tmp_path, capsys, text, code):
    path = tmp_path / "bad.obj"
    path.write_text(text)
    assert main(["tradeoff", str(path), "--json"]) == EXIT_INPUT
    out, err = capsys.readouterr()
    doc = json.loads(out)
    assert doc["status"] == "error" and doc["results"] == []
    assert [(e["code"], e["path"]) for e in doc["errors"]] == [(code, str(path))]
    assert str(path) in err  # the one-line message on stderr too
    good = save_mesh(triangles([1.0, 0.5, 0.25]), tmp_path / "good.obj")
    assert main(["tradeoff", good, "--json", "--repeat", "1"]) == EXIT_OK
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "ok" and doc["errors"] == [] and doc["n_faces"] == 3


def test_tradeoff_help_lists_its_own_exit_codes_and_its_interval(capsys):
    assert main(["tradeoff", "--help"]) == EXIT_OK
    out = capsys.readouterr().out
    codes = out[out.index("Exit codes:") :]
    assert [line.split()[0] for line in codes.splitlines()[1:] if line.strip()] == [
        "0", "2", "3", "4", "130"
    ]  # fmt: skip
    assert "--fail-below" not in out and "--strict" not in out and "quality" not in out
    text = " ".join(out.split())
    assert "1.96 standard errors" in text and "clipped at 0" in text
    assert f"at least {MIN_SAMPLE_FACES} faces in its sample" in text
