"""The static content kept as chunks (fmu_driver.record.static_chunks) is what rerun's own API records.

A recording's blueprint, sent as kept chunks (structure at open, value axes at close), is compared
with rerun's ``send_blueprint`` of the same task blueprint built with the recorded ranges, entity by
entity and component by component, as read back from the two files; a second recording of the same
structure (chunks reused) is compared with the first; entities logged through the Collector are
compared with the same entities logged by ``RecordingStream.log``.
"""

from __future__ import annotations

import re
import uuid
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from fmu_driver.record import read_scalar_series, static_chunks, top_view
from fmu_driver.record.blueprint import task_blueprint
from fmu_driver.record.rerun_sink import APP_ID, RerunSink
from fmu_driver.record.static_chunks import Collector, value_key
from fmu_driver.scenario import build, load

ROOT = Path(__file__).resolve().parents[1]
_UUID = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")
_SKIP = {"rerun.controls.RowId", "log_time", "blueprint"}


def store_content(path: Path, kind: str) -> dict[tuple[str, str], object]:
    """Latest value of every (entity, component) of the file's one store of ``kind``, with the
    component's archetype and type.

    Visualizer ids (drawn at random by rerun for each blueprint built) are replaced by ``V`` in
    entity paths, and the ``ActiveVisualizers`` lists by their lengths.
    """
    reader = RrdReader(path)
    (store,) = reader.blueprints() if kind == "blueprint" else reader.recordings()
    latest: dict[tuple[str, str], tuple[tuple, object]] = {}
    for c in reader.stream(store=store).to_chunks():
        batch = c.to_record_batch()
        times = batch.column("blueprint").to_pylist() if "blueprint" in batch.schema.names else [0] * batch.num_rows
        rows = batch.column("rerun.controls.RowId").to_pylist()
        if c.entity_path == "/__properties":  # the recording's start time and name
            continue
        entity = re.sub(r"/visualizers/" + _UUID.pattern, "/visualizers/V", c.entity_path)
        for name in batch.schema.names:
            if name in _SKIP or name in ("step", "sim_time"):
                continue
            meta = batch.schema.field(name).metadata or {}
            described = tuple(meta.get(k, b"").decode() for k in (b"rerun:archetype", b"rerun:component_type"))
            for t, row, value in zip(times, rows, batch.column(name).to_pylist()):
                if name.startswith("ActiveVisualizers"):
                    value = len(value or [])
                value = (described, value)
                key = (entity, name)
                if c.is_static or kind == "blueprint":
                    if key not in latest or (t, row) > latest[key][0]:
                        latest[key] = ((t, row), value)
    return {k: v for k, (_, v) in latest.items()}


def _record(sc, out: Path) -> object:
    run = build(sc, progress=False)
    run.master().run(run.duration, sinks=[RerunSink(out, chunk_steps=sc.output["chunk"])])
    return run


@pytest.fixture(scope="module")
def iso(tmp_path_factory):
    """The ISO 3888-1 lane change recorded twice in one process (nothing kept before the first)."""
    static_chunks.forget()
    sc = load(ROOT / "scenarios" / "iso3888_linear.toml")
    d = tmp_path_factory.mktemp("iso")
    run = _record(sc, d / "first.rrd")
    _record(sc, d / "second.rrd")
    return run, d


def test_blueprint_is_what_rerun_itself_records(iso):
    run, d = iso
    info = run.info
    ranges = {p: (float(s.values.min()), float(s.values.max())) for p, s in read_scalar_series(d / "first.rrd").items()}
    reference = task_blueprint(info.layout, top_view=True, duration=run.duration,
                               top_bounds=top_view.manoeuvre_bounds(info.geometry),
                               side_bounds=top_view.manoeuvre_bounds(info.geometry, info.layout.side_view),
                               ranges=ranges)
    rec = rr.RecordingStream(APP_ID, recording_id=uuid.uuid4())
    rec.save(d / "reference.rrd")
    rec.send_blueprint(reference)
    rec.disconnect()
    got, want = store_content(d / "first.rrd", "blueprint"), store_content(d / "reference.rrd", "blueprint")
    assert len(want) > 120  # every view, container and property of the task layout
    assert got.keys() == want.keys()
    assert {k for k in want if got[k] != want[k]} == set()
    axes = {k: v for k, v in want.items() if k[1] == "ScalarAxis:range"}
    assert len(axes) >= 10  # the value axes fitted at close are among them


