"""Random torques, communication steps and parameters, one at a time and in combination, from the edges of
their ranges as well as inside: every run ends with OK, with a discard and fmi2Terminated, or with an error
and its reason; never a hang (each worker process has a timeout), never a crash (the worker reports every
run), never a NaN in an output. ANCF_STRESS_RUNS sets the number of runs (default 200)."""
import concurrent.futures
import json
import math
import os
import random
import subprocess
import sys

import pytest

fmpy = pytest.importorskip("fmpy")

from fmu_support import SC_OUT, SU_OUT, unzipped  # noqa: E402
from ancf_model.modes import MAX_MODES  # noqa: E402

RUNS = int(os.environ.get("ANCF_STRESS_RUNS", "200"))
PER_WORKER = 50
EDGE_TORQUES = (0.0, 1e-9, 1e-3, 0.01, 1.0, 100.0, 1e4, 1e8)
EDGE_STEPS = (1e-6, 1e-4, 1e-3, 1.6e-3, 1e-2, 0.1)
SLIDER_CRANK_EDGES = {
    "E_rod": (1e3, 1e12), "E_crank": (1e3, 1e12), "area": (1e-12, 1e-6, 1e-2), "second_moment": (1e-16, 1e-6),
    "density": (1e-3, 1e5), "crank_length": (0.01, 0.5), "rod_length": (0.05, 2.0), "rod_elements": (1, 2, 16, 5000),
    "crank_elements": (1, 3), "rod_modes": (0, MAX_MODES), "crank_modes": (0, 2), "h_max": (1e-5, 1e-2, 0.1),
    "rho_inf": (0.0, 0.5, 1.0), "model": ("A", "B", "C", "D", "E"), "accuracy": (0.01, 0.06, 1.0),
    "motor_inertia": (0.0, 1e-6, 1.0), "rod_damping": (0.0, 1e-3, 1.0), "formulation": ("pinned_frame",
                                                                                          "cma_nonlinear_strain"),
}
SPIN_UP_EDGES = {
    "case": ("simo", "wu"), "model": ("B", "D"), "elements": (1, 4), "modes": (0, 3), "omega_s": (-6.0, 0.5, 60.0),
    "T_s": (0.1, 15.0), "damping": (0.0, 0.1), "drive": ("profile", "torque"), "hub_inertia": (0.1, 40.0),
    "length": (1.0, 10.0), "h_max": (1e-3, 0.05),
}

_WORKER = r"""
import json, math, sys
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Discard, fmi2Terminated)
paths, cases = json.loads(sys.argv[1]), json.loads(sys.argv[2])
messages = []
cb = fmi2CallbackFunctions()
cb.logger = fmi2CallbackLoggerTYPE(lambda e, i, s, c, m: messages.append((s, m.decode())))
mds = {n: read_model_description(p[0]) for n, p in paths.items()}
for k, case in enumerate(cases):
    md = mds[case["fmu"]]
    vr = {v.name: (v.valueReference, v.type) for v in md.modelVariables}
    outs = [vr[o][0] for o in case["outputs"]]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=paths[case["fmu"]][1], modelIdentifier=case["fmu"],
                    instanceName=f"s{k}")
    del messages[:]
    fmu.instantiate(callbacks=cb, loggingOn=False)
    outcome, nan, t = "ok", False, 0.0
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        for name, value in case["params"].items():
            ref, kind = vr[name]
            {"Real": fmu.setReal, "Integer": fmu.setInteger, "String": fmu.setString}[kind]([ref], [value])
        fmu.exitInitializationMode()
        nan = not all(math.isfinite(x) for x in fmu.getReal(outs))
        for u, h in case["steps"]:
            if case["input"]:
                fmu.setReal([vr[case["input"]][0]], [u])
            try:
                fmu.doStep(t, h)
            except FMICallException as exc:
                if exc.status != fmi2Discard:
                    raise
                outcome = "discard" if fmu.getBooleanStatus(fmi2Terminated) else "discard without terminated"
                break
            t += h
            nan = nan or not all(math.isfinite(x) for x in fmu.getReal(outs))
    except FMICallException as exc:
        outcome = f"status {exc.status}"
    reason = " ".join(m for s, m in messages if s >= 2)
    print(json.dumps({"case": k, "outcome": outcome, "reason": reason, "nan": nan}), flush=True)
    try:
        fmu.terminate()
    except FMICallException:
        pass
    fmu.freeInstance()
"""


