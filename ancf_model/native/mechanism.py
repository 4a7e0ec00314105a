"""The family "mechanism": a ``System`` under generalized-alpha as three compiled entries over flat buffers
(``native.abi`` for the contract, ``native.buffers`` for the layout of S, SI, W, WI).

    mechanism_sizes(F, I, sizes)
    mechanism_init(F, I, S, SI, W, WI, t0, u, du, y, info)
    mechanism_step(F, I, S, SI, W, WI, t, h, u, du, y, info)

``init``: S holds z0 and v0 (in X) and the initial dynamic block, as ``plan`` writes them; it sets the input
slots to u (slope du) at t0, computes the consistent accelerations and multipliers from
[M G^T; G 0] [a; lambda] = [Q; gamma] (Eq. 54), a fresh integrator state and the outputs y.

``step`` is one communication step from the state's time t to t + h (``Simulation.advance_to``):
 1. the inputs are u from t on, or linear u + du (s - t);
 2. each held-speed drive starts its interval (its angle carried over, the input's speed taken); if a
    prescribed speed jumps, the velocity is projected on the new constraints (impulse-momentum balance) and
    the integrator restarts from consistent accelerations;
 3. otherwise, if h > 0 and the inputs' value at t changed, the accelerations jump with the applied loads
    (``ga_load_jump``: a held input acts from t, not half a step late);
 4. sub-steps of at most h_max (or adaptive) land exactly on t + h and on the laws' breakpoints, a failed
    one retried and halved (``ga_advance_with``);
 5. the outputs y at t + h, the angles that the table marks unwrapped continued from the last outputs.
On failure (status > 0) S and SI are as before the call (the counters excepted: they count the work
done), info holds the reason, y is unchanged. h = 0 does 1, 2 and 5 (the outputs with the new inputs).

``mechanism_run`` (the library's ``Simulation.run``, not an ABI entry) advances through a grid of output
times in one call, as ``GeneralizedAlpha.advance_through`` did.
"""
import math

from ..compiled import assembly
from ..compiled.jit import njit
from ..compiled.layout import HEADER, H_INPUTS, H_NDRIVE, H_NIN, H_OPTS, H_OUT, H_OUTF, H_UNWRAP
from ..error_estimate import D_ACCURACY, D_SCALE, PASSED_ESTIMATE, PASSED_NONE, _EST, _HELD_WARNED, _WARNED, \
    _held_cost, native_sample, native_start
from ..outputs import ERROR_ESTIMATE
from ..integrators.generalized_alpha.drivers import ga_advance_with, ga_run_with, inputs_jumped, swap_inputs
from ..integrators.generalized_alpha.method import (C_FACTOR, C_NEWTON, C_REJECTED, C_STEPS, N_OPTIONS,
                                                   N_SCALARS, O_HMAX, S_HNEXT, S_HPREV, S_LUH, S_LUVALID, S_T)
from ..integrators.generalized_alpha.report import ga_report
from ..integrators.generalized_alpha.step import ga_load_jump
from .abi import (ABI_VERSION, BAD_BUFFERS, FAMILY_MECHANISM, I_ABI, I_FAMILY, I_NF, I_NI, INFO_FACTORIZATIONS,
                  INFO_NEWTON, INFO_REJECTED, INFO_STEPS, INFO_T, INFO_WARNING, INFO_WARNING_LIMIT,
                  INFO_WARNING_VALUE, MSG_BAD_HEADER, MSG_ESTIMATE_PASSED, MSG_HELD_PASSED, MSG_INCONSISTENT, N_INFO,
                  N_SIZES, OK,
                  SINGULAR, SZ_ABI, SZ_NIN, SZ_NINFO, SZ_NOUT, SZ_NS, SZ_NSI, SZ_NW, SZ_NWI)
from .checks import check_inputs, check_step, clear, refuse, refuse_buffers
from .buffers import N_COUNTERS, SI_CNT, carve, dims, estimate_blocks, header_matches, offsets, state_layout, \
    state_views, work_sizes
