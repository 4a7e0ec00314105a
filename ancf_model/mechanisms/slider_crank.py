"""Flexible slider-crank (the paper's Fig. 8, 10; the case of Escalona, Hussien & Shabana 1998, ref. [3]).

Defaults come from a public reimplementation of ref. [3]: crank 0.1524 m (E = 1e9 Pa) and connecting
rod 0.304 m (E = 5e7 Pa), both A = 7.854e-5 m^2, I = 4.909e-10 m^4, rho = 2770 kg/m^3; a massless
slider on the x axis; no gravity; at rest with both links along +x; crank torque
M(t) = 0.01 (1 - exp(-t/0.167)) N m for t <= 0.7 s and 0 after (``CRANK_TORQUE``). ``RECORD`` holds the
mechanism's facts (``mechanisms.record``).
"""
import numpy as np

from ..body import Hub
from ..control import speed_control_load
from ..drives import as_law, crank_torque_law
from ..joints import HubClamp, Pin, Revolute, Slider
from ..loads import HubTorque, NodalTorque
from ..outputs import ChordDeflection, Coordinate, Magnitude, SlopeAngle, SlopeRate, Velocity
from ..outputs import shape_points as shape_points_of
from ..system import System
from .models import beam, bind_slices, check_positive, resolve
from .record import (FigureSettings, FmuDefaults, HistoryFigure, LoadLaw, MechanismRecord, ReferenceSettings,
                     RunDefaults, SelectionGrid, SelectionSettings, SnapshotFigure, StudySweep)

#: coordinates: A 36, B 32, C 36, E 52 (the paper's counts); D is our choice (same mesh as E)
SLIDER_CRANK_MODELS = {
    "A": {"crank": (1, 0), "rod": (4, 1)},
    "B": {"crank": (1, 0), "rod": (2, 3)},
    "C": {"crank": (1, 0), "rod": (4, 1)},
    "D": {"crank": (3, 0), "rod": (8, 0)},
    "E": {"crank": (3, 0), "rod": (8, 0)},
}
#: the paper's crank torque M(t) = 0.01 (1 - exp(-t/0.167)) N m for t <= 0.7 s, 0 after (``drives.crank_torque_law``)
TORQUE_CUT = 0.7
CRANK_TORQUE = LoadLaw("crank_torque", "crank_torque_law", (("amplitude", 0.01), ("tau", 0.167), ("t_off", TORQUE_CUT)),
                       jumps=(TORQUE_CUT,))
#: the times of the snapshot figures (Fig. 10, 11)
SNAPSHOT_TIMES = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6)


