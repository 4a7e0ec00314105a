"""Sections 1 and 2 of docs/stability.md: explicit methods, generalised-alpha. Each function draws its
section's charts into ``png_dir`` and returns its Markdown lines (``rel``: the charts' directory relative to
the page), from ``runner.run_all``'s results."""
import math
import os

import numpy as np

from .charts import save
from .explicit import EXPLICIT_METHODS, imaginary_stability_limit


def _explicit_chart(ex, methods, plt, png_dir):
    """explicit.png: omega_max against the element length, the measured limits against 2/omega_max."""
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.6))
    for k in sorted({r["modes"] for r in ex}):
        rows = [r for r in ex if r["modes"] == k and r["method"] == methods[0]]
        ax[0].loglog([r["element_length"] for r in rows], [r["omega_max"] for r in rows], "o-", label=f"{k} modes")
    ax[0].set_xlabel("element length [m]")
    ax[0].set_ylabel("omega_max [rad/s]")
    ax[0].set_title("Largest eigenfrequency, cantilever (pinned frame)")
    ax[0].legend()
    ax[0].grid(True, which="both", alpha=0.3)
    marks = {"central_difference": "s", "RK45": "o", "DOP853": "^"}
    for m in methods:
        rows = [r for r in ex if r["method"] == m]
        ax[1].loglog([r["estimate_2"] for r in rows], [r["h_limit"] for r in rows], marks[m], label=f"{m} measured")
    lo = min(r["estimate_2"] for r in ex) / 1.5
    hi = max(r["estimate_2"] for r in ex) * 1.5
    xs = np.array([lo, hi])
    for m, ls in zip(methods, (":", "--", "-.")):
        beta = imaginary_stability_limit(m, 2000, 10.0)
        ax[1].loglog(xs, xs * beta / 2, ls, color="grey", lw=1, label=f"{beta:.3g}/omega_max ({m})")
    ax[1].set_xlabel("estimate 2/omega_max [s]")
    ax[1].set_ylabel("largest stable fixed step [s]")
    ax[1].set_title("Measured limit against the estimate")
    ax[1].legend(fontsize=8)
    ax[1].grid(True, which="both", alpha=0.3)
    save(plt, fig, os.path.join(png_dir, "explicit.png"))


