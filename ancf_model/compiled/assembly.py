"""Compiled evaluation of a finalized system from its flat arrays (``layout``):

    assemble          Q_z = T^T (Q_applied - Q_elastic - Q_damping), K_z = -dQ_z/dz, D_z = -dQ_z/dz'
    constraints       C, G = C_z, d(G^T lambda)/dz, dC/dt, gamma (C_z z'' = gamma), reduced
    law_value         a time law of the system at t (with the system's inputs)
    outputs           every compiled output at once
    energy            strain energy of every element
    largest_axial_strain  the plausibility of a state: its largest axial strain, and where

Elastic forces come from each formulation's kernel (``forces``), loads from ``loads.load_force``,
constraint rows from ``joints.constraint_row``, laws from ``drives.law_eval``. Element and load vectors
are assembled straight into the reduced vector and matrix through the elimination map; eliminated
coordinates (fixed values) drop out. K_z, D_z and d(G^T lambda)/dz are stored as bands in the order of the
iteration matrix (``layout``: rows and columns at I@pos, ``linalg`` band storage), G as sparse rows (the
values on the columns of the layout's G table): the work and the memory are linear in the elements.

``views(F, I, dyn)`` makes the shaped views of F once (per Python call, or per ``advance``) and ``work(I)``
the scratch arrays, so that an evaluation inside the Newton loop neither allocates nor reshapes; the
views end with ``dyn``, the dynamic block (``layout``: load factor, inputs, changing law parameters).
The ``*_entry`` functions are for calls from Python (they allocate their scratch); ``native`` carves the
same scratch from its work buffers.

Stiffness-proportional (Rayleigh) damping of a body with coefficient beta adds the force
-beta K_e(e) e' per element (K_e the element's tangent at its current state, so that a rigid motion,
which K_e maps to zero, is not damped), and beta T^T K_e T to D_z.
"""
import numpy as np

from ..control import pi_sample
from ..drives import LAW_PARAMS, law_eval
from ..forces import element_energy, element_force
from ..joints import constraint_row
from ..loads import load_force
from ..outputs import MAGNITUDE, output_value
from .jit import njit
from .layout import (BODY_W, CON_W, CTRL_W, EL_W, H_BODY, H_CON, H_CTRL, H_DAMPED, H_EL, H_GW, H_INPUTS, H_KA,
                     H_KB, H_KL, H_KU, H_LAW, H_LOAD, H_N1, H_N2, H_NBODY, H_NCTRL, H_NDMAX, H_NEL, H_NGMAX, H_NIN,
                     H_NLOAD, H_NM, H_NQ, H_NVMAX, H_NZ, H_PERM, H_QFIX, H_SCALE, H_ZIDX, H_GCOL, H_GNNZ, LAW_W,
                     LOAD_W)
from .linalg import band_columns, band_index, band_zero
from .views import shaped


@njit
def body_views(F, I):
    """(Ka, Kb, N1, N2, w) stacked over the bodies: shaped views of F."""
    nb, nv, ng = max(1, I[H_NBODY]), I[H_NVMAX], I[H_NGMAX]
    Ka = shaped(F, I[H_KA], (nb, nv, nv))
    Kb = shaped(F, I[H_KB], (nb, nv, nv))
    N1 = shaped(F, I[H_N1], (nb, ng, nv))
    N2 = shaped(F, I[H_N2], (nb, ng, nv))
    w = shaped(F, I[H_GW], (nb, ng))
    return Ka, Kb, N1, N2, w


@njit
def views(F, I, dyn):
    """(Ka, Kb, N1, N2, w, dyn): the bodies' views of F and the dynamic block."""
    Ka, Kb, N1, N2, w = body_views(F, I)
    return Ka, Kb, N1, N2, w, dyn


@njit
def work(I):
    """Scratch arrays of ``assemble`` and ``constraints``: q, qd, e, Qe, f, Ke, ke, W, zi, drive (3)."""
    nq, nd = I[H_NQ], I[H_NDMAX]
    return (np.empty(nq), np.empty(nq), np.empty(nd), np.empty(nd), np.empty(nd), np.empty((nd, nd)),
            np.empty((nd, nd)), np.empty(8 * nd + 16), np.empty(nd, dtype=np.int64), np.empty(3))


