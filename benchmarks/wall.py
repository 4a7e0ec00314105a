"""Wall time and instructions of each mechanism's default run in this tree against a baseline commit, side by side.

    python benchmarks/wall.py                          # against 645c7d9
    python benchmarks/wall.py --baseline main --rounds 2 --pairs 10 --no-page
    python benchmarks/wall.py --instructions --library  # also the instructions of each run (valgrind)

The default run of a mechanism is ``Simulation(MECHANISMS[name](), h_max=m.h_max).run(m.t_end, m.dt_out)``
(its paper's first model, its default step, time span and output interval: what ``ancf-model run NAME``
does). The baseline is checked out into a temporary detached worktree (``git worktree add --detach``, removed
at the end). In each of ``--rounds`` rounds each tree gets a fresh long-lived process of this interpreter
with PYTHONPATH on the tree (its compiled kernels load from their cache, or compile once before any
timing), which runs each mechanism once untimed and then times single runs on request. The two processes
take turns, run by run, ``--pairs`` times per mechanism, the order swapped every pair: a pair's two runs
are a fraction of a second apart, so the machine's slow drift (on a shared virtual machine the same run's
time moves between invocations by more than the differences to resolve) is the same for both and cancels
in the pair's ratio; a process that happens to run slow throughout (its memory's placement, say) is one
round of several. The ratio shown is the median over the pairs of all rounds, with its quartiles; the
times shown are each tree's median run. A mechanism that fails in a tree shows the failure instead of a
time.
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
from statistics import median, quantiles

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from instructions import count_library, count_tree, report, report_library  # noqa: E402

BASELINE = "645c7d9"        # main before the step-control work
NAMES = ("slider-crank", "spin-up-simo", "spin-up-wu", "cantilever", "four-bar")
TARGETS = {"slider-crank": 1.05, "spin-up-simo": 1.05, "spin-up-wu": 1.05}

SERVER = r"""
import json, sys, time
from ancf_model.mechanisms import MECHANISMS
from ancf_model.simulation import Simulation


def run(name):
    m = MECHANISMS[name]
    sim = Simulation(m(), h_max=m.h_max)
    t0, c0 = time.perf_counter(), time.thread_time()
    sim.run(m.t_end, m.dt_out)
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    c = sim.integrator.counters
    return {"wall": wall, "cpu": cpu, "steps": c["steps"], "newton": c["newton_iterations"] / c["steps"],
            "factor": c["factorizations"] / c["steps"], "model": m.paper_models[0]}


for line in sys.stdin:
    try:
        out = run(line.strip())
    except Exception as error:
        out = {"error": str(error)}
    print(json.dumps(out), flush=True)
"""


class TreeProcess:
    """A long-lived process on one tree that times one default run per request."""

    def __init__(self, tree):
        self.stderr = tempfile.TemporaryFile(mode="w+")            # read on failure only: a pipe could fill
        self.process = subprocess.Popen([sys.executable, "-c", SERVER], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, stderr=self.stderr, text=True, cwd=str(tree),
                                        env=dict(os.environ, PYTHONPATH=str(tree)))
        self.tree = tree

    def run(self, name):
        self.process.stdin.write(name + "\n")
        self.process.stdin.flush()
        line = self.process.stdout.readline()
        if not line:
            self.process.wait()
            self.stderr.seek(0)
            raise RuntimeError(f"{self.tree}: {self.stderr.read().strip()}")
        return json.loads(line)

    def close(self):
        self.process.stdin.close()
        self.process.wait()
        self.stderr.close()


def paired_runs(processes, names, pairs, runs, failed):
    """Append each mechanism's timed runs in both trees, taken in turn, to ``runs[name][key]``; a mechanism
    that fails in either tree goes to ``failed[name]`` ({tree: its run or {}}) instead."""
    for name in names:
        first = {key: p.run(name) for key, p in processes.items()}       # untimed: warms caches and kernels
        if any("error" in r for r in first.values()):
            failed[name] = first
            continue
        order = [key for k in range(pairs) for key in (list(processes) if k % 2 == 0 else list(processes)[::-1])]
        for key in order:
            row = processes[key].run(name)
            if "error" in row:                                        # failed after a good warm-up
                failed[name] = {other: row if other == key else {} for other in processes}
                runs.pop(name, None)
                break
            runs.setdefault(name, {}).setdefault(key, []).append(row)


def paired(trees, names, pairs, rounds):
    """``rounds`` times a fresh process per tree, ``pairs`` runs each in turn; per mechanism each tree's median
    run and the median and quartiles of the pairs' ratios (this tree over the baseline), over all rounds."""
    runs, failed = {}, {}
    for _ in range(rounds):
        processes = {key: TreeProcess(t) for key, t in trees.items()}
        try:
            paired_runs(processes, [n for n in names if n not in failed], pairs, runs, failed)
        finally:
            for p in processes.values():
                p.close()
    result = dict(failed)
    for name in names:
        if name in failed:
            continue
        r = runs[name]
        result[name] = {key: dict(r[key][-1], wall=median([x["wall"] for x in r[key]]),
                                  cpu=median([x["cpu"] for x in r[key]])) for key in trees}
        for clock in ("wall", "cpu"):
            ratios = [t[clock] / b[clock] for b, t in zip(r["baseline"], r["this"])]
            result[name][f"{clock}_ratio"] = (median(ratios),) + tuple(quantiles(ratios, n=4)[::2])
    return result


