"""The stepping driver in closed loop with the true controlled element, as one LTI system.

Used for fast analysis (frequency responses, identification) and as the reference the
co-simulation master must reproduce. Inputs: the sampled forcing functions ``f_t``
(pilot: target; driving: path at the preview horizon) and ``f_d`` (disturbance), then
the noises ``v_<channel>`` and ``w``. Outputs: ``u`` (control), ``e`` (tracking error
``f_t - y``), ``x`` (controlled output), then the raw channel signals.
"""

from __future__ import annotations

import control
import numpy as np
import scipy.signal

from .driver import driver_system
from .lqg import DriverDesign
from .lti import zoh
from .plant import assemble


def closed_loop_matrices(ds: DriverDesign):
    """``(A, B, C, D, input_names, output_names)`` of the closed loop."""
    task = ds.task
    truth = assemble(task.truth_blocks(ds.dt), (task.control_signal, *task.forcing_signals))
    sysd = driver_system(ds)
    nt, nz, nch = truth.n, sysd.n, sysd.n_raw
    Cr, Dr = truth.rows([c.signal for c in task.channels])
    Ce, De = truth.combo(task.error)
    Cx, Dx = truth.combo([(task.output_signal, 1.0)])
    # ext = [u; f_t; f_d] = E_z z + E_f f
    E_z = np.zeros((3, nz))
    E_z[0] = sysd.c_u
    E_f = np.zeros((3, 2))
    E_f[1, 0] = E_f[2, 1] = 1.0
    n_in = 2 + nch + 1
    A = np.zeros((nt + nz, nt + nz))
    B = np.zeros((nt + nz, n_in))
    A[:nt, :nt] = truth.A
    A[:nt, nt:] = truth.B @ E_z
    B[:nt, :2] = truth.B @ E_f
    Graw, Gnoise = sysd.G[:, :nch], sysd.G[:, nch:]
    A[nt:, :nt] = Graw @ Cr
    A[nt:, nt:] = sysd.F + Graw @ Dr @ E_z
    B[nt:, :2] = Graw @ Dr @ E_f
    B[nt:, 2:] = Gnoise
    def out(Cs, Ds):
        Cs, Ds = np.atleast_2d(Cs), np.atleast_2d(Ds)
        return np.hstack([Cs, Ds @ E_z]), np.hstack([Ds @ E_f, np.zeros((Cs.shape[0], nch + 1))])
    rows = [(np.hstack([np.zeros(nt), sysd.c_u])[None], np.zeros((1, n_in)))]
    rows += [out(Ce, De), out(Cx, Dx), out(Cr, Dr)]
    C = np.vstack([r[0] for r in rows])
    D = np.vstack([r[1] for r in rows])
    inputs = ["f_t", "f_d"] + [f"v_{c.name}" for c in task.channels] + ["w"]
    outputs = ["u", "e", "x"] + [f"raw_{c.name}" for c in task.channels]
    return A, B, C, D, inputs, outputs


def closed_loop(ds: DriverDesign, shaped: bool = False) -> control.StateSpace:
    """The closed loop as a discrete ``control.StateSpace`` with named inputs and outputs.

    ``shaped=True`` puts the task's forcing shaping filters (ZOH, as in the internal plant) in
    front, so the inputs are the white noises ``w_t``, ``w_d`` of Figure 2 (intensities
    ``W_t``, ``W_d``) instead of the sampled forcing functions: the model's own statistics.
    """
    A, B, C, D, ins, outs = closed_loop_matrices(ds)
    sys = control.ss(A, B, C, D, ds.dt, inputs=ins, outputs=outs)
    if not shaped:
        return sys
    task = ds.task
    shapes = []
    for name, tf, white in (("f_t", task.ft_shaping, "w_t"), ("f_d", task.fd_shaping, "w_d")):
        Ad, Bd, Cd, Dd = zoh(tf, ds.dt)
        shapes.append(control.ss(Ad, Bd, Cd, Dd, ds.dt, inputs=[white], outputs=[name]))
    noise = [i for i in ins if i not in ("f_t", "f_d")]
    return control.interconnect([sys, *shapes], inplist=["w_t", "w_d", *noise], outlist=outs,
                                inputs=["w_t", "w_d", *noise], outputs=outs)


def simulate_closed_loop(ds: DriverDesign, f_t, f_d) -> dict[str, np.ndarray]:
    """Deterministic (noise-free) response to sampled forcing ``f_t``, ``f_d`` from rest.

    Returns arrays ``u``, ``e``, ``x`` of the same length as the forcing.
    """
    A, B, C, D, _, outs = closed_loop_matrices(ds)
    f = np.column_stack([np.asarray(f_t, float), np.asarray(f_d, float)])
    keep = [0, 1, 2]
    _, y, _ = scipy.signal.dlsim((A, B[:, :2], C[keep], D[keep][:, :2], ds.dt), f)
    return {name: y[:, i] for i, name in enumerate(("u", "e", "x"))}


def frequency_response(ds: DriverDesign, omega, inputs=("f_t", "f_d"), outputs=("u", "e", "x")):
    """Closed-loop frequency response ``H[out, in, k]`` at ``omega`` [rad/s] (``z = exp(j omega dt)``)."""
    A, B, C, D, ins, outs = closed_loop_matrices(ds)
    bi = [ins.index(i) for i in inputs]
    co = [outs.index(o) for o in outputs]
    B, C, D = B[:, bi], C[co], D[co][:, bi]
    n = A.shape[0]
    z = np.exp(1j * np.atleast_1d(np.asarray(omega, float)) * ds.dt)
    X = np.linalg.solve(z[:, None, None] * np.eye(n) - A, np.broadcast_to(B, (z.size, *B.shape)))
    return np.moveaxis(C @ X + D, 0, -1)
