"""The scenario-file schema: every key with its type, unit, default and check, in one table.

:func:`check_document` validates a parsed TOML document against :data:`SCHEMA` and fills the
defaults; ``docs/scenario.md`` is generated from the same table (:func:`schema_markdown`), so the
reference page cannot drift from the code. Errors are :class:`ScenarioError` (file, key,
expectation) with a :mod:`difflib` "did you mean" for misspelt keys.
"""

from __future__ import annotations

import math
from typing import Any

from .errors import ScenarioError, did_you_mean
from .limits import MAX_DELAY_CELLS, MAX_DELAY_S
from .model.params import LIMITS as PARAM_LIMITS, limit_violation
from .schema_key import REQUIRED, Key, non_negative, positive  # noqa: F401 (re-exported)
from .tasks import TASKS

SECTIONS: dict[str, str] = {
    "scenario": "Top-level keys.",
    "vehicle": "The vehicle (or aircraft) FMU the driver controls.",
    "vehicle.start": "Start values and parameters of the vehicle FMU, ``name = value`` "
                     "(SI units, as the FMU declares them). Any key: checked against the FMU's variables.",
    "fmus": "Further FMUs in the loop (actuators, motion platforms): one table ``[fmus.<name>]`` "
            "each, with the keys of ``[vehicle]`` (``fmu``, ``fmi_version``, ``interface``, ``start``).",
    "driver": "The Nash & Cole LQG driver.",
    "driver.params": "Model parameters (``fmu_driver.model.DriverParams``); omitted ones take the "
                     "model's defaults.",
    "driver.vehicle": "Driving task, ``internal_model = \"explicit\"``: the driver's single-track "
                      "model (``SingleTrack``). Omitted keys are taken from ``[vehicle.start]`` where "
                      "the names match, else the model's defaults. Ignored by the other internal models.",
    "driver.plant": "Pilot task, ``internal_model = \"explicit\"``: the driver's controlled element "
                    "``Hc(s) = num/den``. Default: the bundled aircraft's ``K (s+z)/(s (s^2+a1 s+a0))`` "
                    "from ``[vehicle.start]``, else Zaal et al.'s ``Ha(s)``.",
    "task": "What the human sees and must follow (the keys each task declares, "
            "``fmu_driver/tasks/``).",
    **{f"task.{name}": doc for kind in TASKS.values() for name, (doc, _) in kind.sections.items()},
    "connections": "Signal routing, ``\"component.input\" = \"component.output\"`` or "
                   "``\"component.input\" = { source = \"component.output\", gain = 1.0, offset = 0.0, units = true }``. "
                   "Components: ``vehicle``, ``driver``, ``task`` (forcing), ``speed`` (with ``[speed]``) "
                   "and every ``[fmus.<name>]``. "
                   "Entries replace the defaults for the same input; the defaults connect the bundled "
                   "FMUs (see below). ``gain`` and ``offset`` act on SI values: declared FMU units are "
                   "converted (an input in ``deg`` gets degrees, an output in ``km/h`` is read as m/s), "
                   "two ends of different dimensions (rad into m/s2) are an error, and ``units = false`` "
                   "in the table passes the raw values with no conversion or check. "
                   "``ignore = [\"task.F_w\", ...]`` lists outputs that may feed nothing (otherwise a "
                   "forcing signal or a driver or speed-keeper output that reaches no input is an error). "
                   "See ``docs/own-fmu.md``.",
    "speed": "The longitudinal speed keeper (component ``speed``, ``fmu_driver.cosim.speed_keeper``) "
             "for a vehicle that does not hold its speed: a human-like PI foot on an acceleration "
             "demand (output ``a_x``) or on throttle and brake (``throttle``, ``brake``), with a "
             "reaction delay. Wire it in ``[connections]``: ``\"speed.v\" = \"vehicle.<speed>\"`` "
             "(and ``\"speed.x\"`` for a profile; default: whatever feeds ``driver.x``), "
             "``\"vehicle.<input>\" = \"speed.a_x\"``. Omit the section for a vehicle that holds its speed.",
    "run": "The run.",
    "output": "What is written.",
}

