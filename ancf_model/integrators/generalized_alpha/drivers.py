"""The compiled drivers: a whole ``advance`` interval (``ga_advance``) or a grid of output times
(``ga_run``) in one call, the scratch arrays they share (``ga_work``), and the entries the Python driver
calls (the load jump of a changed input, the applied loads). ``dyn`` is the model's dynamic block
(``compiled.layout``: the inputs, the controllers' states, ...), which the compiled step reads and the
sampled controllers write. ``ga_advance_with`` is the one loop; ``native`` calls it with scratch carved
from its work buffers."""
import math

import numpy as np

from ...compiled import assembly
from ...compiled.jit import njit
from ...compiled.layout import H_BRK, H_DAMPED, H_GNNZ, H_INPUTS, H_KL, H_KU, H_NBRK, H_NCTRL, H_NIN, H_NM, H_NZ
from ...compiled.linalg import band_columns, factor_columns
from ...drives import LAW_PARAMS
from .method import (OK, H_MIN, IMPLAUSIBLE, PLAUSIBLE_STRAIN, O_HMAX, O_HMIN, O_ADAPTIVE, O_HFIXED, O_HALVINGS,
                    O_BREAK, S_T, S_HPREV, S_HASPREV, S_LUVALID, S_HNEXT, S_ERR, S_FAILT, S_FAILH, S_HCUR, S_RUN,
                    S_STRAIN, S_STRAIN_EL, O_PRED, P_LINEAR, C_REJECTED, C_SHORT, C_BREAK, GROW_AFTER)
from .newton import ga_next_step
from .step import ga_load_jump, ga_load_jump_undo, ga_step


@njit
def ga_load_jump_entry(F, I, dyn, X, t, Q0):
    """``ga_load_jump`` on the packed state X (for calls from Python)."""
    nz, m = I[H_NZ], I[H_NM]
    work = ga_work(F, I, dyn)
    V, Wk = work[21], work[22]
    Q1, A, piv, rhs, xp, dx = work[24], work[25], work[26], work[27], work[28], work[29]
    z, v, a = X[0:nz], X[nz:2 * nz], X[2 * nz:3 * nz]
    lam, abar, a_prev = X[3 * nz:3 * nz + m], X[3 * nz + m:4 * nz + m], X[4 * nz + m:5 * nz + m]
    return ga_load_jump(F, I, V, Wk, z, v, t, lam, a, abar, a_prev, Q0, Q1, A, piv, rhs, xp, dx,
                        work[15], work[14], work[13], work[16], work[17])


@njit
def inputs_jumped(I, dyn, old, t):
    """Whether the inputs in ``dyn`` have another value at t (value + slope (t - time set)) than ``old``."""
    o, k = I[H_INPUTS], I[H_NIN]
    for j in range(k):
        b = o + 3 * j
        if old[3 * j] + old[3 * j + 1] * (t - old[3 * j + 2]) != dyn[b] + dyn[b + 1] * (t - dyn[b + 2]):
            return True
    return False


@njit
def swap_inputs(I, dyn, other):
    """Exchange the inputs in ``dyn`` with ``other`` (3 floats per input)."""
    o = I[H_INPUTS]
    for j in range(3 * I[H_NIN]):
        dyn[o + j], other[j] = other[j], dyn[o + j]


@njit
def ga_input_jump(F, I, dyn, X, t, old):
    """The inputs in ``dyn`` (their value at t) differ from ``old``, those the accelerations in X hold for:
    shift X by ``ga_load_jump`` (the applied loads with ``old`` against those with dyn's). One call from
    Python; returns whether the inputs jumped."""
    if not inputs_jumped(I, dyn, old, t):
        return False
    nz = I[H_NZ]
    other = old.copy()
    swap_inputs(I, dyn, other)
    Q0 = np.empty(nz)
    assembly.applied_loads(F, I, assembly.views(F, I, dyn), assembly.work(I), X[:nz], t, Q0)
    swap_inputs(I, dyn, other)
    ga_load_jump_entry(F, I, dyn, X, t, Q0)
    return True


@njit
def applied_loads_entry(F, I, dyn, z, t, Q):
    assembly.applied_loads(F, I, assembly.views(F, I, dyn), assembly.work(I), z, t, Q)


@njit
def ga_work(F, I, dyn):
    """The scratch arrays of ``ga_step`` for this system (allocated once per call from Python): K, D, H and
    the load jump's matrix in band storage (``linalg``; the matrix with its diagonal column), G as sparse rows;
    all linear in the size."""
    nz, m = I[H_NZ], I[H_NM]
    n = nz + m
    nb, nf = band_columns(n, I[H_KL], I[H_KU]), factor_columns(n, I[H_KL], I[H_KU])
    return (np.empty(nz), np.empty(nz), np.empty(nz), np.empty(nz), np.empty(nz),
            np.empty(nz), np.empty(nz), np.empty(nz), np.empty(m), np.empty(m),
            np.empty(nz), np.zeros((n, nb)), np.zeros((n, nb)), np.zeros((n, nb)),
            np.zeros((max(1, m), I[H_GNNZ])), np.empty(m), np.empty(m), np.empty(m),
            np.empty(n), np.empty(n), np.empty(n), assembly.views(F, I, dyn), assembly.work(I),
            np.empty((max(1, I[H_NCTRL]), LAW_PARAMS)),
            np.empty(nz), np.zeros((n, nf)), np.empty(n, dtype=np.int64), np.empty(n), np.empty(n), np.empty(n),
            np.empty(nz))


