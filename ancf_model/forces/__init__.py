"""Elastic-force formulations (one per file) behind the contract of ``forces.base``."""
from .base import ElasticForce
from .cma_average_strain import CmaAverageStrain
from .cma_nonlinear_strain import CmaNonlinearStrain
from .cma_takahashi_shimizu import CmaTakahashiShimizu
from .pinned_frame import PinnedFrame

#: name -> class, for every formulation
FORMULATIONS = {cls.name: cls for cls in (PinnedFrame, CmaAverageStrain, CmaTakahashiShimizu, CmaNonlinearStrain)}


def formulation(name: str):
    """The formulation class called ``name``; ValueError listing the valid names otherwise."""
    try:
        return FORMULATIONS[name]
    except KeyError:
        raise ValueError(f"formulation must be one of {sorted(FORMULATIONS)}, got {name!r}") from None


__all__ = ["ElasticForce", "FORMULATIONS", "formulation", "PinnedFrame", "CmaAverageStrain",
           "CmaTakahashiShimizu", "CmaNonlinearStrain"]
