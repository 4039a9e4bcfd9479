"""Linear models of vehicle FMUs: the driver's internal model, learnt from the FMU itself.

``linearize(fmu, inputs, outputs, at)`` returns a :class:`LinearModel` around the operating
point ``at`` (parameters, inputs and state start values set before initialisation):

- Model Exchange FMUs: Jacobians of the state derivatives and outputs (central differences, or
  the FMU's directional derivatives), then the reduction to the states that the chosen inputs
  reach and the chosen outputs see (:mod:`.me`, :mod:`.realise`).
- Co-Simulation-only FMUs: central pulse experiments from a saved FMU state (or fresh
  instances), an eigensystem realisation and the exact ZOH conversion to continuous time
  (:mod:`.cs`, :mod:`.realise`).

Either way the model is validated against the FMU by a multisine experiment over 0.1-20 rad/s
(:mod:`.quality`) when the FMU can co-simulate.
"""

from __future__ import annotations

import math

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..errors import FmuError, ModelError
from .cs import Experimenter, amplitudes, identify
from .fmu import FmuFile
from .me import jacobians
from .model import LinearModel
from .quality import check as quality_check
from .realise import check_stabilisable, minimal, structural_keep

__all__ = ["linearize", "LinearModel", "METHODS"]

METHODS = ("auto", "me-jacobian", "me-directional", "cs-identification")
DEFAULT_DT = 0.01
DEFAULT_PULSE_STEPS = 100


def linearize(fmu_path: str | Path, inputs: Sequence[str] | str, outputs: Sequence[str],
              at: Mapping[str, float | int | bool] | None = None, method: str = "auto", dt: float | None = None,
              *, validate: bool = True, pulse_steps: int = DEFAULT_PULSE_STEPS,
              order: int | None = None) -> LinearModel:
    """Linear model of an FMU from ``inputs`` to ``outputs`` around the operating point ``at``.

    Parameters
    ----------
    fmu_path
        ``.fmu`` file (FMI 2.0 or 3.0) or extracted FMU directory.
    inputs
        Input names; the first is the control input that must stabilise the model, the others
        are disturbance inputs (e.g. a crosswind force).
    outputs
        Output names the driver senses.
    at
        Operating point: ``{name: value}`` for parameters, inputs and state start values (SI).
    method
        ``"auto"`` (ME if the FMU has it, directional derivatives where provided), or one of
        ``"me-jacobian"``, ``"me-directional"``, ``"cs-identification"``.
    dt
        Communication step of the CS experiments [s]; default the FMU's default step or 0.01 s.
    validate
        Run the multisine validation (quality report); needs the CS interface.
    pulse_steps
        Length of each CS pulse response in steps.
    order
        Model order of the CS realisation; default from the Hankel singular values.

    Raises
    ------
    FmuError
        Unknown inputs/outputs/operating-point names (listing what the FMU has), a failing FMU,
        or a CS FMU that can neither save its state nor be instantiated again.
    ModelError
        The model is not stabilisable from the control input at this operating point.
    """
    inputs = [inputs] if isinstance(inputs, str) else list(inputs)
    outputs = [outputs] if isinstance(outputs, str) else list(outputs)
    at = {str(k): v for k, v in (at or {}).items()}  # typed: checked against each variable's type
    if method not in METHODS:
        raise ModelError(f"linearize: method {method!r}: expected one of {', '.join(METHODS)}")
    if not inputs or not outputs:
        raise ModelError("linearize: at least one input and one output are needed")
    for kind, names in (("input", inputs), ("output", outputs)):
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ModelError(f"linearize: {kind} {dup[0]!r} given twice")
    with FmuFile(fmu_path) as fmu:
        fmu.check(inputs, "input")
        fmu.check(outputs, "output")
        fmu.settable(at)
        where = f"{fmu.path.name} at {at or 'its start values'}"
        if dt is None:
            de = fmu.md.defaultExperiment
            step = de.stepSize if de is not None else None
            try:
                dt = float(step) if step else DEFAULT_DT
            except ValueError:
                dt = float("nan")
            if not 0 < dt < math.inf:
                raise ModelError(f"{fmu.path.name}: <DefaultExperiment stepSize={step!r}> is not a positive "
                                 "step [s]; give the experiments' step (--dt)")
        if not 0 < dt < math.inf:  # also NaN
            raise ModelError(f"linearize: dt = {dt}: a positive step [s] is expected")
        use_me = method.startswith("me") or (method == "auto" and fmu.has_me)
        if use_me and not fmu.has_me:
            raise FmuError(f"{fmu.path.name}: method {method!r} needs Model Exchange, which this FMU lacks; "
                           "use method 'cs-identification'")
        if not use_me and not fmu.has_cs:
            raise FmuError(f"{fmu.path.name}: has neither Model Exchange nor Co-Simulation interface")
        exp = Experimenter(fmu, inputs, outputs, at, dt) if (fmu.has_cs and (validate or not use_me)) else None
        try:
            if use_me:
                model = _me_route(fmu, inputs, outputs, at, method, where)
            else:
                model = _cs_route(fmu, exp, inputs, outputs, at, where, pulse_steps, order)
            model.source = {"fmu": str(fmu.path), "fmi_version": fmu.md.fmiVersion, "dt": dt}
            if validate and exp is not None:
                delta = amplitudes(fmu, inputs, exp.u0)
                model.quality.update(quality_check(exp, model, delta))
            elif validate:
                model.quality["validation"] = "not measured: the FMU has no Co-Simulation interface"
        finally:
            if exp is not None:
                exp.close()
    return model


def _me_route(fmu: FmuFile, inputs, outputs, at, method, where) -> LinearModel:
    J = jacobians(fmu, inputs, outputs, at, method)
    keep = structural_keep(J.A, J.B, J.C, "obs")
    check_stabilisable(J.A[np.ix_(keep, keep)], J.B[keep, 0], inputs[0], [J.states[i] for i in keep], where)
    A, B, C, names = minimal(J.A, J.B, J.C, J.states)
    op = {"at": at, "u0": dict(zip(inputs, J.u0.tolist())), "y0": dict(zip(outputs, J.y0.tolist())),
          "x0": dict(zip(J.states, J.x0.tolist())), "dx0": dict(zip(J.states, J.dx0.tolist()))}
    removed = [s for s in J.states if s not in names]
    return LinearModel(A, B, C, J.D, names, inputs, outputs, op, J.method,
                       quality={"removed_states": removed})


def _cs_route(fmu: FmuFile, exp: Experimenter, inputs, outputs, at, where, pulse_steps, order) -> LinearModel:
    delta = amplitudes(fmu, inputs, exp.u0)
    A, B, C, D, res = identify(exp, delta, pulse_steps, order)
    names = [f"z{i + 1}" for i in range(A.shape[0])]
    check_stabilisable(A, B[:, 0], inputs[0], names, where)
    op = {"at": at, "u0": dict(zip(inputs, exp.u0.tolist())), "y0": dict(zip(outputs, exp.y0.tolist()))}
    q = {"markov_residual": res.markov_residual, "order": res.order,
         "hankel_singular_values": res.singular_values[: res.order + 3].tolist(),
         "experiments": f"central pulses of {delta.tolist()} for {pulse_steps} steps of {exp.dt:g} s, {exp.mode}"}
    return LinearModel(A, B, C, D, names, inputs, outputs, op, "cs-identification", quality=q)
