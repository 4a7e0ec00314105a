"""Shared FMI <-> ``ancf_model.Simulation`` mapping for the pythonfmu slaves.

This module is the only place with FMU logic. The slave scripts
(``slidercrank_fmu.py`` and ``spinup_fmu.py``) only declare their variables and
say which mechanism function builds their ``System``.

``build_fmu.py`` bundles a renamed copy of this module (``ancf_fmu_base_<fmu>``)
next to a renamed copy of the library (``ancf_model_<fmu>``) in each FMU, so that
two different FMUs never share a module in ``sys.modules``.

Status mapping under pythonfmu 0.7 (see the pythonfmu-export C++ wrapper):

* ``do_step`` returning ``True``  -> ``fmi2OK``
* ``do_step`` returning ``False`` -> ``fmi2Discard`` (there is no way for a Python
  slave to return ``fmi2Error`` from ``fmi2DoStep``)
* any Python exception -> ``fmi2Fatal``; the wrapper also drops its references to
  the Python slave object. Therefore nothing here raises, except
  ``exit_initialization_mode`` on an invalid parameter (see ``_fail_init``).

Messages queued with ``self.log`` reach the host's logger callback only when the
instance was created with ``loggingOn = fmi2True``.
"""
from __future__ import annotations

import base64
import json
import math
import sys
import traceback
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Optional, Tuple

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Initial, Fmi2Status
from pythonfmu.variables import Integer, Real, String

STATE_FORMAT = "ancf-fmu-state"
STATE_VERSION = 1

# Objects kept alive on purpose after a failed initialisation: pythonfmu 0.7
# decrements its references to the slave, its log queue and its class once when
# a Python exception reaches it, and once more in fmi2FreeInstance. These extra
# references keep that double release from freeing live objects.
_KEEP_ALIVE: List[Any] = []

# pythonfmu 0.7 (findClass in PySlaveInstance.cpp) Py_DECREFs the borrowed __dict__ of
# the slave script module once per fmi2Instantiate, before the slave's __init__ runs. A
# slave script with few functions (ours declare data only) has its module dict freed on
# the first or second instantiation ("name ... is not defined", or a segfault). So each
# slave module gets a buffer of references when its class is defined, and every instance
# adds one more, which balances the one pythonfmu takes away.
_MODULE_DICT_PINS: List[Any] = []
_PIN_BUFFER = 64


def _pin_module_dict(module_name: str, count: int = 1):
    module = sys.modules.get(module_name)
    if module is not None:
        _MODULE_DICT_PINS.extend([module.__dict__] * count)


@dataclass(frozen=True)
class Var:
    """Declaration of one FMI variable of a slave.

    kind:   "parameter", "input" or "output"
    type:   float, int or str (FMI Real, Integer, String)
    none_value: a parameter value that means "pass None to the library"
                (the library's or the case's default)
    kwarg:  keyword of the mechanism function (parameters only; "" = not passed,
            e.g. the integrator settings, which go to ``Simulation``)
    """

    name: str
    kind: str
    type: type
    start: Any
    unit: str
    description: str
    none_value: Any = None
    kwarg: Optional[str] = None
    lib_name: Optional[str] = None  # inputs/outputs: the library's name, if it differs

    @property
    def library_name(self) -> str:
        return self.name if self.lib_name is None else self.lib_name

    def library_value(self, value):
        """What the mechanism function gets for this parameter's ``value``: None for the none_value."""
        return None if (self.none_value is not None and value == self.none_value) else value


def real_param(name, start, unit, description, none_value=None, kwarg=None):
    return Var(name, "parameter", float, float(start), unit, description, none_value,
               name if kwarg is None else kwarg)


def int_param(name, start, description, none_value=None, kwarg=None):
    return Var(name, "parameter", int, int(start), "", description, none_value,
               name if kwarg is None else kwarg)


def str_param(name, start, description, none_value=None, kwarg=None):
    return Var(name, "parameter", str, str(start), "", description, none_value,
               name if kwarg is None else kwarg)


def real_input(name, unit, description, start=0.0, lib_name=None):
    return Var(name, "input", float, float(start), unit, description, lib_name=lib_name)


def real_output(name, unit, description, lib_name=None):
    return Var(name, "output", float, 0.0, unit, description, lib_name=lib_name)


