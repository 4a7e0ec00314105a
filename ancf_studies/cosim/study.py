"""Where the coupling breaks: the speed loop of the slider-crank over communication steps, schemes, gains
and motor inertias, against its monolithic reference, with the linear estimate next to it.

    records = stability_map(t_end=10.0)          # co-simulation (in-process slaves) per case/scheme/step
    theory = theory_map()                        # growth rates of the linearised loop, same grid
    stability_figure("docs/figures/cosim_stability.png", records, theory)

Error: rms over the run of (crank speed - reference) / rms(reference), the reference being the monolithic
loop (the PI law sampled at every internal step) at h_max = 1e-4 s. A run breaks when the master reports
divergence (``CoSimulationError``: a discard at a fixed step, a non-finite or runaway signal) or when its
error passes 100 %. The sweep's controllers have a 1 N m torque limit instead of 0.01 N m, so that an
unstable loop diverges instead of being held in a limit cycle by the limit (a stable loop never needs more
than 2e-3 N m).
"""
import math
import time

import numpy as np

from ancf_model.control import SPEED_CONTROL_DEFAULTS
from .linear import rigid, slider_crank_modes, worst_growth
from ancf_model.cosim.loops import monolithic, speed_loop
from ancf_model.cosim.master import CoSimulationError

STEPS = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1, 0.2, 0.5, 1.0)
SCHEMES = ("gauss_seidel", "jacobi")
#: a small gear motor referred to the crank: rotor 1e-6 kg m^2 (10 g cm^2) through a 50:1 gearhead
MOTOR_INERTIA = 2.5e-3
_D = SPEED_CONTROL_DEFAULTS
CASES = (
    ("default gains, no motor", {}, dict(kp=_D["kp"], ki=_D["ki"], t_filter=_D["t_filter"], filter_order=_D["filter_order"])),
    ("10x gains, no motor", {}, dict(kp=10 * _D["kp"], ki=10 * _D["ki"], t_filter=_D["t_filter"], filter_order=_D["filter_order"])),
    ("user's gains (20 ms filter), no motor", {}, dict(kp=0.01, ki=0.1, t_filter=0.02, filter_order=1)),
    ("default gains, motor 2.5e-3", {"motor_inertia": MOTOR_INERTIA},
     dict(kp=_D["kp"], ki=_D["ki"], t_filter=_D["t_filter"], filter_order=_D["filter_order"])),
    ("10x gains, motor 2.5e-3", {"motor_inertia": MOTOR_INERTIA},
     dict(kp=10 * _D["kp"], ki=10 * _D["ki"], t_filter=_D["t_filter"], filter_order=_D["filter_order"])),
    ("user's gains (20 ms filter), motor 2.5e-3", {"motor_inertia": MOTOR_INERTIA}, dict(kp=0.01, ki=0.1, t_filter=0.02, filter_order=1)),
)
LIMIT = 1.0
REFERENCE_STEP = 1e-4


def _error(result, ref, h_ref=REFERENCE_STEP):
    t = result["time"]
    k = np.rint(t / h_ref).astype(int)
    keep = k < len(ref)
    w, w_ref = result["SliderCrank.crank_speed"][keep], ref["SliderCrank.crank_speed"][k[keep]]
    return float(np.sqrt(np.mean((w - w_ref) ** 2)) / np.sqrt(np.mean(w_ref ** 2)))


def stability_map(t_end=10.0, steps=STEPS, cases=CASES, schemes=SCHEMES, log=None):
    """One record per (case, scheme, step): dict(case, scheme, step, status, t_fail, error, wall)."""
    records = []
    for label, plant, gains in cases:
        controller = dict(gains, torque_limit=LIMIT)
        start = time.perf_counter()
        try:
            ref = monolithic("SliderCrank", t_end, plant, controller, dt_out=REFERENCE_STEP, h_max=REFERENCE_STEP)
        except RuntimeError as exc:              # the law itself destabilises the plant: no reference
            reason = f"monolithic loop failed: {exc}"
            if log:
                log(f"{label}: {reason}")
            records += [dict(case=label, scheme=scheme, step=step, status=reason, t_fail=math.nan, error=math.nan,
                             wall=0.0) for scheme in schemes for step in steps]
            continue
        if log:
            log(f"{label}: reference {time.perf_counter() - start:.1f} s")
        for scheme in schemes:
            broken = False
            for step in steps:
                rec = dict(case=label, scheme=scheme, step=step, status="ok", t_fail=math.nan, error=math.nan,
                           wall=0.0)
                if broken:                       # larger steps of a broken loop are not run
                    rec["status"] = "not run"
                    records.append(rec)
                    continue
                cosim = speed_loop("SliderCrank", plant, controller)
                start = time.perf_counter()
                try:
                    result = cosim.run(t_end, step, scheme=scheme)
                    rec["error"] = _error(result, ref)
                    if not rec["error"] <= 1.0:
                        rec["status"] = "error > 100 %"
                except CoSimulationError as exc:
                    rec["status"], rec["t_fail"] = "diverged", float(exc.t)
                    if len(exc.result) > 1:
                        rec["error"] = _error(exc.result, ref)
                rec["wall"] = time.perf_counter() - start
                broken = rec["status"] != "ok"
                records.append(rec)
                if log:
                    log(f"  {scheme:12s} {step:7.4g} s: {rec['status']:13s} error {rec['error']:.3g}"
                        + (f" (at t = {rec['t_fail']:.3g} s)" if rec["status"] == "diverged" else ""))
    return records


