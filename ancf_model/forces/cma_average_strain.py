"""Continuum-mechanics elastic forces with the average axial strain (Eq. 42-51): Model B.

This is Berzeri & Shabana's Model I with the CMS modes: the Green-Lagrange strain of Eq. 41 is replaced
by the element's average strain eps = (d - l)/l (Eq. 43), d the chord length (Eq. 19), so that

    Q_l = (EA/l) eps [K_A K_C; K_C^T K_D] e            (Eq. 44-45)
    Q_t = (EI/l^3) [K_B K_E; K_E^T K_F] e              (Eq. 49-50, curvature |r''| of Eq. 47)

Q_l is not the gradient of a potential (the tangent is not symmetric); ``strain_energy`` returns
1/2 EA l eps^2 + 1/2 e^T K_t e, the energy the model approximates, and ``conservative`` is False.
"""
import numpy as np

from ..compiled.jit import njit
from .base import ElasticForce
from .cma_nonlinear_strain import bending_energy


@njit(inline='always')
def cma_average_strain_element(e, EA, EI, l, Ka, Kb, N1, N2, w, Q, K, tangent, W):
    """Q (Eq. 44-45, 49-50) and K = dQ/de for one element; see forces.base for the signature."""
    nv = e.shape[0] // 2
    px, py = e[4] - e[0], e[5] - e[1]
    d = np.sqrt(px * px + py * py)
    eps = (d - l) / l                                  # Eq. 43
    a = EA / l
    b = EI / (l * l * l)
    KaE = W[0:2 * nv]                                  # (K_a (x) I) e
    for A in range(nv):
        sa0 = 0.0
        sa1 = 0.0
        sb0 = 0.0
        sb1 = 0.0
        for B in range(nv):
            sa0 += Ka[A, B] * e[2 * B]
            sa1 += Ka[A, B] * e[2 * B + 1]
            sb0 += Kb[A, B] * e[2 * B]
            sb1 += Kb[A, B] * e[2 * B + 1]
        KaE[2 * A] = sa0
        KaE[2 * A + 1] = sa1
        Q[2 * A] = a * eps * sa0 + b * sb0
        Q[2 * A + 1] = a * eps * sa1 + b * sb1
    if not tangent:
        return
    for A in range(nv):
        for B in range(nv):
            kab = a * eps * Ka[A, B] + b * Kb[A, B]
            K[2 * A, 2 * B] = kab
            K[2 * A, 2 * B + 1] = 0.0
            K[2 * A + 1, 2 * B] = 0.0
            K[2 * A + 1, 2 * B + 1] = kab
    # d eps / d e = (i/l) on r_B, -(i/l) on r_A
    cx, cy = a / l * px / d, a / l * py / d
    for r in range(2 * nv):
        K[r, 4] += KaE[r] * cx
        K[r, 5] += KaE[r] * cy
        K[r, 0] -= KaE[r] * cx
        K[r, 1] -= KaE[r] * cy


@njit
def cma_average_strain_energy(e, EA, EI, l, Ka, Kb, N1, N2, w):
    """1/2 EA l eps^2 + 1/2 e^T K_t e (the energy Model B approximates)."""
    px, py = e[4] - e[0], e[5] - e[1]
    eps = (np.sqrt(px * px + py * py) - l) / l
    return 0.5 * EA * l * eps * eps + bending_energy(e, EI, l, Kb)


class CmaAverageStrain(ElasticForce):
    name = "cma_average_strain"
    description = "Continuum mechanics, average axial strain (d - l)/l, curvature |r''| (Eq. 42-51; Model B)"
    conservative = False
    code = 1
    element_kernel = staticmethod(cma_average_strain_element)
    energy_kernel = staticmethod(cma_average_strain_energy)
