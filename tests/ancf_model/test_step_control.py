"""The step control of generalized-alpha: the predictor, the halving of a failed fixed step, the report of a
true failure. The runs are communication steps of ``Simulation.advance_to`` (the native entries an FMU
calls), with an input held over each, as a master drives the SliderCrank FMU."""
import numpy as np
import pytest

from ancf_model.drives import PythonLaw, crank_torque_law
from ancf_model.mechanisms import MECHANISMS
from ancf_model.native.abi import PLAUSIBLE_STRAIN, UNKNOWNS
from ancf_model.simulation import Simulation

COMMUNICATION = 1.6e-3
#: twice the paper's crank torque, sampled at each communication point and held over the step
LAW = crank_torque_law(amplitude=0.02)


#: the mechanism of the held-torque runs: Model D with 3 crank and 4 rod elements (3 modes)
MODEL_D = dict(model="D", crank_elements=3, rod_elements=4, rod_modes=3)


def _held_torque_run(h_max, t_end=1.6, mechanism=MODEL_D, **options):
    """The slider-crank (``mechanism``: its arguments), the torque held over 1.6 ms communication steps
    (plus one ending at the cut, an input event): (outputs at every point, simulation, failure message)."""
    system = MECHANISMS["slider-crank"](**mechanism, crank_torque="input")
    sim = Simulation(system, h_max=h_max, **options)
    assert sim.native
    n = int(round(t_end / COMMUNICATION))
    points = sorted({round(k * COMMUNICATION, 12) for k in range(n + 1)} | {LAW.t_off})
    rows = []
    for t0, t1 in zip(points[:-1], points[1:]):
        sim.set_input("crank_torque", LAW(t0 + 1e-12))
        result = sim.advance_to(t1)
        if not result.success:
            return np.array(rows), sim, result.message
        rows.append(list(sim.outputs().values()))
    return np.array(rows), sim, ""


@pytest.fixture(scope="module")
def reference():
    """The same communication at a 16 times finer internal step."""
    rows, sim, message = _held_torque_run(1e-4, rho_inf=0.9)
    assert not message, message
    return rows, list(sim.outputs())


def _errors(rows, reference):
    """Largest error of the rod deflection and the crank angle over the run, relative to their peaks."""
    ref, names = reference
    out = {}
    for name in ("rod_midpoint_deflection", "crank_angle"):
        k = names.index(name)
        out[name] = np.max(np.abs(rows[:, k] - ref[:, k])) / np.max(np.abs(ref[:, k]))
    return out


@pytest.mark.parametrize("predictor", ["linear", "constant"])
def test_the_steps_after_the_torque_cut_converge_at_the_full_step(reference, predictor):
    """Right after the cut (rho_inf 0.9) the accelerations extrapolated from before it are far off and
    Newton fails from them; the step is tried again from a(n+1) = a(n), which converges. The constant
    predictor alone converges everywhere. Neither needs a shorter step, and both are as accurate as the
    step allows against the finer run."""
    rows, sim, message = _held_torque_run(COMMUNICATION, rho_inf=0.9, predictor=predictor, max_halvings=0)
    assert not message, message
    counters = sim.integrator.counters
    assert sim.t == pytest.approx(1.6) and counters["shortened"] == 0
    assert counters["rejected"] == (1 if predictor == "linear" else 0), counters
    errors = _errors(rows, reference)
    assert errors["rod_midpoint_deflection"] < 0.02 and errors["crank_angle"] < 1e-3, errors


#: a fixed step too large for one interval of the damped slider-crank after its torque cut
LONG_STEP = 6.5e-3


def _long_steps_across_the_cut(**options):
    system = MECHANISMS["slider-crank"](model="D", crank_damping=1e-4, rod_damping=1e-4)
    return Simulation(system, h_max=LONG_STEP, rho_inf=0.9, predictor="constant", **options)


def test_a_failed_fixed_step_is_halved_and_grows_back():
    """6.5 ms steps are too large for one interval only, after the torque cut: there Newton fails, the step is
    halved, and after four successes it grows back to 6.5 ms; the run completes with the shortened steps
    counted. Without halving the same run stops there."""
    sim = _long_steps_across_the_cut()
    result = sim.run(1.6, dt_out=LONG_STEP)
    counters = sim.integrator.counters
    assert counters["rejected"] >= 1 and 4 <= counters["shortened"] <= 8 * counters["rejected"], counters
    assert counters["steps"] <= round(1.6 / LONG_STEP) + 1 + 2 * counters["shortened"]
    assert np.all(np.isfinite(result["rod_midpoint_deflection"])) and np.all(np.diff(result["crank_angle"]) > 0)
    with pytest.raises(RuntimeError, match="Newton iteration"):
        _long_steps_across_the_cut(max_halvings=0).run(1.6, dt_out=LONG_STEP)


