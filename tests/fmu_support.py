"""Shared helpers of the FMU tests (tests/fmu/, tests/test_cosim.py): one build of the FMUs per test session,
an fmpy FMU2Slave wrapper that captures the log, the C host, and library runs to compare with.

The build is fmu_src.packaging (imported from the repository's root, which this module puts on sys.path).
The FMUs' builder process (the python3 that builds the model for parameters other than the start values)
is the FMU's frozen builder when PyInstaller is installed (the default build), else this Python
(``ANCF_FMU_PYTHON``, set for the whole session: it has numpy, scipy and numba). The FMUs link
the library's native entries (ancf_model.native.cfuncs), compiled ahead of time by the build (cached)."""
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from fmpy import extract, read_model_description
from fmpy import fmi2 as _fmi2
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
from fmu_src.packaging.binary import find_c_compiler, link_command  # noqa: E402
from fmu_src.packaging.build import build  # noqa: E402
from fmu_src.packaging.cross_check import write_cross_check  # noqa: E402
from fmu_src.packaging.slaves import fmu_parameters, with_cross_check  # noqa: E402
from ancf_model.drives import crank_torque_law  # noqa: E402
from ancf_model.mechanisms import slider_crank, spin_up  # noqa: E402
from ancf_model.simulation import Simulation  # noqa: E402

SHORT = {"SliderCrank": 0.2, "SpinUp": 0.5}    # cross-check horizons for the tests [s]
ENV_PYTHON, ENV_TIMEOUT = "ANCF_FMU_PYTHON", "ANCF_FMU_BUILDER_TIMEOUT"
os.environ[ENV_PYTHON] = sys.executable           # the builder process of every FMU in this session
FMI_OK, FMI_WARNING, FMI_DISCARD, FMI_ERROR, FMI_FATAL = 0, 1, 2, 3, 4
SC_OUT = ("rod_midpoint_deflection", "crank_angle", "crank_speed", "slider_position", "slider_velocity")
SU_OUT = ("tip_transverse_deflection", "tip_longitudinal_deflection", "midpoint_transverse_deflection",
          "hub_angle", "hub_speed", "hub_drive_torque")

_BUILT = {}

#: the slider-crank plant of the co-simulation loop tests (a coarse Model B, 4 rod elements, 2 ms steps, the
#: configuration model = "auto" picks at accuracy 0.03), pinned so that those tests do not follow the selection
COARSE_PLANT = dict(model="B", formulation="cma_average_strain", rod_elements=4, rod_modes=0, crank_elements=1,
                    h_max=2e-3, rho_inf=0.7)


def built_fmus(tmp_path_factory, runtime="auto"):
    """(dest, {name: path} of the mechanisms): the FMUs (and the SSP) and short cross-check files of the
    mechanisms, built once per session. ``runtime`` "auto" is the command line's default (self-contained where
    PyInstaller is installed, as the FMUs a user builds): every FMU test runs on the FMUs users get; "host"
    is the light flavour, for the tests of its python3 builder."""
    if runtime not in _BUILT:
        try:
            link_command()
        except RuntimeError as exc:
            import pytest
            pytest.skip(f"the FMU binary cannot be built: {exc}")
        dest = tmp_path_factory.mktemp(f"fmus_{runtime}")
        paths = build(dest=dest, cross_check=False, verbose=False, runtime=runtime, fmi3=runtime == "auto")
        mechanisms = with_cross_check()
        for name in mechanisms:
            write_cross_check(name, dest, stop_time=SHORT[name])
        # the mechanisms; the SpeedController FMU and the SSP are in dest too (tests/test_cosim.py)
        _BUILT[runtime] = (dest, {name: paths[name] for name in mechanisms})
    return _BUILT[runtime]


def unzipped(path):
    """One extracted copy of an FMU per session (fmpy's extract makes a new temp dir each time)."""
    key = ("unzip", str(path))
    if key not in _BUILT:
        _BUILT[key] = Path(extract(str(path)))
    return _BUILT[key]