from .restart import begin_drives, consistent_accelerations, project_velocity

TWO_PI = 2.0 * math.pi


@njit
def _is_mechanism(F, I):
    return (I.shape[0] >= HEADER and I[I_ABI] == ABI_VERSION and I[I_FAMILY] == FAMILY_MECHANISM
            and I[I_NI] == I.shape[0] and I[I_NF] == F.shape[0])


@njit
def _check(F, I, S, SI, W, WI, u, du, y, info, header):
    """OK, or BAD_BUFFERS unless the arrays are a mechanism of this ABI version with the lengths it needs
    (``header``: also SI's header), or BAD_INPUT for an input that is not finite."""
    if not clear(info):
        return BAD_BUFFERS
    n_s, n_si, n_w, n_wi, nin, nout = mechanism_lengths(F, I)
    if n_s < 0 or S.shape[0] != n_s or SI.shape[0] != n_si or W.shape[0] < n_w or WI.shape[0] < n_wi \
            or u.shape[0] < nin or du.shape[0] < nin or y.shape[0] < nout:
        return refuse_buffers(info)
    if header and not header_matches(I, SI):
        return refuse(info, BAD_BUFFERS, MSG_BAD_HEADER, 0.0, 0.0, 0.0)
    return check_inputs(u, du, nin, info)


@njit
def mechanism_lengths(F, I):
    """(len(S), len(SI), len(W), len(WI), inputs, outputs), or all -1 if F, I are not a mechanism."""
    if not _is_mechanism(F, I):
        return -1, -1, -1, -1, -1, -1
    nz, m, n, nin, nout = dims(I)
    o_x, o_dyn, o_hold, o_y, o_est, o_lu, n_s, o_piv, o_cnt, n_si = offsets(I)
    n_w, n_wi = work_sizes(I, n_s, n_si)
    return n_s, n_si, n_w, n_wi, nin, nout


@njit
def mechanism_sizes(F, I, sizes):
    """sizes[SZ_*] = len(S), len(SI), len(W), len(WI), inputs, outputs, len(info), the ABI version."""
    n_s, n_si, n_w, n_wi, nin, nout = mechanism_lengths(F, I)
    if sizes.shape[0] < N_SIZES or n_s < 0:
        return BAD_BUFFERS
    sizes[SZ_NS], sizes[SZ_NSI], sizes[SZ_NW], sizes[SZ_NWI] = n_s, n_si, n_w, n_wi
    sizes[SZ_NIN], sizes[SZ_NOUT], sizes[SZ_NINFO], sizes[SZ_ABI] = nin, nout, N_INFO, ABI_VERSION
    return OK


@njit
def _set_inputs(I, dyn, u, du, t):
    """The input slots: u from t on, with slope du."""
    o = I[H_INPUTS]
    for k in range(I[H_NIN]):
        dyn[o + 3 * k] = u[k]
        dyn[o + 3 * k + 1] = du[k]
        dyn[o + 3 * k + 2] = t


@njit
def _hold_inputs(I, dyn, hold):
    """The accelerations now hold for the input slots in dyn."""
    o = I[H_INPUTS]
    for j in range(3 * I[H_NIN]):
        hold[j] = dyn[o + j]


@njit
def _fresh_scalars(scal, t, h_max, h_next, keep_lu):
    """The scalars of a fresh integrator state at t (no previous step to extrapolate from), the LU factors
    kept if ``keep_lu`` (as ``GeneralizedAlpha`` packs a restarted state)."""
    lu_h, lu_valid = scal[S_LUH], scal[S_LUVALID]
    for k in range(N_SCALARS):
        scal[k] = 0.0
    scal[S_T] = t
    scal[S_HPREV] = h_max
    scal[S_HNEXT] = h_next
    if keep_lu:
        scal[S_LUH] = lu_h
        scal[S_LUVALID] = lu_valid


