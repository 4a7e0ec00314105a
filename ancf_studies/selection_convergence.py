"""How the SliderCrank rows converge: docs/selection/convergence.md.

On the family's step-like training loads (``LOADS``) the FMU's run as a master drives it
(``selection_gen.fmu_run``: the torque held over the 1.6 ms communication step), Model E (the reference's
formulation, Eq. 16-27), each change measured as the accuracy's error (``errors.relative_error``: max over
the run of the difference at the communication points over the peak):

* the internal step h halved from 62.5 us down to ``TIME_STEPS[-1]`` at the grid's finest mesh (16 rod,
  3 crank elements), with the observed order of successive differences;
* the rod's and, separately, the crank's elements doubled at a small step (``MESH_STEP``);
* the family's reference (``selection_family.GRIDS``: 32 rod elements, the crank at the model's 3) against
  itself with twice the crank's elements, half the step, and both with twice the rod's elements.

All of it for the paper's undamped model and with a small Rayleigh damping of both links (``DAMPINGS``: a
damping ratio beta w / 2 growing with the frequency w), which takes the energy out of the fast modes and
changes the response itself (measured too).

    python -m ancf_studies selection convergence
"""
from __future__ import annotations

import math
import os

from .errors import relative_error
from .load_family import family
from .provenance import provenance_markdown
from .selection_family import FMU_STEP, GRIDS, RHO_INF, _crank, cached_run, checked, run_load
from .selection_gen import ROOT

PAGE = os.path.join(ROOT, "docs", "selection", "convergence.md")
CACHE_DIR = os.path.join(ROOT, "results", "reference_cache", "convergence")
NAME, OUTPUT = "slider-crank", "rod_midpoint_deflection"
#: the paper's law, the worst training load of the family's reference table and the worst held-out one
LOADS = ("paper x1", "step-cut x3 at 0.2 s", "kick x3 50 ms")
TIME_STEPS = tuple(6.25e-5 / 2 ** k for k in range(6))       # 62.5 us .. 1.95 us
TIME_MESH = (16, 3)                                          # rod, crank elements
MESH_STEP = 3.90625e-6
ROD_MESHES = ((8, 3), (16, 3), (32, 3))
CRANK_MESHES = ((16, 1), (16, 3), (16, 6), (16, 12))
#: Rayleigh (stiffness-proportional) damping beta [s] of both links: 0 is the FMU's default, the paper's model
DAMPINGS = (0.0, 1e-5)


def _reference_spec():
    formulation, rod, modes, h = GRIDS[NAME].reference
    return rod, _crank(NAME, formulation, modes), h


def run(label, rod, crank, h, beta):
    """The FMU's run of one load (Model E, ``rod``/``crank`` elements, step h, damping beta), cached."""
    load = next(ld for ld in family(NAME) if ld.label == label)
    return cached_run(CACHE_DIR, f"{label}_{rod}_{crank}_h{h:g}_b{beta:g}", lambda: checked(
        run_load(NAME, load, "pinned_frame", rod, 0, h, GRIDS[NAME], crank_elements=crank, rod_damping=beta,
                 crank_damping=beta), f"{label} at {rod}/{crank} elements, h {h:g}, beta {beta:g}"))


def _d(a, b):
    return relative_error(a, b, OUTPUT)


def _order(coarse, fine, ratio=2.0):
    return math.log(coarse / fine) / math.log(ratio) if coarse > 0 and fine > 0 else math.nan


def _pct(x):
    return f"{100 * x:.3g} %"


def measure(label, beta, log=None):
    """dict(time=[(h, h/2, difference)], rod=..., crank=..., reference=[(what, difference)])."""
    say = log or (lambda *_: None)
    rod, crank = TIME_MESH
    runs = [run(label, rod, crank, h, beta) for h in TIME_STEPS]
    time_rows = [(h0, h1, _d(a, b)) for h0, h1, a, b in zip(TIME_STEPS, TIME_STEPS[1:], runs, runs[1:])]
    say(f"{label} beta {beta:g}: time sweep done")
    meshes = {}
    for m in ROD_MESHES + CRANK_MESHES:
        meshes[m] = run(label, *m, MESH_STEP, beta)
    rod_rows = [(a, b, _d(meshes[a], meshes[b])) for a, b in zip(ROD_MESHES, ROD_MESHES[1:])]
    crank_rows = [(a, b, _d(meshes[a], meshes[b])) for a, b in zip(CRANK_MESHES, CRANK_MESHES[1:])]
    say(f"{label} beta {beta:g}: mesh sweep done")
    r, c, h = _reference_spec()
    ref = run(label, r, c, h, beta)
    refined = [(f"crank {2 * c} el", run(label, r, 2 * c, h, beta)),
               (f"h {1e6 * h / 2:.3g} us", run(label, r, c, h / 2, beta)),
               (f"rod {2 * r}, crank {2 * c} el, h {1e6 * h / 2:.3g} us", run(label, 2 * r, 2 * c, h / 2, beta))]
    say(f"{label} beta {beta:g}: reference refinements done")
    if beta != 0.0:
        refined.append(("(the damping itself: the undamped reference)", run(label, r, c, h, 0.0)))
    return dict(time=time_rows, rod=rod_rows, crank=crank_rows, reference=[(w, _d(ref, x)) for w, x in refined])


