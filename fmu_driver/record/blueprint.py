"""The rerun layout of a run: the task's own view when it gives one, else panels grouped by meaning.

With a task layout (``RunInfo.layout``, :func:`fmu_driver.record.layout.resolve_layout`), the
blueprint renders it without knowing the task: left, the 2-D *top view* ``/top`` (a run with a
pose), bounded to the manoeuvre, the driven path growing with the time cursor, and the *side
view* ``/side`` (lateral position against distance) above the *run* document ``/meta``; right,
one tab per layout tab (the first, the task, open), each a stack of time plots in one unit with
the whole run on the time axis, named and coloured lines and a legend in the top-left corner.
rerun's side panels are collapsed.

Without one (the generic fallback; the entity layout is in ``docs/recording.md``):

- *forcing and response*: ``/task/...`` and ``/vehicle/...`` (groups "forcing", "response");
- *percepts*: one tab per sensory channel, its raw, delayed and noisy stages together;
- *estimates vs truth*: one tab per estimated quantity, the estimate beside ``Signal.truth``;
- *control*: LQR command and neuromuscular output; *cost*: the running terms of Eq. (1);
- the 2-D *top view* ``/top`` when the run has a pose (``RunInfo.pose``), and the run's metadata ``/meta``.

Groups and percept channels come from :mod:`fmu_driver.record.layout`.
"""

from __future__ import annotations

import functools
import math
import uuid
from collections import defaultdict
from typing import Mapping, Sequence

import rerun as rr
import rerun.blueprint as rrb

from .layout import (GROUPS, SIDE, TOP, TOP_TRAJECTORY, RecordLayout, View, group_of,  # noqa: F401
                     percept_channel, rerun_path)
from .sink import Signal

#: An (x_min, x_max, y_min, y_max) rectangle in a 2-D view's coordinates.
Bounds = tuple[float, float, float, float]
SIDE_TRAJECTORY = f"{SIDE}/trajectory"


def series_name(signal: Signal) -> str:
    """Legend name: ``Signal.label`` or the path without its root (``percept/delayed/e``), plus ``[unit]``."""
    parts = signal.path.strip("/").split("/")
    name = signal.label or ("/".join(parts[1:]) if len(parts) > 1 else parts[0])
    return f"{name} [{signal.unit}]" if signal.unit else name


def default_blueprint(signals: Sequence[Signal], *, top_view: bool = False,
                      layout: RecordLayout | None = None, duration: float | None = None,
                      top_bounds: Bounds | None = None, side_bounds: Bounds | None = None,
                      ranges: Mapping[str, tuple[float, float]] | None = None) -> rrb.Blueprint:
    """The layout saved into every recording.

    Parameters
    ----------
    signals
        The run's signals (their paths and groups decide the panels of the generic layout).
    top_view
        Add the 2-D top view of ``/top`` (a run with a pose).
    layout
        The task's view (:func:`task_blueprint`); ``None``: the generic layout.
    duration
        Simulated time [s]: the time plots of a task layout show 0 .. duration.
    top_bounds, side_bounds
        The rectangles the top and side views open on (``side_bounds``: add the side view).
    ranges
        Recorded ``(min, max)`` per path, for the value axes of a task layout (:func:`data_range`).

    Returns
    -------
    rerun.blueprint.Blueprint
    """
    if layout is not None:
        return task_blueprint(layout, top_view=top_view, duration=duration, top_bounds=top_bounds,
                              side_bounds=side_bounds, ranges=ranges)
    by_group: dict[str, list[Signal]] = defaultdict(list)
    for s in signals:
        by_group[group_of(s)].append(s)

    panels: list[rrb.Container | rrb.View] = []
    fr = by_group["forcing"] + by_group["response"]
    if fr:
        panels.append(_series_view("forcing and response", [s.path for s in fr]))
    if by_group["percept"]:
        channels: dict[str, list[str]] = defaultdict(list)
        for s in by_group["percept"]:
            channels[percept_channel(s.path)].append(s.path)
        panels.append(_tabs("percepts", dict(channels)))
    if by_group["estimate"]:
        pairs = {s.path.removeprefix("/driver/estimate/"): [s.path] + ([s.truth] if s.truth else [])
                 for s in by_group["estimate"]}
        panels.append(_tabs("estimates vs truth", pairs))
    for group, title in (("control", "control"), ("cost", "cost"), ("other", "other")):
        if by_group[group]:
            panels.append(_series_view(title, [s.path for s in by_group[group]]))
    for group in sorted(set(by_group) - set(GROUPS) - {"other"}):
        panels.append(_series_view(group, [s.path for s in by_group[group]]))

    meta = rrb.TextDocumentView(origin="/meta", name="run")
    if top_view:
        side = rrb.Vertical(rrb.Spatial2DView(origin=TOP, name="top view"), meta, row_shares=[3, 1])
    else:
        side = rrb.Vertical(meta)
    series = rrb.Vertical(*panels, name="signals") if panels else rrb.Vertical(name="signals")
    root = rrb.Horizontal(side, series, column_shares=[2, 3] if top_view else [1, 3])
    return rrb.Blueprint(root, rrb.TimePanel(state="collapsed", timeline="sim_time"), collapse_panels=True)