@njit
def _split(I, X):
    """z, v, a, lambda, abar, a_prev: views of X."""
    nz, m, n, nin, nout = dims(I)
    return (X[0:nz], X[nz:2 * nz], X[2 * nz:3 * nz], X[3 * nz:3 * nz + m], X[3 * nz + m:4 * nz + m],
            X[4 * nz + m:5 * nz + m])


@njit
def _consistent(F, I, work, X, t):
    """a, lambda consistent at (z, v, t); abar = a_prev = a. False if the augmented matrix is singular."""
    z, v, a, lam, abar, a_prev = _split(I, X)
    if not consistent_accelerations(F, I, work, z, v, t, a, lam):
        return False
    for i in range(a.shape[0]):
        abar[i] = a[i]
        a_prev[i] = a[i]
    return True


@njit
def _outputs(F, I, dyn, X, t, y_last, y, Wk, unwrap):
    """Every output at the state into y (and the state's last outputs); with ``unwrap`` the flagged angles
    continue from the last outputs (``Simulation``'s unwrapping). ``Wk``: the assembly's scratch."""
    nz, m, n, nin, nout = dims(I)
    assembly.outputs_into(F, I, dyn, I[I[H_OUT]:], F[I[H_OUTF]:], X[0:nz], X[nz:2 * nz], t, X[3 * nz:3 * nz + m],
                          Wk[0], Wk[1], y[0:nout])
    flags = I[I[H_UNWRAP]:I[H_UNWRAP] + nout]
    for k in range(nout):
        if unwrap and flags[k] != 0:
            y[k] += TWO_PI * round((y_last[k] - y[k]) / TWO_PI)
        y_last[k] = y[k]


@njit
def _estimates(F, I, S, SI, y, y_last, t, mode, changed, sloped, info):
    """The error-estimate outputs (``outputs.ErrorEstimate``) from their sources' values in y: mode 0 a fresh
    estimate (init), 1 one communication step's sample (``error_estimate.native_sample``; the first warning
    of the step into info[INFO_WARNING*]), 2 the estimates as they are (a step of h = 0)."""
    nz, m, n, nin, nout = dims(I)
    OI, OF = I[I[H_OUT]:], F[I[H_OUTF]:]
    blocks = estimate_blocks(I, S, SI)
    j = 0
    for k in range(nout):
        r = 6 * k
        if OI[r] != ERROR_ESTIMATE:
            continue
        block, data = blocks[j], OF[OI[r + 4]:OI[r + 4] + OI[r + 5]]
        source = y[OI[OI[r + 2]]]
        j += 1
        if mode == 0:
            native_start(block, data, t, source)
        elif mode == 1:
            passed = native_sample(block, data, t, source, changed, sloped)
            if passed != PASSED_NONE and info[INFO_WARNING] == 0.0:
                info[INFO_WARNING] = MSG_ESTIMATE_PASSED if passed == PASSED_ESTIMATE else MSG_HELD_PASSED
                info[INFO_WARNING_VALUE] = (block[_EST] if passed == PASSED_ESTIMATE else
                                            _held_cost(block, data[D_SCALE]))
                info[INFO_WARNING_LIMIT] = data[D_ACCURACY]
            elif passed != PASSED_NONE:              # one warning a step: this one at a later step
                block[_WARNED if passed == PASSED_ESTIMATE else _HELD_WARNED] = 0.0
        y[k] = block[_EST]
        y_last[k] = y[k]


@njit
def _inputs_changed(I, dyn, u, du):
    """(whether u differs from the input slots' values, whether any slope du is not 0)."""
    o, changed, sloped = I[H_INPUTS], False, False
    for k in range(I[H_NIN]):
        changed = changed or u[k] != dyn[o + 3 * k]
        sloped = sloped or du[k] != 0.0
    return changed, sloped


