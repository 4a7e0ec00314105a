"""All FMI logic of the cms-ancf-fmu FMUs: the variables of a slave mapped onto one ``ancf_model.Simulation``,
and the binding that our FMI 2.0 binary (``fmu_src/c/``) calls.

The slave scripts (``slidercrank_fmu.py``, ``spinup_fmu.py``) only declare their variables and say which
mechanism function builds their ``System``. ``build_fmu.py`` bundles a renamed copy of this module
(``ancf_fmu_base_<hash>``), of the library (``ancf_model_<hash>``) and of pythonfmu's Python side
(``pythonfmu_<hash>``) in each FMU; the hash is over the bundled source, so FMUs built from the same source
share their modules and FMUs from different sources never collide in one process.

Two parts:

* ``AncfSlaveBase`` (a pythonfmu ``Fmi2Slave``): parameters, inputs and outputs of one mechanism. A
  deliberate error (an invalid parameter, a bad ``fmi2DoStep`` argument, a state of another FMU) raises
  ``FmiError`` with a message that names the variable and its valid range. A step that the integrator
  cannot complete is rolled back and reported as a discard (``do_step`` returns False).
* ``Binding``: one per FMU instance, the object the binary calls. It implements the FMI rules that do not
  depend on the mechanism (which variable may be set when, value references, the status of every call,
  the log filter) for any pythonfmu slave, and never lets an ``Exception`` through: ``FmiError`` becomes
  fmi2Error (the call did nothing), any other exception fmi2Error with the traceback logged and the
  instance in the error state. Only a ``BaseException`` (or a broken interpreter) reaches the binary, which
  reports fmi2Fatal.

Errors and warnings always reach the host's logger; messages with status OK (debug information) only when
logging is on (``loggingOn`` / ``fmi2SetDebugLogging``).

With pythonfmu's own binary (the build's fallback when no C compiler is found) only ``AncfSlaveBase`` is
used, and pythonfmu 0.7's rules apply (an exception is fmi2Fatal; see README).
"""
from __future__ import annotations

import base64
import json
import math
import os
import sys
import traceback
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Optional, Tuple

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Initial, Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real, String

STATE_FORMAT = "ancf-fmu-state"
STATE_VERSION = 2

#: FMI statuses as the binary expects them; ERROR_STATE is fmi2Error with the instance now in the error state
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
ERROR_STATE = 13

#: FMI phases, with the bit the binary uses for each (fmu_src/c/core.h: S_INSTANTIATED ... S_ERROR)
PHASE_BITS = {"instantiated": 1, "initialization": 2, "step": 4, "terminated": 16, "error": 32}

#: the smallest positive normal double: the "min" of a quantity that must be > 0 (FMI has no open bounds)
POSITIVE = sys.float_info.min

#: set when our binary loads this module (pythonfmu 0.7's binary needs the workarounds below instead)
_OWN_BINARY = False

# pythonfmu 0.7's binary only: it decrements its references to a failed slave, its log queue and its class
# twice, and steals a reference to the slave module's __dict__ per instantiation. These extra references
# keep those objects alive. Our binary does not need them.
_KEEP_ALIVE: List[Any] = []
_MODULE_DICT_PINS: List[Any] = []
_PIN_BUFFER = 64


def _pin_module_dict(module_name: str, count: int = 1):
    module = sys.modules.get(module_name)
    if module is not None:
        _MODULE_DICT_PINS.extend([module.__dict__] * count)


class FmiError(Exception):
    """A deliberate FMI error: the call is rejected with fmi2Error and ``str(exc)`` is logged."""


# ----------------------------------------------------------------------------- declarations
@dataclass(frozen=True)
class Var:
    """Declaration of one FMI variable of a slave.

    kind:      "parameter", "input" or "output"
    type:      float, int or str (FMI Real, Integer, String)
    kwarg:     keyword of the mechanism function (parameters only; "" = a ``Simulation`` setting)
    lib_name:  inputs/outputs: the library's name, if it differs
    min, max:  valid range (Real, Integer); ``POSITIVE`` as min means "> 0"
    nominal:   typical magnitude (Real)
    choices:   valid values (String)
    derived:   the default depends on other parameters (the model letter, the data case): unless this
               parameter is set to a value other than its start value (or was given at build time), the
               mechanism function chooses it, and after fmi2ExitInitializationMode it holds the value in use
    in_use:    derived parameters: the value in use, from ``system.model_description``
    """

    name: str
    kind: str
    type: type
    start: Any
    unit: str
    description: str
    kwarg: Optional[str] = None
    lib_name: Optional[str] = None
    min: Optional[float] = None
    max: Optional[float] = None
    nominal: Optional[float] = None
    choices: Tuple[str, ...] = ()
    derived: bool = False
    in_use: Optional[Callable[[dict], Any]] = None

    @property
    def library_name(self) -> str:
        return self.name if self.lib_name is None else self.lib_name

    def range_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        what = "a finite number" if self.type is float else "an integer"
        if self.min is not None and self.max is not None and self.min != POSITIVE:
            return f"{what} in [{self.min:g}, {self.max:g}]"
        lo = None if self.min is None else ("> 0" if self.min == POSITIVE else f">= {self.min:g}")
        hi = None if self.max is None else f"<= {self.max:g}"
        parts = [p for p in (lo, hi) if p]
        return what + (" " + " and ".join(parts) if parts else "")

    def check(self, value) -> Optional[str]:
        """None if ``value`` is valid, else the reason (naming the variable and its valid range)."""
        if self.type is float:
            ok = math.isfinite(value) and (self.min is None or value >= self.min) and \
                (self.max is None or value <= self.max)
        elif self.type is int:
            ok = (self.min is None or value >= self.min) and (self.max is None or value <= self.max)
        else:
            ok = not self.choices or value in self.choices
        return None if ok else f"{self.name} = {value!r} is invalid: it must be {self.range_text()}"


