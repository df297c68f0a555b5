"""The compiled kernel against the numpy reference implementation."""

import os

import numpy as np
import pytest

from sampeff.stretch import face_metrics

FIELDS = ("a", "b", "c", "tau", "lambda1", "lambda2", "isotropy", "gamma", "area_3d", "uv_area",
          "degenerate_uv_mask", "degenerate_3d_mask")


def _random_mesh(rng, n=3000):
    v = rng.normal(size=(n, 3))
    uv = rng.random((n, 2))
    f = rng.integers(0, n, size=(2 * n, 3))
    ft = rng.integers(0, n, size=(2 * n, 3))
    # degenerate cases: repeated corners in 3D, in UV, in both; collinear UVs
    f[:5, 1] = f[:5, 0]
    ft[5:10, 2] = ft[5:10, 0]
    f[10:12, 2] = f[10:12, 0]
    ft[10:12, 1] = ft[10:12, 0]
    return v, f, uv, ft


@pytest.mark.parametrize("lattice", [None, "hex"])
def test_compiled_kernel_matches_numpy(rng, lattice):
    v, f, uv, ft = _random_mesh(rng)
    sizes = rng.integers(1, 2048, size=(len(f), 2)).astype(float)
    ref = face_metrics(v, f, uv, ft, sizes, lattice, backend="numpy")
    fast = face_metrics(v, f, uv, ft, sizes, lattice, backend="compiled")
    assert ref.degenerate_uv_mask[5:10].all() and ref.degenerate_3d_mask[:5].all()
    for name in FIELDS:
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=1e-12,
                                   atol=0, equal_nan=True, err_msg=name)
    assert fast.sample_area == ref.sample_area and fast.bound_factor == ref.bound_factor


def test_compiled_kernel_on_extreme_shear():
    uv = np.array([[0.0, 0], [1, 0], [1e12, 1]])
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    ref = face_metrics(v, [[0, 1, 2]], uv, [[0, 1, 2]], backend="numpy")
    fast = face_metrics(v, [[0, 1, 2]], uv, [[0, 1, 2]], backend="compiled")
    np.testing.assert_allclose(fast.gamma, ref.gamma, rtol=1e-12)
    np.testing.assert_allclose(fast.tau, ref.tau, rtol=1e-12)


def test_unknown_backend_is_rejected():
    with pytest.raises(ValueError, match="backend: expected"):
        face_metrics([[0.0, 0, 0]] * 3, [[0, 1, 2]], [[0.0, 0]] * 3, [[0, 1, 2]], backend="gpu")


def _seamed(n=3000, seed=0):
    from sampeff.perf.bench import seamed_mesh_arrays

    return seamed_mesh_arrays(n, seed)


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
@pytest.mark.parametrize("lattice", [None, "hex"])
def test_early_exit_max_gamma_equals_full_exact_bit_for_bit(rng, backend, lattice):
    from sampeff.stretch import max_gamma

    for v, f, uv, ft in (_seamed(), _random_mesh(rng, 800)):
        sizes = np.array([[512.0, 256.0], [64.0, 1024.0]])
        tex = rng.integers(0, 2, size=len(f))
        full = face_metrics(v, f, uv, ft, sizes[tex], lattice, backend=backend)
        finite = np.isfinite(full.gamma)
        for mask in (None, finite, finite & (rng.random(len(f)) < 0.3)):
            got = max_gamma(v, f, uv, ft, sizes, lattice, face_mask=mask, face_texture=tex,
                            backend=backend)  # fmt: skip
            want = full.gamma if mask is None else full.gamma[mask]
            assert got.gamma == want.max()  # bit for bit: the same code computes each Γ
            assert full.gamma[got.face] == got.gamma
            assert got.n_exact <= len(f)
    # the bound prunes: on the seamed mesh most faces are never reduced
    v, f, uv, ft = _seamed(20000)
    assert max_gamma(v, f, uv, ft, (512, 512), backend=backend).n_exact < len(f) / 4
    assert np.isnan(max_gamma(v, f, uv, ft, face_mask=np.zeros(len(f), bool)).gamma)


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_max_gamma_face_is_the_lowest_index_among_ties(backend):
    """A uniform grid: every face has the same Γ = λ1, so the bound rules none out.  The
    face is the lowest index of the tie, found with a few hundred exact Γ, not all."""
    from sampeff.stretch import _MAX_GAMMA_FIRST, max_gamma

    n = 64  # a power of two: UVs in texels are exact
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0))
    v = np.c_[x.ravel(), 2 * y.ravel(), np.zeros(x.size)]  # Γ = 2 on every face
    i = (np.arange(n)[:, None] * (n + 1) + np.arange(n)).ravel()
    f = np.r_[np.c_[i, i + 1, i + n + 2], np.c_[i, i + n + 2, i + n + 1]]
    uv = v[:, :2] * [1.0, 0.5] / n
    full = face_metrics(v, f, uv, f, (n, n), backend=backend)
    assert np.all(full.gamma == full.gamma[0])  # an exact tie
    got = max_gamma(v, f, uv, f, (n, n), backend=backend)
    assert (got.gamma, got.face) == (full.gamma[0], 0)
    assert got.n_exact <= 2 * _MAX_GAMMA_FIRST < len(f) / 10
    mask = np.arange(len(f)) >= 1000
    assert max_gamma(v, f, uv, f, (n, n), face_mask=mask, backend=backend).face == 1000
    # one face stretched more wins wherever it is; a tie of two: the lower index
    for worst in ([5000], [7000, 5000]):  # same shape (both of the second half): a tie
        w = v.copy()
        for k in worst:
            w = np.r_[w, [w[f[k, 0]] + [0, 0, 0.1]]]
        g = f.copy()
        g[worst, 0] = len(v) + np.arange(len(worst))
        got = max_gamma(w, g, uv, f, (n, n), backend=backend)
        assert got.face == min(worst), got


