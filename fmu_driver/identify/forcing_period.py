"""The forcing's period, its excited frequencies and the analysis window, read from the data.

A multisine forcing function (Zaal et al. 2009; the seed paper's Sec. 3.1) is a sum of sines at
integer multiples ``n_i`` of a base frequency ``1/T``: it repeats with period ``T``, and over a
window of ``P`` whole periods every sine falls on DFT bin ``P n_i`` without leakage (Pintelon &
Schoukens 2012, Sec. 2.2: periodic excitation).  The identification needs such a window, so

1. **Period.**  ``T`` is the smallest lag ``L`` at which the record repeats itself:
   ``d(L) = sum (s[n] - s[n-L])^2 / sum (s[n]^2 + s[n-L]^2)`` over the last ``L`` samples
   (``s``: both forcing functions, each scaled to unit RMS) is 0 for a periodic signal and about 1
   for unrelated segments.  Lags shorter than the first one with ``d > 1/2`` are skipped (a
   smooth signal resembles itself one sample later); the first group of lags with
   ``d < REPEAT_TOL`` is taken and its minimum is ``T``.  This is the repeatability of the forcing
   over consecutive periods; it needs at least two periods in the record.  A record that is one
   period only (e.g. the 81.92 s AE2224-I files) does not repeat: it is taken as one period when
   its spectrum is a line spectrum (``LINE_POWER`` of the forcing's power in at most
   ``LINE_FRACTION`` of the DFT bins; a non-periodic record leaks power over many bins).
2. **Periodic part.**  With ``T`` known, the record is periodic from the first sample after the
   last one that differs from its value one period later by more than ``START_TOL`` x RMS (a
   fade-in ramp, a run-in, is not periodic).
3. **Window.**  The default is the longest whole number of periods of the periodic part that ends
   at the end of the record; a requested window must be a whole number of periods (to half a
   sample) that fits in the periodic part.

The thresholds are this project's choices (documented in docs/identification.md, "Fit your own
data"), not sourced values.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DataError
from .data import TrackingData
from .vaf import excited_bins

#: consecutive periods must agree to this fraction of their power (``d(T)``)
REPEAT_TOL = 1e-3
#: ``d(L)`` above which a given period (``--period``) is refused: looser than :data:`REPEAT_TOL`,
#: a forcing written with few digits still passes; a wrong period gives ``d`` of order 1
GIVEN_REPEAT_TOL = 0.01
#: a sample belongs to the periodic part when it equals its value one period later to this x RMS
START_TOL = 1e-2
#: a one-period record: this fraction of the forcing's power ...
LINE_POWER = 1 - 1e-4
#: ... lies in at most this fraction of its DFT bins
LINE_FRACTION = 0.05


@dataclass(frozen=True)
class Forcing:
    """The forcing's period and excitation, and the chosen whole-period window of a record.

    Attributes
    ----------
    period : float
        Forcing period ``T`` [s] (a whole number of samples).
    period_samples : int
        ``T / dt``.
    periodic_from : float
        Time from the record's first sample [s] at which the periodic part begins.
    repeatability : float or None
        ``d(T)``: relative power of the difference of the last two periods (None: the record is
        one period, or shorter than two).
    n_periods : int
        Whole periods in the window.
    window : float
        The window [s]: the last ``n_periods`` periods of the record.
    target, disturbance : tuple of int
        Excited harmonics ``n`` (frequencies ``2 pi n / T`` rad/s) of ``f_t`` and ``f_d``.
    how : str
        ``"detected"`` (repetition), ``"one period"`` (line spectrum) or ``"given"`` (``period=``).
    """

    period: float
    period_samples: int
    periodic_from: float
    repeatability: float | None
    n_periods: int
    window: float
    target: tuple[int, ...]
    disturbance: tuple[int, ...]
    how: str

    @property
    def omega_target(self) -> np.ndarray:
        """Target frequencies [rad/s]."""
        return 2 * np.pi * np.asarray(self.target, float) / self.period

    @property
    def omega_disturbance(self) -> np.ndarray:
        """Disturbance frequencies [rad/s]."""
        return 2 * np.pi * np.asarray(self.disturbance, float) / self.period

    def to_dict(self) -> dict:
        """JSON-ready summary (frequencies in rad/s)."""
        return {"period": self.period, "how": self.how, "periodic_from": self.periodic_from,
                "repeatability": self.repeatability, "n_periods": self.n_periods, "window": self.window,
                "target_harmonics": list(self.target), "disturbance_harmonics": list(self.disturbance),
                "target_omega": self.omega_target.tolist(), "disturbance_omega": self.omega_disturbance.tolist()}


def _combined(data: TrackingData) -> np.ndarray:
    """``f_t`` and ``f_d``, each scaled to unit RMS (a constant one left out)."""
    parts = [a / np.sqrt(np.mean(a**2)) for a in (data.f_t - data.f_t.mean(), data.f_d - data.f_d.mean())
             if np.ptp(a) > 0]
    if not parts:
        raise DataError(f"{data.source}: variables for 'f_t' and 'f_d' are both constant: no forcing to identify from")
    return np.sum(parts, axis=0)


def repeat_error(s: np.ndarray, lag: int) -> float:
    """``d(L)``: relative power of ``s[n] - s[n - L]`` over the last ``L`` samples (module docstring).

    Parameters
    ----------
    s : ndarray, shape (N,)
        The signal.
    lag : int
        ``L``, with ``1 <= L <= N/2``.

    Returns
    -------
    float
        0 for a signal periodic with period ``L`` over its last ``2L`` samples, about 1 for unrelated segments.
    """
    a, b = s[-lag:], s[-2 * lag:-lag]
    den = float(a @ a + b @ b)
    return float(np.sum((a - b) ** 2)) / den if den > 0 else 0.0


def _detect_lag(s: np.ndarray) -> tuple[int, float] | None:
    """Smallest repeating lag and its ``d``, or None when the record does not repeat."""
    n = s.size
    decorrelated = False
    best: tuple[int, float] | None = None
    for lag in range(1, n // 2 + 1):
        d = repeat_error(s, lag)
        if not decorrelated:
            decorrelated = d > 0.5
            continue
        if d < REPEAT_TOL:
            if best is None or d < best[1]:
                best = (lag, d)
        elif best is not None:  # the first group of repeating lags is over
            break
    return best


def _is_line_spectrum(s: np.ndarray) -> bool:
    p = np.abs(np.fft.rfft(s))[1:] ** 2
    if p.sum() == 0:
        return False
    cum = np.cumsum(np.sort(p)[::-1]) / p.sum()
    needed = int(np.searchsorted(cum, LINE_POWER)) + 1
    return needed <= LINE_FRACTION * p.size


def _periodic_start(s: np.ndarray, lag: int) -> int:
    """First sample of the periodic part (step 2 of the module docstring)."""
    if s.size < 2 * lag:
        return s.size - lag  # one period: nothing to compare, the last period is taken
    diff = np.abs(s[lag:] - s[:-lag])
    bad = np.flatnonzero(diff > START_TOL * np.sqrt(np.mean(s**2)))
    return int(bad[-1] + 1) if bad.size else 0


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def _valid_list(period: float, most: int) -> str:
    vals = [_fmt(k * period) for k in range(1, most + 1)]
    return ", ".join(vals) if len(vals) <= 6 else ", ".join(vals[:3] + ["..."] + vals[-2:])


def analyse_forcing(data: TrackingData, *, period: float | None = None, window: float | None = None,
                    period_option: str = "--period", window_option: str = "--window") -> Forcing:
    """Period, periodic part, whole-period window and excited harmonics of ``data``'s forcing.

    Parameters
    ----------
    data : TrackingData
        The whole record (runs are not used, only ``f_t`` and ``f_d``).
    period : float, optional
        The forcing period [s] if known (checked to be a whole number of samples); default: detected.
    window : float, optional
        The window [s]; must be a whole number of periods within the periodic part.  Default:
        the longest such window ending at the end of the record.
    period_option, window_option : str
        Names of the options in error messages.

    Returns
    -------
    Forcing

    Raises
    ------
    DataError
        One line naming the file or option: no forcing, no period found, a period that is not a
        whole number of samples or longer than the record, a window that is not a whole number of
        periods (naming the valid ones), no excitation in the window.
    """
    src, dt, n = data.source, data.dt, data.t.size
    s = _combined(data)
    repeat: float | None = None
    if period is not None:
        if not np.isfinite(period) or period <= 0:
            raise DataError(f"{period_option} {period}: expected a positive period [s]")
        lag = int(round(period / dt))
        if lag < 2 or abs(lag * dt - period) > 1e-6 * period + 1e-9:
            raise DataError(f"{period_option} {period}: not a whole number of samples of {src} (dt = {_fmt(dt)} s)")
        if lag > n:
            raise DataError(f"{period_option} {period}: longer than the {_fmt(n * dt)} s record of {src}")
        how = "given"
        if n >= 2 * lag:
            repeat = repeat_error(s, lag)
            if repeat > GIVEN_REPEAT_TOL:  # a wrong period would pass the window checks with one period
                found = _detect_lag(s)
                hint = f"; the forcing repeats every {_fmt(found[0] * dt)} s" if found else ""
                raise DataError(f"{period_option} {period}: f_t/f_d of {src} do not repeat with that period (their "
                                f"difference over the last two periods holds {100 * repeat:.3g} % of their power, "
                                f"expected < {100 * GIVEN_REPEAT_TOL:g} %){hint}")
    else:
        found = _detect_lag(s)
        if found is not None:
            (lag, repeat), how = found, "detected"
        elif _is_line_spectrum(s):
            lag, how = n, "one period"
        else:
            raise DataError(f"{src}: no forcing period found: f_t/f_d do not repeat within the record and the "
                            f"record is not one period (no line spectrum); give {period_option}")
    start = _periodic_start(s, lag)
    most = (n - start) // lag
    T = lag * dt
    if most < 1:
        raise DataError(f"{src}: the periodic part ({_fmt((n - start) * dt)} s) is shorter than one {_fmt(T)} s period")
    if window is None:
        k = most
    else:
        if not np.isfinite(window) or window <= 0:
            raise DataError(f"{window_option} {window}: expected a positive duration [s], a whole number of the "
                            f"{_fmt(T)} s forcing periods: {_valid_list(T, most)} s")
        k = int(round(window / T))
        if abs(window - k * T) > 0.5 * dt or not 1 <= k <= most:
            raise DataError(f"{window_option} {_fmt(window)}: not a whole number of the {_fmt(T)} s forcing periods in the "
                            f"periodic part ({_fmt(start * dt)}-{_fmt(n * dt)} s) of {src}; valid windows: "
                            f"{_valid_list(T, most)} s")
    nw = k * lag
    harm = []
    for name, f in (("f_t", data.f_t), ("f_d", data.f_d)):
        seg = f[-nw:]
        bins = excited_bins(seg) if np.ptp(seg) > 0 else np.zeros(0, int)
        off = bins[bins % k != 0]
        if off.size:
            raise DataError(f"{src}: '{name}' has power at {off.size} frequencies between the harmonics of the "
                            f"{_fmt(T)} s period (e.g. {_fmt(off[0] / (nw * dt))} Hz): not periodic with that period")
        harm.append(tuple(int(b) for b in bins // k))
    if not harm[0] and not harm[1]:
        raise DataError(f"{src}: no excited frequencies in f_t / f_d over the {_fmt(k * T)} s window")
    return Forcing(T, lag, start * dt, repeat, k, k * T, harm[0], harm[1], how)
