"""Finite differences for the tests' Jacobian checks (imported by name: tests/conftest.py puts this directory
on sys.path)."""
import numpy as np


def central_difference(fun, x, h=1e-5):
    """Fourth-order central differences of fun (vector valued) at x, column j = d fun / d x_j.

    Truncation error O(h^4): at h = 1e-5 the tangents agree with the analytic ones to round-off, where
    second-order differences are truncation-limited for Model C's curvature."""
    cols = []
    for j in range(x.size):
        d = np.zeros_like(x)
        d[j] = h
        cols.append((-fun(x + 2 * d) + 8 * fun(x + d) - 8 * fun(x - d) + fun(x - 2 * d)) / (12 * h))
    return np.array(cols).T
