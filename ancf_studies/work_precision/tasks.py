"""What a worker does with one configuration: build it, run it, and time its own run.

``execute(cfg)`` never raises: a failure is a record with ``status`` ("failed", "aborted", "unavailable")
and ``reason``. The CPU time is measured here, in the worker, with ``time.thread_time`` (the CPU time of
the thread that runs the configuration: neither the other threads of a dask worker nor other processes
count). What it covers:
  * ours, library: ``Simulation(system, ...)`` (integrator set-up, initial accelerations) and
    ``Simulation.run(t_end, dt_out)`` (every step, the time laws, the outputs at every dt_out). Building the
    ``System`` is not counted.
  * ours, FMU: the master's loop (set input [and its derivative], fmi2DoStep, get outputs) through fmpy's
    FMU2Slave; instantiation and initialisation are not counted.
  * exudyn: ``SolveSystem`` only (``peers.exudyn_cable``): solver set-up, every step, the user functions
    (symbolic: evaluated in C++; Python: a call into Python per evaluation), the sensors. Building the
    model and ``Assemble`` are not counted.
Before the first timed run of a kind (mechanism, formulation, method, interface) in a process, an untimed
run over two output intervals loads the compiled kernels from the cache, so that no timed run pays for it.
"""
import math
import sys
import time
from dataclasses import replace

import numpy as np

from ancf_model.mechanisms import RECORDS
from ancf_model.simulation import Simulation
from ..runs import Aborted, build

_WARMED = set()
CLOCK = time.thread_time


def _record(cfg, **values):
    rec = dict(status="ok", reason="", cpu_time=np.nan, wall_time=np.nan, steps=0, jacobians=0, newton_iterations=0,
               rejected=0, coordinates=0, reduced=0, multipliers=0, result=None, software=_software(cfg))
    rec.update(values)
    return rec


def _software(cfg):
    """What ran: the library's source hash (ours; the FMU bundles the same source), or exudyn's version
    and compiled module."""
    if cfg.code == "exudyn":
        exu = sys.modules.get("exudyn")
        return "exudyn (not loaded)" if exu is None else \
            f"exudyn {exu.__version__} {getattr(exu, '_compiledModuleName', '?')}"
    from ancf_model.compiled.jit import SOURCE_HASH
    return f"ancf_model {SOURCE_HASH}"


def _build(cfg):
    extra = {}
    if cfg.crank_elements:
        extra["crank_elements"] = cfg.crank_elements
    return build(cfg.mechanism, cfg.model, cfg.elements, cfg.modes, **extra)


def _simulate(cfg, system, clock=CLOCK):
    """(result, sim, cpu): the timed part of a library run; raises Aborted / RuntimeError."""
    options = dict(newton_tol=cfg.newton_tol) if cfg.method == "generalized_alpha" else {}
    start = clock()
    sim = Simulation(system, method=cfg.method, rho_inf=0.9 if math.isnan(cfg.rho_inf) else cfg.rho_inf,
                     h_max=cfg.h_max, tol=1e-6 if math.isnan(cfg.tol) else cfg.tol, **options)
    progress = None
    if not math.isnan(cfg.cpu_budget):
        def progress(fraction):
            if clock() - start > cfg.cpu_budget:
                raise Aborted(f"CPU budget of {cfg.cpu_budget:g} s exceeded at {100 * fraction:.0f} % of the run "
                              f"(t = {fraction * cfg.t_end:.4g} s)")
    result = sim.run(cfg.t_end, dt_out=cfg.dt_out, progress=progress)
    return result, sim, clock() - start


def _counts(sim):
    c = sim.integrator.counters
    jac = c.get("jacobians", c["factorizations"]) if sim.method != "generalized_alpha" else c["factorizations"]
    return dict(steps=c["steps"], jacobians=jac, newton_iterations=c["newton_iterations"], rejected=c["rejected"])


def run_library(cfg):
    try:
        system = _build(cfg)
    except ValueError as exc:
        return _record(cfg, status="failed", reason=f"cannot build: {exc}")
    sizes = dict(coordinates=system.n_coordinates, reduced=system.n_reduced, multipliers=system.n_constraints)
    kind = (cfg.mechanism, cfg.formulation, cfg.method, "library")
    if kind not in _WARMED:
        try:
            _simulate(replace(cfg, t_end=2 * cfg.dt_out, cpu_budget=math.nan), _build(cfg))
        except RuntimeError:
            pass                                  # it fails again below, timed, with its reason
        _WARMED.add(kind)
    wall = time.perf_counter()
    sim = None
    try:
        result, sim, cpu = _simulate(cfg, system)
    except Aborted as exc:
        return _record(cfg, status="aborted", reason=str(exc), cpu_time=cfg.cpu_budget, **sizes)
    except RuntimeError as exc:
        return _record(cfg, status="failed", reason=str(exc).replace("simulation failed: ", ""), **sizes)
    return _record(cfg, result=result, cpu_time=cpu, wall_time=time.perf_counter() - wall, **sizes, **_counts(sim))


