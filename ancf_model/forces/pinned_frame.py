"""Pinned-frame elastic forces (Eq. 16-27): Model A with modes, Model E with k = 0.

The frame axis i runs through the two nodes (Eq. 18-19, i = (r_B - r_A)/d) and j = I~ i (Eq. 20-21).
With linear strain in this frame (Eq. 17, 22) the strain energy is

    U = 1/2 int_0^l EA (r' . i - 1)^2 + EI (r'' . j)^2 dx
      = 1/2 (EA/l) i^T E^T K_a E i - EA d + 1/2 EA l + 1/2 (EI/l^3) j^T E^T K_b E j,

where E (4 + k, 2) stacks the node and mode vectors, K_a and K_b are the scalar axial and bending
integrals ([K_A K_C; K_C^T K_D] and [K_B K_E; K_E^T K_F], Eq. 28-33), using int r'.i dx = (r_B - r_A).i = d.
Its gradient is Eq. 24; the tangent is its exact Hessian, including the derivatives of i and j with
respect to the nodes (through the chord p = r_B - r_A, di/dp = (I - i i^T)/d).
"""
import numpy as np

from ..compiled.jit import njit
from .base import ElasticForce


@njit(inline='always')
def pinned_frame_element(e, EA, EI, l, Ka, Kb, N1, N2, w, Q, K, tangent, W):
    """Q (Eq. 24) and its exact Hessian K for one element; see forces.base for the signature."""
    nv = e.shape[0] // 2
    nd = 2 * nv
    a = EA / l
    b = EI / (l * l * l)
    px, py = e[4] - e[0], e[5] - e[1]
    d = np.sqrt(px * px + py * py)
    ix, iy = px / d, py / d                       # Eq. 19
    jx, jy = -iy, ix                              # Eq. 20-21
    KaEi = W[0:nv]                                # K_a E i
    KbEj = W[nv:2 * nv]                           # K_b E j
    KaE = W[2 * nv:2 * nv + nd]                   # K_a E, (nv, 2) flattened
    KbE = W[2 * nv + nd:2 * nv + 2 * nd]
    for A in range(nv):
        a0 = 0.0
        a1 = 0.0
        b0 = 0.0
        b1 = 0.0
        for B in range(nv):
            a0 += Ka[A, B] * e[2 * B]
            a1 += Ka[A, B] * e[2 * B + 1]
            b0 += Kb[A, B] * e[2 * B]
            b1 += Kb[A, B] * e[2 * B + 1]
        KaE[2 * A], KaE[2 * A + 1] = a0, a1
        KbE[2 * A], KbE[2 * A + 1] = b0, b1
        KaEi[A] = a0 * ix + a1 * iy
        KbEj[A] = b0 * jx + b1 * jy
    # gradient with respect to i (j = I~ i): Fi = a E^T K_a E i + b I~^T E^T K_b E j
    fa0 = 0.0
    fa1 = 0.0
    gb0 = 0.0
    gb1 = 0.0
    for A in range(nv):
        fa0 += e[2 * A] * KaEi[A]
        fa1 += e[2 * A + 1] * KaEi[A]
        gb0 += e[2 * A] * KbEj[A]
        gb1 += e[2 * A + 1] * KbEj[A]
    Fi0 = a * fa0 + b * gb1
    Fi1 = a * fa1 - b * gb0
    gi = Fi0 * ix + Fi1 * iy
    gp0 = (Fi0 - gi * ix) / d - EA * ix           # through the chord: di/dp = (I - i i^T)/d
    gp1 = (Fi1 - gi * iy) / d - EA * iy
    for A in range(nv):
        Q[2 * A] = a * KaEi[A] * ix + b * KbEj[A] * jx
        Q[2 * A + 1] = a * KaEi[A] * iy + b * KbEj[A] * jy
    Q[4] += gp0
    Q[5] += gp1
    Q[0] -= gp0
    Q[1] -= gp1
    if not tangent:
        return
    # frame held fixed: a K_a (x) i i^T + b K_b (x) j j^T
    for A in range(nv):
        for B in range(nv):
            ka = a * Ka[A, B]
            kb = b * Kb[A, B]
            K[2 * A, 2 * B] = ka * ix * ix + kb * jx * jx
            K[2 * A, 2 * B + 1] = ka * ix * iy + kb * jx * jy
            K[2 * A + 1, 2 * B] = ka * iy * ix + kb * jy * jx
            K[2 * A + 1, 2 * B + 1] = ka * iy * iy + kb * jy * jy
    # mixed terms: d(direct part)/di (I - i i^T)/d, on the chord columns and (by symmetry) rows
    P00, P01, P11 = 1.0 - ix * ix, -ix * iy, 1.0 - iy * iy
    for A in range(nv):
        for k in range(2):
            ik = ix if k == 0 else iy
            jk = jx if k == 0 else jy
            # F_ei[(A,k), g] = a (K_aE[A,g] i_k + K_aEi[A] delta_kg) + b sum_d (K_bE[A,d] j_k + K_bEj[A] delta_kd) I~[d,g]
            f0 = a * KaE[2 * A] * ik + b * KbE[2 * A + 1] * jk
            f1 = a * KaE[2 * A + 1] * ik - b * KbE[2 * A] * jk
            if k == 0:
                f0 += a * KaEi[A]
                f1 -= b * KbEj[A]
            else:
                f1 += a * KaEi[A]
                f0 += b * KbEj[A]
            w0 = (f0 * P00 + f1 * P01) / d
            w1 = (f0 * P01 + f1 * P11) / d
            r = 2 * A + k
            K[r, 4] += w0
            K[r, 5] += w1
            K[r, 0] -= w0
            K[r, 1] -= w1
            K[4, r] += w0
            K[5, r] += w1
            K[0, r] -= w0
            K[1, r] -= w1
    # second derivative through the chord: P/d F_ii P/d + d2i/dp2 terms - EA P/d
    Ga00 = 0.0
    Ga01 = 0.0
    Ga10 = 0.0
    Ga11 = 0.0
    Gb00 = 0.0
    Gb01 = 0.0
    Gb10 = 0.0
    Gb11 = 0.0
    for A in range(nv):
        Ga00 += e[2 * A] * KaE[2 * A]
        Ga01 += e[2 * A] * KaE[2 * A + 1]
        Ga10 += e[2 * A + 1] * KaE[2 * A]
        Ga11 += e[2 * A + 1] * KaE[2 * A + 1]
        Gb00 += e[2 * A] * KbE[2 * A]
        Gb01 += e[2 * A] * KbE[2 * A + 1]
        Gb10 += e[2 * A + 1] * KbE[2 * A]
        Gb11 += e[2 * A + 1] * KbE[2 * A + 1]
    # F_ii = a E^T K_a E + b I~^T E^T K_b E I~
    F00 = a * Ga00 + b * Gb11
    F01 = a * Ga01 - b * Gb10
    F10 = a * Ga10 - b * Gb01
    F11 = a * Ga11 + b * Gb00
    # Pd F Pd with Pd = P/d
    m00 = (P00 * F00 + P01 * F10) / d
    m01 = (P00 * F01 + P01 * F11) / d
    m10 = (P01 * F00 + P11 * F10) / d
    m11 = (P01 * F01 + P11 * F11) / d
    d2 = d * d
    H00 = (m00 * P00 + m01 * P01) / d - (2.0 * Fi0 * ix + gi * (1.0 - 3.0 * ix * ix)) / d2 - EA * P00 / d
    H01 = (m00 * P01 + m01 * P11) / d - (Fi0 * iy + ix * Fi1 + gi * (-3.0 * ix * iy)) / d2 - EA * P01 / d
    H10 = (m10 * P00 + m11 * P01) / d - (Fi1 * ix + iy * Fi0 + gi * (-3.0 * iy * ix)) / d2 - EA * P01 / d
    H11 = (m10 * P01 + m11 * P11) / d - (2.0 * Fi1 * iy + gi * (1.0 - 3.0 * iy * iy)) / d2 - EA * P11 / d
    K[4, 4] += H00
    K[4, 5] += H01
    K[5, 4] += H10
    K[5, 5] += H11
    K[0, 0] += H00
    K[0, 1] += H01
    K[1, 0] += H10
    K[1, 1] += H11
    K[0, 4] -= H00
    K[0, 5] -= H01
    K[1, 4] -= H10
    K[1, 5] -= H11
    K[4, 0] -= H00
    K[4, 1] -= H01
    K[5, 0] -= H10
    K[5, 1] -= H11


