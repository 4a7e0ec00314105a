"""Spin-up of a rotating beam clamped to a hub (the paper's Fig. 4, 5).

Cases:
  "simo": Simo & Vu-Quoc 1986 (ref. [15]): L = 10 m, rho A = 1.2 kg/m, EA = 2.8e7 N, EI = 1.4e4 N m^2,
          omega_s = 6 rad/s, T_s = 15 s. Only the products matter; we use E = 7e10 Pa, A = 4e-4 m^2,
          I = 2e-7 m^4, rho = 3000 kg/m^3, which give exactly these products.
  "wu":   Wu & Haug 1988 (ref. [14]): L = 8 m, rho = 2767 kg/m^3, A = 7.299e-5 m^2, EI = 566.4 N m^2,
          omega_s = 4 rad/s, T_s = 15 s. The paper gives no axial stiffness: ASSUMED E = 6.895e10 Pa
          (aluminium), so EA = 5.033e6 N and I = EI/E.
The hub angle follows Eq. 56 ("profile"), integrates a held speed input ("speed"), or results from an
input torque on a hub of inertia ``hub_inertia`` ("torque"). ``RECORDS`` holds the facts of the two cases
(``mechanisms.record``).
"""
from dataclasses import replace

import numpy as np

from ..body import Hub
from ..control import speed_control_load
from ..drives import HeldSpeedDrive, SpinUpProfile, SpinUpSpeed
from ..joints import HubClamp, PrescribedRotation
from ..loads import HubTorque
from ..system import System
from ..outputs import Coordinate, HubFrame, Magnitude, Multiplier, Velocity
from ..outputs import shape_points as shape_points_of
from .models import beam, bind_slices, check_positive, resolve
from .record import (FigureSettings, FmuDefaults, HistoryFigure, LoadLaw, MechanismRecord, ReferenceSettings,
                     RunDefaults, SelectionGrid, SelectionSettings, StudySweep)

SPIN_UP_CASES = {
    "simo": dict(length=10.0, density=3000.0, area=4e-4, E=7e10, second_moment=2e-7, omega_s=6.0, T_s=15.0),
    "wu": dict(length=8.0, density=2767.0, area=7.299e-5, E=6.895e10, second_moment=566.4 / 6.895e10,
               omega_s=4.0, T_s=15.0),
}
#: Fig. 4 (wu): B = 1 element 1 mode, D = 2 elements; Fig. 5 (simo): B = 2 elements 2 modes, D = 5 elements.
#: A and C use B's mesh, E uses D's (our choice).
SPIN_UP_MODELS = {
    "simo": {"A": {"beam": (2, 2)}, "B": {"beam": (2, 2)}, "C": {"beam": (2, 2)}, "D": {"beam": (5, 0)},
             "E": {"beam": (5, 0)}},
    "wu": {"A": {"beam": (1, 1)}, "B": {"beam": (1, 1)}, "C": {"beam": (1, 1)}, "D": {"beam": (2, 0)},
           "E": {"beam": (2, 0)}},
}
DRIVES = ("profile", "speed", "torque")


