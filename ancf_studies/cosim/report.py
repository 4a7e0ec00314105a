"""The co-simulated speed loops: every number and figure of docs/cosimulation.md, in one run.

    python -m ancf_studies cosim-report                   # all parts, FMUs from dist/ (built if missing)
    python -m ancf_studies cosim-report --only bench      # the wall-time table alone (benchmarks/cosim.py)
    python -m ancf_studies cosim-report --only map --t-map 10

Parts:
  default    the default experiment (SpeedController + SliderCrank at their defaults, 40 s) through the FMUs:
             Gauss-Seidel and Jacobi at 1 ms, 1.6 ms (SliderCrank's DefaultExperiment step) and 10 ms; settling of the revolution-mean crank speed,
             vibration of the crank speed per second; docs/figures/cosim_slider_crank.png (Gauss-Seidel, 1 ms)
  long       the default loop for 200 s (the profile holds 5 rad/s from 20 s on), Gauss-Seidel and Jacobi at
             1 ms, 1.6 ms and 10 ms, in-process slaves (the FMUs' numbers): the crank-speed vibration per 20 s;
             Jacobi at 1.6 and 10 ms again with a little Rayleigh damping (beta = 2.5e-4 s on both links)
  agreement  the three masters (ours: Jacobi; fmpy's SSP runner; libcosim) over the default experiment
  rho        the growth a user reported (the user's gains, 1 ms, rho_inf 0.9/0.5/0): with the acceleration
             jump of a held input at each step start (the fix) and without it, in the co-simulation and in
             the linearised loop
  map        where the coupling breaks: steps x schemes x gains x motor inertia against the monolithic loop,
             with the linearised loop's growth rates; docs/figures/cosim_stability.png, cosim_stability.csv
  recovery   the variable step: a discard rolled back and retried, and a loop the fixed step loses
  spinup     SpinUp driven by the SpeedController (hub 40 kg m^2) against the prescribed Eq. 56 motion;
             docs/figures/cosim_spin_up.png
  bench      wall time of 10 s of the default loop per master against the monolithic run, one process
Results go to stdout and docs/figures/cosim_results.md.
"""
import math
import time
from pathlib import Path

import numpy as np

from ancf_model.control import SETPOINT_PROFILE_DEFAULTS, speed_controller
from ancf_model.cosim import (CoSimulationError, VariableStep, monolithic, revolution_mean, settling, speed_loop,
                              vibration)
from ancf_model.cosim.loops import SPIN_UP_LOOP
from ancf_model.results import structured
from ..fmus import build_fmus
from ..provenance import provenance_markdown, write_sidecar

ROOT = Path(__file__).resolve().parents[2]

PARTS = ("default", "long", "agreement", "rho", "map", "recovery", "spinup", "bench")
SIGNALS = ("SliderCrank.crank_speed", "SliderCrank.crank_angle", "SpeedController.torque",
           "SliderCrank.rod_midpoint_deflection")
T_DEFAULT = 40.0
P = SETPOINT_PROFILE_DEFAULTS
HOLDS = ((P["ramp_time"], P["step_time"]), (P["step_time"], T_DEFAULT))


class Report:
    def __init__(self, path, command):
        self.path, self.command = path, command
        self.lines = []

    def __call__(self, text=""):
        print(text, flush=True)
        self.lines.append(text)

    def write(self):
        with open(self.path, "w") as f:
            f.write(f"# {self.command} results\n\n{provenance_markdown(self.command)}\n\n(the numbers of "
                    "docs/cosimulation.md)\n\n```\n" + "\n".join(self.lines) + "\n```\n")


def _run(backend, scheme, step, t_end, fmu_dir, plant=None, controller=None, variable=None):
    cosim = speed_loop("SliderCrank", plant, controller, backend=backend, fmu_dir=fmu_dir)
    try:
        start = time.perf_counter()
        result = cosim.run(t_end, step, scheme=scheme, variable=variable)
        return result, time.perf_counter() - start, cosim.stats
    finally:
        cosim.close()


