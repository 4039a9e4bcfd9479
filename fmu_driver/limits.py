"""Resource estimates and physiological bounds, checked before anything is built or allocated.

Every limit is a module constant, documented in ``docs/recording.md`` ("Limits"); a value above
one is a one-line :class:`fmu_driver.errors.ScenarioError` naming the key and giving the
estimate.

**Resources** (estimates from the scenario's numbers alone, before any FMU is loaded):

* recorded rows: ``steps x signals x 8 B`` (one float64 per signal and step, held in memory
  by the master and written to the results file) <= :data:`MAX_RECORD_BYTES`. Before the build
  the number of signals is ``[output] signals`` if given, else at least :data:`MIN_SIGNALS`
  (every bundled task records more); after the build the master checks the exact count
  (:func:`check_record`);
* preview points ``N = round(preview_time / dt) + 1`` (``fmu_driver.model.tasks.DrivingTask``)
  <= :data:`MAX_PREVIEW_POINTS`;
* delay registers ``ceil(tau / dt)`` cells per delay (``fmu_driver.model.lti.delay_taps``)
  <= :data:`MAX_DELAY_CELLS`;
* the design's state size, estimated from above as ``plant + 2 N + 2 ceil(tau_max / dt)``
  (the estimator keeps a register of the lateral position and of the heading behind the preview
  points, and at most two registers of the longest delay, ``fmu_driver.model.lqg.estimator_system``;
  :data:`PLANT_STATES` for the vehicle, neuromuscular and shaping-filter states)
  <= :data:`MAX_DESIGN_STATES`: the Riccati doubling costs ``O(n^3)`` per iteration, so
  ``n = 1000`` is about a minute on one core and ``tau_vi = 100 s`` at ``dt = 0.01`` (10^4
  states) hours.

**Physiological bounds** (our choice, not a sourced limit): human visual and vestibular
perceptual delays are reported between about 0.1 and 0.5 s (McRuer & Jex 1967, "A review of
quasi-linear pilot models", IEEE Trans. HFE 8(3); Zaal et al. 2009a identify 0.2-0.3 s visual
and 0.05-0.2 s vestibular delays); :data:`MAX_DELAY_S` = 1.0 s is twice the top of that range.
Drivers look about 1-2 s ahead (Donges 1978, "A two-level model of driver steering behavior",
Human Factors 20(6); Land & Horwood 1995, "Which parts of the road guide steering?", Nature 377);
:data:`MAX_PREVIEW_S` = 5 s is our choice, well above.
"""

from __future__ import annotations

import math

from .errors import ScenarioError

#: Largest recorded table [bytes]: steps x signals x 8 B.
MAX_RECORD_BYTES = 2 * 1024**3
#: Signals assumed recorded before the build when ``[output] signals`` is empty.
MIN_SIGNALS = 8
#: Largest number of preview points of a driving task.
MAX_PREVIEW_POINTS = 400
#: Longest delay register [cells] (tau / dt).
MAX_DELAY_CELLS = 500
#: Largest estimated state size of the driver's design.
MAX_DESIGN_STATES = 1000
#: States of the plant, neuromuscular and shaping filters assumed by the estimate.
PLANT_STATES = 16
#: Physiological bound of the perceptual delays tau_vi, tau_ve [s] (our choice, see above).
MAX_DELAY_S = 1.0
#: Physiological bound of the preview horizon [s] (our choice, see above).
MAX_PREVIEW_S = 5.0
#: Most runs of one sweep file (our choice): every point is resolved and checked before the first
#: run, about 2.3 KB and 0.16 ms each (a 5000-run grid measured at load 3), so 10^6 runs are about
#: 2.3 GB and 3 minutes before anything runs; a grid of 2000 x 2000 x 2000 took 22 GB in two minutes.
MAX_SWEEP_RUNS = 1_000_000


