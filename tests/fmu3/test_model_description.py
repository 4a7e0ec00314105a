"""modelDescription.xml of the FMI 3.0 FMUs: valid against the standard's v3.0.2 schema (tests/fmu3/schema),
fmpy validate finds nothing, and what fmpy does not check: every array's <Dimension> names a UInt64 structural parameter with a start > 0,
every displayUnit is a <DisplayUnit> of the variable's unit, and the variables shared with the FMI 2.0 build
keep their value references."""
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu

from fmi3_support import FMI3, SHAPE


def _xml(path):
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


SCHEMA = Path(__file__).resolve().parent / "schema" / "fmi3ModelDescription.xsd"


def test_valid_against_the_fmi3_schema(fmus3):
    etree = pytest.importorskip("lxml.etree")
    schema = etree.XMLSchema(etree.parse(str(SCHEMA)))
    for name in FMI3:
        with zipfile.ZipFile(fmus3[1][name]) as z:
            doc = etree.fromstring(z.read("modelDescription.xml"))
        assert schema.validate(doc), (name, [str(e) for e in schema.error_log][:5])
    # the schema check itself can fail: a String with a start attribute (FMI 3.0 wants a <Start> child)
    string = doc.find("ModelVariables/String")
    string.set("start", "auto")
    assert not schema.validate(doc)


@pytest.mark.parametrize("name", FMI3)
def test_fmpy_validate_finds_no_problems(fmus3, name):
    assert validate_fmu(str(fmus3[1][name])) == []


@pytest.mark.parametrize("name", FMI3)
def test_dimensions_and_display_units(fmus3, name):
    root = _xml(fmus3[1][name])
    assert root.get("fmiVersion") == "3.0" and root.get("modelName") == name
    variables = list(root.find("ModelVariables"))
    by_vr = {int(v.get("valueReference")): v for v in variables}
    arrays = [v for v in variables if v.find("Dimension") is not None]
    assert [v.get("name") for v in arrays] == [SHAPE[name]]
    for v in arrays:
        size = by_vr[int(v.find("Dimension").get("valueReference"))]
        assert size.tag == "UInt64" and size.get("causality") == "structuralParameter"
        assert int(size.get("start")) > 0 and int(size.get("min")) >= 1
    display = {u.get("name"): {d.get("name") for d in u.findall("DisplayUnit")}
               for u in root.find("UnitDefinitions")}
    for v in variables:
        if v.get("displayUnit"):
            assert v.get("displayUnit") in display[v.get("unit")], v.get("name")
    assert [v.get("name") for v in variables if v.get("causality") == "independent"] == ["time"]
    cs = root.find("CoSimulation")
    assert cs.get("canGetAndSetFMUState") == cs.get("canSerializeFMUState") == "true"
    assert cs.get("providesIntermediateUpdate") == cs.get("hasEventMode") == "false"


@pytest.mark.parametrize("name", FMI3)
def test_shared_variables_keep_their_value_references(fmus3, name):
    old = {sv.get("name"): (sv.get("valueReference"), sv.get("causality"))
           for sv in _xml(fmus3[0][name]).find("ModelVariables")}
    new = {v.get("name"): (v.get("valueReference"), v.get("causality")) for v in _xml(fmus3[1][name]).find(
        "ModelVariables")}
    assert {n: new[n] for n in old} == old
    assert set(new) - set(old) == {"time", "n_points", SHAPE[name]}
