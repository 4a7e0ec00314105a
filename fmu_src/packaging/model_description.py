"""modelDescription.xml (FMI 2.0 co-simulation) from a slave's declarations: the variables with causality,
variability, initial, start values, units, bounds and nominal values; the log categories; the capabilities of
the C core; the DefaultExperiment; ModelStructure (Outputs and InitialUnknowns with their dependencies).
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from typing import Dict, List
from xml.dom.minidom import parseString

from .model_table import LOG_CATEGORIES
from .sources import REPO

# FMI 2.0 BaseUnit exponents of the units used by the slaves
UNITS: Dict[str, Dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "m2": {"m": 2},
    "m4": {"m": 4},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "m/s": {"m": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "kg/m3": {"kg": 1, "m": -3},
    "kg.m2": {"kg": 1, "m": 2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
}
CAPABILITIES = {
    "needsExecutionTool": "false",
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "true",
    "maxOutputDerivativeOrder": "0",
    "canRunAsynchronuously": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "providesDirectionalDerivative": "false",
}
_FMI_CAUSALITY = {"parameter": "parameter", "calculated": "calculatedParameter", "input": "input", "output": "output"}
_FMI_TYPE = {float: "Real", int: "Integer", str: "String"}


def package_version() -> str:
    try:
        from importlib.metadata import version
        return version("cms-ancf-fmu")
    except Exception:  # noqa: BLE001 - not installed: read pyproject.toml
        m = re.search(r'^version\s*=\s*"([^"]+)"', (REPO / "pyproject.toml").read_text(), re.MULTILINE)
        return m.group(1) if m else "0"


def pretty_xml(root) -> bytes:
    """The element tree ``root`` as indented UTF-8 XML, without blank lines."""
    xml = parseString(ET.tostring(root, encoding="UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")
    return b"\n".join(line for line in xml.splitlines() if line.strip()) + b"\n"


def base_units(unit_node, unit: str, tag: str = "BaseUnit"):
    """The <BaseUnit> of ``unit`` (its SI exponents) under ``unit_node``."""
    ET.SubElement(unit_node, tag, {k: str(v) for k, v in UNITS[unit].items()})


def _number(value, type_) -> str:
    return repr(float(value)) if type_ is float else str(int(value))


def _scalar_variable(parent, vr: int, var) -> ET.Element:
    attrs = {"name": var.name, "valueReference": str(vr), "description": var.description,
             "causality": _FMI_CAUSALITY[var.kind]}
    if var.kind in ("parameter", "calculated"):
        attrs["variability"] = "fixed"
        attrs["initial"] = "exact" if var.kind == "parameter" else "calculated"
    else:
        attrs["variability"] = "continuous" if var.type is float else "discrete"
    sv = ET.SubElement(parent, "ScalarVariable", attrs)
    type_node = ET.SubElement(sv, _FMI_TYPE[var.type])
    if var.kind in ("parameter", "input"):
        type_node.set("start", str(var.start) if var.type is str else _number(var.start, var.type))
    if var.type is float:
        if var.unit not in UNITS:
            raise RuntimeError(f"{var.name}: unit {var.unit!r} missing from fmu_src/packaging/model_description.UNITS")
        type_node.set("unit", var.unit)
    if var.type in (float, int):
        lo = var.declared_min() if var.kind == "parameter" else var.min
        for key, v in (("min", lo), ("max", var.max), ("nominal", var.nominal if var.type is float else None)):
            if v is not None:
                type_node.set(key, _number(v, var.type))
    return sv


def _model_structure(root, variables, initial_dependencies):
    """No output depends directly on an input: an output is computed in fmi2DoStep from the inputs held (or
    interpolated) over that step, and setting an input does not change it before the next step. Initial
    outputs and calculated parameters depend on the parameters (the knowns with initial="exact"), and, where
    the slave declares it, on an input (SpinUp's hub_drive_torque is the hub_torque input with drive =
    torque)."""
    index = {v.name: k + 1 for k, v in enumerate(variables)}
    parameters = [index[v.name] for v in variables if v.kind == "parameter"]
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in variables if v.kind == "output"]
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for v in outputs:
            ET.SubElement(node, "Unknown", index=str(index[v.name]), dependencies="")
    unknowns = [v for v in variables if v.kind in ("output", "calculated")]
    if unknowns:
        node = ET.SubElement(structure, "InitialUnknowns")
        for v in unknowns:
            extra = [index[n] for n in (initial_dependencies or {}).get(v.name, ())]
            deps = sorted(set(parameters) | set(extra))
            ET.SubElement(node, "Unknown", index=str(index[v.name]), dependencies=" ".join(map(str, deps)))


def model_description(cls, guid: str, generation_tool: str) -> bytes:
    """modelDescription.xml of slave class ``cls``."""
    variables = cls.declared()
    problems = [v.name for v in variables if not v.description]
    if problems:
        raise RuntimeError(f"{cls.__name__}: variables without a description: {problems}")
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": cls.__name__, "guid": guid, "description": cls.fmu_description(),
        "author": cls.author, "version": package_version(), "copyright": cls.copyright, "license": cls.license,
        "generationTool": generation_tool, "variableNamingConvention": "flat", "numberOfEventIndicators": "0"})
    ET.SubElement(root, "CoSimulation", {"modelIdentifier": cls.__name__, **CAPABILITIES})
    used: List[str] = []
    for v in variables:
        if v.type is float and v.unit not in used:
            used.append(v.unit)
    if used:
        units = ET.SubElement(root, "UnitDefinitions")
        for unit in used:
            base_units(ET.SubElement(units, "Unit", name=unit), unit)
    categories = ET.SubElement(root, "LogCategories")
    for name, description in LOG_CATEGORIES:
        ET.SubElement(categories, "Category", name=name, description=description)
    ex = cls.default_experiment
    experiment = {"startTime": ex.start_time, "stopTime": ex.stop_time, "tolerance": ex.tolerance,
                  "stepSize": ex.step_size}
    ET.SubElement(root, "DefaultExperiment", {k: repr(float(v)) for k, v in experiment.items() if v is not None})
    node = ET.SubElement(root, "ModelVariables")
    for vr, var in enumerate(variables):
        _scalar_variable(node, vr, var)
    _model_structure(root, variables, cls.INITIAL_DEPENDENCIES)
    return pretty_xml(root)
