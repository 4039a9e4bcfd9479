"""The recording layout, in one place: entity path and panel group of every signal, and the top view.

Read by the scenario builder (which signal goes where), the rerun sink (the top-view entities,
the pose) and the blueprint (groups and percept channels); ``docs/recording.md`` describes it.

- a component signal ``comp.var`` is recorded at ``/comp/var`` (group "response"); the forcing
  component ``task`` at ``/task/var`` ("forcing"); the driver's output at
  ``/driver/control/<name>``, its diagnostics at ``/driver/<diagnostic>`` (raw channels at
  ``/driver/percept/raw/<channel>``), grouped by their first part;
- an estimate ``/driver/estimate/<q>`` carries in ``Signal.truth`` the path of the signal that
  the task names as its truth (:attr:`fmu_driver.tasks.TaskInterface.truth`), resolved through
  the connections: the truth of ``driver.theta`` is whatever output feeds ``driver.theta``;
- the top view's pose is the recorded signals feeding the task's pose inputs
  (``driver.x``, ``driver.y``, ``driver.psi`` for driving): :func:`pose_paths`;
- the task's preferred view (``TaskInterface.layout()``, :mod:`fmu_driver.tasks.panels`) is
  resolved to recorded paths by :func:`resolve_layout`; its display-only differences
  (estimate minus truth) are recorded at ``/derived/<key>``;
- with a task layout, the signals none of its plots draws are recorded together, one
  multi-instance ``Scalars`` entity per parent path (``/driver/percept/sensed`` holds every
  sensed channel, one instance each): :func:`entity_plan`;
- rerun's entity path of a signal path is :func:`rerun_path` (every part escaped: FMU variable
  names hold blanks, brackets, backslashes); the signal path itself travels in each entity's
  static ``signals`` component, so a recording reads back under the names it was made with.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import rerun as rr

from .sink import Signal
from ..tasks.panels import GREY

#: Panel groups, in blueprint order.
GROUPS = ("forcing", "response", "percept", "estimate", "control", "cost")
#: Path prefixes of the groups (a signal without ``Signal.group``).
PREFIX_GROUP = (
    ("/task/", "forcing"),
    ("/vehicle/", "response"),
    ("/driver/percept/", "percept"),
    ("/driver/estimate/", "estimate"),
    ("/driver/control/", "control"),
    ("/driver/cost/", "cost"),
)
PERCEPT_STAGES = ("raw", "delayed", "noisy")
_DRIVER_GROUP = {"percept": "percept", "estimate": "estimate", "control": "control", "cost": "cost"}

#: The top view's entities (written by the rerun sink).
TOP = "/top"
TOP_VEHICLE = "/top/vehicle"
TOP_TRAJECTORY = "/top/trajectory"
TOP_CONES = "/top/cones"


TOP_SCALE = "/top/scale"
#: The lateral-position-against-distance view (its lateral axis exaggerated).
SIDE = "/side"
DERIVED = "/derived"

#: What each driver diagnostic is, by the first part of its name (``{ch}``: the rest).
_DRIVER_DESCRIPTIONS = {
    "raw": "sensory channel {ch} computed from the sensed signals: the true value",
    "percept/sensed": "channel {ch} after the sensor dynamics (Eqs. 2-4)",
    "percept/delayed": "channel {ch} after the perceptual delay (tau_vi, tau_ve)",
    "percept/noisy": "channel {ch} after measurement noise: what the estimator receives",
    "estimate": "Kalman-filter estimate of {ch}",
    "control/command": "LQR command, before the neuromuscular filter",
    "control/output": "control after the neuromuscular filter (Eq. 4)",
    "cost": "running cost term '{ch}' of Eq. (1)",
}


def normal_unit(unit: str) -> str:
    """One spelling per unit: a power written with ``^`` (``m/s2`` -> ``m/s^2``, ``m2`` -> ``m^2``)."""
    return re.sub(r"(?<=[A-Za-z)])(-?[0-9]+)", r"^\1", unit) if unit else unit


def driver_description(var: str) -> str:
    """What driver diagnostic ``var`` (``raw/e``, ``percept/delayed/e_3``, ...) is (``""``: unknown)."""
    for head, text in _DRIVER_DESCRIPTIONS.items():
        if var == head or var.startswith(head + "/"):
            return text.format(ch=var[len(head) + 1:])
    return ""


def top_entity(key: str) -> str:
    """The entity of a static geometry entry ``RunInfo.geometry[key]`` (``/top/path``, ...)."""
    return f"{TOP}/{key}"


def signal_for(component: str, var: str, unit: str = "", truth: str = "",
               description: str = "") -> Signal:
    """The entity path and panel group of the signal ``component.var``.

    Parameters
    ----------
    component, var
        The component name and its variable (for the driver: ``u``, ``raw/e``, ``estimate/x``, ...).
    unit
        The signal's unit (spelt as :func:`normal_unit`).
    truth
        Estimates: the path of the true value (see :func:`truth_path`).
    description
        What the signal is; a driver diagnostic without one gets :func:`driver_description`.

    Returns
    -------
    Signal
    """
    unit = normal_unit(unit)
    if component == "driver":
        head, _, rest = var.partition("/")
        description = description or driver_description(var)
        if head in _DRIVER_GROUP:
            return Signal(f"/driver/{var}", unit, description, group=_DRIVER_GROUP[head], truth=truth)
        if head == "raw":
            return Signal(f"/driver/percept/raw/{rest}", unit, description, group="percept")
        return Signal(f"/driver/control/{var}", unit, description, group="control")
    if component == "task":
        return Signal(f"/task/{var}", unit, description, group="forcing")
    return Signal(f"/{component}/{var}", unit, description, group="response")


def path_of(name: str) -> str:
    """The entity path of signal ``"component.var"``."""
    comp, _, var = name.partition(".")
    return signal_for(comp, var).path


def resolve(name: str, sources: Mapping[str, str]) -> str:
    """``name`` read through the connections: an input fed by a connection -> its source."""
    return sources.get(name, name)


def truth_path(quantity: str, truth: Mapping[str, str], sources: Mapping[str, str]) -> str:
    """The path of the true value of estimate ``quantity`` (``""`` if the task names none).

    ``truth`` maps estimate quantities to signals seen from the driver (``"driver.theta"``,
    ``"task.f_d"``); ``sources`` maps connection targets to their sources.
    """
    name = truth.get(quantity)
    return path_of(resolve(name, sources)) if name else ""


def pose_paths(pose: Sequence[str] | None, sources: Mapping[str, str],
               recorded: Mapping[str, Signal]) -> tuple[tuple[str, str, str] | None, str]:
    """The top view's ``(x, y, heading)`` signal paths, and a note when there is none.

    Parameters
    ----------
    pose
        The task's pose inputs (``("driver.x", "driver.y", "driver.psi")``) or ``None``.
    sources
        Connection target -> source.
    recorded
        Recorded signal name -> its :class:`Signal`.

    Returns
    -------
    (paths or None, note)
        ``note`` is ``""`` unless the task has a pose whose sources are not all recorded.
    """
    if not pose:
        return None, ""
    names = [resolve(p, sources) for p in pose]
    missing = [f"{p} (from {n})" if n != p else f"{p} (not connected)"
               for p, n in zip(pose, names) if n not in recorded or n == p]
    if missing:
        return None, f"no top view: not recorded: {', '.join(missing)}"
    return tuple(recorded[n].path for n in names), ""  # type: ignore[return-value]


def group_of(signal: Signal) -> str:
    """The signal's panel group: ``Signal.group`` if set, else inferred from its path prefix."""
    if signal.group:
        return signal.group
    for prefix, group in PREFIX_GROUP:
        if signal.path.startswith(prefix):
            return group
    return "other"


