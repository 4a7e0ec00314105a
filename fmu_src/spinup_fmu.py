"""Slave declarations: the spin-up beam (Simo & Vu-Quoc / Wu & Haug) as an FMI 2.0 co-simulation FMU.

Only declarations and data live here; the mapping is in fmu_src/runtime. The build bundles this
script with the imports below rewritten to per-FMU module names.

The beam and profile data (length, density, area, E, second_moment, omega_s, T_s) start at 0, which means
"the case's": Simo & Vu-Quoc's or Wu & Haug's values; a value set is used as given. <name>_in_use tells the
value in use.
"""
from fmu_src.runtime import (AncfSlaveBase, FmiError, array_output, calculated, chosen, int_param,
                             integrator_variables, real_input, real_output, real_param, str_param,
                             structural_param)
from fmu_src.runtime.build_data import record_cross_check, record_experiment
from ancf_model import checks
from ancf_model.forces import FORMULATIONS
from ancf_model.mechanisms import SPIN_UP_CASES, SPIN_UP_MODELS, fmu_record, spin_up
from ancf_model.mechanisms.models import resolve
from ancf_model.mechanisms.spin_up import DRIVES
from ancf_model.modes import MAX_MODES
from ancf_model.selection import fmu_selection

BUILD_DEFAULTS: dict = {}  # start-value overrides, written by build_fmu.py

#: the mechanism's facts (the record of the default case): DefaultExperiment, accuracy, no cross-check input
#: (the built-in Eq. 56 profile drives the hub)
_RECORD = fmu_record("SpinUp")
_CASE = _RECORD.name.rsplit("-", 1)[1]            # spin-up-<case>
_ACCURACY = _RECORD.fmu.accuracy
_DEFAULT = fmu_selection(_RECORD.name, _ACCURACY)   # the integrator settings of an explicit model letter
_SIMO = SPIN_UP_CASES["simo"]
_WU = SPIN_UP_CASES["wu"]
_MODEL_VAR = str_param("model", "auto", "auto (the cheapest measured configuration within accuracy for the case: "
                       "formulation, mesh, integrator step) or a model of the paper, A..E: formulation and mesh",
                       choices=("auto",) + tuple(SPIN_UP_MODELS[_CASE]))


def _case(key, unit, description, positive=True):
    """A beam or profile datum: 0 means the case's (simo | wu)."""
    text = f"{description}, 0: the case's (simo {_SIMO[key]:g}, wu {_WU[key]:g})"
    return chosen(real_param(key, 0.0, unit, text, positive=positive, nominal=_SIMO[key]),
                  lambda ctx: ctx.described[key], "the case")


