"""The error of holding the input over a communication step: the master's share of the error, outside the
FMU's ``accuracy``.

For every SliderCrank load of the family and every communication step, the same configuration (``MODEL``)
is run twice: with the torque as a continuous function of time, and sampled at every communication point
and held over the step (as ``fmpy simulate`` does). Their difference, max over the run of |y_held - y| /
max |y| of rod_midpoint_deflection, is the holding error; the configuration's own discretisation error is
common to both runs and cancels to first order. ``step_for(accuracy)`` is the largest tabulated
communication step whose holding error is within the accuracy on every training load.

    python -m ancf_studies selection holding          # docs/selection/family/holding.csv
"""
from __future__ import annotations

import math
import os
import time
from typing import Dict, List

from .errors import relative_error
from .load_family import TRAINING, family
from .runs import run
from .selection_family import FAMILY_DIR
from .selection_gen import fmu_run

#: the configuration of both runs: Model E, 8 rod elements, 3 crank elements, h = 25 us
MODEL = dict(model="E", formulation="pinned_frame", elements=8, modes=0, crank_elements=3, h_max=2.5e-5,
             rho_inf=0.7)
STEPS = (1e-4, 2e-4, 4e-4, 8e-4, 1.6e-3, 3.2e-3)
OUTPUT = "rod_midpoint_deflection"
HOLDING_CSV = os.path.join(FAMILY_DIR, "holding.csv")


def generate(steps=STEPS, loads=None, log=None) -> List[dict]:
    loads = family("slider-crank") if loads is None else loads
    rows = []
    for load in loads:
        t0 = time.time()
        cont, _, rec = run("slider-crank", MODEL["model"], dt_out=1e-4, h_max=MODEL["h_max"],
                           rho_inf=MODEL["rho_inf"], elements=MODEL["elements"], modes=0,
                           crank_elements=MODEL["crank_elements"], formulation=MODEL["formulation"],
                           crank_torque=load.torque)
        for step in steps:
            held, _, _ = fmu_run("slider-crank", step, "held", crank_torque=load.torque, **MODEL)
            rows.append(dict(load=load.label, shape=load.shape, split=load.split, amplitude=load.amplitude,
                             fmu_step=step, error=relative_error(held, cont, OUTPUT)))
        if log:
            log(f"holding [{load.label}] {time.time() - t0:.1f} s: "
                + " ".join(f"{r['fmu_step']:g}:{r['error']:.3g}" for r in rows[-len(steps):]))
    return rows


def write(rows, path=HOLDING_CSV):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    import csv
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()} for r in rows)
    from .provenance import write_sidecar
    write_sidecar(path)
    return path


def read(path=HOLDING_CSV) -> List[dict]:
    import csv
    with open(path, newline="") as f:
        return [dict(r, fmu_step=float(r["fmu_step"]), error=float(r["error"]), amplitude=float(r["amplitude"]))
                for r in csv.DictReader(f)]


def worst_by_step(rows) -> Dict[float, float]:
    out: Dict[float, float] = {}
    for r in rows:
        out[r["fmu_step"]] = max(out.get(r["fmu_step"], 0.0), r["error"])
    return dict(sorted(out.items()))


def step_for(accuracy, rows=None) -> float:
    """The largest tabulated communication step whose holding error is <= ``accuracy`` on every training load
    (nan: none); the held-out loads only check it."""
    worst = worst_by_step([r for r in (read() if rows is None else rows) if r["split"] == TRAINING])
    ok = [s for s, e in worst.items() if e <= accuracy]
    return max(ok) if ok else math.nan