def real_param(name, start, unit, description, *, kwarg=None, min=None, max=None, nominal=None, positive=False,
               derived=False, in_use=None):
    return Var(name, "parameter", float, float(start), unit, description, name if kwarg is None else kwarg,
               min=POSITIVE if positive else min, max=max, nominal=nominal, derived=derived, in_use=in_use)


def int_param(name, start, description, *, kwarg=None, min=None, max=None, derived=False, in_use=None):
    return Var(name, "parameter", int, int(start), "", description, name if kwarg is None else kwarg,
               min=min, max=max, derived=derived, in_use=in_use)


def str_param(name, start, description, *, kwarg=None, choices=(), derived=False, in_use=None):
    return Var(name, "parameter", str, str(start), "", description, name if kwarg is None else kwarg,
               choices=tuple(choices), derived=derived, in_use=in_use)


def real_input(name, unit, description, start=0.0, lib_name=None, nominal=None):
    return Var(name, "input", float, float(start), unit, description, lib_name=lib_name, nominal=nominal)


def real_output(name, unit, description, lib_name=None, nominal=None):
    return Var(name, "output", float, 0.0, unit, description, lib_name=lib_name, nominal=nominal)


def integrator_variables(h_max: float, methods=(), rho_inf: float = 0.9, derived: str = "") -> Tuple[Var, ...]:
    """The integrator settings of a slave, with its own default largest internal step ``h_max``. ``derived``
    (a text for the descriptions): method, rho_inf and h_max are derived parameters (model = "auto" chooses
    them unless they are set)."""
    return (
        str_param("method", "generalized_alpha",
                  "Integrator: generalized_alpha (default), or a scipy solve_ivp method "
                  "RK45, DOP853, Radau, BDF, LSODA" + derived, kwarg="", choices=methods, derived=bool(derived)),
        real_param("rho_inf", rho_inf, "1", "Spectral radius at infinity of the generalized-alpha method (0..1)"
                   + derived, kwarg="", min=0.0, max=1.0, derived=bool(derived)),
        real_param("h_max", h_max, "s", "Largest internal integrator step; each doStep sub-steps with "
                   "steps <= h_max and lands exactly on the communication point" + derived, kwarg="", positive=True,
                   nominal=h_max, derived=bool(derived)),
        real_param("tol", 1e-6, "1", "Relative tolerance of the scipy methods (the fixed-step generalized-alpha "
                   "method does not use it: h_max sets its accuracy). Unless set, the tolerance of "
                   "fmi2SetupExperiment, when given", kwarg="", positive=True, derived=True),
    )


# ------------------------------------------------------------------------------- FMU state
class _FmuState:
    """What fmi2GetFMUstate hands out: variable values plus the library state."""

    __slots__ = ("values", "initialised", "t0", "phase", "derivatives", "setup_tolerance", "sim", "sim_state",
                 "sim_bytes", "_bytes")

    def __init__(self, values, initialised, t0, phase, derivatives, setup_tolerance, sim=None, sim_state=None,
                 sim_bytes=None):
        self.values = values
        self.initialised = initialised
        self.t0 = t0
        self.phase = phase
        self.derivatives = derivatives
        self.setup_tolerance = setup_tolerance
        self.sim = sim              # the Simulation the opaque state belongs to
        self.sim_state = sim_state  # sim.get_state() (in memory)
        self.sim_bytes = sim_bytes  # sim.serialize_state() (after deserialisation)
        self._bytes = None

    def to_bytes(self, model_name: str) -> bytes:
        if self._bytes is None:
            sim_bytes = self.sim_bytes
            if sim_bytes is None and self.sim_state is not None:
                sim_bytes = self.sim.serialize_state(self.sim_state)
            doc = {
                "format": STATE_FORMAT,
                "version": STATE_VERSION,
                "model": model_name,
                "values": self.values,
                "initialised": self.initialised,
                "t0": self.t0,
                "phase": self.phase,
                "derivatives": self.derivatives,
                "setup_tolerance": self.setup_tolerance,
                "sim": None if sim_bytes is None else base64.b64encode(sim_bytes).decode("ascii"),
            }
            self._bytes = json.dumps(doc).encode("utf-8")
        return self._bytes

    @classmethod
    def from_bytes(cls, data: bytes, model_name: str) -> "_FmuState":
        try:
            doc = json.loads(bytes(data).decode("utf-8"))
        except (UnicodeDecodeError, ValueError):
            raise FmiError(f"fmi2DeSerializeFMUstate: not a serialized state of an ancf FMU "
                           f"({len(data)} bytes that are not its JSON format)") from None
        if not isinstance(doc, dict) or doc.get("format") != STATE_FORMAT:
            raise FmiError("fmi2DeSerializeFMUstate: not a serialized state of an ancf FMU")
        if doc.get("version") != STATE_VERSION:
            raise FmiError(f"fmi2DeSerializeFMUstate: state format version {doc.get('version')!r}; "
                           f"this FMU reads version {STATE_VERSION}")
        if doc.get("model") != model_name:
            raise FmiError(f"fmi2DeSerializeFMUstate: the state belongs to FMU {doc.get('model')!r}, "
                           f"not {model_name!r}")
        sim = doc["sim"]
        return cls(doc["values"], bool(doc["initialised"]), float(doc["t0"]), doc["phase"], doc["derivatives"],
                   doc["setup_tolerance"], sim_bytes=None if sim is None else base64.b64decode(sim))


