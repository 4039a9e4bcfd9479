"""Cost of one step of the exported driver FMU (issue 14), measured two ways.

1. Inside C: a small C harness (compiled here with ``cc``) loads the FMU's binary, and times
   ``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal`` over N steps, for the exported driver and for
   the bundled ``passthrough`` FMU; the difference is the driver's own step.
2. The fmpy step loop (``fmu_driver.fmi`` raw buffers, as ``bench_fmus.py``) of the exported FMU
   minus the same loop over ``passthrough``.

3. ``--system``: the whole pitch scenario (forcing, aircraft, driver) as one container FMU
   (``fmu-driver export pitch_tracking --system``) against one pass-through FMU, both stepped by
   fmpy for the same 9000 steps (90 s at 0.01 s): ``fmpy.simulate_fmu`` end to end (extract,
   instantiate, step, record every step) and the bare step loop (doStep + getReal of every
   output; the pass-through also gets its setReal). Target: the container within 2x, end to end.
   Then the start-up split: the 1-step ``simulate_fmu`` profiled phase by phase (:data:`PHASES`).

Usage: python benchmarks/bench_export.py [--steps N] [--repeat R] [--system]
Prints a markdown table; the target is <= 1 us per step of the pilot driver (noise on).
"""

from __future__ import annotations

from fmu_driver.blas_threads import one_blas_thread

one_blas_thread()  # as the CLI: before numpy is first imported (a spinning BLAS thread doubled the CPU time)

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

import vehicle_fmus
from fmi_loop import step_loop_seconds
from fmu_driver.export.driver_fmu import export_driver
from fmu_driver.fmi import Fmu
from fmu_driver.model import PilotTask, design
from fmu_driver.model.params import DriverParams
from fmu_driver.tasks import PilotInterface

