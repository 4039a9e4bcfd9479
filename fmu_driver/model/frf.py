"""The closed loop's response to the forcing from a small realisation (the identification's hot path).

:func:`fmu_driver.model.frequency_response` solves ``(zI - A) X = B`` on the whole closed loop
(``closed_loop_matrices``: truth + sensor filters + delay registers + estimator + past-command
register + arms, 71 states for the pitch task at 0.2 s delays). Most of those states are shift
registers, whose response is known in closed form. :func:`forcing_response` evaluates the same
transfer functions piece by piece (``z = exp(j omega dt)``; the driver's equations are those of
``driver.driver_system``):

1. sensed ``S_c(z)`` (the channel's sensor filter, or 1) and delayed
   ``Y_c = ((1 - f_c) z^-n_c + f_c z^-(n_c+1)) S_c raw_c`` (``lti.delay_taps``);
2. estimator ``Xp(k+1) = A_X Xf(k) + B_X cmd(k - d)``, ``Xf = M Xp + L Y``, ``M = I - L C_X``, so
   ``Xf = (M R A_X L + L) Y + z^-d M R B_X Cmd`` with ``R = (zI - A_X M)^-1`` -- the only solve,
   on the estimator's states;
3. KBL predictor and LQR, ``cmd = -K (A^d Xf_x + sum_{i<d} A^(d-1-i) B cmd(k-d+i))``:
   ``Cmd (1 + c(z) + z^-d kA M R B_X) = -kA (M R A_X L + L) Y``, ``kA = K A^d [I 0]``,
   ``c(z) = sum_{j=1..d} K A^(j-1) B z^-j``;
4. arms ``U = H_nm(z) Cmd``;
5. the loop with the true controlled element ``raw = T_u U + T_f F``:
   ``U = D T_f F / (1 - D T_u)``, ``D = H_nm Cmd/raw`` (one row per channel).

Equal to ``frequency_response`` to rounding (``tests/test_model_frf.py``), about 10x cheaper.
"""

from __future__ import annotations

import numpy as np

from .lqg import DriverDesign
from .plant import assemble

OUTPUTS = ("u", "e", "x")
INPUTS = ("f_t", "f_d")


def unit_circle(omega, dt: float) -> np.ndarray:
    """The points ``z = exp(j omega dt)`` of the unit circle at the frequencies ``omega``.

    Parameters
    ----------
    omega : float or array_like
        Frequencies [rad/s].
    dt : float
        Sample time [s].

    Returns
    -------
    numpy.ndarray
        Complex, one dimension (``len(omega)``).
    """
    return np.exp(1j * np.atleast_1d(np.asarray(omega, float)) * dt)


def ss_response(A, B, C, D, z) -> np.ndarray:
    """``C (zI - A)^-1 B + D`` of a discrete state-space system at every point ``z``.

    Parameters
    ----------
    A, B, C, D : numpy.ndarray
        The system's matrices (``A`` may have no states: the response is ``D``).
    z : numpy.ndarray
        Complex points, one dimension (:func:`unit_circle`).

    Returns
    -------
    numpy.ndarray
        Complex, shape ``(len(z), rows of C, columns of B)``.
    """
    n = A.shape[0]
    if n == 0:
        return np.broadcast_to(D, (z.size, *D.shape)).astype(complex)
    X = np.linalg.solve(z[:, None, None] * np.eye(n) - A, np.broadcast_to(B, (z.size, *B.shape)))
    return C @ X + D


def siso_response(A, B, C, D, z) -> np.ndarray:
    """:func:`ss_response` of the first input to the first output, ``shape (len(z),)``; for two
    states (the neuromuscular block) in closed form, ``(zI - A)^-1 = adj(zI - A) / det(zI - A)``.
    """
    if A.shape[0] != 2:
        return ss_response(A, B, C, D, z)[:, 0, 0]
    (a, b), (c, d) = A
    b0, b1 = B[0, 0], B[1, 0]
    c0, c1 = C[0, 0], C[0, 1]
    det = (z - a) * (z - d) - b * c
    return (c0 * ((z - d) * b0 + b * b1) + c1 * (c * b0 + (z - a) * b1)) / det + D[0, 0]


def sensed_response(task, channels, dt: float, z: np.ndarray) -> np.ndarray:
    """Each channel's sensor filter ``S_c(z)`` (1 without one; module step 1), shape ``(len(z), channels)``.

    It depends on the task and the step only, not on the driver's parameters (:class:`TruthResponse`).
    """
    blocks = {b.name: b for b in task.sensor_blocks(dt, channels)}
    out = np.ones((z.size, len(channels)), complex)
    for i, c in enumerate(channels):
        b = blocks.get(f"sense_{c.name}")
        if b is not None:
            out[:, i] = ss_response(b.A, b.B, b.C, b.D, z)[:, 0, 0]
    return out