def percept_channel(path: str) -> str:
    """The sensory channel of ``/driver/percept/<stage>/<channel>`` (the path itself otherwise)."""
    parts = path.strip("/").split("/")
    if len(parts) >= 4 and parts[:2] == ["driver", "percept"] and parts[2] in PERCEPT_STAGES:
        return "/".join(parts[3:])
    return path


@functools.lru_cache(maxsize=4096)
def rerun_path(path: str) -> str:
    """rerun's entity path for the signal (or parent) ``path``: each ``/``-separated part escaped
    (``rerun.escape_entity_path_part``). rerun parses an unescaped blank or backslash with a
    warning per run and drops the backslash (``q\\z`` became ``qz``, so two signals could merge);
    an ordinary path (``/vehicle/car.body.r[2]``) is the entity rerun showed before."""
    return "/" + "/".join(rr.escape_entity_path_part(part) for part in path.strip("/").split("/"))


@dataclass(frozen=True)
class Entity:
    """One recorded ``Scalars`` entity: ``path`` (rerun's, :func:`rerun_path`) and the signals it
    holds (their indices).

    ``bundle``: several signals as the instances of one entity (instance ``j`` is signal
    ``index[j]``); otherwise one signal, the entity being the signal's own path.
    """

    path: str
    index: tuple[int, ...]
    bundle: bool = False


