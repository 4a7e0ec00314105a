"""Gauss-Legendre points and weights on the element interval xi in [0, 1], cached."""
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=None)
def gauss_legendre(n_points: int):
    """Return (xi, w) for an n-point Gauss rule on [0, 1]; exact for polynomials of degree 2n-1.

    The arrays are read-only so that the cache cannot be corrupted by a caller.
    """
    if n_points < 1:
        raise ValueError(f"n_points must be >= 1, got {n_points}")
    x, w = np.polynomial.legendre.leggauss(n_points)
    xi = 0.5 * (x + 1.0)
    w = 0.5 * w
    xi.setflags(write=False)
    w.setflags(write=False)
    return xi, w


#: Number of points used for the constant element integrals (mass, K_A..K_F). Modes up to k = 10
#: (lambda_10 ~ 33) are entire functions; 80 points integrate their products to round-off.
EXACT_POINTS = 80
