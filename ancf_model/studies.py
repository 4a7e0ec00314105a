"""Reference solutions, their convergence, errors against them, and the accuracy/speed study.

Reference: the mechanism's conventional formulation (``Mechanism.reference_model``: D for the spin-up,
E otherwise) on a fine mesh of the flexible body, integrated by generalized-alpha at a step well
below the models' default. Its convergence is measured against the same at half the elements (mesh)
and at twice the step (time); both numbers go into the figures and the table.

Error measure (``relative_error``): max over the output times of |y - y_ref| divided by max |y_ref|,
for the output the paper plots (``Mechanism.plot[0]``).
"""
import time

import numpy as np

from .mechanisms import MECHANISMS
from .simulation import Simulation

#: flexible-body elements (coarse, fine) and the step of the reference, per mechanism
REFERENCES = {
    "spin-up-simo": dict(elements=(8, 16), h_max=1e-3),
    "spin-up-wu": dict(elements=(8, 16), h_max=1e-3),
    "cantilever": dict(elements=(40, 80), h_max=5e-3),
    "slider-crank": dict(elements=(16, 32), h_max=6.25e-5, crank_elements=3),
    "four-bar": dict(elements=(24, 48), h_max=6.25e-5),
}


class Aborted(RuntimeError):
    """A run stopped because it exceeded its CPU budget."""


def mechanism(name):
    if name not in MECHANISMS:
        raise ValueError(f"mechanism must be one of {sorted(MECHANISMS)}, got {name!r}")
    return MECHANISMS[name]


def build(name, model=None, elements=None, modes=None, **params):
    mech = mechanism(name)
    kwargs = dict(params)
    kwargs.update(mech.mesh_overrides(elements, modes))
    return mech(model=model, **kwargs)


def run(name, model=None, *, t_end=None, dt_out=None, method="generalized_alpha", h_max=None, tol=1e-6,
        rho_inf=0.9, elements=None, modes=None, progress=None, cpu_budget=None, keep=None, **params):
    """Build and run one model. Returns (result, sim, record) where record has coordinates, CPU time,
    status ("ok", "failed: ...", "aborted") and, if ``keep`` = list of times, snapshots of the absolute
    coordinates at those times in ``record["snapshots"]``."""
    mech = mechanism(name)
    system = build(name, model, elements, modes, **params)
    t_end = mech.t_end if t_end is None else t_end
    dt_out = mech.dt_out if dt_out is None else dt_out
    if h_max is None:
        h_max = mech.h_max if method == "generalized_alpha" else max(dt_out, mech.h_max)
    sim = Simulation(system, method=method, rho_inf=rho_inf, h_max=h_max, tol=tol)
    record = dict(mechanism=name, model=model or mech.paper_models[0], method=method, h_max=h_max, tol=tol,
                  coordinates=system.n_coordinates, reduced=system.n_reduced, status="ok", cpu_time=np.nan)
    start = time.process_time()

    def watch(fraction):
        if progress is not None:
            progress(fraction)
        if cpu_budget is not None and time.process_time() - start > cpu_budget:
            raise Aborted(f"CPU budget {cpu_budget} s exceeded at {100 * fraction:.0f} % of the run")

    result = None
    snapshots = {}
    try:
        if keep is None:
            result = sim.run(t_end, dt_out=dt_out, progress=watch)
        else:
            parts, times = [], sorted(set([float(x) for x in keep if x <= t_end] + [t_end]))
            t_prev = 0.0
            for tk in times:
                if tk > t_prev:
                    part = sim.run(tk, dt_out=min(dt_out, tk - t_prev), progress=watch)
                    parts.append(part if not parts else part[1:])
                t_prev = tk
                snapshots[tk] = system.full(sim.state.z)
            result = np.concatenate(parts)
    except Aborted as exc:
        record["status"] = f"aborted: {exc}"
    except RuntimeError as exc:
        record["status"] = f"failed: {exc}"
    record["cpu_time"] = time.process_time() - start
    record["snapshots"] = snapshots
    return result, sim, record


def relative_error(result, ref, output, t_max=None):
    """max |y - y_ref| / max |y_ref| on the result's times (reference interpolated linearly); with
    ``t_max`` only the times t <= t_max count in the numerator."""
    if result is None:
        return np.nan
    y_ref = np.interp(result["t"], ref["t"], ref[output])
    scale = np.max(np.abs(ref[output]))
    mask = np.ones(len(result), bool) if t_max is None else result["t"] <= t_max + 1e-12
    return float(np.max(np.abs(result[output][mask] - y_ref[mask])) / scale)


def reference(name, level="fine", t_end=None, dt_out=None, keep=None, h_factor=1.0, progress=None):
    """The reference run of ``name``: level "fine" or "coarse" (half the elements); ``h_factor`` scales
    the reference step (2 for the time-convergence check). Returns (result, sim, record)."""
    mech = mechanism(name)
    spec = REFERENCES[name]
    n_el = spec["elements"][1 if level == "fine" else 0]
    extra = {}
    if "crank_elements" in spec:
        extra["crank_elements"] = spec["crank_elements"]
    result, sim, record = run(name, mech.reference_model, t_end=t_end, dt_out=dt_out, h_max=spec["h_max"] * h_factor,
                              elements=n_el, modes=0, keep=keep, progress=progress, **extra)
    record.update(level=level, elements=n_el)
    if result is None:
        raise RuntimeError(f"reference run of {name} failed: {record['status']}")
    return result, sim, record