def integrator_variables(h_max: float) -> Tuple[Var, ...]:
    """The integrator settings of a slave, with its own default largest internal step ``h_max``."""
    return (
        str_param("method", "generalized_alpha",
                  "Integrator: generalized_alpha (default), or a scipy solve_ivp method "
                  "RK45, DOP853, Radau, BDF, LSODA", kwarg=""),
        real_param("rho_inf", 0.9, "1", "Spectral radius at infinity of the generalized-alpha method (0..1)",
                   kwarg=""),
        real_param("h_max", h_max, "s", "Largest internal integrator step; each doStep sub-steps with "
                   "steps <= h_max and lands exactly on the communication point", kwarg=""),
        real_param("tol", 1e-6, "1", "Tolerance of the integrator (Newton / error control)", kwarg=""),
    )


class _FmuState:
    """What fmi2GetFMUstate hands out: variable values plus the library state."""

    __slots__ = ("values", "initialised", "t0", "sim", "sim_state", "sim_bytes", "_bytes")

    def __init__(self, values, initialised, t0, sim=None, sim_state=None, sim_bytes=None):
        self.values = values
        self.initialised = initialised
        self.t0 = t0
        self.sim = sim              # the Simulation the opaque state belongs to
        self.sim_state = sim_state  # sim.get_state() (in memory)
        self.sim_bytes = sim_bytes  # sim.serialize_state() (after deserialisation)
        self._bytes = None

    def to_bytes(self, model_name: str) -> bytes:
        if self._bytes is None:
            sim_bytes = self.sim_bytes
            if sim_bytes is None and self.sim_state is not None:
                # The library serialises its current state only: swap in, serialise, swap back.
                current = self.sim.get_state()
                try:
                    self.sim.set_state(self.sim_state)
                    sim_bytes = self.sim.serialize_state()
                finally:
                    self.sim.set_state(current)
            doc = {
                "format": STATE_FORMAT,
                "version": STATE_VERSION,
                "model": model_name,
                "values": self.values,
                "initialised": self.initialised,
                "t0": self.t0,
                "sim": None if sim_bytes is None else base64.b64encode(sim_bytes).decode("ascii"),
            }
            self._bytes = json.dumps(doc).encode("utf-8")
        return self._bytes

    @classmethod
    def from_bytes(cls, data: bytes, model_name: str) -> "_FmuState":
        doc = json.loads(bytes(data).decode("utf-8"))
        if doc.get("format") != STATE_FORMAT or doc.get("version") != STATE_VERSION:
            raise ValueError("not a serialized ancf FMU state (format/version mismatch)")
        if doc.get("model") != model_name:
            raise ValueError(f"serialized state belongs to FMU {doc.get('model')!r}, not {model_name!r}")
        sim = doc["sim"]
        return cls(doc["values"], bool(doc["initialised"]), float(doc["t0"]),
                   sim_bytes=None if sim is None else base64.b64decode(sim))


