"""Sections 3 and 4 of docs/stability.md and its list of failures: strain at growing spin speed, statics
against the elastica, the coarse meshes. Each section function draws its charts into ``png_dir`` and
returns its Markdown lines (``rel``: the charts' directory relative to the page)."""
import math
import os

import numpy as np

from .charts import save
from .strain import crossings


def _fmt_cross(c):
    if c is None:
        return "not passed"
    how, x = c
    return f"{how} {x:.3g}" if how == "<=" else f"{x:.3g}"


#: line and marker of a formulation in the large-deformation chart: the dashed ones (A, C) lie on a solid
#: one (A with modes on E of the same mesh, C on D) and are drawn smaller and on top, so both stay visible
_ELASTICA_STYLE = {("pinned_frame", False): ("-", "o", 6), ("pinned_frame", True): ("--", "^", 4),
                   ("cma_average_strain", False): ("-", "s", 6), ("cma_average_strain", True): ("-", "s", 6),
                   ("cma_nonlinear_strain", True): ("-", "o", 6), ("cma_takahashi_shimizu", True): ("--", "^", 4)}


def _by_mesh(el):
    """``large_deformation_study``'s records per mesh: ((formulation, elements, modes), records by load)."""
    for key in dict.fromkeys((r["formulation"], r["elements"], r["modes"]) for r in el):
        yield key, sorted([r for r in el if (r["formulation"], r["elements"], r["modes"]) == key],
                          key=lambda r: r["alpha"])


def plot_large_deformation(el, path, plt):
    """The chart of ``large_deformation_study``'s records: tip error against the load, per mesh."""
    fig, ax = plt.subplots(1, 1, figsize=(8, 4.8))
    for key, rows in _by_mesh(el):
        ok = [r for r in rows if r["status"] == "ok"]
        ls, marker, ms = _ELASTICA_STYLE.get((key[0], key[2] > 0), ("-", "o", 6))
        lab = f"{rows[0]['model']} ({key[0]}), {key[1]} el, {key[2]} modes"
        line, = ax.loglog([r["alpha"] for r in ok], [max(r["error"], 1e-7) for r in ok], ls=ls, marker=marker,
                          label=lab, ms=ms, zorder=3 if ls == "--" else 2)
        bad = [r for r in rows if r["status"] != "ok"]
        if bad:
            ax.loglog([r["alpha"] for r in bad], [1.0] * len(bad), "x", color=line.get_color(), ms=9)
    for thr in (0.01, 0.1):
        ax.axhline(thr, color="grey", ls=":", lw=1)
    ax.set_xlabel("tip load P L^2 / EI")
    ax.set_ylabel("tip displacement error against the elastica")
    ax.set_title("Cantilever statics, coarse meshes (x at 100 %: Newton failed; dashed: on a solid curve)",
                 fontsize=10)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    save(plt, fig, path)


def _spin_strain_chart(keys, spin, plt, png_dir):
    """strain_spin.png: the errors of each model against the root strain of the steady spin."""
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.6))
    for key in keys:
        rows = sorted([r for r in spin if (r["model"], r["elements"], r["modes"]) == key], key=lambda r: r["speed"])
        lab = f"{key[0]}, {key[1]} el" + (f", {key[2]} modes" if key[2] else "")
        for a, field in zip(ax, ("error_longitudinal", "error_transverse")):
            a.loglog([r["strain"] for r in rows], [r[field] for r in rows], "o-", label=lab)
    for a, what in zip(ax, ("tip longitudinal deflection (steady extension)", "tip transverse deflection")):
        for thr in (0.01, 0.1):
            a.axhline(thr, color="grey", ls=":", lw=1)
        a.set_xlabel("root axial strain of the steady spin, rho w^2 L^2 / (2E)")
        a.set_ylabel("error against Model D, 16 el")
        a.set_title(what, fontsize=10)
        a.grid(True, which="both", alpha=0.3)
    ax[0].legend(fontsize=8)
    fig.suptitle("Spin-up (Simo & Vu-Quoc beam) at growing final speed")
    save(plt, fig, os.path.join(png_dir, "strain_spin.png"))


