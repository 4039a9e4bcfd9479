"""The pilot task: compensatory pitch tracking (Section 3 and Figure 5 of the paper; Zaal et al. 2009a).

The pilot sees the error ``e = f_t - theta`` on a compensatory display (or, ``[task] display =
"pursuit"``, the target ``f_t`` and the pitch ``theta`` apart: McRuer & Jex 1967; ``PilotTask``) and,
with motion, feels the pitch rate ``q`` through the semicircular canals; the stick output ``u`` [rad] drives the
aircraft, and a disturbance ``f_d`` is added to it before the aircraft (Figure 5). The forcing
component ``task`` outputs the target ``f_t`` and the disturbance ``f_d`` (multisines: Zaal et
al.'s Table 1, an inline one, or none).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..cosim.protocol import Variable
from ..errors import FmuDriverError, ModelError, ScenarioError
from ..schema_key import REQUIRED, Key, non_negative, positive
from .panels import BLUE, BROWN, GREEN, GREY, ORANGE, PURPLE, RED, Line, Plot, Tab, TaskLayout
from .protocol import BuildContext, Column, TaskBuild

_MULTISINE = {
    "n": Key("list[float]", REQUIRED, "-", "Harmonic numbers (positive integers)."),
    "A": Key("list[float]", REQUIRED, "rad", "Amplitudes."),
    "phi": Key("list[float]", REQUIRED, "rad", "Phases."),
    "w0": Key("float", REQUIRED, "rad/s", "Base frequency 2 pi / T_m.", positive),
}
_CHOICES = ("zaal2009a", "multisine", "none")
#: ``fmu_driver.model.tasks.DISPLAYS`` (not imported: the schema loads without the model; a test keeps them equal)
_DISPLAYS = ("compensatory", "pursuit")
_DIAG_UNITS = {"e": "rad", "q": "rad/s", "command": "rad", "output": "rad", "error": "rad^2",
               "effort": "rad^2", "x": "rad", "xdot": "rad/s", "t": "rad", "xv": "rad", "f_t": "rad", "f_d": "rad", "u": "rad"}
_SPLIT_NOTE = ("not separately observable: only e = f_t - theta (and q) is sensed, so the two "
               "estimates may share an offset")


class PilotInterface:
    """The pilot task of one run (see :class:`fmu_driver.tasks.protocol.TaskInterface`).

    Parameters
    ----------
    design
        The driver's :class:`fmu_driver.model.DriverDesign`; with motion its raw channels are
        ``(e, q)``, without ``(e,)``; on a pursuit display ``(t, xv, q)`` or ``(t, xv)``.
    """

    kind = "pilot"
    control = Variable("u", "rad", "stick output after the neuromuscular filter")
    pose = None

    def __init__(self, design) -> None:
        self.motion = "q" in tuple(design.raw_inputs)
        self.pursuit = "xv" in tuple(design.raw_inputs)  # PilotTask(display="pursuit")
        sensed = [Variable("f_t", "rad", "target pitch angle"), Variable("theta", "rad", "pitch angle")]
        if self.motion:
            sensed.append(Variable("q", "rad/s", "pitch rate (semicircular canals)"))
        self.sensed = tuple(sensed)
        # the estimator's quantities (PilotTask: x = theta, xdot = q) and where their truth is
        self.truth = {"x": "driver.theta", "xdot": "driver.q", "f_t": "driver.f_t", "f_d": "task.f_d",
                      "u": "driver.u"}
        self.measure = (self._measure_pursuit if self.pursuit else
                        self._measure_motion if self.motion else self._measure_visual)

    @staticmethod
    def _measure_visual(v: np.ndarray, raw: np.ndarray) -> None:
        raw[0] = v[0] - v[1]                 # e = f_t - theta (the compensatory display)

    @staticmethod
    def _measure_pursuit(v: np.ndarray, raw: np.ndarray) -> None:
        raw[:] = v[: raw.size]               # t = f_t, xv = theta (the pursuit display), q

    @staticmethod
    def _measure_motion(v: np.ndarray, raw: np.ndarray) -> None:
        raw[0] = v[0] - v[1]
        raw[1] = v[2]                        # q, sensed by the canals

    def diagnostic_unit(self, name: str) -> str:
        """Units of the driver's diagnostics (``raw/e`` rad, ``cost/error`` rad^2, ...)."""
        return _DIAG_UNITS.get(name.rsplit("/", 1)[-1], "")

    def layout(self) -> TaskLayout:
        """Target and pitch, the error, stick and disturbance, pitch rate; percepts; estimates.

        Estimates are drawn against truth only where comparable: the sensed error (as
        ``f_t_hat - x_hat``) and pitch rate, with estimate minus truth; the split into target
        and pitch, which ``e`` alone does not observe, is drawn as such with :data:`_SPLIT_NOTE`.
        """
        e, q = Line("driver.raw/e", "e (true)", RED), Line("driver.q", "q (true)", PURPLE)
        task = Tab("task", (
            Plot("target and pitch angle", "rad", (Line("driver.f_t", "target f_t", ORANGE),
                                                   Line("driver.theta", "pitch angle theta", BLUE))),
            Plot("tracking error e = f_t - theta", "rad", (Line("driver.raw/e", "e", RED),)),
            Plot("stick and the disturbance it rejects", "rad",
                 (Line("driver.u", "stick u", GREEN), Line("task.f_d", "disturbance f_d", GREY))),
            Plot("pitch rate", "rad/s", (Line("driver.q", "q", PURPLE),))))
        if self.pursuit:  # the target and the pitch, each sensed apart
            visual = (Plot("visual: target f_t", "rad", (Line("driver.f_t", "f_t (true)", ORANGE),
                                                         Line("driver.percept/{stage}/t", "f_t {stage}", BLUE))),
                      Plot("visual: pitch theta", "rad", (Line("driver.theta", "theta (true)", BLUE),
                                                          Line("driver.percept/{stage}/xv", "theta {stage}", GREEN))))
        else:
            visual = (Plot("visual: error e", "rad", (e, Line("driver.percept/{stage}/e", "e {stage}", BLUE))),)
        percepts = Tab("percepts", (
            *visual,
            Plot("canals: pitch rate q", "rad/s", (q, Line("driver.percept/{stage}/q", "q {stage}", BLUE)))))
        estimates = Tab("estimates", (
            Plot("error: estimate vs truth", "rad", (
                e, Line("driver.estimate/f_t", "e_hat = f_t_hat - x_hat", BLUE, ("driver.estimate/x",), "e_hat"),
                Line("driver.estimate/f_t", "e_hat - e", GREY, ("driver.estimate/x", "driver.raw/e"),
                     "e_hat_minus_e"))),
            Plot("pitch rate: estimate vs truth", "rad/s", (
                q, Line("driver.estimate/xdot", "q_hat", BLUE),
                Line("driver.estimate/xdot", "q_hat - q", GREY, ("driver.q",), "q_hat_minus_q"))),
            Plot("target and pitch, estimated", "rad", (
                Line("driver.f_t", "f_t", ORANGE), Line("driver.estimate/f_t", "f_t_hat", BROWN),
                Line("driver.theta", "theta", BLUE), Line("driver.estimate/x", "theta_hat", GREEN)),
                note=_SPLIT_NOTE)))
        return TaskLayout((task, percepts, estimates))

    def tracking(self, column: Column) -> dict[str, Any]:
        """RMS of ``e = f_t - theta``: the driver's own ``raw/e`` if recorded, else from its inputs."""
        e = column("driver.raw/e")
        if e is None:
            ft, theta = column("driver.f_t"), column("driver.theta")
            e = ft - theta if ft is not None and theta is not None else None
        return {} if e is None else {"rms_tracking_error_rad": float(np.sqrt(np.mean(e ** 2)))}


