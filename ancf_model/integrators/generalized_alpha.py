"""Generalised-alpha method (Chung & Hulbert 1993) in the form of Arnold & Bruls (2007) for
constrained mechanical systems, with Newton iterations on the analytic Jacobian.

Parameters from the spectral radius at infinity rho_inf in [0, 1]:
    alpha_m = (2 rho - 1)/(rho + 1),  alpha_f = rho/(rho + 1),
    gamma = 1/2 - alpha_m + alpha_f,  beta = (gamma + 1/2)^2 / 4.
Recurrences with the pseudo-acceleration abar:
    z1 = z0 + h v0 + h^2 (1/2 - beta) abar0 + h^2 beta abar1,   v1 = v0 + h (1 - gamma) abar0 + h gamma abar1,
    (1 - alpha_m) abar1 + alpha_m abar0 = (1 - alpha_f) a1 + alpha_f a0,
and the equations of motion and constraints hold at t1 (index-3 form). Newton stops when the increment
(or its extrapolation for a contracting modified Newton) is below ``newton_tol`` times the step's
displacement |z1 - z0|: an absolute tolerance would let velocity errors of 2/h times that amount into
small-amplitude motions. Newton works on (dz, beta h^2 dlambda)
with the iteration matrix [[M (1-alpha_m)/(1-alpha_f) + beta h^2 (K + H_lambda), G^T], [G, 0]].

The factorized iteration matrix (kept as its explicit inverse: it is small and each solve is then one
mat-vec) is reused across iterations and steps (modified Newton) while the iteration
contracts; it is refreshed when the contraction rate exceeds ``refresh_rate``, when h changes, or on
request (``jacobian="newton"`` refreshes every iteration). It belongs to the state (``extra``), so a
restored state continues bit-identically.

Fixed step: ``advance`` uses steps of h_max. Adaptive (``adaptive=True``): the local error estimate
err = h^2 |beta - 1/6| |a1 - a0| (Zienkiewicz & Xie), weighted by atol + rtol |z|, controls the step.
"""
import numpy as np
from scipy.linalg.lapack import dgetrf, dgetri

from .base import Integrator, IntegratorState, StepResult


