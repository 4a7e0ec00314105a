"""4. Too few modes and elements: the error on the coarsest meshes (from the selection rows) and why Model B
with one rod element fails (its spectrum, its chord strain)."""
import numpy as np

from ancf_model.mechanisms import slider_crank
from ancf_model.selection import read_records, study_file
from ancf_model.simulation import Simulation
from ..selection_gen import OWN_DIR
from .explicit import linearised


def spectrum(model, elements, modes, n=8, **params):
    """The lowest ``n`` linearised frequencies [rad/s] of the slider-crank at rest with the rod mesh given,
    and the share of each mode's rod kinetic energy in the x components of the slopes and mode coordinates
    (the 'slope-stretch' content)."""
    from scipy.linalg import eig
    system = slider_crank(model, rod_elements=elements, rod_modes=modes, **params)
    K, M = linearised(system)
    w2, vec = eig(K, M)
    order = np.argsort(np.abs(w2))
    rod = system.body("rod")
    sl = rod.system_slice
    out = []
    for j in order[:n]:
        v = np.real(vec[:, j])
        q = (system.full(v) - system.full(np.zeros_like(v)))[sl]
        total = float(np.sum(q ** 2)) or 1.0
        # rod coordinates: per node [x, y, x', y'], then per element [zx1, zy1, ...]; x parts of slopes, modes
        n_nodes = rod.n_elements + 1
        slopes_x = q[2:4 * n_nodes:4]
        modes_x = q[4 * n_nodes::2]
        out.append((float(np.sqrt(abs(w2[j]))), float((np.sum(slopes_x ** 2) + np.sum(modes_x ** 2)) / total)))
    return out


def chord_strain_diagnostic(cases=(("B", 1, 2), ("C", 1, 2), ("B", 2, 2)), t_end=0.7, h=2.5e-4, **params):
    """At the largest rod deflection before the torque cut: the rod's chord strain (d - l)/l, which Model B
    takes as the axial strain of an element, and its arc-length strain, which the frame-free models use;
    with the axial force EA times each. Returns records."""
    out = []
    for model, n_el, k in cases:
        system = slider_crank(model, rod_elements=n_el, rod_modes=k, **params)
        sim = Simulation(system, h_max=h)
        rod = system.body("rod")
        L = rod.length
        xs = np.linspace(0, L, 401)
        best = None
        for step in range(1, int(round(t_end / 0.01)) + 1):
            if not sim.advance_to(step * 0.01).success:
                break
            w = sim.outputs()["rod_midpoint_deflection"]
            if best is None or abs(w) > abs(best[1]):
                q = system.full(sim.state.z)[rod.system_slice]
                P = np.array([rod.position(q, x) for x in xs])
                arc = float(np.sum(np.hypot(*np.diff(P, axis=0).T)))
                d = float(np.hypot(*(P[-1] - P[0])))
                best = (sim.t, w, (d - L) / L, (arc - L) / L)
        out.append(dict(model=model, elements=n_el, modes=k, t=best[0], deflection=best[1], chord_strain=best[2],
                        arc_strain=best[3], shortening=best[3] - best[2]))
    return out


def coarse_mesh_records(path=None, h=2.5e-4):
    """The nominal slider-crank library rows of the selection CSV at step ``h`` for the rod midpoint
    deflection: {formulation: [(elements, modes, error, coordinates)]}."""
    rows = read_records(path or study_file("slider-crank", OWN_DIR))
    out = {}
    for r in rows:
        if (r["output"] == "rod_midpoint_deflection" and r["fmu_step"] is None and not r.get("case")
                and abs(r["h_max"] - h) < 1e-12):
            out.setdefault(r["formulation"], []).append((r["elements"], r["modes"], r["error"], r["coordinates"],
                                                         r["status"]))
    return out
