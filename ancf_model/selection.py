"""Model no more than a scene needs: the cheapest configuration that meets a tolerance, from measured data.

``select_model(mechanism, output, tolerance)`` returns the cheapest configuration (formulation, elements,
modes, integrator, step) whose measured error meets ``tolerance``, with its margin (the measured error
against the tolerance). The measurements are rows of a study CSV (the work-precision study's schema, one
row per configuration, output, load case and FMU condition), compiled for the FMUs into the generated
module ``selection_table.py`` (an FMU bundles only .py modules); ``select_model`` reads that table unless
given ``records`` or ``study_dir``. The rows and the table are written by the studies
(``python -m ancf_studies selection generate|table``, ``ancf_studies.selection_gen``).

A row's ``error`` is the largest error over the run relative to the peak of the reference output, against
the converged reference of that mechanism. A row with an ``fmu_step`` describes an FMU run as a master
drives it: the input sampled at every communication point (``fmu_step``) and held over the step
(``input_mode = "held"``, what ``fmpy simulate`` does), or given with its slope (``"interpolated"``,
fmi2SetRealInputDerivatives). A row without one is a library run with the input as a continuous function of
time. ``conditions`` chooses which of them a selection must meet (all of them at once); the cost of a
configuration is the CPU time of its library run (median of repeats), or of its slowest FMU run when there
is no library row.

``fmu_selection`` is what an FMU's ``model = "auto"`` uses: the outputs its accuracy is the error of
(``record.fmu.accuracy_outputs``) in every training load of the studies' load family, with the margin the
studies learned for the accuracy (``accuracy_margin``; the table's ``MARGINS``); below the table's reach a
ValueError names the smallest accuracy it can promise (``promise``). The FMUs bundle this module,
``selection_table.py`` and the mechanism records.
"""
from __future__ import annotations

import csv
import functools
import math
import os
from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Optional, Tuple

from .mechanisms import RECORDS

_FLOATS = ("h_max", "rho_inf", "tol", "newton_tol", "fmu_step", "cpu_time", "error", "error_final")
_INTS = ("elements", "modes", "crank_elements", "coordinates", "reduced", "steps", "jacobians")

#: a library run (the input a continuous function of time)
LIBRARY = (None, "")

#: mechanism -> the DefaultExperiment step of its FMU (``record.fmu.step``)
FMU_DEFAULT_STEP = {name: r.fmu.step for name, r in RECORDS.items() if r.fmu is not None}

#: the letter of the paper's model for a formulation (pinned frame: A with modes, E without)
_LETTER = {"cma_average_strain": "B", "cma_takahashi_shimizu": "C", "cma_nonlinear_strain": "D",
           "cma_constant_bending": "C"}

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


def study_file(mechanism: str, study_dir: str) -> Optional[str]:
    """The CSV of ``mechanism`` in ``study_dir`` (None if there is none). The rows model selection is made
    on hold every configuration in several load cases, one row per output (the studies write them to
    docs/selection); the work-precision study's CSVs (docs/studies) hold one case per configuration and are
    for the charts."""
    path = os.path.join(study_dir, f"{mechanism}.csv")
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


def nominal_case(mechanism: str) -> str:
    """The table's case of the mechanism's nominal run (the record's loads; ``selection_table.NOMINAL_CASES``),
    "" for a table without one (its library rows of the record's loads)."""
    try:
        from . import selection_table
    except ImportError:
        return ""
    return getattr(selection_table, "NOMINAL_CASES", {}).get(mechanism, "")


#: per configuration in selection_table.py: these fields, then one error per ERROR_KEYS entry (None: not
#: measured, -1: the run failed); cpu_time is the configuration's cost as select_model ranks it
TABLE_CONFIG = ("model", "formulation", "elements", "modes", "crank_elements", "method", "h_max", "rho_inf", "tol",
                "newton_tol", "cpu_time")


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
        """Keyword arguments of a mechanism run (``Mechanism`` keyword arguments and ``Simulation`` options, as
        ``ancf_studies.runs.run(mechanism, **kwargs)`` takes them) for this configuration."""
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