def loop_summary(result, log, label):
    t = result["time"]
    law = speed_controller().setpoint
    sp = np.array([law(x) for x in t])
    mean = revolution_mean(t, result["SliderCrank.crank_angle"])
    settle = settling(t, sp, mean, HOLDS)
    vib = vibration(t, result["SliderCrank.crank_speed"])
    defl = result["SliderCrank.rod_midpoint_deflection"]
    hold = [(t >= a) & (t <= b) for a, b in HOLDS]
    log(f"{label}: settling of the revolution-mean speed into +-1 %: "
        + ", ".join(f"{a:g} s hold: {s:.2f} s (end error {100 * e:.3f} %)" for (a, _), (s, e) in zip(HOLDS, settle)))
    log(f"    speed within a revolution at the end of the holds: "
        + ", ".join(f"{result['SliderCrank.crank_speed'][m & (t > b - 2)].min():.2f}..."
                    f"{result['SliderCrank.crank_speed'][m & (t > b - 2)].max():.2f} rad/s" for m, (_, b) in zip(hold, HOLDS)))
    log(f"    rod midpoint deflection, max |.| per hold: "
        + ", ".join(f"{1e3 * np.abs(defl[m]).max():.2f} mm" for m in hold)
        + f"; crank-speed vibration rms per second (s 10-20 / 30-40): {vib[10:20].max():.3f} / {vib[30:40].max():.3f} rad/s")
    log("    crank-speed vibration rms per second, s 0-39 [rad/s]: " + " ".join(f"{v:.2g}" for v in vib))
    return settle, vib


def part_default(fmu_dir, out, log):
    from .plots import loop_figure
    log("== default experiment: SpeedController and SliderCrank at their defaults, 40 s, through the FMUs")
    results = {}
    for scheme in ("gauss_seidel", "jacobi"):
        for step in (1e-3, 1.6e-3, 1e-2):
            try:
                result, wall, _ = _run("fmu", scheme, step, T_DEFAULT, fmu_dir)
            except CoSimulationError as exc:
                log(f"{scheme} {step:g} s: {exc}")
                continue
            results[(scheme, step)] = result
            loop_summary(result, log, f"{scheme} {step * 1e3:g} ms ({wall:.1f} s wall)")
    mono = monolithic("SliderCrank", T_DEFAULT, dt_out=1e-3)
    loop_summary(mono, log, "monolithic (h_max 1 ms)")
    gs = results[("gauss_seidel", 1e-3)]
    log(f"    Gauss-Seidel 1 ms vs monolithic: max |difference| / max |value|: "
        + ", ".join(f"{n.split('.')[1]} {np.abs(gs[n] - mono[n]).max() / np.abs(mono[n]).max():.2g}" for n in SIGNALS))
    loop_figure(out / "cosim_slider_crank.png", gs, "SliderCrank", {},
                title="SpeedController + SliderCrank at their defaults, Gauss-Seidel, 1 ms, 40 s (whole run)")
    log(f"wrote {out / 'cosim_slider_crank.png'}")
    return results


def part_long(log, t_end=200.0, beta=2.5e-4):
    log(f"== the default loop for {t_end:g} s: crank-speed vibration rms per second, largest in each 20 s "
        "(in-process slaves; the FMUs give the same numbers)")
    cases = [(scheme, step, None) for scheme in ("gauss_seidel", "jacobi") for step in (1e-3, 1.6e-3, 1e-2)]
    cases += [("jacobi", step, beta) for step in (1.6e-3, 1e-2)]
    for scheme, step, damping in cases:
        plant = None if damping is None else dict(rod_damping=damping, crank_damping=damping)
        start = time.perf_counter()
        try:
            r = speed_loop("SliderCrank", plant).run(t_end, step, scheme=scheme)
        except CoSimulationError as exc:
            log(f"  {scheme:12s} {step * 1e3:4.3g} ms{'' if damping is None else f', beta {damping:g} s'}: {exc}")
            continue
        v = vibration(r["time"], r["SliderCrank.crank_speed"])
        blocks = [v[i:i + 20].max() for i in range(0, len(v), 20)]
        rate = math.log(blocks[-1] / blocks[2]) / (t_end - 60.0)
        log(f"  {scheme:12s} {step * 1e3:4.3g} ms{'' if damping is None else f', beta {damping:g} s':17s}: "
            + " ".join(f"{b:.3g}" for b in blocks) + f" rad/s; mean growth 40-60 s -> last 20 s {rate:+.3g} /s "
            f"({time.perf_counter() - start:.0f} s wall)")


