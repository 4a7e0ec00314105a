"""fmi2Instantiate and the FMU's resources: a wrong GUID, a missing or corrupt model table, a corrupt
prebuilt plan: NULL or fmi2Error with a message that names the file and what is wrong, never a crash; in a
Python host and in a C host."""
import shutil
import subprocess
from pathlib import Path

import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE  # noqa: E402

from fmu_support import FMI_ERROR, SC_OUT, Instance, c_host_args, fresh_instance_works, scrubbed_env  # noqa: E402
from fmu_src.runtime.plan_format import Template, decode, encode  # noqa: E402


def _instantiate_messages(fmu_path, unzip, guid=None):
    md = read_model_description(str(fmu_path))
    messages = []
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda e, i, s, c, m: messages.append((s, c.decode(), m.decode())))
    fmu = FMU2Slave(guid=guid or md.guid, unzipDirectory=str(unzip), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bad")
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(callbacks=cb, loggingOn=False)
    fmu.freeLibrary()
    return messages


def _copy(fmu_path, dest):
    return Path(extract(str(fmu_path), unzipdir=str(dest)))


def test_instantiate_fails_with_a_message_in_a_python_host(fmus, tmp_path):
    _, paths = fmus
    path = paths["SliderCrank"]
    msgs = _instantiate_messages(path, _copy(path, tmp_path / "g"), guid="{not-the-guid}")
    assert msgs[0][0] == FMI_ERROR and "GUID {not-the-guid} does not match" in msgs[0][2]
    unzip = _copy(path, tmp_path / "m")
    (unzip / "resources" / "model.bin").unlink()
    msgs = _instantiate_messages(path, unzip)
    assert "model.bin" in msgs[0][2] and "No such file" in msgs[0][2]
    unzip = _copy(path, tmp_path / "c")
    table = unzip / "resources" / "model.bin"
    table.write_bytes(table.read_bytes()[:100])
    msgs = _instantiate_messages(path, unzip)
    assert "model.bin" in msgs[0][2] and "truncated or corrupt" in msgs[0][2], msgs
    assert fresh_instance_works(path, "SliderCrank")


def test_a_corrupt_prebuilt_plan_is_an_error_with_its_reason(fmus, tmp_path):
    """resources/plan.bin truncated, with a flipped byte, replaced by another FMU's, or with a message template
    that would read past its arguments (%s, %n): fmi2Error at the end of initialization naming the file and
    the reason, never a crash."""
    dest, paths = fmus
    path = paths["SliderCrank"]
    good = (_copy(path, tmp_path / "ok") / "resources" / "plan.bin").read_bytes()
    other = (_copy(paths["SpinUp"], tmp_path / "su") / "resources" / "plan.bin").read_bytes()
    flipped = bytearray(good)
    flipped[len(good) // 2] ^= 0x40
    plan = decode(good)
    plan.templates = list(plan.templates) + [Template(999, "reads %s from the stack %n", (0, 1))]
    cases = {"truncated": (good[:len(good) // 3], "truncated or corrupt"),
             "a flipped byte": (bytes(flipped), "corrupt"),
             "another FMU's": (other, "value reference"),
             "a template with %s and %n (well formed otherwise)": (encode(plan), "tag 10")}
    for k, (case, (data, words)) in enumerate(cases.items()):
        unzip = _copy(path, tmp_path / f"case{k}")
        (unzip / "resources" / "plan.bin").write_bytes(data)
        inst = Instance(path, unzip=unzip, init=False, logging_on=False)
        try:
            with pytest.raises(FMICallException) as exc:
                inst.initialize({})
            assert exc.value.status == FMI_ERROR
            text = " ".join(inst.errors())
            assert "plan.bin" in text and words in text, (case, text)
        finally:
            inst.fmu.freeInstance()


def test_instantiate_fails_with_a_message_in_a_c_host(fmus, c_host, tmp_path):
    _, paths = fmus
    path = paths["SliderCrank"]
    unzip = _copy(path, tmp_path / "cfg")
    shutil.rmtree(unzip / "resources")
    cmd = [str(c_host), "0.001", "0.001"] + c_host_args(path, "crank_torque", 0.0, SC_OUT, unzip=unzip)
    proc = subprocess.run(cmd, capture_output=True, text=True, env=scrubbed_env(), timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert "fmi2Instantiate failed" in proc.stderr and "model.bin" in proc.stderr, proc.stderr
