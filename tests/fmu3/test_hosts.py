"""The FMI 3.0 FMUs in hosts other than fmpy's Python API: the FMI 3.0 C host (tests/c_host/fmi3_host.c,
dlopen, no Python in its process nor in its environment) runs both FMUs with their shape arrays and a
serialized-state round trip into a second instance (bit-identical); ``fmpy simulate`` on the command line
runs both as the README shows, the array as one column of space-separated values."""
import csv
import subprocess

import numpy as np
import pytest
from fmpy import read_model_description

from fmi3_support import SHAPE, torque
from fmu_support import fmpy_command, scrubbed_env, unzipped

#: name: (input name and value or None, the scalar that is the shape's middle element)
RUNS = {"SliderCrank": (("crank_torque", 0.01), "rod_midpoint_deflection"),
        "SpinUp": (None, "midpoint_transverse_deflection")}


@pytest.mark.parametrize("name", sorted(RUNS))
def test_c_host_runs_the_fmu_without_python(fmus3, fmi3_host, name):
    path = fmus3[1][name]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = unzipped(path)
    given, middle = RUNS[name]
    args = [str(fmi3_host), str(unzip / "binaries" / "x86_64-linux" / f"{name}.so"), md.guid,
            str(unzip / "resources") + "/", "0.2", "0.004"]
    if given:
        args.append(f"I{vr[given[0]]}={given[1]!r}")
    args += [f"O{vr[middle]}:1", f"O{vr[SHAPE[name]]}:11", "R0.1"]
    proc = subprocess.run(args, capture_output=True, text=True, env=scrubbed_env(), timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = proc.stdout.splitlines()
    assert lines[-1].startswith("roundtrip: identical"), lines[-1]
    rows = np.array([[float(x) for x in line.split()] for line in lines[:-1]])
    assert rows.shape == (50, 1 + 1 + 11) and rows[-1, 0] == pytest.approx(0.2)
    assert np.array_equal(rows[:, 1], rows[:, 1 + 1 + 5]) and np.max(np.abs(rows[:, 1])) > 0


@pytest.mark.parametrize("name", sorted(RUNS))
def test_fmpy_simulate_command_line(fmus3, tmp_path, name):
    given, middle = RUNS[name]
    cmd = fmpy_command() + ["simulate", str(fmus3[1][name]), "--stop-time", "0.2", "--output-file",
                            str(tmp_path / "out.csv"), "--output-variables", middle, SHAPE[name]]
    if given:
        (tmp_path / "in.csv").write_text("time,crank_torque\n" + "".join(
            f"{float(t)!r},{float(torque(t))!r}\n" for t in np.linspace(0.0, 0.2, 201)))
        cmd += ["--input-file", str(tmp_path / "in.csv")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    with open(tmp_path / "out.csv") as f:
        rows = list(csv.DictReader(f))
    assert float(rows[-1]["time"]) == pytest.approx(0.2)
    shape = np.array([[float(x) for x in row[SHAPE[name]].split()] for row in rows])
    assert shape.shape == (len(rows), 11)
    mid = np.array([float(row[middle]) for row in rows])
    assert np.max(np.abs(mid)) > 0 and np.allclose(shape[:, 5], mid, rtol=1e-12, atol=0)