def _sweep_lines(rows, fmt, ratio):
    """Table rows (coarse vs fine, difference, order); the order where a row refines as the one before it
    (``ratio``: the refinement factor of a row)."""
    lines = []
    for k, (a, b, d) in enumerate(rows):
        same = k and math.isclose(ratio(rows[k - 1]), ratio(rows[k]))
        order = f"{_order(rows[k - 1][2], d, ratio(rows[k])):.2f}" if same else ""
        lines.append(f"| {fmt(a)} vs {fmt(b)} | {_pct(d)} | {order} |")
    return lines


def write_page(path=PAGE, log=None):
    stamp = provenance_markdown("python -m ancf_studies selection convergence")
    r, c, h = _reference_spec()
    us = lambda x: f"{1e6 * x:.3g} us"                       # noqa: E731
    mesh = lambda m: f"{m[0]}/{m[1]}"                         # noqa: E731
    lines = ["# How the SliderCrank rows converge", "", stamp, "",
             "Model E (pinned frame, Eq. 16-27), the FMU's run with the torque held over each "
             f"{1e3 * FMU_STEP:g} ms communication step, rho_inf {RHO_INF:g}. Every number is a difference between "
             "two runs as the accuracy measures it: max over the run of the rod midpoint deflection's difference at "
             "the communication points, over its peak. Order: of successive differences under the same refinement "
             "factor. Damping: Rayleigh beta of both links (0: the paper's undamped model, the FMU's default). "
             f"The family's reference: {r} rod and {c} crank elements at h = {us(h)}.", "",
             "Undamped, every step of the torque excites modes of both links that nothing damps, and the "
             "deflection carries them over the whole run: a run meets the reference only where it holds their "
             "amplitude and phase for the whole run. Damping changes the response itself (the last row of each "
             "damped reference table).", ""]
    measured = {(beta, label): measure(label, beta, log) for beta in DAMPINGS for label in LOADS}
    for beta in DAMPINGS:
        orders = [_order(a[2], b[2]) for (b_, label), m in measured.items() if b_ == beta
                  for a, b in zip(m["time"], m["time"][1:])]
        finite = [o for o in orders if math.isfinite(o)]
        if finite:
            lines.insert(-1, f"Observed orders in h at damping beta = {beta:g} s, over every load and halving: "
                             f"{min(finite):.2f} to {max(finite):.2f} (the method's is 2).")
    lines += ["## Summary", "",
              f"| load | damping beta [s] | h {us(TIME_STEPS[0])} vs {us(TIME_STEPS[1])} | time order, last | "
              f"rod {mesh(ROD_MESHES[-2])} vs {mesh(ROD_MESHES[-1])} | crank {mesh(CRANK_MESHES[1])} vs "
              f"{mesh(CRANK_MESHES[2])} | reference vs refined once more |", "|---|---|---|---|---|---|---|"]
    for (beta, label), m in measured.items():
        t = m["time"]
        lines.append(f"| {label} | {beta:g} | {_pct(t[0][2])} | {_order(t[-2][2], t[-1][2]):.2f} | "
                     f"{_pct(m['rod'][-1][2])} | {_pct(m['crank'][1][2])} | {_pct(m['reference'][2][1])} |")
    lines.append("")
    for beta in DAMPINGS:
        lines += [f"## Damping beta = {beta:g} s", ""]
        for label in LOADS:
            m = measured[beta, label]
            lines += [f"### {label}", "",
                      f"Internal step at {mesh(TIME_MESH)} rod/crank elements:", "",
                      "| h | difference | order |", "|---|---|---|"]
            lines += _sweep_lines(m["time"], us, lambda row: row[0] / row[1])
            lines += ["", f"Elements (rod/crank) at h = {us(MESH_STEP)}:", "",
                      "| mesh | difference | order |", "|---|---|---|"]
            lines += _sweep_lines(m["rod"], mesh, lambda row: row[1][0] / row[0][0])
            lines += _sweep_lines(m["crank"], mesh, lambda row: row[1][1] / row[0][1])
            lines += ["", "The family's reference against itself refined:", "", "| refined | difference |", "|---|---|"]
            lines += [f"| {w} | {_pct(d)} |" for w, d in m["reference"]] + [""]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return path
