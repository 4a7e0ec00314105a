import numpy as np
import pytest

from ancf_model.element import BeamElement
from ancf_model.mass import element_matrices
from ancf_model.quadrature import gauss_legendre


def eq9(l):
    return np.array([[13 / 35, 11 * l / 210, 9 / 70, -13 * l / 420],
                     [11 * l / 210, l**2 / 105, 13 * l / 420, -l**2 / 140],
                     [9 / 70, 13 * l / 420, 13 / 35, -11 * l / 210],
                     [-13 * l / 420, -l**2 / 140, -11 * l / 210, l**2 / 105]])


def eq34(l):
    return np.array([[6 / 5, l / 10, -6 / 5, l / 10], [l / 10, 2 * l**2 / 15, -l / 10, -l**2 / 30],
                     [-6 / 5, -l / 10, 6 / 5, -l / 10], [l / 10, -l**2 / 30, -l / 10, 2 * l**2 / 15]])


def eq35(l):
    return np.array([[12, 6 * l, -12, 6 * l], [6 * l, 4 * l**2, -6 * l, 2 * l**2],
                     [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l**2, -6 * l, 4 * l**2]])


@pytest.mark.parametrize("l", [0.3, 1.0, 2.4])
@pytest.mark.parametrize("k", [0, 1, 3, 10])
def test_blocks_equal_eq9_eq15_eq34_eq35(l, k):
    b = element_matrices(l, k).paper_blocks()
    # the printed Eq. 9 has +l^2/140 at (2,4); the exact integral of the cubic Hermite functions is -l^2/140
    assert np.allclose(b["M_p1"], eq9(l), atol=1e-14)
    assert np.allclose(b["M_m1"], np.eye(k), atol=1e-12)      # Eq. 15
    assert np.allclose(b["K_A"], eq34(l), atol=1e-13)
    assert np.allclose(b["K_B"], eq35(l), atol=1e-12)


def test_coupling_integrals_converged_to_1e13():
    """M_pm and K_C..K_F by the 80-point rule equal a 160-point rule to 1e-13 (relative)."""
    el = BeamElement(1.7, 10)
    ref = element_matrices(1.7, 10)
    xi, w = gauss_legendre(160)
    for d, name in ((0, "mass_scalar"), (1, "axial_scalar"), (2, "bending_scalar")):
        n = el.scalar_shape(xi, d)
        fine = n.T @ (w[:, None] * n)
        scale = np.abs(fine).max()
        assert np.abs(getattr(ref, name) - fine).max() < 1e-13 * scale


def test_bending_coupling_vanishes_and_KF_is_lambda4():
    """phi'''' = lambda^4 phi and phi = phi' = 0 at the ends: int S_p'' phi'' = 0 and K_F = diag(lambda^4)."""
    from ancf_model.modes import roots
    b = element_matrices(1.0, 5).paper_blocks()
    assert np.abs(b["K_E"]).max() < 1e-9
    assert np.allclose(np.diag(b["K_F"]), roots(5) ** 4, rtol=1e-11)


@pytest.mark.parametrize("k", [0, 2, 6])
def test_mass_matrix_spd_and_total_mass(k):
    l, rhoA = 0.9, 2.2
    M = element_matrices(l, k).mass_matrix(rhoA)
    assert np.allclose(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 0
    # a rigid translation u: kinetic energy 1/2 m |u|^2 -> u^T M u = rho A l |u|^2
    u = np.zeros(M.shape[0])
    u[[0, 4]] = 1.0  # x of both nodes, slopes and modes zero
    assert np.isclose(u @ M @ u, rhoA * l)
