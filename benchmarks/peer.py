"""Peer benchmark: our library against exudyn's ObjectANCFCable2D (C++), in one process, on the same
mechanisms, parameters, outputs and reference (the work-precision study shows the peer on the same chart).

    python benchmarks/peer.py                    # both mechanisms, about 2.5 min on 2 cores (+ 30 s once)
    python benchmarks/peer.py --quick            # fewer configurations, one timing each, about 20 s
    python benchmarks/peer.py --agreement        # exudyn's fine configurations against our references
    pip install -e ".[peers]"                    # exudyn is an optional extra

Mechanisms, and the output whose error counts:
  * slider-crank over 1.6 s (the paper's torque law): rod_midpoint_deflection, levels 3 % and 1 %;
  * spin-up of Simo & Vu-Quoc over 30 s (Eq. 56 profile): tip_longitudinal_deflection (the paper's
    Fig. 5 output, and the demanding one: it is the small stretch-minus-foreshortening of the tip; the
    transverse error is printed too), levels 1 % and 0.1 %.
Error = max over the output times of |y - y_ref| / max |y_ref| (``ancf_studies.errors.relative_error``), against
our own converged reference (``record.reference``: the conventional formulation on a fine mesh), the same
for both codes. It is computed once and cached in results/reference_cache/ (gitignored;
``--refresh-references`` recomputes it). ``--agreement`` shows how close exudyn's fine configurations
come to it: that is the uncertainty of the reference as a judge of 1 % and 0.1 %.

Timing (wall clock, ``time.perf_counter``):
  * ours: ``Simulation(system, h_max=h, rho_inf=0.9)`` + ``.run(t_end, dt_out)``: the integrator set-up and
    initial accelerations, every step, the time laws (Python functions of the library), and the outputs
    at every dt_out. Building the ``System`` and its compiled model (``system.compiled``, the flat arrays the
    kernels read: the counterpart of exudyn's ``Assemble``) is not counted.
  * exudyn: ``MainSolverImplicitSecondOrder.SolveSystem`` only (``ancf_studies.peers.exudyn_cable``): the
    solver set-up and initial accelerations, every step, the user functions of the crank torque and the
    prescribed hub angle, and the sensors every dt_out. Building and ``Assemble`` are not counted.
    The user functions are exudyn *symbolic* user functions (evaluated in C++): exudyn at its fastest,
    the hardest target. For the slider-crank, the cheapest configuration of each code at each level is
    timed again with the torque law as a Python function in both codes (ours: a plain function of t with
    its cut declared, ``PythonLaw(f, breakpoints=...)``, which the library samples on the step grid;
    exudyn: a Python user function calling the same law),
    best of 5 runs interleaved with the compiled law's, each with its error.
    exudyn's compiled module without range checks (``exudynCPPfast``) is used unless ``--exudyn-module
    safe``.
  * Each configuration first runs untimed over two output intervals (imports, caches, JIT compilation),
    then once timed over the whole span. The configurations that can decide a level (they reach it and
    their first time is within 1.5x of the fastest that does) are timed ``--repeats`` times in all, in
    rounds that interleave both codes, and their median counts. The machine's load average is printed:
    other processes on the cores inflate both codes' times, not necessarily alike.

Column "it / LU": per step, the Newton iterations and the factorizations of the iteration matrix (ours),
or the Newton iterations and the Jacobian computations (exudyn, its modified Newton).
For each level: the cheapest configuration of each code that reaches it, and the ratio of the wall
times, ours / exudyn, against its target (``TARGETS``). Our configurations are the lists ``OURS`` below:
add lines there (they are not tuned to any version of our code). exudyn's are ``EXUDYN``: meshes x steps x
Newton tolerances 1e-8 (exudyn's default relative tolerance), 1e-6 and 1e-4 (relative, and the same fraction
of the mechanism's characteristic force as the absolute one): a looser tolerance is a user's choice that
saved exudyn about 20-50 % of its time here, and its effect is in the measured error like any other.
Ours vary the same way: meshes (the rod's elements and modes, and, for the slider-crank, one crank element
as in exudyn's meshes), steps, Newton tolerance (our default 1e-7, and 1e-5 to 1e-3, of the step's
displacement) and the Newton iteration's predictor (linear extrapolation of the accelerations, the default,
or the last ones).
"""
import argparse
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import ancf_model  # noqa: E402,F401  (first: the one-BLAS-thread default applies before numpy loads)
import numpy as np  # noqa: E402

