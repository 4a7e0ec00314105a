"""One object that runs a ``System``: the command line, the studies, the figures and the FMUs all use it.

    sim = Simulation(system, method="generalized_alpha", rho_inf=0.7, h_max=1e-3, tol=1e-6)
    sim.set_input("crank_torque", 0.01)
    result = sim.advance_to(0.1)      # sub-steps (<= h_max) and lands exactly on 0.1 s
    sim.outputs()                     # {"rod_midpoint_deflection": ..., ...}

``advance_to`` returns a ``StepResult`` (success, message). On failure the simulation is rolled back to
where it was before the call, so a caller (an FMU master) can retry with a shorter interval. An input is
held from the moment it is set, or, with ``set_input(name, value, derivative)``, linear in time from then
on: u(t) = value + derivative (t - t_set) (first-order input interpolation, FMI's
fmi2SetRealInputDerivatives). ``get_state``/``set_state`` copy the whole state (including the drives, the
held inputs and the integrator's reusable factorization), so a restored simulation continues
bit-identically; ``serialize_state``/``deserialize_state`` do the same through bytes.

``enable_error_estimate(output)`` keeps a run-time estimate of that output's relative error
(``error_estimate.OutputErrorEstimate``: the error accumulated so far over the largest |y| so far, the
phase error of the time step and of the beam mesh), sampled after every ``advance_to`` and at every output
time of ``run``; ``error_estimate`` reads it (None when not enabled), ``held_input_cost`` the estimated cost of
holding the inputs over the communication steps. Both are part of the state.

Generalized-alpha on a system whose laws and outputs are all compiled (the FMUs' case and most runs) runs
on the native entries (``native``): the state is the flat buffers S, SI of the system's plan and
``advance_to`` is one ``mechanism_step``, the same arithmetic as an FMU's C core calling the entry.
Any other system (a Python time function or output, another method, a drive of its own) runs the
integrator from Python (``native.plan.native_reason`` says why).
"""
import math
import pickle
import time

import numpy as np

from .error_estimate import OutputErrorEstimate
from .integrators import METHODS, StepResult, make_integrator
from .native.abi import OK
from .native.engine import NativeMechanism
from .native.plan import native_reason
from .outputs import ErrorEstimate
from .results import structured

TWO_PI = 2.0 * math.pi