def test_a_halved_step_carries_over_and_restores_with_the_state():
    """The halved step carries over to the next communication step and is part of the state: a state saved
    while it is halved continues bit-identically after a restore."""
    sim = _long_steps_across_the_cut()
    k = 0
    while sim.integrator.counters["rejected"] == 0 and k < 200:
        k += 1
        assert sim.advance_to(k * LONG_STEP).success
    assert 0 < sim.state.extra["h_halved"] < LONG_STEP
    saved = sim.get_state()

    def go():
        out, halved = [], []
        for j in range(k + 1, k + 13):
            assert sim.advance_to(j * LONG_STEP).success
            out.append(list(sim.outputs().values()))
            halved.append(sim.state.extra["h_halved"])
        return np.array(out), halved
    first, halved = go()
    assert 0.0 in halved                                        # back at h_max
    sim.set_state(saved)
    assert np.array_equal(go()[0], first)


def test_a_true_failure_says_the_model_tears_apart():
    """Five hundred times the paper's torque: no step, however short, keeps the rod together. The run stops
    with that reason (the strain and the element, in the rod) at the floor of the step, its last state
    finite and plausible."""
    system = MECHANISMS["slider-crank"](model="D", crank_torque=crank_torque_law(amplitude=5.0))
    sim = Simulation(system, h_max=1e-3)
    with pytest.raises(RuntimeError, match="the model tears apart: an axial strain of") as failure:
        sim.run(1.6, dt_out=5e-3)
    rod = system.body("rod")
    element = int(str(failure.value).split("in element ")[1].split()[0])
    assert 3 <= element < 3 + rod.n_elements                    # crank elements first, then the rod's
    h = float(str(failure.value).split("(h=")[1].rstrip(")"))
    assert h < 2 * 1e-3 / 64                                     # at the floor: h_max / 2^6
    assert 0.0 < sim.t < 1.6 and np.all(np.isfinite(sim.state.z))
    strain = float(str(failure.value).split("axial strain of ")[1].split()[0])
    assert strain > PLAUSIBLE_STRAIN


def test_the_run_across_the_torque_cut_is_second_order_with_breakpoints():
    """The paper's slider-crank (model D) through its torque cut at 0.7 s, with Rayleigh damping (beta
    1e-4 s: undamped, the modes the steps do not resolve leave no clean order): the step lands on the cut,
    holds the left limit there and restarts from the right one, and the error of the whole run at its end
    falls as h^2 against a fine reference; stepping over the cut, as h."""
    def run(h, breakpoints=True):
        system = MECHANISMS["slider-crank"](model="D", crank_damping=1e-4, rod_damping=1e-4)
        sim = Simulation(system, h_max=h, newton_tol=1e-10, breakpoints=breakpoints)
        result = sim.run(1.6, dt_out=0.1)
        assert sim.integrator.counters["breakpoints"] == (1 if breakpoints else 0)
        return np.array([result["crank_angle"][-1], result["slider_position"][-1]])
    reference = run(3.125e-5)
    for breakpoints, order in ((True, 2.0), (False, 1.0)):
        errors = np.array([np.abs(run(h, breakpoints) - reference) for h in (2e-3, 1e-3, 5e-4)])
        orders = np.log2(errors[:-1] / errors[1:])
        assert np.all(np.abs(orders - order) < 0.15), (breakpoints, orders)


def test_a_torque_held_over_each_communication_step_keeps_second_order():
    """Model E (4 rod elements, 1 crank element, Rayleigh damping beta 1e-4 s so that the steps resolve
    every mode) under the paper's law at twice its torque, held over each 1.6 ms step: the held torque jumps
    at every communication point (and at the cut). Each jump restarts the step from the accelerations of the
    new torque, so the run keeps the method's second order against a run at 1/32 of the step; a step
    started from the old torque's accelerations would make every jump first order (the whole run about
    order 1)."""
    mech = dict(model="E", crank_elements=1, rod_elements=4, crank_damping=1e-4, rod_damping=1e-4)
    rows, sim, message = _held_torque_run(1.25e-5, 0.8, mech)
    assert not message, message
    reference = rows, list(sim.outputs())
    errors = []
    for h in (4e-4, 2e-4, 1e-4):
        rows, _, message = _held_torque_run(h, 0.8, mech)
        assert not message, message
        errors.append(list(_errors(rows, reference).values()))
    errors = np.array(errors)
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(np.abs(orders - 2.0) < 0.2), orders