def theory_map(steps=STEPS, cases=CASES, schemes=SCHEMES, n_angles=8, h_max=1e-3, rho_inf=0.9):
    """One record per (case, scheme, step): the largest growth rate [1/s] of the linearised loop over n_angles
    configurations of a revolution (full: every mode of model B; rigid: the rigid mode alone, the classical
    estimate), and the frequency [Hz] of the fastest-growing mode."""
    modes = {}
    out = []
    for label, plant, gains in cases:
        J = plant.get("motor_inertia", 0.0)
        if J not in modes:
            modes[J] = slider_crank_modes(n_angles, plant)[1]
        kw = dict(h_max=h_max, rho_inf=rho_inf, filter_order=gains.get("filter_order", 1))
        for scheme in schemes:
            for step in steps:
                full = worst_growth(modes[J], gains["kp"], gains["ki"], gains["t_filter"], step, scheme, **kw)
                rig = worst_growth([rigid(m) for m in modes[J]], gains["kp"], gains["ki"], gains["t_filter"], step,
                                   scheme, **kw)
                out.append(dict(case=label, scheme=scheme, step=step, growth=full[0], frequency=full[1],
                                growth_rigid=rig[0]))
    return out


def boundaries(records, theory, t_end):
    """Per (case, scheme): the smallest step that broke in the co-simulation, the smallest step where the
    linear loop grows e-fold within the run (growth > 1 / t_end), and where the rigid-crank estimate becomes
    unstable (growth_rigid > 0)."""
    out = {}
    for rec in records:
        key = (rec["case"], rec["scheme"])
        out.setdefault(key, dict(measured=math.inf, theory=math.inf, rigid=math.inf))
        if rec["status"] not in ("ok", "not run"):
            out[key]["measured"] = min(out[key]["measured"], rec["step"])
    for rec in theory:
        key = (rec["case"], rec["scheme"])
        if rec["growth"] > 1.0 / t_end:
            out[key]["theory"] = min(out[key]["theory"], rec["step"])
        if rec["growth_rigid"] > 0.0:
            out[key]["rigid"] = min(out[key]["rigid"], rec["step"])
    return out


def stability_figure(path, records, theory, t_end):
    """Error against communication step per case (a panel per motor inertia), Jacobi dashed, Gauss-Seidel
    solid; x: the co-simulation broke there; the linear estimate's boundary as a vertical tick."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cases = list(dict.fromkeys(r["case"] for r in records))
    panels = [[c for c in cases if "no motor" in c], [c for c in cases if "no motor" not in c]]
    bounds = boundaries(records, theory, t_end)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2), sharey=True)
    for ax, group, title in zip(axes, panels, ("no motor (the paper's slider-crank)",
                                              f"motor inertia {MOTOR_INERTIA:g} kg m^2 at the crank")):
        for i, case in enumerate(group):
            color = f"C{i}"
            for scheme, style in (("gauss_seidel", "-"), ("jacobi", "--")):
                rows = [r for r in records if r["case"] == case and r["scheme"] == scheme]
                ok = [(r["step"], r["error"]) for r in rows if r["status"] == "ok" and r["error"] > 0]   # 0: the
                # step of the reference itself (Gauss-Seidel at 1e-4 s is the monolithic loop)
                bad = [(r["step"], min(r["error"], 3.0) if math.isfinite(r["error"]) else 3.0) for r in rows
                       if r["status"] in ("diverged", "error > 100 %")]
                if ok:
                    ax.loglog(*zip(*ok), style, color=color, marker="o", ms=3,
                              label=f"{case.split(',')[0]}, {scheme.replace('_', '-')}")
                if bad:
                    ax.loglog(*zip(*bad), "x", color=color, ms=9, mew=2)
                b = bounds[(case, scheme)]["theory"]
                if math.isfinite(b):
                    ax.axvline(b, color=color, ls=style, lw=0.8, alpha=0.6)
        ax.axhline(1.0, color="k", lw=0.8)
        ax.text(1.2e-4, 1.15, "100 %", fontsize=8)
        ax.set_xlabel("communication step [s]")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="lower right")
    axes[0].set_ylabel("rms error of the crank speed vs monolithic")
    fig.suptitle(f"Speed loop around SliderCrank (FMU defaults: model B, rod 4 el), {t_end:g} s of the default profile: x = the "
                 f"co-simulation diverged (or error > 100 %); vertical lines: the linear loop grows e-fold "
                 f"within the run", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
