"""The elastic-force contract shared by every formulation.

A formulation is built once per body from the element geometry and the section data, and then
evaluated for a batch of elements at a time:

    force(e)              -> Q, shape (n_el, n_dof): the elastic forces Q_k = dU/de (Eq. 23)
    force_and_tangent(e)  -> (Q, K), K = dQ/de, shape (n_el, n_dof, n_dof)
    strain_energy(e)      -> U, shape (n_el,), where the formulation derives from a potential

``e`` has shape (n_el, n_dof) in the library's node-wise order (``ancf_model.element``). Every
formulation vanishes for a straight element in any rigid translation and rotation, and its tangent is
the exact derivative of its force (checked against finite differences for every formulation in the
tests). Class attributes ``name`` and ``description`` identify it; ``conservative`` says whether
``strain_energy`` is the potential of ``force``.
"""
import numpy as np

from ..element import BeamElement, _check_positive
from ..mass import element_matrices


class ElasticForce:
    name = "base"
    description = ""
    conservative = True

    def __init__(self, element: BeamElement, youngs_modulus: float, area: float, second_moment: float):
        _check_positive("youngs_modulus", youngs_modulus)
        _check_positive("area", area)
        _check_positive("second_moment", second_moment)
        self.element = element
        self.matrices = element_matrices(element.length, element.n_modes)
        self.EA = youngs_modulus * area
        self.EI = youngs_modulus * second_moment
        self.l = element.length
        self.nv = element.n_vectors
        self.ndof = element.n_dof

    def _vectors(self, e):
        e = np.asarray(e, dtype=float)
        return e.reshape(e.shape[0], self.nv, 2)

    def force(self, e):
        return self.force_and_tangent(e)[0]

    def force_and_tangent(self, e):  # pragma: no cover - contract
        raise NotImplementedError

    def strain_energy(self, e):  # pragma: no cover - contract
        raise NotImplementedError


def chord(E):
    """Chord p = r_B - r_A (Eq. 19), its length d and unit vector i, for E of shape (n_el, nv, 2)."""
    p = E[:, 2] - E[:, 0]
    d = np.sqrt(np.einsum("ni,ni->n", p, p))
    return p, d, p / d[:, None]


def add_chord_columns(K, W):
    """K += W C, with C = d p / d e selecting +r_B - r_A; W shape (n_el, n_dof, 2)."""
    K[:, :, 4:6] += W
    K[:, :, 0:2] -= W


def add_chord_block(K, Hp):
    """K += C^T Hp C for a (n_el, 2, 2) block Hp acting on the chord p = r_B - r_A."""
    K[:, 4:6, 4:6] += Hp
    K[:, 0:2, 0:2] += Hp
    K[:, 0:2, 4:6] -= Hp
    K[:, 4:6, 0:2] -= Hp


def kron_i2(S):
    """(n_el, nv, nv) or (nv, nv) scalar blocks -> the same Kronecker-expanded with I2 (n_dof, n_dof)."""
    eye = np.eye(2)
    if S.ndim == 2:
        return np.kron(S, eye)
    n, nv, _ = S.shape
    return (S[:, :, None, :, None] * eye[None, None, :, None, :]).reshape(n, 2 * nv, 2 * nv)
