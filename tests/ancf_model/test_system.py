"""Bodies, joints, loads and the reduced system: elimination, constraint derivatives, bad input."""
import numpy as np
import pytest

from ancf_model.body import FlexibleBeam, Hub
from ancf_model.drives import SpinUpProfile
from ancf_model.joints import Clamp, HubClamp, Pin, PrescribedRotation, Revolute, Slider
from ancf_model.loads import Gravity, HubTorque, NodalTorque, PointForce
from ancf_model.simulation import Simulation
from ancf_model.system import System
from finite_differences import central_difference

SECTION = dict(youngs_modulus=1e9, area=7.854e-5, second_moment=4.909e-10, density=2770.0)


def beam(name, length=0.3, n_el=2, k=1, formulation="cma_average_strain", **kw):
    return FlexibleBeam(name, length, n_el, k, formulation=formulation, **{**SECTION, **kw})


def two_link():
    s = System()
    a = s.add_body(beam("a", 0.2))
    b = s.add_body(beam("b", 0.3, origin=(0.2, 0.0)))
    s.add_joint(Pin(a, 0))
    s.add_joint(Revolute(a, -1, b, 0))
    s.add_joint(Slider(b, -1, "x"))
    s.add_input("torque", "N.m")
    s.add_load(NodalTorque(a, 0, "torque"))
    s.add_load(Gravity((0.0, -9.81)))
    s.add_load(PointForce(b, 0.15, fx=0.3, fy=lambda t: -0.2 * t))
    return s.finalize(), a, b


def test_linear_elimination_counts_and_shares():
    s, a, b = two_link()
    assert s.n_coordinates == a.n_coordinates + b.n_coordinates
    assert s.n_reduced == s.n_coordinates - 2 - 2 - 1   # pin, shared revolute position, slider y
    rng = np.random.default_rng(0)
    q = s.full(rng.normal(size=s.n_reduced))
    ia, ib = s.index(a, a.node(-1)), s.index(b, b.node(0))
    assert np.array_equal(q[ia:ia + 2], q[ib:ib + 2])
    assert q[s.index(a, 0)] == 0 and q[s.index(a, 1)] == 0
    assert q[s.index(b, b.node(-1)) + 1] == 0
    M = s.mass
    assert np.allclose(M, M.T) and np.linalg.eigvalsh(M).min() > 0


def test_reduced_tangent_matches_finite_differences_with_loads():
    s, a, b = two_link()
    s.inputs["torque"] = 0.7
    rng = np.random.default_rng(1)
    z = s.initial_state()[0] + 0.01 * rng.normal(size=s.n_reduced)
    v = np.zeros_like(z)
    Q, K = s.forces(z, v, 0.4)
    K_fd = -central_difference(lambda x: s.forces(x, v, 0.4, False)[0], z)
    # measured 3.7e-12 of max |K| (fourth-order differences, h = 1e-5)
    assert np.abs(K - K_fd).max() < 5e-11 * np.abs(K).max()


def test_nodal_torque_work_over_a_finite_turn_of_a_stretching_slope():
    """Along a path on which the crank slope turns by 1.3 rad while its length grows from 1 to 1.6, the work
    of the nodal torque, integrated along the path, is T times the turn: the load is the gradient of
    T atan2(y', x') whatever the slope's length (a force T (-y', x') without the 1/|r'|^2 would give
    a different work)."""
    s, a, b = two_link()
    T = 0.7
    load = NodalTorque(a, 0, T)
    load.bind(s)
    i = int(s.index(a, 2))
    q0 = s.full(s.initial_state()[0])

    def path(u):                         # u in [0, 1]: slope rho(u) (cos phi(u), sin phi(u))
        q = q0.copy()
        q[i], q[i + 1] = (1 + 0.6 * u) * np.cos(1.3 * u), (1 + 0.6 * u) * np.sin(1.3 * u)
        return q

    us = np.linspace(0.0, 1.0, 2001)
    power = []
    for u in us:
        idx, f = load.force(path(u), 0.0, {})
        dq = (path(u + 1e-6) - path(u - 1e-6)) / 2e-6
        power.append(f @ dq[idx])
    power = np.array(power)
    work = (us[1] - us[0]) / 3 * (power[0] + power[-1] + 4 * power[1:-1:2].sum() + 2 * power[2:-1:2].sum())
    assert abs(work - T * 1.3) < 1e-8 * T


