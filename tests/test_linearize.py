"""linearize on the bundled vehicle FMUs, against the bicycle model written here from the
FMUs' own parameters; and the realisation helpers against scipy / python-control."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest
import scipy.signal

from fmu_driver.errors import DataError, FmuError, ModelError
from fmu_driver.linearize import LinearModel, linearize
from fmu_driver.linearize.fmu import FmuFile
from fmu_driver.linearize.realise import c2d_zoh, d2c_zoh, era, minimal

INPUTS = ["delta_sw", "F_w"]
OUTPUTS = ["y", "psi", "r", "a_y"]
OMEGA = np.logspace(-1, np.log10(20), 25)  # the driver's band, rad/s
GRAVITY = 9.81  # m/s^2, the value the nonlinear FMU's static axle loads use (its README)


def fmu_parameters(path) -> dict[str, float]:
    """Start values of the FMU's parameters, read from its modelDescription.xml."""
    with FmuFile(path) as fmu:
        return {v.name: float(v.start) for v in fmu.md.modelVariables if v.causality == "parameter"}


def bicycle(p: dict[str, float]) -> control.StateSpace:
    """Linear single-track model (Rajamani, Vehicle Dynamics and Control, 2012, Sec. 2.3):
    states (y, psi, v, r), inputs (delta_sw, F_w), outputs (y, psi, r, a_y).

    ``m (v' + U r) = Cf alpha_f + Cr alpha_r + F_w``, ``Iz r' = a Cf alpha_f - b Cr alpha_r + l_w F_w``,
    ``alpha_f = delta_sw / i_s - (v + a r) / U``, ``alpha_r = -(v - b r) / U``, ``y' = U psi + v``.
    """
    m, Iz, a, b, U = p["m"], p["Iz"], p["a"], p["b"], p["U"]
    Cf, Cr, i_s, lw = p["C_alpha_f"], p["C_alpha_r"], p["steering_ratio"], p["l_w"]
    # rows: d/dt of v, r in terms of (v, r, delta_sw, F_w)
    dv = np.array([-(Cf + Cr) / (m * U), -(a * Cf - b * Cr) / (m * U) - U, Cf / (m * i_s), 1 / m])
    dr = np.array([-(a * Cf - b * Cr) / (Iz * U), -(a**2 * Cf + b**2 * Cr) / (Iz * U), a * Cf / (Iz * i_s), lw / Iz])
    A = np.array([[0, U, 1, 0], [0, 0, 0, 1], [0, 0, *dv[:2]], [0, 0, *dr[:2]]])
    B = np.array([[0, 0], [0, 0], dv[2:], dr[2:]])
    ay = dv + np.array([0, U, 0, 0])  # a_y = v' + U r
    C = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1], [0, 0, *ay[:2]]])
    D = np.array([[0, 0], [0, 0], [0, 0], ay[2:]])
    return control.ss(A, B, C, D)


def response(sys: control.StateSpace, omega=OMEGA) -> np.ndarray:
    return np.moveaxis(sys(1j * omega), -1, 0)  # (omega, p, m)


def assert_rel(G, ref, rtol):
    err = np.abs(G - ref) / np.abs(ref)
    assert err.max() < rtol, f"max relative error {err.max():.3g} >= {rtol}"


# ---------------------------------------------------------------- single_track_linear
@pytest.mark.parametrize("method", ["me-jacobian", "cs-identification"])
def test_linear_car_equals_its_own_parameters(built_fmus, method):
    path = built_fmus("single_track_linear")
    model = linearize(path, INPUTS, OUTPUTS, method=method)
    ref = bicycle(fmu_parameters(path))
    assert model.method == method
    assert_rel(model.frequency_response(OMEGA), response(ref), 1e-6)
    assert model.quality["max_frf_error"] < 1e-6 and model.quality["fit_residual"] < 1e-6
    np.testing.assert_allclose(np.sort_complex(model.poles()), np.sort_complex(ref.poles()), atol=1e-5)