def run_fmu(cfg, fmu_paths):
    from . import fmu
    if isinstance(fmu_paths, str):             # the reason the FMUs are not available
        return _record(cfg, status="unavailable", reason=fmu_paths)
    path = fmu_paths[RECORDS[cfg.mechanism].fmu.name]
    kind = (cfg.mechanism, cfg.model, "fmu")
    try:
        if kind not in _WARMED:
            fmu.warm(path, cfg)
            _WARMED.add(kind)
        start = time.perf_counter()
        result, info = fmu.run_fmu(cfg, path, CLOCK)
        wall = time.perf_counter() - start
    except Exception as exc:  # noqa: BLE001 - an FMU error is a row with its reason
        return _record(cfg, status="failed", reason=f"{type(exc).__name__}: {exc}")
    system = _build(cfg)                        # the coordinate counts of the FMU's model (not timed)
    return _record(cfg, result=result if info["status"] == "ok" else None, status=info["status"],
                   reason=info["reason"], cpu_time=info["cpu_time"], wall_time=wall,
                   steps=info["steps"], coordinates=system.n_coordinates, reduced=system.n_reduced,
                   multipliers=system.n_constraints)


def run_peer(cfg):
    from ..peers import exudyn_cable
    try:
        exudyn_cable.load_exudyn(fast=True)
    except exudyn_cable.ExudynUnavailable as exc:
        return _record(cfg, status="unavailable", reason=str(exc))
    kw = dict(h=cfg.h_max, t_end=cfg.t_end, dt_out=cfg.dt_out, rho_inf=cfg.rho_inf,
              symbolic=cfg.user_functions == "symbolic", linear_solver=cfg.linear_solver,
              newton_tolerance=cfg.newton_tol)

    def solve(**over):
        args = {**kw, **over}
        if cfg.mechanism == "slider-crank":
            return exudyn_cable.slider_crank(cfg.crank_elements, cfg.elements, **args)
        if cfg.mechanism == "cantilever":
            return exudyn_cable.cantilever(cfg.elements, **args)
        return exudyn_cable.spin_up(cfg.mechanism.split("-")[-1], cfg.elements, **args)

    kind = (cfg.mechanism, "exudyn", cfg.user_functions)
    try:
        if kind not in _WARMED:
            steps = max(1, int(round(cfg.dt_out / cfg.h_max)))
            solve(t_end=2 * steps * cfg.h_max, dt_out=steps * cfg.h_max)
            _WARMED.add(kind)
        result, info = solve()
    except Exception as exc:  # noqa: BLE001 - a peer error is a row with its reason
        return _record(cfg, status="failed", reason=f"{type(exc).__name__}: {exc}")
    ok = info["status"].startswith("ok")
    return _record(cfg, result=result if ok else None, status="ok" if ok else "failed",
                   reason="" if ok else info["status"].replace("failed: ", ""),
                   cpu_time=info.get("cpu_time", info["wall_time"]), wall_time=info["wall_time"],
                   steps=info["steps"], jacobians=info["jacobians"], newton_iterations=info["newton_iterations"],
                   coordinates=info["ode2_coordinates"], reduced=info["ode2_coordinates"],
                   multipliers=info["algebraic_equations"])


def execute(cfg, fmu_paths=None):
    """Run one configuration here and return its record (see the module docstring). Never raises."""
    try:
        if cfg.code == "exudyn":
            return run_peer(cfg)
        if cfg.interface == "fmu":
            return run_fmu(cfg, fmu_paths if fmu_paths is not None else "the FMUs were not built")
        return run_library(cfg)
    except Exception as exc:  # noqa: BLE001 - the study lists every failure with its reason
        return _record(cfg, status="failed", reason=f"{type(exc).__name__}: {exc}")


def execute_reference(name, t_end, dt_out, mesh_factor=1.0, h_factor=1.0):
    """A reference run (``references.cached_reference``) in a worker: (result, info)."""
    from ..references import cached_reference
    return cached_reference(name, t_end, dt_out, mesh_factor, h_factor)
