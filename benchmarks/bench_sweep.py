"""Sweep throughput (issue 15): a 200-run sweep of the lane-keeping scenario on 1 and 2 local
workers and on a 2-worker Dask LocalCluster; the sweep's own overhead per run; Dask's per-task
overhead, and from it where the scheduler would become the limit.

Usage: ``python benchmarks/bench_sweep.py [--runs 200] [--duration 60] [--direct 40] [--repeat 1] [--cpu]``.

Each sweep starts once the previous engine's processes are gone (:func:`settle`: a pool's
workers exiting, a closed cluster's workers), so that one engine's shutdown is not charged to
the next; the waits are printed.

* **the run itself**: ``fmu_driver.runner.run_scenario`` (what every sweep task calls) on the
  same resolved scenarios, in a loop in this process, warmed up (``--direct`` of them);
* **sweep, N workers**: ``fmu_driver.sweep.run_sweep`` into a fresh folder; *start* is the time to
  the first row less that row's own time (pool or client start, imports on the workers),
  *steady* the rest, per run;
* **task on the worker**: the rows' ``wall_time_s`` (``run_task``: the file cache, the scenario
  loader, ``run_scenario``); equal to the run itself when the worker has a core to itself;
* **gap per run** = steady wall x workers / runs - task: a worker's time per run outside its
  task (dispatch, pickling, the client writing the row, idle);
* **sweep overhead per run** = gap + the expansion and checks of the sweep file per run;
* **task on the worker, LocalCluster / local pool of 2** (each round): the ratio of the rows' mean
  task time, both with both cores busy: what a run costs more on a cluster worker than in a pool
  process (a light other load moves it less than the speed-ups; a heavy one moves everything);
* **CPU per process and thread** (``--cpu``, the last round; :class:`CpuSampler`): this
  process's threads (the sweep loop; the ``IO loop`` of the client, which in a ``LocalCluster``
  also runs the scheduler and the nannies), each worker's event loop and run thread, the pool's
  processes, per run, and the whole machine's busy time (other users' processes included);
* **Dask per task**: ``--tasks`` no-op tasks on the LocalCluster, wall / tasks;
* **a run on a worker vs the plain process**: ``--overhead`` runs, one at a time, alternated
  between this process, a cluster worker set up as the sweep sets it up
  (:class:`fmu_driver.sweep.dask_plugin.SweepPlugin`) and one as Dask leaves it (``run_task``
  each, the same scenario in each round): median wall and CPU time (this thread's here; the
  whole worker process's there, its event loop and profiler included), minor page faults and
  system time. Only one run executes at a time, so the ratios show the worker's own overhead
  even on a loaded machine, where the 2-vs-1 speed-ups mostly show the load.

The cluster is a ``LocalCluster`` with Dask's default configuration (processes, one thread per
worker): what a user who starts one gets; the sweep itself sets the workers up (profiler
paused, malloc keeps freed memory; the tick and memory monitor of workers, nannies and scheduler
once a second) and sends the runs in batches
(:class:`fmu_driver.sweep.engines.DaskCluster`). The row *one run per task, workers as Dask
leaves them* is the same cluster driven as before both (``--no-baseline`` leaves it out).

Prints a Markdown table (benchmarks/README.md), the figures the issue's targets name, and the
machine's load average before and after.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

from fmu_driver.blas_threads import one_blas_thread

one_blas_thread()

ROOT = Path(__file__).resolve().parents[1]


def sweep_file(folder: Path, runs: int, duration: float) -> Path:
    """``runs`` drivers drawn for the lane-keeping scenario: omega_nm log-normal, own noise seed."""
    f = folder / "bench.sweep.toml"
    f.write_text(f'''base = "lane_keeping_crosswind"
[grid]
"run.duration" = [{duration}]
[random]
n = {runs}
seed = 15
"driver.params.omega_nm" = {{ dist = "lognormal", median = 10.0, sigma = 0.2 }}
"run.seed" = {{ dist = "integers", low = 0, high = 1000000 }}
''')
    return f


def direct(sweep: Path, n: int) -> float:
    """Mean wall time of run_scenario on the sweep's first ``n`` resolved scenarios (after one warm-up)."""
    from fmu_driver.runner import run_scenario
    from fmu_driver.scenario import from_dict
    from fmu_driver.sweep import expand, load_sweep

    sw = load_sweep(sweep)
    specs, _ = expand(sw)
    scratch = Path(tempfile.mkdtemp())
    run_scenario(from_dict(specs[0].doc, sw.base), scratch / "warm", rerun=False, progress=False, supervised=False)
    t0 = time.perf_counter()
    for s in specs[:n]:
        run_scenario(from_dict(s.doc, sw.base), scratch / s.id, rerun=False, progress=False, supervised=False)
    wall = time.perf_counter() - t0
    shutil.rmtree(scratch, ignore_errors=True)
    return wall / n


