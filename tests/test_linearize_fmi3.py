"""linearize on an FMU built here: other variable names, FMI 3.0 Co-Simulation only.

The FMU (a linear bicycle with ``steer``, ``gust`` -> ``lat_pos``, ``heading``, ``yawrate``,
``lat_acc``) and its build are in ``foreign_fmu.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from fmu_driver.errors import FmuError, ModelError
from fmu_driver.linearize import linearize
from foreign_fmu import PARAMS, bicycle_reference, build_testcar


@pytest.fixture(scope="module")
def testcar(tmp_path_factory):
    """``variant -> .fmu`` for ``"saved-state"``, ``"fresh"`` and ``"once"`` (neither)."""
    return build_testcar(tmp_path_factory.mktemp("testcar"))


OMEGA = np.logspace(-1, np.log10(20), 25)
INPUTS, OUTPUTS = ["steer", "gust"], ["lat_pos", "heading", "yawrate", "lat_acc"]


@pytest.mark.parametrize("variant", ["saved-state", "fresh"])
def test_fmi3_cs_only_fmu_is_identified(testcar, variant):
    model = linearize(testcar[variant], INPUTS, OUTPUTS)
    assert model.method == "cs-identification"
    assert model.A.shape == (4, 4)  # y, psi, v, r: the order ERA finds in the Hankel singular values
    G = model.frequency_response(OMEGA)
    ref = bicycle_reference(PARAMS, OMEGA)
    # RK4 at 1 ms is O(h^4) accurate: far below 1e-6 relative over the band
    np.testing.assert_array_less(np.abs(G - ref), 1e-6 * np.abs(ref) + 1e-12)
    assert model.quality["max_frf_error"] < 1e-6
    assert variant.split("-")[0] in model.quality["experiments"]


def test_fmi3_cs_only_operating_point_is_applied(testcar):
    at = {"speed": 30.0, "cf": 7.0e4}
    model = linearize(testcar["saved-state"], "steer", ["heading", "yawrate"], at=at, validate=False)
    ref = bicycle_reference({**PARAMS, **at}, OMEGA)[:, 1:3, :1]
    G = model.frequency_response(OMEGA)
    np.testing.assert_array_less(np.abs(G - ref), 1e-6 * np.abs(ref))
    assert model.operating_point["at"] == at


def test_fmi3_cs_only_without_state_saving_or_reinstantiation_is_one_line(testcar):
    with pytest.raises(FmuError, match="neither save its state .* nor be instantiated again") as err:
        linearize(testcar["once"], INPUTS, OUTPUTS)
    assert "\n" not in str(err.value)


def test_fmi3_cs_only_me_requested_is_refused(testcar):
    with pytest.raises(FmuError, match="needs Model Exchange"):
        linearize(testcar["saved-state"], INPUTS, OUTPUTS, method="me-jacobian")


def test_fmi3_cs_only_not_stabilisable_when_steering_has_no_grip(testcar):
    # cf = 0: the front axle transmits no force, the steer input reaches nothing
    with pytest.raises((ModelError,), match="steer"):
        linearize(testcar["saved-state"], ["steer", "gust"], OUTPUTS, at={"cf": 0.0}, validate=False)
