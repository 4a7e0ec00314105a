"""The same compiled pieces driven from a Python loop: for a system with a Python time function, or a test
double with only ``forces`` (``GeneralizedAlpha`` uses it when its system is not fully compiled). Its step
control is the compiled one's (``drivers.ga_advance_with``), the laws' breakpoints included: a step lands on
each, its equations at the left limit, and the next restarts from the right limit."""
import numpy as np

from ...compiled.layout import H_BRK, H_NBRK

from .method import (OK, DIVERGED, MAX_ITERATIONS, NON_FINITE, SINGULAR, H_MIN, EVALUATION, IMPLAUSIBLE,
                    CONVERGED, GROWING, REJECT, O_HFIXED, S_T, S_HPREV, S_HASPREV, S_LUH, S_LUVALID,
                    S_HNEXT, S_ERR, S_FAILT, S_FAILH, S_LATE, S_INC, S_TOL, S_UNK, S_HCUR, S_RUN, FRESH_STARTS,
                    GROW_AFTER, C_STEPS, C_REJECTED, C_NEWTON, C_FACTOR, C_FORCE, C_SHORT, C_BREAK)
from ...compiled.linalg import band_from_dense
from .drivers import applied_loads_entry, ga_load_jump_entry, plausible_entry
from .newton import (ga_copy, ga_correction, ga_error, ga_iteration_matrix, ga_next_step, ga_predict, ga_sizes,
                     ga_undo, ga_verdict)


def sparse_rows(G, nz):
    """A dense constraint Jacobian (m, nz) as the compiled step's sparse rows: (values, columns), every
    column kept."""
    m = G.shape[0]
    return (np.ascontiguousarray(G, dtype=float) if m else np.zeros((1, nz)),
            np.tile(np.arange(nz, dtype=np.int64), (max(1, m), 1)))


def banded(A, pos, kl, ku, like):
    """A dense matrix of the system in the band storage of the iteration matrix (``like``'s shape)."""
    AB = np.empty_like(like)
    band_from_dense(np.ascontiguousarray(A, dtype=float), pos, kl, ku, AB)
    return AB


