"""cms-ancf-fmu: planar ANCF beam elements with clamped-clamped CMS modes (Iwai & Kobayashi,
DETC2003/VIB-48353), multibody systems of them, time integration, and the paper's mechanisms.

Only relative imports are used inside the package, so that an FMU can bundle it under another name.

The matrices here are small (tens of rows): BLAS threads only cost time, so if numpy is not imported
yet, one BLAS thread is the default (``setdefault``: an explicit OPENBLAS_NUM_THREADS etc. wins).
"""
import os as _os
import sys as _sys

if "numpy" not in _sys.modules:
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        _os.environ.setdefault(_var, "1")
from .body import FlexibleBeam, Hub
from .element import BeamElement, paper_order
from .forces import FORMULATIONS
from .integrators import METHODS, GeneralizedAlpha, ScipyIVP, make_integrator
from .joints import Clamp, HubClamp, Pin, PrescribedRotation, Revolute, Slider
from .loads import Gravity, HubTorque, NodalTorque, PointForce
from .mass import element_matrices
from .modes import mode_shapes, roots
from .results import read_csv, write_csv
from .simulation import Simulation
from .system import System

__all__ = ["BeamElement", "paper_order", "mode_shapes", "roots", "element_matrices", "FORMULATIONS",
           "FlexibleBeam", "Hub", "Pin", "Clamp", "Revolute", "Slider", "HubClamp", "PrescribedRotation",
           "PointForce", "NodalTorque", "Gravity", "HubTorque", "System", "Simulation", "METHODS",
           "GeneralizedAlpha", "ScipyIVP", "make_integrator", "read_csv", "write_csv", "select_model",
           "Selection"]


def __getattr__(name):
    """``select_model`` and ``Selection`` (ancf_model.selection), imported when first used."""
    if name in ("select_model", "Selection"):
        from . import selection
        return getattr(selection, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
