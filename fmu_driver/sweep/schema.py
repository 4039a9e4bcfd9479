"""The sweep-file schema: every key with its type, default and meaning, in one table.

:func:`load_sweep` validates a sweep file against :data:`SCHEMA` (and the distributions of
:data:`fmu_driver.sweep.distributions.DISTRIBUTIONS`, the metric names of
:data:`fmu_driver.sweep.metrics.METRICS`, the scenario keys of :mod:`fmu_driver.sweep.keys`);
the key reference of ``docs/sweep.md`` is generated from the same tables
(:func:`sweep_markdown`, ``python -m fmu_driver.sweep.schema``) and a test keeps the two
identical. Errors are :class:`fmu_driver.errors.ScenarioError`: one line naming the sweep file
and the key. The values each point gives a scenario are checked by the scenario loader when
the sweep is expanded (:mod:`fmu_driver.sweep.expand`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..bundled import names as bundled_names, scenarios_dir
from ..limits import check_sweep
from ..scenario.load import check_output_dir, read_toml as read_scenario_toml
from ..errors import ScenarioError, did_you_mean
from ..schema_key import REQUIRED, Key, non_negative
from ..scenario_schema import check_table
from .distributions import DISTRIBUTIONS
from .keys import unknown_key_message
from .metrics import METRICS

SECTIONS: dict[str, str] = {
    "sweep": "Top-level keys.",
    "grid": "The Cartesian product of these lists: ``\"<scenario key>\" = [v1, v2, ...]``, keys as "
            "dotted paths of ``docs/scenario.md`` (``driver.params.tau_vi``, ``vehicle.start.mu``, "
            "``run.seed``, ``task.preview_time``, ``connections.\"vehicle.delta\"``). The last key "
            "varies fastest.",
    "zip": "Lists taken together (the i-th values of every list form one point), all of one "
           "length; combined with every grid point.",
    "random": "Monte-Carlo draws, combined with every grid and zip point: ``n`` and ``seed`` "
              "below, and ``\"<scenario key>\" = { dist = \"...\", <parameters> }`` (the "
              "distributions below).",
    "output": "What is written (``summary.parquet``, one JSON per completed run under ``runs/``, "
              "traces under ``traces/``).",
    "run": "Where the runs execute.",
}

SCHEMA: dict[str, dict[str, Key]] = {
    "sweep": {
        "base": Key("str", REQUIRED, "", "The scenario every run starts from: a file (relative to "
                    "the sweep file) or the name of a bundled scenario (``fmu-driver scenarios list``)."),
        "title": Key("str", "", "", "One-line description, shown with the summary table."),
    },
    "random": {
        "n": Key("int", 0, "-", "Draws per grid and zip point (> 0 when any key is drawn).", non_negative),
        "seed": Key("int", 0, "-", "Seed of the draws (numpy PCG64); the same file gives the same "
                    "draws on any machine.", non_negative),
    },
    "output": {
        "dir": Key("str", "sweeps/{stem}", "", "Output folder, relative to the working directory "
                   "(``{stem}`` = the sweep file's name without suffix)."),
        "traces": Key("bool", False, "", "Also keep each run's signals as ``traces/<run id>.parquet``."),
        "metrics": Key("list[str]", [], "", "Metrics shown in the summary table at the end (all of "
                       "them are columns of ``summary.parquet``); empty = every metric some run "
                       "reports. Names: see *Metrics* below."),
    },
    "run": {
        "workers": Key("int", 0, "-", "Local worker processes (0 = one per CPU); ``--workers`` wins.",
                       non_negative),
        "scheduler": Key("str", "", "", "Address of a Dask distributed scheduler "
                         "(``tcp://host:8786``); empty = the local pool; ``--scheduler`` wins."),
        "supervised": Key("bool", False, "", "Run each scenario supervised, as ``fmu-driver run`` "
                          "does (its own process, ``[run] step_timeout`` applies): stops a hanging "
                          "FMU but costs a process start per run. Off: the run executes in the "
                          "worker process, and a worker that dies is replaced and its run retried."),
        "retries": Key("int", 1, "-", "How often a run whose worker died is tried again before it "
                       "is recorded as failed (local pool: alone in a process of its own; cluster: "
                       "after the scheduler gave up on it, ``KilledWorker``).", non_negative),
    },
}

#: Top-level names of a sweep file.
TOP_LEVEL = ("base", "title", "grid", "zip", "random", "output", "run")


@dataclass
class SweepFile:
    """A validated sweep file (see ``docs/sweep.md``)."""

    file: Path
    base: Path
    base_doc: dict[str, Any]
    title: str
    grid: dict[str, list]
    zip: dict[str, list]
    random: dict[str, dict[str, Any]]  # key -> {"dist": name, **params}
    n: int
    seed: int
    output: dict[str, Any]
    run: dict[str, Any]

    @property
    def keys(self) -> list[str]:
        """The swept scenario keys, grid then zip then random, in file order."""
        return [*self.grid, *self.zip, *self.random]

    def out_dir(self, override: str | Path | None = None) -> Path:
        """``override``, else ``[output] dir`` with ``{stem}`` = the sweep file's stem."""
        return Path(override) if override is not None else Path(self.output["dir"].replace("{stem}", self.file.stem))


