"""Compiled map search: the numba twin of :func:`sampeff.optimize._affine` 's Γ² of maps.

Same arithmetic as the numpy reference (``_mapped_forms`` then the Gauss
reduction of ``_shortest_squared``, element by element, the same float64
expressions in the same order), without the ``(k, m)`` temporaries: the map
search evaluates a few hundred maps on a few hundred faces per chart, a few
thousand times on a large layout.
"""

from __future__ import annotations

import numpy as np

from .._backend import njit

__all__ = ["mapped_gamma2"]


@njit(cache=True, error_model="numpy")
def mapped_gamma2(a, b, c, det, inv):  # pragma: no cover - compiled
    """``det / |shortest lattice vector|²`` of ``M^T G M`` for every map ``M`` of ``inv``
    (k, 2, 2) and face form ``(a, b, c)``, ``det`` (m,): a (k, m) array, inf where not
    finite."""
    k = inv.shape[0]
    m = a.shape[0]
    out = np.empty((k, m))
    for i in range(k):
        m00, m01 = inv[i, 0, 0], inv[i, 0, 1]
        m10, m11 = inv[i, 1, 0], inv[i, 1, 1]
        for j in range(m):
            aj, bj, cj = a[j], b[j], c[j]
            x = m00 * m00 * aj + 2.0 * m00 * m10 * bj + m10 * m10 * cj
            y = m00 * m01 * aj + (m00 * m11 + m01 * m10) * bj + m10 * m11 * cj
            z = m01 * m01 * aj + 2.0 * m01 * m11 * bj + m11 * m11 * cj
            for _ in range(80):
                if x > z:
                    x, z = z, x
                mu = np.rint(y / x)
                if mu == 0.0:
                    break
                z = z - mu * (2.0 * y - mu * x)
                y = y - mu * x
            g2 = det[j] / min(x, z)
            out[i, j] = g2 if np.isfinite(g2) else np.inf
    return out
