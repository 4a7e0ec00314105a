"""Continuum-mechanics elastic forces with the average axial strain (Eq. 42-51): Model B.

This is Berzeri & Shabana's Model I with the CMS modes: the Green-Lagrange strain of Eq. 41 is replaced
by the element's average strain eps = (d - l)/l (Eq. 43), d the chord length (Eq. 19), so that

    Q_l = (EA/l) eps [K_A K_C; K_C^T K_D] e            (Eq. 44-45)
    Q_t = (EI/l^3) [K_B K_E; K_E^T K_F] e              (Eq. 49-50, curvature |r''| of Eq. 47)

Q_l is not the gradient of a potential (the tangent is not symmetric); ``strain_energy`` returns
1/2 EA l eps^2 + 1/2 e^T K_t e, the energy the model approximates, and ``conservative`` is False.
"""
import numpy as np

from .base import ElasticForce, add_chord_columns, chord, kron_i2


class CmaAverageStrain(ElasticForce):
    name = "cma_average_strain"
    description = "Continuum mechanics, average axial strain (d - l)/l, curvature |r''| (Eq. 42-51; Model B)"
    conservative = False

    def __init__(self, element, youngs_modulus, area, second_moment):
        super().__init__(element, youngs_modulus, area, second_moment)
        self.Ka = self.matrices.axial_scalar
        self.Kt = (self.EI / self.l**3) * kron_i2(self.matrices.bending_scalar)
        self.Ka_full = kron_i2(self.Ka)
        self._stacked = np.hstack([self.Ka_full, self.Kt])  # one mat-mul gives (Ka (x) I) e and K_t e

    def strain_energy(self, e):
        E = self._vectors(e)
        _, d, _ = chord(E)
        eps = (d - self.l) / self.l
        e = np.asarray(e)
        return 0.5 * self.EA * self.l * eps**2 + 0.5 * np.einsum("ni,ij,nj->n", e, self.Kt, e)

    def force_and_tangent(self, e, tangent=True):
        nd = self.ndof
        p = e[:, 4:6] - e[:, 0:2]
        d = np.hypot(p[:, 0], p[:, 1])
        eps = (d - self.l) / self.l
        a = self.EA / self.l
        both = e @ self._stacked             # [(Ka (x) I) e, K_t e] (both matrices symmetric)
        KaE = both[:, :nd]
        Q = (a * eps)[:, None] * KaE + both[:, nd:]
        if not tangent:
            return Q, None
        K = a * eps[:, None, None] * self.Ka_full[None] + self.Kt[None]
        # d eps / d p = i / l
        i = p / d[:, None]
        add_chord_columns(K, (a / self.l) * KaE[:, :, None] * i[:, None, :])
        return Q, K
