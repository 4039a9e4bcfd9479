"""The sink interface: where the master sends the signals of a run.

A run opens every sink once with the run's metadata and the list of signals,
then writes blocks of consecutive steps as they are produced (the master
buffers N steps and hands them over in one call, so a sink can batch, e.g.
with ``rr.send_columns``), and closes every sink exactly once -- also after a
failure or Ctrl-C, with ``status`` saying why. A sink must leave a valid file
behind for everything written before ``close``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, Sequence

import numpy as np


@dataclass(frozen=True)
class Signal:
    """One logged time series.

    ``path`` is the entity path, e.g. ``/vehicle/theta``, ``/driver/percept/delayed/e``;
    ``group`` names the panel it belongs to ("forcing", "response", "percept",
    "estimate", "control", "cost").
    """

    path: str
    unit: str = ""
    description: str = ""
    group: str = ""


@dataclass
class RunInfo:
    """What a run is: metadata logged as static text, and static geometry for the top view.

    ``geometry`` may hold ``{"path": (N, 2) array of x, y}``, ``{"cones": (M, 2) array}``,
    ``{"vehicle_size": (length, width)}``, and ``pose`` names the signal paths of the
    vehicle's x, y, heading for the top view (empty for non-driving tasks).
    """

    scenario_file: str = ""
    title: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)
    geometry: dict[str, Any] = field(default_factory=dict)
    pose: tuple[str, str, str] | None = None


class Sink(Protocol):
    def open(self, info: RunInfo, signals: Sequence[Signal]) -> None:
        """Start a run; ``signals`` fixes the column order of every later block."""

    def write(self, step: np.ndarray, time: np.ndarray, values: np.ndarray) -> None:
        """Append a block: ``step`` (n,) int64, ``time`` (n,) float64, ``values`` (n, len(signals))."""

    def close(self, status: str = "ok") -> None:
        """Finish the run ("ok", or a one-line reason it stopped); idempotent."""