def driver_response(ds: DriverDesign, z: np.ndarray, sensed: np.ndarray | None = None) -> np.ndarray:
    """The driver's response ``U / raw_c`` (module steps 1-4) at the points ``z`` of the unit circle.

    Parameters
    ----------
    ds : DriverDesign
        From :func:`fmu_driver.model.design`.
    z : numpy.ndarray
        Complex points ``exp(j omega dt)``.
    sensed : numpy.ndarray, optional
        :func:`sensed_response` of the design's task and channels at ``z`` (computed if omitted).

    Returns
    -------
    numpy.ndarray
        Complex, shape ``(len(z), channels)``.
    """
    task, plant = ds.task, ds.plant
    n, nX, d = plant.n, ds.A_X.shape[0], ds.d
    zinv = 1.0 / z
    if sensed is None:
        sensed = sensed_response(task, ds.channels, ds.dt, z)
    nc = np.array([t[0] for t in ds.taps])
    f = np.array([t[1] for t in ds.taps])
    zn = zinv[:, None] ** nc                                            # (nz, nch)
    delayed = sensed * zn * ((1.0 - f) + f * zinv[:, None])
    M = -ds.L @ ds.C_X
    M[np.arange(nX), np.arange(nX)] += 1.0                              # I - L C_X
    AM = ds.A_X @ M
    # K A^(j-1) B for j = 1..d (the predictor's past commands, c(z)) and kA = K A^d, by rows
    Bu = plant.B[:, 0]
    k = ds.K[0]
    markov = np.empty(d)
    for j in range(d):
        markov[j] = k @ Bu
        k = k @ plant.A
    kA = np.zeros(nX)
    kA[:n] = k                                                          # (nX,)
    kAM = kA @ M
    # row r(z) = kA M R(z): one transposed solve per frequency
    Zm = np.zeros((z.size, nX, nX), complex)
    Zm -= AM.T
    Zm[:, np.arange(nX), np.arange(nX)] += z[:, None]
    r = np.linalg.solve(Zm, np.broadcast_to(kAM[:, None], (z.size, nX, 1)))[:, :, 0]   # (nz, nX)
    num = -(r @ (ds.A_X @ ds.L) + kA @ ds.L)                            # (nz, nch)
    c = (zinv[:, None] ** np.arange(1, d + 1)) @ markov if d else np.zeros(z.size, complex)
    den = 1.0 + c + zinv ** d * (r @ ds.B_X[:, 0])
    nm = (ds.plant_blocks or task.plant_blocks(ds.params, ds.dt))[0]     # the arms' block
    arms = siso_response(nm.A, nm.B, nm.C, nm.D, z)
    return (arms / den)[:, None] * num * delayed


class TruthResponse:
    """What :func:`forcing_response` needs that depends on the task, the step and the frequencies
    only, not on the driver's parameters: the true controlled element's responses ``T`` (from the
    control and the forcing to the sensed signals, the error and the output) and the sensor filters
    (:func:`sensed_response`).  An identification evaluates many designs of one task at the same
    frequencies and computes this once (``identify.fit.FitCase``).

    Parameters
    ----------
    task : Task
        The model-level task (``PilotTask``, ``DrivingTask``).
    dt : float
        Model step [s].
    omega : float or array_like
        Frequencies [rad/s].
    """

    def __init__(self, task, dt: float, omega):
        self.task, self.dt = task, dt
        self.omega = np.atleast_1d(np.asarray(omega, float)).copy()
        self.z = unit_circle(self.omega, dt)
        channels = tuple(task.channels(dt))
        self.channels = channels
        truth = assemble(task.truth_blocks(dt), (task.control_signal, *task.forcing_signals))
        Cr, Dr = truth.rows([c.signal for c in channels])
        Co, Do = truth.rows([task.error, [(task.output_signal, 1.0)]])
        self.T = ss_response(truth.A, truth.B, np.vstack([Cr, Co]), np.vstack([Dr, Do]), self.z)  # (nz, nch + 2, 3)
        self.sensed = sensed_response(task, channels, dt, self.z)

    def matches(self, ds: DriverDesign, omega) -> bool:
        """Whether this is the response for ``ds``'s task, step and channels at ``omega``."""
        om = np.atleast_1d(np.asarray(omega, float))
        return (ds.task is self.task and ds.dt == self.dt and tuple(ds.channels) == self.channels
                and om.shape == self.omega.shape and bool(np.all(om == self.omega)))


def forcing_response(ds: DriverDesign, omega, outputs=OUTPUTS, truth: TruthResponse | None = None) -> np.ndarray:
    """Closed-loop response ``H[out, in, k]`` to the forcing ``(f_t, f_d)`` at ``omega`` [rad/s].

    The same as ``frequency_response(ds, omega, inputs=("f_t", "f_d"), outputs=outputs)``
    (module docstring for how it is cheaper).

    Parameters
    ----------
    ds : DriverDesign
        From :func:`fmu_driver.model.design`.
    omega : float or array_like
        Frequencies [rad/s].
    outputs : sequence of str
        Some of ``"u"``, ``"e"``, ``"x"``.
    truth : TruthResponse, optional
        The parameter-independent part for ``ds``'s task and step at ``omega`` (computed if omitted).

    Returns
    -------
    numpy.ndarray
        Complex, shape ``(len(outputs), 2, len(omega))``.

    Raises
    ------
    ValueError
        For an output other than ``"u"``, ``"e"``, ``"x"``, or a ``truth`` of another task, step
        or frequencies.
    """
    bad = [o for o in outputs if o not in OUTPUTS]
    if bad:
        raise ValueError(f"forcing_response outputs must be among {OUTPUTS}, got {bad}")
    if truth is None:
        truth = TruthResponse(ds.task, ds.dt, omega)
    elif not truth.matches(ds, omega):
        raise ValueError("forcing_response: truth was computed for another task, step, channels or frequencies")
    T, z = truth.T, truth.z
    nch = len(ds.channels)
    D = driver_response(ds, z, truth.sensed)                            # (nz, nch)
    Tr = T[:, :nch]
    loop = 1.0 - np.einsum("kc,kc->k", D, Tr[:, :, 0])
    U = np.einsum("kc,kcf->kf", D, Tr[:, :, 1:]) / loop[:, None]        # (nz, 2)
    rows = {"u": U}
    for name, i in (("e", nch), ("x", nch + 1)):
        rows[name] = T[:, i, 0][:, None] * U + T[:, i, 1:]
    return np.moveaxis(np.array([rows[o] for o in outputs]), 1, -1)
