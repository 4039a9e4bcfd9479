"""Step 1 of the scenario pipeline: a TOML file -> a validated :class:`Scenario`.

``load(path)`` parses with :mod:`tomllib` and validates every key against
:data:`fmu_driver.scenario_schema.SCHEMA` (the reference is ``docs/scenario.md``); the checks
among one task's keys are the task's own (:meth:`fmu_driver.tasks.TaskKind.check`).
:func:`override_run` applies command-line values to ``[run]``.
"""

from __future__ import annotations

import math
import os
import re
import stat
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ScenarioError, did_you_mean
from ..scenario_schema import REQUIRED_SECTIONS, SCHEMA, TOP_LEVEL, check_table
from ..tasks import TASKS

#: Bundled FMU names (kept here so validation needs no build; checked against vehicle_fmus).
BUNDLED = ("aircraft_pitch", "single_track_linear", "single_track_nonlinear")


@dataclass
class FmuSpec:
    name: str
    fmu: str
    fmi_version: str
    interface: str
    start: dict[str, Any]


@dataclass
class Scenario:
    """A validated scenario (every key filled, see ``docs/scenario.md``)."""

    file: Path
    title: str
    vehicle: FmuSpec
    fmus: list[FmuSpec]
    driver: dict[str, Any]
    task: dict[str, Any]
    connections: dict[str, tuple[str, float, float]]
    run: dict[str, Any]
    output: dict[str, Any]
    #: ``[speed]`` (the speed keeper), empty when the section is absent
    speed: dict[str, Any] = field(default_factory=dict)
    #: ``[connections] ignore``: outputs that may feed nothing
    ignore: list[str] = field(default_factory=list)
    #: per ``[connections]`` target: ``{"gain": given explicitly, "units": convert units}``
    wiring: dict[str, dict[str, bool]] = field(default_factory=dict)

    @property
    def step(self) -> float:
        return self.run["step"] or self.driver["dt"]