def explicit(results, plt, png_dir, rel):
    """1. Explicit methods: the chart of omega_max and of the measured limits, the table of the limits, the
    reading. Returns the page's lines."""
    md = []
    ex = results["explicit"]
    methods = sorted({r["method"] for r in ex}, key=EXPLICIT_METHODS.index)
    _explicit_chart(ex, methods, plt, png_dir)
    ratios = {m: [r["h_limit"] * r["omega_max"] for r in ex if r["method"] == m] for m in methods}
    one = {(r["elements"], r["modes"]): r["omega_max"] for r in ex if r["method"] == methods[0]}
    els = sorted({e for e, _ in one})
    mds = sorted({k for _, k in one})
    el_factor = [one[(els[i + 1], k)] / one[(els[i], k)] for i in range(len(els) - 1) for k in mds]
    mode_factor = {k: np.mean([one[(e, k)] / one[(e, 0)] for e in els]) for k in mds}
    shares = [r["axial_share"] for r in ex if r["method"] == methods[0]]
    md += ["## 1. Explicit methods: the largest stable step", "",
           f"![explicit]({rel}/explicit.png)", "",
           "The unloaded cantilever of the paper (L = 2.4 m, E = 1e6 Pa, pinned frame, A with modes, E without) "
           "is started from its reference state with small random velocities (every mode excited) and integrated "
           "with fixed steps for 2000 steps; a step is unstable when the mechanical energy of this undamped, "
           "conservative system grows 100-fold (`explicit_limit` bisects to 2 %). RK45 and DOP853 are scipy's "
           "solvers with max_step = h and tolerances so loose that every step is accepted at h; the central "
           "difference (leapfrog) is the classical explicit scheme of structural dynamics, run by the study itself. "
           "omega_max is the largest eigenfrequency of the linearised system (`omega_max`: "
           "sqrt of the largest |eigenvalue| of M^-1 K, the exact tangent, not symmetrised).", "",
           "| elements | modes | element length [m] | omega_max [rad/s] | " +
           " | ".join(f"{m} limit [s]" for m in methods) + " | 2/omega_max [s] |",
           "|---|---|---|---|" + "---|" * len(methods) + "---|"]
    for e in els:
        for k in mds:
            rows = {r["method"]: r for r in ex if r["elements"] == e and r["modes"] == k}
            r0 = rows[methods[0]]
            md.append(f"| {e} | {k} | {r0['element_length']:.3g} | {r0['omega_max']:.4g} | " +
                      " | ".join(f"{rows[m]['h_limit']:.3g}" for m in methods) + f" | {r0['estimate_2']:.3g} |")
    betas = {m: imaginary_stability_limit(m, 2000, 10.0) for m in methods}
    md += ["", "* **The estimate.** Measured h_limit x omega_max: " + "; ".join(
        f"{m} {min(v):.3g}-{max(v):.3g}" for m, v in ratios.items()) + ". The central difference fails at "
           "2/omega_max, as its analysis says. Each Runge-Kutta method has its own constant, the extent of its "
           "stability region along the imaginary axis (`imaginary_stability_limit`, from scipy's tableaux): "
           f"DOP853 {betas.get('DOP853', float('nan')):.3g} (|R(iy)| <= 1 up to there), so it steps "
           f"{betas.get('DOP853', float('nan')) / 2:.2g} times 2/omega_max; RK45 has |R(iy)| > 1 already from "
           "y = 1.0, but grows by only 2e-6 per step there and 3 % per step at y = 2, so its limit depends on the "
           f"horizon: {betas.get('RK45', float('nan')):.3g}/omega_max for amplitude growth 10 in 2000 steps. "
           "2/omega_max is therefore within a factor of 2 of the measured limit for the central difference and "
           "RK45, and a factor 3 below it for DOP853; the method's own constant over omega_max predicts the "
           "measured limits to within " + ", ".join(
               f"{100 * max(abs(r['h_limit'] / r['estimate_method'] - 1) for r in ex if r['method'] == m):.2g} % ({m})"
               for m in methods) + " (RK45 steps further than its estimate because the random start puts only part "
           "of the energy into the fastest mode). Tested: the 2/omega_max estimate within a factor of 2 "
           "(central difference, RK45), the method's constant within 20 % (all three).",
           f"* **What raises omega_max.** Halving the element length multiplies omega_max by "
           f"{min(el_factor):.3g}-{max(el_factor):.3g}: it is the axial branch, omega ~ c/l_e (c = sqrt(E/rho) = "
           f"{math.sqrt(1e6 / 2770):.3g} m/s); {100 * min(shares):.0f}" + (f"-{100 * max(shares):.0f}" if round(100 * max(shares))
           != round(100 * min(shares)) else "") + " % of that mode's "
           "kinetic energy is in the axial (x) coordinates. Each mode raises it further, by a factor of " +
           ", ".join(f"{mode_factor[k]:.2f} ({k} mode{'s' if k > 1 else ''})" for k in mds if k) +
           " on average over the meshes: the clamped-clamped mode shapes interpolate the axial displacement too "
           "(Eq. 2), and mode k adds an axial field of wavenumber lambda_k / l_e. Bending never sets omega_max "
           "here: its frequencies scale with r c lambda_k^2 / l_e^2 and the radius of gyration r = "
           f"{math.sqrt(1.215e-8 / 0.0018) * 1e3:.2g} mm is small against every element length."]
    exb = results.get("explicit_B") or []
    if exb:
        md.append("* **Model B is the exception**: its average strain gives the slopes no axial stiffness "
                  "(only the chord carries it), so its omega_max is " + ", ".join(
                      f"{r['omega_max']:.3g} rad/s ({r['elements']} el, {r['modes']} modes; DOP853 limit "
                      f"{r['h_limit']:.3g} s)" for r in exb) +
                  " against the pinned frame's " + ", ".join(
                      f"{one.get((r['elements'], r['modes']), float('nan')):.3g}" for r in exb) +
                  " rad/s. That is why, of all models, only B finished the slider-crank with the scipy methods.")
    for a in results.get("adaptive", []):
        md.append(f"* **With error control** (DOP853, tol {a['tol']:g}, slider-crank Model {a['model']}, "
                  f"0..{a['t_end']:g} s): {a['steps']} steps, mean step {a['mean_step']:.3g} s, against the fixed-step "
                  f"limit {a['estimate_method']:.3g} s = {betas.get('DOP853', 5.96):.3g}/omega_max (omega_max = "
                  f"{a['omega_max']:.4g} rad/s): the accepted steps average {a['mean_step'] / a['estimate_method']:.2f} "
                  "of the stability limit; the error control, which sees the unresolved axial oscillation, keeps "
                  "them at or below it, far below what the motion needs. "
                  f"CPU {a['cpu_time']:.2f} s for {a['t_end']:g} s of motion.")
    md.append("")
    return md