_TASKS = tuple(TASKS)


#: Upper bound of ``omega_nm`` [rad/s] (``model.params.LIMITS``: 25 x the top of the 3-40 rad/s the
#: identification searches, ``identify/fit.BOUNDS``; 1e300 overflowed in the design)
MAX_OMEGA_NM = PARAM_LIMITS["omega_nm"][1]


def _param(name):
    """The check of ``[driver.params] name``: within ``model.params.LIMITS`` (the reasons are there)."""
    return lambda v: limit_violation(name, v)


def _seed_range(v):
    """``None`` for a seed in ``[0, 2^53)``, the range of the Philox key (``model/philox.py``)."""
    if v < 0:
        return ">= 0"
    return None if v < 2**53 else "< 2^53 = 9007199254740992 (the noise generator's key)"
#: The delays' bounds as the meaning texts state them (:mod:`fmu_driver.limits`, checked before any build).
_DELAY_BOUND = (f"at most {MAX_DELAY_S:g} s, and at most {MAX_DELAY_CELLS} cells of ``driver.dt``: "
                f"``docs/recording.md``, Limits")
#: The noise intensities' bound as the meaning texts state it (``model.params.LIMITS``).
_NOISE_BOUND = (f" (<= {PARAM_LIMITS['V_e'][1]:.0e}, our bound: 1000 times the identification's top, "
                "``fmu_driver/model/params.py``)")
#: Top-level names: the ``title`` key and the sections.
TOP_LEVEL = ("title", "vehicle", "fmus", "driver", "task", "speed", "connections", "run", "output")
REQUIRED_SECTIONS = ("vehicle", "driver", "run")
_MODELS = ("explicit", "linearize", "file")