def is_sweep(doc: dict[str, Any]) -> bool:
    """A parsed TOML document is a sweep file when it has a top-level ``base`` key."""
    return "base" in doc


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file as the scenario loader does (:func:`fmu_driver.scenario.load.read_toml`:
    a device refused unread, a UTF-8 byte-order mark dropped); errors are one line naming it.

    Raises
    ------
    ScenarioError
        No such file, not a regular file, not text, not TOML.
    """
    return read_scenario_toml(Path(path), "TOML")


def load_sweep(path: str | Path) -> SweepFile:
    """Read and validate a sweep file and its base scenario's document.

    Parameters
    ----------
    path
        The sweep ``.toml``.

    Returns
    -------
    SweepFile

    Raises
    ------
    ScenarioError
        One line naming the file and key: an unknown section, key, scenario key, distribution,
        parameter or metric; a wrong type; lists of a ``[zip]`` of different lengths; an empty
        list; ``[random]`` keys with ``n = 0``; no base; an empty sweep.
    """
    file = Path(path)
    doc = read_toml(file)
    return from_dict(doc, file)


def from_dict(doc: dict[str, Any], file: str | Path = "<sweep>") -> SweepFile:
    """Validate a parsed sweep document (see :func:`load_sweep`); ``base`` is found from ``file``'s folder."""
    file = Path(file)
    for key in doc:
        if key not in TOP_LEVEL:
            raise ScenarioError(file, "", f"unknown section or key '{key}'{did_you_mean(key, TOP_LEVEL)}; "
                                f"expected: {', '.join(TOP_LEVEL)}")
    for sec in ("grid", "zip", "random", "output", "run"):
        if sec in doc and not isinstance(doc[sec], dict):
            raise ScenarioError(file, sec, f"expected a table [{sec}], got {type(doc[sec]).__name__}")
    top = {k: v for k, v in doc.items() if k in SCHEMA["sweep"]}
    for key, spec in SCHEMA["sweep"].items():  # top level: keys named without a section
        if key not in top and spec.default is REQUIRED:
            raise ScenarioError(file, key, f"missing; expected a string: {spec.doc}")
        if key in top and not isinstance(top[key], str):
            raise ScenarioError(file, key, f"expected a string, got {type(top[key]).__name__} {top[key]!r}")
    base = _base_file(file, top["base"])
    grid = _lists(file, "grid", doc.get("grid", {}))
    zipped = _lists(file, "zip", doc.get("zip", {}))
    lengths = {k: len(v) for k, v in zipped.items()}
    if len(set(lengths.values())) > 1:
        first = next(iter(lengths))
        for k, n in lengths.items():
            if n != lengths[first]:
                raise ScenarioError(file, f'zip."{k}"', f"expected {lengths[first]} values (as many as "
                                    f"\"{first}\"), got {n}")
    rnd_table = dict(doc.get("random", {}))
    fixed = {k: rnd_table.pop(k) for k in list(rnd_table) if k in SCHEMA["random"]}
    rnd = check_table(file, "random", fixed, SCHEMA["random"])
    draws = {k: _distribution(file, k, v) for k, v in rnd_table.items()}
    if draws and rnd["n"] == 0:
        raise ScenarioError(file, "random.n", f"missing; expected the number of draws (> 0) for "
                            f"{', '.join(repr(k) for k in draws)}")
    for section, keys in (("grid", grid), ("zip", zipped), ("random", draws)):
        for k in keys:
            others = [s for s, ks in (("grid", grid), ("zip", zipped), ("random", draws)) if k in ks and s != section]
            if others:
                raise ScenarioError(file, f'{section}."{k}"', f"also swept in [{others[0]}]; give each key once")
    if not grid and not zipped and not draws:
        raise ScenarioError(file, "", "empty sweep: expected [grid], [zip] or [random] keys "
                            "(\"driver.params.tau_vi\" = [0.1, 0.2], ...)")
    output = check_table(file, "output", doc.get("output", {}), SCHEMA["output"])
    check_output_dir(file, output["dir"])
    for m in output["metrics"]:
        if m not in METRICS:
            raise ScenarioError(file, "output.metrics", f"unknown metric '{m}'{did_you_mean(m, METRICS)}; "
                                f"expected some of: {', '.join(METRICS)}")
    run = check_table(file, "run", doc.get("run", {}), SCHEMA["run"])
    base_doc = read_toml(base)
    if is_sweep(base_doc):
        raise ScenarioError(file, "base", f"{top['base']!r} is a sweep file itself (it has a 'base' key); "
                            "expected a scenario file")
    sw = SweepFile(file, base, base_doc, top.get("title", ""), grid, zipped, draws,
                   rnd["n"] if draws else 1, rnd["seed"], output, run)
    check_sweep(sw)  # the number of runs, before any is resolved
    return sw


