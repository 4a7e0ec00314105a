"""A run-time estimate of the relative error of one output: ``OutputErrorEstimate``.

The estimate is of the error a lightly damped, oscillating response accumulates: a phase error. A
component of the output that oscillates at frequency w with amplitude A and whose period the model gets
wrong by the relative amount eps(w) drifts in phase by w eps t, so its error grows as eps(w) w A t. Two
sources of eps are counted, both of the form c w^2:

* time discretisation: generalised-alpha's relative period error, eps_t = c_t (w h)^2 for the step h
  (``period_error_coefficient``, from the method's amplification matrix);
* the beam mesh: the dispersion of the cubic Hermite element with consistent mass, eps_s = (k l)^4 / 1440
  for the element length l and the bending wavenumber k = sqrt(w / c), c = sqrt(E I / rho A), i.e.
  eps_s = c_s w^2 with c_s = l^4 / (1440 c^2) (``hermite_dispersion_coefficient``).

With eps = (c_t h^2 + c_s) w^2 the growth eps w A summed over the components is (c_t h^2 + c_s) times the
output's third time derivative in absolute value: the estimate accumulates (c_t h^2 + c_s) |d(y'')| over
the samples of the output (y'' from its second differences) and divides by the largest |y| so far. y'' is
low-passed first (two first-order stages at w_c = 0.5 / max(h, sample spacing)): a component the step does
not resolve (w h > 1/2) has a phase error of order one, so its error saturates at twice its (small)
amplitude instead of growing; without the filter those components, not the response, would set the
estimate.

What it does not cover: the error of the formulation itself (an approximate strain measure, the axial and
bending coupling), which is neither a mesh nor a time-step effect; the mesh term of elements with modes
(it is counted for conventional cubic elements only); and the error of holding an input over a
communication step, which is estimated apart (``held_step``, ``held_input_cost``). docs/error-estimate.md
states how the method was chosen and where it holds.
"""
from __future__ import annotations

import math

import numpy as np

from .compiled.jit import njit

#: relative cut-off of the low-pass on y'': components above w_c h = 1/2 are taken as unresolved
CUTOFF = 0.5
#: cubic Hermite beam element, consistent mass: relative frequency error (k l)^4 / HERMITE_DISPERSION
HERMITE_DISPERSION = 1440.0


def period_error_coefficient(alpha_m, alpha_f, gamma, beta, wh=0.02):
    """c_t in the relative period error c_t (w h)^2 of generalised-alpha on an undamped oscillator
    x'' + w^2 x = 0, from the principal roots of the amplification matrix at the small step ``wh``."""
    w2 = wh * wh
    # unknowns (x1, v1, a1, abar1) from (x0, v0, a0, abar0): the recurrences of ``newton.ga_predict`` with
    # the equation of motion a1 = -w^2 x1 and (1 - alpha_m) abar1 + alpha_m abar0 = (1 - alpha_f) a1 + alpha_f a0
    lhs = np.array([[1.0, 0.0, 0.0, -beta], [0.0, 1.0, 0.0, -gamma], [w2, 0.0, 1.0, 0.0],
                    [0.0, 0.0, -(1.0 - alpha_f), 1.0 - alpha_m]])
    rhs = np.array([[1.0, 1.0, 0.0, 0.5 - beta], [0.0, 1.0, 0.0, 1.0 - gamma], [0.0, 0.0, 0.0, 0.0],
                    [0.0, 0.0, alpha_f, -alpha_m]])
    roots = np.linalg.eigvals(np.linalg.solve(lhs, rhs))
    principal = max((r for r in roots if abs(r.imag) > 0.0), key=abs)
    return (wh / abs(np.angle(principal)) - 1.0) / w2


def hermite_dispersion_coefficient(element_length, youngs_modulus, second_moment, density, area):
    """c_s = l^4 / (1440 c^2) with c^2 = E I / (rho A): the mesh's relative frequency error is c_s w^2."""
    c2 = youngs_modulus * second_moment / (density * area)
    return element_length ** 4 / (HERMITE_DISPERSION * c2)


# the state of an estimate: one float array (get_state / set_state)
(_T1, _T2, _Y1, _Y2, _N, _S1, _S2, _LP, _SUM, _YMAX, _EST, _WARNED, _HELD, _HELD_WARNED, _CHANGING,
 _LAGGING) = range(16)
_SIZE = 16


