"""Steps per second of each bundled FMU in a set/doStep/get loop on ``fmu_driver.fmi`` (h = 0.01 s),
against the same loop over the trivial ``passthrough`` FMU measured in the same run.

Usage: python benchmarks/bench_fmus.py [--steps N] [--repeat R] [--fmi-version 2|3]
Prints a markdown table; the target is cost ratio <= 2 for every vehicle.
"""

from __future__ import annotations

from fmu_driver.blas_threads import one_blas_thread

one_blas_thread()  # as the CLI: before numpy is first imported (a spinning BLAS thread doubled the CPU time)

import argparse
import platform

import vehicle_fmus
from fmi_loop import step_loop_seconds

IO = {  # (inputs, outputs) the loop sets and reads each step
    "passthrough": (["u"], ["y"]),
    "aircraft_pitch": (["u", "f_d"], ["theta", "q"]),
    "single_track_linear": (["delta_sw", "F_w"], ["x", "y", "psi", "v", "r", "a_y"]),
    "single_track_nonlinear": (["delta_sw", "F_w"], ["x", "y", "psi", "v", "r", "a_y"]),
}


def steps_per_second(name: str, fmi_version: str, steps: int, h: float = 0.01, width: str | None = None) -> float:
    """Rate of ``steps`` iterations of set (Real/Float64 buffer), doStep, get (``fmi_loop.py``).

    ``width`` (passthrough only): set/get as many values as model ``width`` does (by
    repeating u and y), so that the baseline has the same ctypes marshalling cost.
    """
    inputs, outputs = IO[name]
    if width:
        inputs, outputs = [inputs[0]] * len(IO[width][0]), [outputs[0]] * len(IO[width][1])
    return steps / step_loop_seconds(vehicle_fmus.build(name, fmi_version), inputs, outputs, steps, h)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=5, help="interleaved repeats; the best rate counts")
    parser.add_argument("--fmi-version", default="2.0")
    args = parser.parse_args()
    models = vehicle_fmus.available()
    runs = [("passthrough", None)] + [("passthrough", m) for m in models] + [(m, None) for m in models]
    best = {r: 0.0 for r in runs}
    for _ in range(args.repeat):  # interleave so machine-load drift hits all FMUs alike
        for name, width in runs:
            best[name, width] = max(best[name, width], steps_per_second(name, args.fmi_version, args.steps, width=width))
    base = best["passthrough", None]
    print(f"FMI {args.fmi_version}, h = 0.01 s, {args.steps} steps x best of {args.repeat}, "
          f"{platform.processor() or platform.machine()}, Python {platform.python_version()}\n")
    print("| FMU | in/out per step | steps/s | cost vs passthrough 1/1 | cost vs passthrough, same in/out |")
    print("|---|:---:|---:|---:|---:|")
    print(f"| passthrough | 1/1 | {base:,.0f} | 1.00x | 1.00x |")
    for m in models:
        io = f"{len(IO[m][0])}/{len(IO[m][1])}"
        r1, r2 = base / best[m, None], best["passthrough", m] / best[m, None]
        print(f"| {m} | {io} | {best[m, None]:,.0f} | {r1:.2f}x | {r2:.2f}x |")
    print("\nTarget: each vehicle at most 2x the pass-through loop.")


if __name__ == "__main__":
    main()
