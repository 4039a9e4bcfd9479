"""How good is a linear model: a multisine validation experiment on the FMU itself.

Each input in turn gets a Schroeder-phased multisine (Schroeder 1970, IEEE Trans. Inf. Theory
16(1), 85-89) at ``FREQUENCIES`` (0.1-20 rad/s, the band of the driver and pilot models),
central in sign like the pulses. The same least-squares harmonic fit (cos/sin at each frequency
plus a quadratic trend that absorbs integrator drift) is applied to the FMU's outputs and to the
outputs of the model discretised with the same zero-order hold, so transients and the hold bias
both alike; the frequency-response error is the relative difference of the fitted harmonics.
"""

from __future__ import annotations

import numpy as np

from .cs import Experimenter
from .model import LinearModel
from .realise import c2d_zoh

__all__ = ["FREQUENCIES", "check"]

#: Validation frequencies [rad/s]: integer multiples of 0.1 rad/s, so one 62.8 s period holds all.
FREQUENCIES = 0.1 * np.array([1, 2, 5, 10, 20, 50, 100, 200], dtype=float)


def _schroeder_phases(K: int) -> np.ndarray:
    """phi_k = -pi k (k-1) / K (Schroeder 1970, Eq. 11), low crest factor for equal amplitudes."""
    k = np.arange(1, K + 1)
    return -np.pi * k * (k - 1) / K


def _simulate(model: LinearModel, du: np.ndarray, dt: float) -> np.ndarray:
    n = model.A.shape[0]
    if n == 0:
        return du @ model.D.T
    Ad, Bd = c2d_zoh(model.A, model.B, dt)
    bu = du @ Bd.T
    X = np.empty((len(du), n))
    x = np.zeros(n)
    for k in range(len(du)):
        X[k] = x
        x = Ad @ x + bu[k]
    return X @ model.C.T + du @ model.D.T


def check(exp: Experimenter, model: LinearModel, delta: np.ndarray,
          frequencies: np.ndarray = FREQUENCIES) -> dict:
    """Validate ``model`` against the FMU behind ``exp``.

    Parameters
    ----------
    delta
        Per-input multisine amplitude of each harmonic.

    Returns
    -------
    dict
        ``fit_residual`` (max over inputs and outputs of ||y_fmu - y_model|| / ||y_fmu||, time
        domain), ``max_frf_error`` (max relative |H_fmu - H_model| over the frequencies, each
        normalised by max(|H_fmu(w)|, 1e-3 max_w |H_fmu|)), ``band`` and per-frequency errors.
    """
    dt = exp.dt
    T = 2 * np.pi / frequencies.min()
    N = int(np.ceil(T / dt)) + 1
    t = np.arange(N) * dt
    phi = _schroeder_phases(len(frequencies))
    wave = np.cos(np.outer(t, frequencies) + phi).sum(axis=1)
    X = np.column_stack([np.ones(N), t / T, (t / T) ** 2, np.cos(np.outer(t, frequencies)),
                         np.sin(np.outer(t, frequencies))])
    K = len(frequencies)
    Q, R = np.linalg.qr(X)  # one factorisation for every least-squares harmonic fit
    fit_ls = lambda Y: np.linalg.solve(R, Q.T @ Y)
    m, p = len(exp.u_ref), len(exp.y_ref)
    fit, frf_err = 0.0, np.zeros(K)
    for j in range(m):
        du = np.zeros((N, m))
        du[:, j] = delta[j] * wave
        y_f = (exp.run(du) - exp.run(-du)) / 2
        y_m = _simulate(model, du, dt)
        num = np.linalg.norm(y_f - y_m, axis=0)
        den = np.linalg.norm(y_f - y_f.mean(axis=0), axis=0)
        live = den > 0
        if live.any():
            fit = max(fit, float(np.max(num[live] / den[live])))
        coef_f = fit_ls(y_f)
        coef_m = fit_ls(y_m)
        H_f = (coef_f[3:3 + K] - 1j * coef_f[3 + K:]) / (delta[j] * np.exp(1j * phi))[:, None]
        H_m = (coef_m[3:3 + K] - 1j * coef_m[3 + K:]) / (delta[j] * np.exp(1j * phi))[:, None]
        peak = np.abs(H_f).max(axis=0)
        for i in range(p):
            if peak[i] == 0 and np.abs(H_m[:, i]).max() == 0:
                continue
            floor = max(peak[i], 1e-300) * 1e-3
            frf_err = np.maximum(frf_err, np.abs(H_f[:, i] - H_m[:, i]) / np.maximum(np.abs(H_f[:, i]), floor))
    return {"fit_residual": fit, "max_frf_error": float(frf_err.max()),
            "band_rad_s": [float(frequencies.min()), float(frequencies.max())],
            "frf_error_by_frequency": {f"{w:g}": float(e) for w, e in zip(frequencies, frf_err)},
            "validation": f"multisine, {N} steps of {dt:g} s per run, {exp.mode}"}
