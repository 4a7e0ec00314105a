"""Helpers of the FMI 3.0 FMU tests: the built FMUs' paths, an fmpy FMU3Slave wrapper that captures the log
and returns statuses, the paper's torque input, and the FMI 3.0 C host."""
import subprocess
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

from fmu_support import ROOT, c_compiler, torque, unzipped

FMI3 = ("SliderCrank", "SpinUp")
SHAPE = {"SliderCrank": "rod_deflection", "SpinUp": "beam_deflection"}
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4


def fmi3_paths(dest):
    paths = {name: Path(dest) / "fmi3" / f"{name}.fmu" for name in FMI3}
    missing = [str(p) for p in paths.values() if not p.is_file()]
    assert not missing, f"the build wrote no FMI 3.0 FMUs: {missing}"
    return paths


def status_of(call, *args):
    """The status of an fmpy call (fmpy raises on error, discard and fatal)."""
    try:
        call(*args)
        return OK
    except FMICallException as exc:
        return exc.status


class Instance3:
    """One FMI 3.0 instance through fmpy's FMU3Slave, with the FMU's log messages captured as
    (status, category, message). ``n_points``: set in configuration mode; ``init``: initialize at t = 0."""

    def __init__(self, fmu_path, name="inst3", logging_on=False, n_points=None, init=True, stop_time=None):
        self.md = read_model_description(str(fmu_path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages = []
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=str(unzipped(fmu_path)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(loggingOn=logging_on, logMessage=self._log)
        self.t = 0.0
        self.n_points = 11
        if n_points is not None:
            self.configure(n_points)
        if init:
            self.fmu.enterInitializationMode(startTime=0.0, stopTime=stop_time)
            self.fmu.exitInitializationMode()

    def _log(self, env, status, category, message):
        self.messages.append((status, category.decode(), message.decode()))

    def errors(self):
        return [m for s, _, m in self.messages if s >= ERROR]

    def configure(self, n_points):
        self.fmu.enterConfigurationMode()
        self.fmu.setUInt64([self.vr["n_points"]], [n_points])
        self.fmu.exitConfigurationMode()
        self.n_points = n_points

    def get(self, names):
        return self.fmu.getFloat64([self.vr[n] for n in names])

    def shape(self, name):
        return np.array(self.fmu.getFloat64([self.vr[SHAPE[name]]], nValues=self.n_points))

    def set(self, **values):
        for name, value in values.items():
            self.fmu.setFloat64([self.vr[name]], [float(value)])

    def step(self, h):
        result = self.fmu.doStep(self.t, h)
        self.t = self.t + h
        return result

    def close(self):
        self.fmu.freeInstance()


def torque_input(stop, n=2001):
    """The paper's torque law as an fmpy input table (held between rows)."""
    ts = np.linspace(0.0, stop, n)
    return np.array([(t, torque(t)) for t in ts], dtype=[("time", float), ("crank_torque", float)])


def compile_fmi3_host(dest):
    exe = Path(dest) / "fmi3_host"
    proc = subprocess.run(c_compiler() + ["-O1", "-g", "-Wall", "-Wextra", "-Werror",
                           f"-I{ROOT / 'fmu_src' / 'c' / 'fmi3'}", "-o", str(exe),
                           str(ROOT / "tests" / "c_host" / "fmi3_host.c"), "-ldl", "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe
