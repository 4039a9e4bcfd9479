"""``fmu-driver identify``: fit the LQG driver (or the quasi-linear baseline) to tracking data."""

from __future__ import annotations

import contextlib
import json
import sys
from pathlib import Path

from ..errors import DataError, FmuDriverError
from ..outputs import atomic_write_text


def _mapping(text: str | None) -> dict | None:
    """``--mapping`` as a dict: signal name -> variable(s), and optionally ``display``."""
    if not text:
        return None
    out = {}
    for item in text.split(","):
        if "=" not in item:
            raise DataError(f"--mapping: expected name=variable pairs, got '{item}'")
        k, v = item.split("=", 1)
        if k.strip() in out:
            raise DataError(f"--mapping: '{k.strip()}' given twice")
        out[k.strip()] = [s for s in v.strip().split("+")] if "+" in v else v.strip()
    return out


def _fit_kwargs(args, dt: float | None = None) -> dict:
    """Settings of :func:`fit`; the model step is ``--dt``, else ``dt`` (the data's sample time), else 0.01 s."""
    step = args.dt if args.dt is not None else dt if dt is not None else 0.01
    return dict(dt=step, method=args.method, seed=args.seed, maxiter=args.maxiter, workers=args.workers,
                popsize=args.popsize, n_polish=args.n_polish, polish_maxiter=args.polish_maxiter,
                progress=(lambda line: print(line, file=sys.stderr)) if not args.quiet else None)


def _positive(args, *names: str) -> None:
    for name in names:
        v = getattr(args, name)
        if v is not None and not (v > 0 and v < float("inf")):
            raise DataError(f"--{name.replace('_', '-')} {v}: expected a positive number")


def _check_outputs(args) -> None:
    """Output files' folders must exist and be writable before any work is done."""
    from ..outputs import check_writable

    for opt in ("out", "table"):
        v = getattr(args, opt, None)
        if v:
            check_writable(v, f"--{opt}")


def _min_dt() -> tuple[float, float, int]:
    """(the shortest model step, the longest fitted delay, the delay cells): the fitted delays (up to
    the upper bound of tau_vi, tau_ve in identify.fit.BOUNDS) must fit the delay registers of
    limits.MAX_DELAY_CELLS cells (a 1 ns step ran for hours)."""
    from ..identify.fit import BOUNDS
    from ..limits import MAX_DELAY_CELLS

    tau = max(BOUNDS["tau_vi"][1], BOUNDS["tau_ve"][1])
    return tau / MAX_DELAY_CELLS, tau, MAX_DELAY_CELLS


def _check_settings(args) -> None:
    """The fit's settings, before any data is read: one line naming the option."""
    if args.seed is not None and not 0 <= args.seed < 2**32:
        raise DataError(f"--seed {args.seed}: expected a whole number in 0 .. 2^32 - 1 (the search's random stream)")
    if args.workers is not None and not (args.workers >= 1 or args.workers == -1):
        raise DataError(f"--workers {args.workers}: expected 1 or more processes, or -1 (one per CPU)")
    for name in ("maxiter", "n_polish", "polish_maxiter"):
        v = getattr(args, name)
        if v is not None and v < 0:
            raise DataError(f"--{name.replace('_', '-')} {v}: expected 0 or more")
    if args.popsize is not None and args.popsize < 1:
        raise DataError(f"--popsize {args.popsize}: expected 1 or more (a multiplier of the population)")
    low, tau, cells = _min_dt()
    if args.dt is not None and 0 < args.dt < low:
        raise DataError(f"--dt {args.dt}: expected >= {low:g} s: the fitted delays (up to {tau:g} s) would need "
                        f"more than {cells} delay cells (docs/recording.md, Limits)")
    if args.what == "pitch":
        from ..identify.pitch_experiment import N_TRIALS

        bad = [t for t in args.trials if not 1 <= t <= N_TRIALS]
        if bad or not args.trials:
            raise DataError(f"--trials: expected trials 1..{N_TRIALS}, got {bad or 'none'}")


def _warn(args, line: str) -> None:
    if not args.quiet:
        print(f"warning: {line}", file=sys.stderr)


