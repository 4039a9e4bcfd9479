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
