"""The speed/accuracy trade: sampled M_2 against its interval, tradeoff rows and command."""

import json

import pytest

import sampeff
from sampeff.bench import seamed_mesh
from sampeff.cli import EXIT_OK, main
from sampeff.tradeoff import sampled_m2, tradeoff_rows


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
    mesh = seamed_mesh(3000)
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
