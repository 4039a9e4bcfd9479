"""DriverComponent: block diagnostics equal the per-step internals, also when held (substeps)."""

import numpy as np
import pytest

from fmu_driver.cosim.driver_component import DriverComponent
from fmu_driver.model import Driver, design

from model_cases import PILOT, pilot_task


@pytest.mark.parametrize("substeps, chunk", [(1, 7), (2, 7), (3, 10)])
def test_block_diagnostics_equal_per_step_internals(substeps, chunk):
    d = design(pilot_task(), PILOT, 0.01)
    comp = DriverComponent("driver", Driver(d, noise=True), seed=5, substeps=substeps)
    ref = Driver(d, noise=True, seed=5)
    comp.setup(0.0)
    names = tuple(v.name for v in comp.diagnostics)
    rng = np.random.default_rng(0)
    got, want, outputs = [], [], []
    last = None
    for k in range(60):
        f_t, theta, q = rng.standard_normal(3) * 0.01
        comp.set(("f_t", "theta", "q"), np.array([f_t, theta, q]))
        comp.do_step(k * comp.h, comp.h)
        if k % substeps == 0:
            u = ref.step(np.array([f_t - theta, q]))
            last = np.concatenate([ref.internals(), [0.0, 0.0]])
            cmd = ref.internals()[ref.internal_names.index("control/command")]
            last[-2:] = [(f_t - theta) ** 2, PILOT.q_delta * cmd**2]
        want.append(last)
        outputs.append((comp.get(("u",))[0], u))
        if (k + 1) % chunk == 0:
            got.append(comp.take_diagnostics(names))
    got.append(comp.take_diagnostics(names))
    np.testing.assert_allclose(np.vstack(got), np.array(want), rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(*np.array(outputs).T)
