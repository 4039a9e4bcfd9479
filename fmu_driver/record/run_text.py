"""The *run* document of a recording (``/meta``, markdown): what ran, how it went, what was recorded.

Title; status and scenario file; the run summary when there is one (the figures the CLI prints,
each with its unit, and the pass/fail of the manoeuvre for a yes/no figure such as
``inside_lanes``); the run's settings and the driver's parameters with their units and meanings
(from the scenario schema, :data:`fmu_driver.scenario_schema.SCHEMA`); the software versions once;
the signal table.
"""

from __future__ import annotations

import functools
import re
from typing import Any, Mapping, Sequence

import numpy as np

from .layout import group_of
from .sink import RunInfo, Signal, software_versions

#: summary key suffix -> unit
_SUFFIX_UNITS = {"rad": "rad", "m": "m", "percent": "%", "s": "s"}
#: summary keys the document shows elsewhere (or not at all)
_SUMMARY_SKIP = ("scenario", "title", "status", "outcome", "outputs")
#: summary figures about the run rather than the task (listed last)
_RUN_FIGURES = ("steps", "simulated_time_s", "analysis_window_s", "wall_time_s")
#: what a yes/no summary figure checks (the pass/fail line)
_VERDICTS = {"inside_lanes": "the car's footprint inside the lanes all the way (ISO 3888-1)"}
#: metadata keys shown in the header (not again as settings)
_HEADER_KEYS = ("scenario", "title")


def metadata_markdown(info: RunInfo, signals: Sequence[Signal], status: str,
                      summary: Mapping[str, Any] | None = None, body: str | None = None) -> str:
    """The ``/meta`` document (see the module doc).

    Parameters
    ----------
    info
        The run's metadata.
    signals
        The recorded (and derived) signals.
    status
        ``"running"``, ``"ok"`` or the one-line reason the run stopped.
    summary
        The run summary (:func:`fmu_driver.scenario.summarize`), once known.
    body
        :func:`document_body` of ``info`` and ``signals`` when already made (the part that does
        not change during a run).

    Returns
    -------
    str
    """
    lines = [f"# {info.title or 'fmu-driver run'}", ""]
    lines += [f"- **status:** {status}", f"- **scenario file:** `{info.scenario_file or '-'}`", ""]
    if summary:
        lines += summary_lines(summary)
    return "\n".join(lines) + "\n" + (document_body(info, signals) if body is None else body)


def document_body(info: RunInfo, signals: Sequence[Signal]) -> str:
    """The settings, parameters, versions and signal table of the ``/meta`` document."""
    lines: list[str] = []
    versions = dict(software_versions())
    settings: dict[str, Any] = {}
    tables: list[str] = []
    for key, value in info.metadata.items():
        if key in _HEADER_KEYS:
            continue
        if key == "versions" and isinstance(value, dict):
            versions.update({str(k): str(v) for k, v in value.items()})
        elif key == "params" and isinstance(value, dict):
            tables += _table("driver parameters", value, "driver.params")
        elif isinstance(value, dict):
            tables += _table(str(key), value, "")
        else:
            settings[key] = value
    if settings:
        lines += ["## run settings", ""]
        for key, value in settings.items():
            unit, meaning = _doc("*", str(key))
            lines.append(f"- **{key}:** {_md_value(value)}{' ' + unit if unit else ''}"
                         f"{' -- ' + meaning if meaning else ''}")
        lines.append("")
    lines += tables
    lines += ["## versions", "", ", ".join(f"{k} {v}" for k, v in versions.items()), ""]
    lines += ["## signals", "", "| path | unit | group | description |", "|---|---|---|---|"]
    lines += [f"| `{s.path}` | {s.unit} | {group_of(s)} | {s.description} |" for s in signals]
    return "\n".join(lines) + "\n"


def summary_lines(summary: Mapping[str, Any]) -> list[str]:
    """The ``## summary`` section: a pass/fail line per yes/no figure, then figure | value | unit."""
    lines = ["## summary", ""]
    rows = []
    window = summary.get("analysis_window_s")
    for key, value in summary.items():
        if key in _SUMMARY_SKIP:
            continue
        if isinstance(value, bool):
            what = _VERDICTS.get(key, key.replace("_", " "))
            lines.append(f"**{'PASS' if value else 'FAIL'}**: {what}")
            continue
        head, _, suffix = key.rpartition("_")
        unit = _SUFFIX_UNITS.get(suffix, "")
        label = (head if unit else key).replace("_", " ")
        if head.startswith("rms") and window:
            label += f" (last {window:g} s)"
        rows.append((key in _RUN_FIGURES, f"| {label} | {_md_value(_round(value))} | {unit} |"))
    if len(lines) > 2:
        lines.append("")
    rows.sort(key=lambda r: r[0])  # the task's figures first, then steps and times
    return lines + ["| figure | value | unit |", "|---|---|---|", *(r for _, r in rows), ""]


@functools.lru_cache(maxsize=1)
def _schema() -> dict[str, Any]:
    from ..scenario_schema import SCHEMA  # the units and meanings of every scenario key

    return SCHEMA


def _doc(section: str, key: str) -> tuple[str, str]:
    """(unit, meaning) of ``key`` in schema ``section`` (``"*"``: the first section that has it)."""
    schema = _schema()
    sections = [s for s in schema if isinstance(schema[s], dict)] if section == "*" else [section]
    for s in sections:
        k = schema.get(s, {}).get(key)
        if k is not None and hasattr(k, "doc"):
            # the first sentence: a full stop before a capital (not "et al. 2009a")
            first = re.split(r"\.\s+(?=[A-Z`])", k.doc.replace("``", "`"))[0]
            return ("" if k.unit == "-" else k.unit), first.rstrip(".")
    return "", ""


def _table(title: str, values: Mapping[str, Any], section: str) -> list[str]:
    if not section:
        rows = [f"| `{k}` | {_md_value(v)} |" for k, v in values.items()]
        return [f"## {title}", "", "| key | value |", "|---|---|", *rows, ""]
    rows = []
    for k, v in values.items():
        unit, meaning = _doc(section, str(k))
        rows.append(f"| `{k}` | {_md_value(v)} | {unit} | {_md_value(meaning)} |")
    return [f"## {title}", "", "| key | value | unit | meaning |", "|---|---|---|---|", *rows, ""]


def _round(value: Any) -> Any:
    return float(f"{value:.6g}") if isinstance(value, float) else value


def _md_value(value: Any) -> str:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    return str(value).replace("|", "\\|").replace("\n", " ")
