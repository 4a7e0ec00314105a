"""FMU overhead and real-time factor, measured side by side in one run.

    python benchmarks/fmu.py [--stop-sc 0.4] [--stop-su 3.0] [--repeat 3]

For SliderCrank (Model B, default parameters, paper torque law) and SpinUp (defaults):
  * per-doStep cost through fmpy's Python API (setReal input, doStep, getReal of all outputs)
  * the same stepping done directly with the library (set_input, advance_to, outputs())
  * the overhead ratio fmpy/library - 1
  * the real-time factor (simulated time / wall time) through the FMU
at each FMU's default communication step (DefaultExperiment stepSize). The FMUs are built
into a temporary directory first. Shorter horizons than the DefaultExperiment keep the run short;
the per-step figures do not depend on the horizon.
"""
import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import build_fmu  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402


def fmu_run(path, step, stop, inputs):
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [vr[v.name] for v in md.modelVariables if v.causality == "output"]
    unzip = extract(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    n = int(round(stop / step))
    in_vrs = [vr[k] for k in inputs]
    t0 = time.perf_counter()
    for k in range(n):
        t = k * step
        if in_vrs:
            fmu.setReal(in_vrs, [f(t) for f in inputs.values()])
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        fmu.getReal(outs)
    wall = time.perf_counter() - t0
    fmu.terminate()
    fmu.freeInstance()
    return wall, n


def library_run(name, step, stop, inputs):
    cls = build_fmu.slave_class(name)
    mech, integ = build_fmu.fmu_parameters(name)
    sim = cls.Simulation(cls.make_system(**mech), **integ)
    lib_inputs = {next(v.library_name for v in cls.VARIABLES if v.name == k): f for k, f in inputs.items()}
    n = int(round(stop / step))
    t0 = time.perf_counter()
    for k in range(n):
        t = k * step
        for inp, f in lib_inputs.items():
            sim.set_input(inp, f(t))
        res = sim.advance_to(t + step)
        if not res.success:
            raise RuntimeError(res.message)
        sim.outputs()
    return time.perf_counter() - t0, n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stop-sc", type=float, default=0.4, help="SliderCrank horizon [s] (default 0.4)")
    ap.add_argument("--stop-su", type=float, default=3.0, help="SpinUp horizon [s] (default 3.0)")
    ap.add_argument("--repeat", type=int, default=3, help="repetitions, best is reported (default 3)")
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        paths = build_fmu.build(dest=Path(tmp), cross_check=False, verbose=False)
        cases = [("SliderCrank", args.stop_sc, {"crank_torque": build_fmu.slider_crank_torque}),
                 ("SpinUp", args.stop_su, {})]
        print(f"{'FMU':<12} {'comm step':>9} {'steps':>6} {'fmpy/doStep':>12} {'library/step':>13} "
              f"{'overhead':>9} {'RTF (FMU)':>10} {'RTF (lib)':>10}")
        for name, stop, inputs in cases:
            step = build_fmu.slave_class(name).default_experiment.step_size
            fmu_best = lib_best = float("inf")
            for _ in range(args.repeat):      # interleaved, so that both see the same machine state
                wall_f, n = fmu_run(paths[name], step, stop, inputs)
                wall_l, _ = library_run(name, step, stop, inputs)
                fmu_best, lib_best = min(fmu_best, wall_f), min(lib_best, wall_l)
            per_f, per_l = fmu_best / n, lib_best / n
            print(f"{name:<12} {step:>9.3g} {n:>6d} {per_f * 1e6:>9.1f} us {per_l * 1e6:>10.1f} us "
                  f"{(per_f / per_l - 1) * 100:>8.1f}% {stop / fmu_best:>10.2f} {stop / lib_best:>10.2f}")
    print("RTF = simulated time / wall-clock time (> 1: faster than real time). "
          "SliderCrank is Model B; both at their default parameters.")


if __name__ == "__main__":
    main()
