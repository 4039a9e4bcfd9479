"""Hostile command lines of ``identify`` and ``linearize``: refused in one line before any fit or
experiment (in this process; the refused cases cost milliseconds).

Each was a traceback, an "internal error", a silent wrong fit (a ``--period`` the forcing does not
repeat with) or a run of hours (``--dt 1e-9``) before.
"""

from __future__ import annotations

import pytest

from fmu_driver import cli
from tracking_cases import lab_record, write_csv

LAB = lab_record(n_periods=2, runs=1)


@pytest.fixture
def lab(tmp_path, monkeypatch):
    m = write_csv(tmp_path / "lab.csv", LAB, names={"t": "t", "f_t": "ft", "f_d": "fd", "u": "u", "x": "x"})
    monkeypatch.chdir(tmp_path)
    return ["identify", "data", "lab.csv", "--units", "deg", "--quiet", "--out", "r.json",
            "--mapping", ",".join(f"{k}={'+'.join(v) if isinstance(v, list) else v}" for k, v in m.items())]


CASES = {
    "--period 7 (the forcing repeats every 20 s)": (
        ["--period", "7"], 1, "--period 7.0: f_t/f_d of lab.csv do not repeat with that period (their difference over "
                              "the last two periods holds"),
    "--period 7: names the period found": (["--period", "7"], 1, "the forcing repeats every 20 s"),
    "--dt 1e-9": (["--dt", "1e-9"], 1, "--dt 1e-09: expected >= 0.001 s: the fitted delays (up to 0.5 s) would need "
                                      "more than 500 delay cells"),
    "--seed -1": (["--seed", "-1"], 1, "--seed -1: expected a whole number in 0 .. 2^32 - 1"),
    "--seed 2^32": (["--seed", str(2**32)], 1, f"--seed {2**32}: expected a whole number in 0 .. 2^32 - 1"),
    "--workers -3": (["--workers", "-3"], 1, "--workers -3: expected 1 or more processes, or -1 (one per CPU)"),
    "--popsize 0": (["--popsize", "0"], 1, "--popsize 0: expected 1 or more"),
    "--maxiter -1": (["--maxiter", "-1"], 1, "--maxiter -1: expected 0 or more"),
    "--n-polish -2": (["--n-polish", "-2"], 1, "--n-polish -2: expected 0 or more"),
    "a mapping key twice": (["--mapping", "t=t,t=ft"], 1, "--mapping: 't' given twice"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_identify_data_refuses_in_one_line(lab, capsys, tmp_path, name):
    extra, code, words = CASES[name]
    argv = list(lab)
    if extra[0] == "--mapping":
        argv = argv[:argv.index("--mapping")] + extra
    else:
        argv += extra
    assert cli.main(argv) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("fmu-driver identify: error: ") and words in err, err
    assert not (tmp_path / "r.json").exists()


def test_the_right_period_is_accepted(lab, capsys):
    from fmu_driver.identify.data import load_tracking
    from fmu_driver.identify.forcing_period import analyse_forcing

    d = load_tracking("lab.csv", {"t": "t", "f_t": "ft", "f_d": "fd", "u": "u1", "x": "x1"}, units="deg")
    given = analyse_forcing(d, period=20.0)
    found = analyse_forcing(d)
    assert given.how == "given" and found.how == "detected"
    assert given.period == pytest.approx(found.period) == pytest.approx(20.0)
    assert given.target == found.target and given.disturbance == found.disturbance


@pytest.mark.parametrize("argv, code, words", [
    (["identify", "pitch", "--trials", "9"], 1, "--trials: expected trials 1..8, got [9]"),
    (["identify", "pitch", "--trials", "0-2"], 1, "--trials: expected trials 1..8, got [0]"),
    (["identify", "pitch", "--trials", "3-1"], 2, "argument --trials: '3-1': expected whole numbers as a range a-b with a <= b"),
    (["identify", "ae2224i", "--subjects", "x"], 2, "argument --subjects: 'x': expected whole numbers"),
    (["linearize", "aircraft_pitch", "--input", "u", "--outputs", "theta", "--dt", "nan"], 1,
     "linearize: dt = nan: a positive step [s] is expected"),
])
def test_other_hostile_options_are_one_line(tmp_path, monkeypatch, capsys, argv, code, words):
    monkeypatch.chdir(tmp_path)
    try:
        got = cli.main(argv)
    except SystemExit as stop:  # argparse's own exit
        got = stop.code
    err = capsys.readouterr().err
    assert got == code and err.count("\n") == 1 and words in err, err