def spin_strain(results, plt, png_dir, rel):
    """3a. The spin-up at growing speed: the chart of the errors against the root strain, the crossings of 1 %
    and 10 %. Returns the page's lines."""
    md = []
    spin = [r for r in results["spin"] if r.get("model") != "reference"]
    keys = list(dict.fromkeys((r["model"], r["elements"], r["modes"]) for r in spin))
    _spin_strain_chart(keys, spin, plt, png_dir)
    speeds = sorted({r["speed"] for r in spin})
    md += ["## 3. Strain: average strain (B) against the full nonlinear strain (D), and the pinned frame under "
           "large deformation", "",
           f"![spin]({rel}/strain_spin.png)", "",
           "The spin-up beam of Simo & Vu-Quoc (Eq. 56 profile, T_s = 15 s, 30 s) at final speeds omega_s = " +
           ", ".join(f"{w:g}" for w in speeds) + " rad/s, the root strain of the steady spin growing as "
           "rho omega^2 L^2 / (2E). Reference: Model D (Green-Lagrange strain) with 16 elements at the same step "
           "h = min(5 ms, 0.05 rad / omega_s). Where the error passes 1 % and 10 % (the speed, rad/s, interpolated "
           "log-log; `<=`: already at the slowest speed; `not passed`: never in this range; a failed run counts as "
           "passing both, at its speed):", "",
           "| model | mesh | longitudinal: 1 % | 10 % | transverse: 1 % | 10 % | failures |", "|---|---|---|---|---|---|---|"]
    for key in keys:
        rows = sorted([r for r in spin if (r["model"], r["elements"], r["modes"]) == key], key=lambda r: r["speed"])
        xs = [r["speed"] for r in rows]
        cl = crossings(xs, [r["error_longitudinal"] for r in rows])
        ct = crossings(xs, [r["error_transverse"] for r in rows])
        fl = "; ".join(f"{r['speed']:g} rad/s: {r['reason'][:60]}" for r in rows if r["status"] != "ok") or "-"
        md.append(f"| {key[0]} | {key[1]} el, {key[2]} modes | {_fmt_cross(cl[0.01])} | {_fmt_cross(cl[0.1])} | "
                  f"{_fmt_cross(ct[0.01])} | {_fmt_cross(ct[0.1])} | {fl} |")
    first_fail = {k: min((r["speed"] for r in spin if (r["model"], r["elements"], r["modes"]) == k
                          and r["status"] != "ok"), default=None) for k in keys}
    strain_at = {r["speed"]: r["strain"] for r in spin}

    def fail_text(k):
        w = first_fail[k]
        return "never fails here" if w is None else f"its Newton iteration fails from {w:g} rad/s (root strain {strain_at[w]:.2g})"
    md += ["", "* **B** carries its mesh error at every speed (on 2 elements " + f"{100 * min(r['error_longitudinal'] for r in spin if (r['model'], r['elements']) == ('B', 2) and r['status'] == 'ok'):.2g}"
           " % and more on the extension; on 8 elements " + f"{100 * min(r['error_longitudinal'] for r in spin if (r['model'], r['elements']) == ('B', 8) and r['status'] == 'ok'):.2g}"
           " %), and as the strain grows it fails outright: on 2 elements " + fail_text(("B", 2, 2)) + ", on 8 elements "
           + fail_text(("B", 8, 2)) + ". The average strain (d - l)/l puts the element's centrifugal stretch, "
           "which grows from the tip to the root, into one number, and its force is not the gradient of an energy; "
           "the frame-free D and C on coarse meshes keep running at every speed.",
           "* **D and C** (Green-Lagrange and stretch strain) lose accuracy with speed because the centrifugal "
           "stiffening needs more elements, not because of the strain measure: at the highest speed they differ "
           "from each other by less than from the reference. Above 1 % root strain the strain measures are "
           "different materials (Green-Lagrange is St. Venant-Kirchhoff, the stretch a linear Biot law); the "
           "reference is D's.",
           "* **The pinned frame** (A, E) is the first to go: its strain is linear in the frame through each "
           "element's nodes, so the geometric stiffness of the centrifugal force acts only through the rotation "
           "of those frames, not inside an element. A (2 el, 2 modes) is " +
           f"{100 * next(r['error_longitudinal'] for r in spin if (r['model'], r['elements'], r['modes']) == ('A', 2, 2) and r['speed'] == speeds[0]):.2g}"
           f" % off on the extension at {speeds[0]:g} rad/s and " + fail_text(("A", 2, 2)) + "; E (5 el) keeps "
           "running but passes 10 % at " + " and ".join(
               _fmt_cross(crossings(sorted(r["speed"] for r in spin if (r["model"], r["elements"]) == ("E", 5)),
                                    [r[f] for r in sorted((r for r in spin if (r["model"], r["elements"]) == ("E", 5)),
                                                          key=lambda r: r["speed"])])[0.1])
               for f in ("error_longitudinal", "error_transverse")) + " rad/s (extension, transverse).",
           "* The reference's own convergence (16 against 32 elements, longitudinal / transverse): " + ", ".join(
               f"{r['speed']:g} rad/s {100 * r['ref_check_longitudinal']:.2g} / {100 * r['ref_check_transverse']:.2g} %"
               for r in sorted({r['speed']: r for r in spin if 'ref_check_longitudinal' in r}.values(),
                               key=lambda r: r['speed'])) + "; crossings below those figures are not resolved.",
           "", "Measured errors (longitudinal / transverse, %):", "",
           "| omega_s [rad/s] | root strain | " + " | ".join(f"{k[0]} {k[1]}el {k[2]}m" for k in keys) + " |",
           "|---|---|" + "---|" * len(keys)]
    for w in speeds:
        rows = {(r["model"], r["elements"], r["modes"]): r for r in spin if r["speed"] == w}
        strain = next(r["strain"] for r in spin if r["speed"] == w)
        md.append(f"| {w:g} | {strain:.2g} | " + " | ".join(
            (f"{100 * rows[k]['error_longitudinal']:.2g} / {100 * rows[k]['error_transverse']:.2g}"
             if rows[k]["status"] == "ok" else "fails") if k in rows else "" for k in keys) + " |")
    md.append("")
    return md


