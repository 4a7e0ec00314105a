"""Every elastic-force formulation, k in {0, 1, 3}: rigid-body invariance and an exact tangent."""
import numpy as np
import pytest

from finite_differences import central_difference
from ancf_model.element import BeamElement
from ancf_model.forces import FORMULATIONS

CASES = [(name, k) for name in FORMULATIONS for k in (0, 1, 3)]


def make(name, k, length=0.7):
    return FORMULATIONS[name](BeamElement(length, k), 2.0e9, 1.0e-3, 3.0e-8)


def deformed(el, seed, amplitude=0.05):
    rng = np.random.default_rng(seed)
    e = el.reference_coordinates((0.3, -1.2), rng.uniform(0, 2 * np.pi))
    return (e + amplitude * rng.normal(size=e.size))[None]


@pytest.mark.parametrize("name,k", CASES)
def test_rigid_motion_gives_zero_force(name, k):
    f = make(name, k)
    rng = np.random.default_rng(1)
    for _ in range(5):
        e = f.element.reference_coordinates(rng.normal(size=2) * 10, rng.uniform(-10, 10))[None]
        Q = f.force(e)
        # relative to the force of a 1 % stretch, the natural scale of this element
        scale = f.EA * 0.01
        assert np.abs(Q).max() < 1e-10 * scale


@pytest.mark.parametrize("name,k", CASES)
def test_tangent_matches_central_differences(name, k):
    """The analytic tangent is the derivative of the force: to 3e-10 of max |K| (measured <= 2.8e-11;
    with EA l^2/EI ~ 3e4 here, a 1e-7 relative error in the bending part would fail)."""
    f = make(name, k)
    for seed in (2, 3):
        e = deformed(f.element, seed)
        Q, K = f.force_and_tangent(e)
        K_fd = central_difference(lambda x: f.force(x[None])[0], e[0])
        assert np.abs(K_fd - K[0]).max() < 3e-10 * np.abs(K[0]).max()


@pytest.mark.parametrize("name,k", [c for c in CASES if FORMULATIONS[c[0]].conservative])
def test_force_is_gradient_of_strain_energy(name, k):
    """Q = dU/de to 1e-8 of max |Q| (measured <= 1.5e-9: Model A's energy is integrated by Gauss points
    while its force uses the exact element integrals)."""
    f = make(name, k)
    e = deformed(f.element, 4)
    Q = f.force(e)[0]
    g = central_difference(lambda x: f.strain_energy(x[None]), e[0])[0]
    assert np.abs(g - Q).max() < 1e-8 * np.abs(Q).max()
    _, K = f.force_and_tangent(e)
    assert np.allclose(K[0], K[0].T, atol=1e-9 * np.abs(K[0]).max())


@pytest.mark.parametrize("name,k", CASES)
def test_batch_equals_single(name, k):
    f = make(name, k)
    e = np.vstack([deformed(f.element, s) for s in range(4)])
    Q, K = f.force_and_tangent(e)
    for j in range(4):
        Qj, Kj = f.force_and_tangent(e[j:j + 1])
        assert np.allclose(Q[j], Qj[0], rtol=1e-13, atol=0)
        assert np.allclose(K[j], Kj[0], rtol=1e-13, atol=1e-300)


@pytest.mark.parametrize("name", list(FORMULATIONS))
def test_uniform_stretch_matches_linear_axial_stiffness(name):
    """A straight element stretched by a small strain s carries the axial force EA s at its end node."""
    f = make(name, 0)
    s = 1e-6
    e = f.element.reference_coordinates()
    e[4] *= 1 + s
    e[2] = e[6] = 1 + s
    Q = f.force(e[None])[0]
    assert np.isclose(Q[4], f.EA * s, rtol=1e-4)
    assert np.isclose(Q[0], -f.EA * s, rtol=1e-4)


@pytest.mark.parametrize("name", list(FORMULATIONS))
def test_bad_section(name):
    with pytest.raises(ValueError, match="youngs_modulus"):
        FORMULATIONS[name](BeamElement(1.0, 0), -1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="second_moment"):
        FORMULATIONS[name](BeamElement(1.0, 0), 1.0, 1.0, 0.0)