def entity_plan(signals: Sequence[Signal], drawn: set[str] | None) -> list[Entity]:
    """The ``Scalars`` entities a run's signals are recorded in.

    Without a task layout (``drawn`` is ``None``) every signal is its own entity. With one,
    a signal the layout draws keeps its own entity (the layout's plots name entities), and the
    others are bundled by parent path: ``/driver/percept/delayed/e_7`` becomes an instance of
    ``/driver/percept/delayed``, named ``e_7`` in the viewer. rerun pays per entity and chunk (the
    row ids and both timelines are stored per entity: 32 bytes a row, against 8 of the value),
    so the lane-keeping run's 127 undrawn signals (mostly percept taps) as 8 entities (33 in
    all instead of 155) cut rerun's share of its recording cost about fourfold
    (``benchmarks/README.md``). A parent that is itself a
    signal's path, or holds a single undrawn signal, is not bundled.

    Parameters
    ----------
    signals
        The recorded (and derived) signals, in column order.
    drawn
        The paths the task layout draws (``RecordLayout.paths``), or ``None``.

    Returns
    -------
    list of Entity
        In the order of the signals' first appearance.
    """
    if drawn is None:
        return [Entity(rerun_path(s.path), (i,)) for i, s in enumerate(signals)]
    own = {s.path for s in signals}
    groups: dict[str, list[int]] = {}
    for i, s in enumerate(signals):
        parent = s.path.rsplit("/", 1)[0]
        key = s.path if s.path in drawn or not parent or parent in own else parent
        groups.setdefault(key, []).append(i)
    plan = []
    for key, index in groups.items():
        if len(index) == 1:
            plan.append(Entity(rerun_path(signals[index[0]].path), (index[0],)))
        else:
            plan.append(Entity(rerun_path(key), tuple(index), bundle=True))
    return plan


@dataclass(frozen=True)
class Series:
    """One line of a view: the recorded (or derived) ``path``, its legend ``name`` and colour."""

    path: str
    name: str
    color: tuple[int, int, int] | None = None


@dataclass(frozen=True)
class View:
    """A resolved time plot: ``title`` (with its unit and note), one ``unit``, its series."""

    title: str
    unit: str
    series: tuple[Series, ...]
    y_range: tuple[float, float] | None = None


@dataclass(frozen=True)
class Derived:
    """A display-only series ``path = plus - sum(minus)`` (paths of recorded signals)."""

    path: str
    plus: str
    minus: tuple[str, ...]
    unit: str
    description: str


