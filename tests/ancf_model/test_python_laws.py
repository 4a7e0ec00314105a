"""A time law given as a Python function (``drives.PythonLaw``) inside the compiled drivers: sampled ahead on
the step grid, called back off it, or compiled by numba, against the per-step Python driver and against the
same law compiled (``CrankTorqueLaw``); failures that name the law; the Python driver on breakpoints."""
import math
from copy import deepcopy

import numpy as np
import pytest

from ancf_model.drives import CrankTorqueLaw, PythonLaw
from ancf_model.integrators.generalized_alpha.drivers import step_times
from ancf_model.mechanisms import MECHANISMS
from ancf_model.native.plan import mechanism_plan
from ancf_model.simulation import Simulation

LAW = CrankTorqueLaw()       # 0.01 (1 - exp(-t / 0.167)) N m up to 0.7 s, then 0
AMPLITUDE, TAU, T_OFF = LAW.amplitude, LAW.tau, LAW.t_off


def torque(t):
    """The crank torque law, written in Python with the compiled kernel's arithmetic."""
    return AMPLITUDE * (1.0 - math.exp(-t / TAU)) if t <= T_OFF else 0.0


def _system(law):
    mech = MECHANISMS["slider-crank"]
    return mech(model="D", **mech.mesh_overrides(2, 0), crank_elements=1, crank_torque=law)


def _run(law, t_end=0.8, h_max=5e-3, dt_out=0.01, **options):
    sim = Simulation(_system(law), h_max=h_max, rho_inf=0.9, **options)
    result = sim.run(t_end, dt_out)
    return np.column_stack([result[name] for name in result.dtype.names]), sim


class Counted:
    """A Python function of t that counts its calls."""

    def __init__(self, function):
        self.function, self.calls = function, 0

    def __call__(self, t):
        self.calls += 1
        return self.function(t)


def test_sampled_law_runs_natively_and_matches_the_compiled_law_bit_for_bit():
    """The Python function, sampled on the step grid, gives the trajectory of the compiled law exactly: the
    compiled step asks for the law at the same times and the function's arithmetic is the kernel's
    (glibc's exp in both). It is called about once per step, not per Newton iteration."""
    compiled, sim_c = _run(LAW)
    counted = Counted(torque)
    sampled, sim_s = _run(PythonLaw(counted, breakpoints=(LAW.t_off,)))
    assert sim_s.native and sim_c.native
    assert np.array_equal(sampled, compiled)
    counters = sim_s.integrator.counters
    assert counters["breakpoints"] == 1
    assert counted.calls <= 1.2 * counters["steps"] + 85 < counters["newton_iterations"]


def test_per_step_python_driver_lands_on_breakpoints_like_the_compiled_driver():
    """The per-step Python driver (evaluation "step") lands a step on the law's cut at 0.7 s, which the step
    grid of 3 ms does not hold, and restarts after it as the compiled driver does: the same trajectory bit
    for bit (the same compiled pieces in the same order, the law at the same times); without the breakpoint
    the torque's cut falls inside a step, a difference far above round-off."""
    compiled, sim_c = _run(LAW, h_max=3e-3)
    step, sim_p = _run(PythonLaw(torque, evaluation="step", breakpoints=(LAW.t_off,)), h_max=3e-3)
    smeared, _ = _run(PythonLaw(torque, evaluation="step"), h_max=3e-3)
    assert not sim_p.native and sim_p.integrator.counters["breakpoints"] == 1
    assert sim_c.integrator.counters["breakpoints"] == 1
    scale = np.abs(compiled).max(axis=0) + 1e-30
    close = np.abs(step - compiled).max(axis=0) / scale
    far = np.abs(smeared - compiled).max(axis=0) / scale
    assert np.array_equal(step, compiled) and close.max() == 0.0
    assert far.max() > 1e-4