def elastica(results, plt, png_dir, rel):
    """3b. Statics against the elastica: the chart, the load at which each coarse mesh passes 1 % and 10 %.
    Returns the page's lines."""
    md = []
    el = results["elastica"]
    plot_large_deformation(el, os.path.join(png_dir, "large_deformation.png"), plt)
    alphas = sorted({r["alpha"] for r in el})
    rot = {r["alpha"]: r["tip_rotation"] for r in el}
    md += [f"![large deformation]({rel}/large_deformation.png)", "",
           "The paper's cantilever beam under a dead tip load P, statics (`static_tip`, load stepping), against the "
           "inextensible elastica EI theta'' = P cos(theta) (`elastica`, shooting to 1e-12; it reproduces the "
           "classical tip deflections 0.3017 L at PL^2/EI = 1 and 0.8106 L at 10). In the chart the dashed curves lie on "
           "solid ones: A (1 element, 2 modes) on E (1 element), and C on D of the same mesh. The load at which each "
           "coarse mesh's tip error passes 1 % and 10 % (P L^2/EI, with the exact tip rotation in degrees):", "",
           "| model | mesh | 1 % | 10 % | failures |", "|---|---|---|---|---|"]

    def with_rot(c):
        if c is None or c[0] == "<=":
            return _fmt_cross(c)
        return f"{c[1]:.3g} ({math.degrees(-np.interp(c[1], alphas, [rot[a] for a in alphas])):.0f} deg)"
    for key, rows in _by_mesh(el):
        c = crossings([r["alpha"] for r in rows], [r["error"] for r in rows])
        fl = "; ".join(f"{r['alpha']:g}: {r['reason'][:50]}" for r in rows if r["status"] != "ok") or "-"
        md.append(f"| {rows[0]['model']} ({key[0]}) | {key[1]} el, {key[2]} modes | {with_rot(c[0.01])} | "
                  f"{with_rot(c[0.1])} | {fl} |")
    err = {(r["formulation"], r["elements"], r["modes"], r["alpha"]): r["error"] for r in el}
    md += ["", "* **The pinned frame** (A, E) measures the strain linearly in the frame through the element's nodes: "
           "r'.i - 1 of a bent but unstretched element is cos(phi) - 1 < 0 (phi: the slope against the chord), a "
           "spurious compression that EA (1.5e5 times EI/m^2 here) turns into forces far above the tip load. One "
           "element passes 1 % at a tip rotation of about 7 degrees and 10 % at about 30; its modes do not help "
           "(1 element with 2 modes gives the same numbers: the modes are clamped at both nodes and the frame does "
           "not see them). Refining helps only slowly, and not monotonically: 2 elements are " +
           f"{100 * err.get(('pinned_frame', 2, 0, 0.05), float('nan')):.2g} % off already at P L^2/EI = 0.05 (1 element: "
           f"{100 * err.get(('pinned_frame', 1, 0, 0.05), float('nan')):.2g} %, 4: "
           f"{100 * err.get(('pinned_frame', 4, 0, 0.05), float('nan')):.2g} %), an error that grows as the load squared "
           "(measured from 1e-3 to 0.05); we have not found why two elements are worse than one.",
           "* **B** on one element ignores the load's geometric effect (its tip deflection stays the linear "
           "P L^3/3EI: the average strain of the single element is set by the chord, which bending shortens) and "
           "its static Newton iteration fails from P L^2/EI = 5.",
           "* **C and D** (frame-free) on one element with 2 modes stay within 1 % up to a tip rotation of 30 "
           "degrees and within 10 % to 85 degrees; on 2 elements within 1 % to 84 degrees.", ""]
    return md


