"""The FMI 3.0 FMUs' error estimate: the FMI 2.0 FMUs' numbers, and the same warning once through the FMI 3.0
logger when it passes the stated accuracy."""
from fmi3_support import Instance3
from fmu_support import FMI_WARNING, Instance
from ancf_model import drives

OUT = "rod_midpoint_deflection_error_estimate"
PASSED = "passed the stated accuracy"


def test_fmi3_estimate_equals_fmi2_and_warns_once(fmus3):
    """A coarse explicit configuration (one rod element, 4 ms steps) cannot meet accuracy = 0.002: one
    warning through the FMI 3.0 logger, and the estimates of both layers agree."""
    law, step, n = drives.crank_torque_law(), 1.6e-3, 400
    params = dict(model="B", rod_elements=1, crank_elements=1, h_max=4e-3, accuracy=0.002)
    fmi2 = Instance(fmus3[0]["SliderCrank"], params=params)
    fmi3 = Instance3(fmus3[1]["SliderCrank"], init=False, logging_on=True)
    fmi3.fmu.enterInitializationMode(startTime=0.0)
    for name, value in params.items():
        setter = {str: fmi3.fmu.setString, int: fmi3.fmu.setInt32, float: fmi3.fmu.setFloat64}[type(value)]
        setter([fmi3.vr[name]], [value])
    fmi3.fmu.exitInitializationMode()
    try:
        for k in range(n):
            for inst in (fmi2, fmi3):
                inst.set(crank_torque=float(law(k * step)))
                inst.step(step)
            assert fmi3.get([OUT])[0] == fmi2.get([OUT])[0]
        warned = [(s, c) for s, c, m in fmi3.messages if PASSED in m]
        assert fmi3.get([OUT])[0] > 0.002 and warned == [(FMI_WARNING, "logStatusWarning")]
        assert len([m for s, c, m in fmi2.messages if PASSED in m]) == 1
    finally:
        fmi2.close()
        fmi3.close()
