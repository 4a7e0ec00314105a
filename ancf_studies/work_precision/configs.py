"""The configurations of the work-precision study: what one run is, and the sweep of each mechanism.

A ``Config`` is one run: our library (``code="ours"``, ``interface="library"``), our FMU driven through
fmpy's ``FMU2Slave`` (``interface="fmu"``), or the exudyn peer (``code="exudyn"``). Its fields are the
study CSV's configuration columns (``work_precision.table.COLUMNS``).

``sweep(name, quick)`` is the study of a mechanism, on the axes of its record (``record.sweep``):
  * meshes x steps: every model A-E, the flexible body's elements and (A, B, C) modes per element,
    generalised-alpha at several steps (rho_inf = 0.9);
  * rho_inf in {1, 0.7, 0.5, 0} and a 100x looser Newton tolerance on the paper's mesh of each model;
  * the scipy methods (RK45, DOP853, Radau, BDF, LSODA) at two tolerances on the paper's meshes, each with
    a CPU budget (an aborted run is a row with its reason);
  * SliderCrank and SpinUp FMUs: the communication step, with the input held or interpolated (first-order
    input derivatives), for the FMU's default model and one other;
  * exudyn's ObjectANCFCable2D: element counts x steps x Newton tolerances, symbolic user functions, and
    again with Python user functions.
``quick`` is a reduced sweep on a short span, for the tests.
"""
import math
from dataclasses import dataclass, fields, replace
from itertools import product

from ancf_model.mechanisms import MECHANISMS, MODEL_FORMULATION, mechanism

NAN = float("nan")
SCIPY_METHODS = ("RK45", "DOP853", "Radau", "BDF", "LSODA")


@dataclass(frozen=True)
class Config:
    mechanism: str
    code: str = "ours"                 # ours | exudyn
    interface: str = "library"         # library | fmu (ours); library (exudyn's Python API)
    model: str = ""                    # A-E; "exudyn" for the peer
    formulation: str = ""              # the elastic-force formulation (ours) / exudyn's element
    elements: int = 0                  # elements of the flexible body (rod, coupler, beam)
    modes: int = 0                     # CMS modes per element of the flexible body
    crank_elements: int = 0            # slider-crank and four-bar: elements of the crank (0: no crank)
    method: str = "generalized_alpha"  # generalized_alpha | RK45 | DOP853 | Radau | BDF | LSODA
    h_max: float = NAN                 # (maximum) step [s]
    rho_inf: float = NAN               # generalised-alpha spectral radius at infinity
    tol: float = NAN                   # scipy: rtol (atol = tol x the system's length scale)
    newton_tol: float = NAN            # generalised-alpha (relative to the step's displacement); exudyn: relative
    fmu_step: float = NAN              # FMU communication step [s]
    input_mode: str = ""               # FMU: held | interpolated | none (the FMU's built-in law)
    user_functions: str = ""           # exudyn: symbolic | python
    linear_solver: str = ""            # exudyn: dense | sparse
    t_end: float = NAN
    dt_out: float = NAN
    cpu_budget: float = NAN            # CPU seconds before a run is aborted (NaN: none)

    @property
    def key(self):
        """Identity of the configuration (every field; NaN made comparable)."""
        return tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in astuple_(self))

    @property
    def group(self):
        """The series of the chart: ours (library), ours (FMU), exudyn (symbolic / Python user functions)."""
        if self.code == "exudyn":
            return f"exudyn ({self.user_functions} user functions)"
        return "ours (FMU)" if self.interface == "fmu" else "ours"

    def label(self):
        """Short label: formulation, elements, modes, integrator, step."""
        if self.code == "exudyn":
            mesh = f"{self.crank_elements}+{self.elements}" if self.crank_elements else f"{self.elements}"
            text = f"exudyn {mesh} el, h {_ms(self.h_max)}"
            if self.newton_tol != 1e-8:
                text += f", newton {self.newton_tol:g}"
            return text
        mesh = f"{self.model} {self.elements} el" + (f" {self.modes} m" if self.modes else "")
        if self.crank_elements and self.crank_elements != default_crank(self.mechanism, self.model):
            mesh += f" (crank {self.crank_elements})"
        if self.method == "generalized_alpha":
            integ = f"GA h {_ms(self.h_max)}"
            if self.rho_inf != 0.9:
                integ += f" rho {self.rho_inf:g}"
            if self.newton_tol != 1e-7:
                integ += f" newton {self.newton_tol:g}"
        else:
            integ = f"{self.method} tol {self.tol:g}"
        if self.interface == "fmu":
            integ = f"FMU {_ms(self.fmu_step)} {self.input_mode}, " + integ
        return f"{mesh}, {integ}"


def astuple_(cfg):
    return tuple(getattr(cfg, f.name) for f in fields(cfg))


def _ms(h):
    return f"{1e3 * h:g} ms"


def default_crank(name, model):
    """The crank's elements in ``model``'s mesh (0 for a mechanism without a crank)."""
    counts = MECHANISMS[name].models[model]
    return counts["crank"][0] if "crank" in counts else 0


def paper_mesh(name, model):
    """(elements, modes) of the flexible body in the paper's mesh of ``model``."""
    mech = MECHANISMS[name]
    return mech.models[model][mech.flexible_body]


