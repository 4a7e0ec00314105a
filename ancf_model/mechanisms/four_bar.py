"""Flexible four-bar (the paper's Fig. 9, 11; the case of Berzeri, Campanelli & Shabana 2001, ref. [2]).

The numbers of ref. [2] were not available to us. ASSUMED Grashof crank-rocker:
  * crank a = 0.1524 m, E = 1e9 Pa (as the slider-crank's crank); 1 element, no modes, in every model;
  * coupler b = 0.304 m, E = 5e7 Pa (as the slider-crank's connecting rod): the flexible link;
  * follower (rocker) c = 0.30 m, E = 1e9 Pa (our choice; 4 elements, no modes, in every model);
  * ground distance d = 0.40 m between the crank pin O = (0, 0) and the follower pin D = (d, 0);
  * all links A = 7.854e-5 m^2, I = 4.909e-10 m^4, rho = 2770 kg/m^3 (the slider-crank's section);
  * no gravity; the crank torque of the slider-crank, M(t) = 0.01 (1 - exp(-t/0.167)) N m for
    t <= 0.7 s and 0 after, applied at the crank's ground pin.
Grashof: s + l = a + d = 0.5524 < p + q = b + c = 0.604, and the shortest link (the crank) is next to the
ground, so the crank turns fully and the follower rocks. d was picked so that d^2 + a^2 ~ b^2 + c^2,
which makes the transmission angle symmetric about 90 deg: it stays within 48..132 deg (rigid links).

Start: at rest, the crank along +x, all links straight and unstrained, the coupler-follower joint C
above the ground line (the open assembly), found in closed form (closure to round-off).

Models (coordinates): A coupler 10 el, 2 modes -> 112 (the paper's); E coupler 24 el -> 128 (the paper's).
Our choice where the paper is silent: B and C use A's mesh (112), D uses E's (128).
All joints are pins and revolutes, eliminated linearly: no Lagrange multipliers.
"""
import numpy as np

from ..drives import crank_torque_law
from ..joints import Pin, Revolute
from ..loads import NodalTorque
from ..system import System
from ..outputs import ChordAngle, ChordDeflection, Coordinate, SlopeAngle, SlopeRate
from .models import beam, bind_slices, check_positive, resolve
from .record import (FigureSettings, HistoryFigure, MechanismRecord, ReferenceSettings, RunDefaults,
                     SelectionSettings, SnapshotFigure, StudySweep)
from .slider_crank import CRANK_TORQUE, SNAPSHOT_TIMES

FOUR_BAR_MODELS = {
    "A": {"crank": (1, 0), "coupler": (10, 2), "follower": (4, 0)},
    "B": {"crank": (1, 0), "coupler": (10, 2), "follower": (4, 0)},
    "C": {"crank": (1, 0), "coupler": (10, 2), "follower": (4, 0)},
    "D": {"crank": (1, 0), "coupler": (24, 0), "follower": (4, 0)},
    "E": {"crank": (1, 0), "coupler": (24, 0), "follower": (4, 0)},
}


def closure(crank_length, coupler_length, follower_length, ground_length, crank_angle=0.0):
    """Joint positions (B, C) of the rigid four-bar with the crank at ``crank_angle``, open assembly
    (C to the left of the directed line B -> D, i.e. above the ground line for crank_angle = 0)."""
    a, b, c, d = crank_length, coupler_length, follower_length, ground_length
    B = a * np.array([np.cos(crank_angle), np.sin(crank_angle)])
    D = np.array([d, 0.0])
    BD = D - B
    e = np.hypot(*BD)
    if not abs(b - c) < e < b + c:
        raise ValueError(f"the four-bar cannot be assembled at crank angle {crank_angle}: |BD| = {e:.4g} m "
                         f"with coupler {b} m and follower {c} m")
    u = BD / e
    x = (b * b - c * c + e * e) / (2 * e)          # along B -> D
    h = np.sqrt(max(b * b - x * x, 0.0))           # to the left of B -> D
    C = B + x * u + h * np.array([-u[1], u[0]])
    return B, C


def grashof_crank_rocker(a, b, c, d):
    """True if the crank ``a`` turns fully: shortest link next to the ground and s + l <= p + q."""
    links = sorted([a, b, c, d])
    return a == links[0] and links[0] + links[3] <= links[1] + links[2]


