"""The stand-in's mechanism entries over flat buffers (layout: ``plan``), from the feasibility
prototype's native step: ``sizes``, ``init`` (the consistent state at t0, the library's dense solve) and
``step`` (one communication step: the inputs held from t, their jump handled as ``Simulation`` does,
``ga_advance_with`` to t + h, rolled back on failure, the outputs with the angles continued). No entry
allocates: every array is a view of the caller's buffers."""
import math

import numba
import numpy as np

from ancf_model.compiled import assembly
from ancf_model.compiled.layout import H_INPUTS, H_LAW, H_MASS, H_NCTRL, H_NDMAX, H_NIN, H_NLAW, H_NM, H_NQ, H_NZ
from ancf_model.compiled.linalg import lu_factor, lu_solve
from ancf_model.drives import LAW_PARAMS
from ancf_model.integrators.generalized_alpha.drivers import ga_advance_with
from ancf_model.integrators.generalized_alpha.method import (C_FACTOR, C_NEWTON, C_REJECTED, C_STEPS, N_OPTIONS,
                                                             N_SCALARS, O_HMAX, OK, S_FAILH, S_FAILT, S_HNEXT,
                                                             S_HPREV, S_T)
from ancf_model.integrators.generalized_alpha.step import ga_load_jump

from .plan import (INFO_FACTORIZATIONS, INFO_FAIL_H, INFO_FAIL_T, INFO_NEWTON, INFO_REJECTED, INFO_STATUS,
                   INFO_STEPS, INFO_T, N_HEADER, N_INFO, STANDIN_ABI)

njit = numba.njit(nogil=True)
TWO_PI = 2.0 * math.pi
TIME_TOLERANCE = 1e-9
BAD_SIZES, BAD_TIME, SINGULAR_START = -1, -2, -3


@njit
def _take(W, o, k):
    return W[o:o + k], o + k


@njit
def _square(W, o, r, c):
    return W[o:o + r * c].reshape((r, c)), o + r * c


@njit
def model(F, I):
    """(model F, model I, OF, OI, unwrap flags, options) as views of the stand-in's F and I."""
    nF, nI, nOF, nOI, ny = I[3], I[4], I[5], I[6], I[7]
    Fm, Im = F[0:nF], I[N_HEADER:N_HEADER + nI]
    OF, opts = F[nF:nF + nOF], F[nF + nOF:nF + nOF + N_OPTIONS]
    o = N_HEADER + nI
    return Fm, Im, OF, I[o:o + nOI], I[o + nOI:o + nOI + ny], opts


@njit
def sizes_of(F, I):
    """(nS, nSI, nW, nWI, n_inputs, n_outputs, n_info, abi_version); nS, nSI as plan.state_sizes."""
    _, Im, _, _, _, _ = model(F, I)
    nz, m, nq, nd = Im[H_NZ], Im[H_NM], Im[H_NQ], Im[H_NDMAX]
    n = nz + m
    nctrl, nin, nlaw = max(1, Im[H_NCTRL]), Im[H_NIN], Im[H_NLAW]
    nX = 5 * nz + m + N_SCALARS + n * n
    nW = (8 * nz + 2 * m                     # z1 v1 ab1 a1 a_const pz pv pab | plam lam1
          + nz + 3 * nz * nz + m * nz + 3 * m  # Q K D H G C Ct gam
          + 3 * n                            # rhs xp dx
          + 2 * nq + 3 * nd + 2 * nd * nd + 8 * nd + 16   # assembly.work: q qd e Qe f Ke ke W
          + nctrl * LAW_PARAMS               # the controllers' saved parameters
          + nz + n * n + 3 * n + nz          # the load jump: Q1 A rhs xp dx Q0
          + 6 * max(1, nin)                  # the inputs before this step, and the new ones
          + nX                               # backup of X, scalars, LU
          + nlaw * LAW_PARAMS + 3 * max(1, nin))   # backup of the laws' parameters and the inputs
    return nX + I[7], n + 5, nW, nd + 2 * n, nin, I[7], N_INFO, STANDIN_ABI


