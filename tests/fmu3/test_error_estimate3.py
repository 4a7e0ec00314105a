"""The FMI 3.0 FMUs' error estimate: the FMI 2.0 FMUs' numbers, and the same warning once through the FMI 3.0
logger when it passes the stated accuracy."""
from fmi3_support import Instance3
from fmu_support import FMI_WARNING, Instance
from ancf_model import drives

OUT = "rod_midpoint_deflection_error_estimate"
PASSED = "passed the stated accuracy"


def test_fmi3_estimate_equals_fmi2_and_warns_once(fmus3):
    """SliderCrank with 8 ms internal steps (no measured configuration: the phase term alone) under three
    times the paper's torque passes accuracy = 0.03: one warning, and the estimates of both layers agree."""
    law, step, n = drives.crank_torque_law(0.03), 1.6e-3, 400
    fmi2 = Instance(fmus3[0]["SliderCrank"], params=dict(h_max=8e-3))
    fmi3 = Instance3(fmus3[1]["SliderCrank"], init=False, logging_on=True)
    fmi3.fmu.enterInitializationMode(startTime=0.0)
    fmi3.set(h_max=8e-3)
    fmi3.fmu.exitInitializationMode()
    try:
        for k in range(n):
            for inst in (fmi2, fmi3):
                inst.set(crank_torque=float(law(k * step)))
                inst.step(step)
            assert fmi3.get([OUT])[0] == fmi2.get([OUT])[0]
        warned = [(s, c) for s, c, m in fmi3.messages if PASSED in m]
        assert fmi3.get([OUT])[0] > 0.03 and warned == [(FMI_WARNING, "logStatusWarning")]
        assert len([m for s, c, m in fmi2.messages if PASSED in m]) == 1
    finally:
        fmi2.close()
        fmi3.close()
