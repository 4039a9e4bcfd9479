"""Eqs. (2)-(4): the sensory and neuromuscular transfer functions."""

import numpy as np
import pytest

from fmu_driver.errors import ModelError
from fmu_driver.model import sensory


def mag(tf, w):
    return abs(complex(tf(1j * w)))


def test_otolith_dc_gain_is_0_4_and_lead_lag_corners():
    oto = sensory.otoliths()
    assert mag(oto, 1e-6) == pytest.approx(0.4, rel=1e-9)
    # lead at 0.1 rad/s, lag at 0.2 rad/s: mid-band gain 0.4 * 10 / 5 = 0.8 (between 1 and 30 rad/s)
    assert mag(oto, 3.0) == pytest.approx(0.8, rel=0.01)
    assert sorted(np.real(oto.poles())) == pytest.approx([-1 / 0.016, -0.2])


def test_canal_zero_at_dc_and_unity_at_high_frequency():
    scc = sensory.semicircular_canals()
    assert mag(scc, 1e-6) < 1e-3
    assert mag(scc, 1e4) == pytest.approx(1.0, rel=1e-3)
    # band-pass shape: gain rises monotonically over 0.001-100 rad/s
    g = [mag(scc, w) for w in np.logspace(-3, 2, 30)]
    assert np.all(np.diff(g) > 0)
    assert sorted(np.real(scc.poles())) == pytest.approx([-1 / 5.73, -1 / 80.0])


@pytest.mark.parametrize("omega, zeta", [(10.0, 0.05), (15.0, 0.1)])
def test_neuromuscular_unit_dc_gain_and_resonance_near_omega(omega, zeta):
    nm = sensory.neuromuscular(omega, zeta)
    assert mag(nm, 1e-6) == pytest.approx(1.0, rel=1e-9)
    w = np.linspace(0.5 * omega, 1.5 * omega, 20001)
    peak = w[np.argmax([mag(nm, x) for x in w])]
    # analytic resonance omega sqrt(1 - 2 zeta^2), peak 1 / (2 zeta sqrt(1 - zeta^2))
    assert peak == pytest.approx(omega * np.sqrt(1 - 2 * zeta**2), rel=1e-3)
    assert mag(nm, peak) == pytest.approx(1 / (2 * zeta * np.sqrt(1 - zeta**2)), rel=1e-4)


@pytest.mark.parametrize("omega, zeta, name", [(0.0, 0.3, "omega_nm"), (10.0, 0.0, "zeta_nm"), (10.0, -1, "zeta_nm")])
def test_neuromuscular_rejects_bad_parameters(omega, zeta, name):
    with pytest.raises(ModelError, match=name):
        sensory.neuromuscular(omega, zeta)


def test_neuromuscular_state_space_equals_the_transfer_function():
    import control
    A, B, C = sensory.neuromuscular_ss(12.0, 0.3)
    ss = control.ss(A, B, C, 0)
    tf = sensory.neuromuscular(12.0, 0.3)
    for w in (0.5, 12.0, 40.0):
        assert complex(ss(1j * w)) == pytest.approx(complex(tf(1j * w)), rel=1e-12)