def slider_crank(model="B", *, formulation=None, crank_elements=None, crank_modes=None, rod_elements=None,
                 rod_modes=None, crank_length=0.1524, rod_length=0.304, area=7.854e-5, second_moment=4.909e-10,
                 density=2770.0, E_crank=1e9, E_rod=5e7, crank_torque=None, motor_inertia=0.0, crank_damping=0.0,
                 rod_damping=0.0, speed_control=None, shape_points=0):
    """The flexible slider-crank as a ``System``.

    ``crank_torque``: None for the paper's torque law, a number or a function of t, or "input" for an
    input called ``crank_torque`` [N m] (the FMU).
    ``motor_inertia`` [kg m^2]: a rigid rotor at the ground pin whose angle the crank's root slope follows
    (``HubClamp``, as the spin-up's hub); the torque then acts on the rotor. 0 (the paper's model): no rotor,
    the torque acts on the crank's slope at the pin.
    ``crank_damping``, ``rod_damping`` [s]: stiffness-proportional (Rayleigh) structural damping coefficient
    beta of each link (``FlexibleBeam``); 0 is the paper's undamped model.
    ``speed_control``: None, or a dict(kp=, ki=, t_filter=, filter_order=, limit=, setpoint=) that replaces the torque by
    a PI speed controller on the measured crank speed (``control.SpeedControl``, sampled at every internal
    step: the monolithic form of a co-simulated speed loop); ``setpoint`` is a number, a time law, or "input"
    for an input ``speed_setpoint`` [rad/s].
    Outputs: rod_midpoint_deflection, crank_angle, crank_speed, slider_position, slider_velocity, and with
    ``speed_control`` control_torque (the controller's command); with ``shape_points`` = n >= 2 the rod's
    shape, rod_deflection[0] .. rod_deflection[n-1]: the deflection from the chord (as the midpoint's, Fig. 8)
    at n points equally spaced along the rod (``outputs.shape_points``), crank pin first.
    """
    check_positive(crank_length=crank_length, rod_length=rod_length, area=area, second_moment=second_moment,
                   density=density, E_crank=E_crank, E_rod=E_rod)
    if not (isinstance(motor_inertia, (int, float)) and np.isfinite(motor_inertia) and motor_inertia >= 0):
        raise ValueError(f"motor_inertia must be a finite number >= 0 [kg m^2], got {motor_inertia!r}")
    formulation, counts = resolve(model, formulation, SLIDER_CRANK_MODELS,
                                  {"crank": (crank_elements, crank_modes), "rod": (rod_elements, rod_modes)})
    s = System("slider_crank")
    motor = s.add_body(Hub("motor", float(motor_inertia))) if motor_inertia > 0 else None
    crank = beam(s, "crank", crank_length, counts["crank"], formulation, E_crank, area, second_moment, density,
                 damping=crank_damping)
    rod = beam(s, "rod", rod_length, counts["rod"], formulation, E_rod, area, second_moment, density,
               origin=(crank_length, 0.0), damping=rod_damping)
    s.add_joint(Pin(crank, 0))
    if motor is not None:
        s.add_joint(HubClamp(motor, crank, 0))
    s.add_joint(Revolute(crank, -1, rod, 0))
    s.add_joint(Slider(rod, -1, "x"))
    speed = Velocity(motor, 0) if motor is not None else SlopeRate(crank, 0)
    if speed_control is not None:
        if crank_torque is not None:
            raise ValueError("give crank_torque or speed_control, not both")
        source = speed_control_load(s, speed_control, speed, "Crank speed setpoint of the PI controller")
    elif isinstance(crank_torque, str):
        if crank_torque != "input":
            raise ValueError(f"crank_torque must be None, a number, a function of t or 'input', got {crank_torque!r}")
        s.add_input("crank_torque", "N.m", "Torque applied to the crank at the ground pin")
        source = as_law("crank_torque")
    else:
        source = as_law(crank_torque_law(**CRANK_TORQUE.kwargs) if crank_torque is None else crank_torque)
    s.add_load(HubTorque(motor, source) if motor is not None else NodalTorque(crank, 0, source))
    bind_slices(s)
    s.add_output("rod_midpoint_deflection", ChordDeflection(rod, 0.5 * rod.length), "m",
                 "Transverse deflection of the rod midpoint from the rod's chord (Fig. 8)")
    for k, x in enumerate(shape_points_of(rod.length, shape_points) if shape_points else ()):
        s.add_output(f"rod_deflection[{k}]", ChordDeflection(rod, x), "m",
                     f"Deflection of the rod from its chord at x = {x:g} m (Fig. 8)")
    s.add_output("crank_angle", Coordinate(motor, 0) if motor is not None else SlopeAngle(crank, 0), "rad",
                 "Crank angle: direction of the crank slope at the ground pin", unwrap=True)
    s.add_output("crank_speed", speed, "rad/s", "Crank angular speed")
    s.add_output("slider_position", Coordinate(rod, rod.node(-1)), "m", "Slider x position")
    s.add_output("slider_velocity", Velocity(rod, rod.node(-1)), "m/s", "Slider x velocity")
    if speed_control is not None:
        s.add_output("control_torque", Magnitude(source), "N.m", "Torque commanded by the PI speed controller")
    s.model_description = {"model": model, "formulation": formulation, "counts": counts,
                           "motor_inertia": float(motor_inertia), "damping": (crank_damping, rod_damping)}
    return s


def rigid_slider_crank(crank_length=0.1524, rod_length=0.304, crank_inertia=None, rod_mass=None, rod_inertia=None,
                       torque=None, t_end=1.6, n_out=161, density=2770.0, area=7.854e-5):
    """Reference rigid-body slider-crank (massless slider) driven by the crank torque: crank angle vs time.

    One degree of freedom (crank angle phi) from Lagrange's equation with the rod as a uniform rigid bar;
    integrated by scipy's DOP853 at tight tolerance. Returns (t, phi, phi_dot).
    """
    from scipy.integrate import solve_ivp
    r, L = crank_length, rod_length
    m1, m2 = density * area * r, density * area * L
    J1 = m1 * r * r / 3 if crank_inertia is None else crank_inertia
    m2 = m2 if rod_mass is None else rod_mass
    J2c = m2 * L * L / 12 if rod_inertia is None else rod_inertia
    torque = crank_torque_law(**CRANK_TORQUE.kwargs) if torque is None else torque

    def kinematics(phi):
        # rod angle psi with sin(psi) = -r sin(phi)/L (slider on the x axis, rod from crank pin to slider)
        sp = -r * np.sin(phi) / L
        psi = np.arcsin(sp)
        dpsi = -r * np.cos(phi) / (L * np.cos(psi))
        # rod centre velocity = d/dphi of (r cos phi + L/2 cos psi, r sin phi + L/2 sin psi)
        dxc = -r * np.sin(phi) - 0.5 * L * np.sin(psi) * dpsi
        dyc = r * np.cos(phi) + 0.5 * L * np.cos(psi) * dpsi
        return J1 + m2 * (dxc**2 + dyc**2) + J2c * dpsi**2

    def rhs(t, y):
        phi, w = y
        h = 1e-6
        I0 = kinematics(phi)
        dI = (kinematics(phi + h) - kinematics(phi - h)) / (2 * h)
        # d/dt (I w) - 1/2 dI/dphi w^2 = tau  ->  I w' = tau - 1/2 dI/dphi w^2
        return [w, (torque(t) - 0.5 * dI * w * w) / I0]

    t = np.linspace(0, t_end, n_out)
    sol = solve_ivp(rhs, (0, t_end), [0.0, 0.0], method="DOP853", t_eval=t, rtol=1e-11, atol=1e-13)
    return sol.t, sol.y[0], sol.y[1]


