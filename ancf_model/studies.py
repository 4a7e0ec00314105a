"""Single runs, errors and references: the helpers of the figures, the tests and the benchmarks.

They live in ``ancf_model.study`` (one idea per module; the work-precision study is there too); this
module keeps the names the rest of the package uses:

    run, build, mechanism, Aborted         (study.single)
    relative_error, final_error            (study.errors)
    REFERENCES, reference, reference_convergence   the references (study.references), in the form the
                                           figures use: the reference ("fine"), half its elements
                                           ("coarse") and twice its step
"""
import numpy as np

from .study.errors import final_error, relative_error
from .study.references import REFERENCES, SMOOTH_UNTIL, reference_run
from .study.single import Aborted, build, mechanism, run

__all__ = ["run", "build", "mechanism", "Aborted", "relative_error", "final_error", "REFERENCES", "reference",
           "reference_convergence", "stability_study"]


def reference(name, level="fine", t_end=None, dt_out=None, keep=None, h_factor=1.0, progress=None):
    """The reference run of ``name`` (``study.references.REFERENCES``): level "fine" (the reference) or
    "coarse" (half the elements of every body); ``h_factor`` scales its step. Returns (result, sim, record)."""
    if level not in ("fine", "coarse"):
        raise ValueError(f"level must be 'fine' or 'coarse', got {level!r}")
    result, sim, record = reference_run(name, t_end, dt_out, 1.0 if level == "fine" else 0.5, h_factor, keep,
                                        progress)
    record.update(level=level)
    return result, sim, record


def reference_convergence(name, t_end=None, dt_out=None, keep=None, time_check=True, progress=None):
    """The reference, the same with half the elements, and (optionally) with twice the step.

    Returns dict(fine=(result, sim, record), coarse=..., mesh_error=..., time_error=...), errors relative
    (``relative_error``) on the plotted output. (The study's own convergence check refines instead:
    ``study.references.convergence``.)"""
    mech = mechanism(name)
    out = mech.plot[0]
    fine = reference(name, "fine", t_end, dt_out, keep, progress=progress)
    coarse = reference(name, "coarse", t_end, dt_out, keep, progress=progress)
    conv = dict(fine=fine, coarse=coarse, output=out, mesh_error=relative_error(coarse[0], fine[0], out))
    if time_check:
        double = reference(name, "fine", t_end, dt_out, None, h_factor=2.0, progress=progress)
        conv["time_error"] = relative_error(double[0], fine[0], out)
        conv["time_error_smooth"] = relative_error(double[0], fine[0], out, SMOOTH_UNTIL.get(name, 0.7))
        conv["time_record"] = double[2]
    return conv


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