def test_the_hub_drive_torque_converges_as_the_deflection_does():
    """The spin-up (Simo & Vu-Quoc, model D, 8 elements, 3 modes) over its first 7.5 s at h = 1 ms and
    0.5 ms: the drive torque of the prescribed hub (a multiplier) agrees within 0.1 % of its peak, as the
    tip deflection does, at rho_inf 0.7 and at 0.9 (where the noise near the step frequency is hardly
    damped: the multipliers and the residual are part of the convergence test)."""
    def run(h, **options):
        system = MECHANISMS["spin-up-simo"](model="D", elements=8, modes=3)
        return Simulation(system, h_max=h, **options).run(7.5, dt_out=0.01)

    def difference(a, b, name):
        return np.max(np.abs(a[name] - b[name])) / np.max(np.abs(b[name]))
    for rho_inf in (0.7, 0.9):
        coarse, fine = run(1e-3, rho_inf=rho_inf), run(5e-4, rho_inf=rho_inf)
        assert difference(coarse, fine, "tip_transverse_deflection") < 1e-3
        assert difference(coarse, fine, "hub_drive_torque") < 1e-3, rho_inf


#: the spin-up's steps: h = 0.25 ms, its half as the reference, and two coarser ones
SPIN_UP_STEPS = (1e-3, 5e-4, 2.5e-4, 1.25e-4)


@pytest.fixture(scope="module")
def spin_up_runs():
    """The spin-up (Simo & Vu-Quoc, model D, 8 elements, 3 modes) over its whole 30 s at rho_inf 0.7, at each of
    ``SPIN_UP_STEPS``: outputs at every step (every 0.25 ms for the finest run), keyed by the step."""
    def run(h):
        system = MECHANISMS["spin-up-simo"](model="D", elements=8, modes=3)
        return Simulation(system, h_max=h, rho_inf=0.7).run(30.0, dt_out=max(h, 2.5e-4))
    return {h: run(h) for h in SPIN_UP_STEPS}


def _on(result, reference):
    """The reference's rows at the result's times (its output interval a multiple of the result's)."""
    every = int(round((result["t"][1] - result["t"][0]) / (reference["t"][1] - reference["t"][0])))
    out = reference[::every]
    assert out.size == result.size and np.allclose(out["t"], result["t"], rtol=0, atol=1e-9)
    return out


def _difference(a, b, name):
    return np.max(np.abs(a[name] - b[name])) / np.max(np.abs(b[name]))


def _high_frequency(result, name, h, f_cut=200.0, peak=None):
    """RMS of the content of ``name`` above ``f_cut`` (the spin-up's bending modes are below 20 Hz; noise at
    a period of a few steps is at 1/(4 h) and above), detrended and Hann-windowed, relative to its peak (or
    to ``peak``)."""
    y = result[name]
    n = y.size
    k = np.arange(n)
    w = np.hanning(n)
    spectrum = np.fft.rfft((y - np.polyval(np.polyfit(k, y, 3), k)) * w)
    f = np.fft.rfftfreq(n, h)
    return np.sqrt(2.0 * np.sum(np.abs(spectrum[f > f_cut]) ** 2) / (n * np.sum(w ** 2))) / (peak or np.max(np.abs(y)))


def test_the_hub_drive_torque_at_a_quarter_millisecond_converges_over_30_s(spin_up_runs):
    """h = 0.25 ms against 0.125 ms over the whole 30 s: the drive torque (a multiplier) agrees within 0.1 % of
    its peak, as the tip deflection does, and in each quarter of the run its content above 200 Hz is below
    3e-5 of its peak in both runs: the multipliers and the residual are part of the Newton iteration's
    convergence test. (Noise at a period of about four steps is what an increment test on the coordinates
    alone left; what remains after 15 s, where the torque is small, falls with ``newton_tol``.)"""
    coarse, fine = spin_up_runs[2.5e-4], spin_up_runs[1.25e-4]
    fine = _on(coarse, fine)
    assert _difference(coarse, fine, "tip_transverse_deflection") < 1e-3
    assert _difference(coarse, fine, "hub_drive_torque") < 1e-3
    for result in (coarse, fine):
        peak = np.max(np.abs(result["hub_drive_torque"]))
        quarter = result.size // 4
        for k in range(4):
            part = result[k * quarter:(k + 1) * quarter + 1]
            assert _high_frequency(part, "hub_drive_torque", 2.5e-4, peak=peak) < 3e-5, k