HARNESS = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
typedef void *C;
typedef struct { void *logger, *alloc, *free, *step; void *env; } Callbacks;
static void logger(void *e, const char *n, int s, const char *c, const char *m, ...) { (void)e; (void)n; (void)s; (void)c; fprintf(stderr, "%s\n", m); }
int main(int argc, char **argv)
{
    void *lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 1; }
    const char *guid = argv[2];
    int nin = atoi(argv[3]), nout = atoi(argv[4]);
    unsigned vin[8], vout[8];
    for (int i = 0; i < nin; i++) vin[i] = (unsigned)atoi(argv[5 + i]);
    for (int i = 0; i < nout; i++) vout[i] = (unsigned)atoi(argv[5 + nin + i]);
    long n = atol(argv[5 + nin + nout]);
    double h = atof(argv[6 + nin + nout]);
    C (*inst)(const char *, int, const char *, const char *, const Callbacks *, int, int) = dlsym(lib, "fmi2Instantiate");
    int (*setup)(C, int, double, double, int, double) = dlsym(lib, "fmi2SetupExperiment");
    int (*enter)(C) = dlsym(lib, "fmi2EnterInitializationMode");
    int (*exit_)(C) = dlsym(lib, "fmi2ExitInitializationMode");
    int (*set)(C, const unsigned *, size_t, const double *) = dlsym(lib, "fmi2SetReal");
    int (*get)(C, const unsigned *, size_t, double *) = dlsym(lib, "fmi2GetReal");
    int (*step)(C, double, double, int) = dlsym(lib, "fmi2DoStep");
    Callbacks cb = {(void *)logger, (void *)calloc, (void *)free, NULL, NULL};
    C c = inst("bench", 1, guid, "", &cb, 0, 0);
    if (!c) return 2;
    setup(c, 0, 0.0, 0.0, 0, 0.0); enter(c); exit_(c);
    double in[8] = {0}, out[8], acc = 0.0, t = 0.0;
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long k = 0; k < n; k++) {
        for (int i = 0; i < nin; i++) in[i] = 0.01 * (double)((k * (i + 3)) % 17) - 0.08;
        if (set(c, vin, nin, in) > 1 || step(c, t, h, 1) > 1 || get(c, vout, nout, out) > 1) return 3;
        acc += out[0];
        t += h;
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("%.6f %g\n", ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / n, acc);
    return 0;
}
"""


def _harness(tmp: Path) -> Path:
    src, exe = tmp / "harness.c", tmp / "harness"
    src.write_text(HARNESS)
    subprocess.run(["cc", "-O2", "-o", str(exe), str(src), "-ldl"], check=True)
    return exe


def c_ns_per_step(exe: Path, fmu_path: Path, inputs, outputs, steps: int, h: float, tmp: Path) -> float:
    """ns per set/doStep/get iteration of ``fmu_path`` (FMI 2) timed inside the C harness."""
    with Fmu(fmu_path) as fmu:
        d = fmu.description
        vrs = [d.scalar[n].valueReference for n in inputs] + [d.scalar[n].valueReference for n in outputs]
        ident, token = d.model_identifier("cs"), d.token
    folder = Path(tempfile.mkdtemp(dir=tmp))
    with zipfile.ZipFile(fmu_path) as z:
        z.extractall(folder)
    lib = next(folder.glob(f"binaries/*/{ident}.*"))
    out = subprocess.run([str(exe), str(lib), token, str(len(inputs)), str(len(outputs)), *map(str, vrs),
                          str(steps), repr(h)], check=True, capture_output=True, text=True).stdout
    return float(out.split()[0])


def fmpy_us_per_step(fmu_path: Path, inputs, outputs, steps: int, h: float) -> float:
    """us per iteration of the fmpy loop (``fmi_loop.step_loop_seconds``, as ``bench_fmus.py``)."""
    return step_loop_seconds(fmu_path, inputs, outputs, steps, h) / steps * 1e6


def simulate_seconds(fmu_path: Path, steps: int, h: float) -> float:
    """Wall time of ``fmpy.simulate_fmu`` over ``steps`` steps, every step recorded."""
    import fmpy

    start = time.perf_counter()
    r = fmpy.simulate_fmu(str(fmu_path), stop_time=steps * h, step_size=h, output_interval=h)
    elapsed = time.perf_counter() - start
    assert len(r) == steps + 1
    return elapsed


def startup_seconds(fmu_path: Path, h: float) -> float:
    """``fmpy.simulate_fmu`` of one step: extracting, loading and instantiating (the fixed cost)."""
    return simulate_seconds(fmu_path, 1, h)


#: the start-up phases of ``fmpy.simulate_fmu``: (label, the fmpy functions doing it as (file suffix, name))
PHASES = (
    ("read + validate modelDescription.xml", (("fmpy/__init__.py", "supported_platforms"),
                                              ("fmpy/model_description.py", "read_model_description"))),
    ("extract (unzip into a temporary folder)", (("fmpy/__init__.py", "extract"),)),
    ("load the binary, bind its functions", (("fmpy/simulation.py", "instantiate_fmu"),)),
    ("fmi2Instantiate (container: read container.json, load + instantiate the components)",
     (("fmpy/fmi2.py", "instantiate"),)),
    ("setupExperiment, enter/exitInitializationMode", (("fmpy/fmi2.py", "setupExperiment"),
                                                        ("fmpy/fmi2.py", "enterInitializationMode"),
                                                        ("fmpy/fmi2.py", "exitInitializationMode"))),
    ("freeInstance", (("fmpy/fmi2.py", "freeInstance"),)),
    ("remove the temporary folder", (("shutil.py", "rmtree"),)),
)


def startup_split(fmu_path: Path, h: float, repeat: int) -> dict[str, float]:
    """Seconds per start-up phase (:data:`PHASES`) of ``fmpy.simulate_fmu`` of one step, best of ``repeat``.

    Each run is profiled with :mod:`cProfile` (cumulative time of the fmpy functions doing the
    phase); "load the binary" is ``instantiate_fmu`` less its ``fmi2Instantiate``. The profiler
    slows the Python-heavy phases (binding the functions), so the phases are a split; the
    unprofiled 1-step ``simulate_fmu`` is the total.
    """
    import cProfile
    import pstats

    import fmpy

    funcs = {f: label for label, fs in PHASES for f in fs}
    best: dict[str, float] = {}
    for _ in range(repeat):
        prof = cProfile.Profile()
        prof.enable()
        fmpy.simulate_fmu(str(fmu_path), stop_time=h, step_size=h, output_interval=h)
        prof.disable()
        row = dict.fromkeys((label for label, _ in PHASES), 0.0)
        for (file, _, func), (_, _, _, cumulative, _) in pstats.Stats(prof).stats.items():
            for (suffix, name), label in funcs.items():
                if func == name and file.replace("\\", "/").endswith(suffix):
                    row[label] += cumulative
        row[PHASES[2][0]] -= row[PHASES[3][0]]
        for label, t in row.items():
            best[label] = min(best.get(label, t), t)
    return best


def system_table(repeat: int, steps: int = 9000) -> None:
    """Item 3 of the module docstring: the pitch scenario's container against one pass-through FMU."""
    from fmu_driver.bundled import resolve
    from fmu_driver.export.container import export_system
    from fmu_driver.scenario import build, load

    run = build(load(resolve("pitch_tracking")), progress=False)
    h = run.step
    with tempfile.TemporaryDirectory() as tmp:
        container = export_system(run, Path(tmp) / "pitch_system.fmu")
        passthrough = vehicle_fmus.build("passthrough", "2.0")
        with Fmu(container) as fmu:
            outs = [v.name for v in fmu.description.md.modelVariables if v.causality == "output"]
        fmus = {"container": (container, ([], outs)), "passthrough": (passthrough, (["u"], ["y"]))}
        times: dict = {k: ([], [], []) for k in fmus}
        for _ in range(repeat):             # the two FMUs in turn, so that a change of load hits both
            for key, (f, io) in fmus.items():
                for i, t in enumerate((simulate_seconds(f, steps, h), startup_seconds(f, h),
                                       step_loop_seconds(f, *io, steps, h, 0.01 * np.arange(steps)))):
                    times[key][i].append(t)
        best = {k: tuple(min(t) for t in v) for k, v in times.items()}
        split = {k: startup_split(f, h, repeat) for k, (f, _) in fmus.items()}
        size = {k: f.stat().st_size for k, f in (("container", container), ("passthrough", passthrough))}
    load_avg = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"Pitch scenario as one container FMU ({', '.join(c.name for c in run.components)}; "
          f"{len(outs)} outputs) vs one pass-through FMU, {steps} steps of {h} s, best of {repeat}; "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load average {load_avg}\n")
    print("| measured | container (whole loop) | passthrough | ratio |")
    print("|---|---:|---:|---:|")
    for i, what in enumerate(("`fmpy.simulate_fmu`, end to end (the target)", "`fmpy.simulate_fmu` of 1 step (start-up)",
                              "fmpy step loop (doStep + getReal)")):
        c, p = best["container"][i], best["passthrough"][i]
        print(f"| {what} | {c * 1e3:.1f} ms | {p * 1e3:.1f} ms | **{c / p:.2f}x** |")
    print(f"\nStart-up split: the 1-step `simulate_fmu` under cProfile, best of {repeat} per phase; FMU files "
          f"{size['container'] / 1e6:.2f} MB and {size['passthrough'] / 1e6:.3f} MB.\n")
    print("| start-up phase | container | passthrough |")
    print("|---|---:|---:|")
    for label, _ in PHASES:
        print(f"| {label} | {split['container'][label] * 1e3:.2f} ms | {split['passthrough'][label] * 1e3:.2f} ms |")
    print(f"| sum | {sum(split['container'].values()) * 1e3:.2f} ms | "
          f"{sum(split['passthrough'].values()) * 1e3:.2f} ms |")
    ratio = best["container"][0] / best["passthrough"][0]
    print(f"\nTarget: the container within 2x of the pass-through, `fmpy.simulate_fmu` end to end: "
          f"{ratio:.2f}x ({'met' if ratio <= 2.0 else 'NOT met'}).")


