"""The recording opens on the task (issue 17): the task's own layout, read back from real recordings.

Pilot: target and pitch on one plot, the error on its own, stick with the disturbance, pitch rate;
one unit per plot; estimates only against comparable truth, with estimate minus truth recorded as
derived series; one percept stage with noise off. Driving: top and side views bounded to the
manoeuvre with lane limits, a scale bar and a driven path sent per step. Both: the run document
with the summary, units and meanings, versions once. Before, the blueprint was one generic layout
("forcing and response" mixing units), none of this was recorded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from fmu_driver.record import read_scalar_series
from fmu_driver.record.layout import normal_unit
from fmu_driver.record.rerun_sink import RerunSink
from fmu_driver.scenario import build, load, override_run, summarize

ROOT = Path(__file__).resolve().parents[1]


def record(scenario: str, out: Path, duration: float | None = None):
    """Build and run a bundled scenario into ``out`` with the summary logged after the run."""
    sc = load(ROOT / "scenarios" / scenario)
    if duration is not None:
        override_run(sc, duration=duration, seed=None)
    run = build(sc)
    sink = RerunSink(out, chunk_steps=sc.output["chunk"], await_summary=True)
    result = run.master().run(run.duration, sinks=[sink])
    summary = summarize(run, result)
    sink.log_summary(summary)
    return run, result, summary


def _column(batch, name):
    return batch.column(name).to_pylist() if name in batch.schema.names else []


def blueprint(path: Path) -> dict[str, dict]:
    """The newest blueprint's views: {name: {"class", "origin", "contents"}} and containers' names."""
    reader = RrdReader(path)
    views: dict[str, dict] = {}
    names: dict[str, str] = {}
    contents: dict[str, list] = {}
    for bp in reader.blueprints():
        for c in reader.stream(store=bp).to_chunks():
            b = c.to_record_batch()
            if c.entity_path.endswith("/ViewContents"):
                for q in _column(b, "ViewContents:query"):
                    contents[c.entity_path.removesuffix("/ViewContents")] = q
            for n in _column(b, "ViewBlueprint:display_name"):
                names[c.entity_path] = n[0]
            for n in _column(b, "ContainerBlueprint:display_name"):
                names[c.entity_path] = n[0]
            for cls in _column(b, "ViewBlueprint:class_identifier"):
                views[c.entity_path] = {"class": cls[0]}
    return {names.get(e, e): {**v, "contents": [q.removeprefix("+ ") for q in contents.get(e, [])]}
            for e, v in views.items()} | {"containers": {n for e, n in names.items() if e not in views}}


def latest_meta(path: Path) -> str:
    rows = []
    for c in RrdReader(path).stream().to_chunks():
        if c.entity_path == "/meta" and c.is_static:
            b = c.to_record_batch()
            rows += zip(_column(b, "rerun.controls.RowId"), _column(b, "TextDocument:text"))
    return max(rows)[1][0]


def units(path: Path) -> dict[str, str]:
    """Static unit per signal path (a bundled entity's instances named by its ``signals``)."""
    out = {}
    for c in RrdReader(path).stream().to_chunks():
        if c.is_static:
            b = c.to_record_batch()
            for u, p in zip(_column(b, "unit"), _column(b, "signals") or [[c.entity_path]]):
                out.update(zip(p, u))
    return out


@pytest.fixture(scope="module")
def pitch(tmp_path_factory):
    path = tmp_path_factory.mktemp("pitch") / "run.rrd"
    return path, *record("pitch_tracking.toml", path, duration=5.0)


@pytest.fixture(scope="module")
def lane_change(tmp_path_factory):
    path = tmp_path_factory.mktemp("iso") / "run.rrd"
    return path, *record("iso3888_linear.toml", path)


def test_pilot_opens_on_the_task(pitch):
    path = pitch[0]
    bp = blueprint(path)
    assert {"task", "percepts", "estimates"} <= bp["containers"]
    assert bp["target and pitch angle [rad]"]["contents"] == ["/task/f_t", "/vehicle/theta"]
    assert bp["tracking error e = f_t - theta [rad]"]["contents"] == ["/driver/percept/raw/e"]
    assert bp["stick and the disturbance it rejects [rad]"]["contents"] == ["/driver/control/u", "/task/f_d"]
    assert bp["pitch rate [rad/s]"]["contents"] == ["/vehicle/q"]
    assert "forcing and response" not in bp


def test_one_unit_per_plot_and_units_filled(pitch, lane_change):
    for path in (pitch[0], lane_change[0]):
        u = units(path)
        for name, view in blueprint(path).items():
            if name == "containers" or view["class"] != "TimeSeries":
                continue
            got = {u[p] for p in view["contents"]}
            assert got == {name.split("[")[1].split("]")[0]}, name
    u = units(lane_change[0])
    assert u["/vehicle/a_y"] == "m/s^2" == normal_unit("m/s2")
    assert (u["/driver/estimate/p_0"], u["/driver/estimate/F_w"], u["/driver/estimate/delta_sw"]) == ("m", "N", "rad")


def test_estimates_only_against_comparable_truth(pitch):
    path, run, result, _ = pitch
    bp = blueprint(path)
    series = read_scalar_series(path)
    ft, x, e = (result[n] for n in ("driver.estimate/f_t", "driver.estimate/x", "driver.raw/e"))
    np.testing.assert_allclose(series["/derived/e_hat"].values, ft - x, atol=1e-15)
    np.testing.assert_allclose(series["/derived/e_hat_minus_e"].values, ft - x - e, atol=1e-15)
    assert bp["error: estimate vs truth [rad]"]["contents"] == [
        "/driver/percept/raw/e", "/derived/e_hat", "/derived/e_hat_minus_e"]
    split = next(n for n in bp if n.startswith("target and pitch, estimated [rad] -- not separately observable"))
    assert set(bp[split]["contents"]) == {"/task/f_t", "/driver/estimate/f_t", "/vehicle/theta", "/driver/estimate/x"}
    # noise off: one percept stage (delayed == noisy)
    assert bp["visual: error e [rad]"]["contents"] == ["/driver/percept/raw/e", "/driver/percept/delayed/e"]


def test_run_document_has_summary_units_meanings_and_versions_once(pitch, lane_change):
    text = latest_meta(pitch[0])
    assert text.count("# Pitch tracking") == 1 and text.count("## versions") == 1
    assert text.count("fmu-driver") + text.count("fmu_driver ") >= 1 and text.count("rerun-sdk") == 1
    rms = pitch[3]["rms_tracking_error_rad"]
    assert f"| rms tracking error (last 5 s) | {float(f'{rms:.6g}')} | rad |" in text
    assert "- **dt:** 0.01 s -- Model step of the driver" in text
    assert "| `tau_vi` | 0.19 | s | Visual delay" in text
    text = latest_meta(lane_change[0])
    assert "**PASS**: the car's footprint inside the lanes all the way (ISO 3888-1)" in text
    assert "| min cone clearance |" in text and "| m |" in text
    assert "| `/vehicle/a_y` | m/s^2 |" in text


def test_top_and_side_views_bounded_with_lanes_scale_and_growing_path(lane_change):
    path, run, result, _ = lane_change
    chunks = list(RrdReader(path).stream().to_chunks())
    entities = {c.entity_path for c in chunks}
    assert {"/top/path", "/top/lanes", "/top/cones", "/top/scale", "/top/trajectory", "/top/vehicle",
            "/side/lanes", "/side/cones", "/side/trajectory", "/side/vehicle", "/side/scale"} <= entities
    steps = [s for c in chunks if c.entity_path == "/side/trajectory" and not c.is_static
             for s in c.to_record_batch().column("step").to_pylist()]
    assert steps == list(range(len(result.time)))  # one segment per step: the path grows with the cursor
    bp = blueprint(path)
    assert bp["top view (to scale; up is +y, ISO 8855 left)"]["class"] == "2D"
    assert bp["lateral position against distance (lateral x5)"]["class"] == "2D"
    assert "/vehicle/x" not in {p for v in bp.values() if isinstance(v, dict) for p in v["contents"]}


@pytest.mark.parametrize("lo, hi", [(-0.04, 0.04), (-0.075, 0.08), (-0.15, 0.14), (-3.3, 3.4), (-7.8, 7.7),
                                    (-0.38, 0.39), (-1.1, 1.05), (-0.27, 0.28), (0.0, 1e-3), (0.0, 0.0),
                                    (5.0, 5.0), (250.0, 265.0), (-6e-5, 2e-5)])
@pytest.mark.parametrize("rows", [1, 2, 3, 4])
def test_value_axes_get_three_labelled_ticks(lo, hi, rows):
    """Issue 17: plots showed a single "0" tick. rerun labels ticks at multiples of one power of
    ten, only LABEL_SPACING points apart: the axis holds the data and >= 3 such labels."""
    from fmu_driver.record.blueprint import LABEL_SPACING, plot_height, readable_range

    height = plot_height(rows)
    a, b = readable_range(lo, hi, height)
    assert a <= lo and b >= hi and a < b
    labelled = []
    for k in range(-8, 4):
        s = 10.0 ** k
        if height * s / (b - a) > LABEL_SPACING:  # the finest labelled step
            labelled = [j for j in range(int(np.ceil(a / s - 1e-9)), int(np.floor(b / s + 1e-9)) + 1)]
            break
    assert len(labelled) >= 3, (a, b, height)
    # not flattened more than the power-of-ten steps force: a span just over height/LABEL_SPACING
    # steps of s widens to 2 steps of 10 s (plus margins)
    assert (b - a) <= max(2.5, 24 * LABEL_SPACING / height) * max(hi - lo, 0.2 * abs(hi) or 2.0)


def test_long_tabs_in_two_columns_short_runs_stacked():
    """Four plots or more of a run of 30 s or longer in two columns (taller value axes); a short run
    stacked (its time axis needs the full width)."""
    import rerun.blueprint as rrb

    from fmu_driver.record.blueprint import _tab
    from fmu_driver.record.layout import Series, View

    views = [View(f"p{i}", "m", (Series(f"/a/{i}", "a"),)) for i in range(4)]
    assert isinstance(_tab("task", views, 90.0, {f"/a/{i}": (-1.0, 1.0) for i in range(4)}), rrb.Grid)
    assert isinstance(_tab("task", views, 12.0, None), rrb.Vertical)
    assert isinstance(_tab("task", views[:3], 90.0, None), rrb.Vertical)


@pytest.mark.parametrize("in_process", [False, True])
def test_fmu_driver_run_puts_the_summary_into_the_recording(tmp_path, in_process):
    """The run command (supervised or in-process) logs the summary it writes to summary.json into
    the recording's run document before the file gets its final name."""
    import json

    from fmu_driver.cli import main

    out = tmp_path / "out"
    args = ["run", str(ROOT / "scenarios" / "pitch_tracking.toml"), "--out", str(out), "--duration", "3"]
    assert main(args + (["--in-process"] if in_process else [])) == 0
    summary = json.loads((out / "summary.json").read_text())
    text = latest_meta(out / "run.rrd")
    rms = summary["rms_tracking_error_rad"]
    assert f"| {float(f'{rms:.6g}')} | rad |" in text
    assert not list(out.glob(".*partial"))


def test_every_signal_recorded_undrawn_ones_bundled(lane_change):
    """Issue 17, cost: the signals no plot draws (126 of the lane change's percept taps and
    states) are the instances of one entity per parent path; every signal reads back exactly."""
    path, run, result, _ = lane_change
    series = read_scalar_series(path)
    derived = {d.path for d in run.info.layout.derived}
    assert set(series) == {s.path for s in result.signals} | derived
    for j, s in enumerate(result.signals):
        np.testing.assert_array_equal(series[s.path].values, result.values[:, j])
        np.testing.assert_array_equal(series[s.path].step, result.step)
    scalars = {c.entity_path for c in RrdReader(path).stream().to_chunks()
               if not c.is_static and "Scalars:scalars" in c.to_record_batch().schema.names}
    drawn = run.info.layout.paths
    assert drawn <= scalars  # every drawn line is its own entity, as the blueprint names it
    assert "/driver/percept/sensed" in scalars and "/driver/percept/sensed/e_3" not in scalars
    assert len(scalars) <= len(drawn) + 12 < len(series) / 4


def test_layout_names_and_colours_recorded_overrides_only_where_a_plot_differs(lane_change):
    from fmu_driver.record.blueprint import plot_view
    from fmu_driver.record.layout import Series, View

    path, run, _, _ = lane_change
    names, colors = {}, {}
    for c in RrdReader(path).stream().to_chunks():
        if c.is_static:
            b = c.to_record_batch()
            for n in _column(b, "SeriesLines:names"):
                names[c.entity_path] = n
            for n in _column(b, "SeriesLines:colors"):
                colors[c.entity_path] = n
    styles = run.info.layout.styles()
    for p, (name, color) in styles.items():
        assert names[p] == [name]
        if color is not None:
            assert colors[p] == [(color[0] << 24) | (color[1] << 16) | (color[2] << 8) | 0xFF]
    assert names["/driver/percept/sensed"][3] == "e_3 [m]"
    view = View("v", "m", (Series("/a", "a", (1, 2, 3)), Series("/b", "b (true)")))
    assert set(plot_view(view).visualizer_overrides) == {"/a", "/b"}
    assert set(plot_view(view, styles={"/a": ("a", (1, 2, 3)), "/b": ("b", None)}).visualizer_overrides) == {"/b"}