SCHEMA: dict[str, dict[str, Key]] = {
    "scenario": {
        "title": Key("str", "", "", "One-line description shown in the summary and the recording."),
    },
    "vehicle": {
        "fmu": Key("str", REQUIRED, "", "Bundled model name (``aircraft_pitch``, ``single_track_linear``, "
                   "``single_track_nonlinear``) or a path to an ``.fmu`` (relative to the scenario file)."),
        "fmi_version": Key("str", "2.0", "", "FMI version to build a bundled model for (a path: "
                           "ignored, the FMU's own version is used).", choices=("2.0", "3.0")),
        "interface": Key("str", "cs", "", "``cs`` (the FMU's own solver) or ``me`` (Model Exchange, "
                         "FMI 2.0: integrated by fmu-driver with fixed-step RK4).", choices=("cs", "me")),
        "start": Key("table", {}, "", "See ``[vehicle.start]``."),
    },
    "driver": {
        "task": Key("str", REQUIRED, "", " or ".join(k.doc for k in TASKS.values()) + ".", choices=_TASKS),
        "dt": Key("float", 0.01, "s", "Model step of the driver; ``run.step`` must equal it or divide "
                  "it by an integer.", positive),
        "fmu": Key("str", "", "", "An exported driver (``fmu-driver export``, ``docs/export.md``) run in "
                   "place of the Python driver: a path to its ``.fmu``, relative to this file. The driver "
                   "is still designed from this section (recording layout, summary); the FMU's ``seed`` "
                   "and ``noise`` are set from ``[run]``. ``run.step`` must be a whole multiple of its ``dt``."),
        "internal_model": Key("str", "explicit", "", "The driver's internal vehicle model: "
                              "``explicit`` (``[driver.plant]`` / ``[driver.vehicle]``), ``linearize`` "
                              "(the vehicle FMU linearised by ``fmu_driver.linearize`` at ``[vehicle.start]``, "
                              "Co-Simulation experiments at the driver's ``dt``; ``validate`` prints its quality) "
                              "or ``file`` (a saved ``LinearModel`` JSON from ``fmu-driver linearize --out``, "
                              "``model_file``); a value ending in ``.json`` is short for ``file`` with that "
                              "``model_file``. For ``linearize`` and ``file`` the FMU variables and gains are "
                              "the ones ``[connections]`` wire to the driver (driving: inputs ``delta_sw``, "
                              "``F_w``, outputs ``y``, ``psi``, ``r``, ``a_y``; pilot: ``u`` to ``theta``); "
                              "a driving model sets the preview spacing with the speed it embodies "
                              "(``a_y / r`` in a steady turn, fitted over 0.05-0.5 rad/s). A model the driver cannot stabilise "
                              "is an error; ``validate`` warns when the internal model and the FMU disagree.",
                              choices=_MODELS),
        "model_file": Key("str", "", "", "``internal_model = \"file\"``: path of the LinearModel JSON "
                          "(relative to the scenario file)."),
        "motion": Key("bool", True, "", "Pilot task: the canals sense the pitch rate (motion on)."),
        "params": Key("table", {}, "", "See ``[driver.params]``."),
        "vehicle": Key("table", {}, "", "See ``[driver.vehicle]``."),
        "plant": Key("table", {}, "", "See ``[driver.plant]``."),
    },
    "driver.params": {
        "q_delta": Key("float", 1.0, "-", "Weight on the squared control in the cost, Eq. (1) "
                       "(1e-13 to 1e9: 10^6 beyond the identification's 1e-7..1e3 on each side).", _param("q_delta")),
        "V_e": Key("float", 1e-3, "rad sqrt(s) | m sqrt(s)", f"Visual noise intensity{_NOISE_BOUND}.", _param("V_e")),
        "V_omega": Key("float", 1e-3, "rad/s sqrt(s)", f"Semicircular-canal noise intensity{_NOISE_BOUND}.",
                       _param("V_omega")),
        "V_x": Key("float", 1e-3, "rad sqrt(s)", "Visual noise on the output (pilot, ``[task] display = \"pursuit\"`` "
                   f"only){_NOISE_BOUND}.", _param("V_x")),
        "V_a": Key("float", 1e-2, "m/s^2 sqrt(s)", f"Otolith noise intensity (driving){_NOISE_BOUND}.", _param("V_a")),
        "W": Key("float", 1e-3, "rad sqrt(s)", f"Motor (process) noise intensity on the control{_NOISE_BOUND}.",
                 _param("W")),
        "tau_vi": Key("float", 0.2, "s", f"Visual delay (>= one model step; {_DELAY_BOUND}).", non_negative),
        "tau_ve": Key("float", 0.1, "s", f"Vestibular delay (>= one model step; {_DELAY_BOUND}).", non_negative),
        "omega_nm": Key("float", 10.0, "rad/s", "Neuromuscular natural frequency, Eq. (4) "
                        f"(<= {MAX_OMEGA_NM:g} rad/s, our bound: 25 times the identification's 40).", _param("omega_nm")),
        "zeta_nm": Key("float", 0.3, "-", "Neuromuscular damping, Eq. (4) (<= 50, our bound: 25 times the "
                       "identification's 2).", _param("zeta_nm")),
    },
    "driver.vehicle": {
        "m": Key("float", 1573.0, "kg", "Mass.", positive),
        "Iz": Key("float", 2873.0, "kg m^2", "Yaw inertia.", positive),
        "a": Key("float", 1.1, "m", "CG to front axle.", positive),
        "b": Key("float", 1.58, "m", "CG to rear axle.", positive),
        "C_alpha_f": Key("float", 160000.0, "N/rad", "Front axle cornering stiffness.", positive),
        "C_alpha_r": Key("float", 160000.0, "N/rad", "Rear axle cornering stiffness.", positive),
        "U": Key("float", 20.0, "m/s", "Forward speed.", positive),
        "steering_ratio": Key("float", 16.0, "-", "Steering-wheel to road-wheel ratio.", positive),
        "l_w": Key("float", 0.5, "m", "Lateral-force point ahead of the CG.", None),
    },
    "driver.plant": {
        "num": Key("list[float]", [], "", "Numerator of ``Hc(s)``, descending powers of s."),
        "den": Key("list[float]", [], "", "Denominator of ``Hc(s)``, descending powers of s."),
    },
    "task": {k: v for kind in TASKS.values() for k, v in kind.keys.items()},
    **{f"task.{name}": dict(keys) for kind in TASKS.values() for name, (_, keys) in kind.sections.items()},
    "speed": {
        "target": Key("float", 0.0, "m/s", "Target speed (80 km/h = 22.22 m/s); 0 = follow "
                      "``profile_speed``.", non_negative),
        "profile_x": Key("list[float]", [], "m", "Speed profile over distance: increasing positions "
                         "(linear in between, held beyond the ends)."),
        "profile_speed": Key("list[float]", [], "m/s", "Target speeds at ``profile_x``."),
        "output": Key("str", "acceleration", "", "What the keeper drives: ``acceleration`` (output "
                      "``a_x`` [m/s^2], an acceleration demand) or ``pedals`` (outputs ``throttle`` and "
                      "``brake`` in 0..1, full travel = ``max_acceleration`` / ``max_deceleration``).",
                      choices=("acceleration", "pedals")),
        "reaction_time": Key("float", 2.0 / 3.0, "s", "Delay of the perceived speed (Gipps 1981: 2/3 s).",
                             non_negative),
        "max_acceleration": Key("float", 1.7, "m/s^2", "Largest acceleration demanded (Gipps 1981's mean "
                                "a_n).", positive),
        "max_deceleration": Key("float", 3.4, "m/s^2", "Largest deceleration demanded (Gipps 1981: "
                                "b_n = -2 a_n).", positive),
        "k_p": Key("float", 0.5, "1/s", "Proportional gain on the speed error (our choice).", positive),
        "k_i": Key("float", 0.1, "1/s^2", "Integral gain (our choice): no steady-state error against "
                   "drag.", non_negative),
        "smoothing": Key("float", 0.3, "s", "Time constant of the foot's first-order lag (our choice).",
                         non_negative),
    },
    "run": {
        "duration": Key("float", REQUIRED, "s", "Simulated time.", positive),
        "step": Key("float", 0.0, "s", "Communication step h; 0 = the driver's ``dt``.", non_negative),
        "seed": Key("int", 0, "-", "Seed of every random stream (driver noise, gusts).", _seed_range),
        "noise": Key("bool", True, "", "Driver measurement and motor noise on/off (off: deterministic)."),
        "analysis_window": Key("float", 0.0, "s", "Summary statistics over the last this many seconds "
                               "(0 = the whole run).", non_negative),
        "step_timeout": Key("float", 5.0, "s", "Wall-time limit of one step (every FMU call of it) in a "
                            "supervised run: an FMU that makes no progress for this long is stopped and "
                            "the run ends as hung, keeping the completed rows.", positive),
        "reference_file": Key("str", "", "", "CSV (header ``time,<name>``) of a measured or reconstructed "
                              "control signal; the summary reports the VAF of the driver's control "
                              "against it (Eq. (8) of the paper)."),
    },
    "output": {
        "dir": Key("str", "runs/{stem}", "", "Output directory (relative to the working directory; "
                   "``{stem}`` = scenario file name without suffix)."),
        "signals": Key("list[str]", [], "", "Signals to record, ``component.variable``; empty = all "
                       "exchanged signals and the driver's internals."),
        "rerun": Key("bool", True, "", "Write the rerun recording ``run.rrd``."),
        "chunk": Key("int", 500, "steps", "Rows per block sent to the sinks.", positive),
    },
}


