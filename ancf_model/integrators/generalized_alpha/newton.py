"""The compiled pieces of one generalised-alpha step (``step.ga_step`` strings them together; the Python
driver calls the same ones): predictor, iteration matrix, Newton correction and its undo, the verdict on
an iteration, the local error estimate and the adaptive step control."""
import math

import numpy as np

from ...compiled.jit import njit
from ...compiled.linalg import band_columns, band_index, lu_factor, lu_solve
from .method import CONTINUE, CONVERGED, GROWING, REJECT, U_LAMBDA, U_RESIDUAL, U_V, U_Z


@njit(inline='always')
def ga_predict(h, am, bet, gam, z, v, a, abar, a_prev, has_prev, h_prev, z1, v1, ab1):
    """Predictor: a1 = a0, or (``has_prev``: the linear predictor after a step) a1 extrapolated linearly from
    the last two steps; then abar1, z1, v1 from the recurrences."""
    s = bet * h * h
    for i in range(z.shape[0]):
        a_pred = a[i] + (h / h_prev) * (a[i] - a_prev[i]) if has_prev else a[i]
        ab1[i] = (a_pred - am * abar[i]) / (1.0 - am)
        z1[i] = z[i] + h * v[i] + h * h * (0.5 - bet) * abar[i] + s * ab1[i]
        v1[i] = v[i] + h * (1.0 - gam) * abar[i] + h * gam * ab1[i]


@njit(refcounts=False)
def ga_iteration_matrix(mptr, mcol, mval, K, D, H, G, gcol, c_abar, s, gh, S, piv, pos, damped, constrained, kl,
                        ku):
    """S = [M c_abar + s (K + H) + gh D, G^T; G, 0] (s = beta h^2, gh = gamma h), its rows and columns
    in the band-narrowing order ``pos`` (natural index i sits at pos[i]), LU-factored in place. S, K, D
    and H are in band storage (``linalg``; S with its diagonal in the last column, ``factor_columns``), M
    as CSR rows, G as sparse rows (values G[r, k] on columns gcol[r, k], -1 padded). s = 0 leaves K out.
    Each entry is summed in that order, M c_abar + s K first (one row at a time, in place).
    Returns False if singular or not finite."""
    nz = mptr.shape[0] - 1
    n = S.shape[0]
    m = n - nz
    w = band_columns(n, kl, ku)
    for i in range(nz):
        pi = pos[i]
        if s != 0.0:
            for c in range(w):
                S[pi, c] = 0.0 + s * K[pi, c]               # 0.0 + : the sum's bits as before (-0.0 -> +0.0)
        else:
            for c in range(w):
                S[pi, c] = 0.0
        for p in range(mptr[i], mptr[i + 1]):
            S[pi, np.uint64(band_index(pi, pos[mcol[p]], n, kl, w))] += c_abar * mval[p]
        if constrained:
            for c in range(w):
                S[pi, c] += s * H[pi, c]
        if damped:
            for c in range(w):
                S[pi, c] += gh * D[pi, c]
    for r in range(m):
        pr = pos[nz + r]
        for c in range(w):
            S[pr, c] = 0.0
        for k in range(gcol.shape[1]):
            j = gcol[r, k]
            if j >= 0:
                pj = pos[j]
                S[pr, np.uint64(band_index(pr, pj, n, kl, w))] = G[r, k]
                S[pj, np.uint64(band_index(pj, pr, n, kl, w))] = G[r, k]
    for r in range(n):
        S[r, w] = S[r, np.uint64(band_index(r, r, n, kl, w))]
    return lu_factor(S, piv, kl, ku)


