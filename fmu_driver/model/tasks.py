"""The two tasks of the paper as configuration: what the human controls, sees and feels.

A task supplies the blocks of the driver's internal plant (Figure 2, adapted as
Figure 5 for the pilot), the blocks of the true controlled element, the sensory
channels and the tracking-error cost output of Eq. (1). The LQG design in
``lqg.py`` is the same code for every task.

* :class:`PilotTask` -- compensatory tracking (Section 3, Figure 5): the visual
  channel measures the error ``e = f_t - x``; with motion the canals sense ``dx/dt``;
  the disturbance is added to the control signal before the controlled element.
  With ``display="pursuit"`` the display shows the target and the output apart (McRuer &
  Jex 1967's pursuit display): two visual channels sense ``f_t`` (noise ``V_e``) and ``x``
  (noise ``V_x``), both after the visual delay.
* :class:`DrivingTask` -- steering with preview (Figure 3; Cole, Pick & Odhams 2006):
  the driver sees the lateral offsets ``e_j = p_j - (y + d_j psi)`` between the path
  ahead ``p_j`` (a shift register fed by shaped target noise) and a line projected
  straight ahead; the canals sense yaw rate, the otoliths lateral acceleration.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import control
import numpy as np

from ..errors import ModelError
from ..published import zaal2009a as zaal2009a_figures
from ..published.zaal2009a import Zaal2009a
from . import sensory
from .lti import h2_norm, multisine_rms, relative_degree, strictly_proper, zoh, zoh_matrices
from .params import DriverParams
from .plant import Block, Combo, shift_register

DISPLAYS = ("compensatory", "pursuit")
"""What a pilot task's display shows: the error only, or the target and the output apart."""

RATE_CORNER = 30.0
"""Corner frequency [rad/s] of the visual rate channel's differentiator (``PilotTask(rate=True)``):
above the operators' crossover band (<= 5 rad/s) and the highest excited frequency (17.6 rad/s),
below the 100 Hz model step's Nyquist frequency (314 rad/s). Our choice, not a sourced value."""

OMEGA_C = 40.0
"""Corner frequency [rad/s] of the fast poles that make forcing shaping filters strictly
proper (about twice the highest excited frequency of the Zaal et al. multisines, 17.6 rad/s).

It is part of the driver's belief about the forcing: ``Hf^2`` has a flat tail (gain 1/64 above
~10 rad/s), so the modelled forcing keeps power up to ``omega_c``. The response below 2 rad/s moves
< 1.2% for omega_c 40 -> 80, at 6 rad/s by 13%; pushing omega_c towards the Nyquist frequency makes
the modelled pilot chase noise that the multisines do not have."""


@dataclass(frozen=True)
class Channel:
    """A sensory channel: a signal, an optional sensor filter, a delay and a noise parameter."""

    name: str
    signal: Combo
    delay: str          # "tau_vi" or "tau_ve"
    noise: str          # "V_e", "V_omega" or "V_a"
    sensor: control.TransferFunction | None = None


def _block(name, sys, dt, inputs, outputs) -> Block:
    A, B, C, D = zoh(sys, dt)
    return Block(name, A, B, C, D, inputs, outputs)


def _tf(spec) -> control.TransferFunction:
    if isinstance(spec, control.TransferFunction):
        return spec
    num, den = spec
    return control.tf(list(np.atleast_1d(num)), list(np.atleast_1d(den)))