@njit(refcounts=False)
def full_coordinates(F, I, z, q):
    """q = T z + q_fixed (Eq. 53 with the linear joints eliminated)."""
    o, oz = I[H_QFIX], I[H_ZIDX]
    for i in range(I[H_NQ]):
        k = I[oz + i]
        q[i] = z[k] if k >= 0 else F[o + i]


@njit(refcounts=False)
def full_velocities(F, I, v, qd):
    oz = I[H_ZIDX]
    for i in range(I[H_NQ]):
        k = I[oz + i]
        qd[i] = v[k] if k >= 0 else 0.0


@njit(refcounts=False)
def law_value(F, I, dyn, law, t, deriv):
    """Value (deriv 0) or time derivative (1, 2) of law number ``law`` at time t (its parameters in F, or in
    ``dyn`` for a law that changes during a run; the inputs from ``dyn``)."""
    row = I[H_LAW] + LAW_W * law
    o = I[row + 1]
    p = dyn[o:o + LAW_PARAMS] if I[row + 2] != 0 else F[o:o + LAW_PARAMS]
    oi = I[H_INPUTS]
    return law_eval(I[row], p, t, deriv, dyn[oi:oi + 3 * max(1, I[H_NIN])])


@njit(refcounts=False)
def assemble(F, I, V, Wk, z, v, t, Q, K, D, tangent):
    """Reduced forces Q (nz) and, if ``tangent``, the stiffness K and damping D (band storage, module
    docstring) at (z, v, t). V = views(F, I), Wk = work(I)."""
    nz = I[H_NZ]
    oz = I[H_ZIDX]
    n_rows, kl = nz + I[H_NM], I[H_KL]
    pos = I[I[H_PERM]:I[H_PERM] + n_rows]
    w = band_columns(n_rows, kl, I[H_KU])
    KA, KB, N1, N2, GW, dyn = V
    q, qd, e, Qe, f, Km, km, W, zi = Wk[0], Wk[1], Wk[2], Wk[3], Wk[4], Wk[5], Wk[6], Wk[7], Wk[8]
    full_coordinates(F, I, z, q)
    damped = I[H_DAMPED] != 0
    if damped:
        full_velocities(F, I, v, qd)
    for i in range(nz):
        Q[i] = 0.0
    if tangent:
        band_zero(K)
        if damped:
            band_zero(D)                   # undamped, D is never written (and never read)
    for el in range(I[H_NEL]):
        row = I[H_EL] + EL_W * el
        body = I[row]
        brow = I[H_BODY] + BODY_W * body
        code, nv, ng = I[brow], I[brow + 1], I[brow + 2]
        nd = 2 * nv
        s = I[brow + 3]
        beta = F[s + 3]
        dofs = I[row + 1]
        ee = e[:nd]
        Qv = Qe[:nd]
        for i in range(nd):
            ee[i] = q[I[dofs + i]]
            zi[i] = I[oz + I[dofs + i]]
        need_k = tangent or beta > 0.0
        element_force(code, ee, F[s], F[s + 1], F[s + 2], KA[body], KB[body], N1[body], N2[body],
                      GW[body, :ng], Qv, Km, need_k, W)
        if beta > 0.0:
            for i in range(nd):
                acc = 0.0
                for j in range(nd):
                    acc += Km[i, j] * qd[I[dofs + j]]
                Qv[i] += beta * acc
        for i in range(nd):
            a = zi[i]
            if a < 0:
                continue
            Q[a] -= Qv[i]
            if tangent:
                pa = pos[a]
                for j in range(nd):
                    b = zi[j]
                    if b >= 0:
                        c = band_index(pa, pos[b], n_rows, kl, w)
                        K[pa, c] += Km[i, j]
                        if beta > 0.0:
                            D[pa, c] += beta * Km[i, j]
    add_loads(F, I, dyn, q, t, Q, K, f, km, tangent)


