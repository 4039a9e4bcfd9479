"""Quasi-linear baseline VAF table on the AE2224-I data (all subjects x conditions); prints Markdown."""

import json
import sys
import time
from pathlib import Path

import numpy as np

from fmu_driver.identify.quasilinear import ae2224i_baseline

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ae2224i"

if __name__ == "__main__":
    t0 = time.perf_counter()
    rows = ae2224i_baseline(str(DATA))
    print("| subj | C | Hc | VAF avg | VAF exc avg | VAF single | VAF exc single | on bound (avg) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['subject']} | C{r['condition']} | {r['Hc']} | {r['vaf_avg']:.1f} | {r['vaf_exc_avg']:.1f} | {r['vaf_single']:.1f} | {r['vaf_exc_single']:.1f} | {','.join(r['on_bound_avg'])} |")
    print("\n| C | mean VAF avg | mean VAF exc avg | mean VAF single | mean VAF exc single |")
    print("|---|---|---|---|---|")
    for c in range(1, 7):
        rc = [r for r in rows if r["condition"] == c]
        m = lambda k: np.mean([r[k] for r in rc])  # noqa: E731
        print(f"| C{c} | {m('vaf_avg'):.1f} | {m('vaf_exc_avg'):.1f} | {m('vaf_single'):.1f} | {m('vaf_exc_single'):.1f} |")
    print(f"\nwall time {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    if len(sys.argv) > 1:
        Path(sys.argv[1]).write_text(json.dumps(rows, indent=1))
