"""Bad parameters, bad inputs and a diverging state: an error status with a logged message
naming the culprit, no crash, and a fresh instance afterwards works."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from vehicle_fmus.harness import CoSimSession

VERSIONS = ["2.0", "3.0"]
ERROR = 3


def errors(messages) -> list[str]:
    return [m for status, m in messages if status == ERROR]


def assert_fresh_instance_works(path, inp: str, out: str) -> None:
    with CoSimSession(path) as s:
        s.set({inp: 0.1})
        for _ in range(10):
            s.step(0.01)
        assert np.isfinite(s.get([out])[0]) and s.get([out])[0] != 0.0
        assert errors(s.messages) == []


BAD_PARAMETERS = [
    ("single_track_linear", "m", 0.0), ("single_track_linear", "Iz", -1.0), ("single_track_linear", "U", 0.0),
    ("single_track_linear", "C_alpha_r", -5.0), ("single_track_linear", "steering_ratio", 0.0),
    ("single_track_nonlinear", "m", -1500.0), ("single_track_nonlinear", "mu", 0.0),
    ("single_track_nonlinear", "U", -3.0), ("single_track_nonlinear", "E_f", 1.5),
    ("single_track_nonlinear", "tau_v", 0.0), ("aircraft_pitch", "K", float("nan")),
]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("model,name,value", BAD_PARAMETERS)
def test_bad_parameter(built_fmus, model, name, value, version):
    path = built_fmus(model, version)
    log: list = []
    with pytest.raises(FMICallException) as err:
        CoSimSession(path, {name: value}, messages=log)
    assert "status 3" in str(err.value)
    msgs = errors(log)
    assert len(msgs) == 1 and f"parameter '{name}'" in msgs[0] and model in msgs[0], msgs
    inp = "u" if model == "aircraft_pitch" else "delta_sw"
    assert_fresh_instance_works(path, inp, "theta" if model == "aircraft_pitch" else "r")


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("model,inp", [("aircraft_pitch", "f_d"), ("single_track_nonlinear", "F_w"),
                                       ("single_track_linear", "delta_sw")])
@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_non_finite_input(built_fmus, model, inp, value, version):
    path = built_fmus(model, version)
    with CoSimSession(path) as s:
        s.step(0.01)
        with pytest.raises(FMICallException):
            s.set({inp: value})
        msgs = errors(s.messages)
        assert len(msgs) == 1 and f"input '{inp}'" in msgs[0] and "finite" in msgs[0], msgs
        with pytest.raises(FMICallException):  # the instance stays in the error state
            s.step(0.01)
        assert "previous error" in errors(s.messages)[-1]
    assert_fresh_instance_works(path, "u" if model == "aircraft_pitch" else "delta_sw",
                                "theta" if model == "aircraft_pitch" else "r")


@pytest.mark.parametrize("version", VERSIONS)
def test_state_leaving_the_finite_range(built_fmus, version):
    path = built_fmus("aircraft_pitch", version)
    with CoSimSession(path) as s:
        s.set({"u": 1e300})  # finite input, but the states overflow the finite range
        with pytest.raises(FMICallException):
            s.step(0.01)
        msgs = errors(s.messages)
        assert len(msgs) == 1 and "left the finite range" in msgs[0] and "state '" in msgs[0], msgs
    assert_fresh_instance_works(path, "u", "theta")


@pytest.mark.parametrize("version", VERSIONS)
def test_fixed_parameter_after_initialization(built_fmus, version):
    with CoSimSession(built_fmus("single_track_nonlinear", version)) as s:
        with pytest.raises(FMICallException):
            s.set({"mu": 0.5})
        assert "parameter 'mu' is fixed" in errors(s.messages)[0]


@pytest.mark.parametrize("version", VERSIONS)
def test_bad_step_size(built_fmus, version):
    with CoSimSession(built_fmus("single_track_linear", version)) as s:
        with pytest.raises(FMICallException):
            s.step(-0.01)
        assert "h > 0" in errors(s.messages)[0]
