"""The accuracy dial holds on loads the selection never saw: through fmpy on the built FMUs, against the
converged response to the input as the FMU receives it (held over the communication step that
docs/selection/family.md names for the accuracy). References are cached under results/ (a clean clone
computes them: a few tens of seconds each)."""
import re

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402

from fmu_support import FMI_ERROR, Instance  # noqa: E402
from ancf_model import selection  # noqa: E402
from ancf_studies import holding, selection_family  # noqa: E402
from ancf_studies.load_family import HELD_OUT, split  # noqa: E402
from ancf_studies.selection_choice import PASS_FACTOR  # noqa: E402

#: the reference of each accuracy: Model E on 16 rod elements at h = 25 us, a small fraction of 3 % from the
#: 32-element one (docs/selection/family.md, "How converged the references are"); below 3 %, the selection's
#: own reference
REFERENCE = {0.03: ("pinned_frame", 16, 0, 2.5e-5)}


def _error(result, ref, output):
    y = np.interp(ref["t"], result["time"], result[output])
    return float(np.max(np.abs(y - ref[output])) / np.max(np.abs(ref[output])))


def _reach(mechanism):
    try:
        selection.fmu_selection(mechanism, 1e-5)
    except ValueError as exc:
        return float(re.search(r"choose accuracy >= ([0-9.eE+-]+)$", str(exc)).group(1))
    return 0.0


BELOW_REACH = pytest.mark.xfail(strict=True, reason="below SliderCrank's reach: even its finest configurations "
                                "miss 0.003 on the step-cut training load, so the FMU refuses it (tested apart)")


@pytest.mark.parametrize("accuracy, label", [(0.03, "chirp x1.2 0.5-20 Hz"), (0.01, "smooth pulse x1.5"),
                                             pytest.param(0.003, "kick x3 50 ms", marks=BELOW_REACH)])
def test_slider_crank_meets_its_accuracy_on_a_held_out_load(fmus, accuracy, label):
    """Within 1.1 x the accuracy, with the torque held at the holding table's communication step."""
    _, paths = fmus
    step = holding.step_for(accuracy)
    assert np.isfinite(step), f"the holding table names no communication step for {accuracy}"
    load = split("slider-crank", HELD_OUT)[label]
    t = np.arange(int(round(1.6 / step)) + 1) * step
    inp = np.array([(ti, load.torque(ti)) for ti in t], dtype=[("time", float), ("crank_torque", float)])
    result = simulate_fmu(str(paths["SliderCrank"]), stop_time=1.6, output_interval=step, input=inp,
                          start_values={"accuracy": accuracy})
    ref = selection_family.reference("slider-crank", load, fmu_step=step, spec=REFERENCE.get(accuracy))
    error = _error(result, ref, "rod_midpoint_deflection")
    assert error <= PASS_FACTOR * accuracy, (accuracy, label, step, error)


@pytest.mark.parametrize("accuracy", [0.01, 0.001])
def test_spin_up_meets_its_accuracy_over_30_s_on_a_held_out_drive(fmus, accuracy):
    """The Eq. 56 profile at 1.5 times the final speed and 0.7 times the spin-up time (held out), at the
    DefaultExperiment step, tip and midpoint transverse deflections."""
    _, paths = fmus
    load = next(iter(split("spin-up-simo", HELD_OUT).values()))
    result = simulate_fmu(str(paths["SpinUp"]), stop_time=30.0, start_values={"accuracy": accuracy, **load.kwargs})
    ref = selection_family.reference("spin-up-simo", load)
    for output in ("tip_transverse_deflection", "midpoint_transverse_deflection"):
        assert _error(result, ref, output) <= PASS_FACTOR * accuracy, (accuracy, output)


@pytest.mark.parametrize("fmu", ["SliderCrank", "SpinUp"])
def test_an_accuracy_below_the_reach_is_an_fmi_error_naming_it(fmus, fmu):
    _, paths = fmus
    inst = Instance(paths[fmu], init=False)
    try:
        with pytest.raises(FMICallException) as exc:
            inst.initialize({"accuracy": 1e-5})
        assert exc.value.status == FMI_ERROR
        text = " ".join(inst.errors())
        assert "accuracy = 1e-05 is invalid" in text, text
        reach = _reach({"SliderCrank": "slider-crank", "SpinUp": "spin-up-simo"}[fmu])
        assert f"choose accuracy >= {reach:.3g}" in text, (reach, text)        # the library's reach
    finally:
        inst.fmu.freeInstance()
