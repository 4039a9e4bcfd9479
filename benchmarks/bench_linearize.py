"""Wall time of ``linearize`` on each bundled vehicle FMU, both routes (target: < 1 s each).

Baseline in the same run: one fmpy ``instantiate / setupExperiment / initialise / terminate /
freeInstance`` of the same FMU (the floor any linearisation pays), so the ratio column is
comparable across machines. Median of ``--repeat`` runs (default 5). Prints a Markdown table.

    /tmp/venv/bin/python benchmarks/bench_linearize.py [--repeat 5]
"""

from __future__ import annotations

from fmu_driver.blas_threads import one_blas_thread

one_blas_thread()  # as the CLI: before numpy is first imported (a spinning BLAS thread doubled the CPU time)

import argparse
import os
import platform
import statistics
import time

import vehicle_fmus
from fmu_driver.linearize import linearize
from fmu_driver.linearize.fmu import FmuFile, Instance

CASES = [
    ("aircraft_pitch", "2.0", ["u", "f_d"], ["theta", "q"]),
    ("single_track_linear", "2.0", ["delta_sw", "F_w"], ["y", "psi", "r", "a_y"]),
    ("single_track_nonlinear", "2.0", ["delta_sw", "F_w"], ["y", "psi", "r", "a_y"]),
    ("single_track_nonlinear", "3.0", ["delta_sw", "F_w"], ["y", "psi", "r", "a_y"]),
]


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def baseline(path) -> None:
    with FmuFile(path) as fmu:
        Instance(fmu, "CS").close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}; load average {os.getloadavg()[0]:.1f}; median of {args.repeat}\n")
    print("| FMU | FMI | method | linearise [s] | + validation [s] | baseline [s] | ratio (lin/baseline) "
          "| max FRF error | < 1 s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, version, inputs, outputs in CASES:
        path = vehicle_fmus.build(name, version)
        linearize(path, inputs, outputs, validate=False)  # warm the import and file caches
        t_base = median_time(lambda: baseline(path), args.repeat)
        for method in ("me-jacobian", "cs-identification"):
            t_lin = median_time(lambda: linearize(path, inputs, outputs, method=method, validate=False), args.repeat)
            box = {}
            t_val = median_time(lambda: box.setdefault("m", linearize(path, inputs, outputs, method=method)),
                                args.repeat)
            err = box["m"].quality["max_frf_error"]
            ok = "yes" if t_val < 1.0 else ("lin only" if t_lin < 1.0 else "no")
            print(f"| {name} | {version} | {method} | {t_lin:.3f} | {t_val:.3f} | {t_base:.4f} | "
                  f"{t_lin / t_base:.0f} | {err:.1e} | {ok} |")


if __name__ == "__main__":
    main()