def settle(keep=(), timeout: float = 20.0) -> float:
    """Wait until the previous engine's processes are gone (a pool's workers exiting, a closed
    cluster's workers): every process under this one but the fork server and the resource
    tracker, which stay idle, and ``keep`` (pids: the workers of the cluster measured next).
    Returns the seconds waited."""
    import psutil

    me, t0 = psutil.Process(), time.perf_counter()
    while time.perf_counter() - t0 < timeout:
        try:
            left = [p for p in me.children(recursive=True)
                    if p.pid not in keep and not (p.ppid() == me.pid and any(
                        k in " ".join(p.cmdline()) for k in ("forkserver", "resource_tracker")))]
        except psutil.Error:
            left = [None]
        if not left:
            break
        time.sleep(0.05)
    return time.perf_counter() - t0


class CpuSampler:
    """CPU time of every thread of this process and of every process under it during a sweep
    (psutil, sampled every ``period`` s from a thread of this process, itself counted apart): a
    process that exits between two samples loses at most ``period`` s of its time."""

    def __init__(self, period: float = 0.5) -> None:
        import threading

        import psutil

        self.psutil, self.me, self.period = psutil, psutil.Process(), period
        self.first, self.last, self.cmd, self.parent = {}, {}, {}, {}
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._loop, name="cpu-sampler", daemon=True)
        self.names = {}

    def _snap(self) -> None:
        for p in [self.me] + self.me.children(recursive=True):
            try:
                with p.oneshot():
                    threads, ppid = p.threads(), p.ppid()
                    if p.pid not in self.cmd:
                        self.cmd[p.pid] = " ".join(p.cmdline())
            except self.psutil.Error:
                continue
            self.parent[p.pid] = ppid
            for t in threads:
                key = (p.pid, t.id)
                if key not in self.first:  # born after the start: all its time is the sweep's
                    self.first[key] = (0.0, 0.0) if self.started else (t.user_time, t.system_time)
                self.last[key] = (t.user_time, t.system_time)

    def _loop(self) -> None:
        import threading

        self.names[threading.get_native_id()] = "cpu-sampler"
        while not self.stop.wait(self.period):
            self._snap()

    def __enter__(self):
        self.started = False
        self._snap()
        self.started = True
        self.t0, self.cpu0 = time.perf_counter(), self.psutil.cpu_times()
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        import threading

        self.stop.set()
        self.thread.join()
        self._snap()
        self.wall = time.perf_counter() - self.t0
        c1 = self.psutil.cpu_times()
        self.busy = sum(getattr(c1, k) - getattr(self.cpu0, k) for k in ("user", "system", "nice", "irq", "softirq", "steal")
                        if hasattr(c1, k))
        self.names.update({t.native_id: t.name for t in threading.enumerate() if t.native_id not in self.names})

    def table(self, workers: dict[int, str], runs: int) -> list[tuple[str, float]]:
        """``(label, CPU seconds)`` per process and thread of interest: this process's threads
        (``IO loop``: the client's and, for a LocalCluster, the scheduler's and the nannies' event
        loop), each worker's run thread and event loop (``workers``: pid -> name; else the pool's
        processes), the sampler apart."""
        rows: dict[str, float] = {}
        for (pid, tid), (u1, s1) in self.last.items():
            u0, s0 = self.first[(pid, tid)]
            cpu = (u1 - u0) + (s1 - s0)
            if pid == self.me.pid:
                name = self.names.get(tid, "")
                label = ("this process: sampler (the benchmark's own)" if name == "cpu-sampler" else
                         "this process: main thread (sweep loop, rows written)" if name == "MainThread" else
                         "this process: IO loop (client; LocalCluster: scheduler, nannies)" if name == "IO loop" else
                         "this process: other threads")
            elif pid in workers:
                label = f"{workers[pid]}: " + ("event loop (main thread)" if tid == pid else "threads running the runs")
            elif "forkserver" in self.cmd.get(pid, "") and self.parent.get(pid) == self.me.pid:
                label = "fork server (imports, forks)"
            elif "forkserver" in self.cmd.get(pid, ""):
                label = "pool workers (each run)"
            else:
                label = "other processes under this one"
            rows[label] = rows.get(label, 0.0) + cpu
        return sorted(rows.items())


