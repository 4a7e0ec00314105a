"""The PI speed law (control.py), its monolithic use inside the integrator, the motor on the crank, and
stiffness-proportional structural damping."""
import math

import numpy as np
import pytest

from ancf_model.body import FlexibleBeam
from ancf_model.control import PIController
from ancf_model.joints import Clamp
from ancf_model.loads import PointForce
from ancf_model.mechanisms import slider_crank
from ancf_model.simulation import Simulation
from ancf_model.system import System


def test_pi_law_integrates_filters_and_limits():
    """A constant error e: the command is kp e + ki e t (integral of the error, exact for held samples);
    a first-order filter reaches 1 - e^-1 of a step after T_f; at the limit the integral stops growing
    (anti-windup), so the command leaves the limit as soon as the error changes sign."""
    c = PIController(kp=2.0, ki=3.0)
    for k in range(11):
        u = c.sample(1.0, 0.0, 0.1 * k)
    assert math.isclose(u, 2.0 + 3.0 * 1.0, rel_tol=1e-12)
    f = PIController(kp=1.0, ki=0.0, t_filter=0.5)
    f.sample(0.0, 0.0, 0.0)
    f.sample(0.0, 1.0, 0.5)                        # a unit step of the measurement, held for T_f
    assert math.isclose(f.p[5], 1.0 - math.exp(-1.0), rel_tol=1e-12)
    n, T, dt = 4, 0.1, 1e-4                        # n stages: the step response of 1 / (1 + T s)^n
    g = PIController(kp=1.0, ki=0.0, t_filter=T, filter_order=n)
    g.sample(0.0, 0.0, 0.0)
    for k in range(1, 2001):
        g.sample(0.0, 1.0, k * dt)
    x = 2000 * dt / T
    assert math.isclose(-g.command, 1.0 - math.exp(-x) * sum(x ** k / math.factorial(k) for k in range(n)),
                        rel_tol=2e-3)
    w = PIController(kp=1.0, ki=10.0, limit=0.5)
    for k in range(100):
        w.sample(1.0, 0.0, 0.01 * k)               # saturated for ~1 s
    assert w.command == 0.5
    assert w.p[6] < 0.1                            # the integral stopped near the limit (1 s of error would give 1)
    w.sample(-1.0, 0.0, 1.0)
    assert w.command < 0.5                         # and the command leaves the limit at once


def test_monolithic_controller_equals_the_same_law_sampled_from_outside():
    """control.SpeedControl inside the integrator (sampled at each internal step) and PIController driving
    the torque input of the same slider-crank, sampled at the same instants from the crank-speed output,
    are one law: the trajectories agree to round-off."""
    gains = dict(kp=0.01, ki=0.1, t_filter=0.02, filter_order=3, limit=0.05)
    h = 1e-3
    mono = Simulation(slider_crank("B", motor_inertia=1e-5, speed_control=dict(setpoint=3.0, **gains)), h_max=h)
    assert mono.advance_to(0.3).success
    outside = Simulation(slider_crank("B", motor_inertia=1e-5, crank_torque="input"), h_max=h)
    controller = PIController(**gains)
    for k in range(300):
        t = outside.t
        outside.set_input("crank_torque", controller.sample(3.0, outside.outputs()["crank_speed"], t))
        assert outside.advance_to((k + 1) * h).success
    a, b = mono.outputs(), outside.outputs()
    assert abs(a["crank_speed"] - b["crank_speed"]) < 1e-9 * abs(a["crank_speed"])
    assert abs(a["control_torque"] - controller.command) < 1e-12


