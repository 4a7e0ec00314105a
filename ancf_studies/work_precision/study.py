"""The work-precision study of one mechanism: every configuration of the sweep run on an executor,
timed in its worker, compared with the converged reference, written as CSV, chart and summary.

    rows, summary = run_study("slider-crank")                 # docs/studies/slider-crank.{csv,png,md}
    rows, summary = run_study("cantilever", quick=True, out_dir=tmp, scheduler="serial")

Phases (one executor, so that local processes and dask run the same code):
  1. the reference (and, unless ``quick``, the reference twice as fine in mesh and in time, for its
     convergence) and every configuration once;
  2. ``repeats - 1`` more rounds of every configuration that ran ok, each round in a new order, so that
     the repeats of a configuration are spread over the run: its CPU time is the median.
Failed and aborted runs are rows with their reason; they are not repeated.
"""
import importlib.util
import json
import math
import os
import random
import time
from concurrent.futures import as_completed
from dataclasses import asdict, replace

import numpy as np

from ancf_model.mechanisms import mechanism
from ..errors import final_error, relative_error
from ..provenance import provenance
from ..references import convergence
from .configs import sweep
from .executors import executor
from .pareto import cheapest, pareto_front
from .table import write_rows
from .tasks import execute, execute_reference

LEVELS = (0.03, 0.01, 0.001)
DEFAULT_OUT = os.path.join("docs", "studies")


def exudyn_installed():
    return importlib.util.find_spec("exudyn") is not None


def _prepare_fmus(configs, log):
    if not any(c.interface == "fmu" for c in configs):
        return None
    from .fmu import FmuUnavailable, built_fmus
    try:
        return {k: str(v) for k, v in built_fmus(log).items()}
    except FmuUnavailable as exc:
        return str(exc)


def warm_kernels(configs, log):
    """Run one configuration of each formulation and method briefly in this process, so that the compiled
    kernels are in the cache before the worker processes start (else each worker compiles them itself,
    at the same time as the others, when the library's source has changed)."""
    from .tasks import _build, _simulate
    start, kinds = time.time(), {}
    for cfg in configs:
        if cfg.code == "ours":
            kinds.setdefault((cfg.mechanism, cfg.formulation, cfg.method == "generalized_alpha"), cfg)
    for cfg in kinds.values():
        try:
            _simulate(replace(cfg, interface="library", t_end=2 * cfg.dt_out, cpu_budget=math.nan), _build(cfg))
        except (RuntimeError, ValueError):
            pass
    if time.time() - start > 5:
        log(f"compiled the kernels in {time.time() - start:.0f} s (cached for the workers)")


def make_row(cfg, rec, ref, times=None):
    """One CSV row: the configuration, what its worker measured, its errors against ``ref``."""
    mech = mechanism(cfg.mechanism)
    out, second = mech.plot[0], mech.plot[1]
    result = rec["result"]
    row = asdict(cfg)
    row.update({k: rec[k] for k in ("coordinates", "reduced", "multipliers", "steps", "jacobians",
                                    "newton_iterations", "rejected", "status", "reason", "wall_time", "software")})
    times = [rec["cpu_time"]] if times is None else times
    row.update(cpu_time=float(np.median(times)) if times else math.nan,
               cpu_times=";".join(f"{t:.6g}" for t in times), repeats=len(times),
               output=out, second_output=second, group=cfg.group, label=cfg.label(), pareto=0)
    row["error"] = relative_error(result, ref, out)
    row["error_final"] = final_error(result, ref, out)
    smooth = mech.record.smooth_until
    row["error_smooth"] = relative_error(result, ref, out, smooth) if smooth is not None and result is not None \
        else math.nan
    row["second_error"] = relative_error(result, ref, second)
    row["second_error_final"] = final_error(result, ref, second)
    if rec["status"] == "ok" and not math.isfinite(row["error"]):
        row.update(status="failed", reason="non-finite output")
    return row


def mark_pareto(rows):
    """Set ``pareto`` = 1 on the rows on the front of their group; returns {group: front rows}."""
    fronts = {}
    for group in dict.fromkeys(r["group"] for r in rows):
        front = pareto_front([r for r in rows if r["group"] == group])
        for r in front:
            r["pareto"] = 1
        fronts[group] = front
    return fronts


