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
small-amplitude motions (the tolerance's floor is 1e-15 of the coordinates' size; an iteration that
stagnates below 1e-13 of it has reached round-off). Newton works on (dz, beta h^2 dlambda) with the iteration matrix
[[M (1-alpha_m)/(1-alpha_f) + beta h^2 (K + H_lambda) + gamma h D, G^T], [G, 0]] (D: damping).

The LU factors of the iteration matrix are reused across iterations and steps (modified Newton) while
the iteration contracts fast enough. When the contraction rate exceeds ``refresh_rate``, or predicts more
than 5 further iterations (or more than are left), the matrix is refreshed at the current iterate, every iteration if need be
(then it is Newton's method); a correction that grew with an old matrix is taken back and redone with a
matrix at the iterate it started from (or, if no matrix of this step was fresh yet, the step starts
again from the predictor with a fresh one), and the rest of that step uses Newton's method; corrections
taken back do not count against ``max_iterations``. A step that began with an old matrix and had to
refresh it makes the next ``FRESH_STARTS`` (4) steps begin with a fresh one: on a fast-spinning beam
the matrix ages within a step (the spin-up: 2.5 iterations and 1.05 factorizations per step instead of
4.4 and 1.6). A step fails
only when the iteration still grows with fresh matrices (twice by more than 2x), does not converge in
``max_iterations``, or meets a singular matrix or a non-finite value. ``jacobian="newton"`` refreshes
every iteration. The factors belong to the state (``extra["lu"]``), so a restored state continues
bit-identically.

Fixed step: ``advance`` uses steps of h_max (the last one shortened). Adaptive (``adaptive=True``): the
local error estimate err = h^2 |beta - 1/6| |a1 - a0| (Zienkiewicz & Xie), weighted by atol + rtol |z|,
controls the step; a failed Newton iteration cuts the step by 4.

The method is written once, as compiled pieces (predictor, iteration matrix, Newton correction, the
convergence verdict, the step-size control). ``ga_advance`` strings them together in compiled code for a
system whose every law is compiled: a whole ``advance`` interval is one call. Any other system (one with
a Python time function, or a test double with only ``forces``) runs the same pieces from a Python loop.
"""
import math

import numpy as np

from ..compiled import assembly
from ..compiled.jit import njit
from ..compiled.layout import (H_DAMPED, H_INPUTS, H_KL, H_KU, H_MASS, H_MCOL, H_MPTR, H_MVAL, H_NCTRL, H_NIN, H_NM,
                               H_NZ, H_PERM)
from ..drives import LAW_PARAMS
from ..compiled.linalg import lu_factor, lu_solve
from .base import Integrator, IntegratorState, StepResult

# statuses of a step or an advance
OK, DIVERGED, MAX_ITERATIONS, NON_FINITE, SINGULAR, H_MIN, EVALUATION = range(7)
# verdicts of one Newton iteration
CONTINUE, CONVERGED, GROWING, REJECT = range(4)
# option slots
(O_AM, O_AF, O_GAMMA, O_BETA, O_HMAX, O_HMIN, O_TOL, O_NTOL, O_MAXIT, O_NEWTON, O_REFRESH, O_ADAPTIVE,
 O_SCALE, O_HFIXED) = range(14)
N_OPTIONS = 14
# scalar state slots
S_T, S_HPREV, S_HASPREV, S_LUH, S_LUVALID, S_HNEXT, S_ERR, S_FAILT, S_FAILH, S_LATE = range(10)
N_SCALARS = 10
#: steps that start with a fresh matrix after one whose old matrix had to be refreshed within the step
FRESH_STARTS = 4.0
# counters
C_STEPS, C_REJECTED, C_NEWTON, C_FACTOR, C_FORCE = range(5)


@njit(inline='always')
def ga_predict(h, am, bet, gam, z, v, a, abar, a_prev, has_prev, h_prev, z1, v1, ab1):
    """Predictor: a1 extrapolated linearly from the last two steps (a1 = a0 on a first step), then
    abar1, z1, v1 from the recurrences."""
    s = bet * h * h
    for i in range(z.shape[0]):
        a_pred = a[i] + (h / h_prev) * (a[i] - a_prev[i]) if has_prev else a[i]
        ab1[i] = (a_pred - am * abar[i]) / (1.0 - am)
        z1[i] = z[i] + h * v[i] + h * h * (0.5 - bet) * abar[i] + s * ab1[i]
        v1[i] = v[i] + h * (1.0 - gam) * abar[i] + h * gam * ab1[i]


@njit
def ga_iteration_matrix(mass, K, D, H, G, c_abar, s, gh, S, piv, pos, damped, constrained, kl, ku):
    """S = [M c_abar + s (K + H) + gh D, G^T; G, 0] (s = beta h^2, gh = gamma h), its rows and columns
    in the band-narrowing order ``pos`` (natural index i sits at pos[i]), LU-factored in place.
    Returns False if singular or not finite."""
    nz = mass.shape[0]
    m = S.shape[0] - nz
    for i in range(nz):
        pi = pos[i]
        for j in range(nz):
            x = c_abar * mass[i, j] + s * K[i, j]
            if constrained:
                x += s * H[i, j]
            if damped:
                x += gh * D[i, j]
            S[pi, pos[j]] = x
    for r in range(m):
        pr = pos[nz + r]
        for j in range(nz):
            S[pr, pos[j]] = G[r, j]
            S[pos[j], pr] = G[r, j]
        for c in range(m):
            S[pr, pos[nz + c]] = 0.0
    return lu_factor(S, piv, kl, ku)


@njit(inline='always')
def ga_correction(mptr, mcol, mval, Q, G, C, LU, piv, pos, kl, ku, c_abar, a_const, s, dv_dz, z1, v1, ab1, lam1,
                  rhs, xp, dx):
    """One Newton correction: residual M a1 - Q + G^T lambda (a1 = c_abar abar1 + a_const; M as CSR rows)
    and C, solved with the factors; updates z1, v1, abar1, lambda1 in place and returns max |dz|."""
    nz = Q.shape[0]
    m = C.shape[0]
    for i in range(nz):
        r = -Q[i]
        for p in range(mptr[i], mptr[i + 1]):
            j = mcol[p]
            r += mval[p] * (c_abar * ab1[j] + a_const[j])
        for k in range(m):
            r += G[k, i] * lam1[k]
        rhs[pos[i]] = -s * r
    for k in range(m):
        rhs[pos[nz + k]] = -C[k]
    lu_solve(LU, piv, rhs, xp, kl, ku)
    for i in range(nz + m):
        dx[i] = xp[pos[i]]
    size = 0.0
    for i in range(nz):
        d = dx[i]
        if not abs(d) < np.inf:
            return np.inf
        size = max(size, abs(d))
        z1[i] += d
        ab1[i] += d / s
        v1[i] += d * dv_dz
    for k in range(m):
        lam1[k] += dx[nz + k] / s
    return size


@njit(inline='always')
def ga_copy(z, v, ab, lam, z_to, v_to, ab_to, lam_to):
    for i in range(z.shape[0]):
        z_to[i] = z[i]
        v_to[i] = v[i]
        ab_to[i] = ab[i]
    for k in range(lam.shape[0]):
        lam_to[k] = lam[k]


@njit(inline='always')
def ga_undo(dx, s, dv_dz, z1, v1, ab1, lam1):
    """Take back the last correction (a rejected iteration)."""
    nz = z1.shape[0]
    for i in range(nz):
        z1[i] -= dx[i]
        ab1[i] -= dx[i] / s
        v1[i] -= dx[i] * dv_dz
    for k in range(lam1.shape[0]):
        lam1[k] -= dx[nz + k] / s


@njit(inline='always')
def ga_verdict(size, previous, tol, floor, fresh, growth, refresh_rate, newton, remaining):
    """(verdict, refresh the matrix next iteration?, growth count) after an iteration of size |dz|, with
    ``remaining`` iterations left.

    Converged when |dz| <= tol, or when a contracting iteration's remaining error size rate/(1 - rate) is,
    or when it stagnates (rate >= 1/2) below ``floor``, the round-off level of the coordinates.
    The matrix is refreshed at the current iterate when the contraction rate exceeds ``refresh_rate``, or
    when at this rate more than 5 further iterations (or more than are left) would be needed. A
    correction that grew (rate >= 1) with a matrix from an earlier iterate is rejected (REJECT: the
    caller takes it back and redoes it with a fresh matrix). Growth by more than 2x with fresh matrices
    twice in a row is divergence."""
    if size <= tol:
        return CONVERGED, newton, 0
    if previous < 0.0:
        return CONTINUE, newton, 0
    rate = size / previous
    if rate < 1.0 and size * rate / (1.0 - rate) <= tol:
        return CONVERGED, newton, 0
    if size <= floor and rate >= 0.5:
        return CONVERGED, newton, 0  # stagnating at round-off: as converged as it gets
    if not fresh and rate >= 1.0:
        return REJECT, True, growth
    growth = growth + 1 if (fresh and rate > 2.0) else 0
    if growth >= 2:
        return GROWING, True, growth
    slow = rate >= 1.0 or math.log(tol / size) / math.log(rate) > min(5.0, remaining - 1.0)
    return CONTINUE, newton or rate > refresh_rate or slow, growth


@njit
def ga_error(h, bet, a0, a1, z1, tol, scale):
    """Local error estimate h^2 |beta - 1/6| |a1 - a0|, RMS-weighted by tol (scale + |z|)."""
    acc = 0.0
    c = h * h * abs(bet - 1.0 / 6.0)
    for i in range(a0.shape[0]):
        x = c * (a1[i] - a0[i]) / (tol * (scale + abs(z1[i])))
        acc += x * x
    return math.sqrt(acc / max(1, a0.shape[0]))


@njit
def ga_next_step(h, err, success, h_max):
    """Adaptive control: (accepted?, next h) after a step of size h with error estimate err."""
    if success and err <= 1.0:
        factor = 0.9 * err ** (-1.0 / 3.0) if err > 0.0 else 2.0
        return True, min(h_max, h * min(2.0, max(0.2, factor)))
    if success:
        return False, h * max(0.2, 0.9 * err ** (-1.0 / 3.0))
    return False, 0.25 * h


@njit
def ga_step(F, I, t, h, z, v, a, lam, abar, a_prev, has_prev, h_prev, LU, piv, scal, cnt, opts,
            z1, v1, ab1, lam1, a1, a_const, pz, pv, pab, plam, Q, K, D, H, G, C, Ct, gam, rhs, xp, dx, damped, V,
            Wk):
    """One compiled step of size h from (t, z, v, a, lam, abar) into (z1, v1, a1, lam1, ab1).
    The LU factors (and scal[S_LUH], scal[S_LUVALID]) are refreshed in place when needed. Returns status."""
    nz, m = z.shape[0], lam.shape[0]
    am, af, gm, bt = opts[O_AM], opts[O_AF], opts[O_GAMMA], opts[O_BETA]
    o = I[H_MASS]
    mass = F[o:o + nz * nz].reshape((nz, nz))
    mptr = I[I[H_MPTR]:I[H_MPTR] + nz + 1]
    mcol = I[I[H_MCOL]:I[H_MCOL] + mptr[nz]]
    mval = F[I[H_MVAL]:I[H_MVAL] + mptr[nz]]
    kl, ku = I[H_KL], I[H_KU]
    pos = I[I[H_PERM]:I[H_PERM] + nz + m]
    t1 = t + h
    s = bt * h * h
    c_abar = (1.0 - am) / (1.0 - af)
    for i in range(nz):
        a_const[i] = (am * abar[i] - af * a[i]) / (1.0 - af)
    ga_predict(h, am, bt, gm, z, v, a, abar, a_prev, has_prev, h_prev, z1, v1, ab1)
    for k in range(m):
        lam1[k] = lam[k]
    if scal[S_LUVALID] != 0.0 and abs(scal[S_LUH] - h) > 0.05 * h:
        scal[S_LUVALID] = 0.0  # the factors were built for another step size
    newton = opts[O_NEWTON] != 0.0
    # a fresh matrix at the predictor for the next FRESH_STARTS steps after a step that started with an old
    # one and had to refresh it later (the matrix ages too fast to carry over, e.g. a beam spinning fast)
    fresh_start = scal[S_LATE] > 0.0
    need = scal[S_LUVALID] == 0.0 or newton or fresh_start
    late = False
    dmax = 0.0
    zmax = 0.0
    for i in range(nz):
        dmax = max(dmax, abs(z1[i] - z[i]))
        zmax = max(zmax, abs(z1[i]))
    tol = max(opts[O_NTOL] * dmax, 1e-15 * (opts[O_SCALE] + zmax))
    floor = 1e-13 * (opts[O_SCALE] + zmax)
    previous = -1.0
    growth = 0
    any_fresh = False
    ga_copy(z1, v1, ab1, lam1, pz, pv, pab, plam)          # the predictor, to restart from
    cnt[C_STEPS] += 1
    max_it = int(opts[O_MAXIT])
    it = 0                       # iterations that count: a taken-back correction does not
    converged = False
    while it < max_it:
        fresh = need
        any_fresh = any_fresh or fresh
        assembly.assemble(F, I, V, Wk, z1, v1, t1, Q, K, D, need)
        cnt[C_FORCE] += 1
        if m:
            if need:
                for i in range(nz):
                    for j in range(nz):
                        H[i, j] = 0.0
            assembly.constraints(F, I, V, Wk, z1, v1, t1, lam1, C, G, H, Ct, gam, need, False)
        if need:
            cnt[C_FACTOR] += 1
            late = late or it > 0
            if not ga_iteration_matrix(mass, K, D, H, G, c_abar, s, gm * h, LU, piv, pos, damped, m > 0, kl, ku):
                scal[S_LUVALID] = 0.0
                return SINGULAR
            scal[S_LUVALID] = 1.0
            scal[S_LUH] = h
        size = ga_correction(mptr, mcol, mval, Q, G, C, LU, piv, pos, kl, ku, c_abar, a_const, s, gm / (bt * h),
                             z1, v1, ab1, lam1, rhs, xp, dx)
        cnt[C_NEWTON] += 1
        if not size < np.inf:
            return NON_FINITE
        it += 1
        verdict, need, growth = ga_verdict(size, previous, tol, floor, fresh, growth, opts[O_REFRESH], newton,
                                           max_it - it)
        if verdict == CONVERGED:
            converged = True
            break
        if verdict == GROWING:
            return DIVERGED
        if verdict == REJECT:
            if any_fresh:
                ga_undo(dx, s, gm / (bt * h), z1, v1, ab1, lam1)
                it -= 1
            else:  # nothing but an old matrix so far: start again from the predictor with a fresh one
                ga_copy(pz, pv, pab, plam, z1, v1, ab1, lam1)
                previous = -1.0
                it = 0
            newton = True  # a hard step: Newton's method for the rest of it (so at most one rejection)
            continue
        previous = size
    if not converged:
        return MAX_ITERATIONS
    if late and not fresh_start:
        scal[S_LATE] = FRESH_STARTS
    elif fresh_start:
        scal[S_LATE] -= 1.0
    for i in range(nz):
        a1[i] = c_abar * ab1[i] + a_const[i]
        if not (abs(v1[i]) < np.inf and abs(z1[i]) < np.inf and abs(a1[i]) < np.inf):
            return NON_FINITE
    if opts[O_ADAPTIVE] != 0.0:
        scal[S_ERR] = ga_error(h, bt, a, a1, z1, opts[O_TOL], opts[O_SCALE])
    else:
        scal[S_ERR] = 0.0
    return OK


@njit
def ga_load_jump(F, I, V, Wk, z, v, t, lam, a, abar, a_prev, Q0, Q1, A, piv, rhs, xp, dx, C, G, H, Ct, gam):
    """The accelerations after a jump of the applied loads at t, from Q0 (before) to the loads now (a held
    input or a sampled controller's command changed there): [M G^T; G 0] [da; dlam] = [Q1 - Q0; 0], then
    a, abar, a_prev += da and lambda += dlam. Without it a step would start from the acceleration of the
    old load, and the recurrence (1 - alpha_m) abar1 + alpha_m abar0 = (1 - alpha_f) a1 + alpha_f a0 would
    blend old and new load over the step: a held (zero-order hold) input would act half a step late.
    With it a held input is integrated as held (exactly, for a rigid body). Returns True if the loads
    jumped; dx then holds [da, dlam] (``ga_load_jump_undo`` takes it back)."""
    nz, m = I[H_NZ], I[H_NM]
    assembly.applied_loads(F, I, V, Wk, z, t, Q1)
    jumped = False
    for i in range(nz):
        Q1[i] -= Q0[i]
        if Q1[i] != 0.0:
            jumped = True
    if not jumped:
        return False
    o = I[H_MASS]
    mass = F[o:o + nz * nz].reshape((nz, nz))
    kl, ku = I[H_KL], I[H_KU]
    pos = I[I[H_PERM]:I[H_PERM] + nz + m]
    if m:
        assembly.constraints(F, I, V, Wk, z, v, t, lam, C, G, H, Ct, gam, False, False)
    n = nz + m
    # [M G^T; G 0]: the iteration matrix with c_abar = 1 and no K, D, H terms (s = gh = 0)
    if not ga_iteration_matrix(mass, mass, mass, H, G, 1.0, 0.0, 0.0, A, piv, pos, False, False, kl, ku):
        return False                  # no consistent acceleration (cannot happen for a system that runs)
    for i in range(nz):
        rhs[pos[i]] = Q1[i]
    for r in range(m):
        rhs[pos[nz + r]] = 0.0
    lu_solve(A, piv, rhs, xp, kl, ku)
    for i in range(n):
        dx[i] = xp[pos[i]]
    for i in range(nz):
        a[i] += dx[i]
        abar[i] += dx[i]
        a_prev[i] += dx[i]
    for r in range(m):
        lam[r] += dx[nz + r]
    return True


@njit
def ga_load_jump_undo(dx, a, abar, a_prev, lam):
    nz = a.shape[0]
    for i in range(nz):
        a[i] -= dx[i]
        abar[i] -= dx[i]
        a_prev[i] -= dx[i]
    for r in range(lam.shape[0]):
        lam[r] -= dx[nz + r]


@njit
def ga_load_jump_entry(F, I, X, t, Q0):
    """``ga_load_jump`` on the packed state X (for calls from Python)."""
    nz, m = I[H_NZ], I[H_NM]
    work = ga_work(F, I)
    V, Wk = work[21], work[22]
    Q1, A, piv, rhs, xp, dx = work[24], work[25], work[26], work[27], work[28], work[29]
    z, v, a = X[0:nz], X[nz:2 * nz], X[2 * nz:3 * nz]
    lam, abar, a_prev = X[3 * nz:3 * nz + m], X[3 * nz + m:4 * nz + m], X[4 * nz + m:5 * nz + m]
    return ga_load_jump(F, I, V, Wk, z, v, t, lam, a, abar, a_prev, Q0, Q1, A, piv, rhs, xp, dx,
                        np.empty(m), np.zeros((m, nz)), np.zeros((nz, nz)), np.empty(m), np.empty(m))


@njit
def ga_input_jump(F, I, X, t, old):
    """The inputs in F (their value at t: value + slope (t - time set)) differ from ``old``, those the
    accelerations in X hold for: shift X by ``ga_load_jump`` (the applied loads with ``old`` against those
    with F's). One call from Python; returns whether the inputs jumped."""
    o, k = I[H_INPUTS], I[H_NIN]
    same = True
    for j in range(k):
        b = o + 3 * j
        if old[3 * j] + old[3 * j + 1] * (t - old[3 * j + 2]) != F[b] + F[b + 1] * (t - F[b + 2]):
            same = False
    if same:
        return False
    nz = I[H_NZ]
    new = F[o:o + 3 * k].copy()
    F[o:o + 3 * k] = old
    Q0 = np.empty(nz)
    assembly.applied_loads(F, I, assembly.views(F, I), assembly.work(I), X[:nz], t, Q0)
    F[o:o + 3 * k] = new
    ga_load_jump_entry(F, I, X, t, Q0)
    return True


@njit
def applied_loads_entry(F, I, z, t, Q):
    assembly.applied_loads(F, I, assembly.views(F, I), assembly.work(I), z, t, Q)


@njit
def ga_work(F, I):
    """The scratch arrays of ``ga_step`` for this system (allocated once per call from Python)."""
    nz, m = I[H_NZ], I[H_NM]
    n = nz + m
    return (np.empty(nz), np.empty(nz), np.empty(nz), np.empty(nz), np.empty(nz),
            np.empty(nz), np.empty(nz), np.empty(nz), np.empty(m), np.empty(m),
            np.empty(nz), np.empty((nz, nz)), np.empty((nz, nz)), np.zeros((nz, nz)),
            np.zeros((m, nz)), np.empty(m), np.empty(m), np.empty(m),
            np.empty(n), np.empty(n), np.empty(n), assembly.views(F, I), assembly.work(I),
            np.empty((max(1, I[H_NCTRL]), LAW_PARAMS)),
            np.empty(nz), np.empty((n, n)), np.empty(n, dtype=np.int64), np.empty(n), np.empty(n), np.empty(n),
            np.empty(nz))


@njit
def ga_advance(F, I, X, LU, piv, scal, cnt, opts, t_target):
    """Advance the state (X = [z, v, a, lambda, abar, a_prev], scal) to t_target in compiled code.
    On failure X and scal[S_T] hold the last good state, scal[S_FAILT], scal[S_FAILH] where it failed."""
    return ga_advance_with(F, I, X, LU, piv, scal, cnt, opts, t_target, ga_work(F, I))


@njit
def ga_run(F, I, OI, OF, X, LU, piv, scal, cnt, opts, times, out):
    """``ga_advance`` to each of ``times`` in turn, writing every compiled output (tables OI, OF) there into
    the rows of ``out``. Returns (status, number of times reached)."""
    nz, m = I[H_NZ], I[H_NM]
    work = ga_work(F, I)
    for k in range(times.shape[0]):
        status = ga_advance_with(F, I, X, LU, piv, scal, cnt, opts, times[k], work)
        if status != OK:
            return status, k
        assembly.outputs(F, I, OI, OF, X[0:nz], X[nz:2 * nz], scal[S_T], X[3 * nz:3 * nz + m], out[k])
    return OK, times.shape[0]


@njit
def ga_advance_with(F, I, X, LU, piv, scal, cnt, opts, t_target, work):
    nz, m = I[H_NZ], I[H_NM]
    z = X[0:nz]
    v = X[nz:2 * nz]
    a = X[2 * nz:3 * nz]
    lam = X[3 * nz:3 * nz + m]
    abar = X[3 * nz + m:4 * nz + m]
    a_prev = X[4 * nz + m:5 * nz + m]
    (z1, v1, ab1, a1, a_const, pz, pv, pab, plam, lam1, Q, K, D, H, G, C, Ct, gam, rhs, xp, dx, V, Wk, csave,
     jQ1, jA, jpiv, jrhs, jxp, jdx, jQ0) = work
    controlled = I[H_NCTRL] > 0
    damped = I[H_DAMPED] != 0
    adaptive = opts[O_ADAPTIVE] != 0.0
    h_max, h_min = opts[O_HMAX], opts[O_HMIN]
    h = min(scal[S_HNEXT], h_max) if adaptive else h_max
    single = opts[O_HFIXED] > 0.0
    if single:
        h = opts[O_HFIXED]
    while scal[S_T] < t_target or single:
        t = scal[S_T]
        last = True
        if single:
            h_try = h
        elif adaptive:
            last = t + h >= t_target - 1e-12 * max(1.0, abs(t_target))
            h_try = t_target - t if last else h
        else:
            remaining = t_target - t
            steps = max(1, int(math.ceil(remaining / h_max - 1e-9)))
            h_try = remaining / steps
            last = steps == 1
        jumped = False
        if controlled:          # sampled controllers: their commands are held over the step
            assembly.applied_loads(F, I, V, Wk, z, t, jQ0)
            assembly.sample_controllers(F, I, V, Wk, z, v, lam, t, csave)
            jumped = ga_load_jump(F, I, V, Wk, z, v, t, lam, a, abar, a_prev, jQ0, jQ1, jA, jpiv, jrhs, jxp, jdx,
                                  C, G, H, Ct, gam)
        status = ga_step(F, I, t, h_try, z, v, a, lam, abar, a_prev, scal[S_HASPREV] != 0.0, scal[S_HPREV],
                         LU, piv, scal, cnt, opts, z1, v1, ab1, lam1, a1, a_const, pz, pv, pab, plam, Q, K, D, H,
                         G, C, Ct, gam, rhs, xp, dx, damped, V, Wk)
        accepted = status == OK
        if adaptive and not single:
            accepted, h_new = ga_next_step(h_try, scal[S_ERR], status == OK, h_max)
        if accepted:
            for i in range(nz):
                a_prev[i] = a[i]
                z[i] = z1[i]
                v[i] = v1[i]
                a[i] = a1[i]
                abar[i] = ab1[i]
            for k in range(m):
                lam[k] = lam1[k]
            scal[S_HPREV] = h_try
            scal[S_HASPREV] = 1.0
            scal[S_T] = t_target if (last and not single) else t + h_try
            if adaptive and not single:
                if not last:
                    h = h_new
                scal[S_HNEXT] = h
            if single:
                return OK
            continue
        cnt[C_REJECTED] += 1
        scal[S_FAILT] = t + h_try
        scal[S_FAILH] = h_try
        if controlled:
            assembly.restore_controllers(F, I, csave)
            if jumped:
                ga_load_jump_undo(jdx, a, abar, a_prev, lam)
        if status != OK:
            scal[S_LUVALID] = 0.0
        if not adaptive or single:
            return status
        h = h_new
        if h < h_min:
            scal[S_FAILH] = h
            return H_MIN if status == OK else -status  # -status: h_min reached because of that status
    return OK


MESSAGES = {DIVERGED: "Newton iteration diverged", MAX_ITERATIONS: "Newton iteration did not converge in {it} iterations",
            NON_FINITE: "non-finite state", SINGULAR: "singular or non-finite iteration matrix",
            EVALUATION: "the model could not be evaluated"}


def ga_parameters(rho_inf):
    """(alpha_m, alpha_f, gamma, beta) of the generalised-alpha method for the spectral radius rho_inf at
    infinite frequency (Chung & Hulbert): second order, the high frequencies damped to rho_inf."""
    r = float(rho_inf)
    am = (2 * r - 1) / (r + 1)
    af = r / (r + 1)
    gamma = 0.5 - am + af
    beta = 0.25 * (gamma + 0.5) ** 2
    return am, af, gamma, beta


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
        if not (isinstance(max_iterations, (int, np.integer)) and max_iterations >= 1):
            raise ValueError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
        if not (np.isfinite(newton_tol) and newton_tol > 0):
            raise ValueError(f"newton_tol must be a finite number > 0, got {newton_tol!r}")
        if not (np.isfinite(refresh_rate) and 0 < refresh_rate < 1):
            raise ValueError(f"refresh_rate must be in (0, 1), got {refresh_rate!r}")
        self.rho_inf = float(rho_inf)
        self.alpha_m, self.alpha_f, self.gamma, self.beta = ga_parameters(rho_inf)
        self.tol, self.adaptive = float(tol), bool(adaptive)
        self.newton_tol, self.max_iterations = float(newton_tol), int(max_iterations)
        self.jacobian, self.refresh_rate = jacobian, float(refresh_rate)
        self._opts = np.zeros(N_OPTIONS)
        self._opts[[O_AM, O_AF, O_GAMMA, O_BETA]] = self.alpha_m, self.alpha_f, self.gamma, self.beta
        self._opts[[O_HMAX, O_HMIN, O_TOL, O_NTOL, O_MAXIT]] = self.h_max, self.h_min, self.tol, self.newton_tol, \
            self.max_iterations
        self._opts[[O_NEWTON, O_REFRESH, O_ADAPTIVE, O_SCALE]] = float(jacobian == "newton"), self.refresh_rate, \
            float(self.adaptive), self.system.length_scale
        self._cnt = np.zeros(5, dtype=np.int64)
        self._model = getattr(self.system, "compiled", None)
        n = self.system.n_reduced + self.system.n_constraints
        self._blank_lu = (np.zeros((n, n)), np.zeros(n, dtype=np.int64))
        # the Python driver's view of the mass (CSR rows) and of the band of the iteration matrix
        mass = np.asarray(self.system.mass, dtype=float)
        rows, cols = np.nonzero(mass)
        kl, ku = self._model.band if self._model is not None else (n - 1, n - 1)
        pos = self._model.positions if self._model is not None else np.arange(n, dtype=np.int64)
        self._sparse = (np.searchsorted(rows, np.arange(mass.shape[0] + 1)).astype(np.int64), cols.astype(np.int64),
                        mass[rows, cols].copy(), kl, ku, pos)

    def restart(self, state, v=None):
        new = super().restart(state, v)
        new.extra.update(abar=new.a.copy(), h_next=state.extra.get("h_next", self.h_max), lu=state.extra.get("lu"))
        if self._model is not None:
            new.extra["inputs"] = self._model.input_array()     # the inputs the accelerations hold for
        return new  # no a_prev: the predictor must not extrapolate across the jump

    def _input_jump(self, state, X):
        """An input whose value at the state's time differs from the one the state's accelerations hold for
        (``extra["inputs"]``, from the last step) jumped there: shift the accelerations in X
        (``ga_load_jump``). Called after ``model.sync()``, so the model holds the new inputs."""
        model = self._model
        old = state.extra.get("inputs")
        if old is None or not model.input_names:
            return
        ga_input_jump(model.F, model.I, X, state.t, old)

    # ------------------------------------------------------------ state <-> arrays
    @property
    def counters(self):
        c = self._cnt
        return dict(steps=int(c[C_STEPS]), rejected=int(c[C_REJECTED]), newton_iterations=int(c[C_NEWTON]),
                    factorizations=int(c[C_FACTOR]), force_evaluations=int(c[C_FORCE]))

    @counters.setter
    def counters(self, values):
        self._cnt = np.zeros(5, dtype=np.int64)
        for key, k in (("steps", C_STEPS), ("rejected", C_REJECTED), ("newton_iterations", C_NEWTON),
                       ("factorizations", C_FACTOR), ("force_evaluations", C_FORCE)):
            self._cnt[k] = values.get(key, 0)

    def _pack(self, state):
        """Fresh arrays (the kernel writes into them) holding ``state``: X = [z, v, a, lambda, abar, a_prev],
        the LU factors, and the scalars. A state this integrator made keeps its arrays (``extra["packed"]``,
        of which z, v, a, lam are views), so packing it is a few copies."""
        ex = state.extra
        packed = ex.get("packed")
        if packed is not None and state.z.base is packed[0] and state.v.base is packed[0] \
                and state.a.base is packed[0]:
            X, LU, piv, scal = packed
            scal = scal.copy()
            scal[S_T] = state.t
            return X.copy(), LU.copy(), piv.copy(), scal
        a_prev = ex.get("a_prev")
        X = np.concatenate([state.z, state.v, state.a, state.lam, ex["abar"],
                            state.a if a_prev is None else a_prev])
        lu = ex.get("lu")
        scal = np.zeros(N_SCALARS)
        scal[S_T] = state.t
        scal[S_HPREV] = ex.get("h_prev", self.h_max) or self.h_max
        scal[S_HASPREV] = float(a_prev is not None)
        scal[S_HNEXT] = ex.get("h_next", self.h_max)
        scal[S_LATE] = ex.get("fresh_starts", 0.0)
        if lu is None:
            LU, piv = self._blank_lu[0].copy(), self._blank_lu[1].copy()
        else:
            LU, piv = lu[0].copy(), lu[1].copy()
            scal[S_LUH], scal[S_LUVALID] = lu[2], 1.0
        return X, LU, piv, scal

    def _unpack(self, X, LU, piv, scal):
        nz, m = self.system.n_reduced, self.system.n_constraints
        z, v, a = X[:nz], X[nz:2 * nz], X[2 * nz:3 * nz]
        lam, abar, a_prev = X[3 * nz:3 * nz + m], X[3 * nz + m:4 * nz + m], X[4 * nz + m:]
        extra = {"abar": abar, "lu": (LU, piv, float(scal[S_LUH])) if scal[S_LUVALID] else None,
                 "h_next": float(scal[S_HNEXT]), "fresh_starts": float(scal[S_LATE]), "packed": (X, LU, piv, scal)}
        if self._model is not None:
            extra["inputs"] = self._model.input_array()
        if scal[S_HASPREV]:
            extra["a_prev"], extra["h_prev"] = a_prev, float(scal[S_HPREV])
        return IntegratorState(float(scal[S_T]), z, v, a, lam, extra)

    def _message(self, status, scal):
        if status == H_MIN or status < 0:
            reason = f"error estimate {scal[S_ERR]:.3g} > 1" if status == H_MIN else \
                MESSAGES[-status].format(it=self.max_iterations)
            return (f"step size {scal[S_FAILH]:.3g} below h_min={self.h_min:.3g} at t={scal[S_T]:.6g}: "
                    f"{reason} at t={scal[S_FAILT]:.6g}")
        text = MESSAGES[status].format(it=self.max_iterations)
        return f"{text} at t={scal[S_FAILT]:.6g} (h={scal[S_FAILH]:.3g})"

    # --------------------------------------------------------------- contract
    def step(self, state, h):
        if not (np.isfinite(h) and h > 0):
            return StepResult(False, f"h must be a finite number > 0, got {h!r}", state)
        return self._run(state, state.t + h, h_fixed=float(h))

    def advance(self, state, t_target):
        if not t_target >= state.t:
            return StepResult(False, f"t_target={t_target} is before the current time {state.t}", state)
        if t_target == state.t:
            return StepResult(True, "ok", state)
        return self._run(state, float(t_target))

    def advance_through(self, state, times, tables, n_outputs):
        """Advance through each of ``times`` (ascending), evaluating the ``n_outputs`` compiled outputs
        (``tables`` = (OI, OF) of ``System``) at each: (StepResult, values of shape (len(times), n_outputs),
        number of times reached). One compiled call; only for a system whose laws are all compiled (else
        None)."""
        model = self._model
        if model is None or not model.fully_compiled:
            return None
        OI, OF = tables
        times = np.ascontiguousarray(times, dtype=float)
        out = np.empty((times.size, n_outputs))
        X, LU, piv, scal = self._pack(state)
        model.sync()
        self._input_jump(state, X)
        status, reached = ga_run(model.F, model.I, OI, OF, X, LU, piv, scal, self._cnt, self._opts, times, out)
        if model.controllers:
            model.readback()
        new = self._unpack(X, LU, piv, scal)
        result = StepResult(True, "ok", new) if status == OK else StepResult(False, self._message(status, scal), new)
        return result, out[:reached], int(reached)

    def _run(self, state, t_target, h_fixed=0.0):
        opts = self._opts
        if h_fixed:
            opts = opts.copy()
            opts[O_HFIXED] = h_fixed
        model = self._model
        if model is not None and model.fully_compiled:
            X, LU, piv, scal = self._pack(state)
            model.sync()
            self._input_jump(state, X)
            status = ga_advance(model.F, model.I, X, LU, piv, scal, self._cnt, opts, t_target)
            if model.controllers:
                model.readback()
        else:
            X, LU, piv, scal = self._pack(state)
            if model is not None:
                model.sync(state.t)
                self._input_jump(state, X)
            status = self._advance_python(X, LU, piv, scal, opts, t_target)
        new = self._unpack(X, LU, piv, scal)
        if status == OK:
            return StepResult(True, "ok", new, float(scal[S_ERR]))
        return StepResult(False, self._message(status, scal), new, float(scal[S_ERR]))

    # ------------------------------------------- the same pieces, driven from Python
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
        mass = np.ascontiguousarray(sys.mass, dtype=float)
        zeros = np.zeros((nz, nz))
        single = opts[O_HFIXED] > 0
        h = opts[O_HFIXED] if single else (min(scal[S_HNEXT], self.h_max) if self.adaptive else self.h_max)
        while scal[S_T] < t_target or single:
            t = scal[S_T]
            last = True
            if single:
                h_try = h
            elif self.adaptive:
                last = t + h >= t_target - 1e-12 * max(1.0, abs(t_target))
                h_try = t_target - t if last else h
            else:
                steps = max(1, int(np.ceil((t_target - t) / self.h_max - 1e-9)))
                h_try = (t_target - t) / steps
                last = steps == 1
            saved = self._sample_controllers_python(X, t)
            status, z1, v1, a1, ab1, lam1 = self._step_python(t, h_try, z, v, a, lam, abar, a_prev, LU, piv, scal,
                                                              mass, zeros, am, af, gm, bt)
            accepted = status == OK
            if self.adaptive and not single:
                accepted, h_new = ga_next_step(h_try, scal[S_ERR], status == OK, self.h_max)
            if accepted:
                a_prev[:], z[:], v[:], a[:], abar[:], lam[:] = a, z1, v1, a1, ab1, lam1
                scal[S_HPREV], scal[S_HASPREV] = h_try, 1.0
                scal[S_T] = t_target if (last and not single) else t + h_try
                if self.adaptive and not single:
                    h = h_new if not last else h
                    scal[S_HNEXT] = h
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
            if not self.adaptive or single:
                return status
            h = h_new
            if h < self.h_min:
                scal[S_FAILH] = h
                return H_MIN if status == OK else -status
        return OK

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
        applied_loads_entry(model.F, model.I, z, t, Q0)
        self.system.sample_controllers(z, v, lam, t)
        model.sync(t)
        ga_load_jump_entry(model.F, model.I, X, t, Q0)
        return saved, before

    def _step_python(self, t, h, z, v, a, lam, abar, a_prev, LU, piv, scal, mass, zeros, am, af, gm, bt):
        nz, m = z.size, lam.size
        t1, s = t + h, bt * h * h
        c_abar = (1 - am) / (1 - af)
        a_const = (am * abar - af * a) / (1 - af)
        z1, v1, ab1 = np.empty(nz), np.empty(nz), np.empty(nz)
        ga_predict(h, am, bt, gm, z, v, a, abar, a_prev, scal[S_HASPREV] != 0, scal[S_HPREV], z1, v1, ab1)
        lam1 = lam.copy()
        fail = (EVALUATION, z1, v1, None, ab1, lam1)
        if scal[S_LUVALID] and abs(scal[S_LUH] - h) > 0.05 * h:
            scal[S_LUVALID] = 0.0
        newton = self.jacobian == "newton"
        fresh_start = scal[S_LATE] > 0.0
        need = not scal[S_LUVALID] or newton or fresh_start
        late = False
        scale = self.system.length_scale + np.max(np.abs(z1))
        tol, floor = max(self.newton_tol * np.max(np.abs(z1 - z)), 1e-15 * scale), 1e-13 * scale
        previous, growth, any_fresh = -1.0, 0, False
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
                ok = ga_iteration_matrix(mass, np.ascontiguousarray(K, dtype=float),
                                         zeros if D is None else np.ascontiguousarray(D),
                                         zeros if H is None else np.ascontiguousarray(H),
                                         np.ascontiguousarray(G, dtype=float), c_abar, s, gm * h, LU, piv, pos,
                                         D is not None, m > 0, kl, ku)
                if not ok:
                    return (SINGULAR,) + fail[1:]
                scal[S_LUVALID], scal[S_LUH] = 1.0, h
            size = ga_correction(mptr, mcol, mval, np.ascontiguousarray(Q, dtype=float),
                                 np.ascontiguousarray(G, dtype=float), np.ascontiguousarray(C, dtype=float), LU, piv,
                                 pos, kl, ku, c_abar, a_const, s, gm / (bt * h), z1, v1, ab1, lam1, rhs, xp, dx)
            self._cnt[C_NEWTON] += 1
            if not size < np.inf:
                return (NON_FINITE,) + fail[1:]
            it += 1
            verdict, need, growth = ga_verdict(size, previous, tol, floor, fresh, growth, self.refresh_rate,
                                               newton, self.max_iterations - it)
            if verdict == CONVERGED:
                converged = True
                break
            if verdict == GROWING:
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