@njit
def carve(F, I, W, WI):
    """The scratch tuple of ``ga_advance_with`` (the order of ``drivers.ga_work``) as views of W and WI,
    and the offsets of what is left of them."""
    nz, m, nq, nd = I[H_NZ], I[H_NM], I[H_NQ], I[H_NDMAX]
    n = nz + m
    o = 0
    z1, o = _take(W, o, nz)
    v1, o = _take(W, o, nz)
    ab1, o = _take(W, o, nz)
    a1, o = _take(W, o, nz)
    a_const, o = _take(W, o, nz)
    pz, o = _take(W, o, nz)
    pv, o = _take(W, o, nz)
    pab, o = _take(W, o, nz)
    plam, o = _take(W, o, m)
    lam1, o = _take(W, o, m)
    Q, o = _take(W, o, nz)
    K, o = _square(W, o, nz, nz)
    D, o = _square(W, o, nz, nz)
    H, o = _square(W, o, nz, nz)
    G, o = _square(W, o, m, nz)
    C, o = _take(W, o, m)
    Ct, o = _take(W, o, m)
    gam, o = _take(W, o, m)
    rhs, o = _take(W, o, n)
    xp, o = _take(W, o, n)
    dx, o = _take(W, o, n)
    q, o = _take(W, o, nq)
    qd, o = _take(W, o, nq)
    e, o = _take(W, o, nd)
    Qe, o = _take(W, o, nd)
    f, o = _take(W, o, nd)
    Ke, o = _square(W, o, nd, nd)
    ke, o = _square(W, o, nd, nd)
    Ww, o = _take(W, o, 8 * nd + 16)
    csave, o = _square(W, o, max(1, I[H_NCTRL]), LAW_PARAMS)
    jQ1, o = _take(W, o, nz)
    jA, o = _square(W, o, n, n)
    jrhs, o = _take(W, o, n)
    jxp, o = _take(W, o, n)
    jdx, o = _take(W, o, n)
    jQ0, o = _take(W, o, nz)
    Wk = (q, qd, e, Qe, f, Ke, ke, Ww, WI[0:nd])
    work = (z1, v1, ab1, a1, a_const, pz, pv, pab, plam, lam1, Q, K, D, H, G, C, Ct, gam, rhs, xp, dx,
            assembly.views(F, I), Wk, csave, jQ1, jA, WI[nd:nd + n], jrhs, jxp, jdx, jQ0)
    return work, o, nd + n


@njit
def outputs_into(F, I, OF, OI, flags, V, q, qd, z, v, lam, t, y, unwrap):
    """Every compiled output into y (assembly.outputs on scratch); with ``unwrap`` the flagged angles
    continue from y's values."""
    assembly.full_coordinates(F, I, z, q)
    assembly.full_velocities(F, I, v, qd)
    inputs = V[5]
    for k in range(y.shape[0]):
        r = 6 * k
        code, law = OI[r], OI[r + 1]
        idx = OI[OI[r + 2]:OI[r + 2] + OI[r + 3]]
        data = OF[OI[r + 4]:OI[r + 4] + OI[r + 5]]
        mag = assembly.law_value(F, I, inputs, law, t, 0) if code == assembly.MAGNITUDE else 0.0
        val = assembly.output_value(code, idx, data, q, qd, lam, mag)
        if unwrap and flags[k] != 0:
            val += TWO_PI * round((y[k] - val) / TWO_PI)
        y[k] = val


@njit
def _report(info, status, scal, cnt):
    info[INFO_STATUS] = status
    info[INFO_T] = scal[S_T]
    info[INFO_FAIL_T] = scal[S_FAILT]
    info[INFO_FAIL_H] = scal[S_FAILH]
    info[INFO_STEPS] = cnt[C_STEPS]
    info[INFO_REJECTED] = cnt[C_REJECTED]
    info[INFO_NEWTON] = cnt[C_NEWTON]
    info[INFO_FACTORIZATIONS] = cnt[C_FACTOR]


