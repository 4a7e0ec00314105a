"""The studies' command line (``python -m ancf_studies``) end to end in a subprocess: a run with its chart,
and the one-line errors on bad input. (The study, stability, selection and cosim commands have their tests
beside their modules' tests.)"""
from functools import partial

import pytest

import cli_support
from ancf_model.results import read_csv

cli = partial(cli_support.cli, "ancf_studies")


def test_run_slider_crank_writes_csv_and_png(tmp_path):
    """The library's run (its CSV: tests/ancf_model/test_cli.py) and the chart of it."""
    p = cli("run", "slider-crank", "--model", "B", "--t-end", "0.05", "--dt-out", "0.01", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    assert "32 coordinates" in p.stdout and "CPU time" in p.stdout
    assert read_csv(tmp_path / "slider_crank_B.csv")["rod_midpoint_deflection"].size == 6
    assert (tmp_path / "slider_crank_B.png").stat().st_size > 1000


@pytest.mark.parametrize("args,expect", [
    (["run", "pendulum"], ["spin-up-simo", "spin-up-wu", "cantilever", "slider-crank", "four-bar"]),
    (["figures", "--only", "pendulum"], ["slider-crank"]),
    (["explode"], ["run", "figures", "study"]),
])
def test_bad_input_one_line_error(tmp_path, args, expect):
    cli_support.assert_one_line_error(cli(*args, cwd=str(tmp_path)), expect, tmp_path)