def test_gravity_load_equals_body_weight():
    s, a, b = two_link()
    g = Gravity((0.0, -9.81))
    g.bind(s)
    idx, f = g.force(None, 0.0, {})
    Q = np.zeros(s.n_coordinates)
    Q[idx] = f
    # weight: the y force summed over node positions (slopes carry moments, modes carry no net force)
    y_positions = [s.index(bd, bd.node(n)) + 1 for bd in (a, b) for n in range(bd.n_nodes)]
    total_mass = sum(bd.density * bd.area * bd.length for bd in (a, b))
    assert np.isclose(Q[y_positions].sum(), -9.81 * total_mass, rtol=1e-12)


def spin_system(drive=None):
    s = System()
    hub = s.add_body(Hub("hub", 0.5))
    bm = s.add_body(beam("beam", 1.0, 2, 2))
    s.add_joint(HubClamp(hub, bm, 0))
    joint = s.add_joint(PrescribedRotation(hub, drive or SpinUpProfile(2.0, 1.0)))
    return s.finalize(), hub, bm, joint


def test_constraint_jacobian_hessian_and_gamma_match_finite_differences():
    s, hub, bm, joint = spin_system()
    rng = np.random.default_rng(2)
    z = s.initial_state()[0] + 0.05 * rng.normal(size=s.n_reduced)
    v = rng.normal(size=s.n_reduced)
    t, h = 0.37, 1e-6
    G = s.constraint_jacobian(z, t)
    lam = rng.normal(size=s.n_constraints)
    H = s.constraint_hessian(z, lam, t)
    G_fd = np.empty_like(G)
    H_fd = np.empty_like(H)
    for i in range(z.size):
        zp, zm = z.copy(), z.copy()
        zp[i] += h
        zm[i] -= h
        G_fd[:, i] = (s.constraints(zp, t) - s.constraints(zm, t)) / (2 * h)
        H_fd[:, i] = (s.constraint_jacobian(zp, t).T @ lam - s.constraint_jacobian(zm, t).T @ lam) / (2 * h)
    assert np.allclose(G, G_fd, atol=1e-8)
    assert np.allclose(H, H_fd, atol=1e-7)
    # gamma: C'' = G a - gamma along z(t) = z + v t' + a t'^2/2 (second difference in time)
    a = rng.normal(size=s.n_reduced)
    dt = 1e-4
    c = lambda tau: s.constraints(z + v * tau + 0.5 * a * tau**2, t + tau)
    c2 = (c(dt) - 2 * c(0.0) + c(-dt)) / dt**2
    assert np.allclose(c2, G @ a - s.constraint_gamma(z, v, t), atol=1e-5)


def angular_momentum(s, hub, bm, state, hub_inertia):
    """Angular momentum about the hub axis: J_hub theta' + int rho A (r x r') dx (Gauss quadrature)."""
    from ancf_model.quadrature import gauss_legendre
    q, qd = s.full(state.z), s.full_velocity(state.v)
    H = hub_inertia * qd[s.index(hub, 0)]
    xi, w = gauss_legendre(10)
    for dofs in bm.element_dofs:
        idx = s.index(bm, dofs)
        r = bm.element.position(q[idx], xi)
        rd = bm.element.position(qd[idx], xi)
        H += bm.density * bm.area * bm.element.length * np.sum(w * (r[:, 0] * rd[:, 1] - r[:, 1] * rd[:, 0]))
    return H


