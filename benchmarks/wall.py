"""Wall-time benchmark: each mechanism's default run in this tree against a baseline commit, side by side.

    python benchmarks/wall.py                          # against 645c7d9; about two minutes on 2 cores
    python benchmarks/wall.py --baseline main --rounds 3 --no-page

The default run of a mechanism is ``Simulation(MECHANISMS[name](), h_max=m.h_max).run(m.t_end, m.dt_out)``
(its paper's first model, its default step, time span and output interval: what ``ancf-model run NAME``
does). The baseline is checked out into a temporary detached worktree (``git worktree add --detach``, removed
at the end) and both trees run in fresh processes of this interpreter with PYTHONPATH on the tree, one
after the other in turn (``--rounds`` times), each process timing ``--repeat`` runs after a warm-up run
(the compiled kernels load from their cache; a tree whose cache is cold compiles once in an untimed first
process). The time of a tree is its best run over all rounds; the Newton iterations and factorizations
are per step of the run. A mechanism that fails in a tree shows the failure instead of a time.
Target: the slider-crank and spin-up defaults at most 1.05 times the baseline's wall time.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

BASELINE = "645c7d9"        # main before the step-control work
NAMES = ("slider-crank", "spin-up-simo", "spin-up-wu", "cantilever", "four-bar")
TARGETS = {"slider-crank": 1.05, "spin-up-simo": 1.05, "spin-up-wu": 1.05}

CHILD = r"""
import json, sys, time
from ancf_model.mechanisms import MECHANISMS
from ancf_model.simulation import Simulation
names, repeat = sys.argv[1].split(","), int(sys.argv[2])
out = {}
for name in names:
    m = MECHANISMS[name]
    best = cpu = float("inf")
    try:
        for k in range(repeat + 1):
            sim = Simulation(m(), h_max=m.h_max)
            t0, c0 = time.perf_counter(), time.thread_time()
            sim.run(m.t_end, m.dt_out)
            if k:
                best, cpu = min(best, time.perf_counter() - t0), min(cpu, time.thread_time() - c0)
    except Exception as error:
        out[name] = {"error": str(error)}
        continue
    c = sim.integrator.counters
    out[name] = {"wall": best, "cpu": cpu, "steps": c["steps"], "newton": c["newton_iterations"] / c["steps"],
                 "factor": c["factorizations"] / c["steps"], "model": m.paper_models[0]}
print(json.dumps(out))
"""


def run_tree(tree, names, repeat):
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, "-c", CHILD, ",".join(names), str(repeat)], capture_output=True,
                         text=True, env=env, cwd=str(tree))
    if out.returncode:
        raise RuntimeError(f"{tree}: {out.stderr.strip()}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def merge(best, new):
    """Keep the best wall and the best CPU time of each mechanism (a failure only where it never ran)."""
    for name, row in new.items():
        old = best.setdefault(name, row)
        if "wall" in row and "wall" in old:
            old["wall"], old["cpu"] = min(old["wall"], row["wall"]), min(old["cpu"], row["cpu"])
        elif "wall" in row:
            best[name] = row


def commit_of(ref, cwd=ROOT):
    return subprocess.run(["git", "rev-parse", "--short", ref], capture_output=True, text=True, check=True,
                          cwd=cwd).stdout.strip()


def columns(b, t, key, scale, fmt):
    """The baseline's, this tree's and their ratio, or dashes where either failed."""
    if "wall" not in b or "wall" not in t:
        return [fmt.format(b[key] * scale) if "wall" in b else "fails", fmt.format(t[key] * scale) if "wall" in t
                else "fails", "-"]
    return [fmt.format(b[key] * scale), fmt.format(t[key] * scale), f"{t[key] / b[key]:.3f}"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default=BASELINE, help="the commit to compare with (default %(default)s)")
    parser.add_argument("--rounds", type=int, default=5, help="processes per tree, in turn (default %(default)s)")
    parser.add_argument("--repeat", type=int, default=5, help="timed runs per process (default %(default)s)")
    parser.add_argument("--mechanisms", default=",".join(NAMES), help="comma-separated (default: all)")
    args = parser.parse_args(argv)
    names = args.mechanisms.split(",")
    base = commit_of(args.baseline)
    scratch = Path(tempfile.mkdtemp(prefix="wall-baseline-"))
    tree = scratch / "tree"
    subprocess.run(["git", "worktree", "add", "--detach", str(tree), base], check=True, cwd=ROOT,
                   capture_output=True)
    try:
        trees = {"baseline": tree, "this": ROOT}
        for t in trees.values():
            run_tree(t, names[:1], 0)                 # a cold kernel cache compiles here, untimed
        best = {key: {} for key in trees}
        for _ in range(args.rounds):
            for key, t in trees.items():
                merge(best[key], run_tree(t, names, args.repeat))
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, capture_output=True)
        shutil.rmtree(scratch, ignore_errors=True)
    print(f"baseline {base}, this tree {commit_of('HEAD')} (with its uncommitted changes, if any); best of "
          f"{args.rounds} x {args.repeat} runs\n")
    head = ("mechanism", "model", "steps", "wall base", "this", "ratio", "cpu base", "this", "ratio", "target",
            "newton base", "this", "factor base", "this")
    rows, failures = [], []
    for name in names:
        b, t = best["baseline"][name], best["this"][name]
        row = t if "wall" in t else b
        rows.append([name, row.get("model", "?"), str(row.get("steps", "-"))] + columns(b, t, "wall", 1e3, "{:.2f}")
                    + columns(b, t, "cpu", 1e3, "{:.2f}") + [f"{TARGETS[name]:.2f}" if name in TARGETS else ""]
                    + [f"{r[k]:.2f}" if "wall" in r else "-" for k in ("newton", "factor") for r in (b, t)])
        failures += [f"  {name} ({key}): {r['error']}" for key, r in (("baseline", b), ("this", t)) if "error" in r]
    widths = [max(len(x) for x in col) for col in zip(head, *rows)]
    for line in [head] + rows:
        print("  ".join(x.ljust(w) if k < 2 else x.rjust(w) for k, (x, w) in enumerate(zip(line, widths))))
    print("\nwall, cpu [ms]: Simulation.run of the default (construction excluded), its wall time and the CPU time "
          "of its thread (which leaves out the waits for a core, but not the slowdown by a busy sibling on a shared "
          "core: on a loaded machine both are inflated, not necessarily alike); newton, factor: "
          "Newton iterations and factorizations of the iteration matrix per step of that run.")
    if failures:
        print("failures:\n" + "\n".join(failures))

if __name__ == "__main__":
    from page import benchmark_page  # noqa: E402

    with benchmark_page("wall", __doc__):
        main()