def size_text(n_bytes: float) -> str:
    """``n_bytes`` in binary units, e.g. ``"22.0 TiB"``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if abs(n_bytes) < 1024 or unit == "EiB":
            if unit == "B":
                return f"{int(n_bytes)} B"
            return f"{n_bytes:.1f} {unit}" if abs(n_bytes) < 1e6 else f"{n_bytes:.3g} {unit}"  # 1e300 s: no 280 digits
        n_bytes /= 1024
    raise AssertionError  # pragma: no cover


def record_bytes(steps: float, signals: int) -> float:
    """Estimated size of the recorded table: ``steps x (signals + 2) x 8 B`` (step, time and signals)."""
    return float(steps) * (signals + 2) * 8.0


def check_record(file, steps: float, signals: int, *, exact: bool, key: str = "run.duration") -> None:
    """Refuse a recorded table above :data:`MAX_RECORD_BYTES` (one line with the estimate).

    Raises
    ------
    ScenarioError
        The estimate exceeds the limit.
    """
    need = record_bytes(steps, signals)
    if need > MAX_RECORD_BYTES:
        what = f"{signals} signals" if exact else f"at least {signals} signals"
        raise ScenarioError(file, key, f"too long: {steps:.3g} steps x {what} need "
                            f"{size_text(need)} of memory for the recorded rows, above the limit of "
                            f"{size_text(MAX_RECORD_BYTES)} (docs/recording.md, Limits); shorten the "
                            f"run, lengthen run.step or record fewer [output] signals")


def sweep_runs(sw) -> int:
    """The number of runs of a loaded sweep file: grid product x zip rows x random draws
    (``fmu_driver.sweep.expand.points``), counted without making them."""
    n = sw.n
    for values in sw.grid.values():
        n *= len(values)
    if sw.zip:
        n *= len(next(iter(sw.zip.values())))
    return n


def check_sweep(sw) -> None:
    """Refuse a sweep file of more than :data:`MAX_SWEEP_RUNS` runs before any is resolved.

    Raises
    ------
    ScenarioError
        One line naming the sweep file, its sections' sizes and the limit.
    """
    n = sweep_runs(sw)
    if n > MAX_SWEEP_RUNS:
        sizes = " x ".join([f"{len(v)} ({k})" for k, v in sw.grid.items()]
                           + ([f"{len(next(iter(sw.zip.values())))} zip rows"] if sw.zip else [])
                           + ([f"{sw.n} random draws"] if sw.random else []))
        raise ScenarioError(sw.file, "", f"{n:.3g} runs ({sizes}), above the limit of {MAX_SWEEP_RUNS:,} "
                            f"runs per sweep file (docs/recording.md, Limits); split it into several files "
                            f"or use fewer values")


def check_scenario(sc) -> None:
    """The limits of a loaded :class:`fmu_driver.scenario.Scenario` (before anything is built).

    Raises
    ------
    ScenarioError
        One line naming the key: a delay or preview horizon beyond its physiological bound, or a
        resource estimate (recorded rows, preview points, delay cells, design states) above its
        limit.
    """
    file, dt, params = sc.file, sc.driver["dt"], sc.driver["params"]
    check_plant(file, sc.driver.get("plant") or {})
    steps = sc.run["duration"] / sc.step
    signals = len(sc.output["signals"]) or MIN_SIGNALS
    check_record(file, steps, signals, exact=bool(sc.output["signals"]))
    cells = []
    for name in ("tau_vi", "tau_ve"):
        tau = params.get(name)
        if tau is None:
            continue
        key = f"driver.params.{name}"
        if tau > MAX_DELAY_S:
            raise ScenarioError(file, key, f"out of range: expected <= {MAX_DELAY_S} s (human perceptual "
                                f"delays are 0.1-0.5 s; bound: docs/recording.md, Limits), got {tau!r} s")
        n = math.ceil(tau / dt - 1e-9)
        if n > MAX_DELAY_CELLS:
            raise ScenarioError(file, key, f"too many delay cells: {name} / dt = {tau} / {dt} = {n} cells, "
                                f"above the limit of {MAX_DELAY_CELLS} (docs/recording.md, Limits); "
                                f"lengthen driver.dt")
        cells.append(n)
    preview = sc.task.get("preview_time") if sc.driver["task"] == "driving" else None
    points = 0
    if preview is not None:
        if preview > MAX_PREVIEW_S:
            raise ScenarioError(file, "task.preview_time", f"out of range: expected <= {MAX_PREVIEW_S} s "
                                f"(drivers look 1-2 s ahead; bound: docs/recording.md, Limits), got {preview!r} s")
        points = int(round(preview / dt)) + 1
        if points > MAX_PREVIEW_POINTS:
            raise ScenarioError(file, "task.preview_time", f"too many preview points: preview_time / dt + 1 "
                                f"= {points}, above the limit of {MAX_PREVIEW_POINTS} (docs/recording.md, "
                                f"Limits); lengthen driver.dt")
    states = PLANT_STATES + 2 * points + 2 * max(cells, default=0)
    if states > MAX_DESIGN_STATES:
        raise ScenarioError(file, "driver", f"design too large: about {states} states (preview points "
                            f"{points}, delay cells {max(cells, default=0)}), above the limit of "
                            f"{MAX_DESIGN_STATES} (docs/recording.md, Limits); lengthen driver.dt or "
                            f"shorten the delays / preview")


def check_plant(file, plant: dict) -> None:
    """``[driver.plant]``: a proper ``Hc(s) = num/den`` with a non-zero denominator.

    Leading zeros are dropped; then ``den`` needs a non-zero coefficient and ``len(num) <= len(den)``
    (a proper transfer function: it has a state-space realisation, ``scipy.signal.tf2ss``).

    Raises
    ------
    ScenarioError
        Naming ``driver.plant.den`` or ``driver.plant.num``.
    """
    if not plant:
        return
    num = [float(v) for v in plant.get("num", [])]
    den = [float(v) for v in plant.get("den", [])]
    while den and den[0] == 0.0:
        den = den[1:]
    while num and num[0] == 0.0:
        num = num[1:]
    if not den:
        raise ScenarioError(file, "driver.plant.den", f"expected a non-zero denominator, got {plant.get('den')!r}")
    if len(num) > len(den):
        raise ScenarioError(file, "driver.plant.num", f"expected a proper transfer function (degree of num "
                            f"<= degree of den = {len(den) - 1}), got degree {len(num) - 1}")