def _base_file(file: Path, base: str) -> Path:
    """``base`` relative to the sweep file, else a bundled scenario's name."""
    p = Path(base)
    if not p.is_absolute():
        p = file.parent / p
    if p.is_file():
        return p
    stem = base[:-5] if base.endswith(".toml") else base
    if stem in bundled_names():
        return scenarios_dir() / f"{stem}.toml"
    raise ScenarioError(file, "base", f"{base!r}: no such file (relative to {file.parent}/), nor a "
                        f"bundled scenario{did_you_mean(stem, bundled_names())}")


def _lists(file: Path, section: str, table: dict) -> dict[str, list]:
    """``[grid]`` / ``[zip]``: known scenario keys, each with a non-empty list."""
    out = {}
    for key, values in table.items():
        where = f'{section}."{key}"'
        problem = unknown_key_message(key)
        if problem:
            raise ScenarioError(file, where, problem)
        if not isinstance(values, list):
            raise ScenarioError(file, where, f"expected a list of values, got {type(values).__name__} {values!r}")
        if not values:
            raise ScenarioError(file, where, "empty list; expected at least one value")
        out[key] = values
    return out


def _distribution(file: Path, key: str, spec: Any) -> dict[str, Any]:
    """One ``[random]`` entry: a known key and ``{ dist = ..., <its parameters> }``."""
    where = f'random."{key}"'
    problem = unknown_key_message(key)
    if problem:
        raise ScenarioError(file, where, problem)
    if not isinstance(spec, dict) or "dist" not in spec:
        raise ScenarioError(file, where, f"expected {{ dist = \"...\", ... }} with dist one of "
                            f"{', '.join(DISTRIBUTIONS)}, got {spec!r}")
    name = spec["dist"]
    if name not in DISTRIBUTIONS:
        raise ScenarioError(file, f"{where}.dist", f"unknown distribution {name!r}"
                            f"{did_you_mean(name, DISTRIBUTIONS)}; expected one of {', '.join(DISTRIBUTIONS)}")
    d = DISTRIBUTIONS[name]
    params = {k: v for k, v in spec.items() if k != "dist"}
    for k in params:
        if k not in d.params:
            raise ScenarioError(file, f"{where}.{k}", f"unknown parameter of {name}{did_you_mean(k, d.params)}; "
                                f"expected {', '.join(d.params)}")
    for k, p in d.params.items():
        if k not in params:
            raise ScenarioError(file, f"{where}.{k}", f"missing; {name} needs {', '.join(d.params)}")
        v = params[k]
        ok = (isinstance(v, list) if p.kind == "list" else
              isinstance(v, int) and not isinstance(v, bool) if p.kind == "int" else
              isinstance(v, (int, float)) and not isinstance(v, bool) and v == v and abs(v) != float("inf"))
        if not ok:
            raise ScenarioError(file, f"{where}.{k}", f"expected {_KIND[p.kind]}, got {v!r}")
        if p.check is not None and p.check(v):
            raise ScenarioError(file, f"{where}.{k}", f"out of range: expected {p.check(v)}, got {v!r}")
    joint = d.check(**params)
    if joint:
        raise ScenarioError(file, where, f"{name}: expected {joint}")
    return {"dist": name, **{k: float(v) if p.kind == "float" else v for (k, p), v in
                             zip(d.params.items(), (params[k] for k in d.params))}}


