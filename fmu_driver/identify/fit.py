"""Identification of the Nash & Cole LQG model's parameters (seed paper, Section 3.2).

Prediction
    The deterministic (noise-free) closed loop of the very driver that ``run`` steps
    (``fmu_driver.model.design`` + the closed loop of ``fmu_driver.model.closedloop``), driven by
    the measured forcing functions; the noise parameters act only through the Kalman gains.

Cost (output error, indirect identification, Ljung 1999)
    ``J = sum_trials SSE_i / sum u_i^2`` over the measurement window: the sum over trials of
    ``1 - VAF_i/100`` of Eq. (8) (normalised per trial so that a fixed-set fit weighs every trial
    alike; for one trial it is the paper's least-squares cost up to a constant factor).
    Two exact evaluations of the same steady-state quantity:

    * ``method="time"``: ``simulate_closed_loop`` from rest over the run (90 s for the pitch
      trials, compared over the last 81.92 s, as in the paper).  A record that *is* only the
      window (AE2224-I: 81.92 s) is preceded by one extra period of its periodic forcing, so the
      start-up transient has 81.92 s to decay before the compared window.
    * ``method="periodic"`` (default, ~2x faster): the forcing is periodic over the window, so
      the steady-state response at every excited bin k is ``H(e^{j w_k dt}) F(k)`` with ``H``
      the discrete closed loop's frequency response (``model.frequency_response``); by Parseval
      ``SSE = sum u^2 - (2/N) sum_k |U_m(k)|^2 + (2/N) sum_k |U_m(k) - U(k)|^2`` exactly (excited
      bins are interior rfft bins).  It differs from the time method only by the residual
      start-up transient after 8.08 s (checked in the tests).
    * ``method="weighted"`` (an option; issue 16's fit-criterion variant, ``variants.py``): the
      periodic residuals at the excited bins, each divided by the standard deviation of the
      remnant there (``FitCase.bin_weight``, estimated from the neighbouring non-excited bins;
      ``uncertainty.remnant_variance``; mean square weight 1): weighted least squares, the
      maximum-likelihood criterion for Gaussian remnant independent between bins (Pintelon &
      Schoukens 2012, *System Identification: A Frequency Domain Approach*).  Its cost is no
      longer ``1 - VAF/100``; the VAF is still reported in the time domain.

Search (as the paper: genetic algorithm with population 100, then ``fmincon``)
    ``scipy.optimize.differential_evolution`` (seeded, population ~100, ``polish=False``,
    optional ``workers``) in a transformed space (log10 of ``q_delta`` and the noise intensities,
    linear delays and neuromuscular parameters), then bounded least-squares (trust-region
    reflective, Gauss-Newton) polishes from the best
    ``n_polish`` distinct DE members (multi-start: the cost has local minima and weakly
    identifiable directions).  Parameters ending within 0.5 % of the search range of a bound are
    flagged: they are not identified by the data.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import OptimizeResult, differential_evolution, least_squares

from ..errors import DataError, ModelError
from ..model import DriverParams, design, simulate_closed_loop
from ..model.frf import TruthResponse, forcing_response
from .data import TrackingData
from .uncertainty import CHI2_95, Z95, ParamUncertainty, covariance, intervals, jacobian, naive_inverse, profile_end, remnant_variance
from .vaf import excited_bins, vaf, vaf_excited

#: search bounds in units normalised by the data: name -> (low, high, log-scaled?).  A parameter's
#: value is ``scale * normalised`` with the scale of :data:`UNITS` (``ParamSpace.for_cases``), so
#: the same data in other units (rad or deg, m or mm) gives the same fit, mapped by its units.
#: Noise intensities relative to the data's RMS (per sqrt(s)); delays >= 2 model steps;
#: omega_nm/zeta_nm around the relaxed/tensed ranges of Pick & Cole (2007).  The ranges contain the
#: earlier absolute bounds at the pitch and AE2224-I data's scales (output RMS 0.012-0.11 rad,
#: control RMS 0.007-0.06 rad).
BOUNDS: dict[str, tuple[float, float, bool]] = {
    "q_delta": (1e-7, 1e3, True),
    "V_e": (1e-5, 1e1, True),
    "V_omega": (1e-5, 1e2, True),
    "V_a": (1e-5, 1e2, True),
    "W": (1e-5, 3e1, True),
    "V_x": (1e-5, 1e1, True),
    "V_r": (1e-5, 1e2, True),
    "tau_vi": (0.02, 0.5, False),
    "tau_ve": (0.02, 0.5, False),
    "omega_nm": (3.0, 40.0, False),
    "zeta_nm": (0.05, 2.0, False),
}
#: how a parameter scales with the data: powers ``(a, b)`` of the output scale ``s_x`` and the
#: control scale ``s_u`` (``scale = s_x^a s_u^b``).  From the units: Eq. (1) weighs
#: ``q_delta u^2`` against ``(x - f_t)^2``, so ``q_delta`` is [x^2/u^2]; the visual and canal
#: noises are in units of the output (and its rate), the motor noise ``W`` in units of the control.
#: Delays and the neuromuscular parameters do not scale (absent here).
UNITS: dict[str, tuple[int, int]] = {"q_delta": (2, -2), "V_e": (1, 0), "V_omega": (1, 0), "V_a": (1, 0), "W": (0, 1), "V_x": (1, 0), "V_r": (1, 0)}
PILOT_MOTION = ("q_delta", "V_e", "V_omega", "W", "tau_vi", "tau_ve", "omega_nm", "zeta_nm")
PILOT_VISUAL = ("q_delta", "V_e", "W", "tau_vi", "omega_nm", "zeta_nm")
#: the pursuit display (``PilotTask(display="pursuit")``): the output's own visual noise ``V_x`` besides
PURSUIT_MOTION = ("q_delta", "V_e", "V_x", "V_omega", "W", "tau_vi", "tau_ve", "omega_nm", "zeta_nm")
PURSUIT_VISUAL = ("q_delta", "V_e", "V_x", "W", "tau_vi", "omega_nm", "zeta_nm")


def free_parameters(motion: bool, display: str = "compensatory") -> tuple[str, ...]:
    """The free LQG parameters of a pilot task with or without motion, for a display.

    Parameters
    ----------
    motion : bool
    display : str
        ``"compensatory"`` or ``"pursuit"``.

    Returns
    -------
    tuple of str
    """
    if display == "pursuit":
        return PURSUIT_MOTION if motion else PURSUIT_VISUAL
    return PILOT_MOTION if motion else PILOT_VISUAL
BAD_COST = 1e3  # cost of a parameter set the model rejects (ModelError) or that goes unstable
#: criteria evaluated at the excited bins only (the module docstring)
PERIODIC = ("periodic", "weighted")


@dataclass(frozen=True)
class ParamSpace:
    """Free parameters (with normalised bounds) and fixed values; maps vectors <-> ``DriverParams``.

    A search vector holds ``log10(value / scale)`` (log-scaled parameters) or ``value / scale``;
    ``scales`` maps a parameter to its data scale (:data:`UNITS`; ``None``: every scale 1, i.e.
    the bounds are absolute).  :meth:`for_cases` sets the scales from the data, as :func:`fit`
    does for a space without them.  Fixed values are in the data's own units.

    Raises
    ------
    ModelError
        For a free parameter without bounds, or a scale that is not a positive number.
    """

    free: tuple[str, ...]
    fixed: dict = field(default_factory=dict)
    bounds: dict = field(default_factory=lambda: dict(BOUNDS))
    scales: dict | None = None

    def __post_init__(self):
        unknown = [n for n in self.free if n not in self.bounds]
        if unknown:
            raise ModelError(f"no search bounds for parameter(s) {unknown}; known {sorted(self.bounds)}")
        bad = {k: v for k, v in (self.scales or {}).items() if not (np.isfinite(v) and v > 0)}
        if bad:
            raise ModelError(f"parameter scales must be finite and > 0, got {bad}")

    def scale(self, name: str) -> float:
        """The data scale of ``name`` (1 without scales)."""
        return float((self.scales or {}).get(name, 1.0))

    def for_cases(self, cases: Sequence["FitCase"]) -> "ParamSpace":
        """This space with the scales of ``cases`` (:func:`data_scales`, :data:`UNITS`).

        Parameters
        ----------
        cases : sequence of FitCase

        Returns
        -------
        ParamSpace
        """
        s_x, s_u = data_scales(cases)
        scales = {n: s_x ** a * s_u ** b for n, (a, b) in UNITS.items()}
        return ParamSpace(self.free, dict(self.fixed), dict(self.bounds), scales)

    def box(self) -> list[tuple[float, float]]:
        """Bounds in the search space."""
        return [(math.log10(lo), math.log10(hi)) if lg else (lo, hi) for lo, hi, lg in (self.bounds[n] for n in self.free)]

    def limits(self, name: str) -> tuple[float, float]:
        """Bounds of ``name`` in the data's units (normalised bounds times the scale)."""
        lo, hi, _ = self.bounds[name]
        return lo * self.scale(name), hi * self.scale(name)

    def to_params(self, v: Sequence[float]) -> DriverParams:
        vals = dict(self.fixed)
        for n, x in zip(self.free, v):
            vals[n] = self.scale(n) * (10.0 ** x if self.bounds[n][2] else float(x))
        return DriverParams(**vals)

    def to_vector(self, p: DriverParams) -> np.ndarray:
        return np.array([math.log10(getattr(p, n) / self.scale(n)) if self.bounds[n][2] else getattr(p, n) / self.scale(n)
                         for n in self.free])

    def on_bound(self, v: Sequence[float], rel: float = 5e-3) -> list[str]:
        return [n for n, x, (lo, hi) in zip(self.free, v, self.box()) if min(x - lo, hi - x) <= rel * (hi - lo)]


