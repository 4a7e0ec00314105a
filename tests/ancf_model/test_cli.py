"""The library's command line (``python -m ancf_model run``) end to end in a subprocess, and its one-line
errors on bad input."""
from functools import partial

import numpy as np
import pytest

import cli_support
from ancf_model.results import read_csv

cli = partial(cli_support.cli, "ancf_model")


def test_run_slider_crank_writes_csv(tmp_path):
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
    assert not list(tmp_path.glob("*.png"))            # the library draws nothing: the studies' run does


@pytest.mark.parametrize("mechanism,args,columns", [
    ("cantilever", ["--model", "C", "--t-end", "0.2"], "tip_deflection"),
    ("four-bar", ["--t-end", "0.02", "--method", "Radau", "--tol", "1e-5"], "coupler_midpoint_deflection"),
    ("spin-up-wu", ["--t-end", "0.2", "--elements", "2", "--modes", "1"], "tip_transverse_deflection"),
])
def test_run_other_mechanisms(tmp_path, mechanism, args, columns):
    p = cli("run", mechanism, *args, "--out", str(tmp_path), "--no-plot")
    assert p.returncode == 0, p.stderr
    csvs = list(tmp_path.glob("*.csv"))
    assert len(csvs) == 1
    data = read_csv(csvs[0])
    assert columns in data.dtype.names and np.all(np.isfinite(data[columns]))


def test_elements_and_modes_change_the_count(tmp_path):
    p = cli("run", "spin-up-wu", "--model", "B", "--elements", "2", "--modes", "1", "--t-end", "0.01",
            "--out", str(tmp_path), "--no-plot")
    assert p.returncode == 0, p.stderr
    assert "17 coordinates" in p.stdout          # hub 1 + 3 nodes x 4 + 2 elements x 2 mode coordinates


@pytest.mark.parametrize("args,expect", [
    (["run", "pendulum"], ["spin-up-simo", "spin-up-wu", "cantilever", "slider-crank", "four-bar"]),
    (["run", "slider-crank", "--model", "F"], ["'A'", "'E'"]),
    (["run", "slider-crank", "--t-end", "-1"], ["--t-end", "> 0"]),
    (["run", "slider-crank", "--method", "Euler"], ["generalized_alpha", "DOP853", "Radau"]),
    (["run", "cantilever", "--elements", "0", "--t-end", "0.1", "--no-plot"], ["n_elements"]),
    (["explode"], ["run"]),
])
def test_bad_input_one_line_error(tmp_path, args, expect):
    cli_support.assert_one_line_error(cli(*args, cwd=str(tmp_path)), expect, tmp_path)
