"""resources/plan.bin: the plan for the FMU's start values, made at build time by the FMU's own builder on the
staged sources, with the protocol the C core uses (fmu_src/c/builder.c). At run time the core uses it when
every parameter equals its start value and starts no process.

The build's run also proves that the bundle is self-contained: the original module names (ancf_model,
fmu_src, pythonfmu) are blocked in it, so an import that escaped the renaming fails the build.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

from fmu_src.runtime.builder import BOOTSTRAP, encode_request
from fmu_src.runtime.plan_format import decode
from fmu_src.runtime.records import TYPES

from .sources import LIBRARY, PYTHONFMU, RUNTIME, Staged

_BLOCK = """import importlib.abc, sys
class _Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in %r:
            raise ImportError('bundled code imports ' + name + ' by its original name')
sys.meta_path.insert(0, _Block())
"""
TIMEOUT = 900.0


def start_request(cls, t0: float) -> bytes:
    """The request of the FMU's start values (what the core sends with every parameter at its start)."""
    params = [(vr, TYPES[v.type], v.name, v.start) for vr, v in enumerate(cls.declared()) if v.kind == "parameter"]
    return encode_request(params, t0=t0, instance="build")


def build_prebuilt_plan(cls, staged: Staged, python: str = sys.executable) -> bytes:
    """The plan bytes of ``cls`` (the slave class with the build's start values) at its DefaultExperiment's
    start time, from the builder on the staged sources. RuntimeError with the builder's reason."""
    originals = (LIBRARY, RUNTIME.split(".")[0], PYTHONFMU)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["NUMBA_DISABLE_JIT"] = "1"
    cmd = [python, "-I", "-B", "-c", _BLOCK % (originals,) + BOOTSTRAP, str(staged.stage), staged.entry_module,
           staged.script_module, cls.__name__, str(os.getpid())]
    t0 = float(cls.default_experiment.start_time or 0.0)
    with tempfile.TemporaryFile() as err:
        # stdin stays open until the plan is read: the builder exits at its EOF (as with the core)
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=err, env=env,
                                cwd=str(Path(staged.stage)))
        timer = threading.Timer(TIMEOUT, proc.kill)
        timer.start()
        try:
            proc.stdin.write(start_request(cls, t0))
            proc.stdin.flush()
            data = proc.stdout.read()
            proc.stdin.close()
            proc.wait()
        finally:
            timer.cancel()
        err.seek(0)
        detail = err.read().decode(errors="replace")[-3000:]
    try:
        plan = decode(data)
    except Exception as exc:  # noqa: BLE001 - no plan: the builder itself broke
        raise RuntimeError(f"{cls.__name__}: the builder gave no plan ({exc}; exit status {proc.returncode}):\n"
                           f"{detail}") from None
    if plan.error or plan.env_error:
        raise RuntimeError(f"{cls.__name__}: the start values make no model: {plan.error or plan.env_error}")
    return data
