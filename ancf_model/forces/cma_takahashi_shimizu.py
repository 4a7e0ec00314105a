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
"""
import numpy as np

from ..quadrature import gauss_legendre
from .base import ElasticForce

J = np.array([[0.0, 1.0], [-1.0, 0.0]])  # c = r'^T J r'' = r'_x r''_y - r'_y r''_x


class CmaTakahashiShimizu(ElasticForce):
    name = "cma_takahashi_shimizu"
    description = "Continuum mechanics, stretch |r'| - 1 and exact curvature (r' x r'')/|r'|^3 (after ref. [5], approximate; Model C)"

    def __init__(self, element, youngs_modulus, area, second_moment):
        super().__init__(element, youngs_modulus, area, second_moment)
        xi, self.w = gauss_legendre(6 + 3 * element.n_modes)
        self.N1 = element.scalar_shape(xi, 1) / self.l               # d/dx
        self.N2 = element.scalar_shape(xi, 2) / self.l**2            # d2/dx2
        nv = self.nv
        N12 = self.N1[:, :, None] * self.N2[:, None, :]
        # d2c/de2 at each point does not depend on the state: (ng, 2nv, 2nv)
        self.d2c = (N12[:, :, None, :, None] * J[None, None, :, None, :]
                    + np.swapaxes(N12, 1, 2)[:, :, None, :, None] * J.T[None, None, :, None, :]
                    ).reshape(len(self.w), 2 * nv, 2 * nv)

    def _kinematics(self, E):
        r1 = np.einsum("ga,nak->ngk", self.N1, E)
        r2 = np.einsum("ga,nak->ngk", self.N2, E)
        s = np.sqrt(np.einsum("ngk,ngk->ng", r1, r1))
        c = np.einsum("ngk,kl,ngl->ng", r1, J, r2)
        return r1, r2, s, c

    def strain_energy(self, e):
        _, _, s, c = self._kinematics(self._vectors(e))
        kappa = c / s**3
        return 0.5 * self.l * (self.EA * (s - 1.0) ** 2 + self.EI * kappa**2) @ self.w

    def force_and_tangent(self, e, tangent=True):
        E = self._vectors(e)
        n, nv = E.shape[0], self.nv
        ng = self.w.size
        r1, r2, s, c = self._kinematics(E)
        t = r1 / s[:, :, None]
        kappa = c / s**3
        N1, N2 = self.N1, self.N2
        ds = (N1[None, :, :, None] * t[:, :, None, :]).reshape(n, ng, 2 * nv)
        dc = (N1[None, :, :, None] * (r2 @ J.T)[:, :, None, :]
              + N2[None, :, :, None] * (r1 @ J)[:, :, None, :]).reshape(n, ng, 2 * nv)
        dk = dc / s[:, :, None] ** 3 - 3.0 * (c / s**4)[:, :, None] * ds
        wl = self.l * self.w
        fa = self.EA * (s - 1.0) * wl
        fb = self.EI * kappa * wl
        Q = np.einsum("ng,ngi->ni", fa, ds) + np.einsum("ng,ngi->ni", fb, dk)
        if not tangent:
            return Q, None
        eye = np.eye(2)
        N11 = N1[:, :, None] * N1[:, None, :]
        # second derivatives at each point, (n, ng, 2nv, 2nv); d2c is the constant self.d2c
        proj = (eye[None, None] - t[:, :, :, None] * t[:, :, None, :]) / s[:, :, None, None]
        d2s = (N11[None, :, :, None, :, None] * proj[:, :, None, :, None, :]).reshape(n, ng, 2 * nv, 2 * nv)
        s3, s4, s5 = s**3, s**4, s**5
        outer = lambda x, y: x[:, :, :, None] * y[:, :, None, :]
        d2k_state = (-3.0 * (outer(dc, ds) + outer(ds, dc)) / s4[:, :, None, None]
                     + 12.0 * (c / s5)[:, :, None, None] * outer(ds, ds) - 3.0 * (c / s4)[:, :, None, None] * d2s)
        K = (self.EA * np.einsum("g,ngi,ngj->nij", wl, ds, ds)
             + np.einsum("ng,ngij->nij", fa, d2s)
             + self.EI * np.einsum("g,ngi,ngj->nij", wl, dk, dk)
             + np.einsum("ng,gij->nij", fb / s3, self.d2c)
             + np.einsum("ng,ngij->nij", fb, d2k_state))
        return Q, K