def task_blueprint(layout: RecordLayout, *, top_view: bool = False, duration: float | None = None,
                   top_bounds: Bounds | None = None, side_bounds: Bounds | None = None,
                   ranges: Mapping[str, tuple[float, float]] | None = None) -> rrb.Blueprint:
    """A task's view (see the module doc): its tabs of time plots, the top and side views, the run.

    Parameters
    ----------
    layout
        The resolved task layout (:class:`fmu_driver.record.layout.RecordLayout`).
    top_view, duration, top_bounds, side_bounds
        As for :func:`default_blueprint`.
    ranges
        Recorded ``(min, max)`` per path: a plot without its own ``y_range`` shows its series'
        range plus 8 % (rerun's automatic range follows the visible data as the cursor moves).

    Returns
    -------
    rerun.blueprint.Blueprint
    """
    styles = layout.styles()  # recorded as each entity's static SeriesLines by the rerun sink
    tabs = [_tab(title, views, duration, ranges, styles, index=i) for i, (title, views) in enumerate(layout.tabs)]
    signals = rrb.Tabs(*tabs, active_tab=0, name="signals") if tabs else rrb.Vertical(name="signals")
    left: list[rrb.Container | rrb.View] = []
    shares: list[float] = []
    if top_view:
        left.append(_spatial("top view (to scale; up is +y, ISO 8855 left)", TOP, TOP_TRAJECTORY, top_bounds))
        shares.append(3.0)
        if side_bounds is not None:
            left.append(_spatial(f"lateral position against distance (lateral x{layout.side_view:g})",
                                 SIDE, SIDE_TRAJECTORY, side_bounds))
            shares.append(2.0)
    left.append(rrb.TextDocumentView(origin="/meta", name="run"))
    shares.append(2.0 if top_view else 1.0)
    side = rrb.Vertical(*left, row_shares=shares)
    root = rrb.Horizontal(side, signals, column_shares=[2, 3] if top_view else [1, 3])
    _number(root)
    return rrb.Blueprint(root, rrb.TimePanel(state="collapsed", timeline="sim_time"), collapse_panels=True)


def value_axes(layout: RecordLayout, duration: float | None,
               ranges: Mapping[str, tuple[float, float]] | None) -> list[tuple[str, tuple[float, float]]]:
    """The value axis of every plot of :func:`task_blueprint` that has one (``y_range`` or the
    recorded ``ranges``, :func:`data_range`), as (the blueprint entity of the plot's ``ScalarAxis``,
    range): what ``task_blueprint(..., ranges=ranges)`` logs, for a blueprint built without ranges."""
    out = []
    for i, (_, views) in enumerate(layout.tabs):
        height = plot_height(math.ceil(len(views) / _columns(views, duration)))
        for k, v in enumerate(views):
            r = data_range(v, ranges, height)
            if r is not None:  # rerun's View.blueprint_path() and the TimeSeriesView's axis_y property
                out.append((f"view/{plot_id(i, k)}/ScalarAxis", r))
    return out


def plot_id(tab: int, plot: int) -> uuid.UUID:
    """The blueprint id of plot ``plot`` of tab ``tab`` of a task layout (the same in every recording)."""
    return uuid.uuid5(_IDS, f"plot/{tab}/{plot}")


_IDS = uuid.UUID("6f0c2a4e-5a1d-4c57-9a53-3f2e7b1d8c90")  # namespace of the blueprint's fixed ids


def _number(node: rrb.Container | rrb.View, where: str = "root") -> None:
    """Fixed ids for the containers and views under ``node`` by their place in it (rerun draws random
    ones): a recording's blueprint is the same in every run, and a plot's id is :func:`plot_id`."""
    if not isinstance(node, rrb.TimeSeriesView) or node.id.version != 5:
        node.id = uuid.uuid5(_IDS, where)
    for j, child in enumerate(node.contents if isinstance(node, rrb.Container) else ()):
        _number(child, f"{where}/{j}")