class Task:
    """What every task gives the LQG design (``lqg.design``), the stepping driver and the closed loop.

    A task is configuration: everything it returns is a pure function of its constructor
    arguments and the model step ``dt`` (the block caches are keyed by ``dt`` and what else the
    blocks depend on), so several designs of one task at different steps never share state.
    Subclasses set the class attributes and implement :meth:`channels`, ``_fixed_blocks`` and
    ``_truth_blocks``.

    Attributes
    ----------
    kind : str
        ``"pilot"`` or ``"driving"``.
    control_signal, output_signal, target_signal : str
        Names of the driver's output, the controlled output and the target in the plant signals.
    forcing_signals : tuple of str
        The true controlled element's forcing inputs ``(target, disturbance)``.
    ft_shaping, fd_shaping : control.TransferFunction
        Strictly proper shaping filters of the target and the disturbance.
    W_t, W_d : float
        Intensities of the white noises ``w_t``, ``w_d`` that drive the shaping filters.
    """

    kind: str
    control_signal: str
    output_signal: str
    target_signal: str
    forcing_signals: tuple[str, str]
    ft_shaping: control.TransferFunction
    fd_shaping: control.TransferFunction
    W_t: float
    W_d: float

    def __init__(self) -> None:
        self._cache: dict[tuple, list[Block]] = {}

    @property
    def cost(self) -> Combo:
        """Eq. (1) tracking term ``y - f_t``."""
        return [(self.output_signal, 1.0), (self.target_signal, -1.0)]

    @property
    def error(self) -> Combo:
        """Tracking error ``f_t - y`` (what the pilot's display shows)."""
        return [(self.target_signal, 1.0), (self.output_signal, -1.0)]

    def channels(self, dt: float) -> tuple[Channel, ...]:
        """The sensory channels of a design at model step ``dt`` (pure: the task is not changed).

        Parameters
        ----------
        dt : float
            Model step [s] (the preview task spaces its preview points by it).

        Returns
        -------
        tuple of Channel
            One entry per raw measurement the stepping driver reads, in order.
        """
        raise NotImplementedError

    def preview_distances(self, dt: float) -> np.ndarray | None:
        """Distances ``d_j`` [m] of the preview points at step ``dt``; ``None`` for a task without preview.

        Parameters
        ----------
        dt : float
            Model step [s].

        Returns
        -------
        numpy.ndarray or None
        """
        return None

    def delayed_alias(self, signal: str, lag: int) -> str | None:
        """A signal of the current state equal to ``signal`` ``lag`` steps ago, if the plant has one.

        Parameters
        ----------
        signal : str
            An internal-plant signal name.
        lag : int
            Whole model steps.

        Returns
        -------
        str or None
            The equal signal of the current state, or ``None`` where the plant has none.
        """
        return None

    def sensor_blocks(self, dt: float, channels: tuple[Channel, ...] | None = None) -> list[Block]:
        """ZOH blocks of the channels' sensor filters, one per channel with a sensor.

        Parameters
        ----------
        dt : float
            Model step [s].
        channels : tuple of Channel, optional
            The channels of a design (default ``self.channels(dt)``).

        Returns
        -------
        list of Block
            Block ``sense_<name>`` with input the channel's signal and output ``<name>_sensed``;
            cached by ``dt`` and the channel's name, signal and sensor coefficients.
        """
        chans = self.channels(dt) if channels is None else channels
        out = []
        for c in chans:
            if c.sensor is None:
                continue
            key = ("sensor", dt, c.name, tuple(map(tuple, c.signal)),
                   tuple(np.ravel(c.sensor.num[0][0])), tuple(np.ravel(c.sensor.den[0][0])))
            if key not in self._cache:
                self._cache[key] = [_block(f"sense_{c.name}", c.sensor, dt, [c.signal], [f"{c.name}_sensed"])]
            out.extend(self._cache[key])
        return out

    def measurement(self, channel: Channel) -> Combo:
        """The channel's sensed (pre-delay) signal as a combination of internal-plant signals.

        Parameters
        ----------
        channel : Channel

        Returns
        -------
        Combo
            ``<name>_sensed`` for a channel with a sensor filter, else the channel's signal.
        """
        return [(f"{channel.name}_sensed", 1.0)] if channel.sensor is not None else channel.signal

    def plant_blocks(self, params: DriverParams, dt: float) -> list[Block]:
        """Blocks of the internal plant (Figure 2), in dependency order.

        Parameters
        ----------
        params : DriverParams
            The driver's parameters (``omega_nm``, ``zeta_nm``; ``tau_vi`` for the preview register).
        dt : float
            Model step [s].

        Returns
        -------
        list of Block
            The neuromuscular block ``nm`` first, then the task's blocks; externals
            ``("delta_hat", "w", "w_t", "w_d")``.

        Raises
        ------
        ModelError
            For bad neuromuscular parameters (``sensory.neuromuscular_ss``).
        """
        key = (dt, self._behind(params, dt))
        if key not in self._cache:
            self._cache[key] = self._fixed_blocks(*key)
        A, B, C = sensory.neuromuscular_ss(params.omega_nm, params.zeta_nm)
        Ad, Bd = zoh_matrices(A, B, dt)
        nm = Block("nm", Ad, Bd, C, np.zeros((1, 1)), [[("delta_hat", 1.0), ("w", 1.0)]], [self.control_signal])
        return [nm] + self._cache[key]

    def _behind(self, params: DriverParams, dt: float) -> int:
        """Cells of the internal path register behind the vehicle (preview task only)."""
        return 0

    def truth_blocks(self, dt: float) -> list[Block]:
        """Blocks of the true controlled element (cached per step).

        Parameters
        ----------
        dt : float
            Model step [s].

        Returns
        -------
        list of Block
            Externals ``(control_signal, *forcing_signals)``.
        """
        key = ("truth", dt)
        if key not in self._cache:
            self._cache[key] = self._truth_blocks(dt)
        return self._cache[key]

    def process_noise(self, params: DriverParams) -> np.ndarray:
        """Intensities of the plant's white-noise inputs ``(w, w_t, w_d)``.

        Parameters
        ----------
        params : DriverParams

        Returns
        -------
        numpy.ndarray
            ``[W, W_t, W_d]``.
        """
        return np.array([params.W, self.W_t, self.W_d])

    def _fixed_blocks(self, dt: float, behind: int = 0) -> list[Block]:
        raise NotImplementedError

    def _truth_blocks(self, dt: float) -> list[Block]:
        raise NotImplementedError


