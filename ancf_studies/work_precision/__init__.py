"""Work-precision studies: the sweep of every mechanism over formulations, meshes, modes, integrators and
FMU communication steps, against its converged reference (``ancf_studies.references``), with the exudyn
peer on the same chart, run on local processes or dask.distributed.

One idea per module:
  configs   what one configuration is (``Config``) and the sweep of each mechanism (``record.sweep``)
  tasks     what a worker does with a configuration (and how it times it)
  fmu       our FMUs, built from the current source by build_fmu.py, driven through fmpy's FMU2Slave
  executors serial, local processes, dask LocalCluster or a dask scheduler: one code path
  pareto    Pareto fronts, the cheapest configuration per error level
  study     the study of one mechanism: run, compare, write
  table, chart, report   the CSV, the PNG, the Markdown summary
"""
from .configs import Config, ours, peer, quick_sweep, sweep
from .executors import SCHEDULERS, executor
from .pareto import cheapest, pareto_front
from .study import LEVELS, level_table, replot, run_study
from .table import COLUMNS, read_rows, write_rows

__all__ = ["Config", "ours", "peer", "quick_sweep", "sweep", "SCHEDULERS", "executor", "cheapest", "pareto_front",
           "COLUMNS", "read_rows", "write_rows", "LEVELS", "level_table", "replot", "run_study"]
