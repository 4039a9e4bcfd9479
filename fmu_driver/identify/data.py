"""Measured tracking data: load CSV / MATLAB ``.mat`` files through a variable mapping, validate.

A compensatory tracking run (Zaal et al. 2009, seed paper Fig. 4) is described by the time
vector ``t``, the target ``f_t`` and disturbance ``f_d`` forcing functions, the operator's control
output ``u``, the controlled-element output ``x`` and (optionally) the displayed error ``e``.
Several repeated runs of the same forcing may be stored side by side (columns of a 2-D ``.mat``
variable, or several CSV columns); the forcing is shared by all runs.

Everything inside is SI (rad, s): data in degrees is converted at load (``units="deg"``).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..errors import DataError

#: canonical signal names and whether they are required
SIGNALS: dict[str, bool] = {"t": True, "f_t": True, "f_d": True, "u": True, "x": True, "e": False}
#: signals that may hold several runs (the forcing is shared)
RUN_SIGNALS = ("u", "x", "e")

#: mapping of the TU Delft AE2224-I yaw-tracking files (../shared/data/ae2224i/README.md)
AE2224I_MAPPING: dict[str, str] = {"t": "t", "f_t": "ft", "f_d": "fd", "u": "u", "x": "x", "e": "e"}


@dataclass(frozen=True)
class TrackingData:
    """One tracking condition: shared forcing and one or more runs of the operator's response.

    Attributes
    ----------
    source : str
        File the data came from (for error messages and reports).
    t : ndarray, shape (N,)
        Time [s], uniformly sampled with step ``dt``.
    f_t, f_d : ndarray, shape (N,)
        Target and disturbance forcing functions [rad]; ``f_d`` enters at the controlled
        element's input (``x = Hc (u + f_d)``).
    u, x : ndarray, shape (N, R)
        Control output and controlled-element output of R runs [rad].
    e : ndarray, shape (N, R) or None
        Displayed error ``f_t - x`` [rad] when recorded.
    """

    source: str
    t: np.ndarray
    f_t: np.ndarray
    f_d: np.ndarray
    u: np.ndarray
    x: np.ndarray
    e: np.ndarray | None = None

    @property
    def dt(self) -> float:
        """Sample time [s]."""
        return float(self.t[1] - self.t[0])

    @property
    def n_runs(self) -> int:
        """Number of repeated runs R."""
        return int(self.u.shape[1])

    def average(self) -> "TrackingData":
        """The ensemble average over the runs (one run); averaging removes part of the remnant."""
        mean = lambda a: None if a is None else a.mean(axis=1, keepdims=True)  # noqa: E731
        return replace(self, u=mean(self.u), x=mean(self.x), e=mean(self.e), source=f"{self.source} (mean of {self.n_runs} runs)")

    def run(self, i: int) -> "TrackingData":
        """Run ``i`` (0-based) alone."""
        if not 0 <= i < self.n_runs:
            raise DataError(f"{self.source}: run {i} requested, the file holds runs 0..{self.n_runs - 1}")
        pick = lambda a: None if a is None else a[:, i : i + 1]  # noqa: E731
        return replace(self, u=pick(self.u), x=pick(self.x), e=pick(self.e), source=f"{self.source} (run {i + 1})")

    def window(self, duration: float) -> "TrackingData":
        """The last ``duration`` seconds (e.g. the 81.92 s measurement window of a 90 s run)."""
        n = int(round(duration / self.dt))
        if n > self.t.size:
            raise DataError(f"{self.source}: variable 't' covers {self.t.size * self.dt:.3f} s, shorter than the {duration} s window")
        cut = lambda a: None if a is None else a[-n:]  # noqa: E731
        return replace(self, t=self.t[-n:], f_t=self.f_t[-n:], f_d=self.f_d[-n:], u=cut(self.u), x=cut(self.x), e=cut(self.e))


def _read_mat(path: Path) -> dict[str, np.ndarray]:
    import scipy.io

    try:
        raw = scipy.io.loadmat(path)
    except NotImplementedError:  # MATLAB v7.3 (HDF5) files are not read by scipy
        raise DataError(f"{path}: MATLAB v7.3 (HDF5) files are not supported; save with -v7") from None
    except Exception as err:  # scipy raises several types for corrupt files
        raise DataError(f"{path}: not a readable MATLAB file ({err})") from None
    return {k: np.asarray(v) for k, v in raw.items() if not k.startswith("__")}


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    try:
        with path.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as err:
        raise DataError(f"{path}: cannot read ({err.strerror})") from None
    if len(rows) < 2:
        raise DataError(f"{path}: expected a header row and data rows")
    header = [h.strip() for h in rows[0]]
    cols: dict[str, list[float]] = {h: [] for h in header}
    for lineno, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) != len(header):
            raise DataError(f"{path}: line {lineno} has {len(row)} fields, the header has {len(header)}")
        for h, v in zip(header, row):
            try:
                cols[h].append(float(v) if v.strip() else np.nan)
            except ValueError:
                raise DataError(f"{path}: line {lineno}, column '{h}': '{v}' is not a number") from None
    return {h: np.asarray(v) for h, v in cols.items()}


def _as_runs(path: Path, name: str, arrays: list[np.ndarray], n: int) -> np.ndarray:
    """Stack one or several variables into an (N, R) array, runs along axis 1."""
    out = []
    for a in arrays:
        a = np.atleast_2d(np.asarray(a, dtype=float).squeeze())
        if a.shape[0] == 1 or (a.shape[1] == n and a.shape[0] != n):
            a = a.T
        if a.shape[0] != n:
            raise DataError(f"{path}: variable '{name}' has {a.shape[0]} samples, 't' has {n}")
        out.append(a)
    return np.hstack(out)


def load_tracking(
    path: str | Path,
    mapping: Mapping[str, str | Sequence[str]] | None = None,
    *,
    units: str = "rad",
    dt: float | None = None,
    min_duration: float | None = None,
) -> TrackingData:
    """Load a tracking data file (``.mat`` or ``.csv``) and validate it.

    Parameters
    ----------
    path : str or Path
        The file; the format follows the suffix (``.mat``: MATLAB v4/v5/v7; else CSV with a header).
    mapping : mapping, optional
        Canonical name (``t``, ``f_t``, ``f_d``, ``u``, ``x``, optional ``e``) -> variable or
        column name in the file.  For ``u``, ``x``, ``e`` a list of names gives several runs; a
        2-D ``.mat`` variable holds runs as columns.  Default: the canonical names themselves.
    units : {"rad", "deg"}
        Unit of the angle signals in the file; degrees are converted to rad.
    dt : float, optional
        Expected sample time [s]; a file sampled otherwise is rejected.
    min_duration : float, optional
        Shortest acceptable record [s] (e.g. the 81.92 s measurement window).

    Raises
    ------
    DataError
        One line naming the file and the variable: missing variable, unequal lengths, NaN/inf,
        non-uniform or unexpected sample time, too short a record, unknown unit.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    if units not in ("rad", "deg"):
        raise DataError(f"{path}: units must be 'rad' or 'deg', got '{units}'")
    mapping = dict(mapping or {})
    unknown = set(mapping) - set(SIGNALS)
    if unknown:
        raise DataError(f"{path}: unknown mapping key(s) {sorted(unknown)}; expected {list(SIGNALS)}")
    raw = _read_mat(path) if path.suffix.lower() == ".mat" else _read_csv(path)

    def names_of(key: str) -> list[str]:
        v = mapping.get(key, key)
        return [v] if isinstance(v, str) else list(v)

    def fetch(key: str) -> list[np.ndarray] | None:
        got = []
        for name in names_of(key):
            if name not in raw:
                if SIGNALS[key] or key in mapping:
                    raise DataError(f"{path}: variable '{name}' (for '{key}') not found; the file has {sorted(raw)}")
                return None
            got.append(raw[name])
        return got

    t = np.asarray(fetch("t")[0], dtype=float).ravel()
    n = t.size
    if n < 3:
        raise DataError(f"{path}: variable '{names_of('t')[0]}' has {n} samples, expected a time series")
    signals: dict[str, np.ndarray | None] = {}
    for key in ("f_t", "f_d", "u", "x", "e"):
        arrays = fetch(key)
        if arrays is None:
            signals[key] = None
            continue
        a = _as_runs(path, names_of(key)[0], arrays, n)
        if key in ("f_t", "f_d"):
            if a.shape[1] != 1:
                raise DataError(f"{path}: variable '{names_of(key)[0]}' must be one signal (shared by the runs), has {a.shape[1]} columns")
            a = a[:, 0]
        signals[key] = a
    for key, a in [("t", t)] + list(signals.items()):
        if a is not None and not np.all(np.isfinite(a)):
            bad = int(np.flatnonzero((~np.isfinite(np.asarray(a).reshape(n, -1))).any(axis=1))[0])
            raise DataError(f"{path}: variable '{names_of(key)[0]}' has NaN/inf values (first at sample {bad})")
    runs = {signals[k].shape[1] for k in RUN_SIGNALS if signals[k] is not None}
    if len(runs) != 1:
        raise DataError(f"{path}: variables {[names_of(k)[0] for k in RUN_SIGNALS]} hold unequal numbers of runs {sorted(runs)}")
    step = np.diff(t)
    h = float(np.median(step))
    if h <= 0 or np.max(np.abs(step - h)) > 1e-6 * max(h, 1e-12) + 1e-9:
        raise DataError(f"{path}: variable '{names_of('t')[0]}' is not uniformly increasing (steps {step.min():.6g}..{step.max():.6g} s)")
    if dt is not None and abs(h - dt) > 1e-6 * dt:
        raise DataError(f"{path}: variable '{names_of('t')[0]}' has sample time {h:.6g} s, expected {dt:.6g} s")
    if min_duration is not None and n * h < min_duration - 1e-9:
        raise DataError(f"{path}: variable '{names_of('t')[0]}' covers {n * h:.3f} s, shorter than the {min_duration} s window")
    scale = np.pi / 180.0 if units == "deg" else 1.0
    sc = lambda a: None if a is None else a * scale  # noqa: E731
    return TrackingData(
        source=str(path), t=t, f_t=sc(signals["f_t"]), f_d=sc(signals["f_d"]),
        u=sc(signals["u"]), x=sc(signals["x"]), e=sc(signals["e"]),
    )


def load_ae2224i(path: str | Path) -> TrackingData:
    """Load one TU Delft AE2224-I file (``subjN_CM.mat``: degrees, 100 Hz, 8192 samples x 5 runs)."""
    return load_tracking(path, AE2224I_MAPPING, units="deg", dt=0.01, min_duration=81.92)
