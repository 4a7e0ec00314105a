"""The error measures of the studies.

Every error is relative to the peak of the reference output over the run, ``max |y_ref|``:

* ``relative_error``: max over the output times of |y - y_ref| / max |y_ref| (the maximum error over the
  run relative to the peak of the reference);
* ``final_error``: |y(t_end) - y_ref(t_end)| / max |y_ref|, at the last time of the result;
* ``steady_mean_change``: the relative change of the mean of an output over the steady part of a run
  (the spin-up's steady extension, rho A w^2 L^3 / (3 EA) after the ramp of Eq. 56).

The reference is interpolated linearly to the result's times (the studies run both on the same output
grid, so the interpolation only matters where a run records on another grid: exudyn's sensors, the FMU
communication points).
"""
import numpy as np


def _aligned(result, ref, output, t_max=None):
    y_ref = np.interp(result["t"], ref["t"], ref[output])
    scale = float(np.max(np.abs(ref[output])))
    mask = np.ones(len(result), bool) if t_max is None else result["t"] <= t_max + 1e-12
    return result[output][mask], y_ref[mask], scale


def relative_error(result, ref, output, t_max=None):
    """max |y - y_ref| / max |y_ref| on the result's times (the reference interpolated linearly); with
    ``t_max`` only the times t <= t_max count in the numerator. NaN without a result."""
    if result is None or len(result) == 0:
        return np.nan
    y, y_ref, scale = _aligned(result, ref, output, t_max)
    return float(np.max(np.abs(y - y_ref)) / scale)


def final_error(result, ref, output):
    """|y - y_ref| / max |y_ref| at the last time of ``result`` (NaN without a result, or when the result
    stops before the reference's end: a failed run has no final value)."""
    if result is None or len(result) == 0 or result["t"][-1] < ref["t"][-1] - 1e-9:
        return np.nan
    y, y_ref, scale = _aligned(result, ref, output)
    return float(abs(y[-1] - y_ref[-1]) / scale)


def steady_mean(result, output, t_from):
    """Mean of ``output`` over t >= t_from."""
    mask = result["t"] >= t_from - 1e-12
    return float(np.mean(result[output][mask]))


def steady_mean_change(result, ref, output, t_from):
    """|mean(y) - mean(y_ref)| / |mean(y_ref)| over t >= t_from."""
    if result is None or len(result) == 0:
        return np.nan
    m_ref = steady_mean(ref, output, t_from)
    return float(abs(steady_mean(result, output, t_from) - m_ref) / abs(m_ref))