def pilot_design(dt: float = 0.01):
    """The bundled pitch scenario's pilot (Zaal et al. 2009a task, seed paper's parameter ranges)."""
    params = DriverParams(q_delta=0.05, V_e=2e-3, V_omega=5e-3, W=2e-3, tau_vi=0.23, tau_ve=0.155,
                          omega_nm=11.0, zeta_nm=0.25)
    return design(PilotTask.zaal2009a(), params, dt)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--repeat", type=int, default=5, help="best of R")
    parser.add_argument("--system", action="store_true", help="the pitch scenario's container (item 3)")
    args = parser.parse_args()
    if args.system:
        system_table(args.repeat)
        return
    h = 0.01
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        d = pilot_design(h)
        it = PilotInterface(d)
        driver = export_driver(d, it, tmp / "pilot.fmu", noise=True)
        passthrough = vehicle_fmus.build("passthrough", "2.0")
        exe = _harness(tmp)
        io_drv = ([v.name for v in it.sensed], [it.control.name])
        io_pt = (["u"] * len(io_drv[0]), ["y"])
        c = {k: min(c_ns_per_step(exe, f, *io, args.steps, h, tmp) for _ in range(args.repeat))
             for k, f, io in (("driver", driver, io_drv), ("passthrough", passthrough, io_pt))}
        n_py = max(args.steps // 10, 1000)
        py = {k: min(fmpy_us_per_step(f, *io, n_py, h) for _ in range(args.repeat))
              for k, f, io in (("driver", driver, io_drv), ("passthrough", passthrough, io_pt))}
    n_states = d.A_X.shape[0]
    print(f"Pilot driver (Zaal 2009a task, dt = {h} s, {len(d.raw_inputs)} channels, Kalman states {n_states}), "
          f"noise on, FMI 2.0; {platform.processor() or platform.machine()}, Python {platform.python_version()}\n")
    print("| measured | exported driver | passthrough | driver step |")
    print("|---|---:|---:|---:|")
    print(f"| inside C (set/doStep/get) | {c['driver']:.0f} ns | {c['passthrough']:.0f} ns | "
          f"**{(c['driver'] - c['passthrough']) / 1000:.3f} us** |")
    print(f"| fmpy loop | {py['driver']:.2f} us | {py['passthrough']:.2f} us | "
          f"{py['driver'] - py['passthrough']:.2f} us |")
    print("\nTarget: driver step <= 1 us.")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
