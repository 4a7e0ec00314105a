"""Converged references of every mechanism, and their convergence.

A reference is the mechanism's conventional formulation (``record.run.reference_model``: Model D's
Green-Lagrange CMA, Eq. 39-41, for the spin-up; Model E's pinned frame, Eq. 16-27, otherwise) on a fine
mesh of every body, integrated by generalised-alpha at a step far below the models' (``record.reference``;
model selection measures its rows against a coarser one, ``record.selection.reference``: both run by
``reference_run``). Its convergence is what halving the step and, separately, doubling the elements of
every body change in each checked output (``record.reference.checked_outputs``), as the study's error
measures: the maximum over the run and the value at the final time, both relative to the peak of the
reference (``errors``); for the spin-up also the steady extension (the mean tip extension after
``record.reference.steady_from``). The target is ``TARGET``.

The slider-crank and the four-bar do not reach it over the whole run: the torque's drop (``record.loads``)
excites the links' axial vibrations, undamped, and their phase error accumulates over the rest of the run;
``record.smooth_until`` gives the part before the drop, where they converge (docs/studies).

References are cached (``cached_reference``) under the package's kernel cache directory, keyed by the
reference's specification, span, output interval and the hash of the library's source (``compiled.jit``):
any change of the library's code computes them again.
"""
import hashlib
import json
from dataclasses import asdict, dataclass, field

import numpy as np

from ancf_model.compiled.jit import SOURCE_HASH, cache_root
from ancf_model.mechanisms import mechanism
from .errors import final_error, relative_error, steady_mean, steady_mean_change
from .runs import run

#: the convergence target of a reference (relative change under refinement)
TARGET = 1e-4


def mesh_keywords(name, spec, factor=1.0):
    """The mechanism function's keyword arguments for the element counts of ``spec`` times ``factor``."""
    mech = mechanism(name)
    out = {}
    for body, n in spec.bodies:
        key = mech.mesh_keywords[0] if body == mech.flexible_body else f"{body}_elements"
        out[key] = max(1, int(round(n * factor)))
    return out


def flexible_elements(name, spec):
    return dict(spec.bodies)[mechanism(name).flexible_body]


def describe(name, spec, factor=1.0, h_factor=1.0):
    mesh = " + ".join(f"{b} {max(1, int(round(n * factor)))}" for b, n in spec.bodies)
    return (f"{mechanism(name).reference_model}, {mesh} el, h {spec.h_max * h_factor:.4g} s, "
            f"rho_inf {spec.rho_inf:g}")


def reference_run(name, t_end=None, dt_out=None, mesh_factor=1.0, h_factor=1.0, keep=None, progress=None,
                  spec=None, **params):
    """Run the reference of ``name`` (``spec``: default ``record.reference``) with every body's elements
    times ``mesh_factor`` and the step times ``h_factor``, for the mechanism's parameters ``params`` (e.g.
    another load). Returns (result, sim, record); raises RuntimeError if it fails."""
    mech = mechanism(name)
    spec = mech.record.reference if spec is None else spec
    result, sim, record = run(name, mech.reference_model, t_end=t_end, dt_out=dt_out, h_max=spec.h_max * h_factor,
                              rho_inf=spec.rho_inf, modes=0, keep=keep, progress=progress,
                              **mesh_keywords(name, spec, mesh_factor), **params)
    record.update(elements=max(1, int(round(flexible_elements(name, spec) * mesh_factor))),
                  description=describe(name, spec, mesh_factor, h_factor))
    if result is None:
        raise RuntimeError(f"reference run of {name} ({record['description']}) failed: {record['status']}")
    return result, sim, record


def reference(name, level="fine", t_end=None, dt_out=None, keep=None, h_factor=1.0, progress=None):
    """The reference run of ``name``: level "fine" (the reference) or "coarse" (half the elements of every
    body); ``h_factor`` scales its step. Returns (result, sim, record)."""
    if level not in ("fine", "coarse"):
        raise ValueError(f"level must be 'fine' or 'coarse', got {level!r}")
    result, sim, record = reference_run(name, t_end, dt_out, 1.0 if level == "fine" else 0.5, h_factor, keep,
                                        progress)
    record.update(level=level)
    return result, sim, record


def reference_convergence(name, t_end=None, dt_out=None, keep=None, time_check=True, progress=None):
    """The reference, the same with half the elements, and (optionally) with twice the step: the figures'
    check of the reference. Returns dict(fine=(result, sim, record), coarse=..., mesh_error=...,
    time_error=..., time_error_smooth=...), errors relative (``relative_error``) on the plotted output.
    (The study's own convergence check refines instead: ``convergence``.)"""
    mech = mechanism(name)
    out = mech.plot[0]
    fine = reference(name, "fine", t_end, dt_out, keep, progress=progress)
    coarse = reference(name, "coarse", t_end, dt_out, keep, progress=progress)
    conv = dict(fine=fine, coarse=coarse, output=out, mesh_error=relative_error(coarse[0], fine[0], out))
    if time_check:
        double = reference(name, "fine", t_end, dt_out, None, h_factor=2.0, progress=progress)
        smooth = mech.record.smooth_until
        conv["time_error"] = relative_error(double[0], fine[0], out)
        conv["time_error_smooth"] = relative_error(double[0], fine[0], out, smooth) if smooth else np.nan
        conv["time_record"] = double[2]
    return conv


