"""The slaves a ``CoSimulation`` couples: an FMU through fmpy's ``FMU2Slave``, or the same model in this
process (``LibrarySlave``: a ``Simulation`` or a ``control.SampledController``, the objects an FMU of this
project maps onto, so that both give the same numbers; the in-process one skips the FMI calls, for sweeps).

A slave has ``inputs`` and ``outputs`` (names of Real variables), ``set({name: value})``,
``get([names]) -> [values]``, ``do_step(t, h) -> bool`` (False: the slave discarded the step and is where
it was), ``get_state()``/``set_state(state)`` (a complete snapshot: restoring it and stepping again gives
the same numbers), ``nominal(name)`` (a typical magnitude) and ``last_message()``.
"""
import math
from typing import Dict, Optional


class LibrarySlave:
    """A library model as a slave. ``inputs``/``outputs``: {slave variable name: library name}."""

    def __init__(self, sim, inputs: Dict[str, str], outputs: Dict[str, str], nominals: Optional[Dict[str, float]] = None):
        self.sim = sim
        self.input_map, self.output_map = dict(inputs), dict(outputs)
        self.inputs, self.outputs = tuple(self.input_map), tuple(self.output_map)
        self._nominal = dict(nominals or {})
        self._values = {}
        self._message = ""

    def set(self, values):
        for name, value in values.items():
            self._values[name] = float(value)
            self.sim.set_input(self.input_map[name], float(value))

    def get(self, names):
        out = self.sim.outputs()
        return [self._values[n] if n in self.input_map else float(out[self.output_map[n]]) for n in names]

    def do_step(self, t, h):
        if abs(t - self.sim.t) > 1e-9 * max(1.0, abs(t)):
            raise ValueError(f"do_step from t = {t!r}, but the slave is at t = {self.sim.t!r}")
        result = self.sim.advance_to(t + h)
        self._message = "" if result.success else result.message
        return bool(result.success)

    def get_state(self):
        return (self.sim.get_state(), dict(self._values))

    def set_state(self, state):
        sim_state, values = state
        self.sim.set_state(sim_state)
        self._values = dict(values)

    def nominal(self, name):
        return self._nominal.get(name, 1.0)

    def last_message(self):
        return self._message

    def close(self):
        pass


class FmuSlave:
    """An FMI 2.0 co-simulation FMU through fmpy's ``FMU2Slave``, instantiated, its ``parameters`` set and
    initialised at ``start_time``. Errors and discards are logged and kept (``messages``)."""

    def __init__(self, path, name=None, parameters: Optional[Dict[str, object]] = None, start_time=0.0,
                 unzip_dir=None, logging=False):
        from fmpy import extract, read_model_description
        from fmpy import fmi2
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        self.path = str(path)
        self.md = read_model_description(self.path)
        self.name = name or self.md.modelName
        variables = {v.name: v for v in self.md.modelVariables}
        self._vars = variables
        self.vr = {n: v.valueReference for n, v in variables.items()}
        self.inputs = tuple(n for n, v in variables.items() if v.causality == "input" and v.type == "Real")
        self.outputs = tuple(n for n, v in variables.items() if v.causality == "output" and v.type == "Real")
        self.messages = []
        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(self._log)
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmi2.free)
        self.unzip_dir = str(unzip_dir or extract(self.path))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip_dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=logging)
        try:
            self.fmu.setupExperiment(startTime=start_time)
            self.fmu.enterInitializationMode()
            self._set_parameters(parameters or {})
            self.fmu.exitInitializationMode()
        except Exception as exc:
            errors = "; ".join(m for s, m in self.messages if s >= 3) or str(exc)
            self.fmu.freeInstance()
            raise ValueError(errors if errors.startswith(self.name) else f"{self.name}: {errors}") from None
        self._states = []

    def _log(self, env, instance, status, category, message):
        self.messages.append((int(status), message.decode(errors="replace")))

    def _set_parameters(self, parameters):
        for name, value in parameters.items():
            var = self._vars.get(name)
            if var is None or var.causality not in ("parameter", "input"):
                known = [n for n, v in self._vars.items() if v.causality in ("parameter", "input")]
                raise ValueError(f"{self.name} has no parameter {name!r}; its parameters and inputs are {known}")
            vr = [var.valueReference]
            if var.type == "Real":
                self.fmu.setReal(vr, [float(value)])
            elif var.type in ("Integer", "Enumeration"):
                self.fmu.setInteger(vr, [int(value)])
            elif var.type == "Boolean":
                self.fmu.setBoolean(vr, [bool(value)])
            else:
                self.fmu.setString(vr, [str(value)])

    def set(self, values):
        self.fmu.setReal([self.vr[n] for n in values], [float(v) for v in values.values()])

    def get(self, names):
        return list(self.fmu.getReal([self.vr[n] for n in names]))

    def do_step(self, t, h):
        from fmpy.fmi2 import fmi2Discard
        from fmpy.fmi1 import FMICallException
        try:
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except FMICallException as exc:
            if exc.status == fmi2Discard:
                return False
            errors = "; ".join(m for s, m in self.messages[-5:] if s >= 3)
            raise RuntimeError(f"{self.name}: fmi2DoStep from t = {t!r} failed ({errors or exc})") from None
        return True

    def get_state(self):
        state = self.fmu.getFMUstate()
        self._states.append(state)
        if len(self._states) > 4:                  # keep the last few; a master restores only the newest
            self.fmu.freeFMUstate(self._states.pop(0))
        return state

    def set_state(self, state):
        self.fmu.setFMUstate(state)

    def nominal(self, name):
        nominal = getattr(self._vars[name], "nominal", None)
        try:
            value = float(nominal)
        except (TypeError, ValueError):
            return 1.0
        return abs(value) if math.isfinite(value) and value != 0 else 1.0

    def last_message(self):
        for status, message in reversed(self.messages):
            if status >= 2:
                return message
        return ""

    def close(self):
        fmu, self.fmu = self.fmu, None
        if fmu is None:
            return
        for state in self._states:
            fmu.freeFMUstate(state)
        self._states = []
        try:
            fmu.terminate()
        finally:
            fmu.freeInstance()

