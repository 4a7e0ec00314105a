"""Co-simulation with the speed controller: a held input integrated as held, the controller FMU, the
master's schemes against the monolithic loop, the variable step's rollback, divergence, the three masters,
the default loop, the linear estimate of the stability boundary, the command line."""
import math

import numpy as np
import pytest

from ancf_model.body import Hub
from ancf_model.control import PIController
from ancf_model.loads import HubTorque
from ancf_model.simulation import Simulation
from ancf_model.system import System


def _rotor(J=2.0, rho=0.9, h_max=1e-3, control=None):
    s = System("rotor")
    hub = s.add_body(Hub("hub", J))
    if control is None:
        s.add_input("u")
        s.add_load(HubTorque(hub, "u"))
    else:
        from ancf_model.control import SpeedControl
        from ancf_model.outputs import Velocity
        s.add_load(HubTorque(hub, SpeedControl(control.pop("setpoint"), Velocity(hub, 0), **control)))
    return Simulation(s, h_max=h_max, rho_inf=rho)


@pytest.mark.parametrize("rho", [0.0, 0.5, 0.9])
def test_a_held_input_is_integrated_as_held(rho):
    """A rigid rotor J w' = u under a torque held over each 10 ms interval (10 internal steps each), with
    a jump at every interval start: speed and angle are the exact zero-order-hold integrals. (Started from
    the acceleration of the old torque, generalised-alpha would blend old and new torque over the first
    step after each jump: the torque acted about half a step late.)"""
    J, H = 2.0, 1e-2
    sim = _rotor(J, rho)
    us = np.random.default_rng(1).uniform(-1.0, 1.0, 50)
    w = theta = 0.0
    for k, u in enumerate(us):
        sim.set_input("u", u)
        assert sim.advance_to((k + 1) * H).success
        theta += w * H + 0.5 * u / J * H * H
        w += u / J * H
    assert abs(sim.state.v[0] - w) < 1e-12 * np.abs(us).sum() * H / J
    assert abs(sim.state.z[0] - theta) < 1e-12 * abs(theta) + 1e-15


def test_the_monolithic_controller_is_a_zero_order_hold_of_its_samples():
    """The PI law sampled at every internal step (control.SpeedControl) on a rigid rotor: the speed after
    each step is the exact discrete loop w_k+1 = w_k + h u_k / J with u_k = PI(w_k), the same law run by
    hand (PIController): through the torque limit, to the setpoint in 10 s."""
    J, h = 0.5, 1e-3
    gains = dict(kp=1.0, ki=0.5, t_filter=0.02, limit=0.3)
    sim = _rotor(J, 0.9, h, dict(setpoint=2.0, **gains))
    c = PIController(**gains)
    w = 0.0
    for k in range(10000):
        u = c.sample(2.0, w, k * h)
        w += h * u / J
        assert sim.advance_to((k + 1) * h).success
    assert abs(sim.state.v[0] - w) < 1e-12 * abs(w)
    assert abs(w - 2.0) < 0.002


# ----------------------------------------------------------------------------- the controller FMU
from fmu_support import FMI_ERROR, Instance, built_fmus  # noqa: E402

from ancf_model.control import SPEED_CONTROL_DEFAULTS, SampledController, speed_controller  # noqa: E402
from ancf_model.cosim import (CoSimulation, CoSimulationError, VariableStep, monolithic, revolution_mean,  # noqa: E402
                              settling, speed_loop, vibration)


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
    return built_fmus(tmp_path_factory)[0]


def test_controller_fmu_validates_and_samples_at_each_step(dist):
    """fmpy validate is clean; no output depends directly on an input (the torque is the command sampled
    at the start of the last step: setting the measurement changes it only at the next doStep); the
    commands are the PI law's samples (PIController with the FMU's defaults)."""
    import subprocess
    import sys
    from fmpy import read_model_description
    path = dist / "SpeedController.fmu"
    proc = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(path)], capture_output=True, text=True)
    assert proc.returncode == 0 and "No problems found" in proc.stdout, proc.stdout + proc.stderr
    md = read_model_description(str(path))
    assert [(u.variable.name, u.dependencies) for u in md.outputs] == [("torque", [])]
    inst = Instance(path)
    ref = PIController(**SPEED_CONTROL_DEFAULTS)
    law = speed_controller().setpoint
    try:
        speeds = np.linspace(0.0, 3.0, 20) + 0.3 * np.sin(np.arange(20))
        for k, m in enumerate(speeds):
            before = inst.get(["torque"])[0]
            inst.set(measured_speed=m)
            assert inst.get(["torque"])[0] == before          # no direct feedthrough
            inst.step(0.05)
            assert inst.get(["torque"])[0] == pytest.approx(ref.sample(law(0.05 * k), m, 0.05 * k), rel=1e-14,
                                                            abs=1e-18)
        # a state restored and stepped again gives the same commands, also through bytes
        state = inst.fmu.getFMUstate()
        data = inst.fmu.serializeFMUstate(state)
        t = inst.t
        inst.set(measured_speed=2.0)
        inst.step(0.05)
        first = inst.get(["torque"])
        for restore in (lambda: inst.fmu.setFMUstate(state),
                        lambda: inst.fmu.setFMUstate(inst.fmu.deSerializeFMUstate(data))):
            restore()
            inst.t = t
            inst.set(measured_speed=2.0)
            inst.step(0.05)
            assert inst.get(["torque"]) == first
    finally:
        inst.close()