@njit
def pinned_frame_energy(e, EA, EI, l, Ka, Kb, N1, N2, w):
    """U of Eq. 22. The axial part is integrated from the strain r'.i - 1 itself (Gauss points): the
    closed form above subtracts terms of size EA l and would lose the energy of small vibrations."""
    nv = e.shape[0] // 2
    px, py = e[4] - e[0], e[5] - e[1]
    d = np.sqrt(px * px + py * py)
    ix, iy = px / d, py / d
    jx, jy = -iy, ix
    U = 0.0
    for g in range(w.shape[0]):
        strain = 0.0
        for A in range(nv):
            strain += N1[g, A] * (e[2 * A] * ix + e[2 * A + 1] * iy)
        strain = strain / l - 1.0
        U += 0.5 * EA * l * w[g] * strain * strain
    bend = 0.0
    for A in range(nv):
        ejA = e[2 * A] * jx + e[2 * A + 1] * jy
        for B in range(nv):
            bend += Kb[A, B] * ejA * (e[2 * B] * jx + e[2 * B + 1] * jy)
    return U + 0.5 * EI / (l * l * l) * bend


class PinnedFrame(ElasticForce):
    name = "pinned_frame"
    description = "Pinned frame through both nodes, linear strain in the frame (Eq. 16-27; Models A, E)"
    code = 0
    element_kernel = staticmethod(pinned_frame_element)
    energy_kernel = staticmethod(pinned_frame_energy)
