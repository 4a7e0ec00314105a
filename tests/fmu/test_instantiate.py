"""fmi2Instantiate failures (wrong Python, wrong GUID, no configuration, no libpython) return NULL with a
message that says what to do, in a Python host and in a C host."""
import subprocess
import sys
from pathlib import Path

import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

from fmu_support import (FMI_ERROR, SC_OUT, Instance, c_host_args, fresh_instance_works, scrubbed_env,  # noqa: E402
                         unzipped)
from fmu_src.packaging.python_config import CONFIG_FILE, ENV_PYTHON  # noqa: E402


def _copy_with_config(fmu_path, dest, **changes):
    """An unzipped copy of the FMU with entries of resources/fmu_python.cfg replaced."""
    unzip = Path(extract(str(fmu_path), unzipdir=str(dest)))
    cfg = unzip / "resources" / CONFIG_FILE
    lines = []
    for line in cfg.read_text().splitlines():
        key = line.split("=", 1)[0]
        lines.append(f"{key}={changes[key]}" if key in changes and "=" in line else line)
    cfg.write_text("\n".join(lines) + "\n")
    return unzip


def _instantiate_messages(fmu_path, unzip, guid=None):
    md = read_model_description(str(fmu_path))
    inst = Instance.__new__(Instance)
    inst.messages = []
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(inst._log)
    fmu = FMU2Slave(guid=guid or md.guid, unzipDirectory=str(unzip), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bad")
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(callbacks=cb, loggingOn=False)
    fmu.freeLibrary()
    return inst.messages


def test_instantiate_fails_with_a_message_in_a_python_host(fmus, tmp_path):
    _, paths = fmus
    path = paths["SliderCrank"]
    msgs = _instantiate_messages(path, _copy_with_config(path, tmp_path / "v", version="3.99"))
    assert msgs and msgs[0][0] == FMI_ERROR
    assert "built for Python 3.99" in msgs[0][2] and f"{sys.version_info[0]}.{sys.version_info[1]}" in msgs[0][2]
    msgs = _instantiate_messages(path, unzipped(path), guid="{not-the-guid}")
    assert "GUID {not-the-guid} does not match" in msgs[0][2]
    unzip = _copy_with_config(path, tmp_path / "s")
    (unzip / "resources" / CONFIG_FILE).unlink()
    msgs = _instantiate_messages(path, unzip)
    assert "fmu_python.cfg" in msgs[0][2]
    assert fresh_instance_works(path, "SliderCrank")


def test_instantiate_fails_with_a_message_when_python_is_missing(fmus, c_host, tmp_path):
    """A C tool, and the recorded libpython is gone (or the variable names a missing one): fmi2Instantiate
    returns NULL and the message names the path it tried and the variable to set."""
    _, paths = fmus
    path = paths["SliderCrank"]
    missing = "/nonexistent/lib/libpython3.11.so.1.0"
    cases = [(_copy_with_config(path, tmp_path / "cfg", libpython=missing), {}),
             (unzipped(path), {ENV_PYTHON: missing})]
    for unzip, env in cases:
        cmd = [str(c_host), "0.001", "0.001"] + c_host_args(path, "crank_torque", 0.0, SC_OUT, unzip=unzip)
        proc = subprocess.run(cmd, capture_output=True, text=True, env=scrubbed_env(**env), timeout=60)
        assert proc.returncode == 2, proc.stderr
        assert "fmi2Instantiate failed" in proc.stderr
        assert missing in proc.stderr and ENV_PYTHON in proc.stderr, proc.stderr
