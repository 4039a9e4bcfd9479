"""Hostile scenario and sweep files through the CLI (in this process): one line each, nothing written.

Deep nesting (tomllib recurses), NaN start values, seeds beyond the noise generator's key, output
folders with placeholders other than ``{stem}`` or a NUL, an estimate of 10^300 steps, and a bug
met on the way (an unexpected exception is one line too, its traceback behind an environment
variable).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from fmu_driver import cli
from fmu_driver.limits import size_text

ROOT = Path(__file__).resolve().parents[1]
PITCH = (ROOT / "scenarios" / "pitch_tracking.toml").read_text()
DEEP = "[" * 3000 + "1" + "]" * 3000
#: 1000 x 1000 x 2 runs: refused by their count before any is resolved (that would take ~5 GB)
GRID = (f'base = "pitch_tracking"\n[grid]\n"run.seed" = {list(range(1000))}\n'
        f'"driver.params.W" = {[0.01 + i * 1e-5 for i in range(1000)]}\n'
        '[zip]\n"driver.params.tau_ve" = [0.08, 0.09]\n"driver.params.V_e" = [0.008, 0.009]\n')


def _edit(old: str, new: str) -> str:
    assert old in PITCH, old
    return PITCH.replace(old, new)


CASES = {
    "nested 3000 deep (scenario)": (["run", "s.toml", "--out", "o"], _edit("seed = 1", f"seed = 1\nx = {DEEP}"),
                                    ["s.toml: not valid TOML: arrays or inline tables nested too deeply"]),
    "nested 3000 deep (validate)": (["validate", "s.toml"], PITCH + f"\n[x]\na = {DEEP}\n",
                                    ["s.toml: not valid TOML: arrays or inline tables nested too deeply"]),
    "nested 3000 deep (sweep)": (["sweep", "s.toml", "--out", "o"],
                                 f'base = "pitch_tracking"\n[grid]\n"run.seed" = {DEEP}\n',
                                 ["s.toml: not valid TOML: arrays or inline tables nested too deeply"]),
    "[vehicle.start] K = nan": (["validate", "s.toml"], _edit("[driver]\n", "[vehicle.start]\nK = nan\n\n[driver]\n"),
                                ["s.toml: [vehicle.start.K] expected a finite number, got nan"]),
    "seed = 2^53": (["validate", "--schema-only", "s.toml"], _edit("seed = 1", "seed = 9007199254740992"),
                    ["[run.seed] out of range: expected < 2^53 = 9007199254740992", "got 9007199254740992"]),
    "--seed 10^27": (["run", "s.toml", "--seed", "1" + "0" * 27, "--out", "o"], PITCH,
                     ["[run.seed] out of range: expected < 2^53", "(--seed)"]),
    "dir = 'runs/{name}'": (["run", "s.toml"], _edit('dir = "runs/{stem}"', 'dir = "runs/{name}"'),
                            ["[output.dir] unknown placeholder '{name}' in 'runs/{name}'; the only one is {stem}"]),
    "dir = 'runs/{stem.__class__}'": (["validate", "--schema-only", "s.toml"],
                                      _edit('dir = "runs/{stem}"', 'dir = "runs/{stem.__class__}"'),
                                      ["[output.dir] unknown placeholder '{stem.__class__}'"]),
    "dir = 'runs/{'": (["validate", "--schema-only", "s.toml"], _edit('dir = "runs/{stem}"', 'dir = "runs/{"'),
                       ["[output.dir] unknown placeholder '{'"]),
    "dir = ''": (["run", "s.toml"], _edit('dir = "runs/{stem}"', 'dir = ""'),
                 ["[output.dir] expected a folder path", "got an empty string"]),
    "dir with a NUL": (["run", "s.toml"], _edit('dir = "runs/{stem}"', 'dir = "runs/a\\u0000b"'),
                       ["[output.dir] expected text without NUL characters, got 'runs/a\\x00b'"]),
    "fmu with a NUL": (["validate", "s.toml"], _edit('fmu = "aircraft_pitch"', 'fmu = "a\\u0000.fmu"'),
                       ["[vehicle.fmu] expected text without NUL characters"]),
    "a grid of 2 million runs (sweep)": (["sweep", "s.toml", "--out", "o"], GRID,
                                         ["s.toml: 2e+06 runs (1000 (run.seed) x 1000 (driver.params.W) x 2 zip "
                                          "rows), above the limit of 1,000,000 runs per sweep file"]),
    "a grid of 2 million runs (validate)": (["validate", "s.toml"], GRID, ["s.toml: 2e+06 runs", "limit"]),
    "a recorded signal twice": (["run", "s.toml"], _edit("rerun = true", 'rerun = true\nsignals = ["vehicle.theta", "vehicle.theta"]'),
                                ["s.toml: [output.signals] 'vehicle.theta' given more than once"]),
    "omega_nm = 1e300 (overflowed in the design)": (["validate", "s.toml"], _edit("omega_nm = 3.24", "omega_nm = 1e300"),
                                                    ["[driver.params.omega_nm] out of range: expected <= 1000 rad/s, got 1e+300"]),
    "dt = 1e-300": (["validate", "--schema-only", "s.toml"], _edit("dt = 0.01", "dt = 1e-300"),
                    ["[run.duration] too long: 9e+301 steps", "need 6.25e+285 EiB of memory"]),
}


@pytest.mark.parametrize("name", list(CASES))
def test_hostile_scenario_is_one_line_and_writes_nothing(tmp_path, monkeypatch, capsys, name):
    argv, text, words = CASES[name]
    (tmp_path / "s.toml").write_text(text)
    monkeypatch.chdir(tmp_path)
    code = cli.main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"fmu-driver {argv[0]}: error: "), lines[0]
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]  # no output folder, no runs/


def test_size_text_keeps_huge_estimates_short():
    assert size_text(5e300) == "4.34e+282 EiB"
    assert size_text(3 * 1024**4) == "3.0 TiB" and size_text(10) == "10 B"


def test_an_unexpected_exception_is_one_line_naming_where(monkeypatch, capsys, cli_command):
    """A bug met on the way (not a known bad input) is one line with its type, message and the
    innermost frame of the package, exit 70; FMU_DRIVER_TRACEBACK=1 lets the traceback through."""
    def func(args):
        return {}["missing key"]

    cli_command("inspect", func)
    monkeypatch.delenv(cli.TRACEBACK_ENV, raising=False)
    assert cli.main(["inspect"]) == cli.INTERNAL_ERROR == 70
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("fmu-driver inspect: internal error: KeyError: 'missing key' "), err
    assert f"rerun with {cli.TRACEBACK_ENV}=1" in err and "Traceback" not in err
    monkeypatch.setenv(cli.TRACEBACK_ENV, "1")
    with pytest.raises(KeyError):
        cli.main(["inspect"])


LANE = (ROOT / "scenarios" / "lane_keeping_crosswind.toml").read_text()


@pytest.mark.parametrize("argv, text, words", [
    (["run", "/dev/zero"], None, "/dev/zero: not a regular file (a device, FIFO or socket); expected a TOML file"),
    (["validate", "/dev/zero"], None, "/dev/zero: not a regular file (a device, FIFO or socket); expected a TOML file"),
    (["sweep", "/dev/zero"], None, "/dev/zero: not a regular file"),
    (["export", "/dev/zero", "--out", "d.fmu"], None, "/dev/zero: not a regular file"),
    (["validate", "fifo.toml"], None, "fifo.toml: not a regular file (a device, FIFO or socket)"),
    (["identify", "data", "/dev/zero", "--mapping", "t=t"], None,
     "/dev/zero: not a regular file (a device, FIFO or socket); expected a .csv or .mat data file"),
    (["identify", "data", "fifo.toml", "--mapping", "t=t"], None, "fifo.toml: not a regular file"),
    (["linearize", "/dev/zero", "--input", "u", "--outputs", "y"], None, "/dev/zero: not an FMU (a device, FIFO or socket"),
    (["validate", "s.toml"], PITCH.replace("[run]", '[run]\nreference_file = "/dev/zero"', 1),
     "[run.reference_file] /dev/zero: not a regular file"),
    (["validate", "s.toml"], PITCH.replace("motion = true", 'motion = true\ninternal_model = "file"\nmodel_file = "/dev/zero"', 1),
     "[driver.model_file] /dev/zero: cannot read a linear model: not a regular file"),
    (["validate", "s.toml"], LANE.replace('path = "straight"', 'path = "csv"\npath_file = "fifo.toml"', 1),
     "fifo.toml: not a regular file (a device, FIFO or socket); expected a waypoint CSV"),
])
def test_devices_and_fifos_are_refused_before_they_are_read(tmp_path, monkeypatch, capsys, argv, text, words):
    """/dev/zero would be read until memory runs out, a FIFO blocks for ever: one line instead."""
    import os
    import resource

    os.mkfifo(tmp_path / "fifo.toml")
    if text is not None:
        assert text not in (PITCH, LANE)
        (tmp_path / "s.toml").write_text(text)
    monkeypatch.chdir(tmp_path)
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_AS, (8 * 1024**3, hard))  # a regression fails fast, not by the OOM killer
    try:
        code = cli.main(argv)
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and words in err, err


def test_a_bom_is_dropped_and_utf16_named(tmp_path, monkeypatch, capsys):
    """Windows editors save UTF-8 with a byte-order mark (read as the file without it) or UTF-16
    ("Unicode": one line saying so, was "byte 0 is not UTF-8")."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bom.toml").write_bytes(b"\xef\xbb\xbf" + PITCH.replace("\n", "\r\n").encode())
    (tmp_path / "u16.toml").write_bytes(PITCH.encode("utf-16"))
    assert cli.main(["validate", "--schema-only", "bom.toml"]) == 0
    assert capsys.readouterr().out == "bom.toml: ok (schema)\n"
    assert cli.main(["validate", "--schema-only", "u16.toml"]) == 1
    assert capsys.readouterr().err == ("fmu-driver validate: error: u16.toml: UTF-16 text (a Windows 'Unicode' save); "
                                       "TOML is UTF-8: save it as UTF-8\n")


def test_a_failed_command_prints_its_error_line_without_notes(capsys, cli_command):
    """A run that fails (exit 1 returned, e.g. a NaN at t = 0.25 s after an overflow) prints its one
    error line; the RuntimeWarnings on the way are notes only when the command succeeds."""
    import sys
    import warnings

    def func(args):
        warnings.warn("overflow encountered in multiply", RuntimeWarning)
        print("fmu-driver run: error: driver: output 'delta_sw' is nan at t=0.25 s", file=sys.stderr)
        return 1

    cli_command("run", func)
    assert cli.main(["run"]) == 1
    assert capsys.readouterr().err == "fmu-driver run: error: driver: output 'delta_sw' is nan at t=0.25 s\n"