@dataclass(frozen=True)
class RecordLayout:
    """A task's view resolved to paths: ``tabs`` of views, the derived series, the side-view factor."""

    tabs: tuple[tuple[str, tuple[View, ...]], ...]
    derived: tuple[Derived, ...] = ()
    side_view: float = 0.0

    @property
    def paths(self) -> set[str]:
        """Every path one of the layout's plots draws."""
        return {s.path for _, views in self.tabs for v in views for s in v.series}

    def styles(self) -> dict[str, tuple[str, tuple[int, int, int] | None]]:
        """Per drawn path the legend name and colour most of its lines in the layout have (the
        first of equals): recorded as the entity's static ``SeriesLines``, so the blueprint
        overrides only the lines named otherwise (``e_0`` in *task*, ``e_0 (true)`` elsewhere)."""
        counts: dict[str, dict[tuple[str, tuple[int, int, int] | None], int]] = {}
        for _, views in self.tabs:
            for v in views:
                for s in v.series:
                    style = counts.setdefault(s.path, {})
                    style[(s.name, s.color)] = style.get((s.name, s.color), 0) + 1
        return {p: max(c, key=c.__getitem__) for p, c in counts.items()}

    def derived_signals(self) -> list[Signal]:
        """The derived series as :class:`Signal` s (group "derived")."""
        return [Signal(d.path, d.unit, d.description, group="derived") for d in self.derived]


def resolve_layout(layout: Any, sources: Mapping[str, str], recorded: Mapping[str, Signal],
                   noise: bool) -> RecordLayout | None:
    """A task's :class:`fmu_driver.tasks.panels.TaskLayout` in recorded paths.

    Parameters
    ----------
    layout
        The task's layout, or ``None`` (then ``None``: the generic blueprint).
    sources
        Connection target -> source (a driver input is read as the signal feeding it).
    recorded
        Recorded signal name -> its :class:`Signal`.
    noise
        The driver's noise is on: percepts show the ``delayed`` and ``noisy`` stages; off, the
        two are equal and only ``delayed`` is shown.

    Returns
    -------
    RecordLayout or None
        Lines whose signals are not recorded are left out, and plots left without lines.
    """
    if layout is None:
        return None
    # noisy first (drawn below), in grey: the delayed percept it scatters around stays in the line's colour
    stages = ("noisy", "delayed") if noise else ("delayed",)

    def path(name: str) -> str | None:
        signal = recorded.get(resolve(name, sources))
        return signal.path if signal is not None else None

    derived: dict[str, Derived] = {}
    tabs = []
    for tab in layout.tabs:
        views = []
        for plot in tab.plots:
            series: list[Series] = []
            for line in plot.lines:
                for stage in (stages if "{stage}" in line.signal else ("",)):
                    name = line.signal.replace("{stage}", stage)
                    label = line.label.replace("{stage}", stage) or name
                    paths = [path(name)] + [path(m) for m in line.minus]
                    if None in paths:
                        continue
                    if line.minus:
                        if not line.key:
                            raise ValueError(f"task layout, plot {plot.title!r}, line {label!r}: a "
                                             f"difference needs a key (its path /derived/<key>)")
                        p = f"{DERIVED}/{line.key}"
                        derived[p] = Derived(p, paths[0], tuple(paths[1:]), plot.unit,
                                             f"{label} (display only: {' - '.join(paths)})")
                        series.append(Series(p, label, line.color))
                    else:
                        series.append(Series(paths[0], label, GREY if stage == "noisy" else line.color))
            if series:
                title = f"{plot.title} [{plot.unit}]" + (f" -- {plot.note}" if plot.note else "")
                views.append(View(title, plot.unit, tuple(series), plot.y_range))
        if views:
            tabs.append((tab.title, tuple(views)))
    return RecordLayout(tuple(tabs), tuple(derived.values()), float(getattr(layout, "side_view", 0.0)))
