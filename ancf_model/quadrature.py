"""Gauss-Legendre points and weights on the element interval xi in [0, 1], cached.

The points are the roots of the Legendre polynomial P_n, found by Newton's method on its three-term
recurrence (k + 1) P_(k+1) = (2k + 1) x P_k - k P_(k-1), started from Tricomi's estimate
cos(pi (i + 3/4) / (n + 1/2)); the weights are 2 / ((1 - x^2) P_n'(x)^2). Plain arithmetic only
(``portable_math``): the same bits on every CPU, no eigenvalue solver.
"""
from functools import lru_cache

import numpy as np

from .portable_math import cos


def _legendre(n, x):
    """(P_n(x), P_n'(x)) from the recurrence."""
    p_prev, p = 1.0, x
    for k in range(2, n + 1):
        p_prev, p = p, ((2 * k - 1) * x * p - (k - 1) * p_prev) / k
    return p, n * (x * p - p_prev) / (x * x - 1.0)


def _root(n, i):
    """The i-th largest root of P_n (0 <= i < n // 2): Newton to round-off."""
    x = cos(3.141592653589793 * (i + 0.75) / (n + 0.5))
    previous = 2.0
    for _ in range(100):
        p, dp = _legendre(n, x)
        step = p / dp
        x -= step
        if abs(step) >= previous or step == 0.0:
            break
        previous = abs(step)
    return x


@lru_cache(maxsize=None)
def gauss_legendre(n_points: int):
    """Return (xi, w) for an n-point Gauss rule on [0, 1]; exact for polynomials of degree 2n-1.

    The arrays are read-only so that the cache cannot be corrupted by a caller.
    """
    if n_points < 1:
        raise ValueError(f"n_points must be >= 1, got {n_points}")
    n = int(n_points)
    x = np.zeros(n)
    for i in range(n // 2):
        r = _root(n, i)
        x[n - 1 - i], x[i] = r, -r
    w = np.empty(n)
    for i in range(n):
        dp = _legendre(n, x[i])[1]
        w[i] = 2.0 / ((1.0 - x[i] * x[i]) * dp * dp)
    xi = 0.5 * (x + 1.0)
    w = 0.5 * w
    xi.setflags(write=False)
    w.setflags(write=False)
    return xi, w


#: Number of points used for the constant element integrals (mass, K_A..K_F). Modes up to k = 10
#: (lambda_10 ~ 33) are entire functions; 80 points integrate their products to round-off.
EXACT_POINTS = 80