def _generalized_alpha_chart(hws, results, plt, png_dir):
    """generalized_alpha.png: the spectral radius of one step, theory and measured."""
    fig, ax = plt.subplots(1, 1, figsize=(7.5, 4.6))
    for (rho, curve), style in zip(results["ga_theory"].items(), ("-", "--", "-.", ":")):
        ax.semilogx(hws, curve, style, label=f"rho_inf = {rho:g}, theory")
        pts = results["ga_measured"][rho]
        ax.semilogx([p[0] for p in pts], [p[1] for p in pts], "o", mfc="none", color="k", ms=6)
        ax.semilogx([p[0] for p in pts], [p[2] for p in pts], "x", color="tab:red", ms=6)
    ax.plot([], [], "o", mfc="none", color="k", label="measured: oscillator")
    ax.plot([], [], "x", color="tab:red", label="measured: the rod's highest axial mode")
    for h, ls in ((1e-3, ":"), (1e-2, "--")):
        w = results["sc_omega_max"]["D"]
        ax.axvline(h * w, color="grey", ls=ls, lw=1)
        ax.text(h * w, 0.05, f" slider-crank D\n h = {h * 1e3:g} ms", fontsize=8)
    ax.set_xlabel("h omega")
    ax.set_ylabel("spectral radius of one step")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title("Generalised-alpha: damping of unresolved modes")
    save(plt, fig, os.path.join(png_dir, "generalized_alpha.png"))