_KIND = {"float": "a finite number", "int": "an integer", "list": "a list"}


def sweep_markdown() -> str:
    """The key reference of ``docs/sweep.md`` (between its ``generated`` markers), from the tables."""
    lines = ["## Key reference", "",
             "Generated from `fmu_driver/sweep/schema.py` (`python -m fmu_driver.sweep.schema`); a test",
             "keeps this section and the code identical.", ""]
    for section, keys in SCHEMA.items():
        title = "Top level" if section == "sweep" else f"`[{section}]`"
        if section == "random":
            lines += _section("`[grid]`", SECTIONS["grid"], {}) + _section("`[zip]`", SECTIONS["zip"], {})
        lines += _section(title, SECTIONS[section], keys)
    lines += ["### Distributions", "", "| dist | parameters | meaning |", "|---|---|---|"]
    for name, d in DISTRIBUTIONS.items():
        params = ", ".join(f"`{k}` ({p.kind}{': ' + p.doc.rstrip('.') if p.doc else ''})" for k, p in d.params.items())
        lines.append(f"| `{name}` | {params} | {d.doc.replace('``', '`')} |")
    lines += ["", "### Metrics", "",
              "Columns of `summary.parquet` (NaN where a run's task does not report one), and the names",
              "`[output] metrics` may list:", "",
              "| metric | unit | run summary entry | meaning |", "|---|---|---|---|"]
    for name, m in METRICS.items():
        lines.append(f"| `{name}` | {m.unit} | `{m.summary_key}` | {m.doc.replace('``', '`')} |")
    lines.append("")
    return "\n".join(lines)


def _section(title: str, doc: str, keys: dict[str, Key]) -> list[str]:
    lines = [f"### {title}", "", doc.replace("``", "`"), ""]
    if keys:
        lines += ["| key | type | default | meaning |", "|---|---|---|---|"]
        for key, spec in keys.items():
            default = "*required*" if spec.default is REQUIRED else f"`{_toml(spec.default)}`"
            lines.append(f"| `{key}` | {spec.kind} | {default} | {spec.doc.replace('``', '`')} |")
        lines.append("")
    return lines


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    return repr(v).replace("'", '"')


if __name__ == "__main__":  # pragma: no cover
    print(sweep_markdown(), end="")
