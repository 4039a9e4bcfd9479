"""The driver's internal vehicle model from a linear model of the vehicle FMU.

A :class:`LinearModel` speaks the FMU's names (``steer``, ``lat_pos`` ...); the driver's task
wants fixed signals in a fixed order (driving: inputs ``(delta_sw, F_w)``, outputs
``(y, psi, r, a_y)``). A :class:`Port` says which FMU variable carries a driver signal and with
which gain, as the scenario's ``[connections]`` wire them: for an input
``fmu = gain * driver`` (+ offset), for an output ``driver = gain * fmu`` (+ offset). Offsets
shift the operating point only; a deviation model keeps just the gains (chain rule).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import ModelError
from .model import LinearModel
from .realise import check_stabilisable

__all__ = ["Port", "driver_model", "forward_speed"]


@dataclass(frozen=True)
class Port:
    """A driver signal, the FMU variable wired to it (``None``: not connected) and the gain."""

    driver: str
    fmu: str | None
    gain: float = 1.0


def driver_model(model: LinearModel, inputs: Sequence[Port], outputs: Sequence[Port],
                 where: str) -> LinearModel:
    """``model`` re-expressed in the driver's signals: columns/rows picked, ordered and scaled.

    An input port without an FMU variable becomes a zero column (the vehicle does not feel
    that disturbance). The first input is the driver's control: the result must be
    stabilisable from it (PBH test, :func:`.realise.check_stabilisable`).

    Raises
    ------
    ModelError
        A port naming a signal the model lacks (listing what it has), non-finite matrices, or a
        model that the control input cannot stabilise; one line each, starting with ``where``.
    """
    def pick(port: Port, names: list[str], kind: str) -> int:
        if port.fmu not in names:
            raise ModelError(f"{where}: the linear model has no {kind} {port.fmu!r} (the driver's "
                             f"{port.driver!r}); its {kind}s are: {', '.join(names) or '(none)'}")
        return names.index(port.fmu)

    n = model.A.shape[0]
    B = np.zeros((n, len(inputs)))
    D = np.zeros((len(outputs), len(inputs)))
    rows = [pick(p, model.outputs, "output") for p in outputs]
    go = np.array([p.gain for p in outputs])
    C = go[:, None] * model.C[rows]
    for k, p in enumerate(inputs):
        if p.fmu is None:
            continue
        j = pick(p, model.inputs, "input")
        B[:, k] = p.gain * model.B[:, j]
        D[:, k] = go * p.gain * model.D[rows, j]
    for key, M in (("A", model.A), ("B", B), ("C", C), ("D", D)):
        if not np.all(np.isfinite(M)):
            raise ModelError(f"{where}: the linear model's {key} matrix is not finite")
    out = LinearModel(model.A.copy(), B, C, D, list(model.states), [p.driver for p in inputs],
                      [p.driver for p in outputs], dict(model.operating_point), model.method,
                      dict(model.quality), dict(model.source))
    check_stabilisable(out.A, out.B[:, 0], inputs[0].driver, out.states, where)
    return out


def forward_speed(model: LinearModel, control: str = "delta_sw", a_y: str = "a_y", r: str = "r") -> float:
    """Forward speed ``U`` [m/s] that a planar vehicle model embodies: ``U = a_y / r`` in steady turning.

    The lateral acceleration of a body moving at speed ``U`` is ``a_y = dv/dt + U r``
    (Rajamani, *Vehicle Dynamics and Control*, 2nd ed., 2012, Sec. 2.3), so
    ``G_ay(s) / G_r(s) = U + s V(s)/R(s)`` from the steering input: its real part at a frequency
    ``w`` far below the vehicle's own poles is ``U`` to O(w^2). ``w`` is 1e-4 times the slowest
    pole that is not an integrator (|p| > 1e-6 ||A||; the rigid-body y and psi are): low enough
    for a ~1e-8 relative error on an exact model, high enough that an identified model's
    integrators, split by rounding into a pair near 0, do not matter (~1e-7 on the CS test car).

    Raises
    ------
    ModelError
        When the ratio does not give a positive finite speed (no yaw response to the control).
    """
    lam = np.abs(model.poles())
    slow = lam[lam > 1e-6 * max(1.0, float(np.linalg.norm(model.A)))] if lam.size else lam
    w = 1e-4 * (float(slow.min()) if slow.size else 1.0)
    G = model.frequency_response(np.array([w]))[0]
    j = model.inputs.index(control)
    g_ay, g_r = G[model.outputs.index(a_y), j], G[model.outputs.index(r), j]
    U = (g_ay / g_r).real if abs(g_r) > 0 else math.nan
    if not (math.isfinite(U) and U > 0):
        raise ModelError(f"cannot tell the forward speed from the linear model: at {w:.3g} rad/s the gains "
                         f"{a_y}/{control} = {abs(g_ay):.4g}, {r}/{control} = {abs(g_r):.4g} do not give "
                         f"a positive a_y / r (= U in a steady turn)")
    return float(U)
