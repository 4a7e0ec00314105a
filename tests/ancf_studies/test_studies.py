"""The work-precision study: a reduced study end to end, the reference-convergence helper,
the error measures, the Pareto front, the FMU runs (held against interpolated inputs), the command line,
and the same rows from a dask LocalCluster as from a serial run."""
import csv
import math
from functools import partial

import numpy as np
import pytest

import cli_support
from ancf_model.results import structured
from ancf_studies.errors import final_error, relative_error, steady_mean_change
from ancf_studies.references import convergence
from ancf_studies.runs import run
from ancf_studies.work_precision import COLUMNS, cheapest, ours, pareto_front, read_rows, run_study
from ancf_studies.work_precision.configs import quick_sweep
from ancf_studies.work_precision.study import exudyn_installed
from ancf_studies.work_precision.tasks import execute

#: the CSV columns the model selection reads
REQUIRED = ("mechanism, model, formulation, elements, modes, crank_elements, method, h_max, rho_inf, tol, newton_tol, "
            "fmu_step, input_mode, coordinates, reduced, steps, jacobians, cpu_time, error, error_final, output, "
            "status, reason").split(", ")


def quick_configs(with_peer=True):
    """The quick cantilever sweep without FMU, plus one run that must be aborted by its CPU budget."""
    configs = quick_sweep("cantilever", with_fmu=False, with_peer=with_peer)
    configs.append(ours("cantilever", "E", method="DOP853", tol=1e-8, cpu_budget=1e-3, t_end=1.0, dt_out=0.05))
    return configs


# ---------------------------------------------------------------------------------------------- error measures
def test_error_measures_on_known_signals():
    t = np.linspace(0.0, 1.0, 101)
    ref = structured(("t", "y"), np.column_stack([t, 2.0 * np.sin(2 * np.pi * t)]))
    shifted = structured(("t", "y"), np.column_stack([t, 2.0 * np.sin(2 * np.pi * t) + 0.02 * t]))
    assert relative_error(shifted, ref, "y") == pytest.approx(0.01)          # 0.02 at t = 1 over a peak of 2
    assert final_error(shifted, ref, "y") == pytest.approx(0.01)
    assert relative_error(shifted, ref, "y", t_max=0.5) == pytest.approx(0.005)
    # a run that stopped early has a max error over what it ran, but no final error
    assert math.isnan(final_error(shifted[:50], ref, "y")) and relative_error(shifted[:50], ref, "y") < 0.005
    assert math.isnan(relative_error(None, ref, "y"))
    steady = structured(("t", "y"), np.column_stack([t, 1.0 + 0.0 * t]))
    assert steady_mean_change(structured(("t", "y"), np.column_stack([t, 1.001 + 0.0 * t])), steady, "y", 0.5) \
        == pytest.approx(1e-3)


def test_pareto_front_is_the_set_of_non_dominated_runs():
    rng = np.random.default_rng(1)
    rows = [dict(status="ok", cpu_time=float(a), error=float(b)) for a, b in rng.uniform(0.1, 1.0, (60, 2))]
    rows.append(dict(status="failed", cpu_time=0.01, error=math.nan))
    front = pareto_front(rows)
    ok = [r for r in rows if r["status"] == "ok"]
    dominated = lambda r: any(o["cpu_time"] < r["cpu_time"] and o["error"] < r["error"] for o in ok)
    assert front and all(not dominated(r) for r in front)
    assert all(dominated(r) for r in ok if r not in front)
    best = cheapest(rows, 0.5)
    assert best["error"] <= 0.5 and all(r["cpu_time"] >= best["cpu_time"] for r in ok if r["error"] <= 0.5)
    assert cheapest(rows, 1e-9) is None


# ---------------------------------------------------------------------------------------------- references
def _cantilever_runs(elements, h):
    """The cantilever's conventional model over 1 s: the run, twice the elements, half the step."""
    kw = dict(t_end=1.0, dt_out=0.05, modes=0)
    base = run("cantilever", "E", elements=elements, h_max=h, **kw)[0]
    mesh = run("cantilever", "E", elements=2 * elements, h_max=h, **kw)[0]
    time_ = run("cantilever", "E", elements=elements, h_max=h / 2, **kw)[0]
    info = lambda: dict(description=f"E {elements} el h {h}", cpu_time=0.0)
    return {"reference": (base, info()), "mesh": (mesh, info()), "time": (time_, info())}


