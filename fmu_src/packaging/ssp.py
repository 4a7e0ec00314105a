"""SSP 1.0 system structures (dist/<name>.ssp) of FMUs built together, as their slaves declare them
(``SSP_SYSTEMS``, fmu_src/runtime/build_data.SspSystem)."""
from __future__ import annotations

import os
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Dict, Iterable, List

from .model_description import base_units, package_version, pretty_xml

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"


def _connectors(element, md, comp: str, connected, units: List[str], d: str, c: str):
    """The component's Real outputs and its connected Real inputs as connectors (an input left unconnected
    keeps its start value; it is not a connector: fmpy 0.3.32's SSP runner fails on an unconnected input
    connector, UnboundLocalError in fmpy.ssp.ssd.get_connections). Appends the units used to ``units``."""
    connectors = ET.SubElement(element, d + "Connectors")
    for sv in md.find("ModelVariables"):
        real = sv.find("Real")
        if sv.get("causality") not in ("input", "output") or real is None:
            continue
        if sv.get("causality") == "input" and (comp, sv.get("name")) not in connected:
            continue
        connector = ET.SubElement(connectors, d + "Connector", name=sv.get("name"), kind=sv.get("causality"))
        unit = real.get("unit")
        ET.SubElement(connector, c + "Real", **({"unit": unit} if unit else {}))
        if unit and unit not in units:
            units.append(unit)


def system_structure(system, fmus: Dict[str, Path]) -> bytes:
    """SystemStructure.ssd (SSP 1.0) of ``system`` (an SspSystem) with the FMUs ``fmus`` (name -> path;
    components in the system's order) and the connections."""
    connected = {(target, input_) for _, _, target, input_ in system.connections}
    ET.register_namespace("ssd", SSD_NS)
    ET.register_namespace("ssc", SSC_NS)
    d, c = f"{{{SSD_NS}}}", f"{{{SSC_NS}}}"
    root = ET.Element(d + "SystemStructureDescription", version="1.0", name=system.name,
                      generationTool=f"cms-ancf-fmu build_fmu.py {package_version()}")
    node = ET.SubElement(root, d + "System", name=system.name, description=system.description)
    elements = ET.SubElement(node, d + "Elements")
    units: List[str] = []
    for comp in system.components:
        with zipfile.ZipFile(fmus[comp]) as z:
            md = ET.fromstring(z.read("modelDescription.xml"))
        element = ET.SubElement(elements, d + "Component", name=comp, source=f"resources/{comp}.fmu",
                                type="application/x-fmu-sharedlibrary")
        _connectors(element, md, comp, connected, units, d, c)
    links = ET.SubElement(node, d + "Connections")
    for source, output, target, input_ in system.connections:
        ET.SubElement(links, d + "Connection", startElement=source, startConnector=output, endElement=target,
                      endConnector=input_)
    unit_node = ET.SubElement(root, d + "Units") if units else None
    for unit in units:
        base_units(ET.SubElement(unit_node, c + "Unit", name=unit), unit, c + "BaseUnit")
    ET.SubElement(root, d + "DefaultExperiment", startTime="0.0", stopTime=repr(float(system.stop_time)))
    return pretty_xml(root)


def check_ssd(ssd: bytes):
    """Validate SystemStructure.ssd against the SSP 1.0 schema (fmpy ships it); raises ValueError."""
    from lxml import etree
    import fmpy
    schema_file = Path(fmpy.__file__).resolve().parent / "ssp" / "schema" / "SystemStructureDescription.xsd"
    schema = etree.XMLSchema(file=str(schema_file))
    root = etree.fromstring(ssd)
    if not schema.validate(root):
        raise ValueError("SystemStructure.ssd is not valid SSP 1.0: " +
                         "; ".join(f"line {e.line}: {e.message}" for e in schema.error_log))


def build_ssp(system, fmus: Dict[str, Path], dest: Path) -> Path:
    """dest/<name>.ssp of ``system``: SystemStructure.ssd and the FMUs in resources/ (validated against
    SSP 1.0)."""
    ssd = system_structure(system, fmus)
    check_ssd(ssd)
    path = Path(dest) / f"{system.name}.ssp"
    tmp = path.with_suffix(".ssp.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        for comp in system.components:
            z.write(fmus[comp], f"resources/{comp}.fmu")
    os.replace(tmp, path)
    return path


def systems_of(classes: Iterable) -> list:
    """The SSP systems the slave classes declare, each once, in declaration order."""
    out = []
    for cls in classes:
        out += [s for s in cls.SSP_SYSTEMS if s not in out]
    return out
