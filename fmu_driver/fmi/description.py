"""The checked model description of an FMU (FMI 2.0 / 3.0), read with fmpy.

:func:`open_description` validates a ``.fmu`` archive or an extracted FMU directory and returns a
:class:`Description`; every problem is one :class:`~fmu_driver.errors.FmuError` line naming the
file and what was expected.
"""

from __future__ import annotations

import zipfile
from xml.etree import ElementTree
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import FmuError, did_you_mean

__all__ = ["Description", "VariableInfo", "open_description", "describe_fmu", "SUPPORTED_VERSIONS"]

SUPPORTED_VERSIONS = ("2.0", "3.0")
_INTERFACE_NAMES = {"cs": "Co-Simulation", "me": "Model Exchange"}


@dataclass(frozen=True)
class VariableInfo:
    """One model variable as the rest of the package sees it (plain values, no fmpy objects)."""

    name: str
    causality: str
    variability: str
    type: str
    unit: str
    start: Any
    description: str
    value_reference: int
    initial: str | None
    #: FMI 3.0 array variables: one entry per ``<Dimension>`` (its size, or ``"vr <n>"`` when a
    #: structural parameter gives it); ``()`` for a scalar
    dimensions: tuple = ()


def _dimensions(v: Any) -> tuple:
    """The ``<Dimension>`` sizes of an FMI 3.0 array variable (``"vr <n>"`` for a structural
    parameter's), ``()`` for a scalar (FMI 3.0 Sec. 2.4.7.8)."""
    return tuple(d.start if d.start is not None else f"vr {d.valueReference}"
                 for d in (getattr(v, "dimensions", None) or ()))


def _unit(v: Any) -> str:
    """The variable's own unit, else its declared type's unit (FMI 2.0 Sec. 2.2.3, FMI 3.0 Sec. 2.4.4)."""
    if v.unit:
        return v.unit
    dt = getattr(v, "declaredType", None)
    return (getattr(dt, "unit", None) or "") if dt is not None else ""


class Description:
    """A validated model description.

    Parameters
    ----------
    path
        The ``.fmu`` archive or extracted directory it was read from.
    md
        fmpy's ``ModelDescription``.

    Attributes
    ----------
    path, md, fmi_version, model_name, variables (``{name: VariableInfo}``)
    """

    def __init__(self, path: Path, md: Any) -> None:
        self.path = path
        self.md = md
        self.fmi_version: str = md.fmiVersion
        self.model_name: str = md.modelName
        self.scalar = {v.name: v for v in md.modelVariables}
        self.variables = {v.name: VariableInfo(v.name, v.causality or "", v.variability or "", v.type,
                                               _unit(v), v.start, v.description or "", v.valueReference,
                                               v.initial, _dimensions(v))
                          for v in md.modelVariables}

    # ------------------------------------------------------------------ interfaces
    @property
    def token(self) -> str:
        """``guid`` (FMI 2) or ``instantiationToken`` (FMI 3; fmpy stores both in ``guid``)."""
        return self.md.guid

    def offers(self, interface: str) -> bool:
        """Whether the FMU offers ``interface`` (``"cs"`` or ``"me"``)."""
        return self.attributes(interface) is not None

    def attributes(self, interface: str):
        """fmpy's ``CoSimulation``/``ModelExchange`` element of ``interface``, or ``None``."""
        return self.md.coSimulation if interface == "cs" else self.md.modelExchange

    def capability(self, interface: str, flag: str) -> bool:
        """A boolean capability flag of ``interface``, e.g. ``canGetAndSetFMUstate``.

        FMI 3 spells some flags differently (``canGetAndSetFMUState``,
        ``providesDirectionalDerivatives``); fmpy keeps the FMI 2 names where it maps them.
        """
        itf = self.attributes(interface)
        if itf is None:
            return False
        for name in (flag, flag.replace("FMUstate", "FMUState"), flag + "s"):
            value = getattr(itf, name, None)
            if value is not None and str(value) in ("True", "true", "1"):
                return True
        return False

    def choose_interface(self, interface: str, who: str | None = None) -> str:
        """``"cs"`` or ``"me"`` for a requested ``"cs"``, ``"me"`` or ``"auto"``.

        Raises
        ------
        FmuError
            Unknown request, or an interface the FMU does not offer (naming the one it does).
        """
        if interface not in ("auto", "cs", "me"):
            raise FmuError(f"{who or self.path}: interface must be 'cs', 'me' or 'auto', got {interface!r}")
        if interface == "auto":
            return "cs" if self.offers("cs") else "me"
        if not self.offers(interface):
            other = "me" if interface == "cs" else "cs"
            hint = (f" (it offers {_INTERFACE_NAMES[other]}: use interface = \"{other}\")"
                    if self.offers(other) else "")
            raise FmuError(f"{self.path}: the FMU does not support {_INTERFACE_NAMES[interface]}{hint}")
        return interface

    def model_identifier(self, interface: str) -> str:
        return self.attributes(interface).modelIdentifier

    # ------------------------------------------------------------------ variables
    def variable(self, name: str, who: str | None = None):
        """fmpy's ``ScalarVariable`` ``name``.

        Raises
        ------
        FmuError
            Unknown name: close matches and (the first 40 of) all variables.
        """
        try:
            v = self.scalar[name]
        except KeyError:
            names = list(self.scalar)
            listing = ", ".join(names[:40]) + (" ..." if len(names) > 40 else "")
            raise FmuError(f"{who or self.path.name}: FMU {self.model_name!r} has no variable {name!r}"
                           f"{did_you_mean(name, names, n=3)}; its variables are: {listing}") from None
        dims = self.variables[name].dimensions
        if dims:  # a scalar get/set would read or write its first element only
            raise FmuError(f"{who or self.path.name}: variable {name!r} is an FMI 3.0 array "
                           f"[{', '.join(map(str, dims))}]; only scalar variables can be connected, set or recorded")
        return v

    def info(self, name: str, who: str | None = None) -> VariableInfo:
        """The :class:`VariableInfo` of ``name`` (same error as :meth:`variable`)."""
        self.variable(name, who)
        return self.variables[name]

    def names(self, causality: str) -> list[str]:
        """Names of the scalar variables of ``causality`` in description order (arrays left out)."""
        return [v.name for v in self.variables.values() if v.causality == causality and not v.dimensions]

    def unit(self, name: str) -> str:
        return self.variables[name].unit

    @property
    def direct_feedthrough(self) -> bool:
        """Whether any output may depend on an input of the same instant.

        From ``ModelStructure/Outputs``: an output without a ``dependencies`` list depends on
        everything (FMI 2.0 Sec. 2.2.8, FMI 3.0 Sec. 2.4.8), so the answer is conservative.
        """
        for out in self.md.outputs:
            deps = out.dependencies
            if deps is None or any(d.causality == "input" for d in deps):
                return True
        return False

    def state_names(self) -> list[str]:
        """Names of the continuous states in ModelStructure order (``x<i>`` where unnamed)."""
        out = []
        for i, d in enumerate(self.md.derivatives):
            state = getattr(d.variable, "derivative", None)
            out.append(state.name if state is not None else f"x{i}")
        return out

    def rows(self) -> list[dict[str, str]]:
        """Rows (name, causality, variability, type, unit, start, description), all strings."""
        return [{"name": v.name, "causality": v.causality, "variability": v.variability,
                 "type": v.type + (f"[{','.join(map(str, v.dimensions))}]" if v.dimensions else ""),
                 "unit": v.unit, "start": "" if v.start is None else str(v.start),
                 "description": v.description} for v in self.variables.values()]


