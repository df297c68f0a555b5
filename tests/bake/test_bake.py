"""The bake test: signals, the compiled bake against an oracle, seams, filters, closed forms."""

import json
import math

import numpy as np
import pytest
from scipy.ndimage import distance_transform_edt

from conftest import grid_mesh, random_rotation
from sampeff import json_safe
from sampeff.bake import (
    Signal,
    _analysis,
    _bake,
    _reconstruct,
    _seams,
    bake_test,
    bake_texture,
    make_signal,
)
from sampeff.errors import InvalidOptionError
from sampeff.mesh import Texture, make_uvmesh

FLOAT32_EPS = 2.0**-23


def square(uv_lo=(0.0, 0.0), uv_size=1.0, *, texture=(64, 64), rotation=None, scale=1.0,
           split=False, shift=(0.0, 0.0)):  # fmt: skip
    """A flat square of side ``scale`` mapped onto the UV square at ``uv_lo`` of side
    ``uv_size``.  ``split``: cut at x = ½ into two charts, the right one moved by ``shift``
    in UV (two triangles per half, the same triangles either way)."""
    x = np.array([0.0, 0.5, 1.0])
    xy = np.array([[a, b] for b in (0.0, 1.0) for a in x])  # 0 1 2 / 3 4 5
    faces = np.array([[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]])
    v = np.c_[xy * scale, np.zeros(len(xy))]
    if rotation is not None:
        v = v @ rotation.T
    uv = np.asarray(uv_lo) + xy * uv_size
    if not split:
        return make_uvmesh(v, faces, uv, faces, textures=[Texture("t", size=texture)])
    uv = np.r_[uv, uv[[1, 4]] + np.asarray(shift)]  # 6, 7: the cut's corners of the right half
    uv_faces = np.array([[0, 1, 4], [0, 4, 3], [6, 2, 5], [6, 5, 7]])
    uv[[2, 5]] += np.asarray(shift)
    return make_uvmesh(v, faces, uv, uv_faces, textures=[Texture("t", size=texture)])


def one_wave(f, phase=0.3):
    """√2·cos(2π f x + φ): one plane wave along x, of unit RMS."""
    return Signal.from_waves([[float(f), 0.0, 0.0]], [phase], [math.sqrt(2.0)])


