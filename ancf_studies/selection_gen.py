"""The measured rows of model selection and the FMUs' selection table: the writer half of
``ancf_model.selection`` (which reads the table and chooses).

``generate_records(mechanism)`` runs the work-precision study's axes (formulations, elements, modes, steps;
``record.selection.grid``) in the load cases of the mechanism's record (``record.selection.cases``), one row
per output (``record.selection.outputs``), against the reference of the measured rows
(``record.selection.reference``, run by ``references.reference_run``); for a mechanism whose FMU has an
input (the slider-crank) also as the FMU runs under a master (``fmu_run``: the input sampled at every
communication point, held or interpolated). ``write_table_module`` writes the table the FMUs read,
``ancf_model/selection_table.py`` (an FMU bundles only .py modules), for ``selection_choice.write_table``
from the load family's rows, with the margins learned on them.

    python -m ancf_studies selection generate slider-crank spin-up-simo spin-up-wu   # docs/selection/*.csv
    python -m ancf_studies selection family slider-crank spin-up-simo spin-up-wu     # docs/selection/family/*.csv
    python -m ancf_studies selection family-table                                   # ancf_model/selection_table.py
    python -m ancf_studies selection select slider-crank rod_midpoint_deflection 0.03
"""
from __future__ import annotations

import csv
import math
import os
import statistics
import time
from typing import Dict, List, Sequence

import numpy as np

from ancf_model import drives
from ancf_model.mechanisms import RECORDS, mechanism
from ancf_model.mechanisms.record import SelectionGrid
from ancf_model.results import structured
from ancf_model.selection import fmu_selection, model_letter, select_model
from ancf_model.simulation import Simulation
from .errors import relative_error
from .provenance import write_sidecar
from .references import reference_run
from .runs import build, run

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OWN_DIR = os.path.join(ROOT, "docs", "selection")        # generate_records' CSVs
TABLE_MODULE = os.path.join(ROOT, "ancf_model", "selection_table.py")

#: the columns of a study CSV (the work-precision study's schema; extra columns are kept)
STUDY_COLUMNS = ("mechanism", "model", "formulation", "elements", "modes", "crank_elements", "method", "h_max",
                 "rho_inf", "tol", "newton_tol", "fmu_step", "input_mode", "coordinates", "reduced", "steps",
                 "jacobians", "cpu_time", "error", "error_final", "output", "status", "reason")
#: the formulations of generate_records (generalised-alpha, rho_inf ``RHO_INF``)
FORMULATION_NAMES = ("pinned_frame", "cma_average_strain", "cma_takahashi_shimizu", "cma_nonlinear_strain")
#: the spectral radius of the rows (the library's default: it damps the step-frequency noise of the multipliers)
RHO_INF = 0.7


def generated():
    """The mechanisms with measured rows (a selection grid in their record)."""
    return tuple(name for name, r in RECORDS.items() if r.selection is not None and r.selection.grid is not None)


def tabled():
    """The mechanisms in the FMUs' table: those with rows and an FMU (in alphabetical order)."""
    return tuple(sorted(name for name in generated() if RECORDS[name].fmu is not None))


def outputs(name):
    """The converged outputs a selection of ``name`` is made on (``record.selection.outputs``)."""
    return RECORDS[name].selection.outputs


def load_cases(name) -> Dict[str, dict]:
    """label -> mechanism keyword arguments of the record's load cases ("" is the nominal case)."""
    return {label: dict(params) for label, params in RECORDS[name].selection.cases}


def write_records(path, records: Sequence[dict]):
    """Write rows with the study columns first (then any extra keys), and their provenance sidecar."""
    extra = sorted({k for r in records for k in r} - set(STUDY_COLUMNS))
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(STUDY_COLUMNS) + extra, extrasaction="ignore")
        w.writeheader()
        for r in records:
            w.writerow({k: ("" if v is None else (repr(v) if isinstance(v, float) else v)) for k, v in r.items()})
    write_sidecar(path)