def _coarse_meshes_chart(coarse, results, plt, png_dir):
    """coarse_meshes.png: the error of every rod mesh, and the coarsest runs against the reference."""
    fig, ax = plt.subplots(1, 2, figsize=(12.5, 4.6))
    for form, rows in sorted(coarse.items()):
        rows = sorted(rows, key=lambda r: r[3])
        line, = ax[0].loglog([r[3] for r in rows], [r[2] for r in rows], "o", label=form, ms=5, alpha=0.8)
        for e, k, err, n, st in rows:
            if e == 1:
                ax[0].annotate(f"{e}/{k}", (n, err), fontsize=6, color=line.get_color())
    ax[0].axhline(0.03, color="grey", ls=":", lw=1)
    ax[0].set_xlabel("coordinates (absolute + modes)")
    ax[0].set_ylabel("rod midpoint deflection error")
    ax[0].set_title("Slider-crank, h = 0.25 ms: every rod mesh (labels: 1 element/modes)", fontsize=10)
    ax[0].legend(fontsize=8)
    ax[0].grid(True, which="both", alpha=0.3)
    for (lab, r), style in zip(results["coarse_runs"].items(), ("-", "--", "-.")):
        ax[1].plot(r["t"], 1e3 * r["rod_midpoint_deflection"], style, label=lab, lw=1.2 if lab == "reference" else 1)
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("rod midpoint deflection [mm]")
    ax[1].legend(fontsize=8)
    ax[1].grid(True, alpha=0.3)
    save(plt, fig, os.path.join(png_dir, "coarse_meshes.png"))


