"""The family "mechanism" through its C entries (ctypes on the cfuncs, as the FMU's C core calls them) against
``Simulation`` (which runs on the same entries from Python): the same numbers to the last bit, states that
restore exactly, failures that say why and leave the last good state, bad arguments refused."""
import ctypes
import math

import numpy as np
import pytest

from native_support import CCaller, lockstep, slider_crank_default, spin_up_default

from ancf_model import Hub, HubTorque, Simulation, System
from ancf_model.control import SampledController, speed_controller
from ancf_model.drives import SpinUpSpeed, crank_torque_law
from ancf_model.native.abi import (BAD_BUFFERS, BAD_INPUT, BAD_STEP, BAD_TIME, INFO_FAIL_T, INFO_NEWTON, INFO_STATUS,
                                   INFO_T, INFO_T_REACHED, OK, TEMPLATES, INFO_MESSAGE, format_message)
from ancf_model.native.buffers import N_COUNTERS, SI_CNT, SI_EST
from ancf_model.native.plan import build_controller_plan, build_plan
from ancf_model.outputs import Coordinate, Velocity

TORQUE = crank_torque_law()


def _started(cfuncs, sim):
    caller = CCaller(cfuncs, build_plan(sim))
    plan_u = [sim.input_value(n) for n in sim.system.input_names]
    assert caller.init(sim.t, plan_u) == OK
    assert np.array_equal(caller.outputs, list(sim.outputs().values()))
    return caller


def test_slider_crank_at_the_fmu_default_is_bit_identical_through_the_c_entries(cfuncs):
    """1.6 s of SliderCrank at its FMU default with the paper's torque held over 1 ms (the torque cut at
    0.7 s included): every output of every step, and the whole state at the end, to the last bit."""
    sim = slider_crank_default()
    caller = _started(cfuncs, sim)
    library, native = lockstep(sim, caller, 1600, 1e-3, lambda t: {"crank_torque": TORQUE(t)})
    assert np.array_equal(library, native)
    _, S, SI, _ = sim.get_state()
    assert np.array_equal(S, caller.S) and np.array_equal(SI, caller.SI)
    angle = library[:, list(sim.outputs()).index("crank_angle")]
    assert angle[-1] > 1.0 and np.all(np.diff(angle) > -1e-9)          # the crank turned, never back


@pytest.mark.parametrize("drive", ["profile", "speed", "torque"])
def test_spin_up_drives_are_bit_identical_through_the_c_entries(cfuncs, drive):
    """SpinUp at its FMU default over 1.6 s at 10 ms: the Eq. 56 profile, a held speed input (a new speed at
    every step restarts the integrator from the projected velocity) and a torque input."""
    sim = spin_up_default(drive)
    caller = _started(cfuncs, sim)
    speed = SpinUpSpeed(6.0, 15.0)
    inputs = {"profile": lambda t: {}, "speed": lambda t: {"hub_speed": speed(t)},
              "torque": lambda t: {"hub_torque": 300.0 * math.sin(t)}}[drive]
    library, native = lockstep(sim, caller, 160, 1e-2, inputs)
    assert np.array_equal(library, native)
    hub_speed = library[:, list(sim.outputs()).index("hub_speed")]
    if drive == "speed":            # the hub follows the held input: at each step's end, the speed set at its start
        assert np.allclose(hub_speed[:-1], [speed(k * 1e-2) for k in range(159)], rtol=0, atol=1e-9)
    assert np.all(np.isfinite(library))


def test_linear_inputs_are_bit_identical_through_the_c_entries(cfuncs):
    """Inputs given with their slope (FMI's input derivatives): u + du (s - t) over each step."""
    sim = slider_crank_default()
    caller = _started(cfuncs, sim)
    library, native = lockstep(sim, caller, 400, 1e-3, lambda t: {"crank_torque": TORQUE(t)},
                               lambda t: {"crank_torque": (TORQUE(t + 1e-3) - TORQUE(t)) / 1e-3})
    assert np.array_equal(library, native)


def test_a_restored_state_continues_bit_identically(cfuncs):
    """S and SI copied mid-run are a complete state: restored (with fresh scratch), the run continues to the
    last bit; the same through Simulation.get_state/set_state and its serialization."""
    sim = spin_up_default("speed")
    caller = _started(cfuncs, sim)
    speed = SpinUpSpeed(6.0, 15.0)
    lockstep(sim, caller, 40, 1e-2, lambda t: {"hub_speed": speed(t)})
    S, SI, saved = caller.S.copy(), caller.SI.copy(), sim.serialize_state()
    first, _ = lockstep(sim, caller, 40, 1e-2, lambda t: {"hub_speed": speed(t)})
    caller.S[:], caller.SI[:] = S, SI
    caller.W[:] = np.nan
    sim.deserialize_state(saved)
    again, native = lockstep(sim, caller, 40, 1e-2, lambda t: {"hub_speed": speed(t)})
    assert np.array_equal(first, again) and np.array_equal(again, native)


def _libc_format(text, args):
    """The message as a C caller formats it: snprintf with the template and the info values."""
    libc = ctypes.CDLL(None)
    buf = ctypes.create_string_buffer(512)
    libc.snprintf(buf, 512, text.encode(), *[ctypes.c_double(a) for a in args])
    return buf.value.decode()


