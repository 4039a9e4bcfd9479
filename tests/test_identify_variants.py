"""The LQG variants of issue 16, part 6 (``fmu_driver.identify.variants``): spaces, criteria, starts."""

import numpy as np
import pytest
from conftest import needs_data

from fmu_driver.datasets import data_dir
from fmu_driver.errors import ModelError
from fmu_driver.identify.fit import PILOT_MOTION, ParamSpace, case_cost, case_residuals, fit, parameter_uncertainty
from fmu_driver.identify.recovery import model_case
from fmu_driver.identify.variants import (VARIANTS, RatioSpace, nested_start, sensed_rms, variant_method,
                                          variant_space)
from fmu_driver.model import DriverParams

DT = 0.01
TRUE = DriverParams(q_delta=5e-5, V_e=9e-3, V_omega=0.07, W=0.013, tau_vi=0.19, tau_ve=0.083, omega_nm=3.2, zeta_nm=0.27)


@pytest.fixture(scope="module")
def noisy():
    return model_case(TRUE, noise_seed=3, noise_scale=0.3)


def test_default_is_the_paper_model():
    assert VARIANTS["paper"] == {} and variant_method("paper") == "periodic"
    assert variant_space(True, "paper").free == PILOT_MOTION
    assert variant_space(True, "weighted").free == PILOT_MOTION and variant_method("weighted") == "weighted"
    with pytest.raises(ModelError, match="LQG variant 'weighted' fits by method 'weighted'; expected method 'periodic', got 'time'"):
        variant_method("weighted", "time")
    with pytest.raises(ModelError, match="LQG variant must be one of"):
        variant_space(True, "precision")


def test_noise_ratio_ties_the_observation_noises(noisy):
    """One ratio rho_y sets V_e and V_omega, each times the RMS of what its channel senses."""
    sp = variant_space(True, "noise_ratio")
    assert isinstance(sp, RatioSpace) and sp.free == ("q_delta", "rho_y", "W", "tau_vi", "tau_ve", "omega_nm", "zeta_nm")
    assert variant_space(False, "noise_ratio").free == ("q_delta", "rho_y", "W", "tau_vi", "omega_nm", "zeta_nm")
    assert variant_space(False, "noise_ratio", "pursuit").ties == {"rho_y": ("V_e", "V_x")}
    sc = sp.for_cases([noisy])
    rms = sensed_rms([noisy])
    w = noisy.data.window(noisy.window)
    assert rms["V_e"] == pytest.approx(np.sqrt(np.mean((w.f_t - w.x[:, 0]) ** 2)))
    p = sc.to_params(sc.to_vector(TRUE.replace(V_omega=TRUE.V_e / rms["V_e"] * rms["V_omega"])))
    assert p.V_e / rms["V_e"] == pytest.approx(p.V_omega / rms["V_omega"], rel=1e-12)
    assert p.V_e == pytest.approx(TRUE.V_e, rel=1e-12) and p.W == pytest.approx(TRUE.W, rel=1e-12)
    unc = parameter_uncertainty([noisy], sc, sc.to_vector(p), DT)
    assert set(unc) == set(sp.free)


def test_weighted_criterion_weighs_by_the_remnant(noisy):
    """method="weighted": the periodic residuals times 1/remnant std (mean square weight 1); on
    noise-free data it recovers the parameters, and the VAF is the time-domain one."""
    w = noisy.bin_weight
    assert np.mean(w ** 2) == pytest.approx(1.0, rel=0.05) and w.std() > 0.1
    np.testing.assert_allclose(case_residuals(noisy, TRUE, DT, "weighted"), case_residuals(noisy, TRUE, DT) * w)
    assert case_cost(noisy, TRUE, DT, "weighted") == pytest.approx(float(np.sum((case_residuals(noisy, TRUE, DT) * w) ** 2)))
    clean = model_case(TRUE)
    free = ("q_delta", "tau_vi")
    space = ParamSpace(free, fixed={k: v for k, v in TRUE.as_dict().items() if k not in free})
    res = fit([clean], space, DT, method="weighted", maxiter=1, popsize=3, n_polish=1, polish_maxiter=20,
              x0=TRUE.replace(q_delta=6e-5, tau_vi=0.2), progress=None)
    assert res.vaf[0] > 99.9 and res.params.q_delta == pytest.approx(TRUE.q_delta, rel=0.02)


def test_nested_start_is_the_paper_model_with_the_rate_channel_drowned(noisy):
    start = nested_start(TRUE, noisy.data, True, "rate", window=noisy.window)
    sp = variant_space(True, "rate").for_cases([noisy])
    assert start.V_r == pytest.approx(sp.limits("V_r")[1]) and start.replace(V_r=TRUE.V_r) == TRUE
    assert nested_start(TRUE, noisy.data, True, "noise_ratio") is TRUE


def test_nested_start_at_a_position_of_the_log_box(noisy):
    """``at``: V_r at that position of its logarithmic box (0.5: the geometric mean of the bounds)."""
    lo, hi = variant_space(True, "rate").for_cases([noisy]).limits("V_r")
    assert nested_start(TRUE, noisy.data, True, "rate", window=noisy.window, at=0.5).V_r == pytest.approx(np.sqrt(lo * hi), rel=1e-12)
    assert nested_start(TRUE, noisy.data, True, "rate", window=noisy.window, at=0.0).V_r == pytest.approx(lo, rel=1e-12)
    with pytest.raises(ModelError, match=r"nested_start: at must be in \[0, 1\]"):
        nested_start(TRUE, noisy.data, True, "rate", at=1.5)


@needs_data("ae2224i")
def test_screen_starts_single_runs_from_the_average():
    """``runs_from_avg``: each run's paper fit has the run average's paper optimum in its initial
    population, so (DE keeps its best member, the polish only lowers it) it ends no worse than that
    start on the run; ``on_row`` sees each row when it is done; ``starts`` seeds every signal."""
    from fmu_driver.identify.ae2224i import WINDOW, find_file
    from fmu_driver.identify.controlled_element import fit_controlled_element
    from fmu_driver.identify.data import load_ae2224i
    from fmu_driver.identify.fit import FitCase, evaluate
    from fmu_driver.identify.variants import screen, variant_task

    folder = data_dir() / "ae2224i"
    kw = dict(maxiter=1, popsize=1, n_polish=1, polish_maxiter=3, seed=0)
    seen = []
    rows = screen(folder, ("paper", "rate"), (1,), (1,), ("avg", 0), fit_kwargs=kw, runs_from_avg=True,
                  on_row=seen.append, nested_at=(1.0, 0.5))
    assert seen == rows and [r["signal"] for r in rows] == ["avg", 0]
    assert not rows[0]["paper"]["seeded"] and rows[1]["paper"]["seeded"] and rows[1]["rate"]["seeded"]
    d = load_ae2224i(find_file(folder, 1, 1))
    r0 = d.run(0)
    case = FitCase(variant_task(r0.window(WINDOW), fit_controlled_element(d), False, "paper"), r0, WINDOW)
    start = DriverParams.from_dict(rows[0]["paper"]["params"])
    start_vaf = evaluate([case], start, DT)[0][0]
    assert rows[1]["paper"]["vaf"] >= start_vaf - 1e-6
    again = screen(folder, ("paper",), (1,), (1,), (0,), fit_kwargs=kw, starts={(1, 1): start})
    assert again[0]["paper"]["seeded"] and again[0]["paper"]["vaf"] == pytest.approx(rows[1]["paper"]["vaf"], abs=1e-9)
