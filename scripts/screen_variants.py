"""Screen the LQG variants against the quasi-linear baseline on AE2224-I (issue 16, part 6).

    python scripts/screen_variants.py DATA_DIR --signals runs --variants paper rate \\
        --out rows.jsonl [--subjects 1 2 3 4] [--conditions 1 2 3 4 5 6] \\
        [--maxiter 3 --popsize 2 --n-polish 1 --polish-maxiter 60] [--avg-maxiter 5]
    python scripts/screen_variants.py --table rows.jsonl --variants paper rate

A thin driver of :func:`fmu_driver.identify.variants.screen`, one subject and condition at a
time, appending every row to the JSON-lines file ``--out`` as soon as it is done (a row already
in the file is not fitted again, so an interrupted screen resumes where it stopped).

``--signals avg``: the 5-run averages; ``runs``: the 5 single runs, each ``paper`` fit started
(``screen``'s ``starts``, DE's initial population) from the paper optimum of the same subject's
run-average fit in that condition, which is fitted first (with ``--avg-maxiter`` DE generations)
and written to the file as an ``avg`` row unless one is already there; ``both``: the same, the
average row counted as a result too. ``rate`` is seeded from each signal's own paper fit
(``seed_nested``). ``--table``: the Markdown table of :func:`variants.markdown` from a rows file
(``--kind single`` or ``avg`` keeps only those rows; ``--compare paper rate`` adds the per-fit
``rate - paper``). To re-fit the runs with other settings from the same starts, begin the new
rows file with the ``avg`` rows of the first (``grep '"signal": "avg"' rows.jsonl > new.jsonl``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from fmu_driver.blas_threads import one_blas_thread

one_blas_thread()  # as the CLI: before numpy is first imported (small matrices; a shared machine)


def _load(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _json(obj):
    if isinstance(obj, dict):
        return {str(k): _json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json(v) for v in obj]
    if hasattr(obj, "item"):  # numpy scalars
        return obj.item()
    return obj


def run(args) -> int:
    from fmu_driver.identify import variants
    from fmu_driver.model import DriverParams

    out = Path(args.out)
    done = {(r["subject"], r["condition"], str(r["signal"])) for r in _load(out)}
    kw = dict(maxiter=args.maxiter, popsize=args.popsize or None, n_polish=args.n_polish,
              polish_maxiter=args.polish_maxiter, workers=1, seed=args.seed)
    runs = ["avg"] if args.signals == "avg" else [0, 1, 2, 3, 4]

    def write(row):
        row = {**row, "settings": row.get("settings", settings)}
        with out.open("a") as f:
            f.write(json.dumps(_json(row)) + "\n")

    for c in args.conditions:  # condition by condition: an interrupted screen leaves whole conditions
        for s in args.subjects:
            t0 = time.perf_counter()
            starts = None
            if args.signals != "avg":
                avg = [r for r in _load(out) if (r["subject"], r["condition"], str(r["signal"])) == (s, c, "avg")]
                if not avg:
                    settings = {**kw, "maxiter": args.avg_maxiter, "start": None}
                    variants.screen(args.data, ("paper",), (s,), (c,), ("avg",), fit_kwargs={**kw, "maxiter": args.avg_maxiter},
                                    on_row=write, progress=print)
                    avg = [r for r in _load(out) if (r["subject"], r["condition"], str(r["signal"])) == (s, c, "avg")]
                starts = {(s, c): DriverParams.from_dict(avg[-1]["paper"]["params"])}
            todo = [g for g in runs if (s, c, str(g)) not in done]
            if not todo:
                continue
            settings = {**kw, "start": "avg paper optimum" if starts else None, "nested_at": list(args.nested_at)}
            variants.screen(args.data, tuple(args.variants), (s,), (c,), tuple(todo), fit_kwargs=kw, starts=starts,
                            on_row=write, progress=print, nested_at=tuple(args.nested_at))
            print(f"subj{s} C{c}: {time.perf_counter() - t0:.0f} s", flush=True)
    return 0


def table(args) -> int:
    from fmu_driver.identify import variants

    rows = _load(Path(args.table))
    if args.kind != "all":
        rows = [r for r in rows if (r["signal"] == "avg") == (args.kind == "avg")]
    rows = [r for r in rows if all(v in r for v in args.variants)]
    print(variants.markdown(rows, tuple(args.variants)))
    if args.compare:
        print()
        print(compare(rows, *args.compare))
    return 0


def compare(rows: list[dict], a: str, b: str) -> str:
    """Per-fit ``b - a`` (VAF points) by condition: mean, [min, max], fits with ``b`` ahead by more
    than 0.01 point, and mean dBIC of ``b`` against ``a`` (:func:`variants.delta_bic`)."""
    import numpy as np

    from fmu_driver.identify.variants import delta_bic

    out = [f"| C | n | {b} - {a} mean [min, max] | {b} > {a} + 0.01 | mean dBIC {b} vs {a} |", "|---|---|---|---|---|"]
    for c in sorted({r["condition"] for r in rows}):
        rc = [r for r in rows if r["condition"] == c and "vaf" in r.get(a, {}) and "vaf" in r.get(b, {})]
        if not rc:
            continue
        d = [r[b]["vaf"] - r[a]["vaf"] for r in rc]
        bic = [delta_bic(r[b]["vaf_excited"], r[a]["vaf_excited"], r[b]["k"], r[a]["k"], r["m"]) for r in rc]
        out.append(f"| C{c} | {len(rc)} | {np.mean(d):+.3f} [{min(d):+.3f}, {max(d):+.3f}] | {sum(x > 0.01 for x in d)} | {np.mean(bic):+.1f} |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("data", nargs="?", help="the AE2224-I folder (subjN_CM.mat or the data set's own names)")
    ap.add_argument("--signals", choices=("avg", "runs", "both"), default="runs")
    ap.add_argument("--variants", nargs="+", default=["paper", "rate"])
    ap.add_argument("--subjects", nargs="+", type=int, default=[1, 2, 3, 4])
    ap.add_argument("--conditions", nargs="+", type=int, default=[1, 2, 3, 4, 5, 6])
    ap.add_argument("--out", default="rows.jsonl")
    ap.add_argument("--maxiter", type=int, default=3, help="DE generations of each fit")
    ap.add_argument("--avg-maxiter", type=int, default=5, help="DE generations of the run-average start fits")
    ap.add_argument("--popsize", type=int, default=2, help="DE population multiplier (population = popsize x free; 0: fit's default, a population of ~100)")
    ap.add_argument("--n-polish", type=int, default=1)
    ap.add_argument("--polish-maxiter", type=int, default=60)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--nested-at", nargs="+", type=float, default=[1.0, 0.7, 0.5],
                    help="starts of rate: the paper fit with V_r at these positions of its log box (1 = upper bound)")
    ap.add_argument("--table", metavar="ROWS", help="print the Markdown table of a rows file instead of fitting")
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"), help="with --table: also the per-fit B - A by condition")
    ap.add_argument("--kind", choices=("all", "single", "avg"), default="all", help="rows kept by --table")
    args = ap.parse_args(argv)
    if args.table:
        return table(args)
    if not args.data:
        ap.error("DATA_DIR is required unless --table is given")
    if args.signals == "both":
        args.signals = "runs"  # the avg row is written as the start fit
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
