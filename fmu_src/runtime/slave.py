"""``AncfSlaveBase``: the FMI variables of one slave mapped onto one library ``Simulation``.

A slave module (``fmu_src/<name>_fmu.py``) subclasses it with declarations only: its variables, the library
function that builds its ``System``, and its build data. A deliberate error (an invalid parameter, a bad
``fmi2DoStep`` argument, a state of another FMU) raises ``FmiError`` with a message that names the variable
and its valid range. A step that the integrator cannot complete is rolled back and reported as a discard
(``_fmi_do_step`` returns False). The binding (``binding.py``) turns both into FMI statuses.
"""
from __future__ import annotations

import math
import traceback
from typing import Any, Callable, Dict, Optional, Tuple

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Initial, Fmi2Status
from pythonfmu.variables import Integer, Real, String

from . import pythonfmu_compat as compat
from .build_data import CrossCheck, SspSystem
from .state_format import FmuState
from .status import FmiError
from .variables import Var


class AncfSlaveBase(Fmi2Slave):
    """Maps the FMI variables of one slave onto one ``Simulation``.

    Subclasses set:
      VARIABLES:      tuple of Var (parameters, inputs, outputs, in FMI order)
      BUILD_DEFAULTS: dict name -> start value overrides written by build_fmu.py
      BUILD_EXPLICIT: names whose start value was given at build time (never derived)
      make_system:    staticmethod(**kwargs) -> System (the mechanism function)
      Simulation:     the library's Simulation class
    and, read by the build only (fmu_src/packaging):
      CROSS_CHECK:    a CrossCheck (the FMI Cross-Check files' inputs and reference), or None: no files
      SSP_SYSTEMS:    the SspSystem structures this FMU closes (built when all their components are)
    """

    VARIABLES: Tuple[Var, ...] = ()
    BUILD_DEFAULTS: Dict[str, Any] = {}
    BUILD_EXPLICIT: Tuple[str, ...] = ()
    make_system: Callable[..., Any] = None
    Simulation: Any = None
    CROSS_CHECK: Optional[CrossCheck] = None
    SSP_SYSTEMS: Tuple[SspSystem, ...] = ()

    license = "MIT"
    copyright = "Copyright (c) the cms-ancf-fmu authors"

    # tolerance (relative to max(1, |t|)) for the check currentCommunicationPoint == FMU time
    TIME_TOLERANCE = 1e-9

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        compat.pin_class_module(cls.__module__)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        compat.pin_instance_module(type(self).__module__)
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
        """name -> modelDescription attributes of its type element (unit, min, max, nominal); read by the build."""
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
            compat.log_and_keep_alive(self, exc)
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
        return FmuState(self._values(), self._initialised, self._t0, self._phase, dict(self._fmi_input_derivatives),
                         self._setup_tolerance, sim=sim, sim_state=None if sim is None else sim.get_state())

    def _set_fmu_state(self, state):
        try:
            self._apply_fmu_state(state)
        except FmiError as exc:
            compat.log_and_keep_alive(self, exc)
            raise

    def _apply_fmu_state(self, state):
        if not isinstance(state, FmuState):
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
        if not isinstance(state, FmuState):
            raise FmiError("fmi2SerializeFMUstate: not an FMU state of this FMU")
        return state.to_bytes(cls.__name__)

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes):
        return FmuState.from_bytes(data, cls.__name__)