@njit
def _counts(info, cnt, cnt0):
    info[INFO_STEPS] = cnt[C_STEPS] - cnt0[C_STEPS]
    info[INFO_REJECTED] = cnt[C_REJECTED] - cnt0[C_REJECTED]
    info[INFO_NEWTON] = cnt[C_NEWTON] - cnt0[C_NEWTON]
    info[INFO_FACTORIZATIONS] = cnt[C_FACTOR] - cnt0[C_FACTOR]


@njit
def mechanism_init(F, I, S, SI, W, WI, t0, u, du, y, info):
    """The consistent state at t0 from z0, v0 and the dynamic block in S (module docstring)."""
    status = _check(F, I, S, SI, W, WI, u, du, y, info, False)
    if status != OK:
        return status
    state_layout(I, SI)
    scal, X, dyn, hold, y_last, LU, piv, cnt = state_views(I, S, SI)
    work, s_copy, si_copy, cnt0, other = carve(F, I, assembly.body_views(F, I), dyn, W, WI, S.shape[0],
                                               SI.shape[0])
    opts = F[I[H_OPTS]:I[H_OPTS] + N_OPTIONS]
    _set_inputs(I, dyn, u, du, t0)
    _fresh_scalars(scal, t0, opts[O_HMAX], opts[O_HMAX], False)
    for i in range(piv.shape[0]):
        piv[i] = 0
    for i in range(LU.shape[0]):
        for j in range(LU.shape[1]):
            LU[i, j] = 0.0
    for k in range(N_COUNTERS):
        cnt[k] = 0
    info[INFO_T] = t0
    if not _consistent(F, I, work, X, t0):
        return refuse(info, SINGULAR, MSG_INCONSISTENT, t0, 0.0, 0.0)
    _hold_inputs(I, dyn, hold)
    _outputs(F, I, dyn, X, t0, y_last, y, work[22], False)
    _estimates(F, I, S, SI, y, y_last, t0, 0, False, False, info)
    ga_report(OK, scal, opts, info)
    return OK


@njit
def _start_interval(F, I, work, X, scal, dyn, hold, other, t, jump, opts):
    """Steps 2 and 3 of a communication step (module docstring; ``jump``: step 3 applies). Returns OK or
    SINGULAR."""
    if I[H_NDRIVE] > 0 and begin_drives(F, I, dyn, t):
        z, v, a, lam, abar, a_prev = _split(I, X)
        if not (project_velocity(F, I, work, z, v, t) and _consistent(F, I, work, X, t)):
            return SINGULAR
        _fresh_scalars(scal, t, opts[O_HMAX], scal[S_HNEXT], True)
        _hold_inputs(I, dyn, hold)
        return OK
    if jump and inputs_jumped(I, dyn, hold, t):
        z, v, a, lam, abar, a_prev = _split(I, X)
        H, G, C, Ct, gam, V, Wk = work[13], work[14], work[15], work[16], work[17], work[21], work[22]
        jQ1, jA, jpiv, jrhs, jxp, jdx, jQ0 = work[24], work[25], work[26], work[27], work[28], work[29], work[30]
        for j in range(3 * I[H_NIN]):
            other[j] = hold[j]
        swap_inputs(I, dyn, other)                    # the loads with the inputs the accelerations hold for
        assembly.applied_loads(F, I, V, Wk, z, t, jQ0)
        swap_inputs(I, dyn, other)
        ga_load_jump(F, I, V, Wk, z, v, t, lam, a, abar, a_prev, jQ0, jQ1, jA, jpiv, jrhs, jxp, jdx, C, G, H, Ct, gam)
    return OK


@njit
def _restore(S, SI, s_copy, si_copy, cnt, cnt0, info, code):
    """A failed step: S and SI back to the copies (the counters excepted), the counts into info."""
    _counts(info, cnt, cnt0)
    for i in range(S.shape[0]):
        S[i] = s_copy[i]
    o_cnt = SI[SI_CNT]
    for i in range(SI.shape[0]):
        if not o_cnt <= i < o_cnt + N_COUNTERS:
            SI[i] = si_copy[i]
    info[INFO_T] = S[S_T]
    return code