def level_table(rows, levels=LEVELS):
    """For each level: the cheapest row of ours (library) and of exudyn (symbolic user functions), and
    the ratio of their CPU times, ours / exudyn."""
    ours = [r for r in rows if r["group"] == "ours"]
    peer = [r for r in rows if r["group"] == "exudyn (symbolic user functions)"]
    table = []
    for level in levels:
        a, b = cheapest(ours, level), cheapest(peer, level)
        ratio = a["cpu_time"] / b["cpu_time"] if a is not None and b is not None else math.nan
        table.append(dict(level=level, ours=a, exudyn=b, ratio=ratio))
    return table


def study_configs(name, configs=None, quick=False, cpu_budget=10.0, with_fmu=True, with_peer=True, models="ABCDE",
                  notes=None):
    """The configurations of the study of ``name`` (``configs``: default the sweep with our models restricted to
    the letters in ``models``, without the peer's when exudyn is not installed: ``notes`` gets the reason), and
    their common (t_end, dt_out)."""
    if configs is None:
        peer_ok = with_peer and exudyn_installed()
        if with_peer and not peer_ok and mechanism(name).record.sweep.peer_meshes and notes is not None:
            notes.append("exudyn is not installed: the study ran without the peer (pip install -e \".[peers]\")")
        configs = [c for c in sweep(name, quick, cpu_budget=cpu_budget, with_fmu=with_fmu, with_peer=peer_ok)
                   if c.code != "ours" or c.model in models]
    configs = list(configs)
    if not configs:
        raise ValueError("the study has no configurations")
    spans = {(c.t_end, c.dt_out) for c in configs}
    if len(spans) != 1:
        raise ValueError(f"every configuration of a study needs the same t_end and dt_out, got {sorted(spans)}")
    return configs, spans.pop()


def _keep(records, times, key, rec, output):
    """A run's record: the first of a configuration is kept, a repeat adds its CPU time (or its failure, or the
    note that its outputs differ, to the reason)."""
    if records[key] is None:
        records[key] = rec
    elif rec["status"] != "ok":
        records[key]["reason"] += f" (a repeat: {rec['status']}: {rec['reason']})"
    elif records[key]["result"] is not None and not np.array_equal(rec["result"][output],
                                                                   records[key]["result"][output]):
        records[key]["reason"] += " (a repeat gave other outputs)"
    if rec["status"] == "ok":
        times[key].append(rec["cpu_time"])


def execute_study(name, configs, span, ref_kinds, fmu_paths, scheduler, workers, repeats, progress, log, notes):
    """Phases 1 and 2 of the module docstring on one executor: (records, CPU times per configuration,
    references by kind, where it ran)."""
    output = mechanism(name).plot[0]
    records = [None] * len(configs)
    times = [[] for _ in configs]
    references = {}
    done, total = 0, len(ref_kinds) + len(configs)
    with executor(scheduler, workers) as (ex, where):
        log(f"{name}: {len(configs)} configurations x up to {repeats} runs on {where}")
        futures = {ex.submit(execute_reference, name, *span, *factors): ("reference", kind)
                   for kind, factors in ref_kinds.items()}
        futures.update({ex.submit(execute, cfg, fmu_paths): ("run", i) for i, cfg in enumerate(configs)})
        for phase in range(repeats):
            for future in as_completed(futures):
                what, key = futures[future]
                if what == "reference":
                    try:
                        references[key] = future.result()
                    except RuntimeError as exc:
                        if key == "reference":
                            raise
                        notes.append(f"the reference's convergence check ({key}) failed: {exc}")
                else:
                    _keep(records, times, key, future.result(), output)
                done += 1
                if progress is not None:
                    progress(done, total)
            if phase + 1 < repeats:
                ok = [i for i, r in enumerate(records) if r["status"] == "ok"]
                random.Random(phase).shuffle(ok)
                total += len(ok)
                futures = {ex.submit(execute, configs[i], fmu_paths): ("run", i) for i in ok}
    return records, times, references, where