from ancf_model import Simulation  # noqa: E402
from ancf_model.drives import PythonLaw, crank_torque_law  # noqa: E402
from ancf_model.mechanisms import MECHANISMS, RECORDS  # noqa: E402
from ancf_studies.errors import relative_error  # noqa: E402
from ancf_studies.peers import exudyn_cable  # noqa: E402
from ancf_studies.references import describe, reference  # noqa: E402

CACHE = ROOT / "results" / "reference_cache"

#: the error levels of each mechanism; its span, output interval and outputs (the one whose error counts, one
#: shown alongside) are its record's run defaults
LEVELS = {"slider-crank": (0.03, 0.01), "spin-up-simo": (0.01, 0.001)}


def case_of(name):
    run = RECORDS[name].run
    return dict(t_end=run.t_end, dt_out=run.dt_out, output=run.plot[0], also=run.plot[1], levels=LEVELS[name])


CASES = {name: case_of(name) for name in LEVELS}

#: the targets of the ratio ours / exudyn at each (mechanism, level, torque law); the compiled law's for the
#: spin-up (its hub angle is prescribed); and of our Python law's time over our compiled law's
TARGETS = {("slider-crank", 0.03, "compiled"): 0.2, ("slider-crank", 0.01, "compiled"): 0.1,
           ("slider-crank", 0.03, "Python"): 0.5, ("slider-crank", 0.01, "Python"): 0.3,
           ("spin-up-simo", 0.01, "compiled"): 0.05, ("spin-up-simo", 0.001, "compiled"): 0.05}
PYTHON_OVER_COMPILED = 1.5


def verdict(ratio, target):
    """The target and whether the ratio meets it, for a printed line."""
    if not np.isfinite(ratio):
        return f"(target: at most {target:g}; not measured)"
    return f"(target: at most {target:g}: {'met' if ratio <= target else 'not met'})"


@dataclass(frozen=True)
class Ours:
    """One of our configurations: the paper's model letter, elements and modes per element of the
    flexible body (the rod, the beam), generalised-alpha step h_max (``Simulation`` lands on every output
    time, so the step is the largest that divides the output interval). ``quick``: part of ``--quick``."""
    model: str
    elements: int
    modes: int
    h: float
    quick: bool = False
    crank: int = 0           # slider-crank: crank elements (0: the model's own, 1 for A-C, 3 for D, E)
    newton: float = 1e-7     # generalised-alpha newton_tol (relative to the step's displacement; 1e-7 default)
    predictor: str = "linear"  # the Newton iteration's start: "linear" (default) or "constant" accelerations

    def label(self):
        text = f"{self.model} {self.elements} el {self.modes} mode{'s' if self.modes != 1 else ''}, h_max {self.h:g}"
        if self.crank:
            text += f", crank {self.crank} el"
        if self.newton != 1e-7:
            text += f", newton {self.newton:g}"
        if self.predictor != "linear":
            text += f", {self.predictor} pred"
        return text


@dataclass(frozen=True)
class Peer:
    """One exudyn configuration: element counts, step h, Newton tolerance (relative; the absolute one is
    the same fraction of the mechanism's characteristic force), dense or sparse LU."""
    elements: tuple
    h: float
    newton: float = 1e-8
    linear_solver: str = "dense"
    quick: bool = False

    def label(self):
        mesh = " + ".join(str(n) for n in self.elements)
        return f"{mesh} el, h {self.h:.4g}, newton {self.newton:g}, {self.linear_solver}"


