"""The constant-bending variant of Model C (cma_constant_bending): Model C's stretch strain with the constant
bending matrix of Models B and D. (The contract checks, tangents and statics of every formulation run in
test_forces.py and test_beam_statics.py.)"""
import pytest
from scipy.optimize import brentq

from ancf_model.body import FlexibleBeam
from ancf_model.joints import Clamp
from ancf_model.loads import PointForce
from ancf_model.system import System

L, E, A, I = 1.0, 1.0e7, 1.0e-4, 1.0e-10


def bar_stretch(formulation, p, n_el=1, modes=0):
    """Tip stretch of a bar clamped at x = 0 under the axial tip load P = p EA (statics)."""
    s = System()
    b = s.add_body(FlexibleBeam("bar", L, n_el, modes, E, A, I, 1000.0, formulation))
    s.add_joint(Clamp(b, 0))
    s.add_load(PointForce(b, L, p * E * A, 0.0))
    s.finalize()
    z = s.solve_static(load_steps=5)
    return b.position(s.full(z), L)[0] / L


@pytest.mark.parametrize("modes", [0, 2])
def test_axial_law_is_the_stretch_of_model_c(modes):
    """Large axial strain (5 %): the variant and Model C follow EA (s - 1) = P exactly, Model D its
    Green-Lagrange law EA s (s^2 - 1)/2 = P; at small strain all agree."""
    p = 0.05
    for name in ("cma_constant_bending", "cma_takahashi_shimizu"):
        assert bar_stretch(name, p, modes=modes) == pytest.approx(1 + p, rel=1e-10)
    s_gl = brentq(lambda s: s * (s * s - 1) / 2 - p, 1.0, 1.2, xtol=1e-15)
    assert bar_stretch("cma_nonlinear_strain", p, modes=modes) == pytest.approx(s_gl, rel=1e-10)
    assert abs(s_gl - (1 + p)) > 1e-3                        # the two laws are different materials
    small = [bar_stretch(n, 1e-6) - 1 for n in ("cma_constant_bending", "cma_nonlinear_strain")]
    assert small[0] == pytest.approx(small[1], rel=1e-5)