def _columns(views: Sequence[View], duration: float | None) -> int:
    """Two columns of plots from :data:`GRID_FROM` plots on, for runs of at least :data:`GRID_MIN_DURATION`."""
    return 2 if len(views) >= GRID_FROM and (duration or 0.0) >= GRID_MIN_DURATION else 1


def _tab(title: str, views: Sequence[View], duration: float | None,
         ranges: Mapping[str, tuple[float, float]] | None,
         styles: Mapping[str, tuple[str, tuple[int, int, int] | None]] | None = None, *, index: int = 0) -> rrb.Container:
    """Tab ``index``'s plots: stacked, or in two columns (each plot twice as tall) when there are at
    least :data:`GRID_FROM` of them and the run is long enough for a half-width time axis."""
    columns = _columns(views, duration)
    height = plot_height(math.ceil(len(views) / columns))
    plots = [plot_view(v, duration, data_range(v, ranges, height), styles) for v in views]
    for k, plot in enumerate(plots):
        plot.id = plot_id(index, k)
    if columns == 1:
        return rrb.Vertical(*plots, name=title)
    return rrb.Grid(*plots, grid_columns=columns, name=title)


#: Two columns of plots from this many plots in a tab on ...
GRID_FROM = 4
#: ... for runs at least this long [s]: rerun labels the time axis every 1 s, else every 10 s,
#: and only 60 points apart (``nanos_grid_spacer``, ``AxisHints::new_x``), so a half-width plot
#: (~450 points) of a shorter run would show one or two time labels.
GRID_MIN_DURATION = 30.0
#: The tab area of the viewer window the value axes are fitted to [UI points]: the 1600 x 1000
#: window of ``scripts/viewer_screenshots.py`` less the top bar, the tab strip and the collapsed
#: time panel; each plot loses ~40 points to its title bar and time axis. In a smaller window
#: fewer ticks are labelled.
REFERENCE_TAB_HEIGHT, PLOT_CHROME = 900.0, 40.0
#: egui_plot (rerun's time plots) labels a value-axis tick only when the labels are more than 20
#: points apart, fading in up to 30 (``AxisHints::new_y``, ``label_spacing`` 20..30), and puts the
#: ticks at multiples of powers of ten only (``log_grid_spacer(10)``; rerun 0.46
#: ``re_view_time_series/src/view_class.rs`` keeps both defaults). 25: labels at half strength or more.
LABEL_SPACING = 25.0
MIN_LABELS = 3


def plot_height(rows: int) -> float:
    """The value-axis height [points] of one of ``rows`` plots stacked in the reference tab area."""
    return max(REFERENCE_TAB_HEIGHT / max(rows, 1) - PLOT_CHROME, 2 * LABEL_SPACING)


def readable_range(lo: float, hi: float, height: float, pad: float = 0.08) -> tuple[float, float]:
    """The narrowest value axis holding ``[lo, hi]`` (plus ``pad`` of it) whose ticks are labelled.

    rerun's plots label ticks at multiples of one power of ten ``s`` only, and only while labels
    are at least :data:`LABEL_SPACING` apart (module constants). So the axis must hold
    :data:`MIN_LABELS` multiples of some ``s`` while spanning at most ``height / LABEL_SPACING``
    steps of ``s``: ``[lo, hi]`` is widened to the nearest such multiples when it holds too few,
    and the ``s`` needing the least widening is taken (a tick widened to gets room for its label).

    Parameters
    ----------
    lo, hi
        The data's range (``lo <= hi``; equal: a range around the value).
    height
        The plot's height [UI points] (:func:`plot_height`).
    pad
        Margin added on each side, as a fraction of ``hi - lo``.

    Returns
    -------
    (float, float)
        The axis range.
    """
    span = hi - lo
    if not span > 0:  # a constant: +-10 % of it, or +-1 around 0 (as rerun's own fallback)
        half = 0.1 * abs(hi) or 1.0
        lo, hi, span = hi - half, hi + half, 2 * half
    lo, hi = lo - pad * span, hi + pad * span
    max_steps = height / LABEL_SPACING
    best: tuple[float, float] | None = None
    k0 = math.floor(math.log10(hi - lo))
    for k in range(k0 - 2, k0 + 2):
        s = 10.0 ** k
        first, last = math.ceil(lo / s - 1e-9), math.floor(hi / s + 1e-9)
        if last - first + 1 >= MIN_LABELS:
            a, b = lo, hi
        else:  # widen to the window of MIN_LABELS multiples of s that widens least
            windows = [(min(lo, j * s), max(hi, (j + MIN_LABELS - 1) * s))
                       for j in range(math.floor(lo / s) - MIN_LABELS, math.ceil(hi / s) + 1)]
            a, b = min(windows, key=lambda w: w[1] - w[0])
            edge = 0.3 * LABEL_SPACING * (b - a) / height  # a tick at an edge: room for its label
            a, b = (a - edge if a < lo else a), (b + edge if b > hi else b)
        if (b - a) / s <= max_steps and (best is None or b - a < best[1] - best[0]):
            best = (a, b)
    return best if best is not None else (lo, hi)