class PilotKind:
    """The ``[driver] task = "pilot"`` entry of :data:`fmu_driver.tasks.TASKS`."""

    name = "pilot"
    doc = "``pilot`` (compensatory pitch tracking, Zaal et al. 2009a)"
    keys = {
        "target": Key("str", "zaal2009a", "", "Pilot: target signal ``zaal2009a`` (Table 1 multisine), "
                      "``multisine`` (inline, ``[task.target_multisine]``) or ``none``.", choices=_CHOICES),
        "disturbance": Key("str", "zaal2009a", "", "Pilot: disturbance on the control, ``zaal2009a``, "
                           "``multisine`` or ``none``.", choices=_CHOICES),
        "target_scale": Key("float", 1.0, "-", "Pilot: factor on the target amplitudes and on the "
                            "driver's target intensity W_t (a trial's power split); 0 = no target, "
                            "W_t = 0, as ``target = \"none\"``.", non_negative),
        "disturbance_scale": Key("float", 1.0, "-", "Pilot: factor on the disturbance amplitudes and "
                                 "on W_d; 0 = no disturbance, W_d = 0, as ``disturbance = \"none\"``.",
                                 non_negative),
        "target_multisine": Key("table", {}, "", "See ``[task.target_multisine]``."),
        "disturbance_multisine": Key("table", {}, "", "See ``[task.disturbance_multisine]``."),
        "display": Key("str", "compensatory", "", "Pilot: ``compensatory`` (the error f_t - theta, "
                       "the paper's task) or ``pursuit`` (the target f_t and the pitch theta apart, "
                       "each with its own visual noise, V_e and V_x; McRuer & Jex 1967).",
                       choices=_DISPLAYS),
    }
    sections = {
        "target_multisine": ("Pilot task, ``target = \"multisine\"``: an inline sum of sines "
                             "``f(t) = sum A_i sin(n_i w0 t + phi_i)``.", _MULTISINE),
        "disturbance_multisine": ("Pilot task, ``disturbance = \"multisine\"``: as above, added to the "
                                  "control before the aircraft.", _MULTISINE),
    }
    defaults_doc = ("pilot: `driver.f_t = task.f_t`, `driver.theta = vehicle.theta`, `driver.q = vehicle.q`,",
                    "  `vehicle.u = driver.u`, `vehicle.f_d = task.f_d`; the task component `task` outputs "
                    "`f_t`, `f_d`;")

    def check(self, file: Path, task: dict[str, Any]) -> None:
        """A ``multisine`` target or disturbance needs its table."""
        for which in ("target", "disturbance"):
            if task[which] == "multisine" and not task[f"{which}_multisine"]:
                raise ScenarioError(file, f"task.{which}_multisine",
                                    f"missing; {which} = \"multisine\" needs the table")

    def build(self, ctx: BuildContext) -> TaskBuild:
        """Forcing ``f_t``, ``f_d``; the Delft-shaped :class:`PilotTask` on the driver's ``Hc(s)``."""
        import control

        from ..cosim.forcing_component import ForcingComponent, TimeSource, ZeroSource
        from ..model import PilotTask
        from ..model.lti import multisine_rms

        motion = ctx.driver["motion"]
        ft, fd = _forcing(ctx)
        defaults = {"driver.f_t": "task.f_t", "driver.theta": "vehicle.theta",
                    "vehicle.u": "driver.u", "vehicle.f_d": "task.f_d"}
        if motion:
            defaults["driver.q"] = "vehicle.q"
        if ctx.driver["internal_model"] == "explicit":
            Hc = _plant(ctx)
        else:
            lin = ctx.linear(defaults, ["u"], ["theta"], {})
            Hc = control.tf(lin.as_control())
            num, den = Hc.num[0][0], Hc.den[0][0]
            # rounding leaves ~1e-15 leading numerator terms: drop them (relative degree)
            lead = np.argmax(np.abs(num) > 1e-10 * np.abs(num).max()) if np.any(num) else 0
            Hc = control.tf(num[lead:], den)
        if Hc is None:
            Hc = PilotTask.zaal2009a(motion=motion).Hc
        # the driver's forcing model (Delft shaping) has the RMS of the forcing actually applied;
        # a forcing that is off (scale 0 or "none") gives W = 0
        try:
            model = PilotTask.delft(Hc, ft.rms() if ft is not None else 0.0,
                                    multisine_rms(fd.A, fd.frequencies, Hc) if fd is not None else 0.0,
                                    motion=motion, display=ctx.task["display"])
        except (ModelError, ValueError, ArithmeticError, np.linalg.LinAlgError) as err:
            key, how = _plant_source(ctx)
            raise ScenarioError(ctx.file, key, f"{how}{err}") from None
        forcing = ForcingComponent("task", {
            "f_t": TimeSource(ft.value) if ft is not None else ZeroSource(),
            "f_d": TimeSource(fd.value) if fd is not None else ZeroSource()}, ctx.h,
            units={"f_t": "rad", "f_d": "rad"})
        return TaskBuild(model, forcing, defaults, PilotInterface, internal=control.ss(Hc),
                         signals=(["u"], ["theta"], {}))