#: our configurations (extend freely; a model letter, the flexible body's elements and modes, the step)
OURS = {
    "slider-crank": [
        Ours("B", 2, 3, 2e-3), Ours("B", 2, 3, 1e-3, quick=True), Ours("B", 2, 3, 5e-4), Ours("B", 4, 3, 1e-3),
        Ours("C", 1, 2, 2e-3), Ours("C", 1, 2, 1e-3), Ours("C", 4, 1, 2e-3), Ours("C", 4, 1, 1e-3, quick=True),
        Ours("A", 2, 2, 1e-3), Ours("A", 4, 1, 2e-3), Ours("A", 4, 1, 1e-3),
        Ours("D", 2, 0, 2e-3, quick=True), Ours("D", 4, 0, 1e-3), Ours("D", 8, 0, 5e-4),
        Ours("E", 4, 0, 1e-3), Ours("E", 8, 0, 1e-3), Ours("E", 8, 0, 5e-4, quick=True), Ours("E", 16, 0, 5e-4),
        # the stiff crank (E = 1e9 Pa) on one element, as exudyn's meshes; larger steps; looser Newton
        Ours("D", 2, 0, 2.5e-3, crank=1), Ours("D", 2, 0, 5e-3, crank=1), Ours("D", 4, 0, 1e-3, crank=1),
        Ours("E", 4, 0, 1e-3, crank=1), Ours("E", 4, 0, 5e-4, crank=1), Ours("C", 1, 2, 2.5e-3, crank=1),
        Ours("C", 1, 2, 5e-3, crank=1), Ours("B", 2, 3, 2.5e-3, crank=1), Ours("A", 2, 2, 2.5e-3, crank=1),
        Ours("D", 2, 0, 2.5e-3, crank=1, newton=1e-5), Ours("C", 1, 2, 2.5e-3, crank=1, newton=1e-5),
        Ours("E", 4, 0, 1e-3, crank=1, newton=1e-5),
        # at 3 %: two rod elements without modes at the output interval's step (a step cannot exceed it),
        # each formulation, and looser Newton tolerances (their effect is in the error like any other's)
        Ours("D", 2, 0, 5e-3, crank=1, newton=1e-5), Ours("D", 2, 0, 5e-3, crank=1, newton=1e-4),
        Ours("D", 2, 0, 5e-3, crank=1, newton=1e-3), Ours("B", 2, 0, 5e-3, crank=1),
        Ours("B", 2, 0, 5e-3, crank=1, newton=1e-5), Ours("B", 2, 0, 5e-3, crank=1, newton=1e-4),
        Ours("B", 2, 0, 5e-3, crank=1, newton=1e-3), Ours("E", 2, 0, 5e-3, crank=1),
        Ours("E", 2, 0, 5e-3, crank=1, newton=1e-4), Ours("C", 2, 0, 5e-3, crank=1, newton=1e-4),
        # the Newton iteration started from the last accelerations (fewer iterations at this step than the
        # linear extrapolation)
        Ours("B", 2, 0, 5e-3, crank=1, newton=1e-4, predictor="constant"),
        Ours("B", 2, 0, 5e-3, crank=1, newton=1e-5, predictor="constant"),
        Ours("D", 2, 0, 5e-3, crank=1, newton=1e-4, predictor="constant"),
        Ours("E", 2, 0, 5e-3, crank=1, newton=1e-4, predictor="constant"),
    ],
    "spin-up-simo": [
        Ours("B", 2, 2, 5e-3, quick=True), Ours("B", 4, 2, 5e-3), Ours("A", 2, 2, 5e-3), Ours("A", 4, 2, 5e-3),
        Ours("C", 1, 2, 5e-3), Ours("C", 2, 2, 1e-2), Ours("C", 2, 2, 5e-3, quick=True),
        Ours("D", 3, 0, 5e-3), Ours("D", 4, 0, 5e-3), Ours("D", 5, 0, 1e-2), Ours("D", 5, 0, 5e-3, quick=True),
        Ours("E", 5, 0, 1e-2), Ours("E", 5, 0, 5e-3), Ours("E", 8, 0, 5e-3),
        Ours("D", 4, 0, 1e-2), Ours("D", 6, 0, 1e-2), Ours("C", 2, 2, 1e-2, newton=1e-5),
        Ours("D", 5, 0, 1e-2, newton=1e-5), Ours("D", 6, 0, 5e-3, newton=1e-5),
    ],
}

#: exudyn's configurations: meshes x steps x Newton tolerances (dense LU up to 8 rod elements, sparse above,
#: the faster of the two in our measurements). Each step divides the output interval: exudyn records its
#: sensors at the first step at or after each output time, while ours lands on it (our h_max = 2 ms runs at
#: 5 ms / 3 for a 5 ms output interval).
_QUICK_SC = {((1, 4), 2.5e-3, 1e-4), ((1, 4), 1e-3, 1e-4), ((2, 8), 5e-4, 1e-4), ((2, 16), 2.5e-4, 1e-4)}
_QUICK_SU = {((3,), 1e-2, 1e-4), ((4,), 1e-2, 1e-4), ((6,), 5e-3, 1e-4), ((8,), 2e-3, 1e-4)}
EXUDYN = {
    "slider-crank": [Peer(mesh, h, tol, "sparse" if mesh[1] > 8 else "dense", quick=(mesh, h, tol) in _QUICK_SC)
                     for mesh, h, tol in product([(1, 2), (1, 4), (1, 8), (2, 8), (2, 16)],
                                                 [2.5e-3, 5e-3 / 3, 1e-3, 5e-4, 2.5e-4],
                                                 [1e-8, 1e-6, 1e-4])],
    "spin-up-simo": [Peer(mesh, h, tol, "dense", quick=(mesh, h, tol) in _QUICK_SU)
                     for mesh, h, tol in product([(2,), (3,), (4,), (6,), (8,)], [1e-2, 5e-3, 2e-3],
                                                 [1e-8, 1e-6, 1e-4])],
}


