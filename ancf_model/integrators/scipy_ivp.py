"""The ``scipy.integrate`` path: RK45, DOP853, Radau, BDF or LSODA on the first-order form y = [z, z'].

Without nonlinear constraints the reduced mass is constant: its Cholesky factor M = L L^T is computed
once and each right-hand side costs one force evaluation and two triangular solves. (L is the Cholesky
velocity transformation of Eq. 55: with q_ch = L^T z the mass becomes the identity; the state integrated
here stays y = [z, z'].) With constraints the
accelerations come from the augmented system [[M, G^T], [G, 0]] (Eq. 54-55), with Baumgarte
stabilisation gamma - 2 alpha C' - alpha^2 C. Without constraints the implicit methods get the analytic
Jacobian [[0, I], [-M^-1 K, -M^-1 D]] (D: structural damping); with constraints (where M alone may be
singular, e.g. a massless prescribed hub) scipy's finite differences of the right-hand side, which
include every constraint and stabilisation term.

``advance`` runs one scipy solver from the current state to t_target (t_bound), so that it lands exactly
on each communication point; max_step is h_max.
"""
import numpy as np

from .base import Integrator, IntegratorState, StepResult, finite_state

#: the scipy.integrate methods (imported when first used: an FMU on the default method never loads scipy)
SOLVERS = ("RK45", "DOP853", "Radau", "BDF", "LSODA")


def cholesky_transform(system):
    """L with M_z = L L^T (Eq. 55): Cholesky coordinates q_ch = L^T z have an identity mass matrix."""
    system.finalize()
    return np.linalg.cholesky(system.mass)


class ScipyIVP(Integrator):
    def __init__(self, system, method="Radau", h_max=1e-3, h_min=1e-10, tol=1e-6, baumgarte=10.0):
        super().__init__(system, h_max, h_min)
        if method not in SOLVERS:
            raise ValueError(f"method must be one of {sorted(SOLVERS)}, got {method!r}")
        if not np.isfinite(tol) or tol <= 0:
            raise ValueError(f"tol must be a finite number > 0, got {tol!r}")
        self.name = method
        self.method, self.tol, self.baumgarte = method, float(tol), float(baumgarte)
        import scipy.integrate
        import scipy.linalg
        self._solver_class = getattr(scipy.integrate, method)
        self._cho_solve, self._solve_triangular = scipy.linalg.cho_solve, scipy.linalg.solve_triangular
        n = self.system.n_reduced
        self.atol = self.tol * self.system.length_scale
        self._L = cholesky_transform(self.system) if not self.system.n_constraints else None
        self._n = n
        self.counters["jacobians"] = 0      # Jacobian evaluations of the implicit solvers (scipy's njev)

    def _accel(self, z, v, t, Q):
        sys = self.system
        if self._L is not None:
            y = self._solve_triangular(self._L, Q, lower=True, check_finite=False)
            return self._solve_triangular(self._L.T, y, lower=False, check_finite=False), np.zeros(0)
        m = sys.n_constraints
        G = sys.constraint_jacobian(z, t)
        c = sys.constraints(z, t)
        cd = G @ v + sys.constraint_time_derivative(z, t)
        gam = sys.constraint_gamma(z, v, t) - 2 * self.baumgarte * cd - self.baumgarte**2 * c
        A = np.block([[sys.mass, G.T], [G, np.zeros((m, m))]])
        x = np.linalg.solve(A, np.concatenate([Q, gam]))
        return x[:self._n], x[self._n:]

    def _rhs(self, t, y):
        n = self._n
        z, v = y[:n], y[n:]
        Q = self.system.forces(z, v, t, tangent=False)[0]
        self.counters["force_evaluations"] += 1
        a, _ = self._accel(z, v, t, Q)
        return np.concatenate([v, a])

    def _jac(self, t, y):
        n = self._n
        if getattr(self.system, "damped", False):
            _, K, D = self.system.forces_and_damping(y[:n], y[n:], t)
        else:
            K, D = self.system.forces(y[:n], y[n:], t, tangent=True)[1], None
        self.counters["force_evaluations"] += 1
        J = np.zeros((2 * n, 2 * n))
        J[:n, n:] = np.eye(n)
        J[n:, :n] = -self._cho_solve((self._L, True), K, check_finite=False)
        J[n:, n:] = 0.0 if D is None else -self._cho_solve((self._L, True), D, check_finite=False)
        return J

    def step(self, state, h):
        return self.advance(state, state.t + h)

    def advance(self, state, t_target):
        if not t_target >= state.t:
            return StepResult(False, f"t_target={t_target} is before the current time {state.t}", state)
        if t_target == state.t:
            return StepResult(True, "ok", state)
        n = self._n
        kwargs = dict(max_step=self.h_max, rtol=self.tol, atol=self.atol)
        if self.method in ("Radau", "BDF", "LSODA") and self._L is not None:
            kwargs["jac"] = self._jac
        try:
            solver = self._solver_class(self._rhs, state.t, np.concatenate([state.z, state.v]), t_target, **kwargs)
            while solver.status == "running":
                message = solver.step()
                self.counters["steps"] += 1
                if solver.status == "failed":
                    self.counters["rejected"] += 1
                    return StepResult(False, f"{self.method} failed at t={solver.t:.6g}: {message}", state)
                if not np.all(np.isfinite(solver.y)):
                    return StepResult(False, f"non-finite state at t={solver.t:.6g}", state)
            self.counters["jacobians"] += int(getattr(solver, "njev", 0) or 0)
            z, v = solver.y[:n].copy(), solver.y[n:].copy()
            Q = self.system.forces(z, v, t_target, tangent=False)[0]
            a, lam = self._accel(z, v, t_target, Q)
        except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
            self.counters["rejected"] += 1
            return StepResult(False, f"{self.method} failed: {exc}", state)
        new = IntegratorState(float(t_target), z, v, a, lam)
        if not finite_state(new):
            return StepResult(False, f"non-finite state at t={t_target:.6g}", state)
        return StepResult(True, "ok", new)
