"""FMU states: get, set and serialize restore a run bit-identically (in the same and in a fresh instance,
with an input derivative); a foreign state or pointer is an error."""
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402

from fmu_support import FMI_ERROR, SC_OUT, SU_OUT, Instance, torque  # noqa: E402


STATE_CASES = {
    # FMU: (parameters, input, held-input law, outputs, communication step)
    "SliderCrank": ({}, "crank_torque", lambda t: torque(t) + 0.002, SC_OUT, 1e-3),
    # the speed drive carries its own state (angle at the interval start, held speed)
    "SpinUp": ({"drive": "speed", "elements": 1, "modes": 1}, "hub_speed_command", lambda t: 0.5 + 2.0 * t,
               SU_OUT, 1e-2),
}


@pytest.mark.parametrize("name", list(STATE_CASES))
def test_fmu_state_get_set_and_serialize(fmus, name):
    _, paths = fmus
    params, inp, law, outs, h = STATE_CASES[name]
    a = Instance(paths[name], name="a", params=params)
    b = None

    def run_on(inst):
        rows = []
        for _ in range(10):
            inst.set(**{inp: law(inst.t)})
            inst.step(h)
            rows.append(inst.get(outs))
        return rows

    try:
        run_on(a)
        # an input derivative is part of the state: set one, and keep it over the next steps
        a.set(**{inp: law(a.t)})
        a.fmu.setRealInputDerivatives([a.vr[inp]], [1], [0.3])
        state = a.fmu.getFMUstate()
        blob = a.fmu.serializeFMUstate(state)
        t_saved = a.t

        def run_with_derivative(inst):
            rows = []
            for _ in range(10):
                inst.step(h)
                rows.append(inst.get(outs + (inp,)))
            return rows

        first = run_with_derivative(a)
        a.fmu.setFMUstate(state)
        a.t = t_saved
        assert run_with_derivative(a) == first                     # bit-identical
        a.fmu.freeFMUstate(state)

        b = Instance(paths[name], name="b", params=params)        # fresh instance
        restored = b.fmu.deSerializeFMUstate(blob)
        b.fmu.setFMUstate(restored)
        b.fmu.freeFMUstate(restored)
        b.t = t_saved
        assert run_with_derivative(b) == first
        assert first[-1][-1] == pytest.approx(law(t_saved) + 0.3 * 10 * h)   # the input followed its line
    finally:
        a.close()
        if b is not None:
            b.close()


def test_fmu_state_errors(fmus):
    _, paths = fmus
    a = Instance(paths["SliderCrank"], logging_on=False)
    b = Instance(paths["SpinUp"], logging_on=False)
    try:
        blob = b.fmu.serializeFMUstate(b.fmu.getFMUstate())
        with pytest.raises(FMICallException) as exc:
            a.fmu.deSerializeFMUstate(blob)                      # a state of the other FMU
        assert exc.value.status == FMI_ERROR and "SpinUp" in " ".join(a.errors())
        with pytest.raises(FMICallException) as exc:
            a.fmu.deSerializeFMUstate(b"not a state")
        assert exc.value.status == FMI_ERROR
        from fmpy.fmi2 import fmi2FMUstate
        with pytest.raises(FMICallException) as exc:
            a.fmu.setFMUstate(fmi2FMUstate(12345))              # a pointer the FMU never handed out
        assert exc.value.status == FMI_ERROR and "not an FMU state" in a.errors()[-1]
        a.step(1e-3)
    finally:
        a.close()
        b.close()