def test_a_kept_structure_records_the_same(iso):
    _, d = iso
    for kind in ("blueprint", "recording"):
        first, second = store_content(d / "first.rrd", kind), store_content(d / "second.rrd", kind)
        assert first == second, kind
    a, b = read_scalar_series(d / "first.rrd"), read_scalar_series(d / "second.rrd")
    assert a.keys() == b.keys() and all(np.array_equal(a[k].values, b[k].values) for k in a)


def test_collector_chunks_are_what_log_records(tmp_path):
    geometry = {"path": np.column_stack([np.linspace(0, 60, 7), np.zeros(7)]),
                "cones": np.array([[10.0, 1.0], [20.0, -1.0]]), "lanes": [np.array([[0.0, 2.0], [60.0, 2.0]])]}
    bounds, side = (0.0, 60.0, -5.0, 5.0), (0.0, 60.0, -20.0, 20.0)

    def draw(rec):
        top_view.log_geometry(rec, geometry, 4.0, bounds, side)
        top_view.log_pose_style(rec, 4.0)

    files = {}
    for name in ("logged", "collected"):
        rec = rr.RecordingStream(APP_ID, recording_id=uuid.uuid4())
        rec.save(tmp_path / f"{name}.rrd")
        if name == "logged":
            draw(rec)
        else:
            collector = Collector()
            draw(collector)
            rec.send_chunks(collector.chunks())
        rec.disconnect()
        files[name] = store_content(tmp_path / f"{name}.rrd", "recording")
    assert len(files["logged"]) >= 12
    assert files["collected"] == files["logged"]


def test_value_key_tells_apart_what_draws_differently():
    a = np.array([[0.0, 1.0], [2.0, 3.0]])
    b = a.copy()
    b[1, 1] = 3.0000001
    assert value_key({"cones": a}) == value_key({"cones": a.copy()})
    assert value_key({"cones": a}) != value_key({"cones": b})
    assert value_key({"cones": a}) != value_key({"cones": a.astype(np.float32)})
    assert value_key({"cones": a}) != value_key({"cones": a.reshape(1, 4)})
    assert value_key({"path": [a]}) != value_key({"path": (a,)})
    hash(value_key({"x": [a, {"y": b}], "size": (4.5, 1.8)}))


def test_kept_structures_are_bounded():
    static_chunks.forget()
    built = []
    for k in range(static_chunks.MAX_KEPT + 5):
        static_chunks.kept(("test", k), lambda k=k: built.append(k) or [])
    static_chunks.kept(("test", static_chunks.MAX_KEPT + 4), lambda: built.append("again") or [])
    assert "again" not in built and len(static_chunks._KEPT) == static_chunks.MAX_KEPT
    static_chunks.kept(("test", 0), lambda: built.append("rebuilt") or [])
    assert built[-1] == "rebuilt"  # the one built first went first
    static_chunks.forget()


def test_an_unhashable_structure_is_recorded_without_keeping(tmp_path):
    """A layout with lists in it (a caller's own RecordLayout) cannot be a key: built every time."""
    import dataclasses

    from fmu_driver.record import RunInfo, Signal

    sc = load(ROOT / "scenarios" / "pitch_tracking.toml")
    layout = build(sc, progress=False).info.layout
    tabs = [(title, list(views)) for title, views in layout.tabs]  # lists: unhashable
    odd = dataclasses.replace(layout, tabs=tabs)
    assert not static_chunks.hashable(odd)
    signals = [Signal(p) for p in sorted({s.path for _, vs in layout.tabs for v in vs for s in v.series})
               if not p.startswith("/derived/")]
    for k in range(2):
        sink = RerunSink(tmp_path / f"{k}.rrd")
        sink.open(RunInfo(title="odd", layout=odd, metadata={"duration": 0.02, "step": 0.01}), signals)
        sink.write(np.arange(2), np.arange(2) * 0.01, np.ones((2, len(signals))))
        sink.close()
        assert set(read_scalar_series(tmp_path / f"{k}.rrd")) >= {s.path for s in signals}
