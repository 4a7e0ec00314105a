"""Scaling benchmark: the cost of a time step and the peak memory against the number of rod elements, for
the library and (when importable) exudyn's ObjectANCFCable2D on the same mechanism, on the same axes.

    python benchmarks/scaling.py                   # 2 .. 2048 rod elements, a few minutes on 2 cores
    python benchmarks/scaling.py --max 256 --steps 100 --no-page
    python benchmarks/scaling.py --code /other/checkout --python /other/checkout/.venv/bin/python --no-page
                                                   # the same measurement of another checkout of the library

The mechanism: the slider-crank, model D (``mechanisms.slider_crank``), with 1, 2, 4, ..., 2048 rod elements
(the crank as the model has it), a constant crank torque of 0.01 N m, fixed steps h = 1 ms. Each size runs in
a fresh process (so that its peak resident memory is its own), after a run of the smallest model in it
(which loads the compiled kernels from their cache):
  * ours: ``Simulation(system, h_max=1e-3)`` (set-up and consistent initial accelerations: "init"), then
    ``run`` over ``--steps`` steps with an output every step; the time per step is the run's wall time over
    its steps. Building the ``System`` and its compiled model is timed apart ("build").
  * exudyn (``ancf_studies.peers.exudyn_cable.slider_crank``): 2 crank elements and the same rod elements,
    the torque switched on at t = 0 and held; ``SolveSystem`` over the same steps (its dense LU up to 8 rod
    elements, Eigen's sparse LU above), at its default Newton tolerance 1e-8, or 1e-6 or 1e-4 where that
    fails (the tolerance used is in the table). A run that fails at all three is marked and left off the
    chart. exudyn is an optional peer: without it only ours is shown.
  * with ``--fmu path``: the SliderCrank FMU through fmpy (``tests/fmu_support.Instance``) with model D, the
    same rod elements and h_max = 1 ms, doSteps of 1 ms with the torque held ("init": instantiation and
    initialization, the builder's run for the changed mesh included, and the first doStep; its peak is the
    larger of the host's and the builder process's).
  * peak memory: the process's peak resident set (``ru_maxrss``), interpreter, numpy, numba and the
    compiled kernels included, so that its floor is the same at every size.
Per size the table shows the coordinates, the times, the Newton iterations and factorizations per step,
the time per Newton iteration and the peak; per doubling of the mesh the ratio of the time per step and of
the memory above the smallest size's (linear: 2; quadratic: 4). A ratio above 2 at a constant number of
iterations per step is cost that is not linear in the mesh; a ratio above 2 with more iterations per step
is the finer mesh's harder Newton iteration. The chart
(docs/benchmarks/scaling.png) shows both codes on log-log axes with a line of slope 1.
"""
import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

H = 1e-3
TORQUE = 0.01

OURS = r"""
import json, resource, sys, time
import ancf_model
from ancf_model import Simulation
from ancf_model.mechanisms import slider_crank
n, steps, h, torque = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
Simulation(slider_crank("D", rod_elements=1, crank_torque=torque), h_max=h).run(2 * h, h)   # loads the kernels
t0 = time.perf_counter()
system = slider_crank("D", rod_elements=n, crank_torque=torque)
system.compiled
t1 = time.perf_counter()
sim = Simulation(system, h_max=h)
t2 = time.perf_counter()
result = sim.run(steps * h, h)
t3 = time.perf_counter()
ok = bool(getattr(result, "success", True))
counters = sim.integrator.counters
steps_done = counters["steps"]
print(json.dumps(dict(n=n, coordinates=system.n_reduced + system.n_constraints, build=t1 - t0, init=t2 - t1,
                      run=t3 - t2, steps=steps_done, per_step=(t3 - t2) / max(1, steps_done), ok=ok,
                      newton=counters["newton_iterations"], factorizations=counters["factorizations"],
                      peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)))
"""

PEER = r"""
import json, resource, sys, time
from ancf_studies.peers import exudyn_cable
n, steps, h, torque = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
for tol in (1e-8, 1e-6, 1e-4):          # exudyn's default relative tolerance first, looser ones if it fails
    t0 = time.perf_counter()
    result, info = exudyn_cable.slider_crank(2, n, h=h, t_end=steps * h, dt_out=h, torque_amplitude=torque,
                                             torque_tau=1e-12, torque_off=1e30, newton_tolerance=tol,
                                             linear_solver="dense" if n <= 8 else "sparse")
    t1 = time.perf_counter()
    if info["status"].startswith("ok"):
        break
done = max(1, info["steps"])
print(json.dumps(dict(n=n, coordinates=info["ode2_coordinates"] + info["algebraic_equations"],
                      build=t1 - t0 - info["wall_time"], init=0.0, run=info["wall_time"], steps=info["steps"],
                      per_step=info["wall_time"] / done, ok=info["status"].startswith("ok"),
                      newton=info["newton_iterations"], factorizations=info["jacobians"], tolerance=tol,
                      status=info["status"][:120],
                      peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      version=info["exudyn_version"])))
"""


