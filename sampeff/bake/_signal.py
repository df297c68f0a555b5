"""Band-limited test signals on the surface: sums of 3D plane waves.

A signal is ``g(x) = Σ_i a_i cos(2π k_i·x + φ_i)`` over points ``x`` of the
surface (the flat triangles of the mesh), with wave vectors ``k_i`` in
cycles per world unit.  Restricted to a face, a wave of ``|k| = f`` has the
tangential frequency ``f·sin θ ≤ f`` (θ between ``k`` and the normal), so
every signal here is circularly band-limited to ``f`` on every face, in the
sense of the paper's §2.2.

Kinds (:data:`SIGNAL_KINDS`), each with :data:`N_WAVES` waves, directions
uniform on the sphere of directions and phases uniform in ``[0, 2π)``:

- ``waves``: ``|k_i| = f`` exactly, equal amplitudes -- every wave at the
  band limit, the hardest signal the band limit allows;
- ``broad``: ``|k_i|`` uniform in ``[0, f]``, equal amplitudes -- a spread of
  frequencies, weighted towards low ones;
- ``noise``: band-limited Gaussian noise -- ``k_i`` uniform in the ball
  ``|k| ≤ f`` (a flat 3D power spectrum up to ``f``: ``|k_i| = f·U^(1/3)``)
  and Rayleigh amplitudes (complex Gaussian coefficients), so that with
  many waves the values are nearly normally distributed.

Amplitudes are scaled so that ``Σ a_i² / 2 = 1``: the mean of ``g²`` over
space is 1 (unit RMS), and errors measured against it are absolute and
comparable across meshes and tools.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidOptionError

__all__ = ["N_WAVES", "SIGNAL_KINDS", "Signal", "make_signal", "signal_values"]

#: kinds of test signal
SIGNAL_KINDS = ("waves", "broad", "noise")
#: plane waves per signal
N_WAVES = 64


@dataclass(frozen=True, eq=False)
class Signal:
    """A sum of plane waves ``Σ a_i cos(2π k_i·x + φ_i)`` on 3D points.

    Parameters
    ----------
    wave_vectors : (n_waves, 3) float64 array
        ``k_i`` in cycles per world unit.
    phases : (n_waves,) float64 array
        ``φ_i`` in radians.
    amplitudes : (n_waves,) float64 array
        ``a_i``.
    kind : str
        ``waves``, ``broad``, ``noise``, or ``custom`` for a hand-built one.
    frequency : float
        The band limit ``max |k_i|`` (cycles per world unit).
    """

    wave_vectors: np.ndarray
    phases: np.ndarray
    amplitudes: np.ndarray
    kind: str = "custom"
    frequency: float = math.nan

    @classmethod
    def from_waves(cls, wave_vectors, phases, amplitudes, *, kind="custom"):
        """A signal from explicit waves, checked and converted to float64.

        Examples
        --------
        >>> s = Signal.from_waves([[2.0, 0, 0]], [0.0], [1.0])
        >>> s.frequency, s.values([[0.0, 0, 0], [0.25, 0, 0]]).round(12).tolist()
        (2.0, [1.0, -1.0])
        """
        k = np.ascontiguousarray(wave_vectors, dtype=np.float64)
        phi = np.ascontiguousarray(phases, dtype=np.float64)
        amp = np.ascontiguousarray(amplitudes, dtype=np.float64)
        if k.ndim != 2 or k.shape[1] != 3 or phi.shape != (len(k),) or amp.shape != (len(k),):
            raise InvalidOptionError(
                f"signal: expected wave vectors (n, 3), phases (n,) and amplitudes (n,), got "
                f"shapes {k.shape}, {phi.shape}, {amp.shape}"
            )
        if not (np.isfinite(k).all() and np.isfinite(phi).all() and np.isfinite(amp).all()):
            raise InvalidOptionError("signal: expected finite wave vectors, phases and amplitudes")
        freq = float(np.sqrt((k * k).sum(axis=1)).max()) if len(k) else 0.0
        return cls(k, phi, amp, kind, freq)

    @property
    def n_waves(self) -> int:
        return len(self.phases)

    def values(self, points) -> np.ndarray:
        """The signal at ``points`` ``(n, 3)``: a float64 array ``(n,)``."""
        return signal_values(self, np.asarray(points, dtype=np.float64))


def make_signal(kind, frequency, rng, *, n_waves=N_WAVES) -> Signal:
    """One realization of a test signal of band limit ``frequency``.

    Parameters
    ----------
    kind : {"waves", "broad", "noise"}
    frequency : float
        Band limit f, cycles per world unit (> 0).
    rng : numpy.random.Generator
        Source of the directions, phases and (noise) radii and amplitudes.
    n_waves : int

    Returns
    -------
    Signal

    Examples
    --------
    >>> s = make_signal("waves", 3.0, np.random.default_rng(0), n_waves=8)
    >>> np.linalg.norm(s.wave_vectors, axis=1).round(12).tolist() == [3.0] * 8
    True
    >>> float((s.amplitudes ** 2).sum() / 2)
    1.0
    """
    if kind not in SIGNAL_KINDS:
        raise InvalidOptionError(
            f"signal: expected one of {', '.join(SIGNAL_KINDS)}, got {kind!r}"
        )
    z = rng.uniform(-1.0, 1.0, n_waves)
    azimuth = rng.uniform(0.0, 2.0 * math.pi, n_waves)
    r = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    direction = np.stack([r * np.cos(azimuth), r * np.sin(azimuth), z], axis=1)
    phases = rng.uniform(0.0, 2.0 * math.pi, n_waves)
    amplitudes = np.ones(n_waves)
    if kind == "waves":
        radius = np.full(n_waves, float(frequency))
    elif kind == "broad":
        radius = frequency * rng.uniform(0.0, 1.0, n_waves)
    else:  # noise: uniform in the ball, Rayleigh amplitudes of unit mean square
        radius = frequency * np.cbrt(rng.uniform(0.0, 1.0, n_waves))
        amplitudes = np.sqrt(-np.log1p(-rng.uniform(0.0, 1.0, n_waves)))
    amplitudes = amplitudes * math.sqrt(2.0 / float((amplitudes**2).sum()))
    k = direction * radius[:, None]
    return Signal(np.ascontiguousarray(k), phases, amplitudes, kind, float(frequency))


def signal_values(signal, points, *, chunk=1 << 16):
    """``Σ a_i cos(2π k_i·x + φ_i)`` at each row of ``points`` (numpy, chunked).

    Examples
    --------
    >>> s = Signal.from_waves([[0.0, 0, 0]], [0.0], [2.5])  # a constant
    >>> signal_values(s, np.zeros((3, 3))).tolist()
    [2.5, 2.5, 2.5]
    """
    points = np.asarray(points, dtype=np.float64)
    out = np.empty(len(points))
    k2pi = 2.0 * math.pi * signal.wave_vectors.T  # (3, n_waves)
    for lo in range(0, len(points), chunk):
        # einsum, not BLAS: threaded matrix products stall on busy shared cores
        phase = np.einsum("ij,jk->ik", points[lo : lo + chunk], k2pi) + signal.phases
        out[lo : lo + chunk] = np.einsum("ik,k->i", np.cos(phase), signal.amplitudes)
    return out