@njit(inline='always')
def ga_correction(mptr, mcol, mval, Q, G, gcol, C, LU, piv, pos, kl, ku, c_abar, a_const, s, dv_dz, z1, v1, ab1,
                  lam1, rhs, xp, dx):
    """One Newton correction: residual M a1 - Q + G^T lambda (a1 = c_abar abar1 + a_const; M as CSR rows, G
    as sparse rows on the columns gcol) and C, solved with the factors; updates z1, v1, abar1, lambda1 in
    place and returns max |dz|."""
    nz = Q.shape[0]
    m = C.shape[0]
    for i in range(nz):
        r = -Q[i]
        for p in range(mptr[i], mptr[i + 1]):
            j = mcol[p]
            r += mval[p] * (c_abar * ab1[j] + a_const[j])
        rhs[pos[i]] = r
    for k in range(m):
        for c in range(gcol.shape[1]):
            j = gcol[k, c]
            if j >= 0:
                rhs[pos[j]] += G[k, c] * lam1[k]
    for i in range(nz):
        rhs[pos[i]] = -s * rhs[pos[i]]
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
def ga_sizes(LU, G, gcol, dx, rhs, pos, Q, v1, lam1, s, dv_dz, ntol, h, step, tol, floor):
    """The scaled sizes of a Newton iteration from its correction ``dx`` = [dz, s dlambda] and the right-hand
    side ``rhs`` it was solved from (-s r, -C, in the band order ``pos``), each against its tolerance, so that
    1 is converged. ``step`` is the step's displacement max |z1 - z0| and ``tol`` the coordinates' tolerance
    (``newton_tol`` times it, ``ga_step``). Returns (increments, residual, at round-off?, the worst unknown
    U_*, its size, its tolerance); increments is the largest of
      coordinates  max |dz| / tol,
      velocities   max |dv| / (newton_tol (max |v1| + step / h)), dv = dz gamma / (beta h): relative to the
                   velocities, with the step's mean velocity as the floor (a system starting from rest),
      multipliers  max |dlambda| / tol_lambda, tol_lambda = newton_tol max(max |lambda1|, max |Q|): relative
                   to the multipliers, with the generalised forces (the force level of the system) as the floor;
    residual is that of the iterate the correction started from, r = M a1 - Q + G^T lambda and C, the largest of
      equations of motion  max s |r_i| / S_ii / tol: in displacement units, the displacement that cancels
                   r_i alone through the diagonal S_ii of the iteration matrix (``LU``'s last column, at the
                   matrix's iterate), i.e. what the next increment would be; a stiff coordinate's residual
                   moves it little, so this is as strict as the increments, no stricter,
      constraints  max |C_k| / tol (displacement units),
      constraint rows  max |r_j| / tol_lambda over the coordinates j a constraint acts on (G's columns): a
                   residual force there is carried by the multipliers, so it is an error of theirs, in force
                   units: the multiplier outputs converge as the multipliers' increments say;
    against the residual the increments of a matrix from an earlier iterate are checked.
    At round-off: |dz| <= ``floor`` (the multipliers and velocities come from the same solve)."""
    nz = Q.shape[0]
    m = lam1.shape[0]
    nd = LU.shape[1] - 1
    dz = 0.0
    vmax = 0.0
    qmax = 0.0
    res = 0.0
    for i in range(nz):
        dz = max(dz, abs(dx[i]))
        vmax = max(vmax, abs(v1[i]))
        qmax = max(qmax, abs(Q[i]))
        d = abs(LU[pos[i], nd])
        if d > 0.0:
            res = max(res, abs(rhs[pos[i]]) / d)
    dlam = 0.0
    lmax = qmax
    force = 0.0
    for k in range(m):
        dlam = max(dlam, abs(dx[nz + k]) / s)
        lmax = max(lmax, abs(lam1[k]))
        res = max(res, abs(rhs[pos[nz + k]]))
        for c in range(gcol.shape[1]):
            j = gcol[k, c]
            if j >= 0:
                force = max(force, abs(rhs[pos[j]]))
    force /= s
    tol_v = ntol * (vmax + step / h)
    if not tol_v > 0.0:
        tol_v = dv_dz * tol             # at rest: the coordinates' absolute floor, as a velocity
    tol_lam = ntol * lmax
    worst, size, limit = U_Z, dz, tol
    if dz * dv_dz * limit > tol_v * size:
        worst, size, limit = U_V, dz * dv_dz, tol_v
    if m and tol_lam > 0.0 and dlam * limit > tol_lam * size:
        worst, size, limit = U_LAMBDA, dlam, tol_lam
    increments = size / limit
    residual, r_size, r_limit = res / tol, res, tol
    if m and tol_lam > 0.0 and force / tol_lam > residual:
        residual, r_size, r_limit = force / tol_lam, force, tol_lam
    if residual > increments:
        worst, size, limit = U_RESIDUAL, r_size, r_limit
    return increments, residual, dz <= floor, worst, size, limit


@njit(inline='always')
def ga_verdict(size, residual, previous, at_floor, fresh, growth, refresh_rate, newton, remaining):
    """(verdict, refresh the matrix next iteration?, growth count) after an iteration whose scaled increments
    are ``size`` and scaled residual ``residual`` (``ga_sizes``: 1 is the tolerance), with ``remaining``
    iterations left.

    Converged when the increments, or for a contracting iteration (rate = size / previous < 1) their
    remaining error size rate/(1 - rate), are <= 1, and so is the residual after this correction, estimated
    as residual * rate (the residual is of the iterate the correction started from; on the first iteration,
    without a rate, with ``refresh_rate``, the largest rate at which the iteration keeps its matrix); or when
    it stagnates (rate >= 1/2) with |dz| at the round-off level of the coordinates (``at_floor``).
    The matrix is refreshed at the current iterate when the contraction rate exceeds ``refresh_rate``, or
    when at this rate more than 5 further iterations (or more than are left) would be needed. A
    correction that grew (rate >= 1) with a matrix from an earlier iterate is rejected (REJECT: the
    caller takes it back and redoes it with a fresh matrix). Growth by more than 2x with fresh matrices
    twice in a row is divergence."""
    if previous < 0.0:
        if size <= 1.0 and residual * refresh_rate <= 1.0:
            return CONVERGED, newton, 0
        return CONTINUE, newton, 0
    rate = size / previous
    if (size <= 1.0 or (rate < 1.0 and size * rate / (1.0 - rate) <= 1.0)) and residual * min(rate, 1.0) <= 1.0:
        return CONVERGED, newton, 0
    if at_floor and rate >= 0.5:
        return CONVERGED, newton, 0  # stagnating at round-off: as converged as it gets
    if not fresh and rate >= 1.0:
        return REJECT, True, growth
    growth = growth + 1 if (fresh and rate > 2.0) else 0
    if growth >= 2:
        return GROWING, True, growth
    worst = max(size, residual * rate)
    slow = rate >= 1.0 or (worst > 1.0 and math.log(1.0 / worst) / math.log(rate) > min(5.0, remaining - 1.0))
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
