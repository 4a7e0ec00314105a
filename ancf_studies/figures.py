"""The paper's Figs. 4-11 regenerated, each CMS model overlaid on a converged conventional reference,
and the paper-like table (model, coordinates, CPU time, error against the reference).

matplotlib is imported inside the functions (Agg backend), so importing this module is cheap.
"""
import os
import time

import numpy as np

from ancf_model.mechanisms import MECHANISMS, beam_gradient, beam_shape
from .errors import relative_error
from .provenance import provenance_markdown
from .references import reference_convergence
from .runs import build, run

STYLES = [dict(color="tab:blue", ls="-"), dict(color="tab:orange", ls="--"), dict(color="tab:green", ls="-."),
          dict(color="tab:red", ls=":"), dict(color="tab:purple", ls=(0, (5, 2, 1, 2)))]
MARKERS = ["o", "s", "^", "D", "v"]


def settings(mech):
    """The figure settings of mechanism ``mech`` (``record.figures``)."""
    return MECHANISMS[mech].record.figures


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def mesh_label(mech, model):
    counts = build(mech, model).model_description["counts"]
    body = MECHANISMS[mech].flexible_body
    n_el, n_modes = counts[body]
    return f"{n_el} el" + (f", {n_modes} mode{'s' if n_modes > 1 else ''}" if n_modes else "")


def _ref_label(conv):
    rec = conv["fine"][2]
    return f"reference: {MECHANISMS[rec['mechanism']].reference_model}, {rec['elements']} el, h = {rec['h_max']:.3g} s"


def collect(mech, models, keep=None, log=print):
    """Reference convergence and the model runs of one mechanism: dict(conv=..., runs={model: (result, sim, rec)})."""
    t0 = time.time()
    mechanism = MECHANISMS[mech]
    dt_out, output, smooth = mechanism.dt_out, mechanism.plot[0], mechanism.record.smooth_until
    conv = reference_convergence(mech, dt_out=dt_out, keep=keep)
    log(f"  {mech}: reference {conv['fine'][2]['elements']} el ({conv['fine'][2]['cpu_time']:.1f} s CPU), "
        f"mesh error {conv['mesh_error']:.2e}, time error {conv['time_error']:.2e}")
    runs = {}
    for m in models:
        runs[m] = run(mech, m, h_max=settings(mech).model_step, dt_out=dt_out, keep=keep)
        rec = runs[m][2]
        rec["error"] = relative_error(runs[m][0], conv["fine"][0], output)
        rec["error_smooth"] = relative_error(runs[m][0], conv["fine"][0], output, smooth)
        log(f"  {mech} model {m}: {rec['coordinates']} coordinates, {rec['cpu_time']:.2f} s CPU, "
            f"error {rec['error']:.2e} ({rec['status']})")
    log(f"  {mech}: {time.time() - t0:.0f} s wall")
    return dict(conv=conv, runs=runs)