def _display(args, mapping: dict | None) -> str:
    """The display of ``identify data``: ``--display``, or a ``display`` entry of ``--mapping``
    (removed from it), else compensatory; the two must agree."""
    from ..model.tasks import DISPLAYS

    given = (mapping or {}).pop("display", None)
    if given is not None and given not in DISPLAYS:
        raise DataError(f"--mapping display={given}: expected one of {', '.join(DISPLAYS)}")
    if given is not None and args.display is not None and given != args.display:
        raise DataError(f"--mapping display={given} contradicts --display {args.display}; give one")
    return args.display or given or "compensatory"


def _prepare_data(args) -> list[dict]:
    """Everything that can refuse the input, before any fit: load, forcing and window, plant, tasks.

    Returns one job per fitted signal: the report entry so far and what its fits need.
    """
    from ..identify.controlled_element import check_plant, fit_controlled_element
    from ..identify.data import join_runs, load_tracking
    from ..identify.forcing_period import analyse_forcing
    from ..identify.plant import parse_plant
    from ..identify.variants import variant_method, variant_task

    if not args.files:
        raise DataError("identify data: no data files given; expected one or more .csv or .mat files")
    _positive(args, "window", "period", "dt")
    if args.run is not None and args.run < 0:
        raise DataError(f"--run {args.run}: expected a run index 0, 1, ...")
    mapping = _mapping(args.mapping)
    display = _display(args, mapping)
    try:
        variant_method(args.variant, args.method)
    except FmuDriverError as err:
        raise DataError(f"--variant {args.variant}: {err}") from None
    if args.variant in ("hc_delay", "rate+hc_delay") and args.plant:
        raise DataError(f"--variant {args.variant}: uses the estimated controlled element's delay; leave --plant out")
    plant = parse_plant(args.plant) if args.plant else None
    records = [load_tracking(f, mapping, units=args.units) for f in args.files]
    groups = [join_runs(records)] if args.join and len(records) > 1 else records
    jobs = []
    for d in groups:
        forcing = analyse_forcing(d, period=args.period, window=args.window)
        win = d.window(forcing.window)
        model = plant if plant is not None else fit_controlled_element(win)
        check = check_plant(win, model)
        for line in check.warnings:
            _warn(args, f"{d.source}: controlled element {model.describe()}: {line}")
        if args.method == "time" and args.dt is not None and abs(args.dt - d.dt) > 1e-9 * d.dt:
            raise DataError(f"--dt {args.dt}: --method time steps the model at the data's sample time "
                            f"{d.dt:.6g} s of {d.source}; leave --dt out")
        runs = [d.average()] if args.run is None else [d.run(args.run)]
        for r in runs:
            entry = {"file": d.source, "source": r.source, "forcing": forcing.to_dict(), "Hc": model.describe(),
                     "Hc_from": "given" if plant is not None else "estimated", "Hc_check": check.to_dict(),
                     "model_dt": _fit_kwargs(args, d.dt)["dt"], "display": display, "variant": args.variant}
            if not args.baseline_only:  # refused here, before any fit, if the model rejects the task
                try:
                    variant_task(r.window(forcing.window), model, args.motion, args.variant, display)
                except FmuDriverError as err:
                    raise DataError(f"{d.source}: the LQG task cannot be built for Hc = {model.describe()}: {err}") from None
            jobs.append({"entry": entry, "data": r, "model": model, "window": forcing.window,
                         "display": display, "variant": args.variant, "lqg": not args.baseline_only})
    return jobs


def _fit_job(job: dict, motion: bool) -> dict:
    """One fitted signal of ``identify data`` (``job["fit_kwargs"]``: :func:`fit`'s settings): its
    report entry with the fits (also a Dask task, ``--scheduler``)."""
    from .. import model  # noqa: F401
    from ..identify.quasilinear import fit_quasilinear
    from ..identify.variants import fit_variant

    entry, r, win = job["entry"], job["data"], job["window"]
    ql = fit_quasilinear(r.window(win), job["model"].freq_response, motion=motion, sigma=job["model"].sign)
    entry["quasilinear"] = ql.to_dict()
    if job["lqg"]:
        res, space = fit_variant(r, job["model"], motion, job["variant"], job["display"], win,
                                 **job["fit_kwargs"])
        entry["lqg"] = {**res.to_dict(), "free": list(space.free)}
    return entry


