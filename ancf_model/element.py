"""The planar CMS-ANCF beam element: shape functions (Eq. 2, 4, 5) and coordinate order (Eq. 3).

The position of a point is r(xi) = S(xi) e (Eq. 1). Because both global directions use the same scalar
functions (Eq. 2), the element is stored as data: a row of ``4 + k`` scalar functions

    n(xi) = [N1, l N2, N3, l N4, phi_1 .. phi_k],
    N1 = 1 - 3 xi^2 + 2 xi^3,  N2 = xi - 2 xi^2 + xi^3,  N3 = 3 xi^2 - 2 xi^3,  N4 = xi^3 - xi^2,

and r(xi) = sum_a n_a(xi) E_a, where E (shape (4 + k, 2)) stacks the node vectors
r_A, r'_A, r_B, r'_B and the mode coordinate pairs (zeta_X, zeta_Y).

Library coordinate order (node-wise, x before y), per element:
    e = [e1 e2 e3 e4 e5 e6 e7 e8 zetaX_1 zetaY_1 ... zetaX_k zetaY_k]
i.e. position A, slope A, position B, slope B, then the modes.  The paper's order (Eq. 3) is
    [e1 e3 e5 e7 e2 e4 e6 e8 zetaX_1..zetaX_k zetaY_1..zetaY_k];
``paper_order(k)`` gives the permutation: ``e_paper = e_library[paper_order(k)]``.
"""
from dataclasses import dataclass, field

import numpy as np

from .modes import check_mode_count, mode_shapes
from .portable_math import cos, sin


def _check_positive(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not np.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")


def paper_order(n_modes: int) -> np.ndarray:
    """Index array p with e_paper = e_library[p] (Eq. 3 order from the library's node-wise order)."""
    x_part = [0, 2, 4, 6] + [8 + 2 * m for m in range(n_modes)]
    y_part = [1, 3, 5, 7] + [9 + 2 * m for m in range(n_modes)]
    return np.array(x_part[:4] + y_part[:4] + x_part[4:] + y_part[4:], dtype=int)


@dataclass(frozen=True)
class BeamElement:
    """One planar ANCF element of length ``length`` with ``n_modes`` clamped-clamped modes per direction.

    ``n_modes = 0`` is the conventional cubic ANCF element (8 coordinates); in general it has 8 + 2k.
    """
    length: float
    n_modes: int = 0
    n_vectors: int = field(init=False)
    n_dof: int = field(init=False)

    def __post_init__(self):
        _check_positive("length", self.length)
        check_mode_count(self.n_modes)
        object.__setattr__(self, "n_vectors", 4 + int(self.n_modes))
        object.__setattr__(self, "n_dof", 8 + 2 * int(self.n_modes))

    def scalar_shape(self, xi, derivative: int = 0) -> np.ndarray:
        """d^m n / d xi^m at the points ``xi``, shape (len(xi), 4 + k) (m = 0, 1, 2; Eq. 2, 4)."""
        xi = np.atleast_1d(np.asarray(xi, dtype=float))
        l = self.length
        xi2 = xi * xi
        xi3 = xi2 * xi                # products, not numpy's power (whose kernels differ by CPU)
        if derivative == 0:
            poly = [1 - 3 * xi2 + 2 * xi3, l * (xi - 2 * xi2 + xi3), 3 * xi2 - 2 * xi3, l * (xi3 - xi2)]
        elif derivative == 1:
            poly = [-6 * xi + 6 * xi2, l * (1 - 4 * xi + 3 * xi2), 6 * xi - 6 * xi2, l * (3 * xi2 - 2 * xi)]
        elif derivative == 2:
            poly = [-6 + 12 * xi, l * (-4 + 6 * xi), 6 - 12 * xi, l * (6 * xi - 2)]
        else:
            raise ValueError(f"derivative must be 0, 1 or 2, got {derivative!r}")
        return np.column_stack(poly + [mode_shapes(xi, self.n_modes, derivative)])

    def shape_matrix(self, xi: float, derivative: int = 0) -> np.ndarray:
        """The 2 x n_dof matrix S (Eq. 2, 5) in the library order, or its xi-derivative."""
        n = self.scalar_shape([xi], derivative)[0]
        return np.kron(n, np.eye(2))

    def reference_coordinates(self, origin=(0.0, 0.0), angle: float = 0.0) -> np.ndarray:
        """Coordinates of the straight, unstrained element starting at ``origin`` at ``angle``."""
        t = np.array([cos(angle), sin(angle)])
        a = np.asarray(origin, dtype=float)
        e = np.zeros(self.n_dof)
        e[0:2], e[2:4], e[4:6], e[6:8] = a, t, a + self.length * t, t
        return e

    def position(self, e, xi) -> np.ndarray:
        """r(xi) = S(xi) e (Eq. 1) for element coordinates ``e`` (n_dof,) at points xi: shape (len(xi), 2)."""
        return self.scalar_shape(xi) @ np.asarray(e).reshape(self.n_vectors, 2)

    def gradient(self, e, xi) -> np.ndarray:
        """dr/dx = (1/l) dr/dxi at points xi: shape (len(xi), 2)."""
        return self.scalar_shape(xi, 1) @ np.asarray(e).reshape(self.n_vectors, 2) / self.length
