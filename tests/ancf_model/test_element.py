"""Property tests over every element (k = 0..10), in the style of scikit-fem's element tests."""
import numpy as np
import pytest

from ancf_model.element import BeamElement, paper_order

ELEMENTS = [BeamElement(0.8, k) for k in range(0, 11)]


@pytest.mark.parametrize("el", ELEMENTS, ids=lambda e: f"k{e.n_modes}")
def test_partition_of_unity_and_rigid_motion(el):
    xi = np.linspace(0, 1, 13)
    n = el.scalar_shape(xi)
    assert np.allclose(n[:, 0] + n[:, 2], 1.0)
    # a straight element at any pose reproduces r = r_A + x t exactly
    e = el.reference_coordinates((0.3, -0.2), 0.7)
    t = np.array([np.cos(0.7), np.sin(0.7)])
    assert np.allclose(el.position(e, xi), np.array([0.3, -0.2]) + np.outer(xi * el.length, t), atol=1e-14)
    assert np.allclose(el.gradient(e, xi), t, atol=1e-13)


@pytest.mark.parametrize("el", ELEMENTS, ids=lambda e: f"k{e.n_modes}")
@pytest.mark.parametrize("derivative", [1, 2])
def test_shape_derivatives_match_finite_differences(el, derivative):
    xi = np.linspace(0.05, 0.95, 10)
    h = 1e-6
    fd = (el.scalar_shape(xi + h, derivative - 1) - el.scalar_shape(xi - h, derivative - 1)) / (2 * h)
    exact = el.scalar_shape(xi, derivative)
    assert np.abs(fd - exact).max() < 1e-6 * max(1.0, np.abs(exact).max())


@pytest.mark.parametrize("el", ELEMENTS, ids=lambda e: f"k{e.n_modes}")
def test_nodal_interpolation(el):
    """The node coordinates are the position and slope at the ends; modes vanish there (C1 continuity)."""
    e = np.random.default_rng(el.n_modes).normal(size=el.n_dof)
    for xi, pos, slope in ((0.0, e[0:2], e[2:4]), (1.0, e[4:6], e[6:8])):
        assert np.allclose(el.position(e, [xi])[0], pos, atol=1e-12)
        assert np.allclose(el.gradient(e, [xi])[0], slope, atol=1e-9)


def test_paper_order_is_eq3():
    k = 2
    lib = np.array(["e1", "e2", "e3", "e4", "e5", "e6", "e7", "e8", "zX1", "zY1", "zX2", "zY2"])
    assert list(lib[paper_order(k)]) == ["e1", "e3", "e5", "e7", "e2", "e4", "e6", "e8", "zX1", "zX2", "zY1", "zY2"]
    el = BeamElement(1.3, k)
    S = el.shape_matrix(0.37)
    # Eq. 2 row 1 in paper order: [N1, l N2, N3, l N4, 0, 0, 0, 0, phi, 0]
    n = el.scalar_shape([0.37])[0]
    row_x = S[0, paper_order(k)]
    assert np.allclose(row_x, np.concatenate([n[:4], np.zeros(4), n[4:], np.zeros(k)]))


@pytest.mark.parametrize("kwargs,name", [(dict(length=0.0), "length"), (dict(length=-1.0), "length"),
                                         (dict(length=1.0, n_modes=11), "n_modes"),
                                         (dict(length=float("nan")), "length")])
def test_bad_element(kwargs, name):
    with pytest.raises(ValueError, match=name):
        BeamElement(**kwargs)
