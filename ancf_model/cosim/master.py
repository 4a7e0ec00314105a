"""A small co-simulation master: fixed-step Jacobi and Gauss-Seidel coupling, and a variable communication
step that rejects and retries a step (get/set of every slave's state) when the coupled signals change too
much over it or when a slave discards it.

    cosim = CoSimulation({"SpeedController": ctrl, "SliderCrank": plant},
                         [Connection("SliderCrank", "crank_speed", "SpeedController", "measured_speed"),
                          Connection("SpeedController", "torque", "SliderCrank", "crank_torque")])
    result = cosim.run(10.0, 1e-3, scheme="gauss_seidel")     # structured array: time, Slave.variable ...

Schemes, for a step from t to t + h:
  jacobi        every slave's inputs are set from the outputs at t (read before any input is set), then
                every slave steps: a signal crosses a loop with one step of delay;
  gauss_seidel  the slaves step one after the other (``order``), each with its inputs set from the newest
                outputs: those of a slave that has stepped already are at t + h.
A slave's output here never depends directly on its inputs (the FMUs of this project say so), so no
algebraic loop needs solving at a communication point.

A failure is never a row of NaNs: a slave's error, a discard that the fixed step cannot retry, a non-finite
signal or a signal beyond its ``bounds`` ends the run with ``CoSimulationError``, whose ``result`` holds the
rows up to the last good communication point.
"""
import math
import time
from dataclasses import dataclass
from typing import Callable, Dict, Optional, Sequence, Tuple

import numpy as np

from ..results import structured

SCHEMES = ("jacobi", "gauss_seidel")


class CoSimulationError(RuntimeError):
    """The co-simulation cannot go on; ``result`` holds the rows up to the last good communication point."""

    def __init__(self, message, result=None, t=None):
        super().__init__(message)
        self.result = result
        self.t = t


@dataclass(frozen=True)
class Connection:
    source: str
    output: str
    target: str
    input: str

    @property
    def label(self):
        return f"{self.source}.{self.output} -> {self.target}.{self.input}"


@dataclass
class VariableStep:
    """Variable communication step: a step is rejected (all slaves restored to the step's start) and
    retried with half the size when a slave discards it or when a coupled signal s changes over it by
    more than ``rtol`` (|s| + nominal(s)). A change that halving the step did not reduce below 0.7 of the
    last one is a jump (a setpoint step): that step is accepted. After ``grow_after`` accepted steps whose
    changes stayed below a quarter of the tolerance, the step doubles, up to ``h_max``. A discard below
    ``h_min`` ends the run."""

    h_min: float = 1e-5
    h_max: float = 1e-2
    rtol: float = 0.05
    grow_after: int = 4

    def __post_init__(self):
        for name in ("h_min", "h_max", "rtol"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"VariableStep.{name} must be a finite number > 0, got {value!r}")
        if self.h_min > self.h_max:
            raise ValueError(f"VariableStep.h_min = {self.h_min!r} must be <= h_max = {self.h_max!r}")
        if not (isinstance(self.grow_after, int) and self.grow_after >= 1):
            raise ValueError(f"VariableStep.grow_after must be an integer >= 1, got {self.grow_after!r}")


