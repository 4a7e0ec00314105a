"""One compiled generalised-alpha step (``ga_step``: the Newton iteration with its matrix refreshes), and
the jump of the accelerations when the applied loads jump at a step start (``ga_load_jump``)."""
import numpy as np

from ...compiled import assembly
from ...compiled.jit import njit
from ...compiled.layout import H_GCOL, H_GNNZ, H_KL, H_KU, H_MCOL, H_MPTR, H_MVAL, H_NM, H_NZ, H_PERM
from ...compiled.linalg import band_zero, lu_solve
from .method import (OK, DIVERGED, MAX_ITERATIONS, NON_FINITE, SINGULAR, CONVERGED, GROWING, REJECT,
                    O_AM, O_AF, O_GAMMA, O_BETA, O_TOL, O_NTOL, O_MAXIT, O_NEWTON, O_REFRESH, O_ADAPTIVE, O_SCALE,
                    S_LUH, S_LUVALID, S_ERR, S_LATE, S_INC, S_TOL, S_UNK, FRESH_STARTS, C_STEPS,
                    C_NEWTON, C_FACTOR, C_FORCE)
from .newton import ga_copy, ga_correction, ga_error, ga_iteration_matrix, ga_predict, ga_sizes, ga_undo, ga_verdict


@njit
def ga_step(F, I, t, h, t1, z, v, a, lam, abar, a_prev, has_prev, h_prev, LU, piv, scal, cnt, opts,
            z1, v1, ab1, lam1, a1, a_const, pz, pv, pab, plam, Q, K, D, H, G, C, Ct, gam, rhs, xp, dx, damped, V,
            Wk):
    """One compiled step of size h from (t, z, v, a, lam, abar) into (z1, v1, a1, lam1, ab1), its equations
    at t1 (t + h, or just before it where a law jumps there: its left limit); the predictor extrapolates
    a1 linearly if ``has_prev``, else a1 = a0.
    The LU factors (and scal[S_LUH], scal[S_LUVALID]) are refreshed in place when needed. Returns status."""
    nz, m = z.shape[0], lam.shape[0]
    am, af, gm, bt = opts[O_AM], opts[O_AF], opts[O_GAMMA], opts[O_BETA]
    mptr = I[I[H_MPTR]:I[H_MPTR] + nz + 1]
    mcol = I[I[H_MCOL]:I[H_MCOL] + mptr[nz]]
    mval = F[I[H_MVAL]:I[H_MVAL] + mptr[nz]]
    kl, ku = I[H_KL], I[H_KU]
    pos = I[I[H_PERM]:I[H_PERM] + nz + m]
    gcol = I[I[H_GCOL]:I[H_GCOL] + max(1, m) * I[H_GNNZ]].reshape((max(1, m), I[H_GNNZ]))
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
    worst, worst_size, worst_tol = 0, 0.0, 0.0
    while it < max_it:
        fresh = need
        any_fresh = any_fresh or fresh
        assembly.assemble(F, I, V, Wk, z1, v1, t1, Q, K, D, need)
        cnt[C_FORCE] += 1
        if m:
            if need:
                band_zero(H)
            assembly.constraints(F, I, V, Wk, z1, v1, t1, lam1, C, G, H, Ct, gam, need, False)
        if need:
            cnt[C_FACTOR] += 1
            late = late or it > 0
            if not ga_iteration_matrix(mptr, mcol, mval, K, D, H, G, gcol, c_abar, s, gm * h, LU, piv, pos, damped,
                                       m > 0, kl, ku):
                scal[S_LUVALID] = 0.0
                return SINGULAR
            scal[S_LUVALID] = 1.0
            scal[S_LUH] = h
        size = ga_correction(mptr, mcol, mval, Q, G, gcol, C, LU, piv, pos, kl, ku, c_abar, a_const, s,
                             gm / (bt * h), z1, v1, ab1, lam1, rhs, xp, dx)
        cnt[C_NEWTON] += 1
        if not size < np.inf:
            return NON_FINITE
        it += 1
        size, residual, at_floor, worst, worst_size, worst_tol = ga_sizes(
            LU, G, gcol, dx, rhs, pos, Q, v1, lam1, s, gm / (bt * h), opts[O_NTOL], h, dmax, tol, floor)
        verdict, need, growth = ga_verdict(size, residual, previous, at_floor, fresh, growth, opts[O_REFRESH], newton,
                                           max_it - it)
        if verdict == CONVERGED:
            converged = True
            break
        if verdict == GROWING:
            scal[S_INC], scal[S_TOL], scal[S_UNK] = worst_size, worst_tol, worst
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
        scal[S_INC], scal[S_TOL], scal[S_UNK] = worst_size, worst_tol, worst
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
    mptr = I[I[H_MPTR]:I[H_MPTR] + nz + 1]
    mcol = I[I[H_MCOL]:I[H_MCOL] + mptr[nz]]
    mval = F[I[H_MVAL]:I[H_MVAL] + mptr[nz]]
    kl, ku = I[H_KL], I[H_KU]
    pos = I[I[H_PERM]:I[H_PERM] + nz + m]
    gcol = I[I[H_GCOL]:I[H_GCOL] + max(1, m) * I[H_GNNZ]].reshape((max(1, m), I[H_GNNZ]))
    if m:
        assembly.constraints(F, I, V, Wk, z, v, t, lam, C, G, H, Ct, gam, False, False)
    n = nz + m
    # [M G^T; G 0] (band storage): the iteration matrix with c_abar = 1 and no K, D, H terms (s = gh = 0)
    if not ga_iteration_matrix(mptr, mcol, mval, H, H, H, G, gcol, 1.0, 0.0, 0.0, A, piv, pos, False, False, kl,
                               ku):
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
