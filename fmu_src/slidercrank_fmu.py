"""pythonfmu slave: the paper's flexible slider-crank as an FMI 2.0 co-simulation FMU.

Only declarations and data live here; the mapping is in fmu_src/runtime. The build bundles this
script with the imports below rewritten to per-FMU module names.
"""
from pythonfmu import DefaultExperiment

from fmu_src.runtime import (AncfSlaveBase, CrossCheck, integrator_variables, int_param, real_input,
                             real_output, real_param, str_param)
from ancf_model.drives import crank_torque_law
from ancf_model.forces import FORMULATIONS
from ancf_model.integrators import METHODS
from ancf_model.mechanisms import SLIDER_CRANK_MODELS, slider_crank
from ancf_model.modes import MAX_MODES
from ancf_model.selection import FMU_DEFAULT_STEP, fmu_selection
from ancf_model.simulation import Simulation

BUILD_DEFAULTS: dict = {}  # start-value overrides, written by build_fmu.py
BUILD_EXPLICIT: tuple = ()  # names given at build time, written by build_fmu.py

_MODEL = "auto"     # the cheapest measured configuration within `accuracy` (ancf_model.selection.fmu_selection)
_ACCURACY = 0.03
_AUTO = fmu_selection("slider-crank", _ACCURACY)     # the start values of the derived parameters
_COUNTS = {"crank": (_AUTO.crank_elements, 0), "rod": (_AUTO.elements, _AUTO.modes)}
_FROM_MODEL = " (unless set: the model's; with model = auto, the selection's)"
_FROM_AUTO = " (unless set: with model = auto, the selection's)"
#: DefaultExperiment step: stop time / 1000, the smallest interval fmpy uses by default (it doubles a step
#: until there are at most 1000 intervals). A master holds the torque over each step: the shorter the step,
#: the closer the held torque to the law (docs/stability.md).
_STEP = FMU_DEFAULT_STEP["slider-crank"]
#: the paper's crank torque law, 0 after its cut at t_off: the input of the cross-check files
_TORQUE = crank_torque_law()


def _make_system(**kwargs):
    return slider_crank(crank_torque="input", **kwargs)


class SliderCrank(AncfSlaveBase):
    """Flexible slider-crank mechanism (ANCF beam crank and connecting rod)."""

    author = "cms-ancf-fmu"
    description = ("Flexible slider-crank mechanism with ANCF/CMA beam links, driven by a crank "
                   "torque input. Needs a Python host with numpy and numba.")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.6, step_size=_STEP, tolerance=1e-6)

    make_system = staticmethod(_make_system)
    Simulation = Simulation

    VARIABLES = (
        str_param("model", _MODEL, "auto (the cheapest measured configuration within accuracy: formulation, "
                  "meshes, integrator step) or a model of the paper, A..E: formulation and mesh",
                  choices=("auto",) + tuple(SLIDER_CRANK_MODELS)),
        real_param("accuracy", _ACCURACY, "1", "With model = auto: the largest error allowed, relative to the peak "
                   "of the rod midpoint deflection, crank angle and slider position over the paper's run "
                   "(measured against a converged reference; see README)", kwarg="", positive=True, max=1.0),
        str_param("formulation", _AUTO.formulation, "Elastic force formulation: pinned_frame, "
                  "cma_average_strain, cma_takahashi_shimizu, cma_nonlinear_strain or cma_constant_bending" + _FROM_MODEL,
                  choices=tuple(sorted(FORMULATIONS)), derived=True, in_use=lambda md: md["formulation"]),
        int_param("crank_elements", _COUNTS["crank"][0], "Elements of the crank" + _FROM_MODEL, min=1,
                  derived=True, in_use=lambda md: md["counts"]["crank"][0]),
        int_param("crank_modes", _COUNTS["crank"][1], "Modes per element of the crank" + _FROM_MODEL, min=0,
                  max=MAX_MODES, derived=True, in_use=lambda md: md["counts"]["crank"][1]),
        int_param("rod_elements", _COUNTS["rod"][0], "Elements of the connecting rod" + _FROM_MODEL, min=1,
                  derived=True, in_use=lambda md: md["counts"]["rod"][0]),
        int_param("rod_modes", _COUNTS["rod"][1], "Modes per element of the connecting rod" + _FROM_MODEL, min=0,
                  max=MAX_MODES, derived=True, in_use=lambda md: md["counts"]["rod"][1]),
        real_param("crank_length", 0.1524, "m", "Crank length", positive=True, nominal=0.1524),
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
        *integrator_variables(h_max=_AUTO.h_max, methods=METHODS, rho_inf=_AUTO.rho_inf, derived=_FROM_AUTO),
        real_input("crank_torque", "N.m", "Torque applied to the crank at the ground pivot", nominal=0.01),
        real_output("rod_midpoint_deflection", "m",
                    "Transverse deflection of the rod midpoint from the rod's chord (paper Fig. 8)", nominal=1e-3),
        real_output("crank_angle", "rad", "Crank angle", nominal=1.0),
        real_output("crank_speed", "rad/s", "Crank angular speed", nominal=5.0),
        real_output("slider_position", "m", "Slider position along the slide", nominal=0.4),
        real_output("slider_velocity", "m/s", "Slider velocity", nominal=0.5),
    )
    BUILD_DEFAULTS = BUILD_DEFAULTS
    BUILD_EXPLICIT = BUILD_EXPLICIT
    CROSS_CHECK = CrossCheck(inputs=lambda t: {"crank_torque": _TORQUE(t)}, events=(_TORQUE.t_off,))

    select = staticmethod(fmu_selection)

    def _selection_name(self, mech):
        return "slider-crank"

    def _selection_mesh(self, sel):
        return {"rod_elements": sel.elements, "rod_modes": sel.modes, "crank_elements": sel.crank_elements}
