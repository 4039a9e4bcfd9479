"""Standard errors and 95 % intervals of identified parameters (issue 16, part 5)."""

import numpy as np
import pytest
from scipy.optimize import least_squares

from fmu_driver.identify.uncertainty import (CHI2_95, Z95, covariance, intervals, jacobian, naive_inverse, profile_end,
                                             remnant_variance)

TRUE_SIX = ("q_delta", "W", "tau_vi", "tau_ve", "omega_nm", "zeta_nm")
ALL_EIGHT = ("q_delta", "V_e", "V_omega", "W", "tau_vi", "tau_ve", "omega_nm", "zeta_nm")


def test_covariance_of_a_linear_fit_is_the_textbook_one():
    """y = A x + noise of known variance: the sandwich with that variance is sigma^2 (A'A)^-1."""
    rng = np.random.default_rng(0)
    A = rng.standard_normal((200, 3))
    r = rng.standard_normal(200) * 0.09     # residual within the noise: no lack-of-fit inflation
    C = covariance(A, r, np.full(200, 0.01))
    np.testing.assert_allclose(C, 0.01 * np.linalg.inv(A.T @ A), rtol=1e-10)
    # without a noise estimate: the residual variance |r|^2 / (m - p)
    np.testing.assert_allclose(covariance(A, r), float(r @ r) / 197 * np.linalg.inv(A.T @ A), rtol=1e-10)
    # a residual twice the noise (lack of fit) inflates the covariance by |r|^2 / E|r|^2
    r2 = 2 * r
    np.testing.assert_allclose(covariance(A, r2, np.full(200, 0.01)),
                               float(r2 @ r2) / (0.01 * 197) * 0.01 * np.linalg.inv(A.T @ A), rtol=1e-10)


def test_an_undetermined_direction_has_an_infinite_standard_error():
    A = np.column_stack([np.ones(50), np.arange(50.0), np.zeros(50)])
    C = covariance(A, np.full(50, 0.1))
    assert np.isinf(C[2, 2]) and np.isfinite(C[0, 0])
    out = intervals(["a", "b", "c"], np.zeros(3), C, [(-1, 1)] * 3, lambda n, x: x, [False] * 3)
    assert not out["c"].identified and out["a"].identified


def test_an_interval_reaching_a_bound_is_not_identified():
    C = np.diag([0.01, 1.0])            # se 0.1 and 1 in the search space
    box = [(-2.0, 2.0), (-2.0, 2.0)]
    out = intervals(["p", "q"], np.array([0.0, 0.5]), C, box, lambda n, x: 10.0 ** x, [True, True])
    assert out["p"].identified and not out["q"].identified
    lo, hi = out["p"].ci95
    assert lo == pytest.approx(10 ** (-1.96 * 0.1), rel=1e-3) and hi == pytest.approx(10 ** (1.96 * 0.1), rel=1e-3)
    assert out["p"].se == pytest.approx(np.log(10) * 0.1)
    assert out["q"].ci95[1] == pytest.approx(100.0)           # clipped at the bound


def test_remnant_variance_from_the_neighbouring_bins():
    rng = np.random.default_rng(1)
    n = 8192
    noise = rng.standard_normal(n) * 0.5
    U = np.fft.rfft(noise)
    bins = np.arange(20, 400, 37)
    v = remnant_variance(U, bins, neighbours=50)
    assert np.all(np.abs(v / (n * 0.25) - 1) < 0.3)      # E|N(k)|^2 = n sigma^2


def test_jacobian_is_one_sided_at_a_bound():
    J = jacobian(lambda x: np.array([x[0] ** 2, 3 * x[1]]), np.array([1.0, 0.0]), [(0.0, 1.0), (-1.0, 1.0)])
    np.testing.assert_allclose(J, [[2.0, 0.0], [0.0, 3.0]], atol=1e-4)


def _ends(resid, x, box, i, threshold):
    J = jacobian(resid, x, box)
    H = naive_inverse(J)
    v = threshold / CHI2_95 * H[i, i]                      # the V_ii that makes c_i = threshold / chi2
    return [profile_end(resid, x, box, i, side, threshold, H[:, i] / H[i, i], Z95 * np.sqrt(v)) for side in (-1, 1)]