def part_agreement(fmu_dir, log, t_end=T_DEFAULT, step=1e-3):
    from .others import run_libcosim, run_ssp
    log(f"== three masters, Jacobi coupling, {step * 1e3:g} ms, {t_end:g} s")
    ours, wall, _ = _run("fmu", "jacobi", step, t_end, fmu_dir)
    start = time.perf_counter()
    ssp = run_ssp(Path(fmu_dir) / "SliderCrankSpeedControl.ssp", t_end, step)
    w_ssp = time.perf_counter() - start
    start = time.perf_counter()
    cosim = run_libcosim(fmu_dir, t_end, step)
    w_cosim = time.perf_counter() - start
    for name, other, w in (("fmpy SSP", ssp, w_ssp), ("libcosim", cosim, w_cosim)):
        diffs = {n: np.abs(other[n] - ours[n]).max() / np.abs(ours[n]).max() for n in SIGNALS}
        log(f"{name:9s} vs our Jacobi master: max |difference| / max |value| "
            + ", ".join(f"{n.split('.')[1]} {d:.2g}" for n, d in diffs.items()) + f"   ({w:.1f} s wall, ours {wall:.1f} s)")


def part_rho(log, t_end=10.0, step=1e-3):
    """A user's loop (kp 0.01, ki 0.1, 20 ms filter, the 0.01 N m limit, a ramp to 3 rad/s),
    Gauss-Seidel at 1 ms, in-process slaves, for rho_inf 0.9, 0.5, 0: the crank-speed vibration per second
    with the library as it is (a held input's jump shifts the accelerations at the step start) and with that
    shift switched off (the integrator as before the fix: the new torque enters through the equations of
    the step, from accelerations that balance the old one); and the linearised loop's growth rate both ways."""
    from .linear import growth_rate, plant_modes
    from ancf_model.cosim.loops import _split_plant
    from ancf_model.integrators.generalized_alpha import GeneralizedAlpha
    from ancf_model.mechanisms import slider_crank
    log(f"== the rho_inf = 0.9 growth: the user's gains, Gauss-Seidel {step * 1e3:g} ms, {t_end:g} s, "
        "ramp to 3 rad/s over 5 s")
    user = dict(kp=0.01, ki=0.1, t_filter=0.02, filter_order=1, speed_1=3.0, ramp_time=5.0, speed_2=3.0, step_time=5.0)
    s = slider_crank(crank_torque="input", **_split_plant("SliderCrank", None)[0]).finalize()
    modes = plant_modes(s, s.initial_state()[0], "crank_torque", "crank_speed")
    original = GeneralizedAlpha._input_jump
    for fixed in (True, False):
        if not fixed:
            GeneralizedAlpha._input_jump = lambda self, state, X: None
        try:
            for rho in (0.9, 0.5, 0.0):
                rate = growth_rate(modes, user["kp"], user["ki"], user["t_filter"], step, "gauss_seidel",
                                   rho_inf=rho, load_jump=fixed)
                cosim = speed_loop("SliderCrank", dict(rho_inf=rho), user)
                what = "with the jump (now)" if fixed else "without it (before)"
                try:
                    r = cosim.run(t_end, step, scheme="gauss_seidel")
                    vib = vibration(r["time"], r["SliderCrank.crank_speed"], window=0.02)
                    log(f"  {what:20s} rho_inf {rho:3.1f}: crank-speed vibration per second "
                        + " ".join(f"{v:.2g}" for v in vib) + f" rad/s; linear loop growth {rate[0]:+.3g} /s "
                        f"({rate[1]:.0f} Hz)")
                except CoSimulationError as exc:
                    vib = vibration(exc.result["time"], exc.result["SliderCrank.crank_speed"], window=0.02)
                    log(f"  {what:20s} rho_inf {rho:3.1f}: diverged at t = {exc.t:.3g} s; vibration per second "
                        + " ".join(f"{v:.2g}" for v in vib) + f" rad/s; linear loop growth {rate[0]:+.3g} /s "
                        f"({rate[1]:.0f} Hz)")
        finally:
            GeneralizedAlpha._input_jump = original


