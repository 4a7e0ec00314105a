"""FMU states of the FMI 3.0 FMUs, in the core's code-free serialized format: a state taken and serialized
mid-run, deserialized into a second instance, continues bit-identically (the shape array included); bytes of
another FMU or cut short are refused with fmi3Error before anything changes in the receiving instance."""
import numpy as np
import pytest

from fmi3_support import ERROR, SHAPE, Instance3, status_of, torque

OUTPUTS = {"SliderCrank": ["crank_angle", "rod_midpoint_deflection"], "SpinUp": ["tip_transverse_deflection"]}


def _run(inst, name, steps, h=4e-3):
    rows = []
    for _ in range(steps):
        if name == "SliderCrank":
            inst.set(crank_torque=torque(inst.t))
        inst.step(h)
        rows.append(np.concatenate([inst.get(OUTPUTS[name]), inst.shape(name)]))
    return np.array(rows)


@pytest.mark.parametrize("name", sorted(OUTPUTS))
def test_serialized_state_continues_bit_identically_in_another_instance(fmus3, name):
    a, b = Instance3(fmus3[1][name], name="a"), Instance3(fmus3[1][name], name="b")
    try:
        _run(a, name, 25)
        state = a.fmu.getFMUState()
        data = a.fmu.serializeFMUState(state)
        a.fmu.freeFMUState(state)
        t_saved = a.t
        ref = _run(a, name, 25)
        restored = b.fmu.deserializeFMUState(data)
        b.fmu.setFMUState(restored)
        b.fmu.freeFMUState(restored)
        b.t = t_saved
        assert b.get(["time"]) == [t_saved]
        got = _run(b, name, 25)
        assert got.tobytes() == ref.tobytes()
        assert np.max(np.abs(ref[:, len(OUTPUTS[name]):])) > 0
    finally:
        a.close()
        b.close()


def test_foreign_or_truncated_bytes_are_refused(fmus3):
    spin, slider = Instance3(fmus3[1]["SpinUp"]), Instance3(fmus3[1]["SliderCrank"])
    try:
        state = spin.fmu.getFMUState()
        foreign = spin.fmu.serializeFMUState(state)
        spin.fmu.freeFMUState(state)
        state = slider.fmu.getFMUState()
        own = slider.fmu.serializeFMUState(state)
        slider.fmu.freeFMUState(state)
        slider.set(crank_torque=torque(0.1))
        slider.step(4e-3)
        before = slider.get(["time", "crank_angle"]) + list(slider.shape("SliderCrank"))
        assert status_of(slider.fmu.deserializeFMUState, foreign) == ERROR
        assert "SpinUp" in slider.errors()[-1]
        assert slider.get(["time", "crank_angle"]) + list(slider.shape("SliderCrank")) == before
        assert status_of(slider.fmu.reset) == 0
        assert status_of(slider.fmu.deserializeFMUState, own[:-8]) == ERROR
        assert len(slider.errors()) == 2
    finally:
        spin.close()
        slider.close()