def test_linear_car_me_matrices_and_removed_x(built_fmus):
    path = built_fmus("single_track_linear")
    model = linearize(path, INPUTS, OUTPUTS, method="me-jacobian")
    ref = bicycle(fmu_parameters(path))
    assert model.states == ["y", "psi", "v", "r"]  # global x affects none of the outputs
    assert model.quality["removed_states"] == ["x"]
    for key in "ABCD":
        R = getattr(ref, key)
        np.testing.assert_allclose(getattr(model, key), R, rtol=1e-6, atol=1e-9 * np.abs(R).max())


def test_linear_car_at_another_operating_point(built_fmus):
    path = built_fmus("single_track_linear")
    at = {"U": 35.0, "C_alpha_r": 1.2e5}
    ref = bicycle({**fmu_parameters(path), **at})
    for method in ("me-jacobian", "cs-identification"):
        model = linearize(path, ["delta_sw"], ["psi", "r"], at=at, method=method, validate=False)
        assert_rel(model.frequency_response(OMEGA), response(ref)[:, 1:3, :1], 1e-6)


# ---------------------------------------------------------------- single_track_nonlinear
@pytest.mark.parametrize("version,method", [("2.0", "me-jacobian"), ("2.0", "cs-identification"),
                                            ("3.0", "cs-identification")])
def test_nonlinear_car_small_slip_cornering_stiffness_BCD(built_fmus, version, method):
    path = built_fmus("single_track_nonlinear", version)
    p = fmu_parameters(path)
    L = p["a"] + p["b"]
    # small-slip linearisation of the magic formula: dF/dalpha at 0 = B C D, D = mu Fz (static)
    p["C_alpha_f"] = p["B_f"] * p["C_f"] * p["mu"] * p["m"] * GRAVITY * p["b"] / L
    p["C_alpha_r"] = p["B_r"] * p["C_r"] * p["mu"] * p["m"] * GRAVITY * p["a"] / L
    model = linearize(path, INPUTS, OUTPUTS, method=method)
    assert_rel(model.frequency_response(OMEGA), response(bicycle(p)), 1e-2)
    assert model.A.shape == (4, 4)  # x and the speed-hold state dvx do not reach the outputs


def test_nonlinear_car_lower_friction_lowers_cornering_stiffness(built_fmus):
    path = built_fmus("single_track_nonlinear")
    p = fmu_parameters(path)
    L, mu = p["a"] + p["b"], 0.5
    p["C_alpha_f"] = p["B_f"] * p["C_f"] * mu * p["m"] * GRAVITY * p["b"] / L
    p["C_alpha_r"] = p["B_r"] * p["C_r"] * mu * p["m"] * GRAVITY * p["a"] / L
    model = linearize(path, INPUTS, OUTPUTS, at={"mu": mu}, validate=False)
    assert_rel(model.frequency_response(OMEGA), response(bicycle(p)), 1e-2)


# ---------------------------------------------------------------- aircraft_pitch
@pytest.mark.parametrize("method", ["me-jacobian", "cs-identification"])
def test_aircraft_pitch_equals_Ha(built_fmus, method):
    path = built_fmus("aircraft_pitch")
    p = fmu_parameters(path)
    Ha = control.tf([p["K"], p["K"] * p["z"]], [1, p["a1"], p["a0"], 0])  # K(s+z)/(s(s^2+a1 s+a0))
    model = linearize(path, ["u", "f_d"], ["theta", "q"], method=method)
    G = model.frequency_response(OMEGA)
    h = Ha(1j * OMEGA)
    for j in range(2):  # f_d is added to u
        assert_rel(G[:, 0, j], h, 1e-6)
        assert_rel(G[:, 1, j], 1j * OMEGA * h, 1e-6)