@dataclass
class Row:
    code: str
    config: object
    size: str = ""
    steps: int = 0
    work: str = ""           # Newton iterations / factorizations (ours) or Jacobians (exudyn) per step
    times: list = field(default_factory=list)
    error: float = np.nan
    error_also: float = np.nan
    status: str = "ok"

    @property
    def time(self):
        return float(np.median(self.times)) if self.times else np.nan


# ---------------------------------------------------------------------------------------------- reference
def cached_reference(name, t_end, dt_out, refresh=False, log=print):
    """Our fine reference of ``name`` (``ancf_studies.references.reference``) over t_end at dt_out, cached as .npy."""
    spec = RECORDS[name].reference
    mesh = "_".join(f"{body}{n}" for body, n in spec.bodies)
    key = f"{name}_{mesh}_h{spec.h_max:g}_rho{spec.rho_inf:g}_t{t_end:g}_dt{dt_out:g}.npy"
    path = CACHE / key
    if path.exists() and not refresh:
        return np.load(path), path
    log(f"computing our reference for {name} ({spec}, t_end {t_end} s); it is cached in {path.parent} ...")
    start = time.perf_counter()
    result = reference(name, "fine", t_end=t_end, dt_out=dt_out)[0]
    CACHE.mkdir(parents=True, exist_ok=True)
    np.save(path, result)
    log(f"  done in {time.perf_counter() - start:.1f} s")
    return result, path


# ---------------------------------------------------------------------------------------------- runs
#: the slider-crank's torque law as a plain Python function, the one exudyn's Python user function calls
PYTHON_TORQUE = crank_torque_law()


def python_torque(t):
    return PYTHON_TORQUE(t)


def run_ours(name, cfg, t_end, dt_out, python_law=False):
    """Build the system and its compiled model (untimed, as exudyn's Assemble), then time Simulation(...) +
    run(...). Returns (result, wall, row fields). ``python_law``: the slider-crank's torque is the Python
    function ``python_torque``."""
    mech = MECHANISMS[name]
    extra = dict(crank_elements=cfg.crank) if cfg.crank else {}
    if python_law:          # the cut at t_off declared, as the compiled law declares it
        extra["crank_torque"] = PythonLaw(python_torque, breakpoints=PYTHON_TORQUE.breakpoints())
    system = mech(model=cfg.model, **mech.mesh_overrides(cfg.elements, cfg.modes), **extra)
    system.compiled
    start = time.perf_counter()
    sim = Simulation(system, h_max=cfg.h, rho_inf=0.9, newton_tol=cfg.newton, predictor=cfg.predictor)
    result = sim.run(t_end, dt_out)
    wall = time.perf_counter() - start
    size = f"{system.n_coordinates} abs, {system.n_reduced} red" + (f" + {system.n_constraints} mult"
                                                                   if system.n_constraints else "")
    cnt = sim.integrator.counters
    steps = max(1, cnt["steps"])
    return result, wall, dict(size=size, steps=cnt["steps"],
                              work=f"{cnt['newton_iterations'] / steps:.1f} / {cnt['factorizations'] / steps:.2f}")


def run_peer(name, cfg, t_end, dt_out, symbolic=True):
    kw = dict(h=cfg.h, t_end=t_end, dt_out=dt_out, rho_inf=0.9, symbolic=symbolic, linear_solver=cfg.linear_solver,
              newton_tolerance=cfg.newton)
    if name == "slider-crank":
        result, info = exudyn_cable.slider_crank(*cfg.elements, **kw)
    else:
        result, info = exudyn_cable.spin_up(name.split("-")[-1], cfg.elements[0], **kw)
    if not info["status"].startswith("ok"):
        raise RuntimeError(info["status"])
    steps = max(1, info["steps"])
    work = (f"{info['newton_iterations'] / steps:.1f} / {info['jacobians'] / steps:.2f}"
            if "newton_iterations" in info and "jacobians" in info else "")
    return result, info["wall_time"], dict(size=f"{info['ode2_coordinates']} + {info['algebraic_equations']} ae",
                                           steps=info["steps"], work=work)


