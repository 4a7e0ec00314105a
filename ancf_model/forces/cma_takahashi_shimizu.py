"""Continuum-mechanics elastic forces after Takahashi & Shimizu (1999), the paper's ref. [5]: Model C.

APPROXIMATE: the seed paper only cites ref. [5]; its equations were not available to us. What is
implemented is the continuum-mechanics beam that ref. [5] is commonly summarised as: strain measures
that need no small-strain assumption and no local frame,

    axial strain      eps   = |r'| - 1                      (engineering / Biot strain of the centre line)
    exact curvature   kappa = (r' x r'') / |r'|^3           (curvature with respect to arc length)
    U = 1/2 int_0^l (EA eps^2 + EI kappa^2) dx,

integrated by Gauss quadrature. For small strain it coincides with Models B and D; it differs from them
in that the curvature is not approximated by |r''| (Eq. 47) and the axial energy is quadratic in the
stretch. The force is the exact gradient of U and the tangent its exact Hessian.

With c = r' x r'' = r'^T J r'' (J = [[0, 1], [-1, 0]]), s = |r'|, t = r'/s, at each Gauss point:
    ds/de = S'^T t,  dc/de = S'^T J r'' + S''^T J^T r',  dkappa/de = dc/s^3 - 3 c/s^4 ds/de,
    d2s/de2 = S'^T (I - t t^T)/s S',  d2c/de2 = S'^T J S'' + S''^T J^T S' (constant).
"""
import numpy as np

from ..compiled.jit import njit
from .base import ElasticForce
from .cma_nonlinear_strain import mirror_upper, slope


@njit(inline='always')
def centre_line_derivatives(e, N1, N2, g, l):
    """r' = S' e / l and r'' = S'' e / l^2 at Gauss point g: (r'_x, r'_y, r''_x, r''_y)."""
    r1x, r1y = slope(e, N1, g, l)
    r2x, r2y = slope(e, N2, g, l * l)
    return r1x, r1y, r2x, r2y


@njit(inline='always')
def cma_takahashi_shimizu_element(e, EA, EI, l, Ka, Kb, N1, N2, w, Q, K, tangent, W):
    """Q = dU/de and K = d2U/de2 for one element; see forces.base for the signature."""
    nv = e.shape[0] // 2
    nd = 2 * nv
    ds = W[0:nd]
    dc = W[nd:2 * nd]
    dk = W[2 * nd:3 * nd]
    for i in range(nd):
        Q[i] = 0.0
    if tangent:
        for i in range(nd):
            for j in range(nd):
                K[i, j] = 0.0
    l2 = l * l
    for g in range(w.shape[0]):
        r1x, r1y, r2x, r2y = centre_line_derivatives(e, N1, N2, g, l)
        s = np.sqrt(r1x * r1x + r1y * r1y)
        c = r1x * r2y - r1y * r2x
        tx, ty = r1x / s, r1y / s
        s3 = s * s * s
        s4 = s3 * s
        kappa = c / s3
        for A in range(nv):
            n1 = N1[g, A] / l
            n2 = N2[g, A] / l2
            ds[2 * A] = n1 * tx
            ds[2 * A + 1] = n1 * ty
            dc[2 * A] = n1 * r2y - n2 * r1y
            dc[2 * A + 1] = -n1 * r2x + n2 * r1x
        for i in range(nd):
            dk[i] = dc[i] / s3 - 3.0 * c / s4 * ds[i]
        wl = l * w[g]
        fa = EA * (s - 1.0) * wl
        fb = EI * kappa * wl
        for i in range(nd):
            Q[i] += fa * ds[i] + fb * dk[i]
        if not tangent:
            continue
        c_ss = EA * wl + 12.0 * fb * c / (s4 * s)
        c_kk = EI * wl
        c_cs = -3.0 * fb / s4
        c_p = (fa - 3.0 * fb * c / s4) / s          # times (I - t t^T) N1 N1
        c_c = fb / s3                               # times d2c
        pxx, pxy, pyy = 1.0 - tx * tx, -tx * ty, 1.0 - ty * ty
        for i in range(nd):                         # the Hessian is symmetric: upper triangle here
            ai = c_ss * ds[i] + c_cs * dc[i]
            bi = c_kk * dk[i]
            ci = c_cs * ds[i]
            for j in range(i, nd):
                K[i, j] += ai * ds[j] + bi * dk[j] + ci * dc[j]
        for A in range(nv):
            n1a = N1[g, A] / l
            n2a = N2[g, A] / l2
            for B in range(A, nv):
                n1b = N1[g, B] / l
                n2b = N2[g, B] / l2
                p = c_p * n1a * n1b
                # d2c[(A,k),(B,m)] = n1a n2b J[k,m] + n2a n1b J[m,k], J[0,1] = 1, J[1,0] = -1
                q = c_c * (n1a * n2b - n2a * n1b)
                K[2 * A, 2 * B] += p * pxx
                K[2 * A, 2 * B + 1] += p * pxy + q
                if B > A:
                    K[2 * A + 1, 2 * B] += p * pxy - q
                K[2 * A + 1, 2 * B + 1] += p * pyy
    if tangent:
        mirror_upper(K, nd)


@njit
def cma_takahashi_shimizu_energy(e, EA, EI, l, Ka, Kb, N1, N2, w):
    """U = 1/2 int EA (|r'| - 1)^2 + EI kappa^2 dx."""
    U = 0.0
    for g in range(w.shape[0]):
        r1x, r1y, r2x, r2y = centre_line_derivatives(e, N1, N2, g, l)
        s = np.sqrt(r1x * r1x + r1y * r1y)
        kappa = (r1x * r2y - r1y * r2x) / (s * s * s)
        U += 0.5 * l * w[g] * (EA * (s - 1.0) ** 2 + EI * kappa * kappa)
    return U


class CmaTakahashiShimizu(ElasticForce):
    name = "cma_takahashi_shimizu"
    description = "Continuum mechanics, stretch |r'| - 1 and exact curvature (r' x r'')/|r'|^3 (after ref. [5], approximate; Model C)"
    code = 2
    element_kernel = staticmethod(cma_takahashi_shimizu_element)
    energy_kernel = staticmethod(cma_takahashi_shimizu_energy)
