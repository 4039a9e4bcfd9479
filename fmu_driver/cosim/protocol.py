"""The one component protocol the master steps, modelled on FMI co-simulation.

Every participant of a co-simulation -- a vehicle FMU, the LQG driver, a forcing
function -- is a :class:`Component`. The master only ever calls these methods, in
this order: ``setup(t0)`` once, then per communication step ``get`` (outputs at t),
``set`` (inputs at t), ``do_step(t, h)`` (advance to t + h); ``terminate()`` at the end.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Sequence, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class Variable:
    """A named signal or parameter of a component (SI units inside the package)."""

    name: str
    unit: str = ""
    description: str = ""


@runtime_checkable
class Component(Protocol):
    """A stepping participant of the co-simulation."""

    name: str
    #: outputs depend on the inputs of the same instant (FMI "direct feedthrough"); the master
    #: then sets this component's inputs before reading it. Absent means False (read first).
    direct_feedthrough: bool
    inputs: Sequence[Variable]
    outputs: Sequence[Variable]
    parameters: Sequence[Variable]

    def setup(self, t0: float) -> None:
        """Instantiate/initialise at start time ``t0`` (parameters already applied)."""

    def set(self, names: Sequence[str], values: np.ndarray) -> None:
        """Set inputs ``names`` to ``values`` for the coming step."""

    def do_step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h``; raise :class:`fmu_driver.errors.FmuError` on failure."""

    def get(self, names: Sequence[str]) -> np.ndarray:
        """Values of outputs ``names`` at the current time."""

    def terminate(self) -> None:
        """Release resources; safe to call more than once and after a failure."""


class NameSelector:
    """Index arrays for name tuples of one component's variables, cached per tuple.

    ``select(names)`` returns the positions of ``names`` in ``all_names`` (the master passes the
    same tuple every step, so after the first call this is one dict lookup); an unknown name
    raises :class:`fmu_driver.errors.FmuError` listing the valid ones.
    """

    def __init__(self, component: str, kind: str, all_names: Sequence[str]) -> None:
        self.component, self.kind = component, kind
        self.index = {n: i for i, n in enumerate(all_names)}
        self._cache: dict[tuple[str, ...], np.ndarray] = {}

    def select(self, names: Sequence[str]) -> np.ndarray:
        key = names if type(names) is tuple else tuple(names)
        sel = self._cache.get(key)
        if sel is None:
            from ..errors import FmuError

            try:
                sel = np.array([self.index[n] for n in key], dtype=np.intp)
            except KeyError as err:
                raise FmuError(f"{self.component}: no {self.kind} {err.args[0]!r}; {self.kind}s are: "
                               f"{', '.join(self.index)}") from None
            self._cache[key] = sel
        return sel
