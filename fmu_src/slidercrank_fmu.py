"""Slave declarations: the paper's flexible slider-crank as an FMI 2.0 co-simulation FMU.

Only declarations and data live here; the mapping is in fmu_src/runtime. The build bundles this
script with the imports below rewritten to per-FMU module names.
"""
from fmu_src.runtime import (AncfSlaveBase, FmiError, array_output, calculated, chosen, int_param,
                             integrator_variables, real_input, real_output, real_param, str_param,
                             structural_param)
from fmu_src.runtime.build_data import record_cross_check, record_experiment
from fmu_src.runtime.status import WARNING
from ancf_model import checks
from ancf_model.forces import FORMULATIONS
from ancf_model.mechanisms import SLIDER_CRANK_MODELS, fmu_record, slider_crank
from ancf_model.mechanisms.models import resolve
from ancf_model.modes import MAX_MODES
from ancf_model.selection import fmu_selection

BUILD_DEFAULTS: dict = {}  # start-value overrides, written by build_fmu.py

#: the mechanism's facts: DefaultExperiment, accuracy, the cross-check input and its law (the paper's crank
#: torque, 0 after its cut). The DefaultExperiment step is stop time / 1000, the smallest interval fmpy uses
#: by default; a master holds the torque over each step (docs/stability.md).
_RECORD = fmu_record("SliderCrank")
_ACCURACY = _RECORD.fmu.accuracy
_DEFAULT = fmu_selection(_RECORD.name, _ACCURACY)     # the integrator settings of an explicit model letter
_MODEL = " the model"


def _make_system(**kwargs):
    return slider_crank(crank_torque="input", **kwargs)


_MODEL_VAR = str_param("model", "auto", "auto (the cheapest measured configuration within accuracy: formulation, "
                       "meshes, integrator step) or a model of the paper, A..E: formulation and mesh",
                       choices=("auto",) + tuple(SLIDER_CRANK_MODELS))


def _count(body, index):
    return lambda ctx: ctx.described["counts"][body][index]


