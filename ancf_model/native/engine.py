"""A ``Simulation``'s state as the native buffers of its plan, advanced by the native entries
(``mechanism_step``, ``mechanism_run``): the library and a C caller of the entries do the same arithmetic.

``NativeMechanism`` keeps S, SI (the state), W, WI (scratch) and the small arrays of a call; it converts
between S and the integrator's ``IntegratorState`` (``state``), and keeps the model's Python objects (the
sampled controllers, the held-speed drives) in step with S after every call (``CompiledModel.readback``).
A time law given as a Python function (``drives.PythonLaw``) is sampled ahead on the step grid of each
call (``drivers.step_times``) and its slots in S rewritten before the call; a failure names it.
"""
import math

import numpy as np

from ..compiled.layout import H_BRK, H_LAW, H_NBRK, LAW_W
from ..drives import PythonLaw
from ..integrators.base import IntegratorState
from ..integrators.generalized_alpha.drivers import step_times
from ..integrators.generalized_alpha.method import (N_SCALARS, S_HASPREV, S_HCUR, S_HNEXT, S_HPREV, S_LATE,
                                                   S_LUH, S_LUVALID, S_RUN, S_T)
from .abi import INFO_ERROR, INFO_FAIL_T, N_INFO, OK, format_message
from .buffers import N_COUNTERS, SI_CNT, SI_DYN, SI_HOLD, SI_LU, SI_PIV, SI_X, SI_Y
from .mechanism import mechanism_init, mechanism_run, mechanism_step
from .plan import mechanism_plan


def landing_step(t, t_target):
    """h with t + h == t_target exactly (the entries step from t to t + h)."""
    h = t_target - t
    while t + h < t_target:
        h = math.nextafter(h, math.inf)
    while t + h > t_target:
        h = math.nextafter(h, -math.inf)
    return h


