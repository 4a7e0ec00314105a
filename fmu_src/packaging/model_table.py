"""resources/model.bin: what the FMU's C core knows of the FMU (fmu_src/c/model.h): its variables with their
start values, its log categories, its native family and its builder, from the slave's declarations."""
from __future__ import annotations

import struct

from fmu_src.runtime.builder import REQUIREMENTS
from fmu_src.runtime.records import REAL_ARRAY, Container, string, type_code, value

MAGIC = b"ANCFMODL"
NAME, GUID, FAMILY, BUILDER, VARIABLE, CATEGORY, REQUIRES = range(1, 8)
CAUSALITY = {"parameter": 1, "calculated": 2, "input": 3, "output": 4, "structural": 5}
#: the log categories every FMU declares (FMI 2.0, section 2.2.4); debug messages are logEvents
LOG_CATEGORIES = (
    ("logEvents", "Debug messages: the plan and the builder, the native initialization, FMU states"),
    ("logStatusWarning", "Messages with status fmi2Warning (always logged)"),
    ("logStatusDiscard", "Messages with status fmi2Discard (always logged)"),
    ("logStatusError", "Messages with status fmi2Error (always logged)"),
    ("logStatusFatal", "Messages with status fmi2Fatal (always logged)"),
    ("logAll", "All messages"),
)


def _start(var) -> object:
    if var.kind in ("calculated", "output"):
        return "" if var.type is str else 0
    return var.start


def model_table(cls, guid: str, runtime_module: str, slave_module: str, fmi3: bool = False) -> bytes:
    """The bytes of resources/model.bin for slave class ``cls`` (``fmi3``: of its FMI 3.0 build, with the
    FMI 3.0-only variables; an array's start value is the value reference of its size)."""
    c = Container(MAGIC)
    c.add(NAME, string(cls.__name__))
    c.add(GUID, string(guid))
    c.add(FAMILY, string(cls.FAMILY))
    c.add(BUILDER, string(f"{runtime_module}.builder") + string(slave_module) + string(cls.__name__))
    c.add(REQUIRES, string(REQUIREMENTS))
    variables = cls.declared(fmi3)
    vrs = {v.name: vr for vr, v in enumerate(variables)}
    for vr, var in enumerate(variables):
        code = type_code(var)
        start = struct.pack("<I", vrs[var.dimension]) if code == REAL_ARRAY else value(code, _start(var))
        c.add(VARIABLE, struct.pack("<IBB", vr, code, CAUSALITY[var.kind]) + string(var.name) + start)
    for name, _ in LOG_CATEGORIES:
        c.add(CATEGORY, string(name))
    return bytes(c)
