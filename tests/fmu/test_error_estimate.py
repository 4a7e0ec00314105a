"""The FMUs' run-time error estimate (``<output>_error_estimate``) through fmpy: within a factor 3 of the true
error (against a converged reference driven by the input as the FMU received it) on loads the estimate was
not calibrated on (it is calibrated on the mechanisms' nominal loads only, through the selection table),
the warning logged once when the estimate passes the stated accuracy and never when it does not, and the
estimate restored with an FMU state."""
import math

import numpy as np
import pytest

from fmu_support import FMI_WARNING, Instance
from ancf_model import drives
from ancf_model.mechanisms import slider_crank, spin_up
from ancf_model.simulation import Simulation

SC, SU = "rod_midpoint_deflection", "tip_transverse_deflection"
SC_STEP, SU_STEP = 1.6e-3, 1e-2
PASSED = "passed the stated accuracy"


def _held_reference(system, h, output, step, n, name=None, law=None):
    """The converged response at the communication points, the input ``law`` held over each step."""
    sim = Simulation(system, rho_inf=0.9, h_max=h)
    y = [sim.outputs()[output]]
    for k in range(n):
        if law is not None:
            sim.set_input(name, float(law(k * step)))
        assert sim.advance_to((k + 1) * step).success
        y.append(sim.outputs()[output])
    return np.array(y)


def _fmu_run(path, output, step, n, params=None, name=None, law=None):
    """(output, estimate) at every communication point, and the instance's warnings."""
    inst = Instance(path, params=params or {})
    try:
        y, e = [inst.get([output])[0]], [inst.get([output + "_error_estimate"])[0]]
        for k in range(n):
            if law is not None:
                inst.set(**{name: float(law(k * step))})
            inst.step(step)
            a, b = inst.get([output, output + "_error_estimate"])
            y.append(a)
            e.append(b)
        warnings = [(s, c, m) for s, c, m in inst.messages if s == FMI_WARNING]
        return np.array(y), np.array(e), warnings
    finally:
        inst.close()


def _ratio(y, e, reference):
    true = np.max(np.abs(y - reference)) / np.max(np.abs(reference))
    return e[-1] / true, true


SC_HELD_OUT = {"sustained": drives.crank_torque_law(0.01, 0.05, 100.0),
               "ramp and cut": drives.RampStep(0.015, 0.4, 0.0, 0.9)}


@pytest.mark.parametrize("case", sorted(SC_HELD_OUT))
def test_slider_crank_estimate_within_3x_of_the_true_error(fmus, case):
    law, n = SC_HELD_OUT[case], 1000
    y, e, warnings = _fmu_run(fmus[1]["SliderCrank"], SC, SC_STEP, n, name="crank_torque", law=law)
    reference = _held_reference(slider_crank("E", crank_elements=3, rod_elements=32, rod_modes=0,
                                             crank_torque="input"), 6.25e-5, SC, SC_STEP, n, "crank_torque", law)
    ratio, true = _ratio(y, e, reference)
    assert 1 / 3 < ratio < 3, (ratio, true, e[-1])
    assert not [w for w in warnings if PASSED in w[2]]      # below the default accuracy, 0.03


SU_HELD_OUT = {"slower speed (omega_s = 4 rad/s)": dict(omega_s=4.0),
               "higher speed (omega_s = 8 rad/s)": dict(omega_s=8.0), "faster spin-up (T_s = 5 s)": dict(T_s=5.0)}
MISSES = pytest.mark.xfail(strict=True, reason="the estimate misses here: the default configuration's error on "
                           "a faster spin-up is several times its nominal run's, which the calibration assumes")


@pytest.mark.parametrize("case", [pytest.param(c, marks=MISSES) if "T_s" in c else c for c in sorted(SU_HELD_OUT)])
def test_spin_up_estimate_within_3x_of_the_true_error(fmus, case):
    """SpinUp at its default accuracy on spin-ups it was not calibrated on; the faster spin-up is an
    expected failure (docs/studies/error-estimate.md lists every held-out load)."""
    params, n = SU_HELD_OUT[case], 3000
    y, e, _ = _fmu_run(fmus[1]["SpinUp"], SU, SU_STEP, n, params=params)
    reference = _held_reference(spin_up("simo", "D", elements=16, modes=0, **params), 1e-3, SU, SU_STEP, n)
    ratio, true = _ratio(y, e, reference)
    assert 1 / 3 < ratio < 3, (ratio, true, e[-1])


