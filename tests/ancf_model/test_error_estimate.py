"""The run-time error estimate (``ancf_model.error_estimate``): its coefficients against independent
analyses, its time-discretisation part against the error a finer step shows on loads no selection was made
on, and its behaviour as state (restore) and as a warning (once)."""
import numpy as np
import pytest
import scipy.linalg

from ancf_model import drives
from ancf_model.error_estimate import (HERMITE_DISPERSION, NOMINAL_VARIATION, OutputErrorEstimate,
                                       add_estimate_output, calibration, hermite_dispersion_coefficient,
                                       period_error_coefficient)
from ancf_model.integrators.generalized_alpha.method import ga_parameters
from ancf_model.mechanisms import slider_crank, spin_up
from ancf_model.simulation import Simulation

OUT = "rod_midpoint_deflection"


def test_period_error_of_the_trapezoidal_rule():
    """rho_inf = 1 is Newmark's average acceleration rule, whose relative period error is (w h)^2 / 12."""
    assert period_error_coefficient(*ga_parameters(1.0)) == pytest.approx(1.0 / 12.0, rel=1e-3)


def test_period_error_grows_with_the_numerical_damping():
    """gamma > 1/2 (rho_inf < 1) adds to the period error of the trapezoidal rule."""
    c = [period_error_coefficient(*ga_parameters(r)) for r in (1.0, 0.9, 0.5)]
    assert c[0] < c[1] < c[2]


