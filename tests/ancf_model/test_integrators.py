import numpy as np
import pytest

from ancf_model.body import FlexibleBeam
from ancf_model.integrators import GeneralizedAlpha, ScipyIVP, make_integrator
from ancf_model.joints import Clamp
from ancf_model.loads import PointForce
from ancf_studies.stability import Oscillator  # m x'' + k x = 0 with the integrators' system interface
from ancf_model.system import System


@pytest.mark.parametrize("rho_inf", [1.0, 0.8, 0.5, 0.0])
def test_generalized_alpha_second_order(rho_inf):
    osc = Oscillator(2.0)
    T = 3.0
    errors = []
    for h in (T / 200, T / 400, T / 800):
        ga = GeneralizedAlpha(osc, rho_inf=rho_inf, h_max=h, newton_tol=1e-12)
        res = ga.advance(ga.initial_state(), T)
        assert res.success
        errors.append(abs(res.state.z[0] - np.cos(2.0 * T)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.1), orders


L, E, A, I, RHO = 1.0, 2.0e11, 1.0e-4, 1.0e-9, 7800.0
T1 = 2 * np.pi / (1.8751040687**2 * np.sqrt(E * I / (RHO * A * L**4)))


def released_cantilever(formulation="pinned_frame", tip_force=-0.1):
    """A cantilever released from its static deflection under a small tip load (free vibration)."""
    def build(load):
        s = System()
        b = s.add_body(FlexibleBeam("beam", L, 2, 2, E, A, I, RHO, formulation))
        s.add_joint(Clamp(b, 0))
        if load:
            s.add_load(PointForce(b, L, fy=tip_force))
        return s.finalize(), b
    loaded, _ = build(True)
    free, beam = build(False)
    return free, beam, loaded.solve_static()


def first_mode_cantilever(amplitude=1e-4, area=A, second_moment=I):
    """A cantilever released from rest in its first linear mode, tip amplitude ``amplitude``: the tip
    then follows amplitude * cos(omega_1 t) up to the small geometric nonlinearity."""
    from scipy.linalg import eigh
    s = System()
    beam = s.add_body(FlexibleBeam("beam", L, 2, 2, E, area, second_moment, RHO, "pinned_frame"))
    s.add_joint(Clamp(beam, 0))
    s.finalize()
    z_ref = s.initial_state()[0]
    K = s.forces(z_ref, 0 * z_ref, 0.0)[1]
    w2, vec = eigh(0.5 * (K + K.T), s.mass)
    mode = vec[:, 0] / (beam.position(s.full(z_ref + vec[:, 0]), L)[1] - beam.position(s.full(z_ref), L)[1])
    return s, beam, z_ref + amplitude * mode, np.sqrt(w2[0])


@pytest.mark.parametrize("formulation", ["pinned_frame", "cma_nonlinear_strain"])
def test_energy_conserved_with_rho_one(formulation):
    s, _, z0 = released_cantilever(formulation)
    ga = GeneralizedAlpha(s, rho_inf=1.0, h_max=T1 / 50, newton_tol=1e-10)
    state = ga.initial_state(z0=z0)
    e0 = s.mechanical_energy(state.z, state.v)
    worst = 0.0
    for _ in range(1000):
        res = ga.step(state, T1 / 50)
        assert res.success
        state = res.state
        worst = max(worst, abs(s.mechanical_energy(state.z, state.v) - e0) / e0)
    assert worst < 1e-5


def test_energy_decays_with_rho_below_one():
    """rho_inf = 0.5 damps the unresolved modes: the energy sampled once per period falls every period."""
    s, _, z0 = released_cantilever()
    ga = GeneralizedAlpha(s, rho_inf=0.5, h_max=T1 / 50, newton_tol=1e-10)
    state = ga.initial_state(z0=z0)
    energies = [s.mechanical_energy(state.z, state.v)]
    for _ in range(20):
        res = ga.advance(state, state.t + T1)
        assert res.success
        state = res.state
        energies.append(s.mechanical_energy(state.z, state.v))
    assert np.all(np.diff(energies) < 0)
    assert energies[-1] < 0.99 * energies[0]


def tip_history(integrator, s, beam, z0, times):
    state = integrator.initial_state(z0=z0)
    out = []
    for t in times:
        res = integrator.advance(state, t)
        assert res.success, res.message
        state = res.state
        out.append(beam.position(s.full(state.z), L)[1])
    return np.array(out)


@pytest.mark.parametrize("method", ["Radau", "BDF", "LSODA", "DOP853"])
def test_scipy_path_agrees_with_generalized_alpha(method):
    # a stocky beam and a quarter period: the undamped axial modes (excited at second order) make the
    # scipy methods step in microseconds on slender beams; the study charts that cost
    amplitude = 1e-4
    s, beam, z0, w1 = first_mode_cantilever(amplitude, area=1e-2, second_moment=1e-5)
    period = 2 * np.pi / w1
    times = np.linspace(period / 16, period / 4, 4)
    exact = amplitude * np.cos(w1 * times)
    ga = tip_history(GeneralizedAlpha(s, rho_inf=0.9, h_max=period / 400), s, beam, z0, times)
    tol = 1e-6
    other = tip_history(make_integrator(s, method, h_max=period / 10, tol=tol), s, beam, z0, times)
    # gen-alpha at h = T/400: phase error ~ (w h)^2 / 12 ~ 2e-5 per radian
    assert np.abs(ga - exact).max() < 1e-3 * amplitude
    assert np.abs(other - exact).max() < 1e-3 * amplitude
    assert np.abs(other - ga).max() < 1e-3 * amplitude


def test_modified_newton_refreshes_where_an_old_matrix_stalls():
    """A cantilever (EA/EI = 1e5) released from a 20 N static tip deflection at h = T1/50: strongly nonlinear
    steps whose first corrections are 0.1-2 m. An old matrix makes the iteration grow; the iteration then
    takes that correction back and continues with matrices at the current iterate. Over one period the
    default (modified Newton) runs, as full Newton does, and both land on the same tip position."""
    s, beam, z0 = released_cantilever(tip_force=-20.0)
    tips = {}
    for jacobian in ("modified", "newton"):
        ga = GeneralizedAlpha(s, h_max=T1 / 50, jacobian=jacobian)
        res = ga.advance(ga.initial_state(z0=z0), T1)
        assert res.success, res.message
        tips[jacobian] = beam.position(s.full(res.state.z), L)
        if jacobian == "modified":
            assert ga.counters["factorizations"] < ga.counters["newton_iterations"]
    deflection = abs(beam.position(s.full(z0), L)[1])
    assert deflection > 0.03                                   # a large static deflection (3 % of L)
    assert np.abs(tips["modified"] - tips["newton"]).max() < 1e-6 * deflection


def test_newton_failure_is_a_status_not_a_crash():
    """A step that cannot converge within its iteration budget (2 iterations on a stretched slender beam)
    reports why and returns the last good, finite state; the state it was given is not changed."""
    s, beam, z0, w1 = first_mode_cantilever(0.05)
    ga = GeneralizedAlpha(s, h_max=2 * np.pi / w1 / 10, max_iterations=2)
    state = ga.initial_state(z0=z0)
    before = state.z.copy()
    res = ga.advance(state, 2 * np.pi / w1)
    assert not res.success
    assert "did not converge in 2 iterations" in res.message
    assert np.all(np.isfinite(res.state.z)) and np.all(np.isfinite(res.state.v))
    assert res.state.t < 2 * np.pi / w1
    assert np.array_equal(state.z, before) and state.t == 0.0


def test_a_failing_time_function_is_a_status():
    """A load whose Python time function fails (returns NaN after 0.05 s) ends the advance with a status."""
    s = System()
    b = s.add_body(FlexibleBeam("beam", L, 2, 1, E, A, I, RHO, "cma_average_strain"))
    s.add_joint(Clamp(b, 0))
    s.add_load(PointForce(b, L, fy=lambda t: -0.1 if t < 0.05 else float("nan")))
    s.finalize()
    ga = GeneralizedAlpha(s, h_max=0.01)
    res = ga.advance(ga.initial_state(), 0.1)
    assert not res.success and "could not be evaluated" in res.message
    assert 0.04 <= res.state.t < 0.05 + 1e-12 and np.all(np.isfinite(res.state.z))


def test_index3_order_two_on_a_prescribed_spin_up():
    """The index-3 scheme on a constrained system (beam clamped to a hub whose angle follows the smooth
    Eq. 56 profile; two multipliers): errors at t = 0.5 s against a 64x finer step fall as h^2 in the
    positions and the multipliers (measured orders 1.99-2.05 with rho_inf = 0.5). The velocities converge
    less regularly (measured 2.6, 2.4, 1.2 per halving): they carry the beam's unresolved axial vibration
    (940 rad/s) and, at small steps, the O(eps/h) round-off of the index-3 form."""
    from ancf_model.drives import SpinUpProfile
    from ancf_model.body import Hub
    from ancf_model.joints import HubClamp, PrescribedRotation

    def run(n):
        s = System()
        hub = s.add_body(Hub("hub", 0.5))
        bm = s.add_body(FlexibleBeam("beam", 1.0, 2, 2, 1e9, 7.854e-5, 4.909e-10, 2770.0, "cma_average_strain"))
        s.add_joint(HubClamp(hub, bm, 0))
        s.add_joint(PrescribedRotation(hub, SpinUpProfile(2.0, 1.0)))
        s.finalize()
        assert s.n_constraints == 2
        ga = GeneralizedAlpha(s, rho_inf=0.5, h_max=0.5 / n, newton_tol=1e-12)
        res = ga.advance(ga.initial_state(), 0.5)
        assert res.success, res.message
        return res.state

    ref = run(6400)
    errors = np.array([[np.abs(getattr(st, f) - getattr(ref, f)).max() for f in ("z", "v", "lam")]
                       for st in (run(n) for n in (50, 100, 200, 400))])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(np.abs(orders[:, 0] - 2.0) < 0.15), orders[:, 0]      # positions
    assert np.all(np.abs(orders[:, 2] - 2.0) < 0.15), orders[:, 2]      # multipliers
    assert np.all(orders[:, 1] > 0.8) and orders[:, 1].mean() > 1.2, orders[:, 1]   # velocities


def test_adaptive_step_hits_h_min_with_a_reason():
    s, beam, z0 = released_cantilever()
    ga = GeneralizedAlpha(s, h_max=T1 / 10, h_min=T1 / 20, tol=1e-14, adaptive=True)
    res = ga.advance(ga.initial_state(z0=z0), T1)
    assert not res.success
    assert "h_min" in res.message


def test_adaptive_step_controls_error():
    """On the oscillator the local error estimate controls the global error: tighter tol, smaller error,
    more steps (about tol^(-1/3) more for a second-order method with a third-order local error)."""
    osc = Oscillator(2.0)
    errors, steps = [], []
    for tol in (1e-3, 1e-6):
        ga = GeneralizedAlpha(osc, rho_inf=0.9, h_max=1.0, tol=tol, adaptive=True, newton_tol=1e-12)
        res = ga.advance(ga.initial_state(), 5.0)
        assert res.success
        errors.append(abs(res.state.z[0] - np.cos(10.0)))
        steps.append(ga.counters["steps"])
    assert errors[1] < 0.02 * errors[0]
    assert 3 < steps[1] / steps[0] < 30


@pytest.mark.parametrize("kwargs,name", [(dict(rho_inf=1.5), "rho_inf"), (dict(h_max=-1.0), "h_max"),
                                         (dict(tol=0.0), "tol"), (dict(h_max=1e-3, h_min=1.0), "h_min")])
def test_bad_integrator_options(kwargs, name):
    with pytest.raises(ValueError, match=name):
        GeneralizedAlpha(Oscillator(), **kwargs)


def test_unknown_method():
    with pytest.raises(ValueError, match="method must be one of"):
        make_integrator(Oscillator(), "Euler")
    with pytest.raises(ValueError, match="method"):
        ScipyIVP(Oscillator(), "Euler")


@pytest.mark.parametrize("method", ["Radau", "BDF"])
def test_scipy_implicit_with_a_massless_prescribed_hub(method):
    """hub_inertia = 0 (allowed for a prescribed hub) makes the reduced mass singular; the implicit scipy
    methods then take their Jacobian from finite differences of the constrained right-hand side, run
    without an exception, and follow the prescribed angle and generalised-alpha's tip deflection."""
    from ancf_model.mechanisms import spin_up
    from ancf_model.simulation import Simulation
    results = {}
    for m in ("generalized_alpha", method):
        sim = Simulation(spin_up("simo", "D", hub_inertia=0.0, elements=2), method=m, h_max=1e-2, tol=1e-8)
        res = sim.advance_to(0.5)
        assert res.success, res.message
        results[m] = sim.outputs()
    from ancf_model.drives import SpinUpProfile
    out, ref = results[method], results["generalized_alpha"]
    exact = SpinUpProfile(6.0, 15.0).angle(0.5)
    assert abs(ref["hub_angle"] - exact) < 1e-9 * exact
    assert abs(out["hub_angle"] - exact) < 1e-4 * exact          # Baumgarte-stabilised: a small drift
    assert abs(out["tip_transverse_deflection"] - ref["tip_transverse_deflection"]) < \
        2e-3 * abs(ref["tip_transverse_deflection"])
