"""The speed loop run by two other masters: fmpy's SSP runner on dist/SliderCrankSpeedControl.ssp, and
libcosim (libcosimpy) with ``connect_real_variables``. Both are Jacobi schemes (every FMU steps from the
values exchanged at the last communication point), so they compare with ``CoSimulation``'s "jacobi".

Results are structured arrays with the field names of ``CoSimulation`` (time, "FMU.variable"), one row per
communication point from the start.
"""
import math
import os

import numpy as np

from ancf_model.results import structured


def run_ssp(ssp_path, t_end, step):
    """``fmpy.ssp.simulation.simulate_ssp`` on an SSP of this project. fmpy's runner records, for each step,
    the values after the step under the time at its start, advances time by adding the step (so its last
    step may end one step after ``t_end``), and starts every connector at 0. This returns the rows at the
    communication points k * step, k = 0 .. round(t_end / step), with the initial row from the FMUs' start
    outputs (0: the loop starts at rest with a zero command)."""
    from fmpy.ssp.simulation import simulate_ssp
    n = int(round(t_end / step))
    raw = simulate_ssp(str(ssp_path), stop_time=float(t_end), step_size=float(step))
    if len(raw) < n:
        raise RuntimeError(f"fmpy's SSP runner returned {len(raw)} steps, expected {n}")
    names = ["time"] + [f for f in raw.dtype.names if f != "time"]
    rows = np.zeros((n + 1, len(names)))
    for j, f in enumerate(names[1:], start=1):
        rows[1:, j] = raw[f][:n]
    rows[:, 0] = np.arange(n + 1) * step
    return structured(names, rows)


def run_libcosim(fmu_dir, t_end, step, plant="SliderCrank", plant_parameters=None, controller_parameters=None):
    """The speed loop in libcosim: both FMUs as local slaves, crank speed -> measured_speed and torque ->
    crank_torque with ``connect_real_variables``, a fixed step of ``step`` (in whole nanoseconds), stepped
    one step at a time and read with a last-value observer. Parameters by FMU variable name (Real, Integer
    or String start values)."""
    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    from ancf_model.cosim.loops import LOOPS, loop_plant

    plant_parameters = loop_plant(plant, plant_parameters)
    log_output_level(CosimLogLevel.ERROR)
    step_ns = int(round(step * 1e9))
    if abs(step_ns - step * 1e9) > 1e-6 * step * 1e9:
        raise ValueError(f"step must be a whole number of nanoseconds for libcosim, got {step!r}")
    n = int(round(t_end / step))
    execution = CosimExecution.from_step_size(step_size=step_ns)
    names = ("SpeedController", plant)
    local = [CosimLocalSlave(fmu_path=os.path.join(str(fmu_dir), f"{k}.fmu"), instance_name=k) for k in names]
    index = {k: execution.add_local_slave(s) for k, s in zip(names, local)}

    def variables(k):
        return {(v.name.decode() if isinstance(v.name, bytes) else v.name): v for v in execution.slave_variables(index[k])}

    var = {k: variables(k) for k in names}
    for k, params in (("SpeedController", controller_parameters), (plant, plant_parameters)):
        for name, value in (params or {}).items():
            v = var[k][name]
            if v.type == CosimVariableType.REAL.value:
                execution.real_initial_value(index[k], v.reference, float(value))
            elif v.type == CosimVariableType.INTEGER.value:
                execution.integer_initial_value(index[k], v.reference, int(value))
            else:
                execution.string_initial_value(index[k], v.reference, str(value))
    loop = LOOPS[plant]
    execution.connect_real_variables(index[plant], var[plant][loop["speed"]].reference,
                                     index["SpeedController"], var["SpeedController"]["measured_speed"].reference)
    execution.connect_real_variables(index["SpeedController"], var["SpeedController"]["torque"].reference,
                                     index[plant], var[plant][loop["torque"]].reference)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    outputs = {k: [n_ for n_, v in var[k].items() if v.causality == CosimVariableCausality.OUTPUT.value
                   and v.type == CosimVariableType.REAL.value] for k in names}
    refs = {k: [var[k][o].reference for o in outputs[k]] for k in names}
    field_names = ["time"] + [f"{k}.{o}" for k in names for o in outputs[k]]
    rows = np.zeros((n + 1, len(field_names)))
    try:
        for i in range(1, n + 1):          # row 0: the loop starts at rest with a zero command
            if not execution.step(step_count=1):
                raise RuntimeError(f"libcosim failed to step at t = {(i - 1) * step_ns / 1e9:.9g} s")
            values = [x for k in names for x in observer.last_real_values(index[k], refs[k])]
            rows[i] = [i * step_ns / 1e9] + values
            if not all(math.isfinite(x) for x in values):
                raise RuntimeError(f"libcosim: a non-finite output at t = {i * step_ns / 1e9:.9g} s")
    finally:
        del execution, observer, local
    return structured(field_names, rows)
