"""The named signals of a model, and the values of its inputs: a leaf that ``system`` and ``control`` share.

A ``Signal`` names an input or an output (its unit, its description). ``HeldInputs`` keeps the inputs a
master sets: each set at a time t_set with a value u and a slope du/dt, so that between two settings
u(t) = u + du/dt (t - t_set) (held when the slope is 0; FMI's fmi2SetRealInputDerivatives otherwise).
"""
import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Signal:
    name: str
    unit: str
    description: str


class HeldInputs:
    """Input name -> value, slope and the time they were set at (``values``, ``slopes``, ``times``)."""

    def __init__(self):
        self.values, self.slopes, self.times = {}, {}, {}

    def add(self, name, value=0.0, t=0.0):
        self.values[name] = float(value)
        self.slopes[name] = 0.0
        self.times[name] = float(t)

    def set(self, name, value, derivative, t):
        """Set ``name`` to ``value`` at time t with slope ``derivative``; ValueError for an unknown name or a
        value or slope that is not finite."""
        if name not in self.values:
            raise ValueError(f"unknown input {name!r}; inputs are {list(self.values)}")
        value, derivative = float(value), float(derivative)
        if not math.isfinite(value):
            raise ValueError(f"input {name!r} must be finite, got {value!r}")
        if not math.isfinite(derivative):
            raise ValueError(f"the derivative of input {name!r} must be finite, got {derivative!r}")
        self.values[name], self.slopes[name], self.times[name] = value, derivative, t

    def value(self, name, t):
        """u + du/dt (t - t_set) of input ``name`` at time t."""
        return self.values[name] + self.slopes[name] * (t - self.times[name])

    def get_state(self):
        return dict(self.values), dict(self.slopes), dict(self.times)

    def set_state(self, state):
        values, slopes, times = state
        self.values.update(values)
        self.slopes.update(slopes)
        self.times.update(times)
