"""Core benchmark: cost of one elastic force + tangent evaluation per formulation, and of one
generalised-alpha step, for the slider-crank meshes of the paper's Model B (32 coordinates) and
Model E (52 coordinates). Everything is measured side by side in one run (best of 5 repeats).

    python benchmarks/core.py
"""
import os
import sys
import timeit

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from ancf_model.forces import FORMULATIONS  # noqa: E402
from ancf_model.mechanisms import slider_crank  # noqa: E402
from ancf_model.simulation import Simulation  # noqa: E402

TARGET_STEP_US = 100.0


def best(fn, number):
    return min(timeit.repeat(fn, number=number, repeat=5)) / number * 1e6


def main():
    rows = []
    for model in ("B", "E"):
        for name in FORMULATIONS:
            system = slider_crank(model, formulation=name)
            sim = Simulation(system, h_max=1e-3)
            sim.advance_to(0.2)  # a moving, deformed state with a warm Jacobian
            z, v, t = sim.state.z, sim.state.v, sim.t
            force = best(lambda: system.forces(z, v, t, tangent=False), 500)
            tangent = best(lambda: system.forces(z, v, t, tangent=True), 500)
            state = sim.state
            counters = sim.integrator.counters
            n0, s0 = counters["newton_iterations"], counters["steps"]
            step = best(lambda: sim.integrator.step(state, 1e-3), 200)
            iters = (counters["newton_iterations"] - n0) / (counters["steps"] - s0)
            run = Simulation(slider_crank(model, formulation=name), h_max=1e-3)
            run.run(0.4, 0.01)
            per_step = run.cpu_time / 400 * 1e6
            rows.append((model, name, system.n_coordinates, system.n_reduced, force, tangent, step, iters, per_step))
    print(f"{'model':5} {'formulation':22} {'coords':>6} {'reduced':>7} {'Q [us]':>8} {'Q+K [us]':>9} "
          f"{'step [us]':>9} {'newton/step':>11} {'run us/step':>11} {'run/target':>10}")
    for m, name, nc, nr, f, k, st, it, ps in rows:
        print(f"{m:5} {name:22} {nc:6d} {nr:7d} {f:8.1f} {k:9.1f} {st:9.1f} {it:11.2f} {ps:11.1f} {ps / TARGET_STEP_US:10.2f}")
    by = {(r[0], r[1]): r for r in rows}
    print("\nratios, Model E mesh / Model B mesh (same formulation):")
    for name in FORMULATIONS:
        b, e = by[("B", name)], by[("E", name)]
        print(f"  {name:22} force+tangent {e[5] / b[5]:5.2f}   run per step {e[8] / b[8]:5.2f}")
    print(f"\ntarget: one generalised-alpha step of the 32-coordinate system <= {TARGET_STEP_US:.0f} us "
          f"(paper's Model B: cma_average_strain): measured {by[('B', 'cma_average_strain')][8]:.1f} us per step "
          f"in a 0.4 s run, {by[('B', 'cma_average_strain')][6]:.1f} us for one isolated step")


if __name__ == "__main__":
    main()