def reference_convergence(name, t_end=None, dt_out=None, keep=None, time_check=True, progress=None):
    """Fine and coarse references plus (optionally) the fine mesh at twice the step.

    Returns dict(fine=(result, sim, record), coarse=..., mesh_error=..., time_error=...), errors relative
    (``relative_error``) on the plotted output."""
    mech = mechanism(name)
    out = mech.plot[0]
    fine = reference(name, "fine", t_end, dt_out, keep, progress=progress)
    coarse = reference(name, "coarse", t_end, dt_out, keep, progress=progress)
    conv = dict(fine=fine, coarse=coarse, output=out, mesh_error=relative_error(coarse[0], fine[0], out))
    if time_check:
        double = reference(name, "fine", t_end, dt_out, None, h_factor=2.0, progress=progress)
        conv["time_error"] = relative_error(double[0], fine[0], out)
        conv["time_error_smooth"] = relative_error(double[0], fine[0], out, 0.7)
        conv["time_record"] = double[2]
    return conv


# ------------------------------------------------------------------------------------------ the study
#: the integrator settings of the accuracy/speed study
STUDY_SETTINGS = (
    [("generalized_alpha", dict(h_max=h)) for h in (1e-2, 4e-3, 2e-3, 1e-3, 5e-4)]
    + [("Radau", dict(tol=tol)) for tol in (1e-4, 1e-6, 1e-8)]
    + [("BDF", dict(tol=tol)) for tol in (1e-4, 1e-6)]
    + [("DOP853", dict(tol=tol)) for tol in (1e-4, 1e-7)]
)


def accuracy_speed_study(name="slider-crank", models=("A", "B", "C", "D", "E"), settings=STUDY_SETTINGS,
                         t_end=None, dt_out=0.01, cpu_budget=60.0, ref=None, log=None):
    """Error against the reference vs CPU time for every model and integrator setting.

    Returns a list of records (model, method, setting, coordinates, cpu_time, error, status). A failed
    or aborted run keeps its CPU time up to the failure and error = nan; it is plotted as a marked point.
    """
    mech = mechanism(name)
    out = mech.plot[0]
    if ref is None:
        ref = reference(name, "fine", t_end, dt_out)[0]
    records = []
    for model in models:
        for method, setting in settings:
            result, sim, rec = run(name, model, t_end=t_end, dt_out=dt_out, method=method,
                                   cpu_budget=cpu_budget, **setting)
            rec.pop("snapshots", None)
            rec["setting"] = ", ".join(f"{k}={v:g}" for k, v in setting.items())
            rec["error"] = relative_error(result, ref, out) if result is not None else np.nan
            rec["steps"] = sim.integrator.counters["steps"]
            records.append(rec)
            if log is not None:
                log(f"{name} {model} {method:17s} {rec['setting']:12s} cpu {rec['cpu_time']:7.2f} s  "
                    f"error {rec['error']:.3g}  {rec['status'][:70]}")
    return records


#: stability scenarios for generalized-alpha on Model B: nominal, stiff (strain: E x 100) and fast (rotation:
#: torque x 10, about 3x the crank speed)
STABILITY_SCENARIOS = {
    "nominal": {},
    "stiff rod and crank (E x 100)": dict(E_crank=1e11, E_rod=5e9),
    "fast rotation (torque x 10)": "torque",
}


def stability_study(name="slider-crank", model="B", steps=(2e-2, 1e-2, 5e-3, 2e-3, 1e-3, 5e-4, 2.5e-4),
                    rho_infs=(0.9, 0.5), t_end=None, dt_out=0.02, cpu_budget=30.0, log=None):
    """Generalized-alpha over step sizes in three scenarios; the error is against the smallest step of the
    same scenario and rho_inf (self-convergence). Returns a list of records."""
    from .drives import crank_torque_law
    records = []
    for label, params in STABILITY_SCENARIOS.items():
        if params == "torque":
            law = crank_torque_law(amplitude=0.1)
            params = dict(crank_torque=law)
        for rho in rho_infs:
            runs = []
            for h in steps:
                result, sim, rec = run(name, model, t_end=t_end, dt_out=dt_out, h_max=h, rho_inf=rho,
                                       cpu_budget=cpu_budget, **params)
                rec.pop("snapshots", None)
                rec.update(scenario=label, rho_inf=rho)
                runs.append((result, rec))
            best = runs[-1][0]
            for result, rec in runs:
                rec["error"] = (relative_error(result, best, mechanism(name).plot[0])
                                if result is not None and best is not None and result is not best else np.nan)
                records.append(rec)
                if log is not None:
                    log(f"stability {label:32s} rho {rho} h {rec['h_max']:.1e} cpu {rec['cpu_time']:6.2f} s "
                        f"error {rec['error']:.3g} {rec['status'][:60]}")
    return records
