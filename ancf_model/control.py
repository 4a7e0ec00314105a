"""Speed control: a sampled PI law with a measurement filter (first-order stages in series), a torque limit
and anti-windup.

One law, two uses: ``PIController`` runs it on its own (the SpeedController FMU, the co-simulation
master), and ``SpeedControl`` is the same law as a load magnitude inside a ``System``, sampled at the start
of every internal integrator step (the monolithic reference of a co-simulated loop: nothing between the
controller and the plant but the integrator's own step).

At a sample, dt after the previous one, with setpoint r and measurement m:

    y_1 <- y_1 + (1 - exp(-dt/T_f)) (m - y_1)     n = filter_order first-order stages in series, each
    y_k <- y_k + (1 - exp(-dt/T_f)) (y_(k-1) - y_k)   exact for its input held over dt (T_f = 0: y_k = m)
    e   = r - y_n
    I  <- I + dt e                                unless the command is saturated and e drives it further
    u   = clip(kp e + ki I, -limit, limit)        held until the next sample

The filter is 1 / (1 + T_f s)^n. Why several stages (docs/cosimulation.md, "Controller laws
tried"): the crank speed carries undamped flexible modes, and the command feeds power -Re(C e^(-j w tau)) |v|^2
into a mode at w through the loop delay tau; one stage gives C ~ kp / (j w T_f) there, negative damping of
every mode with w tau < pi; n stages give a phase lag n atan(w T_f) and a gain kp / (w T_f)^n.

The state and parameters sit in one array (the layout of ``pi_sample``), so that the compiled step can
keep them with the system's other data.
"""
import math

import numpy as np

from .compiled.jit import njit
from .drives import CONTROLLED, LAW_PARAMS, TimeLaw, as_law
from .outputs import Output
from .signals import HeldInputs, Signal

# slots of the controller array: the filter's first stage in FILTERED, stages 2..n from STAGES on
U, KP, KI, T_FILTER, LIMIT, FILTERED, INTEGRAL, T_LAST, FILTER_ORDER, STAGES = range(10)
#: the largest filter_order (the array has LAW_PARAMS slots)
MAX_FILTER_ORDER = LAW_PARAMS - STAGES + 1


@njit
def pi_sample(p, setpoint, measured, t):
    """Take a sample at time t (the first sample, or a repeated time, only re-evaluates the command)."""
    first = p[T_LAST] != p[T_LAST]                              # NaN: no sample yet
    dt = 0.0 if first else t - p[T_LAST]
    if dt < 0.0:
        dt = 0.0
    tf = p[T_FILTER]
    order = max(1, int(p[FILTER_ORDER]))
    hold = first or tf <= 0.0                                   # the filter starts at (or is) the measurement
    a = 0.0 if hold else 1.0 - math.exp(-dt / tf)
    y = measured
    for k in range(order):
        j = FILTERED if k == 0 else STAGES + k - 1
        if hold:
            p[j] = y
        else:
            p[j] += a * (y - p[j])
        y = p[j]
    e = setpoint - y
    limit = p[LIMIT]
    trial = p[KI] * (p[INTEGRAL] + dt * e) + p[KP] * e
    if abs(trial) <= limit or (trial > limit and e < 0.0) or (trial < -limit and e > 0.0):
        p[INTEGRAL] += dt * e                                   # conditional integration (anti-windup)
    u = p[KP] * e + p[KI] * p[INTEGRAL]
    p[U] = min(limit, max(-limit, u))
    p[T_LAST] = t
    return p[U]


def _check(kp, ki, t_filter, limit, filter_order=1):
    if isinstance(filter_order, (float, np.floating)) and float(filter_order).is_integer():
        filter_order = int(filter_order)
    if not (isinstance(filter_order, (int, np.integer)) and not isinstance(filter_order, bool)
            and 1 <= filter_order <= MAX_FILTER_ORDER):
        raise ValueError(f"filter_order must be an integer in [1, {MAX_FILTER_ORDER}], got {filter_order!r}")
    for name, value, low in (("kp", kp, 0.0), ("ki", ki, 0.0), ("t_filter", t_filter, 0.0)):
        if not (isinstance(value, (int, float, np.integer, np.floating)) and math.isfinite(value) and value >= low):
            raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    if not (isinstance(limit, (int, float, np.integer, np.floating)) and limit > 0 and not math.isnan(limit)):
        raise ValueError(f"limit must be a number > 0 (inf for none), got {limit!r}")


def controller_array(kp, ki, t_filter, limit, filter_order=1):
    _check(kp, ki, t_filter, limit, filter_order)
    p = np.zeros(LAW_PARAMS)
    p[[KP, KI, T_FILTER, LIMIT, FILTER_ORDER]] = kp, ki, t_filter, limit, int(filter_order)
    p[T_LAST] = np.nan
    return p


class PIController:
    """The PI law on its own: ``sample(setpoint, measured, t) -> command``; state in ``get_state``."""

    def __init__(self, kp, ki, t_filter=0.0, limit=math.inf, filter_order=1):
        self.p = controller_array(kp, ki, t_filter, limit, filter_order)

    def sample(self, setpoint, measured, t):
        return float(pi_sample(self.p, float(setpoint), float(measured), float(t)))

    @property
    def command(self):
        return float(self.p[U])

    def get_state(self):
        return self.p.copy()

    def set_state(self, state):
        self.p[:] = state