def measure(name, code, cfg, case, ref, runner):
    t_end, dt_out = case["t_end"], case["dt_out"]
    row = Row(code, cfg)
    try:
        runner(name, cfg, 2 * dt_out, dt_out)                  # warm-up, untimed
        result, wall, extra = runner(name, cfg, t_end, dt_out)
    except Exception as exc:                                  # a failed run is listed with its reason
        row.status = f"failed: {str(exc).splitlines()[0][:90]}"
        return row
    row.times.append(wall)
    row.size, row.steps, row.work = extra["size"], extra["steps"], extra.get("work", "")
    row.error = relative_error(result, ref, case["output"])
    row.error_also = relative_error(result, ref, case["also"])
    return row


def candidates(rows, level):
    ok = [r for r in rows if r.status == "ok" and r.error <= level]
    if not ok:
        return []
    fastest = min(r.times[0] for r in ok)
    return [r for r in ok if r.times[0] <= 1.5 * fastest]


def cheapest(rows, level):
    ok = [r for r in rows if r.status == "ok" and r.error <= level]
    return min(ok, key=lambda r: r.time) if ok else None


# ---------------------------------------------------------------------------------------------- report
def pct(x):
    return "   -  " if not np.isfinite(x) else f"{100 * x:7.3f}"


def benchmark(name, quick, repeats, log):
    case = CASES[name]
    ref, path = cached_reference(name, case["t_end"], case["dt_out"], log=log)
    ours_cfgs = [c for c in OURS[name] if c.quick or not quick]
    peer_cfgs = [c for c in EXUDYN[name] if c.quick or not quick]
    log(f"\n== {name}: {case['t_end']:g} s, error of {case['output']} (and of {case['also']}), "
        f"{len(ours_cfgs)} configurations of ours, {len(peer_cfgs)} of exudyn")
    rows = {"ours": [], "exudyn": []}
    for code, cfgs, runner in (("exudyn", peer_cfgs, run_peer), ("ours", ours_cfgs, run_ours)):
        start = time.perf_counter()
        for cfg in cfgs:
            rows[code].append(measure(name, code, cfg, case, ref, runner))
        log(f"  {code}: {len(cfgs)} configurations in {time.perf_counter() - start:.0f} s")
    # repeat the configurations that can decide a level, in rounds that take every one of them once, both codes
    # interleaved, so that a change of the machine's load affects both alike
    runner = {"ours": run_ours, "exudyn": run_peer}
    todo = {id(r): (code, r) for code in rows for level in case["levels"] for r in candidates(rows[code], level)}
    for _ in range(repeats - 1):
        for code, r in todo.values():
            r.times.append(runner[code](name, r.config, case["t_end"], case["dt_out"])[1])

    print(f"\n{name}: {case['t_end']:g} s, output every {case['dt_out']:g} s; error of {case['output']} "
          f"(max over the run of |y - y_ref| / max|y_ref|), and of {case['also']}")
    print(f"reference: ours, {describe(name, RECORDS[name].reference)} ({path.relative_to(ROOT)})")
    print(f"{'code':6} {'configuration':46} {'size':26} {'steps':>6} {'it / LU':>11} {'wall [s]':>9} {'runs':>4} "
          f"{'error [%]':>9} {'also [%]':>9}  status")
    for code in ("exudyn", "ours"):
        for r in sorted(rows[code], key=lambda r: (r.time if np.isfinite(r.time) else 1e9)):
            print(f"{code:6} {r.config.label():46} {r.size:26} {r.steps:6d} {r.work:>11} {r.time:9.4f} "
                  f"{len(r.times):4d} {pct(r.error):>9} {pct(r.error_also):>9}  {r.status}")
    summary = []
    for level in case["levels"]:
        best = {code: cheapest(rows[code], level) for code in rows}
        print(f"\nerror <= {100 * level:g} % of {case['output']}:")
        for code in ("exudyn", "ours"):
            b = best[code]
            print(f"  {code:6} " + ("no configuration reaches it" if b is None else
                                   f"{b.config.label():46} {b.time:8.4f} s  (error {100 * b.error:.3f} %)"))
        ratio = (best["ours"].time / best["exudyn"].time if best["ours"] is not None and best["exudyn"] is not None
                 else np.nan)
        target = TARGETS[(name, level, "compiled")]
        print(f"  ratio of wall times ours / exudyn: {ratio:.2f}   {verdict(ratio, target)}")
        summary.append((name, level, best, ratio))
        if name == "slider-crank" and best["ours"] is not None and best["exudyn"] is not None:
            user_function_rows(name, level, best, case, ref)
    return summary


