"""The study's CSV: one row per configuration, named columns.

Configuration columns (``configs.Config``), then what the run measured:
  coordinates, reduced, multipliers   absolute coordinates (ANCF + modes, the paper's count), after the
                                      linear joints are eliminated, and Lagrange multipliers (exudyn: its
                                      ODE2 coordinates, the same, and its algebraic equations)
  steps, jacobians                    integrator steps; Jacobian evaluations (generalised-alpha: iteration
                                      matrix factorisations; scipy: njev; exudyn: its Jacobian count)
  newton_iterations, rejected         Newton iterations; rejected steps
  cpu_time, cpu_times, repeats        median CPU time [s] of the repeats, all of them (";"), their number
  wall_time                           wall time of the first timed run [s]
  output, error, error_final          the mechanism's main output (``MECHANISMS[name].plot[0]``): max over the
                                      run of |y - y_ref| / max |y_ref|, and the same at the final time
  error_smooth                        slider-crank, four-bar: the max error over t <= 0.7 s (before the torque
                                      drops; NaN elsewhere)
  second_output, second_error, second_error_final   the same for ``plot[1]``
  status, reason                      ok | failed | aborted (CPU budget) | unavailable, and why
  pareto                              1 if the row is on the Pareto front of its series (``group``)
  group, label                        the chart's series; a short label of the configuration
  software                            what ran: "ancf_model <source hash>", or exudyn's version and module
"""
import csv
import math

from .configs import Config

CONFIG_COLUMNS = tuple(Config.__dataclass_fields__)
MEASURED_COLUMNS = ("coordinates", "reduced", "multipliers", "steps", "jacobians", "newton_iterations", "rejected",
                    "cpu_time", "cpu_times", "repeats", "wall_time", "output", "error", "error_final",
                    "error_smooth", "second_output", "second_error", "second_error_final", "status", "reason",
                    "pareto", "group", "label", "software")
COLUMNS = CONFIG_COLUMNS + MEASURED_COLUMNS
INTEGER_COLUMNS = ("elements", "modes", "crank_elements", "coordinates", "reduced", "multipliers", "steps",
                   "jacobians", "newton_iterations", "rejected", "repeats", "pareto")
STRING_COLUMNS = ("mechanism", "code", "interface", "model", "formulation", "method", "input_mode", "user_functions",
                  "linear_solver", "cpu_times", "output", "second_output", "status", "reason", "group", "label",
                  "software")


def _text(value):
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def write_rows(path, rows):
    """Write ``rows`` (dicts with at least ``COLUMNS``) as CSV; NaN is an empty field."""
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _text(row.get(k, "")) for k in COLUMNS})


def read_rows(path):
    """The rows of a study CSV as dicts with typed values (float NaN for an empty numeric field)."""
    rows = []
    with open(path, newline="") as f:
        for raw in csv.DictReader(f):
            row = {}
            for key, text in raw.items():
                if key in STRING_COLUMNS:
                    row[key] = text
                elif key in INTEGER_COLUMNS:
                    row[key] = int(text) if text != "" else 0
                else:
                    row[key] = float(text) if text != "" else math.nan
            rows.append(row)
    return rows
