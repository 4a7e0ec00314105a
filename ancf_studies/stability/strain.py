"""3. Strain: the average-strain Model B against the full nonlinear strain (Model D) as the spin speed, and
with it the axial strain, grows; the pinned frame (A, E) and the other formulations against the exact
elastica as one element deforms more and more. ``crossings`` finds the load or speed at which an error
passes 1 % and 10 %."""
import math

import numpy as np

from ancf_model.mechanisms import SPIN_UP_CASES
from ancf_model.selection import model_letter
from ..errors import relative_error
from ..runs import run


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
    from ancf_model.body import FlexibleBeam
    from ancf_model.joints import Clamp
    from ancf_model.loads import PointForce
    from ancf_model.system import System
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
            records.append(dict(formulation=formulation, model=model_letter(formulation, k), elements=n_el, modes=k,
                                alpha=a, tip_rotation=th, x=x, y=y, x_exact=xe, y_exact=ye, error=err, status=status,
                                reason="" if status == "ok" else status))
            if log:
                log(f"elastica {formulation:22s} {n_el} el {k} modes alpha {a:5g}: error {err:.3g} {status[:60]}")
    return records


SPIN_MODELS = (("B", 2, 2), ("D", 5, 0), ("C", 2, 2), ("A", 2, 2), ("E", 5, 0), ("B", 8, 2))


def spin_strain_study(speeds=(2.0, 6.0, 15.0, 30.0, 60.0, 100.0, 150.0, 200.0), models=SPIN_MODELS, case="simo",
                      t_end=30.0, log=None):
    """The spin-up (Eq. 56, T_s = 15 s) at growing final speeds omega_s: each model (letter, elements, modes)
    against the Green-Lagrange reference (Model D, 16 elements) at the same speed and step
    h = min(5 ms, 0.05 rad / omega_s). The root axial strain of the steady spin is rho w^2 L^2 / (2 E).
    Records: speed, strain, model, mesh, errors of the tip longitudinal (steady extension) and transverse
    deflections, status."""
    p = SPIN_UP_CASES[case]
    name = f"spin-up-{case}"
    records = []
    for w in speeds:
        h = min(5e-3, 0.05 / w)
        dt_out = 0.05
        ref, _, rec = run(name, "D", t_end=t_end, dt_out=dt_out, h_max=h, elements=16, modes=0, omega_s=w)
        strain = p["density"] * w * w * p["length"] ** 2 / (2 * p["E"])
        if ref is None:
            records.append(dict(speed=w, strain=strain, model="reference", status=rec["status"], reason=rec["status"]))
            continue
        fine, _, _ = run(name, "D", t_end=t_end, dt_out=dt_out, h_max=h, elements=32, modes=0, omega_s=w)
        check = {o: (relative_error(ref, fine, o) if fine is not None else np.nan)
                 for o in ("tip_longitudinal_deflection", "tip_transverse_deflection")}
        for model, n_el, k in models:
            result, sim, rec = run(name, model, t_end=t_end, dt_out=dt_out, h_max=h, elements=n_el, modes=k,
                                           omega_s=w)
            ok = result is not None
            r = dict(speed=w, strain=strain, h=h, model=model, elements=n_el, modes=k, status=rec["status"],
                     reason="" if ok else rec["status"], cpu_time=rec["cpu_time"],
                     error_longitudinal=relative_error(result, ref, "tip_longitudinal_deflection") if ok else np.nan,
                     error_transverse=relative_error(result, ref, "tip_transverse_deflection") if ok else np.nan,
                     extension=float(np.mean(ref["tip_longitudinal_deflection"][ref["t"] >= 20.0])),
                     ref_check_longitudinal=check["tip_longitudinal_deflection"],
                     ref_check_transverse=check["tip_transverse_deflection"])
            records.append(r)
            if log:
                log(f"spin {w:6.1f} rad/s strain {strain:.2e} {model} {n_el} el {k} m: long {r['error_longitudinal']:.3g} "
                    f"trans {r['error_transverse']:.3g} {rec['status'][:60]}")
    return records
