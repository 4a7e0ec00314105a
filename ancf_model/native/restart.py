"""Consistent starts in compiled code: the accelerations and multipliers of a state, the velocity after an
impulsive change of the velocity constraints, and the interval start of the held-speed drives.

The same arithmetic as the Python methods they replace (``System.accelerations``,
``System.project_velocity``, ``drives.HeldSpeedDrive.begin_interval``, which call ``augmented_entry``):
the augmented matrix [M G^T; G 0] in band storage, in the band-narrowing order of the iteration matrix
(``generalized_alpha.newton.ga_iteration_matrix`` with s = 0), factored there; the momentum M v of the
projection is a sum over the mass's CSR rows, in order.
"""
from ..compiled import assembly
from ..compiled.jit import njit
from ..compiled.layout import (DRIVE_W, H_DRIVE, H_GCOL, H_GNNZ, H_INPUTS, H_KL, H_KU, H_LAW, H_MCOL, H_MPTR,
                               H_MVAL, H_NDRIVE, H_NM, H_NZ, H_PERM, LAW_W)
from ..compiled.linalg import lu_solve
from ..compiled.views import shaped
from ..integrators.generalized_alpha.drivers import ga_work
from ..integrators.generalized_alpha.newton import ga_iteration_matrix
from ..drives import HELD_SPEED, law_eval


@njit
def augmented_solve(F, I, G, top, bottom, A, piv, rhs, x):
    """x = [M G^T; G 0]^-1 [top; bottom] (G as sparse rows, ``assembly.constraints``; A: band storage of the
    iteration matrix, piv, rhs: scratch of size n). Returns False if singular."""
    nz, m = I[H_NZ], I[H_NM]
    n = nz + m
    mptr = I[I[H_MPTR]:I[H_MPTR] + nz + 1]
    mcol = I[I[H_MCOL]:I[H_MCOL] + mptr[nz]]
    mval = F[I[H_MVAL]:I[H_MVAL] + mptr[nz]]
    pos = I[I[H_PERM]:I[H_PERM] + n]
    gcol = shaped(I, I[H_GCOL], (max(1, m), I[H_GNNZ]))
    kl, ku = I[H_KL], I[H_KU]
    if not ga_iteration_matrix(mptr, mcol, mval, A, A, A, G, gcol, 1.0, 0.0, 0.0, A, piv, pos, False, False, kl, ku):
        return False
    for i in range(nz):
        rhs[pos[i]] = top[i]
    for r in range(m):
        rhs[pos[nz + r]] = bottom[r]
    lu_solve(A, piv, rhs, x, kl, ku)
    for i in range(n):
        rhs[i] = x[i]
    for i in range(n):
        x[i] = rhs[pos[i]]
    return True


@njit
def mass_times(F, I, v, out):
    """out = M v, a sum over the mass's CSR rows, in order."""
    nz = I[H_NZ]
    mptr = I[I[H_MPTR]:I[H_MPTR] + nz + 1]
    mcol = I[I[H_MCOL]:I[H_MCOL] + mptr[nz]]
    mval = F[I[H_MVAL]:I[H_MVAL] + mptr[nz]]
    for i in range(nz):
        acc = 0.0
        for p in range(mptr[i], mptr[i + 1]):
            acc += mval[p] * v[mcol[p]]
        out[i] = acc


@njit
def augmented_entry(F, I, dyn, z, t, top, bottom, x):
    """``augmented_solve`` at (z, t) for calls from Python (``System``): x = [M G^T; G 0]^-1 [top; bottom]."""
    work = ga_work(F, I, dyn)
    m = I[H_NM]
    G, H, C, Ct, gam, V, Wk = work[14], work[13], work[15], work[16], work[17], work[21], work[22]
    if m:
        assembly.constraints(F, I, V, Wk, z, z, t, work[9], C, G, H, Ct, gam, False, False)
    return augmented_solve(F, I, G, top, bottom, work[25], work[26], work[27], x)


@njit
def consistent_accelerations(F, I, work, z, v, t, a, lam):
    """(a, lambda) from [M G^T; G 0] [a; lambda] = [Q; gamma] at (z, v, t) (``System.accelerations``).
    ``work``: the scratch tuple of ``native.buffers.carve``. Returns False if the matrix is singular."""
    nz, m = I[H_NZ], I[H_NM]
    Q, K, D, H, G, C, Ct, gam, lam1 = work[10], work[11], work[12], work[13], work[14], work[15], work[16], \
        work[17], work[9]
    V, Wk = work[21], work[22]
    A, piv, rhs, x = work[25], work[26], work[27], work[28]
    assembly.assemble(F, I, V, Wk, z, v, t, Q, K, D, False)
    if m:
        for r in range(m):
            lam1[r] = 0.0
        assembly.constraints(F, I, V, Wk, z, v, t, lam1, C, G, H, Ct, gam, False, True)
    if not augmented_solve(F, I, G, Q, gam, A, piv, rhs, x):
        return False
    for i in range(nz):
        a[i] = x[i]
    for r in range(m):
        lam[r] = x[nz + r]
    return True


@njit
def project_velocity(F, I, work, z, v, t):
    """v <- the velocity after an impulsive change of the velocity constraints at t: the impulse-momentum
    balance [M G^T; G 0] [v+; p] = [M v; -dC/dt] (``System.project_velocity``). Returns False if singular."""
    nz, m = I[H_NZ], I[H_NM]
    Q, H, G, C, Ct, gam, lam1 = work[10], work[13], work[14], work[15], work[16], work[17], work[9]
    V, Wk = work[21], work[22]
    A, piv, rhs, x, bottom = work[25], work[26], work[27], work[28], work[29]
    mass_times(F, I, v, Q)                           # M v
    if m:
        for r in range(m):
            lam1[r] = 0.0
        assembly.constraints(F, I, V, Wk, z, v, t, lam1, C, G, H, Ct, gam, False, False)
        for r in range(m):
            bottom[r] = -Ct[r]
    if not augmented_solve(F, I, G, Q, bottom, A, piv, rhs, x):
        return False
    for i in range(nz):
        v[i] = x[i]
    return True


@njit
def begin_drives(F, I, dyn, t):
    """Each held-speed drive at the start of an interval at t: the angle carried over, the input's value and
    slope taken (``HeldSpeedDrive.begin_interval``). True if a prescribed speed or acceleration jumps."""
    jumped = False
    oi = I[H_INPUTS]
    for d in range(I[H_NDRIVE]):
        row = I[H_DRIVE] + DRIVE_W * d
        o = I[I[H_LAW] + LAW_W * I[row] + 1]
        p = dyn[o:o + 4]
        b = oi + 3 * I[row + 1]
        speed = law_eval(HELD_SPEED, p, t, 1, dyn)
        alpha = p[3]
        theta = law_eval(HELD_SPEED, p, t, 0, dyn)
        p[0] = t
        p[1] = theta
        p[2] = dyn[b] + dyn[b + 1] * (t - dyn[b + 2])
        p[3] = dyn[b + 1]
        if speed != p[2] or alpha != p[3]:
            jumped = True
    return jumped