class PilotTask(Task):
    """Compensatory tracking of ``f_t`` with controlled element ``Hc`` (Figure 5 of the paper).

    Parameters
    ----------
    Hc : control.TransferFunction or (num, den)
        The controlled element.
    ft_shaping, fd_shaping : control.TransferFunction or (num, den)
        Target and disturbance spectra (``f_t = H_ft w_t``, ``f_d = H_fd w_d``, Eqs. (6)-(7));
        made strictly proper with fast poles at ``omega_c`` where needed (``lti.strictly_proper``).
    W_t, W_d : float
        Intensities of the white noises ``w_t``, ``w_d``, >= 0.
    motion : bool
        With motion the canals sense the rate ``dx/dt`` (Eq. (3)); without, vision only.
    omega_c : float
        Corner frequency [rad/s] of the fast poles (:data:`OMEGA_C`).
    display : str
        ``"compensatory"`` (the error ``e = f_t - x``, noise ``V_e``; the paper's task) or
        ``"pursuit"`` (target ``f_t`` with noise ``V_e`` and output ``x`` with noise ``V_x``, as
        two channels with the visual delay ``tau_vi``).
    rate : bool
        Visual rate perception (an option; the paper's model has none): the displayed error's rate
        as a further visual channel ``ed`` with its own noise ``V_r`` and the visual delay, as in
        the Optimal Control Model (Kleinman, Baron & Levison 1970, who give the operator each
        displayed quantity and its rate). The rate is sensed through ``s / (1 + s / RATE_CORNER)``
        (a differentiator made proper at :data:`RATE_CORNER`).

    Raises
    ------
    ModelError
        For motion with a controlled element that is not strictly proper, a negative intensity,
        or an unknown display.
    """

    kind = "pilot"
    control_signal = "u"
    output_signal = "x"
    target_signal = "f_t"
    forcing_signals = ("f_t", "f_d")

    def __init__(self, Hc, ft_shaping, fd_shaping, W_t: float, W_d: float, motion: bool = True,
                 omega_c: float = OMEGA_C, display: str = "compensatory", rate: bool = False) -> None:
        super().__init__()
        self.rate = bool(rate)
        if display not in DISPLAYS:
            raise ModelError(f"pilot task display must be one of {DISPLAYS}, got {display!r}")
        self.display = display
        self.Hc = _tf(Hc)
        self.motion = bool(motion)
        if self.motion and relative_degree(self.Hc) < 1:
            raise ModelError("a pilot task with motion needs a strictly proper controlled element "
                             "(its rate dx/dt is sensed by the canals)")
        self.ft_shaping = strictly_proper(_tf(ft_shaping), omega_c)
        self.fd_shaping = strictly_proper(_tf(fd_shaping), omega_c)
        if W_t < 0 or W_d < 0:
            raise ModelError(f"forcing intensities must be >= 0, got W_t={W_t!r}, W_d={W_d!r}")
        self.W_t, self.W_d = float(W_t), float(W_d)
        if display == "pursuit":
            chans = [Channel("t", ((self.target_signal, 1.0),), "tau_vi", "V_e"),
                     Channel("xv", ((self.output_signal, 1.0),), "tau_vi", "V_x")]
        else:
            chans = [Channel("e", tuple(self.error), "tau_vi", "V_e")]
        if self.rate:
            chans.append(Channel("ed", tuple(self.error), "tau_vi", "V_r",
                                 control.tf([1.0, 0.0], [1.0 / RATE_CORNER, 1.0])))
        if self.motion:
            chans.append(Channel("q", (("xdot", 1.0),), "tau_ve", "V_omega", sensory.semicircular_canals()))
        self._channels = tuple(chans)

    def channels(self, dt: float) -> tuple[Channel, ...]:
        """The visual error ``e`` (pursuit: target ``t`` and output ``xv``) and, with motion, the canals'
        pitch rate ``q`` (the same at every step).

        Parameters
        ----------
        dt : float
            Model step [s] (unused: the pilot's channels do not depend on it).

        Returns
        -------
        tuple of Channel
        """
        return self._channels

    def _vehicle(self) -> control.StateSpace:
        """``Hc`` with outputs ``x`` and ``dx/dt = C A x + C B u`` (needs ``D = 0``)."""
        s = control.ss(self.Hc)
        A, B, C, D = (np.asarray(m, float) for m in (s.A, s.B, s.C, s.D))
        if relative_degree(self.Hc) >= 1:
            C2 = np.vstack([C, C @ A])
            D2 = np.vstack([D, C @ B])
        else:
            C2, D2 = C, D
        return control.ss(A, B, C2, D2)

    def _vehicle_block(self, dt):
        outs = ["x", "xdot"] if relative_degree(self.Hc) >= 1 else ["x"]
        return _block("vehicle", self._vehicle(), dt, [[("u", 1.0), ("f_d", 1.0)]], outs)

    def _fixed_blocks(self, dt, behind=0):
        return [_block("ft", self.ft_shaping, dt, [[("w_t", 1.0)]], ["f_t"]),
                _block("fd", self.fd_shaping, dt, [[("w_d", 1.0)]], ["f_d"]),
                self._vehicle_block(dt), *self.sensor_blocks(dt)]

    def _truth_blocks(self, dt):
        return [self._vehicle_block(dt)]

    @classmethod
    def zaal2009a(cls, target_scale: float = 1.0, disturbance_scale: float = 1.0, motion: bool = True,
                  json_path: str | os.PathLike | None = None, omega_c: float = OMEGA_C,
                  figures: Zaal2009a | None = None, display: str = "compensatory") -> "PilotTask":
        """The pitch-tracking task of Zaal et al. (2009a) from its published figures.

        ``Ha(s)`` keeps the seed paper's sign. Shaping: ``H_ft = Hf^2`` and
        ``H_fd = Hf^2 / Ha`` with ``Hf = (1 + 0.1 s)/(1 + 0.8 s)`` (the figures file's note: the
        seed's Eqs. (6)-(7) lost the square), each made strictly proper by fast poles at
        ``omega_c`` (``H_ft`` one, ``H_fd`` three). ``W_t``, ``W_d`` are chosen as in
        Section 3.1 -- the shaped white noise has the multisine's RMS (tables scaled by
        ``target_scale``, ``disturbance_scale``) -- with one deviation: ``f_d`` is
        matched by its effect on the pitch angle, ``Ha f_d`` (whose spectrum is the target's,
        Sec. 3.1), because ``Hf^2 / Ha`` is improper and the RMS of ``f_d`` itself would be set
        by the arbitrary fast poles (``W_d`` changed 30x for ``omega_c`` 20 -> 160 rad/s).

        Parameters
        ----------
        target_scale, disturbance_scale : float
            Factors on the published amplitudes (a trial's power split).
        motion : bool
            With motion the canals sense the pitch rate.
        json_path : path-like, optional
            A user-given figures file, read by :func:`fmu_driver.published.zaal2009a.load`.
        omega_c : float
            Corner frequency [rad/s] of the fast poles (:data:`OMEGA_C`).
        figures : Zaal2009a, optional
            The figures themselves (wins over ``json_path``); default: the figures shipped with
            the package (:func:`fmu_driver.published.zaal2009a.figures`).
        display : str
            ``"compensatory"`` (the paper's task) or ``"pursuit"`` (:class:`PilotTask`).

        Returns
        -------
        PilotTask

        Raises
        ------
        DataError
            For an unreadable or invalid ``json_path``.
        ModelError
            For a negative scale (a negative forcing intensity).
        """
        fig = figures if figures is not None else zaal2009a_figures.load(json_path)
        Ha = control.tf(list(fig.num), list(fig.den))
        w0 = fig.base_frequency

        def rms(table, through=None):
            return multisine_rms(np.asarray(table.A), w0 * np.asarray(table.n, float), through)

        return cls.delft(Ha, target_scale * rms(fig.target), disturbance_scale * rms(fig.disturbance, Ha),
                         motion=motion, omega_c=omega_c, display=display)

    @classmethod
    def delft(cls, Hc, target_rms: float, disturbance_rms_at_output: float, motion: bool = True,
              omega_c: float = OMEGA_C, display: str = "compensatory", rate: bool = False) -> "PilotTask":
        """A task with the Delft forcing design: ``H_ft = Hf^2``, ``H_fd = Hf^2 / Hc``, ``Hf = (1 + 0.1 s)/(1 + 0.8 s)``.

        The disturbance's effect on the output, ``Hc f_d``, then has the target's spectrum
        (Zaal et al. 2009a; the seed's Sec. 3.1). ``W_t`` and ``W_d`` make the shaped white noise's
        RMS equal ``target_rms`` and ``disturbance_rms_at_output`` (the RMS of ``Hc f_d``): the
        seed's rule, applied to the disturbance in the output domain because ``Hf^2 / Hc`` is
        improper (see :meth:`zaal2009a`).

        Parameters
        ----------
        Hc : control.TransferFunction or (num, den)
            The controlled element.
        target_rms : float
            RMS of the target ``f_t`` (0: no target).
        disturbance_rms_at_output : float
            RMS of the disturbance's effect on the output, ``Hc f_d`` (0: no disturbance).
        motion : bool
            With motion the canals sense the rate ``dx/dt``.
        omega_c : float
            Corner frequency [rad/s] of the fast poles.
        display : str
            ``"compensatory"`` or ``"pursuit"`` (:class:`PilotTask`).
        rate : bool
            Visual rate perception (:class:`PilotTask`).

        Returns
        -------
        PilotTask

        Raises
        ------
        ModelError
            As :class:`PilotTask` (e.g. a negative RMS gives a negative intensity); for an ``Hc``
            that is zero, has non-finite coefficients, or whose ``Hf^2 / Hc`` leaves the
            floating-point range (e.g. a gain of 1e308).
        """
        Hc = _tf(Hc)
        num, den = np.asarray(Hc.num[0][0], float), np.asarray(Hc.den[0][0], float)
        if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
            raise ModelError(f"the controlled element Hc(s) has coefficients that are not finite: num {num.tolist()}, "
                             f"den {den.tolist()}")
        if not np.any(num):
            raise ModelError("the controlled element Hc(s) is zero (a zero gain or numerator): the pilot's "
                             "input has no effect, and the disturbance shaping Hf^2 / Hc is undefined")
        Hf = control.tf([0.1, 1.0], [0.8, 1.0])
        ft = strictly_proper(Hf * Hf, omega_c)
        try:  # a non-finite result is refused below: no floating-point warning on the way there
            with np.errstate(over="ignore", invalid="ignore"):
                fd = strictly_proper(control.minreal(Hf * Hf / Hc, verbose=False), omega_c)
                W_t = target_rms / h2_norm(ft) if target_rms else 0.0
                W_d = disturbance_rms_at_output / h2_norm(control.minreal(fd * Hc, verbose=False)) \
                    if disturbance_rms_at_output else 0.0
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as err:
            raise ModelError(f"the controlled element Hc(s) = ({' '.join(f'{c:g}' for c in num)}) / "
                             f"({' '.join(f'{c:g}' for c in den)}) is out of numerical range for the Delft "
                             f"forcing design (Hf^2 / Hc: {err})") from None
        if not (np.isfinite(W_t) and np.isfinite(W_d) and np.all(np.isfinite(fd.num[0][0]))
                and np.all(np.isfinite(fd.den[0][0]))):
            raise ModelError("the controlled element Hc(s) is out of numerical range for the Delft forcing design "
                             f"(forcing intensities W_t = {W_t:g}, W_d = {W_d:g})")
        return cls(Hc, ft, fd, W_t, W_d, motion=motion, omega_c=omega_c, display=display, rate=rate)


