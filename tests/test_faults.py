"""Fault injection (issue 13): misbehaving FMUs, signals, a full disk, two runs into one folder.

The CLI runs as a subprocess on the pitch scenario with a probe FMU (tests/fmus/faulty, its
``fault`` parameter picks the misbehaviour from ``fault_time`` on). Every case asserts the exit
code, exactly one line on stderr and no traceback, ``results.parquet`` readable with exactly
the completed rows, ``run.rrd`` readable where written, and ``summary.json``'s status.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fmu_build import FMUS, build_fmu
from fmu_driver.record import read_results, read_scalar_series, results_metadata

H, FAULT_T = 0.01, 1.5
DONE = int(round(FAULT_T / H))   # steps completed before the faulty step


@pytest.fixture(scope="module")
def faulty(tmp_path_factory):
    return build_fmu(FMUS / "faulty")


def scenario(folder: Path, fmu: Path, fault: int, *, duration: float = 3.0, extra: str = "") -> Path:
    f = folder / f"fault{fault}.toml"
    f.write_text(f'''title = "fault {fault}"
[vehicle]
fmu = "aircraft_pitch"
[fmus.probe]
fmu = "{fmu}"
start = {{ fault = {fault}, fault_time = {FAULT_T} }}
[driver]
task = "pilot"
dt = {H}
[run]
duration = {duration}
noise = false
{extra}
[connections]
"probe.u" = "driver.u"
''')
    return f


def cli(*argv, cwd=None, preexec=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "fmu_driver.cli", *map(str, argv)], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout, preexec_fn=preexec)


def one_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def check_outputs(out: Path, rows: int, outcome: str, rerun: bool = True) -> dict:
    s = json.loads((out / "summary.json").read_text())
    assert s["outcome"] == outcome and s["steps"] == rows, s
    data = read_results(out / "results.parquet")
    assert len(data["time"]) == rows and np.array_equal(data["step"], np.arange(rows))
    if rerun:
        series = read_scalar_series(out / "run.rrd")
        assert len(series["/probe/y"].step) == rows
    assert not [p.name for p in out.iterdir() if p.name.endswith((".partial", ".tmp", ".lock"))]
    return s


@pytest.mark.parametrize("fault, what", [(1, "crashed (SIGSEGV) during doStep"),
                                         pytest.param(2, "crashed (SIGABRT) during doStep", marks=pytest.mark.slow),
                                         pytest.param(3, "exited (status 3) during doStep", marks=pytest.mark.slow)])
def test_a_dying_fmu_keeps_every_completed_row(tmp_path, faulty, fault, what):
    out = tmp_path / "o"
    r = cli("run", scenario(tmp_path, faulty, fault), "--out", out)
    assert r.returncode == 1
    line = one_line(r.stderr)
    assert line == (f"fmu-driver run: error: probe: {what} at t=1.5 s; results up to t=1.49 s "
                    f"kept in {out}/")
    s = check_outputs(out, DONE, "failed")
    assert s["cause"] in ("crashed", "exited") and s["time_reached_s"] == pytest.approx(FAULT_T)
    assert results_metadata(out / "results.parquet")["status"].startswith("probe: ")


@pytest.mark.slow
def test_an_endless_do_step_is_a_hang_after_step_timeout(tmp_path, faulty):
    out = tmp_path / "o"
    t0 = time.monotonic()
    r = cli("run", scenario(tmp_path, faulty, 4, extra="step_timeout = 0.5"), "--out", out, "--no-rerun")
    assert r.returncode == 1 and time.monotonic() - t0 < 60
    assert "probe: hung (no progress for 0.5 s) during doStep at t=1.5 s" in one_line(r.stderr)
    assert check_outputs(out, DONE, "failed", rerun=False)["cause"] == "hung"


SLOW = pytest.mark.slow


@pytest.mark.parametrize("fault, what", [(5, "fmi2DoStep failed at t=1.5 s"),
                                         pytest.param(6, "fmi2DoStep", marks=SLOW),
                                         pytest.param(7, "fmi2DoStep", marks=SLOW),
                                         pytest.param(8, "output 'y' is nan at t=1.51 s", marks=SLOW),
                                         pytest.param(9, "output 'y' is inf at t=1.51 s", marks=SLOW),
                                         pytest.param(10, "fmi2GetReal", marks=SLOW)])
def test_an_fmu_error_status_or_non_finite_output_is_one_line(tmp_path, faulty, fault, what):
    out = tmp_path / "o"
    r = cli("run", scenario(tmp_path, faulty, fault), "--out", out)
    assert r.returncode == 1
    line = one_line(r.stderr)
    assert line.startswith("fmu-driver run: error: probe: ") and what in line, line
    rows = json.loads((out / "summary.json").read_text())["steps"]
    assert rows in (DONE, DONE + 1)  # a NaN appears in the outputs read after the faulty step
    check_outputs(out, rows, "failed")


def _start(tmp_path, faulty, out, *extra):
    f = scenario(tmp_path, faulty, 11, duration=30.0, extra="step_timeout = 10")
    p = subprocess.Popen([sys.executable, "-m", "fmu_driver.cli", "run", str(f), "--out", str(out), *extra],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (out / "results.parquet.partial").exists():   # the worker is stepping
        assert time.monotonic() < deadline and p.poll() is None
        time.sleep(0.05)
    time.sleep(2.0)  # into the slow steps (30 ms each from t = 1.5 s)
    return p


@pytest.mark.slow
@pytest.mark.parametrize("sig, code, times", [(signal.SIGINT, 130, 1), (signal.SIGTERM, 143, 1),
                                              (signal.SIGHUP, 129, 1), (signal.SIGINT, 130, 2),
                                              (signal.SIGTERM, 143, 2), (signal.SIGHUP, 129, 2)])
def test_a_stop_signal_mid_run_keeps_the_rows_and_exits_128_plus_n(tmp_path, faulty, sig, code, times):
    out = tmp_path / "o"
    p = _start(tmp_path, faulty, out)
    for _ in range(times):
        p.send_signal(sig)
        time.sleep(0.05)
    _, err = p.communicate(timeout=60)
    # a repeated signal can land after run_scenario has put the handlers back and before the CLI
    # ignores them (a quick shutdown; 1 in about 40 here): the process then ends by the signal,
    # which a shell reports as the same 128 + n, with summary.json already complete
    assert p.returncode == code or (times > 1 and p.returncode == -sig), err
    assert p.returncode != code or "interrupted" in one_line(err)
    s = json.loads((out / "summary.json").read_text())
    assert s["outcome"] == "interrupted" and s["exit_code"] == code and s["steps"] > DONE
    check_outputs(out, s["steps"], "interrupted")


@pytest.mark.slow
def test_two_runs_into_one_folder_the_second_fails_at_once(tmp_path, faulty):
    out = tmp_path / "o"
    p = _start(tmp_path, faulty, out, "--no-rerun")
    t0 = time.monotonic()
    r = cli("run", scenario(tmp_path, faulty, 0), "--out", out)
    assert r.returncode == 1 and time.monotonic() - t0 < 20
    assert "another run (pid" in one_line(r.stderr)
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=60)
    assert p.returncode == 130
    check_outputs(out, json.loads((out / "summary.json").read_text())["steps"], "interrupted", rerun=False)


def test_a_full_disk_is_one_line_and_leaves_no_corrupt_file(tmp_path, faulty):
    """RLIMIT_FSIZE (SIGXFSZ ignored): writes past 64 kB fail with EFBIG, as on a full disk."""
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, resource.RLIM_INFINITY))

    out = tmp_path / "o"
    r = cli("run", scenario(tmp_path, faulty, 0, duration=20.0), "--out", out, "--no-rerun", preexec=limit)
    assert r.returncode == 1
    assert "results.parquet: cannot write (file too large" in one_line(r.stderr)
    s = json.loads((out / "summary.json").read_text())
    assert s["outcome"] == "failed" and s["cause"] == "output" and s["outputs"]["results"] is None
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]


def test_an_output_folder_from_a_scenario_file_stays_below_the_working_directory(tmp_path, faulty):
    work = tmp_path / "work"
    work.mkdir()
    f = scenario(work, faulty, 0, extra='[output]\ndir = "../elsewhere"')
    r = cli("run", f, cwd=work)
    assert r.returncode == 1 and "outside the working directory" in one_line(r.stderr)
    assert not (tmp_path / "elsewhere").exists()


def test_a_folder_with_other_files_needs_overwrite(tmp_path, faulty):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("keep me")
    f = scenario(tmp_path, faulty, 0, duration=0.5)
    r = cli("run", f, "--out", out, "--no-rerun")
    assert r.returncode == 1 and "--overwrite" in one_line(r.stderr)
    r = cli("run", f, "--out", out, "--no-rerun", "--overwrite")
    assert r.returncode == 0, r.stderr
    assert (out / "thesis.tex").read_text() == "keep me" and (out / "results.parquet").is_file()


@pytest.mark.parametrize("limit_kb", [64, pytest.param(600, marks=SLOW)])
def test_a_full_disk_with_the_recording_keeps_no_corrupt_file(tmp_path, faulty, limit_kb):
    """As above with run.rrd written too: whichever file meets the full disk is removed, the
    other is complete and readable under its final name, summary.json says which failed."""
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_kb * 1024, resource.RLIM_INFINITY))

    out = tmp_path / "o"
    r = cli("run", scenario(tmp_path, faulty, 0, duration=20.0), "--out", out, preexec=limit)
    assert r.returncode == 1
    assert "cannot write (file too large" in one_line(r.stderr)
    s = json.loads((out / "summary.json").read_text())
    assert s["outcome"] == "failed" and s["cause"] == "output"
    names = sorted(p.name for p in out.iterdir())
    assert not [n for n in names if n.endswith((".partial", ".tmp", ".lock"))], names
    if s["outputs"]["results"]:
        assert len(read_results(out / "results.parquet")["time"]) == s["steps"]
    else:
        assert "results.parquet" not in names
    if s["outputs"]["recording"]:
        assert len(read_scalar_series(out / "run.rrd")["/probe/y"].step) == s["steps"]
    else:
        assert "run.rrd" not in names


@pytest.mark.slow
def test_ctrl_c_ends_an_endless_do_step(tmp_path, faulty):
    """The FMU loops in C (no Python handler runs there): the forwarded SIGINT cannot stop it,
    so the parent kills the worker after its grace time and keeps the rows done before."""
    out = tmp_path / "o"
    f = scenario(tmp_path, faulty, 4, duration=30.0, extra="step_timeout = 60")
    p = subprocess.Popen([sys.executable, "-m", "fmu_driver.cli", "run", str(f), "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (out / "results.parquet.partial").exists():
        assert time.monotonic() < deadline and p.poll() is None
        time.sleep(0.05)
    time.sleep(2.0)  # the 150 steps before the loop take a fraction of that
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130 and time.monotonic() - t0 < 20, err
    assert "interrupted (SIGINT)" in one_line(err)
    s = check_outputs(out, DONE, "interrupted")
    assert s["cause"] == "signal" and s["time_reached_s"] == pytest.approx(FAULT_T)


@pytest.mark.parametrize("fault, what", [(1, "crashed (SIGSEGV)"), pytest.param(3, "exited (status 3)", marks=SLOW)])
def test_linearize_on_a_crashing_fmu_is_one_line(tmp_path, faulty, fault, what):
    r = cli("linearize", faulty, "--input", "u", "--outputs", "y", "--at", f"fault={fault}", "--out", tmp_path / "m.json")
    assert r.returncode == 1
    assert one_line(r.stderr) == f"fmu-driver linearize: error: linearize {faulty}: {what}"
    assert not (tmp_path / "m.json").exists() and r.stdout == ""


def test_linearize_on_an_fmu_that_hangs_is_stopped_and_one_line(tmp_path, faulty):
    t0 = time.monotonic()
    r = cli("linearize", faulty, "--input", "u", "--outputs", "y", "--at", "fault=4", "--timeout", "3",
            "--out", tmp_path / "m.json")
    assert r.returncode == 1 and time.monotonic() - t0 < 30
    assert one_line(r.stderr).startswith(f"fmu-driver linearize: error: linearize {faulty}: hung ("), r.stderr
    assert not (tmp_path / "m.json").exists() and r.stdout == ""


def test_a_stop_while_the_worker_builds_is_an_interrupted_run(tmp_path, faulty):
    """SIGTERM as soon as the run holds its folder (the worker still importing or building):
    exit 143, one line, summary.json says interrupted, no temporary file left."""
    out = tmp_path / "o"
    f = scenario(tmp_path, faulty, 0, duration=30.0)
    p = subprocess.Popen([sys.executable, "-m", "fmu_driver.cli", "run", str(f), "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (out / ".fmu-driver.lock").exists():
        assert time.monotonic() < deadline and p.poll() is None
        time.sleep(0.01)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 143, err
    line = one_line(err)
    s = json.loads((out / "summary.json").read_text())
    assert s["outcome"] == "interrupted" and s["cause"] == "signal" and s["exit_code"] == 143
    # the signal lands while the worker builds (named) or, on a fast machine with the FMU cached,
    # once it runs (then the line says where the run stopped and what it wrote)
    assert "interrupted (SIGTERM)" in line or "interrupted at t=" in line, line
    check_outputs(out, s["steps"], "interrupted") if s["steps"] else None
    assert not [q.name for q in out.iterdir() if q.name.endswith((".partial", ".tmp", ".lock"))]
