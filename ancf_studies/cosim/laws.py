"""Controller laws tried against the undamped SliderCrank, in the linearised sampled loop and in 200 s
co-simulations. Writes docs/figures/cosim_results_laws.md (see docs/cosimulation.md, "Controller laws
tried").

    python -m ancf_studies cosim-laws            # linear scans and the 200 s trials of filter stages
    python -m ancf_studies cosim-laws --linear   # the linear scans only
    python -m ancf_studies cosim-laws --modes    # one flexible mode at a time (cosim_results_laws_modes.md)

Cases: Gauss-Seidel (g) and Jacobi (j) at 1, 1.6, 10 ms; plant without motor (n) and with the study's motor
inertia 2.5e-3 kg m^2 (m); the worst growth rate [1/s] over 8 configurations of a revolution @ its frequency
[Hz]. Laws (kp 2e-3, ki 1e-3 unless named):
  lead-lag    the PI on (1 - hf) y + hf z, y the 0.5 s filter of the speed, z a t_hf filter of it (t_hf = 0:
              the speed itself): C = (kp + ki/s) (1 + hf T_f s)/(1 + T_f s) for t_hf = 0
  derivative  the 0.5 s filtered PI minus kd (m - z), z a t_d filter of the speed m (a filtered derivative)
  stages      the PI on first-order filters in series (unequal ones: ``stage_loop_map`` below; equal ones are
              the SpeedController's filter_order, in cosim.linear)
The 200 s trials run the SpeedController law (control.pi_sample) with the parameters named.
"""
import math
import time
from pathlib import Path

import numpy as np

from ancf_model import control
from ..provenance import provenance_markdown
from . import linear

ROOT = Path(__file__).resolve().parents[2]

CASES = [(s, h) for s in ("gauss_seidel", "jacobi") for h in (1e-3, 1.6e-3, 1e-2)]
LINES = []


def log(text=""):
    print(text, flush=True)
    LINES.append(text)


def stage_loop_map(modes, kp, ki, stages, H, scheme, h_max=1e-3, rho_inf=0.9):
    """cosim.linear.loop_map for a PI on len(stages) first-order filters in series (generalised-alpha with
    the load jump; no limit)."""
    w, b, c, zeta = modes
    n, m = len(w), 4
    nx, delayed, ns = m * n, scheme == "jacobi", len(stages)
    N = nx + 2 + ns + delayed
    iu, iys, ii = nx, list(range(nx + 1, nx + 1 + ns)), nx + 1 + ns
    ip = ii + 1
    E, C, J = np.eye(N), np.zeros(N), np.eye(N)
    C[1:nx:m] = c
    prev = C
    for k, T in zip(iys, stages):
        a = 1 - math.exp(-H / T)
        J[k] = (1 - a) * E[k] + a * prev
        prev = J[k].copy()
    I = E[ii] - H * prev
    U = -kp * prev + ki * I
    applied = E[ip] if delayed else U
    for i in range(n):
        J[m * i + 2] += b[i] * (applied - E[iu])
        J[m * i + 3] += b[i] * (applied - E[iu])
    J[iu], J[ii] = applied, I
    if delayed:
        J[ip] = U
    S = np.eye(N)
    sub = max(1, int(math.ceil(H / h_max - 1e-9)))
    for i in range(n):
        P, p = linear._ga_mode(w[i], zeta[i], b[i], H / sub, rho_inf)
        Pn, pn = np.eye(4), np.zeros(4)
        for _ in range(sub):
            Pn, pn = P @ Pn, P @ pn + p
        S[m * i:m * i + m, m * i:m * i + m] = Pn
        S[m * i:m * i + m, iu] = pn
    return S @ J


def table(label, sets, rate):
    cells = []
    for name, modes_list in sets:
        for scheme, H in CASES:
            r = max((rate(mm, H, scheme) for mm in modes_list), key=lambda x: x[0])
            cells.append(f"{name}{scheme[0]}{H * 1e3:g}:{r[0]:+.1e}@{r[1]:.0f}")
    log(f"  {label:34s} " + " ".join(cells))


