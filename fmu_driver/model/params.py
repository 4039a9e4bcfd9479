"""The driver model's identifiable parameters (names follow the paper, Section 3.2)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from ..errors import ModelError

#: Bounds a parameter set from a user's file is held to (``scenario_schema``; sweeps resolve through
#: it). Ours, set around the box the identification searches (``identify/fit.BOUNDS``) so that no
#: plausible choice of units leaves them, and far inside where the design breaks down numerically:
#:
#: * ``q_delta`` in [1e-13, 1e9]: 10^6 beyond the search's 1e-7..1e3 on each side. Eq. (1) weighs
#:   ``q_delta u^2`` against the squared error, so ``q_delta`` is [x^2/u^2]: a change of units by
#:   1000 in ``x`` or ``u`` (rad to mrad) moves it by 10^6. 1e-300 met NaNs in the design (the
#:   Riccati solution's products), 1e300 has no stabilising LQR solution.
#: * the noise intensities ``V_e, V_omega, V_a, W, V_x, V_r`` <= 1e5: 1000 times the search's
#:   largest top (100; they scale linearly with the units). 1e300 overflowed in ``V**2`` (a run
#:   with an "overflow" note, or no stabilising Kalman solution).
#: * ``omega_nm`` <= 1000 rad/s and ``zeta_nm`` <= 50: 25 times the search's tops (40 rad/s, 2).
#:   For ``zeta_nm`` >> 1, Eq. (4) is a first-order lag with corner ``omega_nm / (2 zeta_nm)``
#:   (0.1 rad/s at 50 and 10 rad/s), below any tracking band. ``zeta_nm`` = 1e300 put infs in the design ("Array must not contain infs or NaNs").
#:
#: ``name -> (lowest, highest, lowest included)``; ``DriverParams`` itself checks only finiteness
#: and sign (the identification may map a fit's normalised values anywhere in its own bounds).
LIMITS: dict[str, tuple[float, float, bool]] = {
    "q_delta": (1e-13, 1e9, True),
    **{name: (0.0, 1e5, True) for name in ("V_e", "V_omega", "V_a", "W", "V_x", "V_r")},
    "omega_nm": (0.0, 1000.0, False),
    "zeta_nm": (0.0, 50.0, False),
}


def limit_violation(name: str, value: float) -> str | None:
    """``None`` if ``value`` is within :data:`LIMITS` of parameter ``name``, else the expectation
    (``"> 0"``, ``">= 1e-13"``, ``"<= 1e+05"``)."""
    lo, hi, closed = LIMITS[name]
    if not (value >= lo if closed else value > lo):
        return f"{'>=' if closed else '>'} {lo:g}"
    return None if value <= hi else f"<= {hi:g}"


@dataclass(frozen=True)
class DriverParams:
    """Parameters of the Nash & Cole LQG driver.

    Noise levels are *continuous-time* intensities (square roots of two-sided power
    spectral densities), so that a parameter set means the same at any step ``dt``:
    a sampled noise has standard deviation ``V / sqrt(dt)`` (see ``lti.noise_std``).

    Attributes
    ----------
    q_delta : weight on the squared plant input in the cost, Eq. (1) (> 0).
    V_e : visual measurement noise [rad sqrt(s)] or [m sqrt(s)] for preview.
    V_omega : semicircular-canal measurement noise [rad/s sqrt(s)].
    V_a : otolith measurement noise [m/s^2 sqrt(s)] (driving only).
    V_x : visual noise on the controlled output [rad sqrt(s)] (pursuit display only: the target is
        seen with ``V_e``, the output with ``V_x``).
    V_r : visual noise on the error rate [rad/s sqrt(s)] (the rate-perception variant only,
        ``PilotTask(rate=True)``).
    W : process noise on the plant input (motor noise) [input unit sqrt(s)].
    tau_vi, tau_ve : visual and vestibular delays [s] (>= one model step).
    omega_nm [rad/s], zeta_nm [-] : neuromuscular filter, Eq. (4).
    """

    q_delta: float = 1.0
    V_e: float = 1e-3
    V_omega: float = 1e-3
    V_a: float = 1e-2
    W: float = 1e-3
    V_x: float = 1e-3
    V_r: float = 1e-2
    tau_vi: float = 0.2
    tau_ve: float = 0.1
    omega_nm: float = 10.0
    zeta_nm: float = 0.3

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ModelError(f"parameter {f.name} must be a finite number, got {value!r}")
        for name in ("q_delta", "omega_nm", "zeta_nm"):
            if getattr(self, name) <= 0:
                raise ModelError(f"parameter {name} must be > 0, got {getattr(self, name)!r}")
        for name in ("V_e", "V_omega", "V_a", "W", "V_x", "V_r", "tau_vi", "tau_ve"):
            if getattr(self, name) < 0:
                raise ModelError(f"parameter {name} must be >= 0, got {getattr(self, name)!r}")

    def replace(self, **changes: float) -> "DriverParams":
        return DriverParams(**{**asdict(self), **changes})

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, float]) -> "DriverParams":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ModelError(f"unknown driver parameter(s) {unknown}; expected some of {sorted(known)}")
        return cls(**values)