def commit_of(ref, cwd=ROOT):
    return subprocess.run(["git", "rev-parse", "--short", ref], capture_output=True, text=True, check=True,
                          cwd=cwd).stdout.strip()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default=BASELINE, help="the commit to compare with (default %(default)s)")
    parser.add_argument("--pairs", type=int, default=20,
                        help="timed runs per tree, mechanism and round, the trees in turn (default %(default)s)")
    parser.add_argument("--rounds", type=int, default=3,
                        help="fresh processes per tree, one after the other (default %(default)s)")
    parser.add_argument("--mechanisms", default=",".join(NAMES), help="comma-separated (default: all)")
    parser.add_argument("--instructions", action="store_true", help="also count each run's instructions (valgrind)")
    parser.add_argument("--rep-strings", action="store_true",
                        help="with --instructions: leave glibc's rep stosb/movsb on (counted once per byte)")
    parser.add_argument("--library", action="store_true",
                        help="with --instructions: also count the library's run on numba's kernels (callgrind; "
                             "the first run of a library content compiles them under valgrind, for minutes)")
    args = parser.parse_args(argv)
    if args.rounds > 0 and args.pairs * args.rounds < 2:
        parser.error("--pairs times --rounds must be at least 2 (the ratios' quartiles), or --rounds 0")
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
        result = paired(trees, names, args.pairs, args.rounds) if args.pairs > 0 and args.rounds > 0 else None
        counts = {key: count_tree(t, names, scratch / f"ir-{key}", args.rep_strings) for key, t in trees.items()
                  } if args.instructions else None
        library = {key: count_library(t, names, scratch / f"lib-{key}", args.rep_strings) for key, t in
                   trees.items()} if args.instructions and args.library else None
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, capture_output=True)
        shutil.rmtree(scratch, ignore_errors=True)
    print(f"baseline {base}, this tree {commit_of('HEAD')} (with its uncommitted changes, if any)")
    if result is not None:
        print_wall(result, names, args)
    if counts is not None:
        print_instructions(counts, names, args)
    if library is not None:
        print("\nthe library's run (Simulation.run on numba's kernels for valgrind's CPU; callgrind, Ir between two "
              "client requests around the run, after a warm-up run)\n")
        report_library(library["baseline"], library["this"], names, TARGETS)


def print_wall(result, names, args):
    print(f"\nwall time: {args.rounds} rounds of {args.pairs} pairs of runs per mechanism, the two trees in turn\n")
    head = ("mechanism", "model", "steps", "wall base", "this", "ratio", "quartiles", "cpu ratio", "quartiles",
            "target", "newton base", "this", "factor base", "this")
    rows, failures = [], []
    for name in names:
        r = result[name]
        b, t = r["baseline"], r["this"]
        failures += [f"  {name} ({key}): {r[key]['error']}" for key in ("baseline", "this") if "error" in r[key]]
        if "wall_ratio" not in r:
            row = t if "error" not in t else b
            rows.append([name, row.get("model", "?"), str(row.get("steps", "-"))]
                        + ["fails" if "error" in x else "-" for x in (b, t)]
                        + ["-"] * 4 + [f"{TARGETS[name]:.2f}" if name in TARGETS else ""]
                        + [f"{x[k]:.2f}" if k in x else "-" for k in ("newton", "factor") for x in (b, t)])
            continue
        (w, w1, w3), (c, c1, c3) = r["wall_ratio"], r["cpu_ratio"]
        rows.append([name, t["model"], str(t["steps"]), f"{b['wall'] * 1e3:.2f}", f"{t['wall'] * 1e3:.2f}",
                     f"{w:.3f}", f"{w1:.3f}-{w3:.3f}", f"{c:.3f}", f"{c1:.3f}-{c3:.3f}",
                     f"{TARGETS[name]:.2f}" if name in TARGETS else ""]
                    + [f"{x[k]:.2f}" for k in ("newton", "factor") for x in (b, t)])
    widths = [max(len(x) for x in col) for col in zip(head, *rows)]
    for line in [head] + rows:
        print("  ".join(x.ljust(w) if k < 2 else x.rjust(w) for k, (x, w) in enumerate(zip(line, widths))))
    print("\nwall [ms]: each tree's median Simulation.run of the default (construction excluded); ratio: the "
          "median over the pairs of this tree's run over the baseline's run next to it, with the quartiles of "
          "those ratios; cpu ratio: the same for the CPU time of the run's thread (it leaves out the waits for "
          "a core, but not the slowdown by a busy sibling on a shared core); newton, factor: Newton iterations "
          "and factorizations of the iteration matrix per step of that run.")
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
          "that the machine's load cannot blur (the work), not the whole of it. The C host runs the FMUs' code "
          "(compiled for a baseline x86-64 CPU, without AVX) rather than the library's (compiled for this CPU): "
          "the counts are of the same arithmetic, not of the same instructions.")


def valgrind_version():
    return subprocess.run(["valgrind", "--version"], capture_output=True, text=True).stdout.strip()


if __name__ == "__main__":
    from page import benchmark_page  # noqa: E402

    with benchmark_page("wall", __doc__):
        main()