def test_reference_convergence_reports_the_changes_of_refinement():
    coarse = convergence("cantilever", runs=_cantilever_runs(2, 0.05))
    fine = convergence("cantilever", runs=_cantilever_runs(8, 0.0125))
    runs = _cantilever_runs(2, 0.05)
    for output in ("tip_deflection", "tip_axial_displacement"):
        ref = runs["reference"][0][output]
        for kind in ("mesh", "time"):
            d = np.abs(runs[kind][0][output] - ref)
            assert coarse.changes[output][kind]["max"] == pytest.approx(d.max() / np.abs(ref).max(), rel=1e-12)
            assert coarse.changes[output][kind]["final"] == pytest.approx(d[-1] / np.abs(ref).max(), rel=1e-12)
            # refining the base makes what a further refinement changes smaller (the runs converge)
            assert fine.changes[output][kind]["max"] < coarse.changes[output][kind]["max"]
    # 2 elements at 50 ms are far from the 1e-4 target; the verdict says so
    assert not coarse.converged() and coarse.worst() > 1e-4
    assert fine.worst() < coarse.worst()


# ---------------------------------------------------------------------------------------------- the study
@pytest.fixture(scope="module")
def quick_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    rows, summary = run_study("cantilever", configs=quick_configs(with_peer=exudyn_installed()), quick=True, out_dir=str(out),
                              scheduler="serial")
    return out, rows, summary


def test_reduced_study_writes_csv_and_chart_with_a_pareto_front(quick_study):
    out, rows, summary = quick_study
    csv_path, png_path = out / "cantilever.csv", out / "cantilever.png"
    with open(csv_path, newline="") as f:
        header = next(csv.reader(f))
    assert set(REQUIRED) <= set(header) and tuple(header) == COLUMNS
    back = read_rows(csv_path)
    assert len(back) == len(rows) == len(quick_configs(with_peer=exudyn_installed()))
    assert png_path.stat().st_size > 20_000 and (out / "cantilever.md").stat().st_size > 500
    front = [r for r in back if r["pareto"] and r["group"] == "ours"]
    assert front, "the Pareto set of our runs is empty"
    # the paper's coordinate counts: cantilever Model A 64 (10 el, 1 mode), Model E 124 (30 el)
    counts = {(r["model"], r["elements"], r["modes"]): r["coordinates"] for r in back if r["code"] == "ours"}
    assert counts[("A", 10, 1)] == 64 and counts[("E", 30, 0)] == 124
    for r in back:
        if r["status"] == "ok":
            assert r["cpu_time"] > 0 and r["steps"] > 0 and 0 <= r["error"] < 1 and math.isfinite(r["error_final"])
            assert r["output"] == "tip_deflection" and r["second_output"] == "tip_axial_displacement"


def test_failed_runs_are_rows_with_their_reason(quick_study):
    _, rows, _ = quick_study
    aborted = [r for r in rows if r["method"] == "DOP853" and r["cpu_budget"] == 1e-3]
    assert len(aborted) == 1 and aborted[0]["status"] == "aborted"
    assert "CPU budget" in aborted[0]["reason"] and math.isnan(aborted[0]["error"])


@pytest.mark.skipif(not exudyn_installed(), reason="exudyn is not installed (pip install -e \".[peers]\"): no peer rows")
def test_peer_rows_on_the_same_chart(quick_study):
    _, rows, summary = quick_study
    peer = [r for r in rows if r["code"] == "exudyn"]
    assert peer and all(r["status"] == "ok" for r in peer)
    # exudyn's cable converges to our reference: its finer mesh is closer
    by_mesh = {r["elements"]: r["error"] for r in peer}
    assert by_mesh[10] < by_mesh[5]
    assert all(r["software"].startswith("exudyn ") for r in peer)      # version and compiled module recorded
    assert summary["fronts"]["exudyn (symbolic user functions)"]


def test_the_study_runs_without_exudyn_and_says_so(tmp_path, monkeypatch):
    from ancf_studies.work_precision import study
    monkeypatch.setattr(study, "exudyn_installed", lambda: False)
    rows, summary = run_study("cantilever", quick=True, out_dir=str(tmp_path), scheduler="serial", with_fmu=False,
                              models="E", write=False)
    assert rows and all(r["code"] == "ours" for r in rows)
    assert any("exudyn is not installed" in note for note in summary["notes"])


