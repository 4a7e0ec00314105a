"""The studies' command line: the only writer of docs/ (run from a checkout: ``python -m ancf_studies ...``).

    python -m ancf_studies run slider-crank --model B --t-end 1.6 --out results/    # CSV + PNG
    python -m ancf_studies figures --out docs/figures/          # the paper's Figs. 4-11 and table.md
    python -m ancf_studies study slider-crank                   # docs/studies/slider-crank.{csv,json,png,md}
    python -m ancf_studies study all --scheduler dask --workers 2
    python -m ancf_studies stability [--quick] [--out DIR]      # docs/stability.md and docs/stability/*.png
    python -m ancf_studies selection generate slider-crank      # docs/selection/slider-crank.csv
    python -m ancf_studies selection family slider-crank        # docs/selection/family/slider-crank.csv
    python -m ancf_studies selection family-table               # ancf_model/selection_table.py
    python -m ancf_studies selection select slider-crank rod_midpoint_deflection 0.03
    python -m ancf_studies step-control [--baseline main]           # docs/step_control.md
    python -m ancf_studies error-estimate                            # docs/studies/error-estimate.md
    python -m ancf_studies cosim --master gauss-seidel --step 1e-3 --t-end 40 --out results/
    python -m ancf_studies cosim-report [--only map]            # docs/figures/cosim_results_*.md and charts
    python -m ancf_studies cosim-laws [--linear | --modes]      # docs/figures/cosim_results_laws*.md

Bad input ends with a one-line error listing the valid choices and exit code 2.
"""
import os
import sys
import time

from ancf_model.cli import OneLineParser, ProgressBar, add_run_arguments, count_positive, main as cli_main, \
    positive, run_command
from ancf_model.mechanisms import MECHANISMS

from . import error_estimate_study, selection_gen, step_control
from .cosim import command as cosim_command
from .cosim import laws as cosim_laws
from .cosim import report as cosim_report
from .stability import runner as stability


def parser():
    p = OneLineParser(prog="python -m ancf_studies",
                      description="The studies of cms-ancf-fmu: figures, work-precision, stability, model selection, "
                                  "co-simulation; they write docs/")
    sub = p.add_subparsers(dest="command", required=True,
                           metavar="{run,figures,study,stability,selection,step-control,cosim,cosim-report,"
                                   "cosim-laws}")
    r = sub.add_parser("run", help="simulate one mechanism and write CSV + PNG")
    add_run_arguments(r)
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
    s.add_argument("--workers", type=count_positive, default=None,
                   help="worker processes for processes and dask (default: the number of cores)")
    s.add_argument("--repeats", type=count_positive, default=None,
                   help="timed runs of each configuration, CPU time = median (default 3; --quick: 1)")
    s.add_argument("--cpu-budget", type=positive, default=10.0,
                   help="CPU seconds of a scipy run before it is aborted (default 10)")
    s.add_argument("--no-peer", action="store_true", help="without the exudyn peer")
    s.add_argument("--no-fmu", action="store_true", help="without the FMU communication-step runs")
    s.add_argument("--no-convergence", action="store_true",
                   help="skip the reference's convergence check (twice the elements, half the step)")
    s.add_argument("--replot", action="store_true",
                   help="only redraw the chart and the summary from the CSV and JSON in --out (no runs)")
    stability.add_arguments(sub.add_parser("stability", help="where each method fails: docs/stability.md"))
    selection_gen.add_arguments(sub.add_parser("selection", help="measured rows for model selection, the FMUs' "
                                                                 "selection table, select_model"))
    step_control.add_arguments(sub.add_parser("step-control", help="the Newton iteration's convergence before and "
                                                                   "after: docs/step_control.md"))
    cosim_command.add_arguments(sub.add_parser("cosim", help="co-simulate the SpeedController FMU with SliderCrank "
                                                             "or SpinUp"))
    cosim_report.add_arguments(sub.add_parser("cosim-report", help="the numbers and charts of docs/cosimulation.md"))
    cosim_laws.add_arguments(sub.add_parser("cosim-laws", help="controller laws against the undamped slider-crank"))
    error_estimate_study.add_arguments(sub.add_parser("error-estimate", help="the run-time error estimate against "
                                                                            "the true error: docs/studies/error-estimate.md"))
    return p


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
    return run_command(args, plot=None if args.no_plot else plot_run)


def cmd_figures(args):
    from .figures import generate
    start = time.time()
    command = "python -m ancf_studies figures" + "".join(f" --only {m}" for m in args.only or ())
    files = generate(args.out, log=lambda m: print(m, flush=True), only=args.only, command=command)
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
    from ancf_model.mechanisms import MECHANISMS, MODELS
    from .work_precision import run_study
    from .work_precision.executors import DaskUnavailable, check_scheduler
    from .work_precision.report import pct
    models = "".join(dict.fromkeys(args.models.upper()))
    if not models or any(m not in MODELS for m in models):
        print(f"python -m ancf_studies study: error: --models must be letters from {''.join(MODELS)}, got "
              f"{args.models!r}", file=sys.stderr)
        return 2
    try:
        check_scheduler(args.scheduler)
    except ValueError as exc:
        print(f"python -m ancf_studies study: error: --{exc}", file=sys.stderr)
        return 2
    names = sorted(MECHANISMS) if args.mechanism == "all" else [args.mechanism]
    for name in names:
        if args.replot:
            from .work_precision import replot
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
            print(f"python -m ancf_studies study: error: --scheduler {args.scheduler}: {exc}", file=sys.stderr)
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


def _log(message):
    print(message, file=sys.stderr, flush=True)


COMMANDS = {"run": cmd_run, "figures": cmd_figures, "study": cmd_study,
            "stability": lambda args: stability.command(args, log=lambda m: print(m, flush=True)),
            "selection": lambda args: selection_gen.command(args, log=_log), "step-control": step_control.command,
            "error-estimate": error_estimate_study.command,
            "cosim": cosim_command.command, "cosim-report": cosim_report.command, "cosim-laws": cosim_laws.command}


def main(argv=None):
    return cli_main(argv, parser, COMMANDS)


if __name__ == "__main__":
    sys.exit(main())
