"""Where each method fails: the failure studies of ``docs/stability.md``, each failure detected and reported
with a reason.

1. Explicit methods (``explicit_limit``, ``explicit_study``): the largest stable fixed step of the scipy
   explicit methods (RK45, DOP853) and of the central-difference scheme, on the cantilever beam against the
   element length and the number of modes, compared with the estimate 2/omega_max from the largest
   eigenfrequency of the linearised system (``omega_max``) and with each method's own constant: the extent
   of its stability region along the imaginary axis (``imaginary_stability_limit``, from scipy's tableaux).
2. Generalised-alpha (``ga_spectral_radius``, ``ga_decay``, ``ga_step_study``): rho_inf = 1 against
   rho_inf < 1 at steps far beyond the axial periods: the spectral radius of one step (theory, and measured
   on the beam's unresolved axial vibration), and the slider-crank at large steps (which fail, and why).
3. Strain (``spin_strain_study``, ``elastica``, ``large_deformation_study``): the average-strain Model B
   against the full nonlinear strain (Model D) as the spin speed, and with it the axial strain, grows; the
   pinned frame (A, E) and the other formulations against the exact elastica as one element deforms more and
   more. ``crossings`` finds the load or speed at which an error passes 1 % and 10 %.
4. Too few modes and elements (``coarse_mesh_records``, ``chord_strain_diagnostic``): the error on the
   coarsest meshes (from the selection rows) and why Model B with one rod element fails.

A failure is a record with ``status`` other than "ok" and a ``reason`` (the integrator's message, "unstable:
energy grew ... ", "model error ... "). ``write_docs`` runs everything and writes docs/stability.md and the
PNGs in docs/stability/ (``python -m ancf_model.stability``; about 10 minutes here).
"""
from __future__ import annotations

import functools
import math
import os
import time

import numpy as np

from . import studies
from .mechanisms import cantilever, slider_crank
from .integrators.generalized_alpha import ga_parameters
from .simulation import Simulation

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOC = os.path.join(ROOT, "docs", "stability.md")
PNG_DIR = os.path.join(ROOT, "docs", "stability")

EXPLICIT_METHODS = ("central_difference", "RK45", "DOP853")


# ================================================================ 1. explicit methods
def linearised(system, z=None, t=0.0):
    """(K, M) of ``system`` linearised at ``z`` (default: the reference), projected on the tangent space of
    the constraints (null space of their Jacobian) when there are multiplier constraints. K is the exact
    tangent, not symmetrised (Model B's is not symmetric)."""
    system.finalize()
    z = system.initial_state()[0] if z is None else np.asarray(z, dtype=float)
    K = system.forces(z, np.zeros_like(z), t)[1]
    M = np.asarray(system.mass, dtype=float)
    if system.n_constraints:
        from scipy.linalg import null_space
        N = null_space(system.constraint_jacobian(z, t))
        K, M = N.T @ K @ N, N.T @ M @ N
    return K, M


def omega_max(system, z=None, t=0.0):
    """(omega_max [rad/s], axial share): the largest eigenfrequency of the linearised undamped system
    (sqrt of the largest |eigenvalue| of M^-1 K), and the share of that mode's kinetic energy in the x
    (for a beam along x: axial) coordinates."""
    from scipy.linalg import eig
    K, M = linearised(system, z, t)
    w2, vec = eig(K, M)
    k = int(np.argmax(np.abs(w2)))
    v = np.real_if_close(vec[:, k])
    v = np.abs(v)
    share = np.nan
    if not system.n_constraints:
        full = np.zeros(system.n_coordinates)
        full[:] = np.abs(system.full(v) - system.full(np.zeros_like(v)))
        x = full[0::2]
        share = float(np.sum(x ** 2) / np.sum(full ** 2))
    return float(np.sqrt(np.abs(w2[k]))), share


def _tableau(method):
    import scipy.integrate as si
    cls = getattr(si, method)
    b = np.array(cls.B, dtype=float)
    s = b.size
    A = np.zeros((s, s))
    A0 = np.array(cls.A, dtype=float)
    A[:min(s, A0.shape[0]), :min(s, A0.shape[1])] = A0[:s, :s]
    return A, b


def amplification(method, y):
    """|R(i y)|: the amplification of one step of ``method`` on x' = i omega x at h omega = y."""
    if method == "central_difference":
        # x_{n+1} - (2 - y^2) x_n + x_{n-1} = 0: |root| = 1 for y <= 2, else > 1
        disc = (2 - y * y) ** 2 - 4
        return 1.0 if disc <= 0 else float(max(abs((2 - y * y + s * math.sqrt(disc)) / 2) for s in (1, -1)))
    A, b = _tableau(method)
    z = 1j * y
    return float(abs(1 + z * b @ np.linalg.solve(np.eye(b.size) - z * A, np.ones(b.size))))


@functools.lru_cache(maxsize=None)
def imaginary_stability_limit(method, n_steps=2000, growth=10.0):
    """The largest h omega at which ``n_steps`` steps on an undamped oscillation grow its amplitude by less
    than ``growth``: the first y with |R(iy)|^n_steps > growth. Central difference: 2 (exact, for any
    horizon); DOP853: 5.96 (|R| <= 1 up to there); RK45 has no interval of |R| <= 1 beyond y = 1.0 but grows
    slowly (3 % per step at y = 2), so its limit depends on the horizon."""
    if method == "central_difference":
        return 2.0
    limit = math.log(growth) / n_steps
    y, dy = 0.0, 1e-3
    while y < 20:
        y += dy
        if math.log(max(amplification(method, y), 1e-300)) > limit:
            lo, hi = y - dy, y
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                if math.log(amplification(method, mid)) > limit:
                    hi = mid
                else:
                    lo = mid
            return lo
    return math.inf


def _central_difference(system, z0, v0, h, n_steps, check_every, e_limit):
    """Fixed-step central difference (leapfrog, velocity form) on M z'' = Q(z): the classical explicit
    scheme of structural dynamics, stable for h omega_max <= 2."""
    L = np.linalg.cholesky(system.mass)
    from scipy.linalg import cho_solve
    z, v = z0.copy(), v0.copy()
    zero = np.zeros_like(z)
    a = cho_solve((L, True), system.forces(z, zero, 0.0, tangent=False)[0])
    for n in range(1, n_steps + 1):
        v_half = v + 0.5 * h * a
        z = z + h * v_half
        a = cho_solve((L, True), system.forces(z, zero, n * h, tangent=False)[0])
        v = v_half + 0.5 * h * a
        if n % check_every == 0 or n == n_steps:
            ok, e = _energy_ok(system, z, v, e_limit)
            if not ok:
                return False, n * h, e
    return True, n_steps * h, system.mechanical_energy(z, v)


def _energy_ok(system, z, v, e_limit):
    if not (np.all(np.isfinite(z)) and np.all(np.isfinite(v))):
        return False, math.inf
    e = system.mechanical_energy(z, v)
    return bool(np.isfinite(e) and e <= e_limit), e