def test_prescribed_rotation_is_followed_and_drive_torque_is_reported():
    s, hub, bm, joint = spin_system()
    sim = Simulation(s, h_max=1e-3)
    assert sim.advance_to(0.5).success
    q = s.full(sim.state.z)
    theta = SpinUpProfile(2.0, 1.0).angle(0.5)
    assert np.isclose(q[s.index(hub, 0)], theta, atol=1e-9)
    slope = q[s.index(bm, 2):s.index(bm, 2) + 2]
    assert abs(np.cos(theta) * slope[1] - np.sin(theta) * slope[0]) < 1e-9
    # the drive torque is the only external torque: it equals the rate of the angular momentum of hub +
    # beam (central difference over +-2 ms; measured agreement 1e-5)
    torque = -s.multipliers(joint, sim.state.lam)[0]
    d = 2e-3
    assert sim.advance_to(0.5 + d).success
    H1 = angular_momentum(s, hub, bm, sim.state, 0.5)
    sim = Simulation(s, h_max=1e-3)
    assert sim.advance_to(0.5 - d).success
    H0 = angular_momentum(s, hub, bm, sim.state, 0.5)
    assert np.isclose(torque, (H1 - H0) / (2 * d), rtol=2e-4)
    # and, as a sanity check of its size, it is close to the rigid-body value (J_hub + rho A L^3/3) theta''
    inertia = 0.5 + bm.density * bm.area * bm.length**3 / 3
    assert np.isclose(torque, inertia * SpinUpProfile(2.0, 1.0).accel(0.5), rtol=0.05)


def test_hub_torque_drive_conserves_angular_momentum_with_no_torque():
    s = System()
    hub = s.add_body(Hub("hub", 0.2))
    bm = s.add_body(beam("beam", 1.0, 2, 1, formulation="cma_nonlinear_strain"))
    s.add_joint(HubClamp(hub, bm, 0))
    s.add_input("hub_torque", "N.m")
    s.add_load(HubTorque(hub, "hub_torque"))
    s.finalize()
    sim = Simulation(s, h_max=2e-4, rho_inf=1.0)
    sim.set_input("hub_torque", 1.0)
    assert sim.advance_to(0.05).success
    sim.set_input("hub_torque", 0.0)

    # the alpha-method velocity lags the impulse by part of one step; one step later it has caught up
    assert sim.advance_to(0.06).success
    h0 = angular_momentum(s, hub, bm, sim.state, 0.2)
    assert abs(h0 - 1.0 * 0.05) < 1e-3 * 0.05          # impulse of 1 N m over 0.05 s
    assert sim.advance_to(0.2).success
    assert abs(angular_momentum(s, hub, bm, sim.state, 0.2) - h0) < 1e-6 * h0     # conserved once the torque is off


@pytest.mark.parametrize("kwargs,word", [
    (dict(length=0.0), "length"), (dict(length=-2.0), "length"), (dict(youngs_modulus=0.0), "youngs_modulus"),
    (dict(area=-1.0), "area"), (dict(second_moment=0.0), "second_moment"), (dict(density=-5.0), "density"),
    (dict(n_el=0), "n_elements"), (dict(k=11), "n_modes"), (dict(k=-1), "n_modes"),
    (dict(formulation="nope"), "formulation")])
def test_bad_body_input_names_the_parameter(kwargs, word):
    args = dict(length=1.0, n_el=2, k=1, formulation="pinned_frame")
    args.update(kwargs)
    sec = {k: args.pop(k) for k in list(args) if k in SECTION}
    with pytest.raises(ValueError, match=word):
        FlexibleBeam("b", args["length"], args["n_el"], args["k"], formulation=args["formulation"], **{**SECTION, **sec})


def test_mismatched_joint_nodes():
    s = System()
    a = s.add_body(beam("a", 0.2))
    b = s.add_body(beam("b", 0.3, origin=(0.25, 0.0)))
    s.add_joint(Revolute(a, -1, b, 0))
    with pytest.raises(ValueError, match="mismatched joint nodes"):
        s.finalize()
    s = System()
    a = s.add_body(beam("a", 0.2))
    s.add_joint(Pin(a, 0, point=(0.1, 0.0)))
    with pytest.raises(ValueError, match="mismatched joint nodes"):
        s.finalize()
    with pytest.raises(ValueError, match="node"):
        Pin(a, 5)


