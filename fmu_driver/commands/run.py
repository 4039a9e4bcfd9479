"""``fmu-driver run FILE``: co-simulate a scenario, write results.parquet, run.rrd, summary.json."""

from __future__ import annotations

import json
import sys
from pathlib import Path

DEFAULT_SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "pitch_tracking.toml"


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="run a scenario (default: the bundled pitch-tracking task)",
                              description=__doc__.splitlines()[0])
    p.add_argument("file", nargs="?", default=str(DEFAULT_SCENARIO), help="scenario .toml")
    p.add_argument("--out", help="output directory (default: [output] dir)")
    p.add_argument("--seed", type=int, help="seed of every random stream (default: [run] seed)")
    p.add_argument("--duration", type=float, help="simulated time [s] (default: [run] duration)")
    p.add_argument("--no-rerun", action="store_true", help="do not write/stream a rerun recording")
    p.add_argument("--no-noise", action="store_true", help="deterministic run (driver noise off)")
    p.add_argument("--spawn", action="store_true", help="stream to a newly spawned rerun viewer")
    p.add_argument("--connect", metavar="URL", help="stream to a running rerun viewer")
    p.add_argument("--progress", action="store_true", help="show progress even without a TTY")
    p.set_defaults(func=handler)


def out_dir(sc, override: str | None) -> Path:
    if override:
        return Path(override)
    return Path(sc.output["dir"].replace("{stem}", sc.file.stem))


def handler(args) -> int:
    from ..errors import FmuDriverError, ScenarioError
    from ..record.results import ResultsSink
    from ..scenario import build, load, summarize

    sc = load(args.file)
    if args.duration is not None:
        if not args.duration > 0:
            raise ScenarioError(sc.file, "run.duration", f"--duration must be > 0 s, got {args.duration}")
        sc.run["duration"] = args.duration
    out = out_dir(sc, args.out)
    out.mkdir(parents=True, exist_ok=True)
    sinks = [ResultsSink(out / "results.parquet")]
    if sc.output["rerun"] and not args.no_rerun:
        from ..record.rerun_sink import RerunSink

        sinks.append(RerunSink(out / "run.rrd", spawn=args.spawn, connect_url=args.connect,
                               chunk_steps=sc.output["chunk"]))
    setup = build(sc, seed=args.seed, noise=False if args.no_noise else None, sinks=sinks,
                  progress=True if args.progress else None)
    failure: BaseException | None = None
    try:
        result = setup.master.run(sc.run["duration"])
    except (FmuDriverError, KeyboardInterrupt) as err:
        failure = err
        result = setup.master.partial_result()
    summary = summarize(setup, result) if result is not None and len(result.time) else \
        {"scenario": str(sc.file), "status": str(failure), "steps": 0}
    summary["outputs"] = {"results": str(out / "results.parquet"),
                          "recording": str(out / "run.rrd") if len(sinks) > 1 else None}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if failure is not None:
        raise failure
    _print_summary(summary, out)
    return 0


def _print_summary(s: dict, out: Path) -> None:
    lines = [f"{s.get('title') or s['scenario']}: {s['steps']} steps, "
             f"{s['simulated_time_s']:.2f} s simulated in {s['wall_time_s']:.2f} s wall"]
    for key, label in (("rms_tracking_error_rad", "RMS tracking error"),
                       ("rms_tracking_error_m", "RMS path error"),
                       ("max_abs_path_error_m", "max |path error|"),
                       ("min_cone_clearance_m", "min cone clearance"),
                       ("rms_control_rad", "RMS control"), ("vaf_percent", "VAF")):
        if key in s:
            unit = {"rad": "rad", "m": "m", "nt": "%"}[key.rsplit("_", 1)[1]]
            lines.append(f"  {label:20s} {s[key]:.6g} {unit}"
                         f"{' (last %.2f s)' % s['analysis_window_s'] if 'rms' in key else ''}")
    if "inside_lanes" in s:
        lines.append(f"  {'inside ISO lanes':20s} {'yes' if s['inside_lanes'] else 'NO'}")
    lines.append(f"  written to {out}/ (summary.json, results.parquet"
                 f"{', run.rrd' if s['outputs']['recording'] else ''})")
    print("\n".join(lines), file=sys.stdout)