def _source(mechanism, records, study_dir):
    """(rows, where they come from): ``records``, else the ``study_dir`` CSV, else the generated table."""
    if records is not None:
        return records, "the given records"
    if study_dir is not None:
        path = study_file(mechanism, study_dir)
        if path is None:
            raise ValueError(f"mechanism {mechanism!r}: no {mechanism}.csv in {study_dir}")
        return read_records(path), path
    return table_records(mechanism), "ancf_model/selection_table.py"


def _measured(cell, outputs, pairs, case_list):
    """(errors, costs) of one configuration's rows ``cell`` on every output under every (condition, case) of
    ``pairs`` (a failed run's error is inf; a cost is (the nominal library run?, CPU time)); None when a row
    is missing (the configuration is no candidate)."""
    errors, costs = {}, []
    for out in outputs:
        for cond, case in pairs:
            r = cell.get((out,) + cond + (case,))
            if r is None:
                return None
            ok = (r.get("status") or "ok") == "ok" and math.isfinite(r["error"])
            errors[(out,) + cond + (case,)] = r["error"] if ok else math.inf
            costs.append((cond == LIBRARY and case == case_list[0], r["cpu_time"]))
    return errors, costs


def _rank(groups, outputs, pairs, case_list, limit):
    """(the cheapest configuration within ``limit``, the most accurate one, the number of candidates, the
    number within the limit); a configuration is (cost, error, key, errors). The cost is the median CPU time
    of its nominal library runs, else its slowest run."""
    best, best_any, candidates, feasible = None, None, 0, 0
    for key, cell in groups.items():
        measured = _measured(cell, outputs, pairs, case_list)
        if measured is None:
            continue
        errors, costs = measured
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
    return best, best_any, candidates, feasible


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
    records, source = _source(mechanism, records, study_dir)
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
    best, best_any, candidates, feasible = _rank(groups, outputs, pairs, case_list, tolerance / safety)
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
                         f"{100 * e:.3g} % ({_describe_key(best_any[2])}); choose {name} >= "
                         f"{_round_up(e * safety):.3g}")
    cost, err, key, errors = best
    model, formulation, elements, modes, crank, method, h_max, rho_inf, tol, _ = key
    return Selection(mechanism, outputs, float(tolerance), float(safety), model or model_letter(formulation, modes),
                     formulation, int(elements), int(modes), crank, method, float(h_max), float(rho_inf), float(tol),
                     float(cost), float(err), errors, conds, case_list, candidates, feasible)


def _round_up(x: float, digits: int = 3) -> float:
    """x rounded up to ``digits`` significant digits: the smallest such value that is still >= x (a
    tolerance named in a message must itself be accepted)."""
    if not (math.isfinite(x) and x > 0):
        return x
    scale = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    up = math.ceil(x / scale - 1e-9) * scale
    return up if up >= x else up + scale


def _describe_key(key) -> str:
    model, formulation, elements, modes, crank, method, h_max, rho_inf, tol, _ = key
    crank = f", crank {crank} el" if crank is not None else ""
    return f"{model} {formulation} {elements} el {modes} modes{crank}, {method} h {h_max:g}"


def fmu_requirements(mechanism: str, records=None):
    """The (condition, case) pairs an FMU's ``model = "auto"`` must meet: every measured case (the training
    loads of the selection's load family) under the condition it was measured in (SliderCrank: the input
    held over the DefaultExperiment step, its reference driven by the same held input; SpinUp: its
    built-in drive, no input)."""
    rows = table_records(mechanism) if records is None else records
    rows = [r for r in rows if r.get("mechanism", mechanism) == mechanism]
    pairs = sorted({(_condition(r), r.get("case") or "") for r in rows}, key=lambda p: (p[0][0] or 0.0, p[1]))
    return pairs or [(LIBRARY, "")]


def accuracy_outputs(mechanism: str) -> Tuple[str, ...]:
    """The outputs an FMU's ``accuracy`` is the relative error of (``record.fmu.accuracy_outputs``)."""
    fmu = RECORDS[mechanism].fmu
    return tuple(fmu.accuracy_outputs) if fmu is not None and fmu.accuracy_outputs else \
        tuple(RECORDS[mechanism].selection.outputs)


