"""The speed loops of this project: the SpeedController around SliderCrank (the crank speed) or around
SpinUp (the hub speed, tracking Eq. 56), as a ``CoSimulation`` of FMUs or of the same models in this
process, and their monolithic references (the same PI law sampled at every internal integrator step).

Parameters go by their FMU names (``plant``: SliderCrank's or SpinUp's, ``controller``: SpeedController's),
so that the in-process and FMU runs are configured the same way; unnamed ones keep the FMUs' start values.

Measures of a run: ``revolution_mean`` (the crank speed averaged over the last revolution: the inertia of a
slider-crank changes with the angle, so even a perfect speed loop of finite bandwidth leaves a ripple
within a revolution, while its integral action drives the mean to the setpoint), ``settling`` and
``vibration`` (the crank speed's high-frequency content, per second).
"""
import math
import os

import numpy as np

from ..control import SampledController, speed_controller
from ..mechanisms import fmu_record, slider_crank, spin_up
from ..results import structured
from ..simulation import Simulation
from .master import Connection, CoSimulation
from .slaves import FmuSlave, LibrarySlave

#: FMU parameter name -> library keyword, where they differ
_CONTROLLER_KW = {"torque_limit": "limit", "speed_1": "level_1", "speed_2": "level_2"}
_INTEGRATOR = ("method", "rho_inf", "h_max", "tol")
#: per plant FMU: the measured speed, the torque input, and the plant parameters a speed loop needs (SpinUp's
#: hub must follow the torque, not Eq. 56)
LOOPS = {
    "SliderCrank": dict(speed="crank_speed", torque="crank_torque", plant={}),
    "SpinUp": dict(speed="hub_speed", torque="hub_torque", plant=dict(drive="torque")),
}
#: a speed beyond this is divergence [rad/s]
SPEED_BOUND = 1e3
#: the spin-up loop (Simo & Vu-Quoc's beam, model D): a hub of 40 kg m^2 (a 1 kW-class servo motor through a
#: 300:1 gear; a tenth of the beam's inertia about the hub) driven by a torque that tracks the speed of Eq. 56.
#: Gains from the linearised plant (``ancf_studies.cosim.linear``; docs/cosimulation.md): the crossover and the
#: filter's corner below the first flexible mode with this hub, the PI zero a decade below the crossover, and a
#: limit above the torque the prescribed motion needs.
SPIN_UP_LOOP = dict(plant=dict(hub_inertia=40.0),
                    controller=dict(setpoint="spin_up", omega_s=6.0, T_s=15.0, kp=1000.0, ki=300.0, t_filter=0.3, filter_order=1,
                                    torque_limit=500.0))


def plant_defaults(name, model="auto", accuracy=None):
    """The library keywords of the SliderCrank or SpinUp FMU at its start values: with model = "auto" the
    configuration ``selection.fmu_selection`` picks for ``accuracy`` (default: the FMU's, ``record.fmu``; the
    model letter, formulation, mesh and integrator), with a model letter that model's mesh and the
    selection's integrator (the FMUs' start values of method, rho_inf, h_max)."""
    from ..selection import fmu_selection
    record = fmu_record(name)
    sel = fmu_selection(record.name, record.fmu.accuracy if accuracy is None else accuracy)
    integ = dict(method=sel.method, rho_inf=sel.rho_inf, h_max=sel.h_max)
    if model != "auto":
        return dict(model=model, **integ)
    if name == "SliderCrank":
        mesh = dict(rod_elements=sel.elements, rod_modes=sel.modes, crank_elements=sel.crank_elements, crank_modes=0)
    else:
        mesh = dict(elements=sel.elements, modes=sel.modes)
    return dict(model=sel.model, formulation=sel.formulation, **mesh, **integ)


def _split_plant(name, plant):
    """(mechanism kwargs, integrator kwargs) of a plant given by FMU parameter names, as the FMU builds it."""
    plant = dict(plant or {})
    defaults = plant_defaults(name, plant.pop("model", "auto"), plant.pop("accuracy", None))
    p = {**defaults, **plant}
    integ = {k: p.pop(k) for k in _INTEGRATOR if k in p}
    return p, integ


def loop_plant(plant_name, plant):
    """``plant`` (FMU parameter names) with the parameters the loop needs (``LOOPS``): every master and
    backend runs the plant with them; a conflicting value is a ValueError."""
    if plant_name not in LOOPS:
        raise ValueError(f"plant must be one of {list(LOOPS)}, got {plant_name!r}")
    params = dict(plant or {})
    for name, value in LOOPS[plant_name]["plant"].items():
        if params.get(name, value) != value:
            raise ValueError(f"{name} must be {value!r} in a speed loop around {plant_name}, got {params[name]!r}")
        params[name] = value
    return params


def controller_kwargs(controller):
    return {_CONTROLLER_KW.get(k, k): v for k, v in (controller or {}).items()}


def _plant_system(name, mech, torque="input", speed_control=None):
    if name == "SliderCrank":
        if speed_control is not None:
            return slider_crank(speed_control=speed_control, **mech)
        return slider_crank(crank_torque=torque, **mech)
    if speed_control is not None:
        return spin_up(speed_control=speed_control, **mech)
    return spin_up(**mech)