@njit
def _set_inputs(Fm, Im, u, du, t):
    oi = Im[H_INPUTS]
    for k in range(Im[H_NIN]):
        Fm[oi + 3 * k] = u[k]
        Fm[oi + 3 * k + 1] = du[k]
        Fm[oi + 3 * k + 2] = t


@njit
def _state(Im, S, SI, ny):
    nz, m = Im[H_NZ], Im[H_NM]
    n = nz + m
    nx = 5 * nz + m
    X, scal = S[0:nx], S[nx:nx + N_SCALARS]
    LU = S[nx + N_SCALARS:nx + N_SCALARS + n * n].reshape((n, n))
    o = nx + N_SCALARS + n * n
    return X, scal, LU, S[o:o + ny], SI[0:n], SI[n:n + 5], o


@njit
def init_arrays(F, I, S, SI, W, WI, t0, u, du, y, info):
    """The consistent state at t0 from S[0:2 nz] = z0, v0 (the rest of S and SI is overwritten): a and
    lambda from [M G^T; G 0] [a; lambda] = [Q; gamma] in the natural order (System.accelerations),
    abar = a_prev = a, the scalars of a fresh state, blank LU factors; the outputs into y."""
    if I[0] != STANDIN_ABI:
        return BAD_SIZES
    Fm, Im, OF, OI, flags, opts = model(F, I)
    nz, m = Im[H_NZ], Im[H_NM]
    n = nz + m
    for i in range(W.shape[0]):
        W[i] = 0.0
    for i in range(WI.shape[0]):
        WI[i] = 0
    _set_inputs(Fm, Im, u, du, t0)
    work, _, _ = carve(Fm, Im, W, WI)
    V, Wk = work[21], work[22]
    Q, K, D, H, G, C, Ct, gam = work[10], work[11], work[12], work[13], work[14], work[15], work[16], work[17]
    A, piv, rhs, xp = work[25], work[26], work[27], work[28]
    X, scal, LU, ylast, piv_s, cnt, _ = _state(Im, S, SI, y.shape[0])
    z, v = X[0:nz], X[nz:2 * nz]
    lam0 = work[9]
    assembly.assemble(Fm, Im, V, Wk, z, v, t0, Q, K, D, False)
    if m:
        assembly.constraints(Fm, Im, V, Wk, z, v, t0, lam0, C, G, H, Ct, gam, False, True)
    o_m = Im[H_MASS]
    for i in range(nz):
        for j in range(nz):
            A[i, j] = Fm[o_m + i * nz + j]
    for r in range(m):
        for j in range(nz):
            A[j, nz + r] = G[r, j]
            A[nz + r, j] = G[r, j]
        for j in range(m):
            A[nz + r, nz + j] = 0.0
    for i in range(nz):
        xp[i] = Q[i]
    for r in range(m):
        xp[nz + r] = gam[r]
    if not lu_factor(A, piv, n - 1, n - 1):
        return SINGULAR_START
    lu_solve(A, piv, xp, rhs, n - 1, n - 1)
    for i in range(nz):
        X[2 * nz + i] = rhs[i]                # a
        X[3 * nz + m + i] = rhs[i]            # abar
        X[4 * nz + m + i] = rhs[i]            # a_prev (unused while S_HASPREV = 0)
    for r in range(m):
        X[3 * nz + r] = rhs[nz + r]
    for k in range(N_SCALARS):
        scal[k] = 0.0
    scal[S_T] = t0
    scal[S_HPREV] = opts[O_HMAX]
    scal[S_HNEXT] = opts[O_HMAX]
    for i in range(n):
        piv_s[i] = 0
        for j in range(n):
            LU[i, j] = 0.0
    for k in range(5):
        cnt[k] = 0
    outputs_into(Fm, Im, OF, OI, flags, V, Wk[0], Wk[1], z, v, X[3 * nz:3 * nz + m], t0, y, False)
    for k in range(y.shape[0]):
        ylast[k] = y[k]
    _report(info, OK, scal, cnt)
    return OK


