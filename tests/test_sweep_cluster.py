"""Sweeps on a Dask distributed LocalCluster (processes) started here (issue 15).

The same 24-run sweep gives the same ``summary.parquet`` on the local pool and on the cluster;
resume skips completed runs; a failing run is recorded and the others complete; a worker
killed mid-sweep loses no completed row (the cluster reschedules its run, or a run that keeps
killing workers is recorded as failed); ``identify ... --scheduler`` gives the report it gives here.
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed", reason="Dask distributed is not installed "
                                  "(pip install 'fmu-driver[sweep]')")

import dask  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

from conftest import needs_data  # noqa: E402
from fmu_driver.datasets import data_dir  # noqa: E402
from fmu_driver.sweep import run_sweep  # noqa: E402
from test_sweep import SWEEP24, crash_sweep, faulty, write  # noqa: E402, F401 (fixture)

#: columns that differ between engines by nature: the wall time of each task, of each run
TIMES = ("wall_time_s", "run_time")


@pytest.fixture(scope="module")
def client():
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        with distributed.LocalCluster(processes=True, n_workers=2, threads_per_worker=1,
                                      dashboard_address=None, silence_logs=40) as cluster:
            with distributed.Client(cluster) as c:
                yield c


def table(out: Path) -> list[dict]:
    return pq.read_table(out / "summary.parquet").to_pylist()


def same_rows(a: list[dict], b: list[dict]) -> None:
    assert len(a) == len(b) and [r["id"] for r in a] == [r["id"] for r in b]
    for ra, rb in zip(a, b):
        assert ra.keys() == rb.keys()
        for k, va in ra.items():
            vb = rb[k]
            if k in TIMES:
                continue
            if isinstance(va, float):
                assert (math.isnan(va) and math.isnan(vb)) or abs(va - vb) <= 1e-12 * max(1.0, abs(va)), (k, va, vb)
            else:
                assert va == vb, (k, va, vb)


@pytest.fixture(scope="module")
def local24(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep24")
    f = write(folder, SWEEP24)
    result = run_sweep(f, folder / "local", workers=2)
    assert result.ran == 24 and result.failed == 0
    return f, table(folder / "local")


def test_the_local_pool_and_the_cluster_give_the_same_summary(local24, client, tmp_path):
    f, rows = local24
    result = run_sweep(f, tmp_path / "cluster", scheduler=client.scheduler.address)
    assert result.ran == 24 and result.engine.startswith("Dask cluster at tcp://")
    cluster_rows = table(tmp_path / "cluster")
    same_rows(rows, cluster_rows)
    assert all(r["status"] == "ok" and r["rms_path_error"] > 0 for r in cluster_rows)
    assert len({r["id"] for r in rows}) == 24


def test_resume_skips_completed_runs(local24, client, tmp_path):
    f, rows = local24
    out = tmp_path / "resume"
    first = run_sweep(f, out, scheduler=client)
    assert first.ran == 24
    again = run_sweep(f, out, scheduler=client)
    assert (again.ran, again.skipped) == (0, 24)
    gone = sorted((out / "runs").glob("*.json"))[:3]
    for p in gone:
        p.unlink()
    resumed = run_sweep(f, out, scheduler=client)
    assert (resumed.ran, resumed.skipped) == (3, 21)
    assert {p.name for p in gone} <= {p.name for p in (out / "runs").glob("*.json")}
    same_rows(rows, table(out))


def test_a_failing_run_is_recorded_on_the_cluster(client, tmp_path):
    f = write(tmp_path, 'base = "lane_keeping_crosswind"\n[grid]\n"vehicle.start.U" = [20.0, "fast", 25.0]\n'
              '"run.duration" = [2.0]\n')
    result = run_sweep(f, tmp_path / "out", scheduler=client)
    assert [r["status"] for r in result.rows] == ["ok", "failed", "ok"]
    assert "'fast'" in result.rows[1]["error"]


def test_a_worker_killed_mid_sweep_loses_no_completed_row(local24, client, tmp_path):
    """Kill one worker process (as the OOM killer would) once some rows are in: the runs of the
    batch it held are sent again, alone (allowed-failures 0 here: the scheduler gives up on the
    batch at once); every row written before stays as it was."""
    f, rows = local24
    out = tmp_path / "killed"
    before: dict[str, bytes] = {}

    def kill_once_rows_exist():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            done = sorted((out / "runs").glob("*.json")) if (out / "runs").is_dir() else []
            if len(done) >= 4:
                before.update({p.name: p.read_bytes() for p in done})
                victim = sorted(client.run(os.getpid).items())[0][1]
                os.kill(victim, signal.SIGKILL)
                return
            time.sleep(0.02)

    from fmu_driver.sweep.engines import DaskCluster

    engine = DaskCluster(client, batch_seconds=60.0)  # batches by share of what is left, even on a slow machine
    killer = threading.Thread(target=kill_once_rows_exist)
    killer.start()
    result = run_sweep(f, out, scheduler=engine)
    killer.join()
    assert 4 <= len(before) < 24, "the kill did not come mid-sweep"
    # the batches in flight on the dead worker: their runs were sent again alone, each once more
    sent = [i for b in engine.batches for i in b]
    retried = {i for i in sent if sent.count(i) > 1}
    assert retried and all([i] in engine.batches for i in retried), engine.batches
    assert any(len(b) > 1 and set(b) <= retried for b in engine.batches), engine.batches
    for name, data in before.items():
        assert (out / "runs" / name).read_bytes() == data
    assert all(r["status"] in ("ok", "failed") for r in result.rows)  # none lost, none pending
    ok = [r for r in result.rows if r["status"] == "ok"]
    assert len(ok) >= 23, [r["error"] for r in result.rows if r["status"] != "ok"]
    same_rows([r for r in rows if r["id"] in {o["id"] for o in ok}], [r for r in table(out) if r["status"] == "ok"])
    client.wait_for_workers(2, timeout=60)


def test_a_failing_run_inside_a_batch_fails_alone_on_the_cluster(client, tmp_path):
    """Runs go to the cluster in batches; a run that fails is its own row, its batch-mates are ok."""
    from fmu_driver.sweep.engines import DaskCluster

    speeds = [20.0 + 0.25 * i for i in range(40)]
    bad = {6, 21}  # inside the first batches (the last ones are single runs)
    values = ", ".join(f'"fast{i}"' if i in bad else repr(v) for i, v in enumerate(speeds))  # distinct runs
    f = write(tmp_path, f'base = "lane_keeping_crosswind"\n[grid]\n"vehicle.start.U" = [{values}]\n'
              '"run.duration" = [1.0]\n')
    engine = DaskCluster(client, batch_seconds=60.0)
    result = run_sweep(f, tmp_path / "out", scheduler=engine)
    assert [r["status"] for r in result.rows] == ["failed" if i in bad else "ok" for i in range(40)]
    assert all(f"'fast{i}'" in result.rows[i]["error"] for i in bad)
    batches = engine.batches
    assert sorted(i for b in batches for i in b) == sorted(r["id"] for r in result.rows)  # each run sent once
    ids = [r["id"] for r in result.rows]
    for i in bad:
        batch = next(b for b in batches if ids[i] in b)
        assert len(batch) > 1, batches
        mates = [result.rows[ids.index(j)] for j in batch if j != ids[i]]
        assert all(m["status"] == "ok" and m["rms_path_error"] > 0 for m in mates)


def _sweep_state(dask_worker):
    pcs = dask_worker.periodic_callbacks
    return (pcs["profile"].is_running(), pcs["tick"].callback_time, pcs["memory_monitor"].callback_time,
            hasattr(dask_worker, "_fmu_driver_sweeps"))


def _server_state(server):
    """The intervals [ms] of a nanny's or the scheduler's tick and memory monitor (``None``: it has none)."""
    pcs = server.periodic_callbacks
    return (pcs["tick"].callback_time, pcs["memory_monitor"].callback_time if "memory_monitor" in pcs else None,
            hasattr(server, "_fmu_driver_sweeps"))


def _dask_intervals():
    """Dask's configured intervals [ms] of the tick and the memory monitor."""
    from dask.utils import parse_timedelta

    return (parse_timedelta(dask.config.get("distributed.admin.tick.interval"), "ms") * 1000,
            parse_timedelta(dask.config.get("distributed.worker.memory.monitor-interval"), "ms") * 1000)