def sweep(sweep_path: Path, out: Path, workers: int | None, scheduler=None, cpu: bool = False, keep=()) -> dict:
    """One sweep into ``out``, once the previous engine's processes are gone (:func:`settle`): total,
    start and steady wall, runs, the rows' mean task time; ``cpu``: the :class:`CpuSampler` too."""
    from fmu_driver.sweep import run_sweep

    stamps = []
    waited = settle(keep)
    sampler = CpuSampler() if cpu else None
    if sampler:
        sampler.__enter__()
    busy0 = _busy()
    t0 = time.perf_counter()
    result = run_sweep(sweep_path, out, workers=workers, scheduler=scheduler, progress=False,
                       on_row=lambda row: stamps.append((time.perf_counter() - t0, row["wall_time_s"])))
    total = time.perf_counter() - t0
    busy = (_busy() - busy0) / total
    if sampler:
        sampler.__exit__(None, None, None)
    assert result.failed == 0 and result.ran == len(stamps), (result.failed, result.ran)
    start = stamps[0][0] - stamps[0][1]
    return {"total": total, "start": start, "steady": total - start, "runs": result.ran,
            "task": sum(w for _, w in stamps) / len(stamps), "settle": waited, "cpu": sampler, "busy": busy}


def _busy() -> float:
    """CPU seconds the whole machine has been busy (all processes, all CPUs; psutil)."""
    import psutil

    c = psutil.cpu_times()
    return sum(getattr(c, k, 0.0) for k in ("user", "system", "nice", "irq", "softirq", "steal"))


def timed_task(task: dict, thread: bool = False) -> tuple[str, float, float, int, float]:
    """``run_task`` on ``task``: status, wall time, CPU time (of this process, all its threads; of
    this thread if ``thread``), minor page faults and system time of the process."""
    import resource

    from fmu_driver.sweep.worker import run_task

    clock = time.thread_time if thread else time.process_time
    r0, t0, c0 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter(), clock()
    row = run_task(task, {})
    t1, c1, r1 = time.perf_counter(), clock(), resource.getrusage(resource.RUSAGE_SELF)
    return row["status"], t1 - t0, c1 - c0, r1.ru_minflt - r0.ru_minflt, r1.ru_stime - r0.ru_stime


