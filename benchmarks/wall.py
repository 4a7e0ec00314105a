"""Wall time and instructions of each mechanism's default run in this tree against a baseline commit, side by side.

    python benchmarks/wall.py                          # against 645c7d9; about two minutes on 2 cores
    python benchmarks/wall.py --baseline main --rounds 3 --no-page
    python benchmarks/wall.py --instructions --library  # also the instructions of each run (valgrind)

The default run of a mechanism is ``Simulation(MECHANISMS[name](), h_max=m.h_max).run(m.t_end, m.dt_out)``
(its paper's first model, its default step, time span and output interval: what ``ancf-model run NAME``
does). The baseline is checked out into a temporary detached worktree (``git worktree add --detach``, removed
at the end) and both trees run in fresh processes of this interpreter with PYTHONPATH on the tree, one
after the other in turn (``--rounds`` times), each process timing ``--repeat`` runs after a warm-up run
(the compiled kernels load from their cache; a tree whose cache is cold compiles once in an untimed first
process). The time of a tree is its best run over all rounds; the Newton iterations and factorizations
are per step of the run. A mechanism that fails in a tree shows the failure instead of a time.
Target: the slider-crank and spin-up defaults at most 1.05 times the baseline's wall time.

``--instructions`` also counts the instructions of each default's run in both trees with valgrind, on the
FMUs' path without numba (the native entries compiled ahead of time, stepped by a plain C host): a measure
of the work that does not vary with the machine's load (benchmarks/instructions.py says what is counted).
With ``--library`` it also counts the library's own run on numba's kernels, under callgrind, for
comparison. ``--rounds 0`` leaves out the wall times.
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

from instructions import count_library, count_tree, report, report_library  # noqa: E402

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
    parser.add_argument("--instructions", action="store_true", help="also count each run's instructions (valgrind)")
    parser.add_argument("--rep-strings", action="store_true",
                        help="with --instructions: leave glibc's rep stosb/movsb on (counted once per byte)")
    parser.add_argument("--library", action="store_true",
                        help="with --instructions: also count the library's run on numba's kernels (callgrind; "
                             "the first run of a library content compiles them under valgrind, for minutes)")
    args = parser.parse_args(argv)
    if args.library and not args.instructions:
        parser.error("--library counts instructions: give it with --instructions")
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
        counts = {key: count_tree(t, names, scratch / f"ir-{key}", args.rep_strings) for key, t in trees.items()
                  } if args.instructions else None
        library = {key: count_library(t, names, scratch / f"lib-{key}", args.rep_strings) for key, t in
                   trees.items()} if args.instructions and args.library else None
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, capture_output=True)
        shutil.rmtree(scratch, ignore_errors=True)
    print(f"baseline {base}, this tree {commit_of('HEAD')} (with its uncommitted changes, if any)")
    if args.rounds > 0:
        print_wall(best, names, args)
    if counts is not None:
        print_instructions(counts, names, args)
    if library is not None:
        print("\nthe library's run (Simulation.run on numba's kernels for valgrind's CPU; callgrind, Ir between two "
              "client requests around the run, after a warm-up run)\n")
        report_library(library["baseline"], library["this"], names, TARGETS)


def print_wall(best, names, args):
    print(f"\nwall time: best of {args.rounds} x {args.repeat} runs\n")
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


def print_instructions(counts, names, args):
    where = "glibc's rep stosb/movsb on" if args.rep_strings else "memset/memcpy on vector loops"
    print(f"\ninstructions: {valgrind_version()} cachegrind, Ir of the C host over the default's run "
          f"less the same host over no interval ({where})\n")
    report(counts["baseline"], counts["this"], names, TARGETS)
    print("\nintervals: output intervals of the run, one mechanism_step each (the FMUs' entry; the library's "
          "run calls mechanism_run over the same grid); host vs run: the largest relative difference of the "
          "host's last outputs from the library's run's, in either tree.\n"
          "How to read: the instructions are the work of the run, the same from run to run (to a few "
          "instructions) and free of the machine's load; a wall time also pays for cache misses, branch "
          "mispredictions and the other jobs on the machine, so a ratio of wall times can differ from the ratio "
          "of instructions. The target (1.05) is the wall time's; on the instructions it is the part of it "
          "that the machine's load cannot blur (the work), not the whole of it. The C host runs the FMUs' code (compiled for a baseline x86-64 CPU, without AVX) "
          "rather than the library's (compiled for this CPU): the counts are of the same arithmetic, not of "
          "the same instructions.")


def valgrind_version():
    return subprocess.run(["valgrind", "--version"], capture_output=True, text=True).stdout.strip()


if __name__ == "__main__":
    from page import benchmark_page  # noqa: E402

    with benchmark_page("wall", __doc__):
        main()
