"""``AncfSlaveBase``: the declarations of one FMU and the mapping of its parameter values onto one library
model, as a plan for the FMU's C core.

A slave module (``fmu_src/<name>_fmu.py``) subclasses it with declarations only: its variables, the library
function that builds its model, and its build data. At run time the C core owns every value, the phases and
the stepping; Python runs only in the builder process (builder.py), which calls ``build_plan`` for the
parameter values the core sends. An invalid value or combination raises ``FmiError`` with a message that
names the parameter and its valid range; the builder turns it into an error plan.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Callable, Dict, List, Optional, Tuple

from pythonfmu import Fmi2Slave

from .build_data import CrossCheck, SspSystem
from .native_model import native_model
from .plan_format import Plan, Template
from .records import TYPES
from .status import OK, FmiError
from .variables import Var


@dataclass
class Context:
    """What a calculated parameter's ``in_use`` reads: the parameter values, the library's keyword arguments,
    the integrator settings in use and the library's description of the built model."""

    values: Dict[str, Any]
    mech: Dict[str, Any]
    integ: Dict[str, Any]
    described: Dict[str, Any]


class AncfSlaveBase(Fmi2Slave):
    """The declarations of one FMU (never instantiated: the C core is the FMU).

    Subclasses set:
      VARIABLES:      tuple of Var (parameters, calculated parameters, inputs, outputs, in FMI order)
      BUILD_DEFAULTS: dict name -> start value overrides written by build_fmu.py
      FAMILY:         the native family ("mechanism": a System under generalized-alpha; "controller")
      make_system:    staticmethod(**kwargs) -> the library model (the mechanism function)
      DEFAULT_INTEGRATOR: rho_inf and h_max where neither the parameters nor model = "auto" choose them
      select:         staticmethod(mechanism, accuracy) -> ancf_model.selection.Selection, for model = "auto"
    and, read by the build only (fmu_src/packaging):
      CROSS_CHECK:    a CrossCheck (the FMI Cross-Check files' inputs and reference), or None: no files
      SSP_SYSTEMS:    the SspSystem structures this FMU closes (built when all their components are)
    """

    VARIABLES: Tuple[Var, ...] = ()
    BUILD_DEFAULTS: Dict[str, Any] = {}
    FAMILY = "mechanism"
    make_system: Callable[..., Any] = None
    DEFAULT_INTEGRATOR: Dict[str, float] = {}
    select = None
    CROSS_CHECK: Optional[CrossCheck] = None
    SSP_SYSTEMS: Tuple[SspSystem, ...] = ()
    #: initial outputs that depend on an input besides the parameters (modelDescription's InitialUnknowns)
    INITIAL_DEPENDENCIES: Dict[str, Tuple[str, ...]] = {}
    #: the variables only the FMI 3.0 build has (structural parameters, array outputs), after VARIABLES
    FMI3_VARIABLES: Tuple[Var, ...] = ()
    #: the library output whose run-time error estimate the FMU gives as ``<output>_error_estimate`` (declared
    #: in VARIABLES), or None
    ERROR_ESTIMATE: Optional[str] = None
    #: the parameters of the mechanism itself (not of its loads): changed from their start values, the
    #: selection's measurement no longer describes the model and the estimate has no calibrated term
    ESTIMATE_PHYSICAL: Tuple[str, ...] = ()

    license = "MIT"
    copyright = "Copyright (c) the cms-ancf-fmu authors"

    # ----------------------------------------------------------------- declarations
    @classmethod
    def declared(cls, fmi3: bool = False) -> Tuple[Var, ...]:
        """The variables in value-reference order, with the build's start values; with ``fmi3`` the FMI 3.0
        build's (FMI3_VARIABLES after VARIABLES: the shared ones keep their value references)."""
        out = []
        for v in cls.VARIABLES + (cls.FMI3_VARIABLES if fmi3 else ()):
            if v.name in cls.BUILD_DEFAULTS and v.kind in ("parameter", "input"):
                v = replace(v, start=v.type(cls.BUILD_DEFAULTS[v.name]))     # its "chosen" value still means it
            out.append(v)
        return tuple(out)

    @classmethod
    def start_values(cls, fmi3: bool = False) -> Dict[str, Any]:
        return {v.name: v.start for v in cls.declared(fmi3) if v.kind in ("parameter", "structural")}

    @classmethod
    def value_references(cls, fmi3: bool = False) -> Dict[str, int]:
        return {v.name: vr for vr, v in enumerate(cls.declared(fmi3))}

    @classmethod
    def is_fmi3(cls, values: Dict[str, Any]) -> bool:
        """Whether ``values`` come from an FMI 3.0 build (they hold its structural parameters)."""
        return any(v.kind == "structural" and v.name in values for v in cls.FMI3_VARIABLES)

    @classmethod
    def fmu_description(cls) -> str:
        """The description of the FMU: the slave's, then what the runtime needs (one text for every FMU)."""
        from .builder import RUNTIME_NOTE
        return f"{cls.description} {RUNTIME_NOTE}"

    # ----------------------------------------------------------------- parameters -> library
    @classmethod
    def check(cls, values: Dict[str, Any]):
        """Each parameter within its range or choices (FmiError naming every bad one)."""
        problems = [p for v in cls.declared(cls.is_fmi3(values)) if v.kind in ("parameter", "structural")
                    for p in [v.check(values[v.name])] if p]
        if problems:
            raise FmiError(f"{cls.__name__}: invalid parameter{'s' if len(problems) > 1 else ''}: "
                           + "; ".join(problems))

    @classmethod
    def configuration(cls, values: Dict[str, Any], messages: List[Tuple[int, str]]):
        """(mechanism kwargs, integrator settings): a parameter at its "chosen" value passes None (the library
        chooses); with model = "auto" the selection for ``accuracy`` chooses the model letter, the formulation,
        the mesh and the integrator settings that are not set."""
        mech, integ = {}, {}
        for v in cls.declared(cls.is_fmi3(values)):
            if v.kind not in ("parameter", "structural") or v.kwarg is None:
                continue
            value = None if v.is_auto(values[v.name]) else values[v.name]
            if v.kwarg == "":
                integ[v.name] = value
            else:
                mech[v.kwarg] = value
        if cls.select is not None and mech.get("model") == "auto":
            try:
                sel = cls.select(cls.selection_name(mech), values["accuracy"])
            except ValueError as exc:
                raise FmiError(f"{cls.__name__}: accuracy = {values['accuracy']!r} is invalid: {exc}") from None
            messages.append((OK, f"{cls.__name__}: model = auto, accuracy = {values['accuracy']!r}: "
                                 f"{sel.describe()}"))
            mech["model"] = sel.model
            mech["formulation"] = mech.get("formulation") or sel.formulation
            for kwarg, count in cls.selection_mesh(sel).items():
                if mech.get(kwarg) is None:
                    mech[kwarg] = count
            for name in integ:
                if integ[name] is None:
                    integ[name] = getattr(sel, name)
        for name, default in cls.DEFAULT_INTEGRATOR.items():
            if integ.get(name) is None:
                integ[name] = default
        return mech, integ

    @classmethod
    def selection_name(cls, mech) -> str:
        raise NotImplementedError

    @classmethod
    def selection_mesh(cls, selection) -> Dict[str, Any]:
        raise NotImplementedError

    @classmethod
    def estimate_configuration(cls, described) -> Dict[str, Any]:
        """The configuration of the built model as ``error_estimate.nominal_error`` takes it (formulation,
        elements, modes and crank_elements of the body that carries ERROR_ESTIMATE)."""
        raise NotImplementedError

    @classmethod
    def add_error_estimate(cls, system, values, mech, integ):
        """The ERROR_ESTIMATE output on ``system`` (``ancf_model.error_estimate.add_estimate_output``), calibrated
        on the selection's measurement of this configuration (none when ESTIMATE_PHYSICAL changed), warning
        at the stated accuracy."""
        from ancf_model.error_estimate import add_estimate_output, calibration, nominal_error
        source = cls.ERROR_ESTIMATE
        name = cls.selection_name(mech)
        config = cls.estimate_configuration(getattr(system, "model_description", None) or {})
        starts = cls.start_values(cls.is_fmi3(values))
        error = None if any(values[k] != starts[k] for k in cls.ESTIMATE_PHYSICAL) else \
            nominal_error(name, source, h_max=integ["h_max"], rho_inf=integ["rho_inf"], **config)
        # the ratios are taken against the peak so far, floored at the output's nominal value (the first, tiny
        # values of an output that starts from rest are not judged)
        scale = next(v.nominal for v in cls.VARIABLES if v.kind == "output" and v.library_name == source)
        add_estimate_output(system, source, integ["h_max"], integ["rho_inf"], calibration(name, source, error),
                            scale, values["accuracy"])

    @classmethod
    def resource_checks(cls, values, mech, integ, messages: List[Tuple[int, str]]):
        """Checks of the combination of parameters and of the resources (ancf_model.checks) before the model is
        built: raise FmiError to refuse, append (WARNING, text) to warn. Nothing by default."""

    # ----------------------------------------------------------------- the plan
    @classmethod
    def _changed(cls, values) -> str:
        starts = cls.start_values()
        changed = [f"{n}={values[n]!r}" for n in starts if values[n] != starts[n]]
        return ", ".join(changed) if changed else "none"

    @classmethod
    def build_plan(cls, values: Dict[str, Any], t0: float, digest: int) -> Plan:
        """The plan for parameter ``values`` (by FMU name) at start time ``t0``. Raises FmiError."""
        fmi3 = cls.is_fmi3(values)
        values = {**cls.start_values(fmi3), **values}
        cls.check(values)
        messages: List[Tuple[int, str]] = []
        mech, integ = cls.configuration(values, messages)
        cls.resource_checks(values, mech, integ, messages)
        try:
            system = cls.make_system(**mech)
        except (ValueError, TypeError) as exc:
            raise FmiError(f"{cls.__name__}: invalid parameters: {exc} (parameters changed from their start "
                           f"values: {cls._changed(values)})") from None
        if cls.ERROR_ESTIMATE is not None:
            cls.add_error_estimate(system, values, mech, integ)
        native = native_model(cls.__name__, cls.FAMILY, system, mech, integ, t0)
        vr = cls.value_references(fmi3)
        declared = cls.declared(fmi3)
        inputs = {v.library_name: v.name for v in declared if v.kind == "input"}
        outputs = {v.library_name: v.name for v in declared if v.kind == "output" and not v.dimension}
        for v in declared:              # an array's elements: consecutive outputs of y, one value reference
            if v.dimension:
                names = [f"{v.library_name}[{k}]" for k in range(int(values[v.dimension]))]
                at = native.outputs.index(names[0]) if names[0] in native.outputs else -1
                if at < 0 or tuple(native.outputs[at:at + len(names)]) != tuple(names):
                    raise FmiError(f"{cls.__name__}: the library model does not give {names[0]} .. {names[-1]} "
                                   f"in order, the elements of {v.name}")
                outputs.update({n: v.name for n in names})
        missing = [n for n in native.inputs if n not in inputs]
        if missing:
            raise FmiError(f"{cls.__name__}: the library model needs inputs {missing} that this FMU does not declare")
        ctx = Context(values, mech, integ, getattr(system, "model_description", None) or {})
        calculated = [(vr[v.name], TYPES[v.type], v.type(v.in_use(ctx))) for v in declared if v.kind == "calculated"]
        messages.append((OK, f"{cls.__name__}: built {getattr(system, 'name', 'the model')} with "
                             + ", ".join(f"{v.name}={values[v.name]!r}" for v in declared if v.kind == "parameter")
                             + "".join(f", {v.name}={val!r}" for v, (_, _, val) in
                                       zip([v for v in declared if v.kind == "calculated"], calculated))))
        return Plan(family=native.family, F=native.F, I=native.I, S0=native.S0, SI0=native.SI0,
                    input_vrs=[vr[inputs[n]] for n in native.inputs],
                    output_vrs=[vr[outputs[n]] if n in outputs else 0xFFFFFFFF for n in native.outputs],
                    calculated=calculated, messages=messages,
                    templates=[Template(code, text, tuple(args)) for code, text, args in native.templates],
                    info_t=native.info_t, info_message=native.info_message, digest=digest, t0=t0 if native.t0_dependent else None)