def open_description(path: str | Path, require_binary: bool = True) -> Description:
    """Read and check the model description of a ``.fmu`` archive or an extracted directory.

    Parameters
    ----------
    path
        The FMU.
    require_binary
        Also require a binary for this platform (not needed to only list variables).

    Returns
    -------
    Description

    Raises
    ------
    FmuError
        Missing file, not a zip archive, no ``modelDescription.xml``, invalid XML, FMI version
        other than 2.0/3.0, or no binary for this platform (listing the platforms it has).
    """
    import fmpy
    from fmpy import read_model_description

    p = Path(path)
    if not p.exists():
        raise FmuError(f"{p}: no such file")
    if p.is_file():
        if not zipfile.is_zipfile(p):
            raise FmuError(f"{p}: not an FMU (not a zip archive)")
        with zipfile.ZipFile(p) as zf:
            if "modelDescription.xml" not in zf.namelist():
                raise FmuError(f"{p}: not an FMU (no modelDescription.xml in the archive)")
            xml = zf.read("modelDescription.xml")
    elif not p.is_dir():
        raise FmuError(f"{p}: not an FMU (a device, FIFO or socket; expected an .fmu file or an extracted FMU folder)")
    elif not (p / "modelDescription.xml").is_file():
        raise FmuError(f"{p}: not an FMU (directory without modelDescription.xml)")
    else:
        xml = (p / "modelDescription.xml").read_bytes()
    try:  # the version first: fmpy's parser fails on other versions' required attributes
        root = ElementTree.fromstring(xml)
        version = root.get("fmiVersion")
    except ElementTree.ParseError as err:
        raise FmuError(f"{p}: invalid modelDescription.xml: {err}") from None
    if version not in SUPPORTED_VERSIONS:
        raise FmuError(f"{p}: FMI {version} is not supported (need 2.0 or 3.0)")
    if root.find("ModelVariables") is None:  # required by FMI 2.0 Sec. 2.2.1 / 3.0 Sec. 2.4.1; fmpy fails on it
        raise FmuError(f"{p}: invalid modelDescription.xml: no <ModelVariables> element "
                       f"(FMI {version} requires one, empty if the FMU has no variables)")
    _check_structure(p, root, version)
    try:
        md = read_model_description(str(p), validate=False)
    except Exception as err:  # fmpy raises plain Exceptions for malformed XML
        raise FmuError(f"{p}: invalid modelDescription.xml: {str(err).splitlines()[0]}") from None
    _check_variables(p, md)
    _check_units(p, md)
    if md.fmiVersion not in SUPPORTED_VERSIONS:
        raise FmuError(f"{p}: FMI {md.fmiVersion} is not supported (need 2.0 or 3.0)")
    if require_binary:
        platforms = fmpy.supported_platforms(str(p))
        if fmpy.platform not in platforms:
            raise FmuError(f"{p}: no binary for this platform ({fmpy.platform}); the FMU has binaries "
                           f"for: {', '.join(q for q in platforms if q != 'c-code') or 'none'}")
    return Description(p, md)