class CoSimulation:
    """Slaves (objects with ``inputs``, ``outputs``, ``set``, ``get``, ``do_step``, ``get_state``,
    ``set_state``, ``nominal``: ``slaves.FmuSlave`` or ``slaves.LibrarySlave``) and the connections
    between them.

    ``order``: the Gauss-Seidel order (default: the order of ``slaves``). ``record``: the ("slave",
    "variable") pairs to record (default: every output of every slave). ``bounds``: {("slave",
    "variable"): largest |value|}; a recorded or coupled value beyond it is divergence."""

    def __init__(self, slaves: Dict[str, object], connections: Sequence[Connection], order: Optional[Sequence[str]] = None,
                 record: Optional[Sequence[Tuple[str, str]]] = None, bounds: Optional[Dict[Tuple[str, str], float]] = None):
        self.slaves = dict(slaves)
        if not self.slaves:
            raise ValueError("a co-simulation needs at least one slave")
        self.connections = list(connections)
        for c in self.connections:
            for who, var, kind in ((c.source, c.output, "outputs"), (c.target, c.input, "inputs")):
                if who not in self.slaves:
                    raise ValueError(f"connection {c.label}: no slave {who!r}; slaves are {list(self.slaves)}")
                if var not in getattr(self.slaves[who], kind):
                    raise ValueError(f"connection {c.label}: {who} has no {kind[:-1]} {var!r}; its {kind} are "
                                     f"{list(getattr(self.slaves[who], kind))}")
        targets = [(c.target, c.input) for c in self.connections]
        dup = sorted({t for t in targets if targets.count(t) > 1})
        if dup:
            raise ValueError(f"inputs connected more than once: {dup}")
        self.order = list(order) if order is not None else list(self.slaves)
        if sorted(self.order) != sorted(self.slaves):
            raise ValueError(f"order must name every slave once: {list(self.slaves)}, got {self.order}")
        if record is None:
            record = [(name, out) for name, s in self.slaves.items() for out in s.outputs]
        for name, var in record:
            if name not in self.slaves or var not in tuple(self.slaves[name].outputs) + tuple(self.slaves[name].inputs):
                raise ValueError(f"record: {name}.{var} is not a variable of the slaves")
        self.record = list(record)
        self.bounds = dict(bounds or {})
        self.t = 0.0
        self.stats = {}

    def close(self):
        """Close every slave (an FMU slave terminates and frees its instance)."""
        for s in self.slaves.values():
            s.close()

    # ------------------------------------------------------------------ one step
    def _coupled(self):
        """{connection: value of its source output now}."""
        return {c: self.slaves[c.source].get([c.output])[0] for c in self.connections}

    def _step(self, t, h, scheme):
        """One communication step; returns the slave that discarded it (None: done)."""
        if scheme == "jacobi":
            values = self._coupled()
            for c, v in values.items():
                self.slaves[c.target].set({c.input: v})
            for name in self.order:
                if not self.slaves[name].do_step(t, h):
                    return name
            return None
        for name in self.order:
            inputs = {c.input: self.slaves[c.source].get([c.output])[0] for c in self.connections if c.target == name}
            if inputs:
                self.slaves[name].set(inputs)
            if not self.slaves[name].do_step(t, h):
                return name
        return None

    def _row(self, t):
        values = {}
        for name in {n for n, _ in self.record}:
            vars_ = [v for n, v in self.record if n == name]
            values.update(zip(((name, v) for v in vars_), self.slaves[name].get(vars_)))
        return [t] + [values[k] for k in self.record]

    def _check(self, row, t):
        """A message if a recorded or coupled value is not finite or beyond its bound, else None."""
        checked = list(zip(self.record, row[1:])) + [((c.source, c.output), v) for c, v in self._coupled().items()]
        for (name, var), v in checked:
            if not math.isfinite(v):
                return f"{name}.{var} = {v!r} at t = {t:.9g} s"
            bound = self.bounds.get((name, var))
            if bound is not None and abs(v) > bound:
                return f"|{name}.{var}| = {abs(v):.4g} exceeds its bound {bound:.4g} at t = {t:.9g} s"
        return None

    def _change(self, before, rtol):
        """The largest change of a coupled signal since ``before`` (``_coupled()`` then), in units of
        rtol x (|value before| + the signal's nominal value); inf for a non-finite signal."""
        change = 0.0
        after = self._coupled()
        for c, v0 in before.items():
            v1 = after[c]
            if not math.isfinite(v1):
                return math.inf
            scale = abs(v0) + self.slaves[c.source].nominal(c.output)
            change = max(change, abs(v1 - v0) / (rtol * scale))
        return change

    # ------------------------------------------------------------------ the run
    def run(self, t_end, step, scheme="gauss_seidel", t0=0.0, variable: Optional[VariableStep] = None,
            progress: Optional[Callable[[float], None]] = None, times: Optional[Sequence[float]] = None):
        """Run from ``t0`` to ``t_end`` with communication step ``step`` (the first step with ``variable``).
        ``times``: instead of a uniform step, the communication points to step through (increasing, from t0
        to t_end; e.g. the "time" column of a variable-step run, to replay its accepted steps).
        Returns a structured array with fields time and "slave.variable" of ``record``, one row per
        communication point. ``progress(fraction)`` is called after each step. Raises CoSimulationError."""
        times = _check_run(t_end, step, scheme, t0, variable, times)
        names = ["time"] + [f"{n}.{v}" for n, v in self.record]
        rows = [self._row(t0)]
        self.t = float(t0)
        stats = self.stats = {"steps": 0, "rejected": 0, "discarded": 0, "jumps": 0, "h_min_used": step,
                              "wall_time": 0.0}
        start = time.perf_counter()
        n_fixed = max(1, int(round((t_end - t0) / step))) if times is None else times.size - 1
        k = 0
        h = min(step, t_end - t0)
        calm = 0
        reported = 0.0
        last_change = None

        def fail(message):
            stats["wall_time"] = time.perf_counter() - start
            raise CoSimulationError(message, structured(names, rows), self.t)

        while True:
            if variable is None:
                if k >= n_fixed:
                    break
                t_next = (t0 + (k + 1) * (t_end - t0) / n_fixed if times is None   # no drift: from its index
                          else float(times[k + 1]))
            else:
                if self.t >= t_end - 1e-12 * max(1.0, abs(t_end)):
                    break
                h = min(h, t_end - self.t)
                t_next = self.t + h if self.t + h < t_end - 1e-12 * max(1.0, abs(t_end)) else t_end
            t = self.t
            if variable is not None:
                saved = {name: s.get_state() for name, s in self.slaves.items()}
                before = self._coupled()
            discarded = self._step(t, t_next - t, scheme)
            if variable is None:
                if discarded is not None:
                    fail(f"{discarded} discarded the step from t = {t:.9g} s to {t_next:.9g} s "
                         f"({self.slaves[discarded].last_message() or 'no message'}); with a fixed communication "
                         f"step the co-simulation cannot go on. It diverged if the coupled signals grew before "
                         f"(see the rows returned); retry with a smaller step or the variable step.")
            else:
                change = 0.0 if discarded is not None else self._change(before, variable.rtol)
                jump = discarded is None and change > 1.0 and last_change is not None and \
                    change > 0.7 * last_change
                if jump:
                    stats["jumps"] += 1
                if discarded is not None or (change > 1.0 and not jump):
                    last_change = change if discarded is None else None
                    for name, s in self.slaves.items():
                        s.set_state(saved[name])
                    stats["rejected"] += 1
                    stats["discarded"] += discarded is not None
                    h = 0.5 * (t_next - t)
                    calm = 0
                    if h < variable.h_min:
                        why = (f"{discarded} discarded it ({self.slaves[discarded].last_message() or 'no message'})"
                               if discarded is not None else
                               f"the coupled signals change by {change:.3g} times the tolerance over it")
                        fail(f"the variable communication step fell below h_min = {variable.h_min:g} s at "
                             f"t = {t:.9g} s: {why}. The co-simulation diverged or the model cannot be stepped.")
                    stats["h_min_used"] = min(stats["h_min_used"], h)
                    continue
                last_change = None
                calm = calm + 1 if change < 0.25 else 0
                if calm >= variable.grow_after:
                    h, calm = min(variable.h_max, 2.0 * (t_next - t)), 0
                else:
                    h = t_next - t
            self.t = t_next
            k += 1
            stats["steps"] += 1
            row = self._row(t_next)
            problem = self._check(row, t_next)
            if problem:
                fail(f"the co-simulation diverged: {problem} (scheme {scheme}, communication step "
                     f"{t_next - t:g} s). The rows up to t = {t:.9g} s are kept; the coupling is unstable at this "
                     f"step (docs/cosimulation.md).")
            rows.append(row)
            if progress is not None:
                fraction = min(1.0, (t_next - t0) / (t_end - t0))
                if fraction >= reported + 0.005 or fraction >= 1.0:      # about 200 calls per run
                    reported = fraction
                    progress(fraction)
        stats["wall_time"] = time.perf_counter() - start
        return structured(names, rows)