def data_range(view: View, ranges: Mapping[str, tuple[float, float]] | None,
               height: float | None = None) -> tuple[float, float] | None:
    """``view.y_range``, else its series' recorded range plus 8 %, widened so that its ticks are
    labelled at ``height`` [points] (:func:`readable_range`; ``None``: only the 8 %).

    Returns ``None`` when neither is known.
    """
    if view.y_range is not None or not ranges:
        return view.y_range
    known = [ranges[s.path] for s in view.series if s.path in ranges]
    if not known:
        return None
    lo, hi = min(r[0] for r in known), max(r[1] for r in known)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return None
    if height is not None:
        return readable_range(lo, hi, height)
    pad = 0.08 * (hi - lo) or max(abs(hi), 1e-9) * 0.1
    return lo - pad, hi + pad


def plot_view(view: View, duration: float | None = None,
              y_range: tuple[float, float] | None = None,
              styles: Mapping[str, tuple[str, tuple[int, int, int] | None]] | None = None) -> rrb.TimeSeriesView:
    """A time plot of ``view``: its series named and coloured, the whole run on the time axis.

    Parameters
    ----------
    view
        One resolved plot (:class:`fmu_driver.record.layout.View`).
    duration
        Simulated time [s] (``None``: rerun's default time axis).
    y_range
        The value axis (``None``: ``view.y_range`` or rerun's automatic range).
    styles
        The legend name and colour each path is recorded with (its static ``SeriesLines``,
        :meth:`fmu_driver.record.layout.RecordLayout.styles`): a line named and coloured so
        needs no override in the blueprint (``None``: every line is overridden).

    Returns
    -------
    rerun.blueprint.TimeSeriesView
    """
    styles = styles or {}
    overrides = {rerun_path(s.path): _series_style(s.name, s.color) for s in view.series
                 if styles.get(s.path) != (s.name, s.color)}
    return rrb.TimeSeriesView(
        origin="/", contents=[f"+ {rerun_path(s.path)}" for s in view.series], name=view.title,
        overrides=overrides or None, axis_x=_time_axis(duration) if duration else None,
        axis_y=rrb.ScalarAxis(range=y_range or view.y_range) if (y_range or view.y_range) else None,
        plot_legend=rrb.PlotLegend(rrb.Corner2D.LeftTop))


@functools.lru_cache(maxsize=64)
def _time_axis(duration: float) -> rrb.TimeAxis:
    """The whole run, 0 .. ``duration`` s, on a plot's time axis (one object for all plots of a run:
    rerun converts its boundaries in Python, about 0.3 ms each)."""
    return rrb.TimeAxis(view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
                                                 end=rrb.TimeRangeBoundary.absolute(seconds=duration)))


@functools.lru_cache(maxsize=1024)
def _series_style(name: str, color: tuple[int, int, int] | None) -> rr.SeriesLines:
    """A line's legend name and colour (cached: the same few styles are built for every run)."""
    return rr.SeriesLines(names=[name], **({"colors": [color]} if color else {}))


def _spatial(name: str, origin: str, growing: str, bounds: Bounds | None) -> rrb.Spatial2DView:
    """A 2-D view of ``origin``; ``growing`` (a trail of per-step segments) shown up to the cursor."""
    upto_cursor = [rrb.VisibleTimeRange(t, start=rrb.TimeRangeBoundary.infinite(),
                                        end=rrb.TimeRangeBoundary.cursor_relative())
                   for t in ("sim_time", "step")]
    visual = None
    if bounds is not None:
        visual = rrb.VisualBounds2D(x_range=bounds[:2], y_range=bounds[2:])
    return rrb.Spatial2DView(origin=origin, name=name, visual_bounds=visual,
                             overrides={growing: upto_cursor})


def _series_view(name: str, paths: list[str]) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(origin="/", contents=[f"+ {rerun_path(p)}" for p in paths], name=name)


def _tabs(name: str, views: dict[str, list[str]]) -> rrb.Container:
    if len(views) == 1:
        (key, paths), = views.items()
        return _series_view(f"{name}: {key}", paths)
    return rrb.Tabs(*(_series_view(k, v) for k, v in views.items()), name=name)