# ---------------------------------------------------------------- bad input
def test_unknown_input_lists_what_the_fmu_has(built_fmus):
    with pytest.raises(FmuError, match=r"no real input 'delta'.*did you mean 'delta_sw'.*delta_sw, F_w") as e:
        linearize(built_fmus("single_track_linear"), ["delta"], OUTPUTS)
    assert "\n" not in str(e.value)


def test_unknown_output_and_operating_point_names(built_fmus):
    path = built_fmus("single_track_linear")
    with pytest.raises(FmuError, match=r"no real output 'yaw_rate'.*x, y, psi, v, r, a_y"):
        linearize(path, INPUTS, ["yaw_rate"])
    with pytest.raises(FmuError, match=r"--at speed.*settable are"):
        linearize(path, INPUTS, OUTPUTS, at={"speed": 20.0})


def test_not_stabilisable_is_one_line(built_fmus):
    # the global x position does not respond to steering: a driver cannot regulate it
    with pytest.raises(ModelError, match=r"not stabilisable from input 'delta_sw'.*states x") as e:
        linearize(built_fmus("single_track_linear"), INPUTS, ["x", "y"], validate=False)
    assert "\n" not in str(e.value)


def test_non_physical_operating_point_is_one_line(built_fmus):
    with pytest.raises(FmuError, match=r"initialisation failed") as e:
        linearize(built_fmus("single_track_linear"), INPUTS, OUTPUTS, at={"U": -1.0})
    assert "\n" not in str(e.value)


def test_directional_refused_when_not_provided(built_fmus):
    with pytest.raises(FmuError, match="providesDirectionalDerivative"):
        linearize(built_fmus("single_track_linear"), INPUTS, OUTPUTS, method="me-directional")


# ---------------------------------------------------------------- the saved model file
def test_json_round_trip_and_control(tmp_path, built_fmus):
    model = linearize(built_fmus("single_track_linear"), INPUTS, OUTPUTS, validate=False)
    path = model.to_json(tmp_path / "car.json")
    back = LinearModel.from_json(path)
    for key in "ABCD":
        np.testing.assert_array_equal(getattr(back, key), getattr(model, key))
    assert (back.states, back.inputs, back.outputs, back.method) == (model.states, INPUTS, OUTPUTS, "me-jacobian")
    sys = back.as_control()
    assert sys.input_labels == INPUTS and sys.output_labels == OUTPUTS
    np.testing.assert_allclose(response(sys), model.frequency_response(OMEGA), rtol=1e-12)


def test_bad_json_is_one_line(tmp_path):
    f = tmp_path / "bad.json"
    f.write_text(json.dumps({"format": "fmu-driver linear model", "A": [[0]], "B": [[1]], "C": [[1, 2]],
                             "D": [[0]], "states": ["s"], "inputs": ["u"], "outputs": ["y"],
                             "method": "me-jacobian"}))
    with pytest.raises(DataError, match=r"bad.json: .*C has shape \(1, 2\), expected \(1, 1\)"):
        LinearModel.from_json(f)


def test_dc_gain_marks_integrators():
    model = LinearModel([[0.0, 1.0], [0.0, -2.0]], [[0.0], [2.0]], [[1.0, 0.0], [0.0, 1.0]], [[0.0], [0.0]],
                        ["p", "w"], ["u"], ["p", "w"])
    g = model.dc_gain()
    assert np.isinf(g[0, 0]) and g[0, 0] > 0 and g[1, 0] == pytest.approx(1.0)


# ---------------------------------------------------------------- realisation helpers
def _random_system(seed, n=5, m=2, p=3):
    sys = control.rss(n, p, m, strictly_proper=False)  # python-control's seeded stable generator
    return sys.A, sys.B, sys.C, sys.D


