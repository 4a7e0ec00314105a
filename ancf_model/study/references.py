"""Converged references of every mechanism, and their convergence.

A reference is the mechanism's conventional formulation (``Mechanism.reference_model``: Model D's
Green-Lagrange CMA, Eq. 39-41, for the spin-up; Model E's pinned frame, Eq. 16-27, otherwise) on a fine
mesh of every body, integrated by generalised-alpha at a step far below the models' (``REFERENCES``).
Its convergence is what halving the step and, separately, doubling the elements of every body change
in each checked output (``CHECKED_OUTPUTS``), as the study's error measures: the maximum over the run
and the value at the final time, both relative to the peak of the reference (``errors``); for the
spin-up also the steady extension (the mean tip extension over t >= 20 s). The target is 1e-4.

The slider-crank and the four-bar do not reach it over the whole run: the torque's drop at t = 0.7 s
excites the links' axial vibrations (1-2 kHz), undamped, and their phase error accumulates over the
remaining 0.9 s; ``SMOOTH_UNTIL`` gives the part before the drop, where they converge (README).

References are cached (``cached_reference``) under the package's kernel cache directory, keyed by the
reference's specification, span, output interval and the hash of the package's source (``compiled.jit``):
any change of the library's code computes them again.
"""
import json
from dataclasses import asdict, dataclass, field

import numpy as np

from ..compiled.jit import SOURCE_HASH, cache_root
from .errors import final_error, relative_error, steady_mean, steady_mean_change
from .single import mechanism, run


@dataclass(frozen=True)
class ReferenceSpec:
    """Elements of every body (``bodies``: body name -> elements), generalised-alpha step and rho_inf."""
    bodies: dict
    h_max: float
    rho_inf: float = 0.9

    def mesh_keywords(self, name, factor=1.0):
        """The mechanism function's keyword arguments for the element counts times ``factor``."""
        mech = mechanism(name)
        out = {}
        for body, n in self.bodies.items():
            key = mech.mesh_keywords[0] if body == mech.flexible_body else f"{body}_elements"
            out[key] = max(1, int(round(n * factor)))
        return out

    def flexible_elements(self, name):
        return self.bodies[mechanism(name).flexible_body]

    def describe(self, name, factor=1.0, h_factor=1.0):
        mech = mechanism(name)
        mesh = " + ".join(f"{b} {max(1, int(round(n * factor)))}" for b, n in self.bodies.items())
        return f"{mech.reference_model}, {mesh} el, h {self.h_max * h_factor:.4g} s, rho_inf {self.rho_inf:g}"


#: the references (chosen from the convergence measurements in the README's reference table)
REFERENCES = {
    "spin-up-simo": ReferenceSpec({"beam": 16}, 1e-3),
    "spin-up-wu": ReferenceSpec({"beam": 16}, 1e-3),
    "cantilever": ReferenceSpec({"beam": 80}, 5e-3),
    "slider-crank": ReferenceSpec({"crank": 24, "rod": 64}, 1.953125e-6),
    "four-bar": ReferenceSpec({"crank": 8, "coupler": 48, "follower": 16}, 1.953125e-6),
}

#: the outputs whose convergence the reference table shows (the issue's list)
CHECKED_OUTPUTS = {
    "spin-up-simo": ("tip_transverse_deflection", "tip_longitudinal_deflection"),
    "spin-up-wu": ("tip_transverse_deflection", "tip_longitudinal_deflection"),
    "cantilever": ("tip_deflection", "tip_axial_displacement"),
    "slider-crank": ("rod_midpoint_deflection", "crank_angle"),
    "four-bar": ("coupler_midpoint_deflection", "crank_angle"),
}
#: the steady part of the spin-up (after the Eq. 56 ramp ends at T_s = 15 s) for the steady extension
STEADY_FROM = {"spin-up-simo": 20.0, "spin-up-wu": 20.0}
#: the torque of the slider-crank and the four-bar drops to zero at t = 0.7 s
SMOOTH_UNTIL = {"slider-crank": 0.7, "four-bar": 0.7}
#: the convergence target of the issue
TARGET = 1e-4


def reference_spec(name):
    mechanism(name)
    return REFERENCES[name]


def reference_run(name, t_end=None, dt_out=None, mesh_factor=1.0, h_factor=1.0, keep=None, progress=None):
    """Run the reference of ``name`` with every body's elements times ``mesh_factor`` and the step times
    ``h_factor``. Returns (result, sim, record); raises RuntimeError if it fails."""
    spec = reference_spec(name)
    mech = mechanism(name)
    result, sim, record = run(name, mech.reference_model, t_end=t_end, dt_out=dt_out, h_max=spec.h_max * h_factor,
                              rho_inf=spec.rho_inf, modes=0, keep=keep, progress=progress,
                              **spec.mesh_keywords(name, mesh_factor))
    record.update(elements=max(1, int(round(spec.flexible_elements(name) * mesh_factor))),
                  description=spec.describe(name, mesh_factor, h_factor))
    if result is None:
        raise RuntimeError(f"reference run of {name} ({record['description']}) failed: {record['status']}")
    return result, sim, record


def _cache_path(name, t_end, dt_out, mesh_factor, h_factor):
    spec = reference_spec(name)
    key = json.dumps(dict(name=name, spec=asdict(spec), t_end=t_end, dt_out=dt_out, mesh=mesh_factor, h=h_factor),
                     sort_keys=True)
    import hashlib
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
    part (slider-crank, four-bar: t <= 0.7 s), relative to the reference's peak; spin-up: the steady
    extension's relative change."""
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
    out = {}
    for output in CHECKED_OUTPUTS[name]:
        c = dict(max=relative_error(refined, ref, output), final=final_error(refined, ref, output))
        if name in SMOOTH_UNTIL:
            c["smooth"] = relative_error(refined, ref, output, SMOOTH_UNTIL[name])
        out[output] = c
    if name in STEADY_FROM:
        output = "tip_longitudinal_deflection"
        out["steady_extension"] = dict(max=steady_mean_change(refined, ref, output, STEADY_FROM[name]),
                                       final=np.nan, value=steady_mean(ref, output, STEADY_FROM[name]))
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
