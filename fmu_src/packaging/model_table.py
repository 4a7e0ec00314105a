"""resources/model.bin: what the FMU's C core knows of the FMU (fmu_src/c/model.h): its variables with their
start values, its log categories, its native family and its builder, from the slave's declarations."""
from __future__ import annotations

import struct

from fmu_src.runtime.builder import REQUIREMENTS
from fmu_src.runtime.records import Container, string, value, TYPES

MAGIC = b"ANCFMODL"
NAME, GUID, FAMILY, BUILDER, VARIABLE, CATEGORY, REQUIRES = range(1, 8)
CAUSALITY = {"parameter": 1, "calculated": 2, "input": 3, "output": 4}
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


def model_table(cls, guid: str, runtime_module: str, slave_module: str) -> bytes:
    """The bytes of resources/model.bin for slave class ``cls``."""
    c = Container(MAGIC)
    c.add(NAME, string(cls.__name__))
    c.add(GUID, string(guid))
    c.add(FAMILY, string(cls.FAMILY))
    c.add(BUILDER, string(f"{runtime_module}.builder") + string(slave_module) + string(cls.__name__))
    c.add(REQUIRES, string(REQUIREMENTS))
    for vr, var in enumerate(cls.declared()):
        code = TYPES[var.type]
        c.add(VARIABLE, struct.pack("<IBB", vr, code, CAUSALITY[var.kind]) + string(var.name)
              + value(code, _start(var)))
    for name, _ in LOG_CATEGORIES:
        c.add(CATEGORY, string(name))
    return bytes(c)
