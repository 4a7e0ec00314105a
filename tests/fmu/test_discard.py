"""A step the model cannot take ends a master's run instead of hanging it: fmpy's ``simulate`` (the command
line, in its own process) with a constant crank torque of 100 N m (10^4 times the paper's) stops by itself,
logs the reason once, and its result file holds the run up to the last good time."""
import re
import subprocess
import time

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.util import read_csv  # noqa: E402

from fmu_support import fmpy_command  # noqa: E402


def test_100_Nm_through_fmpy_simulate_ends_with_the_partial_result(fmus, tmp_path):
    _, paths = fmus
    inp = tmp_path / "torque100.csv"
    inp.write_text("time,crank_torque\n0.0,100.0\n1.6,100.0\n")
    out = tmp_path / "out.csv"
    cmd = fmpy_command() + ["simulate", str(paths["SliderCrank"]), "--input-file", str(inp), "--output-file",
                            str(out), "--output-interval", "0.001"]
    start = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    took = time.monotonic() - start
    log = proc.stdout + proc.stderr
    discards = [line for line in log.splitlines() if "discarded" in line]
    assert took < 60 and 1 <= len(discards) < 100, (took, log[-3000:])
    assert proc.returncode == 0, log[-3000:]
    reached = float(re.search(r"The state is the last good one, at t=([0-9.eE+-]+)", discards[0]).group(1))
    result = read_csv(str(out))
    assert result["time"][-1] == pytest.approx(reached, abs=1e-12) and reached < 1.6
    assert np.all(np.diff(result["time"]) >= 0)        # fmpy samples the last good time once more
    for name in result.dtype.names:
        assert np.all(np.isfinite(result[name])), name
