"""The study's Markdown summary: reference and its convergence, the cheapest configuration of ours and of
exudyn at each error level, the Pareto fronts, the cost of exudyn's Python user functions, every failure."""
import math

import numpy as np

from ..provenance import provenance_markdown
from ..references import TARGET


def pct(x, digits=3):
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:.{digits}g}"


def _cfg_cells(r):
    return (f"{r['label']} | {r['coordinates']} | {r['cpu_time']:.4g} | {pct(r['error'])} | {pct(r['error_final'])} "
            f"| {pct(r['second_error'])}")


def convergence_lines(conv):
    lines = [f"Reference: {conv['description']}. Change of each output when the step is halved (time) and when every "
             f"body's elements are doubled (mesh), relative to the reference's peak [%] (target {100 * TARGET:g} %):",
             "", "| output | time: max | time: final | mesh: max | mesh: final | smooth part (t <= 0.7 s): time / mesh |",
             "|---|---|---|---|---|---|"]
    for output, c in conv["changes"].items():
        smooth = (f"{pct(c['time'].get('smooth'))} / {pct(c['mesh'].get('smooth'))}" if "smooth" in c["time"] else "-")
        lines.append(f"| {output} | {pct(c['time']['max'])} | {pct(c['time']['final'])} | {pct(c['mesh']['max'])} | "
                     f"{pct(c['mesh']['final'])} | {smooth} |")
    lines += ["", "CPU time of the runs [s] (the reference, twice the elements, half the step): "
              + ", ".join(f"{k} {v:.1f}" for k, v in conv["cpu_times"].items()), ""]
    return lines


def user_function_cost(rows):
    """Median over the exudyn configurations run both ways of CPU(python) / CPU(symbolic), and the count."""
    sym = {(r["elements"], r["crank_elements"], r["h_max"], r["newton_tol"]): r for r in rows
           if r["code"] == "exudyn" and r["user_functions"] == "symbolic" and r["status"] == "ok"}
    ratios = [r["cpu_time"] / sym[k]["cpu_time"] for r in rows
              if r["code"] == "exudyn" and r["user_functions"] == "python" and r["status"] == "ok"
              for k in [(r["elements"], r["crank_elements"], r["h_max"], r["newton_tol"])] if k in sym]
    if not ratios:
        return None
    return float(np.median(ratios)), float(np.min(ratios)), float(np.max(ratios)), len(ratios)


def write_summary(path, rows, summary):
    name = summary["name"]
    out, second = rows[0]["output"], rows[0]["second_output"]
    ref = summary["reference"]
    n_ok = sum(r["status"] == "ok" for r in rows)
    command = f"python -m ancf_studies study {name}{' --quick' if summary['quick'] else ''}"
    lines = [f"# Work-precision study: {name}", "", provenance_markdown(command, summary.get("provenance")), "",
             f"`{command}`: {len(rows)} configurations "
             f"({n_ok} ok), span 0..{summary['t_end']:g} s, outputs every {summary['dt_out']:g} s, {summary['repeats']} "
             f"timed run(s) of each ok configuration (CPU time = median, `time.thread_time` in the worker); "
             f"{summary['where']}; {summary['wall_time']:.0f} s wall; load average {summary['load'][0]:.2f} at the start, "
             f"{summary['load'][1]:.2f} at the end, {summary['cores']} cores.", "",
             f"Error: max over the run of |y - y_ref| / max |y_ref| of `{out}` (`error`; `error_final` at t = "
             f"{summary['t_end']:g} s); `{second}` alongside. Reference: {ref['description']} "
             f"({ref['coordinates']} coordinates).", ""]
    for note in summary["notes"]:
        lines += [f"**Note:** {note}", ""]
    if summary.get("convergence") is not None:
        lines += ["## Reference convergence", ""] + convergence_lines(summary["convergence"])
    lines += ["## Cheapest configuration per error level", "",
              "| error <= | ours (library) | CPU [s] | error [%] | exudyn | CPU [s] | error [%] | ours / exudyn |",
              "|---|---|---|---|---|---|---|---|"]
    for entry in summary["levels"]:
        a, b = entry["ours"], entry["exudyn"]
        cell = lambda r: ("none reaches it | - | -" if r is None else f"{r['label']} | {r['cpu_time']:.4g} | {pct(r['error'])}")
        ratio = "-" if not math.isfinite(entry["ratio"]) else f"{entry['ratio']:.2f}"
        lines.append(f"| {100 * entry['level']:g} % | {cell(a)} | {cell(b)} | {ratio} |")
    cost = user_function_cost(rows)
    if cost is not None:
        lines += ["", f"exudyn's time is `SolveSystem` only; its user functions (the crank torque, the prescribed hub "
                      f"angle, the tip force) are symbolic, evaluated in C++. With Python user functions instead the "
                      f"same configurations took {cost[0]:.2f} x the CPU time (median over {cost[3]} configurations; "
                      f"{cost[1]:.2f}-{cost[2]:.2f})."]
    for group, front in summary["fronts"].items():
        if not front:
            continue
        lines += ["", f"## Pareto front: {group}", "",
                  f"| configuration | coordinates | CPU [s] | error [%] | final [%] | {second} [%] |", "|---|---|---|---|---|---|"]
        lines += [f"| {_cfg_cells(r)} |" for r in front]
    fmu = [r for r in rows if r["interface"] == "fmu"]
    if fmu:
        lines += ["", "## FMU: communication step, input held or interpolated", "",
                  f"| configuration | CPU [s] | error [%] | final [%] | {second} [%] | status |", "|---|---|---|---|---|---|"]
        for r in sorted(fmu, key=lambda r: (r["model"], r["input_mode"], r["fmu_step"])):
            lines.append(f"| {r['label']} | {r['cpu_time']:.4g} | {pct(r['error'])} | {pct(r['error_final'])} | "
                         f"{pct(r['second_error'])} | {r['status']} {r['reason'][:80]} |")
    bad = [r for r in rows if r["status"] != "ok"]
    lines += ["", f"## Runs that did not finish ({len(bad)})", ""]
    if bad:
        lines += ["| configuration | status | reason |", "|---|---|---|"]
        lines += [f"| {r['label']} | {r['status']} | {r['reason'][:160]} |" for r in bad]
    else:
        lines.append("none")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
