"""Slave declarations: a sampled PI speed controller (ancf_model.control) as an FMI 2.0 co-simulation FMU.

Only declarations and data live here; the law is ancf_model.control.pi_sample (the one the library's
monolithic SpeedControl uses), the FMI mapping is in fmu_src/runtime. The build bundles this script with the
imports below rewritten to per-FMU module names.

fmi2DoStep(t, h) samples the inputs at t and holds the command until t + h; the torque output is that
command (0 before the first step), so setting an input changes the output only at the next fmi2DoStep:
no output depends directly on an input (modelDescription.xml says so). A Gauss-Seidel master that steps
the controller first gives the plant the command sampled from its output at t, for the same step (no
delay: the monolithic loop sampled at t); a Jacobi master gives it one step later (docs/cosimulation.md).
The default gains close a stable loop around SliderCrank at its defaults.
"""
from pythonfmu import DefaultExperiment

from fmu_src.runtime import AncfSlaveBase, SspSystem, int_param, real_input, real_output, real_param, str_param
from ancf_model.control import (MAX_FILTER_ORDER, SETPOINT_PROFILE_DEFAULTS, SETPOINT_SOURCES,
                                SPEED_CONTROL_DEFAULTS, speed_controller)
from ancf_model.mechanisms import fmu_record

BUILD_DEFAULTS: dict = {}  # start-value overrides, written by build_fmu.py

_GAINS = SPEED_CONTROL_DEFAULTS
_PROFILE = SETPOINT_PROFILE_DEFAULTS
#: the spin_up setpoint's defaults: the Eq. 56 profile of the SpinUp FMU's record
_SPIN_UP = next(law for law in fmu_record("SpinUp").loads if law.law == "SpinUpProfile").kwargs
_STOP = 40.0


class SpeedController(AncfSlaveBase):
    """Sampled PI speed controller with a measurement filter, a torque limit and anti-windup."""

    author = "cms-ancf-fmu"
    description = ("PI speed controller (filter of first-order stages on the measured speed, torque limit with "
                   "conditional-integration anti-windup), sampled at every communication point. Its defaults "
                   "close the speed loop of the SliderCrank FMU at its defaults.")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=_STOP, step_size=1e-3)

    make_system = staticmethod(speed_controller)
    FAMILY = "controller"

    VARIABLES = (
        real_param("kp", _GAINS["kp"], "N.m.s/rad", "Proportional gain", min=0.0, nominal=_GAINS["kp"]),
        real_param("ki", _GAINS["ki"], "N.m/rad", "Integral gain", min=0.0, nominal=_GAINS["ki"]),
        real_param("t_filter", _GAINS["t_filter"], "s", "Time constant of each first-order stage of the filter on "
                   "the measured speed (0: no filter)", min=0.0, nominal=_GAINS["t_filter"]),
        int_param("filter_order", _GAINS["filter_order"], "Number of first-order stages of the measurement filter, "
                  "1 / (1 + t_filter s)^filter_order", min=1, max=MAX_FILTER_ORDER),
        real_param("torque_limit", _GAINS["limit"], "N.m", "Largest torque command (+-); the integral stops "
                   "while the command is limited (anti-windup)", kwarg="limit", positive=True,
                   nominal=_GAINS["limit"]),
        str_param("setpoint", "profile", "Setpoint: profile (ramp to speed_1 over ramp_time, hold, speed_2 from "
                  "step_time on), spin_up (the speed of Eq. 56 with omega_s, T_s) or input (speed_setpoint)",
                  choices=SETPOINT_SOURCES),
        real_param("speed_1", _PROFILE["level_1"], "rad/s", "First level of the setpoint profile", kwarg="level_1",
                   nominal=_PROFILE["level_1"]),
        real_param("ramp_time", _PROFILE["ramp_time"], "s", "Duration of the ramp from 0 to speed_1",
                   positive=True, nominal=_PROFILE["ramp_time"]),
        real_param("speed_2", _PROFILE["level_2"], "rad/s", "Second level of the setpoint profile", kwarg="level_2",
                   nominal=_PROFILE["level_2"]),
        real_param("step_time", _PROFILE["step_time"], "s", "Time of the step to speed_2 (>= ramp_time)",
                   min=0.0, nominal=_PROFILE["step_time"]),
        real_param("omega_s", _SPIN_UP["omega_s"], "rad/s", "Final speed of the Eq. 56 spin-up setpoint",
                   nominal=_SPIN_UP["omega_s"]),
        real_param("T_s", _SPIN_UP["T_s"], "s", "Spin-up time of the Eq. 56 setpoint", positive=True,
                   nominal=_SPIN_UP["T_s"]),
        real_input("speed_setpoint", "rad/s", "Speed setpoint (used when setpoint = input)", nominal=5.0),
        real_input("measured_speed", "rad/s", "Measured speed (SliderCrank's crank_speed)", nominal=5.0),
        real_output("torque", "N.m", "Torque command sampled at the start of the last step and held over it "
                    "(0 before the first step)", nominal=0.01),
    )
    BUILD_DEFAULTS = BUILD_DEFAULTS
    #: the speed loop around SliderCrank (no cross-check files: the controller has no mechanism to check)
    SSP_SYSTEMS = (SspSystem(
        name="SliderCrankSpeedControl",
        description="PI speed controller (SpeedController.fmu) closing the crank-speed loop of the flexible "
                    "slider-crank (SliderCrank.fmu)",
        components=("SpeedController", "SliderCrank"),
        connections=(("SliderCrank", "crank_speed", "SpeedController", "measured_speed"),
                     ("SpeedController", "torque", "SliderCrank", "crank_torque")),
        stop_time=_STOP),)