# ------------------------------------------------------------------------------ the slave
class AncfSlaveBase(Fmi2Slave):
    """Maps the FMI variables of one slave onto one ``Simulation``.

    Subclasses set:
      VARIABLES:      tuple of Var (parameters, inputs, outputs, in FMI order)
      BUILD_DEFAULTS: dict name -> start value overrides written by build_fmu.py
      BUILD_EXPLICIT: names whose start value was given at build time (never derived)
      make_system:    staticmethod(**kwargs) -> System (the mechanism function)
      Simulation:     the library's Simulation class
    """

    VARIABLES: Tuple[Var, ...] = ()
    BUILD_DEFAULTS: Dict[str, Any] = {}
    BUILD_EXPLICIT: Tuple[str, ...] = ()
    make_system: Callable[..., Any] = None
    Simulation: Any = None

    license = "MIT"
    copyright = "Copyright (c) the cms-ancf-fmu authors"

    # tolerance (relative to max(1, |t|)) for the check currentCommunicationPoint == FMU time
    TIME_TOLERANCE = 1e-9

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        module = sys.modules.get(cls.__module__)
        if not _OWN_BINARY and module is not None and not any(d is module.__dict__ for d in _MODULE_DICT_PINS):
            _pin_module_dict(cls.__module__, _PIN_BUFFER)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        if not _OWN_BINARY:
            _pin_module_dict(type(self).__module__)
        self._sim = None
        self._integ_in_use: Dict[str, Any] = {}
        self._sim_key = None
        self._t0 = 0.0
        self._setup_tolerance: Optional[float] = None
        self._initialised = False
        self._phase = "instantiated"
        self._inputs: Tuple[Tuple[str, str], ...] = ()
        self._output_map: Tuple[Tuple[str, str], ...] = ()
        self._out: Dict[str, float] = {}
        #: FMU input name -> time derivative over the next steps (fmi2SetRealInputDerivatives; fmi2SetReal of
        #: the input removes it). The binding writes it.
        self._fmi_input_derivatives: Dict[str, float] = {}
        self._by_name = {v.name: v for v in self.VARIABLES}
        self._start = {v.name: v.type(self.BUILD_DEFAULTS.get(v.name, v.start)) for v in self.VARIABLES
                       if v.kind != "output"}
        for var in self.VARIABLES:
            if var.kind == "output":
                self._out[var.name] = 0.0
                self._register(var, getter=self._output_getter(var.name))
            else:
                setattr(self, var.name, self._start[var.name])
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
            kw = dict(causality=Fmi2Causality.input,
                      variability=Fmi2Variability.continuous if var.type is float else Fmi2Variability.discrete)
        else:
            kw = dict(causality=Fmi2Causality.output,
                      variability=Fmi2Variability.continuous if var.type is float else Fmi2Variability.discrete)
        if getter is not None:
            kw["getter"] = getter
        self.register_variable(cls(var.name, description=var.description, **kw))

    @classmethod
    def variable_attributes(cls) -> Dict[str, Dict[str, str]]:
        """name -> modelDescription attributes of its type element (unit, min, max, nominal); read by build_fmu."""
        out = {}
        for v in cls.VARIABLES:
            attrs = {}
            if v.type is float:
                attrs["unit"] = v.unit
            for key in ("min", "max", "nominal"):
                value = getattr(v, key)
                if value is not None:
                    attrs[key] = repr(float(value)) if v.type is float else str(int(value))
            out[v.name] = attrs
        return out

    # ------------------------------------------------------------- building sim
    def _is_explicit(self, var: Var) -> bool:
        return var.name in self.BUILD_EXPLICIT or getattr(self, var.name) != self._start[var.name]

    def _library_kwargs(self) -> Dict[str, Any]:
        kwargs = {}
        for var in self.VARIABLES:
            if var.kind != "parameter" or not var.kwarg:
                continue
            if var.derived and not self._is_explicit(var):
                kwargs[var.kwarg] = None
            else:
                kwargs[var.kwarg] = getattr(self, var.name)
        return kwargs

    def _integrator_kwargs(self) -> Dict[str, Any]:
        if "tol" not in self._by_name:          # a slave without an integrator (the controller)
            return {}
        tol_var = self._by_name["tol"]
        tol = self.tol
        if not self._is_explicit(tol_var) and self._setup_tolerance is not None:
            tol = float(self._setup_tolerance)
        return dict(method=self.method, rho_inf=self.rho_inf, h_max=self.h_max, tol=tol)

    #: model = "auto" (a slave that offers it): ``select(mechanism, accuracy)`` (selection.fmu_selection), the
    #: selection's mechanism name for the mechanism kwargs, and the mesh kwargs of a selection
    select = None

    def _selection_name(self, mech: Dict[str, Any]) -> str:
        raise NotImplementedError

    def _selection_mesh(self, selection) -> Dict[str, Any]:
        raise NotImplementedError

    def _configuration(self) -> Tuple[Dict[str, Any], Dict[str, Any]]:
        """(mechanism kwargs, integrator kwargs) to build from; with model = "auto", what is not set is the
        selection's for ``accuracy`` (FmiError naming ``accuracy`` when nothing measured meets it)."""
        mech, integ = self._library_kwargs(), self._integrator_kwargs()
        if self.select is None or mech.get("model") != "auto":
            return mech, integ
        try:
            sel = type(self).select(self._selection_name(mech), self.accuracy)
        except ValueError as exc:
            raise FmiError(f"{self.modelName}: accuracy = {self.accuracy!r} is invalid: {exc}") from None
        return self._auto(mech, integ, sel, self._selection_mesh(sel))

    def _auto(self, mech: Dict[str, Any], integ: Dict[str, Any], selection, mesh: Dict[str, Any]):
        """model = "auto": the kwargs with what is not set taken from ``selection`` (an
        ``ancf_model.selection.Selection``): the model letter, the formulation, the mesh (``mesh``: kwarg ->
        value) and the integrator's method, rho_inf and h_max."""
        mech = dict(mech, model=selection.model)
        if mech.get("formulation") is None:
            mech["formulation"] = selection.formulation
        for kwarg, value in mesh.items():
            if mech.get(kwarg) is None and value is not None:
                mech[kwarg] = value
        integ = dict(integ)
        for name in ("method", "rho_inf", "h_max"):
            if not self._is_explicit(self._by_name[name]):
                integ[name] = getattr(selection, name)
        self.log(f"{self.modelName}: model = auto, accuracy = {self.accuracy!r}: {selection.describe()}", Fmi2Status.ok)
        return mech, integ

    def _check_parameters(self):
        """The FMU's own checks (ranges, choices), before the library checks the physics."""
        problems = []
        for var in self.VARIABLES:
            if var.kind == "parameter":
                problem = var.check(getattr(self, var.name))
                if problem:
                    problems.append(problem)
        if problems:
            raise FmiError(f"{self.modelName}: invalid parameter{'s' if len(problems) > 1 else ''}: "
                           + "; ".join(problems))

    def _key(self):
        """What the built model depends on: the value of every parameter (also those that reach the library
        only through the selection, such as ``accuracy``), the start time and fmi2SetupExperiment's tolerance."""
        return (tuple(getattr(self, v.name) for v in self.VARIABLES if v.kind == "parameter"), self._t0,
                self._setup_tolerance)

    def _changed_parameters(self) -> str:
        changed = [f"{v.name}={getattr(self, v.name)!r}" for v in self.VARIABLES
                   if v.kind == "parameter" and getattr(self, v.name) != self._start[v.name]]
        return ", ".join(changed) if changed else "none"

    def _build(self, final: bool):
        """Build (or reuse) the Simulation for the current parameters. ``final``: at
        fmi2ExitInitializationMode; derived parameters then take the values in use. Raises FmiError."""
        self._check_parameters()
        key = self._key()
        if self._sim is None or key != self._sim_key:
            mech, integ = self._configuration()
            try:
                system = type(self).make_system(**mech)
                sim = type(self).Simulation(system, t0=self._t0, **integ)
            except Exception as exc:  # noqa: BLE001 - the library names the bad parameter
                raise FmiError(f"{self.modelName}: invalid parameters: {exc} (parameters changed from their "
                               f"start values: {self._changed_parameters()})") from None
            self._bind(sim)
            self._sim, self._sim_key, self._integ_in_use = sim, key, integ
        sim = self._sim
        if final:
            described = getattr(sim.system, "model_description", None) or {}
            unknown = []
            for var in self.VARIABLES:
                if var.derived and var.in_use is not None:
                    try:
                        setattr(self, var.name, var.type(var.in_use(described)))
                    except (KeyError, TypeError, ValueError):
                        unknown.append(var.name)     # the library did not say: keep the value
            for name, value in self._integ_in_use.items():  # the values in use (model = "auto" chooses some)
                setattr(self, name, self._by_name[name].type(value))
            self._sim_key = self._key()
            if unknown:
                self.log(f"{self.modelName}: the library does not report the values in use of {unknown}; "
                         f"they read as set", Fmi2Status.warning)
            self.log(f"{self.modelName}: built {getattr(sim.system, 'name', 'the model')} with "
                     + ", ".join(f"{v.name}={getattr(self, v.name)!r}" for v in self.VARIABLES
                                 if v.kind == "parameter")
                     + f"; {getattr(sim.system, 'n_reduced', '?')} coordinates", Fmi2Status.ok)
        self._push_inputs()
        self._update_outputs()

    def _bind(self, sim):
        system = sim.system
        by_lib = {v.library_name: v.name for v in self.VARIABLES if v.kind == "input"}
        missing = [n for n in system.input_names if n not in by_lib]
        if missing:
            raise FmiError(f"the library system needs inputs {missing} that this FMU does not declare")
        # (FMU variable name, library input name) of the inputs the system uses
        self._inputs = tuple((by_lib[n], n) for n in system.input_names)
        self._output_map = tuple((v.name, v.library_name) for v in self.VARIABLES if v.kind == "output")
        unknown = [lib for _, lib in self._output_map if lib not in system.output_names]
        if unknown:
            raise FmiError(f"the library system has no outputs {unknown}")

    def _update_outputs(self):
        values = self._sim.outputs()
        out = self._out
        for name, lib in self._output_map:
            out[name] = float(values[lib])

    def _push_inputs(self):
        """Hand the input values (and derivatives) to the library for the next interval."""
        ders = self._fmi_input_derivatives
        sim = self._sim
        for name, lib in self._inputs:
            try:
                sim.set_input(lib, getattr(self, name), ders.get(name, 0.0))
            except ValueError as exc:
                raise FmiError(f"input {name}: {exc}") from None

    # ----------------------------------------------------------- FMI callbacks
    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        if not math.isfinite(start_time):
            raise FmiError(f"fmi2SetupExperiment: startTime must be finite, got {start_time!r}")
        if tolerance is not None and not (math.isfinite(tolerance) and tolerance > 0):
            raise FmiError(f"fmi2SetupExperiment: tolerance must be a finite number > 0, got {tolerance!r}")
        self._t0 = float(start_time)
        self._setup_tolerance = None if tolerance is None else float(tolerance)

    def enter_initialization_mode(self):
        self._phase = "initialization"

    def exit_initialization_mode(self):
        try:
            self._build(final=True)
        except FmiError as exc:
            if not _OWN_BINARY:     # pythonfmu 0.7: an exception is fmi2Fatal; log, keep objects alive
                self.log(str(exc), Fmi2Status.error)
                _KEEP_ALIVE.append((self, self, self.log_queue, self.log_queue, type(self), type(self)))
            raise
        self._initialised = True
        self._phase = "step"

    def _fmi_prepare_outputs(self):
        """Outputs in initialization mode: build the model from the parameters set so far."""
        if self._phase == "initialization":
            try:
                self._build(final=False)
            except FmiError as exc:
                raise FmiError(f"the outputs cannot be evaluated in initialization mode: {exc}") from None

    def do_step(self, current_time: float, step_size: float) -> bool:
        """pythonfmu's entry (its binary only): errors are logged and reported as a discard."""
        try:
            return self._fmi_do_step(current_time, step_size)
        except FmiError as exc:
            self.log(str(exc), Fmi2Status.error)
            return False
        except Exception:  # noqa: BLE001 - pythonfmu turns an exception into fmi2Fatal
            self.log(f"{self.modelName}: unexpected error in doStep at t={current_time!r}:\n"
                     f"{traceback.format_exc()}", Fmi2Status.error)
            return False

    def _fmi_do_step(self, current_time: float, step_size: float) -> bool:
        """One communication step. True: done; False: discarded and rolled back (logged). Raises FmiError."""
        sim = self._sim
        if sim is None:
            raise FmiError("fmi2DoStep: the model is not initialized (call fmi2ExitInitializationMode first)")
        if not (math.isfinite(step_size) and step_size > 0.0):
            raise FmiError(f"fmi2DoStep: communicationStepSize must be a finite number > 0, got {step_size!r}; "
                           f"nothing was done")
        t = sim.t
        if not (math.isfinite(current_time) and abs(current_time - t) <= self.TIME_TOLERANCE * max(1.0, abs(t))):
            raise FmiError(f"fmi2DoStep: currentCommunicationPoint {current_time!r} is not the FMU's time {t!r} "
                           f"(the end of the last step); nothing was done")
        self._push_inputs()
        res = sim.advance_to(current_time + step_size)
        if not res.success:
            self.log(f"fmi2DoStep from t={current_time!r} with step {step_size!r} discarded, state rolled "
                     f"back to t={sim.t!r}: {res.message}. Retry with a shorter communication step.",
                     Fmi2Status.discard)
            return False
        ders = self._fmi_input_derivatives
        if ders:        # the inputs are linear over the step: their values at the new time
            h = sim.t - t
            for name, d in ders.items():
                setattr(self, name, getattr(self, name) + d * h)
        self._update_outputs()
        return True

    def terminate(self):
        self._phase = "terminated"

    def _fmi_time(self) -> float:
        return self._t0 if self._sim is None else float(self._sim.t)

    # ------------------------------------------------------------ FMU state
    def _values(self) -> Dict[str, Any]:
        vals = {}
        for var in self.VARIABLES:
            vals[var.name] = self._out[var.name] if var.kind == "output" else getattr(self, var.name)
        return vals

    def _get_fmu_state(self):
        sim = self._sim
        return _FmuState(self._values(), self._initialised, self._t0, self._phase, dict(self._fmi_input_derivatives),
                         self._setup_tolerance, sim=sim, sim_state=None if sim is None else sim.get_state())

    def _set_fmu_state(self, state):
        try:
            self._apply_fmu_state(state)
        except FmiError as exc:
            if not _OWN_BINARY:
                self.log(str(exc), Fmi2Status.error)
                _KEEP_ALIVE.append((self, self, self.log_queue, self.log_queue, type(self), type(self)))
            raise

    def _apply_fmu_state(self, state):
        if not isinstance(state, _FmuState):
            raise FmiError("fmi2SetFMUstate: not an FMU state of this FMU")
        for var in self.VARIABLES:
            if var.kind != "output" and var.name in state.values:
                setattr(self, var.name, var.type(state.values[var.name]))
        self._t0 = state.t0
        self._setup_tolerance = state.setup_tolerance
        self._initialised = state.initialised
        self._phase = state.phase
        self._fmi_input_derivatives.clear()
        self._fmi_input_derivatives.update(state.derivatives)
        if not state.initialised:
            self._sim, self._sim_key = None, None
            return
        if self._sim is None or self._key() != self._sim_key:
            self._build(final=True)
        if state.sim_state is not None:
            self._sim.set_state(state.sim_state)
        else:
            self._sim.deserialize_state(state.sim_bytes)
        for var in self.VARIABLES:
            if var.kind == "output" and var.name in state.values:
                self._out[var.name] = float(state.values[var.name])

    # pythonfmu (and the binding) call these two on the class
    @classmethod
    def _fmu_state_to_bytes(cls, state) -> bytes:
        if not isinstance(state, _FmuState):
            raise FmiError("fmi2SerializeFMUstate: not an FMU state of this FMU")
        return state.to_bytes(cls.__name__)

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes):
        return _FmuState.from_bytes(data, cls.__name__)


