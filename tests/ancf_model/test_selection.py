"""select_model: the cheapest measured configuration within a tolerance, its margin, and whether the choice
holds on cases outside the measured data (another torque level, another spin rate)."""
import math

import pytest

from ancf_model import select_model
from ancf_studies.errors import relative_error
from ancf_studies.runs import run
from ancf_model.mechanisms import RECORDS
from ancf_model.drives import crank_torque_law


def _row(**kw):
    base = dict(mechanism="m", model="D", formulation="cma_nonlinear_strain", elements=1, modes=0, crank_elements=None,
                method="generalized_alpha", h_max=1e-3, rho_inf=0.9, tol=1e-6, newton_tol=1e-7, fmu_step=None,
                input_mode="", case="", output="y", status="ok", cpu_time=1.0, error=0.01)
    base.update(kw)
    return base


def test_cheapest_feasible_configuration_with_its_margin():
    rows = [_row(elements=1, cpu_time=0.1, error=0.05),            # cheapest, too inaccurate
            _row(elements=2, cpu_time=0.2, error=0.02),            # the answer
            _row(elements=4, cpu_time=0.4, error=0.005),
            _row(elements=3, cpu_time=0.15, error=math.nan, status="failed", reason="Newton")]   # never chosen
    sel = select_model("m", "y", 0.03, records=rows)
    assert (sel.elements, sel.error, sel.cpu_time) == (2, 0.02, 0.2)
    assert sel.margin == pytest.approx(0.01) and sel.ratio == pytest.approx(1.5)
    assert (sel.candidates, sel.feasible) == (4, 2)
    # a reserve: error <= tolerance / safety
    assert select_model("m", "y", 0.03, records=rows, safety=2.0).elements == 4
    # every output, condition and case must meet it; a configuration missing one is not a candidate
    rows += [_row(elements=2, output="z", error=0.04), _row(elements=4, output="z", error=0.001)]
    assert select_model("m", ("y", "z"), 0.03, records=rows).elements == 4
    rows += [_row(elements=4, case="heavy", error=0.04), _row(elements=2, case="heavy", error=0.001)]
    assert select_model("m", "y", 0.03, records=rows).elements == 2           # 4 el fails the heavy case
    assert select_model("m", "y", 0.03, records=rows, cases=[""]).elements == 2
    rows += [_row(elements=2, fmu_step=1e-3, input_mode="held", error=0.029)]
    sel = select_model("m", "y", 0.03, records=rows, conditions=[(None, ""), (1e-3, "held")], cases=[""])
    assert sel.elements == 2 and sel.error == 0.029 and sel.candidates == 1


def test_bad_requests_name_the_parameter():
    rows = [_row()]
    for kwargs, words in (({"tolerance": 0.0}, ["tolerance", "> 0"]), ({"tolerance": float("nan")}, ["tolerance"]),
                          ({"safety": 0.5}, ["safety", ">= 1"]), ({"output": "w"}, ["output", "'w'", "measured"]),
                          ({"mechanism": "x"}, ["mechanism", "'x'"]), ({"cases": ["nope"]}, ["cases", "nope"]),
                          ({"tolerance": 1e-3}, ["tolerance", "cannot be met", "1 %", "choose tolerance >= 0.01"])):
        args = dict(mechanism="m", output="y", tolerance=0.03)
        args.update(kwargs)
        with pytest.raises(ValueError) as exc:
            select_model(args.pop("mechanism"), args.pop("output"), args.pop("tolerance"), records=rows, **args)
        for w in words:
            assert w in str(exc.value), (kwargs, str(exc.value))


@pytest.mark.parametrize("tolerance", [0.03, 0.01])
def test_selection_holds_at_a_torque_outside_the_study(tolerance):
    """The slider-crank measured at crank torque amplitudes 0.005, 0.01 and 0.02 N m: the configuration chosen
    for a tolerance meets it at 0.015 N m, against a converged reference run for that torque (rod 16
    elements, crank 3, h = 0.125 ms, 0.15 % from the 32-element reference at this torque)."""
    sel = select_model("slider-crank", RECORDS["slider-crank"].selection.outputs, tolerance)
    assert sel.error <= tolerance and sel.margin >= 0
    law = crank_torque_law(amplitude=0.015)
    ref, _, rec = run("slider-crank", "E", elements=16, modes=0, crank_elements=3, h_max=1.25e-4, dt_out=1e-3,
                              crank_torque=law)
    res, _, rec = run("slider-crank", dt_out=max(1e-3, sel.h_max), crank_torque=law, **sel.run_kwargs())
    assert rec["status"] == "ok"
    errors = {o: relative_error(res, ref, o) for o in RECORDS["slider-crank"].selection.outputs}
    assert max(errors.values()) <= tolerance, (sel.describe(), errors)


def test_selection_holds_at_a_spin_rate_outside_the_study():
    """The Simo & Vu-Quoc spin-up measured at omega_s = 4, 6 and 8 rad/s; the choice for 1 % meets it at
    omega_s = 7 rad/s against the Green-Lagrange reference (16 elements, h = 1 ms) of that spin rate."""
    sel = select_model("spin-up-simo", ("tip_transverse_deflection", "tip_longitudinal_deflection"), 0.01)
    ref, _, _ = run("spin-up-simo", "D", elements=16, modes=0, h_max=1e-3, dt_out=0.05, omega_s=7.0)
    res, _, rec = run("spin-up-simo", dt_out=0.05, omega_s=7.0, **sel.run_kwargs())
    assert rec["status"] == "ok"
    for o in ("tip_transverse_deflection", "tip_longitudinal_deflection"):
        assert relative_error(res, ref, o) <= 0.01, (sel.describe(), o)
