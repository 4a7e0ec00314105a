"""Time laws and drives: the spin-up profile (Eq. 56), the cantilever load (Eq. 57), the crank torque, a
held-speed drive whose angle integrates an input exactly over each communication interval, and the
system inputs themselves.

Every magnitude of a load and every prescribed motion is a ``TimeLaw``: a kernel code and a few
parameters, evaluated by one compiled function, ``law_eval``, which the system assembly, the compiled
time step and the Python methods below all call (there is no second copy of any formula). A law gives
its value and its first and second time derivatives (``deriv`` = 0, 1, 2); a drive reads them as
angle(t), speed(t), accel(t).

A system input (``InputSignal``) is held, or, if a derivative was given, linear in time from the moment
it was set: u(t) = u + du/dt (t - t_set). That is what an FMU with ``canInterpolateInputs`` receives.

A plain Python function of t is accepted too (``PythonLaw``): the compiled step evaluates it at exactly the
times it needs, from a table sampled ahead on the predicted step grid, else through a callback into Python,
or, for a function numba compiles, as compiled code (``callbacks``); or, on request, the per-step Python
driver evaluates it.

Drives with internal state expose ``get_state``/``set_state`` and ``begin_interval(t, system)``, which
``System.begin_interval`` calls before each interval; it returns True when the prescribed velocity jumps
there (an impulsive change the integrator must restart from).
"""
import ctypes
import math

import numpy as np

from .callbacks import (CALLBACK, P_COUNT, P_FUNCTION, P_MEMO_SET, P_MEMO_T, P_MEMO_VALUE, P_MODE, P_TABLE,
                        P_VALUE, P_VALUES, call_address, compile_law, is_numba_function, load_double)
from .compiled.jit import njit

LAW_PARAMS = 16     # a speed controller needs 9 + filter stages (control.py)

CONSTANT, INPUT, CRANK_TORQUE, COSINE_RAMP, SPIN_UP, HELD_SPEED, PYTHON, CONTROLLED, RAMP_STEP, SPIN_UP_SPEED = range(10)


@njit(refcounts=False)
def python_law_value(p, t):
    """The value at t of a ``PythonLaw`` with parameter slots p (``callbacks``): the held value, or the last
    time's again, or the sampled table's entry at exactly t, or the function's (compiled, or a callback)."""
    if p[P_MODE] == 0.0:
        return p[P_VALUE]
    if p[P_MEMO_SET] != 0.0 and p[P_MEMO_T] == t:
        return p[P_MEMO_VALUE]
    lo, hi = 0, int(p[P_COUNT]) - 1
    times = int(p[P_TABLE])
    found = -1
    while lo <= hi:
        mid = (lo + hi) // 2
        tm = load_double(times, mid)
        if tm < t:
            lo = mid + 1
        elif tm > t:
            hi = mid - 1
        else:
            found = mid
            break
    value = load_double(int(p[P_VALUES]), found) if found >= 0 else call_address(int(p[P_FUNCTION]), t)
    p[P_MEMO_VALUE], p[P_MEMO_T], p[P_MEMO_SET] = value, t, 1.0
    return value