def test_simulation_rollback_and_bit_identical_restore():
    s, a, b = two_link()
    sim = Simulation(s, h_max=1e-3)
    sim.set_input("torque", 0.01)
    assert sim.advance_to(0.02).success
    saved = sim.get_state()
    blob = sim.serialize_state()
    assert sim.advance_to(0.05).success
    first = sim.outputs(), sim.state.z.copy()
    sim.set_state(saved)
    assert sim.t == 0.02
    assert sim.advance_to(0.05).success
    assert np.array_equal(sim.state.z, first[1])
    # a fresh simulation continues identically from the serialized state
    s2, _, _ = two_link()
    other = Simulation(s2, h_max=1e-3)
    other.deserialize_state(blob)
    assert other.advance_to(0.05).success
    assert np.array_equal(other.state.z, first[1])
    # a failing interval (absurd torque) rolls back to where it started
    before = sim.state.z.copy(), sim.t
    sim.set_input("torque", 1e9)
    res = sim.advance_to(0.06)
    assert not res.success and res.message
    assert sim.t == before[1] and np.array_equal(sim.state.z, before[0])
    with pytest.raises(ValueError, match="torque"):
        sim.set_input("torque", float("nan"))
    with pytest.raises(ValueError, match="unknown input"):
        sim.set_input("nope", 1.0)
    assert not sim.advance_to(0.0).success  # going back in time is refused with a status


def test_oblique_clamp_uses_a_multiplier_and_matches_the_aligned_one():
    """A cantilever clamped at 0.5 rad (a constraint with a multiplier) bends like the horizontal one
    (eliminated clamp) under the same load turned by 0.5 rad."""
    tips = []
    for angle in (0.0, 0.5):
        s = System()
        bm = s.add_body(beam("beam", 1.0, 2, 2, formulation="cma_nonlinear_strain", angle=angle))
        s.add_joint(Clamp(bm, 0))
        c, sn = np.cos(angle), np.sin(angle)
        s.add_load(PointForce(bm, 1.0, fx=0.5 * sn, fy=-0.5 * c))   # 0.5 N normal to the beam
        s.finalize()
        assert s.n_constraints == (0 if angle == 0.0 else 1)
        tip = bm.position(s.full(s.solve_static()), 1.0)
        tips.append(np.array([c * tip[0] + sn * tip[1], -sn * tip[0] + c * tip[1]]))  # in the beam frame
    assert abs(tips[0][1]) > 1e-3
    assert np.allclose(tips[0], tips[1], rtol=1e-8, atol=1e-12)


def test_held_speed_drive_steps_the_hub_speed_and_restores_its_state():
    """A step of the speed command is an impulsive change: the hub speed takes the new value at once (the
    velocity is projected by the impulse-momentum balance), the angle integrates the held speed exactly,
    and a saved state, drive included, continues bit-identically."""
    from ancf_model.drives import HeldSpeedDrive
    s = System()
    hub = s.add_body(Hub("hub", 0.5))
    bm = s.add_body(beam("beam", 1.0, 2, 1, formulation="cma_nonlinear_strain"))
    s.add_joint(HubClamp(hub, bm, 0))
    s.add_input("hub_speed", "rad/s")
    s.add_joint(PrescribedRotation(hub, HeldSpeedDrive("hub_speed")))
    s.finalize()
    ih = int(s.index(hub, 0))
    sim = Simulation(s, h_max=1e-3)
    angle = 0.0
    for t_next, w in ((0.01, 2.0), (0.05, 2.0), (0.06, -1.0), (0.1, 0.5)):
        angle += w * (t_next - sim.t)
        sim.set_input("hub_speed", w)
        assert sim.advance_to(t_next).success
        assert abs(s.full_velocity(sim.state.v)[ih] - w) < 1e-9
        assert abs(s.full(sim.state.z)[ih] - angle) < 1e-9
        if t_next == 0.05:
            saved = sim.get_state()
    after = sim.state.z.copy()
    sim.set_state(saved)
    for t_next, w in ((0.06, -1.0), (0.1, 0.5)):
        sim.set_input("hub_speed", w)
        assert sim.advance_to(t_next).success
    assert np.array_equal(sim.state.z, after)