def part_map(out, log, t_map):
    from .study import CASES, boundaries, stability_figure, stability_map, theory_map
    log(f"== stability map: {t_map:g} s of the default profile, against the monolithic loop at h_max = 1e-4 s")
    start = time.perf_counter()
    theory = theory_map()
    log(f"theory (linearised loop, 8 angles, model B, GA rho 0.9, h_max 1 ms): {time.perf_counter() - start:.0f} s")
    records = stability_map(t_end=t_map, log=log)
    bounds = boundaries(records, theory, t_map)
    log("boundaries [s]: measured (diverged or error > 100 %) | linear loop grows e-fold in the run | rigid crank unstable")
    for (case, scheme), b in bounds.items():
        log(f"  {case:45s} {scheme:12s} {b['measured']:8.4g} | {b['theory']:8.4g} | {b['rigid']:8.4g}")
    log("growth rates of the linearised loop [1/s] (fastest mode, Hz) at 1 ms and 10 ms:")
    for case, _, _ in CASES:
        for scheme in ("gauss_seidel", "jacobi"):
            row = {r["step"]: r for r in theory if r["case"] == case and r["scheme"] == scheme}
            log(f"  {case:45s} {scheme:12s} " + "  ".join(f"{h * 1e3:g} ms: {row[h]['growth']:.3g} ({row[h]['frequency']:.0f} Hz)"
                                                        for h in (1e-3, 1e-2)))
    stability_figure(out / "cosim_stability.png", records, theory, t_map)
    names = ("case", "scheme", "step", "status", "t_fail", "error", "growth", "frequency", "growth_rigid")
    th = {(r["case"], r["scheme"], r["step"]): r for r in theory}
    import csv
    with open(out / "cosim_stability.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for r in records:
            t = th[(r["case"], r["scheme"], r["step"])]
            w.writerow([r["case"], r["scheme"], repr(r["step"]), r["status"], repr(r["t_fail"]), repr(r["error"]),
                        repr(t["growth"]), repr(t["frequency"]), repr(t["growth_rigid"])])
    write_sidecar(out / "cosim_stability.csv", "python -m ancf_studies cosim-report --only map")
    log(f"wrote {out / 'cosim_stability.png'}, {out / 'cosim_stability.csv'}")


def replot_map(out, t_map):
    import csv
    from .study import stability_figure
    records, theory = [], []
    with open(out / "cosim_stability.csv") as f:
        for row in csv.DictReader(f):
            key = dict(case=row["case"], scheme=row["scheme"], step=float(row["step"]))
            records.append(dict(key, status=row["status"], t_fail=float(row["t_fail"]), error=float(row["error"])))
            theory.append(dict(key, growth=float(row["growth"]), frequency=float(row["frequency"]),
                               growth_rigid=float(row["growth_rigid"])))
    stability_figure(out / "cosim_stability.png", records, theory, t_map)
    print(f"wrote {out / 'cosim_stability.png'}")


def part_recovery(fmu_dir, log):
    log("== variable step: discard, rollback, retry")
    bang = dict(setpoint="input", kp=1.0, ki=0.0, t_filter=0.0, torque_limit=5000.0)
    cosim = speed_loop("SliderCrank", None, bang, backend="fmu", fmu_dir=fmu_dir)
    cosim.bounds = {}
    cosim.slaves["SpeedController"].set({"speed_setpoint": 1e6})
    try:
        r = cosim.run(2e-3, 1e-3, scheme="gauss_seidel",
                      variable=VariableStep(h_min=1e-6, h_max=1e-3, rtol=1e9, grow_after=10 ** 9))
        log(f"5000 N m bang from rest: {cosim.stats['discarded']} discard(s), accepted steps {np.diff(r['time'])} s "
            f"(SliderCrank's Newton fails on the second 1 ms step; both FMUs restored, retried as two 0.5 ms steps)")
    finally:
        cosim.close()
    user = dict(kp=0.01, ki=0.1, t_filter=0.02, filter_order=1, torque_limit=1.0)
    for scheme in ("gauss_seidel", "jacobi"):
        for variable in (None, VariableStep(h_min=1e-5, h_max=1e-2, rtol=0.5),
                         VariableStep(h_min=1e-5, h_max=1e-2, rtol=1e9)):
            what = "fixed 10 ms" if variable is None else (f"variable, rtol {variable.rtol:g}")
            try:
                r, wall, stats = _run("fmu", scheme, 1e-2, 10.0, fmu_dir, controller=user, variable=variable)
                h = np.diff(r["time"])
                log(f"user's gains, 1 N m limit, {scheme}, {what}: completes 10 s; {stats['steps']} steps "
                    f"(median {np.median(h) * 1e3:.3g} ms, smallest {h.min() * 1e3:.3g} ms), {stats['rejected']} "
                    f"rejected, {stats['discarded']} discarded, {stats['jumps']} jumps; max |crank speed| in the last "
                    f"2 s {np.abs(r['SliderCrank.crank_speed'][r['time'] > 8]).max():.2f} rad/s; {wall:.1f} s wall")
            except CoSimulationError as exc:
                log(f"user's gains, 1 N m limit, {scheme}, {what}: {str(exc)[:220]}")


def part_spinup(out, log):
    from .plots import loop_figure
    from ancf_model.mechanisms import spin_up
    from ancf_model.simulation import Simulation
    log("== SpinUp (Simo & Vu-Quoc, model D) driven by the SpeedController, Gauss-Seidel 10 ms, 30 s")
    plant, ctrl = SPIN_UP_LOOP["plant"], SPIN_UP_LOOP["controller"]
    log(f"hub inertia {plant['hub_inertia']:g} kg m^2, gains kp {ctrl['kp']:g}, ki {ctrl['ki']:g}, "
        f"t_filter {ctrl['t_filter']:g} s, limit {ctrl['torque_limit']:g} N m")
    cosim = speed_loop("SpinUp", plant, ctrl)
    result = cosim.run(30.0, 1e-2, scheme="gauss_seidel")
    from ancf_model.cosim.loops import _split_plant
    mech, integ = _split_plant("SpinUp", None)                 # the SpinUp FMU's defaults, prescribed motion
    log(f"plant: SpinUp FMU defaults (model = auto): {mech}, {integ}")
    prescribed = Simulation(spin_up("simo", **mech), **integ).run(30.0, 1e-2)
    mono = monolithic("SpinUp", 30.0, plant, ctrl, dt_out=1e-2)
    tip, tip_p = result["SpinUp.tip_transverse_deflection"], prescribed["tip_transverse_deflection"]
    t = result["time"]
    i, j = np.argmax(np.abs(tip)), np.argmax(np.abs(tip_p))
    after = t > 16.0
    log(f"peak tip deflection (hub frame): controlled {tip[i]:.4f} m at {t[i]:.2f} s, prescribed {tip_p[j]:.4f} m at "
        f"{prescribed['t'][j]:.2f} s: {100 * (abs(tip[i]) / abs(tip_p[j]) - 1):+.1f} %")
    log(f"largest |difference| of the tip deflection {np.abs(tip - tip_p).max():.4f} m "
        f"({100 * np.abs(tip - tip_p).max() / np.abs(tip_p).max():.1f} % of the peak), rms "
        f"{np.sqrt(np.mean((tip - tip_p) ** 2)):.4f} m")
    log(f"after the spin-up (t > 16 s): tip vibration amplitude controlled {np.ptp(tip[after]) / 2 * 1e3:.1f} mm, "
        f"prescribed {np.ptp(tip_p[after]) / 2 * 1e3:.1f} mm")
    log(f"hub speed: largest lag behind Eq. 56 {np.abs(result['SpinUp.hub_speed'] - prescribed['hub_speed']).max():.3f} "
        f"rad/s, at 30 s {result['SpinUp.hub_speed'][-1]:.4f} rad/s; torque: controlled max "
        f"{np.abs(result['SpeedController.torque']).max():.0f} N m, prescribed motion needs "
        f"{np.abs(prescribed['hub_drive_torque']).max():.0f} N m")
    log(f"co-simulation vs monolithic loop (h_max {integ['h_max'] * 1e3:g} ms): max |tip difference| "
        f"{np.abs(tip - mono['SpinUp.tip_transverse_deflection']).max():.2g} m")
    ref = structured(["time", "SpinUp.hub_speed", "SpinUp.hub_angle", "SpinUp.tip_transverse_deflection",
                      "SpeedController.torque"], np.column_stack([prescribed["t"], prescribed["hub_speed"],
                                                                  prescribed["hub_angle"],
                                                                  prescribed["tip_transverse_deflection"],
                                                                  prescribed["hub_drive_torque"]]))
    loop_figure(out / "cosim_spin_up.png", result, "SpinUp", ctrl, others=[("prescribed Eq. 56 motion", ref)],
                title="SpinUp (hub 40 kg m^2) driven by the SpeedController, Gauss-Seidel 10 ms, 30 s (whole run)")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot(t, tip, label="speed-controlled hub (co-simulation)")
    ax.plot(prescribed["t"], tip_p, "--", label="prescribed Eq. 56 hub motion")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("tip deflection, hub frame [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "cosim_spin_up_tip.png", dpi=110)
    plt.close(fig)
    log(f"wrote {out / 'cosim_spin_up.png'}, {out / 'cosim_spin_up_tip.png'}")


def part_bench(fmu_dir, log, t_end=10.0, step=1e-3):
    from .others import run_libcosim, run_ssp
    log(f"== wall time of {t_end:g} s of the default loop at {step * 1e3:g} ms (one process, warm caches)")
    rows = []
    start = time.perf_counter()
    monolithic("SliderCrank", t_end, dt_out=step)
    rows.append(("monolithic (the law inside the integrator)", time.perf_counter() - start))
    for backend in ("fmu", "library"):
        for scheme in ("gauss_seidel", "jacobi"):
            rows.append((f"ours, {scheme}, {'FMUs' if backend == 'fmu' else 'in-process'}",
                         _run(backend, scheme, step, t_end, fmu_dir)[1]))
    _, wall, stats = _run("fmu", "gauss_seidel", step, t_end, fmu_dir,
                          variable=VariableStep(h_min=1e-5, h_max=1e-2, rtol=0.05))
    rows.append((f"ours, variable step (rtol 0.05, {stats['steps']} steps), FMUs", wall))
    start = time.perf_counter()
    run_ssp(Path(fmu_dir) / "SliderCrankSpeedControl.ssp", t_end, step)
    rows.append(("fmpy SSP runner", time.perf_counter() - start))
    start = time.perf_counter()
    run_libcosim(fmu_dir, t_end, step)
    rows.append(("libcosim (libcosimpy)", time.perf_counter() - start))
    mono = rows[0][1]
    log("| master | wall time [s] | x monolithic |")
    log("|---|---|---|")
    for name, wall in rows:
        log(f"| {name} | {wall:.2f} | {wall / mono:.1f} |")


def add_arguments(parser):
    """The ``cosim-report`` command of ``python -m ancf_studies``."""
    parser.add_argument("--fmu-dir", default=str(ROOT / "dist"))
    parser.add_argument("--out", default=str(ROOT / "docs" / "figures"))
    parser.add_argument("--only", action="append", choices=PARTS, default=None)
    parser.add_argument("--t-map", type=float, default=10.0, help="horizon of the stability map [s]")
    parser.add_argument("--replot-map", action="store_true",
                        help="only redraw cosim_stability.png from cosim_stability.csv (no runs)")


def command(args):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fmu_dir = Path(args.fmu_dir)
    if args.replot_map:
        replot_map(out, args.t_map)
        return 0
    if not (fmu_dir / "SliderCrankSpeedControl.ssp").is_file():
        build_fmus(fmu_dir)
    what = "python -m ancf_studies cosim-report" + "".join(f" --only {p}" for p in args.only or ())
    log = Report(out / ("cosim_results.md" if not args.only else f"cosim_results_{'_'.join(args.only)}.md"), what)
    parts = args.only or PARTS
    start = time.perf_counter()
    runs = {"default": lambda: part_default(fmu_dir, out, log), "long": lambda: part_long(log),
            "agreement": lambda: part_agreement(fmu_dir, log), "rho": lambda: part_rho(log),
            "map": lambda: part_map(out, log, args.t_map), "recovery": lambda: part_recovery(fmu_dir, log),
            "spinup": lambda: part_spinup(out, log), "bench": lambda: part_bench(fmu_dir, log)}
    for part in PARTS:
        if part in parts:
            runs[part]()
    log(f"done in {time.perf_counter() - start:.0f} s")
    log.write()
    return 0
