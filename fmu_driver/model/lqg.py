"""LQR on Eq. (1) and a steady-state Kalman filter with delayed measurements.

Design (``design``)
-------------------
1. The internal plant ``x(k+1) = A x + B delta_hat + G (w, w_t, w_d)`` is assembled from
   the task's ZOH blocks (``plant.assemble``).
2. LQR: ``delta_hat = -K x`` minimising Eq. (1), ``sum q_delta delta_hat^2 + (y - f_t)^2``,
   from the discrete algebraic Riccati equation (DARE).
3. Measurements are sensed signals delayed by ``tau_vi`` (vision) or ``tau_ve``
   (vestibular), interpolated between adjacent shift-register taps for a fractional
   delay (``lti.delay_taps``), plus white noise of intensity ``V_e``, ``V_omega``, ``V_a``.
4. Both DAREs are solved by structure-preserving doubling (``dare_doubling``), with scipy's
   QZ solver as the fallback; each solution is checked by its residual.
5. Kalman filter in the predictor form of Kleinman, Baron & Levison (1970): with the
   common delay ``d`` (whole steps of the shorter delay), the filter estimates
   ``xi(k) = x(k - d)`` from the measurements on a system that carries only the *extra*
   delay of the slower channel as shift registers; the current state is then predicted
   exactly with the known past commands,
   ``x_hat(k|k) = A^d xi_hat(k|k) + sum_{i<d} A^(d-1-i) B delta_hat(k-d+i)``.
   This equals the Kalman filter on the fully delay-augmented system (``predictor=False``;
   proven in the tests), at a fraction of the cost: the DARE is solved on
   ``n + extra`` states instead of ``n + all delay taps``.

Noise intensities are converted to sampled variances ``intensity^2 / dt`` (``lti.noise_std``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import scipy.linalg
from scipy.linalg.lapack import dgesv

from ..errors import ModelError
from .lti import delay_taps, noise_std
from .params import DriverParams
from .plant import Assembled, assemble, reassemble
from .tasks import Channel, Task

EXTERNALS = ("delta_hat", "w", "w_t", "w_d")


@dataclass
class DriverDesign:
    """Everything the stepping driver and the closed-loop analysis need; see ``design``.

    A design owns what it depends on: the channels and preview distances of its step are
    stored here (``design`` asks the task once), so designing the same task again at another
    step leaves this design unchanged.
    """

    task: Task
    params: DriverParams
    dt: float
    plant: Assembled
    K: np.ndarray                 # LQR gain, delta_hat = -K x
    L: np.ndarray                 # filtered Kalman gain of the estimator system
    P: np.ndarray                 # a-priori error covariance of the estimator system
    A_X: np.ndarray               # estimator system (xi + extra-delay registers)
    B_X: np.ndarray
    G_X: np.ndarray               # noise input matrix of the estimator system, noises (w, w_t, w_d)
    C_X: np.ndarray
    d: int                        # common delay in steps handled by the predictor
    taps: list[tuple[int, float]]  # per channel (whole steps, fraction)
    meas_std: np.ndarray          # sampled std of each channel's measurement noise
    proc_std: np.ndarray          # sampled std of the plant noises (w, w_t, w_d)
    channels: tuple[Channel, ...]  # the task's channels at this step (``task.channels(dt)``)
    preview_distances: np.ndarray | None = None  # read-only copy of ``task.preview_distances(dt)``
    plant_blocks: tuple = field(default=(), repr=False, compare=False)  # ``task.plant_blocks(params, dt)`` (the arms' ``nm`` first)
    # the two Riccati problems as solved, ``(A, B, Q, R)`` and their solutions (``design(reuse=)``)
    lqr_problem: tuple | None = field(default=None, repr=False, compare=False)
    kalman_problem: tuple | None = field(default=None, repr=False, compare=False)
    S: np.ndarray | None = field(default=None, repr=False, compare=False)  # LQR Riccati solution

    @property
    def raw_inputs(self) -> tuple[str, ...]:
        """The raw signals the stepping driver reads each step, in order (one per channel)."""
        return tuple(c.name for c in self.channels)


def _unstable_modes_ok(A: np.ndarray, M: np.ndarray, transpose: bool, tol: float = 1e-10) -> bool:
    """PBH eigenvector test: every mode with ``|lambda| >= 1`` is reached by ``M``.

    ``transpose=False``: controllability of the mode from the input matrix ``M``
    (left eigenvector ``w``, ``w^H M != 0``); ``transpose=True``: observability from the
    output matrix ``M`` (right eigenvector ``v``, ``M v != 0``).
    """
    lam, vec = np.linalg.eig(A.T if not transpose else A)       # LAPACK dgeev, as scipy's (less wrapping)
    i = np.flatnonzero(np.abs(lam) >= 1.0 - 1e-9)
    return _reached(vec[:, i], M.T if not transpose else M, tol)


def _reached(vecs: np.ndarray, Mx: np.ndarray, tol: float = 1e-10) -> bool:
    """Whether ``Mx v != 0`` (relative to ``|Mx|``, ``tol``) for every column ``v`` of ``vecs`` (PBH)."""
    scale = np.linalg.norm(Mx) or 1.0
    for v in vecs.T:
        if np.linalg.norm(Mx @ (v / np.linalg.norm(v))) <= tol * scale:
            return False
    return True


def dare_doubling(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
                  tol: float = 1e-13, max_iter: int = 80, settle: bool = False) -> np.ndarray:
    """Stabilising solution of ``X = A'XA - A'XB (R + B'XB)^-1 B'XA + Q`` by structure-preserving doubling.

    The SDA of Chu, Fan, Lin & Wang (2004), "Structure-preserving algorithms for periodic discrete-time
    algebraic Riccati equations", Int. J. Control 77(8): ``A_{k+1} = A_k (I + G_k H_k)^-1 A_k``,
    ``G_{k+1} = G_k + A_k (I + G_k H_k)^-1 G_k A_k'``, ``H_{k+1} = H_k + A_k' H_k (I + G_k H_k)^-1 A_k``,
    with ``G_0 = B R^-1 B'``, ``H_0 = Q``; ``H_k -> X`` quadratically. It needs no eigenvalue
    reordering, so it also works where the QZ-based solver reports an ill-conditioned reordering
    (a singular ``A``, as a preview shift register makes it, with modes near the unit circle).

    Parameters
    ----------
    A : numpy.ndarray
        ``(n, n)`` state matrix.
    B : numpy.ndarray
        ``(n, m)`` input matrix.
    Q : numpy.ndarray
        ``(n, n)`` symmetric positive semi-definite state weight.
    R : numpy.ndarray
        ``(m, m)`` symmetric positive definite input weight.
    tol : float
        Change of ``H_k`` (1-norm) relative to ``max(1, |H_k|)`` at which the iteration stops.
    settle : bool
        Also wait for ``A_k`` to vanish (``max |A_k| <= 1e-10``; with ``tol``), or for ``H_k`` to stop
        changing at all.  The change of ``H_k`` is not monotone: along a closed-loop mode close to
        the unit circle it can dip near ``tol`` for several steps before that mode's share arrives,
        and a solution taken in the dip is not stabilising.  :func:`solve_dare` retries so.
    max_iter : int
        Doubling steps before giving up.

    Returns
    -------
    numpy.ndarray
        ``(n, n)`` solution ``X`` (unchecked: :func:`solve_dare` checks residual and stability).

    Raises
    ------
    ModelError
        If the iteration does not converge in ``max_iter`` steps.
    numpy.linalg.LinAlgError
        If ``R`` or ``I + G_k H_k`` is singular.
    """
    n = A.shape[0]
    Ak, Gk, Hk = A.copy(), B @ np.linalg.solve(R, B.T), Q.copy()
    eye = np.eye(n)
    # numpy's overhead is a good part of each n ~ 20 step, so a step does only what it must: one
    # product A_k [W^-1 A_k, W^-1 G_k], no symmetrisation (G_k, H_k stay symmetric to rounding; the
    # result is symmetrised once), and the 1-norm of H_k (for the relative change) is computed only
    # once the change is below a tenth of its upper bound |H_k| + |dH_k|, which stands in before
    scale = max(1.0, np.abs(Hk).sum(axis=0).max())
    for _ in range(max_iter):
        # one factorisation of W = I + G H for both right-hand sides (A_k and G_k)
        _, _, WAG, info = dgesv(eye + Gk @ Hk, np.hstack([Ak, Gk]))
        if info != 0:
            raise np.linalg.LinAlgError("I + G_k H_k is singular")
        dH = Ak.T @ Hk @ WAG[:, :n]                  # H_{k+1} - H_k
        AW = Ak @ WAG                                # (A_{k+1}, A_k W^-1 G_k)
        Gk = Gk + AW[:, n:] @ Ak.T
        Ak = AW[:, :n]
        Hk = Hk + dH
        # 1-norms (largest absolute column sum), written out: np.linalg.norm costs as much as a step here
        change = np.abs(dH).sum(axis=0).max()
        scale += change                              # >= max(1, |H_{k+1}|_1)
        if change <= 0.1 * scale:
            scale = max(1.0, np.abs(Hk).sum(axis=0).max())
        if change <= tol * scale and (not settle or change == 0.0 or np.abs(Ak).max() <= 1e-10):
            return 0.5 * (Hk + Hk.T)
    raise ModelError("the Riccati equation of the design did not converge (doubling algorithm)")


def solve_dare(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, what: str) -> np.ndarray:
    """Stabilising DARE solution: :func:`dare_doubling` (about 2x faster than QZ here, and robust
    where QZ reordering fails), again with ``settle=True`` if its solution fails the check, else
    ``scipy.linalg.solve_discrete_are`` (10-40x the doubling's time on 20-50 states).

    A solution is accepted only if its residual is small relative to ``X`` and ``Q`` and it is
    stabilising: ``A - B K`` with ``K = (R + B'XB)^-1 B'XA`` has every eigenvalue inside the unit
    circle (a cost blind to a marginal mode has a non-stabilising solution only).

    Parameters
    ----------
    A, B, Q, R : numpy.ndarray
        The DARE ``X = A'XA - A'XB (R + B'XB)^-1 B'XA + Q`` (shapes as in :func:`dare_doubling`).
    what : str
        The equation's name for the error message (``"LQR"``, ``"Kalman filter"``).

    Returns
    -------
    numpy.ndarray
        ``(n, n)`` stabilising solution ``X``.

    Raises
    ------
    ModelError
        Naming ``what``, if neither solver gives a stabilising solution with a small residual.
    """
    return _solve_dare(A, B, Q, R, what)[0]


def _solve_dare(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, what: str) -> tuple[np.ndarray, np.ndarray]:
    """:func:`solve_dare` and the gain ``K = (R + B'XB)^-1 B'XA`` its check computed (the LQR's gain)."""
    def checked(X):
        if not np.all(np.isfinite(X)):
            return None
        XA, XB = X @ A, X @ B
        Rb = R + B.T @ XB
        K = (B.T @ XA) / Rb[0, 0] if Rb.shape == (1, 1) else np.linalg.solve(Rb, B.T @ XA)  # one input: a division
        res = A.T @ (XA - XB @ K) - X + Q
        scale = max(np.abs(X).max(), np.abs(Q).max(), np.finfo(float).tiny)
        ok = (np.abs(res).max() <= 1e-9 * scale
              and np.abs(np.linalg.eigvals(A - B @ K)).max() < 1.0 - 1e-12)
        return K if ok else None

    for settle in (False, True):
        try:
            X = dare_doubling(A, B, Q, R, settle=settle)
            K = checked(X)
            if K is not None:
                return X, K
        except (ModelError, np.linalg.LinAlgError):
            pass
    try:
        X = scipy.linalg.solve_discrete_are(A, B, Q, R)
        K = checked(X)
        if K is not None:
            return X, K
    except (ValueError, np.linalg.LinAlgError):
        pass
    raise ModelError(f"the {what} Riccati equation has no stabilising solution for these parameters "
                     "(a marginal mode the cost or the noise does not reach?)")


def _check_step(dt: float) -> None:
    if not (isinstance(dt, (int, float)) and dt > 0 and np.isfinite(dt)):
        raise ModelError(f"model step dt must be > 0 s, got {dt!r}")


def _check_design_inputs(channels: tuple[Channel, ...], params: DriverParams) -> None:
    for ch in channels:
        if getattr(params, ch.noise) <= 0:
            raise ModelError(f"parameter {ch.noise} must be > 0 for the {ch.name!r} channel, "
                             f"got {getattr(params, ch.noise)!r}")


def _register_plan(task: Task, channels: tuple[Channel, ...], taps, d, alias: bool = True):
    """Terms ``(channel, key, gain, lag)`` and register lengths ``{key: cells}`` of the cheaper plan.

    A key is a tuple of ``(signal, gain)`` pairs: the quantity a register delays. Plan A
    delays each channel's whole measurement; plan B delays each distinct signal, first
    replacing a delayed signal by an equal signal of the current state where the task has one.
    """
    plans = []
    for by_signal in ((False, True) if alias else (False,)):
        terms, lengths = [], {}
        for c, (ch, (nc, f)) in enumerate(zip(channels, taps)):
            meas = tuple(task.measurement(ch))
            for lag, weight in ((nc - d, 1.0 - f), (nc - d + 1, f)):
                if weight == 0.0:
                    continue
                if not by_signal or lag == 0:
                    terms.append((c, meas, weight, lag))
                    parts = [] if lag == 0 else [meas]
                else:
                    parts = []
                    for sig, gain in meas:
                        alias = task.delayed_alias(sig, lag)
                        if alias is not None:
                            terms.append((c, ((alias, 1.0),), weight * gain, 0))
                        else:
                            terms.append((c, ((sig, 1.0),), weight * gain, lag))
                            parts.append(((sig, 1.0),))
                for key in parts:
                    lengths[key] = max(lengths.get(key, 0), lag)
        plans.append((sum(lengths.values()), terms, lengths))
    _, terms, lengths = min(plans, key=lambda p: p[0])
    return terms, lengths


def estimator_system(plant: Assembled, task: Task, params: DriverParams, dt: float, predictor: bool = True,
                     channels: tuple[Channel, ...] | None = None):
    """The system the Kalman filter runs on: ``xi(k) = x(k - d)`` plus shift registers.

    Channel ``c`` measures ``(1 - f_c) s_c(k - n_c) + f_c s_c(k - n_c - 1)``; relative to ``xi``
    its lags are ``n_c - d`` and ``n_c - d + 1``. At lag 0 a measurement is read from ``xi``; at
    lag ``l >= 1`` from cell ``l`` of a shift register -- of the channel's measurement (one
    visual error ``f_t - x``), or of each distinct signal (a hundred preview errors
    ``p_j - y - d_j psi`` need registers of ``y`` and ``psi`` only, since a path point seen
    ``l`` steps ago is the point ``l`` cells closer now, ``task.delayed_alias``), whichever
    needs fewer cells (Kleinman, Baron & Levison 1970 for the predictor form).

    Parameters
    ----------
    plant : Assembled
        The internal plant (``plant.assemble`` of ``task.plant_blocks(params, dt)``).
    task : Task
        The task (its ``measurement`` and ``delayed_alias``).
    params : DriverParams
        The delays ``tau_vi``, ``tau_ve`` named by the channels.
    dt : float
        Model step [s].
    predictor : bool
        ``True``: the common delay ``d`` is left to the predictor; ``False``: the naive
        reference, every channel delayed in full with no aliasing (``d = 0``).
    channels : tuple of Channel, optional
        The design's channels (default ``task.channels(dt)``).

    Returns
    -------
    A_X, B_X, G_X, C_X : numpy.ndarray
        Estimator system ``X(k+1) = A_X X + B_X delta_hat + G_X (w, w_t, w_d)``, ``y = C_X X``.
    d : int
        Common delay in whole steps.
    taps : list of (int, float)
        Per channel, whole steps and fraction of its delay (``lti.delay_taps``).

    Raises
    ------
    ModelError
        For a delay shorter than one step (``lti.delay_taps``), or a sensed signal that depends
        directly on a plant input.
    """
    channels = task.channels(dt) if channels is None else channels
    taps = [delay_taps(getattr(params, ch.delay), dt, ch.delay) for ch in channels]
    d = min(n for n, _ in taps) if predictor else 0
    n = plant.n
    # the naive reference (predictor=False) delays every channel in full, with no aliasing
    terms, lengths = _register_plan(task, channels, taps, d, alias=predictor)
    nx = n + sum(lengths.values())
    A_X = np.zeros((nx, nx))
    A_X[:n, :n] = plant.A
    B_X = np.zeros((nx, 1))
    B_X[:n, 0] = plant.B[:, 0]
    G_X = np.zeros((nx, 3))
    G_X[:n] = plant.B[:, 1:]
    C_X = np.zeros((len(taps), nx))

    def state_row(combo):
        Cs, Ds = plant.combo(combo)
        if np.any(np.abs(Ds) > 0):
            raise ModelError(f"sensed signals {[s for s, _ in combo]} must not depend directly on the plant inputs")
        return Cs

    start, first = n, {}
    for key, L in lengths.items():
        A_X[start, :n] = state_row(key)                 # cell 1 <- value at xi(k)
        A_X[start + 1:start + L, start:start + L - 1] += np.eye(L - 1)
        first[key], start = start, start + L
    for c, key, gain, lag in terms:
        if lag == 0:
            C_X[c, :n] += gain * state_row(key)
        else:
            C_X[c, first[key] + lag - 1] += gain
    return A_X, B_X, G_X, C_X, d, taps


def _same_problem(a: tuple | None, b: tuple) -> bool:
    """Whether two Riccati problems ``(A, B, Q, R)`` are equal element for element (``R`` first: cheapest)."""
    return a is not None and all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a[::-1], b[::-1]))


def design(task: Task, params: DriverParams, dt: float, predictor: bool = True,
           reuse: Sequence[DriverDesign] = ()) -> DriverDesign:
    """Design the LQG driver for ``task`` with ``params`` at model step ``dt`` (module steps 1-5).

    Every check is made before any Riccati equation is solved. The task is asked once for its
    channels and preview distances at ``dt``; the design keeps them (``DriverDesign.channels``).

    Parameters
    ----------
    task : Task
        A :class:`~fmu_driver.model.tasks.PilotTask` or
        :class:`~fmu_driver.model.tasks.DrivingTask`; not changed.
    params : DriverParams
        The driver's parameters.
    dt : float
        Model step [s], > 0.
    predictor : bool
        ``True`` (default): the KBL predictor form; ``False``: the Kalman filter on the fully
        delay-augmented system (the reference; same driver, larger Riccati equation).
    reuse : sequence of DriverDesign
        Earlier designs (e.g. of the neighbouring parameter sets of a finite-difference Jacobian,
        which change one parameter at a time): where this design's LQR problem ``(A, B, Q, R)``
        or Kalman problem ``(A_X', C_X', Q_n, R_n)`` equals one of theirs element for element, its
        solution and gain are taken (the same arrays) instead of solved again, and the internal
        plant is updated from one of theirs where only blocks' ``A``, ``B`` differ
        (``plant.reassemble``).  The solvers are deterministic, so the design is the same number
        for number with or without ``reuse``.

    Returns
    -------
    DriverDesign

    Raises
    ------
    ModelError
        Naming the parameter for bad input (``dt``, a zero noise intensity on a used channel, a
        delay shorter than one step, neuromuscular parameters); for a plant that is not
        stabilisable by the driver or not detectable from its senses; for a Riccati equation
        without a stabilising solution.
    """
    _check_step(dt)
    channels = tuple(task.channels(dt))
    _check_design_inputs(channels, params)
    previews = task.preview_distances(dt)
    if previews is not None:
        previews = np.array(previews, float)
        previews.setflags(write=False)
    blocks = tuple(task.plant_blocks(params, dt))
    plant = None
    for o in reuse:          # the plant of an earlier design of this task, where only the arms changed
        if o.task is task and o.dt == dt and o.plant_blocks:
            plant = reassemble(o.plant, o.plant_blocks, blocks, EXTERNALS)
            if plant is not None:
                break
    if plant is None:
        plant = assemble(blocks, EXTERNALS)
    A, B = plant.A, plant.B[:, :1]
    Cz, Dz = plant.combo(task.cost)
    if np.any(np.abs(Dz) > 0):
        raise ModelError("the tracking error of Eq. (1) must not depend directly on the plant inputs")
    if not _unstable_modes_ok(A, B, transpose=False):
        raise ModelError("the internal plant is not stabilisable by the driver's input")
    A_X, B_X, G_X, C_X, d, taps = estimator_system(plant, task, params, dt, predictor, channels)
    if not _unstable_modes_ok(A_X, C_X, transpose=True):
        raise ModelError("the internal plant is not detectable from the driver's senses")
    R = np.array([[params.q_delta]])
    Q = np.outer(Cz, Cz)
    lqr = (A, B, Q, R)
    old = next((o for o in reuse if _same_problem(o.lqr_problem, lqr)), None)
    S, K = (old.S, old.K) if old is not None else _solve_dare(A, B, Q, R, "LQR")   # K = (R + B'SB)^-1 B'SA

    proc = noise_std(task.process_noise(params), dt)
    meas = noise_std(np.array([getattr(params, ch.noise) for ch in channels]), dt)
    Qn = (G_X * proc ** 2) @ G_X.T                         # G_X diag(proc^2) G_X'
    Rn = np.diag(meas ** 2)
    kalman = (A_X.T, C_X.T, Qn, Rn)
    old = next((o for o in reuse if _same_problem(o.kalman_problem, kalman)), None)
    if old is not None:
        P, L = old.P, old.L
    else:
        P = solve_dare(A_X.T, C_X.T, Qn, Rn, "Kalman filter")
        CP = C_X @ P
        L = np.linalg.solve(CP @ C_X.T + Rn, CP).T
    return DriverDesign(task, params, dt, plant, K, L, P, A_X, B_X, G_X, C_X, d, taps, meas, proc,
                        channels=channels, preview_distances=previews, plant_blocks=blocks,
                        lqr_problem=lqr, kalman_problem=kalman, S=S)
