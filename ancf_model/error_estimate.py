"""A run-time estimate of the relative error of one output: ``OutputErrorEstimate``, and the same estimate
as a model output that the native step computes (``add_estimate_output``: the FMUs').

The estimate is the larger of two terms, each over the largest |y| so far (docs/error-estimate.md):

* the phase term: a component of the output that oscillates at frequency w with amplitude A, whose period
  the model gets wrong by the relative amount eps(w) = c w^2, drifts in phase by w eps t, so its error grows
  as c w^3 A t; summed over the components that is c times the output's third time derivative: the term
  accumulates c |d(y'')| over the samples (y'' from second differences, low-passed by two first-order
  stages at w_c = 0.5 / max(h, sample spacing): a component the step does not resolve saturates instead of
  growing). c = c_t h^2 for generalised-alpha's period error (``period_error_coefficient``, from the
  method's amplification matrix), plus, without a calibration, the cubic Hermite element's dispersion
  c_s = l^4 / (1440 E I / rho A) (``hermite_dispersion_coefficient``);
* the calibrated term: the configuration's measured error on the mechanism's nominal run (the selection
  table, ``nominal_error``) per unit of that run's relative total variation (``NOMINAL_VARIATION``), times
  the output's total variation so far (``calibration``): a relative stiffness or frequency error costs an
  amplitude error and a phase drift that both grow with the path the output travels.

What it does not cover: the error of holding an input over a communication step, which is estimated apart
(``held_step``, ``held_input_cost``). docs/error-estimate.md states how the method was chosen and where it
does not hold.
"""
from __future__ import annotations

import math

import numpy as np

from .compiled.jit import njit
from .integrators.generalized_alpha.method import ga_parameters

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


# the state of an estimate: one float array (get_state / set_state; a native state's estimate block)
(_T1, _T2, _Y1, _Y2, _N, _S1, _S2, _LP, _SUM, _YMAX, _EST, _WARNED, _HELD, _HELD_WARNED, _CHANGING,
 _LAGGING, _TV) = range(17)
_SIZE = 17
#: an estimate output's constants (its row's floats in the output table): the step, the phase coefficient,
#: the calibrated variation coefficient, the scale, the accuracy its warnings are judged against
D_H, D_COEFFICIENT, D_CALIBRATION, D_SCALE, D_ACCURACY = range(5)
N_DATA = 5


#: the total variation of a mechanism's converged output over its record's nominal run, relative to its peak
#: (sampled at the FMU's default communication step): the scale of the calibrated term. Checked against a
#: reference run by tests/ancf_model/test_error_estimate.py.
NOMINAL_VARIATION = {("slider-crank", "rod_midpoint_deflection"): 7.66,
                     ("spin-up-simo", "tip_transverse_deflection"): 2.28,
                     ("spin-up-wu", "tip_transverse_deflection"): 2.51}


def calibration(mechanism, output, nominal_error):
    """The coefficient of the calibrated term: the measured error of the configuration on the mechanism's
    nominal run (``nominal_error``, e.g. from the selection table) per unit of that run's relative variation;
    0 when either is unknown."""
    variation = NOMINAL_VARIATION.get((mechanism, output))
    if variation is None or nominal_error is None or not math.isfinite(nominal_error) or nominal_error <= 0.0:
        return 0.0
    return float(nominal_error) / variation