def data_scales(cases: Sequence["FitCase"]) -> tuple[float, float]:
    """Output and control scales ``(s_x, s_u)`` of the data: RMS of the measured ``x`` and ``u`` over
    the compared windows, pooled over the cases.

    Parameters
    ----------
    cases : sequence of FitCase

    Returns
    -------
    tuple of float

    Raises
    ------
    DataError
        If the measured output or control is zero over every window.
    """
    s_x = math.sqrt(float(np.mean([np.mean(c.x_win ** 2) for c in cases])))
    s_u = math.sqrt(float(np.mean([c.sumsq / c.n_win for c in cases])))
    if not (s_x > 0 and s_u > 0):
        names = ", ".join(c.data.source for c in cases)
        raise DataError(f"{names}: the measured output x and control u must not be zero over the window")
    return s_x, s_u


@dataclass
class FitCase:
    """One trial to fit: the task, the measured data (one run) and the compared window.

    ``data`` is either a full run (e.g. 90 s) whose last ``window`` seconds are compared, or just
    the window (then ``lead_in`` periods of the periodic forcing are simulated first).
    """

    task: object
    data: TrackingData
    window: float = 81.92
    name: str = ""

    def __post_init__(self):
        if self.data.n_runs != 1:
            raise DataError(f"{self.data.source}: fit one run or the run average, got {self.data.n_runs} runs")
        n = int(round(self.window / self.data.dt))
        if n > self.data.t.size:
            raise DataError(f"{self.data.source}: variable 't' covers {self.data.t.size * self.data.dt:.3f} s, shorter than the {self.window} s window")
        self.n_win = n
        w = self.data.window(self.window)
        self.u_win = w.u[:, 0]
        self.x_win = w.x[:, 0]
        self.bins = excited_bins(w.f_t, w.f_d)
        self.omega = 2 * np.pi * self.bins / (n * self.data.dt)
        self.Ft = np.fft.rfft(w.f_t)[self.bins]
        self.Fd = np.fft.rfft(w.f_d)[self.bins]
        self.Um = np.fft.rfft(self.u_win)[self.bins]
        self.sumsq = float(np.sum(self.u_win**2))
        self.off_bins = self.sumsq - 2.0 / n * float(np.sum(np.abs(self.Um) ** 2))  # remnant power
        # variance of each periodic residual's remnant (real parts, then imaginary parts; uncertainty.py)
        rem = remnant_variance(np.fft.rfft(self.u_win), self.bins) / (n * self.sumsq)
        self.residual_noise = np.r_[rem, rem]
        # weights of method="weighted": 1 / remnant std, scaled to a mean square weight of 1 (all 1
        # for a record without remnant; a bin with none is floored at 1e-3 of the mean variance)
        mean = float(np.mean(rem)) if rem.size else 0.0
        inv = 1.0 / np.maximum(rem, 1e-3 * mean) if mean > 0 else np.ones(rem.size)
        w = np.sqrt(inv / np.mean(inv))
        self.bin_weight = np.r_[w, w]
        self._truth: dict = {}
        self._designs: dict = {}

    def __getstate__(self):
        # the remembered designs are only a cache (design(reuse=)): not sent to worker processes
        state = dict(self.__dict__)
        state["_designs"] = {}
        return state

    def design(self, p: DriverParams, dt: float):
        """``design(self.task, p, dt)``, reusing the Riccati solutions of the last few designs of this
        case where their problems are equal (``lqg.design(reuse=)``: number for number the same
        design; a finite-difference step of a noise or a delay leaves the LQR's, one of ``q_delta``
        the Kalman filter's unchanged).  The designs a new one reused stay remembered first."""
        recent = self._designs.setdefault(dt, [])
        ds = design(self.task, p, dt, reuse=[o for o in recent if o.task is self.task])
        used = [o for o in recent if o.K is ds.K or o.P is ds.P]
        recent[:] = (used + [ds] + [o for o in recent if not any(o is u for u in used)])[:DESIGN_MEMORY]
        return ds

    def truth_response(self, dt: float) -> TruthResponse:
        """The parameter-independent part of the periodic prediction at the excited bins
        (:class:`fmu_driver.model.frf.TruthResponse`), computed once per model step (and again
        if ``task`` was replaced)."""
        t = self._truth.get(dt)
        if t is None or t.task is not self.task or t.omega.shape != self.omega.shape or np.any(t.omega != self.omega):
            t = self._truth[dt] = TruthResponse(self.task, dt, self.omega)
        return t