# ------------------------------------------------------------------------------ the binding
_TYPES = {Real: "Real", Integer: "Integer", Boolean: "Boolean", String: "String"}
_CONVERT = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


class _StateHandle:
    """The object behind an fmi2FMUstate pointer: the binding's phase and the slave's own state."""

    __slots__ = ("phase", "inner")

    def __init__(self, phase, inner):
        self.phase, self.inner = phase, inner


_SERIAL_MAGIC = b"ANCF-FMI2-STATE\n"


class Binding:
    """What the binary calls for one FMU instance. Every method returns a status (int) or a tuple whose
    first item is the status, and never raises an ``Exception``."""

    def __init__(self, slave, logging_on: bool, visible: bool = False):
        self.slave = slave
        self.log_queue = slave.log_queue       # the binary checks its length after every call
        self.logging_on = bool(logging_on)
        self.categories = None                 # None: every category of debug messages
        self.visible = visible
        self.phase = "instantiated"
        self.time = 0.0
        self._derivatives = getattr(slave, "_fmi_input_derivatives", None)
        self._index_tables()
        self._refresh()

    # ------------------------------------------------------------------ tables
    def _index_tables(self):
        slave = self.slave
        self._var = dict(slave.vars)                           # vr -> ScalarVariable
        self._type = {vr: _TYPES.get(type(v), type(v).__name__) for vr, v in self._var.items()}
        self._get = {t: {vr: v.getter for vr, v in self._var.items() if self._type[vr] == t} for t in _CONVERT}
        self._outputs = {vr for vr, v in self._var.items() if v.causality == Fmi2Causality.output}
        self._real_inputs = {vr: v.name for vr, v in self._var.items()
                             if v.causality == Fmi2Causality.input and self._type[vr] == "Real"}
        self._prepare = getattr(slave, "_fmi_prepare_outputs", None)
        self._step = getattr(slave, "_fmi_do_step", None) or slave.do_step

    def _set_reason(self, vr) -> Optional[str]:
        """None if the variable may be set now, else why not."""
        var = self._var[vr]
        causality, variability = var.causality, var.variability
        if causality == Fmi2Causality.input:
            return None
        if causality == Fmi2Causality.parameter:
            if variability == Fmi2Variability.tunable or self.phase in ("instantiated", "initialization"):
                return None
            value = var.getter()
            return (f"{var.name} is a fixed parameter: it can be set only before fmi2ExitInitializationMode "
                    f"(the simulation keeps {var.name} = {value!r})")
        kind = causality.name if causality is not None else "local variable"
        if variability == Fmi2Variability.constant:
            kind = "constant"
        return f"{var.name} is an {kind}, which cannot be set; only parameters and inputs can"

    def _refresh(self):
        """Setter tables for the current phase: vr -> setter of the variables that may be set now."""
        self._set = {t: {} for t in _CONVERT}
        for vr, var in self._var.items():
            if var.setter is not None and self._set_reason(vr) is None:
                self._set[self._type[vr]][vr] = var.setter

    def _enter(self, phase):
        self.phase = phase
        self._refresh()
        sp = getattr(self.slave, "_phase", None)
        if sp is not None and phase in ("instantiated", "initialization", "step", "terminated"):
            self.slave._phase = phase

    # ------------------------------------------------------------------ logging and errors
    def _log(self, status, msg):
        self.slave.log(msg, Fmi2Status(status))

    def _error(self, exc_or_msg, status=ERROR):
        self._log(ERROR, str(exc_or_msg))
        return status

    def _unexpected(self, fname, exc):
        self._log(ERROR, f"{fname}: unexpected {type(exc).__name__}: {exc}. The instance is now in the error "
                         f"state: free it, reset it, or restore an FMU state.\n{traceback.format_exc()}")
        self._enter("error")
        return ERROR_STATE

    def pop_messages(self):
        """The queued messages the host should see, as (status, category, message) tuples; clears the queue."""
        queue = self.log_queue
        msgs = list(queue)
        del queue[:]
        out = []
        for m in msgs:
            status = int(m.status)
            category = m.category or "logAll"
            if status >= WARNING or (self.logging_on and (self.categories is None or category in self.categories
                                                          or "logAll" in self.categories)):
                out.append((status, category, str(m.msg)))
        return tuple(out)

    def set_debug_logging(self, logging_on, categories):
        known = tuple(getattr(self.slave, "log_categories", {}) or ())
        bad = [c for c in categories if c not in known]
        if bad:
            return self._error(f"fmi2SetDebugLogging: unknown log categor{'ies' if len(bad) > 1 else 'y'} "
                               f"{', '.join(map(repr, bad))}; this FMU has {', '.join(known)}")
        self.logging_on = bool(logging_on)
        self.categories = set(categories) if categories else None
        return OK

    # ------------------------------------------------------------------ values
    def _bad_vrs(self, fname, vtype, vrs, setting):
        for vr in vrs:
            if vr not in self._var:
                return self._error(f"{fname}: unknown value reference {vr}; this FMU has value references "
                                   f"0..{len(self._var) - 1}. Nothing was {'set' if setting else 'read'}.")
            if self._type[vr] != vtype:
                name = self._var[vr].name
                return self._error(f"{fname}: value reference {vr} is {name}, a {self._type[vr]} variable, "
                                   f"not {vtype}; use fmi2{'Set' if setting else 'Get'}{self._type[vr]}. "
                                   f"Nothing was {'set' if setting else 'read'}.")
            if setting:
                reason = self._set_reason(vr)
                if reason:
                    return self._error(f"{fname}: {reason}. Nothing was set.")
        return self._error(f"{fname}: cannot {'set' if setting else 'read'} {list(vrs)}")

    def _getter(self, fname, vtype, vrs):
        getters = self._get[vtype]
        try:
            fns = [getters[vr] for vr in vrs]
        except (KeyError, TypeError):
            return (self._bad_vrs(fname, vtype, vrs, False), None)
        try:
            if self._prepare is not None and self.phase == "initialization" and \
                    any(vr in self._outputs for vr in vrs):
                self._prepare()
            conv = _CONVERT[vtype]
            return (OK, tuple(conv(f()) for f in fns))
        except FmiError as exc:
            return (self._error(exc), None)
        except Exception as exc:  # noqa: BLE001
            return (self._unexpected(fname, exc), None)

    def get_real(self, vrs):
        return self._getter("fmi2GetReal", "Real", vrs)

    def get_integer(self, vrs):
        return self._getter("fmi2GetInteger", "Integer", vrs)

    def get_boolean(self, vrs):
        return self._getter("fmi2GetBoolean", "Boolean", vrs)

    def get_string(self, vrs):
        status, values = self._getter("fmi2GetString", "String", vrs)
        return (status, None if values is None else tuple(v.encode("utf-8") for v in values))

    def _setter(self, fname, vtype, vrs, values):
        setters = self._set[vtype]
        try:
            fns = [setters[vr] for vr in vrs]
        except (KeyError, TypeError):
            return self._bad_vrs(fname, vtype, vrs, True)
        try:
            if vtype == "Real":
                inputs = self._real_inputs
                for vr, v in zip(vrs, values):
                    if vr in inputs and not math.isfinite(v):
                        return self._error(f"{fname}: input {inputs[vr]} must be finite, got {v!r}; nothing "
                                           f"was set (it keeps {self._var[vr].getter()!r})")
            conv = _CONVERT[vtype]
            for f, v in zip(fns, values):
                f(conv(v))
            ders = self._derivatives
            if ders and vtype == "Real":
                for vr in vrs:
                    if vr in self._real_inputs:
                        ders.pop(self._real_inputs[vr], None)
            return OK
        except FmiError as exc:
            return self._error(exc)
        except Exception as exc:  # noqa: BLE001
            return self._unexpected(fname, exc)

    def set_real(self, vrs, values):
        return self._setter("fmi2SetReal", "Real", vrs, values)

    def set_integer(self, vrs, values):
        return self._setter("fmi2SetInteger", "Integer", vrs, values)

    def set_boolean(self, vrs, values):
        return self._setter("fmi2SetBoolean", "Boolean", vrs, values)

    def set_string(self, vrs, values):
        return self._setter("fmi2SetString", "String", vrs, values)

    def set_real_input_derivatives(self, vrs, orders, values):
        fname = "fmi2SetRealInputDerivatives"
        ders = self._derivatives
        if ders is None:
            return self._error(f"{fname}: this FMU cannot interpolate inputs")
        for vr, order, value in zip(vrs, orders, values):
            if vr not in self._var:
                return self._error(f"{fname}: unknown value reference {vr}; nothing was set")
            if vr not in self._real_inputs:
                return self._error(f"{fname}: value reference {vr} is {self._var[vr].name}, not a Real input; "
                                   f"derivatives can be set for Real inputs only. Nothing was set.")
            if order != 1:
                return self._error(f"{fname}: order {order} for input {self._real_inputs[vr]}: only first "
                                   f"derivatives (order 1) are supported, the input is linear over the step. "
                                   f"Nothing was set.")
            if not math.isfinite(value):
                return self._error(f"{fname}: the derivative of input {self._real_inputs[vr]} must be finite, "
                                   f"got {value!r}; nothing was set")
        for vr, value in zip(vrs, values):
            ders[self._real_inputs[vr]] = float(value)
        return OK

    # ------------------------------------------------------------------ life cycle
    def _call(self, fname, fn, *args):
        try:
            fn(*args)
            return OK
        except FmiError as exc:
            return self._error(exc)
        except Exception as exc:  # noqa: BLE001
            return self._unexpected(fname, exc)

    def setup_experiment(self, tolerance_defined, tolerance, start_time, stop_time_defined, stop_time):
        status = self._call("fmi2SetupExperiment", self.slave.setup_experiment, float(start_time),
                            float(stop_time) if stop_time_defined else None,
                            float(tolerance) if tolerance_defined else None)
        if status == OK:
            self.time = float(start_time)
        return status

    def enter_initialization_mode(self):
        status = self._call("fmi2EnterInitializationMode", self.slave.enter_initialization_mode)
        if status == OK:
            self._enter("initialization")
        return status

    def exit_initialization_mode(self):
        status = self._call("fmi2ExitInitializationMode", self.slave.exit_initialization_mode)
        if status == OK:
            self._enter("step")
            return OK
        # the model was not built: only free, reset, get and FMU-state calls make sense now
        self._enter("error")
        return ERROR_STATE

    def do_step(self, t, h):
        try:
            done = self._step(t, h)
        except FmiError as exc:
            return self._error(exc)
        except Exception as exc:  # noqa: BLE001
            return self._unexpected("fmi2DoStep", exc)
        if done:
            self.time = t + h
            return OK
        return DISCARD

    def terminate(self):
        status = self._call("fmi2Terminate", self.slave.terminate)
        if status == OK:
            self._enter("terminated")
        return status

    def reset(self):
        """A fresh slave with the start values (pythonfmu's own binary also re-creates the object)."""
        old = self.slave
        try:
            new = type(old)(instance_name=old.instance_name, resources=old.resources, visible=self.visible)
        except Exception as exc:  # noqa: BLE001
            return self._unexpected("fmi2Reset", exc)
        new.log_queue = self.log_queue
        self.slave = new
        self._derivatives = getattr(new, "_fmi_input_derivatives", None)
        self._index_tables()
        self.time = 0.0
        self._enter("instantiated")
        return OK

    def last_successful_time(self):
        fn = getattr(self.slave, "_fmi_time", None)
        try:
            return (OK, float(fn()) if fn is not None else float(self.time))
        except Exception as exc:  # noqa: BLE001
            return (self._unexpected("fmi2GetRealStatus", exc), 0.0)

    # ------------------------------------------------------------------ FMU state
    def get_fmu_state(self):
        try:
            return (OK, _StateHandle(self.phase, self.slave._get_fmu_state()))
        except FmiError as exc:
            return (self._error(exc), None)
        except Exception as exc:  # noqa: BLE001
            return (self._unexpected("fmi2GetFMUstate", exc), None)

    def set_fmu_state(self, handle):
        if not isinstance(handle, _StateHandle):
            return (self._error("fmi2SetFMUstate: not an FMU state of this FMU"), 0)
        try:
            self.slave._set_fmu_state(handle.inner)
        except FmiError as exc:
            return (self._error(exc), 0)
        except Exception as exc:  # noqa: BLE001
            return (self._unexpected("fmi2SetFMUstate", exc), 0)
        fn = getattr(self.slave, "_fmi_time", None)
        if fn is not None:
            self.time = float(fn())
        self._enter(handle.phase)
        return (OK, PHASE_BITS[handle.phase])

    def serialize_fmu_state(self, handle):
        if not isinstance(handle, _StateHandle):
            return (self._error("fmi2SerializeFMUstate: not an FMU state of this FMU"), None)
        try:
            inner = type(self.slave)._fmu_state_to_bytes(handle.inner)
            return (OK, _SERIAL_MAGIC + handle.phase.encode("ascii") + b"\n" + bytes(inner))
        except FmiError as exc:
            return (self._error(exc), None)
        except Exception as exc:  # noqa: BLE001
            return (self._unexpected("fmi2SerializeFMUstate", exc), None)

    def deserialize_fmu_state(self, data):
        if not data.startswith(_SERIAL_MAGIC):
            return (self._error(f"fmi2DeSerializeFMUstate: the {len(data)} bytes are not a serialized state of "
                                f"this kind of FMU"), None)
        phase, _, inner = data[len(_SERIAL_MAGIC):].partition(b"\n")
        phase = phase.decode("ascii", "replace")
        if phase not in PHASE_BITS:
            return (self._error(f"fmi2DeSerializeFMUstate: unknown phase {phase!r} in the serialized state"), None)
        try:
            return (OK, _StateHandle(phase, type(self.slave)._fmu_state_from_bytes(inner)))
        except FmiError as exc:
            return (self._error(exc), None)
        except Exception as exc:  # noqa: BLE001
            return (self._error(f"fmi2DeSerializeFMUstate: not a state of this FMU ({type(exc).__name__}: "
                                f"{exc})"), None)

    def free(self):
        self.slave = None
        return OK


