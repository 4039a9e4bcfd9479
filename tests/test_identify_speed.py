"""The identification's hot path made cheaper (issue 16, point 7) gives the same numbers.

A design that reuses an earlier one's Riccati solutions or plant (``design(reuse=)``, what a
``FitCase`` does over a finite-difference Jacobian) equals, array for array, the design made
from scratch; the parameter-independent part of the forcing response (``TruthResponse``)
computed once gives the same response as computed every time.
"""

import numpy as np
import pytest

from fmu_driver.model import PilotTask, design
from fmu_driver.model.frf import TruthResponse, forcing_response, siso_response, ss_response
from fmu_driver.model.lqg import EXTERNALS
from fmu_driver.model.plant import assemble, reassemble

from model_cases import DRIVER, PILOT, driving_task, pilot_task

FIELDS = ("K", "L", "P", "A_X", "B_X", "G_X", "C_X", "meas_std", "proc_std")


def _same(a, b):
    assert a.d == b.d and a.taps == b.taps
    for f in FIELDS:
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert np.array_equal(a.plant.A, b.plant.A) and np.array_equal(a.plant.B, b.plant.B)
    assert a.plant.signals.keys() == b.plant.signals.keys()
    for k, (c, d) in a.plant.signals.items():
        assert np.array_equal(c, b.plant.signals[k][0]) and np.array_equal(d, b.plant.signals[k][1])


@pytest.mark.parametrize("make, base, dt", [(pilot_task, PILOT, 0.01), (driving_task, DRIVER, 0.02)])
@pytest.mark.parametrize("change, lqr_shared, kalman_shared", [
    ({"V_e": 1.7}, True, False),           # a noise: the LQR's problem is unchanged
    ({"tau_vi": 1.1}, True, False),        # a delay: also (the estimator changes)
    ({"q_delta": 1.3}, False, True),       # the control weight: the Kalman filter's is unchanged
    ({"omega_nm": 1.05}, False, False),    # the arms: only the plant's structure is reused
])
def test_a_design_reusing_an_earlier_one_is_the_same_number_for_number(make, base, dt, change, lqr_shared, kalman_shared):
    task = make()
    first = design(task, base, dt)
    p = base.replace(**{k: getattr(base, k) * f for k, f in change.items()})
    fresh = design(task, p, dt)
    reused = design(task, p, dt, reuse=[first])
    _same(reused, fresh)
    if "tau_vi" in change and make is driving_task:     # its plant holds a path register as long as tau_vi
        return
    assert (reused.K is first.K) == lqr_shared and (reused.P is first.P) == kalman_shared
    assert reused.plant.signals is first.plant.signals      # reassembled, not assembled anew


def test_reassemble_equals_assemble_and_refuses_another_structure():
    task = pilot_task()
    a, b = task.plant_blocks(PILOT, 0.01), task.plant_blocks(PILOT.replace(omega_nm=7.0, zeta_nm=0.6), 0.01)
    again = reassemble(assemble(a, EXTERNALS), a, b, EXTERNALS)
    fresh = assemble(b, EXTERNALS)
    assert np.array_equal(again.A, fresh.A) and np.array_equal(again.B, fresh.B)
    other = pilot_task(motion=False).plant_blocks(PILOT, 0.01)      # no canal block: another structure
    assert reassemble(assemble(a, EXTERNALS), a, other, EXTERNALS) is None


def test_truth_response_computed_once_gives_the_same_forcing_response():
    task = PilotTask.zaal2009a(0.7, 0.7)
    omega = np.array([0.3, 1.1, 4.0, 9.5])
    truth = TruthResponse(task, 0.01, omega)
    for p in (PILOT, PILOT.replace(q_delta=PILOT.q_delta * 3, tau_vi=0.23)):
        ds = design(task, p, 0.01)
        assert np.array_equal(forcing_response(ds, omega, truth=truth), forcing_response(ds, omega))
    with pytest.raises(ValueError, match="another task, step, channels or frequencies"):
        forcing_response(design(task, PILOT, 0.01), omega[:3], truth=truth)


def test_two_state_response_in_closed_form():
    rng = np.random.default_rng(3)
    z = np.exp(1j * np.linspace(0.01, 3.0, 17))
    for _ in range(5):
        A, B, C, D = rng.standard_normal((2, 2)) * 0.6, rng.standard_normal((2, 1)), rng.standard_normal((1, 2)), rng.standard_normal((1, 1))
        np.testing.assert_allclose(siso_response(A, B, C, D, z), ss_response(A, B, C, D, z)[:, 0, 0], rtol=1e-12, atol=1e-13)


def test_fit_case_residuals_do_not_depend_on_what_it_evaluated_before():
    """The residuals along a finite-difference sequence (base, then one parameter moved at a time,
    where the case's remembered designs are reused) equal those of a case that remembers nothing."""
    from fmu_driver.identify.fit import PILOT_MOTION, Objective, ParamSpace
    from fmu_driver.identify.recovery import model_case

    case = model_case(PILOT_TRUE, noise_seed=1, noise_scale=0.1)
    space = ParamSpace(PILOT_MOTION).for_cases([case])
    x = space.to_vector(PILOT_TRUE)
    obj = Objective([case], space, 0.01, "periodic")
    steps = [x] + [x + 1e-6 * np.eye(x.size)[i] for i in range(x.size)] + [x]
    for v in steps:
        r = obj.residuals(v)
        case._designs.clear()                     # what a fresh case (or another process) computes
        assert np.array_equal(r, obj.residuals(v))


from fmu_driver.model import DriverParams  # noqa: E402

PILOT_TRUE = DriverParams(q_delta=0.05, V_e=1e-3, V_omega=1e-2, W=5e-3, tau_vi=0.18, tau_ve=0.12, omega_nm=11.0, zeta_nm=0.3)


def test_doubling_settled_and_unsettled_agree_with_scipy():
    """``settle=True`` (solve_dare's retry: also A_k gone) gives the same solution as scipy's QZ
    solver, as the ordinary stop does."""
    import scipy.linalg

    from fmu_driver.model.lqg import dare_doubling

    rng = np.random.default_rng(4)
    A = rng.standard_normal((12, 12)) * 0.4
    A[0, 0] = 1.0
    B = rng.standard_normal((12, 2))
    Q = np.diag(rng.random(12))
    R = np.diag([0.5, 2.0])
    ref = scipy.linalg.solve_discrete_are(A, B, Q, R)
    for settle in (False, True):
        np.testing.assert_allclose(dare_doubling(A, B, Q, R, settle=settle), ref, rtol=1e-9, atol=1e-11)
