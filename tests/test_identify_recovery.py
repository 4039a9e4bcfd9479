"""Recovery cases with the model's own remnant: the injected noise has the design's statistics."""

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov

from fmu_driver.identify.recovery import model_case
from fmu_driver.model import DriverParams, closed_loop, design

TRUE = DriverParams(q_delta=0.05, V_e=1e-3, V_omega=1e-2, W=5e-3, tau_vi=0.18, tau_ve=0.12, omega_nm=11.0, zeta_nm=0.3)


def test_remnant_variance_matches_lyapunov_prediction():
    """Var(u_noisy - u_clean) = C P C' + D S D' with A P A' - P + B S B' = 0 (stationary, S = diag std^2)."""
    clean, noisy = model_case(TRUE), model_case(TRUE, noise_seed=3)
    np.testing.assert_array_equal(clean.data.f_t, noisy.data.f_t)
    r = noisy.data.u[1000:, 0] - clean.data.u[1000:, 0]  # after the first 10 s (stationary)
    ds = design(noisy.task, TRUE, 0.01)
    sys = closed_loop(ds)
    S = np.diag(np.r_[ds.meas_std, ds.proc_std[:1]] ** 2)
    B, D = sys.B[:, 2:], sys.D[0:1, 2:]
    P = solve_discrete_lyapunov(sys.A, B @ S @ B.T)
    var = float((sys.C[0:1] @ P @ sys.C[0:1].T + D @ S @ D.T)[0, 0])
    # 8000 correlated samples: a few % sampling error
    assert np.var(r) == pytest.approx(var, rel=0.15)
    np.testing.assert_array_equal(model_case(TRUE, noise_seed=3).data.u, noisy.data.u)  # seeded: reproducible
