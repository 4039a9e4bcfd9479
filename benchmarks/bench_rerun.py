"""Cost of recording a run: the same run with the rerun file sink on versus off.

Usage::

    python benchmarks/bench_rerun.py --all        # issue 17's target: pitch and every bundled driving scenario
    python benchmarks/bench_rerun.py [--scenario FILE ...] [--chunk-steps 1000] [--repeats 5]
    python benchmarks/bench_rerun.py --synthetic [--steps 9000] [--signals 40] [--top-view]

The run is any callable ``run_scenario(sinks) -> simulated seconds`` that opens the sinks,
writes its blocks and closes them (the Sink protocol of ``fmu_driver.record.sink``). The
default is a synthetic run: a stable discrete LTI system with ``--signals`` states driven
by seeded white noise, stepped one step at a time in numpy (dt = 0.01 s), handed to the sinks in blocks of 100 steps, as
the master does. To measure a real scenario, pass another callable to :func:`compare`
(e.g. the 90 s pitch-tracking scenario through the master).

A scenario's rerun sink uses the scenario's ``[output] chunk`` as its ``chunk_steps``, as the
CLI does (``--chunk-steps`` overrides it). The static part of a recording (the blueprint's
structure, the signals' descriptions, the road) is built once per process and structure and
sent again by later recordings (``fmu_driver.record.static_chunks``): "rerun file" is such a
later recording, "rerun file, first of its structure" one with nothing kept (a single
``fmu-driver run``), timed in rounds of its own after the others.

Reported, each configuration the best of ``--repeats`` runs, interleaved in one process after
one untimed warm-up run (imports, FMU builds):
wall time and the process's CPU time (all threads; less disturbed by other processes on a
loaded machine), their ratios to the run without sinks, overhead per step, recording size per
simulated minute, and the load average.
"""

from __future__ import annotations

from fmu_driver.blas_threads import one_blas_thread

one_blas_thread()  # as the CLI: before numpy is first imported (a spinning BLAS thread doubled the CPU time)

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from fmu_driver.record import RerunSink, ResultsSink, RunInfo, Signal, static_chunks
from fmu_driver.record.rerun_sink import APP_ID
from fmu_driver.record.sink import Sink

RunScenario = Callable[[Sequence[Sink]], float]
GROUPS = ("forcing", "response", "percept", "estimate", "control", "cost")


def synthetic_scenario(
    n_steps: int = 9000, n_signals: int = 40, dt: float = 0.01, block: int = 100, top_view: bool = False
) -> RunScenario:
    """A run producing ``n_signals`` smooth signals for ``n_steps`` steps, step by step.

    ``top_view``: the first three signals are a vehicle's x, y, heading (a driving task:
    the rerun sink also draws the pose and the growing trajectory per chunk).
    """
    rng = np.random.default_rng(0)
    a = np.linalg.qr(rng.standard_normal((n_signals, n_signals)))[0] * 0.999  # stable, rotating
    b = rng.standard_normal(n_signals) * 0.01
    w = rng.standard_normal(n_steps)
    signals = [Signal(f"/bench/{GROUPS[j % 6]}/s{j:02d}", "m", f"state {j}", GROUPS[j % 6]) for j in range(n_signals)]
    info = RunInfo(title="synthetic benchmark run", metadata={"steps": n_steps, "signals": n_signals})
    if top_view:
        info.pose = tuple(s.path for s in signals[:3])  # type: ignore[assignment]
        info.geometry = {"path": np.column_stack([np.linspace(0, 200, 100), np.zeros(100)]), "cones": np.zeros((30, 2))}

    def run(sinks: Sequence[Sink]) -> float:
        for s in sinks:
            s.open(info, signals)
        x = np.zeros(n_signals)
        buf = np.empty((block, n_signals))
        for k0 in range(0, n_steps, block):
            n = min(block, n_steps - k0)
            for i in range(n):
                x = a @ x + b * w[k0 + i]
                buf[i] = x
            step = np.arange(k0, k0 + n)
            for s in sinks:
                s.write(step, step * dt, buf[:n])
        for s in sinks:
            s.close("ok")
        return n_steps * dt

    run.n_steps = n_steps  # type: ignore[attr-defined]
    return run


