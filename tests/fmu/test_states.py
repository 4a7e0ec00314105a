"""FMU states: get, set and serialize restore a run bit-identically (in the same and in a fresh instance,
with an input derivative); a reused handle serializes its own state; crafted bytes are refused before they
touch the instance; the states a host still holds are freed with the instance."""
import ctypes
import pickle
import struct

import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import fmi2FMUstate, fmi2LastSuccessfulTime  # noqa: E402

from fmu_support import FMI_ERROR, FMI_OK, SC_OUT, SU_OUT, Instance, torque  # noqa: E402


STATE_CASES = {
    # FMU: (parameters, input, held-input law, outputs, communication step)
    "SliderCrank": ({}, "crank_torque", lambda t: torque(t) + 0.002, SC_OUT, 1e-3),
    "SpinUp": ({"drive": "torque", "hub_inertia": 40.0}, "hub_torque", lambda t: 5.0 + 20.0 * t, SU_OUT, 1e-2),
}


@pytest.mark.parametrize("name", list(STATE_CASES))
def test_fmu_state_get_set_and_serialize(fmus, name):
    _, paths = fmus
    params, inp, law, outs, h = STATE_CASES[name]
    a = Instance(paths[name], name="a", params=params)
    b = None

    def run_with_derivative(inst):
        rows = []
        for _ in range(10):
            inst.step(h)
            rows.append(inst.get(outs + (inp,)))
        return rows

    try:
        for _ in range(10):
            a.set(**{inp: law(a.t)})
            a.step(h)
        # an input derivative is part of the state: set one, and keep it over the next steps
        a.set(**{inp: law(a.t)})
        a.fmu.setRealInputDerivatives([a.vr[inp]], [1], [0.3])
        state = a.fmu.getFMUstate()
        blob = a.fmu.serializeFMUstate(state)
        t_saved = a.t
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


def test_serialize_after_reuse_of_the_handle(fmus):
    """One handle, overwritten by fmi2GetFMUstate at each of 100 steps and serialized each time: every
    serialized state restores to its own time and continues bit-identically to the run it was taken from."""
    _, paths = fmus
    inst = Instance(paths["SliderCrank"], logging_on=False)
    state = fmi2FMUstate()
    blobs, rows = [], []
    try:
        for k in range(101):
            inst.set(crank_torque=torque(inst.t) * 3)
            inst.step(1e-3)
            rows.append(inst.get(SC_OUT))
            inst.fmu.fmi2GetFMUstate(inst.fmu.component, ctypes.byref(state))       # into the same handle
            blobs.append((inst.t, inst.fmu.serializeFMUstate(state)))
        assert len({b for _, b in blobs}) == len(blobs)
        for k, (t, blob) in enumerate(blobs[:-1]):
            restored = inst.fmu.deSerializeFMUstate(blob)
            inst.fmu.setFMUstate(restored)
            inst.fmu.freeFMUstate(restored)
            assert inst.fmu.getRealStatus(fmi2LastSuccessfulTime) == t
            assert inst.get(SC_OUT) == rows[k]
            inst.t = t
            inst.set(crank_torque=torque(t) * 3)
            inst.step(1e-3)
            assert inst.get(SC_OUT) == rows[k + 1], k
    finally:
        inst.fmu.freeFMUstate(state)
        inst.close()


def _patched(blob, offset, data):
    return blob[:offset] + data + blob[offset + len(data):]


