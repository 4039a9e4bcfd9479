"""Hostile inputs, round 2: the first review's findings in the runner, supervision, tasks, model
parameters and the FMU build cache. Each is one line naming the file, key, variable or parameter
and what was expected; no traceback, nothing half-written.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from fmu_driver import cli

ROOT = Path(__file__).resolve().parents[1]
PITCH = (ROOT / "scenarios" / "pitch_tracking.toml").read_text()
LANE = (ROOT / "scenarios" / "lane_keeping_crosswind.toml").read_text()


def _edit(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def _one_line(capsys, code, argv):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1 and "Traceback" not in err and "internal error" not in err, err
    assert lines[0].startswith(f"fmu-driver {argv[0]}: error: "), lines[0]
    return lines[0]


# -- 12: model parameters out of any sensible range (model/params.LIMITS) ---------------------------

PARAM_CASES = {
    # was "design failed numerically: Array must not contain infs or NaNs"
    "zeta_nm = 1e300": (PITCH, "zeta_nm = 0.266", "zeta_nm = 1e300",
                        "[driver.params.zeta_nm] out of range: expected <= 50, got 1e+300"),
    # both ran with an overflow / invalid-value note
    "V_omega = 1e300": (PITCH, "V_omega = 0.0671", "V_omega = 1e300",
                        "[driver.params.V_omega] out of range: expected <= 100000 rad/s sqrt(s), got 1e+300"),
    "q_delta = 1e-300": (PITCH, "q_delta = 5.11e-5", "q_delta = 1e-300",
                         "[driver.params.q_delta] out of range: expected >= 1e-13, got 1e-300"),
    "q_delta = 1e300": (LANE, "q_delta = 0.1", "q_delta = 1e300",
                        "[driver.params.q_delta] out of range: expected <= 1e+09, got 1e+300"),
    "V_a = 1e300 (driving)": (LANE, "q_delta = 0.1", "q_delta = 0.1\nV_a = 1e300",
                              "[driver.params.V_a] out of range: expected <= 100000 m/s^2 sqrt(s), got 1e+300"),
    "zeta_nm = 0 still '> 0'": (LANE, "zeta_nm = 0.7", "zeta_nm = 0.0",
                                "[driver.params.zeta_nm] out of range: expected > 0, got 0.0"),
}


@pytest.mark.parametrize("name", list(PARAM_CASES))
def test_model_parameters_outside_their_bounds_are_one_line(tmp_path, monkeypatch, capsys, name):
    base, old, new, words = PARAM_CASES[name]
    (tmp_path / "s.toml").write_text(_edit(base, old, new))
    monkeypatch.chdir(tmp_path)
    argv = ["validate", "--schema-only", "s.toml"]
    line = _one_line(capsys, cli.main(argv), argv)
    assert f"s.toml: {words}" in line, line


def test_the_parameter_bounds_themselves_design_without_notes():
    """The bounds are far inside where the design breaks down: both tasks design at each end of
    every bound with finite gains and no floating-point warning (1e300 overflowed, 1e-300 met NaNs)."""
    import warnings

    import numpy as np

    from fmu_driver.model import lqg
    from fmu_driver.model.params import LIMITS

    from model_cases import DRIVER, PILOT, driving_task, pilot_task

    cases = [(pilot_task(motion=True), PILOT), (driving_task(), DRIVER)]
    checked = 0
    for name, (lo, hi, _) in LIMITS.items():
        for value in (lo, hi):
            if value == 0:
                continue
            for task, base in cases:
                with warnings.catch_warnings():
                    warnings.simplefilter("error")
                    design = lqg.design(task, base.replace(**{name: value}), 0.01)
                assert np.all(np.isfinite(design.L)) and np.all(np.isfinite(design.K)), (name, value)
                checked += 1
    assert checked == 2 * (2 + 6 + 1 + 1)  # q_delta both ends, six noise tops, omega_nm, zeta_nm


# -- 10, 11: the pilot's controlled element, the driving task's gusts and track -----------------------

ISO = (ROOT / "scenarios" / "iso3888_linear.toml").read_text()
TASK_CASES = {
    # was "internal error: ValueError: Input 1, output 1 has a zero denominator" (Hf^2 / Hc)
    "[vehicle.start] K = 0": (["validate", "s.toml"], _edit(PITCH, "[driver]\n", "[vehicle.start]\nK = 0.0\n\n[driver]\n"),
                              ["s.toml: [vehicle.start.K] K = 0.0 in Ha(s) = K (s + z) / (s (s^2 + a1 s + a0)): "
                               "the controlled element Hc(s) is zero"]),
    # was "internal error: LinAlgError: Array must not contain infs or NaNs"
    "[vehicle.start] K = 1e308": (["validate", "s.toml"], _edit(PITCH, "[driver]\n", "[vehicle.start]\nK = 1e308\n\n[driver]\n"),
                                  ["s.toml: [vehicle.start.K] K = 1e+308 in Ha(s)", "out of numerical range"]),
    "[driver.plant] num = [0]": (["validate", "s.toml"],
                                 _edit(PITCH, "[task]\n", "[driver.plant]\nnum = [0.0]\nden = [1.0, 1.0, 0.0]\n\n[task]\n"),
                                 ["s.toml: [driver.plant] num / den: the controlled element Hc(s) is zero"]),
    # was "LinAlgError: Array must not contain infs or NaNs" (forcing/noise.py, the gust filter's sampling)
    "crosswind_tau = 1e-300": (["run", "s.toml", "--out", "o"], _edit(LANE, "crosswind_tau = 0.5", "crosswind_tau = 1e-300"),
                               ["s.toml: [task.crosswind_tau] out of range: expected >= the communication step "
                                "run.step = 0.05 s", "got 1e-300 s"]),
    # was a NaN at t = 0.25 s
    "x_start = 1e300": (["run", "s.toml", "--out", "o"], _edit(ISO, "x_start = 50.0", "x_start = 1e300"),
                        ["s.toml: [task.x_start] out of range: expected <= 1e+06 m, got 1e+300"]),
}


@pytest.mark.parametrize("name", list(TASK_CASES))
def test_task_inputs_out_of_range_are_one_line_and_write_nothing(tmp_path, monkeypatch, capsys, name):
    argv, text, words = TASK_CASES[name]
    (tmp_path / "s.toml").write_text(text)
    monkeypatch.chdir(tmp_path)
    line = _one_line(capsys, cli.main(argv), argv)
    for w in words:
        assert w in line, (w, line)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_the_largest_x_start_and_the_smallest_crosswind_tau_still_run(tmp_path, monkeypatch, capsys):
    """At the bounds themselves the runs are finite (x_start = 1e6 m: the lane change is never
    reached, the path is straight; crosswind_tau = the step)."""
    import json

    monkeypatch.chdir(tmp_path)
    for name, text in (("x.toml", _edit(ISO, "x_start = 50.0", "x_start = 1e6")),
                       ("c.toml", _edit(LANE, "crosswind_tau = 0.5", "crosswind_tau = 0.05"))):
        (tmp_path / name).write_text(text)
        assert cli.main(["run", name, "--duration", "1.0", "--out", name[0], "--no-rerun"]) == 0, capsys.readouterr().err
        summary = json.loads((tmp_path / name[0] / "summary.json").read_text())
        assert summary["status"] == "ok", summary


def test_a_noise_filter_that_cannot_be_sampled_is_a_model_error():
    from fmu_driver.errors import ModelError
    from fmu_driver.forcing import ShapedNoise

    with pytest.raises(ModelError, match=r"shaped noise: H\(s\) = \[1.0\] / \[1e-300, 1.0\] cannot be sampled at dt = 0.05 s"):
        ShapedNoise([1.0], [1e-300, 1.0], 300.0, 0.05, seed=1)
    b, a = ShapedNoise([1.0], [0.5, 1.0], 300.0, 0.05, seed=1).discrete  # ZOH: a1 = -exp(-dt/tau)
    assert a[1] == pytest.approx(-0.9048374180359595, rel=1e-14) and b[1] == pytest.approx(1 - 0.9048374180359595, rel=1e-12)


# -- 7: a supervised call's error names the file once ------------------------------------------------

def test_a_supervised_call_names_its_file_once(tmp_path, monkeypatch, capsys):
    """Was "inspect x.fmu: x.fmu: not an FMU (not a zip archive)"."""
    from fmu_driver.supervise.watch import _join

    (tmp_path / "x.fmu").write_bytes(b"garbage")
    monkeypatch.chdir(tmp_path)
    for argv in (["inspect", "x.fmu"], ["linearize", "x.fmu", "--input", "u", "--outputs", "y"]):
        line = _one_line(capsys, cli.main(argv), argv)
        assert line == f"fmu-driver {argv[0]}: error: {argv[0]} x.fmu: not an FMU (not a zip archive)", line
    # a cached FMU's full path in what, its file name in the error (linearize of a bundled model)
    assert _join("linearize /c/aircraft_pitch-fmi2-ab.fmu", "aircraft_pitch-fmi2-ab.fmu: no real input 'v'") == \
        "linearize /c/aircraft_pitch-fmi2-ab.fmu: no real input 'v'"
    assert _join("inspect x.fmu", "x.fmu.bak: other") == "inspect x.fmu: x.fmu.bak: other"  # not a prefix match
    assert _join("inspect x.fmu", "timed out") == "inspect x.fmu: timed out"


# -- 8: a sink that fails at open in the parent of a supervised run ----------------------------------

def test_a_sink_that_fails_at_open_says_what_failed(tmp_path, monkeypatch, capsys):
    """The parent stops the worker when its results file cannot be opened; was reported as
    "task: exited (status 0) during setup" (or "interrupted at t=0 s", or ok with no results file,
    depending on when the stop arrived)."""
    import json

    (tmp_path / "s.toml").write_text(_edit(PITCH, "analysis_window = 81.92", "analysis_window = 0.0"))
    (tmp_path / "o" / "results.parquet.partial").mkdir(parents=True)  # the earlier run's file cannot be removed
    (tmp_path / "o" / "results.parquet.partial" / "x").write_text("")
    monkeypatch.chdir(tmp_path)
    for argv in (["run", "s.toml", "--duration", "0.5", "--out", "o", "--no-rerun"],) * 2 + (
            ["run", "s.toml", "--duration", "0.5", "--out", "o", "--no-rerun", "--in-process"],):
        line = _one_line(capsys, cli.main(argv), argv)
        assert line == ("fmu-driver run: error: o/results.parquet.partial: cannot remove the earlier run's file "
                        "(Is a directory)"), line
        s = json.loads((tmp_path / "o" / "summary.json").read_text())
        assert (s["outcome"], s["cause"], s["exit_code"], s["outputs"]["results"]) == ("failed", "output", 1, None), s
        assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["results.parquet.partial", "summary.json"]


# -- 13: an unusable FMU_DRIVER_CACHE ---------------------------------------------------------------

@pytest.mark.parametrize("make, why", [
    (lambda p: p.write_text("") or p, "File exists: it or a folder above it is a file"),
    (lambda p: p.write_text("") or p / "sub", "Not a directory: it or a folder above it is a file"),
])
def test_an_unusable_fmu_cache_names_the_variable(tmp_path, monkeypatch, capsys, make, why):
    """Was "error: /path: File exists" without saying it is the FMU cache."""
    cache = make(tmp_path / "cache")
    monkeypatch.setenv("FMU_DRIVER_CACHE", str(cache))
    (tmp_path / "s.toml").write_text(PITCH)
    monkeypatch.chdir(tmp_path)
    argv = ["validate", "s.toml"]
    line = _one_line(capsys, cli.main(argv), argv)
    assert line == (f"fmu-driver validate: error: FMU_DRIVER_CACHE={cache}: cannot build FMUs there ({why}); "
                    "set FMU_DRIVER_CACHE to a writable folder"), line


@pytest.mark.skipif(hasattr(__import__("os"), "geteuid") and __import__("os").geteuid() == 0,
                    reason="root writes into a read-only folder")
def test_a_read_only_fmu_cache_names_the_variable(tmp_path, monkeypatch, capsys):
    cache = tmp_path / "ro"
    cache.mkdir()
    cache.chmod(0o555)
    monkeypatch.setenv("FMU_DRIVER_CACHE", str(cache))
    (tmp_path / "s.toml").write_text(PITCH)
    monkeypatch.chdir(tmp_path)
    argv = ["validate", "s.toml"]
    line = _one_line(capsys, cli.main(argv), argv)
    assert f"FMU_DRIVER_CACHE={cache}: cannot build FMUs there (Permission denied: not writable)" in line, line
