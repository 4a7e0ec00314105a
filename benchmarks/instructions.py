"""Instructions of the defaults' runs in two trees, counted by valgrind: ``wall.py --instructions``.

The count must not need numba: valgrind presents another CPU than the machine's (without AVX-512 here), so
numba's cache of normal runs does not serve it and numba compiles every kernel again under valgrind, which
takes long. So each tree runs its default on the FMUs' path, where numba is absent:
the tree's native entries compiled ahead of time (``fmu_src.packaging.native.build_native``, the FMUs'
object, as a shared library; cached), stepped over the default's plan by the plain C host of the tree's
tests (tests/c_host/native_host.c: ``mechanism_init`` at t0, then one ``mechanism_step`` per output
interval). The plan is dumped, and the library's own run made for comparison, in a fresh process of this
interpreter with PYTHONPATH on the tree.

Counted: the instructions (cachegrind's Ir, ``--cache-sim=no``) of the host over the whole default run,
less those of the same host over no interval (loading, reading the plan, init), so the steps only, like
the wall times (construction excluded). The count of a C program on a fixed plan repeats from run to run
but for the loader's few instructions. glibc's memset and memcpy switch to ``rep stosb`` / ``rep movsb``
above a threshold, which valgrind counts once per byte while a core stores many bytes a cycle;
the hosts run with the thresholds of those raised (GLIBC_TUNABLES) so that large fills count as the
vector loops they compare with (``rep_strings`` keeps glibc's choice).

``count_library`` (``wall.py --instructions --library``) counts the library's own run instead, for
comparison: ``Simulation.run`` of the default on numba's kernels, in a process of the tree under callgrind
with instrumentation off (``--instr-atstart=no``) except between two client requests around the run
(a warm-up run before, uncounted). The first such run of a library content compiles the kernels under
valgrind, for valgrind's CPU (see above); later runs load them from numba's cache. Kernels compiled in the
process run other code than the same kernels loaded from the cache (their counts differ), so a process
that compiled any is run once more and the second one counts; if that one compiled too, it is an error.
"""
import json
import os
import re
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

VALGRIND = ("nice", "-n", "10", "valgrind", "--tool=cachegrind", "--cache-sim=no")
NO_REP_STRINGS = ("glibc.cpu.x86_rep_stosb_threshold=1000000000000:"
                  "glibc.cpu.x86_rep_movsb_threshold=1000000000000")

TOGGLE_C = r"""
#include <valgrind/callgrind.h>
void ir_start(void) { CALLGRIND_ZERO_STATS; CALLGRIND_START_INSTRUMENTATION; }
void ir_stop(const char *name) { CALLGRIND_STOP_INSTRUMENTATION; CALLGRIND_DUMP_STATS_AT(name); }
"""

LIBRARY_CHILD = r"""
import ctypes, json, sys
from ancf_model.mechanisms import MECHANISMS
from ancf_model.simulation import Simulation
lib = ctypes.CDLL(sys.argv[1])
lib.ir_stop.argtypes = [ctypes.c_char_p]
out = {}
for name in sys.argv[2].split(","):
    m = MECHANISMS[name]
    try:
        Simulation(m(), h_max=m.h_max).run(m.t_end, m.dt_out)      # loads the kernels; not counted
    except Exception as error:
        out[name] = str(error)
        continue
    sim = Simulation(m(), h_max=m.h_max)
    lib.ir_start()
    sim.run(m.t_end, m.dt_out)
    lib.ir_stop(name.encode())
    out[name] = "ok"
import gc
from numba.core.registry import CPUDispatcher
out["(compiled)"] = sum(sum(d.stats.cache_misses.values()) for d in gc.get_objects() if isinstance(d, CPUDispatcher))
print(json.dumps(out))
"""

CHILD = r"""
import json, sys
from pathlib import Path
import numpy as np
from fmu_src.packaging.native import build_native
from ancf_model.mechanisms import MECHANISMS
from ancf_model.native.plan import build_plan
from ancf_model.simulation import Simulation
dest, names = Path(sys.argv[1]), sys.argv[2].split(",")
build = build_native("ancf_model.native.cfuncs", dest / "native")
out = {"shared": str(build.shared), "include": str(Path(build.header).parent), "runs": {}}
for name in names:
    m = MECHANISMS[name]
    sim = Simulation(m(), h_max=m.h_max)
    plan = build_plan(sim)
    d = dest / name
    d.mkdir(parents=True)
    for key in ("F", "I", "S0", "SI0"):
        np.ascontiguousarray(getattr(plan, key)).tofile(d / f"{key}.bin")
    n = int(np.ceil((m.t_end - sim.t) / m.dt_out - 1e-9))
    np.zeros((n, len(plan.inputs))).tofile(d / "U.bin")
    row = {"dir": str(d), "intervals": n, "h": (m.t_end - sim.t) / n, "t0": sim.t}
    try:
        result = sim.run(m.t_end, m.dt_out)
        row["last"] = [float(result[k][-1]) for k in plan.outputs]
    except RuntimeError as error:
        row["error"] = str(error)
    out["runs"][name] = row
print(json.dumps(out))
"""


