"""Single runs, errors and references: the helpers of the figures, the tests and the benchmarks.

They live in ``ancf_model.study`` (one idea per module; the work-precision study is there too); this
module keeps the names the rest of the package uses:

    run, build, mechanism, Aborted         (study.single)
    relative_error, final_error            (study.errors)
    REFERENCES, reference, reference_convergence   the references (study.references), in the form the
                                           figures use: the reference ("fine"), half its elements
                                           ("coarse") and twice its step
"""
from .study.errors import final_error, relative_error
from .study.references import REFERENCES, SMOOTH_UNTIL, reference_run
from .study.single import Aborted, build, mechanism, run

__all__ = ["run", "build", "mechanism", "Aborted", "relative_error", "final_error", "REFERENCES", "reference",
           "reference_convergence"]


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