def test_profile_interval_of_a_linear_model_is_the_wald_interval():
    """r = y - A x: the profile is (theta - x_i)^2 / [(A'A)^-1]_ii, its ends x_i +- sqrt(T [(A'A)^-1]_ii)."""
    rng = np.random.default_rng(3)
    A = rng.standard_normal((60, 3))
    y = A @ np.array([0.5, -1.0, 2.0]) + 0.1 * rng.standard_normal(60)
    x = np.linalg.lstsq(A, y, rcond=None)[0]
    box = [(-10.0, 10.0)] * 3
    T = 0.02
    for i in range(3):
        lo, hi = _ends(lambda v: y - A @ v, x, box, i, T)
        half = np.sqrt(T * np.linalg.inv(A.T @ A)[i, i])
        assert lo.status == hi.status == "ok"
        assert lo.x == pytest.approx(x[i] - half, rel=0, abs=0.04 * half)
        assert hi.x == pytest.approx(x[i] + half, rel=0, abs=0.04 * half)


def test_profile_interval_of_a_nonlinear_model_matches_the_closed_form():
    """r = y - exp(a) u - b v: for fixed a the best b is linear least squares, so the profile is
    P(a) = |(I - P_v) u|^2 (exp(a) - exp(a_hat))^2 and the ends are log(exp(a_hat) +- sqrt(T / |(I - P_v) u|^2)):
    asymmetric in a, which the linearised interval is not."""
    rng = np.random.default_rng(4)
    u, v = rng.uniform(0.5, 1.5, 80), rng.standard_normal(80)
    y = np.exp(0.2) * u + 0.7 * v + 0.3 * rng.standard_normal(80)
    A = np.column_stack([u, v])
    eta, b = np.linalg.lstsq(A, y, rcond=None)[0]            # eta = exp(a_hat)
    x = np.array([np.log(eta), b])
    box = [(-5.0, 5.0), (-5.0, 5.0)]
    resid = lambda z: y - np.exp(z[0]) * u - z[1] * v  # noqa: E731
    k = float(np.sum((u - v * (u @ v) / (v @ v)) ** 2))
    T = 0.25 * k * eta ** 2                                    # a wide interval: ends at exp(a) = eta (1 -+ 0.5)
    lo, hi = _ends(resid, x, box, 0, T)
    assert lo.status == hi.status == "ok"
    assert np.exp(lo.x) == pytest.approx(eta - np.sqrt(T / k), rel=0.03)
    assert np.exp(hi.x) == pytest.approx(eta + np.sqrt(T / k), rel=0.03)
    assert (x[0] - lo.x) > 1.5 * (hi.x - x[0])                # log(0.5) vs log(1.5): not symmetric


def test_a_profile_that_stays_flat_to_a_bound_is_not_identified():
    """r = y - (a + exp(c)): below c ~ -3 the data cannot tell c from -infinity; the lower end is the bound."""
    y = np.array([1.0, 1.2, 0.8, 1.1, 0.9])
    resid = lambda z: np.r_[y - (z[0] + np.exp(z[1])), 0.5 * (z[0] - 0.95)]  # noqa: E731
    box = [(-5.0, 5.0), (-8.0, 1.0)]
    x = least_squares(resid, [0.9, -2.0], bounds=np.array(box).T).x
    assert -8.0 < x[1] < 1.0
    r = resid(x)
    J = jacobian(resid, x, box)
    T = 0.05
    lo, hi = _ends(resid, x, box, 1, T)
    assert lo.status == "bound" and lo.x == -8.0 and hi.status == "ok"
    # the closed form of the upper end: P(c) = |r|^2 at a = argmin - |r(x)|^2 = T, solved on a fine grid
    grid = np.linspace(x[1], 1.0, 20001)
    prof = [float(np.sum(resid([least_squares(lambda a: resid([a[0], c]), [x[0]]).x[0], c]) ** 2)) for c in grid[::200]]
    c_end = np.interp(float(r @ r) + T, prof, grid[::200])
    assert hi.x == pytest.approx(c_end, abs=0.05)
    cov = np.diag(naive_inverse(J).diagonal() * T / CHI2_95)
    out = intervals(["a", "c"], x, cov, box, lambda n, z: z, [False, False], [None, (lo, hi)])
    assert not out["c"].identified and out["c"].ci95[0] == -8.0 and out["a"].identified