def spin_up(case="simo", model="B", drive="profile", *, formulation=None, elements=None, modes=None, length=None,
            density=None, area=None, E=None, second_moment=None, omega_s=None, T_s=None, hub_inertia=1.0,
            damping=0.0, speed_control=None, shape_points=0):
    """The spin-up beam as a ``System``. Outputs: tip_transverse_deflection, tip_longitudinal_deflection,
    midpoint_transverse_deflection (hub frame), hub_angle, hub_speed, hub_drive_torque; with ``shape_points``
    = n >= 2 the beam's shape, beam_deflection[0] .. beam_deflection[n-1]: the transverse deflection in the
    hub frame (as the tip's) at n points equally spaced along the beam (``outputs.shape_points``), root first.

    ``damping`` [s]: stiffness-proportional (Rayleigh) damping coefficient beta of the beam (0: the paper's).
    ``speed_control`` (with drive = "torque"): None, or dict(kp=, ki=, t_filter=, filter_order=, limit=, setpoint=): a PI
    speed controller on the hub speed gives the hub torque (``control.SpeedControl``, sampled at every
    internal step: the monolithic form of a co-simulated loop); ``setpoint`` is a number, a time law,
    "profile" (the speed of Eq. 56 with omega_s, T_s) or "input" (an input ``speed_setpoint`` [rad/s])."""
    if case not in SPIN_UP_CASES:
        raise ValueError(f"case must be one of {sorted(SPIN_UP_CASES)}, got {case!r}")
    if drive not in DRIVES:
        raise ValueError(f"drive must be one of {list(DRIVES)}, got {drive!r}")
    p = dict(SPIN_UP_CASES[case])
    for key, value in dict(length=length, density=density, area=area, E=E, second_moment=second_moment,
                           omega_s=omega_s, T_s=T_s).items():
        if value is not None:
            p[key] = value
    check_positive(**{k: p[k] for k in ("length", "density", "area", "E", "second_moment", "T_s")})
    if not np.isfinite(p["omega_s"]):
        raise ValueError(f"omega_s must be finite, got {p['omega_s']!r}")
    if not (np.isfinite(hub_inertia) and hub_inertia >= 0):
        raise ValueError(f"hub_inertia must be a finite number >= 0, got {hub_inertia!r}")
    formulation, counts = resolve(model, formulation, SPIN_UP_MODELS[case], {"beam": (elements, modes)})
    if drive == "torque" and not (np.isfinite(hub_inertia) and hub_inertia > 0):
        raise ValueError(f"hub_inertia must be > 0 with drive='torque', got {hub_inertia!r}")
    s = System(f"spin_up_{case}")
    hub = s.add_body(Hub("hub", hub_inertia))
    if speed_control is not None and drive != "torque":
        raise ValueError(f"speed_control needs drive='torque', got drive={drive!r}")
    b = beam(s, "beam", p["length"], counts["beam"], formulation, p["E"], p["area"], p["second_moment"], p["density"],
             damping=damping)
    s.add_joint(HubClamp(hub, b, 0))
    if drive == "profile":
        driver = s.add_joint(PrescribedRotation(hub, SpinUpProfile(p["omega_s"], p["T_s"])))
    elif drive == "speed":
        s.add_input("hub_speed", "rad/s", "Prescribed hub angular speed, held over each step")
        driver = s.add_joint(PrescribedRotation(hub, HeldSpeedDrive("hub_speed")))
    elif speed_control is not None:
        control = speed_control_load(s, speed_control, Velocity(hub, 0), "Hub speed setpoint of the PI controller",
                                     "profile", {"profile": lambda: SpinUpSpeed(p["omega_s"], p["T_s"])})
        s.add_load(HubTorque(hub, control))
        driver = None
    else:
        s.add_input("hub_torque", "N.m", "Torque applied to the hub")
        s.add_load(HubTorque(hub, "hub_torque"))
        driver = None
    bind_slices(s)
    L = b.length
    s.add_output("tip_transverse_deflection", HubFrame(hub, b, L, "transverse"), "m",
                 "Tip deflection normal to the hub axis, in the hub frame (Fig. 4)")
    s.add_output("tip_longitudinal_deflection", HubFrame(hub, b, L, "longitudinal", offset=-L), "m",
                 "Tip displacement along the hub axis, in the hub frame (Fig. 5)")
    s.add_output("midpoint_transverse_deflection", HubFrame(hub, b, 0.5 * L, "transverse"), "m",
                 "Midpoint deflection normal to the hub axis, in the hub frame")
    for k, x in enumerate(shape_points_of(L, shape_points) if shape_points else ()):
        s.add_output(f"beam_deflection[{k}]", HubFrame(hub, b, x, "transverse"), "m",
                     f"Transverse deflection in the hub frame at x = {x:g} m")
    s.add_output("hub_angle", Coordinate(hub, 0), "rad", "Hub angle")
    s.add_output("hub_speed", Velocity(hub, 0), "rad/s", "Hub angular speed")
    torque = Multiplier(driver, scale=-1.0) if driver is not None else \
        Magnitude(control if speed_control is not None else "hub_torque")
    s.add_output("hub_drive_torque", torque, "N.m", "Torque the hub drive applies (motor torque)")
    s.model_description = {"model": model, "formulation": formulation, "counts": counts, "case": case,
                           "damping": damping, **p}
    return s