@njit
def step_arrays(F, I, S, SI, W, WI, t, h, u, du, y, info):
    """One communication step from t to t + h (Simulation.set_input then advance_to): the inputs u (+ du
    (s - t)) held from t, their jump at t handled, ``ga_advance_with``; on failure S, SI, F roll back."""
    if I[0] != STANDIN_ABI:
        return BAD_SIZES
    Fm, Im, OF, OI, flags, opts = model(F, I)
    nz, m, nin = Im[H_NZ], Im[H_NM], Im[H_NIN]
    n = nz + m
    X, scal, LU, ylast, piv, cnt, nX = _state(Im, S, SI, y.shape[0])
    t0 = scal[S_T]
    if not (abs(t - t0) <= TIME_TOLERANCE * max(1.0, abs(t0)) and h > 0.0 and h < np.inf):
        return BAD_TIME
    work, o, oi_w = carve(Fm, Im, W, WI)
    V, Wk = work[21], work[22]
    H, G, C, Ct, gam = work[13], work[14], work[15], work[16], work[17]
    jQ1, jA, jpiv, jrhs, jxp, jdx, jQ0 = work[24], work[25], work[26], work[27], work[28], work[29], work[30]
    for i in range(nz):                      # ga_work's H and G start as zeros
        for j in range(nz):
            H[i, j] = 0.0
        for r in range(m):
            G[r, i] = 0.0
    ni3 = 3 * max(1, nin)
    old, o = _take(W, o, ni3)
    new, o = _take(W, o, ni3)
    backup, o = _take(W, o, nX)
    nlaw = Im[H_NLAW]
    lo = Im[Im[H_LAW] + 1] if nlaw else 0
    ln = nlaw * LAW_PARAMS
    law_backup, o = _take(W, o, ln)
    in_backup, o = _take(W, o, ni3)
    pbackup = WI[oi_w:oi_w + n]
    for i in range(nX):
        backup[i] = S[i]
    for i in range(n):
        pbackup[i] = piv[i]
    for i in range(ln):
        law_backup[i] = Fm[lo + i]
    oi = Im[H_INPUTS]
    for k in range(3 * nin):                 # the inputs the accelerations hold for
        old[k] = Fm[oi + k]
        in_backup[k] = Fm[oi + k]
    _set_inputs(Fm, Im, u, du, t0)
    same = True                              # drivers.ga_input_jump, on scratch
    for j in range(nin):
        b = oi + 3 * j
        if old[3 * j] + old[3 * j + 1] * (t0 - old[3 * j + 2]) != Fm[b] + Fm[b + 1] * (t0 - Fm[b + 2]):
            same = False
    z, v, a = X[0:nz], X[nz:2 * nz], X[2 * nz:3 * nz]
    lam, abar, a_prev = X[3 * nz:3 * nz + m], X[3 * nz + m:4 * nz + m], X[4 * nz + m:5 * nz + m]
    if not same:
        for k in range(3 * nin):
            new[k] = Fm[oi + k]
            Fm[oi + k] = old[k]
        assembly.applied_loads(Fm, Im, V, Wk, z, t0, jQ0)
        for k in range(3 * nin):
            Fm[oi + k] = new[k]
        ga_load_jump(Fm, Im, V, Wk, z, v, t0, lam, a, abar, a_prev, jQ0, jQ1, jA, jpiv, jrhs, jxp, jdx,
                     C, G, H, Ct, gam)
    status = ga_advance_with(Fm, Im, X, LU, piv, scal, cnt, opts, t + h, work)
    if status != OK:                         # roll back (Simulation.advance_to does)
        _report(info, status, scal, cnt)
        for i in range(nX):
            S[i] = backup[i]
        for i in range(n):
            piv[i] = pbackup[i]
        for i in range(ln):
            Fm[lo + i] = law_backup[i]
        for k in range(3 * nin):
            Fm[oi + k] = in_backup[k]
        info[INFO_T] = scal[S_T]
        return status if status > 0 else -status
    for k in range(y.shape[0]):
        y[k] = ylast[k]
    outputs_into(Fm, Im, OF, OI, flags, V, Wk[0], Wk[1], z, v, lam, scal[S_T], y, True)
    for k in range(y.shape[0]):
        ylast[k] = y[k]
    _report(info, OK, scal, cnt)
    return OK