def _type_ok(kind: str, v: Any) -> bool:
    if kind == "float":
        return isinstance(v, (int, float)) and not isinstance(v, bool)
    if kind == "int":
        return isinstance(v, int) and not isinstance(v, bool)
    if kind == "bool":
        return isinstance(v, bool)
    if kind == "str":
        return isinstance(v, str)
    if kind == "table":
        return isinstance(v, dict)
    if kind == "list[float]":
        return isinstance(v, list) and all(_type_ok("float", x) for x in v)
    if kind == "list[str]":
        return isinstance(v, list) and all(isinstance(x, str) for x in v)
    raise AssertionError(kind)


_KIND_TEXT = {"float": "a number", "int": "an integer", "bool": "true or false", "str": "a string",
              "table": "a table", "list[float]": "a list of numbers", "list[str]": "a list of strings"}


def check_table(file, section: str, table: dict, schema: dict[str, Key]) -> dict[str, Any]:
    """Validate ``table`` against ``schema``; return it with defaults filled in."""
    out: dict[str, Any] = {}
    for key in table:
        if key not in schema:
            if section == "scenario":
                raise ScenarioError(file, "", f"unknown section or key '{key}'"
                                    f"{did_you_mean(key, TOP_LEVEL)}; expected: {', '.join(TOP_LEVEL)}")
            raise ScenarioError(file, section, f"unknown key '{key}'{did_you_mean(key, schema)}; "
                                f"expected one of: {', '.join(schema)}")
    for key, spec in schema.items():
        full = f"{section}.{key}" if section != "scenario" else key
        if key not in table:
            if spec.default is REQUIRED:
                raise ScenarioError(file, full, f"missing; expected {_KIND_TEXT[spec.kind]}"
                                    f"{' in ' + spec.unit if spec.unit and spec.unit != '-' else ''}: "
                                    f"{spec.doc}")
            out[key] = spec.default
            continue
        v = table[key]
        if not _type_ok(spec.kind, v):
            raise ScenarioError(file, full, f"expected {_KIND_TEXT[spec.kind]}, got "
                                f"{type(v).__name__} {v!r}")
        if spec.kind == "float":
            v = float(v)
            if not math.isfinite(v):
                raise ScenarioError(file, full, f"expected a finite number, got {v!r}")
        if spec.choices and v not in spec.choices:
            raise ScenarioError(file, full, f"expected one of {', '.join(map(repr, spec.choices))}, "
                                f"got {v!r}{did_you_mean(v, spec.choices)}")
        if spec.check is not None and spec.kind in ("float", "int"):
            problem = spec.check(v)
            if problem:
                raise ScenarioError(file, full, f"out of range: expected {problem}"
                                    f"{' ' + spec.unit if spec.unit and spec.unit != '-' else ''}, got {v!r}")
        out[key] = v
    return out