def run_study(name, configs=None, quick=False, out_dir=DEFAULT_OUT, scheduler="processes", workers=None,
              repeats=None, cpu_budget=10.0, with_fmu=True, with_peer=True, with_convergence=None, models="ABCDE",
              progress=None, log=None, write=True):
    """Run the study of ``name``; returns (rows, summary). ``configs``: default the sweep
    (``configs.sweep``) with our models restricted to the letters in ``models``; without exudyn installed,
    the peer's configurations are left out and ``summary["notes"]`` says so. ``progress(done, total)``
    after each task; ``log(message)`` for what the study is doing. ``write``: the CSV, PNG and Markdown
    into ``out_dir``."""
    mechanism(name)
    log = log or (lambda message: None)
    repeats = (1 if quick else 3) if repeats is None else int(repeats)
    if repeats < 1:
        raise ValueError(f"repeats must be an integer >= 1, got {repeats!r}")
    with_convergence = (not quick) if with_convergence is None else with_convergence
    notes = []
    configs, (t_end, dt_out) = study_configs(name, configs, quick, cpu_budget, with_fmu, with_peer, models, notes)
    fmu_paths = _prepare_fmus(configs, log)
    if scheduler in ("processes", "dask"):
        warm_kernels(configs, log)
    if isinstance(fmu_paths, str):
        notes.append(f"FMU rows unavailable: {fmu_paths}")
    ref_kinds = {"reference": (1.0, 1.0)}
    if with_convergence:
        ref_kinds.update(mesh=(2.0, 1.0), time=(1.0, 0.5))
    load_start, wall_start = os.getloadavg(), time.time()
    records, times, references, where = execute_study(name, configs, (t_end, dt_out), ref_kinds, fmu_paths, scheduler,
                                                      workers, repeats, progress, log, notes)
    wall = time.time() - wall_start
    load_end = os.getloadavg()
    ref = references["reference"][0]
    rows = [make_row(cfg, rec, ref, times[i] if rec["status"] == "ok" else [rec["cpu_time"]])
            for i, (cfg, rec) in enumerate(zip(configs, records))]
    fronts = mark_pareto(rows)
    summary = dict(name=name, provenance=provenance(f"python -m ancf_studies study {name}{' --quick' if quick else ''}"),
                   where=where, wall_time=wall, load=(load_start[0], load_end[0]),
                   cores=os.cpu_count(), repeats=repeats, quick=quick, t_end=t_end, dt_out=dt_out,
                   reference=references["reference"][1], fronts=fronts, levels=level_table(rows), notes=notes,
                   convergence=asdict(convergence(name, runs=references)) if len(references) == 3 else None)
    if write:
        summary["files"] = write_outputs(name, rows, summary, out_dir)
    return rows, summary


#: what the JSON next to the CSV keeps of the summary (the rest is computed again from the rows)
META_KEYS = ("name", "provenance", "where", "wall_time", "load", "cores", "repeats", "quick", "t_end", "dt_out", "reference",
             "notes", "convergence")


def write_outputs(name, rows, summary, out_dir):
    """<out_dir>/<name>.csv (the rows), .json (how the study ran, the reference and its convergence),
    .png (the chart), .md (the summary)."""
    from .chart import work_precision_chart
    from .report import write_summary
    os.makedirs(out_dir, exist_ok=True)
    stem = os.path.join(out_dir, name)
    write_rows(stem + ".csv", rows)
    with open(stem + ".json", "w") as f:
        json.dump({k: summary.get(k) for k in META_KEYS}, f, indent=1, default=_jsonable)
    work_precision_chart(stem + ".png", rows, summary)
    write_summary(stem + ".md", rows, summary)
    return [stem + ".csv", stem + ".json", stem + ".png", stem + ".md"]


def _jsonable(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON: {type(value)}")


def replot(name, out_dir=DEFAULT_OUT):
    """The chart and the summary again from <name>.csv and <name>.json, without running anything.
    Returns (rows, summary)."""
    from .table import read_rows
    mechanism(name)
    stem = os.path.join(out_dir, name)
    if not (os.path.isfile(stem + ".csv") and os.path.isfile(stem + ".json")):
        raise ValueError(f"no study of {name} in {out_dir} ({stem}.csv and .json): run it first")
    rows = read_rows(stem + ".csv")
    with open(stem + ".json") as f:
        summary = json.load(f)
    if summary.get("provenance") is None:       # rows of a run before the pages named their commit
        summary["provenance"] = dict(provenance(f"python -m ancf_studies study {name} --replot"),
                                     note="redrawn from the rows of an earlier run whose commit was not recorded")
    for r in rows:
        r["pareto"] = 0
    summary.update(fronts=mark_pareto(rows), levels=level_table(rows))
    summary["files"] = write_outputs(name, rows, summary, out_dir)
    return rows, summary
