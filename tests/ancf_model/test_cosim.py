"""Co-simulation with the speed controller: a held input integrated as held, the controller FMU, the
master's schemes against the monolithic loop, the variable step's rollback, divergence, the SSP, the
default loop. (The other masters and the linearised loop: tests/ancf_studies/test_cosim.py.)"""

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
    gains = dict(kp=1.0, ki=0.5, t_filter=0.02, filter_order=1, limit=0.3)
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
from fmu_support import COARSE_PLANT, FMI_ERROR, Instance, built_fmus  # noqa: E402

from ancf_model.control import SPEED_CONTROL_DEFAULTS, speed_controller  # noqa: E402
from ancf_model.cosim import (CoSimulationError, VariableStep, monolithic, revolution_mean,  # noqa: E402
                              settling, speed_loop, vibration)
from ancf_model.cosim.loops import plant_defaults  # noqa: E402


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
    inst = Instance(dist / "SpeedController.fmu", init=False)
    try:
        with pytest.raises(FMICallException):
            inst.initialize({"filter_order": 9})
        text = " ".join(inst.errors())
        assert "filter_order" in text and "8" in text, text
    finally:
        inst.fmu.freeInstance()


# ----------------------------------------------------------------------------- the master's schemes
def _columns(result, names=("SliderCrank.crank_speed", "SliderCrank.crank_angle", "SpeedController.torque",
                            "SliderCrank.rod_midpoint_deflection")):
    return np.column_stack([result[n] for n in names])


def test_gauss_seidel_at_the_internal_step_is_the_monolithic_loop(dist):
    """Gauss-Seidel with the controller first, at a communication step equal to the plant's internal step
    (its h_max at the default accuracy): the controller samples the crank speed at t and its command drives
    the plant over the same step, as the monolithic loop does at every internal step: the same numbers,
    through the FMUs and in-process."""
    t_end = 0.5
    step = plant_defaults("SliderCrank")["h_max"]
    assert abs(t_end / step - round(t_end / step)) < 1e-9
    mono = _columns(monolithic("SliderCrank", t_end, dt_out=step))
    for backend in ("library", "fmu"):
        cosim = speed_loop(backend=backend, fmu_dir=dist)
        try:
            got = _columns(cosim.run(t_end, step, scheme="gauss_seidel"))
        finally:
            cosim.close()
        assert np.abs(mono).max(axis=0).min() > 0
        assert np.allclose(got, mono, rtol=1e-12, atol=1e-15 * np.abs(mono).max()), backend


def test_jacobi_is_the_loop_with_one_step_of_delay():
    """Jacobi: the plant steps with the command the controller sampled one communication step earlier.
    The same loop written out by hand (Simulation + PIController, the command applied one step late)
    gives the same numbers."""
    h, n = 2e-3, 250
    cosim = speed_loop()
    got = cosim.run(n * h, h, scheme="jacobi")
    from ancf_model.cosim.loops import _split_plant
    from ancf_model.mechanisms import slider_crank
    mech, integ = _split_plant("SliderCrank", None)           # the FMU's start values (model = auto)
    sim = Simulation(slider_crank(crank_torque="input", **mech), **integ)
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
    """The variable step through the FMUs: a 1 N m bang makes the coupled signals change by more than the
    tolerance; the master restores both FMUs' states (the controller has stepped already: Gauss-Seidel) and
    retries with half the step. Replaying the accepted steps from the start, with no rejection, gives the
    same numbers: a rejected step leaves no trace. A saturated bang of 5000 N m tears the crank apart within
    a few tens of microseconds: SliderCrank discards every step there, however short, and the run ends with
    that reason."""
    def loop(limit):
        cosim = speed_loop(plant=COARSE_PLANT,
                           controller=dict(setpoint="input", kp=1.0, ki=0.0, t_filter=0.0, torque_limit=limit),
                           backend="fmu", fmu_dir=dist)
        cosim.bounds = {}
        cosim.slaves["SpeedController"].set({"speed_setpoint": 1e6})
        return cosim

    cosim = loop(5000.0)
    try:
        with pytest.raises(CoSimulationError, match="SliderCrank discarded it .*the model tears apart"):
            cosim.run(2e-3, 1e-3, scheme="gauss_seidel", variable=VariableStep(h_min=1e-6, h_max=1e-3, rtol=1e9))
    finally:
        cosim.close()
    for limit, rtol, kind in ((1.0, 0.2, "rejected"),):
        cosim = loop(limit)
        try:
            retried = cosim.run(2e-3, 1e-3, scheme="gauss_seidel",
                                variable=VariableStep(h_min=1e-6, h_max=1e-3, rtol=rtol, grow_after=10 ** 9))
            stats = dict(cosim.stats)
        finally:
            cosim.close()
        assert stats[kind] >= 1 and stats["rejected"] >= 1, stats
        assert np.diff(retried["time"]).min() < 1e-3            # some steps were retried smaller
        cosim = loop(limit)
        try:
            direct = cosim.run(2e-3, 1e-3, scheme="gauss_seidel", times=retried["time"])
            assert cosim.stats["rejected"] == 0
        finally:
            cosim.close()
        for name in retried.dtype.names:
            assert np.array_equal(retried[name], direct[name]), (kind, name)


