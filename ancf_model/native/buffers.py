"""The buffers of the family "mechanism" (a System under generalized-alpha): where everything sits in the
state S, SI and the scratch W, WI, computed from the model's I alone (``compiled.layout``).

S (float64), the complete dynamic state (copying S and SI is a complete state):

    [0, N_SCALARS)          the integrator's scalars (generalized_alpha.method S_*: t, h_prev, has_prev,
                            lu_h, lu_valid, h_next, err, fail_t, fail_h, late, inc, tol, the halved
                            fixed step and its run of successes, the strain report of a failure)
    SI[SI_X]      +5nz+m    X = z, v, a, lambda, abar (the pseudo-accelerations), a_prev
    SI[SI_DYN]    +I[H_ND]  the model's dynamic block (layout: load factor, input slots [value, slope,
                            time set], the sampled controllers' and held-speed drives' parameters)
    SI[SI_HOLD]   +3 n_in'  the input slots the accelerations hold for (a change at a step start is a
                            load jump, generalized_alpha.step.ga_load_jump); n_in' = max(1, n_in)
    SI[SI_Y]      +n_out    the outputs of the last step (the unwrapped angles continue from them)
    SI[SI_EST]    +n_e B    the estimate block of each error-estimate output (``error_estimate``: B =
                            error_estimate.BLOCK floats each, in the order of the outputs)
    SI[SI_LU]     +nf n     the LU factors of the Newton iteration matrix in band storage (``compiled.linalg``:
                            n = nz + m rows of nf = min(n, 2 kl + ku + 1) + 1, the last the matrix's diagonal)

SI (int64):

    [0, SI_HEADER)          the header: the ABI version, then len(S), len(SI), the offsets SI_X .. SI_CNT and SI_EST
    SI[SI_PIV]    +n        the pivots of the LU factors
    SI[SI_CNT]    +7        the counters (steps, rejected, Newton iterations, factorizations, force
                            evaluations, shortened steps, breakpoints; generalized_alpha.method C_*),
                            statistics only

W (float64) and WI (int64), scratch (nothing in them survives a call): the arrays of one generalized-alpha
step (``ga_work``'s, in its order), the load jump's and the consistent initial accelerations' (A, pivots,
right-hand side), a copy of S and SI taken at the start of a step (to restore on failure), the counters at
the start of a call. Every block is linear in n: the matrices are bands (n x nb; the iteration matrix and
its factors n x nf), G is sparse rows (m x I[H_GNNZ]).
"""
import numpy as np

from ..compiled.jit import njit
from ..compiled.layout import H_GNNZ, H_KL, H_KU, H_NCTRL, H_ND, H_NDMAX, H_NIN, H_NM, H_NOUT, H_NQ, H_NZ, H_OUT
from ..compiled.linalg import band_columns, factor_columns
from ..compiled.views import shaped
from ..drives import LAW_PARAMS
from ..error_estimate import BLOCK
from ..outputs import ERROR_ESTIMATE
from ..integrators.generalized_alpha.method import N_COUNTERS, N_SCALARS
from .abi import ABI_VERSION

# header slots of SI
SI_ABI, SI_NS, SI_NSI, SI_X, SI_DYN, SI_HOLD, SI_Y, SI_LU, SI_PIV, SI_CNT, SI_EST = range(11)
SI_HEADER = 12


@njit
def dims(I):
    """(nz, m, n = nz + m, number of inputs, number of outputs) of the model."""
    nz, m = I[H_NZ], I[H_NM]
    return nz, m, nz + m, I[H_NIN], max(0, I[H_NOUT])


@njit
def band_size(I):
    """The columns of the band storage of K, D and H, of the iteration matrix and its factors (its diagonal
    included: ``linalg.factor_columns``), and the width of G's sparse rows."""
    n = I[H_NZ] + I[H_NM]
    return band_columns(n, I[H_KL], I[H_KU]), factor_columns(n, I[H_KL], I[H_KU]), I[H_GNNZ]


@njit
def estimate_outputs(I):
    """How many of the outputs are error estimates (``outputs.ErrorEstimate``)."""
    nz, m, n, nin, nout = dims(I)
    if I[H_OUT] < 0:
        return 0
    count = 0
    for k in range(nout):
        if I[I[H_OUT] + 6 * k] == ERROR_ESTIMATE:
            count += 1
    return count


@njit
def offsets(I):
    """(X, dyn, hold, y, estimates, LU, len(S), pivots, counters, len(SI)): where the blocks of S and SI
    start."""
    nz, m, n, nin, nout = dims(I)
    o_x = N_SCALARS
    o_dyn = o_x + 5 * nz + m
    o_hold = o_dyn + I[H_ND]
    o_y = o_hold + 3 * max(1, nin)
    o_est = o_y + nout
    o_lu = o_est + BLOCK * estimate_outputs(I)
    nb, nf, gw = band_size(I)
    o_piv = SI_HEADER
    return o_x, o_dyn, o_hold, o_y, o_est, o_lu, o_lu + nf * n, o_piv, o_piv + n, o_piv + n + N_COUNTERS


@njit
def state_layout(I, header):
    """Write SI's header (``SI_HEADER`` slots) for the model I: the ABI version, the lengths and offsets."""
    o_x, o_dyn, o_hold, o_y, o_est, o_lu, n_s, o_piv, o_cnt, n_si = offsets(I)
    header[SI_ABI] = ABI_VERSION
    header[SI_NS], header[SI_NSI] = n_s, n_si
    header[SI_X], header[SI_DYN], header[SI_HOLD], header[SI_Y], header[SI_LU] = o_x, o_dyn, o_hold, o_y, o_lu
    header[SI_PIV], header[SI_CNT] = o_piv, o_cnt
    header[SI_EST] = o_est


