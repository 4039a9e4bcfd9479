"""Standard errors and 95 % intervals of identified parameters (linearised and profile likelihood).

Standard errors.  For an estimate ``x_hat = argmin |r(x)|^2`` with residuals ``r = y - g(x)`` whose
noise has covariance ``Sigma``, the estimate's covariance is, to first order (Ljung 1999, Sec. 9.3;
the "sandwich" of an unweighted least-squares fit, Pintelon & Schoukens 2012, Sec. 10.3),

    V = Cov(x_hat) = (J'J)^-1 J' Sigma J (J'J)^-1,      J = dr/dx at x_hat (central differences).

``Sigma`` of the periodic (frequency-domain) cost is diagonal: the remnant at each excited bin,
estimated from the non-excited bins around it (a nonparametric noise estimate for periodic
excitation, Pintelon & Schoukens 2012, Sec. 2.5), real and imaginary part half each.  Where the
fit's residual exceeds that remnant (a lack of fit the noise does not explain), ``Sigma`` is
inflated by the ratio ``|r|^2 / E|r|^2``; without any remnant (noise-free data) ``Sigma`` is the
residual variance ``|r|^2 / (m - p)``, the classical estimate (Ljung 1999, Eq. 9.33).  The
standard error reported is the delta method's ``sqrt(V_ii)`` mapped to the parameter's units.

Intervals (profile likelihood).  The linearised ("Wald") interval ``x_hat +- 1.96 sqrt(V_ii)`` is
only as good as the linearisation: along a sloppy direction of the LQG (``q_delta`` with the
observation noises and ``omega_nm``) the Jacobian changes over one standard error, and with all
eight parameters free such intervals held the true value in only 16 of 20 simulated data sets
(docs/identification.md, "Uncertainty").  The interval is therefore the profile-likelihood
interval (Venzon & Moolgavkar 1988; Raue et al. 2009; Bates & Watts 1988, Sec. 6.1), which does
not depend on the parametrisation: the values ``theta`` of ``x_i`` whose profile

    P_i(theta) = min over the other parameters of |r|^2 (x_i = theta)  -  |r(x_hat)|^2

stays below ``c_i chi2_1(0.95)``.  ``c_i = V_ii / [(J'J)^-1]_ii`` calibrates the unweighted
least-squares cost under the remnant ``Sigma``: to first order ``P_i(theta) = (theta -
x_hat_i)^2 / [(J'J)^-1]_ii`` and ``x_hat_i ~ N(theta_true, V_ii)``, so ``P_i(theta_true) / c_i`` is
chi-square with one degree of freedom (the likelihood ratio under a misspecified noise model,
Kent 1982); for a linear model the interval is exactly the Wald one.  Each end is found by
regula falsi on the signed root ``sqrt(P_i)`` (nearly linear in ``theta``), every profile point a
bounded least-squares fit of the other parameters from a warm start (the secant form of Venzon &
Moolgavkar's search).  Intervals are in the search space (log10 for the log-scaled parameters,
so their intervals are multiplicative), mapped back to the parameter's units.

Not identified.  A parameter is *not identified* by the data when its profile stays below the
threshold up to a search bound (the interval reaches the bound: practical non-identifiability,
Raue et al. 2009), when its Jacobian column is (numerically) dependent on the others (the
structural case: infinite standard error, the interval is the bounds), or when the search for an
end of its interval did not converge or found a lower cost than the estimate's (the estimate was
no minimum): then that end is the bound, reported honestly as unknown.

References: Venzon, D. J., Moolgavkar, S. H. (1988), A method for computing profile-likelihood-
based confidence intervals, Applied Statistics 37(1), 87-94.  Raue, A. et al. (2009), Structural
and practical identifiability analysis of partially observed dynamical models by exploiting the
profile likelihood, Bioinformatics 25(15), 1923-1929.  Bates, D. M., Watts, D. G. (1988),
Nonlinear Regression Analysis and Its Applications, Wiley.  Kent, J. T. (1982), Robust properties
of likelihood ratio tests, Biometrika 69(1), 19-27.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import least_squares

Z95 = 1.959963984540054  # two-sided 95 % quantile of the standard normal distribution
CHI2_95 = Z95 ** 2       # 0.95 quantile of chi-square with one degree of freedom


@dataclass(frozen=True)
class ParamUncertainty:
    """One parameter's standard error (delta method, the parameter's units) and 95 % interval."""

    se: float
    ci95: tuple[float, float]
    identified: bool

    def to_dict(self) -> dict:
        return {"se": self.se, "ci95": list(self.ci95), "identified": self.identified}


def jacobian(resid: Callable[[np.ndarray], np.ndarray], x: np.ndarray, box: Sequence[tuple[float, float]],
             rel_step: float = 1e-5) -> np.ndarray:
    """Central-difference Jacobian ``dr/dx`` at ``x``, one-sided where a bound is within the step.

    Parameters
    ----------
    resid : callable
        ``x -> r`` (real vector).
    x : numpy.ndarray
        The point.
    box : sequence of (low, high)
        Search bounds; the step is ``rel_step`` times each range.
    rel_step : float
        Step relative to the search range.

    Returns
    -------
    numpy.ndarray
        ``(len(r), len(x))``.
    """
    x = np.asarray(x, float)
    r0 = resid(x)
    J = np.empty((r0.size, x.size))
    for i, (lo, hi) in enumerate(box):
        h = rel_step * (hi - lo)
        up, dn = x.copy(), x.copy()
        up[i] = min(x[i] + h, hi)
        dn[i] = max(x[i] - h, lo)
        J[:, i] = (resid(up) - resid(dn)) / (up[i] - dn[i])
    return J


def remnant_variance(U: np.ndarray, bins: np.ndarray, neighbours: int = 4) -> np.ndarray:
    """Remnant variance ``E|N(k)|^2`` at each excited bin, from the non-excited bins around it.

    Parameters
    ----------
    U : numpy.ndarray
        Full ``rfft`` of the measured control over the window.
    bins : numpy.ndarray
        The excited bins.
    neighbours : int
        Non-excited bins taken on each side (fewer at the ends of the spectrum).

    Returns
    -------
    numpy.ndarray
        One variance per excited bin (0 where the record has no remnant).
    """
    excited = np.zeros(U.size, bool)
    excited[bins] = True
    excited[0] = True                      # the mean is not remnant
    free = np.flatnonzero(~excited)
    out = np.zeros(bins.size)
    for i, k in enumerate(bins):
        pos = np.searchsorted(free, k)
        near = free[max(0, pos - neighbours):pos + neighbours]
        out[i] = float(np.mean(np.abs(U[near]) ** 2)) if near.size else 0.0
    return out


def covariance(J: np.ndarray, r: np.ndarray, noise_var: np.ndarray | None = None) -> np.ndarray:
    """The sandwich covariance of the module docstring.

    Parameters
    ----------
    J : numpy.ndarray
        ``(m, p)`` Jacobian of the residuals at the estimate.
    r : numpy.ndarray
        ``(m,)`` residuals at the estimate.
    noise_var : numpy.ndarray, optional
        ``(m,)`` variance of each residual's noise; ``None`` or all zero: the residual variance.

    Returns
    -------
    numpy.ndarray
        ``(p, p)``; ``inf`` on the diagonal of a direction ``J`` does not determine.
    """
    m, p = J.shape
    dof = max(m - p, 1)
    rr = float(r @ r)
    if noise_var is None or not np.any(noise_var > 0):
        sig = np.full(m, rr / dof)
    else:
        expected = float(np.sum(noise_var)) * dof / m
        sig = noise_var * max(1.0, rr / expected)
    norm, inv, Vt, keep = _scaled_pinv(J)
    Js = J / norm
    C = inv @ (Js.T * sig) @ Js @ inv
    C = C / np.outer(norm, norm)
    if not np.all(keep):
        lost = np.abs(Vt[~keep]).max(axis=0) > 1e-3
        C[lost, :] = C[:, lost] = np.nan
        C[lost, lost] = np.inf
    return C


def naive_inverse(J: np.ndarray) -> np.ndarray:
    """``(J'J)^-1`` by the column-scaled pseudo-inverse of :func:`covariance` (same cut-off).

    Parameters
    ----------
    J : numpy.ndarray
        ``(m, p)`` Jacobian.

    Returns
    -------
    numpy.ndarray
        ``(p, p)``.
    """
    norm, inv, _, _ = _scaled_pinv(J)
    return inv / np.outer(norm, norm)


def _scaled_pinv(J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The pseudo-inverse of ``Js'Js``, ``Js = J / norm`` (unit columns): ``(norm, inv, Vt, keep)``;
    directions with singular values below ``1e-8`` of the largest are not determined (``~keep``)."""
    norm = np.linalg.norm(J, axis=0)
    norm[norm == 0] = 1.0
    _, s, Vt = np.linalg.svd(J / norm, full_matrices=False)
    keep = s > 1e-8 * (s[0] if s.size else 1.0)
    return norm, (Vt[keep].T / s[keep] ** 2) @ Vt[keep], Vt, keep


@dataclass(frozen=True)
class ProfileEnd:
    """One end of a profile-likelihood interval in the search space.

    ``status``: ``"ok"`` (the profile reaches the threshold there), ``"bound"`` (it stays below
    the threshold up to the search bound ``x``) or ``"failed"`` (the search did not converge;
    ``x`` is then the bound).  ``nfev``: residual evaluations spent.
    """

    x: float
    status: str
    nfev: int


def profile_end(resid: Callable[[np.ndarray], np.ndarray], x: np.ndarray, box: Sequence[tuple[float, float]], i: int,
                side: int, threshold: float, direction: np.ndarray, first_step: float, *, rtol: float = 0.05,
                maxit: int = 12, inner_nfev: int = 8, inner_ftol: float = 1e-3, diff_step: float = 1e-6) -> ProfileEnd:
    """The end on ``side`` (-1 or +1) of ``{theta: P_i(theta) <= threshold}`` (module docstring).

    Regula falsi on ``tau(theta) = sqrt(P_i(theta))`` (nearly linear in ``theta``) from ``(x_i,
    0)``, first at the linearised end ``x_i + side first_step``; each ``P_i`` from a bounded
    least-squares fit (trust-region reflective, as the fit's polish) of the other coordinates,
    started from the nearest profile point moved along ``direction`` (the linearised profile
    path ``(J'J)^-1 e_i / [(J'J)^-1]_ii``).  Beyond the last point below the threshold it
    extrapolates by the secant (at most 4x the distance so far), between points below and above
    it interpolates (regula falsi with the Illinois modification, Dowell & Jarratt 1971).  Converged when ``tau`` is within
    ``rtol`` of ``sqrt(threshold)``.  (A Newton search on the Gauss-Newton model alone, as in
    Venzon & Moolgavkar 1988, overshot along the LQG's curved valley and stopped at a local
    optimum of the other parameters; the inner fits are the robust form of the same search.)

    Parameters
    ----------
    resid : callable
        ``x -> r``; ``x`` must minimise ``|r|^2`` (within the bounds).
    x : numpy.ndarray
        The estimate.
    box : sequence of (low, high)
        Search bounds.
    i : int
        The profiled coordinate.
    side : int
        -1 (lower end) or +1 (upper end).
    threshold : float
        ``c_i chi2_1(0.95)`` in units of ``|r|^2``.
    direction : numpy.ndarray
        ``d x / d x_i`` along the linearised profile (``direction[i] == 1``).
    first_step : float
        Distance of the first trial point (the linearised half-width ``1.96 sqrt(V_ii)``).
    rtol, maxit, inner_nfev, inner_ftol, diff_step
        Tolerance on ``tau``, outer iterations, residual evaluations of each inner fit (besides
        its finite differences), its relative cost tolerance and finite-difference step.

    Returns
    -------
    ProfileEnd
    """
    lo, hi = np.array(box, float).T
    x = np.asarray(x, float)
    s0 = float(np.sum(resid(x) ** 2))
    nfev = 1
    others = np.arange(x.size) != i
    root = float(np.sqrt(threshold))
    bound = float(hi[i] if side > 0 else lo[i])
    inside = [(float(x[i]), 0.0, x.copy())]     # (theta, tau, profile point) with tau below the root
    outside: tuple[float, float] | None = None
    last = ""
    theta = float(x[i]) + side * first_step
    eps = 1e-10 * (hi - lo)
    for _ in range(maxit):
        theta = float(np.clip(theta, lo[i], hi[i]))
        t_in, _, x_in = inside[-1]
        start = np.clip(x_in + direction * (theta - t_in), lo + eps, hi - eps)
        start[i] = theta

        def sub(y, start=start):
            z = start.copy()
            z[others] = y
            return resid(z)
        if np.any(others):
            fit = least_squares(sub, start[others], bounds=(lo[others], hi[others]), x_scale="jac",
                                diff_step=diff_step, xtol=1e-8, ftol=inner_ftol, gtol=1e-10, max_nfev=inner_nfev)
            nfev += int(fit.nfev) + int(fit.njev or 0) * int(np.sum(others))
            point = start.copy()
            point[others] = fit.x
            p_i = 2.0 * float(fit.cost) - s0
        else:
            point = start
            p_i = float(np.sum(sub(start[others]) ** 2)) - s0
            nfev += 1
        if p_i < -rtol * threshold:             # a lower cost than at x: x was no minimum
            return ProfileEnd(bound, "failed", nfev)
        tau = float(np.sqrt(max(p_i, 0.0)))
        if abs(tau - root) <= rtol * root:
            return ProfileEnd(theta, "ok", nfev)
        if tau < root:
            if theta == bound:
                return ProfileEnd(bound, "bound", nfev)
            inside.append((theta, tau, point))
            if outside is not None and last == "below":     # Illinois: the stale end counts half
                outside = (outside[0], root + 0.5 * (outside[1] - root))
            last = "below"
        else:
            if outside is not None and last == "above":
                t_a, tau_a, p_a = inside[-1]
                inside[-1] = (t_a, root - 0.5 * (root - tau_a), p_a)
            outside, last = (theta, tau), "above"
        t_a, tau_a, _ = inside[-1]
        if outside is None:                     # extrapolate through the last two points below
            t_b, tau_b, _ = inside[-2]
            slope = (tau_a - tau_b) / (t_a - t_b)
            reach = 4.0 * abs(t_a - float(x[i]))
            step = abs((root - tau_a) / slope) if slope * side > 0 else reach
            theta = t_a + side * min(step, reach)
        else:                                   # regula falsi between the points below and above
            t_b, tau_b = outside
            frac = (root - tau_a) / (tau_b - tau_a) if tau_b > tau_a else 0.5
            theta = t_a + min(max(frac, 0.01), 0.99) * (t_b - t_a)
    return ProfileEnd(bound, "failed", nfev)


def intervals(names: Sequence[str], x: np.ndarray, cov: np.ndarray, box: Sequence[tuple[float, float]],
              to_value: Callable[[str, float], float], log: Sequence[bool],
              ends: Sequence[tuple[ProfileEnd, ProfileEnd] | None] | None = None) -> dict[str, ParamUncertainty]:
    """Per parameter: standard error, 95 % interval in its units, and whether the data identify it.

    Parameters
    ----------
    names : sequence of str
        The free parameters.
    x : numpy.ndarray
        The estimate in the search space.
    cov : numpy.ndarray
        Its covariance in the search space (:func:`covariance`).
    box : sequence of (low, high)
        Search bounds.
    to_value : callable
        ``(name, search-space coordinate) -> value`` in the parameter's units.
    log : sequence of bool
        Whether each coordinate is ``log10`` of the value (then ``se = value ln(10) se_x``).
    ends : sequence, optional
        Per parameter the profile-likelihood ends (:func:`profile_end`) or ``None``; without
        them (or for ``None``) the interval is the linearised ``x +- 1.96 se``.

    Returns
    -------
    dict of str to ParamUncertainty
    """
    out = {}
    for i, n in enumerate(names):
        se_x = float(np.sqrt(cov[i, i])) if np.isfinite(cov[i, i]) and cov[i, i] >= 0 else float("inf")
        blo, bhi = box[i]
        end = ends[i] if ends is not None else None
        if end is not None and np.isfinite(se_x):
            lo_x, hi_x = end[0].x, end[1].x
            ident = all(e.status == "ok" for e in end) and blo < lo_x and hi_x < bhi
        else:
            lo_x, hi_x = x[i] - Z95 * se_x, x[i] + Z95 * se_x
            ident = bool(np.isfinite(se_x) and lo_x > blo and hi_x < bhi)
        value = to_value(n, x[i])
        se = abs(value) * np.log(10.0) * se_x if log[i] else abs(to_value(n, x[i] + 1.0) - to_value(n, x[i])) * se_x
        out[n] = ParamUncertainty(float(se), (to_value(n, max(lo_x, blo)), to_value(n, min(hi_x, bhi))), ident)
    return out
