"""The driving task: path following with preview (Figure 3 of the paper; Cole, Pick & Odhams 2006).

The driver senses the vehicle's pose ``x``, ``y`` [m], ``psi`` [rad] (earth-fixed, ISO 8855),
its yaw rate ``r`` [rad/s] (canals) and lateral acceleration ``a_y`` [m/s^2] (otoliths), and
steers with the steering-wheel angle ``delta_sw`` [rad] (positive to the left). A vehicle whose
input is a road-wheel angle gets ``delta_sw / steering_ratio`` (``[task] steering``). Its visual channels are the lateral
offsets of the target path from points ``d_j`` ahead along the heading. The forcing component
``task`` outputs the crosswind force ``F_w`` [N] (seeded shaped noise, or zero).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..cosim.protocol import Variable
from ..errors import FmuDriverError, ScenarioError
from ..schema_key import Key, non_negative, positive
from .panels import BLUE, GREEN, GREY, ORANGE, PURPLE, RED, Line, Plot, Tab, TaskLayout
from .protocol import BuildContext, Column, TaskBuild

_DIAG_UNITS = {"r": "rad/s", "a_y": "m/s^2", "y": "m", "psi": "rad", "command": "rad",
               "output": "rad", "error": "m^2", "effort": "rad^2", "F_w": "N", "delta_sw": "rad"}
_SPLIT_NOTE = ("not separately observable: the offsets e_j = p_j - y - d_j psi are sensed, not y "
               "itself, so y_hat and the path estimate p_hat may share an offset")
#: lateral axis exaggeration of the lateral-position-against-distance view
SIDE_VIEW_SCALE = 5.0


class DrivingInterface:
    """The driving task of one run (see :class:`fmu_driver.tasks.protocol.TaskInterface`).

    Parameters
    ----------
    design
        The driver's :class:`fmu_driver.model.DriverDesign` (its ``preview_distances`` ``d_j``).
    path
        The target path: an object with a vectorised ``y(x)`` (``fmu_driver.forcing`` paths).
    vehicle_size
        Length and width [m] for the lane check of the summary.
    """

    kind = "driving"
    control = Variable("delta_sw", "rad", "steering-wheel angle after the neuromuscular filter")
    sensed = (Variable("x", "m", "earth-fixed x position"), Variable("y", "m", "earth-fixed y position"),
              Variable("psi", "rad", "heading (yaw angle)"), Variable("r", "rad/s", "yaw rate"),
              Variable("a_y", "m/s^2", "lateral acceleration"))
    pose = ("driver.x", "driver.y", "driver.psi")
    truth = {"y": "driver.y", "psi": "driver.psi", "r": "driver.r", "a_y": "driver.a_y",
             "F_w": "task.F_w", "delta_sw": "driver.delta_sw"}

    def __init__(self, design, path, vehicle_size: tuple[float, float] = (4.7, 1.8)) -> None:
        if path is None:
            from ..errors import FmuError

            raise FmuError("driver: a driving task needs a target path")
        self.path = path
        self.vehicle_size = (float(vehicle_size[0]), float(vehicle_size[1]))
        self._d = np.asarray(design.preview_distances, float)
        self._n = self._d.size

    def measure(self, v: np.ndarray, raw: np.ndarray) -> None:
        """``e_j = y_path(x + d_j cos psi) - (y + d_j sin psi)``, then ``r``, ``a_y``.

        The lateral offset of the target path from the point ``d_j`` ahead along the heading
        (for small ``psi`` the model's ``p_j - y - d_j psi``, :class:`fmu_driver.model.DrivingTask`).
        """
        x, y, psi = v[0], v[1], v[2]
        c, s = math.cos(psi), math.sin(psi)
        d = self._d
        n = self._n
        raw[:n] = np.asarray(self.path.y(x + d * c), float) - (y + d * s)
        raw[n] = v[3]
        raw[n + 1] = v[4]

    def diagnostic_unit(self, name: str) -> str:
        """Units of the driver's diagnostics (``raw/e_j`` m, ``cost/error`` m^2, ...)."""
        ch = name.rsplit("/", 1)[-1]
        return "m" if ch.startswith(("e_", "p_")) else _DIAG_UNITS.get(ch, "")

    def layout(self) -> TaskLayout:
        """Path offset, steering, lateral acceleration, yaw rate; percepts at three preview
        distances; estimates against the sensed quantities; a side view (y exaggerated).

        The near, middle and far preview points are ``d_0``, ``d_(n//2)``, ``d_(n-1)``
        (:attr:`fmu_driver.model.DriverDesign.preview_distances`). ``y`` and the path points are
        not separately observable (:data:`_SPLIT_NOTE`); their sensed difference is.
        """
        n = self._n
        picks: dict[int, str] = {}  # preview index -> name (one point: "near" only)
        for w, j in (("near", 0), ("middle", n // 2), ("far", n - 1)):
            picks.setdefault(j, w)
        r, a_y = Line("driver.r", "r (true)", PURPLE), Line("driver.a_y", "a_y (true)", PURPLE)
        e0 = Line("driver.raw/e_0", "e_0 (true)", RED)
        task = Tab("task", (
            Plot("offset from the path at the car, e_0 = y_path(x) - y", "m", (Line("driver.raw/e_0", "e_0", RED),)),
            Plot("steering-wheel angle", "rad", (Line("driver.delta_sw", "delta_sw", GREEN),)),
            Plot("lateral acceleration", "m/s^2", (Line("driver.a_y", "a_y", BLUE),)),
            Plot("yaw rate", "rad/s", (Line("driver.r", "r", PURPLE),))))
        percepts = Tab("percepts", tuple(
            Plot(f"visual: path offset {w}, e_{j} at d = {self._d[j]:.1f} m ahead", "m",
                 (Line(f"driver.raw/e_{j}", f"e_{j} (true)", RED),
                  Line(f"driver.percept/{{stage}}/e_{j}", f"e_{j} {{stage}}", BLUE)))
            for j, w in picks.items()) + (
            Plot("canals: yaw rate", "rad/s", (r, Line("driver.percept/{stage}/r", "r {stage}", BLUE))),
            Plot("otoliths: lateral acceleration", "m/s^2",
                 (a_y, Line("driver.percept/{stage}/a_y", "a_y {stage}", BLUE)))))
        estimates = Tab("estimates", (
            Plot("path offset at the car: estimate vs truth", "m", (
                e0, Line("driver.estimate/p_0", "e_0_hat = p_0_hat - y_hat", BLUE, ("driver.estimate/y",), "e0_hat"),
                Line("driver.estimate/p_0", "e_0_hat - e_0", GREY, ("driver.estimate/y", "driver.raw/e_0"),
                     "e0_hat_minus_e0"))),
            Plot("yaw rate: estimate vs truth", "rad/s", (
                r, Line("driver.estimate/r", "r_hat", BLUE),
                Line("driver.estimate/r", "r_hat - r", GREY, ("driver.r",), "r_hat_minus_r"))),
            Plot("lateral acceleration: estimate vs truth", "m/s^2", (
                a_y, Line("driver.estimate/a_y", "a_y_hat", BLUE),
                Line("driver.estimate/a_y", "a_y_hat - a_y", GREY, ("driver.a_y",), "a_y_hat_minus_a_y"))),
            Plot("lateral position, estimated", "m", (
                Line("driver.y", "y", ORANGE), Line("driver.estimate/y", "y_hat", BLUE)), note=_SPLIT_NOTE)))
        return TaskLayout((task, percepts, estimates), side_view=SIDE_VIEW_SCALE)

    def tracking(self, column: Column) -> dict[str, Any]:
        """Path offset at the vehicle ``y_path(x) - y``: RMS, max; cone clearance and lanes if the path has cones."""
        x, y, psi = column("driver.x"), column("driver.y"), column("driver.psi")
        if x is None or y is None:
            return {}
        e = np.asarray(self.path.y(x)) - y
        out: dict[str, Any] = {"max_abs_path_error_m": float(np.max(np.abs(e)))}
        if hasattr(self.path, "footprint_clearance") and psi is not None:
            clear = self.path.footprint_clearance(x, y, psi, *self.vehicle_size)
            out["min_cone_clearance_m"] = float(np.min(clear))
            out["inside_lanes"] = bool(np.min(clear) >= 0)
        out["rms_tracking_error_m"] = float(np.sqrt(np.mean(e ** 2)))
        return out


#: Upper bound of ``[task] x_start`` [m] (ours: 1000 km, ten hours at 100 km/h; float64 positions
#: still resolve 1e-10 m there; 1e300 made the path's geometry NaN at t = 0.25 s)
MAX_X_START = 1e6


def _x_start(v):
    """``None`` for ``0 <= x_start <= MAX_X_START``, else the expectation."""
    if not v >= 0:
        return ">= 0"
    return None if v <= MAX_X_START else f"<= {MAX_X_START:g}"


class DrivingKind:
    """The ``[driver] task = "driving"`` entry of :data:`fmu_driver.tasks.TASKS`."""

    name = "driving"
    doc = "``driving`` (path following with preview)"
    keys = {
        "path": Key("str", "iso3888", "", "Driving: target path ``iso3888`` (ISO 3888-1 double lane "
                    "change), ``straight`` or ``csv`` (waypoints, ``path_file``).",
                    choices=("iso3888", "straight", "csv")),
        "path_file": Key("str", "", "", "Driving, ``path = \"csv\"``: waypoint CSV (columns x, y in m)."),
        "vehicle_width": Key("float", 1.8, "m", "Driving, ISO 3888-1: vehicle width b setting the lane "
                             "widths.", positive),
        "vehicle_length": Key("float", 4.7, "m", "Driving: vehicle length for the top view and the "
                              "lane check.", positive),
        "x_start": Key("float", 50.0, "m", "Driving, ISO 3888-1: x of the entry of section 1 "
                       f"(<= {MAX_X_START:g} m, our bound: 1000 km, 10 hours at 100 km/h).", _x_start),
        "preview_time": Key("float", 1.0, "s", "Driving: preview horizon (points every model step).",
                            non_negative),
        "steering": Key("str", "", "", "Driving: what the vehicle's steering input (fed by the driver's "
                        "steering-wheel angle ``delta_sw`` [rad]) takes: ``steering_wheel`` (passed as it is) or "
                        "``road_wheel`` (divided by ``steering_ratio``). Must be given for an FMU that is not "
                        "bundled, unless its ``[connections]`` entry gives its own ``gain``.",
                        choices=("steering_wheel", "road_wheel")),
        "steering_ratio": Key("float", 16.0, "-", "Driving: steering-wheel to road-wheel angle ratio of "
                              "the vehicle, with ``steering = \"road_wheel\"``; the explicit internal model "
                              "uses it unless ``[driver.vehicle] steering_ratio`` is given.", positive),
        "crosswind": Key("str", "none", "", "Driving: lateral disturbance force ``F_w``: ``none`` or "
                         "``gusts`` (seeded shaped white noise).", choices=("none", "gusts")),
        "crosswind_intensity": Key("float", 300.0, "N sqrt(s)", "Driving: white-noise intensity W_d "
                                   "of the gusts (also the driver's disturbance model).", non_negative),
        "crosswind_tau": Key("float", 0.5, "s", "Driving: time constant of the gust filter "
                             "1/(tau s + 1) (>= ``run.step``, at which the gusts are sampled: a faster "
                             "filter is not resolved by it).", positive),
    }
    sections: dict[str, Any] = {}
    defaults_doc = ("driving: `driver.x/y/psi/r/a_y = vehicle.x/y/psi/r/a_y`, `vehicle.delta_sw = driver.delta_sw`,",
                    "  `vehicle.F_w = task.F_w` (with `crosswind = \"gusts\"`); the task component `task` "
                    "outputs `F_w`.")

    def check(self, file: Path, task: dict[str, Any]) -> None:
        """``path = "csv"`` needs ``path_file``."""
        if task["path"] == "csv" and not task["path_file"]:
            raise ScenarioError(file, "task.path_file", "missing; path = \"csv\" needs it")

    def build(self, ctx: BuildContext) -> TaskBuild:
        """Path, crosswind forcing ``F_w`` and the :class:`DrivingTask` on the driver's vehicle model."""
        from ..cosim.forcing_component import ForcingComponent, SequenceSource, ZeroSource
        from ..forcing import ShapedNoise
        from ..model import DrivingTask, SingleTrack
        from ..model.philox import SEED_LIMIT

        t = ctx.task
        path = _path(ctx)
        gusts = t["crosswind"] == "gusts"
        defaults = {f"driver.{n}": f"vehicle.{n}" for n in ("x", "y", "psi", "r", "a_y")}
        defaults["vehicle.delta_sw"] = "driver.delta_sw"
        if gusts:
            defaults["vehicle.F_w"] = "task.F_w"
        if ctx.driver["internal_model"] == "explicit":
            vehicle = SingleTrack(**_vehicle_params(ctx))
            speed = vehicle.U
            internal = vehicle.state_space()
        else:
            from ..linearize.internal import forward_speed

            lin = ctx.linear(defaults, ["delta_sw", "F_w"], ["y", "psi", "r", "a_y"], {"F_w": "F_w"},
                             *_steering(ctx))
            vehicle = internal = lin.as_control()
            try:  # the preview spacing: the speed the learnt model embodies
                speed = forward_speed(lin)
            except FmuDriverError as err:
                raise ScenarioError(ctx.file, "driver.internal_model", str(err)) from None
        tau = t["crosswind_tau"]
        if not tau >= ctx.h:
            # the gusts are sampled at the step h (zero-order hold of 1/(tau s + 1), forcing/noise.py):
            # a filter faster than h is not resolved by it, and near tau = 1e-300 exp(-h/tau) and
            # 1/tau leave the floating-point range (was a LinAlgError there)
            raise ScenarioError(ctx.file, "task.crosswind_tau",
                                f"out of range: expected >= the communication step run.step = {ctx.h:g} s (a gust "
                                f"filter faster than the step is not resolved by it), got {tau:g} s")
        W_d = t["crosswind_intensity"] if gusts else 1.0
        model = DrivingTask(vehicle, speed=speed, preview_time=t["preview_time"],
                            fd_shaping=((1.0,), (tau, 1.0)), W_d=W_d)
        # the gust stream's seed: the run seed + 1, wrapped into Philox's [0, 2^53) (philox.check_seed)
        src = (SequenceSource(ShapedNoise([1.0], [tau, 1.0], W_d, ctx.h, seed=(ctx.seed + 1) % SEED_LIMIT))
               if gusts else ZeroSource())
        forcing = ForcingComponent("task", {"F_w": src}, ctx.h, units={"F_w": "N"})
        size = (t["vehicle_length"], t["vehicle_width"])
        geometry: dict[str, Any] = {"path": path.sample(800)}
        if hasattr(path, "cones"):
            geometry["cones"] = np.asarray(path.cones)
        if hasattr(path, "gates"):  # the lane limits of the coned sections
            geometry["lanes"] = [np.array([[g.x0, yl], [g.x1, yl]]) for g in path.gates
                                 for yl in (g.y_min, g.y_max)]
        geometry["vehicle_size"] = size
        gain, missing = _steering(ctx)
        return TaskBuild(model, forcing, defaults,
                         lambda design: DrivingInterface(design, path, size), path, geometry, gain, missing,
                         internal, (["delta_sw", "F_w"], ["y", "psi", "r", "a_y"], {"F_w": "F_w"}))


def _steering(ctx: BuildContext) -> tuple[float | None, tuple[str, str]]:
    """The factor on ``delta_sw`` into the vehicle, or ``None`` and what to write (``[task] steering``)."""
    t = ctx.task
    if t["steering"] == "road_wheel":
        return 1.0 / t["steering_ratio"], ("", "")
    if t["steering"] == "steering_wheel" or ctx.bundled:
        return 1.0, ("", "")
    return None, ("task.steering", "missing; say what the vehicle's steering input takes: steering = \"road_wheel\" "
                  f"(the driver's steering-wheel angle delta_sw [rad] is divided by steering_ratio = "
                  f"{t['steering_ratio']:g}) or steering = \"steering_wheel\"")


def _vehicle_params(ctx: BuildContext) -> dict[str, float]:
    from ..model import SingleTrack

    names = SingleTrack.__dataclass_fields__
    # the driver's model knows the car's geometry and speed but not the road: tyre stiffness
    # (and friction) of a nonlinear FMU are not passed on, so low friction surprises it
    base = {k: float(v) for k, v in ctx.vehicle_start.items() if k in names}
    if ctx.task["steering"] == "road_wheel":  # the ratio the connection divides by
        base["steering_ratio"] = ctx.task["steering_ratio"]
    base.update(ctx.driver["vehicle"])
    return base


def _path(ctx: BuildContext):
    from ..forcing import StraightPath, WaypointPath, iso3888_1

    t = ctx.task
    try:
        if t["path"] == "iso3888":
            return iso3888_1(t["vehicle_width"], x_start=t["x_start"])
        if t["path"] == "straight":
            return StraightPath(0.0)
        f = Path(t["path_file"])
        return WaypointPath.from_csv(f if f.is_absolute() else ctx.file.parent / f)
    except FmuDriverError as err:
        raise ScenarioError(ctx.file, "task.path", str(err)) from None


DRIVING = DrivingKind()
