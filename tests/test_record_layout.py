"""The recording layout: the top view's pose comes from whatever feeds the driver's x, y, psi.

A car whose outputs are named ``long_pos``, ``lat_pos``, ``heading`` (tests/foreign_fmu.py) gets
a top view; a run whose pose signals are not recorded records without one (a metadata note).
Before, ``RunInfo.pose`` was always ``/vehicle/x, /vehicle/y, /vehicle/psi``, and such runs
stopped in ``RerunSink.open`` with a ValueError, leaving an empty results.parquet.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from fmu_driver.cli import main
from fmu_driver.record import Signal, pose_paths, read_results, read_scalar_series, results_metadata
from fmu_driver.record.layout import signal_for, truth_path
from foreign_fmu import build_testcar

ROOT = Path(__file__).resolve().parents[1]

CONNECTIONS = '''
[connections]
"vehicle.steer" = { source = "driver.delta_sw", gain = 0.0625 }
"driver.x" = "vehicle.long_pos"
"driver.y" = "vehicle.lat_pos"
"driver.psi" = "vehicle.heading"
"driver.r" = "vehicle.yawrate"
"driver.a_y" = "vehicle.lat_acc"
'''


def _entities(rrd: Path) -> set[str]:
    return {c.entity_path for c in RrdReader(rrd).stream().to_chunks()}


def test_layout_paths_and_pose():
    assert signal_for("driver", "raw/e").path == "/driver/percept/raw/e"
    assert signal_for("driver", "estimate/y", "m", "/car/lat").truth == "/car/lat"
    assert signal_for("task", "F_w").group == "forcing" and signal_for("car", "lat").group == "response"
    sources = {"driver.y": "car.lat"}
    assert truth_path("y", {"y": "driver.y"}, sources) == "/car/lat"
    rec = {"car.px": Signal("/car/px"), "car.lat": Signal("/car/lat"), "car.yaw": Signal("/car/yaw")}
    pose = ("driver.x", "driver.y", "driver.psi")
    got, note = pose_paths(pose, {"driver.x": "car.px", **sources, "driver.psi": "car.yaw"}, rec)
    assert got == ("/car/px", "/car/lat", "/car/yaw") and note == ""
    got, note = pose_paths(pose, sources, rec)
    assert got is None and "driver.x (not connected)" in note
    assert pose_paths(None, sources, rec) == (None, "")


@pytest.fixture(scope="module")
def testcar(tmp_path_factory) -> Path:
    return build_testcar(tmp_path_factory.mktemp("testcar"), ("saved-state",))["saved-state"]


def test_foreign_pose_names_get_a_top_view(tmp_path, testcar):
    f = tmp_path / "car.toml"
    f.write_text(f'''
title = "lane change, foreign car"
[vehicle]
fmu = "{testcar}"
[driver]
task = "driving"
dt = 0.05
[driver.vehicle]
m = 1200.0
Iz = 1800.0
a = 1.0
b = 1.5
C_alpha_f = 9.0e4
C_alpha_r = 1.1e5
U = 15.0
[task]
x_start = 10.0
[run]
duration = 3.0
noise = false
''' + CONNECTIONS)
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["steps"] == 60
    meta = results_metadata(out / "results.parquet")
    assert meta["run"]["pose"] == ["/vehicle/long_pos", "/vehicle/lat_pos", "/vehicle/heading"]
    entities = _entities(out / "run.rrd")
    assert {"/top/vehicle", "/top/trajectory", "/top/path", "/top/cones"} <= entities
    data = read_results(out / "results.parquet")
    series = read_scalar_series(out / "run.rrd")
    np.testing.assert_array_equal(series["/vehicle/long_pos"].values, data["/vehicle/long_pos"])
    assert np.ptp(data["/vehicle/long_pos"]) > 40.0  # it drove (15 m/s for 3 s)


def test_pose_not_recorded_means_no_top_view(tmp_path):
    from fmu_driver.record import RerunSink, ResultsSink
    from fmu_driver.scenario import build, from_dict

    f = ROOT / "scenarios" / "iso3888_linear.toml"
    doc = tomllib.loads(f.read_text())
    doc["run"].update(duration=1.0, analysis_window=0.0)
    doc.setdefault("output", {})["signals"] = ["vehicle.y", "driver.delta_sw"]
    run = build(from_dict(doc, f), progress=False)
    assert run.info.pose is None and "no top view" in run.info.metadata["top_view"]
    res = run.master().run(run.duration, sinks=[RerunSink(tmp_path / "run.rrd"),
                                                ResultsSink(tmp_path / "results.parquet")])
    assert res.ok
    assert not any(e.startswith("/top") for e in _entities(tmp_path / "run.rrd"))
    meta = results_metadata(tmp_path / "results.parquet")
    assert meta["run"]["pose"] is None and meta["status"] == "ok"
    assert len(read_results(tmp_path / "results.parquet")["step"]) == res.rows > 0


def test_entity_plan_bundles_undrawn_signals_by_parent_path():
    from fmu_driver.record.layout import Entity, entity_plan

    paths = ["/driver/percept/raw/e_0", "/driver/percept/raw/e_1", "/vehicle/y", "/driver/percept/raw/e_2",
             "/driver/control", "/driver/control/command", "/driver/control/output", "/task/F_w", "/x"]
    signals = [Signal(p) for p in paths]
    assert entity_plan(signals, None) == [Entity(p, (i,)) for i, p in enumerate(paths)]
    plan = entity_plan(signals, {"/driver/percept/raw/e_0", "/vehicle/y"})
    assert plan == [
        Entity("/driver/percept/raw/e_0", (0,)),
        Entity("/driver/percept/raw", (1, 3), bundle=True),  # the undrawn taps, one entity
        Entity("/vehicle/y", (2,)),
        Entity("/driver/control", (4,)),  # a parent that is a signal itself: nothing bundled under it
        Entity("/driver/control/command", (5,)),
        Entity("/driver/control/output", (6,)),
        Entity("/task/F_w", (7,)),  # alone under its parent
        Entity("/x", (8,)),
    ]


@pytest.mark.parametrize("noise", [True, False])
def test_percept_stages_have_their_own_colours(noise):
    """With noise on a percept plot shows the noisy stage (grey, drawn first) and the delayed one in the
    line's colour; with noise off only the delayed stage (the two are equal)."""
    from fmu_driver.record.layout import resolve_layout
    from fmu_driver.tasks.panels import BLUE, GREY, RED, Line, Plot, Tab, TaskLayout

    lay = TaskLayout((Tab("percepts", (Plot("visual", "m", (Line("driver.raw/e_0", "e_0 (true)", RED),
                                                         Line("driver.percept/{stage}/e_0", "e_0 {stage}", BLUE))),)),))
    recorded = {"driver.raw/e_0": Signal("/driver/percept/raw/e_0"),
                **{f"driver.percept/{n}": Signal(f"/driver/percept/{n}") for n in ("delayed/e_0", "noisy/e_0")}}
    (title, (view,)), = resolve_layout(lay, {}, recorded, noise).tabs
    got = [(s.path, s.name, s.color) for s in view.series]
    stages = [("/driver/percept/noisy/e_0", "e_0 noisy", GREY)] if noise else []
    assert got == [("/driver/percept/raw/e_0", "e_0 (true)", RED), *stages,
                   ("/driver/percept/delayed/e_0", "e_0 delayed", BLUE)]