def _run_data(args) -> dict:
    jobs = [{**job, "fit_kwargs": _fit_kwargs(args, job["data"].dt)} for job in _prepare_data(args)]
    if args.scheduler:  # one fitted signal per task on a Dask cluster (docs/sweep.md)
        from functools import partial

        from ..sweep.fits import map_tasks

        for job in jobs:
            job["fit_kwargs"]["progress"] = None  # a worker's lines would reach no one
        return {"trials": map_tasks(partial(_fit_job, motion=args.motion), jobs, args.scheduler)}
    return {"trials": [_fit_job(job, args.motion) for job in jobs]}


def _run_pitch(args) -> dict:
    import time

    from ..identify.fit import PILOT_MOTION, ParamSpace, evaluate, fit
    from ..identify.pitch_experiment import build_trial

    _positive(args, "dt")
    if args.dt is None:  # the pitch trials are built at 0.01 s
        args.dt = 0.01
    t0 = time.perf_counter()
    trials = [build_trial(i) for i in args.trials]
    cases = [t.fit_case() for t in trials]
    space = ParamSpace(PILOT_MOTION)
    report = {"assumptions": "see fmu_driver.identify.pitch_experiment (power split and pilot table are ASSUMED)",
              "settings": {k: getattr(args, k) for k in ("seed", "maxiter", "popsize", "n_polish", "polish_maxiter", "workers", "method")},
              "trials": []}
    per_trial = []
    for t, c in zip(trials, cases):
        if not args.quiet:
            print(f"-- trial {t.number}", file=sys.stderr)
        r = fit([c], space, **_fit_kwargs(args))
        per_trial.append(r.params)
        report["trials"].append({"trial": t.number, "target_fraction": t.target_fraction, **r.to_dict()})
    if args.fixed_set:
        if not args.quiet:
            print("-- fixed set (DE population seeded with the per-trial optima)", file=sys.stderr)
        fs = fit(cases, space, x0=per_trial, **_fit_kwargs(args))
        report["fixed_set"] = fs.to_dict()
        if args.restart:
            _restart_per_trial(args, cases, space, per_trial, fs.params, report)
    report["wall_seconds"] = time.perf_counter() - t0
    if args.figures:
        from ..identify import figures
        from ..model import DriverParams

        out = Path(args.figures)
        out.mkdir(parents=True, exist_ok=True)
        figures.figure6(report, out / "figure6_vaf.png")
        figures.figure8(report, out / "figure8_params.png")
        vafs = [t["vaf"][0] for t in report["trials"]]
        pick = sorted({int(max(range(len(vafs)), key=vafs.__getitem__)), int(min(range(len(vafs)), key=vafs.__getitem__))})
        u_exp, u_mod = {}, {}
        for i in pick:
            p = DriverParams.from_dict(report["trials"][i]["params"])
            _, _, us = evaluate([cases[i]], p, args.dt, "time")
            u_exp[trials[i].number], u_mod[trials[i].number] = cases[i].u_win, us[0]
        tw = cases[0].data.t[-cases[0].n_win:]
        figures.figure7(tw, u_exp, u_mod, out / "figure7_signals.png")
    return report


def _run_ae2224i(args) -> dict:
    from ..datasets import data_dir
    from ..identify import ae2224i

    _positive(args, "dt")
    if len(args.files) > 1:
        raise DataError(f"identify ae2224i: expected at most one folder, got {len(args.files)} arguments")
    folder = Path(args.files[0]) if args.files else data_dir() / "ae2224i"
    kw = _fit_kwargs(args)
    kw["dt"] = args.dt  # None: the data's sample time
    progress = kw.pop("progress")
    if args.scheduler:  # one subject x condition per task on a Dask cluster (docs/sweep.md)
        from ..sweep.fits import compare_ae2224i

        rows = compare_ae2224i(folder, args.subjects, args.conditions, args.single_runs, lqg=not args.baseline_only,
                               fit_kwargs={**kw, "progress": None}, pattern=args.pattern or ae2224i.DEFAULT_PATTERN,
                               scheduler=args.scheduler, progress=progress)
    else:
        rows = ae2224i.compare(folder, args.subjects, args.conditions, args.single_runs, lqg=not args.baseline_only,
                               fit_kwargs={**kw, "progress": None}, progress=progress, pattern=args.pattern or ae2224i.DEFAULT_PATTERN)
    if args.table:
        atomic_write_text(args.table, ae2224i.markdown(rows) + "\n")  # whole or not at all
    return {"settings": {k: getattr(args, k) for k in ("seed", "maxiter", "popsize", "n_polish", "polish_maxiter", "workers")}, "rows": rows}