def test_scoring_subset_of_the_kernel_is_the_full_kernel(rng):
    from sampeff._stretchnb import face_bounds, face_gammas, face_gammas_areas, fused_face_metrics

    v, f, uv, ft = _random_mesh(rng)
    args = (v, f, uv, ft, np.array([[300.0, 200.0]]), np.zeros(len(f), np.int32))
    full, du, _ = fused_face_metrics(*args, np.eye(2), full=True)
    part, du2, _ = fused_face_metrics(*args, np.eye(2), full=False)
    assert set(full) - set(part) == {"a", "b", "c", "tau"}
    for name, arr in part.items():
        np.testing.assert_array_equal(arr, full[name], err_msg=name)
    np.testing.assert_array_equal(du, du2)
    np.testing.assert_array_equal(face_bounds(*args), full["lambda1"])
    ids = rng.permutation(len(f))[:500]
    np.testing.assert_array_equal(face_gammas(*args, np.eye(2), ids), full["gamma"][ids])
    g, a, d = face_gammas_areas(*args, np.eye(2), ids)
    np.testing.assert_array_equal(g, full["gamma"][ids])
    np.testing.assert_array_equal(a, full["area_3d"][ids])
    np.testing.assert_array_equal(d, du[ids])


def test_compiled_kernels_refuse_indices_out_of_range():
    from sampeff._stretchnb import face_bounds, face_stretch32, fused_face_metrics

    v, uv = np.zeros((3, 3)), np.zeros((3, 2))
    one = np.array([[1.0, 1.0]]), np.zeros(1, np.int32)
    for f, ft in (([[0, 1, 3]], [[0, 1, 2]]), ([[0, 1, 2]], [[0, -1, 2]])):
        f, ft = np.array(f), np.array(ft)
        with pytest.raises(IndexError, match="face 0: a vertex or uv index is out of range"):
            fused_face_metrics(v, f, uv, ft, *one, np.eye(2))
        with pytest.raises(IndexError, match="out of range"):
            face_bounds(v, f, uv, ft, *one)
        with pytest.raises(IndexError, match="out of range"):
            face_stretch32(v, f, uv, ft, *one)
    with pytest.raises(IndexError, match="face_texture: out of range"):
        fused_face_metrics(v, [[0, 1, 2]], uv, [[0, 1, 2]], np.ones((2, 2)), [2], np.eye(2))


#: the stated float32 error of Γ per face, in units of 2**-24 · ρ · κ / α (README, "float32")
FLOAT32_GAMMA_BOUND = 4.0


