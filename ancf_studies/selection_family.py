"""The selection data on the load family (``load_family``): every configuration of a grid on every load,
against the converged response to the input as the FMU receives it.

A SliderCrank row is the FMU as a master drives it (``selection_gen.fmu_run``): the load's torque sampled
at every communication point (``FMU_STEP``, the DefaultExperiment step) and held over the step; its
reference is the reference configuration (``REFERENCE``) driven by the same held input, so the error of a
row is the model's and the integrator's, not the holding's (that one is the master's choice:
``holding``). A SpinUp row is the library run of its built-in drive law (no input to hold). The error is
the accuracy's measure: max over the run of |y - y_ref| / max |y_ref| of each ``ACCURACY_OUTPUTS`` output.

    python -m ancf_studies selection family slider-crank spin-up-simo spin-up-wu   # docs/selection/family/*.csv
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass
from typing import List, Tuple

import numpy as np

from ancf_model.mechanisms import RECORDS
from ancf_model.selection import model_letter
from .errors import relative_error
from .load_family import family
from .runs import run
from .selection_gen import ROOT, fmu_run, write_records

FAMILY_DIR = os.path.join(ROOT, "docs", "selection", "family")
CACHE_DIR = os.path.join(ROOT, "results", "reference_cache", "family")
#: the outputs the accuracy is measured on (``record.fmu.accuracy_outputs``)
ACCURACY_OUTPUTS = {name: RECORDS[name].fmu.accuracy_outputs for name in ("slider-crank", "spin-up-simo",
                                                                          "spin-up-wu")}
#: the SliderCrank rows' communication step [s] (the DefaultExperiment step)
FMU_STEP = RECORDS["slider-crank"].fmu.step
RHO_INF = 0.7


@dataclass(frozen=True)
class Grid:
    """(formulation, elements, modes) meshes, each with its generalised-alpha steps; the reference."""
    meshes: Tuple[Tuple[str, int, int, Tuple[float, ...]], ...]
    reference: Tuple[str, int, int, float]      # formulation, elements, modes, h
    t_end: float
    dt_out: float


#: the grids (sized in docs/selection/family.md: the generation time on this machine). Steps go in factors of
#: 2 through the FMUs' default steps (SliderCrank 2 ms, run at the 1.6 ms communication step; SpinUp 10 ms)
#: and SpinUp's up to 40 ms (its first bending mode is below 1 Hz). Left out as dominated in the previous
#: generation: Model B with 2 modes on 8 and 16 elements (the errors of 1 mode at a higher cost) and
#: SliderCrank steps below 62.5 us (the errors there are the reference's own).
_SC_STEPS = (2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4)
_SU_STEPS = (4e-2, 2e-2, 1e-2, 5e-3, 2.5e-3)
GRIDS = {
    "slider-crank": Grid(
        meshes=tuple(("pinned_frame", e, 0, _SC_STEPS + ((6.25e-5,) if e >= 16 else ())) for e in (4, 8, 16))
        + tuple(("cma_average_strain", 4, m, _SC_STEPS) for m in (0, 2))
        + tuple(("cma_average_strain", e, m, _SC_STEPS + ((6.25e-5,) if e >= 16 else ()))
                for e in (8, 16) for m in (0, 1)),
        reference=("pinned_frame", 32, 0, 3.90625e-6), t_end=1.6, dt_out=FMU_STEP),
    **{name: Grid(
        meshes=tuple(("cma_nonlinear_strain", e, m, _SU_STEPS + ((1.25e-3,) if e >= 8 else ()))
                     for e in (1, 2, 4, 8) for m in (0, 1, 2))
        + tuple(("cma_average_strain", e, m, _SU_STEPS) for e in (1, 2, 4) for m in (1, 2)),
        reference=("cma_nonlinear_strain", 16, 0, 1e-3), t_end=30.0, dt_out=0.04)
       for name in ("spin-up-simo", "spin-up-wu")},
}


def in_fmu_table(name, row) -> bool:
    """Whether a row is one the FMU runs as measured: every SliderCrank row (an FMU run at its communication
    step); a SpinUp row (a library run) when its step is no longer than the FMU's DefaultExperiment step,
    within which every doStep sub-steps. Longer steps are data for masters with longer communication steps,
    not the FMU's table."""
    return name == "slider-crank" or row["h_max"] <= RECORDS[name].fmu.step * (1.0 + 1e-9)


def _crank(name, formulation, modes):
    """The crank's elements of the slider-crank's model (the mechanism's default for that letter)."""
    if name != "slider-crank":
        return None
    from ancf_model.mechanisms import mechanism
    letter = model_letter(formulation, modes)
    return mechanism(name).models[letter]["crank"][0]