class GeneralizedAlpha(Integrator):
    name = "generalized_alpha"

    def __init__(self, system, rho_inf=0.9, h_max=1e-3, h_min=1e-10, tol=1e-6, adaptive=False,
                 newton_tol=1e-7, max_iterations=15, jacobian="modified", refresh_rate=0.25):
        super().__init__(system, h_max, h_min)
        if not np.isfinite(rho_inf) or not 0.0 <= rho_inf <= 1.0:
            raise ValueError(f"rho_inf must be in [0, 1], got {rho_inf!r}")
        if not np.isfinite(tol) or tol <= 0:
            raise ValueError(f"tol must be a finite number > 0, got {tol!r}")
        if jacobian not in ("modified", "newton"):
            raise ValueError(f"jacobian must be 'modified' or 'newton', got {jacobian!r}")
        r = float(rho_inf)
        self.rho_inf = r
        self.alpha_m = (2 * r - 1) / (r + 1)
        self.alpha_f = r / (r + 1)
        self.gamma = 0.5 - self.alpha_m + self.alpha_f
        self.beta = 0.25 * (self.gamma + 0.5) ** 2
        self.tol, self.adaptive = float(tol), bool(adaptive)
        self.newton_tol, self.max_iterations = float(newton_tol), int(max_iterations)
        self.jacobian, self.refresh_rate = jacobian, float(refresh_rate)

    def restart(self, state, v=None):
        new = super().restart(state, v)
        new.extra.update(abar=new.a.copy(), h_next=state.extra.get("h_next", self.h_max), lu=state.extra.get("lu"))
        return new  # no a_prev: the predictor must not extrapolate across the jump

    def _factor(self, z, v, lam, t, h):
        """Q and the inverse of the scaled iteration matrix at (z, v, lambda, t) for step size h."""
        sys = self.system
        Q, K = sys.forces(z, v, t, tangent=True)
        self.counters["force_evaluations"] += 1
        self.counters["factorizations"] += 1
        s = self.beta * h * h
        S = sys.mass * ((1 - self.alpha_m) / (1 - self.alpha_f)) + s * K
        m = sys.n_constraints
        if m:
            S = S + s * sys.constraint_hessian(z, lam, t)
            G = sys.constraint_jacobian(z, t)
            S = np.block([[S, G.T], [G, np.zeros((m, m))]])
        # an explicit inverse (LAPACK getrf + getri): the matrix is small and reused for many solves,
        # each then one mat-vec
        lu, piv, info = dgetrf(S)
        if info == 0:
            inverse, info = dgetri(lu, piv)[:2]
        if info != 0 or not np.all(np.isfinite(S)):
            raise np.linalg.LinAlgError("singular or non-finite iteration matrix")
        return inverse, Q

    def step(self, state, h):
        sys = self.system
        am, af, b, g = self.alpha_m, self.alpha_f, self.beta, self.gamma
        t1 = state.t + h
        abar0 = state.extra["abar"]
        nz, m = sys.n_reduced, sys.n_constraints
        s = b * h * h
        mass = sys.mass
        # predictor: a1 extrapolated linearly from the last two steps (a1 = a0 on the first step);
        # then a1 = c_abar abar1 + a_const along the iteration
        a_prev = state.extra.get("a_prev")
        a_pred = state.a if a_prev is None else state.a + (h / state.extra["h_prev"]) * (state.a - a_prev)
        abar = (a_pred - am * abar0) / (1 - am)
        z = state.z + h * state.v + h * h * (0.5 - b) * abar0 + s * abar
        v = state.v + h * (1 - g) * abar0 + h * g * abar
        a_const = (am * abar0 - af * state.a) / (1 - af)
        c_abar = (1 - am) / (1 - af)
        lam = state.lam.copy()
        cache = state.extra.get("lu")
        if cache is not None and abs(cache[1] - h) > 0.05 * h:
            cache = None  # the iteration matrix was built for another step size
        inv_s, dv_dz = 1.0 / s, g / (b * h)
        fresh = growing = False
        previous = None
        # Newton tolerance relative to the step's own displacement (velocity errors are 2/h times larger),
        # with a floor at round-off level
        tol = max(self.newton_tol * np.max(np.abs(z - state.z)), 1e-13 * (sys.length_scale + np.max(np.abs(z))))
        self.counters["steps"] += 1
        for iteration in range(self.max_iterations):
            if cache is None or self.jacobian == "newton":
                try:
                    inverse, Q = self._factor(z, v, lam, t1, h)
                except (ValueError, np.linalg.LinAlgError) as exc:
                    return self._fail(state, f"Jacobian factorization failed at t={t1:.6g}: {exc}")
                if not fresh:
                    previous, growing = None, False  # a new matrix: judge its contraction afresh
                cache, fresh = (inverse, h), True
            else:
                Q = sys.forces(z, v, t1, tangent=False)[0]
                self.counters["force_evaluations"] += 1
            r1 = mass @ (c_abar * abar + a_const) - Q
            if m:
                r1 += sys.constraint_jacobian(z, t1).T @ lam
                dx = cache[0] @ np.concatenate([-s * r1, -sys.constraints(z, t1)])
                dz = dx[:nz]
                lam += dx[nz:] * inv_s
            else:
                dz = cache[0] @ (-s * r1)
            self.counters["newton_iterations"] += 1
            size = np.abs(dz).max()
            if not size < np.inf:
                return self._fail(state, f"non-finite residual at t={t1:.6g}")
            z += dz
            abar += dz * inv_s
            v += dz * dv_dz
            if size <= tol:
                break
            if previous is not None:
                rate = size / previous
                if rate < 1.0 and size * rate / (1.0 - rate) <= tol:
                    break  # remaining error ~ size rate / (1 - rate) for a contracting iteration
                if rate > self.refresh_rate:
                    if not fresh:
                        cache = None  # slow with a stale matrix: refresh it at the current iterate
                    elif rate > 2.0 and growing:
                        return self._fail(state, f"Newton iteration diverged at t={t1:.6g} (h={h:.3g})")
                growing = rate > 2.0
            previous = size
        else:
            return self._fail(state, f"Newton iteration did not converge in {self.max_iterations} iterations "
                                     f"at t={t1:.6g} (h={h:.3g})")
        a = c_abar * abar + a_const
        new = IntegratorState(t1, z, v, a, lam, {"abar": abar, "lu": cache, "h_next": state.extra.get("h_next", h),
                                                 "a_prev": state.a, "h_prev": h})
        if not (np.isfinite(size) and np.all(np.isfinite(v))):
            return self._fail(state, f"non-finite state at t={t1:.6g}")
        err = 0.0
        if self.adaptive:
            scale = self.tol * (sys.length_scale + np.abs(z))
            err = float(np.sqrt(np.mean((h * h * abs(b - 1.0 / 6.0) * (a - state.a) / scale) ** 2)))
        return StepResult(True, "ok", new, err)

    def _fail(self, state, message):
        self.counters["rejected"] += 1
        state = state.copy()
        state.extra["lu"] = None
        return StepResult(False, message, state)

    def advance(self, state, t_target):
        if not self.adaptive:
            return super().advance(state, t_target)
        if not t_target >= state.t:
            return StepResult(False, f"t_target={t_target} is before the current time {state.t}", state)
        current = state
        h = min(current.extra.get("h_next", self.h_max), self.h_max)
        while current.t < t_target:
            last = current.t + h >= t_target - 1e-12 * max(1.0, abs(t_target))
            h_try = t_target - current.t if last else h
            result = self.step(current, h_try)
            if result.success and result.error <= 1.0:
                current = result.state
                if last:
                    current.t = t_target
                factor = 0.9 * result.error ** (-1.0 / 3.0) if result.error > 0 else 2.0
                h = min(self.h_max, h_try * min(2.0, max(0.2, factor))) if not last else h
                current.extra["h_next"] = h
                continue
            if result.success:
                self.counters["rejected"] += 1
                h = h_try * max(0.2, 0.9 * result.error ** (-1.0 / 3.0))
            else:
                h = 0.25 * h_try
            if h < self.h_min:
                reason = result.message if not result.success else f"error estimate {result.error:.3g} > 1"
                return StepResult(False, f"step size {h:.3g} below h_min={self.h_min:.3g} at t={current.t:.6g}: "
                                         f"{reason}", current)
        return StepResult(True, "ok", current)
