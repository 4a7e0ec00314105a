"""Flexible cantilever under a tip force (the paper's Fig. 6, 7; after Shabana, Hussien & Escalona 1998, ref. [4]).

Parameters as printed in the paper: L = 2.4 m, A = 0.0018 m^2, I = 1.215e-8 m^4, rho = 2770 kg/m^3,
E = 1.0e6 Pa. The root (x = 0) is clamped with the beam along +x; a vertical tip force follows Eq. 57,
F(t) = F0/2 (1 - cos(pi t)) for t < 1 s and F0 after, with F0 = 0.09 N.

Assumptions (the paper is silent):
  * the force points DOWN (global -y, ``direction=-1``), the usual reading of "vertical" for a
    horizontal cantilever; the response is mirror-symmetric, so only the sign of y changes;
  * the force keeps its global direction (dead load, not a follower force);
  * no gravity unless ``gravity=True`` (then g = 9.81 m/s^2 downward on the beam).

Models (coordinates = absolute ANCF + mode coordinates, as the paper counts them):
  A 10 el, 1 mode (pinned frame + CMS)     64
  B  5 el, 2 modes (CMA average strain)    44
  C  5 el, 1 mode (CMA after ref. [5])     34   (the paper's 34)
  D 30 el, conventional (CMA, Green-Lagrange) 124   (our choice: the paper has no D here)
  E 30 el, conventional (pinned frame)     124   (the paper's 124)
"""
import numpy as np

from ..drives import cantilever_tip_force
from ..joints import Clamp
from ..loads import Gravity, PointForce
from ..system import System
from ..outputs import Coordinate, Magnitude, SlopeAngle
from .models import beam, bind_slices, check_positive, resolve
from .record import (FigureSettings, LoadLaw, MechanismRecord, ReferenceSettings, RunDefaults, SelectionGrid,
                     SelectionSettings, ShapeFigures, StudySweep)

CANTILEVER_MODELS = {
    "A": {"beam": (10, 1)},
    "B": {"beam": (5, 2)},
    "C": {"beam": (5, 1)},
    "D": {"beam": (30, 0)},
    "E": {"beam": (30, 0)},
}
#: the tip force of Eq. 57 (``drives.cantilever_tip_force``)
TIP_FORCE = LoadLaw("tip_force", "cantilever_tip_force", (("F0", 0.09),))


def cantilever(model="B", *, formulation=None, elements=None, modes=None, length=2.4, area=0.0018,
               second_moment=1.215e-8, density=2770.0, E=1.0e6, F0=TIP_FORCE.kwargs["F0"], direction=-1.0,
               gravity=False, g=9.81):
    """The flexible cantilever as a ``System``.

    ``direction`` = -1 (default) pushes the tip down (global -y), +1 up. Outputs: tip_x, tip_y (global
    tip position), tip_deflection (vertical tip displacement), tip_axial_displacement, tip_slope_angle,
    tip_force.
    """
    if direction not in (-1, 1, -1.0, 1.0):
        raise ValueError(f"direction must be -1 (down) or +1 (up), got {direction!r}")
    check_positive(length=length, area=area, second_moment=second_moment, density=density, E=E)
    formulation, counts = resolve(model, formulation, CANTILEVER_MODELS, {"beam": (elements, modes)})
    s = System("cantilever")
    b = beam(s, "beam", length, counts["beam"], formulation, E, area, second_moment, density)
    s.add_joint(Clamp(b, 0))
    force = cantilever_tip_force(direction * F0)
    s.add_load(PointForce(b, length, 0.0, force))
    if gravity:
        s.add_load(Gravity((0.0, -g)))
    bind_slices(s)
    tip = b.node(-1)
    s.add_output("tip_x", Coordinate(b, tip), "m", "Global x of the tip")
    s.add_output("tip_y", Coordinate(b, tip + 1), "m", "Global y of the tip")
    s.add_output("tip_deflection", Coordinate(b, tip + 1), "m", "Vertical tip displacement (the beam starts along y = 0)")
    s.add_output("tip_axial_displacement", Coordinate(b, tip, -length), "m", "Horizontal tip displacement")
    s.add_output("tip_slope_angle", SlopeAngle(b, -1), "rad", "Direction of dr/dx at the tip", unwrap=True)
    s.add_output("tip_force", Magnitude(force), "N", "Vertical tip force (Eq. 57)")
    s.model_description = {"model": model, "formulation": formulation, "counts": counts,
                           "direction": direction, "gravity": bool(gravity)}
    return s


def beam_shape(system, q, n_points=121):
    """(x, y) of the centre line of the system's body "beam" for absolute coordinates q (Fig. 6)."""
    b = system.body("beam")
    xs = np.linspace(0.0, b.length, n_points)
    r = np.array([b.position(q[b.system_slice], x) for x in xs])
    return r[:, 0], r[:, 1]


def beam_gradient(system, q, n_points=241, body="beam"):
    """(x, dr/dx of shape (n, 2)) along the undeformed arc length; node positions are included (Fig. 7)."""
    b = system.body(body)
    xs = np.unique(np.concatenate([np.linspace(0.0, b.length, n_points),
                                   np.arange(b.n_nodes) * b.element.length]))
    xs = np.clip(xs, 0.0, b.length)
    return xs, b.gradient(q[b.system_slice], xs)


RECORD = MechanismRecord(
    "cantilever", "Flexible cantilever under an Eq. 57 tip force (Fig. 6, 7)", CANTILEVER_MODELS,
    run=RunDefaults(14.0, 1e-2, 0.05, ("A", "B", "C"), "E", ("tip_deflection", "tip_axial_displacement"), "beam"),
    loads=(TIP_FORCE,),
    reference=ReferenceSettings((("beam", 80),), 5e-3, checked_outputs=("tip_deflection", "tip_axial_displacement")),
    selection=SelectionSettings(
        outputs=("tip_deflection", "tip_axial_displacement"), reference=ReferenceSettings((("beam", 80),), 5e-3),
        grid=SelectionGrid(elements=(1, 2, 5, 10), modes=(0, 1, 2), steps=(2e-2, 1e-2, 5e-3), dt_out=0.05,
                           ref_dt_out=0.05),
        cases=(("", ()), ("F0=0.045", (("F0", 0.045),)), ("F0=0.18", (("F0", 0.18),)))),
    sweep=StudySweep(cms_meshes=((1, 1), (1, 2), (1, 3), (2, 1), (2, 2), (2, 3), (5, 1), (5, 2), (5, 3), (10, 1),
                                 (10, 2), (10, 3)),
                     conventional=(5, 10, 20, 30, 40), steps=(5e-2, 2.5e-2, 1e-2, 5e-3), rho_steps=(2.5e-2, 1e-2),
                     quick_span=(1.0, 0.05), peer_meshes=(5, 10, 20, 40), peer_steps=(2.5e-2, 1e-2, 5e-3)),
    figures=FigureSettings(1e-2, shapes=ShapeFigures("fig6-7", ("A", "B", "C", "E"), (1.0, 14.0)),
                           paper_cpu=(("A", 1460), ("B", 126), ("C", 85), ("E", 61452))),
)
