"""The work-precision chart: error against CPU time, log-log, with the Pareto fronts labelled."""
import math

import numpy as np

MODEL_COLORS = {"A": "tab:blue", "B": "tab:green", "C": "tab:purple", "D": "tab:brown", "E": "tab:cyan"}
METHOD_MARKERS = {"generalized_alpha": "o", "RK45": "s", "DOP853": "D", "Radau": "^", "BDF": "v", "LSODA": "P"}
PEER_COLOR = "darkorange"
LEVEL_LINES = (3.0, 1.0, 0.1)


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _category(row):
    reason = row["reason"]
    if row["status"] == "aborted":
        return "CPU budget exceeded"
    for key, text in (("Newton", "Newton iteration failed"), ("h_min", "step below h_min"),
                      ("non-finite", "non-finite state"), ("singular", "singular matrix"),
                      ("fmi2DoStep", "fmi2DoStep failed")):
        if key in reason:
            return text
    return reason.split(":")[0][:40] or row["status"]


def _label_front(ax, front, color, side, min_dx=0.12, min_dy=0.25):
    """Label the front's points, skipping a point that sits closer than ``min_dx`` decades in CPU time and
    ``min_dy`` decades in error to the last labelled one (the Markdown summary lists every point)."""
    last = None
    for k, r in enumerate(front):
        x, y = math.log10(r["cpu_time"]), math.log10(max(r["error"], 1e-12))
        if last is not None and k != len(front) - 1 and abs(x - last[0]) < min_dx and abs(y - last[1]) < min_dy:
            continue
        last = (x, y)
        dy = 0.62 if side == "down" else 1.55
        ax.annotate(r["label"], (r["cpu_time"], 100 * r["error"]), xytext=(r["cpu_time"] * 1.08, 100 * r["error"] * dy),
                    fontsize=5.6, color=color, alpha=0.95,
                    arrowprops=dict(arrowstyle="-", lw=0.3, color=color, alpha=0.6))


def _step_line(ax, front, x_right, **style):
    """The front as a staircase: from each point right to the next one's CPU time, then down; the last
    point's error continues to ``x_right`` (nothing on the front is better at any larger cost)."""
    if not front:
        return
    x = [r["cpu_time"] for r in front] + [x_right]
    y = [100 * r["error"] for r in front] + [100 * front[-1]["error"]]
    ax.step(x, y, where="post", **style)