def user_function_rows(name, level, best, case, ref, repeats=5):
    """The cheapest configuration of each code again, the torque law compiled (ours: the library's law;
    exudyn: a symbolic user function) and a Python function (ours: ``python_torque`` with the law's cut
    declared; exudyn: a Python user function calling the same law): best of ``repeats`` runs, the four interleaved; the error of each."""
    t_end, dt_out = case["t_end"], case["dt_out"]
    runs = {("ours", "compiled"): lambda: run_ours(name, best["ours"].config, t_end, dt_out),
            ("ours", "Python"): lambda: run_ours(name, best["ours"].config, t_end, dt_out, python_law=True),
            ("exudyn", "compiled"): lambda: run_peer(name, best["exudyn"].config, t_end, dt_out, symbolic=True),
            ("exudyn", "Python"): lambda: run_peer(name, best["exudyn"].config, t_end, dt_out, symbolic=False)}
    times, errors = {key: [] for key in runs}, {}
    for key, run in runs.items():              # warm-up (a first Python law compiles its callback)
        errors[key] = relative_error(run()[0], ref, case["output"])
    for _ in range(repeats):
        for key, run in runs.items():
            times[key].append(run()[1])
    print(f"  the torque law compiled and as a Python function, best of {repeats} interleaved runs:")
    for key in runs:
        print(f"    {key[0]:6} {key[1]:8} law  {min(times[key]):8.4f} s  (error {100 * errors[key]:.3f} %)")
    for law in ("compiled", "Python"):
        ratio = min(times[("ours", law)]) / min(times[("exudyn", law)])
        print(f"    ratio ours / exudyn, {law} law: {ratio:.2f}   {verdict(ratio, TARGETS[(name, level, law)])}")
        USER_FUNCTION_SUMMARY.append((name, level, law, min(times[("ours", law)]), min(times[("exudyn", law)]),
                                      ratio))
    slower = min(times[("ours", "Python")]) / min(times[("ours", "compiled")])
    print(f"    ours, Python law / compiled law: {slower:.2f}   {verdict(slower, PYTHON_OVER_COMPILED)}")


USER_FUNCTION_SUMMARY = []