@njit(refcounts=False)
def add_loads(F, I, dyn, q, t, Q, K, f, km, tangent):
    """Add the applied loads at absolute coordinates q and time t to Q (and, if ``tangent``, their
    stiffness to K, band storage)."""
    oz = I[H_ZIDX]
    n_rows, kl = I[H_NZ] + I[H_NM], I[H_KL]
    pos = I[I[H_PERM]:I[H_PERM] + n_rows]
    w = band_columns(n_rows, kl, I[H_KU])
    factor = dyn[I[H_SCALE]]
    for ld in range(I[H_NLOAD]):
        row = I[H_LOAD] + LOAD_W * ld
        code = I[row]
        m0 = law_value(F, I, dyn, I[row + 1], t, 0) if I[row + 1] >= 0 else 0.0
        m1 = law_value(F, I, dyn, I[row + 2], t, 0) if I[row + 2] >= 0 else 0.0
        n = I[row + 4]
        idx = I[I[row + 3]:I[row + 3] + n]
        data = F[I[row + 5]:I[row + 5] + I[row + 6]]
        load_force(code, idx, data, m0, m1, q, f, km, tangent)
        for i in range(n):
            a = I[oz + idx[i]]
            if a < 0:
                continue
            Q[a] += factor * f[i]
            if tangent:
                for j in range(n):
                    b = I[oz + idx[j]]
                    if b >= 0:
                        K[pos[a], band_index(pos[a], pos[b], n_rows, kl, w)] -= factor * km[i, j]


@njit
def applied_loads(F, I, V, Wk, z, t, Q):
    """The reduced applied loads alone (no elastic, damping or constraint forces) at (z, t) into Q: what a
    held input or a sampled controller's command changes."""
    q, f, km = Wk[0], Wk[4], Wk[6]
    full_coordinates(F, I, z, q)
    for i in range(I[H_NZ]):
        Q[i] = 0.0
    add_loads(F, I, V[5], q, t, Q, Wk[5], f, km, False)


@njit(refcounts=False)
def constraints(F, I, V, Wk, z, v, t, lam, C, G, H, Ct, gam, want_h, want_gamma):
    """Constraint rows at (z, v, t): C (m), G = dC/dz (m, I[H_GNNZ]: row r's values on the columns of the G
    table), dC/dt (m) and, if asked, the reduced d(G^T lambda)/dz into H (band storage; added to, not
    overwritten) and gamma (m)."""
    nq, m = I[H_NQ], I[H_NM]
    oz = I[H_ZIDX]
    gw = I[H_GNNZ]
    og = I[H_GCOL]
    n_rows, kl = I[H_NZ] + m, I[H_KL]
    pos = I[I[H_PERM]:I[H_PERM] + n_rows]
    w = band_columns(n_rows, kl, I[H_KU])
    dyn = V[5]
    q, qd, g, Hr, drive = Wk[0], Wk[1], Wk[4], Wk[6], Wk[9]
    full_coordinates(F, I, z, q)
    if want_gamma:
        full_velocities(F, I, v, qd)
    else:
        for i in range(nq):
            qd[i] = 0.0
    for r in range(m):
        row = I[H_CON] + CON_W * r
        code, law = I[row], I[row + 1]
        n = I[row + 3]
        idx = I[I[row + 2]:I[row + 2] + n]
        data = F[I[row + 4]:I[row + 4] + I[row + 5]]
        if law >= 0:
            for d in range(3):
                drive[d] = law_value(F, I, dyn, law, t, d)
        c, ct, gm = constraint_row(code, idx, data, drive, q, qd, g, Hr)
        C[r] = c
        Ct[r] = ct
        gam[r] = gm
        cols = I[og + gw * r:og + gw * (r + 1)]
        for k in range(gw):
            G[r, k] = 0.0
        for i in range(n):
            a = I[oz + idx[i]]
            if a < 0:
                continue
            k = 0
            while cols[k] != a:
                k += 1
            G[r, k] += g[i]
            if want_h:
                pa = pos[a]
                for j in range(n):
                    b = I[oz + idx[j]]
                    if b >= 0:
                        H[pa, band_index(pa, pos[b], n_rows, kl, w)] += lam[r] * Hr[i, j]


@njit
def outputs_into(F, I, dyn, OI, OF, z, v, t, lam, q, qd, out):
    """Every compiled output (table OI rows [code, law, I@idx, n_idx, F@data, n_data] into OI/OF) into
    ``out``, with scratch q, qd (nq)."""
    full_coordinates(F, I, z, q)
    full_velocities(F, I, v, qd)
    for k in range(out.shape[0]):
        r = 6 * k
        code, law = OI[r], OI[r + 1]
        idx = OI[OI[r + 2]:OI[r + 2] + OI[r + 3]]
        data = OF[OI[r + 4]:OI[r + 4] + OI[r + 5]]
        mag = law_value(F, I, dyn, law, t, 0) if code == MAGNITUDE else 0.0
        out[k] = output_value(code, idx, data, q, qd, lam, mag)