class OutputErrorEstimate:
    """The estimated relative error of output ``name`` so far: the accumulated error over max |y| so far.

    ``h``: the integrator's step; ``alpha_m, alpha_f, gamma, beta``: its parameters; ``mesh``: the
    coefficient c_s of the beam that carries the output (0: the time discretisation alone); ``scale``: a
    magnitude of the output below which its peak so far is taken as ``scale`` (the ratios are not judged
    on the first, tiny values of an output that starts from rest; an FMU's nominal value).
    ``update(t, y)`` after each accepted communication step (or output time); ``value`` is the estimate;
    ``exceeded(accuracy)`` is True exactly once, the first time the estimate passes ``accuracy``.
    The samples should be no farther apart than the output's fastest resolved oscillation allows
    (a few per period); ``Simulation`` samples after every ``advance_to`` and at every output time of ``run``.
    """

    def __init__(self, name, h, alpha_m, alpha_f, gamma, beta, mesh=0.0, scale=0.0):
        if not (math.isfinite(h) and h > 0.0):
            raise ValueError(f"h must be a finite number > 0, got {h!r}")
        if not (math.isfinite(mesh) and mesh >= 0.0):
            raise ValueError(f"mesh must be a finite number >= 0, got {mesh!r}")
        if not (math.isfinite(scale) and scale >= 0.0):
            raise ValueError(f"scale must be a finite number >= 0, got {scale!r}")
        self.scale = float(scale)
        self.name, self.h = name, float(h)
        self.time_coefficient = abs(period_error_coefficient(alpha_m, alpha_f, gamma, beta))
        self.mesh_coefficient = float(mesh)
        self._s = np.zeros(_SIZE)
        self._t, self._y = np.zeros(1), np.zeros(1)        # one sample, for ``update``

    @classmethod
    def for_output(cls, system, integrator, name, mesh=True, scale=0.0):
        """The estimate of output ``name`` of ``system`` under a ``GeneralizedAlpha`` integrator; with
        ``mesh`` the mesh term from the beam of a chord deflection or beam-point output (none for other
        outputs, or for elements with modes)."""
        if name not in system.output_names:
            raise ValueError(f"output must be one of {list(system.output_names)}, got {name!r}")
        if not hasattr(integrator, "alpha_m"):
            raise ValueError(f"the error estimate needs generalized_alpha, got {integrator.name!r}")
        beam = getattr(system._outputs[name][0], "beam", None)        # the output's declaration
        coefficient = 0.0
        if mesh and beam is not None and getattr(beam.element, "n_modes", 1) == 0:
            coefficient = hermite_dispersion_coefficient(beam.element.length, beam.youngs_modulus,
                                                         beam.second_moment, beam.density, beam.area)
        return cls(name, integrator.h_max, integrator.alpha_m, integrator.alpha_f, integrator.gamma,
                   integrator.beta, coefficient, scale)

    @property
    def value(self) -> float:
        """The estimate so far (relative to the largest |y| so far; 0 before there is a second sample)."""
        return float(self._s[_EST])

    def update(self, t, y):
        """Take the output ``y`` at time ``t`` (after the last sample's time)."""
        self._t[0], self._y[0] = t, y
        _accumulate(self._s, self._t, self._y, self.h, self.time_coefficient * self.h ** 2 + self.mesh_coefficient,
                    self.scale)

    def update_many(self, times, values):
        """``update`` for each of the samples (ascending ``times``) in turn."""
        _accumulate(self._s, np.ascontiguousarray(times, dtype=float), np.ascontiguousarray(values, dtype=float),
                    self.h, self.time_coefficient * self.h ** 2 + self.mesh_coefficient, self.scale)

    @property
    def held_input_cost(self) -> float:
        """The largest estimated cost of holding the inputs over a communication step so far
        (``held_step``), relative to the largest |y| so far."""
        peak = max(self._s[_YMAX], self.scale)
        return float(self._s[_HELD] / peak) if peak > 0.0 else 0.0

    def held_step(self, changed, y):
        """Before ``update(t, y)`` of a step over which the inputs were held: ``changed`` says whether
        they had another value at its start than at the previous step's. A held input lags the input by
        half a step, so the response lags by as much, and a motion that integrates the input keeps the lag
        after the input settles: holding costs about half the output's change over a step. Counted from
        the first time the inputs change on two steps in a row (an input that jumps and stays is held
        exactly)."""
        s = self._s
        if changed and s[_CHANGING] != 0.0:
            s[_LAGGING] = 1.0
        if s[_LAGGING] != 0.0 and s[_N] >= 1.0:
            s[_HELD] = max(s[_HELD], 0.5 * abs(y - s[_Y1]))          # absolute; relative in held_input_cost
        s[_CHANGING] = 1.0 if changed else 0.0

    def held_input_exceeded(self, accuracy) -> bool:
        """True the first time ``held_input_cost`` is above ``accuracy`` (then never again)."""
        if self._s[_HELD_WARNED] == 0.0 and self.held_input_cost > accuracy:
            self._s[_HELD_WARNED] = 1.0
            return True
        return False

    def exceeded(self, accuracy) -> bool:
        """True the first time the estimate is above ``accuracy`` (then never again)."""
        if self._s[_WARNED] == 0.0 and self.value > accuracy:
            self._s[_WARNED] = 1.0
            return True
        return False

    def get_state(self):
        return self._s.copy()

    def set_state(self, state):
        state = np.asarray(state, dtype=float)
        if state.shape != (_SIZE,):
            raise ValueError(f"an error estimate's state has {_SIZE} floats, got shape {state.shape}")
        self._s[:] = state


@njit
def _accumulate(s, times, values, h, coefficient, scale):
    """The samples (times, values) into the state s: y'' from three samples, its low-pass, the accumulated
    coefficient |d(y'')| and the estimate (the module docstring)."""
    for k in range(times.shape[0]):
        t, y = times[k], values[k]
        s[_YMAX] = max(s[_YMAX], abs(y))
        n = int(s[_N])
        if n >= 2:
            d1, d2 = t - s[_T1], s[_T1] - s[_T2]
            if d1 <= 0.0 or d2 <= 0.0:
                continue
            acc = 2.0 * ((y - s[_Y1]) / d1 - (s[_Y1] - s[_Y2]) / d2) / (d1 + d2)
            alpha = 1.0 - math.exp(-CUTOFF * d1 / max(h, d1))       # w_c = CUTOFF / max(h, spacing)
            if n == 2:
                s[_S1] = acc
                s[_S2] = acc
                s[_LP] = acc
            s[_S1] += alpha * (acc - s[_S1])
            s[_S2] += alpha * (s[_S1] - s[_S2])
            s[_SUM] += coefficient * abs(s[_S2] - s[_LP])
            s[_LP] = s[_S2]
            peak = max(s[_YMAX], scale)
            if peak > 0.0:
                s[_EST] = s[_SUM] / peak
        s[_T2], s[_Y2], s[_T1], s[_Y1] = s[_T1], s[_Y1], t, y
        s[_N] = min(n + 1, 3)
