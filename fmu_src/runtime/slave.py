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

    license = "MIT"
    copyright = "Copyright (c) the cms-ancf-fmu authors"

    # ----------------------------------------------------------------- declarations
    @classmethod
    def declared(cls) -> Tuple[Var, ...]:
        """The variables in value-reference order, with the build's start values."""
        out = []
        for v in cls.VARIABLES:
            if v.name in cls.BUILD_DEFAULTS and v.kind in ("parameter", "input"):
                v = replace(v, start=v.type(cls.BUILD_DEFAULTS[v.name]))     # its "chosen" value still means it
            out.append(v)
        return tuple(out)

    @classmethod
    def start_values(cls) -> Dict[str, Any]:
        return {v.name: v.start for v in cls.declared() if v.kind == "parameter"}

    @classmethod
    def value_references(cls) -> Dict[str, int]:
        return {v.name: vr for vr, v in enumerate(cls.declared())}

    @classmethod
    def fmu_description(cls) -> str:
        """The description of the FMU: the slave's, then what the runtime needs (one text for every FMU)."""
        from .builder import RUNTIME_NOTE
        return f"{cls.description} {RUNTIME_NOTE}"

    # ----------------------------------------------------------------- parameters -> library
    @classmethod
    def check(cls, values: Dict[str, Any]):
        """Each parameter within its range or choices (FmiError naming every bad one)."""
        problems = [p for v in cls.declared() if v.kind == "parameter" for p in [v.check(values[v.name])] if p]
        if problems:
            raise FmiError(f"{cls.__name__}: invalid parameter{'s' if len(problems) > 1 else ''}: "
                           + "; ".join(problems))

    @classmethod
    def configuration(cls, values: Dict[str, Any], messages: List[Tuple[int, str]]):
        """(mechanism kwargs, integrator settings): a parameter at its "chosen" value passes None (the library
        chooses); with model = "auto" the selection for ``accuracy`` chooses the model letter, the formulation,
        the mesh and the integrator settings that are not set."""
        mech, integ = {}, {}
        for v in cls.declared():
            if v.kind != "parameter" or v.kwarg is None:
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
        values = {**cls.start_values(), **values}
        cls.check(values)
        messages: List[Tuple[int, str]] = []
        mech, integ = cls.configuration(values, messages)
        cls.resource_checks(values, mech, integ, messages)
        try:
            system = cls.make_system(**mech)
        except (ValueError, TypeError) as exc:
            raise FmiError(f"{cls.__name__}: invalid parameters: {exc} (parameters changed from their start "
                           f"values: {cls._changed(values)})") from None
        native = native_model(cls.__name__, cls.FAMILY, system, mech, integ, t0)
        vr = cls.value_references()
        declared = cls.declared()
        inputs = {v.library_name: v.name for v in declared if v.kind == "input"}
        outputs = {v.library_name: v.name for v in declared if v.kind == "output"}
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