def test_a_failed_step_keeps_the_last_good_state_and_says_why(cfuncs):
    """A torque far beyond what the rod takes (1e4 N m): the step fails (the rod tears, or on the default mesh
    Newton fails first, even at the shortest step), S and SI are as before the call (the counters excepted),
    the outputs too, and the message (C's snprintf on the template or Python's format_message: the same text)
    names the failure; Simulation says the same. The state stays good: the run continues as one that never
    failed."""
    sim, twin = slider_crank_default(), slider_crank_default()
    caller = _started(cfuncs, sim)
    lockstep(sim, caller, 100, 1e-3, lambda t: {"crank_torque": TORQUE(t)})
    _alone(twin, 100)
    S, SI, y = caller.S.copy(), caller.SI.copy(), caller.outputs
    t = float(S[0])
    status = caller.step(t, 1e-2, [1e4])
    assert status > 0 and caller.info[INFO_STATUS] == status and caller.info[INFO_NEWTON] > 0
    assert np.array_equal(caller.S, S) and np.array_equal(caller.outputs, y)
    counters = slice(int(SI[SI_CNT]), int(SI[SI_CNT]) + N_COUNTERS)
    assert np.array_equal(np.delete(caller.SI, range(counters.start, counters.stop)),
                          np.delete(SI, range(counters.start, counters.stop)))
    assert caller.info[INFO_T] == t and t < caller.info[INFO_FAIL_T] <= t + 1e-2
    assert t <= caller.info[INFO_T_REACHED] < caller.info[INFO_FAIL_T]
    text, args = TEMPLATES[int(caller.info[INFO_MESSAGE])]
    message = format_message(caller.info)
    assert _libc_format(text, [caller.info[a] for a in args]) == message
    assert ("the model tears apart" in message or message.startswith("Newton iteration")) \
        and f"t={caller.info[INFO_FAIL_T]:.6g}" in message
    sim.set_input("crank_torque", 1e4)
    result = sim.advance_to(t + 1e-2)
    assert not result.success and result.message == message and sim.t == t
    after, native = lockstep(sim, caller, 50, 1e-3, lambda t: {"crank_torque": TORQUE(t)})
    assert np.array_equal(after, native) and np.array_equal(after, _alone(twin, 50))


def _alone(sim, steps):
    rows = []
    for _ in range(steps):
        t = sim.t
        sim.set_input("crank_torque", TORQUE(t))
        assert sim.advance_to(t + 1e-3).success
        rows.append(list(sim.outputs().values()))
    return np.array(rows)


def test_bad_arguments_are_refused_and_change_nothing(cfuncs):
    sim = slider_crank_default()
    caller = _started(cfuncs, sim)
    S, SI = caller.S.copy(), caller.SI.copy()
    for args, status in (((0.5, 1e-3, [0.0]), BAD_TIME), ((0.0, -1e-3, [0.0]), BAD_STEP),
                         ((0.0, math.inf, [0.0]), BAD_STEP), ((0.0, 1e-3, [math.nan]), BAD_INPUT)):
        assert caller.step(*args) == status
        assert np.array_equal(caller.S, S) and np.array_equal(caller.SI, SI)
        assert format_message(caller.info)                          # a message for each
    caller.step(0.5, 1e-3, [0.0])
    assert format_message(caller.info).startswith("t=0.5 is not the time of the state")
    for slot in range(SI_EST + 1):                # a state whose header is not its model's (its views would not fit)
        caller.SI[slot] += 1
        assert caller.step(0.0, 1e-3, [0.0]) == BAD_BUFFERS, slot
        assert format_message(caller.info).startswith("the state's header (SI) is not this model's layout"), slot
        caller.SI[slot] -= 1
        assert np.array_equal(caller.S, S) and np.array_equal(caller.SI, SI)
    controller = build_controller_plan(SampledController(speed_controller()))
    caller.F, caller.I = controller.F, controller.I                    # the mechanism's step on a controller
    assert caller.step(0.0, 1e-3, [0.0]) == BAD_BUFFERS
    assert np.array_equal(caller.S, S) and np.array_equal(caller.SI, SI)


def test_a_held_input_acts_from_the_communication_point_on_a_rigid_hub(cfuncs):
    """A hub of inertia J under a torque input held over each step (jumping at every step): the entries
    integrate it exactly (theta piecewise quadratic), because the accelerations jump with the input at the
    step start and the sub-steps (h_max = h/4) integrate a constant acceleration exactly."""
    system = System("hub")
    hub = system.add_body(Hub("hub", 2.0))
    system.add_input("torque")
    system.add_load(HubTorque(hub, "torque"))
    system.add_output("angle", Coordinate(hub, 0))
    system.add_output("speed", Velocity(hub, 0))
    sim = Simulation(system, h_max=2.5e-3)
    caller = _started(cfuncs, sim)
    torques = [1.0, 0.0, -2.0, 3.0, 3.0, 0.5] * 4
    _, native = lockstep(sim, caller, len(torques), 1e-2, lambda t: {"torque": torques[int(round(t / 1e-2))]})
    theta = omega = 0.0
    for k, torque in enumerate(torques):
        theta, omega = theta + omega * 1e-2 + torque * 1e-4 / (2 * 2.0), omega + torque * 1e-2 / 2.0
        assert abs(native[k, 0] - theta) <= 1e-13 * abs(theta) and abs(native[k, 1] - omega) <= 1e-13 * abs(omega)