def schema_markdown() -> str:
    """The reference page ``docs/scenario.md``, generated from :data:`SCHEMA`."""
    lines = ["# Scenario file reference", "",
             "A scenario is a TOML file (read with `tomllib`). This page is generated from",
             "`fmu_driver/scenario_schema.py` (`python -m fmu_driver.scenario_schema > docs/scenario.md`);",
             "a test keeps the two identical. Units are SI; `-` means dimensionless. Unknown keys,",
             "wrong types, missing required keys and out-of-range values are errors naming the file",
             "and the key (`fmu-driver validate FILE` checks a file without running it).", ""]
    for section, keys in SCHEMA.items():
        title = "Top level" if section == "scenario" else f"`[{section}]`"
        lines += [f"## {title}", "", SECTIONS[section].replace("``", "`"), ""]
        lines += ["| key | type | unit | default | meaning |", "|---|---|---|---|---|"]
        for key, spec in keys.items():
            default = "*required*" if spec.default is REQUIRED else f"`{_toml(spec.default)}`"
            meaning = spec.doc.replace("``", "`")
            if spec.choices:
                meaning += " One of " + ", ".join(f"`{c}`" for c in spec.choices) + "."
            lines.append(f"| `{key}` | {spec.kind} | {spec.unit or ''} | {default} | {meaning} |")
        lines.append("")
    lines += ["## `[vehicle.start]` and `[fmus.<name>.start]`", "", SECTIONS["vehicle.start"].replace("``", "`"), "",
              "## `[fmus.<name>]`", "", SECTIONS["fmus"].replace("``", "`"), "",
              "## `[connections]`", "", SECTIONS["connections"].replace("``", "`"), "",
              "Default connections (bundled FMUs):", "",
              *(("- " if i == 0 else "") + line for kind in TASKS.values()
                for i, line in enumerate(kind.defaults_doc)), ""]
    return "\n".join(lines)


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, dict):
        return "{}"
    return repr(v).replace("'", '"')


if __name__ == "__main__":  # pragma: no cover
    print(schema_markdown(), end="")