def test_profile_only_from_a_minimum():
    """A point the Gauss-Newton step would still improve by more than a tenth of the smallest
    threshold is no minimum (a polish stopped early): fit falls back to the linearised intervals;
    a point on a bound with the step pointing out of the box is a (constrained) minimum."""
    from fmu_driver.identify.fit import _at_minimum

    rng = np.random.default_rng(5)
    A = rng.standard_normal((50, 2))
    y = A @ np.array([1.0, -1.0]) + 0.1 * rng.standard_normal(50)
    x = np.linalg.lstsq(A, y, rcond=None)[0]
    box = [(-5.0, 5.0), (-5.0, 5.0)]
    cov = 0.01 * np.linalg.inv(A.T @ A)
    assert _at_minimum(-A, y - A @ x, cov, box, x)
    off = x + np.sqrt(np.diag(cov))                      # one standard error away: clearly not the minimum
    assert not _at_minimum(-A, y - A @ off, cov, box, off)
    edge = np.array([x[0], 5.0])                         # x[1] held at its upper bound, x[0] re-fitted
    x0 = np.linalg.lstsq(A[:, :1], y - A[:, 1] * 5.0, rcond=None)[0][0]
    edge[0] = x0
    assert _at_minimum(-A, y - A @ edge, cov, box, edge)


def test_fit_reports_standard_errors_and_intervals_in_its_json():
    from fmu_driver.identify.fit import ParamSpace, fit
    from fmu_driver.identify.recovery import model_case
    from fmu_driver.model import DriverParams

    true = DriverParams(q_delta=0.05, V_e=1e-3, V_omega=1e-2, W=5e-3, tau_vi=0.18, tau_ve=0.12, omega_nm=11.0, zeta_nm=0.3)
    case = model_case(true, noise_seed=2, noise_scale=0.1)
    free = ("q_delta", "tau_vi", "omega_nm")
    res = fit([case], ParamSpace(free, fixed={k: v for k, v in true.as_dict().items() if k not in free}), 0.01,
              maxiter=1, popsize=3, n_polish=1, x0=true, seed=0, progress=None, polish_maxiter=30)
    d = res.to_dict()
    assert set(d["uncertainty"]) == set(free)
    for name in free:
        u = d["uncertainty"][name]
        assert u["se"] > 0 and u["ci95"][0] < d["params"][name] < u["ci95"][1] and u["identified"]
    assert d["not_identified"] == []
    assert d["scales"]["W"] > 0


def _coverage(free):
    """Fits of ``free`` on 20 simulated data sets with remnant (x 0.1 of the model's own; true-model
    VAF ~95 %), polished from the true values (this tests the intervals, not the global search):
    per parameter, in how many the 95 % interval holds the true value, and how many were flagged."""
    from fmu_driver.identify.fit import ParamSpace, fit
    from fmu_driver.identify.recovery import model_case
    from fmu_driver.model import DriverParams

    true = DriverParams(q_delta=0.05, V_e=1e-3, V_omega=1e-2, W=5e-3, tau_vi=0.18, tau_ve=0.12, omega_nm=11.0, zeta_nm=0.3)
    space = ParamSpace(free, fixed={k: v for k, v in true.as_dict().items() if k not in free})
    inside, flagged, width = dict.fromkeys(free, 0), dict.fromkeys(free, 0), {n: [] for n in free}
    for seed in range(20):
        case = model_case(true, noise_seed=100 + seed, noise_scale=0.1)
        res = fit([case], space, 0.01, maxiter=1, popsize=2, n_polish=1, x0=true, seed=seed, progress=None, polish_maxiter=60)
        for name in free:
            lo, hi = res.uncertainty[name].ci95
            inside[name] += lo <= getattr(true, name) <= hi
            flagged[name] += not res.uncertainty[name].identified
            width[name].append(hi / lo if name in ("q_delta", "V_e", "V_omega", "W") else hi - lo)
    width = {n: round(float(np.median(w)), 4) for n, w in width.items()}
    print(f"coverage of {len(free)} free: inside {inside}, not identified {flagged}, median width {width}")
    return inside, flagged, width