def work_precision_chart(path, rows, summary, title=None):
    """Write the chart of one mechanism's study to ``path`` (PNG)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(14, 8.2))
    ok = [r for r in rows if r["status"] == "ok" and math.isfinite(r["error"])]
    bad = [r for r in rows if r not in ok]
    errors = [100 * r["error"] for r in ok if r["error"] > 0]
    top = 10 ** math.ceil(math.log10(max(errors + [10.0]))) * 1.5
    floor = max(min(errors + [1e-3]) / 3, 1e-6)
    for r in ok:
        y = max(100 * r["error"], floor)
        if r["code"] == "exudyn":
            symbolic = r["user_functions"] == "symbolic"
            ax.loglog(r["cpu_time"], y, "d", ms=5, color=PEER_COLOR, mfc=PEER_COLOR if symbolic else "none",
                      alpha=0.85 if symbolic else 0.45, mew=0.8)
        elif r["interface"] == "fmu":
            held = r["input_mode"] == "held"
            ax.loglog(r["cpu_time"], y, ">" if held else "<", ms=6, color=MODEL_COLORS[r["model"]],
                      mfc="none" if held else MODEL_COLORS[r["model"]], mew=1.0, alpha=0.9)
        else:
            ax.loglog(r["cpu_time"], y, METHOD_MARKERS.get(r["method"], "o"), ms=4.5,
                      color=MODEL_COLORS[r["model"]], alpha=0.55 if not r["pareto"] else 1.0, mew=0.6)
    times = [r["cpu_time"] for r in rows if math.isfinite(r["cpu_time"]) and r["cpu_time"] > 0]
    x_left, x_right = (min(times) / 1.5, max(times) * 2.5) if times else (1e-3, 1.0)
    fronts = summary["fronts"]
    ours, peer = fronts.get("ours", []), fronts.get("exudyn (symbolic user functions)", [])
    _step_line(ax, ours, x_right, color="black", lw=1.4, label="ours: Pareto front")
    _step_line(ax, peer, x_right, color=PEER_COLOR, lw=1.6, label="exudyn ObjectANCFCable2D (symbolic user functions): Pareto front")
    _step_line(ax, fronts.get("exudyn (python user functions)", []), x_right, color=PEER_COLOR, lw=0.9, ls="--",
               label="exudyn with Python user functions: Pareto front")
    _step_line(ax, fronts.get("ours (FMU)", []), x_right, color="dimgray", lw=0.9, ls=":", label="our FMU through fmpy: Pareto front")
    _label_front(ax, ours, "black", "down")
    _label_front(ax, peer, "saddlebrown", "up")
    conv = summary.get("convergence")
    if conv:
        out = rows[0]["output"]
        change = max(conv["changes"][out]["mesh"]["max"], conv["changes"][out]["time"]["max"])
        if math.isfinite(change) and change > 0:
            ax.axhspan(floor / 1.5, 100 * change, color="gray", alpha=0.13, lw=0)
            ax.text(0.995, 100 * change, f"reference uncertainty: refining it changes {out} by {100 * change:.2g} % ",
                    transform=ax.get_yaxis_transform(), ha="right", va="bottom", fontsize=6, color="dimgray")
    for level in LEVEL_LINES:
        ax.axhline(level, color="gray", lw=0.6, ls=":")
        ax.text(0.0, level, f" {level:g} %", fontsize=6, color="gray", va="bottom",
                transform=ax.get_yaxis_transform())
    if bad:
        for r in bad:
            x = r["cpu_time"] if math.isfinite(r["cpu_time"]) else np.nan
            if math.isfinite(x):
                ax.loglog(x, top, "x", color="red", ms=6, mew=1.0)
        counts = {}
        for r in bad:
            key = (r["group"], _category(r))
            counts[key] = counts.get(key, 0) + 1
        text = "not ok (red crosses at the top; CSV: reason):\n" + "\n".join(
            f"{n} x {group}: {category}" for (group, category), n in sorted(counts.items()))
        ax.text(0.995, 0.995, text, transform=ax.transAxes, ha="right", va="top", fontsize=6, color="darkred",
                bbox=dict(boxstyle="round", fc="white", ec="darkred", alpha=0.85))
    from ancf_model.mechanisms import MODEL_FORMULATION
    for model, color in MODEL_COLORS.items():
        ax.plot([], [], "s", color=color, label=f"ours, Model {model} ({MODEL_FORMULATION[model].replace('_', ' ')}"
                                                 f"{', modes' if model in 'ABC' else ', no modes'})")
    for method, marker in METHOD_MARKERS.items():
        ax.plot([], [], marker, color="gray", label=method.replace("generalized_alpha", "generalised-alpha"))
    ax.plot([], [], ">", color="gray", mfc="none", label="our FMU, input held")
    ax.plot([], [], "<", color="gray", label="our FMU, input interpolated")
    ax.plot([], [], "d", color=PEER_COLOR, label="exudyn, symbolic user functions")
    ax.plot([], [], "d", color=PEER_COLOR, mfc="none", alpha=0.5, label="exudyn, Python user functions")
    ax.set_ylim(floor / 1.5, top * 1.6)
    ax.set_xlim(x_left, x_right)
    ax.set_xlabel("CPU time of the run [s] (median of the repeats, measured in the worker)")
    ref = summary["reference"]
    out = rows[0]["output"]
    ax.set_ylabel(f"max |y - y_ref| / max |y_ref| of {out} [%]")
    load = summary["load"]
    ax.set_title(title or f"{summary['name']}: error of {out} against CPU time, 0..{summary['t_end']:g} s\n"
                 f"reference: {ref['description']}; {summary['where']}, load {load[0]:.1f}-{load[1]:.1f} "
                 f"on {summary['cores']} cores", fontsize=9)
    ax.grid(alpha=0.25, which="both")
    ax.legend(fontsize=6.5, loc="upper left", bbox_to_anchor=(1.005, 1.0), framealpha=0.9, borderaxespad=0.0)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
