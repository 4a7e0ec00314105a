"""Continuum-mechanics elastic forces with the full Green-Lagrange axial strain: Model D.

Berzeri & Shabana's Model III: eps = 1/2 (r'^T r' - 1) (Eq. 39-40) is kept inside the integral of Eq. 41,

    Q_l = int_0^l EA eps S'^T S' e dx,

evaluated by Gauss quadrature without the constant-strain shortcut of Eq. 42; bending uses the curvature
|r''| of Eq. 47, so Q_t = (EI/l^3)[K_B K_E; K_E^T K_F] e (Eq. 48-50). The model is conservative:
U = 1/2 int EA eps^2 dx + 1/2 e^T K_t e.
"""

from ..compiled.jit import njit
from .base import ElasticForce


@njit(inline='always')
def slope(e, N1, g, l):
    """r' = S' e / l at Gauss point g (Eq. 39)."""
    rx = 0.0
    ry = 0.0
    for A in range(e.shape[0] // 2):
        rx += N1[g, A] * e[2 * A]
        ry += N1[g, A] * e[2 * A + 1]
    return rx / l, ry / l


@njit(inline='always')
def bending_part(e, Kb, b, A):
    """(EI/l^3) [K_B K_E; K_E^T K_F] e at vector A (Eq. 48-50), b = EI/l^3."""
    s0 = 0.0
    s1 = 0.0
    for B in range(e.shape[0] // 2):
        s0 += Kb[A, B] * e[2 * B]
        s1 += Kb[A, B] * e[2 * B + 1]
    return b * s0, b * s1


@njit(inline='always')
def constant_bending(e, EI, l, Kb, Q, K, tangent):
    """Q = K_t e and K = K_t, the constant bending matrix (EI/l^3) [K_B K_E; K_E^T K_F] (Eq. 48-50): the
    first terms of Q and K of every formulation with the curvature r'' (Eq. 47)."""
    nv = e.shape[0] // 2
    b = EI / (l * l * l)
    for A in range(nv):
        Q[2 * A], Q[2 * A + 1] = bending_part(e, Kb, b, A)
    if tangent:
        for A in range(nv):
            for B in range(nv):
                K[2 * A, 2 * B] = b * Kb[A, B]
                K[2 * A, 2 * B + 1] = 0.0
                K[2 * A + 1, 2 * B] = 0.0
                K[2 * A + 1, 2 * B + 1] = b * Kb[A, B]


@njit(inline='always')
def bending_energy(e, EI, l, Kb):
    """1/2 e^T K_t e (Eq. 48-50)."""
    nv = e.shape[0] // 2
    bend = 0.0
    for A in range(nv):
        for B in range(nv):
            bend += Kb[A, B] * (e[2 * A] * e[2 * B] + e[2 * A + 1] * e[2 * B + 1])
    return 0.5 * EI / (l * l * l) * bend


@njit(inline='always')
def mirror_upper(K, n):
    """K[i, j] = K[j, i] below the diagonal of the leading n x n block."""
    for i in range(n):
        for j in range(i):
            K[i, j] = K[j, i]


@njit(inline='always')
def cma_nonlinear_strain_element(e, EA, EI, l, Ka, Kb, N1, N2, w, Q, K, tangent, W):
    """Q (Eq. 41, 48-50) and K = dQ/de for one element; see forces.base for the signature."""
    nv = e.shape[0] // 2
    ng = w.shape[0]
    constant_bending(e, EI, l, Kb, Q, K, tangent)
    c = EA / l
    for g in range(ng):
        rx, ry = slope(e, N1, g, l)                        # r' = S' e (Eq. 39)
        eps = 0.5 * (rx * rx + ry * ry - 1.0)              # Eq. 40
        we = w[g] * eps
        for A in range(nv):
            Q[2 * A] += EA * we * N1[g, A] * rx
            Q[2 * A + 1] += EA * we * N1[g, A] * ry
        if tangent:                                        # symmetric: upper triangle here
            for A in range(nv):
                for B in range(A, nv):
                    nn = N1[g, A] * N1[g, B]
                    K[2 * A, 2 * B] += c * (we * nn + w[g] * nn * rx * rx)
                    K[2 * A, 2 * B + 1] += c * w[g] * nn * rx * ry
                    if B > A:
                        K[2 * A + 1, 2 * B] += c * w[g] * nn * ry * rx
                    K[2 * A + 1, 2 * B + 1] += c * (we * nn + w[g] * nn * ry * ry)
    if tangent:
        mirror_upper(K, 2 * nv)


@njit
def cma_nonlinear_strain_energy(e, EA, EI, l, Ka, Kb, N1, N2, w):
    """U = 1/2 int EA eps^2 dx + 1/2 e^T K_t e."""
    U = 0.0
    for g in range(w.shape[0]):
        rx, ry = slope(e, N1, g, l)
        eps = 0.5 * (rx * rx + ry * ry - 1.0)
        U += 0.5 * EA * l * w[g] * eps * eps
    return U + bending_energy(e, EI, l, Kb)


def quadrature_points(n_modes: int) -> int:
    """Gauss points for the nonlinear axial integrals: exact (degree 8) for k = 0, resolving the modes above."""
    return 5 if n_modes == 0 else 6 + 3 * n_modes


class CmaNonlinearStrain(ElasticForce):
    name = "cma_nonlinear_strain"
    description = "Continuum mechanics, Green-Lagrange axial strain by Gauss quadrature, curvature |r''| (Eq. 39-41, 47-49; Model D)"
    code = 3
    element_kernel = staticmethod(cma_nonlinear_strain_element)
    energy_kernel = staticmethod(cma_nonlinear_strain_energy)
    gauss_points = staticmethod(quadrature_points)
