"""Input derivatives (fmi2SetRealInputDerivatives): a 10 ms communication step with the torque and its
derivative against the library's continuous torque, and the held-speed drive following a ramp."""
import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.util import read_csv  # noqa: E402

from fmu_support import Instance, Simulation, max_rel_error, slider_crank  # noqa: E402
from fmu_src.packaging.cross_check import write_input_file  # noqa: E402
from fmu_src.packaging.slaves import fmu_parameters  # noqa: E402


def _table_input(inp, t):
    """Value and slope of the input table at t, after any event at t (what fmpy's Input class computes)."""
    T, U = inp["time"], inp["crank_torque"]
    i = min(int(np.searchsorted(T, t + 1e-12, side="right")) - 1, len(T) - 2)
    slope = (U[i + 1] - U[i]) / (T[i + 1] - T[i])
    return U[i] + slope * (t - T[i]), slope


def test_torque_with_derivatives_at_10ms_against_the_continuous_torque(fmus, tmp_path):
    """SliderCrank at a 10 ms communication step, driven by the cross-check input file (the paper's torque
    law every 10 ms, both sides of the cut at 0.7 s) with the torque's value and its slope given at each step
    (fmi2SetRealInputDerivatives), against the library run with the continuous torque law at the same
    internal step (the default configuration, model = auto): for t <= 0.7 s the rod midpoint deflection
    agrees closely, while holding the torque over each step instead is far off over the run. The cut at 0.7 s
    is a communication point: the FMU's step starts there from accelerations consistent with the new torque
    (ga_load_jump), as the library's run lands a step on the law's breakpoint; the whole run is compared
    with a converged library run (h_max = 0.1 ms).

    (fmpy 0.3.32's simulate_fmu(set_input_derivatives=True) cannot drive an FMU that has not exactly 9
    continuous inputs: it assigns the derivatives to an array of 9, "ValueError: Can only assign sequence of
    same size"; so this test does what that loop does, with FMU2Slave.)"""
    _, paths = fmus
    inp = read_csv(str(write_input_file("SliderCrank", tmp_path / "SliderCrank_in.csv", 1.6, 0.01)))
    params, integ = fmu_parameters("SliderCrank")       # the FMU's default configuration
    lib = Simulation(slider_crank(**params), **integ).run(1.6, 0.01)
    fine = Simulation(slider_crank(**params), **dict(integ, h_max=1e-4)).run(1.6, 0.01)
    outs = ("rod_midpoint_deflection", "crank_angle")
    errors, runs = {}, {}
    for derivatives in (True, False):
        inst = Instance(paths["SliderCrank"], logging_on=False)
        rows = [inst.get(outs)]
        try:
            for k in range(160):
                t = round(k * 0.01, 12)
                u, du = _table_input(inp, t)
                inst.set(crank_torque=u)
                if derivatives:
                    inst.fmu.setRealInputDerivatives([inst.vr["crank_torque"]], [1], [du])
                inst.fmu.doStep(k * 0.01, 0.01)
                rows.append(inst.get(outs))
        finally:
            inst.close()
        rows = runs[derivatives] = np.array(rows)
        smooth = lib["t"] <= 0.7 + 1e-9
        errors[derivatives] = {n: (max_rel_error(rows[:, j], lib[n]),
                                   np.max(np.abs(rows[smooth, j] - lib[n][smooth])) / np.max(np.abs(lib[n])))
                               for j, n in enumerate(outs)}
    assert errors[True]["rod_midpoint_deflection"][1] < 6e-4, errors
    to_fine = max_rel_error(runs[True][:, 0], fine["rod_midpoint_deflection"])
    assert to_fine < 1e-2
    angle_to_fine = max_rel_error(runs[True][:, 1], fine["crank_angle"])
    assert angle_to_fine < 1e-3, errors
    assert errors[False]["rod_midpoint_deflection"][0] > 0.05, errors       # held over each step: far off


def test_speed_drive_follows_a_ramp_exactly_with_its_derivative(fmus):
    """SpinUp, drive = speed, commanded speed a t given with its derivative a at a 10 ms step: the hub speed is
    a t and the angle a t^2 / 2 at every communication point (the prescribed motion is integrated exactly)."""
    _, paths = fmus
    a = 0.4
    inst = Instance(paths["SpinUp"], params={"drive": "speed", "elements": 1, "modes": 1}, logging_on=False)
    try:
        for k in range(30):
            t = k * 0.01
            inst.set(hub_speed_command=a * t)
            inst.fmu.setRealInputDerivatives([inst.vr["hub_speed_command"]], [1], [a])
            inst.step(0.01)
            angle, speed = inst.get(["hub_angle", "hub_speed"])
            assert speed == pytest.approx(a * inst.t, rel=1e-9, abs=1e-12)
            assert angle == pytest.approx(0.5 * a * inst.t ** 2, rel=1e-9, abs=1e-14)
            assert inst.get(["hub_speed_command"]) == [pytest.approx(a * inst.t)]   # the input's line
    finally:
        inst.close()
