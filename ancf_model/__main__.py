"""Command line: run a mechanism, regenerate the paper's figures, or run the accuracy/speed study.

    python -m ancf_model run slider-crank --model B --t-end 1.6 --out results/
    python -m ancf_model figures --out docs/figures/
    python -m ancf_model study slider-crank                 # docs/studies/slider-crank.{csv,png,md}
    python -m ancf_model study all --scheduler dask --workers 2
    python -m ancf_model cosim --master gauss-seidel --step 1e-3 --t-end 40 --out results/

Bad input (unknown mechanism, model or method, a negative time span, ...) ends with a one-line error
listing the valid choices and exit code 2.
"""
import argparse
import os
import sys
import time

from .integrators import METHODS
from .mechanisms import MODELS


def _argument(convert, ok, expected):
    """An argparse type: ``convert(text)`` that must satisfy ``ok``, else a one-line error."""
    def parse(text):
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return value
    return parse


_positive = _argument(float, lambda v: 0.0 < v < float("inf"), "a finite number > 0")
_count = _argument(int, lambda v: v >= 0, "an integer >= 0")
_rho = _argument(float, lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]")
_count_positive = _argument(int, lambda v: v >= 1, "an integer >= 1")


class ProgressBar:
    """A plain stderr bar, shown only when the run takes longer than ``delay`` seconds."""

    def __init__(self, label, delay=1.0, width=40, stream=None):
        self.label, self.delay, self.width = label, delay, width
        self.stream = stream or sys.stderr
        self.start = time.time()
        self.shown = False

    def __call__(self, fraction, detail=""):
        elapsed = time.time() - self.start
        if elapsed < self.delay and fraction < 1.0:
            return
        if not self.shown and fraction >= 1.0:
            return
        self.shown = True
        n = int(self.width * fraction)
        eta = elapsed / fraction * (1 - fraction) if fraction > 0 else 0.0
        self.stream.write(f"\r{self.label} [{'#' * n}{'.' * (self.width - n)}] {100 * fraction:5.1f} % "
                          f"{detail}{elapsed:6.1f} s, {eta:5.1f} s left")
        if fraction >= 1.0:
            self.stream.write("\n")
        self.stream.flush()


