"""The FMU's memory at a fine mesh: SliderCrank (model D) with 2048 rod elements, built by the FMU's own
builder and stepped through fmpy, in a process of its own that imports fmpy only (no numba: the FMU steps
its ahead-of-time kernels), so that its peak is the FMU's. The host's peak is Linux's VmHWM, which starts
afresh at exec: getrusage's ru_maxrss would keep the peak of the forked test process (about 1 GB in a
suite that compiled the kernels)."""
import json
import math
import subprocess
import sys

_RUN = r"""
import json, resource, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path, elements, steps = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
md = read_model_description(path)
vr = {v.name: v.valueReference for v in md.modelVariables}
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="memory")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.setString([vr["model"]], ["D"])
fmu.setInteger([vr["rod_elements"]], [elements])
fmu.exitInitializationMode()
fmu.setReal([vr["crank_torque"]], [0.01])
for k in range(steps):
    fmu.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
y = fmu.getReal([vr["rod_midpoint_deflection"]])[0]
fmu.terminate()
fmu.freeInstance()
host = next(int(line.split()[1]) * 1024 for line in open("/proc/self/status") if line.startswith("VmHWM:"))
print(json.dumps({"host": host,
                  "builder": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024, "y": y}))
"""


def test_slider_crank_with_2048_rod_elements_fits_in_400_mb(fmus):
    """The host process (fmpy and the FMU's binary) and the builder process the changed mesh starts each peak
    at most 400 MB over the build and 5 steps of 1 ms, and the result is finite."""
    out = subprocess.run([sys.executable, "-c", _RUN, str(fmus[1]["SliderCrank"]), "2048", "5"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    peak = json.loads(out.stdout.strip().splitlines()[-1])
    assert peak["host"] <= 400e6 and peak["builder"] <= 400e6, peak
    assert math.isfinite(peak["y"]), peak
