"""``--system out.fmu``: the whole loop as one container FMU (fmpy's ``container_fmu``, native binary).

fmpy 0.3.32's container (``fmpy.container_fmu``: a Rust ``container_fmu`` library for
x86_64 Linux/Windows/macOS, no Python at run time) holds the component FMUs under
``resources/<file stem>/``, connects variables 1:1 and, at each ``doStep``, transfers its
connections in the order they are listed (get the source, set the target) and then steps every
component in order. With the links of :func:`.system.system_parts` (the master's Gauss-Seidel
order) that is the master's step; ``tests/test_export_system.py`` checks it against the run.

Container variables:

* outputs: the run's exchanged signals under their run names (``task.f_t``, ``vehicle.theta``,
  ``driver.u``: ``component.variable``, as in ``results.parquet``), each mapped to its
  component's variable;
* parameters: the run's parameter values of the components (``driver.seed``,
  ``driver.noise``, ``task.F_w/seed``, the scenario's FMU start values), start = the run's.

fmpy 0.3.32 quirks handled here: the Rust container knows the variable type ``Float64`` (also in
FMI 2, where fmpy's writer puts ``Real`` into ``container.json``'s connections), and it keeps value
reference 0 for time: variable ``i`` of ``container.json`` has value reference ``i + 1`` (fmpy's
writer numbers them from 0).

Start-up (issue 14: the whole loop within 2x of one pass-through FMU, ``fmpy.simulate_fmu`` end
to end, ``benchmarks/bench_export.py --system``). A host extracts the FMU and the container's
``fmi2Instantiate`` reads ``container.json`` and loads every component's binary; fmpy's writer
(``create_container_fmu``) makes both dearer than they need be, so the archive is rewritten
(:func:`_finish`):

* container binaries only for the platforms every component has a binary for
  (:func:`container_platforms`; the container loads the components' binaries and can run nowhere
  else): for the bundled loop, built here, x86_64 Linux (fmpy ships 3.7 MB for four platforms);
* the components without their ``sources/`` (the container builds nothing; the component FMUs
  that ``fmu-driver export`` writes carry their sources);
* shared libraries stored, not deflated (extracting is then a copy);
* ``container.json`` without white space: the Rust container reads it one byte per ``read``
  system call (``serde_json::from_reader`` on an unbuffered file, seen with ``strace``);
* fmpy's stray ``Container.zip`` (its archive of the folder, written into the folder) dropped.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import zipfile
from pathlib import Path

from ..errors import ExportError
from ..outputs import atomic_output
from .system import SystemParts, write_system

#: the container's FMI version (its components may be FMI 2 or 3)
FMI_VERSION = "2.0"


def _type(variable) -> str:
    return {"Real": "Real", "Float64": "Real", "Integer": "Integer", "Int32": "Integer",
            "Boolean": "Boolean"}.get(variable.type, variable.type)


def configuration(parts: SystemParts):
    """fmpy's container :class:`~fmpy.container_fmu.config.Configuration` of ``parts``.

    Parameters
    ----------
    parts : SystemParts
        From :func:`.system.system_parts`.

    Returns
    -------
    fmpy.container_fmu.config.Configuration

    Raises
    ------
    ExportError
        A linked or recorded variable the component FMU does not have, or an FMU without
        co-simulation.
    """
    from fmpy.container_fmu.config import Component, Configuration, Connection
    from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable, Unit, Unknown

    from ..fmi import open_description

    comps, variables = {}, {}
    for c in parts.components:
        md = open_description(c.fmu, require_binary=False).md
        if md.coSimulation is None:
            raise ExportError(f"component {c.name!r} ({c.fmu.name}): no co-simulation interface; the "
                              "container steps its components")
        comps[c.name] = Component(name=c.name, filename=c.fmu, modelDescription=md)
        variables[c.name] = {v.name: v for v in md.modelVariables}

    def var(comp: str, name: str):
        try:
            return variables[comp][name]
        except KeyError:
            raise ExportError(f"{comp}.{name}: the component's FMU has no such variable") from None

    connections = [Connection(startElement=comps[l.source[0]], startConnectors=[var(*l.source)],
                              endElement=comps[l.target[0]], endConnectors=[var(*l.target)])
                   for l in parts.links]
    mappings, outputs = {}, []
    for name in parts.signals:
        comp, _, v = name.partition(".")
        src = var(comp, v)
        mv = ModelVariable(name=name, type=_type(src), causality="output", variability="continuous",
                           initial="calculated", description=src.description, unit=src.unit)
        mappings[mv] = [(comps[comp], src)]
        outputs.append(mv)
    for c in parts.components:
        for pname, value in c.parameters.items():
            src = var(c.name, pname)
            kind = _type(src)
            start = repr(float(value)) if kind == "Real" else str(int(value))
            if kind == "Boolean":
                start = "true" if value else "false"
            causality = "parameter" if src.causality == "parameter" else "input"
            mv = ModelVariable(name=f"{c.name}.{pname}", type=kind, causality=causality,
                               variability="fixed" if causality == "parameter" else "continuous",
                               start=start, description=src.description, unit=src.unit)
            mappings[mv] = [(comps[c.name], src)]
    md = ModelDescription(
        fmiVersion=FMI_VERSION, modelName=parts.name, instantiationToken="{" + f"fmu-driver-{parts.name}" + "}",
        description=f"fmu-driver scenario {parts.name}: {', '.join(c.name for c in parts.components)} "
                    f"as one co-simulation FMU (step {parts.step:g} s)",
        generationTool="fmu-driver export --system (fmpy container_fmu)",
        defaultExperiment=DefaultExperiment(startTime="0.0", stopTime=repr(parts.duration),
                                            stepSize=repr(parts.step)),
        coSimulation=CoSimulation(modelIdentifier="container_fmu", fixedInternalStepSize=parts.step,
                                  canHandleVariableCommunicationStepSize=True),
        modelVariables=list(mappings))
    md.unitDefinitions = [Unit(name=u) for u in sorted({v.unit for v in mappings if v.unit})]
    md.outputs = [Unknown(variable=v) for v in outputs]
    md.initialUnknowns = [Unknown(variable=v) for v in outputs]
    return Configuration(parallelDoStep=False, modelDescription=md, components=list(comps.values()),
                         connections=connections, variableMappings=mappings)


#: a component's platform folder -> the container's FMI 2 platform folder holding a binary for it
#: (fmpy 0.3.32 ships x86_64 container binaries; its FMI 2 ``darwin64`` one is the x86_64 build)
PLATFORMS = {"linux64": "linux64", "win64": "win64", "darwin64": "darwin64",
             "x86_64-linux": "linux64", "x86_64-windows": "win64", "x86_64-darwin": "darwin64"}
_LIBRARIES = (".so", ".dll", ".dylib")


def _platforms(fmu: Path) -> set[str]:
    """The container platforms (:data:`PLATFORMS`) an FMU has a binary for."""
    with zipfile.ZipFile(fmu) as z:
        parts = [n.split("/") for n in z.namelist() if n.startswith("binaries/") and n.endswith(_LIBRARIES)]
    return {PLATFORMS[p[1]] for p in parts if len(p) > 2 and p[1] in PLATFORMS}


def container_platforms(parts: SystemParts) -> list[str]:
    """The platforms on which every component of ``parts`` has a binary (the container's).

    Raises
    ------
    ExportError
        No platform has a binary of every component.
    """
    have = {c.name: _platforms(c.fmu) for c in parts.components}
    common = set.intersection(*have.values()) if have else set()
    if not common:
        raise ExportError("no platform has a binary of every component (" + "; ".join(
            f"{n}: {', '.join(sorted(p)) or 'none'}" for n, p in have.items()) + "): the container could run nowhere")
    return sorted(common)


def _finish(fmu: Path, platforms: list[str]) -> None:
    """Rewrite fmpy's container FMU into the one written (module docstring, "Start-up").

    fmpy 0.3.32 fixes: connection type ``Float64`` in ``container.json``; value references from 1.
    Start-up: only the container binaries of ``platforms``; no component ``sources/`` (the
    container's binary loads the components' binaries, it builds nothing); a stray
    ``Container.zip`` (fmpy's archive of its own folder) dropped; ``container.json`` without
    white space; shared libraries stored, not deflated.
    """
    from lxml import etree

    keep = tuple(f"binaries/{p}/" for p in platforms)
    tmp = fmu.with_suffix(".part")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            name, parts = item.filename, item.filename.split("/")
            if (name == "Container.zip" or (name.startswith("binaries/") and len(parts) > 2
                                            and not name.startswith(keep))
                    or (parts[0] == "resources" and len(parts) > 3 and parts[2] == "sources")):
                continue
            data = src.read(item.filename)
            if name == "resources/container.json":
                cfg = json.loads(data)
                for c in cfg["connections"]:
                    c["variableType"] = {"Real": "Float64", "Integer": "Int32"}.get(c["variableType"],
                                                                                    c["variableType"])
                data = json.dumps(cfg, separators=(",", ":")).encode()
            elif name == "modelDescription.xml":
                root = etree.fromstring(data)
                for i, v in enumerate(root.find("ModelVariables"), start=1):
                    v.set("valueReference", str(i))
                data = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
            stored = item.is_dir() or name.endswith(_LIBRARIES)
            dst.writestr(item, data, compress_type=zipfile.ZIP_STORED if stored else zipfile.ZIP_DEFLATED)
    tmp.replace(fmu)


def write_container(parts: SystemParts, out: str | Path) -> Path:
    """Write the container FMU of ``parts`` (module docstring).

    Parameters
    ----------
    parts : SystemParts
        From :func:`.system.system_parts`.
    out : str or pathlib.Path
        The ``.fmu`` to write.

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    ExportError
        As :func:`configuration`, or as :func:`container_platforms`.
    """
    from fmpy.container_fmu.cli import create_container_fmu

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    config = configuration(parts)
    platforms = container_platforms(parts)
    with tempfile.TemporaryDirectory(prefix="fmu-driver-container-") as tmp:
        part, unzip = Path(tmp) / "container.fmu", Path(tmp) / "unzip"
        unzip.mkdir()
        create_container_fmu(config, unzip, part)
        _finish(part, platforms)
        with atomic_output(out) as dest:  # a move across file systems is a copy: no cut FMU
            shutil.copyfile(part, dest)
    return out


def export_system(run, out: str | Path, *, fmi_version: str = "2.0") -> Path:
    """Write the whole loop of ``run`` as one container FMU (module docstring).

    Parameters
    ----------
    run : fmu_driver.scenario.Run
        A built scenario.
    out : str or pathlib.Path
        The ``.fmu`` to write.
    fmi_version : str
        FMI version of the exported components (the container itself is FMI 2.0 co-simulation).

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    ExportError
        A component, task, path or forcing with no C implementation (one line naming it).
    BuildError
        A build failed.
    """
    return write_system(run, out, write_container, fmi_version=fmi_version, prefix="fmu-driver-system-")
