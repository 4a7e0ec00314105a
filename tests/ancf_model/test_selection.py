"""select_model: the cheapest measured configuration within a tolerance, its margin; fmu_selection: the
learned margin and the reach; and whether the choice holds on loads outside the selection's data (the
held-out family)."""
import math

import pytest

from ancf_model import select_model
from ancf_model import selection as S
from ancf_studies import selection_family
from ancf_studies.errors import relative_error
from ancf_studies.load_family import HELD_OUT, split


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


def test_the_margin_is_the_next_level_up_and_the_promise_is_its_fixed_point():
    table = ((0.001, 2.0), (0.01, 1.5), (0.1, 1.2))
    margin = lambda a: S.accuracy_margin("m", a, table)          # noqa: E731
    assert [margin(a) for a in (5e-4, 1e-3, 5e-3, 1e-2, 0.05, 0.5)] == [2.0, 2.0, 1.5, 1.5, 1.2, 1.2]
    for error in (4e-4, 4e-3, 3e-2, 0.2):
        a = S.promise(error, table)
        assert error * margin(a) <= a * (1 + 1e-12)                # met at the promise ...
        below = a * (1 - 1e-6)
        assert error * margin(below) > below                       # ... and not just below it
        assert a >= error * 1.2                                    # never less than the smallest margin


def test_fmu_selection_uses_the_learned_margin_and_names_its_reach():
    """Training rows of two loads; with margin 1.5 at every level the 2 % configuration meets 3 % only
    through 1.5 x 2 % <= 3 %, and 1 % is refused naming 1.5 x the best error."""
    rows = [_row(mechanism="slider-crank", output="rod_midpoint_deflection", fmu_step=1.6e-3, input_mode="held",
                 case=case, elements=n, cpu_time=0.1 * n, error=e)
            for n, errs in ((1, (0.05, 0.04)), (2, (0.02, 0.015)), (4, (0.008, 0.004))) for case, e in zip("ab", errs)]
    table = ((0.001, 1.5), (0.1, 1.5))
    assert S.fmu_selection("slider-crank", 0.03, records=rows, table=table).elements == 2
    assert S.fmu_selection("slider-crank", 0.029, records=rows, table=table).elements == 4
    with pytest.raises(ValueError, match=r"choose accuracy >= 0\.012$"):
        S.fmu_selection("slider-crank", 0.01, records=rows, table=table)
    assert S.fmu_selection("slider-crank", 0.012, records=rows, table=table).elements == 4


def _held_out_error(name, accuracy, label, reference_spec):
    sel = S.fmu_selection(name, accuracy)
    load = split(name, HELD_OUT)[label]
    ref = selection_family.reference(name, load, spec=reference_spec)
    result, _, status = selection_family.run_load(name, load, sel.formulation, sel.elements, sel.modes, sel.h_max,
                                                  selection_family.GRIDS[name])
    assert status == "ok", status
    return max(relative_error(result, ref, o) for o in S.accuracy_outputs(name)), sel


def test_the_slider_crank_choice_for_3_percent_holds_on_a_held_out_load():
    """A torque reversal at 2.5 times the paper's peak (no reversal in the training loads), held over the
    DefaultExperiment step, against Model E on 16 rod elements at h = 25 us driven by the same held torque."""
    error, sel = _held_out_error("slider-crank", 0.03, "reversal x2.5", ("pinned_frame", 16, 0, 2.5e-5))
    assert error <= 1.1 * 0.03, (sel.describe(), error)


def test_the_spin_up_choice_for_1_percent_holds_on_a_held_out_drive():
    """Eq. 56 at 0.7 times the final speed, spun up three times faster (held out), against the
    Green-Lagrange reference (16 elements, h = 1 ms)."""
    error, sel = _held_out_error("spin-up-simo", 0.01, "omega_s x0.7, T_s x0.33", None)
    assert error <= 1.1 * 0.01, (sel.describe(), error)
