"""docs/selection/family.md and its work-precision charts: the accuracy dial on the load family.

    python -m ancf_studies selection family-page
"""
from __future__ import annotations

import json
import math
import os

import numpy as np

from ancf_model.mechanisms import RECORDS

from . import holding
from .load_family import family
from .provenance import provenance_markdown
from .selection_choice import LEVELS, MECHANISMS, PASS_FACTOR, describe, load
from .selection_family import FAMILY_DIR, GRIDS, FMU_STEP

PAGE = os.path.join(os.path.dirname(FAMILY_DIR), "family.md")
FMU_OF = {"slider-crank": "SliderCrank", "spin-up-simo": "SpinUp (case simo)", "spin-up-wu": "SpinUp (case wu)"}
#: the accuracies of the charts (the levels and between them)
CHART_ACCURACIES = tuple(float(a) for a in np.geomspace(0.1, 0.001, 11))


def _timing(name):
    path = os.path.join(FAMILY_DIR, f"{name}.timing.json")
    if not os.path.isfile(path):
        return None
    with open(path) as f:
        return json.load(f)


def _pct(x):
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:.3g} %"


def chart(name, data, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t_end = GRIDS[name].t_end
    rows = [data.evaluate(a) for a in CHART_ACCURACIES]
    rows = [r for r in rows if r["chosen"] is not None]
    acc = np.array([r["accuracy"] for r in rows])
    held = [np.array(list(r["held"].values())) for r in rows]
    cpu = np.array([r["cost"] / t_end for r in rows])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.4))
    a1.loglog([1e-3, 0.1], [1e-3, 0.1], "k--", lw=1, label="error = accuracy")
    a1.loglog([1e-3, 0.1], [PASS_FACTOR * 1e-3, PASS_FACTOR * 0.1], "k:", lw=1, label=f"{PASS_FACTOR} x accuracy")
    lo, med, hi = (np.array([f(h) for h in held]) for f in (np.min, np.median, np.max))
    a1.fill_between(acc, lo, hi, color="C0", alpha=0.25, label="held-out loads: min..max")
    a1.loglog(acc, med, "o-", color="C0", label="held-out loads: median")
    a1.loglog(acc, [r["train_error"] for r in rows], "s-", color="C1", ms=4, label="training loads: max")
    a1.set_xlabel("stated accuracy (relative)")
    a1.set_ylabel("achieved error, max over the run / max |y_ref|")
    a1.set_title(f"{FMU_OF[name]}: stated against achieved")
    a1.legend(fontsize=8)
    a1.grid(True, which="both", alpha=0.3)
    a2.loglog(cpu, hi, "o-", color="C3", label="held-out: max")
    a2.loglog(cpu, med, "s-", color="C0", label="held-out: median")
    for a, c, h in zip(acc, cpu, hi):
        a2.annotate(f"{a:.2g}", (c, h), textcoords="offset points", xytext=(4, 4), fontsize=7)
    plt.setp(a2.get_xticklabels(which="both"), rotation=35, fontsize=7)
    a2.set_xlabel("CPU time per simulated second [s/s] of the chosen configuration")
    a2.set_ylabel("achieved error on the held-out loads")
    a2.set_title("work-precision (labels: stated accuracy)")
    a2.legend(fontsize=8)
    a2.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _family_table():
    lines = ["| FMU | load | shape | split | amplitude (x paper) |", "|---|---|---|---|---|"]
    for name in MECHANISMS:
        for ld in family(name):
            lines.append(f"| {FMU_OF[name]} | {ld.label} | {ld.shape} | {ld.split} | {ld.amplitude:g} |")
    return lines


