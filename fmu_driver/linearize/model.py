"""The result of a linearisation: a continuous-time state-space model with its provenance."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import DataError
from ..outputs import atomic_write_text

__all__ = ["LinearModel", "FORMAT"]

FORMAT = "fmu-driver linear model"
METHODS = ("me-jacobian", "me-directional", "cs-identification")


@dataclass
class LinearModel:
    """``dx/dt = A x + B u``, ``y = C x + D u`` in deviations from an operating point (SI units).

    Attributes
    ----------
    A, B, C, D
        Continuous-time matrices.
    states, inputs, outputs
        Names; states are FMU state names (ME) or ``z1..`` for an identified basis.
    operating_point
        ``{"at": {...}, "u0": {...}, "y0": {...}}`` -- the values set and found.
    method
        ``"me-jacobian"``, ``"me-directional"`` or ``"cs-identification"``.
    quality
        Fit residual and frequency-response error (see :func:`fmu_driver.linearize.quality.check`).
    source
        The FMU file and settings the model came from.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: list[str]
    inputs: list[str]
    outputs: list[str]
    operating_point: dict[str, Any] = field(default_factory=dict)
    method: str = "me-jacobian"
    quality: dict[str, Any] = field(default_factory=dict)
    source: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.A, self.B, self.C, self.D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in
                                          (self.A, self.B, self.C, self.D))
        n, m, p = len(self.states), len(self.inputs), len(self.outputs)
        if n == 0:
            self.A, self.B, self.C = np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0))
        shapes = {"A": (n, n), "B": (n, m), "C": (p, n), "D": (p, m)}
        for key, shape in shapes.items():
            if getattr(self, key).shape != shape:
                raise DataError(f"linear model: {key} has shape {getattr(self, key).shape}, expected {shape} "
                                f"from {n} states, {m} inputs, {p} outputs")
        if self.method not in METHODS:
            raise DataError(f"linear model: method {self.method!r}, expected one of {', '.join(METHODS)}")

    # -- views ---------------------------------------------------------------------------
    def as_control(self):
        """The model as a :class:`control.StateSpace` with named signals."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, states=self.states or None,
                          inputs=self.inputs, outputs=self.outputs)

    def poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.A) if self.A.size else np.zeros(0)

    def frequency_response(self, omega: np.ndarray) -> np.ndarray:
        """``G(j omega)`` of shape ``(len(omega), p, m)``."""
        n = self.A.shape[0]
        out = np.empty((len(omega), *self.D.shape), dtype=complex)
        for k, w in enumerate(omega):
            out[k] = self.D + (self.C @ np.linalg.solve(1j * w * np.eye(n) - self.A, self.B) if n else 0)
        return out

    def dc_gain(self) -> np.ndarray:
        """Steady-state gain ``G(0) = D - C A^-1 B``; +-inf where a pole at s = 0 makes it unbounded.

        When A has an eigenvalue within 1e-6 ||A|| of zero (an integrator, or an identified one
        split by rounding) each channel is judged from ``G(j w)`` at w = 1e-4 and 1e-5 rad/s: a
        channel growing more than fivefold has a pole at the origin.
        """
        if self.A.size == 0:
            return self.D.copy()
        if np.abs(self.poles()).min() > 1e-6 * max(1.0, np.linalg.norm(self.A)):
            return self.D - self.C @ np.linalg.solve(self.A, self.B)
        g1, g2 = self.frequency_response(np.array([1e-4, 1e-5]))
        pole = np.abs(g2) > 5 * np.abs(g1)
        lead = np.where(np.abs(g2.real) >= np.abs(g2.imag), g2.real, -g2.imag)
        return np.where(pole, np.copysign(np.inf, lead), g2.real)

    def low_frequency_gains(self, band: tuple[float, float] = (0.05, 0.5)) -> list[list[tuple[int, float]]]:
        """Per channel the low-frequency asymptote ``G(s) ~ K / s^k`` read across ``band`` [rad/s].

        The order ``k`` (0 a static gain, 1 an integrator, 2 a double integrator) is the rounded
        log-log slope of ``|G(j w)|`` between the band's ends, and ``K`` is signed from
        ``(j w)^k G(j w)`` at the band's lower end. Unlike :meth:`dc_gain` no value is read at
        or below a pole near the origin, which an identified model puts where the rigid-body
        integrators are (the values read there changed sign between identifications). A channel
        with no response gives ``(0, 0.0)``.

        Returns
        -------
        list of list of (int, float)
            ``[output][input] -> (k, K)``.
        """
        w = np.array(band, float)
        g = self.frequency_response(w)
        out = []
        for i in range(g.shape[1]):
            row = []
            for j in range(g.shape[2]):
                lo, hi = g[:, i, j]
                if abs(lo) == 0.0 or abs(hi) == 0.0:
                    row.append((0, 0.0))
                    continue
                k = max(0, int(round(-np.log(abs(hi) / abs(lo)) / np.log(w[1] / w[0]))))
                scaled = (1j * w[0]) ** k * lo
                row.append((k, float(scaled.real if abs(scaled.real) >= abs(scaled.imag) else scaled.imag)))
            out.append(row)
        return out

    def gains_text(self, band: tuple[float, float] = (0.05, 0.5)) -> str:
        """:meth:`low_frequency_gains` as lines ``output/input: K`` or ``K / s^k``."""
        lines = []
        for i, row in enumerate(self.low_frequency_gains(band)):
            for j, (k, K) in enumerate(row):
                form = {0: f"{K:.6g}", 1: f"{K:.6g} / s"}.get(k, f"{K:.6g} / s^{k}")
                lines.append(f"  {self.outputs[i]}/{self.inputs[j]}: {form}")
        return "\n".join(lines)

    def describe(self) -> str:
        """A human-readable summary: method, quality, poles, low-frequency gains and matrices."""
        fmt = lambda M: np.array2string(M, precision=6, suppress_small=False, max_line_width=140)
        lines = [f"linear model: {len(self.states)} states, inputs {self.inputs}, outputs {self.outputs}",
                 f"method: {self.method}", f"operating point: {self.operating_point.get('at', {})}"]
        q = self.quality
        if q:
            lines.append("quality: " + ", ".join(f"{k} = {v:.3g}" for k, v in q.items()
                                                  if isinstance(v, float)))
        lines.append("poles [1/s]: " + ", ".join(f"{p.real:.5g}{p.imag:+.5g}j" for p in self.poles()))
        lines.append("DC gains as low-frequency asymptotes G ~ K / s^k (read at 0.05-0.5 rad/s, never on a pole near 0):\n"
                     + self.gains_text())
        lines.append(f"states: {self.states}")
        for key in "ABCD":
            lines.append(f"{key} =\n{fmt(getattr(self, key))}")
        return "\n".join(lines)

    # -- file ----------------------------------------------------------------------------
    def to_json(self, path: str | Path) -> Path:
        """Write the saved-linear-model file that a scenario's internal-model key can name."""
        path = Path(path)
        doc = {"format": FORMAT, "version": 1, "method": self.method, "states": self.states,
               "inputs": self.inputs, "outputs": self.outputs,
               **{k: getattr(self, k).tolist() for k in "ABCD"},
               "operating_point": self.operating_point, "quality": self.quality, "source": self.source}
        text = json.dumps(doc, indent=1, default=_jsonable)
        return atomic_write_text(path, text)  # whole or not at all (a full disk keeps no cut file)

    @classmethod
    def from_json(cls, path: str | Path) -> "LinearModel":
        """Read a file written by :meth:`to_json`; bad content raises one-line :class:`DataError`."""
        path = Path(path)
        if path.exists() and not path.is_file() and not path.is_dir():  # /dev/zero: read until memory ends
            raise DataError(f"{path}: cannot read a linear model: not a regular file (a device, FIFO or socket)")
        try:
            doc = json.loads(path.read_text())
        except (OSError, ValueError) as err:
            raise DataError(f"{path}: cannot read a linear model: {err}") from None
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            raise DataError(f"{path}: 'format' must be {FORMAT!r}")
        for key in ("A", "B", "C", "D", "states", "inputs", "outputs", "method"):
            if key not in doc:
                raise DataError(f"{path}: key {key!r} missing")
        try:
            return cls(**{k: doc[k] for k in ("A", "B", "C", "D", "states", "inputs", "outputs", "method")},
                       operating_point=doc.get("operating_point", {}), quality=doc.get("quality", {}),
                       source=doc.get("source", {}))
        except DataError as err:
            raise DataError(f"{path}: {err}") from None
        except (TypeError, ValueError) as err:
            raise DataError(f"{path}: matrices must be lists of rows of numbers: {err}") from None


def _jsonable(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
