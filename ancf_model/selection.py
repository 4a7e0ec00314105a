"""Model no more than a scene needs: the cheapest configuration that meets a tolerance, from measured data.

``select_model(mechanism, output, tolerance)`` returns the cheapest configuration (formulation, elements,
modes, integrator, step) whose measured error meets ``tolerance``, with its margin (the measured error
against the tolerance). The measurements are the rows this module generates (``generate_records``, one CSV
per mechanism in ``docs/selection/``, columns ``STUDY_COLUMNS``): the work-precision study's axes
(formulations, elements, modes, steps) run by the same runner (``studies.run``) in three load cases each, one
row per output, so that a configuration right at one load by coincidence is not chosen. (The study's own
CSVs in ``docs/studies/`` hold one case and are for the charts.) The rows the FMUs
need are compiled into a Python module, ``selection_table.py`` (an FMU bundles only .py modules), by

    python -m ancf_model.selection table          # reads the CSVs, writes ancf_model/selection_table.py
    python -m ancf_model.selection generate slider-crank spin-up-simo spin-up-wu    # our own rows
    python -m ancf_model.selection select slider-crank rod_midpoint_deflection 0.03

and ``select_model`` reads that table unless given ``records`` or ``study_dir``.

A row's ``error`` is the largest error over the run relative to the peak of the reference output
(``studies.relative_error``), against the converged reference of that mechanism. A row with an
``fmu_step`` describes an FMU run as a master drives it: the input sampled at every communication point
(``fmu_step``) and held over the step (``input_mode = "held"``, what ``fmpy simulate`` does), or given with
its slope (``"interpolated"``, fmi2SetRealInputDerivatives). A row without one is a library run with the
input as a continuous function of time. ``conditions`` chooses which of them a selection must meet (all of
them at once); the cost of a configuration is the CPU time of its library run (median of repeats), or of
its slowest FMU run when there is no library row.

Only this module's top imports are used by the FMUs (the generator imports the studies lazily), so that an
FMU bundles ``selection.py`` and ``selection_table.py`` and not the study code.
"""
from __future__ import annotations

import csv
import functools
import math
import os
from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

#: the columns of a study CSV (the work-precision study's schema; extra columns are kept)
STUDY_COLUMNS = ("mechanism", "model", "formulation", "elements", "modes", "crank_elements", "method", "h_max",
                 "rho_inf", "tol", "newton_tol", "fmu_step", "input_mode", "coordinates", "reduced", "steps",
                 "jacobians", "cpu_time", "error", "error_final", "output", "status", "reason")
_FLOATS = ("h_max", "rho_inf", "tol", "newton_tol", "fmu_step", "cpu_time", "error", "error_final")
_INTS = ("elements", "modes", "crank_elements", "coordinates", "reduced", "steps", "jacobians")

#: outputs whose references converge (the issue's outputs, plus the slider position and the drive torque).
#: The crank speed and the slider velocity of the slider-crank are left out: after the torque cut the
#: crank's own undamped vibration makes even the reference differ from its half mesh by 22 % (crank speed).
OUTPUTS = {
    "slider-crank": ("rod_midpoint_deflection", "crank_angle", "slider_position"),
    "four-bar": ("coupler_midpoint_deflection", "crank_angle"),
    "spin-up-simo": ("tip_transverse_deflection", "tip_longitudinal_deflection", "hub_drive_torque"),
    "spin-up-wu": ("tip_transverse_deflection", "tip_longitudinal_deflection", "hub_drive_torque"),
    "cantilever": ("tip_deflection", "tip_axial_displacement"),
}

#: a library run (the input a continuous function of time)
LIBRARY = (None, "")

#: the conditions the SliderCrank FMU's "auto" model must meet: its DefaultExperiment step and 1 ms, the
#: input sampled and held over each step (fmpy simulate)
FMU_DEFAULT_STEP = {"slider-crank": 1.6e-3}
FMU_CONDITIONS = {"slider-crank": ((1.6e-3, "held"), (1e-3, "held"))}

#: the letter of the paper's model for a formulation (pinned frame: A with modes, E without)
_LETTER = {"cma_average_strain": "B", "cma_takahashi_shimizu": "C", "cma_nonlinear_strain": "D",
           "cma_constant_bending": "C"}

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
OWN_DIR = os.path.join(ROOT, "docs", "selection")        # generate_records' CSVs
TABLE_MODULE = os.path.join(HERE, "selection_table.py")