def test_a_light_motor_leaves_the_paper_slider_crank_unchanged_and_a_heavy_one_slows_it():
    """A rotor of negligible inertia clamped to the crank root gives the paper's motion; a rotor as heavy as
    the links' effective inertia about the pin at the start (crank rho A r^3/3, rod rho A L r^2/3: it turns
    about the slider) about halves the crank's angle under the same torque (the effective inertia changes
    with the angle: 0.4-0.6)."""
    paper = Simulation(slider_crank("B"), h_max=1e-3).run(0.4, 0.4)
    light = Simulation(slider_crank("B", motor_inertia=1e-10), h_max=1e-3).run(0.4, 0.4)
    assert abs(light["crank_angle"][-1] - paper["crank_angle"][-1]) < 1e-5 * paper["crank_angle"][-1]
    links = 2770.0 * 7.854e-5 * (0.1524 ** 3 / 3 + 0.304 * 0.1524 ** 2 / 3)
    heavy = Simulation(slider_crank("B", motor_inertia=links), h_max=1e-3).run(0.4, 0.4)
    ratio = heavy["crank_angle"][-1] / paper["crank_angle"][-1]
    assert 0.4 < ratio < 0.6, ratio


@pytest.mark.parametrize("zeta", [0.01, 0.03])
def test_rayleigh_damping_decays_the_first_mode_at_the_set_ratio(zeta):
    """A cantilever released from a small static deflection, with beta = 2 zeta / w1: the logarithmic
    decrement of its tip deflection over the first-mode periods gives zeta within 3 % (rho_inf = 1, so the
    integrator adds no damping; the higher modes, damped more, have died out by the periods counted)."""
    L, E, A, I, RHO = 1.0, 2.0e11, 1.0e-4, 1.0e-9, 7800.0
    w1 = 1.8751040687 ** 2 * math.sqrt(E * I / (RHO * A * L ** 4))

    def build(load, beta):
        s = System()
        b = s.add_body(FlexibleBeam("beam", L, 4, 0, E, A, I, RHO, "pinned_frame", damping=beta))
        s.add_joint(Clamp(b, 0))
        if load:
            s.add_load(PointForce(b, L, fy=-0.01))
        return s.finalize(), b

    z0 = build(True, 0.0)[0].solve_static()
    s, b = build(False, 2 * zeta / w1)
    T1 = 2 * math.pi / w1
    sim = Simulation(s, h_max=T1 / 200, rho_inf=1.0, newton_tol=1e-10)
    sim.state = sim.integrator.initial_state(z0=z0)
    tip = int(s.index(b, b.node(-1))) + 1
    ts, ys = [], []
    for k in range(1, 200 * 8 + 1):
        assert sim.advance_to(k * T1 / 200).success
        ts.append(sim.t)
        ys.append(s.full(sim.state.z)[tip])
    ys = np.array(ys)
    peaks = [abs(ys[i]) for i in range(1, len(ys) - 1) if abs(ys[i]) >= abs(ys[i - 1]) and abs(ys[i]) > abs(ys[i + 1])]
    peaks = np.array(peaks[4:])                            # from the third period on; half periods
    delta = np.log(peaks[:-2] / peaks[2:]).mean()           # per period
    measured = delta / math.sqrt(4 * math.pi ** 2 + delta ** 2)
    assert abs(measured - zeta) < 0.03 * zeta, measured


def test_bad_control_and_motor_parameters():
    with pytest.raises(ValueError, match="motor_inertia"):
        slider_crank("B", motor_inertia=-1.0)
    with pytest.raises(ValueError, match="kp"):
        slider_crank("B", speed_control=dict(kp=-1.0, ki=0.0))
    with pytest.raises(ValueError, match="damping"):
        slider_crank("B", rod_damping=-0.1)
    with pytest.raises(ValueError, match="speed_control takes"):
        slider_crank("B", speed_control=dict(kp=1.0, ki=0.0, gain=3))


@pytest.mark.parametrize("order", [0, 9, 2.5, "3", True])
def test_a_bad_filter_order_is_rejected_with_its_range(order):
    from ancf_model.control import MAX_FILTER_ORDER
    with pytest.raises(ValueError) as exc:
        PIController(kp=1.0, ki=0.0, t_filter=0.1, filter_order=order)
    assert "filter_order" in str(exc.value) and f"[1, {MAX_FILTER_ORDER}]" in str(exc.value)