class SliderCrank(AncfSlaveBase):
    """Flexible slider-crank mechanism (ANCF beam crank and connecting rod)."""

    author = "cms-ancf-fmu"
    description = "Flexible slider-crank mechanism with ANCF/CMA beam links, driven by a crank torque input."
    default_experiment = record_experiment(_RECORD)

    make_system = staticmethod(_make_system)
    DEFAULT_INTEGRATOR = {"rho_inf": _DEFAULT.rho_inf, "h_max": _DEFAULT.h_max}

    VARIABLES = (
        _MODEL_VAR,
        calculated(_MODEL_VAR, lambda ctx: ctx.mech["model"], "the selection for accuracy"),
        real_param("accuracy", _ACCURACY, "1", "With model = auto: the largest error allowed in rod_midpoint_deflection, "
                   "max over the run relative to its peak, against the converged response to the torque as the FMU "
                   "receives it (held over each communication step; the holding error is the master's choice of "
                   "step: docs/selection/family.md)", kwarg=None, positive=True,
                   max=1.0),
        *chosen(str_param("formulation", "auto", "Elastic force formulation: pinned_frame, cma_average_strain, "
                          "cma_takahashi_shimizu, cma_nonlinear_strain or cma_constant_bending",
                          choices=("auto",) + tuple(sorted(FORMULATIONS))),
                lambda ctx: ctx.described["formulation"], _MODEL),
        *chosen(int_param("crank_elements", -1, "Elements of the crank (>= 1)", min=1), _count("crank", 0), _MODEL),
        *chosen(int_param("crank_modes", -1, f"Modes per element of the crank (0..{MAX_MODES})", min=0,
                          max=MAX_MODES), _count("crank", 1), _MODEL),
        *chosen(int_param("rod_elements", -1, "Elements of the connecting rod (>= 1)", min=1), _count("rod", 0),
                _MODEL),
        *chosen(int_param("rod_modes", -1, f"Modes per element of the connecting rod (0..{MAX_MODES})", min=0,
                          max=MAX_MODES), _count("rod", 1), _MODEL),
        real_param("crank_length", 0.1524, "m", "Crank length (shorter than the rod for a full revolution)",
                   positive=True, nominal=0.1524),
        real_param("rod_length", 0.304, "m", "Connecting rod length", positive=True, nominal=0.304),
        real_param("area", 7.854e-5, "m2", "Cross-section area of both links", positive=True, nominal=7.854e-5),
        real_param("second_moment", 4.909e-10, "m4", "Second moment of area of both links", positive=True,
                   nominal=4.909e-10),
        real_param("density", 2770.0, "kg/m3", "Mass density of both links", positive=True, nominal=2770.0),
        real_param("E_crank", 1e9, "Pa", "Young's modulus of the crank", positive=True, nominal=1e9),
        real_param("E_rod", 5e7, "Pa", "Young's modulus of the connecting rod", positive=True, nominal=5e7),
        real_param("motor_inertia", 0.0, "kg.m2", "Inertia of a rigid motor rotor clamped to the crank root at "
                   "the ground pin (the torque then acts on it and crank_speed is its speed); 0: none, the "
                   "paper's model. A small gear motor referred to the crank: about 2.5e-3", min=0.0, nominal=1e-3),
        real_param("crank_damping", 0.0, "s", "Stiffness-proportional (Rayleigh) damping coefficient beta of the "
                   "crank: damping ratio beta w / 2 at each frequency w; 0: undamped, the paper's model", min=0.0,
                   nominal=1e-4),
        real_param("rod_damping", 0.0, "s", "Stiffness-proportional (Rayleigh) damping coefficient beta of the "
                   "connecting rod; 0: undamped, the paper's model", min=0.0, nominal=1e-4),
        *integrator_variables("the selection for accuracy (model = auto) or the default", _DEFAULT.h_max),
        real_input("crank_torque", "N.m", "Torque applied to the crank at the ground pivot", nominal=0.01),
        real_output("rod_midpoint_deflection", "m",
                    "Transverse deflection of the rod midpoint from the rod's chord (paper Fig. 8)", nominal=1e-3),
        real_output("crank_angle", "rad", "Crank angle", nominal=1.0),
        real_output("crank_speed", "rad/s", "Crank angular speed", nominal=5.0),
        real_output("slider_position", "m", "Slider position along the slide", nominal=0.4),
        real_output("slider_velocity", "m/s", "Slider velocity", nominal=0.5),
        real_output("rod_midpoint_deflection_error_estimate", "1",
                    "Estimated relative error of rod_midpoint_deflection so far, against the converged response to "
                    "the input as received (max over the run relative to the output's peak, as accuracy; "
                    "docs/error-estimate.md). The FMU logs a warning once when it passes accuracy",
                    nominal=0.01),
    )
    #: the FMI 3.0 build's: the deflected shape as an array of n_points elements (the library's outputs
    #: rod_deflection[k] with shape_points = n_points)
    FMI3_VARIABLES = (
        structural_param("n_points", 11, "Number of points of rod_deflection, the ends "
                         "included (2..1001); set it in "
                         "configuration mode", kwarg="shape_points", min=2, max=1001),
        array_output("rod_deflection", "m",
                     "Deflection of the connecting rod from its chord (the line through its two pins; as "
                     "rod_midpoint_deflection, paper Fig. 8) at n_points points equally spaced along the undeformed "
                     "rod, crank pin first: the ends are 0, the middle element of an odd n_points is "
                     "rod_midpoint_deflection", "n_points", nominal=1e-3),
    )
    BUILD_DEFAULTS = BUILD_DEFAULTS
    CROSS_CHECK = record_cross_check(_RECORD)

    select = staticmethod(fmu_selection)
    ERROR_ESTIMATE = "rod_midpoint_deflection"
    ESTIMATE_PHYSICAL = ("crank_length", "rod_length", "area", "second_moment", "density", "E_crank", "E_rod",
                         "motor_inertia", "crank_damping", "rod_damping")

    @classmethod
    def estimate_configuration(cls, described):
        (elements, modes), crank = described["counts"]["rod"], described["counts"]["crank"][0]
        return dict(formulation=described["formulation"], elements=elements, modes=modes, crank_elements=crank)

    @classmethod
    def selection_name(cls, mech):
        return _RECORD.name

    @classmethod
    def selection_mesh(cls, sel):
        return {"rod_elements": sel.elements, "rod_modes": sel.modes, "crank_elements": sel.crank_elements}

    @classmethod
    def resource_checks(cls, values, mech, integ, messages):
        try:
            for body in ("crank", "rod"):
                checks.check_beam_section(body, mech[f"{body}_length"], mech["area"], mech["second_moment"])
            _, counts = resolve(mech["model"], mech["formulation"], SLIDER_CRANK_MODELS,
                                {b: (mech[f"{b}_elements"], mech[f"{b}_modes"]) for b in ("crank", "rod")})
            n = sum(checks.beam_coordinates(*counts[b]) for b in ("crank", "rod"))
            checks.check_memory(n, ", ".join(f"{b}_elements = {counts[b][0]}, {b}_modes = {counts[b][1]}"
                                             for b in ("crank", "rod")))
        except ValueError as exc:
            raise FmiError(f"SliderCrank: {exc}") from None
        warning = checks.crank_revolution_warning(mech["crank_length"], mech["rod_length"])
        if warning:
            messages.append((WARNING, f"SliderCrank: {warning}"))