@njit
def outputs(F, I, dyn, OI, OF, z, v, t, lam, out):
    """``outputs_into`` with its own scratch (for calls from Python)."""
    outputs_into(F, I, dyn, OI, OF, z, v, t, lam, np.empty(I[H_NQ]), np.empty(I[H_NQ]), out)


@njit
def sample_controllers(F, I, V, Wk, z, v, lam, t, saved):
    """Sample every ``control.SpeedControl`` at time t from the state (z, v, lam): its command is then held
    over the step. The controllers' arrays (in the dynamic block) before the sample go to ``saved`` (to take a
    rejected step back)."""
    dyn = V[5]
    q, qd = Wk[0], Wk[1]
    full_coordinates(F, I, z, q)
    full_velocities(F, I, v, qd)
    for c in range(I[H_NCTRL]):
        row = I[H_CTRL] + CTRL_W * c
        o = I[I[H_LAW] + LAW_W * I[row] + 1]
        p = dyn[o:o + LAW_PARAMS]
        for k in range(LAW_PARAMS):
            saved[c, k] = p[k]
        idx = I[I[row + 3]:I[row + 3] + I[row + 4]]
        data = F[I[row + 5]:I[row + 5] + I[row + 6]]
        measured = output_value(I[row + 2], idx, data, q, qd, lam, 0.0)
        pi_sample(p, law_value(F, I, dyn, I[row + 1], t, 0), measured, t)


@njit
def restore_controllers(F, I, dyn, saved):
    for c in range(I[H_NCTRL]):
        o = I[I[H_LAW] + LAW_W * I[I[H_CTRL] + CTRL_W * c] + 1]
        for k in range(LAW_PARAMS):
            dyn[o + k] = saved[c, k]


@njit(refcounts=False)
def largest_axial_strain(F, I, V, Wk, z):
    """(largest |axial strain| ||r'| - 1| over the Gauss points of every element at z, its element; -1 if
    there is none): the plausibility of a state (Eq. 39)."""
    N1 = V[2]
    q = Wk[0]
    full_coordinates(F, I, z, q)
    worst, where = 0.0, -1
    for el in range(I[H_NEL]):
        row = I[H_EL] + EL_W * el
        body = I[row]
        brow = I[H_BODY] + BODY_W * body
        nv, ng = I[brow + 1], I[brow + 2]
        length = F[I[brow + 3] + 2]
        dofs = I[row + 1]
        for g in range(ng):
            rx = 0.0
            ry = 0.0
            for A in range(nv):
                rx += N1[body, g, A] * q[I[dofs + 2 * A]]
                ry += N1[body, g, A] * q[I[dofs + 2 * A + 1]]
            strain = abs(np.sqrt(rx * rx + ry * ry) / length - 1.0)
            if not strain <= worst:
                worst, where = strain, el
    return worst, where


@njit
def energy(F, I, z):
    """Strain energy summed over every element."""
    KA, KB, N1, N2, GW = body_views(F, I)
    q = np.empty(I[H_NQ])
    full_coordinates(F, I, z, q)
    e = np.empty(I[H_NDMAX])
    U = 0.0
    for el in range(I[H_NEL]):
        row = I[H_EL] + EL_W * el
        body = I[row]
        brow = I[H_BODY] + BODY_W * body
        code, nv, ng = I[brow], I[brow + 1], I[brow + 2]
        s = I[brow + 3]
        ee = e[:2 * nv]
        for i in range(2 * nv):
            ee[i] = q[I[I[row + 1] + i]]
        U += element_energy(code, ee, F[s], F[s + 1], F[s + 2], KA[body], KB[body], N1[body], N2[body], GW[body, :ng])
    return U


@njit
def forces_entry(F, I, dyn, z, v, t, Q, K, D, tangent):
    """``assemble`` with its own views and scratch (for calls from Python)."""
    assemble(F, I, views(F, I, dyn), work(I), z, v, t, Q, K, D, tangent)


@njit
def constraints_entry(F, I, dyn, z, v, t, lam, C, G, H, Ct, gam, want_h, want_gamma):
    constraints(F, I, views(F, I, dyn), work(I), z, v, t, lam, C, G, H, Ct, gam, want_h, want_gamma)


@njit
def law_entry(F, I, dyn, law, t, deriv):
    return law_value(F, I, dyn, law, t, deriv)
