"""The FMI Cross-Check files (<Name>_in.csv, _ref.csv, _ref.opt) of the mechanism FMUs, and fmpy simulate
with them against the library's converged reference."""
import subprocess

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.util import read_csv, read_ref_opt_file, validate_result  # noqa: E402

from fmu_support import SHORT, fmpy_command, max_rel_error  # noqa: E402
from fmu_src.packaging.cross_check import write_cross_check  # noqa: E402
from fmu_src.packaging.slaves import with_cross_check  # noqa: E402


def test_cross_check_layout(fmus):
    dest, _ = fmus
    for name in with_cross_check():         # the mechanism FMUs (the controller has no cross-check files)
        opt = read_ref_opt_file(str(dest / f"{name}_ref.opt"))
        assert opt["StopTime"] == SHORT[name] and opt["StartTime"] == 0.0
        ref = read_csv(str(dest / f"{name}_ref.csv"))
        inp = read_csv(str(dest / f"{name}_in.csv"))
        assert ref.dtype.names[0] == "time" and inp.dtype.names[0] == "time"
        assert ref["time"][-1] == pytest.approx(SHORT[name])
    inp = read_csv(str(dest / "SliderCrank_in.csv"))
    k = np.searchsorted(inp["time"], 0.1)
    t = inp["time"][k]              # the DefaultExperiment grid (1.6 ms)
    assert inp["crank_torque"][k] == pytest.approx(0.01 * (1 - np.exp(-t / 0.167)))


def test_cross_check_input_has_both_sides_of_the_torque_cut(tmp_path):
    """At t = 0.7 s the input file holds two rows: the last value of the law before the cut,
    0.01 (1 - exp(-0.7/0.167)) = 0.00985 N.m, then 0. (A file with 0 in both rows ramps the torque down over
    the last interval before the cut, far off the reference.)"""
    write_cross_check("SliderCrank", tmp_path, stop_time=0.72)
    inp = read_csv(str(tmp_path / "SliderCrank_in.csv"))
    at = np.flatnonzero(inp["time"] == 0.7)
    assert len(at) == 2 and at[1] == at[0] + 1
    before, after = inp["crank_torque"][at]
    assert before == pytest.approx(0.01 * (1 - np.exp(-0.7 / 0.167)), rel=1e-12) and before > 0.0098
    assert after == 0.0
    t_before = inp["time"][at[0] - 1]       # the grid point before the cut (DefaultExperiment step)
    assert t_before < 0.7 and inp["crank_torque"][at[0] - 1] == pytest.approx(
        0.01 * (1 - np.exp(-t_before / 0.167)), rel=1e-12)
    assert np.all(inp["crank_torque"][at[1]:] == 0.0)
    assert np.all(np.diff(inp["time"]) >= 0)


@pytest.mark.parametrize("name", ["SliderCrank", "SpinUp"])
def test_fmpy_simulate_cli_matches_reference(fmus, tmp_path, name):
    """fmpy simulate with the cross-check input at a 1 ms interval against the library's converged reference.

    fmpy's validate_result only counts samples outside a band of +-10 % of the signal's range around the
    reference, widened by +-10 of 1000 samples in time: errors of several per cent pass it (they did, with
    the torque cut missing from the input file). So this test bounds the maximum error relative to the peak
    of each output too: wider for SliderCrank, whose input is held over each 1 ms step while the reference
    samples it every h_max/4, than for SpinUp, which has no input (model = auto)."""
    dest, paths = fmus
    out = tmp_path / f"{name}_out.csv"
    cmd = fmpy_command() + ["simulate", str(paths[name]), "--input-file", str(dest / f"{name}_in.csv"),
            "--output-file", str(out), "--stop-time", str(SHORT[name]), "--output-interval", "0.001"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    result = read_csv(str(out))
    reference = read_csv(str(dest / f"{name}_ref.csv"))
    assert set(reference.dtype.names[1:]) <= set(result.dtype.names)
    assert validate_result(result, reference, stop_time=SHORT[name]) == 0
    tol = {"SliderCrank": 0.03, "SpinUp": 5e-5}[name]
    for signal in reference.dtype.names[1:]:
        y = np.interp(reference["time"], result["time"], result[signal])
        if np.max(np.abs(reference[signal])) > 1e-9:
            assert max_rel_error(y, reference[signal]) < tol, signal
