"""Human sensory and neuromuscular dynamics, Eqs. (2)-(4) of Nash & Cole.

The vestibular transfer functions are those recommended by Telban & Cardullo
(2005) and quoted as Eqs. (2)-(3) of the seed paper; the neuromuscular filter is
the second-order fit of Pick & Cole (2007), Eq. (4).
"""

from __future__ import annotations

import control
import numpy as np

from ..errors import ModelError


def otoliths() -> control.TransferFunction:
    """Eq. (2): H_oto(s) = 0.4 (1 + 10 s) / ((1 + 5 s)(1 + 0.016 s)), specific force -> percept."""
    return control.tf([0.4 * 10.0, 0.4], [5.0 * 0.016, 5.0 + 0.016, 1.0])


def semicircular_canals() -> control.TransferFunction:
    """Eq. (3): H_SCC(s) = 5.73 * 80 s^2 / ((1 + 80 s)(1 + 5.73 s)), angular velocity -> percept."""
    return control.tf([5.73 * 80.0, 0.0, 0.0], [80.0 * 5.73, 80.0 + 5.73, 1.0])


def neuromuscular(omega_nm: float, zeta_nm: float) -> control.TransferFunction:
    """Eq. (4): H_nm(s) = omega_nm^2 / (s^2 + 2 zeta_nm omega_nm s + omega_nm^2)."""
    _check_nm(omega_nm, zeta_nm)
    w2 = omega_nm * omega_nm
    return control.tf([w2], [1.0, 2.0 * zeta_nm * omega_nm, w2])


def neuromuscular_ss(omega_nm: float, zeta_nm: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (4) as ``(A, B, C)`` with states (position, rate): the fast path of every design."""
    _check_nm(omega_nm, zeta_nm)
    A = np.array([[0.0, 1.0], [-omega_nm**2, -2.0 * zeta_nm * omega_nm]])
    return A, np.array([[0.0], [omega_nm**2]]), np.array([[1.0, 0.0]])


def _check_nm(omega_nm, zeta_nm):
    if not omega_nm > 0:
        raise ModelError(f"omega_nm must be > 0 rad/s, got {omega_nm!r}")
    if not zeta_nm > 0:
        raise ModelError(f"zeta_nm must be > 0, got {zeta_nm!r}")