def short_name(symbol):
    """A numba symbol without its mangling: ``_ZN10ancf_model...9lu_factorB3v82...`` -> ancf_model...lu_factor."""
    if not symbol.startswith("_ZN"):
        return re.sub(r"\[abi:[^\]]*\]|\(.*", "", symbol)
    parts, i, s = [], 3, symbol
    while i < len(s) and s[i].isdigit():
        digits = re.match(r"\d+", s[i:]).group()
        i += len(digits)
        parts.append(s[i:i + int(digits)])
        i += int(digits)
    return "::".join(parts) or symbol


def cachegrind(out_file):
    """(total Ir, Ir per function) of a cachegrind output file (``--cache-sim=no``: one event)."""
    per, fn, total = Counter(), None, None
    for line in Path(out_file).read_text().splitlines():
        if line.startswith("fn="):
            fn = short_name(line[3:])
        elif line.startswith("summary:"):
            total = int(line.split()[1])
        elif line[:1].isdigit() and fn is not None:
            per[fn] += int(line.split()[1])
    return total, per


def count(host, build, row, intervals, out_file, rep_strings):
    """Run the C host under cachegrind over ``intervals`` output intervals: (Ir, per function, error)."""
    env = dict(os.environ) if rep_strings else dict(os.environ, GLIBC_TUNABLES=NO_REP_STRINGS)
    proc = subprocess.run(list(VALGRIND) + [f"--cachegrind-out-file={out_file}", str(host), build["shared"],
                                            row["dir"], "mechanism", repr(row["h"]), str(intervals)],
                          capture_output=True, text=True, env=env)
    if proc.returncode:
        lines = [x for x in proc.stderr.splitlines() if not x.startswith("==")]
        return None, None, (lines or ["the host failed"])[-1]
    total, per = cachegrind(out_file)
    return total, per, None


def callgrind_totals(out_file):
    """{trigger name: total Ir} of the dumps of a callgrind run (files out_file.1, .2, ...)."""
    totals = {}
    for path in sorted(Path(out_file).parent.glob(Path(out_file).name + ".*")):
        text = Path(path).read_text()
        name = re.search(r"^desc: Trigger: Client Request: (.*)$", text, re.M)
        total = re.search(r"^totals: (\d+)$", text, re.M)
        if name and total:
            totals[name.group(1)] = int(total.group(1))
    return totals


def compile_c(args, need):
    """Compile with $CC (default cc) at -O2, or raise ``need`` (its {cc} filled in) with the compiler's complaint."""
    cc = os.environ.get("CC", "cc")
    built = subprocess.run([cc, "-O2"] + args, capture_output=True, text=True)
    if built.returncode:
        raise RuntimeError(f"{need.format(cc=cc)}: {built.stderr.strip()[-500:]}")


def count_library(tree, names, scratch, rep_strings=False):
    """{name: {"ir": Ir of Simulation.run} or {"error": ...}} for one tree (the module's docstring)."""
    scratch.mkdir(parents=True)
    toggle = scratch / "toggle.so"
    (scratch / "toggle.c").write_text(TOGGLE_C)
    compile_c(["-shared", "-fPIC", str(scratch / "toggle.c"), "-o", str(toggle)],
              "--library needs a C compiler ({cc}) and valgrind's valgrind/callgrind.h")
    env = dict(os.environ, PYTHONPATH=str(tree), PYTHONHASHSEED="0")
    if not rep_strings:
        env["GLIBC_TUNABLES"] = NO_REP_STRINGS
    for attempt in ("first", "again"):            # again once if kernels compiled: they run as loaded from the cache
        out_file = scratch / f"library-{attempt}.cg"
        proc = subprocess.run(["nice", "-n", "10", "valgrind", "--tool=callgrind", "--instr-atstart=no",
                               f"--callgrind-out-file={out_file}", sys.executable, "-c", LIBRARY_CHILD, str(toggle),
                               ",".join(names)], capture_output=True, text=True, env=env, cwd=str(tree))
        if proc.returncode:
            raise RuntimeError(f"{tree} under callgrind: {proc.stderr.strip()[-2000:]}")
        status = json.loads(proc.stdout.strip().splitlines()[-1])
        if not status.pop("(compiled)"):
            break
        if attempt == "again":
            raise RuntimeError(f"{tree}: kernels compiled again in the second callgrind run (is numba's cache "
                               "writable?): its count would not be of the cached kernels")
    totals = callgrind_totals(out_file)
    return {name: {"ir": totals[name]} if status[name] == "ok" and name in totals else
            {"error": status[name] if status[name] != "ok" else "no callgrind dump"} for name in names}