def _grid_lines():
    lines = []
    for name in MECHANISMS:
        g = GRIDS[name]
        meshes = "; ".join(f"{f} {e} el {m} modes at h = {', '.join(f'{h:g}' for h in steps)} s"
                           for f, e, m, steps in g.meshes)
        t = _timing(name)
        when = f"; generated in {t['wall_seconds']:.0f} s wall ({t['rows']} rows; {t.get('note', '')})" if t else ""
        ref = g.reference
        lines.append(f"* **{FMU_OF[name]}** ({len(family(name))} loads{when}): {meshes}. Reference: {ref[0]} "
                     f"{ref[1]} el, h = {ref[3]:g} s, driven by the same input.")
    lines += ["", "A SliderCrank row's step h is the largest internal step: each communication step of "
              f"{1e3 * FMU_STEP:g} ms is cut into equal sub-steps no longer than h (h = 2 ms runs at "
              f"{1e3 * FMU_STEP:g} ms). A SpinUp row is a library run with its output every "
              f"{GRIDS['spin-up-simo'].dt_out:g} s, which every step divides; in the FMU an h longer than the "
              f"communication step runs at the communication step ({1e3 * RECORDS['spin-up-simo'].fmu.step:g} ms in "
              "its DefaultExperiment), so the choice, the margins and the FMUs' table use the SpinUp rows up to "
              "that step only; the longer steps are in the CSVs for masters with longer communication steps."]
    return lines


def _reference_lines(datas):
    """Per load: the error of the grid's finest mesh at its smallest step against the reference (the
    reference's own error is measured apart: ``selection_convergence``)."""
    lines = ["| FMU | load | split | finest configuration | its error against the reference |", "|---|---|---|---|---|"]
    for name, data in datas.items():
        finest = max(data.errors, key=lambda k: (k[1] == GRIDS[name].reference[0], k[2], -k[6]))
        for load in data.training + data.held_out:
            lines.append(f"| {FMU_OF[name]} | {load} | {data.split[load]} | {describe(finest)} | "
                         f"{_pct(data.errors[finest].get(load))} |")
    return lines


def _choice_lines(name, data):
    lines = [f"### {FMU_OF[name]}", "",
             f"Smallest accuracy it promises: **{data.reach():.3g}** (below it, `fmi2ExitInitializationMode` "
             "is fmi2Error naming it).", "",
             "| accuracy | margin | chosen configuration | training error | CPU [s] | held-out pass "
             f"(<= {PASS_FACTOR} x) | worst held-out | cost / oracle (max, median) |",
             "|---|---|---|---|---|---|---|---|"]
    for level in LEVELS:
        r = data.evaluate(level)
        if r["chosen"] is None:
            lines.append(f"| {level:g} | {r['margin']:.3g} | none meets it | | | | | |")
            continue
        oracle = f"{r['oracle_max']:.2f}, {r['oracle_median']:.2f}"
        if r["no_oracle"]:
            oracle += f" ({r['no_oracle']} load(s) with no oracle)"
        lines.append(f"| {level:g} | {r['margin']:.3g} | {describe(r['chosen'])} | {_pct(r['train_error'])} | "
                     f"{r['cost']:.3g} | {r['passed']}/{r['cases']} | {_pct(r['worst'])} | {oracle} |")
    lines += ["", f"![work-precision of {FMU_OF[name]}]({os.path.basename(_chart_path(name))})", ""]
    return lines


def _chart_path(name):
    return os.path.join(os.path.dirname(FAMILY_DIR), f"family_{name}.png")