def _forcing_off(task: dict[str, Any], which: str) -> bool:
    """``which`` (target / disturbance) is ``"none"`` or scaled by 0."""
    return task[which] == "none" or task[f"{which}_scale"] == 0.0


def _forcing(ctx: BuildContext):
    """The pilot's ``(f_t, f_d)`` multisines, ``None`` for one that is off (:func:`_forcing_off`)."""
    from ..forcing import Multisine, zaal2009a

    t = ctx.task
    zt, zd = zaal2009a(scale_target=t["target_scale"], scale_disturbance=t["disturbance_scale"])
    out = {}
    for which, default in (("target", zt), ("disturbance", zd)):
        if _forcing_off(t, which):
            out[which] = None
        elif t[which] == "zaal2009a":
            out[which] = default
        else:  # "multisine"
            ms = t[f"{which}_multisine"]
            try:
                out[which] = Multisine([int(n) for n in ms["n"]], ms["A"], ms["phi"], ms["w0"]).scaled(
                    t[f"{which}_scale"])
            except FmuDriverError as err:
                raise ScenarioError(ctx.file, f"task.{which}_multisine", str(err)) from None
    return out["target"], out["disturbance"]


def _plant_source(ctx: BuildContext) -> tuple[str, str]:
    """The key the driver's ``Hc(s)`` came from and how, for an error about it."""
    if ctx.driver["internal_model"] != "explicit":
        return "driver.internal_model", f"the {ctx.driver['internal_model']} model of the vehicle (u to theta): "
    if ctx.driver["plant"]:
        return "driver.plant", "num / den: "
    given = [k for k in ("K", "z", "a1", "a0") if k in ctx.vehicle_start]
    if given:
        values = ", ".join(f"{k} = {ctx.vehicle_start[k]!r}" for k in given)
        return f"vehicle.start.{given[0]}" if len(given) == 1 else "vehicle.start", \
            f"{values} in Ha(s) = K (s + z) / (s (s^2 + a1 s + a0)): "
    return "vehicle.fmu", "the vehicle's parameters K, z, a1, a0 in Ha(s) = K (s + z) / (s (s^2 + a1 s + a0)): "


def _plant(ctx: BuildContext):
    """``Hc(s)`` of the driver: ``[driver.plant]``, else the aircraft FMU's own parameters."""
    import control

    plant = ctx.driver["plant"]
    if plant:
        return control.tf(plant["num"], plant["den"])
    names = ("K", "z", "a1", "a0")
    try:
        p = {k: float(ctx.vehicle_start.get(k, ctx.vehicle.variable(k).start)) for k in names}
    except FmuDriverError:
        return None  # not the bundled aircraft: PilotTask.zaal2009a's Ha(s)
    # the bundled aircraft_pitch: Ha(s) = K (s + z) / (s (s^2 + a1 s + a0))
    return control.tf([p["K"], p["K"] * p["z"]], [1.0, p["a1"], p["a0"], 0.0])


PILOT = PilotKind()