class NativeMechanism:
    """The buffers of one plan (``plan.mechanism_plan``) and the calls of the entries on them."""

    def __init__(self, system, integrator, t0):
        plan = mechanism_plan(system, integrator, t0, in_process=True)
        self.plan, self.system, self.model = plan, system, system.compiled
        self.F, self.I = plan.F, plan.I
        self.S, self.SI = plan.S0.copy(), plan.SI0.copy()
        self.W, self.WI = np.zeros(plan.sizes["n_W"]), np.zeros(plan.sizes["n_WI"], dtype=np.int64)
        self.inputs, self.names = plan.inputs, plan.outputs
        self.u, self.du = plan.u0.copy(), np.zeros(len(plan.inputs))
        self.y, self.info = np.zeros(len(plan.outputs)), np.zeros(N_INFO)
        self._views()
        I = self.I
        self._python = [(law, int(I[I[H_LAW] + LAW_W * self.model.law_number(law) + 1])) for law in self.model.laws
                        if isinstance(law, PythonLaw)]
        self._grid = (integrator.h_max, integrator.adaptive,
                      tuple(self.F[I[H_BRK]:I[H_BRK] + I[H_NBRK]].tolist()) if integrator.breakpoints else ())
        self._laws_before([], float(t0))
        status = mechanism_init(self.F, self.I, self.S, self.SI, self.W, self.WI, float(t0), self.u, self.du, self.y,
                                self.info)
        if status != OK:
            raise ValueError(self._failure())

    def _views(self):
        (self.scal, self.X, self.dyn, self.hold, self.y_last, self.LU, self.piv,
         self.counters) = self._blocks(self.S, self.SI)    # counters: the integrator's (its _cnt)

    def _blocks(self, S, SI):
        """(scal, X, dyn, hold, y_last, LU, piv, counters): views of the blocks of S and SI."""
        nz, m = self.model.nz, self.model.m
        n, nf = self.model.factor_shape
        o = int(SI[SI_X])
        return (S[:N_SCALARS], S[o:o + 5 * nz + m], S[int(SI[SI_DYN]):int(SI[SI_HOLD])],
                S[int(SI[SI_HOLD]):int(SI[SI_Y])], S[int(SI[SI_Y]):int(SI[SI_Y]) + len(self.names)],
                S[int(SI[SI_LU]):int(SI[SI_LU]) + nf * n].reshape(n, nf), SI[int(SI[SI_PIV]):int(SI[SI_PIV]) + n],
                SI[int(SI[SI_CNT]):int(SI[SI_CNT]) + N_COUNTERS])

    @property
    def t(self):
        return float(self.scal[S_T])

    def outputs(self):
        return dict(zip(self.names, self.y_last.tolist()))

    def _laws_before(self, targets, t=None):
        """The Python laws sampled on the step grid from t (default: now) through ``targets`` and their
        slots in S rewritten."""
        if not self._python:
            return
        h_max, adaptive, breaks = self._grid
        t = self.t if t is None else t
        times = [t] + list(targets) if adaptive else step_times(t, targets, h_max, float(self.scal[S_HCUR]), breaks)
        for law, off in self._python:
            law.error = None
            law.sample(times)
            p = law.params()
            self.dyn[off:off + len(p)] = p

    def _failure(self):
        """The message of a failed call, with the first failure of a Python law."""
        message = format_message(self.info)
        for law, _ in self._python:
            if law.error is None and law.evaluation == "compiled":     # compiled code cannot say: ask Python
                law._value(float(self.info[INFO_FAIL_T]))
        errors = [law.error for law, _ in self._python if law.error]
        return f"{message}; {errors[0]}" if errors else message

    def _readback(self):
        self.model.readback(self.dyn)

    def _take_inputs(self, t):
        held = self.system.held_inputs
        for k, name in enumerate(self.inputs):
            self.u[k] = held.value(name, t)
            self.du[k] = held.slopes[name]

    def advance_to(self, t_target):
        """(success, message, error estimate): one ``mechanism_step`` from t to t_target (>= t)."""
        t = self.t
        self._take_inputs(t)
        h = landing_step(t, t_target)
        self._laws_before([t + h])
        status = mechanism_step(self.F, self.I, self.S, self.SI, self.W, self.WI, t, h, self.u, self.du, self.y,
                                self.info)
        if status != OK:
            return False, self._failure(), float(self.info[INFO_ERROR])
        self._readback()
        return True, "ok", float(self.info[INFO_ERROR])

    def run(self, times):
        """(status, message, raw outputs at the times reached): ``mechanism_run`` through ``times``."""
        self._take_inputs(self.t)
        self._laws_before(times)
        out = np.empty((len(times), len(self.names)))
        status, reached = mechanism_run(self.F, self.I, self.S, self.SI, self.W, self.WI, self.u, self.du,
                                        np.ascontiguousarray(times, dtype=float), out, self.info)
        self._readback()
        return status, ("ok" if status == OK else self._failure()), out[:reached]

    # ------------------------------------------------------------ state
    def get_state(self):
        return self.S.copy(), self.SI.copy()

    def set_state(self, saved):
        S, SI = saved
        self.S[:], self.SI[:] = S, SI
        self._readback()

    def integrator_state(self, saved=None):
        """The state (default: now; else a ``get_state()``) as the integrator's ``IntegratorState``: copies,
        with ``GeneralizedAlpha``'s extra data."""
        nz, m = self.model.nz, self.model.m
        scal, X, dyn, hold, y_last, LU, piv, counters = self._blocks(*(saved or (self.S, self.SI)))
        extra = {"abar": X[3 * nz + m:4 * nz + m].copy(), "h_next": float(scal[S_HNEXT]),
                 "fresh_starts": float(scal[S_LATE]), "inputs": hold[:3 * len(self.inputs)].copy(),
                 "h_halved": float(scal[S_HCUR]), "run": float(scal[S_RUN]),
                 "lu": (LU.copy(), piv.copy(), float(scal[S_LUH])) if scal[S_LUVALID] else None}
        if scal[S_HASPREV]:
            extra["a_prev"], extra["h_prev"] = X[4 * nz + m:].copy(), float(scal[S_HPREV])
        return IntegratorState(float(scal[S_T]), X[:nz].copy(), X[nz:2 * nz].copy(), X[2 * nz:3 * nz].copy(),
                               X[3 * nz:3 * nz + m].copy(), extra)

    def set_integrator_state(self, state, integrator):
        """S from an ``IntegratorState`` (``GeneralizedAlpha._pack``'s arithmetic; the last outputs stay)."""
        X, LU, piv, scal = integrator._pack(state)
        self.X[:], self.LU[:], self.piv[:], self.scal[:] = X, LU, piv, scal
        old = state.extra.get("inputs")
        if old is not None:
            self.hold[:len(old)] = old
