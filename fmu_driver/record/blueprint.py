"""The default rerun layout of a run: time-series panels grouped by meaning, the top view.

Panels (the entity layout is in ``docs/recording.md``):

- *forcing and response*: ``/task/...`` and ``/vehicle/...`` (groups "forcing", "response");
- *percepts*: one tab per sensory channel, its raw, delayed and noisy stages together;
- *estimates vs truth*: one tab per estimated quantity, the estimate beside ``Signal.truth``;
- *control*: LQR command and neuromuscular output; *cost*: the running terms of Eq. (1);
- the 2-D *top view* ``/top`` for driving tasks, and the run's metadata ``/meta``.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Sequence

import rerun.blueprint as rrb

from .sink import Signal

GROUPS = ("forcing", "response", "percept", "estimate", "control", "cost")
_PREFIX_GROUP = (
    ("/task/", "forcing"),
    ("/vehicle/", "response"),
    ("/driver/percept/", "percept"),
    ("/driver/estimate/", "estimate"),
    ("/driver/control/", "control"),
    ("/driver/cost/", "cost"),
)
PERCEPT_STAGES = ("raw", "delayed", "noisy")


def group_of(signal: Signal) -> str:
    """The signal's panel group: ``Signal.group`` if set, else inferred from its path prefix."""
    if signal.group:
        return signal.group
    for prefix, group in _PREFIX_GROUP:
        if signal.path.startswith(prefix):
            return group
    return "other"


def series_name(signal: Signal) -> str:
    """Legend name: ``Signal.label`` or the path without its root (``percept/delayed/e``), plus ``[unit]``."""
    parts = signal.path.strip("/").split("/")
    name = signal.label or ("/".join(parts[1:]) if len(parts) > 1 else parts[0])
    return f"{name} [{signal.unit}]" if signal.unit else name


def percept_channel(path: str) -> str:
    """The sensory channel of ``/driver/percept/<stage>/<channel>`` (the path itself otherwise)."""
    parts = path.strip("/").split("/")
    if len(parts) >= 4 and parts[:2] == ["driver", "percept"] and parts[2] in PERCEPT_STAGES:
        return "/".join(parts[3:])
    return path


def default_blueprint(signals: Sequence[Signal], *, top_view: bool = False) -> rrb.Blueprint:
    """The layout saved into every recording.

    Parameters
    ----------
    signals
        The run's signals (their paths and groups decide the panels).
    top_view
        Add the 2-D top view of ``/top`` (driving tasks).
    """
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
        side = rrb.Vertical(rrb.Spatial2DView(origin="/top", name="top view"), meta, row_shares=[3, 1])
    else:
        side = rrb.Vertical(meta)
    series = rrb.Vertical(*panels, name="signals") if panels else rrb.Vertical(name="signals")
    root = rrb.Horizontal(side, series, column_shares=[2, 3] if top_view else [1, 3])
    return rrb.Blueprint(root, rrb.TimePanel(timeline="sim_time"), collapse_panels=False)


def _series_view(name: str, paths: list[str]) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(origin="/", contents=[f"+ {p}" for p in paths], name=name)


def _tabs(name: str, views: dict[str, list[str]]) -> rrb.Container:
    if len(views) == 1:
        (key, paths), = views.items()
        return _series_view(f"{name}: {key}", paths)
    return rrb.Tabs(*(_series_view(k, v) for k, v in views.items()), name=name)