def worker_overhead(client, sweep_path: Path, n: int) -> dict[str, tuple[float, ...]]:
    """Medians of one run here, on a worker set up as the sweep sets it up, on one as Dask leaves it.

    The rounds alternate the three, one run at a time (each in turn first, second and third),
    each round on its own scenario of the sweep: wall, CPU, page faults, system time.
    """
    import statistics

    from fmu_driver.sweep import expand, load_sweep
    from fmu_driver.sweep.dask_plugin import SweepPlugin, restore_callbacks, slow_callbacks
    from fmu_driver.sweep.worker import warm_up

    sw = load_sweep(sweep_path)
    specs, _ = expand(sw)
    tasks = [{"id": s.id, "doc": s.doc, "base": str(sw.base), "files": s.files, "traces": False,
              "supervised": False} for s in specs[:n + 1]]
    tuned, plain = sorted(client.scheduler_info()["workers"])[:2]

    def setup(dask_worker):
        SweepPlugin().setup(dask_worker)

    def teardown(dask_worker):
        SweepPlugin().teardown(dask_worker)

    # this process runs the LocalCluster's scheduler and nannies: their event loop's tick and memory
    # monitor slowed as a sweep slows them, so that they interrupt the plain process's run no more
    # than during a sweep
    cluster = getattr(client, "cluster", None)
    servers = [cluster.scheduler, *cluster.workers.values()] if cluster is not None else []
    slowed = [(server, slow_callbacks(server)) for server in servers]
    client.run(warm_up)
    client.run(setup, workers=[tuned])
    try:
        for w in (tuned, plain):  # each worker's first run (its FMU build or cache look-up) untimed
            client.submit(timed_task, tasks[0], workers=[w], pure=False).result()
        timed_task(tasks[0], True)
        times: dict[str, list] = {"here": [], "tuned": [], "plain": []}
        for k, t in enumerate(tasks[1:]):
            order = ["here", "tuned", "plain"]
            for name in order[k % 3:] + order[:k % 3]:  # each first, second and third in turn
                w = {"tuned": tuned, "plain": plain}.get(name)
                times[name].append(timed_task(t, True) if w is None else
                                   client.submit(timed_task, t, workers=[w], pure=False).result())
    finally:
        client.run(teardown, workers=[tuned])
        for server, previous in slowed:
            restore_callbacks(server, previous)
    assert all(r[0] == "ok" for v in times.values() for r in v)
    return {k: tuple(statistics.median(r[i] for r in v) for i in range(1, 5)) for k, v in times.items()}


def print_overhead(over: dict, n: int) -> None:
    """The table of :func:`worker_overhead`."""
    here = over["here"]
    print(f"a run on a worker vs in the plain process (median of {n}, one run at a time, alternated; "
          "CPU: this thread here, the whole worker process there):")
    print("| where | wall [ms] | CPU [ms] | wall / plain process | CPU / plain process | minor page faults | "
          "system time [ms] |")
    print("|---|---|---|---|---|---|---|")
    for name, label in (("here", "plain process"), ("tuned", "cluster worker as the sweep sets it up (profiler "
                        "paused, malloc keeps freed memory, tick and memory monitor once a second)"), ("plain", "cluster worker as Dask leaves it")):
        wall, cpu, faults, system = over[name]
        print(f"| {label} | {wall * 1e3:.1f} | {cpu * 1e3:.1f} | {wall / here[0]:.3f} | {cpu / here[1]:.3f} | "
              f"{faults:.0f} | {system * 1e3:.1f} |")
    print()


def print_cpu(rnd: dict, workers: dict[int, str]) -> None:
    """The :class:`CpuSampler` table of each sweep of a round: CPU per run of each process and thread."""
    print("CPU time during each sweep of the last round, per run [ms] (psutil, every thread of this process and "
          "of every process under it; 'machine': all CPUs' busy time, the other helpers' processes included):")
    names = list(rnd)
    print("| process / thread | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    tables = {n: dict(rnd[n]["cpu"].table(workers if "Cluster" in n or "same" in n else {}, rnd[n]["runs"]))
              for n in names}
    for label in sorted({lab for t in tables.values() for lab in t}):
        print(f"| {label} | " + " | ".join(f"{tables[n][label] / rnd[n]['runs'] * 1e3:.1f}" if label in tables[n]
                                           else "" for n in names) + " |")
    print("| **all of the sweep's processes** | " + " | ".join(
        f"**{sum(tables[n].values()) / rnd[n]['runs'] * 1e3:.1f}**" for n in names) + " |")
    print("| machine (all processes) | " + " | ".join(f"{rnd[n]['cpu'].busy / rnd[n]['runs'] * 1e3:.1f}"
                                                   for n in names) + " |")
    print("| steady wall per run | " + " | ".join(f"{rnd[n]['steady'] / rnd[n]['runs'] * 1e3:.1f}" for n in names) + " |")
    print()


