"""2. Generalised-alpha: rho_inf = 1 against rho_inf < 1 at steps far beyond the axial periods: the spectral
radius of one step (theory, and measured on the beam's unresolved axial vibration), and the slider-crank at
large steps (which fail, and why)."""
import math

import numpy as np

from ancf_model.integrators.generalized_alpha import ga_parameters
from ancf_model.mechanisms import mechanism
from ..errors import relative_error
from ..runs import run
from ..selection_gen import reference
from .explicit import linearised


def ga_amplification_matrix(rho_inf, hw):
    """One step of the generalised-alpha method (Arnold-Bruls form, the library's parameters) on the undamped
    oscillator x'' = -w^2 x, as the linear map of (h w x, h v, h^2 abar) (dimensionless). Derived from the
    method's equations, not from the integrator code."""
    am, af, g, b = ga_parameters(rho_inf)
    W2 = hw * hw
    # unknowns (X1, V1, A1, B1): X = x, V = h v, A = h^2 a, B = h^2 abar; step equations
    #   X1 = X0 + V0 + (1/2 - b) B0 + b B1;  V1 = V0 + (1 - g) B0 + g B1;  A1 = -W2 X1;
    #   (1 - am) B1 + am B0 = (1 - af) A1 + af A0, with A0 = -W2 X0 (the old state satisfies its equation)
    # -> B1 = [af A0 - am B0 + (1-af) A1] / (1-am); substitute A1 = -W2 (X0 + V0 + (1/2-b) B0 + b B1)
    c = 1 - am + (1 - af) * W2 * b
    # coefficients of B1 in terms of (X0, V0, B0)
    bx = (-af * W2 - (1 - af) * W2) / c
    bv = (-(1 - af) * W2) / c
    bb = (-am - (1 - af) * W2 * (0.5 - b)) / c
    T = np.array([[1 + b * bx, 1 + b * bv, 0.5 - b + b * bb],
                  [g * bx, 1 + g * bv, 1 - g + g * bb],
                  [bx, bv, bb]])
    return T


def ga_spectral_radius(rho_inf, hw):
    """Spectral radius of one generalised-alpha step at h w = ``hw``: 1 for hw -> 0, rho_inf for hw -> inf."""
    return float(np.max(np.abs(np.linalg.eigvals(ga_amplification_matrix(rho_inf, hw)))))


class Oscillator:
    """m x'' + k x = 0 with the system interface the integrators use (n_reduced, mass, forces, ...); also the
    integrator tests' test double."""
    n_reduced, n_constraints, length_scale = 1, 0, 1.0

    def __init__(self, omega=1.0):
        self.mass = np.array([[1.0]])
        self.k = omega ** 2

    def finalize(self):
        return self

    def initial_state(self):
        return np.array([1.0]), np.array([0.0])

    def forces(self, z, v, t, tangent=True):
        return -self.k * z, (np.array([[self.k]]) if tangent else None)

    def accelerations(self, z, v, t, Q=None):
        return -self.k * z, np.zeros(0)


def ga_decay(rho_inf, hw, n_steps=200, system=None):
    """Measured amplitude ratio per step of the library's generalised-alpha integrator on an oscillation at
    h w = ``hw``: exp of the least-squares slope of log(modal amplitude) over the steps (the modal energy
    oscillates within a step pattern, the slope does not). ``system`` None: a one-mode oscillator; else
    (system, z0, w, mode) from ``axial_bar``: the beam released in one mode, its amplitude measured by
    projection on that mode."""
    from ancf_model.integrators import GeneralizedAlpha
    if system is None:
        osc = Oscillator(1.0)
        ga = GeneralizedAlpha(osc, rho_inf=rho_inf, h_max=hw, newton_tol=1e-13)
        state = ga.initial_state()
        h = hw

        def amplitude(s):
            return math.sqrt(s.v[0] ** 2 + s.z[0] ** 2)
    else:
        sys_, z0, w, mode = system
        h = hw / w
        ga = GeneralizedAlpha(sys_, rho_inf=rho_inf, h_max=h, newton_tol=1e-12, jacobian="newton")
        state = ga.initial_state(z0=z0)
        zr = sys_.initial_state()[0]
        Mphi = sys_.mass @ mode
        norm = float(mode @ Mphi)

        def amplitude(s):
            q, qd = float(Mphi @ (s.z - zr)) / norm, float(Mphi @ s.v) / norm
            return math.sqrt(qd * qd + (w * q) ** 2)
    theory = ga_spectral_radius(rho_inf, hw)
    n = n_steps if theory >= 1 else int(min(n_steps, max(4, math.log(1e-6) / math.log(max(theory, 1e-12)))))
    logs = []
    for k in range(n + 3):
        res = ga.step(state, h)
        if not res.success:
            return math.nan
        state = res.state
        if k >= 3:                   # after the start-up of the acceleration-like variable
            logs.append(math.log(max(amplitude(state), 1e-300)))
    slope = np.polyfit(np.arange(len(logs)), np.array(logs), 1)[0]
    return float(math.exp(slope))


def axial_bar(n_elements=4, stretch=1e-6):
    """The slider-crank rod (0.304 m, E = 5e7 Pa) clamped at x = 0, free at the tip, released from a uniform
    axial stretch ``stretch`` in its highest (axial) mode: (system, z0, omega, mode) for ``ga_decay``."""
    from scipy.linalg import eig
    from ancf_model.body import FlexibleBeam
    from ancf_model.joints import Clamp
    from ancf_model.system import System
    s = System("axial_bar")
    b = s.add_body(FlexibleBeam("rod", 0.304, n_elements, 0, 5e7, 7.854e-5, 4.909e-10, 2770.0, "pinned_frame"))
    s.add_joint(Clamp(b, 0))
    s.finalize()
    K, M = linearised(s)
    w2, vec = eig(K, M)
    k = int(np.argmax(np.abs(w2)))
    mode = np.real(vec[:, k])
    zr = s.initial_state()[0]
    mode = mode / np.max(np.abs(mode))
    return s, zr + stretch * 0.304 * mode, float(np.sqrt(abs(w2[k]))), mode


def ga_step_study(models=("A", "B", "C", "D", "E"), steps=(2e-3, 5e-3, 1e-2, 2e-2, 4e-2), rho_infs=(0.9,),
                  ref=None, log=None, **params):
    """The slider-crank with generalised-alpha at large steps: status, reason, error, Newton iterations and
    Jacobians per step, for each model (paper mesh), step and rho_inf; the method at exactly each step: one
    predictor (a1 = a0), no retry or halving of a failed step, no landing on the torque's cut."""
    name = "slider-crank"
    out = mechanism(name).plot[0]
    if ref is None:
        ref = reference(name, dt_out=1e-3, **params)
    records = []
    for model in models:
        for rho in rho_infs:
            for h in steps:
                result, sim, rec = run(name, model, h_max=h, rho_inf=rho, dt_out=max(h, 1e-3),
                                       integrator_options=dict(max_halvings=0, breakpoints=False, predictor="constant"),
                                       **params)
                c = sim.integrator.counters
                rec.update(rho_inf=rho, steps=c["steps"], newton_per_step=c["newton_iterations"] / max(c["steps"], 1),
                           jacobians=c["factorizations"],
                           error=relative_error(result, ref, out) if result is not None else np.nan)
                rec["reason"] = "" if rec["status"] == "ok" else rec["status"]
                rec.pop("snapshots", None)
                records.append(rec)
                if log:
                    log(f"ga {model} rho {rho} h {h:g}: {rec['status'][:80]} error {rec['error']:.3g} "
                        f"newton/step {rec['newton_per_step']:.2f}")
    return records