@njit(refcounts=False)
def law_eval(code, p, t, deriv, inputs):
    """Value (deriv 0) or time derivative (1, 2) of law ``code`` with parameters ``p`` at time t.

    ``inputs`` holds [value, slope, time set] of each system input, one after another."""
    if code == PYTHON:
        return python_law_value(p, t) if deriv == 0 else 0.0
    if code == CONSTANT or code == CONTROLLED:
        return p[0] if deriv == 0 else 0.0              # CONTROLLED: the command of control.SpeedControl
    if code == INPUT:
        k = 3 * int(p[0])
        if deriv == 0:
            return inputs[k] + inputs[k + 1] * (t - inputs[k + 2])
        return inputs[k + 1] if deriv == 1 else 0.0
    if code == CRANK_TORQUE:
        # M(t) = M0 (1 - exp(-t/tau)) for t <= t_off, 0 after (the slider-crank drive of ref. [3])
        if t > p[2]:
            return 0.0
        e = math.exp(-t / p[1])
        if deriv == 0:
            return p[0] * (1.0 - e)
        return p[0] * e / p[1] if deriv == 1 else -p[0] * e / (p[1] * p[1])
    if code == COSINE_RAMP:
        # Eq. 57: F = F0/2 (1 - cos(pi t / T)) for t < T, F0 after
        if t >= p[1]:
            return p[0] if deriv == 0 else 0.0
        c = math.pi / p[1]
        if deriv == 0:
            return 0.5 * p[0] * (1.0 - math.cos(c * t))
        if deriv == 1:
            return 0.5 * p[0] * c * math.sin(c * t)
        return 0.5 * p[0] * c * c * math.cos(c * t)
    if code == SPIN_UP:
        # Eq. 56: theta = ws/Ts (t^2/2 + (Ts/2pi)^2 (cos(2 pi t/Ts) - 1)) for t < Ts, ws (t - Ts/2) after
        ws, Ts = p[0], p[1]
        if t >= Ts:
            if deriv == 0:
                return ws * (t - 0.5 * Ts)
            return ws if deriv == 1 else 0.0
        c = 2.0 * math.pi / Ts
        if deriv == 0:
            return ws / Ts * (0.5 * t * t + (math.cos(c * t) - 1.0) / (c * c))
        if deriv == 1:
            return ws / Ts * (t - math.sin(c * t) / c)
        return ws / Ts * (1.0 - math.cos(c * t))
    if code == RAMP_STEP:
        # 0 -> p[0] linearly over [0, p[1]], held, p[2] from t >= p[3] (a speed setpoint profile)
        if t >= p[3]:
            return p[2] if deriv == 0 else 0.0
        if t >= p[1]:
            return p[0] if deriv == 0 else 0.0
        if t <= 0.0:
            return 0.0
        if deriv == 0:
            return p[0] * t / p[1]
        return p[0] / p[1] if deriv == 1 else 0.0
    if code == SPIN_UP_SPEED:
        # the speed of Eq. 56 as a value: ws/Ts (t - Ts/2pi sin(2 pi t/Ts)) for t < Ts, ws after
        ws, Ts = p[0], p[1]
        if t >= Ts:
            return ws if deriv == 0 else 0.0
        c = 2.0 * math.pi / Ts
        if deriv == 0:
            return ws / Ts * (t - math.sin(c * t) / c)
        if deriv == 1:
            return ws / Ts * (1.0 - math.cos(c * t))
        return ws / Ts * c * math.sin(c * t)
    if code == HELD_SPEED:
        # theta = theta_0 + omega (t - t_0) + alpha (t - t_0)^2 / 2: p = [t_0, theta_0, omega, alpha]
        dt = t - p[0]
        if deriv == 0:
            return p[1] + p[2] * dt + 0.5 * p[3] * dt * dt
        return p[2] + p[3] * dt if deriv == 1 else p[3]
    return math.nan


_NO_INPUTS = np.zeros(0)


class TimeLaw:
    """A function of time with a compiled kernel: ``law(t)``, ``law.derivative(t, n)``."""

    code = CONSTANT
    mutable = False          # parameters change during a run (written before every compiled call)

    def params(self) -> np.ndarray:
        raise NotImplementedError

    def breakpoints(self):
        """The times where the law's value or a derivative jumps (the integrator lands a step on each and
        restarts there)."""
        return ()

    def _eval(self, t, deriv):
        p = np.zeros(LAW_PARAMS)
        values = self.params()
        p[:len(values)] = values
        return float(law_eval(self.code, p, float(t), deriv, _NO_INPUTS))

    def __call__(self, t):
        return self._eval(t, 0)

    def derivative(self, t, n=1):
        return self._eval(t, n)

    # drive interface: angle, speed, acceleration of a prescribed coordinate
    def angle(self, t):
        return self._eval(t, 0)

    def speed(self, t):
        return self._eval(t, 1)

    def accel(self, t):
        return self._eval(t, 2)


