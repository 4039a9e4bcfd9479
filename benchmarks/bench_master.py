"""Master overhead: the 90 s pitch scenario (h = 0.01 s, rerun off; with and without the results file) vs a bare
fmpy loop over the same aircraft FMU with a trivial proportional controller, in one run.

Usage: ``python benchmarks/bench_master.py [--repeat N] [--whole-only]``. Prints a table (best of
N, wall s). Targets (issue 4): scenario <= 3x the bare loop and < 1 s; (issue 13) the whole
supervised ``fmu-driver run`` within 1.15x of ``--in-process`` (the two alternate, so that a
change of the machine's load hits both; every figure, their spread and the load average are
printed, as on a shared machine the best of N is what the code costs).
"""

from __future__ import annotations

from fmu_driver.blas_threads import one_blas_thread

one_blas_thread()  # as the CLI: before numpy is first imported (a spinning BLAS thread doubled the CPU time)

import argparse
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

import vehicle_fmus
from fmu_driver.record.results import ResultsSink
from fmu_driver.scenario import build, load

ROOT = Path(__file__).resolve().parents[1]
H, DURATION = 0.01, 90.0


def bare_fmpy_loop(fmu_path: str) -> float:
    """fmpy directly: setReal / doStep / getReal per step, u = K (f_t - theta) (one-step delay)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(fmu_path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(fmu_path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier)
    n = int(round(DURATION / H))
    f_t = 0.02 * np.sin(0.5 * H * np.arange(n))
    theta = np.empty(n)
    t0 = time.perf_counter()
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    u, vr_u, vr_th = 0.0, [vr["u"]], [vr["theta"]]
    for k in range(n):
        theta[k] = fmu.getReal(vr_th)[0]
        fmu.setReal(vr_u, [u])
        fmu.doStep(k * H, H)
        u = -0.2 * (f_t[k] - theta[k])
    wall = time.perf_counter() - t0
    fmu.terminate()
    fmu.freeInstance()
    return wall


def scenario_run(out: Path | None) -> tuple[float, int]:
    """The scenario through the master; ``out``: also write results.parquet there."""
    sc = load(ROOT / "scenarios" / "pitch_tracking.toml")
    sinks = [ResultsSink(out / "results.parquet")] if out is not None else []
    master = build(sc, progress=False).master()
    t0 = time.perf_counter()
    res = master.run(DURATION, sinks=sinks)
    return time.perf_counter() - t0, len(res.names)


def whole_run(out: Path, supervised: bool) -> float:
    """``fmu-driver run`` of the 90 s pitch scenario (``--no-rerun``) as a fresh process, as a user
    runs it: supervised (FMUs in a worker process) or ``--in-process``. Fresh processes on both
    sides, so neither profits from caches of an earlier repetition in the same interpreter."""
    import subprocess
    import sys

    argv = [sys.executable, "-m", "fmu_driver.cli", "run", str(ROOT / "scenarios" / "pitch_tracking.toml"),
            "--out", str(out), "--no-rerun"] + ([] if supervised else ["--in-process"])
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, capture_output=True)
    return time.perf_counter() - t0


def whole_runs(folder: Path, repeat: int) -> tuple[list[float], list[float]]:
    """``repeat`` pairs of :func:`whole_run`, in-process and supervised alternating."""
    inproc, superv = [], []
    for i in range(repeat):
        inproc.append(whole_run(folder / f"i{i}", False))
        superv.append(whole_run(folder / f"s{i}", True))
    return inproc, superv


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--whole-only", action="store_true", help="only the whole-run rows (issue 13)")
    args = ap.parse_args()
    if args.whole_only:
        import os

        with tempfile.TemporaryDirectory() as tmp:
            load0 = os.getloadavg()[0]
            inproc, superv = whole_runs(Path(tmp), args.repeat)
            load1 = os.getloadavg()[0]
        wi, ws = min(inproc), min(superv)
        print(f"load average (1 min) {load0:.1f} before, {load1:.1f} after, on {os.cpu_count()} cores")
        print("in-process [s]:", " ".join(f"{t:.2f}" for t in inproc))
        print("supervised [s]:", " ".join(f"{t:.2f}" for t in superv))
        print(f"best {wi:.2f} / {ws:.2f} s: ratio {ws / wi:.2f} (target <= 1.15: "
              f"{'met' if ws / wi <= 1.15 else 'NOT met'}); medians {np.median(inproc):.2f} / "
              f"{np.median(superv):.2f} s: ratio {np.median(superv) / np.median(inproc):.2f}")
        return
    fmu = str(vehicle_fmus.build("aircraft_pitch", "2.0"))
    bare, scen, scen_file = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        n_sig = 0
        for i in range(args.repeat):
            bare.append(bare_fmpy_loop(fmu))
            w, n_sig = scenario_run(None)
            scen.append(w)
            scen_file.append(scenario_run(Path(tmp) / str(i))[0])
        inproc, superv = whole_runs(Path(tmp), args.repeat)
    b, s, sf = min(bare), min(scen), min(scen_file)
    wi, ws = min(inproc), min(superv)
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}")
    print(f"| case | wall [s] (best of {args.repeat}) | per step [us] | ratio |")
    print("|---|---|---|---|")
    print(f"| bare fmpy loop + P controller (results kept in memory) | {b:.3f} | {b / 9000 * 1e6:.1f} | 1.00 |")
    print(f"| pitch scenario through Master, LQG driver, {n_sig} signals kept in memory | {s:.3f} | "
          f"{s / 9000 * 1e6:.1f} | {s / b:.2f} |")
    print(f"| same, also writing results.parquet | {sf:.3f} | {sf / 9000 * 1e6:.1f} | {sf / b:.2f} |")
    print(f"| whole `fmu-driver run` (load, build, run, results file), --in-process | {wi:.3f} | | 1.00 |")
    print(f"| same, supervised (FMUs in a worker process, rows to the parent per chunk) | {ws:.3f} | | "
          f"{ws / wi:.2f} (target <= 1.15: {'met' if ws / wi <= 1.15 else 'NOT met'}) |")
    print(f"targets (rerun off, in memory): ratio <= 3 -> {'met' if s / b <= 3 else 'NOT met'}; "
          f"wall < 1 s -> {'met' if s < 1 else 'NOT met'}")


if __name__ == "__main__":
    main()
