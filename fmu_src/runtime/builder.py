"""The builder process: what the FMU's C core starts (fmu_src/c/builder.c) when no plan fits the parameters.

    python -I -B -c BOOTSTRAP <resources> <this module> <slave module> <slave class> <host pid>

It reads one request (a container ``ANCFRQST``: the parameter values by name and type, the start time, the
tolerance, the instance name, the logging flag) from stdin, writes one plan (plan_format.py) to stdout and
exits. It dies with the host: PR_SET_PDEATHSIG, and an exit when its stdin reaches EOF (the core closes it
once it has the plan, or the host is gone). It writes no file (``-B``; the core sets NUMBA_DISABLE_JIT=1:
the library's kernels are never compiled here, the native init in the FMU computes the state).

Every failure is a plan: ENV_ERROR when this Python lacks what the builder needs (REQUIREMENTS), ERROR when
the parameters make no model (the reason names the parameter and its valid range). Nothing but the plan
reaches stdout.
"""
from __future__ import annotations

import importlib
import os
import struct
import sys
import threading
import traceback

#: what the builder's Python needs (the library's dependencies; numba is imported, never run); one text for
#: every message that names it
REQUIREMENTS = "python3 >= 3.9 with numpy, scipy and numba"
#: the sentence every FMU's description ends with (modelDescription.xml, documentation/index.html)
RUNTIME_NOTE = (f"Runs natively; parameters other than the start values are built by a separate {REQUIREMENTS} "
                f"(documentation/index.html).")
REQUEST_MAGIC = b"ANCFRQST"
#: what the core runs with ``python -I -B -c`` (fmu_src/c/builder.c holds the same text)
BOOTSTRAP = ("import sys, importlib\nsys.path.insert(0, sys.argv[1])\n"
             "importlib.import_module(sys.argv[2]).main(sys.argv[1:])\n")
PARAM, T0, TOLERANCE, INSTANCE, LOGGING = 1, 2, 3, 4, 5


def die_with_parent(parent: int):
    """PR_SET_PDEATHSIG (SIGKILL when the host goes), and exit now if it is gone already."""
    try:
        import ctypes
        import signal
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError, ImportError):
        pass
    if os.getppid() != parent:
        os._exit(3)


def watch_stdin(stream):
    """A thread that exits the process when stdin reaches EOF (the core closed it, or the host died)."""
    def run():
        try:
            while stream.read(65536):
                pass
        finally:
            os._exit(0)
    threading.Thread(target=run, daemon=True).start()


def read_exactly(stream, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = stream.read(n - len(data))
        if not chunk:
            raise EOFError(f"the request ended after {len(data)} of {n} bytes")
        data += chunk
    return data


def read_request(stream) -> dict:
    """{"values": {name: value}, "vrs": {name: (vr, type)}, "t0", "tolerance", "instance", "logging"}."""
    from .records import HEADER, Reader, read_container
    head = read_exactly(stream, HEADER)
    length = struct.unpack_from("<Q", head, 16)[0]
    _, records = read_container(head + read_exactly(stream, length), REQUEST_MAGIC)
    req = {"values": {}, "vrs": {}, "t0": 0.0, "tolerance": None, "instance": "", "logging": False}
    for tag, payload in records:
        r = Reader(payload)
        if tag == PARAM:
            vr, type_code = r.take("I"), r.take("B")
            name = r.string()
            req["values"][name] = r.value(type_code)
            req["vrs"][name] = (vr, type_code)
        elif tag == T0:
            req["t0"] = r.take("d")
        elif tag == TOLERANCE:
            defined, tol = r.take("B"), r.take("d")
            req["tolerance"] = tol if defined else None
        elif tag == INSTANCE:
            req["instance"] = r.string()
        elif tag == LOGGING:
            req["logging"] = bool(r.take("B"))
    return req


def encode_request(params, t0: float = 0.0, tolerance=None, instance: str = "", logging: bool = False) -> bytes:
    """The request the core writes (fmu_src/c/builder.c): ``params`` = [(vr, type code, name, value)]."""
    from .records import Container, string, value
    c = Container(REQUEST_MAGIC)
    for vr, type_code, name, v in params:
        c.add(PARAM, struct.pack("<IB", vr, type_code) + string(name) + value(type_code, v))
    c.add(T0, struct.pack("<d", t0))
    c.add(TOLERANCE, struct.pack("<Bd", tolerance is not None, tolerance or 0.0))
    c.add(INSTANCE, string(instance))
    c.add(LOGGING, struct.pack("<B", bool(logging)))
    return bytes(c)


def _environment_error(exc: ImportError) -> str:
    what = f"import {exc.name} failed: {exc}" if getattr(exc, "name", None) else str(exc)
    return (f"{what} (Python {sys.version_info[0]}.{sys.version_info[1]} at {sys.executable}; the builder needs "
            f"{REQUIREMENTS})")


def make_plan(slave_module: str, slave_class: str, req: dict):
    """The plan for the request (a plan_format.Plan, possibly an error plan)."""
    from .plan_format import Plan
    from .records import params_digest
    digest = params_digest([(vr, t, req["values"][name]) for name, (vr, t) in req["vrs"].items()])
    try:
        import numpy  # noqa: F401 - the first thing the builder needs: a clear message if it is missing
        cls = getattr(importlib.import_module(slave_module), slave_class)
    except ImportError as exc:
        return Plan(digest=digest, env_error=_environment_error(exc))
    from .status import FmiError
    try:
        return cls.build_plan(req["values"], req["t0"], digest)
    except FmiError as exc:
        return Plan(digest=digest, error=str(exc))
    except ImportError as exc:
        return Plan(digest=digest, env_error=_environment_error(exc))
    except Exception as exc:  # noqa: BLE001 - reported to the host, with the traceback
        return Plan(digest=digest, error=f"{slave_class}: unexpected {type(exc).__name__} while building the "
                                         f"model: {exc}\n{traceback.format_exc()}")


def main(argv):
    """argv: resources, this module, slave module, slave class, host pid."""
    resources, _, slave_module, slave_class, parent = argv[:5]
    die_with_parent(int(parent))
    out = sys.stdout.buffer
    sys.stdout = sys.stderr             # nothing but the plan reaches the core
    req = read_request(sys.stdin.buffer)
    watch_stdin(sys.stdin.buffer)
    from .plan_format import encode
    out.write(encode(make_plan(slave_module, slave_class, req)))
    out.flush()
    os._exit(0)                         # nothing to clean up, and no finalization racing the stdin watcher