def history_figure(path, mech, output, data, title, analytic=None):
    """Time history of ``output`` for the models and the reference, and below it |error| on a log scale."""
    plt = _plt()
    conv, runs = data["conv"], data["runs"]
    ref, coarse = conv["fine"][0], conv["coarse"][0]
    unit = build(mech, MECHANISMS[mech].reference_model).output_signals[output].unit
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8.5, 7.5), sharex=True, gridspec_kw=dict(height_ratios=[2.2, 1]))
    scale = 1e3 if unit == "m" else 1.0
    ax.plot(ref["t"], scale * ref[output], color="black", lw=2.6, alpha=0.35, label=_ref_label(conv))
    every = max(1, len(ref) // 12)
    for k, (m, (res, sim, rec)) in enumerate(runs.items()):
        if res is None:
            continue
        label = f"Model {m}: {mesh_label(mech, m)} ({rec['coordinates']} coords), error {100 * rec['error']:.2g} %"
        ax.plot(res["t"], scale * res[output], lw=1.4, marker=MARKERS[k], markevery=(k * every // 5 + 1, every),
                ms=4, label=label, **STYLES[k])
        err = np.abs(res[output] - np.interp(res["t"], ref["t"], ref[output]))
        ax2.semilogy(res["t"], scale * np.maximum(err, 1e-12), lw=1.0, **STYLES[k])
    d = np.abs(coarse[output] - np.interp(coarse["t"], ref["t"], ref[output]))
    rec_c = conv["coarse"][2]
    ax2.semilogy(coarse["t"], scale * np.maximum(d, 1e-12), color="black", lw=1.2, ls="--",
                 label=f"reference convergence: {rec_c['elements']} vs {conv['fine'][2]['elements']} el "
                       f"({100 * conv['mesh_error']:.2g} %); h vs 2h: {100 * conv['time_error']:.2g} %")
    if analytic is not None:
        value, label = analytic
        ax.axhline(scale * value, color="gray", lw=1, ls=":", label=label)
        # zoom on the steady state after the ramp
        ins = ax.inset_axes([0.56, 0.12, 0.41, 0.36])
        late = ref["t"] >= 15.0
        ins.plot(ref["t"][late], scale * ref[output][late], color="black", lw=2.6, alpha=0.35)
        for k, (m, (res, sim, rec)) in enumerate(runs.items()):
            if res is not None:
                lt = res["t"] >= 15.0
                ins.plot(res["t"][lt], scale * res[output][lt], lw=1.0, **STYLES[k])
        ins.axhline(scale * value, color="gray", lw=1, ls=":")
        ins.set_title("steady state, t >= 15 s [mm]", fontsize=7)
        ins.tick_params(labelsize=6)
        ins.grid(alpha=0.3)
    ax.set_ylabel(f"{output.replace('_', ' ')} [{'mm' if unit == 'm' else unit}]")
    ax.set_title(title, fontsize=10)
    if analytic is not None:
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo - 0.45 * (hi - lo), hi)  # room for the legend under the curve
    ax.legend(fontsize=7.5, loc="lower left" if analytic is not None else "best")
    ax.grid(alpha=0.3)
    ax2.set_xlabel("time t [s]")
    ax2.set_ylabel(f"|y - y_ref| [{'mm' if unit == 'm' else unit}]")
    lo = max(1e-9 * scale, ax2.get_ylim()[0])
    ax2.set_ylim(bottom=lo)
    ax2.legend(fontsize=7.5, loc="lower right")
    ax2.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cantilever_figures(out_dir, data):
    """Fig. 6 (shapes at t = 1 s, and at 14 s) and Fig. 7 (dr/dx along the centre line at 14 s, Model B)."""
    plt = _plt()
    conv, runs = data["conv"], data["runs"]
    ref_res, ref_sim, ref_rec = conv["fine"]
    co_sim, co_rec = conv["coarse"][1], conv["coarse"][2]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    for ax, tk in zip(axes, (1.0, 14.0)):
        x, y = beam_shape(ref_sim.system, ref_rec["snapshots"][tk])
        xc, yc = beam_shape(co_sim.system, co_rec["snapshots"][tk])
        dev = np.max(np.hypot(x - xc, y - yc))
        ax.plot(x, 1e3 * y if tk == 1.0 else y, color="black", lw=3, alpha=0.35,
                label=f"{_ref_label(conv)}\n(vs {co_rec['elements']} el: max {1e3 * dev:.2g} mm)")
        for k, (m, (res, sim, rec)) in enumerate(runs.items()):
            xm, ym = beam_shape(sim.system, rec["snapshots"][tk])
            e = np.max(np.hypot(xm - x, ym - y))
            ax.plot(xm, 1e3 * ym if tk == 1.0 else ym, lw=1.3, marker=MARKERS[k], markevery=(3 * k + 2, 15), ms=4,
                    label=f"Model {m}: {mesh_label('cantilever', m)} ({rec['coordinates']} coords), "
                          f"max dev {1e3 * e:.2g} mm", **STYLES[k])
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [mm]" if tk == 1.0 else "y [m]")
        if tk != 1.0:
            ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"t = {tk:g} s" + (" (paper's Fig. 6)" if tk == 1.0 else " (large deformation)"), fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    fig.suptitle("Fig. 6: flexible cantilever, deformed centre line (tip force Eq. 57, F0 = 0.09 N downward)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "fig6_cantilever_shape.png"), dpi=110)
    plt.close(fig)

    # Fig. 7
    res, sim, rec = runs["B"]
    xs, g = beam_gradient(sim.system, rec["snapshots"][14.0], n_points=481)
    xr, gr = beam_gradient(ref_sim.system, ref_rec["snapshots"][14.0], n_points=481)
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8.5, 7), sharex=True, gridspec_kw=dict(height_ratios=[2, 1]))
    ax.plot(xr, gr[:, 0], color="black", lw=3, alpha=0.3, label="reference dr/dx: x component")
    ax.plot(xr, gr[:, 1], color="gray", lw=3, alpha=0.3, label="reference dr/dx: y component")
    ax.plot(xs, g[:, 0], color="tab:blue", lw=1.4, label="Model B: dr/dx, x component")
    ax.plot(xs, g[:, 1], color="tab:orange", lw=1.4, ls="--", label="Model B: dr/dx, y component")
    beam = sim.system.body("beam")
    nodes = np.arange(beam.n_nodes) * beam.element.length
    for k, xn in enumerate(nodes):
        ax.axvline(xn, color="gray", lw=0.6, ls=":", label="element nodes (Model B)" if k == 0 else None)
        ax2.axvline(xn, color="gray", lw=0.6, ls=":")
    ax.set_ylabel("component of dr/dx [-]")
    ax.set_title("Fig. 7: cantilever, components of dr/dx along the centre line at t = 14 s (Model B: 5 el, 2 modes)",
                 fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    norm = np.hypot(g[:, 0], g[:, 1])
    ax2.plot(xr, np.hypot(gr[:, 0], gr[:, 1]) - 1, color="black", lw=3, alpha=0.3, label="reference")
    ax2.plot(xs, norm - 1, color="tab:green", lw=1.4, label="Model B")
    # slope continuity: left and right limits at the interior nodes
    jumps = []
    for xn in nodes[1:-1]:
        left, right = beam.gradient(rec["snapshots"][14.0][beam.system_slice], [xn - 1e-9, xn + 1e-9])
        jumps.append(np.linalg.norm(left - right))
    ax2.set_xlabel("undeformed arc length x [m]")
    ax2.set_ylabel("|dr/dx| - 1 [-] (axial strain)")
    ax2.set_title(f"norm of dr/dx; largest jump of dr/dx across a node: {max(jumps):.1e}", fontsize=9)
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "fig7_cantilever_gradient.png"), dpi=110)
    plt.close(fig)


