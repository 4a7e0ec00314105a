"""modelDescription.xml: pythonfmu's Fmi2Slave.to_xml, then what it leaves out.

Explicit variability for Integer/String variables, units and UnitDefinitions, min/max/nominal,
ModelStructure (Outputs and InitialUnknowns with their dependencies), the CoSimulation capabilities of our
binary, version and licence.
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from typing import Dict, List, Optional, Sequence
from xml.dom.minidom import parseString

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


def _capabilities(cosim, binary: str):
    caps = {
        "needsExecutionTool": "true",
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "true" if binary == "ours" else "false",
        "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false",
    }
    for key, value in caps.items():
        cosim.set(key, value)


def _variable_attributes(variables, attributes: Dict[str, Dict[str, str]]):
    """Variability, unit, min, max and nominal on each ScalarVariable. Returns (used units, name -> index,
    {causality: [indices]}); RuntimeError naming every variable without a description or unit."""
    problems: List[str] = []
    used_units: List[str] = []
    index_of, by_causality = {}, {"output": [], "parameter": [], "input": []}
    for index, sv in enumerate(variables.findall("ScalarVariable"), start=1):
        name = sv.get("name")
        index_of[name] = index
        type_node = next(iter(sv))
        causality = sv.get("causality", "local")
        if type_node.tag != "Real" and sv.get("variability") in (None, "continuous"):
            sv.set("variability", "fixed" if causality == "parameter" else "discrete")
        if attributes and not sv.get("description"):
            problems.append(f"{name}: no description")
        attrs = dict(attributes.get(name, {}))
        unit = attrs.pop("unit", None)
        if type_node.tag == "Real" and attributes:
            if not unit:
                problems.append(f"{name}: no unit")
            elif unit not in UNITS:
                problems.append(f"{name}: unit {unit!r} missing from fmu_src/packaging/model_description.UNITS")
            else:
                type_node.set("unit", unit)
                if unit not in used_units:
                    used_units.append(unit)
        for key, value in attrs.items():
            type_node.set(key, value)
        by_causality.get(causality, []).append(index)
    if problems:
        raise RuntimeError("modelDescription problems: " + "; ".join(problems))
    return used_units, index_of, by_causality


def _unit_definitions(root, cosim, used_units: Sequence[str]):
    """UnitDefinitions, right after CoSimulation (FMI 2.0 element order)."""
    unit_defs = ET.Element("UnitDefinitions")
    for unit in used_units:
        base_units(ET.SubElement(unit_defs, "Unit", name=unit), unit)
    old = root.find("UnitDefinitions")
    if old is not None:
        root.remove(old)
    if used_units:
        root.insert(list(root).index(cosim) + 1, unit_defs)


def _model_structure(structure, index_of: Dict[str, int], outputs: Sequence[int], parameters: Sequence[int],
                     initial_dependencies: Optional[Dict[str, Sequence[str]]]):
    """No output depends directly on an input: an output is computed in fmi2DoStep from the inputs held (or
    interpolated) over that step, and setting an input does not change it before the next step (the
    SpeedController's torque is the command it sampled at the start of the last step). Initial outputs
    depend on the parameters (knowns with initial="exact"), and, where the slave declares it, on an input
    (SpinUp's hub_drive_torque is the hub_torque input with drive = torque)."""
    for tag in ("Outputs", "Derivatives", "InitialUnknowns"):
        node = structure.find(tag)
        if node is not None:
            structure.remove(node)
    out_node = ET.SubElement(structure, "Outputs") if outputs else None
    init_node = ET.SubElement(structure, "InitialUnknowns") if outputs else None
    by_index = {i: n for n, i in index_of.items()}
    for index in outputs:
        ET.SubElement(out_node, "Unknown", index=str(index), dependencies="")
        extra = [index_of[n] for n in (initial_dependencies or {}).get(by_index[index], ())]
        deps = sorted(set(parameters) | set(extra))
        ET.SubElement(init_node, "Unknown", index=str(index), dependencies=" ".join(map(str, deps)))


def fix_model_description(xml_text: str, attributes: Dict[str, Dict[str, str]], binary: str,
                          initial_dependencies: Optional[Dict[str, Sequence[str]]] = None) -> bytes:
    """The modelDescription.xml of an FMU with ``binary`` ("ours" or "pythonfmu") from pythonfmu's XML."""
    root = ET.fromstring(xml_text)
    root.set("version", package_version())
    root.set("generationTool", f"cms-ancf-fmu build_fmu.py ({binary} binary, pythonfmu slave API)")
    cosim = root.find("CoSimulation")
    _capabilities(cosim, binary)
    used_units, index_of, by_causality = _variable_attributes(root.find("ModelVariables"), attributes)
    _unit_definitions(root, cosim, used_units)
    _model_structure(root.find("ModelStructure"), index_of, by_causality["output"], by_causality["parameter"],
                     initial_dependencies)
    return pretty_xml(root)