class AncfSlaveBase(Fmi2Slave):
    """Maps FMI variables of one slave onto one ``Simulation``.

    Subclasses set:
      VARIABLES:      tuple of Var (parameters, inputs, outputs, in FMI order)
      BUILD_DEFAULTS: dict name -> start value overrides written by build_fmu.py
      make_system:    staticmethod(**kwargs) -> System (the mechanism function)
      Simulation:     the library's Simulation class
    """

    VARIABLES: Tuple[Var, ...] = ()
    BUILD_DEFAULTS: Dict[str, Any] = {}
    make_system: Callable[..., Any] = None
    Simulation: Any = None

    # tolerance (relative to max(1, |t|)) for the check currentCommunicationPoint == FMU time
    TIME_TOLERANCE = 1e-9

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        module = sys.modules.get(cls.__module__)
        if module is not None and not any(d is module.__dict__ for d in _MODULE_DICT_PINS):
            _pin_module_dict(cls.__module__, _PIN_BUFFER)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _pin_module_dict(type(self).__module__)
        self._sim = None
        self._t0 = 0.0
        self._initialised = False
        self._inputs: Tuple[Tuple[str, str], ...] = ()
        self._output_map: Tuple[Tuple[str, str], ...] = ()
        self._out: Dict[str, float] = {}
        for var in self.VARIABLES:
            start = self.BUILD_DEFAULTS.get(var.name, var.start)
            if var.kind == "output":
                self._out[var.name] = 0.0
                self._register(var, getter=self._output_getter(var.name))
            else:
                setattr(self, var.name, var.type(start))
                self._register(var)

    # ----------------------------------------------------------------- variables
    def _output_getter(self, name):
        out = self._out
        return lambda: out[name]

    def _register(self, var: Var, getter=None):
        cls = {float: Real, int: Integer, str: String}[var.type]
        if var.kind == "parameter":
            kw = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                      initial=Fmi2Initial.exact)
        elif var.kind == "input":
            kw = dict(causality=Fmi2Causality.input, variability=Fmi2Variability.continuous)
        else:
            kw = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.continuous)
        if getter is not None:
            kw["getter"] = getter
        self.register_variable(cls(var.name, description=var.description, **kw))

    @classmethod
    def variable_units(cls) -> Dict[str, str]:
        """name -> unit of every Real variable (read by build_fmu.py)."""
        return {v.name: v.unit for v in cls.VARIABLES if v.type is float}

    # ------------------------------------------------------------- building sim
    def _library_kwargs(self) -> Dict[str, Any]:
        kwargs = {}
        for var in self.VARIABLES:
            if var.kind != "parameter" or not var.kwarg:
                continue
            value = getattr(self, var.name)
            kwargs[var.kwarg] = var.library_value(value)
        return kwargs

    def _check_parameters(self):
        """FMU-side checks before calling the library (the library checks physics)."""
        for var in self.VARIABLES:
            if var.kind != "parameter":
                continue
            value = getattr(self, var.name)
            if var.type is float and not math.isfinite(value):
                raise ValueError(f"parameter {var.name} must be finite, got {value!r}")

    def _build(self):
        self._check_parameters()
        system = type(self).make_system(**self._library_kwargs())
        sim = type(self).Simulation(system, method=self.method, rho_inf=self.rho_inf,
                                    h_max=self.h_max, tol=self.tol, t0=self._t0)
        self._sim = sim
        by_lib = {v.library_name: v.name for v in self.VARIABLES if v.kind == "input"}
        missing = [n for n in system.input_names if n not in by_lib]
        if missing:
            raise ValueError(f"the library system needs inputs {missing} that this FMU does not declare")
        # (FMU variable name, library input name) of the inputs the system uses
        self._inputs = tuple((by_lib[n], n) for n in system.input_names)
        self._output_map = tuple((v.name, v.library_name) for v in self.VARIABLES if v.kind == "output")
        unknown = [lib for _, lib in self._output_map if lib not in system.output_names]
        if unknown:
            raise ValueError(f"the library system has no outputs {unknown}")
        self._push_inputs(check=False)
        self._update_outputs()

    def _structural_values(self):
        return tuple(getattr(self, v.name) for v in self.VARIABLES if v.kind == "parameter")

    def _update_outputs(self):
        values = self._sim.outputs()
        out = self._out
        for name, lib in self._output_map:
            out[name] = float(values[lib])

    def _push_inputs(self, check=True) -> Optional[str]:
        """Hand the held input values to the library. Returns an error message or None."""
        for name, lib in self._inputs:
            value = float(getattr(self, name))
            if check and not math.isfinite(value):
                return f"input {name} is not finite ({value!r}); step rejected, state unchanged"
            try:
                self._sim.set_input(lib, value)
            except ValueError as exc:
                return f"input {name}: {exc}"
        return None

    # -------------------------------------------- get/set (errors -> fmi2Fatal, no crash)
    def _guard(self, what, fn, vrs, *args):
        try:
            return fn(vrs, *args)
        except Exception as exc:  # noqa: BLE001
            names = [self.vars[vr].name if vr in self.vars else f"<valueReference {vr}>" for vr in vrs]
            self._raise_to_host(f"{self.modelName}: {what} of {names} failed: {exc}")

    def set_real(self, vrs, values):
        self._guard("fmi2SetReal", super().set_real, vrs, values)

    def set_integer(self, vrs, values):
        self._guard("fmi2SetInteger", super().set_integer, vrs, values)

    def set_boolean(self, vrs, values):
        self._guard("fmi2SetBoolean", super().set_boolean, vrs, values)

    def set_string(self, vrs, values):
        self._guard("fmi2SetString", super().set_string, vrs, values)

    def get_real(self, vrs):
        return self._guard("fmi2GetReal", super().get_real, vrs)

    def get_integer(self, vrs):
        return self._guard("fmi2GetInteger", super().get_integer, vrs)

    def get_boolean(self, vrs):
        return self._guard("fmi2GetBoolean", super().get_boolean, vrs)

    def get_string(self, vrs):
        return self._guard("fmi2GetString", super().get_string, vrs)

    # ----------------------------------------------------------- FMI callbacks
    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        self._t0 = float(start_time)

    def exit_initialization_mode(self):
        try:
            self._build()
        except Exception as exc:  # noqa: BLE001 - every failure becomes an FMI status
            self._fail_init(exc)
        self._initialised = True

    def _changed_parameters(self) -> str:
        changed = [f"{v.name}={getattr(self, v.name)!r}" for v in self.VARIABLES
                   if v.kind == "parameter" and getattr(self, v.name) != self.BUILD_DEFAULTS.get(v.name, v.start)]
        return ", ".join(changed) if changed else "none"

    def _fail_init(self, exc: Exception):
        self._raise_to_host(f"{self.modelName}: initialisation failed: {exc} "
                            f"(parameters changed from their defaults: {self._changed_parameters()})")

    def _raise_to_host(self, msg: str):
        """Log ``msg`` and raise: pythonfmu 0.7 turns the exception into fmi2Fatal.

        There is no fmi2Error path for a Python slave. pythonfmu also releases its
        references to this object, its log queue and its class twice (now and again in
        fmi2FreeInstance); the extra references below keep that from freeing live objects,
        so the host can still call fmi2FreeInstance safely.
        """
        self.log(msg, Fmi2Status.error)
        _KEEP_ALIVE.append((self, self, self.log_queue, self.log_queue, type(self), type(self)))
        raise RuntimeError(msg) from None

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            return self._do_step(current_time, step_size)
        except Exception:  # noqa: BLE001 - never let an exception reach pythonfmu (fmi2Fatal)
            self.log(f"{self.modelName}: unexpected error in doStep at t={current_time!r}:\n"
                     f"{traceback.format_exc()}", Fmi2Status.error)
            return False

    def _do_step(self, current_time: float, step_size: float) -> bool:
        sim = self._sim
        if sim is None:
            self.log("doStep called before initialisation", Fmi2Status.error)
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self.log(f"doStep: communicationStepSize must be positive and finite, got {step_size!r}",
                     Fmi2Status.error)
            return False
        if not (math.isfinite(current_time)
                and abs(current_time - sim.t) <= self.TIME_TOLERANCE * max(1.0, abs(sim.t))):
            self.log(f"doStep: currentCommunicationPoint {current_time!r} does not match the FMU time "
                     f"{sim.t!r}", Fmi2Status.error)
            return False
        err = self._push_inputs()
        if err is not None:
            self.log(err, Fmi2Status.error)
            return False
        res = sim.advance_to(current_time + step_size)
        if not res.success:
            self.log(f"doStep from t={current_time!r} with step {step_size!r} discarded, state rolled "
                     f"back to t={sim.t!r}: {res.message}", Fmi2Status.discard)
            return False
        self._update_outputs()
        return True

    def terminate(self):
        pass

    # ------------------------------------------------------------ FMU state
    def _values(self) -> Dict[str, Any]:
        vals = {}
        for var in self.VARIABLES:
            vals[var.name] = self._out[var.name] if var.kind == "output" else getattr(self, var.name)
        return vals

    def _get_fmu_state(self):
        sim = self._sim
        return _FmuState(self._values(), self._initialised, self._t0, sim=sim,
                         sim_state=None if sim is None else sim.get_state())

    def _set_fmu_state(self, state):
        try:
            self._apply_fmu_state(state)
        except Exception as exc:  # noqa: BLE001
            self._raise_to_host(f"{self.modelName}: fmi2SetFMUstate failed: {exc}")

    def _apply_fmu_state(self, state):
        if not isinstance(state, _FmuState):
            raise TypeError("not an FMU state of this FMU")
        old_structure = self._structural_values()
        for var in self.VARIABLES:
            if var.name not in state.values:
                continue
            value = state.values[var.name]
            if var.kind == "output":
                continue
            setattr(self, var.name, var.type(value))
        self._t0 = state.t0
        self._initialised = state.initialised
        if not state.initialised:
            self._sim = None
            return
        if self._sim is None or self._structural_values() != old_structure:
            self._build()
        if state.sim_state is not None:
            self._sim.set_state(state.sim_state)
        else:
            self._sim.deserialize_state(state.sim_bytes)
        for var in self.VARIABLES:
            if var.kind == "output" and var.name in state.values:
                self._out[var.name] = float(state.values[var.name])

    # pythonfmu calls these two on the class
    @classmethod
    def _fmu_state_to_bytes(cls, state) -> bytes:
        return state.to_bytes(cls.__name__)

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes):
        # Errors here cannot be logged (no instance); pythonfmu reports fmi2Fatal with the message.
        return _FmuState.from_bytes(data, cls.__name__)