def test_a_diverging_cosimulation_ends_with_a_message_and_finite_rows(dist, tmp_path):
    """The user's gains (kp 0.01, ki 0.1, 20 ms filter) with a 1 N m torque limit and Jacobi at a 10 ms
    step, the plant integrated with rho_inf 0.9 and 1 ms steps (its high frequencies barely damped; at the
    FMU's default the loop stays bounded), diverge (the rod's vibration grows until SliderCrank fails, however
    short its steps): the run ends with CoSimulationError naming the FMU, the time and the reason, and its rows
    (what the command line writes to the CSV) are all finite. (With the default 0.01 N m limit the same loop
    ends in a bounded limit cycle.)"""
    from ancf_model.cosim import finite_rows
    cosim = speed_loop(plant=dict(COARSE_PLANT, rho_inf=0.9, h_max=1e-3),
                       controller=dict(kp=0.01, ki=0.1, t_filter=0.02, filter_order=1, torque_limit=1.0), backend="fmu",
                       fmu_dir=dist)
    try:
        with pytest.raises(CoSimulationError) as exc:
            cosim.run(10.0, 0.01, scheme="jacobi")
    finally:
        cosim.close()
    text = str(exc.value)
    assert "SliderCrank discarded" in text and ("Newton" in text or "the model tears apart" in text)
    rows = exc.value.result
    assert 10 < len(rows) < 1000 and len(finite_rows(rows)) == len(rows)
    assert np.abs(rows["SliderCrank.crank_speed"][-50:]).max() > 3 * np.abs(rows["SliderCrank.crank_speed"][:100]).max()
    assert exc.value.t < 10.0


# ----------------------------------------------------------------------------- three masters, the SSP
def test_the_ssp_is_valid_and_names_both_fmus_and_the_loop(dist):
    import zipfile
    from fmu_src.packaging.slaves import slave_class
    from fmu_src.packaging.ssp import check_ssd
    with zipfile.ZipFile(dist / "SliderCrankSpeedControl.ssp") as z:
        names = set(z.namelist())
        ssd = z.read("SystemStructure.ssd")
    assert {"SystemStructure.ssd", "resources/SliderCrank.fmu", "resources/SpeedController.fmu"} <= names
    check_ssd(ssd)                                 # the SSP 1.0 schema (raises if invalid)
    text = ssd.decode()
    (system,) = slave_class("SpeedController").SSP_SYSTEMS       # the loop the controller's slave declares
    for a, b in system.connections[0][:2], system.connections[1][:2]:
        assert f'startElement="{a}" startConnector="{b}"' in text