# ---------------------------------------------------------------------------------------------- FMU runs
def test_fmu_rows_interpolated_input_beats_held_input():
    """SliderCrank at a 20 ms communication step over 0.4 s (the smooth torque rise), against the library's
    run of the same model with the continuous torque law: the held torque lags it by half a step on
    average (first order), the interpolated one follows it to second order. (The FMUs the study builds,
    cached per source version.)"""
    from ancf_studies.work_precision.fmu import FmuUnavailable, built_fmus
    try:
        paths = {k: str(v) for k, v in built_fmus().items()}
    except FmuUnavailable as exc:
        pytest.skip(str(exc))
    cfg = lambda mode: ours("slider-crank", "B", fmu_step=0.02, input_mode=mode, t_end=0.4, dt_out=0.02)
    library = run("slider-crank", "B", t_end=0.4, dt_out=0.02, h_max=1e-3)[0]
    errors = {}
    for mode in ("held", "interpolated"):
        rec = execute(cfg(mode), paths)
        assert rec["status"] == "ok", rec["reason"]
        assert rec["cpu_time"] > 0 and rec["coordinates"] == 32                    # the paper's count for B
        assert np.allclose(rec["result"]["t"], library["t"])
        errors[mode] = relative_error(rec["result"], library, "crank_angle")
    assert errors["interpolated"] < errors["held"] / 10


def test_fmu_rows_say_why_when_the_fmus_are_missing():
    rec = execute(ours("slider-crank", "B", fmu_step=0.01, input_mode="held", t_end=0.02, dt_out=0.01),
                  "no C compiler (cc, gcc, clang): our FMI binary cannot be built")
    assert rec["status"] == "unavailable" and "C compiler" in rec["reason"] and rec["result"] is None


# ---------------------------------------------------------------------------------------------- scale
def test_dask_local_cluster_gives_the_rows_of_a_serial_run():
    pytest.importorskip("distributed", reason="dask.distributed is not installed (pip install -e \".[scale]\")")
    configs = [c for c in quick_configs(with_peer=exudyn_installed()) if c.method == "generalized_alpha"][::2]
    kw = dict(configs=configs, quick=True, write=False, with_convergence=False)
    serial, _ = run_study("cantilever", scheduler="serial", **kw)
    dask, summary = run_study("cantilever", scheduler="dask", workers=2, **kw)
    assert "LocalCluster" in summary["where"]
    timing = {"cpu_time", "cpu_times", "wall_time", "pareto"}
    same = lambda x: "nan" if isinstance(x, float) and math.isnan(x) else x
    for a, b in zip(serial, dask):
        assert b["status"] == "ok" and b["cpu_time"] > 0
        if a["software"] != b["software"]:
            # exudyn's module is fixed at its first import in a process: in this (test) process another test
            # may have loaded the one with range checks, the workers load the fast one; same results to
            # round-off, not bit for bit
            assert a["code"] == "exudyn" and a["error"] == pytest.approx(b["error"], rel=1e-6)
            continue
        assert {k: same(v) for k, v in a.items() if k not in timing} == \
            {k: same(v) for k, v in b.items() if k not in timing}


# ---------------------------------------------------------------------------------------------- command line
cli = partial(cli_support.cli, "ancf_studies", timeout=300)


def test_study_command_writes_the_files(tmp_path):
    p = cli("study", "cantilever", "--quick", "--scheduler", "serial", "--no-fmu", "--no-peer", "--models", "E",
            "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    rows = read_rows(tmp_path / "cantilever.csv")
    assert rows and {r["model"] for r in rows} == {"E"}
    assert "error <= 3 %" in p.stdout and "wrote" in p.stdout
    assert (tmp_path / "cantilever.png").exists()


@pytest.mark.parametrize("args,expect", [
    (["study", "pendulum"], ["slider-crank", "spin-up-simo", "all"]),
    (["study", "cantilever", "--scheduler", "mpi"], ["scheduler", "processes", "serial", "dask", "tcp://"]),
    (["study", "cantilever", "--workers", "0"], ["--workers", "integer >= 1"]),
    (["study", "cantilever", "--repeats", "x"], ["--repeats", "integer >= 1"]),
    (["study", "cantilever", "--models", "XZ"], ["--models", "ABCDE"]),
    (["study", "cantilever", "--cpu-budget", "-1"], ["--cpu-budget", "> 0"]),
])
def test_study_command_rejects_bad_input_in_one_line(args, expect, capsys):
    from ancf_studies.__main__ import main
    try:
        code = main(args)
    except SystemExit as exc:                 # argparse's errors
        code = exc.code
    assert code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "error" in lines[0]
    for word in expect:
        assert word in lines[0]