def test_controller_fmu_rejects_bad_parameters_with_a_message(dist):
    from fmpy.fmi1 import FMICallException
    inst = Instance(dist / "SpeedController.fmu", init=False)
    try:
        with pytest.raises(FMICallException) as exc:
            inst.initialize({"t_filter": -0.1})
        assert exc.value.status == FMI_ERROR
        text = " ".join(inst.errors())
        assert "t_filter" in text and ">= 0" in text
    finally:
        inst.fmu.freeInstance()


# ----------------------------------------------------------------------------- the master's schemes
def _columns(result, names=("SliderCrank.crank_speed", "SliderCrank.crank_angle", "SpeedController.torque",
                            "SliderCrank.rod_midpoint_deflection")):
    return np.column_stack([result[n] for n in names])


def test_gauss_seidel_at_the_internal_step_is_the_monolithic_loop(dist):
    """Gauss-Seidel with the controller first, at a communication step equal to the plant's internal step
    (1 ms): the controller samples the crank speed at t and its command drives the plant over the same
    step, as the monolithic loop does at every internal step: the same numbers, through the FMUs and
    in-process."""
    t_end = 0.5
    mono = _columns(monolithic("SliderCrank", t_end, dt_out=1e-3))
    for backend in ("library", "fmu"):
        cosim = speed_loop(backend=backend, fmu_dir=dist)
        try:
            got = _columns(cosim.run(t_end, 1e-3, scheme="gauss_seidel"))
        finally:
            for s in cosim.slaves.values():
                s.close()
        assert np.abs(mono).max(axis=0).min() > 0
        assert np.allclose(got, mono, rtol=1e-12, atol=1e-15 * np.abs(mono).max()), backend


def test_jacobi_is_the_loop_with_one_step_of_delay():
    """Jacobi: the plant steps with the command the controller sampled one communication step earlier.
    The same loop written out by hand (Simulation + PIController, the command applied one step late)
    gives the same numbers."""
    h, n = 2e-3, 250
    cosim = speed_loop()
    got = cosim.run(n * h, h, scheme="jacobi")
    from ancf_model.mechanisms import slider_crank
    sim = Simulation(slider_crank("B", crank_torque="input"), h_max=1e-3)
    c = PIController(**SPEED_CONTROL_DEFAULTS)
    law = speed_controller().setpoint
    held, speeds = 0.0, [0.0]
    for k in range(n):
        t = sim.t
        sim.set_input("crank_torque", held)
        held = c.sample(law(t), sim.outputs()["crank_speed"], t)
        assert sim.advance_to((k + 1) * h).success
        speeds.append(sim.outputs()["crank_speed"])
    assert np.allclose(got["SliderCrank.crank_speed"], speeds, rtol=1e-9, atol=1e-12)   # round-off of the grid
    assert abs(speeds[-1]) > 0.1


def test_a_rejected_step_and_its_retry_equal_the_smaller_step(dist):
    """The variable step through the FMUs: a torque of 1000 N m on the crank from rest (a saturated bang)
    makes SliderCrank discard a 1 ms step (Newton fails); the master restores both FMUs' states and retries
    with 0.5 ms, which works. The result equals a run with 0.5 ms steps from the start."""
    ctrl = dict(setpoint="input", kp=1.0, ki=0.0, t_filter=0.0, torque_limit=1000.0)

    def run(step, variable):
        cosim = speed_loop(controller=ctrl, backend="fmu", fmu_dir=dist)
        cosim.bounds = {}
        cosim.slaves["SpeedController"].set({"speed_setpoint": 1e6})
        try:
            return cosim.run(1.5e-3, step, scheme="gauss_seidel", variable=variable), cosim.stats
        finally:
            for s in cosim.slaves.values():
                s.close()

    retried, stats = run(1e-3, VariableStep(h_min=1e-6, h_max=1e-3, rtol=1e9, grow_after=10 ** 9))
    direct, _ = run(5e-4, None)
    assert stats["discarded"] == 1 and stats["rejected"] == 1
    assert np.allclose(np.diff(retried["time"]), 5e-4, rtol=1e-12)
    for name in retried.dtype.names:         # equal but for the round-off of the time grid (0.5 ms + 0.5 ms ...)
        assert np.allclose(retried[name], direct[name], rtol=1e-12, atol=1e-15), name


def test_a_diverging_cosimulation_ends_with_a_message_and_finite_rows(dist, tmp_path):
    """The user's gains (kp 0.01, ki 0.1, 20 ms filter) with a 1 N m torque limit and Jacobi at a 10 ms
    step diverge (the rod's vibration grows until SliderCrank's Newton iteration fails): the run ends with
    CoSimulationError naming the FMU, the time and the reason, and its rows (what the command line writes
    to the CSV) are all finite. (With the default 0.01 N m limit the same loop ends in a bounded limit
    cycle.)"""
    from ancf_model.cosim import finite_rows
    cosim = speed_loop(controller=dict(kp=0.01, ki=0.1, t_filter=0.02, torque_limit=1.0), backend="fmu",
                       fmu_dir=dist)
    try:
        with pytest.raises(CoSimulationError) as exc:
            cosim.run(10.0, 0.01, scheme="jacobi")
    finally:
        for s in cosim.slaves.values():
            s.close()
    text = str(exc.value)
    assert "SliderCrank discarded" in text and "Newton" in text
    rows = exc.value.result
    assert 10 < len(rows) < 1000 and len(finite_rows(rows)) == len(rows)
    assert np.abs(rows["SliderCrank.crank_speed"][-50:]).max() > 3 * np.abs(rows["SliderCrank.crank_speed"][:100]).max()
    assert exc.value.t < 10.0