def pitch_scenario(path: Path | None = None) -> RunScenario:  # any scenario file, despite the name
    """A scenario through the master, built and run per call; default the bundled 90 s pitch
    tracking (h = 0.01 s). With the rerun sink its task layout is recorded too: the derived
    estimate-minus-truth series and, for a driving scenario, the top and side views per step."""
    from fmu_driver.scenario import build, load

    sc = load(path or SCENARIOS / "pitch_tracking.toml")

    def run(sinks: Sequence[Sink]) -> float:
        build(sc, progress=False).master().run(sc.run["duration"], sinks=list(sinks))
        return sc.run["duration"]

    run.n_steps = int(round(sc.run["duration"] / sc.step))  # type: ignore[attr-defined]
    run.chunk = sc.output["chunk"]  # type: ignore[attr-defined]  # the CLI's rerun chunk_steps
    run.step = sc.step  # type: ignore[attr-defined]
    run.top_view = sc.driver.get("task") == "driving"  # type: ignore[attr-defined]
    return run


SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
#: ``--all``: the pitch run and every bundled driving scenario (issue 17, point 5)
ALL = ("pitch_tracking", "lane_keeping_crosswind", "iso3888_linear", "iso3888_nonlinear", "iso3888_low_friction")
TARGET = 1.3
#: the rerun file sink with nothing kept from earlier recordings (fmu_driver.record.static_chunks)
FIRST = "rerun file, first of its structure"
#: rerun's own work for the same recording, its chunks already built (:func:`rerun_floor`)
FLOOR = "rerun's own share (chunks pre-built)"


def rerun_floor(path: Path, run_s: float, repeats: int = 5) -> float:
    """rerun's own share of a recording: the recording at ``path`` written again from its chunks,
    read back and so already built, as the sink sends them, best of ``repeats`` [s].

    Opens a stream on a new file, sends the blueprint's structure and the static chunks and hands
    them on; waits ``run_s`` (the run, not timed: rerun's writer thread encodes meanwhile); sends the
    scalar chunks and the blueprint's value axes, flushes and finalises (the file's footer).
    What the sink does beyond this is its own Python.
    """
    import uuid

    import rerun as rr
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    data = reader.stream(store=reader.recordings()[0]).to_chunks()
    blueprint = reader.stream(store=reader.blueprints()[0]).to_chunks()
    axes = [c for c in blueprint if c.entity_path.endswith("/ScalarAxis")]
    structure = [c for c in blueprint if not c.entity_path.endswith("/ScalarAxis")]
    static, temporal = [c for c in data if c.is_static], [c for c in data if not c.is_static]
    best = np.inf
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats):
            t0 = time.perf_counter()
            rec = rr.RecordingStream(APP_ID, recording_id=uuid.uuid4())
            rec.set_sinks(rr.FileSink(Path(tmp) / f"{k}.rrd"))
            store = static_chunks.BlueprintStream(rec, APP_ID)
            store.send(structure)
            rec.send_chunks(static)
            rec.flush(timeout_sec=0.0)
            t1 = time.perf_counter()
            time.sleep(run_s)
            t2 = time.perf_counter()
            rec.send_chunks(temporal)
            rec.flush(timeout_sec=0.0)
            store.send(axes)
            rec.flush(timeout_sec=2.0)
            rec.disconnect()
            best = min(best, (t1 - t0) + (time.perf_counter() - t2))
    return best