# ---------------------------------------------------------------------------------------------- agreement
def agreement(refresh, log):
    """exudyn's fine configurations against our cached references; exudyn's own convergence (half the
    elements, twice the step) alongside, and the effect of stopping the Newton iteration at the tolerance
    (full Newton, which converges quadratically, against the modified Newton of the runs)."""
    cases = [
        ("slider-crank", ("rod_midpoint_deflection", "crank_angle"),
         lambda n, h, **k: exudyn_cable.slider_crank(2 if n <= 16 else 3, n, h=h, t_end=RECORDS["slider-crank"].run.t_end,
                                                     dt_out=RECORDS["slider-crank"].run.dt_out, linear_solver="sparse",
                                                     **k), [(16, 5e-5), (32, 6.25e-5)]),
        ("spin-up-simo", ("tip_longitudinal_deflection", "tip_transverse_deflection", "hub_drive_torque"),
         lambda n, h, **k: exudyn_cable.spin_up("simo", n, h=h, **k), [(16, 1e-3)]),
        ("spin-up-wu", ("tip_transverse_deflection", "tip_longitudinal_deflection", "hub_drive_torque"),
         lambda n, h, **k: exudyn_cable.spin_up("wu", n, h=h, **k), [(16, 1e-3)]),
        ("cantilever", ("tip_deflection", "tip_x"),
         lambda n, h, **k: exudyn_cable.cantilever(n, h=h, linear_solver="sparse", **k), [(80, 5e-3)]),
    ]
    print("exudyn's fine configurations against our references: max over the run of |y - y_ref| / max|y_ref|"
          " [%] (slider-crank: whole run / t <= 0.7 s)")
    for name, outputs, build, fines in cases:
        record = RECORDS[name]
        ref, path = cached_reference(name, record.run.t_end, record.run.dt_out, refresh, log)
        print(f"\n{name}: reference ours {describe(name, record.reference)}")
        for n, h in fines:
            variants = {"fine": build(n, h), "half the elements": build(n // 2, h), "twice the step": build(n, 2 * h)}
            for label, (res, info) in variants.items():
                errs = []
                for out in outputs:
                    e = relative_error(res, ref, out)
                    if record.smooth_until is not None:
                        errs.append(f"{out} {100 * e:.4f} / "
                                    f"{100 * relative_error(res, ref, out, record.smooth_until):.5f}")
                    else:
                        errs.append(f"{out} {100 * e:.4f}")
                mesh = n // 2 if label == "half the elements" else n
                step = 2 * h if label == "twice the step" else h
                print(f"  exudyn {mesh:3d} el, h {step:g} ({label}, {info['wall_time']:.2f} s): " + ", ".join(errs))
            res, info = variants["fine"]
            full, finfo = build(n, h, modified_newton=False)
            print(f"  full Newton instead of modified Newton ({finfo['status']}, {finfo['wall_time']:.2f} s) changes "
                  f"{outputs[0]} by {100 * relative_error(full, res, outputs[0]):.1e} % of its peak")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer configurations, one timing each")
    ap.add_argument("--repeats", type=int, default=None,
                    help="timings of the deciding configurations (default 3; --quick: 1)")
    ap.add_argument("--mechanism", choices=list(CASES) + ["all"], default="all")
    ap.add_argument("--exudyn-module", choices=("fast", "safe"), default="fast",
                    help="exudyn's compiled module: without range checks (fast, default) or with")
    ap.add_argument("--agreement", action="store_true",
                    help="only the agreement of exudyn's fine configurations with our references")
    ap.add_argument("--refresh-references", action="store_true", help="recompute the cached references")
    args = ap.parse_args(argv)
    repeats = args.repeats or (1 if args.quick else 3)
    try:
        exu = exudyn_cable.load_exudyn(fast=args.exudyn_module == "fast")
    except exudyn_cable.ExudynUnavailable as exc:
        sys.exit(f"benchmarks/peer.py: {exc}")
    log = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731
    print(f"exudyn {exu.__version__} ({getattr(exu, '_compiledModuleName', '?')}), numpy {np.__version__}, "
          f"Python {platform.python_version()}, {os.cpu_count()} cores, {platform.processor() or platform.machine()}")
    if not args.agreement:
        print("wall times: ours = Simulation(...) + run(...); exudyn = SolveSystem(...) with symbolic user functions "
              "(C++); neither counts building the model")
    start, load = time.perf_counter(), os.getloadavg()
    if args.agreement:
        agreement(args.refresh_references, log)
    else:
        names = list(CASES) if args.mechanism == "all" else [args.mechanism]
        if args.refresh_references:
            for name in names:
                cached_reference(name, CASES[name]["t_end"], CASES[name]["dt_out"], True, log)
        summary = []
        for name in names:
            summary += benchmark(name, args.quick, repeats, log)
        print("\nsummary: ratio of wall times ours / exudyn, the cheapest configuration of each that reaches the level")
        for name, level, best, ratio in summary:
            times = "  ".join(f"{code} {best[code].time:.4f} s" if best[code] is not None else f"{code} -"
                              for code in ("ours", "exudyn"))
            print(f"  {name:13} {100 * level:5g} %   {times:40}  ratio {ratio:6.2f}  "
                  f"{verdict(ratio, TARGETS[(name, level, 'compiled')])}")
        for name, level, law, ours, exu, ratio in USER_FUNCTION_SUMMARY:
            print(f"  {name:13} {100 * level:5g} %   ours {ours:.4f} s  exudyn {exu:.4f} s, {law} law, best of 5"
                  f"  ratio {ratio:6.2f}  {verdict(ratio, TARGETS[(name, level, law)])}")
    print(f"\n(benchmarks/peer.py ran {time.perf_counter() - start:.0f} s; load average at the start "
          f"{load[0]:.2f}, at the end {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores)")


if __name__ == "__main__":
    from page import benchmark_page  # noqa: E402

    with benchmark_page("peer", __doc__):
        main()
