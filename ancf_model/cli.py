"""The library's command line: run one mechanism and write its outputs as CSV.

    python -m ancf_model run slider-crank --model B --t-end 1.6 --out results/
    python -m ancf_model run four-bar --method Radau --tol 1e-6 --elements 12 --modes 2

Bad input (unknown mechanism, model or method, a negative time span, ...) ends with a one-line error
listing the valid choices and exit code 2. The chart of a run, the paper's figures, the studies and the
co-simulation command are the studies' (``python -m ancf_studies``, from a checkout); the helpers here
(``OneLineParser``, ``ProgressBar``, ``add_run_arguments``, ``run_command``) serve both.
"""
import argparse
import os
import sys
import time

from .integrators import METHODS
from .mechanisms import MECHANISMS, MODELS
from .results import write_csv
from .simulation import Simulation


def argument(convert, ok, expected):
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


positive = argument(float, lambda v: 0.0 < v < float("inf"), "a finite number > 0")
count = argument(int, lambda v: v >= 0, "an integer >= 0")
rho = argument(float, lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]")
count_positive = argument(int, lambda v: v >= 1, "an integer >= 1")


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


class OneLineParser(argparse.ArgumentParser):
    """Errors as one line (prog: error: message, with the valid choices), exit code 2, no usage dump."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def add_run_arguments(r):
    """The options of the ``run`` command (a subparser)."""
    r.add_argument("mechanism", choices=sorted(MECHANISMS))
    r.add_argument("--model", choices=MODELS, default=None, help="model A-E (default: the paper's CMS model)")
    r.add_argument("--t-end", type=positive, default=None, help="time span [s] (default: the paper's)")
    r.add_argument("--dt-out", type=positive, default=None, help="output interval [s]")
    r.add_argument("--method", choices=METHODS, default="generalized_alpha")
    r.add_argument("--h-max", type=positive, default=None, help="(maximum) step [s]")
    r.add_argument("--rho-inf", type=rho, default=0.7, help="generalized-alpha spectral radius at infinity")
    r.add_argument("--tol", type=positive, default=1e-6, help="tolerance of the adaptive scipy methods")
    r.add_argument("--elements", type=count, default=None, help="elements of the flexible body")
    r.add_argument("--modes", type=count, default=None, help="CMS modes per element of the flexible body")
    r.add_argument("--out", default="results", help="output directory (default: results/)")


def parser():
    p = OneLineParser(prog="python -m ancf_model",
                      description="CMS-ANCF flexible beams (Iwai & Kobayashi, DETC2003/VIB-48353)")
    sub = p.add_subparsers(dest="command", required=True, metavar="{run}")
    r = sub.add_parser("run", help="simulate one mechanism and write its outputs as CSV")
    add_run_arguments(r)
    # accepted for the command lines written before the chart moved to ``python -m ancf_studies run``
    r.add_argument("--no-plot", action="store_true", help=argparse.SUPPRESS)
    return p


def run_command(args, plot=None):
    """Simulate ``args.mechanism`` and write <out>/<mechanism>_<model>.csv; ``plot(path, result, system,
    mechanism)`` draws the chart (the studies' ``run``). Returns the exit code."""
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
    if plot is not None:
        plot(stem + ".png", result, system, mech)
        print(f"wrote {stem}.png")
    return 0


def clip_dt_out(args):
    """An output interval longer than the span is the span."""
    if getattr(args, "command", None) == "run" and args.t_end is not None and args.dt_out is not None \
            and args.dt_out > args.t_end:
        args.dt_out = args.t_end


def main(argv=None, make_parser=parser, commands=None):
    """Parse ``argv`` with ``make_parser()`` and run ``commands[args.command](args)``; a ValueError of a
    builder (a parameter it rejects) is one line and exit code 2."""
    p = make_parser()
    args = p.parse_args(argv)
    clip_dt_out(args)
    commands = commands or {"run": run_command}
    try:
        return commands[args.command](args)
    except ValueError as exc:
        print(f"{p.prog}: error: {exc}", file=sys.stderr)
        return 2