def part_linear():
    start = time.perf_counter()
    _, plain = linear.slider_crank_modes(8)
    _, motor = linear.slider_crank_modes(8, dict(motor_inertia=2.5e-3))
    sets = (("n", plain), ("m", motor))
    kp, ki, tf = 2e-3, 1e-3, 0.5
    log("== linearised sampled loop: worst growth rate [1/s] @ frequency [Hz], over 8 configurations")
    for hf in (0.0, 0.05, 0.1, 0.2, 0.5, 1.0):
        table(f"lead-lag hf {hf:g}", sets, lambda mm, H, s: linear.worst_growth([mm], kp, ki, tf, H, s, hf_fraction=hf)[:2])
    for hf in (0.02, 0.05, 0.1):
        for thf in (0.005, 0.01, 0.02, 0.04):
            table(f"lead-lag hf {hf:g}, t_hf {thf:g} s", sets,
                  lambda mm, H, s: linear.worst_growth([mm], kp, ki, tf, H, s, hf_fraction=hf, t_hf=thf)[:2])
    for td in (5e-4, 2e-3, 5e-3):
        for kd in (1e-5, 3e-5, 1e-4):
            table(f"derivative kd {kd:g}, t_d {td:g} s", sets,
                  lambda mm, H, s: linear.worst_growth([mm], kp, ki, tf, H, s, kd=kd, t_d=td)[:2])
    for g, st in (((2e-3, 1e-3), (0.5, 0.1)), ((2e-3, 1e-3), (0.25, 0.25)), ((2e-3, 1e-3), (0.1,) * 4),
                  ((1e-3, 5e-4), (0.1,) * 4), ((1e-3, 5e-4), (0.05,) * 4), ((2e-3, 1e-3), (0.5, 0.05, 0.05, 0.05)),
                  ((1e-3, 5e-4), (0.05,) * 6)):
        table(f"stages {st} kp {g[0]:g} ki {g[1]:g}", sets,
              lambda mm, H, s: linear.map_growth_rate(stage_loop_map(mm, g[0], g[1], st, H, s), H))
    log("  n equal stages of T (cosim.linear, filter_order = n), ki = kp / 2: worst growth over the 12 cases; the "
        "slowest pole of the rigid loop (rigid mode only, Gauss-Seidel 1 ms)")
    for n in (4, 5, 6):
        for T in (0.06, 0.07, 0.08, 0.1):
            for kp in (1e-3, 1.5e-3, 2e-3):
                worst = max(linear.worst_growth(mm, kp, kp / 2, T, H, s, filter_order=n)[0]
                            for _, mm in sets for s, H in CASES)
                slow = linear.worst_growth([linear.rigid(m) for m in plain], kp, kp / 2, T, 1e-3, "gauss_seidel",
                                           filter_order=n)[0]
                log(f"    {n} x {T:g} s, kp {kp:g}: worst {worst:+.1e} /s, rigid {slow:+.3f} /s")
    log(f"  ({time.perf_counter() - start:.0f} s wall)")


