"""The FMI Cross-Check files of an FMU: <Name>_in.csv, <Name>_ref.csv and <Name>_ref.opt.

What goes in them is the slave's ``CROSS_CHECK`` (fmu_src/runtime/build_data.CrossCheck): the input law,
its jumps, the horizon and the reference's configuration. The reference comes from the library directly,
in a converged configuration (smaller internal step, tighter tolerance, finer input sampling), not from
the FMU.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

from .slaves import fmu_parameters, slave_class
from .sources import LIBRARY_DIR

#: the .opt file's RelTol (the FMUs integrate with a fixed-step method: h_max sets their accuracy)
REL_TOL = 1e-6


def _grid(stop: float, step: float) -> List[float]:
    """Times k*step rounded to 12 decimals, so that 0.7 is 0.7 (70 * 0.01 is 0.7000000000000001)."""
    n = int(round(stop / step))
    return [round(k * step, 12) for k in range(n + 1)]


def _fmt(x: float) -> str:
    return repr(float(x))


def write_csv(path: Path, header: Sequence[str], rows: Iterable[Sequence[float]]):
    with open(path, "w", newline="\n") as f:
        f.write(",".join(header) + "\n")
        for row in rows:
            f.write(",".join(_fmt(v) for v in row) + "\n")


def _cross_check(name: str, library_dir: Path):
    cls = slave_class(name, library_dir)
    if cls.CROSS_CHECK is None:
        raise ValueError(f"{name} has no FMI Cross-Check files (its slave declares no CROSS_CHECK)")
    return cls, cls.CROSS_CHECK


def input_table(name: str, stop_time: float, output_interval: float,
                library_dir: Path = LIBRARY_DIR) -> Tuple[List[str], List[List[float]]]:
    """(header, rows) of the input file: the inputs every ``output_interval``; at each of the law's jumps
    (an input event) two rows at the same time, the value just before it, then the value after it."""
    _, check = _cross_check(name, library_dir)
    events = set(check.events)
    times = sorted(set(_grid(stop_time, output_interval)) | {t for t in events if 0.0 < t < stop_time})
    names = list(check.inputs(0.0))
    rows = []
    for t in times:
        sides = (t, math.nextafter(t, math.inf)) if t in events else (t,)
        for side in sides:
            values = check.inputs(side)
            rows.append([t] + [values[n] for n in names])
    return ["time"] + names, rows


def write_input_file(name: str, path: Path, stop_time: float, output_interval: float,
                     library_dir: Path = LIBRARY_DIR) -> Path:
    """The cross-check input file <Name>_in.csv: the inputs every ``output_interval``."""
    write_csv(path, *input_table(name, stop_time, output_interval, library_dir))
    return Path(path)


def reference_run(name: str, stop_time: float, output_interval: float, library_dir: Path = LIBRARY_DIR,
                  overrides: Optional[Dict[str, object]] = None):
    """Run the library directly in the slave's converged configuration (CrossCheck.refine).

    The internal step is h_max/refine (generalized-alpha, as the FMU) and the inputs are sampled every
    min(output_interval, h_max/refine) (held in between).
    Returns (output_names, rows) with rows [t, outputs...] every output_interval.
    """
    cls, check = _cross_check(name, library_dir)
    params, integ = fmu_parameters(name, overrides, library_dir)
    system = cls.make_system(**params)
    library_input = {v.name: v.library_name for v in cls.VARIABLES if v.kind == "input"}
    from ancf_model.simulation import Simulation
    h_ref = integ["h_max"] / check.refine
    sim = Simulation(system, rho_inf=integ["rho_inf"], h_max=h_ref)
    out_names = list(system.output_names)
    sub = max(1, int(math.ceil(output_interval / h_ref - 1e-9)))
    rows = [[0.0] + [sim.outputs()[n] for n in out_names]]
    for k in range(1, int(round(stop_time / output_interval)) + 1):
        t_prev = (k - 1) * output_interval
        for j in range(1, sub + 1):
            t_a = t_prev + (j - 1) * output_interval / sub
            t_b = t_prev + j * output_interval / sub if j < sub else k * output_interval
            for inp, val in check.inputs(t_a).items():
                if library_input[inp] in system.input_names:
                    sim.set_input(library_input[inp], val)
            res = sim.advance_to(t_b)
            if not res.success:
                raise RuntimeError(f"reference run of {name} failed at t={t_b}: {res.message}")
        outs = sim.outputs()
        rows.append([k * output_interval] + [outs[n] for n in out_names])
    return out_names, rows


def write_cross_check(name: str, dest: Path, library_dir: Path = LIBRARY_DIR,
                      stop_time: Optional[float] = None, output_interval: Optional[float] = None,
                      overrides: Optional[Dict[str, object]] = None, prefix: Optional[str] = None) -> Dict[str, Path]:
    """Write <prefix>_in.csv, <prefix>_ref.csv, <prefix>_ref.opt (prefix defaults to name). The horizon and
    interval: as given, else the slave's CrossCheck's, else its DefaultExperiment's."""
    cls, check = _cross_check(name, library_dir)
    experiment = cls.default_experiment
    stop_time = next(x for x in (stop_time, check.stop_time, experiment.stop_time) if x is not None)
    output_interval = next(x for x in (output_interval, check.output_interval, experiment.step_size)
                           if x is not None)
    prefix = prefix or name
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    paths = {k: dest / f"{prefix}{k}" for k in ("_in.csv", "_ref.csv", "_ref.opt")}

    write_input_file(name, paths["_in.csv"], stop_time, output_interval, library_dir)
    out_names, ref_rows = reference_run(name, stop_time, output_interval, library_dir, overrides)
    write_csv(paths["_ref.csv"], ["time"] + out_names, ref_rows)
    with open(paths["_ref.opt"], "w") as f:
        f.write(f"StartTime, 0.0\nStopTime, {_fmt(stop_time)}\nStepSize, {_fmt(output_interval)}\n"
                f"RelTol, {_fmt(REL_TOL)}\n")
    return paths
