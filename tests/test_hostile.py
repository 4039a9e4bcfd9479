"""Every bad-input case quoted in issue 13, re-checked through the CLI as a subprocess.

Each case asserts its exit code, exactly one line on stderr naming what is wrong, no traceback,
no warning line, and nothing half-written (no output folder, or no file in it). The cases that
need no FMU of their own run concurrently (one fixture starts them all), so the table costs a
few seconds however long it grows. The faults of a running FMU (crash, hang, signals, a full
disk) are in ``tests/test_faults.py``.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from tracking_cases import lab_record, write_csv

ROOT = Path(__file__).resolve().parents[1]
PITCH = (ROOT / "scenarios" / "pitch_tracking.toml").read_text()
LANE = (ROOT / "scenarios" / "lane_keeping_crosswind.toml").read_text()
EXPLICIT = PITCH.replace("motion = true", 'motion = true\ninternal_model = "explicit"')
MAPPING = "t=t,f_t=ft,f_d=fd,u=u,x=x"
NO_MODEL_VARIABLES = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="empty" guid="{0}">
  <CoSimulation modelIdentifier="empty"/>
  <ModelStructure/>
</fmiModelDescription>
"""


def _edit(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new)


@dataclass
class Case:
    """One command line: ``files`` written into its own folder first (name -> text or bytes)."""

    argv: list[str]
    code: int
    words: list[str]
    files: dict = field(default_factory=dict)
    fast: float | None = None   # refused within this many seconds of wall time
    kept: tuple[str, ...] = ()  # paths (in the case's folder) that must not exist afterwards
    here: bool = False          # through fmu_driver.cli.main in this process (its imports are paid once)


def _lab_csv(folder: Path) -> str:
    lab = lab_record(n_periods=2)
    m = write_csv(folder / "lab.csv", lab, names={"t": "t", "f_t": "ft", "f_d": "fd", "u": "u", "x": "x"})
    return ",".join(f"{k}={'+'.join(v) if isinstance(v, list) else v}" for k, v in m.items())


def _constant_csv() -> str:
    t = np.arange(0, 20, 0.01)
    return "t,ft,fd,u,x\n" + "".join(f"{ti:.2f},0.1,0.1,0.1,0.1\n" for ti in t)


