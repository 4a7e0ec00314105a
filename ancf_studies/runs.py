"""One run of one mechanism: build a configuration, simulate it, record what it cost.

``run`` is the helper of the figures and the tests (``time.process_time`` of the whole run, optional
snapshots of the coordinates). The work-precision study times its own runs inside its workers
(``work_precision.tasks``).
"""
import time

import numpy as np

from ancf_model.mechanisms import mechanism
from ancf_model.simulation import Simulation


class Aborted(RuntimeError):
    """A run stopped because it exceeded its CPU budget."""


def build(name, model=None, elements=None, modes=None, **params):
    """The system of mechanism ``name`` with ``model`` and the flexible body's element and mode counts."""
    mech = mechanism(name)
    kwargs = dict(params)
    kwargs.update(mech.mesh_overrides(elements, modes))
    return mech(model=model, **kwargs)


def run(name, model=None, *, t_end=None, dt_out=None, method="generalized_alpha", h_max=None, tol=1e-6,
        rho_inf=0.9, elements=None, modes=None, progress=None, cpu_budget=None, keep=None, newton_tol=None,
        integrator_options=None, **params):
    """Build and run one model. Returns (result, sim, record) where record has coordinates, CPU time,
    status ("ok", "failed: ...", "aborted") and, if ``keep`` = list of times, snapshots of the absolute
    coordinates at those times in ``record["snapshots"]``. ``integrator_options``: more options of the integrator
    (generalized-alpha's max_halvings, breakpoints, ...)."""
    mech = mechanism(name)
    system = build(name, model, elements, modes, **params)
    t_end = mech.t_end if t_end is None else t_end
    dt_out = mech.dt_out if dt_out is None else dt_out
    if h_max is None:
        h_max = mech.h_max if method == "generalized_alpha" else max(dt_out, mech.h_max)
    options = {} if newton_tol is None else dict(newton_tol=newton_tol)
    options.update(integrator_options or {})
    sim = Simulation(system, method=method, rho_inf=rho_inf, h_max=h_max, tol=tol, **options)
    record = dict(mechanism=name, model=model or mech.paper_models[0], method=method, h_max=h_max, tol=tol,
                  rho_inf=rho_inf, coordinates=system.n_coordinates, reduced=system.n_reduced, status="ok",
                  cpu_time=np.nan)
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
            result = sim.run(t_end, dt_out=dt_out, progress=watch if progress or cpu_budget else None)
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
