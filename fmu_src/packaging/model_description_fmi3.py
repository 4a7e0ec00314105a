"""modelDescription.xml (FMI 3.0 co-simulation) from a slave's declarations, beside the FMI 2.0 one
(model_description.py): the same variables with the same value references (one table for the core), typed
as FMI 3.0 types (Real -> Float64, Integer -> Int32, String -> String with a <Start> child) with units,
display units, min, max and nominal; after them the FMI 3.0-only variables (the slave's FMI3_VARIABLES: a
structural parameter n_points, UInt64, and the deflected shape, a Float64 array of n_points elements); the
independent variable ``time`` last (its value reference is the
number of the core's variables, core3.h); the capabilities of the FMI 3.0 layer (fmi3.c); ModelStructure by
value reference.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import List

from .model_description import UNITS, package_version, pretty_xml
from .model_table import LOG_CATEGORIES

CAPABILITIES = {
    "needsExecutionTool": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUState": "true",
    "canSerializeFMUState": "true",
    "providesDirectionalDerivatives": "false",
    "providesAdjointDerivatives": "false",
    "providesPerElementDependencies": "false",
    "canHandleVariableCommunicationStepSize": "true",
    "maxOutputDerivativeOrder": "0",
    "providesIntermediateUpdate": "false",
    "mightReturnEarlyFromDoStep": "false",
    "canReturnEarlyAfterIntermediateUpdate": "false",
    "hasEventMode": "false",
    "providesEvaluateDiscreteStates": "false",
}
#: display units per unit: (name, factor), value in the display unit = factor * value in the unit (2.4.3)
DISPLAY_UNITS = {
    "rad": (("deg", 57.29577951308232),),
    "rad/s": (("rpm", 9.549296585513721), ("deg/s", 57.29577951308232)),
    "m": (("mm", 1000.0),),
    "m2": (("mm2", 1e6),),
    "m4": (("mm4", 1e12),),
    "Pa": (("MPa", 1e-6), ("GPa", 1e-9)),
    "kg.m2": (("g.cm2", 1e7),),
}
#: the display unit a variable of a unit shows in, when the unit has display units
DEFAULT_DISPLAY = {"rad": "deg", "rad/s": "rpm", "m": "mm", "m2": "mm2", "m4": "mm4", "Pa": "MPa",
                   "kg.m2": "g.cm2"}
#: lengths that are not small deflections keep m (slider position, link lengths)
_KEEP_UNIT = ("position", "length")
_TYPE = {float: "Float64", int: "Int32", str: "String"}
_CAUSALITY = {"parameter": "parameter", "calculated": "calculatedParameter", "input": "input", "output": "output",
              "structural": "structuralParameter"}
_DESCRIPTIONS = {
    "logEvents": "Debug messages: the plan and the builder, the native initialization, FMU states",
    "logStatusWarning": "Messages of calls that return fmi3Warning (always delivered)",
    "logStatusDiscard": "Messages of calls that return fmi3Discard (always delivered)",
    "logStatusError": "Messages of calls that return fmi3Error (always delivered, whatever loggingOn says)",
    "logStatusFatal": "Messages of calls that return fmi3Fatal (always delivered, whatever loggingOn says)",
    "logAll": "All messages",
}


def _number(value, type_) -> str:
    return repr(float(value)) if type_ is float else str(int(value))


def _text(description: str) -> str:
    """A description shared with FMI 2.0, in FMI 3.0's terms."""
    return description.replace("fmi2SetupExperiment", "fmi3EnterInitializationMode").replace(
        "fmi2ExitInitializationMode", "fmi3ExitInitializationMode").replace("fmi2", "fmi3")


def _display_unit(var) -> str:
    if var.unit not in DEFAULT_DISPLAY or any(k in var.name for k in _KEEP_UNIT):
        return ""
    return DEFAULT_DISPLAY[var.unit]