FMU = r"""
import json, resource, sys, time
sys.path.insert(0, "tests")
from fmu_support import Instance
n, steps, h, torque, path = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
t0 = time.perf_counter()
inst = Instance(path, params={"model": "D", "rod_elements": n, "h_max": h}, logging_on=False)
inst.set(crank_torque=torque)
inst.step(h)                                     # the first step: the native entries' first call
t1 = time.perf_counter()
for _ in range(steps):
    inst.step(h)
t2 = time.perf_counter()
inst.close()
print(json.dumps(dict(n=n, coordinates=-1, build=0.0, init=t1 - t0, run=t2 - t1, steps=steps,
                      per_step=(t2 - t1) / steps, ok=True, newton=0, factorizations=0,
                      peak_mb=max(resource.getrusage(who).ru_maxrss for who in (resource.RUSAGE_SELF,
                                                                                  resource.RUSAGE_CHILDREN)) / 1024)))
"""


def measure(code, n, steps, python, path, *extra):
    """One size in a fresh process: the dict its script prints, or None (with the reason) if it failed."""
    env = dict(os.environ, PYTHONPATH=str(path))
    proc = subprocess.run([python, "-c", code, str(n), str(steps), str(H), str(TORQUE), *extra], capture_output=True,
                          text=True, env=env, cwd=str(path))
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        return None, f"exit {proc.returncode}: {tail}"
    return json.loads(proc.stdout.strip().splitlines()[-1]), None


def exudyn_importable(python, path):
    env = dict(os.environ, PYTHONPATH=str(path))
    return subprocess.run([python, "-c", "from ancf_studies.peers import exudyn_cable as e; "
                           "assert e.exudyn_available()"], env=env, cwd=str(path), capture_output=True).returncode == 0


def doubling(rows, key, floor=0.0):
    """Ratio of ``key`` (less ``floor``) between each size and the one before it."""
    out = {}
    for a, b in zip(rows, rows[1:]):
        if a and b and a[key] - floor > 0:
            out[b["n"]] = (b[key] - floor) / (a[key] - floor)
    return out


def table(name, rows, coordinates):
    rows = [r for r in rows if r]
    if not rows:
        return
    floor = min(r["peak_mb"] for r in rows)
    t_ratio = doubling(rows, "per_step")
    print(f"\n{name}: time per step and peak memory (above the smallest size's peak, {floor:.0f} MB)")
    print(f"  {'rod el':>6} {'coords':>7} {'build s':>8} {'init s':>8} {'steps':>5} {'it/step':>7} {'LU/step':>7} "
          f"{'ms/step':>9} {'x/doubling':>10} {'us/it':>8} {'peak MB':>8} {'above':>6}")
    for r in rows:
        tr = f"{t_ratio[r['n']]:.2f}" if r["n"] in t_ratio else ""
        steps = max(1, r["steps"])
        per_it = f"{1e6 * r['run'] / r['newton']:8.1f}" if r["newton"] else f"{'':>8}"
        coords = r["coordinates"] if r["coordinates"] > 0 else coordinates.get(r["n"], 0)
        note = f"  (Newton tolerance {r['tolerance']:g})" if r.get("tolerance", 1e-8) != 1e-8 else ""
        if not r["ok"]:
            note = f"  (failed after {r['steps']} steps: {r.get('status', '')})"
        counts = (f"{r['newton'] / steps:7.2f} {r['factorizations'] / steps:7.2f}" if r["newton"] else
                  f"{'-':>7} {'-':>7}")                 # the FMU does not report its iterations
        print(f"  {r['n']:6d} {coords:7d} {r['build']:8.2f} {r['init']:8.2f} {r['steps']:5d} {counts} "
              f"{1e3 * r['per_step']:9.3f} {tr:>10} {per_it} {r['peak_mb']:8.0f} {r['peak_mb'] - floor:6.0f}{note}")
    big = [r for r in rows if r["ok"]][-2:]
    if len(big) == 2 and coordinates.get(big[1]["n"]) and coordinates.get(big[0]["n"]):
        slope = (big[1]["peak_mb"] - big[0]["peak_mb"]) * 1024 / (coordinates[big[1]["n"]] - coordinates[big[0]["n"]])
        print(f"  peak memory between the two largest meshes: {slope:.2f} KB per coordinate")


def where_not_linear(name, rows):
    """The doublings whose time per step grows by more than 2.6x (between linear, 2, and quadratic, 4)."""
    rows = [r for r in rows if r and r["ok"]]
    bad = [(n, x) for n, x in doubling(rows, "per_step").items() if x > 2.6]
    if bad:
        its = {r["n"]: r["newton"] / max(1, r["steps"]) for r in rows}
        prev = {b["n"]: a["n"] for a, b in zip(rows, rows[1:])}

        def why(n):
            if not its.get(n):
                return "Newton iterations not reported"
            grown = its[n] / its[prev[n]] if its.get(prev[n]) else 1.0
            return (f"{grown:.2f}x the Newton iterations per step" if grown > 1.2 else
                    "at the same Newton iterations per step: the cost per iteration")
        print(f"  {name}: time per step more than 2.6x per doubling at " +
              "; ".join(f"{n} rod elements ({x:.2f}x, {why(n)})" for n, x in bad))
    else:
        print(f"  {name}: no doubling of the mesh costs more than 2.6x the time per step")