CASES = {
    "binary scenario file": Case(["run", "bin.toml", "--out", "o"], 1, ["bin.toml", "not a text file"],
                                 {"bin.toml": bytes(range(256)) * 4}, kept=("o",)),
    'U = "80 km/h" in [vehicle.start]': Case(
        ["run", "s.toml", "--out", "o"], 1, ["[vehicle.start.U]", "80 km/h"],
        {"s.toml": _edit(LANE, "U = 22.222222222222222", 'U = "80 km/h"')}, kept=("o",)),
    "a string in [driver.plant]": Case(
        ["run", "s.toml", "--out", "o"], 1, ["[driver.plant.num]", "list of numbers"],
        {"s.toml": EXPLICIT + '\n[driver.plant]\nnum = "abc"\nden = [1.0, 0.0]\n'}, kept=("o",)),
    "den = [0]": Case(["run", "s.toml", "--out", "o"], 1, ["[driver.plant.den]", "non-zero"],
                      {"s.toml": EXPLICIT + "\n[driver.plant]\nnum = [1.0]\nden = [0]\n"}, kept=("o",)),
    "--duration 1e9": Case(["run", str(ROOT / "scenarios" / "pitch_tracking.toml"), "--duration", "1e9",
                            "--out", "o"], 1, ["[run.duration]", "TiB", "limit"], fast=20, kept=("o",)),
    "preview_time = 100": Case(["run", "s.toml", "--out", "o"], 1, ["[task.preview_time]", "<= 5.0 s"],
                               {"s.toml": _edit(LANE, "preview_time = 1.5", "preview_time = 100")},
                               fast=20, kept=("o",)),
    "tau_vi = 1e6": Case(["run", "s.toml", "--out", "o"], 1, ["[driver.params.tau_vi]", "<= 1.0 s"],
                         {"s.toml": _edit(PITCH, "tau_vi = 0.19", "tau_vi = 1e6")}, fast=20, kept=("o",)),
    "tau_vi = 100 (refused, not a hang)": Case(
        ["run", "s.toml", "--out", "o"], 1, ["[driver.params.tau_vi]", "<= 1.0 s"],
        {"s.toml": _edit(PITCH, "tau_vi = 0.19", "tau_vi = 100")}, fast=20, kept=("o",)),
    "--spawn --connect together": Case(
        ["run", "--spawn", "--connect", "rerun+http://127.0.0.1:9/proxy", "--out", "o"], 2,
        ["--connect", "not allowed with argument --spawn"], kept=("o",)),
    "inspect on an FMU without variables": Case(
        ["inspect", "empty.fmu"], 1, ["empty.fmu", "no <ModelVariables> element"], {"empty.fmu": "zip"}),
    "identify: a binary CSV": Case(["identify", "data", "bin.csv", "--mapping", MAPPING, "--out", "r.json"], 1,
                                   ["bin.csv", "binary file"], {"bin.csv": b"t,ft,fd,u,x\n" + bytes(range(256)) * 8},
                                   kept=("r.json",), here=True),
    "identify: a .mat holding a string": Case(
        ["identify", "data", "str.mat", "--mapping", MAPPING, "--out", "r.json"], 1,
        ["str.mat", "variable 't' holds text"], {"str.mat": "mat"}, kept=("r.json",), here=True),
    "identify: constant signals": Case(
        ["identify", "data", "c.csv", "--mapping", MAPPING, "--out", "r.json"], 1, ["c.csv", "constant"],
        {"c.csv": _constant_csv()}, kept=("r.json",), here=True),
    "identify: --window 0": Case(["identify", "data", "lab.csv", "--mapping", "LAB", "--window", "0",
                                  "--out", "r.json"], 1, ["--window 0", "positive"], {"lab.csv": "lab"},
                                 kept=("r.json",), here=True),
    "identify: no files given": Case(["identify", "data", "--mapping", MAPPING], 1, ["no data files given"],
                                     here=True),
    "identify: --out in a missing folder (before the fit)": Case(
        ["identify", "data", "lab.csv", "--mapping", "LAB", "--out", "missing/r.json"], 1,
        ["--out missing/r.json", "does not exist"], {"lab.csv": "lab"}, fast=15, kept=("missing",), here=True),
    "validate finds a missing reference_file": Case(
        ["validate", "s.toml"], 1, ["[run.reference_file]", "missing.csv"],
        {"s.toml": _edit(PITCH, "[run]", '[run]\nreference_file = "missing.csv"')}),
    "run refuses a missing reference_file before the run": Case(
        ["run", "s.toml", "--out", "o"], 1, ["[run.reference_file]", "missing.csv"],
        {"s.toml": _edit(PITCH, "[run]", '[run]\nreference_file = "missing.csv"')}, fast=20, kept=("o",)),
    "[output] dir = '..' from a scenario file": Case(
        ["run", "s.toml"], 1, ["[output] dir '..'", "outside the working directory", "--out"],
        {"s.toml": _edit(PITCH, 'dir = "runs/{stem}"', 'dir = ".."')}, kept=("../results.parquet",
                                                                            "../summary.json")),
    "[output] dir absolute from a scenario file": Case(
        ["run", "s.toml"], 1, ["outside the working directory"],
        {"s.toml": _edit(PITCH, 'dir = "runs/{stem}"', 'dir = "ABSOLUTE"')}, kept=("../absolute",)),
    "view of a non-recording": Case(["view", "notes.rrd"], 1, ["notes.rrd", "not a rerun recording"],
                                    {"notes.rrd": "hello, viewer"}),
    "inspect /dev/null": Case(["inspect", "/dev/null"], 1, ["/dev/null", "device, FIFO or socket"]),
    "inspect a FIFO": Case(["inspect", "fifo"], 1, ["fifo", "device, FIFO or socket"], {"fifo": "fifo"}),
    "a bad option value": Case(["run", "--seed", "x"], 2, ["--seed", "invalid int value"]),
}


def _write(folder: Path, files: dict) -> None:
    for name, content in files.items():
        p = folder / name
        if content == "zip":
            with zipfile.ZipFile(p, "w") as z:
                z.writestr("modelDescription.xml", NO_MODEL_VARIABLES)
        elif content == "mat":
            scipy.io.savemat(p, {"t": "hello", "ft": "x", "fd": "y", "u": "z", "x": "w"})
        elif content == "fifo":
            os.mkfifo(p)
        elif content == "lab":
            pass  # written by _lab_csv
        elif isinstance(content, bytes):
            p.write_bytes(content)
        else:
            p.write_text(content.replace("ABSOLUTE", str(folder.parent / "absolute")))