@njit
def header_matches(I, SI):
    """Whether SI starts with the header ``state_layout`` writes for I: then every view of the state
    (``state_views``, ``estimate_blocks``) lies inside S and SI."""
    o_x, o_dyn, o_hold, o_y, o_est, o_lu, n_s, o_piv, o_cnt, n_si = offsets(I)
    return (SI.shape[0] >= SI_HEADER and SI[SI_ABI] == ABI_VERSION and SI[SI_NS] == n_s and SI[SI_NSI] == n_si
            and SI[SI_X] == o_x and SI[SI_DYN] == o_dyn and SI[SI_HOLD] == o_hold and SI[SI_Y] == o_y
            and SI[SI_LU] == o_lu and SI[SI_PIV] == o_piv and SI[SI_CNT] == o_cnt and SI[SI_EST] == o_est)


@njit
def work_sizes(I, n_s, n_si):
    """(len(W), len(WI)) for the model I whose state has the lengths n_s, n_si."""
    nz, m, n, nin, nout = dims(I)
    nq, nd = I[H_NQ], I[H_NDMAX]
    n_ctrl = max(1, I[H_NCTRL])
    nb, nf, gw = band_size(I)
    n_w = (8 * nz + 2 * m + nz + 3 * nb * n + max(1, m) * gw + 3 * m + 3 * n  # the step's vectors and matrices
           + 2 * nq + 3 * nd + 2 * nd * nd + 8 * nd + 16 + 3                  # the assembly's scratch
           + n_ctrl * LAW_PARAMS + nz + nf * n + 3 * n + nz                   # controllers, load jump
           + 3 * max(1, nin) + n_s)                                           # inputs, the copy of S
    return n_w, nd + n + n_si + N_COUNTERS


@njit
def estimate_blocks(I, S, SI):
    """The estimate blocks of S, one row each (``estimate_outputs`` rows)."""
    return shaped(S, SI[SI_EST], (estimate_outputs(I), BLOCK))


@njit(inline="always")
def state_views(I, S, SI):
    """(scal, X, dyn, hold, y_last, LU, piv, cnt): the blocks of the state, as views."""
    nz, m, n, nin, nout = dims(I)
    scal = S[0:N_SCALARS]
    X = S[SI[SI_X]:SI[SI_X] + 5 * nz + m]
    dyn = S[SI[SI_DYN]:SI[SI_HOLD]]
    hold = S[SI[SI_HOLD]:SI[SI_HOLD] + 3 * max(1, nin)]
    y_last = S[SI[SI_Y]:SI[SI_Y] + nout]
    nb, nf, gw = band_size(I)
    LU = shaped(S, SI[SI_LU], (n, nf))
    piv = SI[SI[SI_PIV]:SI[SI_PIV] + n]
    cnt = SI[SI[SI_CNT]:SI[SI_CNT] + N_COUNTERS]
    return scal, X, dyn, hold, y_last, LU, piv, cnt


@njit(inline="always")
def _take(W, o, k):
    return W[o:o + k], o + k


@njit(inline="always")
def _take2(W, o, rows, cols):
    return shaped(W, o, (rows, cols)), o + rows * cols


@njit(inline="always")
def carve(F, I, body, dyn, W, WI, n_s, n_si):
    """The scratch of ``drivers.ga_advance_with`` (``ga_work``'s tuple, in its order) as views of W and
    WI, and the native step's own: (work, S copy, SI copy, counters at the start, other inputs).
    ``body`` = assembly.body_views(F, I)."""
    nz, m, n, nin, nout = dims(I)
    nq, nd = I[H_NQ], I[H_NDMAX]
    nb, nf, gw = band_size(I)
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
    K, o = _take2(W, o, n, nb)
    D, o = _take2(W, o, n, nb)
    H, o = _take2(W, o, n, nb)
    G, o = _take2(W, o, max(1, m), gw)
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
    Km, o = _take2(W, o, nd, nd)
    km, o = _take2(W, o, nd, nd)
    Ww, o = _take(W, o, 8 * nd + 16)
    drive, o = _take(W, o, 3)
    csave, o = _take2(W, o, max(1, I[H_NCTRL]), LAW_PARAMS)
    jQ1, o = _take(W, o, nz)
    jA, o = _take2(W, o, n, nf)
    jrhs, o = _take(W, o, n)
    jxp, o = _take(W, o, n)
    jdx, o = _take(W, o, n)
    jQ0, o = _take(W, o, nz)
    other, o = _take(W, o, 3 * max(1, nin))
    s_copy, o = _take(W, o, n_s)
    zi, oi = _take(WI, 0, nd)
    jpiv, oi = _take(WI, oi, n)
    si_copy, oi = _take(WI, oi, n_si)
    cnt0, oi = _take(WI, oi, N_COUNTERS)
    V = (body[0], body[1], body[2], body[3], body[4], dyn)
    Wk = (q, qd, e, Qe, f, Km, km, Ww, zi, drive)
    work = (z1, v1, ab1, a1, a_const, pz, pv, pab, plam, lam1, Q, K, D, H, G, C, Ct, gam, rhs, xp, dx, V, Wk, csave,
            jQ1, jA, jpiv, jrhs, jxp, jdx, jQ0)
    return work, s_copy, si_copy, cnt0, other


def layout_arrays(I):
    """(SI header as a numpy array, len(S), len(SI), len(W), len(WI)) for the model I (from Python)."""
    header = np.zeros(SI_HEADER, dtype=np.int64)
    state_layout(I, header)
    n_w, n_wi = work_sizes(I, header[SI_NS], header[SI_NSI])
    return header, int(header[SI_NS]), int(header[SI_NSI]), int(n_w), int(n_wi)
