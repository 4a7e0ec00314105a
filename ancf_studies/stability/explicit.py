"""1. Explicit methods: the largest stable fixed step of the scipy explicit methods (RK45, DOP853) and of the
central-difference scheme, on the cantilever beam against the element length and the number of modes,
compared with the estimate 2/omega_max from the largest eigenfrequency of the linearised system
(``omega_max``) and with each method's own constant: the extent of its stability region along the
imaginary axis (``imaginary_stability_limit``, from scipy's tableaux)."""
import functools
import math
import time

import numpy as np

from ancf_model.mechanisms import cantilever
from ..runs import run


EXPLICIT_METHODS = ("central_difference", "RK45", "DOP853")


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
    from ancf_model.integrators import ScipyIVP
    from ancf_model.integrators.base import IntegratorState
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
    result, sim, rec = run(mechanism, model, t_end=t_end, method=method, tol=tol, dt_out=t_end / 10,
                                   h_max=t_end)
    w, share = omega_max(sim.system)
    steps = sim.integrator.counters["steps"]
    beta = imaginary_stability_limit(method, max(steps, 1), 10.0)
    return dict(mechanism=mechanism, model=model, method=method, tol=tol, t_end=t_end, steps=steps,
                mean_step=t_end / max(steps, 1), omega_max=w, estimate_method=beta / w, estimate_2=2.0 / w,
                status=rec["status"], cpu_time=rec["cpu_time"])
