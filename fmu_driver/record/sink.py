"""The sink interface: where the master sends the signals of a run.

A run opens every sink once with the run's metadata and the list of signals,
then writes blocks of consecutive steps as they are produced (the master
buffers N steps and hands them over in one call, so a sink can batch, e.g.
with ``rr.send_columns``), and closes every sink exactly once -- also after a
failure or Ctrl-C, with ``status`` saying why. A sink must leave a valid file
behind for everything written before ``close``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, Protocol, Sequence

import numpy as np


@dataclass(frozen=True)
class Signal:
    """One logged time series.

    ``path`` is the entity path, e.g. ``/vehicle/theta``, ``/driver/percept/delayed/e``
    (the convention is in ``docs/recording.md``); ``group`` names the panel it belongs
    to ("forcing", "response", "percept", "estimate", "control", "cost"; empty: inferred
    from the path). ``truth`` (estimates only) is the path of the true value of the same
    quantity, drawn beside the estimate; ``label`` overrides the legend name.
    """

    path: str
    unit: str = ""
    description: str = ""
    group: str = ""
    truth: str = ""
    label: str = ""


@dataclass
class RunInfo:
    """What a run is: metadata logged as static text, and static geometry for the top view.

    ``geometry`` may hold ``{"path": (N, 2) array of x, y}``, ``{"cones": (M, 2) array}``,
    ``{"vehicle_size": (length, width)}`` (m), and ``pose`` names the signal paths of the
    vehicle's x, y (m, earth-fixed, ISO 8855: x forward, y left) and heading (rad, yaw
    positive to the left) for the top view (``None``: no top view; a scenario sets it from the
    signals feeding the task's pose inputs, :func:`fmu_driver.record.layout.pose_paths`). Any other
    geometry entry that is an (N, 2) array, or a list of them, is drawn as line strips.
    ``layout`` is the task's view resolved to paths (:func:`fmu_driver.record.layout.resolve_layout`;
    ``None``: the generic blueprint).
    """

    scenario_file: str = ""
    title: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)
    geometry: dict[str, Any] = field(default_factory=dict)
    pose: tuple[str, str, str] | None = None
    layout: Any = None


class Sink(Protocol):
    def open(self, info: RunInfo, signals: Sequence[Signal]) -> None:
        """Start a run; ``signals`` fixes the column order of every later block."""

    def write(self, step: np.ndarray, time: np.ndarray, values: np.ndarray) -> None:
        """Append a block: ``step`` (n,) int64, ``time`` (n,) float64, ``values`` (n, len(signals)).

        The caller may reuse the arrays after the call: a sink that buffers copies them.
        """

    def close(self, status: str = "ok") -> None:
        """Finish the run ("ok", or a one-line reason it stopped); idempotent."""


RESERVED_ROOTS = ("/top", "/meta")


def check_signals(signals: Sequence[Signal]) -> None:
    """Reject signal lists a sink cannot record: one clear line naming the signal.

    Paths must be absolute (``/vehicle/theta``), unique, and outside the sinks' own
    entities (``/top``, ``/meta``).
    """
    seen: set[str] = set()
    for s in signals:
        p = s.path
        if not p.startswith("/") or p.endswith("/") or "//" in p or p in ("/", "/step", "/time"):
            raise ValueError(f"signal path {p!r}: expected an absolute entity path like '/vehicle/theta'")
        if "/" + p.split("/", 2)[1] in RESERVED_ROOTS:  # a reserved root or under one
            raise ValueError(f"signal path {p!r}: {', '.join(RESERVED_ROOTS)} are reserved for the sinks")
        if p in seen:
            raise ValueError(f"signal path {p!r}: given twice")
        seen.add(p)


def check_block(
    step: np.ndarray, time: np.ndarray, values: np.ndarray, n_signals: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Copy a block to (int64 (n,), float64 (n,), float64 (n, n_signals)) or raise ValueError.

    Copies, so a sink may buffer the block while the caller reuses its arrays.
    """
    step = np.array(step, dtype=np.int64).reshape(-1)
    time = np.array(time, dtype=np.float64).reshape(-1)
    values = np.array(values, dtype=np.float64)
    if values.ndim == 1 and n_signals == 1:
        values = values[:, None]
    n = len(step)
    if time.shape != (n,) or values.shape != (n, n_signals):
        raise ValueError(
            f"sink block: expected step (n,), time (n,), values (n, {n_signals}); "
            f"got {step.shape}, {time.shape}, {values.shape}"
        )
    return step, time, values


@functools.lru_cache(maxsize=1)
def software_versions() -> dict[str, str]:
    """Versions of Python and the packages that produce a run (for the run's metadata)."""
    import platform
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in ("fmu-driver", "numpy", "scipy", "control", "fmpy", "rerun-sdk", "pyarrow"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    return out


def run_info_dict(info: RunInfo) -> dict[str, Any]:
    """The run's metadata as plain data: scenario file, title, metadata, pose, software versions."""
    return {
        "scenario_file": info.scenario_file,
        "title": info.title,
        "metadata": info.metadata,
        "pose": list(info.pose) if info.pose else None,
        "versions": dict(software_versions()),
    }
