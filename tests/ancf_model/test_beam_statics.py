"""Cantilever statics and linear vibration against Euler-Bernoulli solutions."""
import numpy as np
import pytest

from ancf_model.body import FlexibleBeam
from ancf_model.forces import FORMULATIONS
from ancf_model.joints import Clamp
from ancf_model.loads import PointForce
from ancf_model.system import System

L, E, A, I, RHO = 2.0, 2.0e11, 1.0e-4, 1.0e-9, 7800.0
BETA_L = np.array([1.8751040687119611, 4.6940911329741745, 7.8547574382376126])


def cantilever(formulation, n_el, k, tip_force=None):
    s = System()
    b = s.add_body(FlexibleBeam("beam", L, n_el, k, E, A, I, RHO, formulation))
    s.add_joint(Clamp(b, 0))
    if tip_force is not None:
        s.add_load(PointForce(b, L, fy=tip_force))
    return s.finalize(), b


@pytest.mark.parametrize("formulation", list(FORMULATIONS))
@pytest.mark.parametrize("n_el,k", [(1, 2), (2, 2), (1, 3)])
def test_tip_deflection_small_load(formulation, n_el, k):
    P = 0.05  # tip deflection / L ~ 4e-5: linear range
    s, b = cantilever(formulation, n_el, k, -P)
    z = s.solve_static()
    tip = b.position(s.full(z), L)
    exact = P * L**3 / (3 * E * I)
    assert abs(-tip[1] - exact) / exact < 1e-3


def test_tip_deflection_converges_with_mesh():
    """Large load (tip deflection ~ 0.3 L): results converge as the mesh is refined."""
    P = 80.0
    tips = []
    for n_el in (2, 4, 8):
        s, b = cantilever("cma_nonlinear_strain", n_el, 0, -P)
        z = s.solve_static(load_steps=4)
        tips.append(b.position(s.full(z), L))
    d1, d2 = np.linalg.norm(tips[0] - tips[1]), np.linalg.norm(tips[1] - tips[2])
    assert d2 < 0.25 * d1
    assert 0.2 * L < -tips[-1][1] < 0.5 * L  # clearly nonlinear (linear theory: P L^3/3EI = 1.07 L)


def bending_frequencies(s, n=3):
    """The n lowest frequencies whose modes are mainly transverse (y and y' and zeta_Y)."""
    from scipy.linalg import eigh
    K = s.forces(*s.initial_state(), 0.0)[1]
    w2, vec = eigh(0.5 * (K + K.T), s.mass)
    q_free = s._free
    y_coordinates = np.zeros(s.n_reduced, bool)
    y_coordinates[s.z_index[q_free[(q_free % 2) == 1]]] = True  # odd library indices are y components
    out = []
    for j in range(len(w2)):
        mv = s.mass @ vec[:, j]
        share = np.sum(vec[y_coordinates, j] * mv[y_coordinates]) / (vec[:, j] @ mv)
        if share > 0.9:
            out.append(np.sqrt(max(w2[j], 0.0)))
        if len(out) == n:
            break
    return np.array(out + [np.inf] * (n - len(out)))  # a mesh too coarse to have n bending modes


@pytest.mark.parametrize("formulation", list(FORMULATIONS))
def test_frequencies_converge_and_cms_needs_fewer_coordinates(formulation):
    exact = BETA_L**2 * np.sqrt(E * I / (RHO * A * L**4))
    target = 2e-3  # relative error of each of the first three bending frequencies
    results = {}
    for n_el, k in [(1, 0), (2, 0), (4, 0), (8, 0), (1, 2), (1, 3), (2, 2)]:
        s, _ = cantilever(formulation, n_el, k)
        err = np.abs(bending_frequencies(s) - exact) / exact
        results[(n_el, k)] = (s.n_coordinates, err)
    # convergence of the conventional element: errors fall with refinement
    errs = [results[(n, 0)][1].max() for n in (2, 4, 8)]
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < target
    # cheapest conventional mesh that meets the target, against the cheapest CMS one
    conventional = min(c for (n, k), (c, e) in results.items() if k == 0 and e.max() < target)
    cms = min(c for (n, k), (c, e) in results.items() if k > 0 and e.max() < target)
    assert cms < conventional


def test_natural_frequencies_api_for_pinned_frame():
    s, _ = cantilever("pinned_frame", 1, 3)
    exact = BETA_L**2 * np.sqrt(E * I / (RHO * A * L**4))
    assert np.allclose(s.natural_frequencies(3), exact, rtol=2e-3)
