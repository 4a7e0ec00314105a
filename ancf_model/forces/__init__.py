"""Elastic-force formulations (one per file) behind the contract of ``forces.base``.

``element_force`` and ``element_energy`` dispatch on a formulation's ``code`` to its kernel (the system
assembly calls them); a formulation's batch methods call its own kernels.
"""
from ..compiled.jit import njit
from .base import ElasticForce, scratch_size
from .cma_average_strain import CmaAverageStrain, cma_average_strain_element, cma_average_strain_energy
from .cma_constant_bending import CmaConstantBending, cma_constant_bending_element, cma_constant_bending_energy
from .cma_nonlinear_strain import CmaNonlinearStrain, cma_nonlinear_strain_element, cma_nonlinear_strain_energy
from .cma_takahashi_shimizu import CmaTakahashiShimizu, cma_takahashi_shimizu_element, cma_takahashi_shimizu_energy
from .pinned_frame import PinnedFrame, pinned_frame_element, pinned_frame_energy

#: name -> class, for every formulation
FORMULATIONS = {cls.name: cls for cls in (PinnedFrame, CmaAverageStrain, CmaTakahashiShimizu, CmaNonlinearStrain,
                                           CmaConstantBending)}
assert sorted(cls.code for cls in FORMULATIONS.values()) == list(range(len(FORMULATIONS)))


def formulation(name: str):
    """The formulation class called ``name``; ValueError listing the valid names otherwise."""
    try:
        return FORMULATIONS[name]
    except KeyError:
        raise ValueError(f"formulation must be one of {sorted(FORMULATIONS)}, got {name!r}") from None


@njit(inline='always')
def element_force(code, e, EA, EI, l, Ka, Kb, N1, N2, w, Q, K, tangent, W):
    """Q (and K if ``tangent``) of one element with the kernel of formulation ``code``."""
    if code == 0:
        pinned_frame_element(e, EA, EI, l, Ka, Kb, N1, N2, w, Q, K, tangent, W)
    elif code == 1:
        cma_average_strain_element(e, EA, EI, l, Ka, Kb, N1, N2, w, Q, K, tangent, W)
    elif code == 2:
        cma_takahashi_shimizu_element(e, EA, EI, l, Ka, Kb, N1, N2, w, Q, K, tangent, W)
    elif code == 3:
        cma_nonlinear_strain_element(e, EA, EI, l, Ka, Kb, N1, N2, w, Q, K, tangent, W)
    else:
        cma_constant_bending_element(e, EA, EI, l, Ka, Kb, N1, N2, w, Q, K, tangent, W)


@njit
def element_energy(code, e, EA, EI, l, Ka, Kb, N1, N2, w):
    if code == 0:
        return pinned_frame_energy(e, EA, EI, l, Ka, Kb, N1, N2, w)
    if code == 1:
        return cma_average_strain_energy(e, EA, EI, l, Ka, Kb, N1, N2, w)
    if code == 2:
        return cma_takahashi_shimizu_energy(e, EA, EI, l, Ka, Kb, N1, N2, w)
    if code == 3:
        return cma_nonlinear_strain_energy(e, EA, EI, l, Ka, Kb, N1, N2, w)
    return cma_constant_bending_energy(e, EA, EI, l, Ka, Kb, N1, N2, w)


__all__ = ["ElasticForce", "FORMULATIONS", "formulation", "PinnedFrame", "CmaAverageStrain",
           "CmaTakahashiShimizu", "CmaNonlinearStrain", "element_force", "element_energy", "scratch_size"]