def snapshot_figure(path, mech, model, data, title, magnify=20.0):
    """Configurations at the snapshot times with the transverse deflection from each link's chord magnified."""
    plt = _plt()
    res, sim, rec = data["runs"][model]
    fig, ax = plt.subplots(figsize=(9, 5.5))
    cmap = plt.get_cmap("viridis")
    times = sorted(rec["snapshots"])
    for k, tk in enumerate(times):
        q = rec["snapshots"][tk]
        color = cmap(k / max(1, len(times) - 1))
        for b in sim.system.bodies:
            qb = q[b.system_slice]
            xs = np.linspace(0, b.length, 41)
            r = np.array([b.position(qb, x) for x in xs])
            ra, rb = r[0], r[-1]
            d = (rb - ra) / np.linalg.norm(rb - ra)
            n = np.array([-d[1], d[0]])
            chord = ra + np.outer((r - ra) @ d, d)
            shown = chord + magnify * np.outer((r - ra) @ n, n)
            ax.plot(shown[:, 0], shown[:, 1], color=color, lw=1.6 if b.name in ("rod", "coupler") else 1.0,
                    label=f"t = {tk:.1f} s" if b is sim.system.bodies[0] else None)
            ax.plot(r[[0, -1], 0], r[[0, -1], 1], "o", color=color, ms=3)
    ax.plot([0], [0], "k^", ms=9)
    if mech == "slider-crank":
        ax.axhline(0, color="gray", lw=0.8, ls="--")
    else:
        ax.plot([sim.system.body("follower").origin[0]], [0], "k^", ms=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{title}\n(Model {model}; transverse deflection from each link's chord magnified x{magnify:g})",
                 fontsize=10)
    ax.legend(fontsize=7, ncol=3, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table_rows(fig_name, mech, data):
    rows = []
    conv = data["conv"]
    out = MECHANISMS[mech].plot[0]
    t_s = MECHANISMS[mech].record.smooth_until
    paper_cpu = dict(settings(mech).paper_cpu)
    ref = conv["fine"][0]

    def smooth(res):
        return f"{100 * relative_error(res, ref, out, t_s):.3g}" if t_s else "-"

    for m, (res, sim, rec) in data["runs"].items():
        rows.append((fig_name, mech, f"{m} ({sim.system.model_description['formulation']})", mesh_label(mech, m),
                     rec["coordinates"], f"{rec['cpu_time']:.2f}", f"{rec['h_max']:.3g}", f"{100 * rec['error']:.3g}",
                     smooth(res), str(paper_cpu.get(m, "")), out))
    for level in ("fine", "coarse"):
        res, sim, rec = conv[level]
        fine = level == "fine"
        rows.append((fig_name, mech, f"reference {level} ({sim.system.model_description['formulation']})",
                     f"{rec['elements']} el", rec["coordinates"], f"{rec['cpu_time']:.2f}", f"{rec['h_max']:.3g}",
                     "0 (reference)" if fine else f"{100 * conv['mesh_error']:.3g}",
                     "0" if fine else smooth(res), "", out))
    tr = conv["time_record"]
    rows.append((fig_name, mech, "reference fine at 2h", f"{conv['fine'][2]['elements']} el", tr["coordinates"],
                 f"{tr['cpu_time']:.2f}", f"{tr['h_max']:.3g}", f"{100 * conv['time_error']:.3g}",
                 f"{100 * conv['time_error_smooth']:.3g}" if t_s else "-", "", out))
    return rows


def write_table(path, rows, total_wall, command="python -m ancf_studies figures"):
    head = ("Figure", "Mechanism", "Model (formulation)", "Flexible-body mesh", "Coordinates", "CPU time [s]",
            "Step h [s]", "Error vs reference [%]", "Error, t <= 0.7 s [%]", "Paper CPU [s]", "Output compared")
    lines = ["# Models, coordinates, CPU time and error against the converged reference", "",
             provenance_markdown(command), "",
             "Error: max over time of |y - y_ref| / max |y_ref| for the output compared (the paper's plotted "
             "quantity); generalized-alpha (rho_inf = 0.9) for all runs. For the slider-crank and the four-bar "
             "the second error column counts only t <= 0.7 s, before the torque drops to zero (the jump excites "
             "high-frequency vibration, which dominates the error after it). CPU time: this machine "
             "(`time.process_time`, one BLAS thread). Paper CPU: MATLAB on a 1.1 GHz Athlon, as printed.",
             "Reference rows: 'coarse' = half the elements and 'at 2h' = twice the step, both compared with "
             "the fine reference: they show its convergence.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append("| " + " | ".join(str(x) for x in r) + " |")
    lines += ["", f"Generated in {total_wall:.0f} s wall time."]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def history_figures(mech, out_dir, log):
    """The history figure of ``mech`` (and its snapshot figure, if any): (files, table rows)."""
    fig = settings(mech)
    spec, snap = fig.history, fig.snapshots
    log(f"{spec.name}: {mech}")
    data = collect(mech, spec.models, keep=snap.times if snap is not None else None, log=log)
    path = os.path.join(out_dir, f"{spec.name}_{mech.replace('-', '_')}.png")
    history_figure(path, mech, spec.output, data, spec.title, spec.analytic)
    files = [path]
    if snap is not None:
        path = os.path.join(out_dir, f"{snap.name}_{mech.replace('-', '_')}_snapshots.png")
        snapshot_figure(path, mech, snap.model, data, snap.title)
        files.append(path)
    return files, table_rows(spec.name, mech, data)


def shape_figures(mech, out_dir, log):
    """The cantilever's Figs. 6 and 7: (files, table rows)."""
    spec = settings(mech).shapes
    log(f"fig6, fig7: {mech}")
    data = collect(mech, spec.models, keep=spec.times, log=log)
    cantilever_figures(out_dir, data)
    files = [os.path.join(out_dir, "fig6_cantilever_shape.png"), os.path.join(out_dir, "fig7_cantilever_gradient.png")]
    return files, table_rows(spec.name, mech, data)


def generate(out_dir="docs/figures", log=print, only=None, command="python -m ancf_studies figures"):
    """All figures and the table into ``out_dir``: the history figures in the paper's order, then the
    cantilever's shapes. ``only``: a subset of the mechanisms. Returns the list of files written."""
    os.makedirs(out_dir, exist_ok=True)
    start = time.time()
    files, rows = [], []
    wanted = [m for m in MECHANISMS if m in set(only or MECHANISMS) and settings(m) is not None]
    histories = sorted((m for m in wanted if settings(m).history), key=lambda m: int(settings(m).history.name[3:]))
    for maker, names in ((history_figures, histories), (shape_figures, [m for m in wanted if settings(m).shapes])):
        for mech in names:
            new_files, new_rows = maker(mech, out_dir, log)
            files += new_files
            rows += new_rows
    table = os.path.join(out_dir, "table.md")
    write_table(table, rows, time.time() - start, command)
    files.append(table)
    return files
