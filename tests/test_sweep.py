"""Sweep files (issue 15): the schema and its docs, expansion, run ids, payload, local-pool runs.

The cluster half (the same sweep on a Dask LocalCluster, resume and killed workers there) is
tests/test_sweep_cluster.py. Runs are short (``run.duration`` 2 s on the linear car).
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from fmu_build import FMUS, build_fmu
from fmu_driver.cli import main
from fmu_driver.errors import ScenarioError
from fmu_driver.sweep import expand, from_dict, load_sweep, points, run_sweep, sweep_markdown
from fmu_driver.sweep.distributions import draw
from fmu_driver.sweep.keys import apply, split
from fmu_driver.sweep.payload import materialize
from fmu_driver.sweep.plot import plot

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- key reference: generated -->", "<!-- end of the generated key reference -->"

#: a 24-run sweep of short lane-keeping runs (also used by tests/test_sweep_cluster.py)
SWEEP24 = '''base = "lane_keeping_crosswind"
title = "tau_vi x q_delta x 4 drivers"
[grid]
"driver.params.tau_vi" = [0.15, 0.25, 0.35]
"driver.params.q_delta" = [0.1, 0.2]
"run.duration" = [2.0]
[random]
n = 4
seed = 7
"driver.params.omega_nm" = { dist = "lognormal", median = 10.0, sigma = 0.2 }
"run.seed" = { dist = "integers", low = 0, high = 1000000 }
[output]
metrics = ["rms_path_error", "rms_control"]
'''


def write(folder: Path, text: str, name: str = "s.sweep.toml") -> Path:
    f = folder / name
    f.write_text(text)
    return f


def one_line_error(folder: Path, text: str) -> str:
    with pytest.raises(ScenarioError) as err:
        expand(load_sweep(write(folder, text)))
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(str(folder / "s.sweep.toml")), msg
    return msg


def test_docs_key_reference_is_generated_from_the_schema():
    text = (ROOT / "docs" / "sweep.md").read_text()
    generated = text.split(BEGIN, 1)[1].split(END, 1)[0]
    assert generated.strip("\n") == sweep_markdown().strip("\n"), \
        "docs/sweep.md is stale: python -m fmu_driver.sweep.schema, between the markers"


@pytest.mark.parametrize("body, expected", [
    ('[grid]\n"driver.params.tau_v" = [0.1]\n',
     "[grid.\"driver.params.tau_v\"] unknown scenario key 'driver.params.tau_v' (did you mean 'driver.params.tau_vi'?)"),
    ('[grid]\n"driver.params.tau_vi" = [0.1, -0.2]\n',
     "[grid.\"driver.params.tau_vi\"] -0.2 (run 1): out of range: expected >= 0 s, got -0.2"),
    ('[zip]\n"driver.params.tau_vi" = [0.1, "x"]\n"run.seed" = [1, 2]\n',
     "[zip.\"driver.params.tau_vi\"] 'x' (run 1): expected a number, got str 'x'"),
    ('[grid]\n"run.duration" = [2.0, 0.0]\n', "[grid.\"run.duration\"] 0.0 (run 1): out of range: expected > 0 s"),
    ('', "empty sweep: expected [grid], [zip] or [random] keys"),
    ('[grid]\n"run.seed" = []\n', "[grid.\"run.seed\"] empty list; expected at least one value"),
    ('[grid]\n"run.seed" = 3\n', "[grid.\"run.seed\"] expected a list of values, got int 3"),
    ('[zip]\n"run.seed" = [1, 2]\n"driver.params.tau_vi" = [0.1]\n',
     "[zip.\"driver.params.tau_vi\"] expected 2 values (as many as \"run.seed\"), got 1"),
    ('[random]\nn = 3\n"run.seed" = { dist = "integer", low = 0, high = 9 }\n',
     "[random.\"run.seed\".dist] unknown distribution 'integer' (did you mean 'integers'?)"),
    ('[random]\nn = 3\n"driver.params.tau_vi" = { dist = "normal", mean = 0.2 }\n',
     "[random.\"driver.params.tau_vi\".sd] missing; normal needs mean, sd"),
    ('[random]\nn = 3\n"driver.params.tau_vi" = { dist = "uniform", low = 0.3, high = 0.1 }\n',
     "[random.\"driver.params.tau_vi\"] uniform: expected high > low = 0.3, got 0.1"),
    ('[random]\n"run.seed" = { dist = "integers", low = 0, high = 9 }\n', "[random.n] missing; expected the number of draws"),
    ('[grid]\n"run.seed" = [1]\n[output]\nmetrics = ["rms_path_eror"]\n',
     "[output.metrics] unknown metric 'rms_path_eror' (did you mean 'rms_path_error'?)"),
    ('[grid]\n"run.seed" = [1]\n[gird]\n', "unknown section or key 'gird' (did you mean 'grid'?)"),
    ('[grid]\n"driver.params.tau_vi" = [0.1, 2.0]\n',
     "[grid.\"driver.params.tau_vi\"] 2.0 (run 1): out of range: expected <= 1.0 s"),
    ('[grid]\n"run.seed" = [1]\n[zip]\n"run.seed" = [2]\n', "[grid.\"run.seed\"] also swept in [zip]"),
])
def test_a_bad_sweep_is_one_line_before_anything_runs(tmp_path, body, expected):
    msg = one_line_error(tmp_path, 'base = "lane_keeping_crosswind"\n' + body)
    assert expected in msg, msg
    assert not (tmp_path / "sweeps").exists()


def test_a_placeholder_other_than_stem_in_the_output_dir_is_refused(tmp_path):
    msg = one_line_error(tmp_path, 'base = "lane_keeping_crosswind"\n[grid]\n"run.seed" = [1]\n[output]\ndir = "x/{nosuch}"\n')
    assert "[output.dir] unknown placeholder '{nosuch}'" in msg


def test_a_base_that_is_a_sweep_file_is_named(tmp_path):
    (tmp_path / "inner.toml").write_text('base = "lane_keeping_crosswind"\n[grid]\n"run.seed" = [1]\n')
    msg = one_line_error(tmp_path, 'base = "inner.toml"\n[grid]\n"run.seed" = [1]\n')
    assert "[base] 'inner.toml' is a sweep file itself" in msg


def test_a_sweep_file_saved_with_a_byte_order_mark_loads(tmp_path):
    path = tmp_path / "s.sweep.toml"
    path.write_bytes(b"\xef\xbb\xbf" + b'base = "lane_keeping_crosswind"\n[grid]\n"run.seed" = [1, 2]\n')
    assert len(expand(load_sweep(path))) == 2


def test_too_many_runs_are_refused_by_the_loader_itself(tmp_path):
    msg = one_line_error(tmp_path, 'base = "lane_keeping_crosswind"\n[grid]\n"run.seed" = ' + str(list(range(1001)))
                         + '\n"driver.params.tau_vi" = ' + str([0.1] * 1001) + "\n")
    assert "above the limit" in msg


def test_a_missing_base_names_the_key(tmp_path):
    msg = one_line_error(tmp_path, 'base = "lane_keepin"\n[grid]\n"run.seed" = [1]\n')
    assert "[base] 'lane_keepin': no such file" in msg and "did you mean 'lane_keeping_crosswind'" in msg


def test_points_are_grid_times_zip_times_draws_in_order(tmp_path):
    sw = load_sweep(write(tmp_path, '''base = "lane_keeping_crosswind"
[grid]
"driver.params.tau_vi" = [0.1, 0.2]
"vehicle.start.U" = [20.0, 25.0, 30.0]
[zip]
"run.seed" = [1, 2]
"task.preview_time" = [1.0, 1.5]
[random]
n = 2
seed = 3
"driver.params.omega_nm" = { dist = "uniform", low = 8.0, high = 12.0 }
'''))
    pts = points(sw)
    assert len(pts) == 2 * 3 * 2 * 2
    assert [p["vehicle.start.U"] for p in pts[:8:4]] == [20.0, 25.0]  # the last grid key fastest
    assert [(p["run.seed"], p["task.preview_time"]) for p in pts[:4]] == [(1, 1.0), (1, 1.0), (2, 1.5), (2, 1.5)]
    assert pts[0]["driver.params.omega_nm"] != pts[1]["driver.params.omega_nm"]
    assert [p["driver.params.omega_nm"] for p in pts[:2]] == [p["driver.params.omega_nm"] for p in pts[2:4]]
    assert points(load_sweep(sw.file)) == pts  # the same draws every time
    specs, blobs = expand(sw)
    assert blobs == {} and len({s.id for s in specs}) == len(specs)
    assert specs[5].doc["vehicle"]["start"]["U"] == pts[5]["vehicle.start.U"]


def test_distributions_draw_within_their_support():
    rng = np.random.Generator(np.random.PCG64(0))
    n = 4000
    t = np.array(draw(rng, n, "truncnormal", {"mean": 0.2, "sd": 0.1, "low": 0.15, "high": 0.4}))
    assert t.min() >= 0.15 and t.max() <= 0.4
    ln = np.array(draw(rng, n, "lognormal", {"median": 10.0, "sigma": 0.2}))
    assert ln.min() > 0 and abs(np.median(ln) / 10.0 - 1) < 0.02
    ints = draw(rng, n, "integers", {"low": 3, "high": 6})
    assert set(ints) == {3, 4, 5} and all(type(i) is int for i in ints)
    u = np.array(draw(rng, n, "uniform", {"low": -1.0, "high": 1.0}))
    assert u.min() >= -1 and u.max() < 1 and abs(u.mean()) < 0.05
    no = np.array(draw(rng, n, "normal", {"mean": 5.0, "sd": 2.0}))
    assert abs(no.mean() - 5) < 0.15 and abs(no.std() - 2) < 0.15
    assert set(draw(rng, 200, "choice", {"values": ["a", "b"]})) == {"a", "b"}


def test_keys_address_free_tables_and_connections():
    assert split("driver.params.tau_vi") == ["driver", "params", "tau_vi"]
    assert split("vehicle.start.mu") == ["vehicle", "start", "mu"]
    assert split('connections.vehicle.delta') == ["connections", "vehicle.delta"]
    assert split("fmus.probe.start.fault") == ["fmus", "probe", "start", "fault"]
    assert split("task.target_multisine.w0") == ["task", "target_multisine", "w0"]
    assert split("driver.params") is None and split("run.seeds") is None
    doc = {"run": {"seed": 1}}
    assert apply(doc, {"run.seed": 2, "driver.params.tau_vi": 0.3}) == {"run": {"seed": 2}, "driver": {"params": {"tau_vi": 0.3}}}
    assert doc == {"run": {"seed": 1}}


def test_run_ids_hash_the_resolved_scenario_and_the_files(tmp_path):
    a = expand(load_sweep(write(tmp_path, 'base = "lane_keeping_crosswind"\n[grid]\n"run.seed" = [1, 2]\n'
                                '"driver.params.tau_vi" = [0.1, 0.2]\n')))[0]
    b = expand(load_sweep(write(tmp_path, 'base = "lane_keeping_crosswind"\n[grid]\n'
                                '"driver.params.tau_vi" = [0.2, 0.1, 0.3]\n"run.seed" = [2, 1]\n')))[0]
    ids_a = {(s.values["run.seed"], s.values["driver.params.tau_vi"]): s.id for s in a}
    ids_b = {(s.values["run.seed"], s.values["driver.params.tau_vi"]): s.id for s in b}
    assert all(ids_b[k] == v for k, v in ids_a.items()) and len(set(ids_b.values())) == 6
    # a referenced file: its content is in the id, and it travels as bytes
    shutil.copy(ROOT / "scenarios" / "lane_keeping_crosswind.toml", tmp_path / "base.toml")
    text = (tmp_path / "base.toml").read_text().replace('path = "straight"', 'path = "csv"\npath_file = "road.csv"')
    (tmp_path / "base.toml").write_text(text)
    (tmp_path / "road.csv").write_text("x,y\n0,0\n1000,0\n")
    sweep = 'base = "base.toml"\n[grid]\n"run.seed" = [1]\n'
    (s1,), blobs = expand(load_sweep(write(tmp_path, sweep)))
    assert s1.files["task.path_file"][1] == "road.csv" and list(blobs.values()) == [b"x,y\n0,0\n1000,0\n"]
    (tmp_path / "road.csv").write_text("x,y\n0,0\n1000,1\n")
    (s2,), _ = expand(load_sweep(write(tmp_path, sweep)))
    assert s2.id != s1.id
    doc = materialize(s1.doc, s1.files, blobs, tmp_path / "cache")
    assert Path(doc["task"]["path_file"]).read_bytes() == b"x,y\n0,0\n1000,0\n"
    assert str(tmp_path / "cache") in doc["task"]["path_file"] and s1.doc["task"]["path_file"] == "road.csv"


def test_validate_accepts_a_sweep_file(tmp_path, capsys):
    f = write(tmp_path, SWEEP24)
    assert main(["validate", "--schema-only", str(f)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{f}: ok (sweep of 24 runs over driver.params.tau_vi") and out.count("\n") == 1
    assert main(["validate", str(write(tmp_path, 'base = "lane_keeping_crosswind"\n'))]) == 1
    assert "empty sweep" in capsys.readouterr().err


def test_a_failing_run_is_recorded_and_the_rest_complete(tmp_path, capsys):
    f = write(tmp_path, '''base = "lane_keeping_crosswind"
[grid]
"vehicle.start.U" = [20.0, "fast", 25.0]
"run.duration" = [2.0]
[run]
workers = 2
''')
    rc = main(["sweep", str(f), "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert rc == 1 and "1 of 3 runs failed" in captured.err
    rows = pq.read_table(tmp_path / "out" / "summary.parquet").to_pylist()
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert "vehicle.start.U" in rows[1]["error"] and "'fast'" in rows[1]["error"] and "\n" not in rows[1]["error"]
    assert math.isnan(rows[1]["rms_path_error"]) and rows[0]["rms_path_error"] > 0
    assert rows[0]["vehicle.start.U"] == "20.0" or rows[0]["vehicle.start.U"] == 20.0
    assert "3 runs: 2 ok, 1 failed" in captured.out
    # resume: nothing runs again, unless asked to retry the failed one
    again = run_sweep(f, tmp_path / "out")
    assert (again.ran, again.skipped) == (0, 3)
    retried = run_sweep(f, tmp_path / "out", retry_failed=True)
    assert (retried.ran, retried.skipped) == (1, 2) and retried.failed == 1


@pytest.fixture(scope="module")
def faulty():
    return build_fmu(FMUS / "faulty")


def crash_sweep(folder: Path, fmu: Path, faults: list[int], retries: int = 0) -> Path:
    """Pitch runs with a probe FMU, one per fault; a fault = 1 run crashes its process (SIGSEGV) at 0.5 s."""
    shutil.copy(fmu, folder / "probe.fmu")
    (folder / "base.toml").write_text('''[vehicle]
fmu = "aircraft_pitch"
[fmus.probe]
fmu = "probe.fmu"
start = { fault = 0, fault_time = 0.5 }
[driver]
task = "pilot"
dt = 0.01
[run]
duration = 1.0
noise = false
[connections]
"probe.u" = "driver.u"
''')
    return write(folder, f'''base = "base.toml"
[zip]
"run.seed" = {list(range(1, len(faults) + 1))}
"fmus.probe.start.fault" = {faults}
[output]
dir = "{folder / 'out'}"
[run]
retries = {retries}
''')


def test_a_crashing_run_fails_alone_in_the_local_pool(tmp_path, faulty):
    result = run_sweep(crash_sweep(tmp_path, faulty, [0, 1] * 4), workers=2)
    status = [(r["fmus.probe.start.fault"], r["status"]) for r in result.rows]
    assert status == [(0, "ok"), (1, "failed")] * 4
    assert all("worker process died" in r["error"] for r in result.rows if r["status"] == "failed")
    assert len(list((tmp_path / "out" / "runs").glob("*.json"))) == 8


def test_traces_are_written_by_the_client(tmp_path):
    f = write(tmp_path, SWEEP24.replace('"driver.params.q_delta" = [0.1, 0.2]\n', "").replace("n = 4", "n = 1")
              .replace("[output]", f'[output]\ntraces = true\ndir = "{tmp_path / "out"}"'))
    result = run_sweep(f, workers=1)
    assert len(result.rows) == 3 and result.failed == 0
    for r in result.rows:
        t = pq.read_table(tmp_path / "out" / "traces" / f"{r['id']}.parquet")
        assert t.num_rows == 40


def test_plot_draws_lines_and_a_heat_map(tmp_path):
    keys = ["a", "b"]
    rows = [{"a": a, "b": b, "status": "ok", "rms_control": a * b} for a in (0.1, 0.2, 0.3) for b in (1, 2)]
    for kw in ({}, {"by": "b"}, {"heatmap": True}):
        png = plot(rows, keys, "rms_control", tmp_path / "p.png", **kw)
        assert png.read_bytes()[:4] == b"\x89PNG"
        png.unlink()
    from fmu_driver.errors import FmuDriverError

    with pytest.raises(FmuDriverError, match="--x c: not a swept key"):
        plot(rows, keys, "rms_control", tmp_path / "p.png", x="c")
    with pytest.raises(FmuDriverError, match="no completed run reports it"):
        plot(rows, keys, "vaf", tmp_path / "p.png")


def test_from_dict_finds_a_bundled_base():
    sw = from_dict({"base": "iso3888_linear", "grid": {"run.seed": [1]}}, "x.toml")
    assert sw.base.name == "iso3888_linear.toml" and sw.out_dir() == Path("sweeps/x")


@pytest.mark.parametrize("example", sorted((ROOT / "sweeps").glob("*.toml")), ids=lambda p: p.name)
def test_the_example_sweeps_are_valid(example):
    specs, _ = expand(load_sweep(example))
    assert len(specs) >= 10


def test_identify_pitch_refuses_a_scheduler(capsys):
    assert main(["identify", "pitch", "--scheduler", "tcp://127.0.0.1:8786", "--quiet"]) == 1
    assert capsys.readouterr().err.strip() == ("fmu-driver identify: error: --scheduler: identify pitch fits in "
                                               "this process; expected identify data or ae2224i")


def test_ctrl_c_keeps_the_completed_rows_and_the_next_invocation_resumes(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    f = write(tmp_path, SWEEP24.replace('"run.duration" = [2.0]', '"run.duration" = [10.0]')
              .replace("[output]", f'[output]\ndir = "{tmp_path / "out"}"'))
    proc = subprocess.Popen([sys.executable, "-m", "fmu_driver.cli", "sweep", str(f), "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    runs = tmp_path / "out" / "runs"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(runs.glob("*.json")) if runs.is_dir() else []) < 3:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and err.strip().splitlines()[-1] == "fmu-driver sweep: interrupted", err
    rows = pq.read_table(tmp_path / "out" / "summary.parquet").to_pylist()
    done = [r for r in rows if r["status"] == "ok"]
    assert len(rows) == 24 and 3 <= len(done) < 24 and all(r["status"] in ("ok", "pending") for r in rows)
    resumed = run_sweep(f, workers=2)
    assert resumed.failed == 0 and resumed.ran + resumed.skipped == 24 and resumed.skipped >= len(done)


def test_batch_size_takes_a_share_of_what_is_left_capped_by_the_time_target():
    from fmu_driver.sweep.engines import batch_size

    assert batch_size(196, 4, None) == 1  # nothing timed yet: one run
    assert batch_size(196, 4, 0.1) == 10 and batch_size(196, 4, 0.1, seconds=0.5) == 5  # 1 s (0.5 s) of 0.1 s runs
    assert batch_size(196, 4, 0.01) == math.ceil(196 / 8)  # short runs: a share of what is left
    assert [batch_size(r, 4, 0.001) for r in (40, 16, 9, 8, 1)] == [5, 2, 2, 1, 1]
    assert batch_size(100, 4, 2.0) == 1 and batch_size(100, 4, 0.1, seconds=0) == 1  # long runs; batching off


def test_a_failing_run_in_a_batch_is_its_own_row_and_its_batch_mates_run(tmp_path):
    """run_batch (what a Dask task runs) on [ok, bad, ok]: one row each, in order, the bad one failed alone."""
    from fmu_driver.sweep.worker import run_batch

    sw = load_sweep(write(tmp_path, 'base = "lane_keeping_crosswind"\n[grid]\n'
                          '"vehicle.start.U" = [20.0, "fast", 25.0]\n"run.duration" = [1.0]\n'))
    specs, blobs = expand(sw)
    tasks = [{"id": s.id, "doc": s.doc, "base": str(sw.base), "files": s.files, "traces": False,
              "supervised": False} for s in specs]
    rows = run_batch(tasks, blobs)
    assert [r["id"] for r in rows] == [s.id for s in specs]
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"] and "'fast'" in rows[1]["error"]
    assert rows[0]["rms_path_error"] > 0 and rows[2]["rms_path_error"] > 0 and math.isnan(rows[1]["rms_path_error"])


def test_keep_freed_memory_cuts_page_faults_of_a_run_under_the_dask_nanny_setting(tmp_path):
    """A process started with the nanny's MALLOC_TRIM_THRESHOLD_=65536 page-faults several times
    more per run than one whose thresholds keep_freed_memory set (glibc; measured with getrusage)."""
    import platform
    import subprocess
    import sys

    if not sys.platform.startswith("linux") or platform.libc_ver()[0] != "glibc":
        pytest.skip("glibc's mallopt only")
    f = write(tmp_path, 'base = "lane_keeping_crosswind"\n[grid]\n"run.duration" = [20.0]\n[random]\nn = 4\n'
              'seed = 3\n"run.seed" = { dist = "integers", low = 0, high = 1000 }\n')
    probe = f'''
import resource, sys
from fmu_driver.sweep import expand, load_sweep
from fmu_driver.sweep.worker import keep_freed_memory, run_task
if sys.argv[1] == "keep":
    assert keep_freed_memory()
sw = load_sweep({str(f)!r})
specs, blobs = expand(sw)
tasks = [{{"id": s.id, "doc": s.doc, "base": str(sw.base), "files": s.files, "traces": False,
          "supervised": False}} for s in specs]
run_task(tasks[0], blobs)
faults = []
for t in tasks[1:]:
    r0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    assert run_task(t, blobs)["status"] == "ok"
    faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - r0)
print(min(faults))
'''
    env = {**__import__("os").environ, "MALLOC_TRIM_THRESHOLD_": "65536"}
    nanny, kept = (int(subprocess.run([sys.executable, "-c", probe, how], env=env, capture_output=True, text=True,
                                      check=True).stdout.split()[-1]) for how in ("nanny", "keep"))
    assert kept * 3 < nanny, (kept, nanny)


def test_scratch_folders_of_killed_runs_are_removed_when_a_worker_starts(tmp_path, monkeypatch):
    """A run killed with SIGKILL leaves its scratch folder (its lock file, a partial results file);
    the next worker start removes it once no process holds the lock, and never a live run's folder,
    a recent one, a folder without a lock, or anything not named as a sweep's scratch."""
    import os
    import signal
    import subprocess
    import sys
    import tempfile
    import time

    from fmu_driver.outputs import LOCK_FILE
    from fmu_driver.sweep.worker import SCRATCH_PREFIX, remove_stale_scratch

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    hold = ("import fcntl, os, sys, time; fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT); "
            "fcntl.flock(fd, fcntl.LOCK_EX); print('locked', flush=True); time.sleep(600)")

    def scratch(name: str, *, lock: bool = True, old: bool = True) -> tuple[Path, Path]:
        run = tmp_path / name / "run"
        run.mkdir(parents=True)
        (run / "results.parquet.partial").write_bytes(b"half")
        if lock:
            (run / LOCK_FILE).write_text("0\n")
        if old:
            t = time.time() - 3600
            os.utime(run, (t, t))
        return tmp_path / name, run

    killed, killed_run = scratch(SCRATCH_PREFIX + "aaaa-1")
    live, live_run = scratch(SCRATCH_PREFIX + "bbbb-1")
    recent, _ = scratch(SCRATCH_PREFIX + "cccc-1", old=False)
    unlocked, _ = scratch(SCRATCH_PREFIX + "dddd-1", lock=False)
    other, _ = scratch("someone-else-1")
    procs = [subprocess.Popen([sys.executable, "-c", hold, str(run / LOCK_FILE)], stdout=subprocess.PIPE, text=True)
             for run in (killed_run, live_run)]
    try:
        assert [p.stdout.readline().strip() for p in procs] == ["locked", "locked"]
        for run in (killed_run, live_run):     # opening the lock file touched nothing; keep them old
            os.utime(run, (time.time() - 3600,) * 2)
        assert remove_stale_scratch() == 0     # both locks held: two live runs
        procs[0].send_signal(signal.SIGKILL)
        procs[0].wait(10)
        assert remove_stale_scratch() == 1
        assert not killed.exists()
        assert live.exists() and recent.exists() and unlocked.exists() and other.exists()
    finally:
        for p in procs:
            p.kill()
            p.wait(10)
