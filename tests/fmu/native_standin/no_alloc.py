"""``assembly.constraints`` without its per-call ``np.zeros(3)`` (the drive values of a rheonomic row):
the same arithmetic, the drive as a tuple. ``apply()`` puts it in place of the library's before any
kernel that calls it is compiled (the build subprocess only): ``step.ga_step`` and ``step.ga_load_jump``
find it as ``assembly.constraints`` when numba types them."""
import numba

from ancf_model.compiled import assembly
from ancf_model.compiled.layout import CON_W, H_CON, H_NM, H_NQ, H_NZ, H_ZIDX
from ancf_model.joints import constraint_row


@numba.njit(nogil=True)
def constraints(F, I, V, Wk, z, v, t, lam, C, G, H, Ct, gam, want_h, want_gamma):
    nq, nz, m = I[H_NQ], I[H_NZ], I[H_NM]
    oz = I[H_ZIDX]
    inputs = V[5]
    q, qd, g, Hr = Wk[0], Wk[1], Wk[4], Wk[6]
    assembly.full_coordinates(F, I, z, q)
    if want_gamma:
        assembly.full_velocities(F, I, v, qd)
    else:
        for i in range(nq):
            qd[i] = 0.0
    for r in range(m):
        row = I[H_CON] + CON_W * r
        code, law = I[row], I[row + 1]
        n = I[row + 3]
        idx = I[I[row + 2]:I[row + 2] + n]
        data = F[I[row + 4]:I[row + 4] + I[row + 5]]
        d0 = d1 = d2 = 0.0
        if law >= 0:
            d0 = assembly.law_value(F, I, inputs, law, t, 0)
            d1 = assembly.law_value(F, I, inputs, law, t, 1)
            d2 = assembly.law_value(F, I, inputs, law, t, 2)
        c, ct, gm = constraint_row(code, idx, data, (d0, d1, d2), q, qd, g, Hr)
        C[r] = c
        Ct[r] = ct
        gam[r] = gm
        for j in range(nz):
            G[r, j] = 0.0
        for i in range(n):
            a = I[oz + idx[i]]
            if a < 0:
                continue
            G[r, a] += g[i]
            if want_h:
                for j in range(n):
                    b = I[oz + idx[j]]
                    if b >= 0:
                        H[a, b] += lam[r] * Hr[i, j]


def apply():
    assembly.constraints = constraints