class SpinUp(AncfSlaveBase):
    """Flexible beam on a hub spun up by a prescribed profile, a speed input or a torque input."""

    author = "cms-ancf-fmu"
    description = ("Spin-up of a flexible ANCF/CMA beam clamped to a hub: the built-in Eq. 56 profile, a "
                   "hub_speed_command input or a hub_torque input drives the hub.")
    default_experiment = record_experiment(_RECORD)

    make_system = staticmethod(spin_up)
    DEFAULT_INTEGRATOR = {"rho_inf": _DEFAULT.rho_inf, "h_max": _DEFAULT.h_max}
    #: with drive = torque the hub_drive_torque output is the hub_torque input
    INITIAL_DEPENDENCIES = {"hub_drive_torque": ("hub_torque",)}

    VARIABLES = (
        str_param("case", _CASE, "Data set: simo (Simo & Vu-Quoc) or wu (Wu & Haug); gives every beam and "
                  "profile datum left at 0", choices=tuple(sorted(SPIN_UP_CASES))),
        _MODEL_VAR,
        calculated(_MODEL_VAR, lambda ctx: ctx.mech["model"], "the selection for accuracy"),
        real_param("accuracy", _ACCURACY, "1", "With model = auto: the largest error allowed in the tip and midpoint "
                   "transverse deflections, max over the run relative to their peaks, against a converged "
                   "reference (the selection's load family: docs/selection/family.md)",
                   kwarg=None, positive=True, max=1.0),
        *chosen(str_param("formulation", "auto", "Elastic force formulation: pinned_frame, cma_average_strain, "
                          "cma_takahashi_shimizu, cma_nonlinear_strain or cma_constant_bending",
                          choices=("auto",) + tuple(sorted(FORMULATIONS))),
                lambda ctx: ctx.described["formulation"], "the model"),
        *chosen(int_param("elements", -1, "Elements of the beam (>= 1)", min=1),
                lambda ctx: ctx.described["counts"]["beam"][0], "the model"),
        *chosen(int_param("modes", -1, f"Modes per element (0..{MAX_MODES})", min=0, max=MAX_MODES),
                lambda ctx: ctx.described["counts"]["beam"][1], "the model"),
        str_param("drive", "profile", "Hub drive: profile (Eq. 56 with omega_s, T_s), speed (input "
                  "hub_speed_command) or torque (input hub_torque on a hub of inertia hub_inertia)",
                  choices=DRIVES),
        *_case("length", "m", "Beam length"),
        *_case("density", "kg/m3", "Mass density"),
        *_case("area", "m2", "Cross-section area"),
        *_case("E", "Pa", "Young's modulus"),
        *_case("second_moment", "m4", "Second moment of area"),
        *_case("omega_s", "rad/s", "Final hub speed of the Eq. 56 profile", positive=False),
        *_case("T_s", "s", "Spin-up time of the Eq. 56 profile"),
        real_param("hub_inertia", 1.0, "kg.m2", "Hub moment of inertia (drive = torque; must then be > 0)", min=0.0),
        real_param("damping", 0.0, "s", "Stiffness-proportional (Rayleigh) damping coefficient beta of the beam: "
                   "damping ratio beta w / 2 at each frequency w; 0: undamped, the paper's model", min=0.0,
                   nominal=1e-3),
        *integrator_variables("the selection for accuracy (model = auto) or the default", _DEFAULT.h_max),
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
        real_output("tip_transverse_deflection_error_estimate", "1",
                    "Estimated relative error of tip_transverse_deflection so far, against the converged response "
                    "to the drive as received (max over the run relative to the output's peak, as accuracy; "
                    "docs/error-estimate.md). The FMU logs a warning once when it passes accuracy",
                    nominal=0.01),
    )
    #: the FMI 3.0 build's: the deflected shape as an array of n_points elements (the library's outputs
    #: beam_deflection[k] with shape_points = n_points)
    FMI3_VARIABLES = (
        structural_param("n_points", 11, "Number of points of beam_deflection, the ends "
                         "included (2..1001); set it in "
                         "configuration mode", kwarg="shape_points", min=2, max=1001),
        array_output("beam_deflection", "m",
                     "Transverse deflection of the beam in the hub frame (as tip_transverse_deflection) at n_points "
                     "points equally spaced along the undeformed beam, root first: the first is 0 (the clamp), the "
                     "last is tip_transverse_deflection, the middle element of an odd n_points is "
                     "midpoint_transverse_deflection", "n_points", nominal=0.1),
    )
    BUILD_DEFAULTS = BUILD_DEFAULTS
    #: the default drive is the built-in profile: the inputs are unused (zero)
    CROSS_CHECK = record_cross_check(_RECORD, unused_inputs=("hub_speed_command", "hub_torque"))

    select = staticmethod(fmu_selection)
    ERROR_ESTIMATE = "tip_transverse_deflection"
    ESTIMATE_PHYSICAL = ("length", "density", "area", "E", "second_moment", "damping")

    @classmethod
    def estimate_configuration(cls, described):
        elements, modes = described["counts"]["beam"]
        return dict(formulation=described["formulation"], elements=elements, modes=modes)

    @classmethod
    def selection_name(cls, mech):
        return f"spin-up-{mech.get('case') or _CASE}"

    @classmethod
    def selection_mesh(cls, sel):
        return {"elements": sel.elements, "modes": sel.modes}

    @classmethod
    def resource_checks(cls, values, mech, integ, messages):
        data = dict(SPIN_UP_CASES[mech["case"]])
        data.update({k: mech[k] for k in data if mech.get(k) is not None})
        try:
            checks.check_beam_section("beam", data["length"], data["area"], data["second_moment"])
            _, counts = resolve(mech["model"], mech["formulation"], SPIN_UP_MODELS[mech["case"]],
                                {"beam": (mech["elements"], mech["modes"])})
            n = checks.beam_coordinates(*counts["beam"]) + 1
            checks.check_memory(n, f"elements = {counts['beam'][0]}, modes = {counts['beam'][1]}")
        except ValueError as exc:
            raise FmiError(f"SpinUp: {exc}") from None