def model_letter(formulation: str, modes: int) -> str:
    if formulation == "pinned_frame":
        return "A" if modes else "E"
    return _LETTER.get(formulation, "?")


# ------------------------------------------------------------------------------- records
def _typed(row: dict) -> dict:
    out = dict(row)
    for key in _FLOATS:
        value = out.get(key)
        if value in (None, "", "nan", "None"):
            out[key] = None if key in ("fmu_step", "newton_tol") else math.nan
        else:
            out[key] = float(value)
    for key in _INTS:
        value = out.get(key)
        out[key] = None if value in (None, "", "None", "nan") else int(float(value))
    out["input_mode"] = out.get("input_mode") or ""
    out["case"] = out.get("case") or ""
    if out["fmu_step"] is not None and not math.isfinite(out["fmu_step"]):
        out["fmu_step"] = None
    return out


def read_records(path) -> List[dict]:
    """Rows of a study CSV, typed (numbers as float/int, blanks as None or nan)."""
    with open(path, newline="") as f:
        return [_typed(row) for row in csv.DictReader(f)]


def write_records(path, records: Sequence[dict]):
    """Write rows with the study columns first (then any extra keys)."""
    extra = sorted({k for r in records for k in r} - set(STUDY_COLUMNS))
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(STUDY_COLUMNS) + extra, extrasaction="ignore")
        w.writeheader()
        for r in records:
            w.writerow({k: ("" if v is None else (repr(v) if isinstance(v, float) else v)) for k, v in r.items()})


def study_file(mechanism: str, study_dir: Optional[str] = None) -> Optional[str]:
    """The CSV of ``mechanism`` in ``study_dir`` (default docs/selection: the rows of ``generate_records``, every
    configuration in three load cases). The work-precision study's CSVs (docs/studies) hold one case per
    configuration and one row per configuration (not per output), so they are charts, not selection data."""
    path = os.path.join(study_dir or OWN_DIR, f"{mechanism}.csv")
    return path if os.path.isfile(path) else None


def table_records(mechanism: str) -> List[dict]:
    """The rows of ``mechanism`` in the generated ``selection_table`` module ([] if it has none)."""
    try:
        from . import selection_table
    except ImportError:
        return []
    data = selection_table.TABLE.get(mechanism)
    if not data:
        return []
    keys = selection_table.ERROR_KEYS[mechanism]
    n = len(TABLE_CONFIG)
    rows = []
    for entry in data:
        config = dict(zip(TABLE_CONFIG, entry[:n]), mechanism=mechanism)
        for (output, fmu_step, input_mode, case), error in zip(keys, entry[n:]):
            if error is None:
                continue
            rows.append(dict(config, output=output, fmu_step=fmu_step, input_mode=input_mode, case=case,
                             error=math.inf if error < 0 else error, status="ok" if error >= 0 else "failed"))
    return rows


# ------------------------------------------------------------------------------- selection
@dataclass(frozen=True)
class Selection:
    """The cheapest configuration meeting ``tolerance`` on ``outputs`` under ``conditions``."""
    mechanism: str
    outputs: Tuple[str, ...]
    tolerance: float
    safety: float
    model: str
    formulation: str
    elements: int
    modes: int
    crank_elements: Optional[int]
    method: str
    h_max: float
    rho_inf: float
    tol: float
    cpu_time: float
    error: float                      # the largest measured error over the outputs and conditions
    errors: Dict[Tuple[str, Optional[float], str, str], float] = field(default_factory=dict)
    conditions: Tuple[Tuple[Optional[float], str], ...] = (LIBRARY,)
    cases: Tuple[str, ...] = ("",)
    candidates: int = 0               # configurations measured under every condition
    feasible: int = 0                 # of which meet the tolerance

    @property
    def margin(self) -> float:
        """tolerance - measured error (> 0: met; the larger, the surer)."""
        return self.tolerance - self.error

    @property
    def ratio(self) -> float:
        """tolerance / measured error (> 1: met)."""
        return self.tolerance / self.error if self.error > 0 else math.inf

    def run_kwargs(self) -> dict:
        """Keyword arguments of ``studies.run(mechanism, **kwargs)`` for this configuration."""
        kw = dict(model=self.model, formulation=self.formulation, elements=self.elements, modes=self.modes,
                  method=self.method, h_max=self.h_max, rho_inf=self.rho_inf, tol=self.tol)
        if self.crank_elements is not None:
            kw["crank_elements"] = self.crank_elements
        return kw

    def describe(self) -> str:
        crank = f", crank {self.crank_elements} el" if self.crank_elements is not None else ""
        step = f"h = {self.h_max:g} s" if self.method == "generalized_alpha" else f"tol = {self.tol:g}"
        return (f"{self.model} ({self.formulation}), {self.elements} el, {self.modes} modes{crank}, {self.method} "
                f"{step}: error {100 * self.error:.3g} % against tolerance {100 * self.tolerance:.3g} % "
                f"(margin {100 * self.margin:.3g} points, tolerance/error {self.ratio:.2f}), "
                f"CPU {self.cpu_time:.3g} s; {self.feasible} of {self.candidates} configurations meet it")


