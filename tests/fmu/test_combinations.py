"""Parameters that each pass their own range but together make no beam or no model that fits the machine:
fmi2Error at fmi2ExitInitializationMode with a reason that names them and the valid range (or the estimate
and the limit), never a failed step later or a host killed for want of memory; a fresh instance works after."""
import time

import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402

from fmu_support import FMI_ERROR, Instance, fresh_instance_works  # noqa: E402
from ancf_model.checks import SLENDERNESS  # noqa: E402

RANGE = f"[{SLENDERNESS[0]:g}, {SLENDERNESS[1]:g}]"
CASES = {
    # a radius of gyration of 2.2 m for a 0.3 m rod (the paper's rod: 2.5 mm)
    "SliderCrank area 1e-12": ("SliderCrank", {"area": 1e-12},
                               ["the crank is no beam", "area 1e-12 m2", "slenderness", RANGE]),
    # a section whose radius of gyration is 50 m on a 10 m beam
    "SpinUp second_moment 1": ("SpinUp", {"second_moment": 1.0}, ["the beam is no beam", "second moment 1 m4", RANGE]),
    # 4e8 coordinates (their memory is linear, but not that large): refused before anything is allocated
    "SliderCrank rod_elements 1e8": ("SliderCrank", {"rod_elements": 100_000_000},
                                     ["rod_elements = 100000000", "GiB", "available", "use fewer elements"]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_combination_that_makes_no_model_is_an_error_at_initialization(fmus, case):
    name, params, words = CASES[case]
    _, paths = fmus
    inst = Instance(paths[name], init=False, logging_on=False)
    start = time.monotonic()
    try:
        with pytest.raises(FMICallException) as exc:
            inst.initialize(params)
        assert exc.value.status == FMI_ERROR
        text = " ".join(inst.errors())
        assert "fmi2ExitInitializationMode" in text and all(w in text for w in words), (words, text)
        assert time.monotonic() - start < 60
    finally:
        inst.fmu.freeInstance()
    assert fresh_instance_works(paths[name], name)
