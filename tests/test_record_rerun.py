"""RerunSink: real recordings written and read back with rerun.chunk.RrdReader."""

from __future__ import annotations

import logging
import os
import socket
import subprocess
import sys
import textwrap

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from fmu_driver.record import RerunSink, RunInfo, Signal, read_scalar_series, series_name

DT = 0.01
SIGNALS = [
    Signal("/task/target/y", "m", "target lateral position"),
    Signal("/task/forcing/gust", "N", "crosswind force"),
    Signal("/vehicle/x", "m", "x"),
    Signal("/vehicle/y", "m", "y"),
    Signal("/vehicle/psi", "rad", "yaw angle"),
    Signal("/driver/percept/raw/e", "m", "lateral error, sensed"),
    Signal("/driver/percept/delayed/e", "m", "after visual delay"),
    Signal("/driver/percept/noisy/e", "m", "after noise"),
    Signal("/driver/estimate/psi", "rad", "Kalman estimate", truth="/vehicle/psi"),
    Signal("/driver/control/command", "rad", "LQR command"),
    Signal("/driver/control/output", "rad", "steering angle"),
    Signal("/driver/cost/total", "", "running cost"),
]
POSE = ("/vehicle/x", "/vehicle/y", "/vehicle/psi")
BLOCKS = [7, 1, 13, 29, 5, 40, 3]  # with chunk_steps=11: sends of 21, 29, 45 rows, 3 at close
CHUNK_ROWS = [21, 29, 45, 3]