def _restart_per_trial(args, cases, space, per_trial, fixed, report) -> None:
    """Restart each per-trial fit from the fixed set and its neighbours' optima; keep improvements."""
    import time

    from ..identify.fit import evaluate, repolish

    t0 = time.perf_counter()
    jobs, owner = [], []
    for i, c in enumerate(cases):
        starts = [("fixed set", fixed)] + [(f"trial {report['trials'][j]['trial']}", per_trial[j]) for j in (i - 1, i + 1) if 0 <= j < len(cases)]
        for label, x in starts:
            jobs.append(([c], space, x))
            owner.append((i, label))
    res = repolish(jobs, args.dt, method=args.method, polish_maxiter=args.polish_maxiter, workers=args.workers)
    for (i, label), (p, cost) in zip(owner, res):
        t = report["trials"][i]
        if cost < t["cost"] - 1e-9:
            v, ve, _ = evaluate([cases[i]], p, args.dt, args.method)
            t.setdefault("de_result", {"vaf": t["vaf"], "params": t["params"]})
            scaled = space.for_cases([cases[i]])  # the bounds the polish searched (repolish scales by the data)
            t.update(params=p.as_dict(), cost=cost, vaf=v, vaf_excited=ve, on_bound=scaled.on_bound(scaled.to_vector(p)),
                     restarted_from=label)
    report["restart_seconds"] = time.perf_counter() - t0
    if not args.quiet:
        print(f"restarts: {len(jobs)} polishes, {report['restart_seconds']:.1f} s; improved trials "
              f"{[t['trial'] for t in report['trials'] if 'restarted_from' in t]}", file=sys.stderr)


def _handler(args) -> int:
    import warnings

    runner = {"pitch": _run_pitch, "data": _run_data, "ae2224i": _run_ae2224i}[args.what]
    if args.scheduler and args.what == "pitch":
        raise DataError("--scheduler: identify pitch fits in this process; expected identify data or ae2224i")
    _check_outputs(args)
    _check_settings(args)
    # numpy/scipy RuntimeWarnings (overflow in a rejected candidate, ...) are not for the user:
    # bad input is refused by explicit checks, and non-finite fit results are reported as such
    with warnings.catch_warnings(), _interrupts_stop_only_this_process(args.workers):
        warnings.simplefilter("ignore", RuntimeWarning)
        report = runner(args)
    text = json.dumps(report, indent=1, default=float)
    if args.out:
        atomic_write_text(args.out, text + "\n")  # whole or not at all: a full disk keeps no cut report
    else:
        print(text)
    return 0