def report_library(base, this, names, targets):
    """The library's run's instructions in both trees, side by side."""
    print(f"{'mechanism':14}{'Ir base [M]':>12}{'this [M]':>10}{'ratio':>7}{'target':>8}")
    for name in names:
        b, t = base[name], this[name]
        cells = [f"{r['ir'] / 1e6:.1f}" if "ir" in r else "fails" for r in (b, t)]
        ratio = f"{t['ir'] / b['ir']:.3f}" if "ir" in b and "ir" in t else "-"
        target = f"{targets[name]:.2f}" if name in targets else ""
        print(f"{name:14}{cells[0]:>12}{cells[1]:>10}{ratio:>7}{target:>8}")


def host_agreement(row, n_outputs):
    """The largest relative difference of the host's last outputs from the library's run's."""
    Y = [float(x) for x in memoryview(Path(row["dir"], "Y.bin").read_bytes()).cast("d")]
    last = Y[-n_outputs:]
    return max(abs(a - b) / max(abs(b), 1e-300) for a, b in zip(last, row["last"]))


def count_tree(tree, names, scratch, rep_strings=False):
    """{name: {"ir": steps' Ir, "per": Ir per function, "setup": Ir without steps, "agree": ...} or
    {"error": ...}} for one tree."""
    if shutil.which("valgrind") is None:
        raise RuntimeError("--instructions needs valgrind (cachegrind) on the PATH")
    scratch.mkdir(parents=True)
    env = dict(os.environ, PYTHONPATH=str(tree))
    proc = subprocess.run([sys.executable, "-c", CHILD, str(scratch), ",".join(names)], capture_output=True,
                          text=True, env=env, cwd=str(tree))
    if proc.returncode:
        raise RuntimeError(f"{tree}: {proc.stderr.strip()}")
    build = json.loads(proc.stdout.strip().splitlines()[-1])
    host = scratch / "native_host"
    compile_c([f"-I{build['include']}", str(Path(tree, "tests", "c_host", "native_host.c")), "-o", str(host), "-ldl"],
              f"--instructions needs a C compiler ({{cc}}) for the C host of {tree}")
    out = {}
    for name, row in build["runs"].items():
        if "error" in row:
            out[name] = {"error": row["error"]}
            continue
        full, per, error = count(host, build, row, row["intervals"], scratch / f"{name}.cg", rep_strings)
        if error:
            out[name] = {"error": f"the C host: {error}"}
            continue
        agree = host_agreement(row, len(row["last"]))
        setup, per0, _ = count(host, build, row, 0, scratch / f"{name}.0.cg", rep_strings)
        out[name] = {"ir": full - setup, "setup": setup, "per": per - per0, "agree": agree,
                     "intervals": row["intervals"]}
    return out


def report(base, this, names, targets, top=6):
    """Print the instructions of both trees side by side, and where the targets' differ."""
    head = ("mechanism", "intervals", "Ir base [M]", "this [M]", "ratio", "target", "host vs run")
    rows, failures = [], []
    for name in names:
        b, t = base[name], this[name]
        row = t if "ir" in t else b
        ratio = f"{t['ir'] / b['ir']:.3f}" if "ir" in b and "ir" in t else "-"
        rows.append([name, str(row.get("intervals", "-"))]
                    + [f"{r['ir'] / 1e6:.1f}" if "ir" in r else "fails" for r in (b, t)]
                    + [ratio, f"{targets[name]:.2f}" if name in targets else "",
                       f"{max(r['agree'] for r in (b, t) if 'ir' in r):.0e}" if "ir" in row else "-"])
        failures += [f"  {name} ({key}): {r['error']}" for key, r in (("baseline", b), ("this", t)) if "error" in r]
    widths = [max(len(x) for x in col) for col in zip(head, *rows)]
    for line in [head] + rows:
        print("  ".join(x.ljust(w) if k < 1 else x.rjust(w) for k, (x, w) in enumerate(zip(line, widths))))
    if failures:
        print("failures:\n" + "\n".join(failures))
    for name in names:
        b, t = base[name], this[name]
        if name not in targets or "ir" not in b or "ir" not in t:
            continue
        print(f"\n{name}: the functions with the most instructions in either tree [M]")
        keys = sorted(set(b["per"]) | set(t["per"]), key=lambda k: -max(b["per"][k], t["per"][k]))[:top]
        width = max(len(k) for k in keys)
        for k in keys:
            x, y = b["per"][k], t["per"][k]
            print(f"  {k.ljust(width)}  {x / 1e6:8.1f} {y / 1e6:8.1f}  {y / x if x else float('inf'):6.3f}")
        rest_b = b["ir"] - sum(b["per"][k] for k in keys)
        rest_t = t["ir"] - sum(t["per"][k] for k in keys)
        print(f"  {'the rest'.ljust(width)}  {rest_b / 1e6:8.1f} {rest_t / 1e6:8.1f}  {rest_t / rest_b:6.3f}")
