"""pythonfmu slave: the paper's flexible slider-crank as an FMI 2.0 co-simulation FMU.

Only declarations live here; the mapping is in ancf_fmu_base. build_fmu.py bundles this
script with the imports below rewritten to per-FMU module names.
"""
from pythonfmu import DefaultExperiment

from ancf_fmu_base import (AncfSlaveBase, integrator_variables, int_param, real_input,
                           real_output, real_param, str_param)
from ancf_model.mechanisms import slider_crank
from ancf_model.simulation import Simulation

BUILD_DEFAULTS: dict = {}  # start-value overrides, written by build_fmu.py


def _make_system(**kwargs):
    return slider_crank(crank_torque="input", **kwargs)


class SliderCrank(AncfSlaveBase):
    """Flexible slider-crank mechanism (ANCF beam crank and connecting rod)."""

    author = "ancf_model"
    description = ("Flexible slider-crank mechanism with ANCF/CMA beam links, driven by a crank "
                   "torque input. Needs a Python host with numpy and scipy.")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.6, step_size=1e-2)

    make_system = staticmethod(_make_system)
    Simulation = Simulation

    VARIABLES = (
        # B at h_max = 1 ms: the cheapest model within 3 % of the converged rod deflection (README)
        str_param("model", "B", "Model of the paper, A..E (used when formulation is empty)"),
        str_param("formulation", "", "Elastic force formulation: pinned_frame, cma_average_strain, "
                  "cma_takahashi_shimizu or cma_nonlinear_strain; empty = given by model",
                  none_value=""),
        int_param("crank_elements", -1, "Elements of the crank (-1 = the model's default)", none_value=-1),
        int_param("crank_modes", -1, "Modes per element of the crank (-1 = the model's default)", none_value=-1),
        int_param("rod_elements", -1, "Elements of the connecting rod (-1 = the model's default)", none_value=-1),
        int_param("rod_modes", -1, "Modes per element of the connecting rod (-1 = the model's default)",
                  none_value=-1),
        real_param("crank_length", 0.1524, "m", "Crank length"),
        real_param("rod_length", 0.304, "m", "Connecting rod length"),
        real_param("area", 7.854e-5, "m2", "Cross-section area of both links"),
        real_param("second_moment", 4.909e-10, "m4", "Second moment of area of both links"),
        real_param("density", 2770.0, "kg/m3", "Mass density of both links"),
        real_param("E_crank", 1e9, "Pa", "Young's modulus of the crank"),
        real_param("E_rod", 5e7, "Pa", "Young's modulus of the connecting rod"),
        *integrator_variables(h_max=1e-3),
        real_input("crank_torque", "N.m", "Torque applied to the crank at the ground pivot"),
        real_output("rod_midpoint_deflection", "m",
                    "Transverse deflection of the rod midpoint from the rod's chord (paper Fig. 8)"),
        real_output("crank_angle", "rad", "Crank angle"),
        real_output("crank_speed", "rad/s", "Crank angular speed"),
        real_output("slider_position", "m", "Slider position along the slide"),
        real_output("slider_velocity", "m/s", "Slider velocity"),
    )
    BUILD_DEFAULTS = BUILD_DEFAULTS