def test_the_warning_is_logged_once_when_the_estimate_passes_the_accuracy(fmus):
    """A coarse explicit configuration (one rod element, 4 ms steps) cannot meet accuracy = 0.002: one warning,
    through the FMI logger with the warning status."""
    params = dict(model="B", rod_elements=1, crank_elements=1, h_max=4e-3, accuracy=0.002)
    law = drives.crank_torque_law()
    y, e, warnings = _fmu_run(fmus[1]["SliderCrank"], SC, SC_STEP, 500, params=params, name="crank_torque",
                              law=law)
    passed = [w for w in warnings if PASSED in w[2]]
    assert e[-1] > 0.002
    assert len(passed) == 1 and passed[0][1] == "logStatusWarning", warnings


def test_no_warning_when_the_estimate_stays_below_the_accuracy(fmus):
    y, e, warnings = _fmu_run(fmus[1]["SpinUp"], SU, SU_STEP, 1500)
    assert 0.0 < e[-1] < 0.03 and not [w for w in warnings if PASSED in w[2]]


def test_an_fmu_state_restores_the_estimate(fmus):
    """get/set and serialize/deserialize: the estimate continues from the restored state as it did the first
    time, bit for bit."""
    inst = Instance(fmus[1]["SliderCrank"])
    try:
        law = drives.crank_torque_law(0.03)

        def run(k0, k1):
            for k in range(k0, k1):
                inst.set(crank_torque=float(law(k * SC_STEP)))
                inst.step(SC_STEP)
            return inst.get([SC + "_error_estimate"])[0]

        run(0, 200)
        state = inst.fmu.getFMUstate()
        data = inst.fmu.serializeFMUstate(state)
        at, later = inst.get([SC + "_error_estimate"])[0], run(200, 400)
        assert later != at and at > 0.0
        inst.fmu.setFMUstate(state)
        inst.t = 200 * SC_STEP
        assert inst.get([SC + "_error_estimate"])[0] == at
        assert run(200, 400) == later
        inst.fmu.setFMUstate(inst.fmu.deSerializeFMUstate(data))
        inst.t = 200 * SC_STEP
        assert inst.get([SC + "_error_estimate"])[0] == at
        inst.fmu.freeFMUstate(state)
    finally:
        inst.close()


HOLDING = "holding the inputs"


def _sine_torque(hz):
    w = 2 * math.pi * hz
    return lambda t: 0.01 * math.sin(w * t)


def test_holding_a_fast_input_is_warned_once_and_a_slow_one_not(fmus):
    """The held input's cost (half the output's change over a step once the input changes step after step)
    passes accuracy = 0.03 for an 8 Hz torque held over 10 ms steps, not for a 2 Hz torque over 1.6 ms."""
    path = fmus[1]["SliderCrank"]
    inst = Instance(path)
    try:
        for k in range(160):
            inst.set(crank_torque=_sine_torque(8.0)(k * 1e-2))
            inst.step(1e-2)
        fast = [(s, c) for s, c, m in inst.messages if HOLDING in m]
    finally:
        inst.close()
    _, _, slow = _fmu_run(path, SC, SC_STEP, 1000, name="crank_torque", law=_sine_torque(2.0))
    assert fast == [(FMI_WARNING, "logStatusWarning")]
    assert not [w for w in slow if HOLDING in w[2]]


def test_the_c_core_reads_the_warning_slot_of_this_abi():
    """fmu_src/c/native.h's ABI version and warning slot are the library's (ancf_model.native.abi)."""
    import re
    from pathlib import Path
    from ancf_model.native import abi
    text = (Path(__file__).resolve().parents[2] / "fmu_src" / "c" / "native.h").read_text()
    assert int(re.search(r"#define NATIVE_ABI_VERSION (\d+)", text).group(1)) == abi.ABI_VERSION
    assert int(re.search(r"#define INFO_WARNING (\d+)", text).group(1)) == abi.INFO_WARNING


def test_the_light_flavour_gives_the_same_estimate(fmus, light_fmus):
    """A changed parameter (T_s) makes the builder run: the frozen one and the light flavour's python3 build
    the same model with the same estimate."""
    runs = [_fmu_run(built[1]["SpinUp"], SU, SU_STEP, 300, params=dict(T_s=5.0)) for built in (fmus, light_fmus)]
    assert runs[0][1][-1] > 0.0 and np.array_equal(runs[0][1], runs[1][1])
