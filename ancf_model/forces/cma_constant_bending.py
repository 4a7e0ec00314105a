"""Continuum-mechanics elastic forces with a constant bending stiffness matrix: a Model C variant (C').

APPROXIMATE, our reading of Takahashi, Shimizu & Suzuki (JMST 19(1), 2005), the follow-up of the paper's
ref. [5], which stresses a constant mass matrix and a constant bending stiffness matrix at large
displacement. Not a transcription: the axial part is Model C's stretch |r'| - 1 (no small-strain
assumption, by Gauss quadrature); the bending part replaces Model C's exact curvature (r' x r'')/|r'|^3 by
r'' (Eq. 47), whose energy 1/2 EI int r''.r'' dx gives the constant matrix (EI/l^3) [K_B K_E; K_E^T K_F]
(Eq. 48-50) of Models B and D:

    U = 1/2 int_0^l EA (|r'| - 1)^2 dx + 1/2 e^T K_t e.

It differs from Model D only in the axial strain measure (stretch instead of Green-Lagrange).
"""
import numpy as np

from ..compiled.jit import njit
from .base import ElasticForce
from .cma_nonlinear_strain import bending_energy, constant_bending, mirror_upper, quadrature_points, slope


@njit(inline='always')
def cma_constant_bending_element(e, EA, EI, l, Ka, Kb, N1, N2, w, Q, K, tangent, W):
    """Q = dU/de and K = d2U/de2 for one element; see forces.base for the signature."""
    nv = e.shape[0] // 2
    ng = w.shape[0]
    constant_bending(e, EI, l, Kb, Q, K, tangent)
    c = EA / l
    for g in range(ng):
        rx, ry = slope(e, N1, g, l)
        s = np.sqrt(rx * rx + ry * ry)
        tx, ty = rx / s, ry / s
        f = EA * w[g] * (s - 1.0)                          # axial force times the weight
        for A in range(nv):
            Q[2 * A] += f * N1[g, A] * tx
            Q[2 * A + 1] += f * N1[g, A] * ty
        if tangent:                                        # symmetric: upper triangle here
            p = 1.0 - 1.0 / s                              # (s - 1)/s, times (I - t t^T)
            kxx = tx * tx + p * (1.0 - tx * tx)
            kxy = tx * ty - p * tx * ty
            kyy = ty * ty + p * (1.0 - ty * ty)
            for A in range(nv):
                for B in range(A, nv):
                    nn = c * w[g] * N1[g, A] * N1[g, B]
                    K[2 * A, 2 * B] += nn * kxx
                    K[2 * A, 2 * B + 1] += nn * kxy
                    if B > A:
                        K[2 * A + 1, 2 * B] += nn * kxy
                    K[2 * A + 1, 2 * B + 1] += nn * kyy
    if tangent:
        mirror_upper(K, 2 * nv)


@njit
def cma_constant_bending_energy(e, EA, EI, l, Ka, Kb, N1, N2, w):
    """U = 1/2 int EA (|r'| - 1)^2 dx + 1/2 e^T K_t e."""
    U = 0.0
    for g in range(w.shape[0]):
        rx, ry = slope(e, N1, g, l)
        s = np.sqrt(rx * rx + ry * ry)
        U += 0.5 * EA * l * w[g] * (s - 1.0) ** 2
    return U + bending_energy(e, EI, l, Kb)


class CmaConstantBending(ElasticForce):
    name = "cma_constant_bending"
    description = ("Continuum mechanics, stretch |r'| - 1 by Gauss quadrature, constant bending matrix (curvature "
                   "r''): a Model C variant after Takahashi, Shimizu & Suzuki 2005 (approximate, our reading)")
    code = 4
    element_kernel = staticmethod(cma_constant_bending_element)
    energy_kernel = staticmethod(cma_constant_bending_energy)
    gauss_points = staticmethod(quadrature_points)    # the axial integral's points, as Model D's
