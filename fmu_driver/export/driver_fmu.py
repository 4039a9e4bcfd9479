"""Export a designed driver as a native C co-simulation FMU (FMI 2.0 or 3.0).

The FMU is a generated model (``model.json`` + ``model.c``, :mod:`.c_driver`) on the shared
framework of the bundled vehicle FMUs, built and cached by ``vehicle_fmus`` (source hash).
Its variables are those of the driver component of a run (:class:`fmu_driver.cosim.driver_component.DriverComponent`):

* inputs: the task's sensed signals (pilot ``f_t``, ``theta``, ``q``; driving ``x``, ``y``,
  ``psi``, ``r``, ``a_y``), same names, units and descriptions;
* output: the control after the neuromuscular filter (``u`` or ``delta_sw``), which depends on
  the state only (no direct feedthrough);
* parameters ``seed`` (integer in ``[0, 2^53)``, the run's ``[run] seed``) and ``noise``
  (1 on, 0 off);
* optionally (``internals=True``) the driver's internals and cost terms under the
  component's diagnostic names (``raw/e``, ``percept/noisy/q``, ``estimate/x``,
  ``control/command``, ``cost/error``, ...; flat variable naming), computed from the current
  inputs (they feed through).

Step size: the host's communication step must be a whole multiple ``m >= 1`` of the driver's
``dt`` (the FMU takes ``m`` driver steps with the inputs held); anything else is an FMI error
with a logged message. The driver's identified parameters, ``dt`` and where they came from are
written into the model description's ``description``.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..errors import ExportError
from ..outputs import atomic_output
from ..model import Driver
from .c_driver import driver_source, state_size
from .c_tasks import measure_source, vr
from .step_plan import step_plan

#: the optional outputs besides ``Driver.internal_names`` (``DriverComponent``'s cost terms)
COST_TERMS = ("cost/error", "cost/effort")


def _description(design, interface, source: str) -> str:
    params = ", ".join(f"{k} = {v:g}" for k, v in design.params.as_dict().items())
    where = f"; parameters from {source}" if source else ""
    return (f"Nash & Cole LQG driver ({interface.kind} task), exported by fmu-driver: dt = {design.dt:g} s "
            f"(the communication step must be a whole multiple of it); {params}{where}. "
            f"Noise: Philox4x32-10 keyed by 'seed' (fmu_driver.model.philox).")


def check_model_name(name: str) -> None:
    """Check the model identifier of a generated model (``model.json`` ``name``).

    Parameters
    ----------
    name : str
        The identifier.

    Raises
    ------
    ExportError
        ``name`` is not a C identifier.
    """
    if not name.isidentifier():
        raise ExportError(f"model name {name!r}: expected a C identifier (letters, digits, _)")


def model_files(design, interface, *, seed: int = 0, noise: bool = True, internals: bool = False,
                name: str = "fmu_driver_driver", source: str = "") -> tuple[dict, str]:
    """``(model.json as a dict, model.c source)`` of the exported driver (module docstring).

    Parameters
    ----------
    design : DriverDesign
        The designed driver.
    interface : TaskInterface
        The run's task interface (``fmu_driver.tasks``): variables and the measurement.
    seed : int
        Start value of the ``seed`` parameter.
    noise : bool
        Start value of the ``noise`` parameter.
    internals : bool
        Add the internals and cost terms as outputs.
    name : str
        Model identifier (a C identifier).
    source : str
        Where the parameters come from (scenario file, identification), for the description.

    Returns
    -------
    (dict, str)

    Raises
    ------
    ExportError
        A task or path without a C implementation, or a bad ``name``.
    """
    check_model_name(name)
    drv = Driver(design, noise=noise, seed=seed)
    plan = step_plan(drv.system)
    measure = measure_source(interface, design)
    control = interface.control
    variables = [{"name": v.name, "causality": "input", "start": 0.0, "unit": v.unit,
                  "description": v.description} for v in interface.sensed]
    variables.append({"name": control.name, "causality": "output", "unit": control.unit,
                      "description": control.description + "; depends on the state only", "depends": []})
    variables += [
        {"name": "seed", "causality": "parameter", "start": float(seed), "unit": "1",
         "description": "noise seed: an integer in [0, 2^53) (the run's [run] seed)"},
        {"name": "noise", "causality": "parameter", "start": 1.0 if noise else 0.0, "unit": "1",
         "description": "measurement and motor noise: 1 on, 0 off"},
    ]
    int_names = list(drv.internal_names) + list(COST_TERMS) if internals else []
    for n in int_names:
        variables.append({"name": n, "causality": "output", "unit": interface.diagnostic_unit(n) or "1",
                          "description": f"driver internal {n} of the current step"})
    for v in variables:
        if not v["unit"]:
            v["unit"] = "1"
    spec = {"name": name, "description": _description(design, interface, source),
            "integration": {"method": "discrete", "discrete_state": state_size(plan)},
            "naming": "flat", "co_simulation_only": True, "default_step": float(design.dt),
            "variables": variables}
    names = list(drv.internal_names)
    std = np.concatenate([design.meas_std, design.proc_std[:1]])
    header = " * " + _description(design, interface, source)
    code = driver_source(plan, measure=measure, dt=design.dt, noise_std=std, control_vr=vr(control.name),
                         internal_vrs=[vr(n) for n in int_names],
                         error_row=names.index(f"raw/{design.raw_inputs[0]}"),
                         command_row=names.index("control/command"), q_delta=design.params.q_delta,
                         header=header)
    return spec, code


def write_model(folder: Path, spec: dict, code: str) -> Path:
    """Write ``model.json`` and ``model.c`` into ``folder`` (created); return it."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "model.json").write_text(json.dumps(spec, indent=1) + "\n")
    (folder / "model.c").write_text(code)
    return folder


def build_model(spec: dict, code: str, out: str | Path, fmi_version: str = "2.0") -> Path:
    """Build a generated model with the vehicle_fmus framework and cache; copy the FMU to ``out``.

    Parameters
    ----------
    spec, code
        ``model.json`` content and ``model.c`` source.
    out : str or pathlib.Path
        Where the ``.fmu`` goes.
    fmi_version : str
        ``"2"``/``"2.0"`` or ``"3"``/``"3.0"``.

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    BuildError
        Missing toolchain, failed compile, bad version.
    """
    import vehicle_fmus

    out = Path(out)
    with tempfile.TemporaryDirectory(prefix="fmu-driver-export-") as tmp:
        built = vehicle_fmus.build(write_model(Path(tmp) / spec["name"], spec, code), fmi_version)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(out) as tmp:  # a full disk leaves no cut FMU, an earlier one as it was
        shutil.copyfile(built, tmp)
    return out


def export_driver(design, interface, out: str | Path, *, fmi_version: str = "2.0", seed: int = 0,
                  noise: bool = True, internals: bool = False, name: str = "fmu_driver_driver",
                  source: str = "") -> Path:
    """Write the designed driver as a native co-simulation FMU (module docstring).

    Parameters
    ----------
    design : DriverDesign
    interface : TaskInterface
    out : str or pathlib.Path
        The ``.fmu`` to write.
    fmi_version : str
        ``"2.0"`` or ``"3.0"``.
    seed, noise, internals, name, source
        As :func:`model_files`.

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    ExportError
        Nothing to export (task or path without a C implementation).
    BuildError
        The build failed.
    """
    spec, code = model_files(design, interface, seed=seed, noise=noise, internals=internals, name=name,
                             source=source)
    return build_model(spec, code, out, fmi_version)
