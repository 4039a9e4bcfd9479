"""Long identification runs (``-m slow``): full AE2224-I baseline table."""

from pathlib import Path

import numpy as np
import pytest

from fmu_driver.identify.quasilinear import ae2224i_baseline

AE = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ae2224i"


@pytest.mark.slow
def test_baseline_table_all_subjects():
    rows = ae2224i_baseline(str(AE))
    assert len(rows) == 24
    for c in range(1, 7):
        rc = [r for r in rows if r["condition"] == c]
        assert np.mean([r["vaf_exc_avg"] for r in rc]) > 85  # the classical model fits the excited bins well
        assert all(r["vaf_avg"] > r["vaf_single"] for r in rc)  # remnant: averaging helps
