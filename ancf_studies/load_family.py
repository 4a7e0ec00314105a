"""The load family of model selection: how masters drive the FMUs, in one place.

Every load is a ``Load``: a label, its shape, its split ("training": the selection's data; "held-out":
never seen by the selection, only to check it) and what drives the FMU (SliderCrank: the ``crank_torque``
input, a function of t sampled at every communication point and held over the step, as ``fmpy simulate``
does; SpinUp: its built-in hub drive law, Eq. 56, with the parameters of the load).

The slider-crank's amplitudes are multiples ``a`` of the paper's peak torque ``M0`` (``record.loads``:
0.01 N m), from 0.2 to 3, for as long as the soft rod's midpoint deflection stays within about a tenth of
its length: a sustained torque of 2.5 M0 or the paper's law at 3 M0 bend it far more, where neither the
grid's configurations nor the reference converge to a few per cent, so large amplitudes come as short
pulses. Its elastic modes start low (the soft rod's first bending mode is a few Hz, the
crank's a few tens of Hz), so the sinusoids span 1 .. 30 Hz. The split is by shape, not by seed: the
held-out loads are smooth pulses, chirps, pulse trains, a torque reversal, a short kick and a closed loop
on another setpoint profile, none of which is in the training family. For the spin-up the training laws are
Eq. 56 at several final speeds and spin-up times and the held-out ones are Eq. 56 at other rates and peaks
(its FMU has no other built-in law).

A closed-loop torque is the command of the speed controller (``ancf_model.control``, the SpeedController
FMU's PI law with its default gains) closed around the flexible slider-crank (Model E, 4 rod elements) in
one monolithic run (the law sampled at every internal step), recorded and replayed as a function of t.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Callable, Dict, Optional, Tuple

import numpy as np

from ancf_model.control import SPEED_CONTROL_DEFAULTS
from ancf_model.drives import RampStep, crank_torque_law
from ancf_model.mechanisms import RECORDS

TRAINING, HELD_OUT = "training", "held-out"
#: the paper's peak crank torque [N m]
M0 = dict(RECORDS["slider-crank"].loads[0].parameters)["amplitude"]
#: the span of a slider-crank load [s] (the FMU's DefaultExperiment)
T_END = RECORDS["slider-crank"].fmu.stop_time


@dataclass(frozen=True)
class Load:
    """One load of the family: ``torque`` (slider-crank: a function of t [N m]) or ``params`` (spin-up:
    the mechanism's keyword arguments of its drive law)."""
    label: str
    shape: str
    split: str
    mechanism: str
    amplitude: float = 1.0                        # the multiple of the paper's peak (slider-crank)
    torque: Optional[Callable[[float], float]] = field(default=None, compare=False, repr=False)
    params: Tuple[Tuple[str, float], ...] = ()

    @property
    def kwargs(self) -> dict:
        """The mechanism's keyword arguments of this load."""
        return {"crank_torque": self.torque} if self.torque is not None else dict(self.params)


# ------------------------------------------------------------------ slider-crank torque shapes
def paper(a):
    law = crank_torque_law(amplitude=a * M0)
    return lambda t: float(law(t))


def step_cut(a, t_off):
    return lambda t: a * M0 if t < t_off else 0.0


def sustained(a):
    return lambda t: a * M0


def ramp(a, t_ramp):
    return lambda t: a * M0 * min(max(t, 0.0) / t_ramp, 1.0)


def biased_sine(a, f):
    return lambda t: a * M0 * 0.5 * (1.0 - math.cos(2.0 * math.pi * f * t))


def smooth_pulse(a, t_rise, t_off):
    """0 -> a M0 with a cosine edge over t_rise, back to 0 with one from t_off."""
    def law(t):
        if t < t_rise:
            return a * M0 * 0.5 * (1.0 - math.cos(math.pi * t / t_rise))
        if t < t_off:
            return a * M0
        if t < t_off + t_rise:
            return a * M0 * 0.5 * (1.0 + math.cos(math.pi * (t - t_off) / t_rise))
        return 0.0
    return law


def chirp(a, f0, f1, t_end=T_END):
    """a M0 (1 - cos phase) / 2, the frequency swept linearly from f0 to f1 over t_end."""
    k = (f1 - f0) / t_end
    return lambda t: a * M0 * 0.5 * (1.0 - math.cos(2.0 * math.pi * (f0 * t + 0.5 * k * t * t)))


def pulse_train(a, period, duty):
    return lambda t: a * M0 if (t % period) < duty * period else 0.0


def reversal(a, t_switch, t_off):
    return lambda t: a * M0 if t < t_switch else (-a * M0 if t < t_off else 0.0)


def kick(a, tau):
    return lambda t: a * M0 * math.exp(-t / tau)


@functools.lru_cache(maxsize=None)
def closed_loop_torque(level_1, ramp_time, level_2, step_time, limit_factor):
    """The speed controller's command (default gains, torque limit ``limit_factor`` M0) closed around the
    slider-crank (Model E, 4 rod elements, h = 0.25 ms) on a ramp-hold-step setpoint: (t, torque)."""
    from ancf_model.mechanisms import slider_crank
    from ancf_model.simulation import Simulation
    gains = dict(SPEED_CONTROL_DEFAULTS, limit=limit_factor * M0)
    system = slider_crank("E", rod_elements=4, speed_control=dict(
        setpoint=RampStep(level_1, ramp_time, level_2, step_time), **gains))
    out = Simulation(system, h_max=2.5e-4, rho_inf=0.7).run(T_END, dt_out=2.5e-4)
    return np.asarray(out["t"]), np.asarray(out["control_torque"])


def closed_loop(level_1, ramp_time, level_2, step_time, limit_factor):
    def law(t):
        ts, us = closed_loop_torque(level_1, ramp_time, level_2, step_time, limit_factor)
        return float(np.interp(t, ts, us))
    return law


def _sc(label, shape, split, a, torque):
    return Load(label, shape, split, "slider-crank", a, torque)


def slider_crank_family():
    """The slider-crank's loads: (label, shape, split, amplitude, torque law)."""
    return (
        _sc("paper x0.2", "paper law", TRAINING, 0.2, paper(0.2)),
        _sc("paper x1", "paper law", TRAINING, 1.0, paper(1.0)),
        _sc("paper x2", "paper law", TRAINING, 2.0, paper(2.0)),
        _sc("step-cut x0.5 at 0.5 s", "step and cut", TRAINING, 0.5, step_cut(0.5, 0.5)),
        _sc("step-cut x3 at 0.2 s", "step and cut", TRAINING, 3.0, step_cut(3.0, 0.2)),
        _sc("sustained x1", "sustained", TRAINING, 1.0, sustained(1.0)),
        _sc("ramp x0.5 over 1 s", "ramp", TRAINING, 0.5, ramp(0.5, 1.0)),
        _sc("ramp x1.5 over 1.2 s", "ramp", TRAINING, 1.5, ramp(1.5, 1.2)),
        _sc("sine x1 1 Hz", "sinusoid", TRAINING, 1.0, biased_sine(1.0, 1.0)),
        _sc("sine x1 6 Hz", "sinusoid", TRAINING, 1.0, biased_sine(1.0, 6.0)),
        _sc("sine x0.5 30 Hz", "sinusoid", TRAINING, 0.5, biased_sine(0.5, 30.0)),
        _sc("closed loop ramp to 6 rad/s", "closed loop, ramp setpoint", TRAINING, 1.0, closed_loop(6.0, 0.8, 8.0, 1.2, 1.0)),
        # held out: other shapes
        _sc("smooth pulse x1.5", "smooth pulse", HELD_OUT, 1.5, smooth_pulse(1.5, 0.1, 0.9)),
        _sc("chirp x1.2 0.5-20 Hz", "chirp", HELD_OUT, 1.2, chirp(1.2, 0.5, 20.0)),
        _sc("pulse train x0.8 0.4 s", "pulse train", HELD_OUT, 0.8, pulse_train(0.8, 0.4, 0.5)),
        _sc("reversal x2.5", "reversal", HELD_OUT, 2.5, reversal(2.5, 0.6, 1.2)),
        _sc("kick x3 50 ms", "kick", HELD_OUT, 3.0, kick(3.0, 0.05)),
        _sc("closed loop 10 then 5 rad/s", "closed loop, step-down setpoint", HELD_OUT, 2.0, closed_loop(10.0, 0.05, 5.0, 0.8, 2.0)),
    )


# ------------------------------------------------------------------ spin-up drive laws
def spin_up_family(case="simo"):
    """The spin-up's loads: Eq. 56 with (omega_s [rad/s], T_s [s]); the paper's is (6, 15) for Simo & Vu-Quoc
    and (4, 15) for Wu & Haug (``SPIN_UP_CASES``): 0.2 to 3 times its final speed, faster and slower ramps."""
    from ancf_model.mechanisms import SPIN_UP_CASES
    w, ts = SPIN_UP_CASES[case]["omega_s"], SPIN_UP_CASES[case]["T_s"]
    name = f"spin-up-{case}"
    train = ((1.0, 1.0), (0.2, 1.0), (2.0, 1.0), (1.0, 0.5), (0.5, 0.3))
    held = ((1.5, 0.7), (0.7, 1.0 / 3.0), (1.2, 1.3))
    return tuple(Load(f"omega_s x{fw:g}, T_s x{ft:.2g}", "Eq. 56", split, name, fw,
                      params=(("omega_s", fw * w), ("T_s", ft * ts)))
                 for split, grid in ((TRAINING, train), (HELD_OUT, held)) for fw, ft in grid)


def family(mechanism) -> Tuple[Load, ...]:
    """Every load of ``mechanism`` (slider-crank, spin-up-simo, spin-up-wu)."""
    if mechanism == "slider-crank":
        return slider_crank_family()
    if mechanism.startswith("spin-up-"):
        return spin_up_family(mechanism.rsplit("-", 1)[1])
    raise ValueError(f"mechanism must be slider-crank, spin-up-simo or spin-up-wu, got {mechanism!r}")


#: the load of each mechanism that is its record's nominal run (the paper's torque law; Eq. 56 at the paper's
#: speed and spin-up time): the run the FMUs' error estimate is calibrated on
NOMINAL = {"slider-crank": "paper x1", "spin-up-simo": "omega_s x1, T_s x1", "spin-up-wu": "omega_s x1, T_s x1"}


def split(mechanism, which) -> Dict[str, Load]:
    """label -> load of one split ("training" or "held-out")."""
    return {ld.label: ld for ld in family(mechanism) if ld.split == which}
