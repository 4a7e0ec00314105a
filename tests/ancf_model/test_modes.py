import numpy as np
import pytest

from ancf_model.modes import MAX_MODES, mode_shapes, roots
from ancf_model.quadrature import gauss_legendre

KNOWN_ROOTS = [4.730040744862704, 7.853204624095838, 10.995607838001671]


def test_roots_solve_cos_cosh_equal_one_to_1e12():
    lam = roots(10)
    assert np.allclose(lam[:3], KNOWN_ROOTS, rtol=0, atol=1e-12)
    # residual of Eq. 13 scaled by cosh: cos(l) - 1/cosh(l)
    assert np.all(np.abs(np.cos(lam) - 1.0 / np.cosh(lam)) < 1e-14)
    assert np.all(np.diff(lam) > 3.0)  # one root per interval, none skipped


@pytest.mark.parametrize("k", range(1, MAX_MODES + 1))
def test_modes_orthonormal_and_clamped(k):
    xi, w = gauss_legendre(120)
    phi = mode_shapes(xi, k)
    gram = phi.T @ (w[:, None] * phi)
    assert np.abs(gram - np.eye(k)).max() < 1e-10
    ends = np.array([0.0, 1.0])
    assert np.abs(mode_shapes(ends, k)).max() < 1e-10
    assert np.abs(mode_shapes(ends, k, 1)).max() < 1e-9 * roots(k)[-1]


def test_stable_form_matches_printed_form_where_that_is_accurate():
    """Eq. 12 as printed, in extended precision-free double, is fine for small k: compare k = 1..3."""
    xi = np.linspace(0, 1, 41)
    lam = roots(3)
    printed = []
    for l in lam:
        raw = (np.sinh(l) - np.sin(l)) * (np.cosh(l * xi) - np.cos(l * xi)) - \
              (np.sinh(l * xi) - np.sin(l * xi)) * (np.cosh(l) - np.cos(l))
        printed.append(raw / (np.sinh(l) - np.sin(l)))
    assert np.allclose(mode_shapes(xi, 3), np.array(printed).T, atol=1e-9)


@pytest.mark.parametrize("derivative", [1, 2])
def test_mode_derivatives_match_finite_differences(derivative):
    xi = np.linspace(0.05, 0.95, 19)
    h = 1e-6
    fd = (mode_shapes(xi + h, 10, derivative - 1) - mode_shapes(xi - h, 10, derivative - 1)) / (2 * h)
    exact = mode_shapes(xi, 10, derivative)
    assert np.abs(fd - exact).max() < 1e-6 * np.abs(exact).max()


def test_modes_satisfy_beam_equation():
    """phi'''' = lambda^4 phi: check through the second derivative by finite differences."""
    xi = np.linspace(0.1, 0.9, 9)
    h = 1e-3
    lam = roots(4)
    d2 = lambda x: mode_shapes(x, 4, 2)
    d4 = (d2(xi + h) - 2 * d2(xi) + d2(xi - h)) / h**2
    assert np.allclose(d4, lam**4 * mode_shapes(xi, 4), rtol=1e-4, atol=1e-4 * lam[-1] ** 4)


@pytest.mark.parametrize("bad", [-1, 11, 2.5, "3"])
def test_bad_mode_count(bad):
    with pytest.raises(ValueError, match="n_modes"):
        mode_shapes([0.5], bad)
