"""ResultsSink: Parquet results written block by block, read back exactly."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from fmu_driver.errors import DataError
from fmu_driver.record import ResultsSink, RunInfo, Signal, read_results, results_metadata

SIGNALS = [
    Signal("/task/forcing/fd", "rad", "pitch disturbance", "forcing"),
    Signal("/vehicle/theta", "rad", "pitch attitude", "response"),
    Signal("/driver/control/output", "rad", "stick output", "control"),
]
INFO = RunInfo("scenarios/pitch.toml", "pitch tracking", {"seed": 7, "K": np.array([1.0, 2.0])})


def blocks(sizes, seed=3):
    rng = np.random.default_rng(seed)
    k = 0
    for n in sizes:
        step = np.arange(k, k + n)
        yield step, step * 0.01, rng.standard_normal((n, len(SIGNALS)))
        k += n


def write(path, sizes, status="ok", row_group_rows=10):
    sink = ResultsSink(path, row_group_rows=row_group_rows)
    sink.open(INFO, SIGNALS)
    written = list(blocks(sizes))
    for b in written:
        sink.write(*b)
    sink.close(status)
    return written


def test_round_trip_is_exact(tmp_path):
    path = tmp_path / "results.parquet"
    written = write(path, [5, 1, 17, 8])
    data = read_results(path)
    assert list(data) == ["step", "time"] + [s.path for s in SIGNALS]
    np.testing.assert_array_equal(data["step"], np.concatenate([b[0] for b in written]))
    np.testing.assert_array_equal(data["time"], np.concatenate([b[1] for b in written]))
    values = np.concatenate([b[2] for b in written])
    for j, s in enumerate(SIGNALS):
        np.testing.assert_array_equal(data[s.path], values[:, j])
    assert data["step"].dtype == np.int64 and data["time"].dtype == np.float64
    # blocks of 5, 1, 17, 8 with row_group_rows=10: groups of 23 and 8 rows
    meta = pq.ParquetFile(path).metadata
    assert [meta.row_group(i).num_rows for i in range(meta.num_row_groups)] == [23, 8]
    assert not (tmp_path / "results.parquet.partial").exists()


def test_units_descriptions_and_run_info_in_the_schema(tmp_path):
    path = tmp_path / "results.parquet"
    write(path, [3])
    schema = pq.read_schema(path)
    field = schema.field("/vehicle/theta")
    assert field.metadata == {b"unit": b"rad", b"description": b"pitch attitude", b"group": b"response"}
    assert schema.field("time").metadata == {b"unit": b"s"}
    meta = results_metadata(path)
    assert meta["status"] == "ok"
    assert meta["signals"][2]["path"] == "/driver/control/output" and meta["signals"][2]["unit"] == "rad"
    assert meta["run"]["scenario_file"] == "scenarios/pitch.toml"
    assert meta["run"]["metadata"] == {"seed": 7, "K": [1.0, 2.0]}
    assert "pyarrow" in meta["run"]["versions"]


def test_partial_file_while_running_then_renamed(tmp_path):
    path = tmp_path / "out" / "results.parquet"
    sink = ResultsSink(path)
    sink.open(INFO, SIGNALS)
    sink.write(*next(blocks([4])))
    assert (path.parent / "results.parquet.partial").exists() and not path.exists()
    sink.close()
    sink.close()  # idempotent
    assert path.exists() and not (path.parent / "results.parquet.partial").exists()


def test_failure_leaves_a_valid_file_with_the_rows_so_far(tmp_path):
    path = tmp_path / "results.parquet"
    status = "error: FMU 'aircraft' doStep returned Discard at t=0.120 s"
    written = write(path, [6, 6], status=status)
    data = read_results(path)
    np.testing.assert_array_equal(data["/vehicle/theta"], np.concatenate([b[2][:, 1] for b in written]))
    assert results_metadata(path)["status"] == status
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.parquet"]


def test_run_without_rows_is_a_valid_empty_table(tmp_path):
    path = tmp_path / "results.parquet"
    write(path, [], status="error: interrupted")
    data = read_results(path)
    assert all(len(v) == 0 for v in data.values()) and len(data) == 5


def test_missing_file_names_the_leftover_partial(tmp_path):
    path = tmp_path / "results.parquet"
    sink = ResultsSink(path)
    sink.open(INFO, SIGNALS)  # never closed: as after a killed process
    with pytest.raises(DataError, match=r"results.parquet: no such results file \(only results.parquet.partial"):
        read_results(path)
    sink.close()


def test_not_parquet_is_one_clear_line(tmp_path):
    bad = tmp_path / "results.parquet"
    bad.write_text("step,time\n")
    with pytest.raises(DataError, match="not a readable Parquet results file"):
        read_results(bad)


def test_bad_block_and_write_after_close(tmp_path):
    sink = ResultsSink(tmp_path / "r.parquet")
    sink.open(INFO, SIGNALS)
    with pytest.raises(ValueError, match=r"values \(n, 3\)"):
        sink.write(np.arange(2), np.zeros(2), np.zeros((2, 2)))
    sink.close()
    with pytest.raises(RuntimeError, match="before open"):
        sink.write(np.arange(2), np.zeros(2), np.zeros((2, 3)))


def test_caller_may_reuse_its_block_buffer(tmp_path):
    path = tmp_path / "results.parquet"
    sink = ResultsSink(path, row_group_rows=100)
    sink.open(INFO, SIGNALS)
    buf = np.empty((4, 3))
    for k in range(3):
        buf[:] = k
        sink.write(np.arange(4 * k, 4 * k + 4), np.zeros(4), buf)
    sink.close()
    np.testing.assert_array_equal(read_results(path)["/vehicle/theta"], np.repeat([0.0, 1.0, 2.0], 4))
