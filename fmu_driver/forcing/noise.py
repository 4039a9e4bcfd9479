"""Seeded, sampled realisations of shaped continuous white noise.

Continuous white noise ``w(t)`` of two-sided power spectral density ``W^2`` (the
``intensity`` ``W``) drives a strictly proper, stable transfer function ``H(s)``; its output
has the stationary variance ``W^2 ||H||_2^2`` with ``||H||_2^2 = (1/2 pi) int |H(jw)|^2 dw
= C P C^T``, ``A P + P A^T + B B^T = 0`` (Zhou, Doyle & Glover, *Robust and Optimal
Control*, 1996, Sec. 4.4; Kwakernaak & Sivan, *Linear Optimal Control Systems*, 1972,
Sec. 1.11).

Sampling: ``H`` is discretised with a zero-order hold (``scipy.signal.cont2discrete``) and
driven by independent Gaussian samples of variance ``W^2 / dt`` held over each step -- the
convention of a discrete Kalman filter's process noise for a continuous intensity (Franklin,
Powell & Workman, *Digital Control of Dynamic Systems*, 1998, Sec. 9.4).  The output
statistics are then independent of ``dt`` up to a relative error of order ``(dt/T)^2/12``
for the fastest time constant ``T`` (e.g. exactly ``tanh(dt/2T)/(dt/2T) - 1`` for
``1/(Ts+1)``).  ``H`` must be strictly proper: a direct feedthrough would pass the white
samples through and make the output variance grow as ``1/dt``.

Random stream: the Gaussian sample ``w_k`` that enters the filter at step ``k`` is the
standard normal of Philox counter ``k``, channel 0, under the seed
(:func:`fmu_driver.model.philox.normals`, Salmon et al. 2011 with the documented Box-Muller
transform), times ``W / sqrt(dt)``: the same numbers the exported forcing FMU draws in C
(``fmu_driver/export/c_forcing.py``), and any sample's input drawn without the ones before it.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.signal

from fmu_driver.errors import ModelError
from fmu_driver.model import philox


def _tf_coefficients(values, name: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(values, dtype=float))
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ModelError(f"shaped noise {name}: expected a non-empty list of finite coefficients, got {values!r}")
    nz = np.flatnonzero(arr)
    if nz.size == 0:
        if name == "den":
            raise ModelError("shaped noise den: the denominator is zero")
        return np.zeros(1)
    return arr[nz[0]:]


class ShapedNoise:
    """White noise of intensity ``W`` shaped by ``H(s) = num(s)/den(s)``, sampled every ``dt``.

    Parameters
    ----------
    num, den : sequence of float
        Coefficients of ``H(s)`` in descending powers of ``s``; ``H`` strictly proper and
        stable.
    intensity : float
        ``W``, the square root of the two-sided PSD of the continuous white noise (unit of
        the input of ``H`` times sqrt(s)).
    dt : float
        Sample time [s].
    seed : int
        The random stream, an integer in ``[0, 2^53)`` (module docstring: Philox); same seed,
        same realisation.

    Notes
    -----
    Sample ``k`` is the output at ``t = k dt``; the filter starts at rest, so sample 0 is 0
    and the process is stationary after a few of ``H``'s time constants.
    """

    def __init__(self, num, den, intensity: float, dt: float, seed: int, block: int = 4096):
        num_a, den_a = _tf_coefficients(num, "num"), _tf_coefficients(den, "den")
        if num_a.size >= den_a.size:
            raise ModelError(
                f"shaped noise: H(s) must be strictly proper (numerator degree {num_a.size - 1} must be below "
                f"denominator degree {den_a.size - 1}); a direct feedthrough makes the variance depend on dt"
            )
        poles = np.roots(den_a)
        if np.any(poles.real >= 0):
            raise ModelError(f"shaped noise den: H(s) must be stable for stationary noise, poles {poles.tolist()}")
        if not (math.isfinite(intensity) and intensity >= 0):
            raise ModelError(f"shaped noise intensity: expected a finite number >= 0, got {intensity!r}")
        if not (math.isfinite(dt) and dt > 0):
            raise ModelError(f"shaped noise dt: expected a positive sample time in s, got {dt!r}")
        self.num, self.den = num_a, den_a
        self.intensity, self.dt = float(intensity), float(dt)
        self._seed = philox.check_seed(seed)
        self._key = philox.key(self._seed)
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                numd, dend, _ = scipy.signal.cont2discrete((num_a, den_a), self.dt, method="zoh")
            self._b, self._a = np.asarray(numd, float).ravel(), np.asarray(dend, float).ravel()
            ok = np.all(np.isfinite(self._b)) and np.all(np.isfinite(self._a))
        except (ValueError, np.linalg.LinAlgError):
            ok = False
        if not ok:  # e.g. a pole at -1/tau with tau = 1e-300: exp(A dt) leaves the floating-point range
            raise ModelError(f"shaped noise: H(s) = {num_a.tolist()} / {den_a.tolist()} cannot be sampled at "
                             f"dt = {self.dt:g} s (its poles {np.roots(den_a).tolist()} leave the floating-point range)")
        self._sigma = self.intensity / math.sqrt(self.dt)
        self._block = int(block)
        self.reset()

    @property
    def seed(self) -> int:
        """The Philox seed of the realisation."""
        return self._seed

    @property
    def discrete(self) -> tuple[np.ndarray, np.ndarray]:
        """``(b, a)``: the zero-order-hold ``H(z)`` the white samples are filtered by (``lfilter``)."""
        return self._b.copy(), self._a.copy()

    @property
    def sigma(self) -> float:
        """Standard deviation ``W / sqrt(dt)`` of the white samples."""
        return self._sigma

    def reset(self) -> None:
        """Restart the realisation from its seed."""
        self._drawn = 0  # Philox counter of the next white sample
        self._zi = np.zeros(max(self._a.size, self._b.size) - 1)
        self._buffer = np.empty(0)
        self._pos = 0

    def _generate(self, n: int) -> np.ndarray:
        w = self._sigma * philox.normals(self._key, self._drawn, n, 1)[:, 0]
        self._drawn += n
        y, self._zi = scipy.signal.lfilter(self._b, self._a, w, zi=self._zi)
        return y

    def sample(self, n_steps: int) -> np.ndarray:
        """The next ``n_steps`` samples of the realisation (continues after earlier calls)."""
        if n_steps < 0:
            raise ModelError(f"shaped noise n_steps: expected >= 0, got {n_steps}")
        head = self._buffer[self._pos:self._pos + n_steps]
        self._pos += head.size
        rest = n_steps - head.size
        return np.concatenate([head, self._generate(rest)]) if rest else head.copy()

    def next(self) -> float:
        """The next sample (buffered; the same sequence as :meth:`sample`)."""
        if self._pos >= self._buffer.size:
            self._buffer, self._pos = self._generate(self._block), 0
        value = self._buffer[self._pos]
        self._pos += 1
        return float(value)

    def variance(self) -> float:
        """Stationary variance of the continuous process, ``W^2 ||H||_2^2`` (Lyapunov equation)."""
        A, B, C, _ = scipy.signal.tf2ss(self.num, self.den)
        P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
        return float(self.intensity**2 * (C @ P @ C.T).item())

    def __repr__(self) -> str:
        return f"ShapedNoise(num={self.num.tolist()}, den={self.den.tolist()}, W={self.intensity:g}, dt={self.dt:g})"
