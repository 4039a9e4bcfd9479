"""``fmu-driver sweep FILE``: run every point of a sweep file, locally or on a Dask cluster.

Runs each point's scenario (as ``fmu-driver run`` does) on a local pool of ``--workers``
processes, or on the Dask distributed cluster at ``--scheduler``; writes one row per run as it
completes and ``summary.parquet`` at the end; a rerun skips the runs already made. A failing run
is recorded with its error and the sweep goes on. ``--plot METRIC`` also draws the metric against
the swept keys (PNG). Exit codes: 0 every run ok, 1 a run failed or bad input, 130 interrupted
(the completed rows are kept). The file format and the cluster set-up: ``docs/sweep.md``.
"""

from __future__ import annotations

import sys


def register(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="run a sweep file (parameter grid, Monte-Carlo population) "
                              "locally or on a Dask cluster", description=__doc__.splitlines()[0])
    p.add_argument("file", help="sweep .toml (docs/sweep.md)")
    p.add_argument("--workers", type=int, help="local worker processes (default: [run] workers; 0 = one per CPU)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler, e.g. tcp://host:8786 (default: [run] scheduler, else the local pool)")
    p.add_argument("--out", help="output folder (default: [output] dir)")
    p.add_argument("--retry-failed", action="store_true", help="run the failed runs again (ok runs are skipped)")
    p.add_argument("--progress", action="store_true", help="show progress even without a TTY")
    p.add_argument("--plot", metavar="METRIC", help="also draw METRIC against the swept keys (PNG)")
    p.add_argument("--x", metavar="KEY", help="--plot: the swept key on the horizontal axis (default: the first)")
    p.add_argument("--by", metavar="KEY", help="--plot: one line per value of this swept key")
    p.add_argument("--heatmap", action="store_true", help="--plot: a heat map over --x and --by")
    p.add_argument("--png", help="--plot: the file to write (default: <out>/<METRIC>.png)")
    p.set_defaults(func=handler)


def handler(args) -> int:
    from ..errors import FmuDriverError
    from ..sweep import load_sweep, run_sweep
    from ..sweep.results import summary_table

    if args.workers is not None and args.workers < 0:
        raise FmuDriverError(f"--workers {args.workers}: expected 0 (one per CPU) or more")
    sw = load_sweep(args.file)  # a device or FIFO refused unread, the number of runs before any is resolved
    if args.plot:  # refused before any run, not after
        from ..sweep.plot import check_plot

        check_plot(sw.keys, args.plot, args.x, args.by, args.heatmap)
    result = run_sweep(sw, args.out, workers=args.workers, scheduler=args.scheduler,
                       progress=True if args.progress else None, retry_failed=args.retry_failed)
    print(f"{sw.title or sw.file}: {result.ran} run{'s' * (result.ran != 1)} on the {result.engine}, "
          f"{result.skipped} done before", file=sys.stdout)
    print(summary_table(result.rows, sw.output["metrics"]))
    print(f"  written to {result.summary_path}")
    if args.plot:
        from ..sweep.plot import plot

        png = plot(result.rows, sw.keys, args.plot, args.png or result.out_dir / f"{args.plot}.png",
                   x=args.x, by=args.by, heatmap=args.heatmap, title=sw.title)
        print(f"  plot: {png}")
    if result.failed:
        print(f"fmu-driver sweep: {result.failed} of {len(result.rows)} runs failed (their errors: "
              f"{result.summary_path}, columns status and error)", file=sys.stderr)
        return 1
    return 0