class PythonDriver:
    """``GeneralizedAlpha``'s Python loop (a mixin: it uses the integrator's options and counters)."""

    def _evaluate(self, z, v, t, lam, tangent):
        sys = self.system
        nz, m = sys.n_reduced, sys.n_constraints
        D = None
        if tangent and getattr(sys, "damped", False):
            Q, K, D = sys.forces_and_damping(z, v, t)
        else:
            Q, K = sys.forces(z, v, t, tangent=tangent)
        if m:
            C, G = sys.constraints(z, t), sys.constraint_jacobian(z, t)
            H = sys.constraint_hessian(z, lam, t) if tangent else None
        else:
            C, G, H = np.zeros(0), np.zeros((0, nz)), None
        return Q, K, D, H, G, C

    def _advance_python(self, X, LU, piv, scal, opts, t_target):
        sys = self.system
        nz, m = sys.n_reduced, sys.n_constraints
        z, v, a = X[:nz], X[nz:2 * nz], X[2 * nz:3 * nz]
        lam, abar, a_prev = X[3 * nz:3 * nz + m], X[3 * nz + m:4 * nz + m], X[4 * nz + m:]
        am, af, gm, bt = self.alpha_m, self.alpha_f, self.gamma, self.beta
        mass = zeros = None             # the matrices go to the compiled step in band storage (_step_python)
        single = opts[O_HFIXED] > 0
        h = opts[O_HFIXED] if single else (min(scal[S_HNEXT], self.h_max) if self.adaptive else self.h_max)
        fixed = not (self.adaptive or single)
        h_fix = scal[S_HCUR] if (fixed and scal[S_HCUR] > 0) else self.h_max
        h_floor = self.h_max / 2.0 ** self.max_halvings
        model = self._model
        breaks = () if (single or not self.breakpoints or model is None) else \
            model.F[model.I[H_BRK]:model.I[H_BRK] + model.I[H_NBRK]].tolist()
        retry = False
        while scal[S_T] < t_target or single:
            t = scal[S_T]
            seg_end, on_break = t_target, False
            eps = 1e-12 * max(1.0, abs(t_target))
            tb = next((b for b in breaks if b > t + eps), np.inf)
            if tb <= t_target + eps:
                seg_end = tb if tb < t_target - eps else t_target      # no sliver of a step after it
                on_break = True
            last = True
            if single:
                h_try = h
            elif self.adaptive:
                last = t + h >= seg_end - 1e-12 * max(1.0, abs(seg_end))
                h_try = seg_end - t if last else h
            else:
                steps = max(1, int(np.ceil((seg_end - t) / h_fix - 1e-9)))
                h_try = (seg_end - t) / steps
                last = steps == 1
            # the step that ends on a breakpoint holds the law's left limit there
            t_end = seg_end - 1e-13 * max(1.0, abs(seg_end)) if (on_break and last) else t + h_try
            saved = self._sample_controllers_python(X, t)
            extrapolate = self.predictor == "linear" and not retry and scal[S_HASPREV] != 0
            status, z1, v1, a1, ab1, lam1 = self._step_python(t, h_try, t_end, z, v, a, lam, abar, a_prev, LU, piv,
                                                              scal, mass, zeros, am, af, gm, bt, extrapolate)
            if status == OK and self._model is not None:
                status = plausible_entry(self._model.F, self._model.I, self._model.dyn, z1, scal)
            accepted = status == OK
            if self.adaptive and not single:
                accepted, h_new = ga_next_step(h_try, scal[S_ERR], status == OK, self.h_max)
            if accepted:
                retry = False
                a_prev[:], z[:], v[:], a[:], abar[:], lam[:] = a, z1, v1, a1, ab1, lam1
                scal[S_HPREV], scal[S_HASPREV] = h_try, 1.0
                scal[S_T] = seg_end if (last and not single) else t + h_try
                if self.adaptive and not single:
                    h = h_new if not last else h
                    scal[S_HNEXT] = h
                if fixed and h_fix < self.h_max:
                    self._cnt[C_SHORT] += 1
                    scal[S_RUN] += 1.0
                    if scal[S_RUN] >= GROW_AFTER:
                        h_fix, scal[S_RUN] = min(self.h_max, 2.0 * h_fix), 0.0
                        scal[S_HCUR] = h_fix if h_fix < self.h_max else 0.0
                if on_break and last:
                    self._restart_after_break(X, scal)
                if single:
                    return OK
                continue
            self._cnt[C_REJECTED] += 1
            scal[S_FAILT], scal[S_FAILH] = t + h_try, h_try
            for control, state in saved[0]:
                control.set_state(state)
            if saved[1] is not None:
                a[:], abar[:], a_prev[:], lam[:] = saved[1]
            if status != OK:
                scal[S_LUVALID] = 0.0
            retry = extrapolate and status not in (OK, IMPLAUSIBLE)
            if retry:
                continue
            if fixed and 0.5 * h_try >= h_floor * (1.0 - 1e-9):
                h_fix = scal[S_HCUR] = 0.5 * h_try
                scal[S_RUN] = 0.0
                continue
            if not self.adaptive or single or status == IMPLAUSIBLE:
                return status
            h = h_new
            if h < self.h_min:
                scal[S_FAILH] = h
                return H_MIN if status == OK else -status
        return OK

    def _restart_after_break(self, X, scal):
        """After a step landed on a breakpoint: the loads' jump from its left to its right limit
        (``ga_load_jump``) and no extrapolation across it, as the compiled driver does."""
        model, nz = self._model, self.system.n_reduced
        tb = scal[S_T]
        dt = 1e-13 * max(1.0, abs(tb))
        Q0 = np.empty(nz)
        model.sync(tb - dt)
        applied_loads_entry(model.F, model.I, model.dyn, X[:nz], tb - dt, Q0)
        model.sync(tb + dt)
        ga_load_jump_entry(model.F, model.I, model.dyn, X, tb + dt, Q0)
        scal[S_HASPREV] = 0.0
        self._cnt[C_BREAK] += 1

    def _sample_controllers_python(self, X, t):
        """The sampled controllers (control.SpeedControl) at the step start, and the acceleration jump of
        their new commands, as the compiled step does. Returns (the controllers' states before, the
        accelerations and multipliers before) to take a rejected step back."""
        model = self._model
        if model is None or not model.controllers:
            return [], None
        nz, m = self.system.n_reduced, self.system.n_constraints
        z, v, lam = X[:nz], X[nz:2 * nz], X[3 * nz:3 * nz + m]
        saved = [(c, c.get_state()) for c in model.controllers]
        before = (X[2 * nz:3 * nz].copy(), X[3 * nz + m:4 * nz + m].copy(), X[4 * nz + m:].copy(), lam.copy())
        Q0 = np.empty(nz)
        model.sync(t)
        applied_loads_entry(model.F, model.I, model.dyn, z, t, Q0)
        self.system.sample_controllers(z, v, lam, t)
        model.sync(t)
        ga_load_jump_entry(model.F, model.I, model.dyn, X, t, Q0)
        return saved, before

    def _step_python(self, t, h, t1, z, v, a, lam, abar, a_prev, LU, piv, scal, mass, zeros, am, af, gm, bt,
                     linear):
        """One step from t of size h, its equations at t1 (t + h, or a breakpoint's left limit)."""
        nz, m = z.size, lam.size
        s = bt * h * h
        c_abar = (1 - am) / (1 - af)
        a_const = (am * abar - af * a) / (1 - af)
        z1, v1, ab1 = np.empty(nz), np.empty(nz), np.empty(nz)
        ga_predict(h, am, bt, gm, z, v, a, abar, a_prev, linear, scal[S_HPREV], z1, v1, ab1)
        lam1 = lam.copy()
        fail = (EVALUATION, z1, v1, None, ab1, lam1)
        if scal[S_LUVALID] and abs(scal[S_LUH] - h) > 0.05 * h:
            scal[S_LUVALID] = 0.0
        newton = self.jacobian == "newton"
        fresh_start = scal[S_LATE] > 0.0
        need = not scal[S_LUVALID] or newton or fresh_start
        late = False
        scale = self.system.length_scale + np.max(np.abs(z1))
        step = np.max(np.abs(z1 - z))
        tol, floor = max(self.newton_tol * step, 1e-15 * scale), 1e-13 * scale
        previous, growth, any_fresh, worst = -1.0, 0, False, (0, 0.0, 0.0)
        rhs, xp, dx = np.empty(nz + m), np.empty(nz + m), np.empty(nz + m)
        mptr, mcol, mval, kl, ku, pos = self._sparse
        predictor = (z1.copy(), v1.copy(), ab1.copy(), lam1.copy())
        self._cnt[C_STEPS] += 1
        it, converged = 0, False
        while it < self.max_iterations:
            fresh = need
            any_fresh = any_fresh or fresh
            try:
                Q, K, D, H, G, C = self._evaluate(z1, v1, t1, lam1, need)
            except (ValueError, ArithmeticError, np.linalg.LinAlgError):
                return fail
            self._cnt[C_FORCE] += 1
            if need:
                self._cnt[C_FACTOR] += 1
                late = late or it > 0
                band = [LU if M is None else banded(M, pos, kl, ku, LU) for M in (K, D, H)]
                Gv, gcol = sparse_rows(G, nz)
                ok = ga_iteration_matrix(mptr, mcol, mval, band[0], band[1], band[2], Gv, gcol, c_abar, s, gm * h, LU,
                                         piv, pos, D is not None, m > 0, kl, ku)
                if not ok:
                    return (SINGULAR,) + fail[1:]
                scal[S_LUVALID], scal[S_LUH] = 1.0, h
            Gv, gcol = sparse_rows(G, nz)
            size = ga_correction(mptr, mcol, mval, np.ascontiguousarray(Q, dtype=float), Gv, gcol,
                                 np.ascontiguousarray(C, dtype=float), LU, piv, pos, kl, ku, c_abar, a_const, s,
                                 gm / (bt * h), z1, v1, ab1, lam1, rhs, xp, dx)
            self._cnt[C_NEWTON] += 1
            if not size < np.inf:
                return (NON_FINITE,) + fail[1:]
            it += 1
            size, residual, at_floor, *worst = ga_sizes(LU, Gv, gcol, dx, rhs, pos,
                                                        np.ascontiguousarray(Q, dtype=float), v1, lam1, s,
                                                        gm / (bt * h), self.newton_tol, h, step, tol, floor)
            verdict, need, growth = ga_verdict(size, residual, previous, at_floor, fresh, growth, self.refresh_rate,
                                               newton, self.max_iterations - it)
            if verdict == CONVERGED:
                converged = True
                break
            if verdict == GROWING:
                scal[S_UNK], scal[S_INC], scal[S_TOL] = worst
                return (DIVERGED,) + fail[1:]
            if verdict == REJECT:
                if any_fresh:
                    ga_undo(dx, s, gm / (bt * h), z1, v1, ab1, lam1)
                    it -= 1
                else:
                    ga_copy(*predictor, z1, v1, ab1, lam1)
                    previous, it = -1.0, 0
                newton = True
                continue
            previous = size
        if not converged:
            scal[S_UNK], scal[S_INC], scal[S_TOL] = worst
            return (MAX_ITERATIONS,) + fail[1:]
        if late and not fresh_start:
            scal[S_LATE] = FRESH_STARTS
        elif fresh_start:
            scal[S_LATE] -= 1.0
        a1 = c_abar * ab1 + a_const
        if not (np.all(np.isfinite(v1)) and np.all(np.isfinite(z1)) and np.all(np.isfinite(a1))):
            return (NON_FINITE,) + fail[1:]
        scal[S_ERR] = ga_error(h, bt, a, a1, z1, self.tol, self.system.length_scale) if self.adaptive else 0.0
        return OK, z1, v1, a1, ab1, lam1
