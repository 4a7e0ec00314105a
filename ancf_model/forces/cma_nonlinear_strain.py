"""Continuum-mechanics elastic forces with the full Green-Lagrange axial strain: Model D.

Berzeri & Shabana's Model III: eps = 1/2 (r'^T r' - 1) (Eq. 39-40) is kept inside the integral of Eq. 41,

    Q_l = int_0^l EA eps S'^T S' e dx,

evaluated by Gauss quadrature without the constant-strain shortcut of Eq. 42; bending uses the curvature
|r''| of Eq. 47, so Q_t = (EI/l^3)[K_B K_E; K_E^T K_F] e (Eq. 48-50). The model is conservative:
U = 1/2 int EA eps^2 dx + 1/2 e^T K_t e.
"""
import numpy as np

from ..quadrature import gauss_legendre
from .base import ElasticForce, kron_i2


def quadrature_points(n_modes: int) -> int:
    """Gauss points for the nonlinear axial integrals: exact (degree 8) for k = 0, resolving the modes above."""
    return 5 if n_modes == 0 else 6 + 3 * n_modes


class CmaNonlinearStrain(ElasticForce):
    name = "cma_nonlinear_strain"
    description = "Continuum mechanics, Green-Lagrange axial strain by Gauss quadrature, curvature |r''| (Eq. 39-41, 47-49; Model D)"

    def __init__(self, element, youngs_modulus, area, second_moment):
        super().__init__(element, youngs_modulus, area, second_moment)
        xi, self.w = gauss_legendre(quadrature_points(element.n_modes))
        self.N1 = element.scalar_shape(xi, 1)                      # (ng, nv)
        self.Kt = (self.EI / self.l**3) * kron_i2(self.matrices.bending_scalar)
        self.NN = self.N1[:, :, None] * self.N1[:, None, :]        # (ng, nv, nv)

    def _strain(self, E):
        r1 = np.einsum("ga,nak->ngk", self.N1, E) / self.l         # r' at the Gauss points
        eps = 0.5 * (np.einsum("ngk,ngk->ng", r1, r1) - 1.0)
        return r1, eps

    def strain_energy(self, e):
        e = np.asarray(e, dtype=float)
        _, eps = self._strain(self._vectors(e))
        return 0.5 * self.EA * self.l * (eps**2 @ self.w) + 0.5 * np.einsum("ni,ij,nj->n", e, self.Kt, e)

    def force_and_tangent(self, e, tangent=True):
        e = np.asarray(e, dtype=float)
        E = self._vectors(e)
        n = E.shape[0]
        r1, eps = self._strain(E)
        we = self.w * eps                                           # (n, ng)
        V = self.N1[None, :, :, None] * r1[:, :, None, :]           # d eps/d e * l, (n, ng, nv, 2)
        Q = self.EA * np.einsum("ng,ngak->nak", we, V).reshape(n, -1) + e @ self.Kt.T
        if not tangent:
            return Q, None
        Vf = V.reshape(n, V.shape[1], -1)
        K = (self.EA / self.l) * (kron_i2(np.einsum("ng,gab->nab", we, self.NN))
                                  + np.einsum("g,ngi,ngj->nij", self.w, Vf, Vf)) + self.Kt[None]
        return Q, K
