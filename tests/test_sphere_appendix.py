"""The paper's Appendix loop for min ‖n u + m v‖², as printed and with its termination bound fixed.

The text derives that, for a given m, the best squared length is at least
m² (c − b²/a); the code computes that bound as ``rsq = c + l*l*b`` with
``l = −b/a``, i.e. c + b³/a², which is too large whenever b > 0 (or |b| < a):
the loop stops before trying the m that holds the minimum; when b < 0 and
|b|³ > a² c the bound is negative and the loop never stops.  With
``rsq = c + l*b`` (= c − b²/a) it is a correct oracle for sampeff's Gauss
reduction.
"""

import numpy as np
import pytest

from sampeff.lattice import shortest_vector_length


def appendix_min(a, b, c, fixed=False, max_m=10_000):
    """``min_linear_comb_over_lattice`` of the Appendix, transcribed line by line.

    Returns None when the loop would not stop (``m`` beyond ``max_m``).
    """
    minlensq = min(a, c)
    if a > c:  # swap to maximize usefulness of each iteration
        a, c = c, a
    l = -b / a  # noqa: E741 (the paper's name)
    rsq = c + l * b if fixed else c + l * l * b
    m, msq = 1, 1
    while msq * rsq <= minlensq:
        if m > max_m:
            return None
        bestn = np.floor(m * l + 0.5)
        lensq = msq * c + bestn * (2 * m * b + bestn * a)
        minlensq = min(minlensq, lensq)
        m += 1
        msq = m * m
    return minlensq


def _lattice(u, v):
    u, v = np.asarray(u, float), np.asarray(v, float)
    return u @ u, u @ v, v @ v


def test_printed_bound_misses_the_minimum():
    # u = (1, 0), v = (0.6, 0.9): the shortest vector is v − u = (−0.4, 0.9), length² 0.97 < 1
    a, b, c = _lattice([1.0, 0.0], [0.6, 0.9])
    assert appendix_min(a, b, c) == pytest.approx(1.0)  # as printed: wrong
    assert appendix_min(a, b, c, fixed=True) == pytest.approx(0.97)
    assert shortest_vector_length([[1.0, 0.0]], [[0.6, 0.9]])[0] ** 2 == pytest.approx(0.97)


def test_printed_bound_is_not_the_text_bound():
    a, b, c = 1.0, 0.6, 1.17
    l = -b / a  # noqa: E741
    assert c + l * b == pytest.approx(c - b * b / a)  # the text's m²(c − b²/a) for m = 1
    assert c + l * l * b != pytest.approx(c - b * b / a)


def test_printed_bound_can_loop_forever():
    # b < 0 with |b|³ > a² c: rsq = c + b³/a² < 0, so m² rsq <= minlensq for every m
    a, b, c = _lattice([1.0, 0.0], [-1.5, 0.3])
    assert c + b**3 / a**2 < 0
    assert appendix_min(a, b, c) is None
    assert appendix_min(a, b, c, fixed=True) == pytest.approx(0.34)  # v + u = (−0.5, 0.3)


def test_fixed_loop_agrees_with_gauss_reduction():
    rng = np.random.default_rng(11)
    u = rng.normal(size=(400, 2))
    v = rng.normal(size=(400, 2)) + rng.integers(-5, 6, size=(400, 1)) * u  # some shear
    expect = shortest_vector_length(u, v) ** 2
    fixed = np.array([appendix_min(*_lattice(p, q), fixed=True) for p, q in zip(u, v)])
    printed = [appendix_min(*_lattice(p, q), max_m=200) for p, q in zip(u, v)]
    # (working on the metric a, b, c loses a few digits under shear; DESIGN §1)
    np.testing.assert_allclose(fixed, expect, rtol=1e-6)
    stopped = np.array([p is not None for p in printed])
    wrong = np.array([p is not None and p > e * (1 + 1e-9) for p, e in zip(printed, expect)])
    assert wrong.sum() > 10 and (~stopped).sum() > 10  # early stops and endless loops both occur
    assert all(p >= e * (1 - 1e-9) for p, e in zip(printed, expect) if p is not None)