def make_run(n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Steps, times and values with full float64 mantissas; x, y, psi a plausible drive."""
    rng = np.random.default_rng(seed)
    step = np.arange(n, dtype=np.int64)
    time = step * DT
    values = rng.standard_normal((n, len(SIGNALS)))
    values[:, 2] = 22.2 * time + 1e-3 * values[:, 2]
    values[:, 3] = 1.7 * np.sin(0.8 * time) + 1e-3 * values[:, 3]
    values[:, 4] = 0.3 * np.cos(0.8 * time) + 1e-3 * values[:, 4]
    return step, time, values


def driving_info() -> RunInfo:
    return RunInfo(
        scenario_file="scenarios/lane_change.toml",
        title="double lane change",
        metadata={"seed": 42, "driver": {"tau_vi": 0.15, "q_delta": 0.1}},
        geometry={
            "path": np.column_stack([np.linspace(0.0, 120.0, 61), 1.5 * np.tanh(np.linspace(-3, 3, 61))]),
            "cones": np.array([[0.0, 0.9], [0.0, -0.9], [13.5, 0.9], [13.5, -0.9], [30.0, 4.3]]),
            "vehicle_size": (4.2, 1.75),
            "lanes": [np.array([[0.0, 2.0], [120.0, 2.0]]), np.array([[0.0, -2.0], [120.0, -2.0]])],
        },
        pose=POSE,
    )


def record(path, blocks=BLOCKS, *, info=None, status="ok", **kwargs):
    step, time, values = make_run(sum(blocks))
    sink = RerunSink(path, chunk_steps=11, **kwargs)
    sink.open(info or driving_info(), SIGNALS)
    k = 0
    for n in blocks:
        sink.write(step[k : k + n], time[k : k + n], values[k : k + n])
        k += n
    sink.close(status)
    return step, time, values


def entity_chunks(path, entity, *, static=None, store=None):
    out = []
    for c in RrdReader(path).stream(store=store).to_chunks():
        if c.entity_path == entity and (static is None or c.is_static == static):
            out.append(c.to_record_batch())
    return out


def column(batches, name):
    return [row for b in batches if name in b.schema.names for row in b.column(name).to_pylist()]


def latest_static(path, entity, name):
    """The value a viewer shows for a static component: the row with the newest RowId."""
    rows = [
        (row_id, value)
        for b in entity_chunks(path, entity, static=True)
        if name in b.schema.names
        for row_id, value in zip(b.column("rerun.controls.RowId").to_pylist(), b.column(name).to_pylist())
    ]
    return max(rows)[1]


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "run.rrd"
    step, time, values = record(path)
    return path, step, time, values


def test_every_series_round_trips_on_both_timelines(recording):
    path, step, time, values = recording
    series = read_scalar_series(path)
    assert set(series) == {s.path for s in SIGNALS}
    for j, s in enumerate(SIGNALS):
        got = series[s.path]
        np.testing.assert_array_equal(got.step, step)
        assert np.max(np.abs(got.values - values[:, j])) <= 1e-12
        # sim_time is a duration timeline: int64 ns, rounded (not truncated) from seconds
        np.testing.assert_array_equal(got.time_ns, np.rint(time * 1e9).astype(np.int64))
        assert np.max(np.abs(got.time - time)) <= 0.5e-9


def test_one_chunk_per_entity_per_send(recording):
    path = recording[0]
    batches = entity_chunks(path, "/vehicle/psi", static=False)
    assert [b.num_rows for b in batches] == CHUNK_ROWS
    for b in batches:
        assert {"step", "sim_time", "Scalars:scalars"} <= set(b.schema.names)
        assert pa.types.is_duration(b.schema.field("sim_time").type)


def test_every_series_has_name_and_unit(recording):
    path = recording[0]
    for s in SIGNALS:
        static = entity_chunks(path, s.path, static=True)
        assert column(static, "SeriesLines:names") == [[series_name(s)]]
        assert column(static, "unit") == [[s.unit]]
        assert column(static, "description") == [[s.description]]
    assert series_name(SIGNALS[6]) == "percept/delayed/e [m]"
    assert series_name(SIGNALS[11]) == "cost/total"


def blueprint_views(path):
    """{display name: (view class, origin, content queries)} of the recording's blueprint."""
    reader = RrdReader(path)
    (bp,) = reader.blueprints()
    views, contents = {}, {}
    for c in reader.stream(store=bp).to_chunks():
        b = c.to_record_batch()
        if c.entity_path.endswith("/ViewContents"):
            contents[c.entity_path.removesuffix("/ViewContents")] = column([b], "ViewContents:query")[-1]
        elif "ViewBlueprint:class_identifier" in b.schema.names:
            views[c.entity_path] = (
                column([b], "ViewBlueprint:display_name")[-1][0],
                column([b], "ViewBlueprint:class_identifier")[-1][0],
                column([b], "ViewBlueprint:space_origin")[-1][0],
            )
    return {name: (cls, origin, contents.get(e, [])) for e, (name, cls, origin) in views.items()}


def test_blueprint_groups_panels_by_meaning(recording):
    views = blueprint_views(recording[0])
    assert views["top view"][:2] == ("2D", "/top")
    assert views["run"][:2] == ("TextDocument", "/meta")
    assert views["forcing and response"] == (
        "TimeSeries",
        "/",
        ["+ /task/target/y", "+ /task/forcing/gust", "+ /vehicle/x", "+ /vehicle/y", "+ /vehicle/psi"],
    )
    # one percept channel: its three stages side by side; the estimate beside its truth
    assert views["percepts: e"][2] == [f"+ /driver/percept/{k}/e" for k in ("raw", "delayed", "noisy")]
    assert views["estimates vs truth: psi"][2] == ["+ /driver/estimate/psi", "+ /vehicle/psi"]
    assert views["control"][2] == ["+ /driver/control/command", "+ /driver/control/output"]
    assert views["cost"][2] == ["+ /driver/cost/total"]


def strips(batches):
    return [np.array(row, dtype=np.float32) for row in column(batches, "LineStrips2D:strips")]


def test_top_view_holds_path_cones_trajectory_and_pose(recording):
    path, step, time, values = recording
    geometry = driving_info().geometry
    flip = np.array([1.0, -1.0])  # rerun's 2-D views put +Y down: the top view stores (x, -y)

    (road,) = strips(entity_chunks(path, "/top/path", static=True))
    np.testing.assert_array_equal(road[0], (geometry["path"] * flip).astype(np.float32))
    lanes = strips(entity_chunks(path, "/top/lanes", static=True))[0]
    assert len(lanes) == 2
    for got, want in zip(lanes, geometry["lanes"]):
        np.testing.assert_array_equal(got, (want * flip).astype(np.float32))
    cones = np.array(column(entity_chunks(path, "/top/cones", static=True), "Points2D:positions")[0])
    np.testing.assert_array_equal(cones, (geometry["cones"] * flip).astype(np.float32))

    x, y, psi = values[:, 2], values[:, 3], values[:, 4]
    trajectory = entity_chunks(path, "/top/trajectory", static=False)
    # one segment per step, from the step before (issue 17: the blueprint shows them up to the
    # time cursor, so the driven path grows as the cursor moves; was one growing strip per chunk)
    assert column(trajectory, "step") == list(step)
    segments = np.array([s[0] for s in strips(trajectory)])  # (n, 2, 2)
    np.testing.assert_array_equal(segments[:, 1], np.column_stack([x, -y]).astype(np.float32))
    np.testing.assert_array_equal(segments[1:, 0], segments[:-1, 1])

    vehicle = entity_chunks(path, "/top/vehicle", static=False)
    assert column(vehicle, "step") == list(step)
    boxes = np.array([s[0] for s in strips(vehicle)])  # (n, 8, 2): box outline with a heading tick
    length = 4.2
    centre = 0.5 * (boxes[:, 0] + boxes[:, 2])  # rear-left and front-right corners
    np.testing.assert_allclose(centre, np.column_stack([x, -y]), atol=1e-4)
    nose = boxes[:, 4] - centre  # tick tip, 0.75 L ahead of the centre along the heading
    np.testing.assert_allclose(nose, 0.75 * length * np.column_stack([np.cos(psi), -np.sin(psi)]), atol=1e-4)
    width = np.linalg.norm(boxes[:, 0] - boxes[:, 1], axis=1)
    np.testing.assert_allclose(width, 1.75, atol=1e-5)


def test_metadata_text(recording):
    text = latest_static(recording[0], "/meta", "TextDocument:text")[0]
    for needle in ("# double lane change", "scenarios/lane_change.toml", "**status:** ok", "**seed:** 42",
                   "`tau_vi`", "0.15", "rerun-sdk", "`/driver/estimate/psi`"):
        assert needle in text


def test_failure_leaves_a_readable_recording_up_to_the_failure(tmp_path):
    path = tmp_path / "run.rrd"
    step, time, values = record(path, blocks=[7, 1, 13, 4], status="error: FMU 'car' doStep returned Error at t=0.25 s")
    series = read_scalar_series(path)
    np.testing.assert_array_equal(series["/driver/control/output"].step, step)
    np.testing.assert_array_equal(series["/driver/control/output"].values, values[:, 10])
    meta = latest_static(path, "/meta", "TextDocument:text")[0]
    assert "**status:** error: FMU 'car' doStep returned Error at t=0.25 s" in meta
    event = entity_chunks(path, "/meta/status", static=False)
    assert column(event, "TextLog:text") == [["error: FMU 'car' doStep returned Error at t=0.25 s"]]
    assert column(event, "step") == [24]


def test_hard_crash_keeps_the_chunks_already_sent(tmp_path):
    """A process killed mid-run (e.g. an FMU crashing the interpreter) leaves a readable .rrd."""
    path = tmp_path / "run.rrd"
    script = textwrap.dedent(
        f"""
        import os, numpy as np
        from fmu_driver.record import RerunSink, RunInfo, Signal
        sink = RerunSink({str(path)!r}, chunk_steps=10, sync_every=0)
        sink.open(RunInfo(), [Signal("/vehicle/theta", "rad")])
        for k in range(3):
            st = np.arange(10 * k, 10 * k + 10)
            sink.write(st, st * 0.01, np.sin(st)[:, None])
        sink.write(np.array([30]), np.array([0.3]), np.array([[9.0]]))  # buffered, not yet sent
        os._exit(1)
        """
    )
    assert subprocess.run([sys.executable, "-c", script], timeout=60).returncode == 1
    with pytest.warns(Warning, match="no footer"):
        series = read_scalar_series(path)
    np.testing.assert_array_equal(series["/vehicle/theta"].step, np.arange(30))
    np.testing.assert_array_equal(series["/vehicle/theta"].values, np.sin(np.arange(30)))


def closed_loopback_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_viewer_warns_once_and_the_file_records_everything(tmp_path, caplog):
    path = tmp_path / "run.rrd"
    url = f"rerun+http://127.0.0.1:{closed_loopback_port()}/proxy"
    with caplog.at_level(logging.WARNING, logger="fmu_driver.record"):
        step, _, values = record(path, connect_url=url)
    warnings = [r for r in caplog.records if r.levelno >= logging.WARNING]
    assert len(warnings) == 1 and url in warnings[0].getMessage() and "file only" in warnings[0].getMessage()
    series = read_scalar_series(path)
    for j, s in enumerate(SIGNALS):
        np.testing.assert_array_equal(series[s.path].values, values[:, j])


def test_no_file_and_no_viewer_is_a_warned_no_op(tmp_path, caplog):
    url = f"rerun+http://127.0.0.1:{closed_loopback_port()}/proxy"
    with caplog.at_level(logging.WARNING, logger="fmu_driver.record"):
        record(None, connect_url=url)
    assert len(caplog.records) == 1
    assert not list(tmp_path.iterdir())


def test_spawn_without_viewer_on_path_warns_and_records(tmp_path, caplog, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with caplog.at_level(logging.WARNING, logger="fmu_driver.record"):
        _, _, values = record(tmp_path / "run.rrd", spawn=True)
    assert len(caplog.records) == 1 and "no viewer spawned" in caplog.records[0].getMessage()
    assert read_scalar_series(tmp_path / "run.rrd")["/vehicle/y"].values.tolist() == values[:, 3].tolist()


def test_non_driving_run_has_no_top_view(tmp_path):
    path = tmp_path / "run.rrd"
    record(path, info=RunInfo(title="pitch tracking", metadata={"condition": "PV"}))
    assert not any(c.entity_path.startswith("/top") for c in RrdReader(path).stream().to_chunks())
    views = blueprint_views(path)
    assert "top view" not in views and "forcing and response" in views


@pytest.mark.parametrize(
    ("signals", "info", "match"),
    [
        ([Signal("vehicle/x")], RunInfo(), "absolute entity path"),
        ([Signal("/vehicle/x"), Signal("/vehicle/x")], RunInfo(), "given twice"),
        ([Signal("/top/car")], RunInfo(), "reserved"),
        ([Signal("/vehicle/x")], RunInfo(pose=("/vehicle/x", "/vehicle/y", "/vehicle/psi")), r"\['/vehicle/y', '/vehicle/psi'\]"),
    ],
)
def test_bad_signal_lists_name_the_offender(tmp_path, signals, info, match):
    with pytest.raises(ValueError, match=match):
        RerunSink(tmp_path / "run.rrd").open(info, signals)


def test_bad_block_shape_is_one_clear_line(tmp_path):
    sink = RerunSink(tmp_path / "run.rrd")
    sink.open(RunInfo(), SIGNALS[:2])
    with pytest.raises(ValueError, match=r"values \(n, 2\)"):
        sink.write(np.arange(3), np.arange(3) * DT, np.zeros((3, 3)))
    sink.close()
    sink.close()  # idempotent
    assert os.path.getsize(tmp_path / "run.rrd") > 0


def test_caller_may_reuse_its_block_buffer(tmp_path):
    sink = RerunSink(tmp_path / "run.rrd", chunk_steps=100)
    sink.open(RunInfo(), SIGNALS[:1])
    buf = np.empty((4, 1))
    for k in range(3):
        buf[:] = k
        sink.write(np.arange(4 * k, 4 * k + 4), np.arange(4 * k, 4 * k + 4) * DT, buf)
    sink.close()
    got = read_scalar_series(tmp_path / "run.rrd")[SIGNALS[0].path].values
    np.testing.assert_array_equal(got, np.repeat([0.0, 1.0, 2.0], 4))


def test_live_viewer_and_file_together(tmp_path, caplog):
    """A reachable gRPC endpoint (rerun's own proxy server on loopback, as a viewer hosts it)."""
    import uuid

    import rerun as rr

    server = rr.RecordingStream("fmu-driver-test-server", recording_id=uuid.uuid4())
    url = server.serve_grpc(grpc_port=closed_loopback_port())
    try:
        with caplog.at_level(logging.WARNING, logger="fmu_driver.record"):
            sink = RerunSink(tmp_path / "run.rrd", connect_url=url, chunk_steps=11)
            sink.open(driving_info(), SIGNALS)
            step, time, values = make_run(30)
            sink.write(step, time, values)
            sink.close()
        assert sink.viewer_url == url and not caplog.records
        np.testing.assert_array_equal(read_scalar_series(tmp_path / "run.rrd")["/vehicle/x"].values, values[:, 2])
    finally:
        server.disconnect()


def test_recording_equals_the_results_file(tmp_path):
    """Both sinks fed the same blocks, as the master does: every series equals the results column."""
    from fmu_driver.record import ResultsSink, read_results

    step, time, values = make_run(sum(BLOCKS))
    sinks = [RerunSink(tmp_path / "run.rrd", chunk_steps=11), ResultsSink(tmp_path / "results.parquet", row_group_rows=16)]
    for s in sinks:
        s.open(driving_info(), SIGNALS)
    k = 0
    for n in BLOCKS:
        for s in sinks:
            s.write(step[k : k + n], time[k : k + n], values[k : k + n])
        k += n
    for s in sinks:
        s.close("ok")
    table, series = read_results(tmp_path / "results.parquet"), read_scalar_series(tmp_path / "run.rrd")
    for s in SIGNALS:
        np.testing.assert_array_equal(series[s.path].step, table["step"])
        assert np.max(np.abs(series[s.path].time - table["time"])) <= 0.5e-9
        assert np.max(np.abs(series[s.path].values - table[s.path])) <= 1e-12


def test_a_run_shorter_than_two_chunks_is_one_chunk(tmp_path):
    """With the run's length in its metadata, the steps left after a chunk that are fewer than a
    chunk go out with it: 32 steps at chunk_steps=11 are chunks of 11 and 21 (were 11, 11, 10)."""
    info = driving_info()
    info.metadata.update(duration=32 * DT, step=DT)
    record(tmp_path / "run.rrd", [7, 1, 13, 11], info=info)
    assert [b.num_rows for b in entity_chunks(tmp_path / "run.rrd", "/vehicle/psi", static=False)] == [21, 11]


def test_fmu_variable_names_with_blanks_backslashes_and_brackets_read_back_as_named(tmp_path, capfd):
    """rerun's own parse of such paths warned on every run and dropped backslashes (``q\\z`` and ``qz``
    became one entity); the sink escapes every part and reads back under the signal names."""
    names = ["/vehicle/q\\z", "/vehicle/qz", "/vehicle/a b", "/vehicle/car.body.r[2]", "/vehicle/ü x", "/vehicle/der(x)"]
    signals = [Signal(n, "m", "hostile name") for n in names]
    n = 30
    step = np.arange(n, dtype=np.int64)
    values = np.random.default_rng(3).standard_normal((n, len(names)))
    path = tmp_path / "run.rrd"
    sink = RerunSink(path)
    sink.open(RunInfo(title="foreign names"), signals)
    sink.write(step, step * DT, values)
    sink.close("ok")
    back = read_scalar_series(path)
    assert sorted(back) == sorted(names)
    for j, name in enumerate(names):
        np.testing.assert_array_equal(back[name].values, values[:, j])
    queries = blueprint_views(path)["forcing and response"][2]
    assert "+ /vehicle/q\\\\z" in queries and "+ /vehicle/a\\ b" in queries and len(queries) == len(names)
    assert "WARN" not in capfd.readouterr().err


@pytest.mark.parametrize("path, refused", [("/top", True), ("/top/car", True), ("/meta/x", True),
                                           ("/topx/a", False), ("/vehicle/top", False), ("/metadata", False)])
def test_the_sinks_own_roots_are_refused_as_signal_paths(path, refused):
    from fmu_driver.record.sink import check_signals

    if refused:
        with pytest.raises(ValueError, match="reserved for the sinks"):
            check_signals([Signal(path)])
    else:
        check_signals([Signal(path)])


def test_a_file_size_limit_mid_recording_is_an_oserror_and_close_returns(tmp_path):
    """The file writer dies at RLIMIT_FSIZE (a full disk): a write or close raises OSError naming the
    file writer, and close returns. A non-blocking flush in flight as the writer died had left every
    later flush timing out (reported as a viewer failure) and disconnect hanging, 4-6 times in 8."""
    child = textwrap.dedent(f"""
        import faulthandler, resource, signal, numpy as np
        from fmu_driver.record import RerunSink, RunInfo, Signal
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (20000, 20000))
        signals = [Signal(f"/vehicle/s{{i}}") for i in range(40)]
        info = RunInfo(title="t", metadata={{"duration": 100.0, "step": 0.01}})
        for attempt in range(4):
            faulthandler.dump_traceback_later(20, exit=True)
            sink = RerunSink({str(tmp_path)!r} + f"/{{attempt}}.rrd", chunk_steps=100)
            try:
                sink.open(info, signals)
                for k in range(100):
                    sink.write(np.arange(k * 100, k * 100 + 100), np.arange(100) * 0.01, np.random.rand(100, 40))
                sink.close()
                print("no error")
            except OSError as err:
                sink.close("failed")
                print("OSError", err)
            faulthandler.cancel_dump_traceback_later()
    """)
    r = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = r.stdout.splitlines()
    assert len(lines) == 4 and all(line.startswith("OSError the recording's file writer stopped") for line in lines), r.stdout
    assert "viewer" not in r.stderr, r.stderr