def run_load(name, load, formulation, elements, modes, h, grid, fmu_step=FMU_STEP, crank_elements=None,
             **params):
    """(result, CPU time, status) of one configuration on one load (SliderCrank: the torque held over
    ``fmu_step``; its crank at ``crank_elements``, default the model's). ``params``: more of the
    mechanism's arguments (e.g. a damping)."""
    letter = model_letter(formulation, modes)
    try:
        if name == "slider-crank":
            crank = _crank(name, formulation, modes) if crank_elements is None else crank_elements
            result, _, cpu = fmu_run(name, fmu_step, "held", model=letter, formulation=formulation,
                                     elements=elements, modes=modes, crank_elements=crank,
                                     h_max=min(h, fmu_step), rho_inf=RHO_INF, t_end=grid.t_end,
                                     crank_torque=load.torque, **params)
            return result, cpu, "ok"
        result, _, rec = run(name, letter, t_end=grid.t_end, dt_out=grid.dt_out, h_max=h, rho_inf=RHO_INF,
                             elements=elements, modes=modes, formulation=formulation, **load.kwargs, **params)
        return result, rec["cpu_time"], rec["status"]
    except (RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
        return None, math.nan, f"failed: {exc}"


def reference(name, load, grid=None, fmu_step=FMU_STEP, spec=None):
    """The converged response of ``load`` (``spec``: formulation, elements, modes, h; default the grid's
    reference) to the same input (SliderCrank: held over ``fmu_step``), cached under results/ (keyed by
    mechanism, load label, step and reference)."""
    grid = GRIDS[name] if grid is None else grid
    formulation, elements, modes, h = grid.reference if spec is None else spec
    step = f"_dt{fmu_step:g}" if name == "slider-crank" else f"_out{grid.dt_out:g}"
    key = f"{name}_{load.label}_{formulation}{elements}_{modes}_h{h:g}_t{grid.t_end:g}{step}"
    return cached_run(CACHE_DIR, key, lambda: checked(run_load(name, load, formulation, elements, modes, h, grid,
                                                               fmu_step), f"reference of {name} on {load.label!r}"))


def checked(measured, what):
    """The result of ``run_load``'s (result, CPU time, status); RuntimeError naming ``what`` if it failed."""
    result, _, status = measured
    if result is None or status != "ok":
        raise RuntimeError(f"{what} failed: {status}")
    return result


def cached_run(directory, key, compute):
    """The result array saved under ``directory`` for ``key`` (made a file name), else ``compute()``, saved."""
    path = os.path.join(directory, "".join(c if c.isalnum() or c in "._-" else "_" for c in key) + ".npy")
    if os.path.isfile(path):
        return np.load(path)
    result = compute()
    os.makedirs(directory, exist_ok=True)
    np.save(path, result)
    return result


def generate(name, loads=None, grid=None, log=None) -> List[dict]:
    """Rows (study columns + case = load label, split, shape, amplitude): every mesh and step of the grid on
    every load, one row per accuracy output."""
    grid = GRIDS[name] if grid is None else grid
    loads = family(name) if loads is None else loads
    outs = ACCURACY_OUTPUTS[name]
    rows = []
    for load in loads:
        t0 = time.time()
        ref = reference(name, load, grid)
        if log:
            log(f"{name} [{load.label}] reference {time.time() - t0:.1f} s")
        for formulation, elements, modes, steps in grid.meshes:
            for h in steps:
                result, cpu, status = run_load(name, load, formulation, elements, modes, h, grid)
                ok = result is not None and status == "ok"
                for out in outs:
                    rows.append(dict(
                        mechanism=name, model=model_letter(formulation, modes), formulation=formulation,
                        elements=elements, modes=modes, crank_elements=_crank(name, formulation, modes),
                        method="generalized_alpha", h_max=h, rho_inf=RHO_INF, tol=1e-6, newton_tol=1e-7,
                        fmu_step=FMU_STEP if name == "slider-crank" else None,
                        input_mode="held" if name == "slider-crank" else "", cpu_time=cpu,
                        error=relative_error(result, ref, out) if ok else math.nan, output=out,
                        status="ok" if ok else "failed", reason="" if ok else status, case=load.label,
                        split=load.split, shape=load.shape, amplitude=load.amplitude))
                if log:
                    log(f"  {model_letter(formulation, modes)} {formulation:20s} {elements:2d} el {modes} m "
                        f"h {h:<9g} cpu {cpu:7.3f} err {rows[-1]['error']:.4g}")
    return rows


def write(name, rows, out_dir=FAMILY_DIR):
    path = os.path.join(out_dir, f"{name}.csv")
    write_records(path, rows)
    return path


def command(mechanisms, out_dir=FAMILY_DIR, log=print):
    start = time.time()
    for name in mechanisms:
        t0 = time.time()
        rows = generate(name, log=log)
        path = write(name, rows, out_dir)
        wall = time.time() - t0
        with open(path.replace(".csv", ".timing.json"), "w") as f:
            json.dump(dict(wall_seconds=round(wall, 1), rows=len(rows), loads=len(family(name)),
                           configurations=sum(len(m[3]) for m in GRIDS[name].meshes)), f, indent=1)
        log(f"wrote {path} ({len(rows)} rows, {wall:.0f} s wall)")
    log(f"total {time.time() - start:.0f} s wall")