def test_the_sweep_sets_the_servers_up_and_puts_them_back(client, tmp_path):
    """Profiler paused, tick and memory monitor once a second on workers and nannies, the scheduler's
    tick too, during the sweep (seen from inside it); Dask's own intervals after it."""
    cluster = client.cluster
    nannies = list(cluster.workers.values())
    tick, memory = _dask_intervals()
    assert (tick, memory) == (20.0, 100.0)  # Dask's defaults, which the sweep must put back

    def states():
        return (set(client.run(_sweep_state).values()), {_server_state(n) for n in nannies},
                _server_state(cluster.scheduler)[::2])

    before = ({(True, tick, memory, False)}, {(tick, memory, False)}, (tick, False))
    assert states() == before
    f = write(tmp_path, 'base = "lane_keeping_crosswind"\n[grid]\n"run.seed" = [1, 2, 3, 4]\n"run.duration" = [1.0]\n')
    during = []
    run_sweep(f, tmp_path / "out", scheduler=client, on_row=lambda row: during.append(states()))
    assert len(during) == 4 and all(d == ({(False, 1000.0, 1000.0, True)}, {(1000.0, 1000.0, True)}, (1000.0, True))
                                    for d in during), during
    assert states() == before


def test_the_servers_are_put_back_when_the_last_of_two_sweeps_ends(client):
    """Two sweeps sharing a cluster: the first to end leaves the set-up to the other."""
    from fmu_driver.sweep import dask_plugin

    scheduler = client.cluster.scheduler
    tick = scheduler.periodic_callbacks["tick"].callback_time
    dask_plugin.slow_scheduler(scheduler)
    dask_plugin.slow_scheduler(scheduler)
    assert scheduler.periodic_callbacks["tick"].callback_time == dask_plugin.SLOWED["tick"] > tick
    dask_plugin.restore_scheduler(scheduler)
    assert scheduler.periodic_callbacks["tick"].callback_time == dask_plugin.SLOWED["tick"]
    dask_plugin.restore_scheduler(scheduler)
    assert scheduler.periodic_callbacks["tick"].callback_time == tick
    assert not hasattr(scheduler, dask_plugin.STATE)
    dask_plugin.restore_scheduler(scheduler)  # one restore too many: nothing to undo
    assert scheduler.periodic_callbacks["tick"].callback_time == tick