class OutputErrorEstimate:
    """The estimated relative error of output ``name`` so far: the accumulated error over max |y| so far.

    ``h``: the integrator's step; ``alpha_m, alpha_f, gamma, beta``: its parameters; ``mesh``: the
    coefficient c_s of the beam that carries the output (0: the time discretisation alone); ``calibration``:
    the calibrated term's coefficient (``calibration()``; 0: none, the mesh term instead); ``scale``: a
    magnitude of the output below which its peak so far is taken as ``scale`` (the ratios are not judged
    on the first, tiny values of an output that starts from rest; an FMU's nominal value).
    ``update(t, y)`` after each accepted communication step (or output time); ``value`` is the estimate;
    ``exceeded(accuracy)`` is True exactly once, the first time the estimate passes ``accuracy``.
    The samples should be no farther apart than the output's fastest resolved oscillation allows
    (a few per period); ``Simulation`` samples after every ``advance_to`` and at every output time of ``run``.
    The native step keeps the same state in its estimate block (``native_sample``: the FMUs).
    """

    def __init__(self, name, h, alpha_m, alpha_f, gamma, beta, mesh=0.0, scale=0.0, calibration=0.0):
        if not (math.isfinite(h) and h > 0.0):
            raise ValueError(f"h must be a finite number > 0, got {h!r}")
        if not (math.isfinite(mesh) and mesh >= 0.0):
            raise ValueError(f"mesh must be a finite number >= 0, got {mesh!r}")
        if not (math.isfinite(scale) and scale >= 0.0):
            raise ValueError(f"scale must be a finite number >= 0, got {scale!r}")
        if not (math.isfinite(calibration) and calibration >= 0.0):
            raise ValueError(f"calibration must be a finite number >= 0, got {calibration!r}")
        self.scale = float(scale)
        self.name, self.h = name, float(h)
        self.time_coefficient = abs(period_error_coefficient(alpha_m, alpha_f, gamma, beta))
        self.mesh_coefficient = float(mesh) if calibration == 0.0 else 0.0
        self.calibration = float(calibration)
        self._s = np.zeros(_SIZE)
        self._t, self._y = np.zeros(1), np.zeros(1)        # one sample, for ``update``

    @classmethod
    def for_output(cls, system, integrator, name, mesh=True, scale=0.0, calibration=0.0):
        """The estimate of output ``name`` of ``system`` under a ``GeneralizedAlpha`` integrator; with
        ``mesh`` the mesh term from the beam of a chord deflection or beam-point output (none for other
        outputs, for elements with modes, or with a ``calibration``)."""
        if name not in system.output_names:
            raise ValueError(f"output must be one of {list(system.output_names)}, got {name!r}")
        if not hasattr(integrator, "alpha_m"):
            raise ValueError(f"the error estimate needs generalized_alpha, got {integrator.name!r}")
        return cls(name, integrator.h_max, integrator.alpha_m, integrator.alpha_f, integrator.gamma,
                   integrator.beta, mesh_coefficient(system, name) if mesh else 0.0, scale, calibration)

    @property
    def coefficient(self):
        """The phase term's coefficient: (c_t h^2 + c_s)."""
        return self.time_coefficient * self.h ** 2 + self.mesh_coefficient

    def data(self, accuracy=math.inf):
        """The constants of the native estimate (``D_*``), with the ``accuracy`` its warnings are judged by."""
        out = np.zeros(N_DATA)
        out[D_H], out[D_COEFFICIENT], out[D_CALIBRATION] = self.h, self.coefficient, self.calibration
        out[D_SCALE], out[D_ACCURACY] = self.scale, accuracy
        return out

    @property
    def value(self) -> float:
        """The estimate so far (relative to the largest |y| so far; 0 before there is a second sample)."""
        return float(self._s[_EST])

    def update(self, t, y):
        """Take the output ``y`` at time ``t`` (after the last sample's time)."""
        self._t[0], self._y[0] = t, y
        _accumulate(self._s, self._t, self._y, self.h, self.coefficient, self.calibration, self.scale)

    def update_many(self, times, values):
        """``update`` for each of the samples (ascending ``times``) in turn."""
        _accumulate(self._s, np.ascontiguousarray(times, dtype=float), np.ascontiguousarray(values, dtype=float),
                    self.h, self.coefficient, self.calibration, self.scale)

    @property
    def held_input_cost(self) -> float:
        """The largest estimated cost of holding the inputs over a communication step so far
        (``held_step``), relative to the largest |y| so far."""
        return _held_cost(self._s, self.scale)

    def held_step(self, changed, y):
        """Before ``update(t, y)`` of a step over which the inputs were held: ``changed`` says whether
        they had another value at its start than at the previous step's. A held input lags the input by
        half a step, so the response lags by as much, and a motion that integrates the input keeps the lag
        after the input settles: holding costs about half the output's change over a step. Counted from
        the first time the inputs change on two steps in a row (an input that jumps and stays is held
        exactly)."""
        _held_step(self._s, changed, y)

    def held_input_exceeded(self, accuracy) -> bool:
        """True the first time ``held_input_cost`` is above ``accuracy`` (then never again)."""
        return _passed(self._s, _HELD_WARNED, self.held_input_cost, accuracy)

    def exceeded(self, accuracy) -> bool:
        """True the first time the estimate is above ``accuracy`` (then never again)."""
        return _passed(self._s, _WARNED, self.value, accuracy)

    def get_state(self):
        return self._s.copy()

    def set_state(self, state):
        state = np.asarray(state, dtype=float)
        if state.shape != (_SIZE,):
            raise ValueError(f"an error estimate's state has {_SIZE} floats, got shape {state.shape}")
        self._s[:] = state


def mesh_coefficient(system, name):
    """c_s of the beam that carries output ``name`` (a chord deflection or beam point on conventional cubic
    elements), else 0."""
    beam = getattr(system._outputs[name][0], "beam", None)        # the output's declaration
    if beam is not None and getattr(beam.element, "n_modes", 1) == 0:
        return hermite_dispersion_coefficient(beam.element.length, beam.youngs_modulus, beam.second_moment,
                                              beam.density, beam.area)
    return 0.0


@njit
def _held_cost(s, scale):
    peak = max(s[_YMAX], scale)
    return s[_HELD] / peak if peak > 0.0 else 0.0


@njit
def _held_step(s, changed, y):
    if changed and s[_CHANGING] != 0.0:
        s[_LAGGING] = 1.0
    if s[_LAGGING] != 0.0 and s[_N] >= 1.0:
        s[_HELD] = max(s[_HELD], 0.5 * abs(y - s[_Y1]))          # absolute; relative in held_input_cost
    s[_CHANGING] = 1.0 if changed else 0.0


