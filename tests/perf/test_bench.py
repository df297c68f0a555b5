"""sampeff bench: the generator, the naive baseline, and one tiny run of the command."""

import json

import numpy as np
import pytest

from sampeff.perf.bench import naive_face_metrics, parse_sizes, seamed_mesh_arrays
from sampeff.cli import EXIT_OK, EXIT_USAGE, main
from sampeff.stretch import face_metrics


def test_generator_has_seams_mirrored_charts_and_locality():
    v, f, uv, ft = seamed_mesh_arrays(100_000)
    assert abs(len(f) - 100_000) < 5_000 and len(uv) > len(v)  # seams: more UVs than vertices
    m = face_metrics(v, f, uv, ft, (1024, 1024))
    assert (m.uv_area < 0).mean() == pytest.approx(1 / 3, abs=0.02)  # every third chart mirrored
    assert (m.gamma < m.lambda1 * (1 - 1e-6)).mean() > 0.5  # rotated charts: Γ < λ1 on most
    assert not (m.degenerate_uv_mask | m.degenerate_3d_mask).any()
    # neighbouring faces are near in memory: a small median index jump
    assert np.median(np.abs(np.diff(f[:, 0]))) <= 1


def test_naive_baseline_computes_the_same_metrics():
    v, f, uv, ft = seamed_mesh_arrays(2000)
    lam1, lam2, _, gamma, area, uv_area = naive_face_metrics(v, f, uv, ft, (256.0, 512.0))
    m = face_metrics(v, f, uv, ft, (256, 512))
    for got, want in ((lam1, m.lambda1), (lam2, m.lambda2), (gamma, m.gamma), (area, m.area_3d),
                      (uv_area, m.uv_area)):  # fmt: skip
        np.testing.assert_allclose(got, want, rtol=1e-9)


def test_parse_sizes():
    assert parse_sizes("10k,100k,1m,4m") == [("10k", 10_000), ("100k", 100_000),
                                            ("1m", 1_000_000), ("4m", 4_000_000)]  # fmt: skip
    for bad in ("", "ten", "50"):
        with pytest.raises(ValueError, match="sizes: expected"):
            parse_sizes(bad)


def check_bench_document(doc, formats, first_run, kernel=True):
    assert doc["schema"] == 2
    assert set(doc) >= {"machine", "settings", "files", "results", "kernel", "startup"}
    assert set(doc["startup"]) >= {"import_cli", "help"}
    assert ("first_run" in doc) == first_run
    assert [(r["size"], r["format"]) for r in doc["results"]] == [("10k", f) for f in formats]
    for r in doc["results"]:
        assert set(r["stages"]) >= {"load", "charts", "kernel", "coverage", "aggregate", "report",
                                    "gamma", "bound", "max_gamma"}  # fmt: skip
        assert set(r["stages"]["load"]) == {"median", "min", "max", "n"}
        assert r["sampeff_score"]["maxrss_mb"] > 0 and r["trimesh"]["load"]["median"] > 0
        assert set(r["ratios"]) >= {"score_cli_over_trimesh_load", "load_over_trimesh_load"}
        assert r["info"]["max_gamma_equal"]
        # the stages again on one thread: every stage's ratio of one thread over all of them
        assert set(r["stages_one_thread"]) == set(r["stages"])
        assert set(r["ratios"]["threads"]) == {k for k, v in r["stages"].items() if v["median"]}
        for k, ratio in r["ratios"]["threads"].items():
            assert ratio == r["stages_one_thread"][k]["median"] / r["stages"][k]["median"]
    assert doc["machine"]["threads"] >= 1
    if kernel:
        (k,) = doc["kernel"]
        assert set(k) >= {"numba", "numpy_naive", "ratios"} and k["n_faces"] > 9000
    if first_run:
        assert doc["first_run"] and all(f["cold_s"] > 0 and f["warm_s"] > 0 for f in doc["first_run"])


def test_bench_command_runs_and_emits_the_documented_keys(tmp_path, capsys):
    # one format, no kernel comparison, no empty-cache run: the quick variant of the
    # documented smoke test (below, marked slow)
    args = ["bench", "--sizes", "10k", "--repeat", "1", "--json", "-q", "--formats", "glb",
            "--dir", str(tmp_path), "--no-first-run", "--no-kernel"]  # fmt: skip
    assert main(args) == EXIT_OK
    check_bench_document(json.loads(capsys.readouterr().out), ["glb"], False, kernel=False)
    assert list(tmp_path.glob("*.glb")) and not list(tmp_path.glob("rss-*"))
    assert main(["bench", "--formats", "stl"]) == EXIT_USAGE
    assert main(["bench", "--sizes", "tiny"]) == EXIT_USAGE


@pytest.mark.slow
def test_bench_command_as_documented(tmp_path, capsys):
    """`sampeff bench --sizes 10k --repeat 1 --json` (about 20 s: the empty-cache run compiles)."""
    assert (
        main(["bench", "--sizes", "10k", "--repeat", "1", "--json", "--dir", str(tmp_path)]) == 0
    )
    check_bench_document(json.loads(capsys.readouterr().out), ["obj", "glb", "ply"], True)