def _holding_lines():
    if not os.path.isfile(holding.HOLDING_CSV):
        return ["(not generated: `python -m ancf_studies selection holding`)"]
    rows = holding.read()
    steps = sorted({r["fmu_step"] for r in rows})
    lines = ["| load | shape | " + " | ".join(f"{1e3 * s:g} ms" for s in steps) + " |",
             "|---|---|" + "---|" * len(steps)]
    by = {}
    for r in rows:
        by.setdefault((r["load"], r["shape"]), {})[r["fmu_step"]] = r["error"]
    for (label, shape), errs in by.items():
        lines.append(f"| {label} | {shape} | " + " | ".join(_pct(errs.get(s)) for s in steps) + " |")
    worst = holding.worst_by_step(rows)
    lines.append("| **worst** | | " + " | ".join(f"**{_pct(worst[s])}**" for s in steps) + " |")
    lines += ["", "The communication step a master should use (the largest above whose holding error is within the "
              "accuracy on every training load; the held-out loads' worst beside it):", "", "| accuracy | communication step | held-out worst at that step |", "|---|---|---|"]
    held_out = holding.worst_by_step([r for r in rows if r["split"] != "training"])
    for level in LEVELS:
        s = holding.step_for(level, rows)
        lines.append(f"| {level:g} | " + (f"{1e3 * s:g} ms | {_pct(held_out.get(s))}" if math.isfinite(s) else
                                          f"below {1e3 * steps[0]:g} ms (or give the slope) | -") + " |")
    return lines


def write_page(path=PAGE, directory=FAMILY_DIR):
    stamp = provenance_markdown("python -m ancf_studies selection family-page")   # before the charts change the tree
    datas = {name: load(name, directory) for name in MECHANISMS}
    for name, data in datas.items():
        chart(name, data, os.path.join(os.path.dirname(path), os.path.basename(_chart_path(name))))
    lines = ["# The accuracy dial on the load family", "", stamp, "",
             "## What accuracy means", "",
             "`accuracy` is the relative error of the FMU's main output (SliderCrank: `rod_midpoint_deflection`; "
             "SpinUp: `tip_transverse_deflection`, with `midpoint_transverse_deflection` held to the same level): "
             "max over the run of |y - y_ref|, over max |y_ref|, against the converged response to the input as "
             "the FMU receives it (SliderCrank: the torque sampled at every communication point and held over "
             f"the step; the rows are measured at {1e3 * FMU_STEP:g} ms). The error of holding the input is "
             "the master's choice of communication step: see the last section.", "",
             "## The load family and its split", "",
             "Defined in `ancf_studies/load_family.py`. The held-out loads are other shapes, never seen by the "
             "selection.", ""] + _family_table() + [
             "", "## The grid", ""] + _grid_lines() + [
             "", "### How converged the references are", "",
             "The grid's finest mesh of the reference's formulation at its smallest step, against the reference "
             "(twice the flexible body's elements at a smaller step; SliderCrank's keeps the model's crank mesh): "
             "an accuracy much below this cannot be verified on that load. How converged the reference itself "
             "is (its crank mesh and step refined too), and why the undamped slider-crank converges slowly "
             "under step-like loads: [convergence.md](convergence.md).", ""]
    lines += _reference_lines(datas) + [
             "", "## The margin", "",
             "At an accuracy level L the margin m(L) is learned by leaving one training load out at a time: for "
             "each configuration whose training error lies in [L/10, L] (where fewer than 3 lie there, [L/30, 3 L], "
             "then all configurations) and each training load, the ratio of its "
             "error on that load to its largest error on the other training loads; m(L) is the 95 % quantile of "
             "those ratios (at least 1, and at least the margin of every looser level, so that a looser accuracy never "
             "costs more). The choice at L is the cheapest configuration whose training error times "
             "m(L) is at most L; an accuracy between two levels uses the margin of the next level above it. The "
             "held-out loads are only the check: the pass rate is the share of held-out loads on which the chosen "
             f"configuration's error is within {PASS_FACTOR} times the accuracy; the oracle of a held-out load "
             "is the cheapest configuration meeting the accuracy on it.", "",
             "## Per accuracy", ""]
    for name, data in datas.items():
        lines += _choice_lines(name, data)
    lines += ["## The holding error (SliderCrank)", "",
              f"Model E, 8 rod elements, h = 25 us, run with the continuous torque and with it held over each "
              "communication step; the error of the held run against the continuous one (`ancf_studies/holding.py`).",
              ""] + _holding_lines()
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return path
