import itertools
import math
from fractions import Fraction

import numpy as np
import pytest

from sampeff.errors import InvalidMeshError
from sampeff.lattice import (
    HEX, RECT, lattice_bound_factor, reduce_basis, sampling_lattice, shortest_vector_length,
)


def appendix_min_lensq(a, b, c, *, printed_bound=False):
    """The paper's Appendix loop, ported line by line.

    ``printed_bound=True`` uses the printed termination bound ``rsq = c + l*l*b``;
    the derivation in the text (the squared length at the real minimiser for
    ``m = 1`` is ``c - b²/a``) gives ``rsq = c + l*b``, used otherwise.
    """
    minlensq = min(a, c)
    if a > c:
        a, c = c, a
    l = -b / a
    rsq = c + l * l * b if printed_bound else c + l * b
    m, msq = 1, 1
    while msq * rsq <= minlensq:
        bestn = math.floor(m * l + 0.5)
        lensq = msq * c + bestn * (2 * m * b + bestn * a)
        minlensq = min(minlensq, lensq)
        m += 1
        msq = m * m
        if m > 10_000:
            raise RuntimeError("no termination")
    return minlensq


def brute_force_min_lensq(u, v, reach=60):
    best = math.inf
    for n, m in itertools.product(range(-reach, reach + 1), repeat=2):
        if n or m:
            w = n * np.asarray(u) + m * np.asarray(v)
            best = min(best, float(w @ w))
    return best


def test_appendix_oracle_agrees_with_brute_force(rng):
    for _ in range(40):
        u, v = rng.normal(size=3), rng.normal(size=3)
        a, b, c = u @ u, u @ v, v @ v
        assert appendix_min_lensq(a, b, c) == pytest.approx(brute_force_min_lensq(u, v, 12), rel=1e-12)


def test_printed_appendix_bound_stops_too_early():
    # b > 0 makes the printed rsq = c + b³/a² larger than the true c - b²/a,
    # so the loop stops before m = 1 is tried and returns min(a, c) = 0.9.
    u, v = np.array([1.0, 0, 0]), np.array([0.9, 0.3, 0])
    a, b, c = u @ u, u @ v, v @ v
    truth = brute_force_min_lensq(u, v, 10)
    assert truth == pytest.approx(0.1 ** 2 + 0.3 ** 2)
    assert appendix_min_lensq(a, b, c) == pytest.approx(truth)
    assert appendix_min_lensq(a, b, c, printed_bound=True) == pytest.approx(0.9)


def test_gauss_reduction_matches_appendix_oracle_on_random_bases(rng):
    u = rng.normal(size=(500, 3))
    v = rng.normal(size=(500, 3))
    got = shortest_vector_length(u, v) ** 2
    a, b, c = (u * u).sum(1), (u * v).sum(1), (v * v).sum(1)
    want = [appendix_min_lensq(*abc) for abc in zip(a, b, c)]
    np.testing.assert_allclose(got, want, rtol=1e-12)


def _exact_min_lensq(u, v):
    """Exact Gauss reduction in rationals (the numbers of u and v taken exactly)."""
    u = [Fraction(x) for x in u]
    v = [Fraction(x) for x in v]

    def dot(p, q):
        return sum(x * y for x, y in zip(p, q))

    if dot(v, v) < dot(u, u):
        u, v = v, u
    while True:
        r = dot(u, v) / dot(u, u)
        mu = math.floor(r + Fraction(1, 2))
        if mu == 0:
            return dot(u, u)
        v = [y - mu * x for x, y in zip(u, v)]
        if dot(v, v) < dot(u, u):
            u, v = v, u
        else:
            return dot(u, u)


@pytest.mark.parametrize("shear", [1e3, 1e6, 1e9, 1e12])
def test_extreme_shear_against_exact_rationals(rng, shear):
    for _ in range(5):
        base = rng.normal(size=3)
        other = rng.normal(size=3)
        u = base
        v = shear * base + other  # a huge multiple of u plus a small part
        got = shortest_vector_length(u[None], v[None])[0] ** 2
        want = float(_exact_min_lensq(u, v))
        assert got == pytest.approx(want, rel=1e-6)


def test_reduction_steps_grow_slowly_with_shear():
    u = np.array([[1.0, 0.0, 0.0]])
    steps = []
    for k in range(1, 13):
        # Fibonacci-like hard bases need the most steps for their size
        v = np.array([[10.0 ** k + 0.5, 1.0, 0.0]])
        steps.append(int(reduce_basis(u, v)[2][0]))
    assert max(steps) <= 3
    fib = [1, 1]
    while len(fib) < 40:
        fib.append(fib[-1] + fib[-2])
    hard_u = np.array([[fib[30], fib[29], 0.0]]) / fib[30]
    hard_v = np.array([[fib[31], fib[30], 0.0]]) / fib[30] + [[0, 1e-9, 0]]
    n = int(reduce_basis(hard_u, hard_v)[2][0])
    assert 10 <= n <= 60


def test_reduced_basis_is_reduced(rng):
    u, v = rng.normal(size=(200, 2)) * 5, rng.normal(size=(200, 2)) * 5
    ru, rv, _ = reduce_basis(u, v)
    uu, vv, uv = (ru * ru).sum(1), (rv * rv).sum(1), (ru * rv).sum(1)
    assert (uu <= vv * (1 + 1e-12)).all()
    assert (np.abs(uv) <= 0.5 * uu * (1 + 1e-12)).all()
    # same lattice: same covolume
    np.testing.assert_allclose(
        np.abs(ru[:, 0] * rv[:, 1] - ru[:, 1] * rv[:, 0]),
        np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]), rtol=1e-9,
    )


def test_sampling_lattices():
    np.testing.assert_array_equal(sampling_lattice(None), RECT)
    np.testing.assert_array_equal(sampling_lattice("rect"), RECT)
    np.testing.assert_array_equal(sampling_lattice("hex"), HEX)
    # unit hexagonal lattice: three shortest vectors of length 1
    assert shortest_vector_length(HEX[:, :1].T, HEX[:, 1:].T)[0] == pytest.approx(1)
    assert lattice_bound_factor("hex") == pytest.approx(math.sqrt(3) / 2)
    assert lattice_bound_factor(2 * RECT) == pytest.approx(2.0)


@pytest.mark.parametrize("bad, msg", [
    ("square", "expected 'rect', 'hex'"),
    (np.ones((3, 2)), "finite 2x2"),
    ([[1, 2], [2, 4]], "singular"),
    ([[1, np.nan], [0, 1]], "finite 2x2"),
])
def test_sampling_lattice_rejects(bad, msg):
    with pytest.raises(InvalidMeshError, match=msg):
        sampling_lattice(bad)
