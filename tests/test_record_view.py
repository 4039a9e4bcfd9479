"""`fmu-driver view RUN_DIR`, through the real CLI dispatcher."""

from __future__ import annotations

import numpy as np

from fmu_driver.cli import main
from fmu_driver.record import RerunSink, RunInfo, Signal


def test_without_a_viewer_on_path_it_says_how(tmp_path, monkeypatch, capsys):
    run_dir = tmp_path / "run"
    sink = RerunSink(run_dir / "run.rrd")
    sink.open(RunInfo(), [Signal("/vehicle/theta", "rad")])
    sink.write(np.arange(3), np.arange(3) * 0.01, np.zeros((3, 1)))
    sink.close()
    monkeypatch.setenv("PATH", str(tmp_path / "no-viewer-here"))
    assert main(["view", str(run_dir)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert f"rerun {run_dir / 'run.rrd'}" in err[0] and "pip install rerun-sdk" in err[0]


def test_missing_recording_is_one_clear_line(tmp_path, capsys):
    assert main(["view", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"fmu-driver view: error: {tmp_path / 'run.rrd'}: no recording (expected run.rrd in a run's output directory)"]