_OUTPUTS = ("tip_transverse_deflection", "tip_longitudinal_deflection")
#: what the records of the two cases share: the FMU (its default case is simo), the selection grid and the sweep
_FMU = FmuDefaults("SpinUp", stop_time=30.0, step=1e-2,
                   outputs=_OUTPUTS + ("midpoint_transverse_deflection", "hub_angle", "hub_speed", "hub_drive_torque"),
                   accuracy_outputs=("tip_transverse_deflection", "midpoint_transverse_deflection"))
_GRID = SelectionGrid(elements=(1, 2, 4, 8), modes=(0, 1, 2), steps=(1e-2, 5e-3, 2.5e-3), dt_out=0.05, ref_dt_out=0.05)
_REFERENCE = ReferenceSettings((("beam", 16),), 1e-3)
_SWEEP = StudySweep(cms_meshes=((1, 1), (1, 2), (1, 3), (2, 1), (2, 2), (2, 3), (4, 1), (4, 2), (4, 3)),
                    conventional=(2, 3, 4, 5, 8, 16), steps=(2.5e-2, 1e-2, 5e-3, 2.5e-3), rho_steps=(1e-2, 5e-3),
                    quick_span=(1.0, 0.05), fmu_models=("D", "B"), fmu_steps=(5e-3, 1e-2, 2.5e-2, 5e-2),
                    peer_meshes=(2, 3, 4, 6, 8, 16), peer_steps=(1e-2, 5e-3, 2.5e-3, 1e-3))


def _record(case, description, plot, speeds, figure, paper_cpu):
    data = SPIN_UP_CASES[case]
    return MechanismRecord(
        f"spin-up-{case}", description, SPIN_UP_MODELS[case],
        run=RunDefaults(30.0, 5e-3, 0.05, ("B",), "D", plot, "beam"),
        loads=(LoadLaw("hub_angle", "SpinUpProfile", (("omega_s", data["omega_s"]), ("T_s", data["T_s"]))),),
        # the steady part after the Eq. 56 ramp ends at T_s = 15 s
        reference=ReferenceSettings((("beam", 16),), 1e-3, checked_outputs=_OUTPUTS, steady_from=20.0),
        selection=SelectionSettings(outputs=_OUTPUTS + ("hub_drive_torque",), reference=_REFERENCE, grid=_GRID,
                                    cases=(("", ()),) + tuple((f"omega_s={w:g}", (("omega_s", w),)) for w in speeds)),
        fmu=_FMU if case == "simo" else replace(_FMU, start_values=(("case", case),)),
        sweep=_SWEEP,
        figures=FigureSettings(5e-3, history=figure, paper_cpu=paper_cpu))


RECORDS = (
    _record("simo", "Spin-up, Simo & Vu-Quoc 1986 (Fig. 5)",
            ("tip_longitudinal_deflection", "tip_transverse_deflection"), (4.0, 8.0),
            HistoryFigure("fig5", "tip_longitudinal_deflection", ("A", "B", "C", "D"),
                          "Fig. 5: spin-up (Simo & Vu-Quoc 1986), tip longitudinal deflection in the hub frame",
                          analytic=(5.14e-4, "steady extension rho A w^2 L^3 / (3 EA) = 5.14e-4 m")),
            (("B", 907), ("D", 9604))),
    _record("wu", "Spin-up, Wu & Haug 1988 (Fig. 4)", ("tip_transverse_deflection", "tip_longitudinal_deflection"),
            (3.0, 5.0), HistoryFigure("fig4", "tip_transverse_deflection", ("A", "B", "C", "D"),
                                      "Fig. 4: spin-up (Wu & Haug 1988), tip transverse deflection in the hub frame"),
            (("B", 133), ("D", 1656))),
)
