"""Declarations of a slave's FMI variables: ``Var`` and the constructors the slave modules use."""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Any, Callable, Optional, Tuple

#: the smallest positive normal double: the "min" of a quantity that must be > 0 (FMI has no open bounds)
POSITIVE = sys.float_info.min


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