def _variable(parent, vr: int, var, vrs) -> ET.Element:
    attrs = {"name": var.name, "valueReference": str(vr), "description": _text(var.description),
             "causality": _CAUSALITY[var.kind]}
    if var.kind == "structural":    # UInt64 (2.4.7.2), fixed: set in configuration mode only
        attrs.update(variability="fixed", start=str(int(var.start)))
        attrs.update({k: str(int(v)) for k, v in (("min", var.min), ("max", var.max)) if v is not None})
        return ET.SubElement(parent, "UInt64", attrs)
    if var.kind in ("parameter", "calculated"):
        attrs["variability"] = "fixed"
        if var.kind == "calculated":
            attrs["initial"] = "calculated"
    else:
        attrs["variability"] = "continuous" if var.type is float else "discrete"
    if var.type is float:
        if var.unit not in UNITS:
            raise RuntimeError(f"{var.name}: unit {var.unit!r} missing from fmu_src/packaging/model_description.UNITS")
        attrs["unit"] = var.unit
        display = _display_unit(var)
        if display:
            attrs["displayUnit"] = display
    if var.type in (float, int):
        lo = var.declared_min() if var.kind == "parameter" else var.min
        for key, v in (("min", lo), ("max", var.max), ("nominal", var.nominal if var.type is float else None)):
            if v is not None:
                attrs[key] = _number(v, var.type)
        if var.kind in ("parameter", "input"):
            attrs["start"] = _number(var.start, var.type)
    node = ET.SubElement(parent, _TYPE[var.type], attrs)
    if var.dimension:
        ET.SubElement(node, "Dimension", valueReference=str(vrs[var.dimension]))
    if var.type is str and var.kind == "parameter":
        ET.SubElement(node, "Start", value=str(var.start))
    return node


def _units(root, variables) -> None:
    used: List[str] = []
    for v in variables:
        if v.type is float and v.unit not in used:
            used.append(v.unit)
    if "s" not in used:
        used.append("s")  # time
    units = ET.SubElement(root, "UnitDefinitions")
    for unit in used:
        node = ET.SubElement(units, "Unit", name=unit)
        ET.SubElement(node, "BaseUnit", {k: str(v) for k, v in UNITS[unit].items()})
        for name, factor in DISPLAY_UNITS.get(unit, ()):
            ET.SubElement(node, "DisplayUnit", name=name, factor=repr(factor))


def _model_structure(root, variables, initial_dependencies) -> None:
    """As for FMI 2.0 (model_description._model_structure), by value reference: no output depends directly
    on an input; initial outputs and calculated parameters depend on the parameters and, where the slave
    declares it, on an input."""
    vr = {v.name: k for k, v in enumerate(variables)}
    parameters = [vr[v.name] for v in variables if v.kind in ("parameter", "structural")]
    structure = ET.SubElement(root, "ModelStructure")
    for v in variables:
        if v.kind == "output":
            ET.SubElement(structure, "Output", valueReference=str(vr[v.name]), dependencies="")
    for v in variables:
        if v.kind in ("output", "calculated"):
            extra = [vr[n] for n in (initial_dependencies or {}).get(v.name, ())]
            deps = sorted(set(parameters) | set(extra))
            ET.SubElement(structure, "InitialUnknown", valueReference=str(vr[v.name]),
                          dependencies=" ".join(map(str, deps)))


def model_description_fmi3(cls, token: str, generation_tool: str) -> bytes:
    """The FMI 3.0 modelDescription.xml of slave class ``cls``; ``token``: the instantiationToken (the
    model table's GUID)."""
    variables = cls.declared(fmi3=True)
    problems = [v.name for v in variables if not v.description]
    if problems:
        raise RuntimeError(f"{cls.__name__}: variables without a description: {problems}")
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": cls.__name__, "instantiationToken": token,
        "description": cls.description, "author": cls.author, "version": package_version(),
        "copyright": cls.copyright, "license": cls.license, "generationTool": generation_tool,
        "variableNamingConvention": "flat"})
    ET.SubElement(root, "CoSimulation", {"modelIdentifier": cls.__name__, **CAPABILITIES})
    _units(root, variables)
    categories = ET.SubElement(root, "LogCategories")
    for name, _ in LOG_CATEGORIES:
        ET.SubElement(categories, "Category", name=name, description=_DESCRIPTIONS[name])
    ex = cls.default_experiment
    experiment = {"startTime": ex.start_time, "stopTime": ex.stop_time, "tolerance": ex.tolerance,
                  "stepSize": ex.step_size}
    ET.SubElement(root, "DefaultExperiment", {k: repr(float(v)) for k, v in experiment.items() if v is not None})
    node = ET.SubElement(root, "ModelVariables")
    vrs = {v.name: vr for vr, v in enumerate(variables)}
    for vr, var in enumerate(variables):
        _variable(node, vr, var, vrs)
    ET.SubElement(node, "Float64", name="time", valueReference=str(len(variables)), causality="independent",
                  variability="continuous", unit="s", description="Simulation time")
    _model_structure(root, variables, cls.INITIAL_DEPENDENCIES)
    return pretty_xml(root)