#: FMI types whose start values are numbers (FMI 2.0 Sec. 2.2.7, FMI 3.0 Sec. 2.4.7)
_NUMERIC = {"Real", "Integer", "Enumeration", "Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16",
            "Int32", "UInt32", "Int64", "UInt64"}


def _check_structure(p: Path, root: ElementTree.Element, version: str) -> None:
    """Every ``<ModelStructure>`` reference names a variable: FMI 2.0 by 1-based index into
    ``<ModelVariables>`` (Sec. 2.2.8), FMI 3.0 by value reference (Sec. 2.4.8); fmpy's own error
    for a dangling one is a bare "list index out of range"."""
    variables = [el for el in root.find("ModelVariables") if isinstance(el.tag, str)]
    structure = root.find("ModelStructure")
    if structure is None:
        return
    if version == "2.0":
        known, attr, what = set(range(1, len(variables) + 1)), "index", f"the description has {len(variables)} variables"
    else:
        known, attr = {el.get("valueReference") for el in variables}, "valueReference"
        what = "no variable has it"
    for el in structure.iter():
        refs = [(attr, el.get(attr))] if el.get(attr) is not None else []
        refs += [("dependencies", d) for d in (el.get("dependencies") or "").split()]
        for name, ref in refs:
            try:
                value = int(ref) if version == "2.0" else ref
            except ValueError:
                value = None
            if value not in known:
                raise FmuError(f"{p}: invalid modelDescription.xml: <ModelStructure><{el.tag}> {name} {ref!r} "
                               f"names no variable ({what})")


def _check_variables(p: Path, md: Any) -> None:
    """Unique variable names (FMI 2.0 Sec. 2.2.7, FMI 3.0 Sec. 2.4.7) and numeric start values that
    are numbers (fmpy keeps them as text; FMI 3.0 arrays: blank-separated)."""
    seen: set[str] = set()
    for v in md.modelVariables:
        if v.name in seen:
            raise FmuError(f"{p}: invalid modelDescription.xml: variable name {v.name!r} appears more than once")
        seen.add(v.name)
        if v.type in _NUMERIC and isinstance(v.start, str):
            for token in v.start.split() or [v.start]:
                try:
                    float(token)
                except ValueError:
                    raise FmuError(f"{p}: invalid modelDescription.xml: variable {v.name!r} ({v.type}) has start "
                                   f"{v.start!r}: not a number") from None


def _check_units(p: Path, md: Any) -> None:
    """Every ``<BaseUnit>`` and ``<DisplayUnit>`` factor finite and non-zero, every offset finite
    (``value_SI = factor * value + offset``, FMI 2.0 Sec. 2.2.2, FMI 3.0 Sec. 2.4.3): a factor 0 or
    NaN would turn every converted connection into zeros or NaN."""
    import math

    for ud in md.unitDefinitions or ():
        scales = []
        b = getattr(ud, "baseUnit", None)
        if b is not None:
            scales.append(("BaseUnit", ud.name, b))
        scales += [("DisplayUnit", du.name, du) for du in getattr(ud, "displayUnits", None) or ()]
        for tag, name, el in scales:
            factor = getattr(el, "factor", 1.0)
            offset = getattr(el, "offset", 0.0)
            factor = 1.0 if factor is None else factor
            offset = 0.0 if offset is None else offset
            if not (math.isfinite(factor) and factor != 0.0 and math.isfinite(offset)):
                raise FmuError(f"{p}: invalid modelDescription.xml: unit {ud.name!r}: <{tag} name={name!r}> has "
                               f"factor {factor!r}, offset {offset!r}; expected a finite non-zero factor and a "
                               "finite offset")


def describe_fmu(path: str | Path) -> list[dict[str, str]]:
    """Rows (name, causality, variability, type, unit, start, description) of an FMU's variables.

    Raises
    ------
    FmuError
        As :func:`open_description` (a missing binary is not an error here).
    """
    return open_description(path, require_binary=False).rows()
