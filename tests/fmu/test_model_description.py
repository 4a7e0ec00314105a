"""A modelDescription that tells the truth: capabilities, dependencies, bounds; parameters keep the values
the master set or read (a "chosen" start value stays), and the calculated parameters report the values in
use; outputs in initialization mode follow the parameters."""
import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description  # noqa: E402

from fmu_support import SU_OUT, Instance, Simulation, spin_up  # noqa: E402
from fmu_src.packaging.model_description import package_version  # noqa: E402
from ancf_model import selection  # noqa: E402
from ancf_model.mechanisms import SPIN_UP_CASES, fmu_record  # noqa: E402
from ancf_model.modes import MAX_MODES  # noqa: E402

CHOSEN = {"SliderCrank": ["formulation", "crank_elements", "crank_modes", "rod_elements", "rod_modes", "rho_inf",
                          "h_max"],
          "SpinUp": ["formulation", "elements", "modes", "length", "density", "area", "E", "second_moment",
                     "omega_s", "T_s", "rho_inf", "h_max"]}


def _variables(md):
    return {v.name: v for v in md.modelVariables}


@pytest.mark.parametrize("name", ["SliderCrank", "SpinUp"])
def test_model_description_tells_the_truth(fmus, name):
    _, paths = fmus
    md = read_model_description(str(paths[name]))
    var = _variables(md)
    cosim = md.coSimulation
    assert cosim.canInterpolateInputs and not cosim.needsExecutionTool and cosim.maxOutputDerivativeOrder == 0
    assert cosim.canHandleVariableCommunicationStepSize and not cosim.canBeInstantiatedOnlyOncePerProcess
    assert md.version == package_version() and md.license == "MIT" and md.copyright
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    calculated = [v for v in md.modelVariables if v.causality == "calculatedParameter"]
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    parameters = {v.name for v in md.modelVariables if v.causality == "parameter"}
    # no output depends directly on an input (it is computed at the end of a step, from that step's inputs)
    assert [u.variable for u in md.outputs] == outputs
    assert all(u.dependencies == [] for u in md.outputs)
    # initial unknowns: the outputs and calculated parameters, on the parameters (+ SpinUp's torque input)
    assert {u.variable.name for u in md.initialUnknowns} == {v.name for v in outputs + calculated}
    for u in md.initialUnknowns:
        deps = {d.name for d in u.dependencies}
        extra = {"hub_torque"} if (name, u.variable.name) == ("SpinUp", "hub_drive_torque") else set()
        assert deps == parameters | extra, u.variable.name
        assert not (deps - extra) & inputs
    # each chosen parameter: its start value means "chosen", and a calculated parameter tells the value in use
    for p in CHOSEN[name]:
        assert f"{p}_in_use" in var and var[f"{p}_in_use"].causality == "calculatedParameter", p
        assert "chosen by" in var[p].description, p
    assert var["model"].start == "auto" and var["formulation"].start == "auto"
    assert (float(var["rho_inf"].min), float(var["rho_inf"].max), float(var["rho_inf"].start)) == (-1.0, 1.0, -1.0)
    assert float(var["h_max"].start) == 0.0 == float(var["h_max"].min)
    modes = ["crank_modes", "rod_modes"] if name == "SliderCrank" else ["modes"]
    for m in modes:
        assert (int(var[m].min), int(var[m].max), int(var[m].start)) == (-1, MAX_MODES, -1)
    positive = ["crank_length", "rod_length", "area", "second_moment", "density", "E_crank", "E_rod"] \
        if name == "SliderCrank" else []
    for p in positive:
        assert 0.0 < float(var[p].min) <= 1e-300 and var[p].max is None, p
    assert all(v.nominal is not None and float(v.nominal) > 0 for v in outputs)
    # the defaults are the mechanism record's (DefaultExperiment, accuracy: the paper's 3 %, the outputs)
    record = fmu_record(name).fmu
    experiment = md.defaultExperiment
    assert (float(experiment.startTime), float(experiment.stopTime), float(experiment.stepSize)) == \
        (0.0, record.stop_time, record.step)
    assert float(var["accuracy"].start) == record.accuracy == 0.03
    # the record's outputs, then the run-time estimate of the first (docs/error-estimate.md)
    assert tuple(v.name for v in outputs) == record.outputs + (f"{record.outputs[0]}_error_estimate",)
    assert 0.0 < float(var["accuracy"].min) <= 1e-300 and float(var["accuracy"].max) == 1.0


