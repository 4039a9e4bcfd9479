"""Realisation and reduction of linear models: ERA, ZOH d2c, minimal realisation, stabilisability.

References
----------
- Juang, J.-N. & Pappa, R. S. (1985). An eigensystem realization algorithm for modal parameter
  identification and model reduction. J. Guidance, Control, and Dynamics 8(5), 620-627.
- Van Loan, C. F. (1978). Computing integrals involving the matrix exponential. IEEE TAC 23(3),
  395-404 (block-matrix exponential of [[A, B], [0, 0]]).
- Kalman, R. E. (1963). Mathematical description of linear dynamical systems. SIAM J. Control 1(2)
  (canonical decomposition); Hautus, M. L. J. (1969) / Zhou, Doyle & Glover (1996), Robust and
  Optimal Control, Thm 3.2 (PBH stabilisability test).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..errors import ModelError

__all__ = ["era", "d2c_zoh", "c2d_zoh", "structural_keep", "reachable_basis", "minimal",
           "check_stabilisable", "EraResult"]


@dataclass
class EraResult:
    """A discrete realisation ``x[k+1] = Ad x[k] + Bd u[k]``, ``y[k] = C x[k] + D u[k]``."""

    Ad: np.ndarray
    Bd: np.ndarray
    C: np.ndarray
    D: np.ndarray
    singular_values: np.ndarray
    order: int
    markov_residual: float


def _choose_order(s: np.ndarray, floor: float = 1e-10) -> int:
    """Order at the largest gap ``s[n-1]/s[n]`` among singular values above ``floor*s[0]``."""
    s = s / s[0]
    cand = int(np.sum(s > floor))
    if cand <= 1:
        return 1
    tail = np.append(s[:cand], max(s[cand] if cand < len(s) else 0.0, 1e-300))
    gaps = np.log(tail[:-1]) - np.log(tail[1:])
    return int(np.argmax(gaps)) + 1


def era(markov: np.ndarray, order: int | None = None, max_blocks: int = 30) -> EraResult:
    """Eigensystem realisation algorithm (Juang & Pappa 1985, Eqs. 11-17).

    Parameters
    ----------
    markov
        Pulse responses ``Y[k]`` of shape ``(N+1, p, m)``: ``Y[0] = D``, ``Y[k] = C Ad^(k-1) Bd``.
    order
        Model order; default from the largest gap of the Hankel singular values.
    max_blocks
        Block rows (= block columns) of the Hankel matrix at most.

    Notes
    -----
    Each output row and input column is scaled to unit RMS before the SVD (so a force input in N
    and an angle in rad weigh alike) and unscaled afterwards.
    """
    Y = np.asarray(markov, dtype=float)
    n1, p, m = Y.shape
    if n1 < 5:
        raise ModelError(f"ERA needs at least 5 pulse-response samples, got {n1}")
    wy = np.sqrt(np.mean(Y[1:] ** 2, axis=(0, 2)))
    wu = np.sqrt(np.mean(Y[1:] ** 2, axis=(0, 1)))
    if not np.any(Y[1:]):
        raise ModelError("the pulse responses are identically zero: no input moves any output")
    wy[wy == 0] = 1.0  # an output no input moves / an input that moves nothing: C row / B column 0
    wu[wu == 0] = 1.0
    Ys = Y / wy[None, :, None] / wu[None, None, :]
    r = min((n1 - 1) // 2, max_blocks)  # block rows = columns; H0 uses Y[1..2r-1], H1 Y[2..2r]
    c = r
    idx = np.arange(r)[:, None] + np.arange(c)[None, :]
    H0 = Ys[idx + 1].transpose(0, 2, 1, 3).reshape(r * p, c * m)
    H1 = Ys[idx + 2].transpose(0, 2, 1, 3).reshape(r * p, c * m)
    U, s, Vt = np.linalg.svd(H0, full_matrices=False)
    n = order or _choose_order(s)
    n = min(n, len(s))
    sq = np.sqrt(s[:n])
    Un, Vn = U[:, :n], Vt[:n, :].T
    Ad = (Un.T / sq[:, None]) @ H1 @ (Vn / sq[None, :])
    Bs = (sq[:, None] * Vt[:n, :m])
    Cs = Un[:p, :] * sq[None, :]
    Bd = Bs * wu[None, :]
    C = Cs * wy[:, None]
    D = Y[0].copy()
    # reconstruction residual of the measured pulse responses
    rec = np.empty_like(Y)
    rec[0] = D
    X = Bd.copy()
    for k in range(1, n1):
        rec[k] = C @ X
        X = Ad @ X
    err = (rec[1:] - Y[1:]) / wy[None, :, None] / wu[None, None, :]
    res = float(np.linalg.norm(err) / np.linalg.norm(Ys[1:]))
    return EraResult(Ad, Bd, C, D, s / s[0], n, res)


def d2c_zoh(Ad: np.ndarray, Bd: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous (A, B) whose zero-order-hold discretisation with step ``h`` is (Ad, Bd).

    ``logm([[Ad, Bd], [0, I]]) / h = [[A, B], [0, 0]]`` (Van Loan 1978); the principal logarithm
    exists when Ad has no eigenvalue on the closed negative real axis.
    """
    n, m = Bd.shape
    z = np.linalg.eigvals(Ad)
    bad = z[(np.abs(z.imag) < 1e-9 * np.maximum(1, np.abs(z))) & (z.real <= 0)]
    if bad.size:
        raise ModelError(f"the identified discrete model has a pole at z = {bad[0].real:.3g} on the "
                         "negative real axis: no continuous-time equivalent; use a smaller step --dt")
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:], M[n:, n:] = Ad, Bd, np.eye(m)
    L = sla.logm(M)
    L = np.real_if_close(L, tol=1e6)
    if np.iscomplexobj(L):
        raise ModelError("the identified discrete model has no real continuous-time equivalent")
    L = np.asarray(L, dtype=float) / h
    return L[:n, :n], L[:n, n:]