class Constant(TimeLaw):
    code = CONSTANT

    def __init__(self, value):
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"a constant magnitude must be finite, got {value!r}")
        self.value = value

    def params(self):
        return [self.value]


class InputSignal(TimeLaw):
    """The system input ``name`` (its index is resolved by the system)."""
    code = INPUT

    def __init__(self, name):
        self.name = name
        self.index = -1

    def params(self):
        return [float(self.index)]

    def _eval(self, t, deriv):
        raise TypeError(f"input {self.name!r} has no value outside a system; use System.inputs")


class CrankTorqueLaw(TimeLaw):
    """M(t) = amplitude (1 - exp(-t/tau)) for t <= t_off, 0 after (the slider-crank drive of ref. [3])."""
    code = CRANK_TORQUE

    def __init__(self, amplitude=0.01, tau=0.167, t_off=0.7):
        if not (math.isfinite(amplitude) and math.isfinite(t_off)):
            raise ValueError("amplitude and t_off must be finite")
        if not (math.isfinite(tau) and tau > 0):
            raise ValueError(f"tau must be a finite number > 0, got {tau!r}")
        self.amplitude, self.tau, self.t_off = float(amplitude), float(tau), float(t_off)

    def params(self):
        return [self.amplitude, self.tau, self.t_off]

    def breakpoints(self):
        return (self.t_off,)


class CosineRamp(TimeLaw):
    """Eq. 57: F = F0/2 (1 - cos(pi t / T)) for t < T, F0 after (T = 1 s in the paper)."""
    code = COSINE_RAMP

    def __init__(self, F0=0.09, T=1.0):
        if not math.isfinite(F0):
            raise ValueError(f"F0 must be finite, got {F0!r}")
        if not (math.isfinite(T) and T > 0):
            raise ValueError(f"T must be a finite number > 0, got {T!r}")
        self.F0, self.T = float(F0), float(T)

    def params(self):
        return [self.F0, self.T]

    def breakpoints(self):
        return (self.T,)


class SpinUpProfile(TimeLaw):
    """Eq. 56: theta = ws/Ts (t^2/2 + (Ts/2pi)^2 (cos(2 pi t/Ts) - 1)) for t < Ts, ws (t - Ts/2) after."""
    code = SPIN_UP

    def __init__(self, omega_s, T_s):
        if not np.isfinite(omega_s):
            raise ValueError(f"omega_s must be finite, got {omega_s!r}")
        if not np.isfinite(T_s) or T_s <= 0:
            raise ValueError(f"T_s must be a finite number > 0, got {T_s!r}")
        self.omega_s, self.T_s = float(omega_s), float(T_s)

    def params(self):
        return [self.omega_s, self.T_s]

    def breakpoints(self):
        return (self.T_s,)


