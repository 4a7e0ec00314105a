"""The FMUs' defaults (model = "auto", accuracy = 0.03) meet their stated accuracy when driven as users drive
them, through fmpy, against an independent converged reference; ``accuracy`` chooses another configuration (an accuracy below
the table's reach: test_accuracy_family.py)."""
import subprocess
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.util import read_csv  # noqa: E402

from fmu_support import Instance, fmpy_command, max_rel_error  # noqa: E402
from fmu_src.packaging.cross_check import write_input_file  # noqa: E402
from ancf_model import selection  # noqa: E402
from ancf_studies import selection_gen  # noqa: E402


#: the outputs the stated accuracy is the error of (``record.fmu.accuracy_outputs``); against exudyn with the
#: continuous torque law the crank angle and slider position are checked too
SC_STATED = ("rod_midpoint_deflection", "crank_angle", "slider_position")
SU_STATED = selection.accuracy_outputs("spin-up-simo")


@pytest.fixture(scope="module")
def slider_crank_reference():
    """exudyn's ANCF cable (crank 2, rod 16 elements, h = 5e-5 s): independent code, close to our own
    32-element reference."""
    exudyn_cable = pytest.importorskip("ancf_studies.peers.exudyn_cable")
    if not exudyn_cable.exudyn_available():
        pytest.skip("exudyn is not installed (pip install -e '.[peers]')")
    result, info = exudyn_cable.slider_crank(crank_elements=2, rod_elements=16, h=5e-5, dt_out=1e-3)
    assert info["status"] == "ok", info["status"]
    return result


def _errors(result, reference, outputs):
    return {o: max_rel_error(np.interp(reference["t"], result["time"], result[o]), reference[o]) for o in outputs}


def test_slider_crank_defaults_meet_3_percent_through_fmpy_simulate(fmus, tmp_path, slider_crank_reference):
    """`fmpy simulate` with the cross-check input (the paper's torque law on the DefaultExperiment grid, both
    sides of the cut at 0.7 s) at fmpy's default interval (the DefaultExperiment step, 1.6 ms) and at 1 ms,
    the torque held over each step."""
    dest, paths = fmus
    md = read_model_description(str(paths["SliderCrank"]))
    assert float(md.defaultExperiment.stepSize) == 1.6e-3
    inp = write_input_file("SliderCrank", tmp_path / "SliderCrank_in.csv", 1.6, 1.6e-3)
    base = fmpy_command()
    for interval in (None, 1e-3):
        out = tmp_path / f"sc_{interval}.csv"
        cmd = base + ["simulate", str(paths["SliderCrank"]), "--input-file", str(inp), "--output-file", str(out)]
        if interval:
            cmd += ["--output-interval", str(interval)]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        result = read_csv(str(out))
        assert np.median(np.diff(result["time"])) == pytest.approx(interval or 1.6e-3)
        assert result["time"][-1] == pytest.approx(1.6)
        errors = _errors(result, slider_crank_reference, SC_STATED)
        assert max(errors.values()) < 0.03, (interval, errors)


def test_spin_up_defaults_meet_3_percent_through_fmpy(fmus):
    """SpinUp (Eq. 56 profile, no input) through fmpy's simulate_fmu at its default interval (40 ms, the
    whole 30 s) and at 1 ms (the spin-up phase, 0..15 s), against the Green-Lagrange reference (16 elements,
    h = 1 ms; exudyn's cable agrees with it)."""
    _, paths = fmus
    reference = selection_gen.reference("spin-up-simo", dt_out=0.01)
    for interval, stop in ((None, 30.0), (1e-3, 15.0)):
        result = simulate_fmu(str(paths["SpinUp"]), stop_time=stop, output_interval=interval)
        ref = reference[reference["t"] <= stop + 1e-9]
        errors = _errors(result, ref, SU_STATED)
        assert max(errors.values()) < 0.03, (interval, errors)


def test_accuracy_set_after_an_output_read_in_initialization_mode_is_the_one_used(fmus):
    """A host that reads an output in initialization mode (which builds the model with the accuracy set so
    far, 0.03) and then sets accuracy = 0.01 gets the configuration chosen for 0.01 (the default's is the
    cheapest measured one, so a looser accuracy may choose the same)."""
    _, paths = fmus
    chosen = selection.fmu_selection("slider-crank", 0.01)
    default = selection.fmu_selection("slider-crank", 0.03)
    assert (chosen.elements, chosen.h_max) != (default.elements, default.h_max)
    inst = Instance(paths["SliderCrank"], init=False)
    try:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.get(["rod_midpoint_deflection"])
        inst.set(accuracy=0.01)
        inst.fmu.exitInitializationMode()
        in_use = (inst.fmu.getInteger([inst.vr["rod_elements_in_use"]])[0], inst.get(["h_max_in_use"])[0])
        assert in_use == (chosen.elements, chosen.h_max), in_use
    finally:
        inst.close()


def test_accuracy_chooses_the_configuration(fmus, slider_crank_reference):
    """accuracy = 0.06 picks a cheaper configuration, which meets 6 % at 1 ms with the sampled torque (an
    accuracy below the table's reach: test_accuracy_family.py)."""
    _, paths = fmus
    inp = read_csv(str(write_input_file("SliderCrank", Path(paths["SliderCrank"]).parent / "sc_in_acc.csv",
                                                  1.6, 1.6e-3)))
    chosen = selection.fmu_selection("slider-crank", 0.06)
    default = selection.fmu_selection("slider-crank", 0.03)
    assert chosen.cpu_time <= default.cpu_time
    result = simulate_fmu(str(paths["SliderCrank"]), stop_time=1.6, output_interval=1e-3, input=inp,
                          start_values={"accuracy": 0.06})
    errors = _errors(result, slider_crank_reference, SC_STATED)
    assert max(errors.values()) < 0.06, errors