def _crafted_states(a_blob, other_fmu_blob, other_params_blob, marker):
    """name -> bytes that are no state of instance a (the words its error names)"""
    name_len = struct.unpack_from("<I", a_blob, 24)[0]
    guid_at = 24 + 4 + name_len + 4                      # the GUID string's first byte
    guid = a_blob[guid_at:guid_at + 3]
    other_guid = bytes([guid[0], guid[1], (guid[2] + 1) % 128 or 49])
    guid_len = struct.unpack_from("<I", a_blob, guid_at - 4)[0]
    n_s, n_si = struct.unpack_from("<QQ", a_blob, guid_at + guid_len + 16)      # after the digest and the counts

    class Payload:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    return {
        "truncated": (a_blob[:len(a_blob) // 2], ["says it has", "truncated"]),
        "random bytes": (bytes(range(256)) * 4, ["not a serialized state"]),
        "a pickle": (pickle.dumps(Payload()), ["not a serialized state"]),
        "empty": (b"", ["not a serialized state"]),
        "another FMU's": (other_fmu_blob, ["belongs to FMU SpinUp"]),
        "another GUID": (_patched(a_blob, guid_at, other_guid), ["another build"]),
        "other fixed parameters": (other_params_blob, ["other fixed parameter values"]),
        "a future version": (_patched(a_blob, 8, struct.pack("<I", 2)), ["version 2", "reads version 1"]),
        "a NaN in the model state": (_patched(a_blob, len(a_blob) - 8 * (n_s + n_si), struct.pack("<d", float("nan"))),
                                     ["not finite"]),
        "one byte more": (a_blob + b"\0", ["says it has"]),
    }


def test_crafted_states_are_refused_and_change_nothing(fmus, tmp_path):
    """Truncated, random, a pickle (whose unpickling would create a file), another FMU's, another GUID,
    other fixed parameters, a future format version, a non-finite number: each is fmi2Error with a logged
    reason, the instance keeps its outputs and time, and nothing runs (the file is never created)."""
    _, paths = fmus
    a = Instance(paths["SliderCrank"], logging_on=False)
    b = Instance(paths["SpinUp"], logging_on=False)
    c = Instance(paths["SliderCrank"], logging_on=False, params={"E_rod": 1e8})
    marker = tmp_path / "executed"
    try:
        for inst in (a, c):
            inst.set(crank_torque=0.01)
            inst.step(1e-3)
        b.step(1e-2)
        blobs = [i.fmu.serializeFMUstate(i.fmu.getFMUstate()) for i in (a, b, c)]
        cases = _crafted_states(blobs[0], blobs[1], blobs[2], marker)
        before = (a.get(SC_OUT), a.fmu.getRealStatus(fmi2LastSuccessfulTime))
        for case, (data, words) in cases.items():
            a.messages.clear()
            with pytest.raises(FMICallException) as exc:
                a.fmu.deSerializeFMUstate(data)
            assert exc.value.status == FMI_ERROR, case
            text = " ".join(a.errors())
            assert "fmi2DeSerializeFMUstate" in text and "nothing was changed" in text, (case, text)
            assert all(w in text for w in words), (case, words, text)
            assert (a.get(SC_OUT), a.fmu.getRealStatus(fmi2LastSuccessfulTime)) == before, case
        assert not marker.exists()
        restored = a.fmu.deSerializeFMUstate(blobs[0])               # the instance still takes its own
        a.fmu.setFMUstate(restored)
        a.step(1e-3)
    finally:
        for inst in (a, b, c):
            inst.close()


def test_foreign_handles_are_refused(fmus):
    _, paths = fmus
    a = Instance(paths["SliderCrank"], logging_on=False)
    b = Instance(paths["SliderCrank"], name="b", logging_on=False)
    try:
        with pytest.raises(FMICallException) as exc:
            a.fmu.setFMUstate(fmi2FMUstate(12345))              # a pointer the FMU never handed out
        assert exc.value.status == FMI_ERROR and "not an FMU state of this instance" in a.errors()[-1]
        other = b.fmu.getFMUstate()                              # another instance's handle
        with pytest.raises(FMICallException):
            a.fmu.setFMUstate(other)
        with pytest.raises(FMICallException):
            a.fmu.freeFMUstate(other)
        a.step(1e-3)
    finally:
        a.close()
        b.close()


def test_states_still_held_are_freed_with_the_instance(fmus):
    """States the host never frees go with fmi2FreeInstance (the instance counts them in a debug message;
    valgrind's leak check over the C host, test_c_binary, sees none lost)."""
    _, paths = fmus
    inst = Instance(paths["SliderCrank"], logging_on=True)
    inst.step(1e-3)
    held = [inst.fmu.getFMUstate() for _ in range(3)]
    inst.fmu.deSerializeFMUstate(inst.fmu.serializeFMUstate(held[0]))
    inst.fmu.freeFMUstate(held[1])
    inst.close()
    freed = [m for s, _, m in inst.messages if s == FMI_OK and "freed" in m]
    assert freed == ["freed 3 FMU states the host still held"], inst.messages[-3:]
