"""The studies' command line (``python -m ancf_studies``) end to end in a subprocess: a run with its chart,
and the one-line errors on bad input. (The study, stability, selection and cosim commands have their tests
beside their modules' tests.)"""
import os
import subprocess
import sys

import numpy as np
import pytest

from ancf_model.results import read_csv

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def cli(*args, cwd=None):
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""), MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "ancf_studies", *args], capture_output=True, text=True, env=env,
                          cwd=cwd or ROOT, timeout=120)


def test_run_slider_crank_writes_csv_and_png(tmp_path):
    p = cli("run", "slider-crank", "--model", "B", "--t-end", "0.05", "--dt-out", "0.01", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    assert "32 coordinates" in p.stdout and "CPU time" in p.stdout
    data = read_csv(tmp_path / "slider_crank_B.csv")
    assert data.dtype.names == ("t", "rod_midpoint_deflection", "crank_angle", "crank_speed", "slider_position",
                                "slider_velocity")
    assert np.allclose(data["t"], np.linspace(0, 0.05, 6))
    # the torque turns the crank forward from rest, and the slider moves towards the crank
    assert data["crank_angle"][-1] > 0 and data["crank_speed"][-1] > 0
    assert data["slider_position"][-1] < data["slider_position"][0]
    assert (tmp_path / "slider_crank_B.png").stat().st_size > 1000


@pytest.mark.parametrize("args,expect", [
    (["run", "pendulum"], ["spin-up-simo", "spin-up-wu", "cantilever", "slider-crank", "four-bar"]),
    (["figures", "--only", "pendulum"], ["slider-crank"]),
    (["explode"], ["run", "figures", "study"]),
])
def test_bad_input_one_line_error(tmp_path, args, expect):
    p = cli(*args, cwd=str(tmp_path))
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    lines = [l for l in p.stderr.splitlines() if l.strip()]
    assert len(lines) == 1, p.stderr
    for word in expect:
        assert word in lines[0]
    assert not list(tmp_path.glob("**/*.csv"))