@njit
def ga_advance(F, I, dyn, X, LU, piv, scal, cnt, opts, t_target):
    """Advance the state (X = [z, v, a, lambda, abar, a_prev], scal) to t_target in compiled code.
    On failure X and scal[S_T] hold the last good state, scal[S_FAILT], scal[S_FAILH] where it failed."""
    return ga_advance_with(F, I, X, LU, piv, scal, cnt, opts, t_target, ga_work(F, I, dyn))


@njit
def ga_run_with(F, I, OI, OF, X, LU, piv, scal, cnt, opts, times, out, work):
    """``ga_advance_with`` to each of ``times`` in turn, writing every compiled output (tables OI, OF) there
    into the rows of ``out``. Returns (status, number of times reached)."""
    nz, m = I[H_NZ], I[H_NM]
    V, Wk = work[21], work[22]
    for k in range(times.shape[0]):
        status = ga_advance_with(F, I, X, LU, piv, scal, cnt, opts, times[k], work)
        if status != OK:
            return status, k
        assembly.outputs_into(F, I, V[5], OI, OF, X[0:nz], X[nz:2 * nz], scal[S_T], X[3 * nz:3 * nz + m],
                              Wk[0], Wk[1], out[k])
    return OK, times.shape[0]


@njit
def ga_run(F, I, dyn, OI, OF, X, LU, piv, scal, cnt, opts, times, out):
    return ga_run_with(F, I, OI, OF, X, LU, piv, scal, cnt, opts, times, out, ga_work(F, I, dyn))


@njit
def next_breakpoint(F, I, t, eps):
    """The first of the laws' breakpoints after t + eps (inf if none)."""
    o = I[H_BRK]
    for k in range(I[H_NBRK]):
        if F[o + k] > t + eps:
            return F[o + k]
    return np.inf


@njit(refcounts=False)
def plausible(F, I, V, Wk, z1, scal):
    """OK, or IMPLAUSIBLE if z1 has an axial strain beyond PLAUSIBLE_STRAIN (its size and element into scal)."""
    strain, element = assembly.largest_axial_strain(F, I, V, Wk, z1)
    scal[S_STRAIN], scal[S_STRAIN_EL] = strain, element
    return OK if strain <= PLAUSIBLE_STRAIN else IMPLAUSIBLE


@njit
def plausible_entry(F, I, dyn, z1, scal):
    """``plausible`` for calls from Python."""
    return plausible(F, I, assembly.views(F, I, dyn), assembly.work(I), z1, scal)


