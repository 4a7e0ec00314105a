"""The plan: what the builder answers the FMU's C core for one set of parameter values, and what
resources/plan.bin holds for the start values (read by fmu_src/c/plan.c; the layout is in docs/fmu.md).

A container (records.py), magic ``ANCFPLAN``, version 1. Numpy-free (an error plan is written where numpy
cannot be imported); arrays are anything with ``tobytes`` (numpy) or sequences of numbers.
"""
from __future__ import annotations

import struct
from array import array
from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

from .records import Container, Reader, iter_tags, read_container, string, value

MAGIC = b"ANCFPLAN"
VERSION = 1
(FAMILY, F, I, S0, SI0, INPUTS, OUTPUTS, CALCULATED, MESSAGE, TEMPLATE, ERROR, T0, DIGEST, INFO_T, CHECKSUM,
 ENV_ERROR, INFO_MESSAGE) = range(1, 18)


@dataclass
class Template:
    """A message of the native entries, number ``code`` (the value of the info slot INFO_MESSAGE names, or
    the status when the plan has no such slot): printf ``text`` (%g %e %f %d with flags, width and
    precision) whose directives take the values of the info slots ``args``, in order."""

    code: int
    text: str
    args: Tuple[int, ...] = ()


@dataclass
class Plan:
    family: str = ""
    F: Sequence[float] = ()
    I: Sequence[int] = ()
    S0: Sequence[float] = ()
    SI0: Sequence[int] = ()
    input_vrs: Sequence[int] = ()
    output_vrs: Sequence[int] = ()
    calculated: List[Tuple[int, int, object]] = field(default_factory=list)   # (vr, type code, value)
    messages: List[Tuple[int, str]] = field(default_factory=list)             # (FMI status, text)
    templates: List[Template] = field(default_factory=list)
    info_t: int = 0
    info_message: Optional[int] = None
    digest: int = 0
    t0: Optional[float] = None
    error: Optional[str] = None       # the parameters make no model (instead of everything else)
    env_error: Optional[str] = None   # the builder's Python lacks something


def _numbers(values, code: str) -> bytes:
    if hasattr(values, "tobytes"):
        import numpy as np
        return np.ascontiguousarray(values, dtype="<f8" if code == "d" else "<i8").tobytes()
    return array(code, values).tobytes()


def encode(plan: Plan) -> bytes:
    c = Container(MAGIC, VERSION, checksum_tag=CHECKSUM)
    c.add(DIGEST, struct.pack("<Q", plan.digest))
    for status, text in plan.messages:
        c.add(MESSAGE, struct.pack("<I", status) + string(text))
    if plan.env_error is not None or plan.error is not None:
        c.add(ENV_ERROR if plan.env_error is not None else ERROR, string(plan.env_error or plan.error))
        return bytes(c)
    c.add(FAMILY, string(plan.family))
    c.add(F, _numbers(plan.F, "d"))
    c.add(I, _numbers(plan.I, "q"))
    c.add(S0, _numbers(plan.S0, "d"))
    c.add(SI0, _numbers(plan.SI0, "q"))
    c.add(INPUTS, array("I", plan.input_vrs).tobytes())
    c.add(OUTPUTS, array("I", plan.output_vrs).tobytes())
    for vr, type_code, v in plan.calculated:
        c.add(CALCULATED, struct.pack("<IB", vr, type_code) + value(type_code, v))
    for t in plan.templates:
        c.add(TEMPLATE, struct.pack(f"<qI{len(t.args)}I", t.code, len(t.args), *t.args) + string(t.text))
    c.add(INFO_T, struct.pack("<I", plan.info_t))
    if plan.info_message is not None:
        c.add(INFO_MESSAGE, struct.pack("<I", plan.info_message))
    if plan.t0 is not None:
        c.add(T0, struct.pack("<d", plan.t0))
    return bytes(c)


def decode(data: bytes) -> Plan:
    """The plan in ``data`` (for tests and tools; the FMU reads it in C)."""
    _, records = read_container(data, MAGIC)
    by = {}
    for tag, payload in records:
        by.setdefault(tag, []).append(payload)
    one = lambda tag: by.get(tag, [None])[0]          # noqa: E731
    plan = Plan(digest=struct.unpack("<Q", one(DIGEST))[0])
    plan.messages = [(struct.unpack_from("<I", p)[0], Reader(p[4:]).string()) for p in iter_tags(records, MESSAGE)]
    for tag, attr in ((ERROR, "error"), (ENV_ERROR, "env_error")):
        if one(tag) is not None:
            setattr(plan, attr, Reader(one(tag)).string())
    if plan.error is not None or plan.env_error is not None:
        return plan
    plan.family = Reader(one(FAMILY)).string()
    plan.F, plan.S0 = array("d", one(F)), array("d", one(S0))
    plan.I, plan.SI0 = array("q", one(I)), array("q", one(SI0))
    plan.input_vrs, plan.output_vrs = list(array("I", one(INPUTS))), list(array("I", one(OUTPUTS)))
    for p in iter_tags(records, CALCULATED):
        r = Reader(p)
        vr, type_code = r.take("I"), r.take("B")
        plan.calculated.append((vr, type_code, r.value(type_code)))
    for p in iter_tags(records, TEMPLATE):
        r = Reader(p)
        code, n = r.take("q"), r.take("I")
        args = tuple(r.take("I") for _ in range(n))
        plan.templates.append(Template(code, r.string(), args))
    plan.info_t = struct.unpack("<I", one(INFO_T))[0]
    if one(INFO_MESSAGE) is not None:
        plan.info_message = struct.unpack("<I", one(INFO_MESSAGE))[0]
    if one(T0) is not None:
        plan.t0 = struct.unpack("<d", one(T0))[0]
    return plan
