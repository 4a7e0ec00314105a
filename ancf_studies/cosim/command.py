"""The ``cosim`` command of ``python -m ancf_studies``: the SpeedController around SliderCrank or SpinUp
through our masters (Gauss-Seidel, Jacobi, a variable step), fmpy's SSP runner, libcosim, or the monolithic
reference; the FMUs through fmpy or the same models in-process; a CSV and a chart of the run.

    python -m ancf_studies cosim --master gauss-seidel --step 1e-3 --t-end 40 --out results/
"""
import os
import sys
import time

from ancf_model.cli import ProgressBar, positive

COSIM_MASTERS = ("gauss-seidel", "jacobi", "variable", "ssp", "libcosim", "monolithic")


def add_arguments(c):
    c.add_argument("--plant", choices=("slider-crank", "spin-up"), default="slider-crank")
    c.add_argument("--master", choices=COSIM_MASTERS, default="gauss-seidel",
                   help="gauss-seidel, jacobi, variable (a variable step with rollback), ssp (fmpy's SSP runner), "
                        "libcosim, or monolithic (the law inside the integrator: the reference)")
    c.add_argument("--step", type=positive, default=1e-3, help="communication step [s] (the first one for variable)")
    c.add_argument("--t-end", type=positive, default=None, help="time span [s] (default: the SpeedController's, "
                   "40 s; spin-up: 30 s)")
    c.add_argument("--scheme", choices=("gauss-seidel", "jacobi"), default="gauss-seidel",
                   help="coupling of the variable step")
    c.add_argument("--h-min", type=positive, default=1e-5, help="smallest variable step [s]")
    c.add_argument("--h-max", type=positive, default=1e-2, help="largest variable step [s]")
    c.add_argument("--rtol", type=positive, default=0.05, help="largest relative change of a coupled signal over "
                   "a variable step")
    c.add_argument("--backend", choices=("fmu", "library"), default="fmu",
                   help="the FMUs through fmpy (default) or the same models in this process")
    c.add_argument("--fmu-dir", default="dist", help="directory of the FMUs and the SSP (default: dist/)")
    c.add_argument("--set", action="append", default=[], metavar="FMU.NAME=VALUE",
                   help="a parameter, e.g. SliderCrank.motor_inertia=2.5e-3 or SpeedController.kp=2e-3 (repeatable)")
    c.add_argument("--out", default="results", help="output directory (default: results/)")
    c.add_argument("--no-plot", action="store_true", help="write the CSV only")


def parse_sets(items, plant):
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


def command(args):
    """Run the speed loop of ``args`` and write its CSV (and chart)."""
    from ancf_model.cosim import CoSimulationError, VariableStep, finite_rows, monolithic, speed_loop
    from ancf_model.results import write_csv
    from .plots import loop_figure
    plant = {"slider-crank": "SliderCrank", "spin-up": "SpinUp"}[args.plant]
    sets = parse_sets(args.set, plant)
    if plant == "SpinUp":                       # the spin-up loop's hub and gains unless set
        from ancf_model.cosim.loops import SPIN_UP_LOOP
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
        from .others import run_ssp
        result = run_ssp(os.path.join(args.fmu_dir, "SliderCrankSpeedControl.ssp"), t_end, args.step)
    elif args.master == "libcosim":
        from .others import run_libcosim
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