@contextlib.contextmanager
def _interrupts_stop_only_this_process(workers: int | None):
    """Ctrl-C reaches every process of the terminal's group: the fit's worker processes would each
    print a KeyboardInterrupt traceback. Here only this process stops (the pools are terminated as it
    unwinds): its forked workers inherit a handler that ignores the signal in any other process, and
    the forkserver that scipy's differential evolution forks its workers from is started with SIGINT
    ignored (an ignored signal stays ignored across exec, and the server's children keep it)."""
    import os
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    main = os.getpid()

    def handler(signum, frame):
        if os.getpid() == main:
            raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        if workers is not None and workers != 1:
            import multiprocessing.forkserver as forkserver

            signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                forkserver.ensure_running()
            finally:
                signal.signal(signal.SIGINT, handler)
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _trials(text: str) -> list[int]:
    """``1-8`` (an increasing range), ``1,5,8`` or ``3``: the whole numbers, in order."""
    import argparse

    try:
        if "-" in text.strip().lstrip("-"):
            a, b = text.split("-")
            if int(b) < int(a):
                raise ValueError
            return list(range(int(a), int(b) + 1))
        return [int(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected whole numbers as a range a-b with a <= b (1-8) or a "
                                         "list (1,5,8)") from None


def register(subparsers) -> None:
    from ..identify.variants import VARIANTS
    from ..model.tasks import DISPLAYS

    p = subparsers.add_parser("identify", help="identify driver-model parameters from tracking data (JSON out)")
    p.add_argument("what", choices=["data", "pitch", "ae2224i"],
                   help="'data': fit files; 'pitch': the seed paper's replication; 'ae2224i': LQG vs quasi-linear on the AE2224-I data")
    p.add_argument("files", nargs="*", help="data files (.mat or .csv) for 'data'; for 'ae2224i' optionally its folder")
    p.add_argument("--mapping", help="name=variable pairs, e.g. t=t,f_t=ft,f_d=fd,u=u,x=x (runs: u=u1+u2; a CSV column "
                                     "also by 0-based index: u=3; a .mat struct field: u=data_C1.u)")
    p.add_argument("--units", default="rad", choices=["rad", "deg"])
    p.add_argument("--window", type=float, default=None,
                   help="compared window [s]: a whole number of forcing periods (default: the most that end the record)")
    p.add_argument("--period", type=float, default=None, help="forcing period [s] (default: detected from f_t and f_d)")
    p.add_argument("--plant", help="known controlled element instead of the estimate: '1/s', '4/(s*(0.2*s+1))', "
                                   "'[1]/[1,0]' or a linear model FILE.json[:OUTPUT] from 'fmu-driver linearize --out'")
    p.add_argument("--join", action="store_true", help="data: the files are runs of one condition (one forcing); fit them together")
    p.add_argument("--pattern", default=None,
                   help="ae2224i: file names, a glob with {subject} and {condition} (default '*subj{subject}_C{condition}.mat')")
    p.add_argument("--run", type=int, default=None, help="fit one run (0-based) instead of the run average")
    p.add_argument("--motion", action="store_true", help="the operator felt the motion (canal channel)")
    p.add_argument("--display", choices=DISPLAYS, default=None,
                   help="data: what the operator saw: the error (compensatory, default) or the target and the "
                        "output apart (pursuit); also a 'display=pursuit' entry of --mapping")
    p.add_argument("--variant", choices=list(VARIANTS), default="paper",
                   help="data: the LQG model variant (docs/identification.md, Section 6): 'paper' (default), "
                        "'rate' (visual rate perception, V_r), 'hc_delay' (the estimated Hc delay), 'rate+hc_delay', "
                        "'noise_ratio' (one observation noise-to-signal ratio rho_y), 'weighted' "
                        "(residuals weighted by the inverse remnant)")
    p.add_argument("--baseline-only", action="store_true", help="fit only the quasi-linear baseline")
    p.add_argument("--trials", type=_trials, default=list(range(1, 9)), help="pitch trials, e.g. 1-8 or 1,5,8")
    p.add_argument("--fixed-set", action="store_true", help="pitch: also fit one parameter set to all trials")
    p.add_argument("--no-restart", dest="restart", action="store_false",
                   help="pitch --fixed-set: do not restart the per-trial fits from the fixed set and neighbouring trials")
    p.add_argument("--subjects", type=_trials, default=[1, 2, 3, 4], help="ae2224i: subjects, e.g. 1-4")
    p.add_argument("--conditions", type=_trials, default=[1, 2, 3, 4, 5, 6], help="ae2224i: conditions, e.g. 1-6")
    p.add_argument("--single-runs", type=_trials, default=[0], help="ae2224i: single runs (0-based) besides the average")
    p.add_argument("--table", help="ae2224i: also write the Markdown VAF tables here")
    p.add_argument("--method", default="periodic", choices=["periodic", "time"])
    p.add_argument("--dt", type=float, default=None, help="model step [s] (default: the data's sample time; pitch 0.01)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--maxiter", type=int, default=30, help="differential-evolution generations")
    p.add_argument("--popsize", type=int, default=None, help="DE population multiplier (default: population ~100)")
    p.add_argument("--n-polish", type=int, default=3, help="best distinct DE members polished (multi-start)")
    p.add_argument("--polish-maxiter", type=int, default=60, help="least-squares polish: max function evaluations (about the iterations)")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--scheduler", metavar="ADDRESS", help="data, ae2224i: run the fits on the Dask cluster at "
                   "ADDRESS (tcp://host:8786), one fitted signal / subject x condition per task (docs/sweep.md)")
    p.add_argument("--figures", help="pitch: write the paper-style figures 6-8 (PNG) into this folder")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--out", help="write the JSON here (default stdout)")
    p.set_defaults(func=_handler)