def _hermite_frequencies(n, L=1.0):
    """Bending frequencies of a pinned-pinned unit beam (E I = rho A = 1) of n cubic Hermite elements with
    the consistent mass (textbook element matrices, independent of the library's)."""
    h = L / n
    k = np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h], [-12, -6 * h, 12, -6 * h],
                  [6 * h, 2 * h * h, -6 * h, 4 * h * h]]) / h ** 3
    m = h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                            [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    size = 2 * (n + 1)
    K, M = np.zeros((size, size)), np.zeros((size, size))
    for e in range(n):
        K[2 * e:2 * e + 4, 2 * e:2 * e + 4] += k
        M[2 * e:2 * e + 4, 2 * e:2 * e + 4] += m
    free = [i for i in range(size) if i not in (0, size - 2)]
    return np.sqrt(scipy.linalg.eigh(K[np.ix_(free, free)], M[np.ix_(free, free)], eigvals_only=True))


def test_mesh_coefficient_is_the_hermite_dispersion():
    """The relative frequency error of mode j of an 8-element beam is c_s w_j^2 (w_j = (j pi)^2)."""
    w = _hermite_frequencies(8)
    c_s = hermite_dispersion_coefficient(1.0 / 8, 1.0, 1.0, 1.0, 1.0)
    for j in (1, 2):
        exact = (j * np.pi) ** 2
        assert w[j - 1] / exact - 1.0 == pytest.approx(c_s * exact ** 2, rel=0.05)
    assert HERMITE_DISPERSION == 1440.0


def _slider_crank(torque, h):
    system = slider_crank("B", formulation="cma_average_strain", crank_elements=1, rod_elements=4, rod_modes=0,
                          crank_torque=torque)
    return Simulation(system, rho_inf=0.9, h_max=h)


# loads unlike the measured cases of model selection (the paper's torque law at other amplitudes): a torque
# that is never cut, and a ramp to a level held and then cut
HELD_OUT = {"sustained": drives.crank_torque_law(0.01, 0.05, 100.0),
            "ramp and cut": drives.RampStep(0.015, 0.4, 0.0, 0.9)}


@pytest.mark.parametrize("case", sorted(HELD_OUT))
def test_time_part_within_a_factor_3_of_the_step_error(case):
    """The estimate's time-discretisation part against the difference from a run at a quarter of the step
    (whose own error is a sixteenth): within a factor 3 either way."""
    sim = _slider_crank(HELD_OUT[case], 1e-3)
    sim.enable_error_estimate(OUT, mesh=False)
    coarse = sim.run(1.6, dt_out=1e-3)
    fine = _slider_crank(HELD_OUT[case], 2.5e-4).run(1.6, dt_out=1e-3)
    error = np.max(np.abs(coarse[OUT] - fine[OUT])) / np.max(np.abs(fine[OUT]))
    assert error / 3.0 < sim.error_estimate < 3.0 * error, (sim.error_estimate, error)


def test_restoring_the_state_restores_the_estimate():
    sim = _slider_crank(HELD_OUT["sustained"], 1e-3)
    sim.enable_error_estimate(OUT)
    sim.run(0.3, dt_out=1e-3)
    saved, at = sim.get_state(), sim.error_estimate
    sim.run(0.6, dt_out=1e-3)
    later = sim.error_estimate
    assert later > at
    sim.set_state(saved)
    assert sim.error_estimate == at
    sim.run(0.6, dt_out=1e-3)
    assert sim.error_estimate == later
    sim.deserialize_state(sim.serialize_state(saved))
    assert sim.error_estimate == at


def test_passing_the_accuracy_is_reported_once():
    """A coarse configuration (2 elements, 4 ms steps, advanced one communication step at a time) passes a
    small accuracy: ``exceeded`` says so at one step, never again."""
    system = slider_crank("B", formulation="cma_average_strain", crank_elements=1, rod_elements=2, rod_modes=0)
    sim = Simulation(system, rho_inf=0.9, h_max=4e-3)
    estimate = sim.enable_error_estimate(OUT)
    accuracy, reports = 1e-3, []
    for k in range(1, 401):
        assert sim.advance_to(k * 4e-3).success
        reports.append(estimate.exceeded(accuracy))
    assert sum(reports) == 1 and sim.error_estimate > accuracy


def test_bad_arguments_are_refused():
    sim = _slider_crank(HELD_OUT["sustained"], 1e-3)
    with pytest.raises(ValueError, match="output must be one of"):
        sim.enable_error_estimate("no_such_output")
    with pytest.raises(ValueError, match="h must be"):
        OutputErrorEstimate(OUT, 0.0, *ga_parameters(0.9))
    with pytest.raises(ValueError, match="state has 17 floats"):
        OutputErrorEstimate(OUT, 1e-3, *ga_parameters(0.9)).set_state(np.zeros(3))


def _held_run(torque, slope, step, accuracy, held=True):
    """The slider-crank with the torque set at every communication point, held (or with its slope):
    (held-input cost, number of warnings, the output at every point)."""
    system = slider_crank("B", formulation="cma_average_strain", crank_elements=1, rod_elements=4, rod_modes=0,
                          crank_torque="input")
    sim = Simulation(system, rho_inf=0.9, h_max=5e-4)
    estimate = sim.enable_error_estimate(OUT, scale=1e-3)       # the FMU variable's nominal
    warnings, ys = 0, [sim.outputs()[OUT]]
    for k in range(int(round(1.6 / step))):
        sim.set_input("crank_torque", torque(k * step), 0.0 if held else slope(k * step))
        assert sim.advance_to((k + 1) * step).success
        warnings += estimate.held_input_exceeded(accuracy)
        ys.append(sim.outputs()[OUT])
    return sim.held_input_cost, warnings, np.array(ys)


def _sine(hz):
    w = 2 * np.pi * hz
    return (lambda t: 0.01 * np.sin(w * t)), (lambda t: 0.01 * w * np.cos(w * t))


def test_holding_a_fast_input_is_reported_once_and_a_slow_one_not():
    fast = _held_run(*_sine(8.0), 1e-2, 0.03)
    slow = _held_run(*_sine(2.0), 1.6e-3, 0.03)
    assert fast[1] == 1 and fast[0] > 0.03
    assert slow[1] == 0 and slow[0] < 0.03


def test_an_input_that_steps_and_stays_costs_nothing():
    """A torque switched on and off at communication points is held exactly."""
    cost, warnings, _ = _held_run(lambda t: 0.01 if t < 0.7 else 0.0, lambda t: 0.0, 1e-2, 1e-3)
    assert cost == 0.0 and warnings == 0


def test_the_held_input_cost_against_the_input_with_its_slope():
    """A torque ramp (the crank integrates it) held over 10 ms against the same given with its slope: the
    cost the rule names is within a factor 2 of the difference of the two runs."""
    ramp, slope = (lambda t: 0.01 * min(t / 0.8, 1.0)), (lambda t: 0.01 / 0.8 if t < 0.8 else 0.0)
    cost, _, held = _held_run(ramp, slope, 1e-2, 1.0)
    _, _, linear = _held_run(ramp, slope, 1e-2, 1.0, held=False)
    difference = np.max(np.abs(held - linear)) / np.max(np.abs(linear))
    assert difference / 2 < cost < 2 * difference, (cost, difference)


def _with_estimate_output(calibration_coefficient, accuracy=0.03):
    system = slider_crank("B", formulation="cma_average_strain", crank_elements=1, rod_elements=4, rod_modes=0,
                          crank_torque="input")
    add_estimate_output(system, OUT, 2e-3, 0.7, calibration_coefficient, 1e-3, accuracy)
    return system


def test_the_native_estimate_output_is_the_library_estimate():
    """The estimate output the native step computes (what the FMUs give) is the ``OutputErrorEstimate`` of
    ``enable_error_estimate`` with the same constants, sampled after every ``advance_to``: the same numbers,
    including the held input's cost; Simulation.run's column is ``update_many`` over its rows."""
    law = drives.crank_torque_law(0.03)
    c = calibration("slider-crank", OUT, 0.006)
    sim = Simulation(_with_estimate_output(c), rho_inf=0.7, h_max=2e-3)
    estimate = sim.enable_error_estimate(OUT, scale=1e-3, calibration=c)
    for k in range(300):
        sim.set_input("crank_torque", law(k * 1.6e-3))
        assert sim.advance_to((k + 1) * 1.6e-3).success
        assert sim.outputs()[OUT + "_error_estimate"] == estimate.value
    assert estimate.value > 0.0 and estimate.held_input_cost > 0.0
    state = estimate.get_state()
    sim.set_input("crank_torque", 0.01)
    result = sim.run(0.8, dt_out=1e-3)
    mirror = OutputErrorEstimate(OUT, 2e-3, *ga_parameters(0.7), scale=1e-3, calibration=c)
    mirror.set_state(state)
    mirror.update_many(result["t"][1:], result[OUT][1:])
    assert result[OUT + "_error_estimate"][-1] == mirror.value


def test_the_native_step_reports_the_passed_accuracy_once():
    """info[INFO_WARNING] names the estimate's template on one step only (the FMUs log it as a warning)."""
    from ancf_model.native.abi import INFO_WARNING, MSG_ESTIMATE_PASSED
    sim = Simulation(_with_estimate_output(calibration("slider-crank", OUT, 0.006), accuracy=1e-3), rho_inf=0.7,
                     h_max=2e-3)
    reported = []
    for k in range(400):
        sim.set_input("crank_torque", 0.01)
        assert sim.advance_to((k + 1) * 1.6e-3).success
        reported.append(sim._native.info[INFO_WARNING])
    assert reported.count(MSG_ESTIMATE_PASSED) == 1 and set(reported) <= {0.0, MSG_ESTIMATE_PASSED}


@pytest.mark.parametrize("mechanism, case", [("slider-crank", None), ("spin-up-simo", "simo"), ("spin-up-wu", "wu")])
def test_the_nominal_variation_is_the_references(mechanism, case):
    """NOMINAL_VARIATION (the calibrated term's scale) against the total variation of a converged reference on
    the nominal load, sampled at the FMU's communication step, relative to its peak."""
    if case is None:
        system, h, out, step, end = (slider_crank("E", crank_elements=3, rod_elements=32, rod_modes=0), 6.25e-5,
                                     OUT, 1.6e-3, 1.6)
    else:
        system, h, out, step, end = spin_up(case, "D", elements=16, modes=0), 1e-3, "tip_transverse_deflection", \
            1e-2, 30.0
    result = Simulation(system, rho_inf=0.9, h_max=h).run(end, dt_out=step)
    y = result[out]
    assert np.sum(np.abs(np.diff(y))) / np.max(np.abs(y)) == pytest.approx(NOMINAL_VARIATION[(mechanism, out)],
                                                                           rel=0.02)


def test_an_estimate_output_off_the_native_step_is_refused():
    """A torque given as a Python function evaluated per step runs the system from Python, where the estimate
    output is not computed: the simulation refuses it, naming why, rather than giving a column of zeros."""
    system = slider_crank("B", formulation="cma_average_strain", crank_elements=1, rod_elements=4, rod_modes=0,
                          crank_torque=drives.PythonLaw(lambda t: 0.01, evaluation="step"))
    add_estimate_output(system, OUT, 2e-3, 0.7)
    with pytest.raises(ValueError, match="needs the native step"):
        Simulation(system, rho_inf=0.7, h_max=2e-3)
