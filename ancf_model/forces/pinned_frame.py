"""Pinned-frame elastic forces (Eq. 16-27): Model A with modes, Model E with k = 0.

The frame axis i runs through the two nodes (Eq. 18-19, i = (r_B - r_A)/d) and j = I~ i (Eq. 20-21).
With linear strain in this frame (Eq. 17, 22) the strain energy is

    U = 1/2 int_0^l EA (r' . i - 1)^2 + EI (r'' . j)^2 dx
      = 1/2 (EA/l) i^T E^T K_a E i - EA d + 1/2 EA l + 1/2 (EI/l^3) j^T E^T K_b E j,

where K_a and K_b are the scalar axial and bending integrals ([K_A K_C; K_C^T K_D] and
[K_B K_E; K_E^T K_F], Eq. 28-33), using int r'.i dx = (r_B - r_A).i = d. Its gradient is Eq. 24; the
tangent is its exact Hessian, including the derivatives of i and j with respect to the nodes.
"""
import numpy as np

from ..quadrature import gauss_legendre

from .base import ElasticForce, add_chord_block, add_chord_columns, chord

ROT = np.array([[0.0, -1.0], [1.0, 0.0]])  # I~ of Eq. 21


class PinnedFrame(ElasticForce):
    name = "pinned_frame"
    description = "Pinned frame through both nodes, linear strain in the frame (Eq. 16-27; Models A, E)"

    def __init__(self, element, youngs_modulus, area, second_moment):
        super().__init__(element, youngs_modulus, area, second_moment)
        self.a = self.EA / self.l
        self.b = self.EI / self.l**3
        self.Ka = self.matrices.axial_scalar
        self.Kb = self.matrices.bending_scalar

    def strain_energy(self, e):
        """U of Eq. 22. The axial part is integrated from the strain r'.i - 1 itself (Gauss points): the
        closed form above subtracts terms of size EA l and would lose the energy of small vibrations."""
        E = self._vectors(e)
        _, _, i = chord(E)
        j = i @ ROT.T
        xi, w = gauss_legendre(6 + 3 * self.element.n_modes)
        strain = np.einsum("ga,nak,nk->ng", self.element.scalar_shape(xi, 1), E, i) / self.l - 1.0
        Ej = np.einsum("nak,nk->na", E, j)                        # (E j): bending energy b (Ej)^T Kb (Ej)
        return 0.5 * self.EA * self.l * (strain**2 @ w) + 0.5 * self.b * np.einsum("na,ab,nb->n", Ej, self.Kb, Ej)

    def force_and_tangent(self, e, tangent=True):
        E = self._vectors(e)
        n = E.shape[0]
        a, b, nv = self.a, self.b, self.nv
        p = E[:, 2] - E[:, 0]
        d = np.hypot(p[:, 0], p[:, 1])
        i = p / d[:, None]
        j = np.stack([-i[:, 1], i[:, 0]], axis=1)
        KaEi = (E @ i[:, :, None])[:, :, 0] @ self.Ka            # Ka E i  (Ka symmetric)
        KbEj = (E @ j[:, :, None])[:, :, 0] @ self.Kb
        Et = E.transpose(0, 2, 1)
        # direct part (frame held fixed), then the gradient with respect to i (j = ROT i) and the chord p
        FE = a * KaEi[:, :, None] * i[:, None, :] + b * KbEj[:, :, None] * j[:, None, :]
        Fi = a * (Et @ KaEi[:, :, None])[:, :, 0] + b * (Et @ KbEj[:, :, None])[:, :, 0] @ ROT
        gi = np.einsum("nk,nk->n", Fi, i)
        gp = (Fi - gi[:, None] * i) / d[:, None] - self.EA * i
        Q = FE.copy()
        Q[:, 2] += gp
        Q[:, 0] -= gp
        Q = Q.reshape(n, 2 * nv)
        if not tangent:
            return Q, None
        KaE = np.einsum("ab,nbk->nak", self.Ka, E)
        KbE = np.einsum("ab,nbk->nak", self.Kb, E)
        Ga = Et @ KaE
        Gb = Et @ KbE
        eye = np.eye(2)
        P = eye - i[:, :, None] * i[:, None, :]
        ii = i[:, :, None] * i[:, None, :]
        jj = j[:, :, None] * j[:, None, :]
        # F_ee = a Ka (x) ii + b Kb (x) jj
        K = (a * self.Ka[None, :, None, :, None] * ii[:, None, :, None, :]
             + b * self.Kb[None, :, None, :, None] * jj[:, None, :, None, :]).reshape(n, 2 * nv, 2 * nv)
        # F_ei[(alpha, beta), gamma]
        Fei = a * (KaE[:, :, None, :] * i[:, None, :, None] + KaEi[:, :, None, None] * eye[None, None, :, :])
        Xb = KbE[:, :, None, :] * j[:, None, :, None] + KbEj[:, :, None, None] * eye[None, None, :, :]
        Fei = Fei + b * np.einsum("nabd,dg->nabg", Xb, ROT)
        Fei = Fei.reshape(n, 2 * nv, 2)
        W = np.einsum("nag,ngp->nap", Fei, P) / d[:, None, None]  # d(grad)/dp through i
        add_chord_columns(K, W)
        K[:, 4:6, :] += np.swapaxes(W, 1, 2)
        K[:, 0:2, :] -= np.swapaxes(W, 1, 2)
        Fii = a * Ga + b * np.einsum("dk,ndl,lm->nkm", ROT, Gb, ROT)
        Pd = P / d[:, None, None]
        second = -(Fi[:, :, None] * i[:, None, :] + i[:, :, None] * Fi[:, None, :]
                   + gi[:, None, None] * (eye[None] - 3.0 * ii)) / (d**2)[:, None, None]
        Hp = np.einsum("nkl,nlm,nmo->nko", Pd, Fii, Pd) + second - self.EA * Pd
        add_chord_block(K, Hp)
        return Q, K