def part_trial(controller, cases=CASES, t_end=200.0, label=""):
    """200 s of the default loop with the SpeedController's parameters ``controller`` (in-process slaves)."""
    from ancf_model.cosim import CoSimulationError, revolution_mean, settling, speed_loop, vibration
    law = control.speed_controller().setpoint
    log(f"== {label}{controller}, {t_end:g} s, in-process slaves: crank-speed vibration rms per second, largest "
        "in each 20 s; settling of the revolution-mean speed into +-1 % of 4 rad/s (5 s hold) and 5 rad/s (20 s)")
    for scheme, h in cases:
        start = time.perf_counter()
        try:
            r = speed_loop("SliderCrank", None, controller).run(t_end, h, scheme=scheme)
        except CoSimulationError as exc:
            log(f"  {scheme:12s} {h * 1e3:4.3g} ms: {exc}")
            continue
        t = r["time"]
        v = vibration(t, r["SliderCrank.crank_speed"])
        blocks = [v[i:i + 20].max() for i in range(0, len(v), 20)]
        rate = math.log(blocks[-1] / blocks[2]) / (t_end - 60.0)
        late = math.log(blocks[-1] / blocks[-4]) / 60.0
        sp = np.array([law(x) for x in t])
        st = settling(t, sp, revolution_mean(t, r["SliderCrank.crank_angle"]), ((5.0, 20.0), (20.0, 40.0)))
        log(f"  {scheme:12s} {h * 1e3:4.3g} ms: " + " ".join(f"{b:.3g}" for b in blocks)
            + f" rad/s; growth 40-60 s -> last 20 s {rate:+.3g} /s, last 80 s {late:+.3g} /s; settling "
            f"{st[0][0]:.2f} s, {st[1][0]:.2f} s ({time.perf_counter() - start:.0f} s wall)")


def part_modes():
    """One mode at a time: the rigid mode and flexible mode i of the configuration at crank angle 0."""
    _, plain = linear.slider_crank_modes(8)
    w = plain[0][0]
    log("== one flexible mode at a time (with the rigid mode), configuration at crank angle 0: growth rate [1/s]")
    for scheme, H in (("jacobi", 1e-3), ("gauss_seidel", 1e-3), ("jacobi", 1e-2)):
        for hf, thf in ((0.0, 0.0), (0.05, 0.0), (0.05, 0.01)):
            cells = []
            for i in range(1, 12):
                sub = tuple(x[[0, i]] for x in plain[0])
                r = linear.growth_rate(sub, 2e-3, 1e-3, 0.5, H, scheme, hf_fraction=hf, t_hf=thf)[0]
                cells.append(f"{w[i] / (2 * math.pi):.0f} Hz {r:+.1e}")
            log(f"  {scheme:12s} {H * 1e3:g} ms, hf {hf:g}, t_hf {thf:g} s: " + ", ".join(cells))


TRIALS = (dict(kp=2e-3, ki=1e-3, t_filter=0.1, filter_order=4), dict(kp=2e-3, ki=1e-3, t_filter=0.06, filter_order=5),
          dict(kp=1.5e-3, ki=7.5e-4, t_filter=0.07, filter_order=5))
#: the trials at 10 ms
TRIALS_10MS = (dict(kp=1e-3, ki=5e-4, t_filter=0.1, filter_order=4), dict(kp=1e-3, ki=5e-4, t_filter=0.06, filter_order=5),
               dict(kp=1e-3, ki=5e-4, t_filter=0.06, filter_order=6))


def add_arguments(p):
    """The ``cosim-laws`` command of ``python -m ancf_studies``."""
    p.add_argument("--linear", action="store_true", help="the linear scans only")
    p.add_argument("--modes", action="store_true", help="one flexible mode at a time (cosim_results_laws_modes.md)")
    p.add_argument("--out", default=str(ROOT / "docs" / "figures"), help="directory of the page (default: docs/figures)")


def command(args):
    LINES.clear()
    if args.modes:
        part_modes()
        name, what = "cosim_results_laws_modes.md", "cosim-laws --modes"
    else:
        part_linear()
        if not args.linear:
            part_trial(dict(control.SPEED_CONTROL_DEFAULTS), label="the defaults: ")
            for ctrl in TRIALS:
                part_trial(ctrl)
            for ctrl in TRIALS_10MS:
                part_trial(ctrl, [("gauss_seidel", 1e-2), ("jacobi", 1e-2)])
        name, what = "cosim_results_laws.md", "cosim-laws" + (" --linear" if args.linear else "")
    out = Path(args.out) / name
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(f"# python -m ancf_studies {what} results\n\n{provenance_markdown(f'python -m ancf_studies {what}')}"
                   "\n\n```\n" + "\n".join(LINES) + "\n```\n")
    print(f"wrote {out}")
    return 0