@njit
def mechanism_step(F, I, S, SI, W, WI, t, h, u, du, y, info):
    """One communication step from the state's time t to t + h (module docstring)."""
    status = _check(F, I, S, SI, W, WI, u, du, y, info, True)
    if status != OK:
        return status
    scal, X, dyn, hold, y_last, LU, piv, cnt = state_views(I, S, SI)
    t0 = scal[S_T]
    status = check_step(t, t0, h, info)
    if status != OK:
        return status
    work, s_copy, si_copy, cnt0, other = carve(F, I, assembly.body_views(F, I), dyn, W, WI, S.shape[0],
                                               SI.shape[0])
    opts = F[I[H_OPTS]:I[H_OPTS] + N_OPTIONS]
    for i in range(S.shape[0]):
        s_copy[i] = S[i]
    for i in range(SI.shape[0]):
        si_copy[i] = SI[i]
    for k in range(N_COUNTERS):
        cnt0[k] = cnt[k]
    changed, sloped = _inputs_changed(I, dyn, u, du)
    _set_inputs(I, dyn, u, du, t0)
    if _start_interval(F, I, work, X, scal, dyn, hold, other, t0, h > 0.0, opts) != OK:
        code = refuse(info, SINGULAR, MSG_INCONSISTENT, t0, 0.0, 0.0)     # a drive's restart
        return _restore(S, SI, s_copy, si_copy, cnt, cnt0, info, code)
    if h > 0.0:
        status = ga_advance_with(F, I, X, LU, piv, scal, cnt, opts, t + h, work)
        if status != OK:
            code = ga_report(status, scal, opts, info)
            return _restore(S, SI, s_copy, si_copy, cnt, cnt0, info, code)
        _hold_inputs(I, dyn, hold)
    _outputs(F, I, dyn, X, scal[S_T], y_last, y, work[22], True)
    ga_report(OK, scal, opts, info)
    _estimates(F, I, S, SI, y, y_last, scal[S_T], 1 if h > 0.0 else 2, changed, sloped, info)
    _counts(info, cnt, cnt0)
    return OK


@njit
def mechanism_run(F, I, S, SI, W, WI, u, du, times, out, info):
    """Advance through ``times`` (ascending, after the state's time; at least one) with the inputs u
    (slopes du) from the state's time on, every output (not unwrapped) at each into the rows of ``out``:
    (status, times reached). No drives (their intervals are communication steps). On failure S holds the
    last good state (not the one before the call). The library's ``Simulation.run``; not an ABI entry."""
    status = _check(F, I, S, SI, W, WI, u, du, out[0], info, True)
    if status != OK or I[H_NDRIVE] > 0:
        return (BAD_BUFFERS if status == OK else status), 0
    scal, X, dyn, hold, y_last, LU, piv, cnt = state_views(I, S, SI)
    t0 = scal[S_T]
    work, s_copy, si_copy, cnt0, other = carve(F, I, assembly.body_views(F, I), dyn, W, WI, S.shape[0],
                                               SI.shape[0])
    opts = F[I[H_OPTS]:I[H_OPTS] + N_OPTIONS]
    for k in range(N_COUNTERS):
        cnt0[k] = cnt[k]
    _set_inputs(I, dyn, u, du, t0)
    _start_interval(F, I, work, X, scal, dyn, hold, other, t0, True, opts)
    status, reached = ga_run_with(F, I, I[I[H_OUT]:], F[I[H_OUTF]:], X, LU, piv, scal, cnt, opts, times, out, work)
    _hold_inputs(I, dyn, hold)
    for i in range(reached):                      # the error estimates, sampled at every output time
        _estimates(F, I, S, SI, out[i], y_last, times[i], 1, False, False, info)
    code = ga_report(status, scal, opts, info)
    _counts(info, cnt, cnt0)
    return code, reached