def margins(mechanism: str) -> Tuple[Tuple[float, float], ...]:
    """((accuracy level, margin), ...) of the generated table, levels ascending ((): none)."""
    try:
        from . import selection_table
    except ImportError:
        return ()
    return tuple(sorted(getattr(selection_table, "MARGINS", {}).get(mechanism, ())))


def accuracy_margin(mechanism: str, accuracy: float, table=None) -> float:
    """The margin the training errors are multiplied by at ``accuracy``: that of the smallest tabulated
    level >= accuracy (the largest level's above it). The studies learn one per level from the training
    loads by leaving one load out at a time (docs/selection/family.md); 1 without a table."""
    table = margins(mechanism) if table is None else tuple(sorted(table))
    if not table:
        return 1.0
    for level, margin in table:
        if accuracy <= level:
            return float(margin)
    return float(table[-1][1])


def promise(error: float, table) -> float:
    """The smallest accuracy a configuration with training error ``error`` meets under the margins
    ``table`` (``accuracy_margin``): the smallest a with error * margin(a) <= a (inf: none)."""
    table = tuple(sorted(table)) or ((math.inf, 1.0),)
    lower = 0.0
    for level, margin in table + ((math.inf, table[-1][1]),):
        need = error * margin                      # the interval (lower, level] has this margin
        if need <= level:
            return need if need > lower else lower * (1.0 + 1e-9)
        lower = level
    return math.inf


def fmu_selection(mechanism: str, accuracy: float, records=None, table=None) -> Selection:
    """The configuration an FMU's ``model = "auto"`` uses: ``select_model`` on ``accuracy_outputs`` in every
    training load (``fmu_requirements``) with the learned margin (``accuracy_margin``) as the reserve.
    Nothing meeting it is a ValueError naming the smallest accuracy that can be promised. From the
    generated table (``records`` None) it is computed once per (mechanism, accuracy): an FMU asks at import
    and at every instantiation."""
    if records is None and table is None and isinstance(accuracy, (int, float)):
        return _table_fmu_selection(mechanism, accuracy)
    return _fmu_selection(mechanism, accuracy, records, table)


def _fmu_selection(mechanism, accuracy, records, table):
    table = margins(mechanism) if table is None else tuple(sorted(table))
    safety = accuracy_margin(mechanism, accuracy, table) if isinstance(accuracy, (int, float)) else 1.0
    outputs = accuracy_outputs(mechanism)
    require = fmu_requirements(mechanism, records)
    try:
        return select_model(mechanism, outputs, accuracy, records=records, require=require,
                            safety=max(1.0, safety), name="accuracy")
    except ValueError as exc:
        if "cannot be met" not in str(exc):
            raise
        best_error = min((max(e.values()) for e in _all_errors(mechanism, outputs, require, records) if e),
                         default=math.inf)
        reach = _round_up(promise(best_error, table or ((math.inf, 1.0),)))
        margin = accuracy_margin(mechanism, reach, table) if table else 1.0
        raise ValueError(f"accuracy = {accuracy:g} cannot be met for {' and '.join(outputs)} of {mechanism}: the "
                         f"most accurate measured configuration has {100 * best_error:.3g} % on the training "
                         f"loads; with the learned margin {margin:.3g} the smallest accuracy it can promise is "
                         f"{reach:.3g}: choose accuracy >= {reach:.3g}") from None


def _all_errors(mechanism, outputs, require, records):
    """The errors of every configuration measured on every required (condition, case) pair."""
    rows = table_records(mechanism) if records is None else records
    groups: Dict[tuple, Dict[tuple, dict]] = {}
    for r in rows:
        if r.get("output") in outputs and r.get("mechanism", mechanism) == mechanism:
            groups.setdefault(_key(r), {})[(r["output"],) + _condition(r) + (r.get("case") or "",)] = r
    pairs = [(_norm_conditions([c])[0], k or "") for c, k in require]
    for cell in groups.values():
        measured = _measured(cell, outputs, pairs, ("",))
        if measured is not None:
            yield measured[0]


@functools.lru_cache(maxsize=None)
def _table_fmu_selection(mechanism, accuracy):
    return _fmu_selection(mechanism, accuracy, None, None)