@njit
def ga_advance_with(F, I, X, LU, piv, scal, cnt, opts, t_target, work):
    """The one loop (``ga_advance``). Fixed step: steps of h_max (equal steps that land on t_target); a
    step whose Newton iteration failed from the linear predictor is taken back and tried again from the
    constant one (a1 = a0); a failed step is then taken back and the step halved, down to h_max / 2^O_HALVINGS,
    and doubled again after
    ``GROW_AFTER`` successes (the halved step carries over to the next call, in scal[S_HCUR]). Adaptive:
    ``ga_next_step``. Either lands a step on each breakpoint of the laws (O_BREAK), evaluates that step's
    equations at the breakpoint's left limit, and restarts the next from the right limit: the loads' jump
    (``ga_load_jump``) and no extrapolation from before it."""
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
    fixed = not (adaptive or single)
    h_floor = h_max / 2.0 ** opts[O_HALVINGS]
    h_fix = scal[S_HCUR] if (fixed and scal[S_HCUR] > 0.0) else h_max
    breaks = opts[O_BREAK] != 0.0 and I[H_NBRK] > 0 and not single
    linear = opts[O_PRED] == P_LINEAR
    retry = False                # the step again from the constant predictor
    while scal[S_T] < t_target or single:
        t = scal[S_T]
        seg_end = t_target
        on_break = False
        if breaks:
            eps = 1e-12 * max(1.0, abs(t_target))
            tb = next_breakpoint(F, I, t, eps)
            if tb <= t_target + eps:
                seg_end = tb if tb < t_target - eps else t_target      # no sliver of a step after it
                on_break = True
        last = True
        if single:
            h_try = h
        elif adaptive:
            last = t + h >= seg_end - 1e-12 * max(1.0, abs(seg_end))
            h_try = seg_end - t if last else h
        else:
            remaining = seg_end - t
            steps = max(1, int(math.ceil(remaining / h_fix - 1e-9)))
            h_try = remaining / steps
            last = steps == 1
        # the step that ends on a breakpoint holds the law's left limit there
        t_end = seg_end - 1e-13 * max(1.0, abs(seg_end)) if (on_break and last) else t + h_try
        jumped = False
        if controlled:          # sampled controllers: their commands are held over the step
            assembly.applied_loads(F, I, V, Wk, z, t, jQ0)
            assembly.sample_controllers(F, I, V, Wk, z, v, lam, t, csave)
            jumped = ga_load_jump(F, I, V, Wk, z, v, t, lam, a, abar, a_prev, jQ0, jQ1, jA, jpiv, jrhs, jxp, jdx,
                                  C, G, H, Ct, gam)
        extrapolate = linear and not retry and scal[S_HASPREV] != 0.0
        status = ga_step(F, I, t, h_try, t_end, z, v, a, lam, abar, a_prev, extrapolate, scal[S_HPREV],
                         LU, piv, scal, cnt, opts, z1, v1, ab1, lam1, a1, a_const, pz, pv, pab, plam, Q, K, D, H,
                         G, C, Ct, gam, rhs, xp, dx, damped, V, Wk)
        if status == OK:
            status = plausible(F, I, V, Wk, z1, scal)
        accepted = status == OK
        if adaptive and not single:
            accepted, h_new = ga_next_step(h_try, scal[S_ERR], status == OK, h_max)
        if accepted:
            retry = False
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
            scal[S_T] = seg_end if (last and not single) else t + h_try
            if adaptive and not single:
                if not last:
                    h = h_new
                scal[S_HNEXT] = h
            if fixed and h_fix < h_max:
                cnt[C_SHORT] += 1
                scal[S_RUN] += 1.0
                if scal[S_RUN] >= GROW_AFTER:
                    h_fix = min(h_max, 2.0 * h_fix)
                    scal[S_RUN] = 0.0
                    scal[S_HCUR] = h_fix if h_fix < h_max else 0.0
            if on_break and last:
                # restart from the right limit: the loads jump there, nothing extrapolates across
                tb = scal[S_T]
                dt = 1e-13 * max(1.0, abs(tb))
                assembly.applied_loads(F, I, V, Wk, z, tb - dt, jQ0)
                ga_load_jump(F, I, V, Wk, z, v, tb + dt, lam, a, abar, a_prev, jQ0, jQ1, jA, jpiv, jrhs, jxp, jdx,
                             C, G, H, Ct, gam)
                scal[S_HASPREV] = 0.0
                cnt[C_BREAK] += 1
            if single:
                return OK
            continue
        cnt[C_REJECTED] += 1
        scal[S_FAILT] = t + h_try
        scal[S_FAILH] = h_try
        if controlled:
            assembly.restore_controllers(F, I, V[5], csave)
            if jumped:
                ga_load_jump_undo(jdx, a, abar, a_prev, lam)
        if status != OK:
            scal[S_LUVALID] = 0.0
        retry = extrapolate and status != OK and status != IMPLAUSIBLE
        if retry:
            continue                     # the same step from a1 = a0
        if fixed and 0.5 * h_try >= h_floor * (1.0 - 1e-9):
            h_fix = 0.5 * h_try          # try again with half the step
            scal[S_HCUR] = h_fix
            scal[S_RUN] = 0.0
            continue
        if not adaptive or single or status == IMPLAUSIBLE:
            return status
        h = h_new
        if h < h_min:
            scal[S_FAILH] = h
            return H_MIN if status == OK else -status
    return OK


def step_times(t, targets, h_max, h_halved=0.0, breaks=()):
    """The times at which ``ga_advance_with`` on a fixed step evaluates the laws when it advances from t
    through each of ``targets`` and no step fails: every step's end time (the left limit at a breakpoint)
    and the breakpoints' right limits, with the same arithmetic, so that a law sampled at them
    (``drives.PythonLaw.sample``) is found at exactly the times the steps ask for. ``h_halved``: the
    halved step carried over (scal[S_HCUR], 0 if none); ``breaks``: the laws' breakpoints, ascending."""
    out = [t]
    h_fix = h_halved if h_halved > 0.0 else h_max
    for t_target in targets:
        t_target = float(t_target)
        out.append(t_target)                               # the outputs there
        while t < t_target:
            seg_end, on_break = t_target, False
            eps = 1e-12 * max(1.0, abs(t_target))
            for tb in breaks:
                if tb > t + eps:
                    if tb <= t_target + eps:
                        seg_end = tb if tb < t_target - eps else t_target
                        on_break = True
                    break
            remaining = seg_end - t
            steps = max(1, int(math.ceil(remaining / h_fix - 1e-9)))
            h_try = remaining / steps
            last = steps == 1
            if on_break and last:
                dt = 1e-13 * max(1.0, abs(seg_end))
                out.extend((seg_end - dt, seg_end + dt))
            else:
                out.append(t + h_try)
            t = seg_end if last else t + h_try
    return out