def ours(name, model, elements=None, modes=None, crank_elements=None, method="generalized_alpha", h_max=None,
         rho_inf=0.9, tol=NAN, newton_tol=1e-7, t_end=None, dt_out=None, cpu_budget=NAN, **fmu):
    """A configuration of our library (or, with fmu_step/input_mode, of our FMU)."""
    mech = mechanism(name)
    if model not in MODEL_FORMULATION:
        raise ValueError(f"model must be one of {sorted(MODEL_FORMULATION)}, got {model!r}")
    el0, m0 = paper_mesh(name, model)
    if method == "generalized_alpha":
        h_max = mech.h_max if h_max is None else h_max
        tol = NAN
    else:
        h_max = max(mech.dt_out if dt_out is None else dt_out, mech.h_max) if h_max is None else h_max
        rho_inf, newton_tol = NAN, NAN
    crank = default_crank(name, model) if crank_elements is None else crank_elements
    return Config(name, "ours", "fmu" if fmu else "library", model, MODEL_FORMULATION[model],
                  el0 if elements is None else elements, m0 if modes is None else modes, crank, method, float(h_max),
                  float(rho_inf), float(tol), float(newton_tol), t_end=float(mech.t_end if t_end is None else t_end),
                  dt_out=float(mech.dt_out if dt_out is None else dt_out), cpu_budget=float(cpu_budget), **fmu)


def peer(name, elements, h, newton_tol=1e-8, crank_elements=0, user_functions="symbolic", t_end=None, dt_out=None):
    mech = mechanism(name)
    return Config(name, "exudyn", "library", "exudyn", "ObjectANCFCable2D", elements, 0, crank_elements,
                  "generalized_alpha", float(h), 0.9, NAN, float(newton_tol), user_functions=user_functions,
                  linear_solver="sparse" if elements > 8 else "dense",
                  t_end=float(mech.t_end if t_end is None else t_end),
                  dt_out=float(mech.dt_out if dt_out is None else dt_out))


# ---------------------------------------------------------------------------------------------- the sweeps
RHO_INF = (1.0, 0.7, 0.5, 0.0)


def sweep(name, quick=False, cpu_budget=10.0, with_fmu=True, with_peer=True):
    """The configurations of the study of ``name`` (see the module docstring)."""
    s = mechanism(name).record.sweep
    if quick:
        return quick_sweep(name, with_fmu=with_fmu, with_peer=with_peer)
    out = []
    for model in "ABCDE":
        meshes = s.cms_meshes if model in "ABC" else [(n, 0) for n in s.conventional]
        cranks = [None] + (list(s.crank_variants) if model in "DE" else [])
        for (n_el, n_modes), crank, h in product(meshes, cranks, s.steps):
            out.append(ours(name, model, n_el, n_modes, crank, h_max=h))
    for model in "ABCDE":
        for h, rho in product(s.rho_steps, RHO_INF):
            out.append(ours(name, model, h_max=h, rho_inf=rho))
        for h in s.rho_steps:
            out.append(ours(name, model, h_max=h, newton_tol=1e-5))
        for method, tol in product(SCIPY_METHODS, s.scipy_tols):
            out.append(ours(name, model, method=method, tol=tol, cpu_budget=cpu_budget))
    if with_fmu and s.fmu_models:
        models, steps = s.fmu_models, s.fmu_steps
        for model, step, mode in product(models, steps, ("held", "interpolated")):
            out.append(ours(name, model, fmu_step=step, input_mode=mode))
        if mechanism(name).record.fmu.input is None:        # its built-in profile: no input to sample
            out += [ours(name, models[0], fmu_step=step, input_mode="none") for step in (steps[0], steps[-1])]
    if with_peer and s.peer_meshes:
        for mesh, h, tol, uf in product(s.peer_meshes, s.peer_steps, s.peer_newton, ("symbolic", "python")):
            crank, n = mesh if isinstance(mesh, tuple) else (0, mesh)
            out.append(peer(name, n, h, tol, crank, uf))
    return _unique(out)


def quick_sweep(name, with_fmu=True, with_peer=True):
    """A few configurations on a short span (``record.sweep.quick_span``): the paper's model of the mechanism
    at two steps, a conventional model, one scipy method, one FMU step held and interpolated, two peer runs."""
    mech = mechanism(name)
    s = mech.record.sweep
    t_end, dt_out = s.quick_span
    kw = dict(t_end=t_end, dt_out=dt_out)
    paper = mech.paper_models[0]
    out = [ours(name, paper, h_max=mech.h_max, **kw), ours(name, paper, h_max=mech.h_max / 2, **kw),
           ours(name, mech.reference_model, h_max=mech.h_max, **kw),
           ours(name, paper, method="RK45", tol=1e-4, cpu_budget=5.0, **kw)]
    if with_fmu and s.fmu_models:
        out += [ours(name, s.fmu_models[0], fmu_step=dt_out, input_mode=mode, **kw) for mode in ("held", "interpolated")]
    if with_peer and s.peer_meshes:
        for mesh in s.peer_meshes[:2]:
            crank, n = mesh if isinstance(mesh, tuple) else (0, mesh)
            out.append(peer(name, n, s.peer_steps[2], 1e-8, crank, "symbolic", **kw))
    return _unique(out)


def _unique(configs):
    seen, out = set(), []
    for c in configs:
        if c.key not in seen:
            seen.add(c.key)
            out.append(c)
    return out


__all__ = ["Config", "sweep", "quick_sweep", "ours", "peer", "paper_mesh", "default_crank", "replace"]
