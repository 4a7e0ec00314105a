"""``Binding``: what our FMI 2.0 binary (fmu_src/c/) calls for one FMU instance.

It implements the FMI rules that do not depend on the mechanism, for any pythonfmu slave: which variable may
be set in which phase, value references and their types, the status of every call, the log filter, FMU
states. Every method returns a status (int) or a tuple whose first item is the status, and never raises an
``Exception``: ``FmiError`` becomes fmi2Error (the call did nothing), any other exception fmi2Error with the
traceback logged and the instance in the error state (``ERROR_STATE``).
"""
from __future__ import annotations

import math
import traceback
from typing import Optional

from pythonfmu import Fmi2Causality, Fmi2Variability
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real, String

from . import state_format
from .state_format import StateHandle
from .status import DISCARD, ERROR, ERROR_STATE, OK, PHASE_BITS, WARNING, FmiError

_TYPES = {Real: "Real", Integer: "Integer", Boolean: "Boolean", String: "String"}
_CONVERT = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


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

    def _call_and_enter(self, fname, fn, phase):
        """``fn()`` as ``_call``; on OK the instance enters ``phase``."""
        status = self._call(fname, fn)
        if status == OK:
            self._enter(phase)
        return status

    def enter_initialization_mode(self):
        return self._call_and_enter("fmi2EnterInitializationMode", self.slave.enter_initialization_mode,
                                    "initialization")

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
        return self._call_and_enter("fmi2Terminate", self.slave.terminate, "terminated")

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
            return (OK, StateHandle(self.phase, self.slave._get_fmu_state()))
        except FmiError as exc:
            return (self._error(exc), None)
        except Exception as exc:  # noqa: BLE001
            return (self._unexpected("fmi2GetFMUstate", exc), None)

    def set_fmu_state(self, handle):
        if not isinstance(handle, StateHandle):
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
        if not isinstance(handle, StateHandle):
            return (self._error("fmi2SerializeFMUstate: not an FMU state of this FMU"), None)
        try:
            inner = type(self.slave)._fmu_state_to_bytes(handle.inner)
            return (OK, state_format.frame(handle.phase, inner))
        except FmiError as exc:
            return (self._error(exc), None)
        except Exception as exc:  # noqa: BLE001
            return (self._unexpected("fmi2SerializeFMUstate", exc), None)

    def deserialize_fmu_state(self, data):
        try:
            phase, inner = state_format.unframe(data)
        except FmiError as exc:
            return (self._error(exc), None)
        try:
            return (OK, StateHandle(phase, type(self.slave)._fmu_state_from_bytes(inner)))
        except FmiError as exc:
            return (self._error(exc), None)
        except Exception as exc:  # noqa: BLE001
            return (self._error(f"fmi2DeSerializeFMUstate: not a state of this FMU ({type(exc).__name__}: "
                                f"{exc})"), None)

    def free(self):
        self.slave = None
        return OK