def c2d_zoh(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation, ``expm([[A, B], [0, 0]] h)`` (Van Loan 1978)."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = sla.expm(M * h)
    return E[:n, :n], E[:n, n:]


def structural_keep(A: np.ndarray, B: np.ndarray, C: np.ndarray, which: str = "both") -> np.ndarray:
    """Indices of states structurally observable from C and/or reachable from B (exact zeros).

    A state is observable if it enters an output or the derivative of an observable state;
    reachable if an input or a reachable state enters its derivative. Removing the others is an
    exact reduction (Kalman 1963 canonical decomposition on the sparsity pattern).
    """
    n = A.shape[0]
    nz = A != 0

    def closure(seed: np.ndarray, adj: np.ndarray) -> np.ndarray:
        mark = seed.copy()
        while True:
            new = mark | adj[:, mark].any(axis=1) if mark.any() else mark
            if (new == mark).all():
                return mark
            mark = new

    obs = closure((C != 0).any(axis=0), nz.T) if which in ("both", "obs") else np.ones(n, bool)
    reach = closure((B != 0).any(axis=1), nz) if which in ("both", "reach") else np.ones(n, bool)
    return np.flatnonzero(obs & reach)


def _orth(M: np.ndarray, tol: float) -> np.ndarray:
    if M.size == 0:
        return M
    U, s, _ = np.linalg.svd(M, full_matrices=False)
    return U[:, : int(np.sum(s > tol))]


def reachable_basis(A: np.ndarray, B: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """Orthonormal basis of the reachable subspace ``span[B, AB, ..., A^(n-1)B]`` (Krylov, by SVD)."""
    tol = rtol * max(1.0, np.linalg.norm(A), np.linalg.norm(B))
    V = _orth(B, tol)
    while True:
        W = _orth(np.hstack([V, A @ V]), tol)
        if W.shape[1] == V.shape[1]:
            return W
        V = W


def minimal(A, B, C, names: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Minimal realisation: structural reduction (keeps state names) then, only if still not
    minimal numerically, the Kalman reduction onto the reachable and observable subspaces
    (states then named ``z1..``)."""
    keep = structural_keep(A, B, C)
    A, B, C = A[np.ix_(keep, keep)], B[keep], C[:, keep]
    names = [names[i] for i in keep]
    n = A.shape[0]
    if n == 0:
        return A, B, C, names
    Vr = reachable_basis(A, B)
    Vo = reachable_basis(A.T, C.T)
    if Vr.shape[1] == n and Vo.shape[1] == n:
        return A, B, C, names
    A1, B1, C1 = Vr.T @ A @ Vr, Vr.T @ B, C @ Vr
    Vo = reachable_basis(A1.T, C1.T)
    A2, B2, C2 = Vo.T @ A1 @ Vo, Vo.T @ B1, C1 @ Vo
    return A2, B2, C2, [f"z{i + 1}" for i in range(A2.shape[0])]


def check_stabilisable(A: np.ndarray, b: np.ndarray, input_name: str, state_names: list[str],
                       where: str, rtol: float = 1e-8) -> None:
    """PBH test: ``rank [A - lambda I, b] = n`` for every eigenvalue with Re(lambda) >= 0.

    Raises
    ------
    ModelError
        One line naming the mode, the input and the states that carry it.
    """
    n = A.shape[0]
    if n == 0:
        return
    scale = max(1.0, np.linalg.norm(A), np.linalg.norm(b))
    for lm in np.linalg.eigvals(A):
        if lm.real < -1e-6 * scale:
            continue
        M = np.hstack([A - lm * np.eye(n), b.reshape(n, -1)])
        Um, sv, _ = np.linalg.svd(M)
        if sv[-1] <= rtol * scale:
            w = np.abs(Um[:, -1])  # left null vector: w^H [A - lambda I, b] = 0, the mode b cannot reach
            carriers = [state_names[i] for i in np.argsort(-w)[:3] if w[i] > 1e-3 * w.max()]
            raise ModelError(
                f"{where}: not stabilisable from input {input_name!r}: the mode at s = "
                f"{lm.real:.4g}{lm.imag:+.4g}j (states {', '.join(carriers)}) does not respond to it "
                "(choose other outputs or another operating point)")
