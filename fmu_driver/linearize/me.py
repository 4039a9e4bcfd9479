"""Model Exchange route: Jacobians of state derivatives and outputs at the operating point.

Finite differences are central, ``J[:, j] = (f(z + h_j e_j) - f(z - h_j e_j)) / (2 h_j)`` with
``h_j = eps^(1/3) max(|z_j|, nominal_j, 1)``: the step that balances the O(h^2) truncation and
the O(eps/h) rounding error of a central difference (Nocedal & Wright, Numerical Optimization,
2nd ed. 2006, §8.1; Press et al., Numerical Recipes 3rd ed., §5.7). Where the FMU declares
``providesDirectionalDerivative(s)``, the exact products ``J e_j`` come from
``fmi2GetDirectionalDerivative`` / ``fmi3GetDirectionalDerivative`` instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import FmuError
from .fmu import FmuFile, Instance

__all__ = ["Jacobians", "jacobians"]

CENTRAL_STEP = np.finfo(float).eps ** (1.0 / 3.0)


@dataclass
class Jacobians:
    """Full (unreduced) Jacobians at the operating point."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: list[str]
    x0: np.ndarray
    u0: np.ndarray
    y0: np.ndarray
    dx0: np.ndarray
    method: str


def _nominal(v) -> float:
    try:
        return abs(float(v.nominal)) if v is not None and v.nominal is not None else 1.0
    except (TypeError, ValueError):
        return 1.0


def jacobians(fmu: FmuFile, inputs: list[str], outputs: list[str], at: dict[str, float],
              method: str = "auto") -> Jacobians:
    """Linearise ``dx/dt = f(x, u)``, ``y = g(x, u)`` of an ME FMU at ``at``.

    Parameters
    ----------
    method
        ``"auto"`` (directional derivatives if provided, else finite differences),
        ``"me-directional"`` or ``"me-jacobian"`` (finite differences).
    """
    if method == "me-directional" and not fmu.provides_directional("ME"):
        raise FmuError(f"{fmu.path.name}: method 'me-directional' needs providesDirectionalDerivative(s)=true, "
                       "which this FMU does not declare; use 'me-jacobian'")
    u_ref = fmu.check(inputs, "input")
    y_ref = fmu.check(outputs, "output")
    inst = Instance(fmu, "ME", at)
    try:
        x0, u0 = inst.get_x(), inst.get(u_ref)
        y0, dx0 = inst.get(y_ref), inst.get_dx()
        states = fmu.state_names()
        use_dd = method == "me-directional" or (method == "auto" and fmu.provides_directional("ME"))
        if use_dd:
            J = _directional(fmu, inst, u_ref, y_ref)
            used = "me-directional"
        else:
            J = _central(fmu, inst, x0, u0, u_ref, y_ref, states, inputs)
            used = "me-jacobian"
    finally:
        inst.close()
    n = len(x0)
    return Jacobians(J[:n, :n], J[:n, n:], J[n:, :n], J[n:, n:], states, x0, u0, y0, dx0, used)


def _central(fmu, inst: Instance, x0, u0, u_ref, y_ref, states, inputs) -> np.ndarray:
    n, m = len(x0), len(u0)
    noms = [_nominal(fmu.by_name.get(s)) for s in states] + [_nominal(fmu.by_name[u]) for u in inputs]
    scale = np.abs(np.concatenate([x0, u0]))
    h = CENTRAL_STEP * np.maximum(scale, np.array(noms))

    def evaluate(x, u):
        inst.set_x(x)
        inst.set(u_ref, u)
        return np.concatenate([inst.get_dx(), inst.get(y_ref)])

    cols = []
    for j in range(n + m):
        z = np.concatenate([x0, u0])
        zp, zm = z.copy(), z.copy()
        zp[j] += h[j]
        zm[j] -= h[j]
        hj = zp[j] - zm[j]  # the step actually representable (Numerical Recipes §5.7)
        fp = evaluate(zp[:n], zp[n:])
        fm = evaluate(zm[:n], zm[n:])
        cols.append((fp - fm) / hj)
    evaluate(x0, u0)
    return np.column_stack(cols)


def _directional(fmu, inst: Instance, u_ref, y_ref) -> np.ndarray:
    md = fmu.md
    x_ref = [d.variable.derivative.valueReference for d in md.derivatives]
    dx_ref = [d.variable.valueReference for d in md.derivatives]
    unknowns, knowns = dx_ref + list(y_ref), x_ref + list(u_ref)
    cols = []
    for j in range(len(knowns)):
        seed = np.zeros(len(knowns))
        seed[j] = 1.0
        cols.append(inst.directional(unknowns, knowns, seed))
    return np.column_stack(cols)
