"""Constant element matrices: mass (Eq. 6-15) and the stiffness integrals K_A..K_F (Eq. 28-35).

Every matrix is the Kronecker product of a scalar (4 + k) x (4 + k) matrix with the 2 x 2 identity in
the library's node-wise coordinate order (see ``element``). The scalar matrices are

    mass_scalar    = int_0^1 n n^T d xi               (M = m [M_p M_pm; M_mp M_m], Eq. 7-11, m = rho A l)
    axial_scalar   = int_0^1 n' n'^T d xi             ([K_A K_C; K_C^T K_D], Eq. 28, 30, 31)
    bending_scalar = int_0^1 n'' n''^T d xi           ([K_B K_E; K_E^T K_F], Eq. 29, 32, 33)

integrated by an 80-point Gauss rule, which is exact for the polynomial part and accurate to round-off
for the modes (checked against 120 points in the tests). The sums run over the Gauss points in order, in
plain arithmetic (no BLAS, whose kernels and summation order differ by CPU): the same bits everywhere.
"""
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .element import BeamElement
from .quadrature import EXACT_POINTS, gauss_legendre


@dataclass(frozen=True)
class ElementMatrices:
    """The constant scalar matrices of one element geometry, computed once (read-only arrays)."""
    element: BeamElement
    mass_scalar: np.ndarray = field(init=False, repr=False)
    axial_scalar: np.ndarray = field(init=False, repr=False)
    bending_scalar: np.ndarray = field(init=False, repr=False)
    shape_integral: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        xi, w = gauss_legendre(EXACT_POINTS)
        n0, n1, n2 = (self.element.scalar_shape(xi, d) for d in (0, 1, 2))
        for name, a in (("mass_scalar", n0), ("axial_scalar", n1), ("bending_scalar", n2)):
            m = gauss_products(w, a)
            m.setflags(write=False)
            object.__setattr__(self, name, m)
        s = np.array([_ordered_sum(w.tolist(), column) for column in n0.T.tolist()])  # int_0^1 n d xi (loads)
        s.setflags(write=False)
        object.__setattr__(self, "shape_integral", s)

    def mass_matrix(self, density_area: float) -> np.ndarray:
        """Element mass matrix M = rho A l int S^T S d xi (Eq. 7), n_dof x n_dof, library order."""
        return density_area * self.element.length * np.kron(self.mass_scalar, np.eye(2))

    def paper_blocks(self) -> dict:
        """The paper's named blocks: M_p1 (Eq. 9), M_pm1 (Eq. 10), M_m1 (Eq. 15), K_A..K_F (Eq. 28-33)."""
        p, m = slice(0, 4), slice(4, None)
        return {
            "M_p1": self.mass_scalar[p, p], "M_pm1": self.mass_scalar[p, m], "M_m1": self.mass_scalar[m, m],
            "K_A": self.axial_scalar[p, p], "K_C": self.axial_scalar[p, m], "K_D": self.axial_scalar[m, m],
            "K_B": self.bending_scalar[p, p], "K_E": self.bending_scalar[p, m], "K_F": self.bending_scalar[m, m],
        }


def _ordered_sum(w, f):
    acc = 0.0
    for wg, fg in zip(w, f):
        acc += wg * fg
    return acc


def gauss_products(w, a):
    """int n_i n_j = sum_g w_g a[g, i] a[g, j] (a: the functions at the Gauss points, one row per point),
    summed over g in order; symmetric by construction."""
    columns = np.asarray(a, dtype=float).T.tolist()
    weights = [float(x) for x in w]
    n = len(columns)
    m = np.empty((n, n))
    for i in range(n):
        wa = [wg * ag for wg, ag in zip(weights, columns[i])]
        for j in range(i, n):
            m[i, j] = m[j, i] = _ordered_sum(wa, columns[j])
    return m


@lru_cache(maxsize=None)
def element_matrices(length: float, n_modes: int) -> ElementMatrices:
    """Cached ``ElementMatrices`` for an element of ``length`` with ``n_modes`` modes."""
    return ElementMatrices(BeamElement(float(length), int(n_modes)))
