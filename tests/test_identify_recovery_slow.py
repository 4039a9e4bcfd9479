"""Long parameter-recovery runs (``-m slow``): all eight LQG parameters free, the paper's search."""

import pytest

from fmu_driver.identify.fit import PILOT_MOTION, ParamSpace, fit
from fmu_driver.identify.recovery import model_case
from fmu_driver.model import DriverParams

TRUE = DriverParams(q_delta=0.05, V_e=1e-3, V_omega=1e-2, W=5e-3, tau_vi=0.18, tau_ve=0.12, omega_nm=11.0, zeta_nm=0.3)


@pytest.mark.slow
def test_recovery_all_eight_free_noise_off():
    """Model-generated signals (noise off) fitted back: each parameter within 2 %, delays within 5 ms."""
    case = model_case(TRUE)
    res = fit([case], ParamSpace(PILOT_MOTION), 0.01, seed=0, maxiter=40, n_polish=3, polish_maxiter=200, workers=2, progress=None)
    assert res.vaf[0] >= 99.9
    for name in ("q_delta", "V_e", "V_omega", "W", "omega_nm", "zeta_nm"):
        assert getattr(res.params, name) == pytest.approx(getattr(TRUE, name), rel=0.02), name
    for name in ("tau_vi", "tau_ve"):
        assert abs(getattr(res.params, name) - getattr(TRUE, name)) <= 0.005, name
    assert res.on_bound == []