def four_bar(model="A", *, formulation=None, crank_elements=None, crank_modes=None, coupler_elements=None,
             coupler_modes=None, follower_elements=None, follower_modes=None, crank_length=0.1524,
             coupler_length=0.304, follower_length=0.30, ground_length=0.40, area=7.854e-5,
             second_moment=4.909e-10, density=2770.0, E_crank=1e9, E_coupler=5e7, E_follower=1e9,
             crank_torque=None):
    """The flexible four-bar as a ``System``.

    ``crank_torque``: None for the torque law, a number or a function of t. Outputs:
    coupler_midpoint_deflection (from the coupler's chord, Fig. 9), crank_angle (slope at the ground
    pin, as the slider-crank), crank_speed, crank_chord_angle (pin -> crank tip), follower_angle
    (chord of the follower, D -> C), coupler_angle (chord), joint_C_x, joint_C_y.
    """
    check_positive(crank_length=crank_length, coupler_length=coupler_length, follower_length=follower_length,
                   ground_length=ground_length, area=area, second_moment=second_moment, density=density,
                   E_crank=E_crank, E_coupler=E_coupler, E_follower=E_follower)
    if not grashof_crank_rocker(crank_length, coupler_length, follower_length, ground_length):
        raise ValueError("the link lengths are not a Grashof crank-rocker (crank shortest, s + l <= p + q): "
                         f"crank {crank_length}, coupler {coupler_length}, follower {follower_length}, "
                         f"ground {ground_length}")
    formulation, counts = resolve(model, formulation, FOUR_BAR_MODELS,
                                  {"crank": (crank_elements, crank_modes),
                                   "coupler": (coupler_elements, coupler_modes),
                                   "follower": (follower_elements, follower_modes)})
    B, C = closure(crank_length, coupler_length, follower_length, ground_length)
    D = np.array([ground_length, 0.0])
    s = System("four_bar")
    crank = beam(s, "crank", crank_length, counts["crank"], formulation, E_crank, area, second_moment, density)
    coupler = beam(s, "coupler", coupler_length, counts["coupler"], formulation, E_coupler, area, second_moment,
                   density, origin=tuple(B), angle=float(np.arctan2(*(C - B)[::-1])))
    follower = beam(s, "follower", follower_length, counts["follower"], formulation, E_follower, area,
                    second_moment, density, origin=tuple(D), angle=float(np.arctan2(*(C - D)[::-1])))
    s.add_joint(Pin(crank, 0))
    s.add_joint(Revolute(crank, -1, coupler, 0))
    s.add_joint(Revolute(coupler, -1, follower, -1))
    s.add_joint(Pin(follower, 0))
    s.add_load(NodalTorque(crank, 0, crank_torque_law(**CRANK_TORQUE.kwargs) if crank_torque is None else crank_torque))
    bind_slices(s)
    s.add_output("coupler_midpoint_deflection", ChordDeflection(coupler, 0.5 * coupler.length), "m",
                 "Transverse deflection of the coupler midpoint from the coupler's chord (Fig. 9)")
    s.add_output("crank_angle", SlopeAngle(crank, 0), "rad",
                 "Crank angle: direction of the crank slope at the ground pin", unwrap=True)
    s.add_output("crank_speed", SlopeRate(crank, 0), "rad/s", "Crank angular speed")
    s.add_output("crank_chord_angle", ChordAngle(crank, 0, crank, -1), "rad",
                 "Crank angle from the ground pin to the crank tip", unwrap=True)
    s.add_output("follower_angle", ChordAngle(follower, 0, follower, -1), "rad",
                 "Follower angle: direction of its chord from the ground pin D to joint C", unwrap=True)
    s.add_output("coupler_angle", ChordAngle(crank, -1, follower, -1), "rad", "Coupler chord angle (B -> C)",
                 unwrap=True)
    s.add_output("joint_C_x", Coordinate(follower, follower.node(-1)), "m", "x of the coupler-follower joint")
    s.add_output("joint_C_y", Coordinate(follower, follower.node(-1) + 1), "m", "y of the coupler-follower joint")
    s.model_description = {"model": model, "formulation": formulation, "counts": counts,
                           "lengths": dict(crank=crank_length, coupler=coupler_length, follower=follower_length,
                                           ground=ground_length)}
    return s


RECORD = MechanismRecord(
    "four-bar", "Flexible four-bar, assumed Grashof crank-rocker (Fig. 9, 11)", FOUR_BAR_MODELS,
    run=RunDefaults(1.6, 1e-3, 0.005, ("A",), "E", ("coupler_midpoint_deflection", "crank_angle"), "coupler",
                    ("coupler_elements", "coupler_modes")),
    loads=(CRANK_TORQUE,),
    reference=ReferenceSettings((("crank", 8), ("coupler", 48), ("follower", 16)), 1.953125e-6,
                                checked_outputs=("coupler_midpoint_deflection", "crank_angle")),
    selection=SelectionSettings(outputs=("coupler_midpoint_deflection", "crank_angle"),
                                reference=ReferenceSettings((("coupler", 48),), 6.25e-5)),
    sweep=StudySweep(cms_meshes=((2, 1), (2, 2), (2, 3), (4, 1), (4, 2), (4, 3), (10, 1), (10, 2), (10, 3)),
                     conventional=(4, 8, 16, 24), steps=(5e-3, 2.5e-3, 1e-3, 5e-4, 2.5e-4),
                     rho_steps=(2.5e-3, 1e-3, 5e-4), quick_span=(0.05, 0.005)),
    figures=FigureSettings(1.25e-4, history=HistoryFigure(
        "fig9", "coupler_midpoint_deflection", ("A", "E"),
        "Fig. 9: four-bar (assumed crank-rocker), coupler midpoint deflection from its chord"),
        snapshots=SnapshotFigure("fig11", "A", "Fig. 11: four-bar in motion, 0 to 1.6 s", SNAPSHOT_TIMES),
        paper_cpu=(("A", 5853), ("E", 20695))),
)