def coarse_meshes(results, plt, png_dir, rel):
    """4. Too few modes and elements: the chart of the coarse meshes' errors, why Model B with one rod element
    fails. Returns the page's lines."""
    md = []
    coarse = results["coarse"]
    _coarse_meshes_chart(coarse, results, plt, png_dir)
    md += ["## 4. Too few modes and elements", "", f"![coarse]({rel}/coarse_meshes.png)", "",
           "Every rod mesh of the selection rows (1-8 elements, 0-3 modes, the crank at the model's mesh) at "
           "h = 0.25 ms, nominal torque, against the converged reference. The error of each formulation on the "
           "coarsest meshes (rod elements x modes -> error, %):", "",
           "| formulation | " + " | ".join(f"1 el {k} m" for k in range(4)) + " | " +
           " | ".join(f"2 el {k} m" for k in range(4)) + " |", "|---|" + "---|" * 8]
    for form, rows in sorted(coarse.items()):
        d = {(e, k): err for e, k, err, n, st in rows}
        md.append(f"| {form} | " + " | ".join(
            f"{100 * d[(e, k)]:.3g}" if (e, k) in d else "" for e in (1, 2) for k in range(4)) + " |")
    sp = results["spectra"]
    ch = {(r["model"], r["elements"], r["modes"]): r for r in results["chord"]}

    def freqs(key, spurious):
        return ", ".join(f"{w:.1f}" for w, s in sp[key] if w > 1 and ((s > 0.5) == spurious))
    b12 = ch.get(("B", 1, 2))
    c12 = ch.get(("C", 1, 2))
    md += ["", "**Why Model B with one rod element fails (65 %).** Its average strain (d - l)/l takes the chord "
           "as the element's stretch, and gives the nodal slopes and the mode coordinates no axial stiffness "
           "at all: only bending resists changing their x components with the chord fixed. On one 0.304 m "
           "element that bending stiffness is small, and the linearised slider-crank of B (1 el, 2 modes) has "
           f"modes at {freqs(('B', 1, 2), True)} rad/s whose motion is all in those x components (the "
           f"'slope-stretch' modes), besides the true ones at {freqs(('B', 1, 2), False)} rad/s. The converged "
           f"rod (E, 16 el) has only {freqs(('E', 16, 0), False)} rad/s below 1000 rad/s, plus its first axial "
           f"mode at {freqs(('E', 16, 0), True)} rad/s; Model C on the same single element has "
           f"{freqs(('C', 1, 2), False)} (bending) and {freqs(('C', 1, 2), True)} rad/s (axial). The lowest spurious "
           "mode lies below the rod's first bending mode; the torque ramp and, more, the cut at 0.7 s excite it, "
           "and the midpoint of the curved rod moves with it.",
           "" if b12 is None or c12 is None else
           f"At the largest deflection before the cut (t = {b12['t']:.2f} s) B's element is at chord strain "
           f"{b12['chord_strain']:.2g} with arc-length strain {b12['arc_strain']:.2g}: the arc has stretched "
           f"{b12['arc_strain'] / max(c12['arc_strain'], 1e-30):.1f} times more than in Model C "
           f"(chord {c12['chord_strain']:.2g}, arc {c12['arc_strain']:.2g}), because B cannot see the chord "
           "shortening by bending. With two elements the spurious modes of B rise to " +
           f"{freqs(('B', 2, 2), True)} rad/s and the error falls to the few per cent of the table.",
           "",
           "**The others on one rod element.** A single conventional element (0 modes) cannot take the rod's "
           "bending shape, whatever the formulation (64-77 % off). With modes, the frame-free C and D reach "
           + ", ".join(f"{k} mode{'s' if k > 1 else ''}: C {100 * cm:.2g} %, D {100 * dm:.2g} %" for k, cm, dm in (
               (k, {(e, kk): err for e, kk, err, n, st in coarse.get('cma_takahashi_shimizu', [])}.get((1, k), float('nan')),
                {(e, kk): err for e, kk, err, n, st in coarse.get('cma_nonlinear_strain', [])}.get((1, k), float('nan')))
               for k in (1, 2, 3))) +
           "; the pinned frame with modes stays near 10 % on one element (its frame does not see the clamped "
           "modes' shortening, section 3) and needs two (2-3 %).", ""]
    return md


def failures(results):
    """Every failure of the studies, with its reason. Returns the page's lines."""
    md = []
    spin = [r for r in results["spin"] if r.get("model") != "reference"]
    md += ["## Every failure, with its reason", "", "| study | case | reason |", "|---|---|---|"]
    for r in results["explicit"] + (results.get("explicit_B") or []):
        md.append(f"| explicit {r['method']} ({r['formulation']}) | {r['elements']} el, {r['modes']} modes, "
                  f"h = {r['h_unstable']:.3g} s | {r['reason']} |")
    for r in results["ga_steps"] + (results.get("ga_stiff") or []):
        if r["status"] != "ok":
            md.append(f"| generalised-alpha slider-crank{' (stiff)' if r in (results.get('ga_stiff') or []) else ''} "
                      f"| {r['model']}, h = {r['h_max'] * 1e3:g} ms, rho_inf {r['rho_inf']:g} | {r['status']} |")
    for r in results["elastica"]:
        if r["status"] != "ok":
            md.append(f"| statics vs elastica | {r['model']} {r['elements']} el {r['modes']} modes, PL^2/EI = "
                      f"{r['alpha']:g} | {r['reason']} |")
        elif r["error"] > 0.1:
            md.append(f"| statics vs elastica | {r['model']} {r['elements']} el {r['modes']} modes, PL^2/EI = "
                      f"{r['alpha']:g} | model error {100 * r['error']:.3g} % > 10 % |")
    for r in spin:
        if r["status"] != "ok":
            md.append(f"| spin-up strain | {r['model']} {r['elements']} el, omega_s = {r['speed']:g} | {r['reason']} |")
    md.append("")
    return md