def test_float32_gamma_is_within_its_stated_error():
    """|Γ32/Γ64 - 1| <= 4 · 2⁻²⁴ · ρ κ / α: ρ = max |coordinate| / shortest edge in 3D plus
    the same in texels, κ = (longest texel edge)² / (2 · texel area), α the isotropy.

    First order: corner rounding and the edge differences err by about 2⁻²⁴ ρ
    relative, inverting the UV edge matrix multiplies that by its condition κ,
    and τ / λ1 by 1 / α.  (Measured on the project's real meshes: at most a
    quarter of the bound.)"""
    from sampeff._stretchnb import face_stretch32

    for seed, size in ((0, 512.0), (1, 4096.0)):
        v, f, uv, ft = _seamed(20000, seed)
        v = v * 37.0 + [100.0, -20.0, 3.0]  # away from the origin: float32 rounding matters more
        ref = face_metrics(v, f, uv, ft, (size, size), backend="compiled")
        out = face_stretch32(v, f, uv, ft, np.array([[size, size]]), np.zeros(1, np.int32))
        p, q = v[f], uv[ft] * size
        e3 = np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2).min(axis=1)
        e2 = np.linalg.norm(q - np.roll(q, 1, axis=1), axis=2).min(axis=1)
        rho = np.abs(p).max(axis=(1, 2)) / e3 + np.abs(q).max(axis=(1, 2)) / e2
        l2 = np.linalg.norm(q - np.roll(q, 1, axis=1), axis=2).max(axis=1)
        kappa = l2**2 / (2 * np.abs(ref.uv_area))
        bound = FLOAT32_GAMMA_BOUND * 2.0**-24 * rho * kappa / ref.isotropy
        for row, want in ((0, ref.gamma), (1, ref.lambda1)):
            err = np.abs(out[row] / want - 1)
            assert (err <= bound).all(), (row, float((err / bound).max()))
        np.testing.assert_allclose(out[2], ref.area_3d, rtol=1e-4)


