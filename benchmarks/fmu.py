"""FMU costs, measured side by side in one run.

    python benchmarks/fmu.py [--repeat 3] [--steps 20000] [--stop-sc 1.6] [--stop-su 30]

1. The FMI path alone: a trivial slave (benchmarks/trivial_slave.py, y = u) built twice, with pythonfmu
   0.7's binary and with ours (fmu_src/c). Per call through fmpy's FMU2Slave: fmi2DoStep alone, and
   a setReal + doStep + getReal cycle; each binary in its own process (pythonfmu's may crash at exit),
   alternating, best of --repeat.
2. Loading: fmi2Instantiate, initialization and a first doStep of SliderCrank and SpinUp in a fresh process
   (imports numpy, numba and the bundled library, loads its compiled kernels) and of a second instance in
   the same process; and SliderCrank with an empty kernel cache (the first run on a machine: compiling).
3. The whole default experiment of each FMU (SliderCrank 0 to 1.6 s, SpinUp 0 to 30 s, at the
   DefaultExperiment step, default parameters; SliderCrank with the paper's torque law as input) through
   fmpy's FMU2Slave, and the same stepping done directly with the library; interleaved, best of --repeat.
   The real-time factor is simulated time / wall time.
"""
import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

_TRIVIAL_WORKER = r"""
import json, sys, time
from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave
path, n = sys.argv[1], int(sys.argv[2])
md = read_model_description(path)
vr = {v.name: v.valueReference for v in md.modelVariables}
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="bench")
t0 = time.perf_counter()
fmu.instantiate()
t_inst = time.perf_counter() - t0
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
u, y = [vr["u"]], [vr["y"]]
h = 1e-3
t0 = time.perf_counter()
for k in range(n):
    fmu.doStep(k * h, h)
step = (time.perf_counter() - t0) / n
t0 = time.perf_counter()
for k in range(n, 2 * n):
    fmu.setReal(u, [1.0])
    fmu.doStep(k * h, h)
    fmu.getReal(y)
cycle = (time.perf_counter() - t0) / n
fmu.terminate()
fmu.freeInstance()
print(json.dumps({"doStep": step, "cycle": cycle, "instantiate": t_inst}), flush=True)
"""

_LOAD_WORKER = r"""
import json, sys, time
from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave
path = sys.argv[1]
md = read_model_description(path)
unzip = extract(path)
times = []
for k in range(2):
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=f"load{k}")
    t0 = time.perf_counter()
    fmu.instantiate()
    t1 = time.perf_counter()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    t2 = time.perf_counter()
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    times.append([t1 - t0, t2 - t1, time.perf_counter() - t2])
    fmu.terminate()
    fmu.freeInstance()
print(json.dumps(times), flush=True)
"""


def run_worker(code, *args, env=None):
    proc = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True, timeout=600,
                          env=env)
    lines = [line for line in proc.stdout.splitlines() if line.startswith(("{", "["))]
    if not lines:
        raise RuntimeError(f"worker failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}")
    return json.loads(lines[-1]), proc.returncode