def case_parameters(name, case: dict) -> dict:
    """Mechanism keyword arguments of a case: ``crank_torque_amplitude`` becomes the mechanism's torque law
    (``record.loads``) with that amplitude."""
    out = dict(case)
    amp = out.pop("crank_torque_amplitude", None)
    if amp is not None:
        law = next(law for law in RECORDS[name].loads if law.target == "crank_torque")
        out["crank_torque"] = getattr(drives, law.law)(**{**law.kwargs, "amplitude": amp})
    return out


def reference(name, t_end=None, dt_out=None, **params):
    """The reference of the measured rows of ``name`` (``record.selection.reference``) for the physical
    parameters ``params`` (e.g. another crank torque law): a structured result array."""
    return reference_run(name, t_end, dt_out, spec=RECORDS[name].selection.reference, **params)[0]


def _final_error(result, ref, output):
    y_ref = np.interp(result["t"][-1], ref["t"], ref[output])
    return float(abs(result[output][-1] - y_ref) / np.max(np.abs(ref[output])))


def _communication_points(t_end, fmu_step, law):
    """Every ``fmu_step``, plus the law's cut (an input event)."""
    n = int(round(t_end / fmu_step))
    points = {round(k * fmu_step, 12) for k in range(n + 1)}
    cut = getattr(law, "t_off", None)
    if cut is not None and 0 < cut < t_end:
        points.add(float(cut))
    return sorted(points)


def fmu_run(name: str, fmu_step: float, input_mode: str = "held", *, model=None, formulation=None,
            elements=None, modes=None, crank_elements=None, method="generalized_alpha", h_max=1e-3, rho_inf=RHO_INF,
            tol=1e-6, t_end=None, crank_torque=None, **params):
    """The mechanism as its FMU runs when a master drives it like ``fmpy simulate`` with the cross-check
    input (``record.fmu.input``, its law in ``record.loads``): communication points every ``fmu_step`` (plus
    the law's cut, an input event), the law sampled at each point (the value after the cut at the cut) and
    held over the step (``"held"``), or given with the slope to the next point (``"interpolated"``).
    Returns (result, simulation, cpu_time)."""
    record = mechanism(name).record
    if record.fmu is None or record.fmu.input != "crank_torque":
        raise ValueError(f"mechanism: FMU runs are emulated for 'slider-crank' only, got {name!r}")
    if input_mode not in ("held", "interpolated"):
        raise ValueError(f"input_mode must be 'held' or 'interpolated', got {input_mode!r}")
    t_end = record.run.t_end if t_end is None else t_end
    law = crank_torque if crank_torque is not None else \
        next(getattr(drives, x.law)(**x.kwargs) for x in record.loads if x.target == record.fmu.input)
    if crank_elements is not None:
        params["crank_elements"] = crank_elements
    system = build(name, model, elements, modes, formulation=formulation, crank_torque="input", **params)
    sim = Simulation(system, method=method, rho_inf=rho_inf, h_max=h_max, tol=tol)
    points = _communication_points(t_end, fmu_step, law)
    eps = 1e-12
    rows = [[0.0] + list(sim.outputs().values())]
    start = time.process_time()
    for t0, t1 in zip(points[:-1], points[1:]):
        u0 = law(t0 + eps)                                    # after an event: the value after it
        slope = (law(t1 - eps) - u0) / (t1 - t0) if input_mode == "interpolated" else 0.0
        sim.set_input(record.fmu.input, u0, slope)
        res = sim.advance_to(t1)
        if not res.success:
            raise RuntimeError(f"simulation failed: {res.message}")
        rows.append([t1] + list(sim.outputs().values()))
    return structured(("t",) + system.output_names, rows), sim, time.process_time() - start


def _configurations(name, grid, formulations):
    models = mechanism(name).models
    for formulation in formulations:
        for elements in grid.elements:
            for modes in grid.modes:
                letter = model_letter(formulation, modes)
                crank = models[letter]["crank"][0] if "crank" in models[letter] else None
                yield letter, formulation, elements, modes, crank


