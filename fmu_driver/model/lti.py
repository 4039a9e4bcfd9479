"""Small linear-systems helpers shared by the model: discretisation, realisation, noise scaling."""

from __future__ import annotations

import math

import control
import numpy as np
import scipy.linalg

from ..errors import ModelError


def zoh(sys: control.LTI, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation (python-control ``sample_system``) as plain arrays A, B, C, D."""
    d = control.sample_system(control.ss(sys), dt, method="zoh")
    return tuple(np.atleast_2d(np.asarray(m, dtype=float)) for m in (d.A, d.B, d.C, d.D))


def zoh_matrices(A, B, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Ad, Bd)`` of the exact ZOH discretisation: ``expm([[A, B], [0, 0]] dt)`` (Van Loan)."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = scipy.linalg.expm(M * dt)
    return E[:n, :n], E[:n, n:]


def relative_degree(tf: control.TransferFunction) -> int:
    """Degree of the denominator minus degree of the numerator of a SISO transfer function."""
    num = np.trim_zeros(np.atleast_1d(tf.num[0][0]), "f")
    den = np.trim_zeros(np.atleast_1d(tf.den[0][0]), "f")
    return len(den) - len(num)


def strictly_proper(tf: control.TransferFunction, omega_c: float) -> control.TransferFunction:
    """Append the fewest first-order poles ``omega_c / (s + omega_c)`` that make ``tf`` strictly proper.

    Needed for forcing-function shaping filters such as ``Hf(s)^2 / Ha(s)`` (improper)
    or ``Hf(s)^2`` (biproper): white noise through a filter with a direct feedthrough
    has infinite variance in continuous time, and its sampled variance would depend on dt.
    """
    extra = max(0, 1 - relative_degree(tf))
    lag = control.tf([omega_c], [1.0, omega_c])
    out = tf
    for _ in range(extra):
        out = out * lag
    return control.minreal(out, verbose=False) if extra else out


def h2_norm(tf: control.TransferFunction) -> float:
    """H2 norm of a stable, strictly proper continuous system via the controllability Gramian."""
    sys = control.ss(tf)
    if np.any(np.abs(sys.D) > 0):
        raise ModelError("the H2 norm needs a strictly proper filter (no direct feedthrough)")
    A, B, C = (np.asarray(m, float) for m in (sys.A, sys.B, sys.C))
    if np.any(np.linalg.eigvals(A).real >= 0):
        raise ModelError("the H2 norm needs a stable filter")
    P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    return math.sqrt(float(np.trace(C @ P @ C.T)))


def noise_std(intensity, dt: float):
    """Sample standard deviation of continuous white noise of intensity ``intensity`` (two-sided PSD
    ``intensity**2``) held over a step ``dt``: ``intensity / sqrt(dt)``, so that a ZOH-discretised filter
    driven by it has the continuous filter's output variance as dt -> 0."""
    return intensity / math.sqrt(dt)


def delay_taps(tau: float, dt: float, name: str) -> tuple[int, float]:
    """Split a delay into whole steps ``n`` and a fraction ``f`` in [0, 1).

    The delayed signal is interpolated linearly between adjacent taps of the shift
    register (Pick 2004): ``y(k) = (1 - f) s(k - n) + f s(k - n - 1)``, so the model's
    output varies continuously with ``tau`` (needed by a gradient search). Delays must be at
    least one step: the driver's output then depends only on measurements of earlier steps,
    which breaks the driver-vehicle loop.
    """
    steps = tau / dt
    n = int(math.floor(steps + 1e-9))
    f = steps - n
    if f < 1e-9:
        f = 0.0
    if n < 1:
        raise ModelError(f"parameter {name} = {tau!r} s is shorter than one model step dt = {dt!r} s")
    return n, f


def multisine_rms(amplitudes, omega, tf: control.TransferFunction | None = None) -> float:
    """Steady-state RMS of ``sum A_i sin(omega_i t + phi_i)`` (distinct frequencies), after ``tf`` if given:
    ``sqrt(sum (A_i |tf(j omega_i)|)^2 / 2)``."""
    A = np.asarray(amplitudes, float)
    if tf is not None:
        A = A * np.abs(np.array([complex(tf(1j * w)) for w in np.atleast_1d(omega)]))
    return math.sqrt(0.5 * float(np.sum(A ** 2)))
