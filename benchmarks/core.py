"""Core benchmark: the compiled hot path, side by side in one run (best of 5 repeats, this machine).

For the paper's slider-crank of every model (the paper's meshes): one force evaluation, one force +
tangent, one isolated generalised-alpha step, and the sustained step over the whole 1.6 s run done as one
``advance_to`` (the torque release at 0.7 s included); then the compile cost the user sees: a first run in
a new process with an empty kernel cache, and the same with the cache warm.

    python benchmarks/core.py            # about a minute, plus the cold compile (about 30 s)
    python benchmarks/core.py --no-cold  # skip the cold-cache run

Targets: one sustained step of Model B (27 reduced coordinates) <= 10 us; Models A, C, D, E
<= 20 us.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time
import timeit

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ancf_model.mechanisms import slider_crank  # noqa: E402
from ancf_model.simulation import Simulation  # noqa: E402

TARGET_US = {"A": 20.0, "B": 10.0, "C": 20.0, "D": 20.0, "E": 20.0}
FIRST_RUN = ("import time; t = time.perf_counter(); import ancf_model; from ancf_model.mechanisms import slider_crank; "
             "from ancf_model.simulation import Simulation; t1 = time.perf_counter(); "
             "sim = Simulation(slider_crank('B'), h_max=1e-3); sim.advance_to(0.01); "
             "print(f'{t1 - t:.2f} {time.perf_counter() - t1:.2f}')")


def best(fn, number, repeat=5):
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def sustained(model, repeat=5):
    """Best wall time per step of the 1.6 s run in one advance_to, and its Newton statistics."""
    times = []
    for _ in range(repeat):
        sim = Simulation(slider_crank(model), h_max=1e-3)
        t0 = time.perf_counter()
        res = sim.advance_to(1.6)
        times.append(time.perf_counter() - t0)
        assert res.success, res.message
    c = sim.integrator.counters
    return min(times) / c["steps"] * 1e6, c["newton_iterations"] / c["steps"], c["factorizations"] / c["steps"]


def first_run(cache_dir):
    env = dict(os.environ, ANCF_MODEL_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", FIRST_RUN], capture_output=True, text=True, env=env,
                         cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    if out.returncode:
        raise RuntimeError(out.stderr)
    imp, run = out.stdout.split()
    return float(imp), float(run)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-cold", action="store_true", help="skip the run with an empty kernel cache")
    args = parser.parse_args(argv)
    rows = []
    for model in "ABCDE":
        system = slider_crank(model)
        sim = Simulation(system, h_max=1e-3)
        sim.advance_to(0.2)  # a moving, deformed state with a warm Jacobian
        z, v, t = sim.state.z, sim.state.v, sim.t
        force = best(lambda: system.forces(z, v, t, tangent=False), 2000)
        tangent = best(lambda: system.forces(z, v, t, tangent=True), 2000)
        state = sim.state
        step = best(lambda: sim.integrator.step(state, 1e-3), 2000)
        per_step, newton, refresh = sustained(model)
        rows.append((model, system.model_description['formulation'], system.n_coordinates, system.n_reduced, force, tangent,
                     step, per_step, newton, refresh))
    print(f"{'model':5} {'formulation':22} {'coords':>6} {'reduced':>7} {'Q [us]':>7} {'Q+K [us]':>8} "
          f"{'step [us]':>9} {'sustained [us]':>14} {'newton/step':>11} {'refresh/step':>12} {'target':>6} {'ratio':>5}")
    for m, name, nc, nr, f, k, st, ps, it, rf in rows:
        print(f"{m:5} {name:22} {nc:6d} {nr:7d} {f:7.2f} {k:8.2f} {st:9.2f} {ps:14.2f} {it:11.2f} {rf:12.3f} "
              f"{TARGET_US[m]:6.0f} {ps / TARGET_US[m]:5.2f}")
    print("Q, Q+K and step: one call from Python (the call overhead included); sustained: the whole 1.6 s run "
          "(1600 steps, torque release at 0.7 s) in one advance_to, per step.")
    if not args.no_cold:
        with tempfile.TemporaryDirectory() as cache:
            cold = first_run(cache)
            warm = first_run(cache)
        print(f"\nfirst run in a new process (import; build the slider-crank + 10 steps):\n"
              f"  empty kernel cache: import {cold[0]:.2f} s, build and run {cold[1]:.2f} s (compiling)\n"
              f"  warm kernel cache:  import {warm[0]:.2f} s, build and run {warm[1]:.2f} s")


if __name__ == "__main__":
    from page import benchmark_page  # noqa: E402

    with benchmark_page("core", __doc__):
        main()
