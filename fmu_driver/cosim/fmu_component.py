"""An FMU as a co-simulation :class:`~fmu_driver.cosim.protocol.Component`, on :mod:`fmu_driver.fmi`.

Supported interfaces
--------------------
* FMI 2.0 and FMI 3.0 Co-Simulation: the FMU's own solver advances each communication step
  (``fmi2DoStep`` / ``fmi3DoStep``).
* FMI 2.0 Model Exchange: integrated here with the fixed-step RK4 method of
  :mod:`fmu_driver.cosim.me_integrator`.

Signals are float64 arrays. Real/Float64 variables go through preallocated ctypes buffers with a
bound raw C call (one FMI call per :meth:`get`/:meth:`set`). Integer, Boolean and Enumeration
variables (and FMI 3 Float32) are read as floats and set from integral floats, through separate
per-type calls only for name tuples that contain them.

Hot path (``get``/``set`` per step): one dict lookup keyed by ``tuple(names)`` (the tuple itself
when a tuple is passed), one tuple unpack and the bound call; no type branch. A key built per call
(``(write, *names)``) and attribute reads of a :class:`~fmu_driver.fmi.RealBuffer` cost ~0.2 us
per call on the aircraft pitch FMU, ~7 % of a set/do_step/get step.

Every failure raises :class:`~fmu_driver.errors.FmuError` with one line naming the component, the
FMI call or variable, the time and the status, followed by the FMU's last log messages.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import FmuError
from ..fmi import Fmu, Instance, check_start_value, describe_fmu, open_description, status_name
from .me_integrator import DEFAULT_MAX_SUBSTEP, Rk4Integrator
from .protocol import Variable

__all__ = ["FmuComponent", "describe_fmu", "read_fmu_description", "DEFAULT_MAX_SUBSTEP"]

_FAST = ("Real", "Float64")  # the types of the raw-buffer path
_NUMERIC = ("Real", "Float64", "Float32", "Integer", "Enumeration", "Boolean", "Int8", "UInt8", "Int16",
            "UInt16", "Int32", "UInt32", "Int64", "UInt64")


def _no_call() -> int:
    """The status of a get/set of no variables (no FMI call is made)."""
    return 0


def read_fmu_description(path: str | Path):
    """fmpy's model description of a checked FMU (see :func:`fmu_driver.fmi.open_description`).

    Raises
    ------
    FmuError
        For a file that is not a usable FMU (one line naming it).
    """
    return open_description(path, require_binary=False).md


class FmuComponent:
    """An FMI 2.0/3.0 FMU stepped by the master.

    Parameters
    ----------
    path
        ``.fmu`` file (or extracted directory).
    name
        Component name used in connections and messages (default: the model name).
    start_values
        ``{variable: value}`` applied before initialisation (parameters, inputs, start values).
    step_size
        Nominal communication step [s]; used for Model Exchange sub-stepping only.
    interface
        ``"cs"``, ``"me"`` or ``"auto"`` (Co-Simulation if the FMU offers it, else Model Exchange).
    max_substep
        Upper bound [s] of the RK4 sub-step for Model Exchange.
    log_keep
        How many of the FMU's last log messages to keep for error messages.

    Raises
    ------
    FmuError
        Not a usable FMU, an interface it does not offer, or a bad start value (name or type).
    """

    def __init__(self, path: str | Path, name: str | None = None,
                 start_values: Mapping[str, float | int | bool | str] | None = None,
                 step_size: float | None = None, interface: str = "auto",
                 max_substep: float = DEFAULT_MAX_SUBSTEP, log_keep: int = 20) -> None:
        self.path = Path(path)
        self._fmu = Fmu(self.path)
        d = self._fmu.description
        self._description = d
        self.model_description = d.md
        self.fmi_version = d.fmi_version
        self.name = name or d.model_name
        self.interface = d.choose_interface(interface, self.name)
        if self.interface == "me" and d.fmi_version != "2.0":
            raise FmuError(f"{self.path}: Model Exchange is supported for FMI 2.0 only "
                           f"(this FMU is FMI {d.fmi_version}; use interface = \"cs\" if offered)")
        self.step_size = step_size
        self.max_substep = float(max_substep)
        self._log_keep = log_keep
        self._vars = d.scalar  # read by scenario._has until it uses has_variable
        self._start = {k: check_start_value(d, k, v, self.name) for k, v in (start_values or {}).items()}
        self.inputs, self.outputs, self.parameters = (
            [Variable(v.name, v.unit, v.description) for v in d.variables.values()
             if v.causality == c and not v.dimensions]  # FMI 3 arrays: not exchanged (Description.variable)
            for c in ("input", "output", "parameter"))
        self._inst: Instance | None = None
        self._last_log: list[str] = []
        # name tuple -> (values, call, function) of get / set (see _buffer)
        self._get_buffers: dict[tuple[str, ...], tuple[np.ndarray, Any, str]] = {}
        self._set_buffers: dict[tuple[str, ...], tuple[np.ndarray, Any, str]] = {}
        self._time = 0.0

    # ------------------------------------------------------------------ variables
    @property
    def direct_feedthrough(self) -> bool:
        """Whether any output may depend on an input of the same instant (see
        :attr:`fmu_driver.fmi.Description.direct_feedthrough`)."""
        return self._description.direct_feedthrough

    def variable(self, name: str):
        """The fmpy ``ScalarVariable`` ``name``; unknown names list close matches and all variables."""
        return self._description.variable(name, self.name)

    def has_variable(self, name: str) -> bool:
        """Whether the FMU has a variable ``name`` (any causality)."""
        return name in self._description.scalar

    @property
    def log(self) -> list[str]:
        """The FMU's last log messages, ``"[STATUS] message"``."""
        if self._inst is not None:
            return [f"[{status_name(s)}] {m}" for s, m in self._inst.log]
        return list(self._last_log)

    # ------------------------------------------------------------------ protocol
    def setup(self, t0: float) -> None:
        """Instantiate, apply start values and initialise at ``t0``."""
        self.terminate()
        inst = self._fmu.instantiate(self.interface, self.name, logging_on=True, log_keep=self._log_keep)
        self._inst = inst
        inst.initialize(t0, self._start)
        if self.interface == "me":
            integrator = Rk4Integrator(inst, self.max_substep)
            integrator.start(t0)
            self.do_step = integrator.step
        else:
            self.do_step = inst.do_step  # bound once: no extra frame per step
        inst.time = float(t0)

    def _buffer(self, key: tuple[str, ...], write: bool) -> tuple[np.ndarray, Any, str]:
        """``(values, call, function)`` for the name tuple ``key``, built once and cached.

        ``values`` is a float64 array and ``call() -> status`` moves it to (``write``) or from the
        FMU: the raw ``fmi2SetReal``/``fmi2GetReal``/``fmi3SetFloat64``/``fmi3GetFloat64`` call of
        a :class:`~fmu_driver.fmi.RealBuffer` when every variable is Real/Float64, else a typed
        call by name (:meth:`_set_typed` / :meth:`_get_typed`), so :meth:`set`/:meth:`get` do not
        branch on the types.
        """
        types = []
        for n in key:
            v = self.variable(n)
            if v.type not in _NUMERIC:
                raise FmuError(f"{self.name}: variable {n!r} is {v.type}; only numeric variables "
                               f"(Real/Float, Integer, Boolean, Enumeration) can be "
                               f"{'set' if write else 'read'}")
            types.append(v.type)
        if all(t in _FAST for t in types):
            rb = self._inst.real_buffer([self.variable(n).valueReference for n in key], write)
            buf = (rb.values, rb.call if rb.n else _no_call, rb.function)
        else:
            values = np.zeros(len(key))
            typed = self._set_typed if write else self._get_typed
            buf = (values, partial(typed, key, tuple(types), values), "set" if write else "get")
        (self._set_buffers if write else self._get_buffers)[key] = buf
        return buf

    def set(self, names: Sequence[str], values: np.ndarray) -> None:
        """Set inputs ``names`` from floats (one FMI call per type; integral values for Integer,
        0/1 for Boolean)."""
        key = tuple(names)
        buf = self._set_buffers.get(key) or self._buffer(key, True)
        view, call, function = buf
        view[:] = values
        status = call()
        if status > 1:
            raise self._inst.error(f"{function} failed", status, self.time)

    def get(self, names: Sequence[str]) -> np.ndarray:
        """Values of variables ``names`` at the current time as floats (a fresh array)."""
        key = tuple(names)
        buf = self._get_buffers.get(key) or self._buffer(key, False)
        view, call, function = buf
        status = call()
        if status > 1:
            raise self._inst.error(f"{function} failed", status, self.time)
        return view.copy()

    def _get_typed(self, names: tuple[str, ...], types: tuple[str, ...], out: np.ndarray) -> int:
        out[:] = np.array(self._inst.get(names), dtype=float)
        return 0

    def _set_typed(self, names: tuple[str, ...], types: tuple[str, ...], values: np.ndarray) -> int:
        out = {}
        for name, vtype, x in zip(names, types, values):
            if vtype in ("Real", "Float64", "Float32"):
                out[name] = float(x)
                continue
            if not np.isfinite(x) or x != round(x) or (vtype == "Boolean" and x not in (0.0, 1.0)):
                want = "0 or 1" if vtype == "Boolean" else "an integral value"
                raise FmuError(f"{self.name}: input {name!r} is {vtype} and needs {want}, got {float(x)!r} "
                               f"at t={self.time:.6g} s")
            out[name] = bool(x) if vtype == "Boolean" else int(round(x))
        self._inst.set(out)
        return 0

    @property
    def time(self) -> float:
        """The current time [s] (of the instance; the last one after :meth:`terminate`)."""
        return self._inst.time if self._inst is not None else self._time

    def do_step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h``; a non-OK status raises :class:`FmuError`.

        :meth:`setup` replaces this by the instance's (or the RK4 integrator's) bound step.
        """
        raise FmuError(f"{self.name}: do_step before setup")

    def terminate(self) -> None:
        """Terminate and free the instance and remove the extracted FMU; safe after failures
        and when called twice (a later :meth:`setup` extracts again)."""
        inst, self._inst = self._inst, None
        if inst is not None:
            self._last_log = [f"[{status_name(s)}] {m}" for s, m in inst.log]
            self._time = inst.time
            inst.close()
        self.__dict__.pop("do_step", None)
        self._get_buffers.clear()
        self._set_buffers.clear()
        self._fmu.close()
