"""A minimal fmpy co-simulation session over a built FMU (FMI 2 or 3), for tests and
benchmarks: start values, ``set``/``step``/``get`` by name, captured log messages.

This is deliberately not the project's master (``fmu_driver.cosim``); it is the
plain ``setReal/doStep/getReal`` loop the FMU tests and the benchmark measure.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from fmpy import extract, read_model_description


class CoSimSession:
    """Instantiate and initialise ``fmu`` for co-simulation.

    Parameters
    ----------
    fmu : Path
        A built ``.fmu``.
    start_values : mapping, optional
        Parameter, input and state start values set before initialisation.
    t0 : float
        Start time [s].
    messages : list, optional
        List to append log messages to (lets a caller see them when instantiation fails).

    Attributes
    ----------
    messages : list of (status, message)
        Everything the FMU logged (errors are logged even with logging off).
    """

    def __init__(self, fmu: Path, start_values: Mapping[str, float] | None = None, t0: float = 0.0,
                 messages: list | None = None):
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = [] if messages is None else messages
        self._dir = extract(str(fmu), unzipdir=tempfile.mkdtemp(prefix="fmu-session-"))
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.t = t0
        self.slave = None
        try:
            self._instantiate(start_values or {}, t0)
        except Exception:
            self.close()
            raise

    def _instantiate(self, start_values: Mapping[str, float], t0: float) -> None:
        ident = self.md.coSimulation.modelIdentifier
        if self.fmi3:
            from fmpy.fmi3 import FMU3Slave

            def log3(env, status, category, message):
                self.messages.append((status, message.decode()))

            self.slave = FMU3Slave(guid=self.md.guid, unzipDirectory=self._dir, modelIdentifier=ident)
            self.slave.instantiate(logMessage=log3)
            self._apply(start_values)
            self.slave.enterInitializationMode(startTime=t0)
        else:
            from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

            def log2(env, name, status, category, message):
                self.messages.append((status, message.decode()))

            cbs = fmi2CallbackFunctions()
            cbs.logger = fmi2CallbackLoggerTYPE(log2)
            self._callbacks = cbs  # keep the ctypes callbacks alive as long as the instance
            self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self._dir, modelIdentifier=ident)
            self.slave.instantiate(callbacks=cbs)
            self.slave.setupExperiment(startTime=t0)
            self._apply(start_values)
            self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()

    def _setter(self):
        return self.slave.setFloat64 if self.fmi3 else self.slave.setReal

    def _apply(self, values: Mapping[str, float]) -> None:
        if values:
            self._setter()([self.vr[k] for k in values], [float(v) for v in values.values()])

    def set(self, values: Mapping[str, float]) -> None:
        """Set variables by name (raises fmpy's FMICallException on an error status)."""
        self._apply(values)

    def get(self, names: Sequence[str]) -> np.ndarray:
        getter = self.slave.getFloat64 if self.fmi3 else self.slave.getReal
        return np.array(getter([self.vr[n] for n in names]))

    def step(self, h: float) -> None:
        """One ``doStep`` from the current time over ``h``."""
        self.slave.doStep(self.t, h)
        self.t += h

    def run(self, h: float, inputs: Mapping[str, np.ndarray], outputs: Sequence[str]) -> np.ndarray:
        """For k = 0..n-1: set inputs[k], record outputs (at t_k, with inputs[k]), doStep(h).

        Returns an (n + 1, len(outputs)) array; the last row is at t_n with inputs[n - 1].
        """
        n = len(next(iter(inputs.values()))) if inputs else 0
        rows = []
        for k in range(n):
            self.set({name: u[k] for name, u in inputs.items()})
            rows.append(self.get(outputs))
            self.step(h)
        rows.append(self.get(outputs))
        return np.array(rows)

    def close(self) -> None:
        """Terminate and free the instance (best effort after an error), remove the unzip dir."""
        if self.slave is not None:
            for call in (self.slave.terminate, self.slave.freeInstance):
                try:
                    call()
                except Exception:  # the instance may be in the error state; freeing must still run
                    pass
            self.slave = None
        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> "CoSimSession":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
