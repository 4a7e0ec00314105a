"""Work-precision studies (issue 10): converged references, the sweep of every mechanism over
formulations, meshes, modes, integrators and FMU communication steps, the exudyn peer on the same chart,
run on local processes or dask.distributed.

One idea per module:
  errors          the error measures (max over the run and final, relative to the reference's peak)
  single          build and run one configuration (the figures' and tests' helper)
  references      the references, their cache, and their convergence (halve the step, double the elements)
  configs         what one configuration is (``Config``) and the sweep of each mechanism
  tasks           what a worker does with a configuration (and how it times it)
  fmu             our FMUs, built from the current source, driven through fmpy's FMU2Slave
  executors       serial, local processes, dask LocalCluster or a dask scheduler: one code path
  pareto          Pareto fronts, the cheapest configuration per error level
  work_precision  the study of one mechanism: run, compare, write
  table, chart, report   the CSV, the PNG, the Markdown summary
"""
from .configs import SWEEPS, Config, ours, peer, quick_sweep, sweep
from .errors import final_error, relative_error, steady_mean_change
from .executors import SCHEDULERS, executor
from .pareto import cheapest, pareto_front
from .references import (CHECKED_OUTPUTS, REFERENCES, SMOOTH_UNTIL, TARGET, Convergence, ReferenceSpec,
                         cached_reference, convergence, reference_run)
from .single import Aborted, build, mechanism, run
from .table import COLUMNS, read_rows, write_rows
from .work_precision import LEVELS, level_table, replot, run_study

__all__ = ["SWEEPS", "Config", "ours", "peer", "quick_sweep", "sweep", "final_error", "relative_error",
           "steady_mean_change", "SCHEDULERS", "executor", "cheapest", "pareto_front", "CHECKED_OUTPUTS", "REFERENCES",
           "SMOOTH_UNTIL", "TARGET", "Convergence", "ReferenceSpec", "cached_reference", "convergence",
           "reference_run", "Aborted", "build", "mechanism", "run", "COLUMNS", "read_rows", "write_rows", "LEVELS",
           "level_table", "replot", "run_study"]