class _Parser(argparse.ArgumentParser):
    """Errors as one line (prog: error: message, with the valid choices), exit code 2, no usage dump."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def parser():
    from .mechanisms import MECHANISMS
    p = _Parser(prog="python -m ancf_model",
                                description="CMS-ANCF flexible beams (Iwai & Kobayashi, DETC2003/VIB-48353)")
    sub = p.add_subparsers(dest="command", required=True, metavar="{run,figures,study,cosim}")
    r = sub.add_parser("run", help="simulate one mechanism and write CSV + PNG")
    r.add_argument("mechanism", choices=sorted(MECHANISMS))
    r.add_argument("--model", choices=MODELS, default=None, help="model A-E (default: the paper's CMS model)")
    r.add_argument("--t-end", type=_positive, default=None, help="time span [s] (default: the paper's)")
    r.add_argument("--dt-out", type=_positive, default=None, help="output interval [s]")
    r.add_argument("--method", choices=METHODS, default="generalized_alpha")
    r.add_argument("--h-max", type=_positive, default=None, help="(maximum) step [s]")
    r.add_argument("--rho-inf", type=_rho, default=0.9, help="generalized-alpha spectral radius at infinity")
    r.add_argument("--tol", type=_positive, default=1e-6, help="tolerance of the adaptive scipy methods")
    r.add_argument("--elements", type=_count, default=None, help="elements of the flexible body")
    r.add_argument("--modes", type=_count, default=None, help="CMS modes per element of the flexible body")
    r.add_argument("--out", default="results", help="output directory (default: results/)")
    r.add_argument("--no-plot", action="store_true", help="write the CSV only")
    f = sub.add_parser("figures", help="regenerate the paper's Figs. 4-11 and the table")
    f.add_argument("--out", default=os.path.join("docs", "figures"))
    f.add_argument("--only", choices=sorted(MECHANISMS), action="append", default=None,
                   help="restrict to a mechanism (repeatable)")
    s = sub.add_parser("study", help="work-precision study of a mechanism: error against CPU time (CSV, PNG, summary)")
    s.add_argument("mechanism", choices=sorted(MECHANISMS) + ["all"])
    s.add_argument("--out", default=os.path.join("docs", "studies"), help="output directory (default: docs/studies/)")
    s.add_argument("--quick", action="store_true", help="a few configurations on a short span, one timing each")
    s.add_argument("--models", default="ABCDE", help="our models to include, e.g. ABE (default: all)")
    s.add_argument("--scheduler", default="processes",
                   help="where the runs execute: processes (local worker processes, default), serial (this "
                        "process), dask (a dask.distributed LocalCluster) or a dask scheduler address tcp://host:port")
    s.add_argument("--workers", type=_count_positive, default=None,
                   help="worker processes for processes and dask (default: the number of cores)")
    s.add_argument("--repeats", type=_count_positive, default=None,
                   help="timed runs of each configuration, CPU time = median (default 3; --quick: 1)")
    s.add_argument("--cpu-budget", type=_positive, default=10.0,
                   help="CPU seconds of a scipy run before it is aborted (default 10)")
    s.add_argument("--no-peer", action="store_true", help="without the exudyn peer")
    s.add_argument("--no-fmu", action="store_true", help="without the FMU communication-step runs")
    s.add_argument("--no-convergence", action="store_true",
                   help="skip the reference's convergence check (twice the elements, half the step)")
    s.add_argument("--replot", action="store_true",
                   help="only redraw the chart and the summary from the CSV and JSON in --out (no runs)")
    c = sub.add_parser("cosim", help="co-simulate the SpeedController FMU with SliderCrank or SpinUp")
    c.add_argument("--plant", choices=("slider-crank", "spin-up"), default="slider-crank")
    c.add_argument("--master", choices=COSIM_MASTERS, default="gauss-seidel",
                   help="gauss-seidel, jacobi, variable (a variable step with rollback), ssp (fmpy's SSP runner), "
                        "libcosim, or monolithic (the law inside the integrator: the reference)")
    c.add_argument("--step", type=_positive, default=1e-3, help="communication step [s] (the first one for variable)")
    c.add_argument("--t-end", type=_positive, default=None, help="time span [s] (default: the SpeedController's, "
                   "40 s; spin-up: 30 s)")
    c.add_argument("--scheme", choices=("gauss-seidel", "jacobi"), default="gauss-seidel",
                   help="coupling of the variable step")
    c.add_argument("--h-min", type=_positive, default=1e-5, help="smallest variable step [s]")
    c.add_argument("--h-max", type=_positive, default=1e-2, help="largest variable step [s]")
    c.add_argument("--rtol", type=_positive, default=0.05, help="largest relative change of a coupled signal over "
                   "a variable step")
    c.add_argument("--backend", choices=("fmu", "library"), default="fmu",
                   help="the FMUs through fmpy (default) or the same models in this process")
    c.add_argument("--fmu-dir", default="dist", help="directory of the FMUs and the SSP (default: dist/)")
    c.add_argument("--set", action="append", default=[], metavar="FMU.NAME=VALUE",
                   help="a parameter, e.g. SliderCrank.motor_inertia=2.5e-3 or SpeedController.kp=2e-3 (repeatable)")
    c.add_argument("--out", default="results", help="output directory (default: results/)")
    c.add_argument("--no-plot", action="store_true", help="write the CSV only")
    return p


COSIM_MASTERS = ("gauss-seidel", "jacobi", "variable", "ssp", "libcosim", "monolithic")


def plot_run(path, result, system, mech):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = [n for n in result.dtype.names if n != "t"]
    show = list(mech.plot) + [n for n in names if n not in mech.plot][:2]
    fig, axes = plt.subplots(len(show), 1, figsize=(8, 2.2 * len(show)), sharex=True)
    for ax, name in zip(axes, show):
        sig = system.output_signals[name]
        ax.plot(result["t"], result[name], lw=1.3)
        ax.set_ylabel(f"{name}\n[{sig.unit}]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time t [s]")
    d = system.model_description
    axes[0].set_title(f"{mech.name}: Model {d['model']} ({d['formulation']}), {system.n_coordinates} coordinates",
                      fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def cmd_run(args):
    from .mechanisms import MECHANISMS
    from .results import write_csv
    from .simulation import Simulation
    mech = MECHANISMS[args.mechanism]
    model = args.model or mech.paper_models[0]
    system = mech(model=model, **mech.mesh_overrides(args.elements, args.modes))
    t_end = mech.t_end if args.t_end is None else args.t_end
    dt_out = min(mech.dt_out if args.dt_out is None else args.dt_out, t_end)
    h_max = args.h_max or (mech.h_max if args.method == "generalized_alpha" else max(mech.h_max, dt_out))
    sim = Simulation(system, method=args.method, rho_inf=args.rho_inf, h_max=h_max, tol=args.tol)
    d = system.model_description
    print(f"{mech.name}: Model {model} ({d['formulation']}, {d['counts']}), {system.n_coordinates} coordinates "
          f"({system.n_reduced} after eliminating joints), {args.method}, h_max = {h_max:g} s, t_end = {t_end:g} s")
    bar = ProgressBar(f"{mech.name} {model}")
    try:
        result = sim.run(t_end, dt_out=dt_out, progress=bar)
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    os.makedirs(args.out, exist_ok=True)
    stem = os.path.join(args.out, f"{mech.name.replace('-', '_')}_{model}")
    write_csv(stem + ".csv", result)
    print(f"CPU time: {sim.cpu_time:.3f} s")
    print(f"wrote {stem}.csv ({len(result)} rows, columns: {', '.join(result.dtype.names)})")
    if not args.no_plot:
        plot_run(stem + ".png", result, system, mech)
        print(f"wrote {stem}.png")
    return 0


def cmd_figures(args):
    from .figures import generate
    start = time.time()
    files = generate(args.out, log=lambda m: print(m, flush=True), only=args.only)
    for f in files:
        print(f"wrote {f}")
    print(f"figures done in {time.time() - start:.0f} s wall")
    return 0


def _study_progress(name):
    """progress(done, total) for run_study: a bar per phase (the total grows when the repeats start)."""
    state = {}

    def progress(done, total):
        if state.get("total") != total:
            state.update(total=total, start=done, bar=ProgressBar(f"{name} {'runs' if not state else 'repeats'}"))
        span = total - state["start"]
        state["bar"]((done - state["start"]) / span if span else 1.0, f"{done}/{total} tasks, ")
    return progress


def cmd_study(args):
    from .mechanisms import MECHANISMS
    from .study import run_study
    from .study.executors import DaskUnavailable, check_scheduler
    from .study.report import pct
    models = "".join(dict.fromkeys(args.models.upper()))
    if not models or any(m not in MODELS for m in models):
        print(f"python -m ancf_model study: error: --models must be letters from {''.join(MODELS)}, got "
              f"{args.models!r}", file=sys.stderr)
        return 2
    try:
        check_scheduler(args.scheduler)
    except ValueError as exc:
        print(f"python -m ancf_model study: error: --{exc}", file=sys.stderr)
        return 2
    names = sorted(MECHANISMS) if args.mechanism == "all" else [args.mechanism]
    for name in names:
        if args.replot:
            from .study import replot
            _, summary = replot(name, args.out)
            for f in summary["files"]:
                print(f"wrote {f}")
            continue
        try:
            rows, summary = run_study(name, quick=args.quick, models=models, out_dir=args.out,
                                      scheduler=args.scheduler, workers=args.workers, repeats=args.repeats,
                                      cpu_budget=args.cpu_budget, with_fmu=not args.no_fmu,
                                      with_peer=not args.no_peer,
                                      with_convergence=False if args.no_convergence else None,
                                      progress=_study_progress(name), log=lambda m: print(m, flush=True))
        except DaskUnavailable as exc:
            print(f"python -m ancf_model study: error: --scheduler {args.scheduler}: {exc}", file=sys.stderr)
            return 2
        for note in summary["notes"]:
            print(f"note: {note}")
        n_ok = sum(r["status"] == "ok" for r in rows)
        print(f"{name}: {len(rows)} configurations, {n_ok} ok, {len(rows) - n_ok} not (failed, aborted, "
              f"unavailable: listed with their reason); {summary['wall_time']:.0f} s wall on {summary['where']} "
              f"(load {summary['load'][0]:.2f} -> {summary['load'][1]:.2f})")
        peer = any(r["code"] == "exudyn" for r in rows)
        for entry in summary["levels"]:
            a, b = entry["ours"], entry["exudyn"]
            line = f"  error <= {100 * entry['level']:g} %: ours " + (
                "none" if a is None else f"{a['label']}, {a['cpu_time']:.4g} s ({pct(a['error'])} %)")
            if peer:
                line += "; exudyn " + ("none" if b is None else f"{b['label']}, {b['cpu_time']:.4g} s "
                                                                f"({pct(b['error'])} %)")
                if a is not None and b is not None:
                    line += f"; ours / exudyn {entry['ratio']:.2f}"
            print(line)
        for f in summary.get("files", []):
            print(f"wrote {f}")
    return 0


def _parse_sets(items, plant):
    """{"plant": {...}, "controller": {...}} from FMU.NAME=VALUE items; ValueError with the valid form."""
    out = {"plant": {}, "controller": {}}
    for item in items:
        key, sep, text = item.partition("=")
        fmu, dot, name = key.partition(".")
        if not sep or not dot or not name or fmu not in (plant, "SpeedController"):
            raise ValueError(f"--set expects {plant}.NAME=VALUE or SpeedController.NAME=VALUE, got {item!r}")
        value = text
        for convert in (int, float):
            try:
                value = convert(text)
                break
            except ValueError:
                pass
        out["controller" if fmu == "SpeedController" else "plant"][name] = value
    return out


def cmd_cosim(args):
    from .cosim import CoSimulationError, VariableStep, finite_rows, monolithic, speed_loop
    from .cosim.plots import loop_figure
    from .results import write_csv
    plant = {"slider-crank": "SliderCrank", "spin-up": "SpinUp"}[args.plant]
    sets = _parse_sets(args.set, plant)
    if plant == "SpinUp":                       # the spin-up loop's hub and gains unless set
        from .cosim.loops import SPIN_UP_LOOP
        sets = {k: {**SPIN_UP_LOOP[k], **sets[k]} for k in ("plant", "controller")}
    t_end = args.t_end if args.t_end is not None else (40.0 if plant == "SliderCrank" else 30.0)
    needs_fmus = args.master in ("ssp", "libcosim") or (args.backend == "fmu" and args.master != "monolithic")
    if needs_fmus:
        wanted = [f"{plant}.fmu", "SpeedController.fmu"] if args.master != "ssp" else ["SliderCrankSpeedControl.ssp"]
        missing = [w for w in wanted if not os.path.isfile(os.path.join(args.fmu_dir, w))]
        if missing:
            raise ValueError(f"{', '.join(missing)} not found in {args.fmu_dir}/: run python build_fmu.py first, "
                             f"or use --backend library")
    if args.master == "ssp" and (plant != "SliderCrank" or any(sets.values())):
        raise ValueError("--master ssp runs dist/SliderCrankSpeedControl.ssp as built (slider-crank, start values)")
    label = f"{args.plant} {args.master}"
    cosim = None
    if args.master in ("gauss-seidel", "jacobi", "variable"):
        cosim = speed_loop(plant, sets["plant"], sets["controller"], backend=args.backend, fmu_dir=args.fmu_dir)
    print(f"{label}: communication step {args.step:g} s, t_end = {t_end:g} s" +
          (f", backend {args.backend}" if cosim is not None else ""))
    bar = ProgressBar(label)
    start = time.time()
    code, message, stats = 0, None, {}
    if args.master == "monolithic":
        result = monolithic(plant, t_end, sets["plant"], sets["controller"], dt_out=args.step, progress=bar)
    elif args.master == "ssp":
        from .cosim.others import run_ssp
        result = run_ssp(os.path.join(args.fmu_dir, "SliderCrankSpeedControl.ssp"), t_end, args.step)
    elif args.master == "libcosim":
        from .cosim.others import run_libcosim
        result = run_libcosim(args.fmu_dir, t_end, args.step, plant, sets["plant"], sets["controller"])
    else:
        variable = VariableStep(args.h_min, args.h_max, args.rtol) if args.master == "variable" else None
        scheme = (args.scheme if args.master == "variable" else args.master).replace("-", "_")
        try:
            result = cosim.run(t_end, args.step, scheme=scheme, variable=variable, progress=bar)
        except CoSimulationError as exc:
            result, message, code = exc.result, str(exc), 1
        finally:
            cosim.close()
        stats = cosim.stats
    wall = time.time() - start
    if message:
        print(f"\nerror: {message}", file=sys.stderr)
    os.makedirs(args.out, exist_ok=True)
    stem = os.path.join(args.out, f"cosim_{args.plant.replace('-', '_')}_{args.master.replace('-', '_')}")
    rows = finite_rows(result)
    write_csv(stem + ".csv", rows)
    extra = (f", {stats['steps']} steps, {stats['rejected']} rejected ({stats['discarded']} discarded), smallest "
             f"{stats['h_min_used']:g} s") if args.master == "variable" and stats else ""
    print(f"wall time: {wall:.2f} s{extra}")
    print(f"wrote {stem}.csv ({len(rows)} rows, columns: {', '.join(rows.dtype.names)})")
    if not args.no_plot and len(rows) > 1:
        loop_figure(stem + ".png", rows, plant, sets["controller"], title=label)
        print(f"wrote {stem}.png")
    return code


def main(argv=None):
    p = parser()
    args = p.parse_args(argv)
    if args.command == "run" and args.t_end is not None and args.dt_out is not None and args.dt_out > args.t_end:
        args.dt_out = args.t_end
    try:
        return {"run": cmd_run, "figures": cmd_figures, "study": cmd_study, "cosim": cmd_cosim}[args.command](args)
    except ValueError as exc:  # a parameter the builders reject: one line, exit 2
        print(f"{p.prog}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