def compare(run_scenario: RunScenario, n_steps: int, chunk_steps: int = 1000, repeats: int = 5,
            only_rerun: bool = False) -> list[dict]:
    """Time ``run_scenario`` without sinks, with the rerun file sink, with it as the first recording of
    its structure (nothing kept from the runs before, as in a single ``fmu-driver run``), with the
    results file, with both (``only_rerun``: the first three), and rerun's own share of the
    recording (:func:`rerun_floor`)."""
    def first_of_its_structure(d: Path) -> list[Sink]:
        static_chunks.forget()
        return [RerunSink(d / "run.rrd", chunk_steps=chunk_steps)]

    configs: dict[str, Callable[[Path], list[Sink]]] = {
        "no sink": lambda d: [],
        "rerun file": lambda d: [RerunSink(d / "run.rrd", chunk_steps=chunk_steps)],
        "rerun file, sync every chunk": lambda d: [RerunSink(d / "run.rrd", chunk_steps=chunk_steps, sync_every=0)],
        "results file": lambda d: [ResultsSink(d / "results.parquet")],
        "rerun + results": lambda d: [RerunSink(d / "run.rrd", chunk_steps=chunk_steps), ResultsSink(d / "results.parquet")],
    }
    if only_rerun:
        configs = {k: configs[k] for k in ("no sink", "rerun file")}
    best = {name: np.inf for name in (*configs, FIRST)}
    best_cpu = {name: np.inf for name in (*configs, FIRST)}
    sizes: dict[str, dict[str, int]] = {}
    sim_s = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "warm-up").mkdir()
        run_scenario(configs["rerun file"](Path(tmp) / "warm-up"))  # untimed: imports, FMU builds, caches
        # FIRST in rounds of its own after the others: interleaved, the kept recording right after
        # a rebuild measured ~2 ms slower (ISO 3888-1: 1.30-1.40x against 1.25-1.31x)
        rounds = [configs] * repeats + [{FIRST: first_of_its_structure}] * repeats
        for r, round_configs in enumerate(rounds):
            for name, make in round_configs.items():
                out = Path(tmp) / f"{name.replace(' ', '_')}_{r}"
                out.mkdir()
                sinks = make(out)
                t0, c0 = time.perf_counter(), time.process_time()
                sim_s = run_scenario(sinks)
                best[name] = min(best[name], time.perf_counter() - t0)
                best_cpu[name] = min(best_cpu[name], time.process_time() - c0)
                sizes[name] = {p.name: p.stat().st_size for p in out.iterdir()}
        floor = rerun_floor(Path(tmp) / "warm-up" / "run.rrd", best["no sink"], repeats)
    base = best["no sink"]
    rows = []
    for name in (*configs, FIRST):
        size = sum(sizes[name].values())
        rows.append({
            "config": name,
            "wall_s": best[name],
            "ratio": best[name] / base,
            "cpu_s": best_cpu[name],
            "cpu_ratio": best_cpu[name] / best_cpu["no sink"],
            "overhead_us_per_step": (best[name] - base) / n_steps * 1e6,
            "MB_per_sim_min": size / 1e6 / (sim_s / 60.0),
        })
    rows.append({"config": FLOOR, "wall_s": base + floor, "ratio": (base + floor) / base, "cpu_s": np.nan,
                 "cpu_ratio": np.nan, "overhead_us_per_step": floor / n_steps * 1e6, "MB_per_sim_min": np.nan})
    return rows


def _table(rows: list[dict]) -> None:
    print("| sinks | wall [s] | ratio to no sink | CPU [s] | CPU ratio | overhead [us/step] | files [MB per sim. minute] |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['config']} | {r['wall_s']:.3f} | {r['ratio']:.2f} | {r['cpu_s']:.3f} | {r['cpu_ratio']:.2f} | "
              f"{r['overhead_us_per_step']:.1f} | {r['MB_per_sim_min']:.2f} |")