def interpolation_moments(omega_s, omega_t, filt="bilinear", n=600):
    """Mean and variance of the squared error of a separable filter reconstructing the wave
    √2·cos(ω·p + ψ) from its samples on the integer lattice, over the position (u, v) in
    the cell (uniform) and equidistributed phases ψ.  The filter's reconstruction is
    e^{iω·n}·A(u, ω_s)·A(v, ω_t), A(u, ω) = Σ_k w_k(u)·e^{iω·o_k} over its taps o_k, so the
    error is e = Re(√2 e^{iψ} H) with H = e^{i(ω_s u + ω_t v)} - A(u, ω_s)·A(v, ω_t):
    E[e²] = E|H|², E[e⁴] = (3/2)·E|H|⁴ (mean cos² = ½, mean cos⁴ = 3/8)."""
    u = (np.arange(n) + 0.5) / n
    w = _reconstruct.filter_weights(filt, u)  # (n, taps)
    taps = w.shape[1]
    offsets = np.arange(-(taps // 2 - 1), taps // 2 + 1)

    def response(om):
        return w @ np.exp(1j * om * offsets)

    h = (np.exp(1j * omega_s * u)[:, None] * np.exp(1j * omega_t * u)[None, :]
         - response(omega_s)[:, None] * response(omega_t)[None, :])  # fmt: skip
    h2 = np.abs(h) ** 2
    mean = h2.mean()
    return mean, 1.5 * (h2 * h2).mean() - mean * mean


# --------------------------------------------------------------------------- signals


@pytest.mark.parametrize("kind", ["waves", "broad", "noise"])
def test_signals_are_band_limited_unit_rms_and_seeded(kind):
    rng = np.random.default_rng(1)
    s = make_signal(kind, 7.0, np.random.default_rng(4))
    radius = np.linalg.norm(s.wave_vectors, axis=1)
    assert s.n_waves == 64 and radius.max() <= 7.0 * (1 + 1e-12)
    if kind == "waves":
        np.testing.assert_allclose(radius, 7.0, rtol=1e-12)
    assert (s.amplitudes**2).sum() / 2 == pytest.approx(1.0, rel=1e-12)
    # unit RMS over space: the mean of g² over a cube many wavelengths wide
    x = rng.uniform(0, 40.0, (200_000, 3))
    assert np.mean(s.values(x) ** 2) == pytest.approx(1.0, abs=0.03)
    again = make_signal(kind, 7.0, np.random.default_rng(4))
    assert np.array_equal(s.wave_vectors, again.wave_vectors)
    assert np.array_equal(s.phases, again.phases)


def test_wave_directions_are_uniform_on_the_sphere():
    k = np.concatenate([make_signal("waves", 1.0, np.random.default_rng(i)).wave_vectors
                        for i in range(200)])  # fmt: skip
    # uniform on the sphere: each coordinate uniform in [-1, 1] (mean 0, variance 1/3)
    assert np.abs(k.mean(axis=0)).max() < 4 * math.sqrt(1 / 3 / len(k))
    np.testing.assert_allclose((k * k).mean(axis=0), 1 / 3, atol=4 * math.sqrt(4 / 45 / len(k)))


def test_signal_checks_its_waves():
    with pytest.raises(InvalidOptionError, match="expected wave vectors"):
        Signal.from_waves([[1.0, 0.0]], [0.0], [1.0])
    with pytest.raises(InvalidOptionError, match="finite"):
        Signal.from_waves([[np.nan, 0.0, 0.0]], [0.0], [1.0])
    with pytest.raises(InvalidOptionError, match="signal: expected one of"):
        make_signal("chirp", 1.0, np.random.default_rng(0))


# --------------------------------------------------------------------------- bake


@pytest.mark.parametrize("f", [20, 40])
def test_square_chart_bake_is_the_sampled_wave_and_aliases_above_half(f):
    """64 texels per unit: f = 20 is below the limit of ½ texel⁻¹ (32 cycles), f = 40 above
    it, where the texels are those of the alias 64 - 40 = 24 cycles, sign and phase flipped."""
    phase = 0.3
    values, owner, _ = bake_texture(square(), one_wave(f, phase))[0]
    s = np.arange(64) + 0.5
    expected = math.sqrt(2) * np.cos(2 * np.pi * f * s / 64 + phase)
    assert (owner >= 0).all()
    np.testing.assert_allclose(values, np.broadcast_to(expected, (64, 64)), atol=4e-7)
    if f > 32:
        alias = -math.sqrt(2) * np.cos(2 * np.pi * (64 - f) * s / 64 - phase)
        np.testing.assert_allclose(values[17], alias, atol=4e-7)
    spectrum = np.abs(np.fft.rfft(values[5].astype(np.float64)))
    lowest = min(f, 64 - f)  # the only frequency the 64 samples of a row carry
    assert np.flatnonzero(spectrum > 1e-4 * spectrum.max()).tolist() == [lowest]


@pytest.mark.parametrize("f", [20, 40])
def test_square_chart_bilinear_reconstruction_has_the_predicted_frequency(f):
    """Read back along a line: the dominant frequency is f below the limit and the alias
    64 - f above it (bilinear keeps sinc² of each: 0.85 at 20 vs 0.15 at 44; 0.62 at 24 vs
    0.22 at 40)."""
    mesh = square()
    sig = one_wave(f)
    frames = _bake.face_frames(mesh, [_bake.Domain(np.arange(4), 64, 64, False, np.zeros(2))])
    dom = _bake.Domain(np.arange(4), 64, 64, False, np.zeros(2))
    values, owner = _bake.bake_domain(frames, dom, sig)
    x = (np.arange(1024) + 0.5) / 1024
    y = 0.3
    # faces 0 (0,1,4), 2 (1,2,5): below the diagonals at y = 0.3 where x - 0.5·[x > ½] >= y/2
    local = np.where(x < 0.5, x, x - 0.5) / 0.5
    below = local >= y
    face = np.where(x < 0.5, 0, 2) + np.where(below, 0, 1)
    b1 = np.where(below, local - y, local)
    b2 = np.where(below, y, y - local)
    bary = np.c_[1 - b1 - b2, b1, b2]
    pts = _reconstruct.SamplePoints(face, bary)
    xy = np.einsum("nk,nkd->nd", bary, frames.texel_corners[face])
    np.testing.assert_allclose(xy, np.c_[x * 64, np.full_like(x, y * 64)], atol=1e-12)
    got, _ = _reconstruct.reconstruct(values, owner, frames, dom, pts, xy, sig,
                                      filter="bilinear", ideal=True)  # fmt: skip
    spectrum = np.abs(np.fft.rfft(got))
    assert int(np.argmax(spectrum[1:])) + 1 == min(f, 64 - f)


@pytest.mark.parametrize(
    "wave, filt",
    [((20, 0), "bilinear"), ((40, 0), "bilinear"), ((20, 12), "bilinear"),
     ((20, 12), "bicubic"), ((20, 12), "lanczos"), ((9, 26), "lanczos")],
)  # fmt: skip
def test_square_chart_error_matches_the_closed_form_of_the_filter(wave, filt):
    """The RMS error over random points of an isometric chart equals the closed form of the
    filter reconstructing the sampled wave (ideal seams continue it past the chart's edges;
    whole cycles across the chart make the phases at the texels equidistributed), within 5
    standard errors of the sample mean of e².  (40, 0) is beyond the limit of ½ texel⁻¹: the
    error is the signal's size."""
    n = 40_000
    sig = Signal.from_waves([[*map(float, wave), 0.0]], [0.7], [math.sqrt(2.0)])
    r = bake_test(square(), signal=sig, texels=4096, points=n, seams="ideal", filter=filt,
                  seed=2)  # fmt: skip
    omega = 2 * np.pi * np.array(wave) / 64
    mean, var = interpolation_moments(*omega, filt)
    assert r.entries[0].rms_error ** 2 == pytest.approx(mean, abs=5 * math.sqrt(var / n))
    assert (r.entries[0].rms_error > 0.9) == (wave[0] > 32)


def test_bake_of_a_constant_is_exact():
    c = 0.75  # a float32 value
    sig = Signal.from_waves([[0.0, 0.0, 0.0]], [0.0], [c])
    mesh = make_uvmesh(*_blob_arrays(), textures=[Texture("t", size=(96, 80))])
    for values, owner, _ in bake_texture(mesh, sig):
        assert (values[owner >= 0] == c).all() and (values[owner < 0] == 0).all()
        assert (owner >= 0).mean() > 0.05
    for filt in ("bilinear", "bicubic", "lanczos"):
        r = bake_test(mesh, signal=sig, texels=96 * 80, points=4000, filter=filt)
        # weights sum to 1 up to rounding: at most 36 terms of 0.75 (1e-14)
        assert max(e.max_error for e in r.entries) <= 1e-14


def _blob_arrays():
    """A bent grid cut into three charts with gaps between them in UV (seams everywhere)."""
    m = grid_mesh(6, 6, xyz_fn=lambda u, v: np.c_[u, v, 0.3 * np.sin(3 * u) * np.cos(2 * v)])
    uv = m.uv[m.uv_faces].reshape(-1, 2).copy()
    chart = np.repeat(np.arange(m.n_faces) % 3, 3)
    uv = uv * 0.3 + np.c_[0.03 + 0.33 * chart, 0.3 + 0.05 * chart]
    return m.vertices, m.faces, uv, np.arange(3 * m.n_faces).reshape(-1, 3)


def _random_layout(rng, n_faces, lo, hi):
    v = rng.normal(size=(3 * n_faces, 3))
    uv = rng.uniform(lo, hi, (3 * n_faces, 2))
    f = np.arange(3 * n_faces).reshape(-1, 3)
    return make_uvmesh(v, f, uv, f, textures=[Texture("t", size=(48, 40))])


@pytest.mark.parametrize(
    "case", ["random-inside", "random-wrapping", "grid-on-edges", "sphere"]
)
def test_compiled_bake_equals_the_numpy_oracle(case):
    """Overlapping, mirrored and wrapping faces, texel centres exactly on edges: the same
    owner for every texel (lowest face first), the same values to float32 rounding."""
    rng = np.random.default_rng(7)
    if case == "random-inside":
        mesh = _random_layout(rng, 40, 0.02, 0.98)
    elif case == "random-wrapping":
        mesh = _random_layout(rng, 40, -0.7, 1.6)
    elif case == "grid-on-edges":  # cells of 2 texels: their diagonals pass through centres
        mesh = grid_mesh(4, 4).replace(textures=(Texture("t", size=(8, 8)),))
    else:
        from sampeff import load

        mesh = load("meshes/sphere-dual-equidistant.obj")
        mesh = mesh.replace(textures=(Texture("t", size=(40, 20)),))
    sig = make_signal("waves", 2.5, rng)
    outside = case == "random-wrapping"
    w, h = mesh.textures[0].size
    dom = _bake.Domain(np.arange(mesh.n_faces), w, h, outside, np.zeros(2))
    frames = _bake.face_frames(mesh, [dom])
    values, owner = _bake.bake_domain(frames, dom, sig)
    ref_values, ref_owner = _bake.bake_reference(frames, dom, sig)
    assert np.array_equal(owner, ref_owner)
    assert (owner >= 0).any()
    bound = FLOAT32_EPS * np.abs(sig.amplitudes).sum()  # one float32 rounding of |g| <= Σ|a|
    assert np.abs(values.astype(np.float64) - ref_values).max() <= bound
    # bake_texture finds the same domain from the layout (wrapping when UVs leave [0, 1])
    _, owner2, dom2 = bake_texture(mesh, sig)[0]
    assert dom2.wrap == outside and np.array_equal(owner2, owner)


def test_whole_texel_translation_leaves_the_error_unchanged():
    rot = random_rotation(np.random.default_rng(3))
    a = square((0.25, 0.25), 0.5, texture=(128, 128), rotation=rot, scale=0.8)
    b = square((0.25 + 3 / 128, 0.25 - 5 / 128), 0.5, texture=(128, 128), rotation=rot,
               scale=0.8)  # fmt: skip
    sig = make_signal("waves", 30.0, np.random.default_rng(5))
    (va, oa, _), (vb, ob, _) = bake_texture(a, sig)[0], bake_texture(b, sig)[0]
    assert np.array_equal(np.roll(va, (-5, 3), axis=(0, 1)), vb)  # bit for bit
    assert np.array_equal(np.roll(oa, (-5, 3), axis=(0, 1)), ob)
    for filt in ("bilinear", "lanczos"):
        ra, rb = (bake_test(m, signal="broad", frequency=30.0, texels=128 * 128, points=20_000,
                            filter=filt, seed=1) for m in (a, b))  # fmt: skip
        for ea, eb in zip(ra.entries, rb.entries):
            # the points' texel positions differ by rounding (|q| < 128: 1e-14 texels)
            assert eb.rms_error == pytest.approx(ea.rms_error, abs=1e-12)
            assert eb.max_error == pytest.approx(ea.max_error, abs=1e-12)
        for fa, fb in zip(ra.face_error, rb.face_error):
            np.testing.assert_allclose(fb, fa, rtol=0, atol=1e-12)


def test_wrapping_layout_bakes_as_the_same_chart_inside():
    """UVs moved by whole textures, or over the texture's edge, on a repeating texture: the
    same errors (ideal seams) as the chart inside the unit square."""
    rot = random_rotation(np.random.default_rng(9))
    inside = square((0.25, 0.25), 0.5, rotation=rot)
    moved = square((1.25, -1.75), 0.5, rotation=rot)  # + (1, -2) textures
    across = square((0.75, 0.25), 0.5, rotation=rot)  # over the right edge: half a texture on
    results = [bake_test(m, signal="waves", frequency=10.0, texels=4096, points=20_000,
                         seams="ideal", seed=4) for m in (inside, moved, across)]  # fmt: skip
    assert bake_texture(across, one_wave(1))[0][2].wrap
    for r in results[1:]:
        assert r.entries[0].rms_error == pytest.approx(results[0].entries[0].rms_error, abs=1e-12)
        np.testing.assert_allclose(r.face_error[0], results[0].face_error[0], atol=1e-12)


def test_faces_over_a_whole_repeat_are_not_baked():
    """A texture repeating under a face cannot hold it: such faces are left out of the bake
    (and said so), and their points are still measured."""
    mesh = square((0.0, 0.0), 1.5)  # every face spans more than one repeat in v
    _, owner, dom = bake_texture(mesh, one_wave(1))[0]
    assert dom.wrap and (owner < 0).all()
    r = bake_test(mesh, texels=4096, points=1000, seams="dilate")
    assert any("4 faces span a whole repeat" in note for note in r.notes)
    assert r.entries[0].rms_error > 0.5  # the texture holds nothing: the error is the signal


def test_ideal_seams_make_a_cut_chart_read_as_one_chart():
    """The square as one chart and cut into two with a 10-texel gap: with ideal seams every
    footprint texel across the cut is replaced by the continuation, so the errors agree up
    to float32 rounding of one texel per tap (Σ|w| = 1 for bilinear: 2⁻²³·Σ|a|) and the
    rounding of the points' positions; with dilated seams the cut shows."""
    rot = random_rotation(np.random.default_rng(11))
    sig = make_signal("waves", 14.0, np.random.default_rng(6))
    one = square((0.125, 0.25), 0.5, rotation=rot)
    two = square((0.125, 0.25), 0.5, rotation=rot, split=True, shift=(10 / 64, 0.0))
    r1, r2 = (bake_test(m, signal=sig, texels=4096, points=40_000, seed=3) for m in (one, two))
    tol = FLOAT32_EPS * np.abs(sig.amplitudes).sum() + 1e-12
    ideal1, _ = r1.entries
    ideal2, dilate2 = r2.entries
    assert ideal2.replaced_share > ideal1.replaced_share  # the cut's texels were replaced
    assert ideal2.max_error == pytest.approx(ideal1.max_error, abs=tol)
    assert ideal2.rms_error == pytest.approx(ideal1.rms_error, abs=tol)
    np.testing.assert_allclose(r2.face_error[0], r1.face_error[0], atol=tol)
    assert dilate2.max_error > ideal2.max_error + 100 * tol  # the dilated cut is a seam


# --------------------------------------------------------------------------- seams, filters


def test_dilation_source_is_the_nearest_covered_texel():
    rng = np.random.default_rng(2)
    for h, w, share in ((37, 53, 0.02), (64, 9, 0.3), (1, 40, 0.1), (25, 25, 0.0005)):
        owner = np.where(rng.random((h, w)) < share, 1, -1)
        owner[rng.integers(h), rng.integers(w)] = 1
        src = _seams.dilation_source(owner, gutter=10**6)
        dist = distance_transform_edt(owner < 0)
        r, c = np.divmod(src, w)
        rr, cc = np.divmod(np.arange(h * w), w)
        assert (owner.ravel()[src] >= 0).all()
        np.testing.assert_array_equal(np.hypot(r - rr, c - cc).reshape(h, w), dist)
        near = _seams.dilation_source(owner, gutter=3)
        assert np.array_equal(near >= 0, (dist <= 3).ravel())
    assert (_seams.dilation_source(np.full((3, 4), -1), 5) == -1).all()


def test_filter_weights_interpolate_and_sum_to_one():
    t = np.linspace(0, 1, 101, endpoint=False)
    for name in ("bilinear", "bicubic", "lanczos"):
        w = _reconstruct.filter_weights(name, t)
        np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-15)
        centre = w.shape[1] // 2 - 1
        assert w[0, centre] == 1.0 and np.abs(np.delete(w[0], centre)).max() < 1e-16
        compiled = np.empty(w.shape[1])
        for k, x in enumerate(t):
            _reconstruct._weights(("bilinear", "bicubic", "lanczos").index(name), x, compiled)
            np.testing.assert_allclose(compiled, w[k], rtol=0, atol=1e-15)


@pytest.mark.parametrize("wrap", [False, True])
@pytest.mark.parametrize("filt", ["bilinear", "bicubic", "lanczos"])
def test_reconstruction_equals_a_numpy_filter(filt, wrap):
    """A texture read with each filter, clamped or repeating, against numpy."""
    rng = np.random.default_rng(5)
    w, h = 24, 16
    mesh = square((1.0, -1.0) if wrap else (0.0, 0.0), texture=(w, h))
    dom = _bake.Domain(np.arange(4), w, h, wrap, np.zeros(2))
    frames = _bake.face_frames(mesh, [dom])
    tex = rng.normal(size=(h, w)).astype(np.float32)
    pts = _reconstruct.sample_points(np.ones(4), np.ones(4, bool), 3000, rng)
    xy = np.einsum("nk,nkd->nd", pts.barycentric, frames.texel_corners[pts.face])
    owner = np.zeros((h, w), np.int32)
    got, replaced = _reconstruct.reconstruct(tex, owner, frames, dom, pts, xy, one_wave(1),
                                             filter=filt, ideal=False)  # fmt: skip
    taps = {"bilinear": 2, "bicubic": 4, "lanczos": 6}[filt]
    x, y = xy[:, 0] - 0.5, xy[:, 1] - 0.5
    i0, j0 = np.floor(x).astype(int), np.floor(y).astype(int)
    wx = _reconstruct.filter_weights(filt, x - i0)
    wy = _reconstruct.filter_weights(filt, y - j0)
    offsets = np.arange(-(taps // 2 - 1), taps // 2 + 1)
    ii, jj = i0[:, None] + offsets, j0[:, None] + offsets
    ii, jj = (ii % w, jj % h) if wrap else (np.clip(ii, 0, w - 1), np.clip(jj, 0, h - 1))
    ref = np.einsum("na,nb,nba->n", wx, wy, tex[jj[:, :, None], ii[:, None, :]])
    assert replaced == 0
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


# --------------------------------------------------------------------------- the whole test


def test_seeded_runs_are_reproducible_bit_for_bit():
    from sampeff import load

    mesh = load("meshes/sphere-latlong.obj")
    a, b, c = (bake_test(mesh, texels=[4096, 16384], points=20_000, seed=s, signal="noise")
               for s in (5, 5, 6))  # fmt: skip
    same = [json.dumps(json_safe(r.to_dict() | {"timings": None})) for r in (a, b)]
    assert same[0] == same[1]
    for x, y in zip(a.face_error, b.face_error):
        assert np.array_equal(x, y, equal_nan=True)
    assert a.entries[0].rms_error != c.entries[0].rms_error


def test_default_frequency_puts_the_smallest_size_at_the_m_inf_prediction():
    from sampeff import load, score

    mesh = load("meshes/sphere-cube.obj")
    r = bake_test(mesh, texels=[12_000, 48_000], points=8000, seams="ideal")
    first = r.entries[0]
    assert first.k == pytest.approx(1.0, rel=1e-12)
    assert r.entries[1].k == pytest.approx(4.0, rel=0.01)
    m_inf = score(mesh, texture_size=first.size[0]).scores.M_inf
    assert r.frequency == pytest.approx(0.5 * math.sqrt(first.texels / m_inf), rel=1e-12)
    assert first.predicted_texels["M_inf"] == pytest.approx((2 * r.frequency) ** 2 * m_inf)
    assert r.entries[1].p999_error < first.p999_error  # more texels, less error


def test_sizes_texels_and_defaults_of_the_sweep():
    mesh = square(texture=(64, 32))
    r = bake_test(mesh, sizes=[(16, 16), (32, 8)], points=2000, seams="dilate")
    assert [e.size for e in r.entries] == [[(16, 16)], [(32, 8)]]
    r = bake_test(mesh, texels=[512, 8192], points=2000, seams="dilate")
    assert [e.size for e in r.entries] == [[(32, 16)], [(128, 64)]]
    r = bake_test(mesh, points=2000, seams="dilate")  # 64x32 = 2048 texels, times 1, 4, 16, 64
    assert [e.texels for e in r.entries] == [2048, 8192, 32768, 131072]
    r = bake_test(mesh, frequency=4.0, points=2000, seams="dilate")  # k·(2f)²·M_inf, M_inf = 2
    assert [e.k for e in r.entries] == pytest.approx([1, 4, 16, 64], rel=0.02)


def test_multiple_textures_are_baked_apart():
    a = square((0.1, 0.1), 0.8, texture=(32, 32))
    b = square((0.2, 0.2), 0.6, texture=(16, 8))
    v = np.r_[a.vertices, b.vertices + [2.0, 0, 0]]
    mesh = make_uvmesh(
        v, np.r_[a.faces, b.faces + 6], np.r_[a.uv, b.uv], np.r_[a.uv_faces, b.uv_faces + 6],
        np.r_[np.zeros(4, int), np.ones(4, int)],
        [Texture("a", size=(32, 32)), Texture("b", size=(16, 8))],
    )  # fmt: skip
    sig = make_signal("waves", 3.0, np.random.default_rng(0))
    baked = bake_texture(mesh, sig)
    alone = [bake_texture(a, sig)[0], bake_texture(make_uvmesh(
        b.vertices + [2.0, 0, 0], b.faces, b.uv, b.uv_faces, textures=b.textures), sig)[0]]
    for (v1, o1, _), (v2, o2, _) in zip(baked, alone):
        assert np.array_equal(v1, v2) and np.array_equal(o1 >= 0, o2 >= 0)
    r = bake_test(mesh, texels=[2 * (32 * 32 + 16 * 8)], points=4000, seams="ideal")
    assert r.entries[0].size == [(45, 45), (23, 11)] and r.domains == ["a", "b"]


def test_udim_tiles_are_baked_apart_in_their_own_tile():
    """Two charts on UDIM tiles 1001 and 1002 of one texture: two domains, each baked in its
    own tile's coordinates, like the chart alone on a plain texture."""
    rot = random_rotation(np.random.default_rng(12))
    a = square((0.25, 0.25), 0.5, rotation=rot)
    b = square((1.25, 0.25), 0.5, rotation=rot)
    tex = Texture("t", image="t.<UDIM>.png", size=(64, 64))
    mesh = make_uvmesh(
        np.r_[a.vertices, b.vertices + [3.0, 0, 0]], np.r_[a.faces, b.faces + 6],
        np.r_[a.uv, b.uv], np.r_[a.uv_faces, b.uv_faces + 6], textures=[tex],
    )  # fmt: skip
    sig = make_signal("waves", 9.0, np.random.default_rng(1))
    baked = bake_texture(mesh, sig)
    assert [d.offset.tolist() for _, _, d in baked] == [[0.0, 0.0], [1.0, 0.0]]
    alone = bake_texture(square((0.25, 0.25), 0.5, rotation=rot), sig)[0]
    np.testing.assert_array_equal(baked[0][0], alone[0])
    shifted = Signal.from_waves(sig.wave_vectors, sig.phases
                                + 2 * np.pi * sig.wave_vectors @ [3.0, 0, 0], sig.amplitudes)
    np.testing.assert_allclose(baked[1][0], bake_texture(a, shifted)[0][0], atol=1e-5)
    r = bake_test(mesh, texels=[2 * 4096], points=4000, seams="ideal")
    assert r.domain == "udim" and len(r.entries[0].size) == 2


def test_per_face_error_follows_lambda1_not_gamma_on_a_sheared_layout():
    """LDEA: Γ and λ1 differ (M_inf_bound/M_inf = 2.07); bilinear error ranks with λ1 and the
    RMS singular value, not with Γ (DESIGN §8)."""
    from sampeff import load

    r = bake_test(load("meshes/sphere-ldea.obj"), texels=[2**18], points=100_000,
                  seams="ideal", seed=1)  # fmt: skip
    c = r.entries[0].face_correlations
    assert c["lambda1"] > 0.7 and c["rms_singular"] > 0.7 and c["gamma"] < 0.4


def test_rank_correlation_and_required_factor():
    assert _analysis.rank_correlation([1, 2, 2, 3], [1, 2, 3, 4]) == pytest.approx(
        0.9486832980505138, rel=1e-12
    )  # Pearson of the average ranks [1, 2.5, 2.5, 4] and [1, 2, 3, 4]
    assert math.isnan(_analysis.rank_correlation([1.0, 1 + 1e-15, 1.0], [1, 2, 3]))
    assert math.isnan(_analysis.rank_correlation([1, 2], [1, 2]))
    assert _analysis.required_factor([1, 2, 4], [0.2, 0.1, 0.05], 0.3) == 1.0
    assert math.isnan(_analysis.required_factor([1, 2, 4], [0.2, 0.1, 0.05], 0.01))


@pytest.mark.parametrize(
    "options, message",
    [
        ({"frequency": -1.0}, "frequency: expected a positive finite"),
        ({"frequency": "1"}, "frequency: expected a positive number"),
        ({"texels": [0]}, "texels: expected texel counts"),
        ({"texels": [4096], "sizes": [(64, 64)]}, "give one or the other"),
        ({"sizes": [(64, 0)]}, "sizes: expected"),
        ({"sizes": [64]}, "sizes: expected"),
        ({"signal": "chirp"}, "signal: expected one of"),
        ({"seams": ("ideal", "ideal")}, "seams: expected"),
        ({"seams": ()}, "seams: expected"),
        ({"filter": "box"}, "filter: expected one of"),
        ({"points": 0}, "points: expected an integer >= 1"),
        ({"points": 3, "realizations": 4}, "at least one point per realization"),
        ({"realizations": 1.5}, "realizations: expected an integer"),
        ({"seed": -1}, "seed: expected an integer >= 0"),
        ({"gutter": True}, "gutter: expected an integer"),
        ({"sizes": [(8192, 8192)]}, "at most 33554432 texels"),
    ],
)
def test_bad_options_are_refused(options, message):
    with pytest.raises(InvalidOptionError, match=message):
        bake_test(square(), **{"points": 100, **options})


@pytest.mark.slow
@pytest.mark.parametrize("k", [4, 16, 64, 256])
def test_many_waves_on_a_flat_chart_add_up_to_the_closed_form_at_every_size(k):
    """32 waves of random whole-cycle frequencies |k| <= f in the plane of an isometric chart,
    at N = k·(2f)²·M_inf texels (f·Γ = 1/(2√k)): the mean squared bilinear error is the sum
    over the waves of a²/2·E|H|² (distinct whole cycles, no two opposite, make the cross
    terms vanish over the texels), within 5 standard errors: the sum of independent-phase
    terms has kurtosis below 3, so Var(e²) <= 2·E[e²]²."""
    w, n = 256, 200_000
    f = 0.5 * w / math.sqrt(k)  # M_inf = 1 (isometric unit square): N = w² = k·(2f)²
    rng = np.random.default_rng(k)
    a, b = (x.ravel() for x in np.meshgrid(np.arange(-w, w + 1), np.arange(-w, w + 1)))
    half = ((a > 0) | ((a == 0) & (b > 0))) & (a * a + b * b <= f * f)  # one of each ±k
    pick = rng.choice(np.flatnonzero(half), 32, replace=False)
    kv = np.c_[a[pick], b[pick]].astype(np.float64)
    sig = Signal.from_waves(np.c_[kv, np.zeros(32)], rng.uniform(0, 2 * np.pi, 32),
                            np.full(32, math.sqrt(2 / 32)))  # fmt: skip
    r = bake_test(square(texture=(w, w)), signal=sig, texels=w * w, points=n, seams="ideal",
                  seed=k)  # fmt: skip
    assert r.entries[0].k == pytest.approx(k * (f / sig.frequency) ** 2, rel=1e-12)
    expected = sum(a * a / 2 * interpolation_moments(*(2 * np.pi * q / w), n=300)[0]
                   for a, q in zip(sig.amplitudes, kv))  # fmt: skip
    assert r.entries[0].rms_error ** 2 == pytest.approx(expected, rel=5 * math.sqrt(2 / n))