def explicit_run(system, method, h, n_steps=2000, amplitude=1e-6, growth=100.0, seed=0, chunks=20):
    """Integrate ``system`` (no multiplier constraints, conservative) from its reference state with small
    random velocities (tip-speed scale ``amplitude`` x length scale / s, every mode excited) for ``n_steps``
    fixed steps h. Unstable when the mechanical energy grows by more than ``growth`` (an undamped
    conservative system keeps it) or becomes non-finite. RK45/DOP853: scipy's solvers with max_step = h and
    tolerances so loose that every step is accepted at h (a fixed-step run of their tableaux).

    Returns dict(method, h, status "ok" or "unstable", reason, energy_ratio, steps)."""
    from .integrators import ScipyIVP
    from .integrators.base import IntegratorState
    system.finalize()
    rng = np.random.default_rng(seed)
    z0 = system.initial_state()[0]
    v0 = amplitude * system.length_scale * rng.standard_normal(z0.size)
    e0 = system.mechanical_energy(z0, v0)
    e_limit = growth * e0
    rec = dict(method=method, h=float(h), steps=n_steps)
    if method == "central_difference":
        ok, t_end, e = _central_difference(system, z0, v0, h, n_steps, max(1, n_steps // chunks), e_limit)
    else:
        integ = ScipyIVP(system, method=method, h_max=h, tol=1e8)
        state = IntegratorState(0.0, z0, v0, np.zeros_like(z0), np.zeros(0))
        per = max(1, n_steps // chunks)
        ok, t_end, e = True, 0.0, e0
        done = 0
        while done < n_steps:
            k = min(per, n_steps - done)
            res = integ.advance(state, state.t + k * h)
            done += k
            if not res.success:
                ok, t_end, e = False, state.t, math.inf
                rec["reason"] = f"unstable: {res.message}"
                break
            state = res.state
            ok, e = _energy_ok(system, state.z, state.v, e_limit)
            t_end = state.t
            if not ok:
                break
    rec["energy_ratio"] = float(e / e0) if np.isfinite(e) else math.inf
    if ok:
        rec.update(status="ok", reason="")
    else:
        rec["status"] = "unstable"
        rec.setdefault("reason", f"unstable: energy grew {rec['energy_ratio']:.3g}x (limit {growth:g}x) by "
                                 f"t = {t_end:.4g} s ({int(round(t_end / h))} steps of h = {h:.4g} s)")
    return rec


def explicit_limit(system, method, n_steps=2000, growth=100.0, rel_tol=0.02, w_max=None, seed=0):
    """The largest stable fixed step of ``method`` on ``system`` by bisection between a stable and an
    unstable step (found from the estimate 2/omega_max), to ``rel_tol``.

    Returns dict(method, omega_max, axial_share, estimate_2 = 2/omega_max, estimate_method =
    imaginary_stability_limit/omega_max, h_stable, h_unstable, h_limit (their geometric mean), reason (why
    h_unstable failed), runs)."""
    if w_max is None:
        w_max, share = omega_max(system)
    else:
        share = np.nan
    est2 = 2.0 / w_max
    beta = imaginary_stability_limit(method, n_steps, math.sqrt(growth))
    runs = []

    def stable(h):
        rec = explicit_run(system, method, h, n_steps=n_steps, growth=growth, seed=seed)
        runs.append(rec)
        return rec["status"] == "ok", rec

    lo, hi, why = None, None, ""
    h = est2
    for _ in range(12):                         # bracket: factors of 2 around 2/omega_max
        ok, rec = stable(h)
        if ok:
            lo = h
            if hi is not None:
                break
            h *= 2.0
        else:
            hi, why = h, rec["reason"]
            if lo is not None:
                break
            h /= 2.0
    if lo is None or hi is None:
        return dict(method=method, omega_max=w_max, axial_share=share, estimate_2=est2, estimate_method=beta / w_max,
                    h_stable=lo, h_unstable=hi, h_limit=math.nan, reason="no bracket found", runs=runs)
    while hi / lo > 1 + rel_tol:
        mid = math.sqrt(lo * hi)
        ok, rec = stable(mid)
        if ok:
            lo = mid
        else:
            hi, why = mid, rec["reason"]
    return dict(method=method, omega_max=w_max, axial_share=share, estimate_2=est2, estimate_method=beta / w_max,
                beta=beta, h_stable=lo, h_unstable=hi, h_limit=math.sqrt(lo * hi), reason=why, runs=runs)


def explicit_study(elements=(1, 2, 4, 8, 16), modes=(0, 1, 2, 3), methods=EXPLICIT_METHODS,
                   formulation="pinned_frame", n_steps=2000, log=None):
    """``explicit_limit`` on the unloaded cantilever beam (the paper's, L = 2.4 m) for every mesh: records
    with elements, modes, element length, coordinates, omega_max and the limits."""
    records = []
    for n_el in elements:
        for k in modes:
            system = cantilever("A", formulation=formulation, elements=n_el, modes=k, F0=0.0)
            w, share = omega_max(system)
            for method in methods:
                t0 = time.process_time()
                r = explicit_limit(system, method, n_steps=n_steps, w_max=w)
                r.update(elements=n_el, modes=k, element_length=2.4 / n_el, coordinates=system.n_coordinates,
                         axial_share=share, formulation=formulation, cpu_time=time.process_time() - t0)
                r.pop("runs")
                records.append(r)
                if log:
                    log(f"explicit {method:18s} {n_el:2d} el {k} modes  omega_max {w:9.1f}  limit {r['h_limit']:.4g} "
                        f"(2/w {r['estimate_2']:.4g}, beta/w {r['estimate_method']:.4g})  {r['reason'][:60]}")
    return records


def adaptive_step_check(mechanism="slider-crank", model="B", method="DOP853", tol=1e-4, t_end=0.3):
    """An adaptive explicit run on a mechanism: its mean accepted step against the fixed-step limit
    imaginary_stability_limit(method)/omega_max (with error control the step settles at the stability
    boundary when the fast modes are unresolved)."""
    result, sim, rec = studies.run(mechanism, model, t_end=t_end, method=method, tol=tol, dt_out=t_end / 10,
                                   h_max=t_end)
    w, share = omega_max(sim.system)
    steps = sim.integrator.counters["steps"]
    beta = imaginary_stability_limit(method, max(steps, 1), 10.0)
    return dict(mechanism=mechanism, model=model, method=method, tol=tol, t_end=t_end, steps=steps,
                mean_step=t_end / max(steps, 1), omega_max=w, estimate_method=beta / w, estimate_2=2.0 / w,
                status=rec["status"], cpu_time=rec["cpu_time"])


# ================================================================ 2. generalised-alpha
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
    from .integrators import GeneralizedAlpha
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
    from .body import FlexibleBeam
    from .joints import Clamp
    from .system import System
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
    Jacobians per step, for each model (paper mesh), step and rho_inf."""
    name = "slider-crank"
    out = studies.mechanism(name).plot[0]
    if ref is None:
        from .selection import reference_run
        ref = reference_run(name, dt_out=1e-3, **params)
    records = []
    for model in models:
        for rho in rho_infs:
            for h in steps:
                result, sim, rec = studies.run(name, model, h_max=h, rho_inf=rho, dt_out=max(h, 1e-3), **params)
                c = sim.integrator.counters
                rec.update(rho_inf=rho, steps=c["steps"], newton_per_step=c["newton_iterations"] / max(c["steps"], 1),
                           jacobians=c["factorizations"],
                           error=studies.relative_error(result, ref, out) if result is not None else np.nan)
                rec["reason"] = "" if rec["status"] == "ok" else rec["status"]
                rec.pop("snapshots", None)
                records.append(rec)
                if log:
                    log(f"ga {model} rho {rho} h {h:g}: {rec['status'][:80]} error {rec['error']:.3g} "
                        f"newton/step {rec['newton_per_step']:.2f}")
    return records


# ================================================================ 3. strain and large deformation
def crossings(xs, errors, thresholds=(0.01, 0.1)):
    """{threshold: the x at which ``errors`` (sampled at ascending ``xs``) first exceeds it}, by log-log
    interpolation between the samples; None if it never does, xs[0] (marked "<=") if it already does at the
    first sample. A failed run (nan/inf error) counts as exceeding."""
    out = {}
    e = [math.inf if not np.isfinite(v) else v for v in errors]
    for thr in thresholds:
        hit = None
        for i, (x, v) in enumerate(zip(xs, e)):
            if v > thr:
                if i == 0:
                    hit = ("<=", x)
                elif not np.isfinite(v):
                    hit = ("~", x)
                else:
                    x0, v0 = xs[i - 1], max(e[i - 1], 1e-300)
                    f = (math.log(thr) - math.log(v0)) / (math.log(v) - math.log(v0))
                    hit = ("~", math.exp(math.log(x0) + f * (math.log(x) - math.log(x0))))
                break
        out[thr] = hit
    return out


def elastica(alpha, n=2001):
    """The inextensible cantilever (clamped at x = 0 along +x) under a dead tip load P downward,
    alpha = P L^2 / EI: EI theta'' = P cos(theta), theta(0) = 0, theta'(L) = 0 (shooting on theta'(0)).
    Returns (x_tip/L, y_tip/L, theta_tip): the exact large-deflection solution the beam models converge to
    (the axial strain P/EA of these cases is below 1e-5)."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    def shoot(k0):
        sol = solve_ivp(lambda s, y: [y[1], alpha * math.cos(y[0]), math.cos(y[0]), math.sin(y[0])],
                        (0.0, 1.0), [0.0, k0, 0.0, 0.0], rtol=1e-12, atol=1e-14, method="DOP853")
        return sol.y[:, -1]

    # the root curvature theta'(0) = -alpha x_tip/L lies in [-alpha, 0]; scan from -alpha for the first sign
    # change of theta'(L) (from 0 upward the beam can curl past 90 degrees: another, unphysical root)
    ks = -alpha * np.linspace(1.0, 0.0, 101)
    f = [shoot(k)[1] for k in ks]
    i = next(j for j in range(100) if f[j] <= 0.0 < f[j + 1] or f[j] == 0.0)
    k0 = brentq(lambda k: shoot(k)[1], ks[i], ks[i + 1], xtol=1e-14, rtol=1e-14, maxiter=200)
    th, _, x, y = shoot(k0)
    return float(x), float(y), float(th)


def static_tip(formulation, elements, modes, alpha, load_steps=None, length=2.4, **params):
    """Static tip position of the paper's cantilever beam (L = 2.4 m, E = 1e6 Pa, A = 0.0018 m^2,
    I = 1.215e-8 m^4) clamped along +x under the dead tip load P = alpha EI / L^2 downward:
    (x_tip/L, y_tip/L, status). The load is applied in ``load_steps`` increments (default 4 alpha, at
    least 4); a Newton failure is the status, with its reason."""
    from .body import FlexibleBeam
    from .joints import Clamp
    from .loads import PointForce
    from .system import System
    E, A = params.get("E", 1.0e6), params.get("area", 0.0018)
    I, rho = params.get("second_moment", 1.215e-8), params.get("density", 2770.0)
    P = alpha * E * I / length ** 2
    load_steps = load_steps or max(4, int(math.ceil(4 * alpha)))
    s = System("cantilever_static")
    b = s.add_body(FlexibleBeam("beam", length, elements, modes, E, A, I, rho, formulation))
    s.add_joint(Clamp(b, 0))
    s.add_load(PointForce(b, length, 0.0, -P))
    s.finalize()
    try:
        z = s.solve_static(load_steps=load_steps, max_iter=60)
    except (RuntimeError, np.linalg.LinAlgError) as exc:
        return math.nan, math.nan, f"failed: {exc}"
    q = s.full(z)
    x, y = b.position(q[s.index(b, 0):s.index(b, 0) + b.n_coordinates], length)
    return float(x / length), float(y / length), "ok"


def large_deformation_study(alphas=(0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0),
                            meshes=(("pinned_frame", 1, 0), ("pinned_frame", 1, 2), ("pinned_frame", 2, 0),
                                    ("pinned_frame", 4, 0), ("cma_average_strain", 1, 2), ("cma_average_strain", 2, 2),
                                    ("cma_takahashi_shimizu", 1, 2), ("cma_nonlinear_strain", 1, 2),
                                    ("cma_takahashi_shimizu", 2, 2), ("cma_nonlinear_strain", 2, 2)), log=None):
    """Each formulation on coarse meshes against the elastica, as the tip load alpha = P L^2/EI grows: the
    error of the tip displacement |r - r_exact| / |r_exact - r_0|, the exact tip rotation, the status."""
    exact = {a: elastica(a) for a in alphas}
    records = []
    for formulation, n_el, k in meshes:
        for a in alphas:
            x, y, status = static_tip(formulation, n_el, k, a)
            xe, ye, th = exact[a]
            err = math.hypot(x - xe, y - ye) / math.hypot(xe - 1.0, ye) if status == "ok" else math.nan
            records.append(dict(formulation=formulation, model=_model_letter(formulation, k), elements=n_el, modes=k,
                                alpha=a, tip_rotation=th, x=x, y=y, x_exact=xe, y_exact=ye, error=err, status=status,
                                reason="" if status == "ok" else status))
            if log:
                log(f"elastica {formulation:22s} {n_el} el {k} modes alpha {a:5g}: error {err:.3g} {status[:60]}")
    return records


def _model_letter(formulation, modes):
    from .selection import model_letter
    return model_letter(formulation, modes)


SPIN_MODELS = (("B", 2, 2), ("D", 5, 0), ("C", 2, 2), ("A", 2, 2), ("E", 5, 0), ("B", 8, 2))


def spin_strain_study(speeds=(2.0, 6.0, 15.0, 30.0, 60.0, 100.0, 150.0, 200.0), models=SPIN_MODELS, case="simo",
                      t_end=30.0, log=None):
    """The spin-up (Eq. 56, T_s = 15 s) at growing final speeds omega_s: each model (letter, elements, modes)
    against the Green-Lagrange reference (Model D, 16 elements) at the same speed and step
    h = min(5 ms, 0.05 rad / omega_s). The root axial strain of the steady spin is rho w^2 L^2 / (2 E).
    Records: speed, strain, model, mesh, errors of the tip longitudinal (steady extension) and transverse
    deflections, status."""
    from .mechanisms import SPIN_UP_CASES
    p = SPIN_UP_CASES[case]
    name = f"spin-up-{case}"
    records = []
    for w in speeds:
        h = min(5e-3, 0.05 / w)
        dt_out = 0.05
        ref, _, rec = studies.run(name, "D", t_end=t_end, dt_out=dt_out, h_max=h, elements=16, modes=0, omega_s=w)
        strain = p["density"] * w * w * p["length"] ** 2 / (2 * p["E"])
        if ref is None:
            records.append(dict(speed=w, strain=strain, model="reference", status=rec["status"], reason=rec["status"]))
            continue
        fine, _, _ = studies.run(name, "D", t_end=t_end, dt_out=dt_out, h_max=h, elements=32, modes=0, omega_s=w)
        check = {o: (studies.relative_error(ref, fine, o) if fine is not None else np.nan)
                 for o in ("tip_longitudinal_deflection", "tip_transverse_deflection")}
        for model, n_el, k in models:
            result, sim, rec = studies.run(name, model, t_end=t_end, dt_out=dt_out, h_max=h, elements=n_el, modes=k,
                                           omega_s=w)
            ok = result is not None
            r = dict(speed=w, strain=strain, h=h, model=model, elements=n_el, modes=k, status=rec["status"],
                     reason="" if ok else rec["status"], cpu_time=rec["cpu_time"],
                     error_longitudinal=studies.relative_error(result, ref, "tip_longitudinal_deflection") if ok else np.nan,
                     error_transverse=studies.relative_error(result, ref, "tip_transverse_deflection") if ok else np.nan,
                     extension=float(np.mean(ref["tip_longitudinal_deflection"][ref["t"] >= 20.0])),
                     ref_check_longitudinal=check["tip_longitudinal_deflection"],
                     ref_check_transverse=check["tip_transverse_deflection"])
            records.append(r)
            if log:
                log(f"spin {w:6.1f} rad/s strain {strain:.2e} {model} {n_el} el {k} m: long {r['error_longitudinal']:.3g} "
                    f"trans {r['error_transverse']:.3g} {rec['status'][:60]}")
    return records


# ================================================================ 4. too few modes and elements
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
    from . import selection
    path = path or selection.study_file("slider-crank")
    rows = selection.read_records(path)
    out = {}
    for r in rows:
        if (r["output"] == "rod_midpoint_deflection" and r["fmu_step"] is None and not r.get("case")
                and abs(r["h_max"] - h) < 1e-12):
            out.setdefault(r["formulation"], []).append((r["elements"], r["modes"], r["error"], r["coordinates"],
                                                         r["status"]))
    return out


# ================================================================ the document
def run_all(log=print, quick=False, out=None, save=None):
    """Run every study of this module; returns a dict of their records (what ``write_docs`` charts).
    ``out``: results already computed (their studies are skipped); ``save(out)`` after each study."""
    from .selection import reference_run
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
    step("sc_omega_max", lambda: {m: omega_max(studies.build("slider-crank", m))[0] for m in "ABCDE"})
    step("sc_reference", lambda: reference_run("slider-crank", dt_out=1e-3))
    ref = out["sc_reference"]
    step("ga_steps", lambda: ga_step_study(steps=(2e-3, 5e-3, 1e-2, 2e-2, 4e-2), rho_infs=(1.0, 0.9, 0.5, 0.0),
                                           ref=ref, log=log))
    stiff = dict(E_crank=1e11, E_rod=5e9)
    step("ga_stiff", lambda: ga_step_study(models=("B", "D"), steps=(1e-3, 2e-3, 5e-3, 1e-2), rho_infs=(1.0, 0.9, 0.5),
                                           ref=reference_run("slider-crank", dt_out=1e-3, **stiff), log=log, **stiff))
    step("elastica", lambda: large_deformation_study(log=log))
    step("spin", lambda: spin_strain_study(speeds=(2.0, 6.0, 30.0, 100.0) if quick else
                                           (2.0, 6.0, 15.0, 30.0, 60.0, 100.0, 150.0, 200.0), log=log))
    step("coarse", coarse_mesh_records)
    step("spectra", lambda: {key: spectrum(*key) for key in (("B", 1, 2), ("C", 1, 2), ("B", 2, 2), ("E", 16, 0))})
    step("chord", chord_strain_diagnostic)

    def coarse_runs():
        r1, _, _ = studies.run("slider-crank", "B", elements=1, modes=2, h_max=2.5e-4, dt_out=1e-3)
        r2, _, _ = studies.run("slider-crank", "C", elements=1, modes=2, h_max=2.5e-4, dt_out=1e-3)
        return {"reference": ref, "B, 1 el, 2 modes": r1, "C, 1 el, 2 modes": r2}
    step("coarse_runs", coarse_runs)
    return out


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _fmt_cross(c):
    if c is None:
        return "not passed"
    how, x = c
    return f"{how} {x:.3g}" if how == "<=" else f"{x:.3g}"


def write_docs(results, doc=DOC, png_dir=PNG_DIR):
    """docs/stability.md and its PNGs from ``run_all``'s results."""
    plt = _plt()
    os.makedirs(png_dir, exist_ok=True)
    rel = os.path.relpath(png_dir, os.path.dirname(doc))
    md = ["# Where each method fails", "",
          "Generated by `python -m ancf_model.stability` (ancf_model/stability.py), which runs every study "
          "below and writes this page and its charts. Each failure is detected and reported with a reason: "
          "the integrator's message (a Newton failure), `unstable: energy grew ...` (an explicit method), "
          "or the measured model error against a converged or exact reference. Errors are relative to the "
          "peak of the reference output (max over the run), as in the work-precision study.", ""]

    # ---------------------------------------------------------- 1. explicit
    ex = results["explicit"]
    methods = sorted({r["method"] for r in ex}, key=EXPLICIT_METHODS.index)
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.6))
    for k in sorted({r["modes"] for r in ex}):
        rows = [r for r in ex if r["modes"] == k and r["method"] == methods[0]]
        ax[0].loglog([r["element_length"] for r in rows], [r["omega_max"] for r in rows], "o-", label=f"{k} modes")
    ax[0].set_xlabel("element length [m]")
    ax[0].set_ylabel("omega_max [rad/s]")
    ax[0].set_title("Largest eigenfrequency, cantilever (pinned frame)")
    ax[0].legend()
    ax[0].grid(True, which="both", alpha=0.3)
    marks = {"central_difference": "s", "RK45": "o", "DOP853": "^"}
    for m in methods:
        rows = [r for r in ex if r["method"] == m]
        ax[1].loglog([r["estimate_2"] for r in rows], [r["h_limit"] for r in rows], marks[m], label=f"{m} measured")
    lo = min(r["estimate_2"] for r in ex) / 1.5
    hi = max(r["estimate_2"] for r in ex) * 1.5
    xs = np.array([lo, hi])
    for m, ls in zip(methods, (":", "--", "-.")):
        beta = imaginary_stability_limit(m, 2000, 10.0)
        ax[1].loglog(xs, xs * beta / 2, ls, color="grey", lw=1, label=f"{beta:.3g}/omega_max ({m})")
    ax[1].set_xlabel("estimate 2/omega_max [s]")
    ax[1].set_ylabel("largest stable fixed step [s]")
    ax[1].set_title("Measured limit against the estimate")
    ax[1].legend(fontsize=8)
    ax[1].grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(png_dir, "explicit.png"), dpi=110)
    plt.close(fig)
    ratios = {m: [r["h_limit"] * r["omega_max"] for r in ex if r["method"] == m] for m in methods}
    one = {(r["elements"], r["modes"]): r["omega_max"] for r in ex if r["method"] == methods[0]}
    els = sorted({e for e, _ in one})
    mds = sorted({k for _, k in one})
    el_factor = [one[(els[i + 1], k)] / one[(els[i], k)] for i in range(len(els) - 1) for k in mds]
    mode_factor = {k: np.mean([one[(e, k)] / one[(e, 0)] for e in els]) for k in mds}
    shares = [r["axial_share"] for r in ex if r["method"] == methods[0]]
    md += ["## 1. Explicit methods: the largest stable step", "",
           f"![explicit]({rel}/explicit.png)", "",
           "The unloaded cantilever of the paper (L = 2.4 m, E = 1e6 Pa, pinned frame, A with modes, E without) "
           "is started from its reference state with small random velocities (every mode excited) and integrated "
           "with fixed steps for 2000 steps; a step is unstable when the mechanical energy of this undamped, "
           "conservative system grows 100-fold (`explicit_limit` bisects to 2 %). RK45 and DOP853 are scipy's "
           "solvers with max_step = h and tolerances so loose that every step is accepted at h; the central "
           "difference (leapfrog) is the classical explicit scheme of structural dynamics, run by the study itself. "
           "omega_max is the largest eigenfrequency of the linearised system (`omega_max`: "
           "sqrt of the largest |eigenvalue| of M^-1 K, the exact tangent, not symmetrised).", "",
           "| elements | modes | element length [m] | omega_max [rad/s] | " +
           " | ".join(f"{m} limit [s]" for m in methods) + " | 2/omega_max [s] |",
           "|---|---|---|---|" + "---|" * len(methods) + "---|"]
    for e in els:
        for k in mds:
            rows = {r["method"]: r for r in ex if r["elements"] == e and r["modes"] == k}
            r0 = rows[methods[0]]
            md.append(f"| {e} | {k} | {r0['element_length']:.3g} | {r0['omega_max']:.4g} | " +
                      " | ".join(f"{rows[m]['h_limit']:.3g}" for m in methods) + f" | {r0['estimate_2']:.3g} |")
    betas = {m: imaginary_stability_limit(m, 2000, 10.0) for m in methods}
    md += ["", "* **The estimate.** Measured h_limit x omega_max: " + "; ".join(
        f"{m} {min(v):.3g}-{max(v):.3g}" for m, v in ratios.items()) + ". The central difference fails at "
           "2/omega_max, as its analysis says. Each Runge-Kutta method has its own constant, the extent of its "
           "stability region along the imaginary axis (`imaginary_stability_limit`, from scipy's tableaux): "
           f"DOP853 {betas.get('DOP853', float('nan')):.3g} (|R(iy)| <= 1 up to there), so it steps "
           f"{betas.get('DOP853', float('nan')) / 2:.2g} times 2/omega_max; RK45 has |R(iy)| > 1 already from "
           "y = 1.0, but grows by only 2e-6 per step there and 3 % per step at y = 2, so its limit depends on the "
           f"horizon: {betas.get('RK45', float('nan')):.3g}/omega_max for amplitude growth 10 in 2000 steps. "
           "2/omega_max is therefore within a factor of 2 of the measured limit for the central difference and "
           "RK45, and a factor 3 below it for DOP853; the method's own constant over omega_max predicts the "
           "measured limits to within " + ", ".join(
               f"{100 * max(abs(r['h_limit'] / r['estimate_method'] - 1) for r in ex if r['method'] == m):.2g} % ({m})"
               for m in methods) + " (RK45 steps further than its estimate because the random start puts only part "
           "of the energy into the fastest mode). Tested: the 2/omega_max estimate within a factor of 2 "
           "(central difference, RK45), the method's constant within 20 % (all three).",
           f"* **What raises omega_max.** Halving the element length multiplies omega_max by "
           f"{min(el_factor):.3g}-{max(el_factor):.3g}: it is the axial branch, omega ~ c/l_e (c = sqrt(E/rho) = "
           f"{math.sqrt(1e6 / 2770):.3g} m/s); {100 * min(shares):.0f}" + (f"-{100 * max(shares):.0f}" if round(100 * max(shares))
           != round(100 * min(shares)) else "") + " % of that mode's "
           "kinetic energy is in the axial (x) coordinates. Each mode raises it further, by a factor of " +
           ", ".join(f"{mode_factor[k]:.2f} ({k} mode{'s' if k > 1 else ''})" for k in mds if k) +
           " on average over the meshes: the clamped-clamped mode shapes interpolate the axial displacement too "
           "(Eq. 2), and mode k adds an axial field of wavenumber lambda_k / l_e. Bending never sets omega_max "
           "here: its frequencies scale with r c lambda_k^2 / l_e^2 and the radius of gyration r = "
           f"{math.sqrt(1.215e-8 / 0.0018) * 1e3:.2g} mm is small against every element length."]
    exb = results.get("explicit_B") or []
    if exb:
        md.append("* **Model B is the exception**: its average strain gives the slopes no axial stiffness "
                  "(only the chord carries it), so its omega_max is " + ", ".join(
                      f"{r['omega_max']:.3g} rad/s ({r['elements']} el, {r['modes']} modes; DOP853 limit "
                      f"{r['h_limit']:.3g} s)" for r in exb) +
                  " against the pinned frame's " + ", ".join(
                      f"{one.get((r['elements'], r['modes']), float('nan')):.3g}" for r in exb) +
                  " rad/s. That is why, of all models, only B finished the slider-crank with the scipy methods.")
    for a in results.get("adaptive", []):
        md.append(f"* **With error control** (DOP853, tol {a['tol']:g}, slider-crank Model {a['model']}, "
                  f"0..{a['t_end']:g} s): {a['steps']} steps, mean step {a['mean_step']:.3g} s, against the fixed-step "
                  f"limit {a['estimate_method']:.3g} s = {betas.get('DOP853', 5.96):.3g}/omega_max (omega_max = "
                  f"{a['omega_max']:.4g} rad/s): the accepted steps average {a['mean_step'] / a['estimate_method']:.2f} "
                  "of the stability limit; the error control, which sees the unresolved axial oscillation, keeps "
                  "them at or below it, far below what the motion needs. "
                  f"CPU {a['cpu_time']:.2f} s for {a['t_end']:g} s of motion.")
    md.append("")

    # ---------------------------------------------------------- 2. generalised-alpha
    hws = results["ga_hws"]
    fig, ax = plt.subplots(1, 1, figsize=(7.5, 4.6))
    for (rho, curve), style in zip(results["ga_theory"].items(), ("-", "--", "-.", ":")):
        ax.semilogx(hws, curve, style, label=f"rho_inf = {rho:g}, theory")
        pts = results["ga_measured"][rho]
        ax.semilogx([p[0] for p in pts], [p[1] for p in pts], "o", mfc="none", color="k", ms=6)
        ax.semilogx([p[0] for p in pts], [p[2] for p in pts], "x", color="tab:red", ms=6)
    ax.plot([], [], "o", mfc="none", color="k", label="measured: oscillator")
    ax.plot([], [], "x", color="tab:red", label="measured: the rod's highest axial mode")
    for h, ls in ((1e-3, ":"), (1e-2, "--")):
        w = results["sc_omega_max"]["D"]
        ax.axvline(h * w, color="grey", ls=ls, lw=1)
        ax.text(h * w, 0.05, f" slider-crank D\n h = {h * 1e3:g} ms", fontsize=8)
    ax.set_xlabel("h omega")
    ax.set_ylabel("spectral radius of one step")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title("Generalised-alpha: damping of unresolved modes")
    fig.tight_layout()
    fig.savefig(os.path.join(png_dir, "generalized_alpha.png"), dpi=110)
    plt.close(fig)
    wmax = results["sc_omega_max"]
    md += ["## 2. Generalised-alpha: rho_inf = 1 against rho_inf < 1 at large steps", "",
           f"![generalised-alpha]({rel}/generalized_alpha.png)", "",
           "Lines: the spectral radius of one step on x'' = -w^2 x, from the method's equations "
           "(`ga_amplification_matrix`, Arnold-Bruls form with the library's parameters). Circles: the library's "
           "integrator on that oscillator; crosses: on the slider-crank rod (4 elements, clamped) released in "
           f"its highest mode (axial, omega = {results['ga_bar_omega']:.4g} rad/s), its amplitude measured by "
           "projection on the mode (`ga_decay`). With rho_inf = 1 nothing is damped at any step; with rho_inf < 1 "
           "the unresolved modes lose the factor rho_inf per step. The rod's axial modes are unresolved at every "
           "practical step: omega_max of the slider-crank = " + ", ".join(f"{m} {w:.3g}" for m, w in wmax.items()) +
           " rad/s, so h omega_max = " + f"{1e-3 * wmax['D']:.3g}" + " at 1 ms (Model D).", "",
           "The slider-crank (paper meshes) at large steps; errors against the converged reference:", "",
           "| model | h [ms] | " + " | ".join(f"rho_inf {rho:g}" for rho in (1.0, 0.9, 0.5, 0.0)) + " |",
           "|---|---|---|---|---|---|"]
    steps_rec = results["ga_steps"]

    def cell(r):
        if r["status"] != "ok":
            return "**fails**: " + r["status"].replace("simulation failed: ", "")[:70]
        return f"{100 * r['error']:.3g} %, {r['newton_per_step']:.1f} it/step"
    for model in "ABCDE":
        for h in sorted({r["h_max"] for r in steps_rec}):
            rows = {r["rho_inf"]: r for r in steps_rec if r["model"] == model and r["h_max"] == h}
            md.append(f"| {model} | {h * 1e3:g} | " + " | ".join(cell(rows[rho]) for rho in (1.0, 0.9, 0.5, 0.0)) + " |")
    fails = {rho: sorted({(r["model"], r["h_max"]) for r in steps_rec if r["rho_inf"] == rho and r["status"] != "ok"})
             for rho in (1.0, 0.9, 0.5, 0.0)}
    md += ["", "* **rho_inf = 1** fails the Newton iteration at " + (", ".join(
        f"{m} {h * 1e3:g} ms" for m, h in fails[1.0]) or "no step") + "; **rho_inf = 0.9** at " + (", ".join(
        f"{m} {h * 1e3:g} ms" for m, h in fails[0.9]) or "no step") + "; rho_inf = 0.5 at " + (", ".join(
        f"{m} {h * 1e3:g} ms" for m, h in fails[0.5]) or "no step") + "; rho_inf = 0 at " + (", ".join(
        f"{m} {h * 1e3:g} ms" for m, h in fails[0.0]) or "no step") + ". The undamped axial modes, excited at second "
           "order by the bending and by the torque cut at 0.7 s, keep their energy with rho_inf = 1, and the "
           "Newton iteration on the stiff axial equations at h omega ~ 100-1000 stalls; numerical damping removes "
           "them within a few steps. Fewer Newton iterations per step with smaller rho_inf say the same.",
           "* **Re-measured after the Newton fix:** with the default rho_inf = 0.9 every model now runs at "
           "h = 10 ms and 20 ms (both failed before); " + (", ".join(f"{m} at {h * 1e3:g} ms" for m, h in fails[0.9])
                                                            or "none") + " still fail(s). "
           "Running is not being right: with rho_inf = 0.9 the models are " + ", ".join(
               f"{100 * min(r['error'] for r in steps_rec if r['rho_inf'] == 0.9 and r['h_max'] == h and r['status'] == 'ok'):.3g}"
               f"-{100 * max(r['error'] for r in steps_rec if r['rho_inf'] == 0.9 and r['h_max'] == h and r['status'] == 'ok'):.3g} % "
               f"off at {h * 1e3:g} ms" for h in sorted({r['h_max'] for r in steps_rec})) +
           ": the 3 % of the FMU defaults needs h <= 2 ms (Model B: 1 ms)."]
    stiff = results.get("ga_stiff") or []
    if stiff:
        md += ["", "Both links 100 times stiffer (E_crank = 1e11 Pa, E_rod = 5e9 Pa; the axial frequencies 10 times "
               "higher), against the reference of that mechanism. rho_inf = 1 fails at 10 ms (B), where the default "
               "0.9 now runs; but the rod deflection, 100 times smaller, is then carried by vibration that no "
               "step here resolves (27-51 % off at 1-10 ms), so this case shows only the stability side:", "",
               "| model | h [ms] | rho_inf 1 | rho_inf 0.9 | rho_inf 0.5 |", "|---|---|---|---|---|"]
        for model in sorted({r["model"] for r in stiff}):
            for h in sorted({r["h_max"] for r in stiff}):
                rows = {r["rho_inf"]: r for r in stiff if r["model"] == model and r["h_max"] == h}
                md.append(f"| {model} | {h * 1e3:g} | " + " | ".join(cell(rows[rho]) for rho in (1.0, 0.9, 0.5)) + " |")
    md.append("")

    # ---------------------------------------------------------- 3a. spin strain
    spin = [r for r in results["spin"] if r.get("model") != "reference"]
    keys = list(dict.fromkeys((r["model"], r["elements"], r["modes"]) for r in spin))
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.6))
    for key in keys:
        rows = sorted([r for r in spin if (r["model"], r["elements"], r["modes"]) == key], key=lambda r: r["speed"])
        lab = f"{key[0]}, {key[1]} el" + (f", {key[2]} modes" if key[2] else "")
        for a, field in zip(ax, ("error_longitudinal", "error_transverse")):
            a.loglog([r["strain"] for r in rows], [r[field] for r in rows], "o-", label=lab)
    for a, what in zip(ax, ("tip longitudinal deflection (steady extension)", "tip transverse deflection")):
        for thr in (0.01, 0.1):
            a.axhline(thr, color="grey", ls=":", lw=1)
        a.set_xlabel("root axial strain of the steady spin, rho w^2 L^2 / (2E)")
        a.set_ylabel("error against Model D, 16 el")
        a.set_title(what, fontsize=10)
        a.grid(True, which="both", alpha=0.3)
    ax[0].legend(fontsize=8)
    fig.suptitle("Spin-up (Simo & Vu-Quoc beam) at growing final speed")
    fig.tight_layout()
    fig.savefig(os.path.join(png_dir, "strain_spin.png"), dpi=110)
    plt.close(fig)
    speeds = sorted({r["speed"] for r in spin})
    md += ["## 3. Strain: average strain (B) against the full nonlinear strain (D), and the pinned frame under "
           "large deformation", "",
           f"![spin]({rel}/strain_spin.png)", "",
           "The spin-up beam of Simo & Vu-Quoc (Eq. 56 profile, T_s = 15 s, 30 s) at final speeds omega_s = " +
           ", ".join(f"{w:g}" for w in speeds) + " rad/s, the root strain of the steady spin growing as "
           "rho omega^2 L^2 / (2E). Reference: Model D (Green-Lagrange strain) with 16 elements at the same step "
           "h = min(5 ms, 0.05 rad / omega_s). Where the error passes 1 % and 10 % (the speed, rad/s, interpolated "
           "log-log; `<=`: already at the slowest speed; `not passed`: never in this range; a failed run counts as "
           "passing both, at its speed):", "",
           "| model | mesh | longitudinal: 1 % | 10 % | transverse: 1 % | 10 % | failures |", "|---|---|---|---|---|---|---|"]
    for key in keys:
        rows = sorted([r for r in spin if (r["model"], r["elements"], r["modes"]) == key], key=lambda r: r["speed"])
        xs = [r["speed"] for r in rows]
        cl = crossings(xs, [r["error_longitudinal"] for r in rows])
        ct = crossings(xs, [r["error_transverse"] for r in rows])
        fl = "; ".join(f"{r['speed']:g} rad/s: {r['reason'][:60]}" for r in rows if r["status"] != "ok") or "-"
        md.append(f"| {key[0]} | {key[1]} el, {key[2]} modes | {_fmt_cross(cl[0.01])} | {_fmt_cross(cl[0.1])} | "
                  f"{_fmt_cross(ct[0.01])} | {_fmt_cross(ct[0.1])} | {fl} |")
    first_fail = {k: min((r["speed"] for r in spin if (r["model"], r["elements"], r["modes"]) == k
                          and r["status"] != "ok"), default=None) for k in keys}
    strain_at = {r["speed"]: r["strain"] for r in spin}

    def fail_text(k):
        w = first_fail[k]
        return "never fails here" if w is None else f"its Newton iteration fails from {w:g} rad/s (root strain {strain_at[w]:.2g})"
    md += ["", "* **B** carries its mesh error at every speed (on 2 elements " + f"{100 * min(r['error_longitudinal'] for r in spin if (r['model'], r['elements']) == ('B', 2) and r['status'] == 'ok'):.2g}"
           " % and more on the extension; on 8 elements " + f"{100 * min(r['error_longitudinal'] for r in spin if (r['model'], r['elements']) == ('B', 8) and r['status'] == 'ok'):.2g}"
           " %), and as the strain grows it fails outright: on 2 elements " + fail_text(("B", 2, 2)) + ", on 8 elements "
           + fail_text(("B", 8, 2)) + ". The average strain (d - l)/l puts the element's centrifugal stretch, "
           "which grows from the tip to the root, into one number, and its force is not the gradient of an energy; "
           "the frame-free D and C on coarse meshes keep running at every speed.",
           "* **D and C** (Green-Lagrange and stretch strain) lose accuracy with speed because the centrifugal "
           "stiffening needs more elements, not because of the strain measure: at the highest speed they differ "
           "from each other by less than from the reference. Above 1 % root strain the strain measures are "
           "different materials (Green-Lagrange is St. Venant-Kirchhoff, the stretch a linear Biot law); the "
           "reference is D's.",
           "* **The pinned frame** (A, E) is the first to go: its strain is linear in the frame through each "
           "element's nodes, so the geometric stiffness of the centrifugal force acts only through the rotation "
           "of those frames, not inside an element. A (2 el, 2 modes) is " +
           f"{100 * next(r['error_longitudinal'] for r in spin if (r['model'], r['elements'], r['modes']) == ('A', 2, 2) and r['speed'] == speeds[0]):.2g}"
           f" % off on the extension at {speeds[0]:g} rad/s and " + fail_text(("A", 2, 2)) + "; E (5 el) keeps "
           "running but passes 10 % at " + " and ".join(
               _fmt_cross(crossings(sorted(r["speed"] for r in spin if (r["model"], r["elements"]) == ("E", 5)),
                                    [r[f] for r in sorted((r for r in spin if (r["model"], r["elements"]) == ("E", 5)),
                                                          key=lambda r: r["speed"])])[0.1])
               for f in ("error_longitudinal", "error_transverse")) + " rad/s (extension, transverse).",
           "* The reference's own convergence (16 against 32 elements, longitudinal / transverse): " + ", ".join(
               f"{r['speed']:g} rad/s {100 * r['ref_check_longitudinal']:.2g} / {100 * r['ref_check_transverse']:.2g} %"
               for r in sorted({r['speed']: r for r in spin if 'ref_check_longitudinal' in r}.values(),
                               key=lambda r: r['speed'])) + "; crossings below those figures are not resolved.",
           "", "Measured errors (longitudinal / transverse, %):", "",
           "| omega_s [rad/s] | root strain | " + " | ".join(f"{k[0]} {k[1]}el {k[2]}m" for k in keys) + " |",
           "|---|---|" + "---|" * len(keys)]
    for w in speeds:
        rows = {(r["model"], r["elements"], r["modes"]): r for r in spin if r["speed"] == w}
        strain = next(r["strain"] for r in spin if r["speed"] == w)
        md.append(f"| {w:g} | {strain:.2g} | " + " | ".join(
            (f"{100 * rows[k]['error_longitudinal']:.2g} / {100 * rows[k]['error_transverse']:.2g}"
             if rows[k]["status"] == "ok" else "fails") if k in rows else "" for k in keys) + " |")
    md.append("")

    # ---------------------------------------------------------- 3b. elastica
    el = results["elastica"]
    plot_large_deformation(el, os.path.join(png_dir, "large_deformation.png"))
    alphas = sorted({r["alpha"] for r in el})
    rot = {r["alpha"]: r["tip_rotation"] for r in el}
    md += [f"![large deformation]({rel}/large_deformation.png)", "",
           "The paper's cantilever beam under a dead tip load P, statics (`static_tip`, load stepping), against the "
           "inextensible elastica EI theta'' = P cos(theta) (`elastica`, shooting to 1e-12; it reproduces the "
           "classical tip deflections 0.3017 L at PL^2/EI = 1 and 0.8106 L at 10). In the chart the dashed curves lie on "
           "solid ones: A (1 element, 2 modes) on E (1 element), and C on D of the same mesh. The load at which each "
           "coarse mesh's tip error passes 1 % and 10 % (P L^2/EI, with the exact tip rotation in degrees):", "",
           "| model | mesh | 1 % | 10 % | failures |", "|---|---|---|---|---|"]

    def with_rot(c):
        if c is None or c[0] == "<=":
            return _fmt_cross(c)
        return f"{c[1]:.3g} ({math.degrees(-np.interp(c[1], alphas, [rot[a] for a in alphas])):.0f} deg)"
    for key, rows in _by_mesh(el):
        c = crossings([r["alpha"] for r in rows], [r["error"] for r in rows])
        fl = "; ".join(f"{r['alpha']:g}: {r['reason'][:50]}" for r in rows if r["status"] != "ok") or "-"
        md.append(f"| {rows[0]['model']} ({key[0]}) | {key[1]} el, {key[2]} modes | {with_rot(c[0.01])} | "
                  f"{with_rot(c[0.1])} | {fl} |")
    err = {(r["formulation"], r["elements"], r["modes"], r["alpha"]): r["error"] for r in el}
    md += ["", "* **The pinned frame** (A, E) measures the strain linearly in the frame through the element's nodes: "
           "r'.i - 1 of a bent but unstretched element is cos(phi) - 1 < 0 (phi: the slope against the chord), a "
           "spurious compression that EA (1.5e5 times EI/m^2 here) turns into forces far above the tip load. One "
           "element passes 1 % at a tip rotation of about 7 degrees and 10 % at about 30; its modes do not help "
           "(1 element with 2 modes gives the same numbers: the modes are clamped at both nodes and the frame does "
           "not see them). Refining helps only slowly, and not monotonically: 2 elements are " +
           f"{100 * err.get(('pinned_frame', 2, 0, 0.05), float('nan')):.2g} % off already at P L^2/EI = 0.05 (1 element: "
           f"{100 * err.get(('pinned_frame', 1, 0, 0.05), float('nan')):.2g} %, 4: "
           f"{100 * err.get(('pinned_frame', 4, 0, 0.05), float('nan')):.2g} %), an error that grows as the load squared "
           "(measured from 1e-3 to 0.05); we have not found why two elements are worse than one.",
           "* **B** on one element ignores the load's geometric effect (its tip deflection stays the linear "
           "P L^3/3EI: the average strain of the single element is set by the chord, which bending shortens) and "
           "its static Newton iteration fails from P L^2/EI = 5.",
           "* **C and D** (frame-free) on one element with 2 modes stay within 1 % up to a tip rotation of 30 "
           "degrees and within 10 % to 85 degrees; on 2 elements within 1 % to 84 degrees.", ""]

    # ---------------------------------------------------------- 4. coarse meshes
    coarse = results["coarse"]
    fig, ax = plt.subplots(1, 2, figsize=(12.5, 4.6))
    for form, rows in sorted(coarse.items()):
        rows = sorted(rows, key=lambda r: r[3])
        line, = ax[0].loglog([r[3] for r in rows], [r[2] for r in rows], "o", label=form, ms=5, alpha=0.8)
        for e, k, err, n, st in rows:
            if e == 1:
                ax[0].annotate(f"{e}/{k}", (n, err), fontsize=6, color=line.get_color())
    ax[0].axhline(0.03, color="grey", ls=":", lw=1)
    ax[0].set_xlabel("coordinates (absolute + modes)")
    ax[0].set_ylabel("rod midpoint deflection error")
    ax[0].set_title("Slider-crank, h = 0.25 ms: every rod mesh (labels: 1 element/modes)", fontsize=10)
    ax[0].legend(fontsize=8)
    ax[0].grid(True, which="both", alpha=0.3)
    for (lab, r), style in zip(results["coarse_runs"].items(), ("-", "--", "-.")):
        ax[1].plot(r["t"], 1e3 * r["rod_midpoint_deflection"], style, label=lab, lw=1.2 if lab == "reference" else 1)
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("rod midpoint deflection [mm]")
    ax[1].legend(fontsize=8)
    ax[1].grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(png_dir, "coarse_meshes.png"), dpi=110)
    plt.close(fig)
    md += ["## 4. Too few modes and elements", "", f"![coarse]({rel}/coarse_meshes.png)", "",
           "Every rod mesh of the selection rows (1-8 elements, 0-3 modes, the crank at the model's mesh) at "
           "h = 0.25 ms, nominal torque, against the converged reference. The error of each formulation on the "
           "coarsest meshes (rod elements x modes -> error, %):", "",
           "| formulation | " + " | ".join(f"1 el {k} m" for k in range(4)) + " | " +
           " | ".join(f"2 el {k} m" for k in range(4)) + " |", "|---|" + "---|" * 8]
    for form, rows in sorted(coarse.items()):
        d = {(e, k): err for e, k, err, n, st in rows}
        md.append(f"| {form} | " + " | ".join(
            f"{100 * d[(e, k)]:.3g}" if (e, k) in d else "" for e in (1, 2) for k in range(4)) + " |")
    sp = results["spectra"]
    ch = {(r["model"], r["elements"], r["modes"]): r for r in results["chord"]}

    def freqs(key, spurious):
        return ", ".join(f"{w:.1f}" for w, s in sp[key] if w > 1 and ((s > 0.5) == spurious))
    b12 = ch.get(("B", 1, 2))
    c12 = ch.get(("C", 1, 2))
    md += ["", "**Why Model B with one rod element fails (65 %).** Its average strain (d - l)/l takes the chord "
           "as the element's stretch, and gives the nodal slopes and the mode coordinates no axial stiffness "
           "at all: only bending resists changing their x components with the chord fixed. On one 0.304 m "
           "element that bending stiffness is small, and the linearised slider-crank of B (1 el, 2 modes) has "
           f"modes at {freqs(('B', 1, 2), True)} rad/s whose motion is all in those x components (the "
           f"'slope-stretch' modes), besides the true ones at {freqs(('B', 1, 2), False)} rad/s. The converged "
           f"rod (E, 16 el) has only {freqs(('E', 16, 0), False)} rad/s below 1000 rad/s, plus its first axial "
           f"mode at {freqs(('E', 16, 0), True)} rad/s; Model C on the same single element has "
           f"{freqs(('C', 1, 2), False)} (bending) and {freqs(('C', 1, 2), True)} rad/s (axial). The lowest spurious "
           "mode lies below the rod's first bending mode; the torque ramp and, more, the cut at 0.7 s excite it, "
           "and the midpoint of the curved rod moves with it.",
           "" if b12 is None or c12 is None else
           f"At the largest deflection before the cut (t = {b12['t']:.2f} s) B's element is at chord strain "
           f"{b12['chord_strain']:.2g} with arc-length strain {b12['arc_strain']:.2g}: the arc has stretched "
           f"{b12['arc_strain'] / max(c12['arc_strain'], 1e-30):.1f} times more than in Model C "
           f"(chord {c12['chord_strain']:.2g}, arc {c12['arc_strain']:.2g}), because B cannot see the chord "
           "shortening by bending. With two elements the spurious modes of B rise to " +
           f"{freqs(('B', 2, 2), True)} rad/s and the error falls to the few per cent of the table.",
           "",
           "**The others on one rod element.** A single conventional element (0 modes) cannot take the rod's "
           "bending shape, whatever the formulation (64-77 % off). With modes, the frame-free C and D reach "
           + ", ".join(f"{k} mode{'s' if k > 1 else ''}: C {100 * cm:.2g} %, D {100 * dm:.2g} %" for k, cm, dm in (
               (k, {(e, kk): err for e, kk, err, n, st in coarse.get('cma_takahashi_shimizu', [])}.get((1, k), float('nan')),
                {(e, kk): err for e, kk, err, n, st in coarse.get('cma_nonlinear_strain', [])}.get((1, k), float('nan')))
               for k in (1, 2, 3))) +
           "; the pinned frame with modes stays near 10 % on one element (its frame does not see the clamped "
           "modes' shortening, section 3) and needs two (2-3 %).", ""]

    # ---------------------------------------------------------- failures list
    md += ["## Every failure, with its reason", "", "| study | case | reason |", "|---|---|---|"]
    for r in results["explicit"] + (results.get("explicit_B") or []):
        md.append(f"| explicit {r['method']} ({r['formulation']}) | {r['elements']} el, {r['modes']} modes, "
                  f"h = {r['h_unstable']:.3g} s | {r['reason']} |")
    for r in results["ga_steps"] + (results.get("ga_stiff") or []):
        if r["status"] != "ok":
            md.append(f"| generalised-alpha slider-crank{' (stiff)' if r in (results.get('ga_stiff') or []) else ''} "
                      f"| {r['model']}, h = {r['h_max'] * 1e3:g} ms, rho_inf {r['rho_inf']:g} | {r['status']} |")
    for r in results["elastica"]:
        if r["status"] != "ok":
            md.append(f"| statics vs elastica | {r['model']} {r['elements']} el {r['modes']} modes, PL^2/EI = "
                      f"{r['alpha']:g} | {r['reason']} |")
        elif r["error"] > 0.1:
            md.append(f"| statics vs elastica | {r['model']} {r['elements']} el {r['modes']} modes, PL^2/EI = "
                      f"{r['alpha']:g} | model error {100 * r['error']:.3g} % > 10 % |")
    for r in spin:
        if r["status"] != "ok":
            md.append(f"| spin-up strain | {r['model']} {r['elements']} el, omega_s = {r['speed']:g} | {r['reason']} |")
    md.append("")
    with open(doc, "w") as f:
        f.write("\n".join(md))
    return doc


