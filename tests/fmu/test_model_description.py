"""A modelDescription that tells the truth: capabilities, dependencies, bounds and start values that are the
values in use; outputs in initialization mode follow the parameters."""
import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description  # noqa: E402

from fmu_support import SU_OUT, Instance, Simulation, spin_up  # noqa: E402
from fmu_src.packaging.model_description import package_version  # noqa: E402
from ancf_model import selection  # noqa: E402
from ancf_model.mechanisms import SPIN_UP_CASES  # noqa: E402
from ancf_model.modes import MAX_MODES  # noqa: E402


def _variables(md):
    return {v.name: v for v in md.modelVariables}


@pytest.mark.parametrize("name", ["SliderCrank", "SpinUp"])
def test_model_description_tells_the_truth(fmus, name):
    _, paths = fmus
    md = read_model_description(str(paths[name]))
    var = _variables(md)
    cosim = md.coSimulation
    assert cosim.canInterpolateInputs and cosim.needsExecutionTool and cosim.maxOutputDerivativeOrder == 0
    assert cosim.canHandleVariableCommunicationStepSize and not cosim.canBeInstantiatedOnlyOncePerProcess
    assert float(md.defaultExperiment.tolerance) == float(var["tol"].start) == 1e-6
    assert md.version == package_version() and md.license == "MIT" and md.copyright
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    parameters = {v.name for v in md.modelVariables if v.causality == "parameter"}
    # no output depends directly on an input (it is computed at the end of a step, from that step's inputs)
    assert [u.variable for u in md.outputs] == outputs
    assert all(u.dependencies == [] for u in md.outputs)
    # initial outputs: the parameters (knowns with initial="exact"); SpinUp's drive torque is the torque input
    assert [u.variable for u in md.initialUnknowns] == outputs
    for u in md.initialUnknowns:
        deps = {d.name for d in u.dependencies}
        extra = {"hub_torque"} if (name, u.variable.name) == ("SpinUp", "hub_drive_torque") else set()
        assert deps == parameters | extra, u.variable.name
        assert not (deps - extra) & inputs
    # bounds
    assert (float(var["rho_inf"].min), float(var["rho_inf"].max)) == (0.0, 1.0)
    positive = ["h_max", "tol"] + (["crank_length", "rod_length", "area", "second_moment", "density", "E_crank",
                                     "E_rod"] if name == "SliderCrank" else
                                    ["length", "density", "area", "E", "second_moment", "T_s"])
    for p in positive:
        assert 0.0 < float(var[p].min) <= 1e-300 and var[p].max is None, p
    modes = ["crank_modes", "rod_modes"] if name == "SliderCrank" else ["modes"]
    for m in modes:
        assert (int(var[m].min), int(var[m].max)) == (0, MAX_MODES)
    for e in (["crank_elements", "rod_elements"] if name == "SliderCrank" else ["elements"]):
        assert int(var[e].min) == 1
    assert all(v.nominal is not None and float(v.nominal) > 0 for v in outputs)
    # start values are the values in use: model = auto, accuracy 0.03, the selection's configuration
    assert var["model"].start == "auto" and float(var["accuracy"].start) == 0.03
    assert 0.0 < float(var["accuracy"].min) <= 1e-300 and float(var["accuracy"].max) == 1.0
    if name == "SliderCrank":
        sel = selection.fmu_selection("slider-crank", 0.03)
        assert var["formulation"].start == sel.formulation
        assert [int(var[k].start) for k in ("crank_elements", "crank_modes", "rod_elements", "rod_modes")] == \
            [sel.crank_elements, 0, sel.elements, sel.modes]
    else:
        sel = selection.fmu_selection("spin-up-simo", 0.03)
        assert var["case"].start == "simo"
        for key, value in SPIN_UP_CASES["simo"].items():
            assert float(var[key].start) == value != 0.0, key
        assert (int(var["elements"].start), int(var["modes"].start)) == (sel.elements, sel.modes)
        assert var["formulation"].start == sel.formulation
    assert (var["method"].start, float(var["h_max"].start), float(var["rho_inf"].start)) == \
        (sel.method, sel.h_max, sel.rho_inf)


def test_start_values_are_the_values_in_use(fmus):
    """At its start values the SpinUp FMU is the library's Simo & Vu-Quoc case; case = wu replaces every beam
    and profile parameter that keeps its start value (and a parameter set to another value stays)."""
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
            in_use = dict(zip(case_values, inst.get(list(case_values))))
            assert in_use == pytest.approx(case_values, rel=1e-15), params
            counts = (sel.elements, sel.modes)
            assert inst.fmu.getInteger([inst.vr["elements"], inst.vr["modes"]]) == list(counts)
            assert inst.get(["h_max"]) == [sel.h_max]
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
        assert inst.fmu.getInteger([inst.vr[k] for k in ("crank_elements", "crank_modes", "rod_elements",
                                                         "rod_modes")]) == [3, 0, 8, 0]
        assert inst.fmu.getString([inst.vr["formulation"]]) == [b"pinned_frame"]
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
        inst.fmu.exitInitializationMode()
        assert inst.get(["slider_position"]) == [pytest.approx(0.2 + 0.304)]
    finally:
        inst.close()
