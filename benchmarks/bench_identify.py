"""Wall time of one per-trial LQG fit and of the pitch replication, as ratios to one cost evaluation.

Usage: python benchmarks/bench_identify.py [maxiter] [workers] [--full]
  default: one per-trial fit (trial 5); --full: 8 per-trial fits + the fixed set (seeded with the
  per-trial optima, as ``fmu-driver identify pitch --fixed-set``).
Settings are those of the replication: DE population ~100, ``maxiter`` generations (default 30),
then a multi-start bounded least-squares polish from the 2 best distinct DE members (one per worker).
Targets: one periodic cost evaluation <= 3 ms and the whole replication < 180 s (issue 16; issue 6
had one fit < 120 s, the replication < 900 s), on this 2-core machine.
Prints a Markdown table: what, wall time / result, and the time in units of one evaluation.

One evaluation is timed on distinct parameter sets (the base set with every parameter moved by a
relative 1e-9 k, k = 1..N): a fit case reuses the Riccati solutions of the designs it made last
where their problems are equal (``lqg.design(reuse=)``, a finite-difference Jacobian's steps), and
the same set N times would time that reuse, not an evaluation.  The figure is the median over N;
min and mean are printed beside it.
"""

from fmu_driver.blas_threads import one_blas_thread

one_blas_thread()  # as the CLI: before numpy is first imported

import sys  # noqa: E402
import time  # noqa: E402

from fmu_driver.identify.fit import PILOT_MOTION, ParamSpace, case_cost, fit  # noqa: E402
from fmu_driver.identify.pitch_experiment import build_trial  # noqa: E402
from fmu_driver.model import DriverParams  # noqa: E402

TARGET_EVAL, TARGET_ONE, TARGET_ALL = 3e-3, 120.0, 180.0


def case_for(n):
    return build_trial(n).fit_case()


if __name__ == "__main__":
    maxiter = int(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1].isdigit() else 30
    workers = int(sys.argv[2]) if len(sys.argv) > 2 and sys.argv[2].isdigit() else 2
    kw = dict(maxiter=maxiter, workers=workers, n_polish=2, progress=None)
    c5 = case_for(5)
    p = DriverParams(q_delta=0.05, V_e=1e-3, V_omega=1e-2, W=5e-3, tau_vi=0.18, tau_ve=0.12, omega_nm=11.0, zeta_nm=0.3)
    per, spread = {}, {}
    for m, reps in (("periodic", 200), ("time", 20)):
        case_cost(c5, p, 0.01, m)
        ts = []
        for k in range(1, reps + 1):
            pk = p.replace(**{n: v * (1.0 + 1e-9 * k) for n, v in p.as_dict().items() if n in PILOT_MOTION})
            t0 = time.perf_counter()
            case_cost(c5, pk, 0.01, m)
            ts.append(time.perf_counter() - t0)
        ts.sort()
        per[m] = ts[len(ts) // 2]
        spread[m] = (ts[0], sum(ts) / len(ts))
    print("| what | wall time / result | x one evaluation |\n|---|---|---|")
    ok = "meets" if per["periodic"] <= TARGET_EVAL else "MISSES"
    lo, mean = spread["periodic"]
    print(f"| one cost evaluation, periodic (median of 200 distinct sets; min {lo*1e3:.2f}, mean {mean*1e3:.2f}) | "
          f"{per['periodic']*1e3:.2f} ms ({ok} <= {TARGET_EVAL*1e3:.0f} ms) | 1.0 |")
    print(f"| one cost evaluation, time (90 s dlsim) | {per['time']*1e3:.1f} ms | {per['time']/per['periodic']:.2f} |")
    cases = [case_for(i) for i in range(1, 9)] if "--full" in sys.argv else [c5]
    total, per_trial = 0.0, []
    for c in cases:
        r = fit([c], ParamSpace(PILOT_MOTION), **kw)
        total += r.seconds
        per_trial.append(r.params)
        ok = "meets" if r.seconds < TARGET_ONE else "MISSES"
        print(f"| per-trial fit {c.name} (DE {maxiter} gen, {workers} workers) | {r.seconds:.0f} s, {r.nfev} evals, VAF {r.vaf[0]:.1f} % ({ok} < {TARGET_ONE:.0f} s) | {r.seconds/per['periodic']:.0f} |")
    if "--full" in sys.argv:
        r = fit(cases, ParamSpace(PILOT_MOTION), x0=per_trial, **kw)
        total += r.seconds
        print(f"| fixed set, 8 trials | {r.seconds:.0f} s, VAF {min(r.vaf):.1f}-{max(r.vaf):.1f} % | {r.seconds/per['periodic']:.0f} |")
        ok = "meets" if total < TARGET_ALL else "MISSES"
        print(f"| whole replication | {total:.0f} s ({ok} < {TARGET_ALL:.0f} s) | {total/per['periodic']:.0f} |")
