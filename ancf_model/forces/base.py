"""The elastic-force contract shared by every formulation.

A formulation is mostly data: the element's constant scalar matrices and its Gauss-point shape
derivatives, built once per body from the element geometry and the section. Its physics is one compiled
element kernel, in the formulation's own file, with one signature for all of them:

    kernel(e, EA, EI, l, Ka, Kb, N1, N2, w, Q, K, tangent, W)

``e`` (n_dof = 8 + 2k,) are the element coordinates in the library's node-wise order (``ancf_model.element``);
``Ka = int n' n'^T``, ``Kb = int n'' n''^T`` the scalar (4 + k) x (4 + k) axial and bending integrals
(Eq. 28-33); ``N1``, ``N2`` (n_gauss, 4 + k) the xi-derivatives dn/dxi, d2n/dxi2 at the Gauss points of
weights ``w`` on [0, 1]. The kernel writes the elastic forces Q = dU/de (Eq. 23) into ``Q`` and, if
``tangent``, K = dQ/de into ``K`` (n_dof, n_dof); ``W`` is scratch space (``scratch_size``). The sizes
come from ``e`` and ``w``: the matrices may be larger (padded), only their leading blocks are read. An energy
kernel with the same data returns U. A formulation class names its two kernels (``element_kernel``,
``energy_kernel``); the same kernels serve the batch methods below, and ``forces.element_force`` /
``element_energy`` dispatch to them in the system assembly and the compiled time step: there is no second
copy of any formula.

Batch methods of a formulation object (``e`` of shape (n_el, n_dof)):

    force(e)              -> Q, shape (n_el, n_dof)
    force_and_tangent(e)  -> (Q, K), K shape (n_el, n_dof, n_dof)
    strain_energy(e)      -> U, shape (n_el,), where the formulation derives from a potential

Every formulation vanishes for a straight element in any rigid translation and rotation, and its tangent
is the exact derivative of its force (checked against finite differences for every formulation in the
tests). Class attributes ``name``, ``description`` and ``code`` (the kernel's number) identify it;
``conservative`` says whether ``strain_energy`` is the potential of ``force``.
"""
import numpy as np

from ..element import BeamElement, _check_positive
from ..mass import element_matrices
from ..quadrature import gauss_legendre


def scratch_size(n_vectors: int) -> int:
    """Length of the scratch array ``W`` that any element kernel with 4 + k = n_vectors needs."""
    nd = 2 * n_vectors
    return 8 * nd + 16


class ElasticForce:
    name = "base"
    description = ""
    conservative = True
    code = -1
    #: the formulation's compiled kernels (its module's; see the module docstring)
    element_kernel = None
    energy_kernel = None

    def __init__(self, element: BeamElement, youngs_modulus: float, area: float, second_moment: float):
        _check_positive("youngs_modulus", youngs_modulus)
        _check_positive("area", area)
        _check_positive("second_moment", second_moment)
        self.element = element
        self.matrices = element_matrices(element.length, element.n_modes)
        self.EA = float(youngs_modulus * area)
        self.EI = float(youngs_modulus * second_moment)
        self.l = float(element.length)
        self.nv = element.n_vectors
        self.ndof = element.n_dof
        # writable C-contiguous copies: the kernels are compiled for exactly this array type
        self.Ka = np.array(self.matrices.axial_scalar, order="C")
        self.Kb = np.array(self.matrices.bending_scalar, order="C")
        xi, w = gauss_legendre(self.gauss_points(element.n_modes))
        self.w = np.array(w, order="C")
        self.N1 = np.array(element.scalar_shape(xi, 1), order="C")
        self.N2 = np.array(element.scalar_shape(xi, 2), order="C")

    @staticmethod
    def gauss_points(n_modes: int) -> int:
        """Gauss points of the element integrals that are not precomputed (resolving the modes)."""
        return 6 + 3 * n_modes

    def _batch(self, e):
        e = np.ascontiguousarray(e, dtype=float)
        if e.ndim != 2 or e.shape[1] != self.ndof:
            raise ValueError(f"e must have shape (n_elements, {self.ndof}), got {e.shape}")
        return e

    def force_and_tangent(self, e, tangent=True):
        e = self._batch(e)
        Q = np.empty(e.shape)
        K = np.empty((e.shape[0], self.ndof, self.ndof)) if tangent else np.empty((1, 1, 1))
        W = np.empty(scratch_size(self.nv))
        for n in range(e.shape[0]):
            self.element_kernel(e[n], self.EA, self.EI, self.l, self.Ka, self.Kb, self.N1, self.N2, self.w, Q[n],
                                K[n] if tangent else K[0], bool(tangent), W)
        return Q, (K if tangent else None)

    def force(self, e):
        return self.force_and_tangent(e, tangent=False)[0]

    def strain_energy(self, e):
        e = self._batch(e)
        return np.array([self.energy_kernel(x, self.EA, self.EI, self.l, self.Ka, self.Kb, self.N1, self.N2, self.w)
                         for x in e], dtype=float)
