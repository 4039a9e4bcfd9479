"""Step 4 of the scenario pipeline: a :class:`Run` and its :class:`RunResult` -> the run summary.

RMS tracking error (the task's, :meth:`fmu_driver.tasks.TaskInterface.tracking`) and RMS
control over the analysis window, and the VAF of the control against a reference signal
(Eq. (8) of the paper, :func:`fmu_driver.identify.vaf.vaf`).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FmuDriverError, ScenarioError
from ..identify.vaf import vaf  # Eq. (8): sums of squares, no mean removed


def read_reference(file: Path, key_file: Path) -> tuple[np.ndarray, np.ndarray, str]:
    """A two-column CSV ``time,<name>`` -> (t, values, name).

    Raises
    ------
    ScenarioError
        ``[run.reference_file]`` of ``key_file``: unreadable, or not two numeric columns.
    """
    p = Path(file)
    if p.exists() and not p.is_file() and not p.is_dir():  # /dev/zero: read until memory ends
        raise ScenarioError(key_file, "run.reference_file", f"{file}: not a regular file (a device, FIFO or socket); "
                            "expected a CSV with header 'time,<name>'")
    try:
        with open(file, newline="") as fh:
            rows = list(csv.reader(fh))
        header = rows[0]
        data = np.array([[float(x) for x in r] for r in rows[1:] if r], float)
    except (OSError, ValueError, IndexError) as err:
        raise ScenarioError(key_file, "run.reference_file", f"{file}: expected a CSV with header "
                            f"'time,<name>' and numeric rows ({err})") from None
    if data.ndim != 2 or data.shape[1] != 2 or len(header) != 2:
        raise ScenarioError(key_file, "run.reference_file", f"{file}: expected two columns time,<name>")
    return data[:, 0], data[:, 1], header[1]


def reference_path(sc) -> Path:
    """``[run] reference_file`` of scenario ``sc``, relative to the scenario file's folder."""
    f = Path(sc.run["reference_file"])
    return f if f.is_absolute() else sc.file.parent / f


def check_reference(sc) -> None:
    """Read ``[run] reference_file`` now (before any run), if the scenario names one.

    Raises
    ------
    ScenarioError
        As :func:`read_reference`.
    """
    if sc.run["reference_file"]:
        read_reference(reference_path(sc), sc.file)


def summarize(run, result) -> dict[str, Any]:
    """The summary of a run: status, steps, times, tracking error, control, VAF.

    Parameters
    ----------
    run
        The :class:`fmu_driver.scenario.Run` (scenario, connections, task).
    result
        Its :class:`fmu_driver.cosim.master.RunResult` (also of a run that failed: the
        statistics are over the completed rows).

    Returns
    -------
    dict
        ``status`` (``"ok"`` or the one-line reason the run stopped), ``outcome`` (``"ok"``,
        ``"failed"``, ``"interrupted"``), ``steps``, ``simulated_time_s``,
        ``analysis_window_s``, ``wall_time_s`` and, over the analysis window, the task's tracking
        entries, ``rms_control_rad`` and ``vaf_percent`` / ``vaf_reference``.

    Raises
    ------
    ScenarioError
        ``[run.reference_file]`` unreadable, or the VAF undefined over the window.
    """
    sc = run.scenario
    t = result.time
    window = sc.run["analysis_window"]
    keep = t >= (t[-1] - window + 0.5 * sc.step) if window and len(t) else np.ones(len(t), bool)
    names = result.names
    out: dict[str, Any] = {"scenario": str(sc.file), "title": sc.title,
                           "status": getattr(result, "message", result.status),
                           "outcome": result.status,
                           "steps": int(len(t)), "simulated_time_s": float(len(t) * sc.step),
                           "analysis_window_s": float(window or len(t) * sc.step),
                           "wall_time_s": float(result.wall_time)}
    if not keep.any():
        return out
    sources = run.sources

    def column(name: str):
        """The recorded window of ``name``; a driver input is read as the signal feeding it."""
        name = sources.get(name, name)
        return result[name][keep] if name in names else None

    out.update(run.task.tracking(column))
    u = column(f"driver.{run.task.control.name}")
    if u is not None:
        out["rms_control_rad"] = float(np.sqrt(np.mean(u ** 2)))
    if sc.run["reference_file"]:
        f = reference_path(sc)
        tr, vr, name = read_reference(f, sc.file)
        ref = np.interp(t[keep], tr, vr)
        try:
            out["vaf_percent"] = vaf(ref, u)
        except FmuDriverError as err:  # e.g. a reference that is zero over the window
            raise ScenarioError(sc.file, "run.reference_file", f"{f.name}: {err}") from None
        out["vaf_reference"] = f"{f.name}:{name}"
    return out