def generalized_alpha(results, plt, png_dir, rel):
    """2. Generalised-alpha: the chart of the spectral radius (theory and measured), the slider-crank at large
    steps. Returns the page's lines."""
    md = []
    hws = results["ga_hws"]
    _generalized_alpha_chart(hws, results, plt, png_dir)
    wmax = results["sc_omega_max"]
    md += ["## 2. Generalised-alpha: rho_inf = 1 against rho_inf < 1 at large steps", "",
           f"![generalised-alpha]({rel}/generalized_alpha.png)", "",
           "Lines: the spectral radius of one step on x'' = -w^2 x, from the method's equations "
           "(`ga_amplification_matrix`, Arnold-Bruls form with the library's parameters). Circles: the library's "
           "integrator on that oscillator; crosses: on the slider-crank rod (4 elements, clamped) released in "
           f"its highest mode (axial, omega = {results['ga_bar_omega']:.4g} rad/s), its amplitude measured by "
           "projection on the mode (`ga_decay`). With rho_inf = 1 nothing is damped at any step; with rho_inf < 1 "
           "the unresolved modes lose the factor rho_inf per step. The rod's axial modes are unresolved at every "
           "practical step: omega_max of the slider-crank = " + ", ".join(f"{m} {w:.3g}" for m, w in wmax.items()) +
           " rad/s, so h omega_max = " + f"{1e-3 * wmax['D']:.3g}" + " at 1 ms (Model D).", "",
           "The slider-crank (paper meshes) at large steps; errors against the converged reference:", "",
           "| model | h [ms] | " + " | ".join(f"rho_inf {rho:g}" for rho in (1.0, 0.9, 0.5, 0.0)) + " |",
           "|---|---|---|---|---|---|"]
    steps_rec = results["ga_steps"]

    def cell(r):
        if r["status"] != "ok":
            return "**fails**: " + r["status"].replace("simulation failed: ", "")[:70]
        return f"{100 * r['error']:.3g} %, {r['newton_per_step']:.1f} it/step"
    for model in "ABCDE":
        for h in sorted({r["h_max"] for r in steps_rec}):
            rows = {r["rho_inf"]: r for r in steps_rec if r["model"] == model and r["h_max"] == h}
            md.append(f"| {model} | {h * 1e3:g} | " + " | ".join(cell(rows[rho]) for rho in (1.0, 0.9, 0.5, 0.0)) + " |")
    fails = {rho: sorted({(r["model"], r["h_max"]) for r in steps_rec if r["rho_inf"] == rho and r["status"] != "ok"})
             for rho in (1.0, 0.9, 0.5, 0.0)}
    md += ["", "* **rho_inf = 1** fails the Newton iteration at " + (", ".join(
        f"{m} {h * 1e3:g} ms" for m, h in fails[1.0]) or "no step") + "; **rho_inf = 0.9** at " + (", ".join(
        f"{m} {h * 1e3:g} ms" for m, h in fails[0.9]) or "no step") + "; rho_inf = 0.5 at " + (", ".join(
        f"{m} {h * 1e3:g} ms" for m, h in fails[0.5]) or "no step") + "; rho_inf = 0 at " + (", ".join(
        f"{m} {h * 1e3:g} ms" for m, h in fails[0.0]) or "no step") + ". The undamped axial modes, excited at second "
           "order by the bending and by the torque cut at 0.7 s, keep their energy with rho_inf = 1, and the "
           "Newton iteration on the stiff axial equations at h omega ~ 100-1000 stalls; numerical damping removes "
           "them within a few steps. Fewer Newton iterations per step with smaller rho_inf say the same.",
           "* **Re-measured after the Newton fix:** with the default rho_inf = 0.9 every model now runs at "
           "h = 10 ms and 20 ms (both failed before); " + (", ".join(f"{m} at {h * 1e3:g} ms" for m, h in fails[0.9])
                                                            or "none") + " still fail(s). "
           "Running is not being right: with rho_inf = 0.9 the models are " + ", ".join(
               f"{100 * min(r['error'] for r in steps_rec if r['rho_inf'] == 0.9 and r['h_max'] == h and r['status'] == 'ok'):.3g}"
               f"-{100 * max(r['error'] for r in steps_rec if r['rho_inf'] == 0.9 and r['h_max'] == h and r['status'] == 'ok'):.3g} % "
               f"off at {h * 1e3:g} ms" for h in sorted({r['h_max'] for r in steps_rec})) +
           ": the 3 % of the FMU defaults needs h <= 2 ms (Model B: 1 ms)."]
    stiff = results.get("ga_stiff") or []
    if stiff:
        md += ["", "Both links 100 times stiffer (E_crank = 1e11 Pa, E_rod = 5e9 Pa; the axial frequencies 10 times "
               "higher), against the reference of that mechanism. rho_inf = 1 fails at 10 ms (B), where the default "
               "0.9 now runs; but the rod deflection, 100 times smaller, is then carried by vibration that no "
               "step here resolves (27-51 % off at 1-10 ms), so this case shows only the stability side:", "",
               "| model | h [ms] | rho_inf 1 | rho_inf 0.9 | rho_inf 0.5 |", "|---|---|---|---|---|"]
        for model in sorted({r["model"] for r in stiff}):
            for h in sorted({r["h_max"] for r in stiff}):
                rows = {r["rho_inf"]: r for r in stiff if r["model"] == model and r["h_max"] == h}
                md.append(f"| {model} | {h * 1e3:g} | " + " | ".join(cell(rows[rho]) for rho in (1.0, 0.9, 0.5)) + " |")
    md.append("")
    return md
