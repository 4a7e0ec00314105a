"""The FMI 3.0 FMUs give the FMI 2.0 FMUs' numbers: the same core and native model behind another layer. Both
run through fmpy.simulate_fmu, SliderCrank driven by the paper's torque law (held over each step in both:
FMI 3.0 has no input derivatives), SpinUp by its built-in Eq. 56 profile; every output agrees within 1e-12
relative to its peak, and the runs are not trivial (the deflections move)."""
import numpy as np
import pytest
from fmpy import simulate_fmu

from fmi3_support import torque_input
from fmu_support import SC_OUT, SU_OUT

RUNS = {"SliderCrank": (0.3, SC_OUT), "SpinUp": (0.5, SU_OUT)}


@pytest.mark.parametrize("name", sorted(RUNS))
def test_fmi3_equals_fmi2_through_simulate_fmu(fmus3, name):
    stop, outputs = RUNS[name]
    inp = torque_input(stop) if name == "SliderCrank" else None
    res = [simulate_fmu(str(paths[name]), stop_time=stop, input=inp, output=list(outputs))
           for paths in fmus3]
    assert np.array_equal(res[0]["time"], res[1]["time"]) and res[0]["time"][-1] == pytest.approx(stop)
    for out in outputs:
        peak = np.max(np.abs(res[0][out]))
        assert peak > 0, out
        assert np.max(np.abs(res[1][out] - res[0][out])) <= 1e-12 * peak, out
    deflection = res[0][outputs[0]]
    assert np.ptp(deflection) > 0.1 * np.max(np.abs(deflection))