@pytest.mark.parametrize("h", SPIN_UP_STEPS[:3])
def test_the_hub_drive_torque_error_follows_the_deflection_error(spin_up_runs, h):
    """At each coarser step, against the 0.125 ms run over 30 s: the drive torque's error relative to its
    peak is within twice the tip deflection's, or within 0.1 %."""
    result = spin_up_runs[h]
    reference = _on(result, spin_up_runs[1.25e-4])
    tip = _difference(result, reference, "tip_transverse_deflection")
    torque = _difference(result, reference, "hub_drive_torque")
    assert torque < max(1e-3, 2.0 * tip), (torque, tip)


def _slider_crank_with_rotor(h, **options):
    """The slider-crank (model D) driven through a rotor at the ground pin (``motor_inertia``, about the
    crank's own inertia): the rotor's clamp is a constraint, and its multiplier, the torque the rotor passes
    to the crank, an output. The paper's torque law, 1.6 s, outputs every 2 ms."""
    from ancf_model.joints import HubClamp
    from ancf_model.outputs import Multiplier
    system = MECHANISMS["slider-crank"](model="D", motor_inertia=2.5e-4)
    clamp = next(j for j in system.joints if isinstance(j, HubClamp))
    system.add_output("crank_root_torque", Multiplier(clamp), "N.m", "Torque the rotor passes to the crank")
    return Simulation(system, h_max=h, **options).run(1.6, dt_out=2e-3)


def test_the_slider_crank_multiplier_converges_at_second_order():
    """The slider-crank's multiplier output (the rotor's torque on the crank) at h = 1, 0.5 and 0.25 ms
    against a run at 1/16 ms: its error relative to its peak falls by more than 2.5x per halving of h (second
    order), and a 100 times tighter Newton tolerance changes it by less than 1 % of itself: its error is the
    time discretisation's, not the iteration's. (It is not within twice the rod deflection's: the reaction
    at the crank's root carries the crank's fast bending, which the steps resolve less well than the rod's
    midpoint deflection.)"""
    reference = _slider_crank_with_rotor(1.25e-4)
    errors = [_difference(_slider_crank_with_rotor(h), reference, "crank_root_torque") for h in (1e-3, 5e-4, 2.5e-4)]
    assert errors[0] / errors[1] > 2.5 and errors[1] / errors[2] > 2.5, errors
    tight = _difference(_slider_crank_with_rotor(5e-4, newton_tol=1e-9), reference, "crank_root_torque")
    assert abs(tight - errors[1]) < 0.01 * errors[1], (tight, errors[1])


def test_a_newton_failure_names_the_unknown_and_by_how_much():
    """One Newton iteration per step and no halving: the first step of the slider-crank fails, and the message
    names the unknown that did not converge, its increment and its tolerance (the increment above it); the
    compiled path and the per-step Python one (a Python torque function) say the same."""
    python_torque = PythonLaw(lambda t: crank_torque_law()(t), evaluation="step")
    sims = [Simulation(MECHANISMS["slider-crank"](model="B", crank_torque=torque), h_max=1e-3, max_iterations=1,
                       max_halvings=0) for torque in (crank_torque_law(), python_torque)]
    assert sims[0].native and not sims[1].native
    results = [sim.advance_to(0.01) for sim in sims]
    assert not results[0].success and results[0].message == results[1].message, [r.message for r in results]
    message = results[0].message
    assert message.startswith("Newton iteration did not converge in 1 iterations at t=0.001 ")
    unknown = message.split("): ")[1].split(" (tolerance ")[0].rsplit(" ", 1)[0]
    assert unknown in UNKNOWNS, message
    increment = float(message.split(" (tolerance ")[0].rsplit(" ", 1)[1])
    tolerance = float(message.rsplit("(tolerance ", 1)[1].rstrip(")"))
    assert increment > tolerance > 0.0