class SpeedControl(TimeLaw):
    """The PI law as a load magnitude in a ``System``: its value is the command, sampled at the start of each
    internal step from ``setpoint`` (a number, input name or time law) and ``measured`` (an ``Output``, e.g.
    the crank's ``SlopeRate``). Use it as the torque of a load; ``Magnitude(control)`` outputs the command."""
    code = CONTROLLED
    mutable = True

    def __init__(self, setpoint, measured, kp, ki, t_filter=0.0, limit=math.inf, filter_order=1):
        if not isinstance(measured, Output):
            raise ValueError(f"measured must be an outputs.Output, got {type(measured).__name__}")
        self.setpoint = as_law(setpoint)
        self.measured = measured
        self.p = controller_array(kp, ki, t_filter, limit, filter_order)

    def params(self):
        return self.p

    def get_state(self):
        return self.p.copy()

    def set_state(self, state):
        self.p[:] = state


def speed_control_load(system, options, measured, description, default_setpoint=0.0, named=None):
    """The ``SpeedControl`` of a mechanism's ``speed_control`` option (a dict of kp, ki, t_filter,
    filter_order, limit and setpoint) on ``measured``. The setpoint is a number, a time law, "input" (adds the
    system input speed_setpoint, described by ``description``) or a name of ``named`` (name -> a function
    returning the law, e.g. the spin-up's "profile")."""
    options = dict(options)
    setpoint = options.pop("setpoint", default_setpoint)
    named = named or {}
    if isinstance(setpoint, str):
        if setpoint == "input":
            system.add_input("speed_setpoint", "rad/s", description)
            setpoint = "speed_setpoint"
        elif setpoint in named:
            setpoint = named[setpoint]()
        else:
            names = "".join(f", {n!r}" for n in named)
            raise ValueError(f"speed_control setpoint must be a number, a time law{names} or 'input', "
                             f"got {setpoint!r}")
    unknown = set(options) - {"kp", "ki", "t_filter", "limit", "filter_order"}
    if unknown:
        raise ValueError(f"speed_control takes kp, ki, t_filter, filter_order, limit, setpoint; got {sorted(unknown)}")
    return SpeedControl(setpoint, measured, **options)


# ----------------------------------------------------------------------------- the controller on its own
#: Default gains of the speed controller, for the slider-crank at the SliderCrank FMU's defaults, chosen on the
#: linearised sampled loop (``ancf_studies.cosim.linear``; the numbers: docs/cosimulation.md and
#: docs/figures/cosim_results_laws.md):
#:   kp, ki:   the rigid loop's crossover kp / J of order 1 rad/s over the crank's effective inertia J, the
#:             integral corner ki / kp = 0.5 rad/s;
#:   t_filter, filter_order: five first-order stages whose phase lag at the first flexible mode the crank
#:             speed carries is about a whole turn, so that the command damps that mode for any loop delay up
#:             to a Jacobi step of 10 ms, and whose gain at the higher modes is below what generalised-alpha's
#:             numerical damping takes out of them (one stage fed the modes: a lag of 90 degrees plus the delay);
#:   limit:    the paper's drive torque, 0.01 N m.
SPEED_CONTROL_DEFAULTS = dict(kp=1.5e-3, ki=7.5e-4, t_filter=0.08, filter_order=5, limit=0.01)
#: The default setpoint profile [rad/s, s]: ramp to 4 rad/s over 5 s, hold, step to 5 rad/s at 20 s (why: see
#: docs/cosimulation.md: the rod deflects by a few per cent of its length, far below where it fails).
SETPOINT_PROFILE_DEFAULTS = dict(level_1=4.0, ramp_time=5.0, level_2=5.0, step_time=20.0)

SETPOINT_SOURCES = ("input", "profile", "spin_up")


def setpoint_law(source="input", **params):
    """The setpoint of a speed controller: "input" (None: the controller's speed_setpoint input), "profile"
    (``RampStep`` from level_1, ramp_time, level_2, step_time) or "spin_up" (``SpinUpSpeed``: Eq. 56's speed
    from omega_s, T_s)."""
    from .drives import RampStep, SpinUpSpeed
    if source == "input":
        return None
    if source == "profile":
        p = {**SETPOINT_PROFILE_DEFAULTS, **{k: v for k, v in params.items() if k in SETPOINT_PROFILE_DEFAULTS}}
        return RampStep(p["level_1"], p["ramp_time"], p["level_2"], p["step_time"])
    if source == "spin_up":
        return SpinUpSpeed(params.get("omega_s", 6.0), params.get("T_s", 15.0))
    raise ValueError(f"setpoint must be one of {list(SETPOINT_SOURCES)}, got {source!r}")