def speed_loop(plant_name="SliderCrank", plant=None, controller=None, backend="library", fmu_dir="dist"):
    """The co-simulation of the SpeedController and ``plant_name`` ("SliderCrank" or "SpinUp"): the plant's
    speed to measured_speed, the torque to the plant's torque input. ``backend``: "library" (the models in
    this process) or "fmu" (``fmu_dir``/SliderCrank.fmu or SpinUp.fmu and SpeedController.fmu through
    fmpy). Gauss-Seidel order: the controller first (it samples the plant's speed at t; its command drives
    the plant over the same step). Returns a ``CoSimulation``."""
    plant = loop_plant(plant_name, plant)
    loop = LOOPS[plant_name]
    if backend == "library":
        mech, integ = _split_plant(plant_name, plant)
        sim = Simulation(_plant_system(plant_name, mech), **integ)
        plant_slave = LibrarySlave(sim, {loop["torque"]: loop["torque"]},
                                   {n: n for n in sim.system.output_names}, {loop["speed"]: 5.0, loop["torque"]: 0.01})
        ctrl = SampledController(speed_controller(**controller_kwargs(controller)))
        ctrl_slave = LibrarySlave(ctrl, {"speed_setpoint": "speed_setpoint", "measured_speed": "measured_speed"},
                                  {"torque": "torque"}, {"torque": 0.01})
    elif backend == "fmu":
        plant_slave = FmuSlave(os.path.join(fmu_dir, f"{plant_name}.fmu"), plant_name, plant)
        try:
            ctrl_slave = FmuSlave(os.path.join(fmu_dir, "SpeedController.fmu"), "SpeedController",
                                  dict(controller or {}))
        except Exception:
            plant_slave.close()
            raise
    else:
        raise ValueError(f"backend must be 'library' or 'fmu', got {backend!r}")
    connections = [Connection(plant_name, loop["speed"], "SpeedController", "measured_speed"),
                   Connection("SpeedController", "torque", plant_name, loop["torque"])]
    record = [("SpeedController", "torque")] + [(plant_name, o) for o in plant_slave.outputs]
    return CoSimulation({"SpeedController": ctrl_slave, plant_name: plant_slave}, connections,
                        order=["SpeedController", plant_name], record=record,
                        bounds={(plant_name, loop["speed"]): SPEED_BOUND})


def monolithic(plant_name="SliderCrank", t_end=10.0, plant=None, controller=None, dt_out=None, h_max=None,
               progress=None):
    """The monolithic reference of ``speed_loop``: the controller's law (``control.SpeedControl``) sampled at
    the start of every internal step of the plant's integrator (h_max: the plant's unless given).
    Returns a structured array with the co-simulation's field names (time, SpeedController.torque,
    plant.outputs)."""
    mech, integ = _split_plant(plant_name, loop_plant(plant_name, plant))
    if h_max is not None:
        integ["h_max"] = h_max
    c = speed_controller(**controller_kwargs(controller))
    if c.setpoint is None:
        raise ValueError("the monolithic reference needs a setpoint law (controller setpoint 'profile' or "
                         "'spin_up'), not the speed_setpoint input")
    system = _plant_system(plant_name, mech, speed_control=dict(setpoint=c.setpoint, **c.gains))
    sim = Simulation(system, **integ)
    out = sim.run(t_end, dt_out or integ["h_max"], progress=progress)
    torque = "control_torque" if plant_name == "SliderCrank" else "hub_drive_torque"
    names = ["time", "SpeedController.torque"] + [f"{plant_name}.{n}" for n in system.output_names
                                                   if n != "control_torque"]
    cols = [out["t"], out[torque]] + [out[n] for n in system.output_names if n != "control_torque"]
    return structured(names, np.column_stack(cols))


# ------------------------------------------------------------------ measures
def revolution_mean(t, angle):
    """The speed averaged over the last revolution, at each time (NaN before the first): 2 pi over the
    time the angle took to advance by 2 pi (interpolated)."""
    t, angle = np.asarray(t, float), np.asarray(angle, float)
    target = angle - 2 * math.pi
    out = np.full(t.shape, np.nan)
    ok = target >= angle[0]
    if not ok.any():
        return out
    # angle is increasing where the crank turns forward; np.interp needs it increasing
    a = np.maximum.accumulate(angle)
    t_back = np.interp(target[ok], a, t)
    out[ok] = 2 * math.pi / np.maximum(t[ok] - t_back, 1e-300)
    return out


def settling(t, setpoint, mean_speed, holds, tol=0.01):
    """For each hold [t_start, t_end) of a constant setpoint: (settling time after t_start: the last time
    the revolution-mean speed was outside tol of the setpoint, minus t_start; the error at the hold's
    end). The settling time is NaN if it never enters the band."""
    out = []
    for a, b in holds:
        m = (t >= a) & (t < b) if b < t[-1] else (t >= a)
        err = np.abs(mean_speed[m] / setpoint[m] - 1.0)
        bad = np.where(~(err <= tol))[0]
        if len(bad) == m.sum():
            out.append((math.nan, float(err[-1])))
        else:
            out.append((float(t[m][bad[-1]] - a) if len(bad) else 0.0, float(err[-1])))
    return out


def vibration(t, speed, window=0.05):
    """The rms of the speed minus its moving average over ``window`` seconds, for each whole second."""
    t, speed = np.asarray(t, float), np.asarray(speed, float)
    h = float(np.median(np.diff(t)))
    m = max(3, int(round(window / h)))
    per = int(round(1.0 / h))
    out = []
    for k in range(len(t) // per):
        seg = speed[k * per:(k + 1) * per]
        smooth = np.convolve(seg, np.ones(m) / m, mode="same")
        out.append(float(np.std((seg - smooth)[m:-m])) if len(seg) > 2 * m else math.nan)
    return np.array(out)