@njit
def _passed(s, flag, value, accuracy):
    """True the first time ``value`` is above ``accuracy`` (the flag s[flag] then set)."""
    if s[flag] == 0.0 and value > accuracy:
        s[flag] = 1.0
        return True
    return False


@njit
def _accumulate(s, times, values, h, coefficient, calibration, scale):
    """The samples (times, values) into the state s, one after another (``_sample``)."""
    for k in range(times.shape[0]):
        _sample(s, times[k], values[k], h, coefficient, calibration, scale)


@njit
def _sample(s, t, y, h, coefficient, calibration, scale):
    """One sample into the state s: y'' from three samples, its low-pass, the accumulated coefficient
    |d(y'')|, the total variation and the estimate (the module docstring). Allocates nothing (a native
    entry calls it)."""
    s[_YMAX] = max(s[_YMAX], abs(y))
    n = int(s[_N])
    if n >= 1:
        if t - s[_T1] <= 0.0:
            return
        s[_TV] += abs(y - s[_Y1])
    if n >= 2:
        d1, d2 = t - s[_T1], s[_T1] - s[_T2]
        if d2 <= 0.0:
            return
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
        s[_EST] = max(s[_SUM], calibration * s[_TV]) / peak
    s[_T2], s[_Y2], s[_T1], s[_Y1] = s[_T1], s[_Y1], t, y
    s[_N] = min(n + 1, 3)


#: what ``native_sample`` reports: nothing, the estimate passed the accuracy, the held input's cost did
PASSED_NONE, PASSED_ESTIMATE, PASSED_HELD = 0, 1, 2


@njit
def native_sample(s, data, t, y, changed, sloped):
    """One communication step's sample into the estimate block ``s`` of a native state (what
    ``Simulation.advance_to`` does with an enabled estimate: ``held_step`` unless the inputs have slopes,
    then ``update``), then the warnings: PASSED_ESTIMATE the first time the estimate passes
    data[D_ACCURACY], else PASSED_HELD the first time the held input's cost does (at most one a step)."""
    _held_step(s, changed and not sloped, y)
    _sample(s, t, y, data[D_H], data[D_COEFFICIENT], data[D_CALIBRATION], data[D_SCALE])
    if _passed(s, _WARNED, s[_EST], data[D_ACCURACY]):
        return PASSED_ESTIMATE
    if _passed(s, _HELD_WARNED, _held_cost(s, data[D_SCALE]), data[D_ACCURACY]):
        return PASSED_HELD
    return PASSED_NONE


@njit
def native_start(s, data, t, y):
    """A fresh estimate block at the first sample (``enable_error_estimate``)."""
    for k in range(s.shape[0]):
        s[k] = 0.0
    _sample(s, t, y, data[D_H], data[D_COEFFICIENT], data[D_CALIBRATION], data[D_SCALE])


#: the size of a native state's estimate block
BLOCK = _SIZE


def add_estimate_output(system, source, h, rho_inf, calibration=0.0, scale=0.0, accuracy=math.inf, name=None):
    """Declare the output ``name`` (default ``<source>_error_estimate``): the estimate of ``source``'s relative
    error under generalised-alpha with step ``h`` and ``rho_inf`` (``OutputErrorEstimate``'s ``calibration``
    and ``scale``), computed by the native step after each communication step (``advance_to``, an FMU's
    doStep) and at each output time of ``Simulation.run``; a simulation that would run from Python (a
    Python time function evaluated per step) refuses it. ``accuracy``: the native step reports (``abi.INFO_WARNING``) the first step on which
    the estimate, or the held input's cost, passes it."""
    if source not in system.output_names:
        raise ValueError(f"source must be one of {list(system.output_names)}, got {source!r}")
    if not (accuracy > 0.0):
        raise ValueError(f"accuracy must be > 0, got {accuracy!r}")
    from .outputs import ErrorEstimate
    estimate = OutputErrorEstimate(source, h, *ga_parameters(rho_inf), mesh_coefficient(system, source), scale,
                                   calibration)
    name = name or f"{source}_error_estimate"
    system.add_output(name, ErrorEstimate(source, estimate.data(accuracy)), "1",
                      f"Estimated relative error of {source} so far (docs/error-estimate.md)")
    return estimate


def nominal_error(mechanism, output, formulation, elements, modes, h_max, rho_inf, crank_elements=None):
    """The measured error of ``output`` of a configuration on the mechanism's nominal run (the record's loads:
    the case ``selection.nominal_case`` names, under the condition the table measured it in), from the
    selection table (``selection.table_records``); None if it has no row."""
    from .selection import nominal_case, table_records
    case = nominal_case(mechanism)
    for row in table_records(mechanism):
        if (row["output"] == output and (row["case"] or "") == case and row["status"] == "ok"
                and row["formulation"] == formulation and row["elements"] == elements and row["modes"] == modes
                and (crank_elements is None or row["crank_elements"] == crank_elements)
                and math.isclose(row["h_max"], h_max, rel_tol=1e-9) and math.isclose(row["rho_inf"], rho_inf,
                                                                                    rel_tol=1e-9)):
            return float(row["error"])
    return None