class ControllerSystem:
    """The PI law as a system on its own, with the inputs and outputs of the SpeedController FMU:
    inputs ``speed_setpoint`` (used when ``setpoint`` is None) and ``measured_speed`` [rad/s], output
    ``torque`` [N m]. ``setpoint``: None (the input) or a time law (``setpoint_law``)."""

    def __init__(self, kp=SPEED_CONTROL_DEFAULTS["kp"], ki=SPEED_CONTROL_DEFAULTS["ki"],
                 t_filter=SPEED_CONTROL_DEFAULTS["t_filter"], limit=SPEED_CONTROL_DEFAULTS["limit"], setpoint=None,
                 filter_order=SPEED_CONTROL_DEFAULTS["filter_order"]):
        self.name = "speed_controller"
        controller_array(kp, ki, t_filter, limit, filter_order)    # the checks
        self.gains = dict(kp=kp, ki=ki, t_filter=t_filter, limit=limit, filter_order=int(filter_order))
        if setpoint is not None and not isinstance(setpoint, TimeLaw):
            setpoint = as_law(setpoint)
        self.setpoint = setpoint
        self.input_signals = {
            "speed_setpoint": Signal("speed_setpoint", "rad/s", "Crank speed setpoint"),
            "measured_speed": Signal("measured_speed", "rad/s", "Measured crank speed"),
        }
        self.output_signals = {"torque": Signal("torque", "N.m", "Torque command")}
        self.model_description = {**self.gains, "setpoint": "input" if setpoint is None else type(setpoint).__name__}

    @property
    def input_names(self):
        return tuple(self.input_signals)

    @property
    def output_names(self):
        return tuple(self.output_signals)


class SampledController:
    """A ``ControllerSystem`` with the interface of ``Simulation`` (what the SpeedController FMU maps):
    ``advance_to(t)`` takes the sample at the current time from the inputs there and holds its command
    until t; ``outputs()`` is the command held over the last interval (0 before the first). A setting of an
    input changes the output only at the next ``advance_to``: no output depends directly on an input. The
    monolithic ``SpeedControl`` samples the same way at the start of every internal step."""

    def __init__(self, system, t0=0.0, **_ignored):
        self.system = system
        self.controller = PIController(**system.gains)
        self._t = float(t0)
        self.held_inputs = HeldInputs()
        for name in system.input_names:
            self.held_inputs.add(name, 0.0, t0)

    @property
    def t(self):
        return self._t

    def set_input(self, name, value, derivative=0.0):
        self.held_inputs.set(name, value, derivative, self._t)

    def input_value(self, name, t=None):
        return self.held_inputs.value(name, self._t if t is None else t)

    def _setpoint(self, t):
        law = self.system.setpoint
        return self.input_value("speed_setpoint", t) if law is None else law(t)

    def advance_to(self, t_target):
        from .integrators.base import StepResult
        if not (math.isfinite(t_target) and t_target >= self._t):
            return StepResult(False, f"t_target must be finite and >= t={self._t}, got {t_target!r}", None)
        if t_target > self._t:
            t = self._t
            self.controller.sample(self._setpoint(t), self.input_value("measured_speed", t), t)
            self._t = float(t_target)
        return StepResult(True, "ok", None)

    def outputs(self):
        return {"torque": self.controller.command}

    def get_state(self):
        return (self._t, self.controller.get_state(), *self.held_inputs.get_state())

    def set_state(self, state):
        t, p, *inputs = state
        self._t = float(t)
        self.controller.set_state(p)
        self.held_inputs.set_state(inputs)

    def serialize_state(self, state=None) -> bytes:
        import pickle
        return pickle.dumps(self.get_state() if state is None else state, protocol=pickle.HIGHEST_PROTOCOL)

    def deserialize_state(self, data: bytes):
        import pickle
        self.set_state(pickle.loads(data))


def speed_controller(kp=SPEED_CONTROL_DEFAULTS["kp"], ki=SPEED_CONTROL_DEFAULTS["ki"],
                     t_filter=SPEED_CONTROL_DEFAULTS["t_filter"], limit=SPEED_CONTROL_DEFAULTS["limit"],
                     filter_order=SPEED_CONTROL_DEFAULTS["filter_order"],
                     setpoint="profile", level_1=SETPOINT_PROFILE_DEFAULTS["level_1"],
                     ramp_time=SETPOINT_PROFILE_DEFAULTS["ramp_time"], level_2=SETPOINT_PROFILE_DEFAULTS["level_2"],
                     step_time=SETPOINT_PROFILE_DEFAULTS["step_time"], omega_s=6.0, T_s=15.0):
    """The speed controller as a ``ControllerSystem`` (the SpeedController FMU's parameters): ``setpoint`` is
    "profile" (the ramp-hold-step of level_1, ramp_time, level_2, step_time), "spin_up" (Eq. 56's speed
    with omega_s, T_s) or "input" (the speed_setpoint input)."""
    law = setpoint_law(setpoint, level_1=level_1, ramp_time=ramp_time, level_2=level_2, step_time=step_time,
                       omega_s=omega_s, T_s=T_s)
    system = ControllerSystem(kp, ki, t_filter, limit, law, filter_order)
    system.model_description["setpoint"] = setpoint
    return system