RECORD = MechanismRecord(
    "slider-crank", "Flexible slider-crank, Escalona, Hussien & Shabana 1998 (Fig. 8, 10)", SLIDER_CRANK_MODELS,
    run=RunDefaults(1.6, 1e-3, 0.005, ("A", "B", "C"), "E", ("rod_midpoint_deflection", "crank_angle"), "rod",
                    ("rod_elements", "rod_modes")),
    loads=(CRANK_TORQUE,),
    reference=ReferenceSettings((("crank", 24), ("rod", 64)), 1.953125e-6,
                                checked_outputs=("rod_midpoint_deflection", "crank_angle")),
    # the crank speed and the slider velocity are left out of the selection: after the torque cut the crank's
    # own undamped vibration keeps even the reference from converging in them
    selection=SelectionSettings(
        outputs=("rod_midpoint_deflection", "crank_angle", "slider_position"),
        reference=ReferenceSettings((("rod", 32), ("crank", 3)), 6.25e-5),
        grid=SelectionGrid(elements=(1, 2, 4, 8), modes=(0, 1, 2, 3), steps=(4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4),
                           dt_out=1e-3, ref_dt_out=1e-4,
                           conditions=((1e-2, "held"), (1.6e-3, "held"), (1e-3, "held"), (1.6e-3, "interpolated"))),
        cases=(("", ()), ("crank_torque_amplitude=0.005", (("crank_torque_amplitude", 0.005),)),
               ("crank_torque_amplitude=0.02", (("crank_torque_amplitude", 0.02),)))),
    # DefaultExperiment step: 1.6 ms = stop time / 1000, the smallest interval fmpy uses by default; model = "auto"
    # meets its accuracy with the torque sampled and held over that step and over 1 ms
    fmu=FmuDefaults("SliderCrank", stop_time=1.6, step=1.6e-3,
                    outputs=("rod_midpoint_deflection", "crank_angle", "crank_speed", "slider_position",
                             "slider_velocity"),
                    conditions=((1.6e-3, "held"), (1e-3, "held")), input="crank_torque",
                    accuracy_outputs=("rod_midpoint_deflection",)),
    sweep=StudySweep(cms_meshes=((1, 1), (1, 2), (1, 3), (2, 1), (2, 2), (2, 3), (4, 1), (4, 2), (4, 3)),
                     conventional=(2, 4, 8, 16), steps=(5e-3, 2.5e-3, 1e-3, 5e-4, 2.5e-4),
                     rho_steps=(2.5e-3, 1e-3, 5e-4), quick_span=(0.05, 0.005), crank_variants=(1,),
                     fmu_models=("B", "D"), fmu_steps=(1e-3, 2.5e-3, 5e-3, 1e-2, 2e-2),
                     peer_meshes=((1, 2), (1, 4), (1, 8), (2, 8), (2, 16)),
                     peer_steps=(2.5e-3, 5e-3 / 3, 1e-3, 5e-4, 2.5e-4)),
    figures=FigureSettings(1.25e-4, history=HistoryFigure(
        "fig8", "rod_midpoint_deflection", ("A", "B", "C", "E"),
        "Fig. 8: slider-crank, connecting-rod midpoint deflection from its chord"),
        snapshots=SnapshotFigure("fig10", "B", "Fig. 10: slider-crank in motion, 0 to 1.6 s", SNAPSHOT_TIMES),
        paper_cpu=(("A", 1794), ("B", 204), ("C", 310), ("E", 9264))),
)