def fmu_run(path, step, stop, inputs):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [vr[v.name] for v in md.modelVariables if v.causality == "output"]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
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
    from fmu_src.packaging.slaves import fmu_parameters, slave_class
    cls = slave_class(name)
    mech, integ = fmu_parameters(name)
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
    ap.add_argument("--repeat", type=int, default=3, help="repetitions, best is reported (default 3)")
    ap.add_argument("--steps", type=int, default=20000, help="calls per trivial-FMU measurement (default 20000)")
    ap.add_argument("--stop-sc", type=float, default=None, help="SliderCrank horizon [s] (default: its "
                    "DefaultExperiment, 1.6)")
    ap.add_argument("--stop-su", type=float, default=None, help="SpinUp horizon [s] (default: its "
                    "DefaultExperiment, 30)")
    args = ap.parse_args(argv)

    from fmu_src.packaging.binary import compile_binary
    from fmu_src.packaging.build import build, package
    from fmu_src.packaging.slaves import slave_class
    from ancf_model.drives import crank_torque_law
    from pythonfmu import FmuBuilder

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        paths = build(dest=tmp / "fmus", cross_check=False, verbose=False, binary="ours")
        trivial = {
            "pythonfmu 0.7": Path(FmuBuilder.build_FMU(ROOT / "benchmarks" / "trivial_slave.py",
                                                       dest=tmp / "pythonfmu" / "Trivial.fmu")),
            "ours": package(ROOT / "benchmarks" / "trivial_slave.py", "Trivial", tmp / "ours",
                                      binary=("ours", compile_binary(tmp / "fmi2_cs.so"))),
        }
        # 1. the FMI path alone
        best = {k: {"doStep": float("inf"), "cycle": float("inf"), "instantiate": float("inf")} for k in trivial}
        exits = {k: [] for k in trivial}
        for _ in range(args.repeat):
            for label, path in trivial.items():
                result, rc = run_worker(_TRIVIAL_WORKER, path, args.steps)
                exits[label].append(rc)
                for key in best[label]:
                    best[label][key] = min(best[label][key], result[key])
        print(f"Trivial FMU (y = u) through fmpy's FMU2Slave, {args.steps} calls, best of {args.repeat} "
              f"processes each, alternating:")
        print(f"  {'binary':<14} {'doStep':>9} {'setReal+doStep+getReal':>23} {'instantiate':>12}  exit codes")
        for label, b in best.items():
            print(f"  {label:<14} {b['doStep'] * 1e6:>6.2f} us {b['cycle'] * 1e6:>20.2f} us "
                  f"{b['instantiate'] * 1e3:>9.1f} ms  {exits[label]}")

        # 2. loading
        print("\nLoading (fmi2Instantiate; then setup + enter/exit initialization, which builds the model), "
              "median of the processes:")
        for name, path in paths.items():
            runs = [run_worker(_LOAD_WORKER, path)[0] for _ in range(args.repeat)]
            first = statistics.median(r[0][0] for r in runs)
            init = statistics.median(r[0][1] for r in runs)
            second = statistics.median(r[1][0] for r in runs)
            step = statistics.median(r[0][2] for r in runs)
            print(f"  {name:<12} first instance in a fresh process {first * 1e3:7.1f} ms (+ {init * 1e3:5.1f} ms "
                  f"initialization, + {step * 1e3:5.1f} ms first doStep), second instance {second * 1e3:6.1f} ms")

        # the same with an empty kernel cache (an FMU copied to a machine where it never ran)
        import os
        with tempfile.TemporaryDirectory() as cache:
            cold = run_worker(_LOAD_WORKER, paths["SliderCrank"], env=dict(os.environ, ANCF_MODEL_CACHE_DIR=cache))[0]
        print(f"  SliderCrank  with an empty kernel cache: first instance {cold[0][0] * 1e3:7.1f} ms "
              f"(+ {cold[0][1]:.1f} s initialization, + {cold[0][2]:.1f} s first doStep: compiling), second "
              f"instance {cold[1][0] * 1e3:6.1f} ms (+ {cold[1][1] * 1e3:.1f} ms, + {cold[1][2] * 1e3:.1f} ms)")

        # 3. the whole default experiment
        cases = [("SliderCrank", args.stop_sc, {"crank_torque": crank_torque_law()}),
                 ("SpinUp", args.stop_su, {})]
        print(f"\nWhole default experiment at the DefaultExperiment step, best of {args.repeat} (interleaved):")
        print(f"  {'FMU':<12} {'span':>10} {'comm step':>9} {'steps':>6} {'fmpy/doStep':>12} {'library/step':>13} "
              f"{'overhead':>9} {'RTF (FMU)':>10} {'RTF (lib)':>10}")
        for name, stop, inputs in cases:
            experiment = slave_class(name).default_experiment
            step = experiment.step_size
            stop = experiment.stop_time if stop is None else stop
            fmu_best = lib_best = float("inf")
            for _ in range(args.repeat):      # interleaved, so that both see the same machine state
                wall_f, n = fmu_run(paths[name], step, stop, inputs)
                wall_l, _ = library_run(name, step, stop, inputs)
                fmu_best, lib_best = min(fmu_best, wall_f), min(lib_best, wall_l)
            per_f, per_l = fmu_best / n, lib_best / n
            span = f"0-{stop:g} s"
            print(f"  {name:<12} {span:>10} {step:>9.3g} {n:>6d} {per_f * 1e6:>9.1f} us {per_l * 1e6:>10.1f} us "
                  f"{(per_f / per_l - 1) * 100:>8.1f}% {stop / fmu_best:>10.2f} {stop / lib_best:>10.2f}")
        print("RTF = simulated time / wall-clock time (> 1: faster than real time). Default parameters: model = auto, "
              "accuracy = 0.03 (README: the selection's configuration of each FMU).")

        # 4. SliderCrank at a 1 ms communication step (one internal step per doStep), against the floor
        best_1ms = float("inf")
        for _ in range(args.repeat):
            wall, n = fmu_run(paths["SliderCrank"], 1e-3, 1.6, {"crank_torque": crank_torque_law()})
            best_1ms = min(best_1ms, wall / n)
        floor = best["ours"]["cycle"]
        print(f"\nSliderCrank at a 1 ms communication step, 0-1.6 s, best of {args.repeat}: set crank_torque + doStep + "
              f"get all 5 outputs = {best_1ms * 1e6:.1f} us per step (target <= 50 us); the trivial FMU's "
              f"setReal + doStep + getReal floor in this run: {floor * 1e6:.1f} us; ratio {best_1ms / floor:.1f}")

        # 5. loading through the command line: a second `fmpy simulate` in a new process
        fmpy_exe = Path(sys.executable).with_name("fmpy")
        if fmpy_exe.exists():
            walls = []
            for k in range(1 + args.repeat):
                t0 = time.perf_counter()
                subprocess.run([str(fmpy_exe), "simulate", str(paths["SliderCrank"]), "--stop-time", "0.05",
                                "--output-file", str(tmp / "sim.csv")], capture_output=True, check=True)
                walls.append(time.perf_counter() - t0)
            print(f"\n`fmpy simulate SliderCrank.fmu --stop-time 0.05` in a new process: first {walls[0]:.2f} s, then "
                  f"median {statistics.median(walls[1:]):.2f} s of wall time (target for a second run: <= 2 s)")


if __name__ == "__main__":
    main()
