import numpy as np
import pytest

from ancf_model.body import FlexibleBeam
from ancf_model.integrators import GeneralizedAlpha, ScipyIVP, make_integrator
from ancf_model.joints import Clamp
from ancf_model.loads import PointForce
from ancf_model.system import System


class Oscillator:
    """A test double with the system interface the integrators use: m x'' + k x = 0."""
    n_reduced, n_constraints, length_scale = 1, 0, 1.0

    def __init__(self, omega=2.0):
        self.mass = np.array([[1.0]])
        self.k = omega**2

    def finalize(self):
        return self

    def initial_state(self):
        return np.array([1.0]), np.array([0.0])

    def forces(self, z, v, t, tangent=True):
        return -self.k * z, (np.array([[self.k]]) if tangent else None)

    def accelerations(self, z, v, t, Q=None):
        return -self.k * z, np.zeros(0)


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


def test_newton_failure_is_a_status_not_a_crash():
    """A linear mode shape at 5 % tip amplitude stretches a slender beam (axial accelerations ~1e7 m/s^2):
    gen-alpha at h = T1/10 cannot converge. The step reports why and returns the old, finite state."""
    s, beam, z0, w1 = first_mode_cantilever(0.05)
    h = 2 * np.pi / w1 / 10
    ga = GeneralizedAlpha(s, h_max=h)
    state = ga.initial_state(z0=z0)
    res = ga.advance(state, 2 * np.pi / w1)
    assert not res.success
    assert "Newton" in res.message
    assert np.all(np.isfinite(res.state.z)) and np.all(np.isfinite(res.state.v))
    assert res.state.t < 2 * np.pi / w1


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