@pytest.mark.slow
def test_true_values_inside_the_95_percent_intervals():
    """Six free parameters (the noise intensities V_e, V_omega fixed): the true value lies inside the
    profile-likelihood 95 % interval in at least 17 of 20 fits for every parameter, and the intervals
    are informative (never the search bounds: every parameter identified in at least 19 of 20)."""
    inside, flagged, width = _coverage(TRUE_SIX)
    assert all(v >= 17 for v in inside.values()), (inside, flagged, width)
    assert all(v <= 1 for v in flagged.values()), (inside, flagged, width)
    # informative: median widths (ratio hi/lo for the noise, q_delta; span otherwise) far inside the bounds
    assert width["q_delta"] < 10 and width["W"] < 2 and width["tau_vi"] < 0.1 and width["omega_nm"] < 5, width


@pytest.mark.slow
def test_true_values_inside_the_95_percent_intervals_all_eight_free():
    """All eight parameters of the paper free (issue 16, part 5: "every parameter"): at least 17 of
    20 for every parameter.  The linearised intervals fail here (16 of 20 for q_delta and V_omega:
    the Jacobian changes along the sloppy q_delta / V_e / V_omega / omega_nm valley); the profile
    likelihood follows the valley.  Where V_e's profile stays below the threshold down to its bound
    (the data cannot exclude a negligible visual noise) the interval reaches the bound and V_e is
    flagged not identified, honestly: it must stay informative for the other seven, identified in at
    least 17 of 20 (the issue's own standard; a first run flagged none of them more than once, a
    clean CI run q_delta twice) with median widths far inside the search bounds."""
    inside, flagged, width = _coverage(ALL_EIGHT)
    assert all(v >= 17 for v in inside.values()), (inside, flagged, width)
    assert all(flagged[n] <= 3 for n in ALL_EIGHT if n != "V_e"), (inside, flagged, width)
    assert width["q_delta"] < 10 and width["W"] < 2 and width["tau_vi"] < 0.1 and width["omega_nm"] < 5, width


def test_profile_intervals_identical_over_one_or_two_workers():
    """The profile ends are searched in forked processes (``workers``); each end is the same
    computation wherever it runs, so the intervals are equal bit for bit with 1 and 2 workers."""
    from fmu_driver.identify.fit import ParamSpace, fit, parameter_uncertainty
    from fmu_driver.identify.recovery import model_case
    from fmu_driver.model import DriverParams

    true = DriverParams(q_delta=0.05, V_e=1e-3, V_omega=1e-2, W=5e-3, tau_vi=0.18, tau_ve=0.12, omega_nm=11.0, zeta_nm=0.3)
    case = model_case(true, noise_seed=3, noise_scale=0.1)
    free = ("q_delta", "W", "tau_vi", "omega_nm")
    space = ParamSpace(free, fixed={k: v for k, v in true.as_dict().items() if k not in free}).for_cases([case])
    res = fit([case], space, 0.01, maxiter=1, popsize=2, n_polish=1, x0=true, seed=0, progress=None, polish_maxiter=40)
    x = space.to_vector(res.params)
    one = parameter_uncertainty([case], space, x, 0.01, workers=1)
    two = parameter_uncertainty([case], space, x, 0.01, workers=2)
    assert {n: u.to_dict() for n, u in one.items()} == {n: u.to_dict() for n, u in two.items()}
    assert {n: u.to_dict() for n, u in res.uncertainty.items()} == {n: u.to_dict() for n, u in one.items()}
    # the profile ran (not the linearised fallback): its intervals differ from x +- 1.96 se
    lin = parameter_uncertainty([case], space, x, 0.01, interval="linear")
    assert any(one[n].ci95 != lin[n].ci95 for n in free)
    assert all(one[n].identified for n in free)
