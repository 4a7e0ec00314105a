"""The deflected shape as an FMI 3.0 array output: its elements sample the library's shape at n_points points
along the body, so they equal the scalar outputs at the same points (SliderCrank: the rod's chord passes
through its pins, its middle is rod_midpoint_deflection; SpinUp: 0 at the clamp, the tip and the midpoint
deflections), and n_points set in configuration mode changes the array's size."""
import numpy as np
import pytest
from fmpy import simulate_fmu

from fmi3_support import ERROR, SHAPE, Instance3, status_of, torque, torque_input

#: name: (the scalar output at the middle, at the end; what the first element is)
SAMPLES = {"SliderCrank": ("rod_midpoint_deflection", None), "SpinUp": ("midpoint_transverse_deflection",
                                                                       "tip_transverse_deflection")}


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_default_shape_samples_the_scalar_outputs(fmus3, name):
    middle, tip = SAMPLES[name]
    stop = 0.3 if name == "SliderCrank" else 0.5
    inp = torque_input(stop) if name == "SliderCrank" else None
    res = simulate_fmu(str(fmus3[1][name]), stop_time=stop, input=inp,
                       output=[SHAPE[name], middle] + ([tip] if tip else []))
    shape = res[SHAPE[name]]
    assert shape.shape == (len(res), 11)
    peak = np.max(np.abs(shape))
    assert peak > 0
    assert np.array_equal(shape[:, 5], res[middle])
    assert np.all(np.abs(shape[:, 0]) <= 1e-15 * peak)                  # the crank pin / the clamp
    if tip:
        assert np.array_equal(shape[:, -1], res[tip])
    else:
        assert np.all(np.abs(shape[:, -1]) <= 1e-15 * peak)             # the slider pin
    interior = np.abs(shape[-1, 1:-1])
    assert np.all(interior > 0) and len(np.unique(interior)) > 3


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_two_points_are_the_joints_and_the_size_follows_n_points(fmus3, name):
    inst = Instance3(fmus3[1][name], n_points=2, logging_on=False)
    try:
        for _ in range(20):
            if name == "SliderCrank":
                inst.set(crank_torque=torque(inst.t))
            inst.step(5e-3)
        shape = inst.shape(name)
        middle, tip = SAMPLES[name]
        scalars = inst.get([middle] + ([tip] if tip else []))
        assert shape.shape == (2,) and np.max(np.abs(scalars)) > 0
        assert np.abs(shape[0]) <= 1e-15 * np.max(np.abs(scalars))
        if tip:
            assert shape[1] == scalars[1]
        else:
            assert np.abs(shape[1]) <= 1e-15 * np.max(np.abs(scalars))
        # the old size is refused: an FMI 3.0 error, logged, the instance terminated
        assert status_of(inst.fmu.getFloat64, [inst.vr[SHAPE[name]]], 11) == ERROR
        assert any("nValues = 11" in m and "2 elements" in m for m in inst.errors())
    finally:
        inst.close()