class Instance:
    """One FMU instance through fmpy's FMU2Slave, with the FMU's log messages captured as
    (status, category, message)."""

    def __init__(self, fmu_path, name="inst", params=None, unzip=None, init=True, start_time=0.0, logging_on=True):
        self.md = read_model_description(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.unzip = str(unzip or unzipped(fmu_path))
        self.messages = []
        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(self._log)
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_fmi2.calloc)
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_fmi2.free)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=logging_on)
        self.t = start_time
        if init:
            self.initialize(params or {}, start_time)

    def _log(self, env, inst, status, category, message):
        self.messages.append((status, category.decode(), message.decode()))

    def errors(self):
        return [m for s, c, m in self.messages if s >= FMI_ERROR]

    def set(self, **values):
        for name, value in values.items():
            t = self.types[name]
            if t == "Real":
                self.fmu.setReal([self.vr[name]], [float(value)])
            elif t == "Integer":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            else:
                self.fmu.setString([self.vr[name]], [str(value)])

    def initialize(self, params, start_time=0.0):
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(**params)
        self.fmu.exitInitializationMode()

    def get(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def step(self, h):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t = self.t + h

    def close(self):
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()


def fresh_instance_works(path, name):
    """A new instance in this process initializes and steps (after an error in another one)."""
    inst = Instance(path, name="fresh", logging_on=False)
    try:
        if name == "SliderCrank":
            inst.set(crank_torque=0.01)
        inst.step(1e-3)
        inst.step(1e-3)
        return all(np.isfinite(inst.get(SC_OUT if name == "SliderCrank" else SU_OUT))) and not inst.errors()
    finally:
        inst.close()


#: a Python host (fmpy's FMU2Slave) in its own process: argv = fmu path, unzip dir, ...; prints "ok" and the
#: first output of each after three steps
FMPY_WORKER = r"""
import sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
out = []
for path, unzip in zip(sys.argv[1::2], sys.argv[2::2]):
    md = read_model_description(path)
    vr = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="p")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    for k in range(3):
        fmu.doStep(k * 1e-3, 1e-3)
    out.append(fmu.getReal(vr)[0])
    fmu.terminate()
    fmu.freeInstance()
print("ok", *out)
"""


#: the paper's crank torque law M(t) = 0.01 (1 - exp(-t/0.167)) N m for t <= 0.7 s, 0 after
torque = crank_torque_law()


def lockstep(inst, sim, outputs, h, n, fmu_input, lib_input, law):
    """Step the FMU and a library Simulation side by side with the same held input ``law(t)``; after
    every step the outputs are the same numbers, bit for bit (the FMU's binary runs the library's entries
    compiled ahead of time, the library the same entries through numba's JIT)."""
    t = 0.0
    for _ in range(n):
        value = law(t)
        inst.set(**{fmu_input: value})
        inst.step(h)
        sim.set_input(lib_input, value)
        assert sim.advance_to(t + h).success
        t = t + h
        ref = [sim.outputs()[o] for o in outputs]
        got = inst.get(outputs)
        assert got == ref, (t, got, ref)


def fmpy_command():
    """The fmpy command line of this Python (its console script, else ``python -m fmpy``)."""
    fmpy_exe = Path(sys.executable).with_name("fmpy")
    return [str(fmpy_exe)] if fmpy_exe.exists() else [sys.executable, "-m", "fmpy"]


def lib_sim(name, mech=None, **integ):
    """A library Simulation with the FMU's default model and internal step unless given."""
    params, defaults = fmu_parameters(name)        # the FMU's configuration at its start values
    explicit = {k: v for k, v in params.items() if v is not None and k in ("model", "formulation")}
    if name == "SliderCrank":
        explicit.update({k: params[k] for k in ("crank_elements", "rod_elements", "rod_modes") if params.get(k)
                         is not None})
    else:
        explicit.update({k: params[k] for k in ("elements", "modes") if params.get(k) is not None})
    given = dict(mech or {})
    mech = {**explicit, **given}
    if mech.get("model") != explicit.get("model"):       # another model: its own formulation and mesh
        mech = dict(given)
    integ = {"h_max": defaults["h_max"], "rho_inf": defaults["rho_inf"], **integ}
    system = slider_crank(crank_torque="input", **mech) if name == "SliderCrank" else spin_up(**mech)
    return Simulation(system, **integ)


# ----------------------------------------------------------------------------- the C host
def c_compiler():
    """The compiler command of the test hosts: cc, gcc or clang on PATH, else zig's (the test extra), else None."""
    found = find_c_compiler()
    if found:
        return [found]
    import importlib.util
    return [sys.executable, "-m", "ziglang", "cc"] if importlib.util.find_spec("ziglang") else None


def compile_c_host(dest):
    cc = c_compiler()
    exe = Path(dest) / "fmu_host"
    proc = subprocess.run(cc + ["-O1", "-g", "-Wall", "-Wextra", "-Werror", "-o", str(exe),
                                str(ROOT / "tests" / "c_host" / "fmu_host.c"), "-ldl", "-pthread"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe


def scrubbed_env(**extra):
    """The environment of a plain C tool: no LD_PRELOAD, no PYTHONPATH, no Python home or venv, no builder
    Python (``extra`` adds what a test needs)."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("LD_PRELOAD", "LD_LIBRARY_PATH", "PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV",
                        "PYTHONSTARTUP", "PYTHONMALLOC", ENV_PYTHON, ENV_TIMEOUT)}
    env["PATH"] = "/usr/local/bin:/usr/bin:/bin"
    env.update(extra)
    return env


def c_host_args(fmu_path, input_name, input_value, outputs, unzip=None):
    """fmu_host arguments of one FMU: binary, guid, resource URI, input vr (-1: none) and value, output vrs."""
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = Path(unzip or unzipped(fmu_path))
    return [str(unzip / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"), md.guid,
            (unzip / "resources").as_uri(), str(vr[input_name] if input_name else -1), repr(float(input_value))] + \
        [str(vr[o]) for o in outputs]


def parse_c_host(stdout):
    """{fmu index: rows [t, y...]} from fmu_host's output."""
    rows = {}
    for line in stdout.splitlines():
        parts = line.split()
        rows.setdefault(int(parts[0]), []).append([float(x) for x in parts[1:]])
    return rows


def max_rel_error(y, y_ref):
    """max |y - y_ref| / max |y_ref|"""
    y, y_ref = np.asarray(y), np.asarray(y_ref)
    return float(np.max(np.abs(y - y_ref)) / np.max(np.abs(y_ref)))


__all__ = ["ROOT", "SHORT", "FMI_OK", "FMI_WARNING", "FMI_DISCARD", "FMI_ERROR", "FMI_FATAL", "SC_OUT",
           "SU_OUT", "ENV_PYTHON", "ENV_TIMEOUT", "built_fmus", "unzipped", "Instance", "fresh_instance_works", "FMPY_WORKER", "torque",
           "lockstep",
           "fmpy_command", "lib_sim", "c_compiler", "compile_c_host", "scrubbed_env", "c_host_args", "parse_c_host",
           "max_rel_error", "slider_crank", "spin_up", "Simulation", "math", "shutil"]
