"""``--ssp out.ssp``: the loop as a System Structure and Parameterization package (SSP 1.0).

The package (a zip, Modelica Association, *System Structure and Parameterization* 1.0, 2019)
holds:

* ``SystemStructure.ssd``: one ``ssd:System`` named after the scenario with one
  ``ssd:Component`` per FMU (``resources/<name>.fmu``, type ``application/x-fmu-sharedlibrary``),
  its connectors (the linked and recorded variables, ``ssc:Real``), the connections
  (:func:`.system.system_parts`'s links; a scaled connection runs through its generated gain
  FMU, as in the container), a ``ssd:ParameterBinding`` of the system to
  ``resources/parameters.ssv`` and the ``ssd:DefaultExperiment`` (start 0, the run's duration);
* ``resources/parameters.ssv``: the run's parameter values (``driver.seed``, ``driver.noise``,
  ``task.F_w/seed``, the scenario's FMU start values), named ``component.variable``;
* the FMUs.

fmpy 0.3.32's SSP simulator (``fmpy.ssp.simulation.simulate_ssp``: FMI 1/2 co-simulation
only) does not read the parameter binding itself: pass it
``parameter_set=fmpy.ssp.ssd.read_ssv(ssp, "resources/parameters.ssv")``. It is a Jacobi host
(every component stepped on the outputs of the previous step, connectors start at 0.0, row
``k`` holds the outputs at ``t_(k+1)``); docs/export.md says what that changes.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

from ..outputs import atomic_output
from .system import SystemParts, write_system

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
#: where the parameter values go inside the package
PARAMETERS = "resources/parameters.ssv"


def _connectors(parts: SystemParts) -> dict[str, dict[str, str]]:
    """``{component: {variable: "input" | "output"}}`` of every linked or recorded variable."""
    kinds: dict[str, dict[str, str]] = {c.name: {} for c in parts.components}
    for link in parts.links:
        kinds[link.source[0]][link.source[1]] = "output"
        kinds[link.target[0]][link.target[1]] = "input"
    for name in parts.signals:
        comp, _, var = name.partition(".")
        kinds[comp].setdefault(var, "output")
    return kinds


def _value(value) -> tuple[str, str]:
    """``(ssv element, value text)`` of a parameter value."""
    if isinstance(value, bool):
        return "Boolean", "true" if value else "false"
    if isinstance(value, int):
        return "Integer", str(value)
    return "Real", repr(float(value))


def ssd_text(parts: SystemParts) -> str:
    """``SystemStructure.ssd`` of ``parts`` (module docstring)."""
    from lxml import etree

    E = lambda ns, tag, parent=None, **attrs: (  # noqa: E731
        etree.SubElement(parent, f"{{{ns}}}{tag}", {k: str(v) for k, v in attrs.items()}) if parent is not None
        else etree.Element(f"{{{ns}}}{tag}", {k: str(v) for k, v in attrs.items()}, nsmap={"ssd": SSD, "ssc": SSC}))
    root = E(SSD, "SystemStructureDescription", version="1.0", name=parts.name,
             generationTool="fmu-driver export --ssp")
    system = E(SSD, "System", root, name=parts.name,
               description=f"fmu-driver scenario {parts.name} (step {parts.step:g} s)")
    binding = E(SSD, "ParameterBindings", system)
    E(SSD, "ParameterBinding", binding, source=PARAMETERS)
    elements = E(SSD, "Elements", system)
    for comp, kinds in zip(parts.components, _connectors(parts).values()):
        el = E(SSD, "Component", elements, name=comp.name, source=f"resources/{comp.name}.fmu",
               type="application/x-fmu-sharedlibrary")
        cons = E(SSD, "Connectors", el)
        for var, kind in kinds.items():
            E(SSC, "Real", E(SSD, "Connector", cons, name=var, kind=kind))
    connections = E(SSD, "Connections", system)
    for link in parts.links:
        E(SSD, "Connection", connections, startElement=link.source[0], startConnector=link.source[1],
          endElement=link.target[0], endConnector=link.target[1])
    E(SSD, "DefaultExperiment", root, startTime="0.0", stopTime=repr(parts.duration))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True).decode()


def ssv_text(parts: SystemParts) -> str:
    """``resources/parameters.ssv``: the components' parameter values as ``component.variable``."""
    from lxml import etree

    root = etree.Element(f"{{{SSV}}}ParameterSet", {"version": "1.0", "name": f"{parts.name} parameters"},
                         nsmap={"ssv": SSV})
    params = etree.SubElement(root, f"{{{SSV}}}Parameters")
    for comp in parts.components:
        for name, value in comp.parameters.items():
            kind, text = _value(value)
            p = etree.SubElement(params, f"{{{SSV}}}Parameter", {"name": f"{comp.name}.{name}"})
            etree.SubElement(p, f"{{{SSV}}}{kind}", {"value": text})
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True).decode()


def write_ssp(parts: SystemParts, out: str | Path) -> Path:
    """Write the SSP package of ``parts`` (module docstring).

    Parameters
    ----------
    parts : SystemParts
        From :func:`.system.system_parts`.
    out : str or pathlib.Path
        The ``.ssp`` to write.

    Returns
    -------
    pathlib.Path
        ``out``.
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(out) as part:  # a full disk leaves no cut package, an earlier one as it was
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("SystemStructure.ssd", ssd_text(parts))
            zf.writestr(PARAMETERS, ssv_text(parts))
            for comp in parts.components:
                zf.write(comp.fmu, f"resources/{comp.name}.fmu")
    return out


def export_ssp(run, out: str | Path, *, fmi_version: str = "2.0") -> Path:
    """Write the whole loop of ``run`` as an SSP package (module docstring).

    Parameters
    ----------
    run : fmu_driver.scenario.Run
        A built scenario.
    out : str or pathlib.Path
        The ``.ssp`` to write.
    fmi_version : str
        FMI version of the exported components (fmpy's SSP simulator runs FMI 2.0 only).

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
    return write_system(run, out, write_ssp, fmi_version=fmi_version, prefix="fmu-driver-ssp-")
