"""The step-control page (docs/step_control.md): the generalised-alpha Newton iteration's convergence test on
every unknown, measured before and after.

    python -m ancf_studies step-control [--baseline main] [--out docs/step_control.md]

Two tables. The selection data (docs/selection/<mechanism>.csv, one row per configuration, load case, FMU
condition and output): the CSVs at the ``baseline`` commit (``git show``) against those in the checkout,
their configurations, the failed ones (a row whose run failed, with its reason) and the Newton iterations
and factorizations per step (where the rows record them). The paper's mechanisms at their defaults (every
paper model, ``MECHANISMS``): the Newton iterations and factorizations per step of this checkout's package
and of the baseline's (its ``ancf_model`` exported with ``git archive`` into a temporary directory and run
in a subprocess with its own kernel cache).
"""
import csv
import io
import json
import os
import subprocess
import sys
import tempfile

from .provenance import ROOT, provenance_markdown
from .selection_gen import tabled

OUT = os.path.join(ROOT, "docs", "step_control.md")

#: run in a subprocess on a package root: Newton iterations and factorizations per step of every paper model
MECHANISM_RUNS = """
import json
from ancf_model.mechanisms import MECHANISMS
from ancf_model.simulation import Simulation
out = []
for name, mech in MECHANISMS.items():
    for model in mech.paper_models:
        sim = Simulation(mech(model), h_max=mech.h_max)
        try:
            sim.run(mech.t_end, dt_out=mech.dt_out)
            status = "ok"
        except RuntimeError as exc:
            status = str(exc)
        c = sim.integrator.counters
        out.append(dict(mechanism=name, model=model, status=status, steps=c["steps"],
                        newton=c["newton_iterations"], factorizations=c["factorizations"]))
print(json.dumps(out))
"""


def _git(*args, text=True):
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=text, check=True).stdout


def selection_summary(text):
    """Per CSV text: configurations (runs: one per configuration, case and condition), failed runs, and the
    Newton iterations and factorizations per step over the runs that record them."""
    runs = {}
    for row in csv.DictReader(io.StringIO(text)):
        key = tuple(row.get(k, "") for k in ("model", "formulation", "elements", "modes", "crank_elements", "h_max",
                                             "case", "fmu_step", "input_mode"))
        runs.setdefault(key, row)
    failed = [r for r in runs.values() if r.get("status") != "ok"]
    steps = sum(float(r["steps"]) for r in runs.values() if r.get("steps") and r.get("newton_iterations"))
    newton = sum(float(r["newton_iterations"]) for r in runs.values() if r.get("steps") and r.get("newton_iterations"))
    lu_steps = sum(float(r["steps"]) for r in runs.values() if r.get("steps") and r.get("jacobians"))
    lu = sum(float(r["jacobians"]) for r in runs.values() if r.get("steps") and r.get("jacobians"))
    reasons = sorted({(r.get("reason") or "")[:110] for r in failed})
    return dict(runs=len(runs), failed=len(failed), newton=newton / steps if steps else None,
                factorizations=lu / lu_steps if lu_steps else None, reasons=reasons)


def mechanism_counts(package_root):
    """MECHANISM_RUNS with ``package_root`` first on the path."""
    env = dict(os.environ, PYTHONPATH=package_root)
    proc = subprocess.run([sys.executable, "-c", MECHANISM_RUNS], cwd=package_root, env=env, capture_output=True,
                          text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _f(x, digits=3):
    return "not recorded" if x is None else f"{x:.{digits}f}"


def write_page(baseline="main", out=OUT, command=None):
    base_commit = _git("rev-parse", baseline).strip()
    lines = ["# Step control: the Newton iteration's convergence", "",
             provenance_markdown(command), "",
             "The generalised-alpha step's Newton iteration converges when the scaled increments of the coordinates, "
             "the velocities and the multipliers and the scaled residual of the equations are each within the "
             "tolerance (`ancf_model/integrators/generalized_alpha/newton.py`, `ga_sizes` and `ga_verdict`); a "
             "step that does not converge says which unknown failed and by how much. Baseline: commit "
             f"{base_commit} (`{baseline}`), whose test used the increment of the coordinates only.", "",
             "## Selection data", "",
             "One run per configuration, load case and FMU condition (`docs/selection/<mechanism>.csv`); the "
             "baseline's rows did not record Newton iterations.", "",
             "| mechanism | data | rho_inf | runs | failed | Newton iterations per step | factorizations per step |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    reasons = []
    for mech in tabled():
        path = f"docs/selection/{mech}.csv"
        for label, text in ((f"baseline {base_commit[:7]}", _git("show", f"{base_commit}:{path}")),
                            ("this commit", open(os.path.join(ROOT, path)).read())):
            s = selection_summary(text)
            rho = sorted({row["rho_inf"] for row in csv.DictReader(io.StringIO(text))})
            lines.append(f"| {mech} | {label} | {', '.join(rho)} | {s['runs']} | {s['failed']} | {_f(s['newton'])} | "
                         f"{_f(s['factorizations'])} |")
            reasons += [f"- {mech}, {label}: {r}" for r in s["reasons"]]
    if reasons:
        lines += ["", "The reasons of the failed runs:", ""] + reasons
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "archive", base_commit, "ancf_model"], cwd=ROOT, capture_output=True,
                                 check=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        before = mechanism_counts(tmp)
    after = mechanism_counts(str(ROOT))
    lines += ["", "## The paper's mechanisms at their defaults", "",
              "Every paper model of each mechanism at its default step and end time (`MECHANISMS`).", "",
              "| mechanism | model | Newton iterations per step, baseline | now | change | factorizations per step, "
              "baseline | now | status now |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for b, a in zip(before, after):
        nb, na = b["newton"] / b["steps"], a["newton"] / a["steps"]
        lines.append(f"| {a['mechanism']} | {a['model']} | {nb:.3f} | {na:.3f} | {100 * (na / nb - 1):+.1f} % | "
                     f"{b['factorizations'] / b['steps']:.3f} | {a['factorizations'] / a['steps']:.3f} | "
                     f"{a['status'][:60]} |")
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")
    return out


def add_arguments(p):
    p.add_argument("--baseline", default="main", help="the commit to compare with (default: main)")
    p.add_argument("--out", default=OUT)


def command(args):
    baseline = f" --baseline {args.baseline}" if args.baseline != "main" else ""
    print("wrote", write_page(args.baseline, args.out, command=f"python -m ancf_studies step-control{baseline}"))
    return 0
