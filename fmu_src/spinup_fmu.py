"""pythonfmu slave: the spin-up beam (Simo & Vu-Quoc / Wu & Haug) as an FMI 2.0 co-simulation FMU.

Only declarations live here; the mapping is in ancf_fmu_base. build_fmu.py bundles this
script with the imports below rewritten to per-FMU module names.
"""
from pythonfmu import DefaultExperiment

from ancf_fmu_base import (AncfSlaveBase, integrator_variables, int_param, real_input,
                           real_output, real_param, str_param)
from ancf_model.mechanisms import spin_up
from ancf_model.simulation import Simulation

BUILD_DEFAULTS: dict = {}  # start-value overrides, written by build_fmu.py

_CASE = " (0 = the case's default)"


class SpinUp(AncfSlaveBase):
    """Flexible beam on a hub spun up by a prescribed profile, a speed input or a torque input."""

    author = "ancf_model"
    description = ("Spin-up of a flexible ANCF/CMA beam clamped to a hub: the built-in Eq. 56 "
                   "profile, a hub_speed input or a hub_torque input drives the hub. Needs a "
                   "Python host with numpy and scipy.")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-2)

    make_system = staticmethod(spin_up)
    Simulation = Simulation

    VARIABLES = (
        str_param("case", "simo", "Data set: simo (Simo & Vu-Quoc) or wu (Wu & Haug)"),
        # D at h_max = 5 ms: the cheapest model within 3 % of the converged outputs; B is 3.7 % off (README)
        str_param("model", "D", "Model of the paper, A..E (used when formulation is empty)"),
        str_param("formulation", "", "Elastic force formulation: pinned_frame, cma_average_strain, "
                  "cma_takahashi_shimizu or cma_nonlinear_strain; empty = given by model",
                  none_value=""),
        int_param("elements", -1, "Elements of the beam (-1 = the model's default)", none_value=-1),
        int_param("modes", -1, "Modes per element (-1 = the model's default)", none_value=-1),
        str_param("drive", "profile", "Hub drive: profile (Eq. 56 with omega_s, T_s), speed (input "
                  "hub_speed_command) or torque (input hub_torque on a hub of inertia hub_inertia)"),
        real_param("length", 0.0, "m", "Beam length" + _CASE, none_value=0.0),
        real_param("density", 0.0, "kg/m3", "Mass density" + _CASE, none_value=0.0),
        real_param("area", 0.0, "m2", "Cross-section area" + _CASE, none_value=0.0),
        real_param("E", 0.0, "Pa", "Young's modulus" + _CASE, none_value=0.0),
        real_param("second_moment", 0.0, "m4", "Second moment of area" + _CASE, none_value=0.0),
        real_param("omega_s", 0.0, "rad/s", "Final hub speed of the Eq. 56 profile" + _CASE, none_value=0.0),
        real_param("T_s", 0.0, "s", "Spin-up time of the Eq. 56 profile" + _CASE, none_value=0.0),
        real_param("hub_inertia", 1.0, "kg.m2", "Hub moment of inertia (drive = torque)"),
        *integrator_variables(h_max=5e-3),
        real_input("hub_speed_command", "rad/s", "Prescribed hub angular speed (used when drive = speed; "
                   "library input hub_speed, renamed because hub_speed is an output)", lib_name="hub_speed"),
        real_input("hub_torque", "N.m", "Torque on the hub (used when drive = torque)"),
        real_output("tip_transverse_deflection", "m", "Transverse tip deflection in the hub frame"),
        real_output("tip_longitudinal_deflection", "m", "Longitudinal tip deflection in the hub frame"),
        real_output("midpoint_transverse_deflection", "m", "Transverse midpoint deflection in the hub frame"),
        real_output("hub_angle", "rad", "Hub angle"),
        real_output("hub_speed", "rad/s", "Hub angular speed"),
        real_output("hub_drive_torque", "N.m", "Torque the prescribed hub motion needs (for a motor controller)"),
    )
    BUILD_DEFAULTS = BUILD_DEFAULTS