def _timed_run(name, config, h, condition, grid, rho_inf, t_end, params, repeats):
    """One configuration at step h under ``condition`` (fmu_step, input mode; fmu_step None: a library run,
    repeated ``repeats`` times): (result, simulation, CPU times, status, reason)."""
    letter, formulation, elements, modes, crank = config
    fmu_step, mode = condition
    extra = {"crank_elements": crank} if crank is not None else {}
    times, result, status, reason, sim = [], None, "ok", "", None
    for _ in range(repeats):
        try:
            if fmu_step is None:
                # outputs at a multiple of the step (Simulation.run lands on every output time)
                result, sim, rec = run(name, letter, t_end=t_end, dt_out=max(grid.dt_out, h), h_max=h, rho_inf=rho_inf,
                                       elements=elements, modes=modes, formulation=formulation, **extra, **params)
                if rec["status"] != "ok":
                    status, reason = "failed", rec["status"]
                times.append(rec["cpu_time"])
            else:
                result, sim, cpu = fmu_run(name, fmu_step, mode, model=letter, formulation=formulation,
                                           elements=elements, modes=modes, h_max=min(h, fmu_step), rho_inf=rho_inf,
                                           t_end=t_end, crank_elements=crank, **params)
                times.append(cpu)
        except (RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
            status, reason = "failed", str(exc)
        if status != "ok":
            break
    return result, sim, times, status, reason


def _output_rows(base, condition, measured, ref, outs):
    """The rows of one measured configuration, one per output."""
    result, sim, times, status, reason = measured
    counters = sim.integrator.counters if sim is not None else {}
    system = sim.system if sim is not None else None
    ok = status == "ok" and result is not None
    return [dict(base, fmu_step=condition[0], input_mode=condition[1],
                 coordinates=None if system is None else system.n_coordinates,
                 reduced=None if system is None else system.n_reduced,
                 steps=counters.get("steps"), jacobians=counters.get("factorizations"),
                 newton_iterations=counters.get("newton_iterations"), cpu_time=statistics.median(times) if times else math.nan,
                 error=relative_error(result, ref, out) if ok else math.nan,
                 error_final=_final_error(result, ref, out) if ok else math.nan,
                 output=out, status=status, reason=reason) for out in outs]


def generate_records(name: str, *, formulations=FORMULATION_NAMES, grid=None, cases=None, rho_inf=RHO_INF,
                     repeats=3, t_end=None, log=None) -> List[dict]:
    """Our own rows in the study's schema, plus a ``case`` column: every formulation on every mesh of
    ``grid`` (default ``record.selection.grid``; a ``SelectionGrid`` or a dict of its fields: flexible-body
    elements and modes, the crank at the model's mesh) at every generalised-alpha step, in every case of
    ``cases`` (default ``load_cases(name)``), one row per output of ``record.selection.outputs``: a library run
    (CPU time: the median of ``repeats`` in the nominal case) and the FMU conditions of ``grid``. Each case
    has its own reference. A failed run is a row with status "failed" and its reason."""
    grid = RECORDS[name].selection.grid if grid is None else grid
    grid = grid if isinstance(grid, SelectionGrid) else SelectionGrid(**grid)
    cases = load_cases(name) if cases is None else cases
    outs = outputs(name)
    records = []
    for label, case in cases.items():
        params = case_parameters(name, case)
        ref = reference(name, t_end=t_end, dt_out=grid.ref_dt_out, **params)
        for config in _configurations(name, grid, formulations):
            letter, formulation, elements, modes, crank = config
            for h in grid.steps:
                base = dict(mechanism=name, model=letter, formulation=formulation, elements=elements,
                            modes=modes, crank_elements=crank, method="generalized_alpha", h_max=h, rho_inf=rho_inf,
                            tol=1e-6, newton_tol=1e-7, case=label)
                for condition in [(None, "")] + list(grid.conditions):
                    n = repeats if (condition[0] is None and not label) else 1
                    measured = _timed_run(name, config, h, condition, grid, rho_inf, t_end, params, n)
                    rows = _output_rows(base, condition, measured, ref, outs)
                    records += rows
                    if log is not None:
                        r, (fmu_step, mode) = rows[0], condition
                        log(f"{name} [{label or 'nominal'}] {letter} {formulation:22s} {elements} el {modes} m "
                            f"h {h:g} {'library' if fmu_step is None else f'fmu {fmu_step:g} {mode}':22s} "
                            f"cpu {r['cpu_time']:.3f} err {r['error']:.4g} {r['status']} {r['reason'][:60]}")
    return records


# ------------------------------------------------------------------------------- the table module
def write_table_module(path, doc, used, keys_of, table, **extra):
    """The table module: the docstring lines ``doc`` and the configurations per mechanism, then
    ``SOURCES``, any ``extra`` constants, ``ERROR_KEYS`` and ``TABLE``."""
    mechanisms = list(table)
    lines = ['"""' + doc[0]] + doc[1:]
    lines += [f"    {m}: {used[m]} ({len(table[m])} configurations)" for m in mechanisms]
    lines += ['"""', f"SOURCES = {used!r}"] + [f"{k} = {v!r}" for k, v in extra.items()] + ["ERROR_KEYS = {"]
    lines += [f"    {m!r}: {keys_of[m]!r}," for m in mechanisms]
    lines += ["}", "TABLE = {"]
    for mech in mechanisms:
        lines.append(f"    {mech!r}: [")
        lines += [f"        {row!r}," for row in table[mech]]
        lines.append("    ],")
    lines.append("}")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


# ------------------------------------------------------------------------------- the command line
def add_arguments(p):
    """The ``selection`` command of ``python -m ancf_studies``: generate, table, select."""
    sub = p.add_subparsers(dest="selection_command", required=True)
    g = sub.add_parser("generate", help="our own rows in the study schema (docs/selection/<mechanism>.csv)")
    g.add_argument("mechanisms", nargs="+", choices=sorted(generated()))
    g.add_argument("--out", default=OWN_DIR)
    g.add_argument("--repeats", type=int, default=3)
    g.add_argument("--rho-inf", type=float, default=RHO_INF)
    sub.add_parser("table", help="write ancf_model/selection_table.py from the load family's rows (as family-table)")
    fam = sub.add_parser("family", help="rows on the load family (docs/selection/family/<mechanism>.csv)")
    fam.add_argument("mechanisms", nargs="+", choices=("slider-crank", "spin-up-simo", "spin-up-wu"))
    sub.add_parser("holding", help="the error of holding the input (docs/selection/family/holding.csv)")
    sub.add_parser("family-table", help="ancf_model/selection_table.py from the load family's rows")
    sub.add_parser("family-page", help="docs/selection/family.md and its charts")
    sub.add_parser("convergence", help="docs/selection/convergence.md: how the SliderCrank rows converge")
    s = sub.add_parser("select", help="print the cheapest configuration meeting a tolerance")
    s.add_argument("mechanism")
    s.add_argument("output", nargs="+")
    s.add_argument("tolerance", type=float)
    s.add_argument("--fmu", action="store_true", help="under the FMU's conditions, with its reserve")


def command(args, log):
    """Run the ``selection`` command; ValueError for a request nothing meets."""
    if args.selection_command == "generate":
        for mech in args.mechanisms:
            records = generate_records(mech, repeats=args.repeats, rho_inf=args.rho_inf, log=log)
            path = os.path.join(args.out, f"{mech}.csv")
            write_records(path, records)
            print(f"wrote {path} ({len(records)} rows)")
    elif args.selection_command == "family":
        from . import selection_family
        selection_family.command(args.mechanisms, log=log)
    elif args.selection_command == "holding":
        from . import holding
        print(f"wrote {holding.write(holding.generate(log=log))}")
    elif args.selection_command in ("family-table", "table"):
        from . import selection_choice
        for mech, src in selection_choice.write_table().items():
            print(f"{mech}: {src}")
        print(f"wrote {TABLE_MODULE}")
    elif args.selection_command == "family-page":
        from . import selection_page
        print(f"wrote {selection_page.write_page()}")
    elif args.selection_command == "convergence":
        from . import selection_convergence
        print(f"wrote {selection_convergence.write_page(log=log)}")
    else:
        if args.fmu:
            sel = fmu_selection(args.mechanism, args.tolerance)
        else:
            sel = select_model(args.mechanism, args.output, args.tolerance)
        print(sel.describe())
    return 0