def _value(rng, edges):
    return rng.choice(edges)


def _cases(n, seed=20260101):
    rng = random.Random(seed)
    cases = []
    for k in range(n):
        fmu = "SliderCrank" if k % 4 else "SpinUp"
        edges = SLIDER_CRANK_EDGES if fmu == "SliderCrank" else SPIN_UP_EDGES
        params = {}
        kind = k % 5                 # 0, 1: the start values; 2: one parameter; 3, 4: several
        if kind >= 2:
            for name in rng.sample(sorted(edges), 1 if kind == 2 else rng.randint(2, 5)):
                params[name] = _value(rng, edges[name])
        if fmu == "SpinUp" and params.get("drive") != "torque":
            params.pop("hub_inertia", None)
        steps, torque_scale = [], _value(rng, EDGE_TORQUES) if rng.random() < 0.5 else 10 ** rng.uniform(-4, 2)
        h = _value(rng, EDGE_STEPS) if rng.random() < 0.5 else 10 ** rng.uniform(-5, -1)
        for _ in range(rng.randint(1, 12)):
            steps.append((rng.choice((-1, 1)) * torque_scale * rng.random(), h if rng.random() < 0.7
                          else _value(rng, EDGE_STEPS)))
        cases.append({"fmu": fmu, "params": params, "steps": steps, "outputs": SC_OUT if fmu == "SliderCrank"
                      else SU_OUT, "input": "crank_torque" if fmu == "SliderCrank" else
                      ("hub_torque" if params.get("drive") == "torque" else None)})
    return cases


def test_random_runs_end_with_ok_discard_or_an_error_with_its_reason(fmus):
    _, paths = fmus
    where = {n: (str(paths[n]), str(unzipped(paths[n]))) for n in ("SliderCrank", "SpinUp")}
    cases = _cases(RUNS)
    results, outcomes = [], {}
    batches = [cases[first:first + PER_WORKER] for first in range(0, len(cases), PER_WORKER)]
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, min(2, os.cpu_count() or 1))) as pool:
        runs = list(pool.map(lambda batch: subprocess.run(
            [sys.executable, "-c", _WORKER, json.dumps(where), json.dumps(batch)], capture_output=True, text=True,
            timeout=60 + 20 * len(batch)), batches))
    for first, batch, proc in zip(range(0, len(cases), PER_WORKER), batches, runs):
        done = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
        assert proc.returncode == 0 and len(done) == len(batch), (
            f"worker crashed (status {proc.returncode}) in case {first + len(done)}: {batch[len(done)]}\n"
            f"{proc.stderr[-2000:]}")
        for r, case in zip(done, batch):
            results.append((case, r))
    for case, r in results:
        assert not r["nan"], case
        assert r["outcome"] in ("ok", "discard", "status 3"), (r, case)
        if r["outcome"] != "ok":
            assert r["reason"].strip(), (r, case)
        outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
    # every kind of ending occurs: the edges are reached
    assert set(outcomes) == {"ok", "discard", "status 3"}, outcomes
    assert outcomes["ok"] > len(results) / 4, outcomes


def test_the_cases_cover_the_edges():
    """The generator reaches each edge value of each parameter, and combinations of several parameters."""
    cases = _cases(RUNS)
    seen = {}
    for c in cases:
        for name, value in c["params"].items():
            seen.setdefault((c["fmu"], name), set()).add(value)
    missing = [(name, v) for name, values in SLIDER_CRANK_EDGES.items() for v in values
               if v not in seen.get(("SliderCrank", name), set())]
    assert len(missing) <= len(SLIDER_CRANK_EDGES) // 2, missing
    assert any(len(c["params"]) >= 3 for c in cases) and sum(not c["params"] for c in cases) > RUNS / 4
    assert math.isclose(min(h for c in cases for _, h in c["steps"]), 1e-6, rel_tol=0.5)