@dataclass(frozen=True)
class SingleTrack:
    """Linear single-track (bicycle) model parameters at constant speed ``U``.

    Equations (Rajamani, *Vehicle Dynamics and Control*, 2nd ed., Sec. 2.3), body-frame
    lateral velocity ``v`` and yaw rate ``r``; road-wheel angle ``delta = delta_sw / steering_ratio``;
    ``F_w`` a lateral force at ``l_w`` ahead of the centre of gravity:
    ``m (dv/dt + U r) = Fyf + Fyr + F_w``, ``Iz dr/dt = a Fyf - b Fyr + l_w F_w``,
    ``Fyf = C_alpha_f (delta - (v + a r)/U)``, ``Fyr = -C_alpha_r (v - b r)/U``,
    ``dpsi/dt = r``, ``dy/dt = U psi + v``, ``a_y = dv/dt + U r``.
    Defaults: the bundled ``single_track_linear`` FMU's mid-size car (Rajamani 2012; see
    ``vehicle_fmus/single_track_linear/model.json``).
    """

    m: float = 1573.0
    Iz: float = 2873.0
    a: float = 1.1
    b: float = 1.58
    C_alpha_f: float = 160000.0
    C_alpha_r: float = 160000.0
    U: float = 20.0
    steering_ratio: float = 16.0
    l_w: float = 0.5

    def __post_init__(self):
        for name in ("m", "Iz", "a", "b", "C_alpha_f", "C_alpha_r", "U", "steering_ratio"):
            if not getattr(self, name) > 0:
                raise ModelError(f"vehicle parameter {name} must be > 0, got {getattr(self, name)!r}")

    def state_space(self) -> control.StateSpace:
        """The class docstring's equations as a continuous state-space model.

        Returns
        -------
        control.StateSpace
            States ``(v, r, psi, y)``, inputs ``(delta_sw, F_w)``, outputs ``(y, psi, r, a_y)``.
        """
        m, Iz, a, b, Cf, Cr, U, i_s, lw = (self.m, self.Iz, self.a, self.b, self.C_alpha_f,
                                           self.C_alpha_r, self.U, self.steering_ratio, self.l_w)
        A = np.array([[-(Cf + Cr) / (m * U), (b * Cr - a * Cf) / (m * U) - U, 0, 0],
                      [(b * Cr - a * Cf) / (Iz * U), -(a * a * Cf + b * b * Cr) / (Iz * U), 0, 0],
                      [0, 1, 0, 0],
                      [1, 0, U, 0]])
        B = np.array([[Cf / (m * i_s), 1 / m], [a * Cf / (Iz * i_s), lw / Iz], [0, 0], [0, 0]])
        C = np.array([[0, 0, 0, 1], [0, 0, 1, 0], [0, 1, 0, 0],
                      [A[0, 0], A[0, 1] + U, 0, 0]])
        D = np.array([[0, 0], [0, 0], [0, 0], [B[0, 0], B[0, 1]]])
        return control.ss(A, B, C, D)


