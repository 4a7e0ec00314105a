"""Declarations of a slave's FMI variables: ``Var`` and the constructors the slave modules use.

A parameter whose value the model chooses unless it is set (the mesh, the formulation and the integrator
settings that ``model`` chooses, the data that ``case`` chooses) has a start value that means "chosen"
(``auto``: "auto" for strings, -1 for counts, 0 or -1 for numbers; each description says which), and a
calculated parameter ``<name>_in_use`` that reports the value in use after initialization. The master's
value of a parameter is never changed.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, replace
from typing import Any, Callable, Optional, Tuple

#: the smallest positive normal double: the "min" of a quantity that must be > 0 (FMI has no open bounds)
POSITIVE = sys.float_info.min


@dataclass(frozen=True)
class Var:
    """Declaration of one FMI variable of a slave.

    kind:      "parameter", "calculated" (a calculated parameter: the value in use), "input", "output" or
               "structural" (FMI 3.0: a structural parameter, an array's size; type int, FMI UInt64)
    type:      float, int or str (FMI Real, Integer, String)
    kwarg:     keyword of the mechanism function (parameters only; "" = an integrator setting; None: passed
               to neither, read by the slave)
    lib_name:  inputs/outputs: the library's name, if it differs
    min, max:  valid range (Real, Integer); ``POSITIVE`` as min means "> 0"
    nominal:   typical magnitude (Real)
    choices:   valid values (String)
    auto:      parameters: the start value that means "chosen by the model" (None: a plain parameter)
    in_use:    calculated parameters: the value in use, from the build's context (``Context``)
    dimension: outputs (FMI 3.0): the name of the structural parameter that is this array's size; its
               elements are the library's outputs ``<library name>[k]``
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
    auto: Any = None
    in_use: Optional[Callable[[Any], Any]] = None
    dimension: Optional[str] = None

    @property
    def library_name(self) -> str:
        return self.name if self.lib_name is None else self.lib_name

    def is_auto(self, value) -> bool:
        return self.auto is not None and value == self.auto

    def declared_min(self):
        """The modelDescription's min: the valid range, widened to the "chosen" start value."""
        if self.min is None or self.auto is None:
            return self.min
        return min(self.auto, 0.0 if self.min == POSITIVE else self.min)

    def range_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        what = "a finite number" if self.type is float else "an integer"
        if self.min is not None and self.max is not None and self.min != POSITIVE:
            text = f"{what} in [{self.min:g}, {self.max:g}]"
        else:
            lo = None if self.min is None else ("> 0" if self.min == POSITIVE else f">= {self.min:g}")
            hi = None if self.max is None else f"<= {self.max:g}"
            parts = [p for p in (lo, hi) if p]
            text = what + (" " + " and ".join(parts) if parts else "")
        return text + (f", or {self.auto!r} (chosen by the model)" if self.auto is not None else "")

    def check(self, value) -> Optional[str]:
        """None if ``value`` is valid, else the reason (naming the variable and its valid range)."""
        if self.is_auto(value):
            return None
        if self.type is float:
            ok = math.isfinite(value) and (self.min is None or value >= self.min) and \
                (self.max is None or value <= self.max)
        elif self.type is int:
            ok = (self.min is None or value >= self.min) and (self.max is None or value <= self.max)
        else:
            ok = not self.choices or value in self.choices
        return None if ok else f"{self.name} = {value!r} is invalid: it must be {self.range_text()}"


def real_param(name, start, unit, description, *, kwarg=..., min=None, max=None, nominal=None, positive=False,
               auto=None):
    return Var(name, "parameter", float, float(start), unit, description, name if kwarg is ... else kwarg,
               min=POSITIVE if positive else min, max=max, nominal=nominal, auto=auto)


def int_param(name, start, description, *, kwarg=..., min=None, max=None, auto=None):
    return Var(name, "parameter", int, int(start), "", description, name if kwarg is ... else kwarg,
               min=min, max=max, auto=auto)


def str_param(name, start, description, *, kwarg=..., choices=(), auto=None):
    return Var(name, "parameter", str, str(start), "", description, name if kwarg is ... else kwarg,
               choices=tuple(choices), auto=auto)


def real_input(name, unit, description, start=0.0, lib_name=None, nominal=None):
    return Var(name, "input", float, float(start), unit, description, lib_name=lib_name, nominal=nominal)


def real_output(name, unit, description, lib_name=None, nominal=None):
    return Var(name, "output", float, 0.0, unit, description, lib_name=lib_name, nominal=nominal)


def structural_param(name, start, description, *, kwarg=..., min=None, max=None):
    """An FMI 3.0 structural parameter (UInt64): the size of an array, set in configuration mode only."""
    return Var(name, "structural", int, int(start), "", description, name if kwarg is ... else kwarg,
               min=min, max=max)


def array_output(name, unit, description, dimension, lib_name=None, nominal=None):
    """An FMI 3.0 array output (Float64) of the size of the structural parameter ``dimension``."""
    return Var(name, "output", float, 0.0, unit, description, lib_name=lib_name, nominal=nominal,
               dimension=dimension)


def calculated(param: Var, in_use: Callable[[Any], Any], chooser: str) -> Var:
    """The calculated parameter ``<name>_in_use``: the value of ``param`` in use, ``in_use(context)``."""
    return Var(f"{param.name}_in_use", "calculated", param.type, None, param.unit,
               f"{param.name} in use (chosen by {chooser} unless {param.name} is set), known from the end of "
               f"initialization", nominal=param.nominal, in_use=in_use)


def chosen(param: Var, in_use: Callable[[Any], Any], chooser: str) -> Tuple[Var, Var]:
    """A parameter the model chooses unless it is set (start value ``param.start`` = "chosen"), and the
    calculated parameter ``<name>_in_use`` with the value in use. ``chooser``: who chooses, for the
    descriptions ("the model", "the case")."""
    param = replace(param, auto=param.start, description=f"{param.description}. {param.start!r}: chosen by "
                                                         f"{chooser} ({param.name}_in_use tells the value)")
    return param, calculated(param, in_use, chooser)


def integrator_variables(chooser: str, h_max_nominal: float) -> Tuple[Var, ...]:
    """rho_inf and h_max of the generalized-alpha integration, chosen by the model unless set."""
    return (
        *chosen(real_param("rho_inf", -1.0, "1", "Spectral radius at infinity of the generalized-alpha method, "
                           "0..1", kwarg="", min=0.0, max=1.0), lambda ctx: ctx.integ["rho_inf"], chooser),
        *chosen(real_param("h_max", 0.0, "s", "Largest internal step; each doStep sub-steps with steps <= h_max "
                           "and lands exactly on the communication point", kwarg="", positive=True,
                           nominal=h_max_nominal), lambda ctx: ctx.integ["h_max"], chooser),
    )