def test_numba_starts_without_scipy_linalg_and_leaves_it_importable():
    """sampeff._numba starts numba's target with a placeholder for scipy's cython_blas,
    then removes it: a fresh process has no scipy.linalg after a compiled call, and
    both scipy.linalg and numba's np.dot still work afterwards."""
    import subprocess
    import sys

    code = (
        "import sys, numpy as np\n"
        "from sampeff._stretchnb import face_bounds\n"
        "face_bounds(np.eye(3), np.array([[0, 1, 2]]), np.eye(3)[:, :2], np.array([[0, 1, 2]]),"
        " np.ones((1, 2)), np.zeros(1, np.int32))\n"
        "assert 'scipy.linalg' not in sys.modules, 'scipy.linalg was imported'\n"
        "assert 'scipy.linalg.cython_blas' not in sys.modules\n"
        "from numba import njit\n"
        "dot = njit(lambda a, b: np.dot(a, b))\n"
        "assert dot(np.ones((2, 2)), np.ones(2)).tolist() == [2.0, 2.0]\n"
        "import scipy.linalg\n"
        "assert scipy.linalg.solve(np.eye(2), np.ones(2)).tolist() == [1.0, 1.0]\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=600, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_max_gamma_per_domain_is_max_gamma_of_each_domain(rng, backend):
    from sampeff.stretch import max_gamma, max_gamma_per_domain

    v, f, uv, ft = _seamed(4000)
    dom = rng.integers(0, 3, size=len(f))
    dom[dom == 2] = 0  # domain 2 empty
    mask = rng.random(len(f)) < 0.8
    got = max_gamma_per_domain(v, f, uv, ft, (256, 512), "hex", face_domain=dom, n_domains=3,
                               face_mask=mask, backend=backend)  # fmt: skip
    for d in range(3):
        want = max_gamma(v, f, uv, ft, (256, 512), "hex", face_mask=mask & (dom == d),
                         backend=backend)  # fmt: skip
        assert got[d].gamma == want.gamma or (np.isnan(got[d].gamma) and np.isnan(want.gamma))
    assert got[2].face == -1
    with pytest.raises(ValueError, match=r"face_domain: expected shape"):
        max_gamma_per_domain(v, f, uv, ft, (1, 1), face_domain=dom[:5], n_domains=3)


def test_numba_start_up_shows_no_placeholder_to_other_threads():
    """sampeff._numba starts numba's target behind a stand-in scipy.linalg.cython_blas; with
    another thread running, that thread could import scipy meanwhile and get the stand-in
    (AttributeError: no __pyx_capi__), so the stand-in is then not used."""
    import subprocess
    import sys

    script = (
        "import sys, threading\n"
        "seen, stop = [], threading.Event()\n"
        "def watch():\n"
        "    while not stop.is_set():\n"
        "        m = sys.modules.get('scipy.linalg.cython_blas')\n"
        "        if m is not None and not hasattr(m, '__pyx_capi__'):\n"
        "            seen.append(m)\n"
        "t = threading.Thread(target=watch); t.start()\n"
        "from sampeff._backend import njit\n"
        "stop.set(); t.join()\n"
        "print(len(seen))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True, cwd=os.path.dirname(os.path.dirname(__file__)))  # fmt: skip
    assert out.stdout.strip() == "0", out.stderr


def test_threaded_kernels_are_bit_identical_to_one_thread(rng, monkeypatch):
    """The per-face loops split over threads write each face once with the same
    operations: every row equal bit for bit to one thread's, whatever the split."""
    from sampeff import _native
    from sampeff import _stretchnb as kernels

    v, f, uv, ft = _random_mesh(rng, n=4000)
    f[100, 2] = len(v) + 7  # a bad face in the second half of the ranges too
    args = (v, f[:99], uv, ft[:99], np.array([[512.0, 256.0]]), None)
    hexagonal = np.array([[1.0, 0.5], [0.0, np.sqrt(3) / 2]])
    monkeypatch.setattr(_native, "_MIN_PER_THREAD", 7)
    runs = []
    for threads in ("1", "2", "5"):
        monkeypatch.setenv("SAMPEFF_THREADS", threads)
        rows, d_uv, d_3d = kernels.fused_face_metrics(*args, hexagonal)
        bounds = kernels.face_bounds(*args)
        gammas = kernels.face_gammas(*args, hexagonal, np.arange(98, -1, -1))
        runs.append([*(rows[k] for k in kernels.FULL_ROWS), d_uv, d_3d, bounds, gammas])
        with pytest.raises(IndexError, match="face 100"):
            kernels.fused_face_metrics(v, f, uv, ft, np.array([[512.0, 256.0]]), None, hexagonal)
    for other in runs[1:]:
        for a, b in zip(runs[0], other):
            assert a.tobytes() == b.tobytes()


def test_scoring_with_the_compiled_loops_imports_no_numba(tmp_path):
    """The compiled stages of a score are the package's own C loops: no numba, nothing
    compiled at run time (the first run of a fresh environment costs what any run does)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "import numpy as np\n"
        "from sampeff import api, make_uvmesh\n"
        "from sampeff.perf.bench import seamed_mesh_arrays\n"
        "from sampeff import _backend\n"
        "v, f, uv, ft = seamed_mesh_arrays(2000)\n"
        "m = make_uvmesh(v, f, uv, ft)\n"
        "_backend.COMPILED_MIN_FACES = 0\n"
        "r = api.score_mesh(m)\n"
        "assert r.n_faces == len(f), r.n_faces\n"
        "print(sorted(k for k in sys.modules if k.split('.')[0] in ('numba', 'llvmlite')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env={**os.environ, "NUMBA_DISABLE_JIT": "0"})
    assert out.stdout.strip() == "[]", out.stderr[-2000:]


def test_ranges_run_in_the_calling_thread_when_no_thread_can_start(monkeypatch):
    """Under an address-space limit a thread may not start: the caller runs its range,
    the results are those of the threads, and an error of any range is raised."""
    import threading

    from sampeff import _native

    def no_thread(self):
        raise RuntimeError("can't start new thread")

    monkeypatch.setattr(_native, "_MIN_PER_THREAD", 1)
    expected = _native.map_ranges(lambda a, b: (a, b, sum(range(a, b))), 10, n_threads=3)
    assert expected == [(0, 3, 3), (3, 6, 12), (6, 10, 30)]
    monkeypatch.setattr(threading.Thread, "start", no_thread)
    assert _native.map_ranges(lambda a, b: (a, b, sum(range(a, b))), 10, n_threads=3) == expected

    def bad_second_range(a, b):
        if a == 3:
            raise MemoryError("range 3..6")
        return a

    with pytest.raises(MemoryError, match="range 3..6"):
        _native.map_ranges(bad_second_range, 10, n_threads=3)