def test_c2d_matches_scipy_and_d2c_inverts_it():
    np.random.seed(3)
    A, B, C, D = _random_system(3)
    Ad, Bd = c2d_zoh(A, B, 0.05)
    ref = scipy.signal.cont2discrete((A, B, C, D), 0.05, method="zoh")
    np.testing.assert_allclose(Ad, ref[0], atol=1e-13)
    np.testing.assert_allclose(Bd, ref[1], atol=1e-13)
    A2, B2 = d2c_zoh(Ad, Bd, 0.05)
    np.testing.assert_allclose(A2, A, atol=1e-9)
    np.testing.assert_allclose(B2, B, atol=1e-9)


def test_era_recovers_markov_parameters_and_order():
    np.random.seed(7)
    A, B, C, D = _random_system(7, n=5)
    Ad, Bd = c2d_zoh(A, B, 0.02)
    Y = [D]
    X = Bd
    for _ in range(120):
        Y.append(C @ X)
        X = Ad @ X
    res = era(np.array(Y))
    assert res.order == 5 and res.markov_residual < 1e-10
    dsys = control.ss(Ad, Bd, C, D, 0.02)
    est = control.ss(res.Ad, res.Bd, res.C, res.D, 0.02)
    z = np.exp(1j * OMEGA * 0.02)
    np.testing.assert_allclose(np.moveaxis(est(z), -1, 0), np.moveaxis(dsys(z), -1, 0), rtol=1e-8, atol=1e-12)


def test_minimal_keeps_names_structurally_and_reduces_numerically():
    # state 2 feeds nothing observed; states 0/1 carry a pole-zero cancellation a structure test cannot see
    A = np.array([[-1.0, 0, 0], [0, -2.0, 0], [1.0, 0, -3.0]])
    B = np.array([[1.0], [1.0], [0.0]])
    C = np.array([[1.0, 0.0, 0.0]])
    Ar, Br, Cr, names = minimal(A, B, C, ["a", "b", "c"])
    assert names == ["a"]  # b is never observed, c never feeds the output: both dropped by structure
    G = control.ss(Ar, Br, Cr, 0)(1j * OMEGA)
    np.testing.assert_allclose(G.ravel(), 1 / (1j * OMEGA + 1), rtol=1e-12)
    # a numerical (non-structural) cancellation: (s+1)/((s+1)(s+2)) in a coupled basis
    T = np.array([[1.0, 1.0], [0.0, 1.0]])
    A2 = T @ np.diag([-1.0, -2.0]) @ np.linalg.inv(T)
    B2 = T @ np.array([[0.0], [1.0]])
    C2 = np.array([[1.0, 1.0]]) @ np.linalg.inv(T)
    Ar, Br, Cr, names = minimal(A2, B2, C2, ["p", "q"])
    assert names == ["z1"]
    ref = control.ss(A2, B2, C2, 0)(1j * OMEGA).ravel()
    np.testing.assert_allclose(control.ss(Ar, Br, Cr, 0)(1j * OMEGA).ravel(), ref, rtol=1e-10)


# ---------------------------------------------------------------- CLI
def test_cli_prints_model_and_writes_file(tmp_path, built_fmus, capsys):
    from fmu_driver.cli import main

    out = tmp_path / "car.json"
    rc = main(["linearize", str(built_fmus("single_track_linear")), "--input", "delta_sw", "--input", "F_w",
               "--outputs", "y,psi,r", "--at", "U=25", "--method", "cs-identification", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0
    for word in ("method: cs-identification", "poles", "DC gains", "max_frf_error", "A =", "wrote"):
        assert word in text
    model = LinearModel.from_json(out)
    ref = bicycle({**fmu_parameters(built_fmus("single_track_linear")), "U": 25.0})
    assert_rel(model.frequency_response(OMEGA), response(ref)[:, :3], 1e-6)


def test_cli_bad_name_is_one_line(built_fmus, capsys):
    from fmu_driver.cli import main

    rc = main(["linearize", str(built_fmus("single_track_linear")), "--input", "steer", "--outputs", "y"])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and "\n" not in err and "no real input 'steer'" in err