def test_parameters_keep_their_values_and_the_calculated_ones_tell_what_is_used(fmus):
    """At its start values the SpinUp FMU is the library's Simo & Vu-Quoc case chosen by model = auto: every
    parameter reads its start value before and after initialization, the calculated parameters read the
    selection's configuration and the case's data; case = wu changes the values in use, not the parameters,
    and a datum set is used as given."""
    _, paths = fmus
    for params, case_values, lib_kwargs in (
            ({}, SPIN_UP_CASES["simo"], {"case": "simo"}),
            ({"case": "wu"}, SPIN_UP_CASES["wu"], {"case": "wu"}),
            ({"case": "wu", "length": 9.0}, {**SPIN_UP_CASES["wu"], "length": 9.0}, {"case": "wu", "length": 9.0})):
        inst = Instance(paths["SpinUp"], params=params)
        sel = selection.fmu_selection(f"spin-up-{lib_kwargs['case']}", 0.03)      # model = auto for the case
        sim = Simulation(spin_up(model=sel.model, formulation=sel.formulation, elements=sel.elements,
                                 modes=sel.modes, **lib_kwargs), h_max=sel.h_max, rho_inf=sel.rho_inf)
        try:
            for key, value in case_values.items():
                assert inst.get([key]) == [params.get(key, 0.0)], key        # the master's value (0: the case's)
                assert inst.get([f"{key}_in_use"]) == [value], key
            assert inst.fmu.getInteger([inst.vr["elements"], inst.vr["modes"]]) == [-1, -1]
            assert inst.fmu.getInteger([inst.vr["elements_in_use"], inst.vr["modes_in_use"]]) == \
                [sel.elements, sel.modes]
            assert inst.fmu.getString([inst.vr["model"], inst.vr["model_in_use"]]) == [b"auto", sel.model.encode()]
            assert inst.get(["h_max", "h_max_in_use"]) == [0.0, sel.h_max]
            for k in range(5):
                inst.step(1e-2)
                assert sim.advance_to((k + 1) * 1e-2).success
            ref = [sim.outputs()[o] for o in SU_OUT]
            assert np.allclose(inst.get(SU_OUT), ref, rtol=1e-9, atol=1e-13), params
        finally:
            inst.close()
    # the mesh follows the model letter unless it is set
    inst = Instance(paths["SliderCrank"], params={"model": "E"})
    try:
        assert inst.fmu.getInteger([inst.vr[f"{k}_in_use"] for k in ("crank_elements", "crank_modes", "rod_elements",
                                                                      "rod_modes")]) == [3, 0, 8, 0]
        assert inst.fmu.getString([inst.vr["formulation_in_use"], inst.vr["formulation"]]) == \
            [b"pinned_frame", b"auto"]
    finally:
        inst.close()


def test_outputs_in_initialization_mode_follow_the_parameters(fmus):
    _, paths = fmus
    inst = Instance(paths["SliderCrank"], init=False)
    try:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        assert inst.get(["slider_position"]) == [pytest.approx(0.1524 + 0.304)]
        inst.set(crank_length=0.2)
        assert inst.get(["slider_position"]) == [pytest.approx(0.2 + 0.304)]
        assert inst.get(["h_max_in_use"]) == [selection.fmu_selection("slider-crank", 0.03).h_max]
        inst.fmu.exitInitializationMode()
        assert inst.get(["slider_position"]) == [pytest.approx(0.2 + 0.304)]
    finally:
        inst.close()
