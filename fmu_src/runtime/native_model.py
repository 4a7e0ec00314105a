"""The native model of a built ``System``: the library's plan of buffers and entries (``ancf_model.native``),
as the FMU's plan needs it. Runs in the builder process only: it builds the buffers and runs no kernel (the
builder sets NUMBA_DISABLE_JIT; the native init in the FMU computes the consistent state).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

try:        # at import, so that the build bundles these modules; a Python without numpy fails in native_model()
    from ancf_model.native import abi as _abi, plan as _plan
    from ancf_model.native import controller as _controller  # noqa: F401 - the plan imports it late: bundle it
except ImportError as exc:
    _abi = _plan = None
    _MISSING = exc


@dataclass
class NativeModel:
    """family: "mechanism" or "controller"; F, I, S0, SI0: the buffers; inputs, outputs: the library's names
    in the order of u and y; templates: (number, printf text, info slots) of the entries' messages; info_t:
    the info slot of the time of the state on return; info_message: the info slot that names the message's
    template (None: the template of the status); t0_dependent: S0 holds for this start time only."""

    family: str
    F: Sequence[float]
    I: Sequence[int]
    S0: Sequence[float]
    SI0: Sequence[int]
    inputs: Tuple[str, ...]
    outputs: Tuple[str, ...]
    templates: Tuple[Tuple[int, str, Tuple[int, ...]], ...]
    info_t: int
    info_message: Optional[int] = None
    t0_dependent: bool = True


def native_model(slave: str, family: str, system, mech: dict, integ: dict, t0: float) -> NativeModel:
    """The native model of ``system`` (built from ``mech``) with the integrator settings ``integ`` at ``t0``."""
    if _plan is None:
        raise _MISSING
    if family == "controller":
        plan = _plan.build_controller_plan(system, t0=t0)
    else:
        from ancf_model.integrators import make_integrator
        plan = _plan.mechanism_plan(system, make_integrator(system, "generalized_alpha", **integ), t0)
    templates = tuple((k, text, tuple(args)) for k, (text, args) in enumerate(plan.templates))
    return NativeModel(plan.family, plan.F, plan.I, plan.S0, plan.SI0, tuple(plan.inputs), tuple(plan.outputs),
                       templates, _abi.INFO_T, _abi.INFO_MESSAGE)