# ----------------------------------------------------------------------------- the default loop
@pytest.mark.parametrize("step", [1e-3, 1.6e-3, 1e-2])
def test_the_default_loop_settles_to_each_setpoint_and_stays_quiet(step):
    """The SpeedController and SliderCrank at their defaults (SliderCrank: model = auto), Gauss-Seidel, the
    whole 40 s default experiment (ramp to 4 rad/s over 5 s, 5 rad/s from 20 s), at 1 ms, SliderCrank's
    DefaultExperiment step 1.6 ms and 10 ms: the crank speed averaged over a revolution (the inertia changes
    with the angle, so the speed itself ripples within a revolution) is within 1 % of the setpoint from 8 s
    after each change on (benchmarks/cosim.py measured 4.6 s);
    the vibration of the crank speed in the last 10 s is no larger than 1.5 times what it was 10-20 s (not
    growing); the torque stays inside the limit."""
    from ancf_model.control import SETPOINT_PROFILE_DEFAULTS as P
    result = speed_loop().run(40.0, step, scheme="gauss_seidel")
    t = result["time"]
    law = speed_controller().setpoint
    sp = np.array([law(x) for x in t])
    mean = revolution_mean(t, result["SliderCrank.crank_angle"])
    for (start, end), (settle, err) in zip(((P["ramp_time"], P["step_time"]), (P["step_time"], 40.0)),
                                           settling(t, sp, mean, ((P["ramp_time"], P["step_time"]),
                                                                   (P["step_time"], 40.0)))):
        assert settle < 8.0 and err < 0.01, (start, settle, err)
    vib = vibration(t, result["SliderCrank.crank_speed"])
    assert vib[30:40].max() < 1.5 * vib[10:20].max(), vib
    torque = result["SpeedController.torque"]
    assert np.abs(torque).max() < SPEED_CONTROL_DEFAULTS["limit"]
    # the rod deflects visibly (~1-3 % of its 0.304 m) and stays far from what breaks the model
    assert 1e-3 < np.abs(result["SliderCrank.rod_midpoint_deflection"][t > 5]).max() < 0.03


@pytest.mark.parametrize("scheme, step", [("jacobi", 1.6e-3), ("jacobi", 1e-2), ("gauss_seidel", 1e-2)])
def test_the_default_loop_does_not_grow_over_100_s(scheme, step):
    """The default loop (in-process slaves, the FMUs' law) for 100 s: the crank speed's vibration per second
    in 80-100 s is no larger than in 40-60 s (the 5 rad/s hold). The measure sees growth: the previous default
    law (one 0.5 s filter stage) at Jacobi 10 ms around the plant integrated as it used to be (rho_inf 0.9,
    1 ms steps: its high frequencies barely damped) grew by more than 20 % over the same 40 s."""
    def growth(controller, plant=None):
        r = speed_loop(plant=plant, controller=controller).run(100.0, step, scheme=scheme)
        v = vibration(r["time"], r["SliderCrank.crank_speed"])
        return v[80:100].max() / v[40:60].max()
    assert growth(None) < 1.0
    if (scheme, step) == ("jacobi", 1e-2):
        assert growth(dict(kp=2e-3, ki=1e-3, t_filter=0.5, filter_order=1),
                      dict(COARSE_PLANT, rho_inf=0.9, h_max=1e-3)) > 1.2


def test_the_spin_up_loop_tracks_eq56_and_deflects_as_the_prescribed_motion():
    """SpinUp (hub 40 kg m^2) driven by the SpeedController tracking the speed of Eq. 56 (Gauss-Seidel,
    10 ms): the hub reaches 6 rad/s within 0.1 %, and the tip deflection in the hub frame follows the
    prescribed-motion case within 10 % of its peak (the loop lags the profile a little: a larger peak)."""
    from ancf_model.cosim.loops import SPIN_UP_LOOP, _split_plant
    from ancf_model.mechanisms import spin_up
    result = speed_loop("SpinUp", SPIN_UP_LOOP["plant"], SPIN_UP_LOOP["controller"]).run(30.0, 1e-2)
    mech, integ = _split_plant("SpinUp", None)                # the SpinUp FMU's defaults, prescribed motion
    prescribed = Simulation(spin_up("simo", **mech), **integ).run(30.0, 1e-2)
    assert abs(result["SpinUp.hub_speed"][-1] - 6.0) < 6e-3
    tip, ref = result["SpinUp.tip_transverse_deflection"], prescribed["tip_transverse_deflection"]
    assert np.abs(tip - ref).max() < 0.1 * np.abs(ref).max()
    assert np.abs(tip).max() > np.abs(ref).max()


# ----------------------------------------------------------------------------- the linear estimate