def _load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=9000)
    p.add_argument("--signals", type=int, default=40)
    p.add_argument("--chunk-steps", type=int, default=None,
                   help="rerun chunk_steps (default: a scenario's [output] chunk, as the CLI; 1000 synthetic)")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--top-view", action="store_true", help="a driving task: pose and trajectory in /top")
    p.add_argument("--synthetic", action="store_true",
                   help="a synthetic LTI run instead of the 90 s pitch-tracking scenario (the default)")
    p.add_argument("--scenario", type=Path, nargs="+",
                   help="other scenario files (e.g. scenarios/lane_keeping_crosswind.toml)")
    p.add_argument("--all", action="store_true",
                   help=f"issue 17's target: rerun file on vs off for {', '.join(ALL)}, one summary table")
    args = p.parse_args(argv)
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"rerun chunk_steps = {args.chunk_steps or 'the scenario [output] chunk'}, best of {args.repeats} (configurations interleaved); CPU time "
          f"is the process's, all threads (less disturbed by other processes than wall time)")
    if args.synthetic:
        run = synthetic_scenario(args.steps, args.signals, top_view=args.top_view)
        print(f"# synthetic: {args.steps} steps x {args.signals} signals, dt = 0.01 s, "
              f"top view {'on' if args.top_view else 'off'}; load average {_load()} (1, 5, 15 min)")
        rows = compare(run, args.steps, args.chunk_steps or 1000, args.repeats)
        _table(rows)
        rerun = next(r for r in rows if r["config"] == "rerun file")
        print(f"# target <= {TARGET}x: met by any run that itself costs >= "
              f"{rerun['overhead_us_per_step'] / (TARGET - 1):.0f} us/step (ratio = 1 + overhead / run cost per step)")
        return
    files = [SCENARIOS / f"{n}.toml" for n in ALL] if args.all else (args.scenario or [SCENARIOS / "pitch_tracking.toml"])
    summary = []
    for f in files:
        run = pitch_scenario(f)
        load0 = _load()
        chunk = args.chunk_steps or run.chunk
        rows = compare(run, run.n_steps, chunk, args.repeats, only_rerun=args.all)
        print(f"\n## {f.stem}: {run.n_steps} steps of {run.step:g} s, chunk_steps {chunk}, "
              f"top view {'on' if run.top_view else 'off'}; "
              f"load average {load0} before, {_load()} after (1, 5, 15 min)")
        _table(rows)
        base, rerun, first, floor = rows[0], *(next(r for r in rows if r["config"] == c) for c in ("rerun file", FIRST, FLOOR))
        summary.append((f.stem, run.n_steps, base, rerun, first, floor, load0))
    print(f"\n## rerun file sink on vs off (issue 17, point 5: <= {TARGET}x)\n")
    print("| scenario | steps | no sink: wall [ms] / CPU [ms] | rerun file: wall ratio | CPU ratio | "
          "sink cost: wall [ms] / CPU [ms] | first of its structure: wall ratio / sink cost [ms] | "
          "rerun's own share: ratio / [ms] | files [MB per sim. minute] | load average (1 min) | <= 1.3x |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, n, base, rerun, first, floor, load0 in summary:
        met = "met" if rerun["ratio"] <= TARGET else "NOT met"
        print(f"| {name} | {n} | {base['wall_s'] * 1e3:.0f} / {base['cpu_s'] * 1e3:.0f} | {rerun['ratio']:.2f} | "
              f"{rerun['cpu_ratio']:.2f} | {(rerun['wall_s'] - base['wall_s']) * 1e3:.0f} / "
              f"{(rerun['cpu_s'] - base['cpu_s']) * 1e3:.0f} | {first['ratio']:.2f} / "
              f"{(first['wall_s'] - base['wall_s']) * 1e3:.0f} | {floor['ratio']:.2f} / "
              f"{(floor['wall_s'] - base['wall_s']) * 1e3:.0f} | {rerun['MB_per_sim_min']:.2f} | "
              f"{load0.split()[0]} | {met} (wall) |")


if __name__ == "__main__":
    main()
