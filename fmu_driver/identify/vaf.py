"""Variance accounted for: the seed paper's Eq. (8), in time and at the excited frequencies.

``VAF = (1 - sum_k (u_exp(k) - u_model(k))^2 / sum_k u_exp(k)^2) * 100 %``  (Nash & Cole, Eq. 8).

Note the denominator is the sum of squares of the measured signal, not its variance about the
mean (the paper's definition; the two coincide for the zero-mean multisine responses here).

The frequency-domain VAF applies the same formula to the DFT coefficients of the last
integer-period window at the excited bins only.  Because the forcing functions are periodic in
that window (81.92 s = 8192 samples, Zaal et al. 2009), every excited sinusoid falls on one DFT
bin without leakage, and the human remnant at the other bins is excluded.
"""

from __future__ import annotations

import numpy as np

from ..errors import DataError


def vaf(measured: np.ndarray, model: np.ndarray) -> float:
    """Eq. (8) VAF [%] of ``model`` against ``measured`` (1-D arrays of equal length, or columns)."""
    m = np.asarray(measured, dtype=float)
    p = np.asarray(model, dtype=float)
    if m.shape != p.shape:
        raise DataError(f"vaf: measured shape {m.shape} differs from model shape {p.shape}")
    den = float(np.sum(m**2))
    if den == 0.0:
        raise DataError("vaf: the measured signal is identically zero")
    return (1.0 - float(np.sum((m - p) ** 2)) / den) * 100.0


def excited_bins(*signals: np.ndarray, rel_threshold: float = 1e-3) -> np.ndarray:
    """DFT bins (of the full record) where any of ``signals`` has amplitude > ``rel_threshold`` x its peak.

    The record must span an integer number of forcing periods (e.g. 8192 samples = 81.92 s).
    """
    bins: set[int] = set()
    for s in signals:
        a = np.abs(np.fft.rfft(np.asarray(s, dtype=float)))
        a[0] = 0.0  # the mean is not an excitation
        if a.max() > 0:
            bins.update(np.flatnonzero(a > rel_threshold * a.max()).tolist())
    return np.array(sorted(bins), dtype=int)


def vaf_excited(measured: np.ndarray, model: np.ndarray, bins: np.ndarray) -> float:
    """Eq. (8) applied to the DFT coefficients at ``bins`` only [%] (remnant at other bins removed).

    By Parseval's theorem this equals the time-domain VAF of the two signals after both are
    filtered to the excited sinusoids.
    """
    m = np.asarray(measured, dtype=float)
    p = np.asarray(model, dtype=float)
    if m.shape != p.shape:
        raise DataError(f"vaf_excited: measured shape {m.shape} differs from model shape {p.shape}")
    M = np.fft.rfft(m, axis=0)[bins]
    P = np.fft.rfft(p, axis=0)[bins]
    den = float(np.sum(np.abs(M) ** 2))
    if den == 0.0:
        raise DataError("vaf_excited: the measured signal has no power at the excited bins")
    return (1.0 - float(np.sum(np.abs(M - P) ** 2)) / den) * 100.0
