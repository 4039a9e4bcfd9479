"""``fmu-driver identify``: fit the LQG driver (or the quasi-linear baseline) to tracking data."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import DataError


def _mapping(text: str | None) -> dict | None:
    if not text:
        return None
    out = {}
    for item in text.split(","):
        if "=" not in item:
            raise DataError(f"--mapping: expected name=variable pairs, got '{item}'")
        k, v = item.split("=", 1)
        out[k.strip()] = [s for s in v.strip().split("+")] if "+" in v else v.strip()
    return out


def _fit_kwargs(args) -> dict:
    return dict(dt=args.dt, method=args.method, seed=args.seed, maxiter=args.maxiter, workers=args.workers,
                progress=(lambda line: print(line, file=sys.stderr)) if not args.quiet else None)


def _run_data(args) -> dict:
    from ..model import DriverParams
    from .. import model  # noqa: F401
    from ..identify.controlled_element import fit_controlled_element
    from ..identify.data import load_tracking
    from ..identify.fit import PILOT_MOTION, PILOT_VISUAL, FitCase, ParamSpace, fit, pilot_task_for
    from ..identify.quasilinear import fit_quasilinear

    report = {"trials": []}
    for f in args.files:
        d = load_tracking(f, _mapping(args.mapping), units=args.units, min_duration=args.window)
        runs = [d.average()] if args.run is None else [d.run(args.run)]
        ce = fit_controlled_element(d.window(args.window))
        num, den = ce.tf()
        for r in runs:
            entry = {"file": str(f), "source": r.source, "Hc": ce.describe()}
            ql = fit_quasilinear(r.window(args.window), ce.freq_response, motion=args.motion, sigma=float(ce.K > 0) * 2 - 1)
            entry["quasilinear"] = ql.to_dict()
            if not args.baseline_only:
                task = pilot_task_for(r, num, den, args.motion)
                space = ParamSpace(PILOT_MOTION if args.motion else PILOT_VISUAL, fixed={} if args.motion else {"V_omega": 1e-3, "tau_ve": 0.1})
                entry["lqg"] = fit([FitCase(task, r, args.window)], space, **_fit_kwargs(args)).to_dict()
            report["trials"].append(entry)
    return report


def _run_pitch(args) -> dict:
    from ..identify.fit import PILOT_MOTION, FitCase, ParamSpace, fit
    from ..identify.pitch_experiment import build_trial
    from ..model import PilotTask

    trials = [build_trial(i) for i in args.trials]
    cases = [FitCase(PilotTask.zaal2009a(t.target_scale, t.disturbance_scale, motion=True), t.data, name=f"trial {t.number}") for t in trials]
    space = ParamSpace(PILOT_MOTION)
    report = {"assumptions": "see fmu_driver.identify.pitch_experiment (power split and pilot table are ASSUMED)", "trials": []}
    for t, c in zip(trials, cases):
        r = fit([c], space, **_fit_kwargs(args))
        report["trials"].append({"trial": t.number, "target_fraction": t.target_fraction, **r.to_dict()})
    if args.fixed_set:
        report["fixed_set"] = fit(cases, space, **_fit_kwargs(args)).to_dict()
    return report


def _handler(args) -> int:
    report = _run_pitch(args) if args.what == "pitch" else _run_data(args)
    text = json.dumps(report, indent=1, default=float)
    if args.out:
        Path(args.out).write_text(text + "\n")
    else:
        print(text)
    return 0


def _trials(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(x) for x in text.split(",")]


def register(subparsers) -> None:
    p = subparsers.add_parser("identify", help="identify driver-model parameters from tracking data (JSON out)")
    p.add_argument("what", choices=["data", "pitch"], help="'data': fit files; 'pitch': the seed paper's replication")
    p.add_argument("files", nargs="*", help="data files (.mat or .csv) for 'data'")
    p.add_argument("--mapping", help="name=variable pairs, e.g. t=t,f_t=ft,f_d=fd,u=u,x=x (runs: u=u1+u2)")
    p.add_argument("--units", default="rad", choices=["rad", "deg"])
    p.add_argument("--window", type=float, default=81.92, help="compared window [s] (last part of each run)")
    p.add_argument("--run", type=int, default=None, help="fit one run (0-based) instead of the run average")
    p.add_argument("--motion", action="store_true", help="the operator felt the motion (canal channel)")
    p.add_argument("--baseline-only", action="store_true", help="fit only the quasi-linear baseline")
    p.add_argument("--trials", type=_trials, default=list(range(1, 9)), help="pitch trials, e.g. 1-8 or 1,5,8")
    p.add_argument("--fixed-set", action="store_true", help="pitch: also fit one parameter set to all trials")
    p.add_argument("--method", default="periodic", choices=["periodic", "time"])
    p.add_argument("--dt", type=float, default=0.01)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--maxiter", type=int, default=30, help="differential-evolution generations")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--out", help="write the JSON here (default stdout)")
    p.set_defaults(func=_handler)
