"""Bad parameters, bad inputs and a diverging state: an error status with a logged message
naming the culprit, no crash, and a fresh instance afterwards works."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmu_driver.fmi import FmiCallError
from fmu_session import CoSimSession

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
    with pytest.raises(FmiCallError) as err:
        CoSimSession(path, {name: value}, messages=log)
    assert err.value.status == 3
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
        with pytest.raises(FmiCallError):
            s.set({inp: value})
        msgs = errors(s.messages)
        assert len(msgs) == 1 and f"input '{inp}'" in msgs[0] and "finite" in msgs[0], msgs
        with pytest.raises(FmiCallError):  # the instance stays in the error state
            s.step(0.01)
        assert "previous error" in errors(s.messages)[-1]
    assert_fresh_instance_works(path, "u" if model == "aircraft_pitch" else "delta_sw",
                                "theta" if model == "aircraft_pitch" else "r")


@pytest.mark.parametrize("version", VERSIONS)
def test_state_leaving_the_finite_range(built_fmus, version):
    path = built_fmus("aircraft_pitch", version)
    with CoSimSession(path) as s:
        s.set({"u": 1e300})  # finite input, but the states overflow the finite range
        with pytest.raises(FmiCallError):
            s.step(0.01)
        msgs = errors(s.messages)
        assert len(msgs) == 1 and "left the finite range" in msgs[0] and "state '" in msgs[0], msgs
        assert "at t = 0.01 s:" in msgs[0], msgs  # the step's end time, formatted on failure only
    assert_fresh_instance_works(path, "u", "theta")


@pytest.mark.parametrize("version", VERSIONS)
def test_fixed_parameter_after_initialization(built_fmus, version):
    with CoSimSession(built_fmus("single_track_nonlinear", version)) as s:
        with pytest.raises(FmiCallError):
            s.set({"mu": 0.5})
        assert "parameter 'mu' is fixed" in errors(s.messages)[0]


@pytest.mark.parametrize("version", VERSIONS)
def test_bad_step_size(built_fmus, version):
    with CoSimSession(built_fmus("single_track_linear", version)) as s:
        with pytest.raises(FmiCallError):
            s.step(-0.01)
        assert "h > 0" in errors(s.messages)[0]


# ------------------------------------------------- many instances and error paths in one process
# Regression: FmuComponent once routed its per-instance logger thunk through fmpy.logging's
# proxy, whose target is ONE process-global pointer; fmpy's default callbacks (used by every
# other FMI 2 FMU in the process) then logged into that component and, once it was garbage
# collected, into freed memory: SIGSEGV/SIGABRT in a later failing fmi2ExitInitializationMode.


def test_fmu_component_leaves_other_instances_logging_alone(built_fmus, capsys):
    """A live FmuComponent must not receive the messages of an fmpy default-callback instance."""
    from fmpy.fmi2 import FMU2Slave
    from fmpy import extract, read_model_description

    from fmu_driver.cosim.fmu_component import FmuComponent

    path = built_fmus("single_track_linear")
    comp = FmuComponent(path, name="veh")
    comp.setup(0.0)
    md = read_model_description(str(path))
    other = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                      modelIdentifier=md.coSimulation.modelIdentifier)
    other.instantiate()  # fmpy's default callbacks: printed through the logging proxy
    other.setupExperiment(startTime=0.0)
    other.setReal([next(v.valueReference for v in md.modelVariables if v.name == "U")], [-1.0])
    other.enterInitializationMode()
    with pytest.raises(FMICallException):
        other.exitInitializationMode()
    other.freeInstance()
    comp.terminate()
    assert "'U' = -1: expected a value > 0" in capsys.readouterr().out
    assert not any("'U' = -1" in m for m in comp.log)


@pytest.mark.parametrize("version", VERSIONS)
def test_many_instances_and_failed_initialisations_in_one_process(built_fmus, version):
    """Instances created, stepped, failed and dropped many times, each error message naming the
    culprit through its own logger (a dangling logger crashes or misroutes here)."""
    import gc

    from fmu_driver.cosim.fmu_component import FmuComponent
    from fmu_driver.errors import FmuError
    from fmu_driver.linearize.fmu import FmuFile, Instance

    path = built_fmus("single_track_linear", version)
    with FmuFile(path) as fmu:
        for i in range(8):
            ok = FmuComponent(path, name=f"ok{i}")
            ok.setup(0.0)
            ok.set(["delta_sw"], np.array([0.01]))
            ok.do_step(0.0, 0.01)
            assert np.isfinite(ok.get(["r"])[0])
            bad = FmuComponent(path, name=f"bad{i}", start_values={"U": -1.0})
            with pytest.raises(FmuError, match=r"'U' = -1: expected a value > 0"):
                bad.setup(0.0)
            bad.terminate()
            ok.terminate()
            ok.terminate()  # twice: must not free (and unload) again
            del ok, bad
            gc.collect()
            scribble = [bytearray(256) for _ in range(1000)]  # reuse freed thunk memory
            with pytest.raises(FmuError, match=r"initialisation failed.*'U' = -1: expected a value > 0"):
                Instance(fmu, "CS", {"U": -1.0})
            inst = Instance(fmu, "CS", {"U": 20.0})
            inst.close()
            inst.close()
            del scribble
