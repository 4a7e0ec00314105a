"""All the failure studies in one run (``run_all``, resumable from a pickle of the results done), and the
``stability`` command of ``python -m ancf_studies``."""
import os
import pickle
import time

import numpy as np

from ..runs import build, run
from ..selection_gen import reference
from .alpha import axial_bar, ga_decay, ga_spectral_radius, ga_step_study
from .coarse import chord_strain_diagnostic, coarse_mesh_records, spectrum
from .explicit import adaptive_step_check, explicit_study, omega_max
from .page import write_docs
from .strain import large_deformation_study, spin_strain_study


def run_all(log=print, quick=False, out=None, save=None):
    """Run every study of this package; returns a dict of their records (what ``page.write_docs`` charts).
    ``out``: results already computed (their studies are skipped); ``save(out)`` after each study."""
    out = {} if out is None else out
    save = save or (lambda o: None)
    t0 = time.time()

    def step(key, fn):
        if key not in out:
            out[key] = fn()
            save(out)
            log(f"{key} done at {time.time() - t0:.0f} s")
    els, mds = ((1, 2, 4), (0, 1, 2)) if quick else ((1, 2, 4, 8, 16), (0, 1, 2, 3))
    step("explicit", lambda: explicit_study(elements=els, modes=mds, log=log))
    step("explicit_B", lambda: explicit_study(elements=(1, 4), modes=(0, 2), methods=("DOP853",),
                                              formulation="cma_average_strain", log=log))
    step("adaptive", lambda: [adaptive_step_check("slider-crank", m, "DOP853", 1e-4, 0.2) for m in ("B", "D")])
    hws = np.logspace(-1, 3, 41)
    step("ga_theory", lambda: {rho: [ga_spectral_radius(rho, hw) for hw in hws] for rho in (1.0, 0.9, 0.5, 0.0)})
    out["ga_hws"] = hws
    bar = axial_bar(4)
    out["ga_bar_omega"] = bar[2]
    step("ga_measured", lambda: {rho: [(hw, ga_decay(rho, hw), ga_decay(rho, hw, system=bar))
                                       for hw in (0.3, 1, 3, 10, 30, 100, 300)] for rho in (1.0, 0.9, 0.5, 0.0)})
    step("sc_omega_max", lambda: {m: omega_max(build("slider-crank", m))[0] for m in "ABCDE"})
    step("sc_reference", lambda: reference("slider-crank", dt_out=1e-3))
    ref = out["sc_reference"]
    step("ga_steps", lambda: ga_step_study(steps=(2e-3, 5e-3, 1e-2, 2e-2, 4e-2), rho_infs=(1.0, 0.9, 0.5, 0.0),
                                           ref=ref, log=log))
    stiff = dict(E_crank=1e11, E_rod=5e9)
    step("ga_stiff", lambda: ga_step_study(models=("B", "D"), steps=(1e-3, 2e-3, 5e-3, 1e-2), rho_infs=(1.0, 0.9, 0.5),
                                           ref=reference("slider-crank", dt_out=1e-3, **stiff), log=log, **stiff))
    step("elastica", lambda: large_deformation_study(log=log))
    step("spin", lambda: spin_strain_study(speeds=(2.0, 6.0, 30.0, 100.0) if quick else
                                           (2.0, 6.0, 15.0, 30.0, 60.0, 100.0, 150.0, 200.0), log=log))
    step("coarse", coarse_mesh_records)
    step("spectra", lambda: {key: spectrum(*key) for key in (("B", 1, 2), ("C", 1, 2), ("B", 2, 2), ("E", 16, 0))})
    step("chord", chord_strain_diagnostic)

    def coarse_runs():
        r1, _, _ = run("slider-crank", "B", elements=1, modes=2, h_max=2.5e-4, dt_out=1e-3)
        r2, _, _ = run("slider-crank", "C", elements=1, modes=2, h_max=2.5e-4, dt_out=1e-3)
        return {"reference": ref, "B, 1 el, 2 modes": r1, "C, 1 el, 2 modes": r2}
    step("coarse_runs", coarse_runs)
    return out


def add_arguments(p):
    """The ``stability`` command of ``python -m ancf_studies``."""
    p.add_argument("--quick", action="store_true", help="fewer meshes and speeds (a few minutes)")
    p.add_argument("--cache", default=None, help="pickle file of results: studies found in it are not run again; "
                                                 "each study is saved to it when done")
    p.add_argument("--out", default=None, help="directory of stability.md and stability/*.png (default: docs/)")


def command(args, log=print):
    """Run the failure studies (resuming from ``--cache``) and write the page."""
    results = None
    if args.cache and os.path.exists(args.cache):
        with open(args.cache, "rb") as f:
            results = pickle.load(f)

    def save(out):
        if args.cache:
            with open(args.cache, "wb") as f:
                pickle.dump(out, f)
    results = run_all(log=log, quick=args.quick, out=results, save=save)
    where = {} if args.out is None else dict(doc=os.path.join(args.out, "stability.md"),
                                             png_dir=os.path.join(args.out, "stability"))
    command = "python -m ancf_studies stability" + (" --quick" if args.quick else "")
    print(f"wrote {write_docs(results, command=command, **where)}")
    return 0