def chart(results, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    styles = {"ours": ("C0", "o"), "exudyn": ("C3", "s"), "SliderCrank.fmu": ("C2", "^")}
    for name, rows in results.items():
        rows = [r for r in rows if r and r["ok"]]
        if not rows:
            continue
        c, mk = styles[name]
        n = [r["n"] for r in rows]
        ax1.loglog(n, [1e3 * r["per_step"] for r in rows], marker=mk, color=c, label=name)
        ax2.semilogx(n, [r["peak_mb"] for r in rows], marker=mk, color=c, label=name)
    ref = [r for r in results["ours"] if r]
    if ref:
        n0, y0 = ref[-1]["n"], 1e3 * ref[-1]["per_step"]
        xs = [r["n"] for r in ref]
        ax1.loglog(xs, [y0 * x / n0 for x in xs], "k:", lw=1, label="slope 1 (linear)")
    ax1.set(xlabel="rod elements", ylabel="wall time per step [ms]", title="cost of a step (h = 1 ms)")
    ax2.set(xlabel="rod elements", ylabel="peak resident memory [MB]", title="peak memory of the process")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle("slider-crank, model D, constant crank torque 0.01 N m")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--max", type=int, default=2048, help="the largest rod mesh (a power of 2)")
    ap.add_argument("--min", type=int, default=2, help="the smallest rod mesh")
    ap.add_argument("--steps", type=int, default=300, help="steps per size")
    ap.add_argument("--code", default=str(ROOT), help="the checkout whose library is measured")
    ap.add_argument("--python", default=sys.executable, help="the interpreter that runs it")
    ap.add_argument("--no-peer", action="store_true", help="ours only")
    ap.add_argument("--json", help="also write the rows to this file")
    ap.add_argument("--fmu", help="also the SliderCrank FMU at this path, through fmpy (doStep of 1 ms; its "
                                  "init includes the builder's run for the changed mesh)")
    args = ap.parse_args(argv)
    sizes = []
    n = args.min
    while n <= args.max:
        sizes.append(n)
        n *= 2
    measure(OURS, sizes[0], 2, args.python, args.code)      # compiles the kernels once, untimed
    peer = not args.no_peer and exudyn_importable(args.python, args.code)
    results = {"ours": [], "exudyn": [], "SliderCrank.fmu": []}
    codes = [("ours", OURS, ()), ("exudyn", PEER, ())] + ([("SliderCrank.fmu", FMU, (args.fmu,))] if args.fmu else [])
    print(f"slider-crank model D, constant torque {TORQUE} N m, h = {H * 1e3:g} ms, {args.steps} steps per size; "
          f"library from {os.path.relpath(args.code, ROOT) if args.code != str(ROOT) else 'this checkout'}")
    for n in sizes:
        for name, code, extra in codes:
            if name == "exudyn" and not peer:
                continue
            row, why = measure(code, n, args.steps, args.python, args.code, *extra)
            results[name].append(row)
            if row is None:
                print(f"  {name} at {n} rod elements: failed ({why})")
            else:
                print(f"  {name:6s} {n:5d} rod elements: {1e3 * row['per_step']:.3f} ms per step, "
                      f"peak {row['peak_mb']:.0f} MB", flush=True)
    if not peer:
        print("exudyn is not importable here: ours only")
    coordinates = {r["n"]: r["coordinates"] for r in results["ours"] if r}
    for name, rows in results.items():
        table(name, rows, coordinates)
    print("\nFitted exponent p of time per step ~ elements^p (least squares on log-log, 64 rod elements and up; "
          "linear: 1, quadratic: 2):")
    for name, rows in results.items():
        pts = [(r["n"], r["per_step"]) for r in rows if r and r["ok"] and r["n"] >= 64]
        if len(pts) >= 2:
            import numpy as np
            p = np.polyfit(np.log([n for n, _ in pts]), np.log([t for _, t in pts]), 1)[0]
            print(f"  {name}: p = {p:.2f} over {pts[0][0]}..{pts[-1][0]} rod elements")
    print("\nWhere the cost is not linear in the mesh (a single doubling above 2.6x, next to doublings below 2,"
          " is other processes on the shared cores rather than the code):")
    for name, rows in results.items():
        if any(rows):
            where_not_linear(name, rows)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    return results


if __name__ == "__main__":
    from page import PAGES, benchmark_page
    with benchmark_page("scaling", __doc__) as page:
        res = main()
        if page is not None:
            chart(res, PAGES / "scaling.png")
            print("\nchart: docs/benchmarks/scaling.png")