def _here(folder: Path, argv: list[str]) -> tuple[int, str, str]:
    """``fmu-driver ARGV`` through :func:`fmu_driver.cli.main` in ``folder``: (code, stdout, stderr)."""
    import contextlib
    import io

    from fmu_driver.cli import main

    out, err, cwd = io.StringIO(), io.StringIO(), os.getcwd()
    os.chdir(folder)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as stop:
                code = stop.code
    finally:
        os.chdir(cwd)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Every case of :data:`CASES`, each in its own folder, the subprocesses all at once:
    ``name -> (folder, exit code, stdout, stderr, seconds)``."""
    base = tmp_path_factory.mktemp("hostile")
    running, done = {}, {}
    for i, (name, case) in enumerate(CASES.items()):
        folder = base / f"c{i}" / "work"
        folder.mkdir(parents=True)
        _write(folder, case.files)
        argv = list(case.argv)
        if "lab.csv" in case.files:
            argv[argv.index("LAB")] = _lab_csv(folder)
        if case.here:
            done[name] = (folder, argv)
        else:
            running[name] = (folder, time.monotonic(), subprocess.Popen(
                [sys.executable, "-m", "fmu_driver.cli", *argv], cwd=folder, stdout=subprocess.PIPE,
                stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True))
    for name, (folder, argv) in list(done.items()):  # meanwhile, those in this process
        t0 = time.monotonic()
        done[name] = (folder, *_here(folder, argv), time.monotonic() - t0)
    for name, (folder, t0, p) in running.items():
        out, err = p.communicate(timeout=300)
        done[name] = (folder, p.returncode, out, err, time.monotonic() - t0)
    return {name: done[name] for name in CASES}


@pytest.mark.parametrize("name", list(CASES))
def test_each_quoted_bad_input_is_one_line_and_leaves_nothing(results, name):
    case = CASES[name]
    folder, rc, out, err, seconds = results[name]
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err and "Warning" not in err, err
    assert rc == case.code, err
    assert lines[0].startswith("fmu-driver") and ": error: " in lines[0], lines[0]
    for w in case.words:
        assert w in lines[0], (w, lines[0])
    for path in case.kept:
        assert not (folder / path).exists(), path
    assert not [p for p in folder.rglob("*") if p.name.endswith((".partial", ".tmp", ".lock"))]
    if case.fast is not None:  # all cases start at once on a loaded machine: a generous bound
        assert seconds < case.fast * 3, seconds


def test_the_refused_cases_need_no_worker_for_long(results):
    """The bounds are checked before any build: even run at once, the slowest refusal is quick."""
    slowest = max(results[n][4] for n in CASES if CASES[n].fast)
    assert slowest < 60, slowest


def test_terminal_escape_sequences_in_a_title_are_not_printed(tmp_path):
    s = _edit(PITCH, 'title = "Pitch', 'title = "\\u001b[2J\\u001b]0;pwned\\u0007Pitch')
    s = _edit(_edit(s, "duration = 90.0", "duration = 1.0"), "analysis_window = 81.92", "analysis_window = 0.5")
    (tmp_path / "s.toml").write_text(s)
    r = subprocess.run([sys.executable, "-m", "fmu_driver.cli", "run", "s.toml", "--out", "o", "--no-rerun"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert not re.search(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]", r.stdout + r.stderr), repr(r.stdout)
    assert "Pitch tracking" in r.stdout.splitlines()[0]


def test_a_folder_locked_by_another_run_is_refused_at_once(tmp_path):
    """Two runs into one --out: the second fails at once with one line (the first holds the lock)."""
    from fmu_driver.outputs import RunLock

    out = tmp_path / "o"
    out.mkdir()
    lock = RunLock(out).acquire()
    try:
        t0 = time.monotonic()
        r = subprocess.run([sys.executable, "-m", "fmu_driver.cli", "run", "--out", str(out), "--no-rerun"],
                           capture_output=True, text=True, timeout=300)
        assert time.monotonic() - t0 < 60
    finally:
        lock.release()
    assert r.returncode == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and f"another run (pid {os.getpid()}) is writing into this folder" in lines[0], r.stderr
    assert sorted(p.name for p in out.iterdir()) == []


def test_warnings_before_an_error_are_not_printed(capsys, cli_command):
    """numpy/scipy RuntimeWarnings raised on the way to an error: only the error's line is shown."""
    import warnings

    from fmu_driver import cli
    from fmu_driver.errors import DataError

    def func(args):
        np.log(np.zeros(1))  # RuntimeWarning: divide by zero
        warnings.warn("overflow encountered", RuntimeWarning)
        raise DataError("x.csv: variable 'u' is constant: expected a measured response")

    cli_command("identify", func)
    assert cli.main(["identify"]) == 1
    assert capsys.readouterr().err == ("fmu-driver identify: error: x.csv: variable 'u' is constant: "
                                       "expected a measured response\n")