class DrivingTask(Task):
    """Path following with preview (Figure 3; Cole, Pick & Odhams 2006).

    Parameters
    ----------
    vehicle : SingleTrack or control.StateSpace
        The driver's internal vehicle model: a single-track model, or any ``control.StateSpace``
        with inputs ``(delta_sw, F_w)`` and outputs ``(y, psi, r, a_y)`` (e.g. from ``linearize``).
    speed : float, optional
        Forward speed [m/s] that spaces the preview points (``d_j = j U dt``); default ``vehicle.U``.
    preview_time : float
        Preview horizon [s], >= 0; points at every model step up to it.
    ft_shaping, W_t : control.TransferFunction or (num, den), float
        Spectrum and intensity of the target path's lateral position entering the preview
        register at the horizon [m].
    fd_shaping, W_d : control.TransferFunction or (num, den), float
        Spectrum and intensity of the lateral disturbance force [N].
    omega_c : float
        Corner frequency [rad/s] of the fast poles that make the shaping strictly proper.

    Raises
    ------
    ModelError
        For a speed <= 0 or a negative preview time.
    """

    kind = "driving"
    control_signal = "delta_sw"
    output_signal = "y"
    target_signal = "p_0"
    forcing_signals = ("p_far", "F_w")

    def __init__(self, vehicle: SingleTrack | control.StateSpace = SingleTrack(), speed: float | None = None,
                 preview_time: float = 1.0, ft_shaping=((1.0,), (0.25, 1.0, 1.0)), W_t: float = 1.0,
                 fd_shaping=((1.0,), (0.5, 1.0)), W_d: float = 300.0, omega_c: float = OMEGA_C) -> None:
        super().__init__()
        self.vehicle = vehicle
        self.speed = float(speed if speed is not None else getattr(vehicle, "U", 0.0))
        if not self.speed > 0:
            raise ModelError(f"driving task speed must be > 0 m/s, got {self.speed!r}")
        if not preview_time >= 0:
            raise ModelError(f"preview_time must be >= 0 s, got {preview_time!r}")
        self.preview_time = float(preview_time)
        self.ft_shaping = strictly_proper(_tf(ft_shaping), omega_c)
        self.fd_shaping = strictly_proper(_tf(fd_shaping), omega_c)
        self.W_t, self.W_d = float(W_t), float(W_d)
        self._channel_cache: dict[tuple, tuple[Channel, ...]] = {}

    def preview_points(self, dt: float) -> int:
        """Number of preview points ``N = round(preview_time / dt) + 1`` (one per model step, ``j = 0..N-1``).

        Parameters
        ----------
        dt : float
            Model step [s].

        Returns
        -------
        int
        """
        return int(round(self.preview_time / dt)) + 1

    def preview_distances(self, dt: float) -> np.ndarray:
        """Distances ahead of the preview points, ``d_j = j U dt`` [m] (Cole, Pick & Odhams 2006).

        Parameters
        ----------
        dt : float
            Model step [s].

        Returns
        -------
        numpy.ndarray
            ``preview_points(dt)`` distances, a new array on every call.
        """
        return np.arange(self.preview_points(dt)) * self.speed * dt

    def channels(self, dt: float) -> tuple[Channel, ...]:
        """The preview errors ``e_j = p_j - (y + d_j psi)``, the canals' yaw rate and the otoliths' ``a_y``.

        Pure: built for ``dt`` (the preview spacing depends on it) and memoised per step; the task
        is not changed.

        Parameters
        ----------
        dt : float
            Model step [s].

        Returns
        -------
        tuple of Channel
            ``e_0 .. e_{N-1}`` (``N = preview_points(dt)``), then ``r`` and ``a_y``.
        """
        key = ("channels", dt)
        if key not in self._channel_cache:
            vis = [Channel(f"e_{j}", ((f"p_{j}", 1.0), ("y", -1.0), ("psi", -float(dj))), "tau_vi", "V_e")
                   for j, dj in enumerate(self.preview_distances(dt))]
            self._channel_cache[key] = tuple(vis + [
                Channel("r", (("r", 1.0),), "tau_ve", "V_omega", sensory.semicircular_canals()),
                Channel("a_y", (("a_y", 1.0),), "tau_ve", "V_a", sensory.otoliths())])
        return self._channel_cache[key]

    def _vehicle_sys(self) -> control.StateSpace:
        return self.vehicle.state_space() if isinstance(self.vehicle, SingleTrack) else self.vehicle

    def _vehicle_block(self, dt):
        return _block("vehicle", self._vehicle_sys(), dt, [[("delta_sw", 1.0)], [("F_w", 1.0)]],
                      ["y", "psi", "r", "a_y"])

    def _path_block(self, dt, behind=0):
        n = self.preview_points(dt)
        A, B, C, D = shift_register(n + behind)
        return Block("path", A, B, C, D, [[("p_far", 1.0)]], [f"p_{j}" for j in range(-behind, n)])

    def _behind(self, params, dt):
        # enough cells for the longest visual lag, whatever the predictor's common delay
        return int(np.floor(params.tau_vi / dt + 1e-9)) + 1

    def delayed_alias(self, signal, lag):
        """Path point ``p_j`` seen ``lag`` steps ago is ``p_{j - lag}`` now (the path register shifts
        one cell a step, Pick 2004); other signals have no alias. See :meth:`Task.delayed_alias`."""
        if signal.startswith("p_") and signal[2:].lstrip("-").isdigit():
            return f"p_{int(signal[2:]) - lag}"
        return None

    def _fixed_blocks(self, dt, behind=0):
        return [_block("fd", self.fd_shaping, dt, [[("w_d", 1.0)]], ["F_w"]),
                self._vehicle_block(dt),
                _block("ft", self.ft_shaping, dt, [[("w_t", 1.0)]], ["p_far"]),
                self._path_block(dt, behind), *self.sensor_blocks(dt)]

    def _truth_blocks(self, dt):
        return [self._vehicle_block(dt), self._path_block(dt)]