def test_sampled_law_matches_the_per_step_path_when_steps_are_halved_or_adaptive():
    """Off the predicted grid (adaptive steps: no grid is known ahead) the compiled step calls the function
    back at its exact times: the trajectory is that of the per-step Python driver, bit for bit."""
    options = dict(adaptive=True, tol=1e-4, t_end=0.3)
    sampled, sim_s = _run(PythonLaw(torque), **options)
    step, sim_p = _run(PythonLaw(torque, evaluation="step"), **options)
    assert sim_s.native and not sim_p.native
    assert sim_s.integrator.counters["steps"] == sim_p.integrator.counters["steps"]
    assert np.array_equal(sampled, step)


def test_numba_compiled_law_matches_the_compiled_kernel():
    """evaluation "compiled": numba compiles the function (no Python call during the run); the same
    arithmetic as the kernel's law, so the same trajectory."""
    numba = pytest.importorskip("numba")
    compiled, _ = _run(LAW, t_end=0.3)
    law = PythonLaw(torque, evaluation="compiled")
    assert law.evaluation == "compiled"
    run, sim = _run(law, t_end=0.3)
    assert sim.native and np.array_equal(run, compiled)
    auto = PythonLaw(numba.njit(torque))          # a numba function is compiled by default
    assert auto.evaluation == "compiled" and auto(0.2) == torque(0.2)


def test_a_closure_over_a_python_object_is_sampled():
    """A function numba cannot compile (it reads a Python object) runs sampled, with the same result as the
    plain function; asking to compile it is an error naming it."""
    class Motor:
        gain = 1.0

    motor = Motor()

    def geared(t):
        return motor.gain * torque(t)

    with pytest.raises(ValueError, match="geared"):
        PythonLaw(geared, evaluation="compiled")
    law = PythonLaw(geared)
    assert law.evaluation == "sampled"
    plain, _ = _run(PythonLaw(torque), t_end=0.2)
    closure, sim = _run(law, t_end=0.2)
    assert sim.native and np.array_equal(plain, closure)
    copy = deepcopy(law)
    assert copy.evaluation == "sampled" and copy(0.1) == law(0.1)


@pytest.mark.parametrize("evaluation", ["sampled", "compiled", "step"])
@pytest.mark.parametrize("failure", ["nan", "raise"])
def test_a_failing_python_law_fails_the_run_naming_the_law(evaluation, failure):
    """A function that returns NaN or raises after 0.1 s fails the run with a message naming it and what it
    did (compiled by numba, it is asked again in Python where the step failed; the per-step path says the
    step could not be evaluated)."""
    def broken_torque(t):
        if t > 0.1:
            if failure == "raise":
                raise ZeroDivisionError("no torque")
            return math.nan
        return 0.01

    if evaluation == "compiled" and failure == "raise":
        pytest.importorskip("numba")
    law = PythonLaw(broken_torque, evaluation=evaluation)
    with pytest.raises(RuntimeError) as info:
        _run(law, t_end=0.3)
    message = str(info.value)
    if evaluation == "step":
        assert "could not be evaluated" in message
    else:
        assert "broken_torque" in message
        assert ("nan" in message) if failure == "nan" else ("no torque" in message)


def test_an_fmu_plan_refuses_a_python_law():
    """An FMU's binary cannot call back into this process: its plan refuses a Python time law."""
    sim = Simulation(_system(PythonLaw(torque)), h_max=5e-3)
    assert sim.native
    with pytest.raises(ValueError, match="Python function"):
        mechanism_plan(sim.system, sim.integrator)


def test_step_times_are_the_fixed_step_grid_with_breakpoint_limits():
    """The predicted grid: equal steps that land on each target, the breakpoint's two limits."""
    times = step_times(0.0, [0.01, 0.02], 4e-3, breaks=(0.015,))
    assert times[0] == 0.0 and 0.01 in times and 0.02 in times
    assert any(0.015 - 1e-12 < t < 0.015 for t in times) and any(0.015 < t < 0.015 + 1e-12 for t in times)
    steps = sorted(t for t in times if 0.0 < t <= 0.01)
    assert len(steps) <= 4 and abs(steps[0] - 0.01 / 3) < 1e-15
