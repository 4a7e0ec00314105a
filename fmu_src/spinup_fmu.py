"""pythonfmu slave: the spin-up beam (Simo & Vu-Quoc / Wu & Haug) as an FMI 2.0 co-simulation FMU.

Only declarations and data live here; the mapping is in fmu_src/runtime. The build bundles this
script with the imports below rewritten to per-FMU module names.

The start values of the beam and profile data are the Simo & Vu-Quoc case's. With case = "wu", every one
of them that keeps its start value takes the Wu & Haug value; one set to another value is used as given.
"""
from pythonfmu import DefaultExperiment

from fmu_src.runtime import (AncfSlaveBase, CrossCheck, integrator_variables, int_param, real_input,
                             real_output, real_param, str_param)
from ancf_model.forces import FORMULATIONS
from ancf_model.integrators import METHODS
from ancf_model.mechanisms import SPIN_UP_CASES, SPIN_UP_MODELS, spin_up
from ancf_model.mechanisms.spin_up import DRIVES
from ancf_model.modes import MAX_MODES
from ancf_model.selection import fmu_selection
from ancf_model.simulation import Simulation

BUILD_DEFAULTS: dict = {}  # start-value overrides, written by build_fmu.py
BUILD_EXPLICIT: tuple = ()  # names given at build time, written by build_fmu.py

_CASE = "simo"
_MODEL = "auto"     # the cheapest measured configuration within `accuracy` (ancf_model.selection.fmu_selection)
_ACCURACY = 0.03
_AUTO = fmu_selection(f"spin-up-{_CASE}", _ACCURACY)     # the start values of the derived parameters
_DATA = SPIN_UP_CASES[_CASE]
_COUNTS = (_AUTO.elements, _AUTO.modes)
_FROM_CASE = " (unless set: the case's; start value: Simo & Vu-Quoc)"
_FROM_MODEL = " (unless set: the model's for the case; with model = auto, the selection's)"
_FROM_AUTO = " (unless set: with model = auto, the selection's for the case)"


def _case(key, unit, description, **kw):
    return real_param(key, _DATA[key], unit, description + _FROM_CASE, derived=True, nominal=_DATA[key],
                      in_use=lambda md: md[key], **kw)


class SpinUp(AncfSlaveBase):
    """Flexible beam on a hub spun up by a prescribed profile, a speed input or a torque input."""

    author = "cms-ancf-fmu"
    description = ("Spin-up of a flexible ANCF/CMA beam clamped to a hub: the built-in Eq. 56 "
                   "profile, a hub_speed input or a hub_torque input drives the hub. Needs a "
                   "Python host with numpy and numba.")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-2, tolerance=1e-6)

    make_system = staticmethod(spin_up)
    Simulation = Simulation
    #: initial outputs that depend on an input (besides the parameters): with drive = torque the
    #: hub_drive_torque output is the hub_torque input
    INITIAL_DEPENDENCIES = {"hub_drive_torque": ("hub_torque",)}

    VARIABLES = (
        str_param("case", _CASE, "Data set: simo (Simo & Vu-Quoc) or wu (Wu & Haug); sets every beam and "
                  "profile parameter that keeps its start value", choices=tuple(sorted(SPIN_UP_CASES))),
        str_param("model", _MODEL, "auto (the cheapest measured configuration within accuracy for the case: "
                  "formulation, mesh, integrator step) or a model of the paper, A..E: formulation and mesh",
                  choices=("auto",) + tuple(SPIN_UP_MODELS[_CASE])),
        real_param("accuracy", _ACCURACY, "1", "With model = auto: the largest error allowed, relative to the peak "
                   "of the tip transverse and longitudinal deflections and the drive torque over the paper's run "
                   "with the Eq. 56 profile (measured against a converged reference; see README)", kwarg="",
                   positive=True, max=1.0),
        str_param("formulation", _AUTO.formulation, "Elastic force formulation: pinned_frame, "
                  "cma_average_strain, cma_takahashi_shimizu, cma_nonlinear_strain or cma_constant_bending" + _FROM_MODEL,
                  choices=tuple(sorted(FORMULATIONS)), derived=True, in_use=lambda md: md["formulation"]),
        int_param("elements", _COUNTS[0], "Elements of the beam" + _FROM_MODEL, min=1, derived=True,
                  in_use=lambda md: md["counts"]["beam"][0]),
        int_param("modes", _COUNTS[1], "Modes per element" + _FROM_MODEL, min=0, max=MAX_MODES, derived=True,
                  in_use=lambda md: md["counts"]["beam"][1]),
        str_param("drive", "profile", "Hub drive: profile (Eq. 56 with omega_s, T_s), speed (input "
                  "hub_speed_command) or torque (input hub_torque on a hub of inertia hub_inertia)",
                  choices=DRIVES),
        _case("length", "m", "Beam length", positive=True),
        _case("density", "kg/m3", "Mass density", positive=True),
        _case("area", "m2", "Cross-section area", positive=True),
        _case("E", "Pa", "Young's modulus", positive=True),
        _case("second_moment", "m4", "Second moment of area", positive=True),
        _case("omega_s", "rad/s", "Final hub speed of the Eq. 56 profile"),
        _case("T_s", "s", "Spin-up time of the Eq. 56 profile", positive=True),
        real_param("hub_inertia", 1.0, "kg.m2", "Hub moment of inertia (drive = torque; must then be > 0)", min=0.0),
        real_param("damping", 0.0, "s", "Stiffness-proportional (Rayleigh) damping coefficient beta of the beam: "
                   "damping ratio beta w / 2 at each frequency w; 0: undamped, the paper's model", min=0.0,
                   nominal=1e-3),
        *integrator_variables(h_max=_AUTO.h_max, methods=METHODS, rho_inf=_AUTO.rho_inf, derived=_FROM_AUTO),
        real_input("hub_speed_command", "rad/s", "Prescribed hub angular speed (used when drive = speed; "
                   "library input hub_speed, renamed because hub_speed is an output)", lib_name="hub_speed",
                   nominal=5.0),
        real_input("hub_torque", "N.m", "Torque on the hub (used when drive = torque)", nominal=300.0),
        real_output("tip_transverse_deflection", "m", "Transverse tip deflection in the hub frame", nominal=0.5),
        real_output("tip_longitudinal_deflection", "m", "Longitudinal tip deflection in the hub frame",
                    nominal=0.01),
        real_output("midpoint_transverse_deflection", "m", "Transverse midpoint deflection in the hub frame",
                    nominal=0.2),
        real_output("hub_angle", "rad", "Hub angle", nominal=100.0),
        real_output("hub_speed", "rad/s", "Hub angular speed", nominal=5.0),
        real_output("hub_drive_torque", "N.m", "Torque the prescribed hub motion needs (for a motor controller)",
                    nominal=300.0),
    )
    BUILD_DEFAULTS = BUILD_DEFAULTS
    BUILD_EXPLICIT = BUILD_EXPLICIT
    #: the default drive is the built-in profile: the inputs are unused (zero)
    CROSS_CHECK = CrossCheck(inputs=lambda t: {"hub_speed_command": 0.0, "hub_torque": 0.0})

    select = staticmethod(fmu_selection)

    def _selection_name(self, mech):
        return f"spin-up-{mech.get('case') or _CASE}"

    def _selection_mesh(self, sel):
        return {"elements": sel.elements, "modes": sel.modes}