def _check_run(t_end, step, scheme, t0, variable, times):
    """ValueError naming the argument of ``CoSimulation.run`` that is out of range; ``times`` as an array."""
    if scheme not in SCHEMES:
        raise ValueError(f"scheme must be one of {list(SCHEMES)}, got {scheme!r}")
    for name, value in (("t0", t0), ("t_end", t_end)):
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
    if not t_end > t0:
        raise ValueError(f"t_end must be > t0 = {t0!r}, got {t_end!r}")
    if not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
        raise ValueError(f"step must be a finite number > 0, got {step!r}")
    if times is None:
        return None
    times = np.asarray(times, dtype=float)
    if variable is not None:
        raise ValueError("times and variable exclude each other")
    if not (times.ndim == 1 and times.size >= 2 and np.all(np.isfinite(times)) and np.all(np.diff(times) > 0)
            and times[0] == t0 and times[-1] == t_end):
        raise ValueError(f"times must be increasing finite communication points from t0 = {t0!r} to "
                         f"t_end = {t_end!r}")
    return times


def finite_rows(result):
    """The rows of a structured result whose every field is finite (what a CSV should hold)."""
    mask = np.ones(len(result), dtype=bool)
    for name in result.dtype.names:
        mask &= np.isfinite(result[name])
    return result[mask]