def load(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    Parameters
    ----------
    path
        The ``.toml`` file.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        One line naming the file and the key: no such file, not a text file, not TOML, or a key
        that is unknown, missing, of the wrong type or out of range.
    """
    p = Path(path)
    return from_dict(read_toml(p, "a TOML scenario"), p)


def read_toml(p: Path, what: str = "a TOML file") -> dict[str, Any]:
    """Parse a scenario or sweep file; every failure is one line naming it (``what`` it should be).

    A device or FIFO is refused before it is read (:func:`check_text_file`); a UTF-8 byte-order mark
    (Notepad) is dropped, UTF-16 named.

    Raises
    ------
    ScenarioError
        No such file, not a regular file, too large, not UTF-8 text, not TOML.
    """
    check_text_file(p)
    try:
        raw = p.read_bytes()
        if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
            raise ScenarioError(p, "", "UTF-16 text (a Windows 'Unicode' save); TOML is UTF-8: save it as UTF-8")
        return tomllib.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError as err:
        raise ScenarioError(p, "", f"not a text file (byte {err.start} is not UTF-8); expected {what}") from None
    except FileNotFoundError:
        raise ScenarioError(p, "", "no such file") from None
    except IsADirectoryError:
        raise ScenarioError(p, "", f"is a folder; expected {what}") from None
    except OSError as err:
        raise ScenarioError(p, "", f"cannot read: {err.strerror}") from None
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(p, "", f"not valid TOML: {err}") from None
    except RecursionError:  # tomllib parses nested arrays and inline tables recursively
        raise ScenarioError(p, "", "not valid TOML: arrays or inline tables nested too deeply") from None


#: Largest scenario or sweep file read [bytes]: the bundled ones are a few kB; a grid of 10^6
#: values is about 20 MB of TOML
MAX_FILE_BYTES = 64 * 1024**2


def check_text_file(p: Path) -> None:
    """Refuse, before reading it, a scenario or sweep file that is not a regular file (a device such
    as ``/dev/zero`` would be read until memory runs out, a FIFO blocks) or is larger than
    :data:`MAX_FILE_BYTES`; a missing file or a folder is left to the reader's own message.

    Raises
    ------
    ScenarioError
        One line naming the file.
    """
    try:
        st = os.stat(p)
    except OSError:
        return  # the reader names it (no such file, permission denied)
    if stat.S_ISDIR(st.st_mode):
        return
    if not stat.S_ISREG(st.st_mode):
        raise ScenarioError(p, "", "not a regular file (a device, FIFO or socket); expected a TOML file")
    if st.st_size > MAX_FILE_BYTES:
        raise ScenarioError(p, "", f"{st.st_size / 1024**2:.0f} MiB, larger than the {MAX_FILE_BYTES // 1024**2} MiB "
                            "a scenario or sweep file may have; expected a TOML file")


def from_dict(doc: dict[str, Any], file: str | Path = "<scenario>") -> Scenario:
    """Validate a parsed document (see :func:`load`); relative FMU paths are taken from ``file``'s folder.

    Raises
    ------
    ScenarioError
        As :func:`load`.
    """
    file = Path(file)
    _no_nul(file, doc, "")
    for key in doc:
        if key not in TOP_LEVEL:
            raise ScenarioError(file, "", f"unknown section or key '{key}'{did_you_mean(key, TOP_LEVEL)}; "
                                f"expected: {', '.join(TOP_LEVEL)}")
    for sec in REQUIRED_SECTIONS:
        if sec not in doc:
            raise ScenarioError(file, sec, "missing section")
    for sec in ("vehicle", "fmus", "driver", "task", "speed", "connections", "run", "output"):
        if sec in doc and not isinstance(doc[sec], dict):
            raise ScenarioError(file, sec, f"expected a table [{sec}], got {type(doc[sec]).__name__}")
    top = check_table(file, "scenario", {k: v for k, v in doc.items() if k == "title"}, SCHEMA["scenario"])

    def sub(section: str, table: dict, key: str) -> dict:
        return check_table(file, f"{section}.{key}", table.get(key, {}), SCHEMA[f"{section}.{key}"])

    def fmu_spec(name: str, section: str, table: dict) -> FmuSpec:
        t = check_table(file, section, table, SCHEMA["vehicle"])
        for k, v in t["start"].items():
            if not isinstance(v, (int, float, bool, str)):
                raise ScenarioError(file, f"{section}.start.{k}", f"expected a number, boolean or "
                                    f"string, got {type(v).__name__}")
            if isinstance(v, float) and not math.isfinite(v):
                raise ScenarioError(file, f"{section}.start.{k}", f"expected a finite number, got {v!r}")
        return FmuSpec(name, t["fmu"], t["fmi_version"], t["interface"], dict(t["start"]))

    vehicle = fmu_spec("vehicle", "vehicle", doc["vehicle"])
    fmus = []
    for name, table in doc.get("fmus", {}).items():
        if name in ("vehicle", "driver", "task", "speed"):
            raise ScenarioError(file, f"fmus.{name}", "reserved component name; choose another")
        if not isinstance(table, dict):
            raise ScenarioError(file, f"fmus.{name}", "expected a table")
        fmus.append(fmu_spec(name, f"fmus.{name}", table))
    raw_driver = _model_file_shorthand(file, doc["driver"])
    driver = check_table(file, "driver", raw_driver, SCHEMA["driver"])
    driver["params"] = sub("driver", doc["driver"], "params")
    # only the keys given: omitted ones come from [vehicle.start], then SingleTrack's defaults
    given = driver["vehicle"]
    driver["vehicle"] = {k: v for k, v in sub("driver", doc["driver"], "vehicle").items() if k in given}
    driver["plant"] = sub("driver", doc["driver"], "plant") if driver["plant"] else {}
    if driver["plant"] and (not driver["plant"]["num"] or not driver["plant"]["den"]):
        raise ScenarioError(file, "driver.plant", "expected both num and den (non-empty lists)")
    if driver["internal_model"] == "file" and not driver["model_file"]:
        raise ScenarioError(file, "driver.model_file", "missing; internal_model = \"file\" needs it")
    task = check_table(file, "task", doc.get("task", {}), SCHEMA["task"])
    for key, spec in SCHEMA["task"].items():  # the sub-tables a task declares, checked where given
        if spec.kind == "table" and f"task.{key}" in SCHEMA:
            task[key] = sub("task", doc.get("task", {}), key) if task[key] else {}
    TASKS[driver["task"]].check(file, task)
    run = _check_run(file, doc["run"], driver["dt"])
    output = check_table(file, "output", doc.get("output", {}), SCHEMA["output"])
    check_output_dir(file, output["dir"])
    twice = sorted({n for n in output["signals"] if output["signals"].count(n) > 1})
    if twice:  # the recording would fail at its first write, in the worker
        raise ScenarioError(file, "output.signals", f"{', '.join(map(repr, twice))} given more than once")
    connections: dict[str, tuple[str, float, float]] = {}
    wiring: dict[str, dict[str, bool]] = {}
    table = dict(doc.get("connections", {}))
    ignore = _ignore_list(file, table.pop("ignore", []))
    for target, spec in table.items():
        key = f"connections.{target}"
        if isinstance(spec, str):
            connections[target] = (spec, 1.0, 0.0)
            wiring[target] = {"gain": False, "units": True}
        elif isinstance(spec, dict):
            allowed = ("source", "gain", "offset", "units")
            for k in spec:
                if k not in allowed:
                    raise ScenarioError(file, key, f"unknown key '{k}'{did_you_mean(k, allowed)}; "
                                        f"expected source, gain, offset, units")
            if not isinstance(spec.get("units", True), bool):
                raise ScenarioError(file, f"{key}.units", f"expected true or false, got {spec['units']!r}")
            wiring[target] = {"gain": "gain" in spec, "units": spec.get("units", True)}
            src = spec.get("source")
            if not isinstance(src, str):
                raise ScenarioError(file, f"{key}.source", "missing; expected \"component.output\"")
            vals = []
            for k, dflt in (("gain", 1.0), ("offset", 0.0)):
                v = spec.get(k, dflt)
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ScenarioError(file, f"{key}.{k}", f"expected a finite number, got {v!r}")
                vals.append(float(v))
            connections[target] = (src, vals[0], vals[1])
        else:
            raise ScenarioError(file, key, "expected \"component.output\" or "
                                "{ source = ..., gain = ..., offset = ... }")
        if target.count(".") < 1 or not target.split(".", 1)[1]:
            raise ScenarioError(file, key, "the key must be written \"component.input\"")
    if vehicle.fmu not in BUNDLED:
        fp = Path(vehicle.fmu)
        if not fp.is_absolute():
            vehicle.fmu = str((file.parent / fp).resolve())
    for spec in fmus:
        if spec.fmu not in BUNDLED and not Path(spec.fmu).is_absolute():
            spec.fmu = str((file.parent / spec.fmu).resolve())
    speed = _check_speed(file, doc["speed"]) if "speed" in doc else {}
    return Scenario(file, top.get("title", ""), vehicle, fmus, driver, task, connections, run, output,
                    speed, ignore, wiring)


def _no_nul(file: Path, value: Any, key: str) -> None:
    """Refuse a NUL character in any string of the document (no path or name can hold one)."""
    if isinstance(value, dict):
        for k, v in value.items():
            if "\x00" in str(k):
                raise ScenarioError(file, key, f"a key holds a NUL character: {str(k)!r}")
            _no_nul(file, v, f"{key}.{k}" if key else str(k))
    elif isinstance(value, list):
        for v in value:
            _no_nul(file, v, key)
    elif isinstance(value, str) and "\x00" in value:
        raise ScenarioError(file, key, f"expected text without NUL characters, got {value!r}")


def check_output_dir(file: Path, folder: str) -> None:
    """``[output] dir`` (of a scenario or sweep file): a folder path whose only placeholder is ``{stem}``."""
    if not folder.strip():
        raise ScenarioError(file, "output.dir", "expected a folder path, e.g. \"runs/{stem}\", got an empty string")
    rest = folder.replace("{stem}", "")
    if "{" in rest or "}" in rest:
        bad = re.search(r"\{[^}]*\}?|\}", rest).group(0)
        raise ScenarioError(file, "output.dir", f"unknown placeholder {bad!r} in {folder!r}; the only one is "
                            "{stem} (the file's name without suffix)")


def _ignore_list(file: Path, value: Any) -> list[str]:
    """``[connections] ignore``: a list of ``"component.output"`` names."""
    if not isinstance(value, list) or not all(isinstance(v, str) and "." in v.strip(".") for v in value):
        raise ScenarioError(file, "connections.ignore", f"expected a list of \"component.output\" names, "
                            f"e.g. [\"task.F_w\"], got {value!r}")
    return list(value)


def _check_speed(file: Path, table: dict) -> dict[str, Any]:
    """``[speed]`` against the schema, then a target speed or a profile of matching lengths."""
    sp = check_table(file, "speed", table, SCHEMA["speed"])
    xs, vs = sp["profile_x"], sp["profile_speed"]
    if len(xs) != len(vs):
        raise ScenarioError(file, "speed.profile_speed", f"expected as many speeds as profile_x has "
                            f"positions ({len(xs)}), got {len(vs)}")
    if sp["target"] == 0 and not xs:
        raise ScenarioError(file, "speed.target", "missing; expected a target speed in m/s "
                            "(80 km/h = 22.22) or a profile (profile_x, profile_speed)")
    if sp["target"] and xs:
        raise ScenarioError(file, "speed.target", "given with a profile; keep one (target = 0 follows "
                            "the profile)")
    if any(b <= a for a, b in zip(xs, xs[1:])):
        raise ScenarioError(file, "speed.profile_x", f"expected increasing positions, got {xs}")
    if any(v < 0 for v in vs):
        raise ScenarioError(file, "speed.profile_speed", f"expected speeds >= 0 m/s, got {vs}")
    return sp


def _check_run(file: Path, table: dict, dt: float) -> dict[str, Any]:
    """``[run]`` against the schema, then against each other and the driver's ``dt``."""
    run = check_table(file, "run", table, SCHEMA["run"])
    step = run["step"] or dt
    ratio = dt / step
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ScenarioError(file, "run.step", f"out of range: expected the driver's dt = {dt} s "
                            f"or an integer fraction of it, got {step} s")
    if round(run["duration"] / step) < 1:  # the master runs round(duration / h) steps
        raise ScenarioError(file, "run.duration", f"out of range: expected at least one "
                            f"communication step ({step} s), got {run['duration']} s")
    if run["analysis_window"] > run["duration"]:
        raise ScenarioError(file, "run.analysis_window", f"out of range: expected <= run.duration = "
                            f"{run['duration']} s, got {run['analysis_window']} s")
    return run


def override_run(sc: Scenario, *, duration: float | None = None, seed: int | None = None) -> list[str]:
    """Replace ``[run]`` duration / seed (command-line values) and validate ``[run]`` again.

    Returns the notes (one line each) about what was adjusted. Bad values are the same one-line :class:`ScenarioError` as in the file, naming the key and
    the option (e.g. ``[run.seed] out of range: expected >= 0, got -3 (--seed)``). An
    ``analysis_window`` longer than an overridden duration (a short try of a long scenario) is
    clamped to the duration, not an error; the returned notes say so (one line each).
    """
    table = dict(sc.run)
    given = {k: v for k, v in (("duration", duration), ("seed", seed)) if v is not None}
    table.update(given)
    notes = []
    d = table["duration"]
    if "duration" in given and isinstance(d, (int, float)) and 0 < d < table["analysis_window"]:
        notes.append(f"{sc.file}: [run.analysis_window] {table['analysis_window']} s is longer than "
                     f"--duration {d} s: statistics over the whole run")
        table["analysis_window"] = float(d)
    try:
        sc.run = _check_run(sc.file, table, sc.driver["dt"])
    except ScenarioError as err:
        key = err.key.split(".", 1)[-1]
        if key in given:
            message = str(err)[len(f"{err.file}: [{err.key}] "):]
            raise ScenarioError(sc.file, err.key, f"{message} (--{key})") from None
        raise
    return notes


def _model_file_shorthand(file: Path, table: dict) -> dict:
    """``internal_model = "m.json"`` is short for ``internal_model = "file"``, ``model_file = "m.json"``."""
    im = table.get("internal_model")
    if not (isinstance(im, str) and im.lower().endswith(".json")):
        return table
    if table.get("model_file"):
        raise ScenarioError(file, "driver.model_file", f"given twice: internal_model = {im!r} names "
                            "the model file already; keep one")
    return {**table, "internal_model": "file", "model_file": im}