def _cache_path(name, t_end, dt_out, mesh_factor, h_factor):
    spec = mechanism(name).record.reference
    key = json.dumps(dict(name=name, spec=asdict(spec), t_end=t_end, dt_out=dt_out, mesh=mesh_factor, h=h_factor),
                     sort_keys=True)
    digest = hashlib.sha256(key.encode()).hexdigest()[:16]
    return cache_root() / "references" / SOURCE_HASH / f"{name}_{digest}.npz"


def cached_reference(name, t_end=None, dt_out=None, mesh_factor=1.0, h_factor=1.0, refresh=False):
    """(result, info) of ``reference_run``, from the cache when it holds this reference for this source
    code. ``info``: description, cpu_time (of the run that made it), coordinates, cached (bool)."""
    mech = mechanism(name)
    t_end = mech.t_end if t_end is None else float(t_end)
    dt_out = mech.dt_out if dt_out is None else float(dt_out)
    path = _cache_path(name, t_end, dt_out, mesh_factor, h_factor)
    if path.exists() and not refresh:
        with np.load(path, allow_pickle=False) as data:
            info = json.loads(str(data["info"]))
            info["cached"] = True
            return data["result"], info
    result, sim, record = reference_run(name, t_end, dt_out, mesh_factor, h_factor)
    info = dict(description=record["description"], cpu_time=record["cpu_time"], coordinates=record["coordinates"],
                steps=sim.integrator.counters["steps"], h_max=record["h_max"], elements=record["elements"])
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, result=result, info=json.dumps(info))
        tmp.replace(path)
    except OSError:
        pass                                    # a read-only cache: compute again next time
    info["cached"] = False
    return result, info


@dataclass
class Convergence:
    """What refining the reference changes: for each checked output, the change under twice the elements
    (``mesh``) and half the step (``time``), as max over the run / at the final time / over the smooth
    part (slider-crank, four-bar: before the torque drop, ``record.smooth_until``), relative to the
    reference's peak; spin-up: the steady extension's relative change."""
    name: str
    description: str
    changes: dict = field(default_factory=dict)   # output -> {"mesh": {...}, "time": {...}}
    cpu_times: dict = field(default_factory=dict)  # "reference"/"mesh"/"time" -> CPU s

    def worst(self, kind="max"):
        return max(c[refine][kind] for c in self.changes.values() for refine in ("mesh", "time")
                   if np.isfinite(c[refine].get(kind, np.nan)))

    def converged(self, kind="max", target=TARGET):
        return self.worst(kind) < target


def changes(name, ref, refined):
    """The change ``refined`` makes to ``ref`` in every checked output (see ``Convergence``)."""
    record = mechanism(name).record
    smooth, steady = record.smooth_until, record.reference.steady_from
    out = {}
    for output in record.reference.checked_outputs:
        c = dict(max=relative_error(refined, ref, output), final=final_error(refined, ref, output))
        if smooth is not None:
            c["smooth"] = relative_error(refined, ref, output, smooth)
        out[output] = c
    if steady is not None:
        output = "tip_longitudinal_deflection"
        out["steady_extension"] = dict(max=steady_mean_change(refined, ref, output, steady),
                                       final=np.nan, value=steady_mean(ref, output, steady))
    return out


def convergence(name, t_end=None, dt_out=None, runs=None):
    """``Convergence`` of the reference of ``name``: the reference, twice the elements, half the step.
    ``runs`` = {"reference": (result, info), "mesh": ..., "time": ...} if already computed (the study runs
    them as parallel tasks); else they come from ``cached_reference``."""
    if runs is None:
        runs = {"reference": cached_reference(name, t_end, dt_out),
                "mesh": cached_reference(name, t_end, dt_out, mesh_factor=2.0),
                "time": cached_reference(name, t_end, dt_out, h_factor=0.5)}
    ref = runs["reference"][0]
    conv = Convergence(name, runs["reference"][1]["description"],
                       cpu_times={k: v[1]["cpu_time"] for k, v in runs.items()})
    by_kind = {kind: changes(name, ref, runs[kind][0]) for kind in ("mesh", "time")}
    for output in by_kind["mesh"]:
        conv.changes[output] = {kind: by_kind[kind][output] for kind in ("mesh", "time")}
    return conv