def dask_per_task(client, n: int) -> float:
    """Wall per no-op task on ``client``'s cluster (submit, schedule, run, gather)."""
    import operator

    client.gather(client.map(operator.add, range(100), range(100), pure=False))  # warm
    t0 = time.perf_counter()
    client.gather(client.map(operator.add, range(n), range(n), pure=False))
    return (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--duration", type=float, default=60.0, help="run.duration [s] (the scenario's: 60)")
    ap.add_argument("--direct", type=int, default=40, help="runs timed in this process for 'the run itself'")
    ap.add_argument("--tasks", type=int, default=5000, help="no-op Dask tasks for the per-task overhead")
    ap.add_argument("--overhead", type=int, default=20, help="rounds of the run-on-a-worker vs plain-process timing")
    ap.add_argument("--repeat", type=int, default=1, help="rounds of the four sweeps, alternated; each "
                    "engine's best round is shown (a loaded machine: take 3); 0: only the run on a worker vs "
                    "the plain process")
    ap.add_argument("--cpu", action="store_true", help="the CPU time of every process and thread during each "
                    "sweep of the last round (psutil, sampled every 0.5 s)")
    ap.add_argument("--no-baseline", action="store_true", help="leave out the cluster sweep as before "
                    "(one run per task, workers as Dask leaves them)")
    args = ap.parse_args()
    load0 = os.getloadavg()
    folder = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    f = sweep_file(folder, args.runs, args.duration)
    t_run = direct(f, args.direct)
    from fmu_driver.sweep import expand, load_sweep
    from fmu_driver.sweep.engines import DaskCluster

    t0 = time.perf_counter()
    expand(load_sweep(f))
    t_expand = time.perf_counter() - t0
    import distributed

    if args.repeat == 0:  # the run on a worker vs the plain process only
        with distributed.LocalCluster(processes=True, n_workers=2, threads_per_worker=1, dashboard_address=None,
                                      silence_logs=40) as cluster, distributed.Client(cluster) as client:
            over = worker_overhead(client, f, args.overhead)
        print(f"load average (1 / 5 min) before {load0[0]:.1f} / {load0[1]:.1f}, after "
              f"{os.getloadavg()[0]:.1f} / {os.getloadavg()[1]:.1f}")
        print_overhead(over, args.overhead)
        shutil.rmtree(folder, ignore_errors=True)
        return
    rounds: list[dict] = []
    sizes: list[int] = []
    workers: dict[int, str] = {}
    for k in range(args.repeat):
        res = {}
        cpu = args.cpu and k == args.repeat - 1
        for w in (1, 2):
            res[f"local pool, {w} worker{'s' * (w > 1)}"] = sweep(f, folder / f"local{w}-{k}", w, cpu=cpu)
        # a cluster of its own per round, up only while it is measured (an idle cluster costs the others CPU)
        with distributed.LocalCluster(processes=True, n_workers=2, threads_per_worker=1, dashboard_address=None,
                                      silence_logs=40) as cluster, distributed.Client(cluster) as client:
            engine = DaskCluster(client)  # what run_sweep(scheduler=client) and --scheduler use
            before = DaskCluster(client, batch_seconds=0, tune_workers=False)
            order = [("Dask LocalCluster, 2 workers", engine)]
            if not args.no_baseline:
                order.append(("same, one run per task, workers as Dask leaves them", before))
            pids = client.run(os.getpid)
            workers = {pid: f"worker {i + 1}" for i, pid in enumerate(pids[a] for a in sorted(pids))}
            for i, (name, eng) in enumerate(order if k % 2 == 0 else order[::-1]):
                res[name] = sweep(f, folder / f"cluster{i}-{k}", None, scheduler=eng, cpu=cpu, keep=set(workers))
            sizes = [len(b) for b in engine.batches]
            if k == args.repeat - 1:
                over = worker_overhead(client, f, args.overhead)
                per_task = dask_per_task(client, args.tasks)
        rounds.append(res)
    res = {name: min((r[name] for r in rounds), key=lambda r: r["steady"] / r["runs"]) for name in rounds[0]}
    cluster_name = "Dask LocalCluster, 2 workers"
    task_ratio = [r[cluster_name]["task"] / r["local pool, 2 workers"]["task"] for r in rounds]
    load1 = os.getloadavg()
    shutil.rmtree(folder, ignore_errors=True)

    print(f"{args.runs} runs of lane_keeping_crosswind, run.duration {args.duration:g} s; {platform.machine()}, "
          f"{os.cpu_count()} CPUs; load average (1 / 5 min) before {load0[0]:.1f} / {load0[1]:.1f}, "
          f"after {load1[0]:.1f} / {load1[1]:.1f}")
    print(f"the run itself (run_scenario in this process, mean of {args.direct}): {t_run * 1e3:.0f} ms; "
          f"expansion and checks of the sweep: {t_expand / args.runs * 1e3:.1f} ms per run")
    print(f"the cluster sweep's Dask tasks: {len(sizes)} for {sum(sizes)} runs, {min(sizes)}-{max(sizes)} runs each")
    print()
    if args.repeat > 1:
        print(f"best of {args.repeat} rounds (steady wall per run); the rounds' steady speed-ups vs the same "
              "round's 1 local worker:")
        for name in rounds[0]:
            print(f"  {name}: " + ", ".join(f"{r['local pool, 1 worker']['steady'] / r[name]['steady']:.2f}x"
                                           for r in rounds))
        print("  task on the worker per run, LocalCluster / local pool of 2 (both cores busy in both; moved less than "
              "the speed-ups by a light other load, not by a heavy one): " + ", ".join(f"{x:.3f}" for x in task_ratio))
        print("  the machine's busy cores during each sweep (all processes; the 1-worker sweep alone on the machine: "
              "about 1.0, more: other load): " +
              "; ".join(", ".join(f"{r[n]['busy']:.2f}" for n in r) for r in rounds))
        print("  waited for the previous engine's processes to go before each sweep [s]: " +
              "; ".join(", ".join(f"{r[n]['settle']:.1f}" for n in r) for r in rounds))
    print("| engine | wall [s] | start [s] | steady wall per run [ms] | speed-up vs 1 local worker, steady (total) "
          "| task on the worker per run [ms] | gap per run [ms] | sweep overhead per run |")
    print("|---|---|---|---|---|---|---|---|")
    base = res["local pool, 1 worker"]
    figures = {}
    for name, r in res.items():
        w = 1 if name.endswith("1 worker") else 2
        per = r["steady"] / r["runs"]
        gap = per * w - r["task"]  # a worker's time per run not spent in its task: dispatch, rows, idle
        o = gap + t_expand / args.runs
        figures[name] = (base["steady"] / r["steady"], o / t_run)
        print(f"| {name} | {r['total']:.1f} | {r['start']:.1f} | {per * 1e3:.0f} | "
              f"{base['steady'] / r['steady']:.2f}x ({base['total'] / r['total']:.2f}x) | {r['task'] * 1e3:.0f} | "
              f"{gap * 1e3:.1f} | {o * 1e3:.1f} ms = {o / t_run:.1%} of the run |")
    print()
    if args.cpu:
        print_cpu(rounds[-1], workers)
    print_overhead(over, args.overhead)
    rate = 1.0 / per_task
    print(f"Dask per-task overhead (LocalCluster, 2 workers, {args.tasks} no-op tasks, client.map + gather): "
          f"{per_task * 1e6:.0f} us -> {rate:.0f} tasks/s")
    print(f"on paper, 100 workers at {t_run * 1e3:.0f} ms per run: {100 * 3600 / t_run:.3g} runs/h; with one run "
          f"per task the scheduler limits when workers / run time > tasks/s, at about {rate * t_run:.0f} workers "
          f"here; with the sweep's batches of ~{engine.batch_seconds:g} s, at about {rate * engine.batch_seconds:.0f}")
    print()
    print("targets (issue 15; steady speed-up: per run, the start of the pool or of the workers' imports excluded):")
    for name, limit in (("local pool, 2 workers", None), ("Dask LocalCluster, 2 workers", None)):
        speed, o = figures[name]
        print(f"  {name} vs 1 local worker: {speed:.2f}x (>= 1.8x: {'met' if speed >= 1.8 else 'NOT met'}); "
              f"sweep overhead {o:.1%} of the run (< 5 %: {'met' if o < 0.05 else 'NOT met'})")
    print(f"  task on the worker per run, LocalCluster / local pool of 2: {min(task_ratio):.3f} (best round; "
          "1.000: a run costs on a cluster worker what it costs in a pool process)")
    print(f"  load average now {os.getloadavg()[0]:.1f} (speed-ups need two free cores; the lead measures quiet)")


if __name__ == "__main__":
    main()