class Simulation:
    def __init__(self, system, method="generalized_alpha", rho_inf=0.7, h_max=1e-3, tol=1e-6, t0=0.0, **options):
        if method not in METHODS:
            raise ValueError(f"method must be one of {list(METHODS)}, got {method!r}")
        self.system = system.finalize()
        self.method = method
        self.integrator = make_integrator(self.system, method, rho_inf=rho_inf, h_max=h_max, tol=tol, **options)
        self.t0 = float(t0)
        self._unwrap = self.system.unwrapped_outputs()
        self._names = self.system.output_names
        reason = native_reason(self.system, self.integrator, in_process=True)
        if reason and any(isinstance(f, ErrorEstimate) for f, _ in self.system._outputs.values()):
            raise ValueError(f"an error-estimate output needs the native step, and this simulation runs from "
                             f"Python ({reason}): remove the output or use Simulation.enable_error_estimate")
        self._native = None if reason else NativeMechanism(self.system, self.integrator, self.t0)
        self._last = {}
        self._estimate = None
        if self._native is not None:
            self.integrator._cnt = self._native.counters       # the counters live in the state's SI
        else:
            self._state = self.integrator.initial_state(t0)
            self._last = self._evaluate_outputs()

    @property
    def native(self):
        """Whether the simulation runs on the native entries."""
        return self._native is not None

    @property
    def t(self):
        return self._native.t if self._native is not None else self._state.t

    @property
    def state(self):
        """The state as the integrator's ``IntegratorState`` (a copy on the native path)."""
        return self._native.integrator_state() if self._native is not None else self._state

    @state.setter
    def state(self, state):
        if self._native is not None:
            self._native.set_integrator_state(state, self.integrator)
        else:
            self._state = state

    def enable_error_estimate(self, output, mesh=True, scale=0.0, calibration=0.0):
        """Estimate the relative error of ``output`` from now on (``error_estimate``; ``mesh``: with the beam
        mesh's term; ``scale``: the smallest peak the ratios are taken against; ``calibration``: the
        calibrated term's coefficient, ``error_estimate.calibration``; ``OutputErrorEstimate``);
        returns the ``OutputErrorEstimate``. ValueError for an unknown output or a method other than
        generalized_alpha."""
        self._estimate = OutputErrorEstimate.for_output(self.system, self.integrator, output, mesh, scale,
                                                        calibration)
        self._estimated = self._names.index(output)
        self._held_before = self._inputs_now()[0]
        self._estimate.update(self.t, self.outputs()[output])
        return self._estimate

    def _inputs_now(self):
        """(values set, any slope non-zero) of the inputs: with no slope, what the next step holds."""
        held = self.system.held_inputs
        return tuple(held.values.values()), any(held.slopes.values())

    def _sample(self, y, inputs):
        values, sloped = inputs
        self._estimate.held_step(not sloped and values != self._held_before, y)
        self._held_before = values
        self._estimate.update(self.t, y)

    @property
    def held_input_cost(self):
        """The estimated cost of holding the inputs over the communication steps so far, relative to the
        peak of the estimated output (``OutputErrorEstimate.held_step``; None if not enabled)."""
        return None if self._estimate is None else self._estimate.held_input_cost

    @property
    def error_estimate(self):
        """The estimated relative error of the output ``enable_error_estimate`` named (None if not enabled)."""
        return None if self._estimate is None else self._estimate.value

    def set_input(self, name, value, derivative=0.0):
        """Set input ``name`` to ``value`` at the current time, with slope ``derivative`` [unit/s] from now on."""
        self.system.held_inputs.set(name, value, derivative, self.t)

    def input_value(self, name, t=None):
        """The value input ``name`` has at time t (default: now)."""
        return self.system.input_value(name, self.t if t is None else t)

    def advance_to(self, t_target):
        """Advance to ``t_target`` (>= t). Returns the integrator's StepResult; rolls back on failure."""
        if not np.isfinite(t_target) or t_target < self.t:
            return StepResult(False, f"t_target must be finite and >= t={self.t}, got {t_target!r}", self.state)
        inputs = self._inputs_now() if self._estimate is not None else None
        if self._native is not None:
            success, message, error = self._native.advance_to(float(t_target))
            if success and self._estimate is not None:
                self._sample(float(self._native.y_last[self._estimated]), inputs)
            return _Result(success, message, error, self._native)
        # integrator states are never changed in place, so keeping the reference is a snapshot
        saved = (self.state, self.system.aux_state(), self._last)
        if self.system.begin_interval(self.state.t):
            # a prescribed velocity jumps (held-speed drive): restart from the impulse-momentum balance
            s = self.state
            self.state = self.integrator.restart(s, self.system.project_velocity(s.z, s.v, s.t))
        result = self.integrator.advance(self.state, float(t_target))
        if result.success:
            self.state = result.state
            self._last = self._evaluate_outputs()
            if self._estimate is not None:
                self._sample(self._last[self._estimate.name], inputs)
        else:
            self.state, aux, self._last = saved
            self.system.set_aux_state(aux)
        return result

    def outputs(self):
        """The outputs at the current state (evaluated once per ``advance_to``; a copy)."""
        return self._native.outputs() if self._native is not None else dict(self._last)

    def _evaluate_outputs(self):
        s = self.state
        out = dict(zip(self._names, self.system.output_values(s.z, s.v, s.t, s.lam).tolist()))
        for name in self._unwrap:
            if name in self._last:
                out[name] += TWO_PI * round((self._last[name] - out[name]) / TWO_PI)
        return out

    def get_state(self):
        """The whole state (with the error estimate's, when enabled, as a last element)."""
        s = self.system
        if self._native is not None:
            saved = ("native",) + self._native.get_state() + (s.held_inputs.get_state(),)
        else:
            saved = self.state.copy(), s.aux_state(), s.held_inputs.get_state(), dict(self._last)
        return saved if self._estimate is None else saved + (("error_estimate", self._estimate.get_state()),)

    def set_state(self, saved):
        if isinstance(saved, tuple) and saved and isinstance(saved[-1], tuple) and saved[-1][:1] == ("error_estimate",):
            if self._estimate is None:
                raise ValueError("the state holds an error estimate: enable_error_estimate first")
            self._estimate.set_state(saved[-1][1])
            saved = saved[:-1]
            self.system.held_inputs.set_state(saved[-1] if self._native is not None else saved[2])
            self._held_before = self._inputs_now()[0]       # held over the last step: its value at its start
        if self._native is not None:
            if not (isinstance(saved, tuple) and len(saved) == 4 and isinstance(saved[0], str)):
                raise ValueError("not a state of a simulation on the native entries (get_state)")
            _, S, SI, inputs = saved
            self._native.set_state((S, SI))
            self.system.held_inputs.set_state(inputs)
            return
        state, aux, inputs, last = saved
        self.state = state.copy()
        self.system.set_aux_state(aux)
        self.system.held_inputs.set_state(inputs)
        self._last = dict(last)

    def serialize_state(self, state=None) -> bytes:
        """Bytes of ``state`` (a ``get_state()`` result; default: the current state)."""
        return pickle.dumps(self.get_state() if state is None else state, protocol=pickle.HIGHEST_PROTOCOL)

    def deserialize_state(self, data: bytes):
        self.set_state(pickle.loads(data))

    def run(self, t_end, dt_out=None, inputs=None, progress=None):
        """Run to ``t_end`` and return a structured array with fields t and every output.

        ``inputs`` maps input names to functions of time, sampled at the start of each output interval
        and held over it. ``progress(fraction)`` is called after each interval. Raises RuntimeError with
        the integrator's reason if a step fails. The CPU time is in ``self.cpu_time``.
        """
        if not np.isfinite(t_end) or t_end < self.t:
            raise ValueError(f"t_end must be finite and >= t={self.t}, got {t_end!r}")
        dt_out = self.integrator.h_max if dt_out is None else dt_out
        if not np.isfinite(dt_out) or dt_out <= 0:
            raise ValueError(f"dt_out must be a finite number > 0, got {dt_out!r}")
        names = ("t",) + self.system.output_names
        n = int(np.ceil((t_end - self.t) / dt_out - 1e-9))
        t0 = self.t
        times = [t0 + (t_end - t0) * k / n for k in range(1, n + 1)] if n else []
        start = time.thread_time()     # the run is this thread's (process_time: a slow call on some machines)
        if not inputs and self._compiled_run_possible():
            table = self._run_compiled(np.array(times, dtype=float), progress)
            self.cpu_time = time.thread_time() - start
            result = np.zeros(table.shape[0], dtype=[(name, "f8") for name in names])
            for k, name in enumerate(names):
                result[name] = table[:, k]
            return result
        rows = [[self.t] + list(self.outputs().values())]
        for k, tk in enumerate(times):
            for name, f in (inputs or {}).items():
                self.set_input(name, f(self.t))
            result = self.advance_to(tk)
            if not result.success:
                raise RuntimeError(f"simulation failed: {result.message}")
            rows.append([self.t] + list(self.outputs().values()))
            if progress is not None:
                progress((k + 1) / n)
        self.cpu_time = time.thread_time() - start
        return structured(names, rows)

    def _compiled_run_possible(self):
        """Whole output grids in one compiled call: on the native entries, no drive that takes inputs at
        interval starts."""
        return self._native is not None and not self.system.drives

    def _run_compiled(self, times, progress):
        """The rows [t, outputs] now and at ``times``, one array, advancing in compiled chunks (about 1 % of
        the run each, for the progress callback); raises RuntimeError with the integrator's reason if a step
        fails."""
        names = self.system.output_names
        unwrap = [names.index(name) for name in self._unwrap]
        chunk = max(1, len(times) // 100) if progress is not None else max(1, len(times))
        native = self._native
        table = np.empty((len(times) + 1, len(names) + 1))
        table[0, 0], table[0, 1:] = self.t, native.y_last
        for c in range(0, len(times), chunk):
            part = times[c:c + chunk]
            status, message, values = native.run(part)
            reached = len(values)
            for j in unwrap:                       # continuous angles, continuing from the last output
                column = np.unwrap(np.concatenate([[native.y_last[j]], values[:, j]]))
                values[:, j] = column[1:]
            if reached:
                native.y_last[:] = values[reached - 1]
            table[1 + c:1 + c + reached, 0], table[1 + c:1 + c + reached, 1:] = part[:reached], values
            if self._estimate is not None:
                self._estimate.update_many(part[:reached], values[:reached, self._estimated])
            if status != OK:
                raise RuntimeError(f"simulation failed: {message}")
            if progress is not None:
                progress((c + len(part)) / len(times))
        return table


class _Result(StepResult):
    """The ``StepResult`` of a native step: its state (``IntegratorState``) is made when first read, from a
    copy of the buffers taken at the step."""

    def __init__(self, success, message, error, native):
        self.success, self.message, self.error = success, message, error
        self._native, self._saved, self._state = native, native.get_state(), None

    @property
    def state(self):
        if self._state is None:
            self._state = self._native.integrator_state(self._saved)
        return self._state