def _key(r: dict):
    return (r.get("model"), r.get("formulation"), r.get("elements"), r.get("modes"), r.get("crank_elements"),
            r.get("method"), r.get("h_max"), r.get("rho_inf"), r.get("tol"), r.get("newton_tol"))


def _condition(r: dict):
    step = r.get("fmu_step")
    return (None, "") if step is None else (round(float(step), 12), r.get("input_mode") or "held")


def _norm_conditions(conditions):
    if conditions is None:
        return (LIBRARY,)
    out = []
    for c in conditions:
        step, mode = (c, "held") if isinstance(c, (int, float)) or c is None else c
        out.append((None, "") if step is None else (round(float(step), 12), mode or "held"))
    return tuple(out)


def select_model(mechanism: str, output, tolerance: float, *, conditions=None, records=None,
                 study_dir: Optional[str] = None, methods: Optional[Iterable[str]] = None,
                 formulations: Optional[Iterable[str]] = None, cases: Optional[Iterable[str]] = None,
                 require=None, safety: float = 1.0, name: str = "tolerance") -> Selection:
    """The cheapest measured configuration whose error on ``output`` (a name or several) is at most
    ``tolerance / safety`` (relative to the output's peak) under every one of ``conditions``, in every case
    (``cases``, labels of the ``case`` column; default: all the data has, "" being the nominal case).

    ``conditions``: None (library runs) or a sequence of ``(fmu_step, input_mode)`` (``fmu_step`` None for
    the library run; ``input_mode`` "held" or "interpolated"). ``require``: explicit (condition, case)
    pairs instead of every condition in every case. ``records``: rows to choose from (default:
    the ``study_dir`` CSV, else the generated ``selection_table``). ``methods``, ``formulations``: restrict
    the choice. ``safety`` >= 1 demands a reserve (the FMUs use 1.25). Raises ValueError naming the
    parameter when nothing meets it (with the best measured error) or the data do not cover the request
    (``name``: what to call the tolerance in that message, e.g. an FMU's "accuracy").
    """
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"{name} must be a finite number > 0 (relative, e.g. 0.03), got {tolerance!r}")
    if not (isinstance(safety, (int, float)) and math.isfinite(safety) and safety >= 1):
        raise ValueError(f"safety must be a finite number >= 1, got {safety!r}")
    outputs = (output,) if isinstance(output, str) else tuple(output)
    if not outputs:
        raise ValueError("output must name at least one output")
    conds = _norm_conditions(conditions)
    if require is not None:
        require = [(_norm_conditions([c])[0], k or "") for c, k in require]
        conds = tuple(dict.fromkeys(c for c, _ in require))
    source = "the given records"
    if records is None:
        if study_dir is not None:
            path = study_file(mechanism, study_dir)
            if path is None:
                raise ValueError(f"mechanism {mechanism!r}: no {mechanism}.csv in {study_dir}")
            records, source = read_records(path), path
        else:
            records, source = table_records(mechanism), "ancf_model/selection_table.py"
    rows = [r for r in records if r.get("mechanism", mechanism) == mechanism]
    if not rows:
        raise ValueError(f"mechanism {mechanism!r} has no measurements in {source}; measured: "
                         f"{sorted({r.get('mechanism') for r in records}) or 'none'}")
    known = sorted({r.get("output") for r in rows})
    bad = [o for o in outputs if o not in known]
    if bad:
        raise ValueError(f"output {bad[0]!r} of {mechanism} is not measured in {source}; measured: {known}")
    if methods is not None:
        methods = set(methods)
        rows = [r for r in rows if r.get("method") in methods]
    if formulations is not None:
        formulations = set(formulations)
        rows = [r for r in rows if r.get("formulation") in formulations]
    all_cases = sorted({r.get("case") or "" for r in rows})
    case_list = tuple(all_cases if cases is None else cases)
    if require is not None:
        case_list = tuple(dict.fromkeys(k for _, k in require))
    missing = [c for c in case_list if c not in all_cases]
    if missing:
        raise ValueError(f"cases: {missing} not measured for {mechanism}; measured: {all_cases}")
    groups: Dict[tuple, Dict[tuple, dict]] = {}
    for r in rows:
        if r.get("output") in outputs:
            groups.setdefault(_key(r), {})[(r["output"],) + _condition(r) + (r.get("case") or "",)] = r
    pairs = require if require is not None else [(c, k) for c in conds for k in case_list]
    limit = tolerance / safety
    best, best_any, candidates, feasible = None, None, 0, 0
    for key, cell in groups.items():
        errors, costs, complete = {}, [], True
        for out in outputs:
            for cond, case in pairs:
                r = cell.get((out,) + cond + (case,))
                if r is None:
                    complete = False
                    break
                ok = (r.get("status") or "ok") == "ok" and math.isfinite(r["error"])
                errors[(out,) + cond + (case,)] = r["error"] if ok else math.inf
                costs.append((cond == LIBRARY and case == case_list[0], r["cpu_time"]))
            if not complete:
                break
        if not complete:
            continue
        candidates += 1
        library = [c for is_lib, c in costs if is_lib and math.isfinite(c)]
        cost = sorted(library)[len(library) // 2] if library else max(c for _, c in costs)
        err = max(errors.values())
        item = (cost, err, key, errors)
        if best_any is None or err < best_any[1]:
            best_any = item
        if err <= limit:
            feasible += 1
            if best is None or (cost, err) < (best[0], best[1]):
                best = item
    what = " and ".join(outputs)
    where = ", ".join("library run" if c == LIBRARY else f"FMU step {c[0]:g} s {c[1]}" for c in conds)
    where += f"; cases {', '.join(c or 'nominal' for c in case_list)}" if case_list != ("",) else ""
    if candidates == 0:
        raise ValueError(f"conditions: no configuration of {mechanism} is measured for {what} under {where} "
                         f"in {source}")
    if best is None:
        e = best_any[1]
        raise ValueError(f"{name} = {tolerance:g} cannot be met for {what} of {mechanism} ({where}"
                         f"{', safety %g' % safety if safety != 1 else ''}): the best measured error is "
                         f"{100 * e:.3g} % ({_describe_key(best_any[2])}); choose {name} >= {e * safety:.3g}")
    cost, err, key, errors = best
    model, formulation, elements, modes, crank, method, h_max, rho_inf, tol, _ = key
    return Selection(mechanism, outputs, float(tolerance), float(safety), model or model_letter(formulation, modes),
                     formulation, int(elements), int(modes), crank, method, float(h_max), float(rho_inf), float(tol),
                     float(cost), float(err), errors, conds, case_list, candidates, feasible)


def _describe_key(key) -> str:
    model, formulation, elements, modes, crank, method, h_max, rho_inf, tol, _ = key
    crank = f", crank {crank} el" if crank is not None else ""
    return f"{model} {formulation} {elements} el {modes} modes{crank}, {method} h {h_max:g}"


def fmu_requirements(mechanism: str, records=None):
    """The (condition, case) pairs an FMU's ``model = "auto"`` must meet: the library run in every measured
    case (the model's own accuracy over the range of loads or speeds) and, in the nominal case, the FMU's
    conditions (SliderCrank: the cross-check torque sampled and held over 1.6 ms and over 1 ms steps). The
    error of a held input grows with the speed of the motion (at twice the nominal torque, holding it over
    1.6 ms costs at least 4.9 %, whatever the model), so the FMU conditions are required at the nominal
    load only."""
    rows = table_records(mechanism) if records is None else records
    cases = sorted({r.get("case") or "" for r in rows if r.get("mechanism", mechanism) == mechanism}) or [""]
    return [(LIBRARY, c) for c in cases] + [(c, "") for c in FMU_CONDITIONS.get(mechanism, ())]


def fmu_selection(mechanism: str, accuracy: float, records=None) -> Selection:
    """The configuration an FMU's ``model = "auto"`` uses: ``select_model`` on the mechanism's converged
    outputs under ``fmu_requirements``, with the reserve ``safety = 1.25`` (our reference and exudyn's
    differ by 0.56 % of the rod deflection's peak after the torque cut). From the generated table
    (``records`` None) it is computed once per (mechanism, accuracy): an FMU asks at import and at every
    instantiation."""
    if records is None and isinstance(accuracy, (int, float)):
        return _table_fmu_selection(mechanism, accuracy)
    return _fmu_selection(mechanism, accuracy, records)


def _fmu_selection(mechanism, accuracy, records):
    return select_model(mechanism, OUTPUTS[mechanism], accuracy, records=records,
                        require=fmu_requirements(mechanism, records), safety=1.25, name="accuracy")


@functools.lru_cache(maxsize=None)
def _table_fmu_selection(mechanism, accuracy):
    return _fmu_selection(mechanism, accuracy, None)


# ------------------------------------------------------------------------------- generating rows
#: the meshes and steps of generate_records (generalised-alpha, rho_inf 0.9)
FORMULATION_NAMES = ("pinned_frame", "cma_average_strain", "cma_takahashi_shimizu", "cma_nonlinear_strain")
GRID = {
    "slider-crank": dict(elements=(1, 2, 4, 8), modes=(0, 1, 2, 3), steps=(4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4),
                         dt_out=1e-3, ref_dt_out=1e-4,
                         conditions=((1e-2, "held"), (1.6e-3, "held"), (1e-3, "held"), (1.6e-3, "interpolated"))),
    "spin-up-simo": dict(elements=(1, 2, 4, 8), modes=(0, 1, 2), steps=(1e-2, 5e-3, 2.5e-3), dt_out=0.05,
                         ref_dt_out=0.05, conditions=()),
    "spin-up-wu": dict(elements=(1, 2, 4, 8), modes=(0, 1, 2), steps=(1e-2, 5e-3, 2.5e-3), dt_out=0.05,
                       ref_dt_out=0.05, conditions=()),
    "cantilever": dict(elements=(1, 2, 5, 10), modes=(0, 1, 2), steps=(2e-2, 1e-2, 5e-3), dt_out=0.05,
                       ref_dt_out=0.05, conditions=()),
}

#: the cases of generate_records: the nominal case ("") and loads or speeds around it. A selection must
#: meet its tolerance in every case measured (a configuration accurate at one load only, by coincidence,
#: is not chosen: Model D with one rod element is 1.8 % off at the nominal torque, 14 % at 1.5 times it)
CASES = {
    "slider-crank": {"": {}, "crank_torque_amplitude=0.005": dict(crank_torque_amplitude=0.005),
                     "crank_torque_amplitude=0.02": dict(crank_torque_amplitude=0.02)},
    "spin-up-simo": {"": {}, "omega_s=4": dict(omega_s=4.0), "omega_s=8": dict(omega_s=8.0)},
    "spin-up-wu": {"": {}, "omega_s=3": dict(omega_s=3.0), "omega_s=5": dict(omega_s=5.0)},
    "cantilever": {"": {}, "F0=0.045": dict(F0=0.045), "F0=0.18": dict(F0=0.18)},
}


def case_parameters(case: dict) -> dict:
    """Mechanism keyword arguments of a case (``crank_torque_amplitude`` becomes the paper's torque law with
    that amplitude)."""
    out = dict(case)
    amp = out.pop("crank_torque_amplitude", None)
    if amp is not None:
        from .drives import crank_torque_law
        out["crank_torque"] = crank_torque_law(amplitude=amp)
    return out


#: the flexible-body meshes and steps of the selection's references: the figures' earlier references, coarser
#: than the work-precision study's (studies.REFERENCES; the slider-crank's changes by 0.36 % of its peak after
#: the torque cut when its elements are halved, against 0.13 % for the study's), and cheap enough for the
#: held-out cases the tests run
_REFERENCE = {"slider-crank": dict(elements=32, h_max=6.25e-5, crank_elements=3),
              "four-bar": dict(elements=48, h_max=6.25e-5),
              "spin-up-simo": dict(elements=16, h_max=1e-3), "spin-up-wu": dict(elements=16, h_max=1e-3),
              "cantilever": dict(elements=80, h_max=5e-3)}


def reference_run(mechanism: str, t_end=None, dt_out=None, **params):
    """The converged reference of ``mechanism`` (its conventional model on the ``_REFERENCE`` mesh and step) for
    the physical parameters ``params`` (e.g. another crank torque law): a structured result array."""
    from . import studies
    spec = _REFERENCE[mechanism]
    mech = studies.mechanism(mechanism)
    extra = {"crank_elements": spec["crank_elements"]} if "crank_elements" in spec else {}
    result, _, record = studies.run(mechanism, mech.reference_model, t_end=t_end, dt_out=dt_out,
                                    h_max=spec["h_max"], elements=spec["elements"], modes=0, **extra, **params)
    if result is None:
        raise RuntimeError(f"reference run of {mechanism} failed: {record['status']}")
    return result


def _final_error(result, ref, output):
    import numpy as np
    y_ref = np.interp(result["t"][-1], ref["t"], ref[output])
    return float(abs(result[output][-1] - y_ref) / np.max(np.abs(ref[output])))


def fmu_run(mechanism: str, fmu_step: float, input_mode: str = "held", *, model=None, formulation=None,
            elements=None, modes=None, crank_elements=None, method="generalized_alpha", h_max=1e-3, rho_inf=0.9,
            tol=1e-6, t_end=None, crank_torque=None, **params):
    """The slider-crank as its FMU runs when a master drives it like ``fmpy simulate`` with the cross-check
    input: communication points every ``fmu_step`` (plus the torque cut, an input event), the torque law
    sampled at each point (the value after the cut at the cut) and held over the step (``"held"``), or given
    with the slope to the next point (``"interpolated"``). Returns (result, simulation, cpu_time)."""
    import time

    from . import studies
    from .drives import crank_torque_law
    from .results import structured
    from .simulation import Simulation
    if mechanism != "slider-crank":
        raise ValueError(f"mechanism: FMU runs are emulated for 'slider-crank' only, got {mechanism!r}")
    if input_mode not in ("held", "interpolated"):
        raise ValueError(f"input_mode must be 'held' or 'interpolated', got {input_mode!r}")
    mech = studies.mechanism(mechanism)
    t_end = mech.t_end if t_end is None else t_end
    law = crank_torque_law() if crank_torque is None else crank_torque
    if crank_elements is not None:
        params["crank_elements"] = crank_elements
    system = studies.build(mechanism, model, elements, modes, formulation=formulation, crank_torque="input",
                           **params)
    sim = Simulation(system, method=method, rho_inf=rho_inf, h_max=h_max, tol=tol)
    n = int(round(t_end / fmu_step))
    points = {round(k * fmu_step, 12) for k in range(n + 1)}
    cut = getattr(law, "t_off", None)
    if cut is not None and 0 < cut < t_end:
        points.add(float(cut))
    points = sorted(points)
    eps = 1e-12
    names = ("t",) + system.output_names
    rows = [[0.0] + list(sim.outputs().values())]
    start = time.process_time()
    for t0, t1 in zip(points[:-1], points[1:]):
        u0 = law(t0 + eps)                                    # after an event: the value after it
        slope = (law(t1 - eps) - u0) / (t1 - t0) if input_mode == "interpolated" else 0.0
        sim.set_input("crank_torque", u0, slope)
        res = sim.advance_to(t1)
        if not res.success:
            raise RuntimeError(f"simulation failed: {res.message}")
        rows.append([t1] + list(sim.outputs().values()))
    return structured(names, rows), sim, time.process_time() - start


def _configurations(mechanism, grid, formulations):
    from .mechanisms import MECHANISMS
    models = MECHANISMS[mechanism].models
    for formulation in formulations:
        for elements in grid["elements"]:
            for modes in grid["modes"]:
                letter = model_letter(formulation, modes)
                crank = models[letter]["crank"][0] if "crank" in models[letter] else None
                yield letter, formulation, elements, modes, crank


def generate_records(mechanism: str, *, formulations=FORMULATION_NAMES, grid=None, cases=None, rho_inf=0.9,
                     repeats=3, t_end=None, log=None) -> List[dict]:
    """Our own rows in the study's schema (until the work-precision study's CSV replaces them), plus a
    ``case`` column: every formulation on every mesh of ``grid`` (flexible-body elements and modes; the crank
    at the model's mesh) at every generalised-alpha step, in every case of ``cases`` (default ``CASES``),
    one row per output of ``OUTPUTS``: a library run (CPU time: the median of ``repeats`` in the nominal
    case) and, for the slider-crank, the FMU conditions of ``grid``. Each case has its own reference. A
    failed run is a row with status "failed" and its reason."""
    import statistics

    import numpy as np

    from . import studies
    grid = dict(GRID[mechanism] if grid is None else grid)
    cases = CASES[mechanism] if cases is None else cases
    outputs = OUTPUTS[mechanism]
    records = []
    for label, case in cases.items():
        params = case_parameters(case)
        ref = reference_run(mechanism, t_end=t_end, dt_out=grid["ref_dt_out"], **params)
        for letter, formulation, elements, modes, crank in _configurations(mechanism, grid, formulations):
            for h in grid["steps"]:
                base = dict(mechanism=mechanism, model=letter, formulation=formulation, elements=elements,
                            modes=modes, crank_elements=crank, method="generalized_alpha", h_max=h, rho_inf=rho_inf,
                            tol=1e-6, newton_tol=1e-7, case=label)
                extra = {"crank_elements": crank} if crank is not None else {}
                runs = [(None, "")] + list(grid.get("conditions", ()))
                for fmu_step, mode in runs:
                    times, result, status, reason, sim = [], None, "ok", "", None
                    for rep in range(repeats if (fmu_step is None and not label) else 1):
                        try:
                            if fmu_step is None:
                                # outputs at a multiple of the step (Simulation.run lands on every output time)
                                dt_out = max(grid["dt_out"], h)
                                result, sim, rec = studies.run(mechanism, letter, t_end=t_end, dt_out=dt_out,
                                                               h_max=h, rho_inf=rho_inf, elements=elements,
                                                               modes=modes, formulation=formulation, **extra,
                                                               **params)
                                if rec["status"] != "ok":
                                    status, reason = "failed", rec["status"]
                                times.append(rec["cpu_time"])
                            else:
                                result, sim, cpu = fmu_run(mechanism, fmu_step, mode, model=letter,
                                                           formulation=formulation, elements=elements, modes=modes,
                                                           h_max=min(h, fmu_step), rho_inf=rho_inf, t_end=t_end,
                                                           crank_elements=crank, **params)
                                times.append(cpu)
                        except (RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
                            status, reason = "failed", str(exc)
                        if status != "ok":
                            break
                    counters = sim.integrator.counters if sim is not None else {}
                    system = sim.system if sim is not None else None
                    for out in outputs:
                        ok = status == "ok" and result is not None
                        records.append(dict(base, fmu_step=fmu_step, input_mode=mode,
                                            coordinates=None if system is None else system.n_coordinates,
                                            reduced=None if system is None else system.n_reduced,
                                            steps=counters.get("steps"), jacobians=counters.get("factorizations"),
                                            cpu_time=statistics.median(times) if times else math.nan,
                                            error=studies.relative_error(result, ref, out) if ok else math.nan,
                                            error_final=_final_error(result, ref, out) if ok else math.nan,
                                            output=out, status=status, reason=reason))
                    if log is not None:
                        r = records[-len(outputs)]
                        log(f"{mechanism} [{label or 'nominal'}] {letter} {formulation:22s} {elements} el {modes} m "
                            f"h {h:g} {'library' if fmu_step is None else f'fmu {fmu_step:g} {mode}':22s} "
                            f"cpu {r['cpu_time']:.3f} err {r['error']:.4g} {status} {reason[:60]}")
    return records


# ------------------------------------------------------------------------------- the table module
#: per configuration in selection_table.py: these fields, then one error per ERROR_KEYS entry (None: not
#: measured, -1: the run failed); cpu_time is the configuration's cost as select_model ranks it
TABLE_CONFIG = ("model", "formulation", "elements", "modes", "crank_elements", "method", "h_max", "rho_inf", "tol",
                "newton_tol", "cpu_time")
#: the FMU step conditions kept in the table (the 10 ms held runs are in the CSV only)
TABLE_CONDITIONS = (LIBRARY, (1.6e-3, "held"), (1e-3, "held"), (1.6e-3, "interpolated"))


def write_table(mechanisms: Sequence[str] = ("slider-crank", "spin-up-simo", "spin-up-wu"),
                study_dir: Optional[str] = None, path: str = TABLE_MODULE) -> Dict[str, str]:
    """Write ``selection_table.py`` from the study CSVs (``study_file``): every configuration with its cost
    and its errors on ``OUTPUTS`` under the ``TABLE_CONDITIONS`` in every case. Returns {mechanism: CSV}."""
    table, keys_of, used = {}, {}, {}
    keep = {_norm_conditions([c])[0] for c in TABLE_CONDITIONS}
    for mech in mechanisms:
        src = study_file(mech, study_dir)
        if src is None:
            raise FileNotFoundError(f"no study CSV for {mech} in {study_dir or OWN_DIR}; run "
                                    f"'python -m ancf_model.selection generate {mech}' or the study first")
        rows = [r for r in read_records(src) if r.get("output") in OUTPUTS[mech] and _condition(r) in keep]
        keys = sorted({(r["output"],) + _condition(r) + (r.get("case") or "",) for r in rows},
                      key=lambda k: (OUTPUTS[mech].index(k[0]), k[1] or 0.0, k[2], k[3]))
        index = {k: i for i, k in enumerate(keys)}
        configs: Dict[tuple, list] = {}
        costs: Dict[tuple, list] = {}
        for r in rows:
            key = _key(r)
            errs = configs.setdefault(key, [None] * len(keys))
            ok = (r.get("status") or "ok") == "ok" and math.isfinite(r["error"])
            errs[index[(r["output"],) + _condition(r) + (r.get("case") or "",)]] = \
                float(f"{r['error']:.4g}") if ok else -1.0
            costs.setdefault(key, []).append((_condition(r) != LIBRARY, r.get("case") or "", r["cpu_time"]))
        entries = []
        for key, errs in configs.items():
            c = sorted(costs[key])
            cost = c[0][2] if c else math.nan
            entries.append(tuple(key) + (float(f"{cost:.4g}"),) + tuple(errs))
        table[mech], keys_of[mech] = entries, keys
        used[mech] = os.path.relpath(src, ROOT)
    lines = ['"""Generated by ``python -m ancf_model.selection table`` from the study CSVs; do not edit.',
             "", "The measured configurations ``select_model`` and the FMUs' ``model = \"auto\"`` choose from:"]
    lines += [f"    {m}: {used[m]} ({len(table[m])} configurations)" for m in mechanisms]
    lines += ['"""', f"SOURCES = {used!r}", "ERROR_KEYS = {"]
    lines += [f"    {m!r}: {keys_of[m]!r}," for m in mechanisms]
    lines += ["}", "TABLE = {"]
    for mech in mechanisms:
        lines.append(f"    {mech!r}: [")
        lines += [f"        {row!r}," for row in table[mech]]
        lines.append("    ],")
    lines.append("}")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return used


def main(argv=None) -> int:
    import argparse
    import sys
    p = argparse.ArgumentParser(prog="python -m ancf_model.selection",
                                description="Measured rows for model selection, the FMUs' selection table, and "
                                            "select_model on the command line.")
    sub = p.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("generate", help="our own rows in the study schema (docs/selection/<mechanism>.csv)")
    g.add_argument("mechanisms", nargs="+", choices=sorted(GRID))
    g.add_argument("--out", default=OWN_DIR)
    g.add_argument("--repeats", type=int, default=3)
    t = sub.add_parser("table", help="write ancf_model/selection_table.py from the CSVs")
    t.add_argument("--study-dir", default=None, help="directory of <mechanism>.csv (default: docs/selection)")
    s = sub.add_parser("select", help="print the cheapest configuration meeting a tolerance")
    s.add_argument("mechanism")
    s.add_argument("output", nargs="+")
    s.add_argument("tolerance", type=float)
    s.add_argument("--fmu", action="store_true", help="under the FMU's conditions, with its reserve")
    args = p.parse_args(argv)
    if args.cmd == "generate":
        for mech in args.mechanisms:
            records = generate_records(mech, repeats=args.repeats, log=lambda m: print(m, file=sys.stderr))
            path = os.path.join(args.out, f"{mech}.csv")
            write_records(path, records)
            print(f"wrote {path} ({len(records)} rows)")
    elif args.cmd == "table":
        for mech, src in write_table(study_dir=args.study_dir).items():
            print(f"{mech}: {src}")
        print(f"wrote {TABLE_MODULE}")
    else:
        try:
            if args.fmu:
                sel = fmu_selection(args.mechanism, args.tolerance)
            else:
                sel = select_model(args.mechanism, args.output, args.tolerance)
        except ValueError as exc:
            p.error(str(exc))
        print(sel.describe())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