#: designs a FitCase remembers for reuse (the base point of a Jacobian and its latest neighbours)
DESIGN_MEMORY = 3


def predict(case: FitCase, p: DriverParams, dt: float, method: str = "periodic") -> np.ndarray:
    """Modelled control over the compared window (length ``case.n_win``)."""
    ds = case.design(p, dt)
    if method in PERIODIC:
        H = forcing_response(ds, case.omega, outputs=("u",), truth=case.truth_response(dt))
        U = np.zeros(case.n_win // 2 + 1, complex)
        U[case.bins] = H[0, 0] * case.Ft + H[0, 1] * case.Fd
        return np.fft.irfft(U, n=case.n_win)
    if method != "time":
        raise ModelError(f"method must be one of {[*PERIODIC, 'time']}, got {method!r}")
    d = case.data
    f_t, f_d = d.f_t, d.f_d
    if d.t.size == case.n_win:  # window only: one lead-in period of the periodic forcing
        f_t, f_d = np.tile(f_t, 2), np.tile(f_d, 2)
    return simulate_closed_loop(ds, f_t, f_d)["u"][-case.n_win:]


def case_residuals(case: FitCase, p: DriverParams, dt: float, method: str = "periodic") -> np.ndarray:
    """Real residual vector ``r`` with ``|r|^2 + c = SSE / sum u^2`` (``c``: the constant remnant term).

    ``method="periodic"``: ``sqrt(2/N) (U_m(k) - U(k)) / sqrt(sum u^2)`` at the excited bins
    (real and imaginary parts; Parseval, module docstring), ``c`` = remnant power off the bins;
    ``method="weighted"``: the periodic residuals times ``case.bin_weight``, ``c = 0``;
    ``method="time"``: ``(u_m - u) / sqrt(sum u^2)`` over the window, ``c = 0``.
    """
    if method in PERIODIC:
        ds = case.design(p, dt)
        H = forcing_response(ds, case.omega, outputs=("u",), truth=case.truth_response(dt))
        e = (case.Um - H[0, 0] * case.Ft - H[0, 1] * case.Fd) * math.sqrt(2.0 / case.n_win / case.sumsq)
        r = np.r_[e.real, e.imag]
        return r * case.bin_weight if method == "weighted" else r
    return (case.u_win - predict(case, p, dt, method)) / math.sqrt(case.sumsq)


def case_cost(case: FitCase, p: DriverParams, dt: float, method: str = "periodic") -> float:
    """``SSE / sum u^2`` over the window (``1 - VAF/100``; ``method="weighted"``: the weighted SSE)."""
    r = case_residuals(case, p, dt, method)
    const = case.off_bins / case.sumsq if method == "periodic" else 0.0
    return const + float(r @ r)


class Objective:
    """Picklable cost ``J(v)`` over several cases (for DE ``workers``) and its residual vector."""

    def __init__(self, cases: Sequence[FitCase], space: ParamSpace, dt: float, method: str):
        self.cases, self.space, self.dt, self.method = list(cases), space, dt, method

    def __call__(self, v) -> float:
        try:
            p = self.space.to_params(v)
            with np.errstate(all="ignore"):
                J = sum(case_cost(c, p, self.dt, self.method) for c in self.cases)
        except (ModelError, np.linalg.LinAlgError, ValueError):
            return BAD_COST
        return J if np.isfinite(J) and J < BAD_COST else BAD_COST

    def residuals(self, v) -> np.ndarray:
        """Stacked residuals of all cases (``J = |r|^2 + const``); a rejected set gives a large vector."""
        n = sum(2 * c.bins.size if self.method in PERIODIC else c.n_win for c in self.cases)
        try:
            p = self.space.to_params(v)
            with np.errstate(all="ignore"):
                r = np.concatenate([case_residuals(c, p, self.dt, self.method) for c in self.cases])
        except (ModelError, np.linalg.LinAlgError, ValueError):
            return np.full(n, math.sqrt(BAD_COST / n))
        return r if np.all(np.isfinite(r)) else np.full(n, math.sqrt(BAD_COST / n))


@dataclass
class FitResult:
    """Outcome of :func:`fit`: parameters in the data's units, fit quality, uncertainty, search record.

    ``uncertainty`` maps each free parameter to its standard error and 95 % interval
    (:mod:`.uncertainty`); ``not_identified`` lists those whose interval reaches a bound (or that
    the data do not determine); ``scales`` the data scales the search was normalised by.
    """

    params: DriverParams
    cost: float
    vaf: list[float]
    vaf_excited: list[float]
    on_bound: list[str]
    nfev: int
    seconds: float
    converged: bool
    message: str
    history: list[tuple[int, float]] = field(default_factory=list)  # (generation, best mean VAF)
    uncertainty: dict[str, ParamUncertainty] = field(default_factory=dict)
    scales: dict[str, float] = field(default_factory=dict)

    @property
    def not_identified(self) -> list[str]:
        """Free parameters whose 95 % interval reaches a search bound (or is unbounded)."""
        return [n for n, u in self.uncertainty.items() if not u.identified]

    def to_dict(self) -> dict:
        return {"params": self.params.as_dict(), "cost": self.cost, "vaf": self.vaf, "vaf_excited": self.vaf_excited,
                "on_bound": self.on_bound, "nfev": self.nfev, "seconds": self.seconds, "converged": self.converged, "message": self.message,
                "uncertainty": {n: u.to_dict() for n, u in self.uncertainty.items()}, "not_identified": self.not_identified,
                "scales": self.scales}


#: how :func:`fit` computes the 95 % intervals (:mod:`.uncertainty`)
INTERVALS = ("profile", "linear")


def parameter_uncertainty(cases: Sequence[FitCase], space: ParamSpace, x: np.ndarray, dt: float,
                          method: str = "periodic", interval: str = "profile", workers: int = 1) -> dict[str, ParamUncertainty]:
    """Standard errors and 95 % intervals of the estimate ``x`` (search space) of ``space.free``.

    The Jacobian of the stacked residuals at ``x`` and, for the periodic cost, each case's
    remnant at the excited bins (``FitCase.residual_noise``), in :func:`.uncertainty.covariance`
    (the standard errors); the intervals are profile-likelihood intervals of the fit's own cost
    (:func:`.uncertainty.profile_end`, calibrated by ``c_i = V_ii / [(J'J)^-1]_ii``), or with
    ``interval="linear"`` the linearised ``x +- 1.96 se`` (also when ``x`` is not a minimum, e.g.
    after a polish stopped early: a profile is measured from the minimum).

    Parameters
    ----------
    cases : sequence of FitCase
    space : ParamSpace
        With its data scales (:meth:`ParamSpace.for_cases`).
    x : numpy.ndarray
        The estimate in the search space (a minimum of the cost: the profile is measured from it).
    dt : float
        Model step [s].
    method : str
        ``"periodic"``, ``"weighted"`` or ``"time"`` (the time cost uses the residual variance only).
    interval : str
        ``"profile"`` (default) or ``"linear"``.
    workers : int
        Processes over which the profile ends (two per parameter, independent of each other) are
        searched (forked, as the polish: :func:`_map_forked`; ``-1``: one per end).  Every end is
        the same computation in any process, so the intervals do not depend on ``workers``.

    Returns
    -------
    dict of str to ParamUncertainty

    Raises
    ------
    ModelError
        For an unknown ``interval``.
    """
    if interval not in INTERVALS:
        raise ModelError(f"interval must be one of {list(INTERVALS)}, got {interval!r}")
    obj = Objective(cases, space, dt, method)
    box = space.box()
    x = np.asarray(x, float)
    J = jacobian(obj.residuals, x, box)
    r = obj.residuals(x)
    noise = (np.concatenate([c.residual_noise * (c.bin_weight ** 2 if method == "weighted" else 1.0) for c in cases])
             if method in PERIODIC else None)
    cov = covariance(J, r, noise)
    log = [space.bounds[n][2] for n in space.free]
    ends = None
    H = naive_inverse(J) if interval == "profile" else None
    if H is not None and _at_minimum(J, r, cov, box, x, H):
        jobs, which = [], []
        for i in range(x.size):
            v, h = cov[i, i], H[i, i]
            if np.isfinite(v) and v > 0 and h > 0:  # else an undetermined direction: the bounds (intervals())
                for side in (-1, 1):
                    jobs.append((obj, x, box, i, side, v / h * CHI2_95, H[:, i] / h, Z95 * math.sqrt(v)))
                    which.append(i)
        found = _map_forked(_profile_job, jobs, workers)
        ends = [tuple(e for e, j in zip(found, which) if j == i) or None for i in range(x.size)]

    def to_value(name, xi):
        return space.scale(name) * (10.0 ** xi if space.bounds[name][2] else float(xi))
    return intervals(space.free, x, cov, box, to_value, log, ends)


def _profile_job(job):
    """One end of one profile-likelihood interval (:func:`.uncertainty.profile_end`); top level so a
    pool can run it."""
    obj, x, box, i, side, threshold, direction, first_step = job
    return profile_end(obj.residuals, x, box, i, side, threshold, direction, first_step)


def _at_minimum(J: np.ndarray, r: np.ndarray, cov: np.ndarray, box: Sequence[tuple[float, float]], x: np.ndarray,
                H: np.ndarray | None = None) -> bool:
    """Whether ``x`` is a (bound-constrained) minimum, as the profile needs: the Gauss-Newton step
    in the coordinates off their bounds would lower ``|r|^2`` by less than a tenth of the smallest
    standard error's worth (``0.1 min_i V_ii / [(J'J)^-1]_ii``).  A fit stopped early (a short
    polish) is not one; its intervals are then the linearised ones."""
    lo, hi = np.array(box, float).T
    off = np.minimum(x - lo, hi - x) > 1e-6 * (hi - lo)
    if not np.any(off):
        return True
    step = np.linalg.lstsq(J[:, off], -r, rcond=None)[0]
    gain = float(np.sum((J[:, off] @ step) ** 2))
    H = np.diag(naive_inverse(J) if H is None else H)  # (J'J)^-1, when the caller has it
    scale = np.where((H > 0) & np.isfinite(np.diag(cov)), np.diag(cov) / np.where(H > 0, H, 1.0), np.inf)
    return gain <= 0.1 * float(np.min(scale))


def evaluate(cases: Sequence[FitCase], p: DriverParams, dt: float, method: str = "periodic") -> tuple[list[float], list[float], list[np.ndarray]]:
    """Per case: time-domain VAF (Eq. 8), VAF at the excited bins, and the modelled window."""
    v, ve, us = [], [], []
    for c in cases:
        u = predict(c, p, dt, method)
        v.append(vaf(c.u_win, u))
        ve.append(vaf_excited(c.u_win, u, c.bins))
        us.append(u)
    return v, ve, us


def _polish(job):
    """One bounded gradient polish (the paper's ``fmincon``); top level so a pool can run it.

    Trust-region-reflective least squares on the residual vector (Gauss-Newton with bounds,
    ``scipy.optimize.least_squares``; the Gauss-Newton step of Zaal et al.'s genetic maximum
    likelihood).  It follows the cost's long flat valleys (weakly identifiable directions) far
    better than L-BFGS-B on the scalar cost, whose default gradient tolerance stops there early.
    ``maxiter`` is ``max_nfev`` (about the iterations; each also costs n finite-difference evaluations).
    """
    obj, start, box, maxiter = job
    lo, hi = np.array(box).T
    x0 = np.clip(start, lo, hi)
    r = least_squares(obj.residuals, x0, bounds=(lo, hi), x_scale="jac", diff_step=1e-6,
                      xtol=1e-10, ftol=1e-12, gtol=1e-12, max_nfev=maxiter)
    fun = obj(r.x)
    return OptimizeResult(x=r.x, fun=fun, nfev=int(r.nfev) + int(r.njev or 0) * len(x0), success=bool(r.success), message=str(r.message))


def fit(
    cases: Sequence[FitCase],
    space: ParamSpace,
    dt: float = 0.01,
    *,
    method: str = "periodic",
    seed: int = 0,
    popsize: int | None = None,
    maxiter: int = 30,
    tol: float = 1e-3,
    workers: int = 1,
    n_polish: int = 3,
    polish_maxiter: int = 60,
    x0: DriverParams | Sequence[DriverParams] | None = None,
    progress: Callable[[str], None] | None = print,
    interval: str = "profile",
) -> FitResult:
    """Identify ``space.free`` on ``cases`` (one case: per-trial fit; several: a fixed set).

    Parameters
    ----------
    popsize : DE population multiplier; default so that the population is ~100 (the paper's GA).
    maxiter : DE generations at most; ``tol`` DE's relative convergence tolerance.
    workers : DE parallel workers (``-1``: all cores); evaluation is picklable.  scipy starts
        them in a ``forkserver`` pool, which re-imports ``__main__``: a script calling ``fit``
        with ``workers != 1`` must guard its entry point (``if __name__ == "__main__":``).
    n_polish : number of best distinct DE members polished by bounded least squares (in parallel
        over ``workers`` forked processes, as are the ends of the profile intervals).
    x0 : optional known-good start(s), put into the initial population (e.g. the per-trial
        optima as starts of a fixed-set fit).
    progress : called with one line per generation (generation, best mean VAF); None: silent.
    interval : ``"profile"`` (profile-likelihood 95 % intervals, the default) or ``"linear"``
        (linearised, cheaper); :func:`parameter_uncertainty`.

    A fit that cannot converge is reported (``converged=False`` and the message), not raised.
    """
    t0 = time.perf_counter()
    if interval not in INTERVALS:
        raise ModelError(f"interval must be one of {list(INTERVALS)}, got {interval!r}")
    if space.scales is None:
        space = space.for_cases(cases)
    obj = Objective(cases, space, dt, method)
    box = space.box()
    nfree = len(box)
    popsize = popsize or max(2, int(math.ceil(100 / nfree)))
    history: list[tuple[int, float]] = []
    ncase = len(cases)

    def cb(intermediate_result):
        gen = int(getattr(intermediate_result, "nit", len(history) + 1))
        if history and history[-1][0] == gen:  # scipy may report a generation twice
            return
        best_vaf = 100.0 * (1.0 - intermediate_result.fun / ncase)
        history.append((gen, best_vaf))
        if progress:
            progress(f"generation {gen}: best mean VAF {best_vaf:.2f} %")

    init = "latinhypercube"
    if x0 is not None:
        starts0 = [x0] if isinstance(x0, DriverParams) else list(x0)
        rng = np.random.default_rng(seed)
        lo, hi = np.array(box).T
        pop = lo + rng.uniform(size=(popsize * nfree, nfree)) * (hi - lo)
        for i, p0 in enumerate(starts0[: pop.shape[0]]):
            pop[i] = np.clip(space.to_vector(p0), lo, hi)
        init = pop
    de = differential_evolution(
        obj, box, seed=seed, popsize=popsize, maxiter=maxiter, tol=tol, polish=False, init=init,
        workers=workers, updating="deferred" if workers != 1 else "immediate", callback=cb,
    )
    nfev = int(de.nfev)
    # multi-start polish from the best distinct members
    order = np.argsort(de.population_energies)
    starts: list[np.ndarray] = []
    span = np.array([hi - lo for lo, hi in box])
    for i in order:
        cand = de.population[i]
        if all(np.max(np.abs(cand - s) / span) > 0.02 for s in starts):
            starts.append(cand)
        if len(starts) >= n_polish:
            break
    best_x, best_f, msg, ok = de.x, float(de.fun), str(de.message), bool(de.success)
    polished = _polish_all([(obj, s, box, polish_maxiter) for s in starts], workers)
    for res in polished:
        nfev += int(res.nfev)
        if res.fun < best_f:
            best_x, best_f, msg, ok = res.x, float(res.fun), f"polish: {res.message}", bool(res.success) or ok
    if progress:
        progress(f"polished: best mean VAF {100 * (1 - best_f / ncase):.2f} % ({nfev} evaluations, {time.perf_counter() - t0:.1f} s)")
    if best_f >= BAD_COST:
        p = space.to_params(best_x)
        return FitResult(p, best_f, [float("nan")] * ncase, [float("nan")] * ncase, [], nfev, time.perf_counter() - t0, False,
                         "no stable parameter set found in the bounds")
    p = space.to_params(best_x)
    v, ve, _ = evaluate(cases, p, dt, method)
    unc = parameter_uncertainty(cases, space, best_x, dt, method, interval, workers)
    return FitResult(p, best_f, v, ve, space.on_bound(best_x), nfev, time.perf_counter() - t0, ok, msg, history,
                     unc, dict(space.scales or {}))


def _polish_all(jobs: list, workers: int) -> list:
    """:func:`_polish` over ``jobs``, in ``workers`` forked processes (``-1``: one per job)."""
    return _map_forked(_polish, jobs, workers)


def _map_forked(func: Callable, jobs: list, workers: int) -> list:
    """``[func(j) for j in jobs]``, in ``workers`` forked processes (``-1``: one per job), in order.

    Jobs are handed out one at a time (``chunksize=1``: their run times differ by several times),
    so a process that finishes early takes the next one."""
    if workers == 1 or len(jobs) < 2:
        return [func(j) for j in jobs]
    import multiprocessing

    n = len(jobs) if workers < 0 else min(workers, len(jobs))
    with multiprocessing.get_context("fork").Pool(n) as pool:
        return pool.map(func, jobs, chunksize=1)


def repolish(jobs: Sequence[tuple[Sequence[FitCase], ParamSpace, DriverParams]], dt: float = 0.01, *, method: str = "periodic",
             polish_maxiter: int = 60, workers: int = 1) -> list[tuple[DriverParams, float]]:
    """Bounded least-squares polishes (:func:`_polish`) from given starts (restarts), in parallel over ``workers``.

    ``jobs``: ``(cases, space, start)`` triples; returns ``(params, cost)`` per job.  Used after a
    fixed-set fit to restart each per-trial fit from the fixed set and from its neighbours' optima
    (a per-trial fit can stop in a local minimum worse than the fixed set on that trial).
    """
    jobs = [(c, sp if sp.scales is not None else sp.for_cases(c), x) for c, sp, x in jobs]
    work = [(Objective(c, sp, dt, method), sp.to_vector(x), sp.box(), polish_maxiter) for c, sp, x in jobs]
    res = _polish_all(work, workers)
    return [(sp.to_params(r.x), float(r.fun)) for (_, sp, _), r in zip(jobs, res)]


def pilot_task_for(data: TrackingData, hc_num, hc_den, motion: bool, display: str = "compensatory"):
    """A ``PilotTask`` for measured data with the Delft forcing design (``PilotTask.delft``).

    ``Hf^2`` for the target, ``Hf^2/Hc`` for the disturbance (so its effect on x has the target's
    spectrum), ``Hf = (1 + 0.1 s)/(1 + 0.8 s)`` (zaal2009a.json; the AE2224-I data use the same
    multisine design); ``W_t``, ``W_d`` make the shaped noise's RMS that of the measured ``f_t`` and
    of ``Hc f_d`` (Sec. 3.1, the disturbance matched in the output domain). ASSUMPTION for other
    data sets: the same shaping.
    """
    import control

    from ..model import PilotTask

    Hc = control.tf(list(hc_num), list(hc_den))
    return PilotTask.delft(Hc, _rms_through(data.f_t, data.dt), _rms_through(data.f_d, data.dt, Hc),
                           motion=motion, display=display)


def _rms_through(signal: np.ndarray, dt: float, tf=None) -> float:
    """RMS of a periodic record (after ``tf``, by Parseval over its DFT bins; the mean bin is dropped)."""
    x = np.asarray(signal, float)
    n = x.size
    X = np.fft.rfft(x)[1:]
    if tf is not None:
        w = 2 * np.pi * np.arange(1, X.size + 1) / (n * dt)
        num, den = tf.num[0][0], tf.den[0][0]
        X = X * np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    weight = np.full(X.size, 2.0)
    if n % 2 == 0:
        weight[-1] = 1.0                      # the Nyquist bin appears once
    return float(np.sqrt(np.sum(weight * np.abs(X) ** 2)) / n)