def test_a_run_that_kills_its_workers_is_recorded_as_failed(client, tmp_path, faulty):  # noqa: F811
    """Every death of its worker is the crasher's: the scheduler gives up on it (allowed-failures)
    and so does the sweep after its retry; a run that shared the dying worker completes on its retry."""
    faults = [0, 0, 1, 0, 0, 0]
    result = run_sweep(crash_sweep(tmp_path, faulty, faults, retries=1), scheduler=client)
    assert [r["status"] for r in result.rows] == ["failed" if f else "ok" for f in faults]
    assert "the cluster lost this run (2 tries): KilledWorker" in result.rows[2]["error"]
    client.wait_for_workers(2, timeout=60)


def _identify(capsys, *argv) -> dict:
    import json

    from fmu_driver.cli import main

    assert main(["identify", *map(str, argv), "--quiet"]) == 0
    return json.loads(capsys.readouterr().out)


def _without_times(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


@needs_data("ae2224i")
def test_identify_on_the_cluster_gives_the_same_report(client, capsys):
    ae = data_dir() / "ae2224i"
    address = client.scheduler.address
    args = ["--subjects", "1", "--conditions", "2,5", "--single-runs", "0", "--baseline-only"]
    here = _identify(capsys, "ae2224i", ae, *args)
    there = _identify(capsys, "ae2224i", ae, *args, "--scheduler", address)
    assert _without_times(here["rows"]) == _without_times(there["rows"]) and len(here["rows"]) == 4
    files = [ae / "subj2_C3.mat"]
    here = _identify(capsys, "data", *files, "--baseline-only")
    there = _identify(capsys, "data", *files, "--baseline-only", "--scheduler", address)
    assert here == there and len(here["trials"]) == 1