#: line and marker of a formulation in the large-deformation chart: the dashed ones (A, C) lie on a solid
#: one (A with modes on E of the same mesh, C on D) and are drawn smaller and on top, so both stay visible
_ELASTICA_STYLE = {("pinned_frame", False): ("-", "o", 6), ("pinned_frame", True): ("--", "^", 4),
                   ("cma_average_strain", False): ("-", "s", 6), ("cma_average_strain", True): ("-", "s", 6),
                   ("cma_nonlinear_strain", True): ("-", "o", 6), ("cma_takahashi_shimizu", True): ("--", "^", 4)}


def _by_mesh(el):
    """``large_deformation_study``'s records per mesh: ((formulation, elements, modes), records by load)."""
    for key in dict.fromkeys((r["formulation"], r["elements"], r["modes"]) for r in el):
        yield key, sorted([r for r in el if (r["formulation"], r["elements"], r["modes"]) == key],
                          key=lambda r: r["alpha"])


def plot_large_deformation(el, path):
    """The chart of ``large_deformation_study``'s records: tip error against the load, per mesh."""
    plt = _plt()
    fig, ax = plt.subplots(1, 1, figsize=(8, 4.8))
    for key, rows in _by_mesh(el):
        ok = [r for r in rows if r["status"] == "ok"]
        ls, marker, ms = _ELASTICA_STYLE.get((key[0], key[2] > 0), ("-", "o", 6))
        lab = f"{rows[0]['model']} ({key[0]}), {key[1]} el, {key[2]} modes"
        line, = ax.loglog([r["alpha"] for r in ok], [max(r["error"], 1e-7) for r in ok], ls=ls, marker=marker,
                          label=lab, ms=ms, zorder=3 if ls == "--" else 2)
        bad = [r for r in rows if r["status"] != "ok"]
        if bad:
            ax.loglog([r["alpha"] for r in bad], [1.0] * len(bad), "x", color=line.get_color(), ms=9)
    for thr in (0.01, 0.1):
        ax.axhline(thr, color="grey", ls=":", lw=1)
    ax.set_xlabel("tip load P L^2 / EI")
    ax.set_ylabel("tip displacement error against the elastica")
    ax.set_title("Cantilever statics, coarse meshes (x at 100 %: Newton failed; dashed: on a solid curve)",
                 fontsize=10)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    import argparse
    import pickle
    p = argparse.ArgumentParser(prog="python -m ancf_model.stability",
                                description="Run the failure studies and write docs/stability.md and its PNGs.")
    p.add_argument("--quick", action="store_true", help="fewer meshes and speeds (a few minutes)")
    p.add_argument("--cache", default=None, help="pickle file of results: studies found in it are not run again; "
                                                 "each study is saved to it when done")
    args = p.parse_args(argv)
    results = None
    if args.cache and os.path.exists(args.cache):
        with open(args.cache, "rb") as f:
            results = pickle.load(f)

    def save(out):
        if args.cache:
            with open(args.cache, "wb") as f:
                pickle.dump(out, f)
    results = run_all(quick=args.quick, out=results, save=save)
    print(f"wrote {write_docs(results)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