# ------------------------------------------------------------------------------ loading
CONFIG_FILE = "fmu_python.cfg"
ENV_SITE = "ANCF_FMU_SITE"
_CLASSES: Dict[str, Any] = {}


def read_config(resources: str) -> Dict[str, List[str]]:
    """``key=value`` lines of resources/fmu_python.cfg (a key may repeat)."""
    cfg: Dict[str, List[str]] = {}
    with open(os.path.join(resources, CONFIG_FILE), encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#") or "=" not in line:
                continue
            key, value = line.split("=", 1)
            cfg.setdefault(key.strip(), []).append(value.strip())
    return cfg


def _site_dirs(cfg) -> List[str]:
    env = os.environ.get(ENV_SITE)
    if env:
        return [d for d in env.split(os.pathsep) if d]
    return cfg.get("site", [])


def _add_site_dirs(cfg, own_interpreter: bool):
    """The recorded site-packages (with their .pth files) on sys.path. In a host's interpreter they come
    after the host's own; in the interpreter our binary started they come before the base Python's
    site-packages, as in the (virtual) environment that built the FMU."""
    import site
    before = list(sys.path)
    for d in _site_dirs(cfg):
        if d not in sys.path and os.path.isdir(d):
            site.addsitedir(d)
    if own_interpreter:
        added = [p for p in sys.path if p not in before]
        rest = [p for p in sys.path if p not in added]
        first_site = next((i for i, p in enumerate(rest) if os.path.basename(p) in ("site-packages", "dist-packages")),
                          len(rest))
        sys.path[:] = rest[:first_site] + added + rest[first_site:]


def _load_class(cfg, resources: str, own_interpreter: bool = False):
    module_name = cfg["slave_module"][0]
    cls = _CLASSES.get(module_name)
    if cls is not None:
        return cls
    import importlib
    import pkgutil

    _add_site_dirs(cfg, own_interpreter)
    if resources not in sys.path:
        sys.path.insert(0, resources)
    try:
        try:
            module = importlib.import_module(module_name)
            # import every bundled module now: a host may delete the unzipped FMU after loading it
            for pkg_name in cfg.get("package", []):
                pkg = importlib.import_module(pkg_name)
                for info in pkgutil.walk_packages(pkg.__path__, pkg_name + "."):
                    importlib.import_module(info.name)
        except ImportError as exc:
            missing = getattr(exc, "name", None) or str(exc)
            raise RuntimeError(
                f"cannot import {missing!r} ({exc}). This FMU needs Python {sys.version_info[0]}."
                f"{sys.version_info[1]} with numpy and numba; it looked in the site-packages "
                f"{_site_dirs(cfg)} (resources/{CONFIG_FILE}) and sys.path. Install them there, or set "
                f"{ENV_SITE} to the site-packages directories (separated by {os.pathsep!r}) that hold them."
            ) from None
    finally:
        # everything is imported: the unzipped FMU (which a host may delete) leaves the host's sys.path
        while resources in sys.path:
            sys.path.remove(resources)
    cls = getattr(module, cfg["slave_class"][0])
    _CLASSES[module_name] = cls
    return cls


def _fmi2_instantiate(instance_name: str, resources: str, logging_on: int, visible: int, started: int = 0):
    """Entry point of the binary: (OK, Binding) or (ERROR, message). ``started``: the binary started this
    interpreter (a C host)."""
    global _OWN_BINARY
    _OWN_BINARY = True
    if started:
        sys._ancf_fmu_own_interpreter = True
    try:
        cfg = read_config(resources)
        cls = _load_class(cfg, resources, bool(getattr(sys, "_ancf_fmu_own_interpreter", False)))
        slave = cls(instance_name=instance_name, resources=resources, visible=bool(visible))
        return (OK, Binding(slave, bool(logging_on), bool(visible)))
    except Exception as exc:  # noqa: BLE001
        detail = "" if isinstance(exc, RuntimeError) else "\n" + traceback.format_exc()
        return (ERROR, f"fmi2Instantiate: {exc}{detail}")
    finally:
        while resources in sys.path:      # the binary put it there to import this module
            sys.path.remove(resources)