class RampStep(TimeLaw):
    """A setpoint profile: 0 -> ``level_1`` linearly over [0, ``ramp_time``], held, then ``level_2`` from
    ``step_time`` on (a step)."""
    code = RAMP_STEP

    def __init__(self, level_1, ramp_time, level_2, step_time):
        for name, value in (("level_1", level_1), ("level_2", level_2)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
        if not (math.isfinite(ramp_time) and ramp_time > 0):
            raise ValueError(f"ramp_time must be a finite number > 0, got {ramp_time!r}")
        if not (math.isfinite(step_time) and step_time >= ramp_time):
            raise ValueError(f"step_time must be a finite number >= ramp_time = {ramp_time!r}, got {step_time!r}")
        self.level_1, self.ramp_time = float(level_1), float(ramp_time)
        self.level_2, self.step_time = float(level_2), float(step_time)

    def params(self):
        return [self.level_1, self.ramp_time, self.level_2, self.step_time]

    def breakpoints(self):
        return (self.ramp_time, self.step_time)


class SpinUpSpeed(SpinUpProfile):
    """The hub speed of Eq. 56 as a value (a speed setpoint): d/dt of ``SpinUpProfile`` (its parameters and
    checks)."""
    code = SPIN_UP_SPEED


class HeldSpeedDrive(TimeLaw):
    """Angle driven by the input ``input_name`` [rad/s], held over each interval, or linear over it when the
    input has a derivative (``Simulation.set_input(..., derivative)``).

    theta(t) = theta_0 + omega (t - t_0) + alpha (t - t_0)^2 / 2 inside an interval; at each interval start
    the angle is carried over and the input's value omega and derivative alpha are taken, so the angle is
    continuous and exactly integrated.
    """
    code = HELD_SPEED
    mutable = True

    def __init__(self, input_name="hub_speed", angle0=0.0):
        self.input_name = input_name
        self._t0, self._theta0, self._omega, self._alpha = 0.0, float(angle0), 0.0, 0.0

    def params(self):
        return [self._t0, self._theta0, self._omega, self._alpha]

    def begin_interval(self, t, system):
        """Carry the angle over and take the input's value and derivative at t; True if the prescribed
        speed or acceleration jumps there (the integrator restarts from consistent values)."""
        speed, alpha = self.speed(t), self._alpha
        self._theta0 = self.angle(t)
        self._t0 = float(t)
        self._omega = float(system.input_value(self.input_name, t))
        self._alpha = float(system.input_slopes[self.input_name])
        return speed != self._omega or alpha != self._alpha

    def get_state(self):
        return (self._t0, self._theta0, self._omega, self._alpha)

    def set_state(self, state):
        self._t0, self._theta0, self._omega, self._alpha = state


class PythonLaw(TimeLaw):
    """Any Python function of t alone, evaluated at each time a step asks for (its end time; the left and
    right limits at a breakpoint). Its derivatives are taken as zero.

    ``evaluation``: "sampled" evaluates it in Python ahead of the compiled step, on the step grid the step
    control will take (``sample``), and calls back into Python for a time off that grid (a halved step);
    "compiled" compiles it with numba (``callbacks.compile_law``; a ValueError if numba cannot); "auto"
    (default) is "compiled" for a numba-compiled function and "sampled" for any other; "step" takes the
    run off the compiled drivers: the per-step Python driver evaluates it. ``breakpoints``: the times where
    it or a derivative jumps (steps land on them, as on a compiled law's). ``vectorized``: it accepts an
    array of times (sampling calls it once per chunk; its values may then differ from scalar calls in the
    last bit). A value that is not finite, or an exception, fails the step; the failure's message names
    the law (``error``)."""
    code = PYTHON
    mutable = True
    EVALUATIONS = ("auto", "sampled", "compiled", "step")

    def __init__(self, function, evaluation="auto", breakpoints=(), vectorized=False, name=None):
        if not callable(function):
            raise ValueError(f"function must be callable, got {function!r}")
        if evaluation not in self.EVALUATIONS:
            raise ValueError(f"evaluation must be one of {self.EVALUATIONS}, got {evaluation!r}")
        breaks = tuple(float(b) for b in breakpoints)
        if not all(math.isfinite(b) for b in breaks):
            raise ValueError(f"breakpoints must be finite times, got {breakpoints!r}")
        self.function = function
        self.label = name or getattr(function, "__qualname__", None) or repr(function)
        self.vectorized, self._breaks = bool(vectorized), tuple(sorted(breaks))
        self.value, self._t = 0.0, None
        self.error = None
        self.compiled = None
        if evaluation == "compiled" or (evaluation == "auto" and is_numba_function(function)):
            self.compiled = compile_law(function)
            if self.compiled is None:
                raise ValueError(f"numba cannot compile the time law {self.label!r}; use evaluation='sampled'")
        self.evaluation = "compiled" if self.compiled is not None else ("step" if evaluation == "step" else "sampled")
        self._table, self._count, self._callback = np.zeros(128), 0, None

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_callback"] = None
        if state["compiled"] is not None:
            state["compiled"] = True                 # compiled again where it is unpickled
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        if self.compiled is True:
            self.compiled = compile_law(self.function)
            if self.compiled is None:
                self.evaluation = "sampled"

    def breakpoints(self):
        return self._breaks

    def params(self):
        """The parameter slots (``callbacks``): the held value, or the addresses of the table and the
        function for the compiled step."""
        p = [0.0] * (P_VALUES + 1)
        p[P_VALUE] = self.value
        if self.evaluation != "step":
            cap = self._table.size // 2
            p[P_MODE] = 1.0
            p[P_FUNCTION] = float(self._function_address())
            p[P_TABLE], p[P_VALUES] = float(self._table.ctypes.data), float(self._table.ctypes.data + 8 * cap)
            p[P_COUNT] = float(self._count)
        return p

    def _function_address(self):
        if self.compiled is not None:
            return self.compiled.address
        if self._callback is None:
            self._callback = CALLBACK(self._value)
        return ctypes.cast(self._callback, ctypes.c_void_p).value

    def _fail(self, what, t):
        if self.error is None:
            self.error = f"the time law {self.label!r} (a Python function) {what} at t={float(t)!r}"

    def _value(self, t):
        """f(t), or NaN (the failure kept in ``error``)."""
        try:
            value = float(self.function(t))
        except Exception as exc:                       # noqa: BLE001 (any failure of the user's function)
            self._fail(f"raised {exc!r}", t)
            return math.nan
        if not math.isfinite(value):
            self._fail(f"returned {value!r}", t)
        return value

    def sample(self, times):
        """Evaluate the law ahead at ``times`` (the predicted step grid) into the table the compiled step
        reads; the table ends before the first time where it fails (that time is then called back)."""
        if self.evaluation != "sampled":
            return
        times = np.unique(np.asarray(times, dtype=float))
        cap = self._table.size // 2
        if times.size > cap:
            cap = max(times.size, 2 * cap)
            self._table = np.zeros(2 * cap)
        values = None
        if self.vectorized:
            try:
                values = np.asarray(self.function(times), dtype=float)
                values = values if values.shape == times.shape else None
            except Exception:                           # noqa: BLE001 (then point by point)
                values = None
        if values is None:
            f = self.function
            values = np.empty(times.size)
            for k, t in enumerate(times.tolist()):
                try:
                    values[k] = f(t)
                except Exception:                       # noqa: BLE001 (the callback reports it if needed)
                    values[k] = math.nan
                    break
        good = np.isfinite(values)
        n = times.size if good.all() else int(np.argmin(good))
        self._table[:n], self._table[cap:cap + n] = times[:n], values[:n]
        self._count = n

    def __call__(self, t):
        return float(self.function(t))

    def update(self, t):
        """Hold the value at t (the per-step Python driver); ValueError naming the law if it fails."""
        if self._t is not None and t == self._t:
            return
        try:
            value = float(self.function(t))
        except Exception as exc:
            raise ValueError(f"the time law {self.label!r} (a Python function) raised {exc!r} at t={t}") from exc
        if not math.isfinite(value):
            raise ValueError(f"the time law {self.label!r} (a Python function) returned {value!r} at t={t}")
        self.value, self._t = value, t


def as_law(source):
    """A number, the name of a system input, a ``TimeLaw`` or a Python function of t -> a ``TimeLaw``."""
    if isinstance(source, TimeLaw):
        return source
    if isinstance(source, str):
        return InputSignal(source)
    if callable(source):
        return PythonLaw(source)
    if isinstance(source, (int, float, np.integer, np.floating)) and not isinstance(source, bool):
        return Constant(source)
    raise ValueError(f"a magnitude must be a number, an input name, a TimeLaw or a function of t, got {source!r}")


def cantilever_tip_force(F0=0.09):
    """Eq. 57: F = F0/2 (1 - cos(pi t)) for t < 1 s, F0 after."""
    return CosineRamp(F0, 1.0)


def crank_torque_law(amplitude=0.01, tau=0.167, t_off=0.7):
    """M(t) = amplitude (1 - exp(-t/tau)) for t <= t_off, 0 after (the slider-crank drive of ref. [3])."""
    return CrankTorqueLaw(amplitude, tau, t_off)
