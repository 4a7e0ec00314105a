"""The model's numbers without CPU-dependent kernels: exp, sin, cos from plain arithmetic (within one unit in
the last place of the platform's libm, itself within one of the true value), and a Gauss rule found by
Newton's method that is exact up to degree 2n - 1."""
import math
import random

import numpy as np
import pytest

from ancf_model import portable_math as pm
from ancf_model.modes import ROOTS
from ancf_model.quadrature import gauss_legendre


def _ulps(a, b):
    return 0.0 if a == b else abs(a - b) / math.ulp(max(abs(a), abs(b)))


@pytest.mark.parametrize("name,low,high", [("exp", -745.0, 709.7), ("exp", -1.0, 1.0), ("sin", -40.0, 40.0),
                                           ("cos", -40.0, 40.0), ("sin", -1e5, 1e5), ("cos", -0.8, 0.8)])
def test_elementary_functions_within_one_ulp_of_libm(name, low, high):
    rng = random.Random(hash((name, low)) & 0xFFFF)
    ours, libm = getattr(pm, name), getattr(math, name)
    worst = max(_ulps(ours(x), libm(x)) for x in (rng.uniform(low, high) for _ in range(20000)))
    assert worst <= 1.0, worst


def test_elementary_functions_at_special_points():
    assert pm.exp(0.0) == 1.0 and pm.exp(-1000.0) == 0.0 and pm.exp(710.0) == math.inf
    assert math.isnan(pm.exp(math.nan))
    assert pm.sin(0.0) == 0.0 and pm.cos(0.0) == 1.0
    for k in range(-8, 9):                  # multiples of pi/2: the reduction keeps the tiny remainder
        x = k * math.pi / 2
        assert abs(pm.sin(x) - math.sin(x)) <= 1e-16 * max(1, abs(k)) and abs(pm.cos(x) - math.cos(x)) <= 1e-16
    with pytest.raises(ValueError, match="portable sin/cos"):
        pm.sin(1e7)


@pytest.mark.parametrize("n", [1, 2, 3, 6, 9, 15, 36, 80])
def test_gauss_rule_is_exact_to_degree_2n_minus_1_and_not_beyond(n):
    xi, w = gauss_legendre(n)
    assert np.all(np.diff(xi) > 0) and 0 < xi[0] and xi[-1] < 1 and np.all(w > 0)
    for k in range(2 * n):
        assert abs(math.fsum(w * xi ** k) - 1.0 / (k + 1)) < 4e-16, k
    if n <= 9:      # degree 2n: the rule's error (n!)^4 / ((2n + 1) ((2n)!)^2), below the exact integral
        exact = 0.5 ** (2 * n) / (2 * n + 1)
        error = math.factorial(n) ** 4 / ((2 * n + 1) * math.factorial(2 * n) ** 2)
        assert abs((exact - math.fsum(w * (xi - 0.5) ** (2 * n))) / error - 1.0) < 1e-6
    assert np.array_equal(w, w[::-1])       # symmetric weights (the points are mirrored before mapping)


def test_tabulated_roots_bracket_the_root_of_eq_13():
    """Each tabulated lambda is the double nearest to a root of cos(l) cosh(l) = 1: f = cos(l) - 1/cosh(l)
    is below the rounding of its neighbours' values' difference."""
    for lam in ROOTS:
        f = lambda x: math.cos(x) - 1.0 / math.cosh(x)
        below, above = math.nextafter(lam, 0.0), math.nextafter(lam, math.inf)
        slope = abs(f(above) - f(below)) / 2
        assert abs(f(lam)) <= slope + 4e-17, lam
