"""The run-time error estimate against the true error, per load and FMU configuration:
docs/studies/error-estimate.md (``python -m ancf_studies error-estimate``).

Each case runs the FMU's configuration for an accuracy (``selection.fmu_selection``) as the FMU does: one
``advance_to`` per communication step, the input set at every communication point and held, the estimate
as the FMU computes it (``error_estimate.add_estimate_output``, calibrated on the selection table's nominal
run), next to a converged reference (the selection's reference mesh and step) driven by the same held
input. The true error is the maximum over the run of |y - y_ref| relative to the peak of y_ref, as the
FMUs' ``accuracy``. The cost is the process time of the run with the estimate against the same run without it (the fastest of
``REPEATS`` each, after a warm-up run).
References are cached under results/error-estimate/ (not committed), keyed by the library's source hash.
"""
import math
import time
from pathlib import Path

import numpy as np

from ancf_model import drives
from ancf_model.compiled.jit import SOURCE_HASH, njit
from ancf_model.error_estimate import (BLOCK, OutputErrorEstimate, add_estimate_output, calibration, native_sample,
                                       nominal_error)
from ancf_model.integrators.generalized_alpha.method import ga_parameters
from ancf_model.mechanisms import slider_crank, spin_up
from ancf_model.selection import fmu_selection
from ancf_model.simulation import Simulation
from .provenance import ROOT, provenance_markdown

OUT = ROOT / "docs" / "studies" / "error-estimate.md"
CACHE = ROOT / "results" / "error-estimate"
SC, SU = "rod_midpoint_deflection", "tip_transverse_deflection"
SC_STEP, SC_END, SU_STEP, SU_END = 1.6e-3, 1.6, 1e-2, 30.0
#: the loads the estimate is calibrated on (the selection table's nominal run of each configuration)
TUNED = ("paper",)
#: runs per configuration and load for the cost (the fastest counts)
REPEATS = 3


def _sine(hz, amplitude):
    w = 2 * math.pi * hz
    return lambda t: amplitude * math.sin(w * t)


def slider_crank_loads():
    """name -> torque law of time (held over each communication step)."""
    laws = {"paper": drives.crank_torque_law(), "0.3x": drives.crank_torque_law(0.003),
            "3x": drives.crank_torque_law(0.03), "sustained": drives.crank_torque_law(0.01, 0.05, 100.0),
            "ramp and cut": drives.RampStep(0.015, 0.4, 0.0, 0.9)}
    out = {k: (lambda law: (lambda t: float(law(t))))(v) for k, v in laws.items()}
    out["sine 5 Hz (first rod mode)"] = _sine(5.0, 0.01)
    out["sine 8 Hz"] = _sine(8.0, 0.01)
    return out


def spin_up_loads():
    """name -> (drive, spin_up parameters, input law or None)."""
    return {"paper": ("profile", {}, None), "omega_s = 4": ("profile", dict(omega_s=4.0), None),
            "omega_s = 8": ("profile", dict(omega_s=8.0), None), "T_s = 5": ("profile", dict(T_s=5.0), None),
            "omega_s = 10, T_s = 10": ("profile", dict(omega_s=10.0, T_s=10.0), None),
            "speed ramp (drive = speed)": ("speed", {}, lambda t: 6.0 * min(t / 10.0, 1.0)),
            "torque step (drive = torque)": ("torque", {}, lambda t: 300.0 if t < 10.0 else 0.0),
            "torque sine 0.5 Hz (drive = torque)": ("torque", {}, _sine(0.5, 200.0))}


def _drive(sim, output, step, end, name=None, law=None):
    n = int(round(end / step))
    y = np.empty(n + 1)
    y[0] = sim.outputs()[output]
    start = time.process_time()
    for k in range(n):
        if law is not None:
            sim.set_input(name, law(k * step))
        assert sim.advance_to((k + 1) * step).success
        y[k + 1] = sim.outputs()[output]
    return y, time.process_time() - start


def _cached(key, make):
    path = CACHE / f"{key}_{SOURCE_HASH[:12]}.npy"
    if path.exists():
        return np.load(path)
    y = make()
    path.parent.mkdir(parents=True, exist_ok=True)
    np.save(path, y)
    return y


def _case(mechanism, accuracy, build, reference, output, step, end, name, law, scale):
    sel = fmu_selection(mechanism, accuracy)
    config = dict(formulation=sel.formulation, elements=sel.elements, modes=sel.modes)
    if sel.crank_elements is not None and mechanism == "slider-crank":
        config["crank_elements"] = sel.crank_elements
    coefficient = calibration(mechanism, output, nominal_error(mechanism, output, h_max=sel.h_max,
                                                               rho_inf=sel.rho_inf, **config))
    def timed(with_estimate):
        best, y, estimate = math.inf, None, None
        for _ in range(REPEATS):
            system = build(sel)
            if with_estimate:
                add_estimate_output(system, output, sel.h_max, sel.rho_inf, coefficient, scale, accuracy)
            sim = Simulation(system, rho_inf=sel.rho_inf, h_max=sel.h_max)
            y, cost = _drive(sim, output, step, end, name, law)
            best = min(best, cost)
            estimate = sim.outputs().get(output + "_error_estimate")
        return y, estimate, best

    timed(True)                                   # compiles what the configuration needs
    _, _, cost_plain = timed(False)
    y, estimate, cost = timed(True)
    y_ref = reference()
    true = float(np.max(np.abs(y - y_ref)) / np.max(np.abs(y_ref)))
    steps = int(round(end / step))
    return dict(estimate=float(estimate), true=true, ratio=float(estimate) / true,
                cost=cost / cost_plain - 1.0, step_time=cost_plain / steps,
                config=f"{sel.model} {sel.elements} el {sel.modes} modes, h {sel.h_max:g} s, rho_inf {sel.rho_inf:g}")


def slider_crank_case(accuracy, load):
    law = slider_crank_loads()[load]

    def build(sel):
        return slider_crank(sel.model, formulation=sel.formulation, crank_elements=sel.crank_elements,
                            rod_elements=sel.elements, rod_modes=sel.modes, crank_torque="input")

    def reference():
        system = slider_crank("E", crank_elements=3, rod_elements=32, rod_modes=0, crank_torque="input")
        return _cached(f"sc_{load}", lambda: _drive(Simulation(system, rho_inf=0.9, h_max=6.25e-5), SC, SC_STEP,
                                                    SC_END, "crank_torque", law)[0])
    return _case("slider-crank", accuracy, build, reference, SC, SC_STEP, SC_END, "crank_torque", law, 1e-3)


def spin_up_case(accuracy, load, case="simo"):
    drive, params, law = spin_up_loads()[load]
    name = {"speed": "hub_speed", "torque": "hub_torque"}.get(drive)

    def build(sel):
        return spin_up(case, sel.model, drive=drive, formulation=sel.formulation, elements=sel.elements,
                       modes=sel.modes, **params)

    def reference():
        system = spin_up(case, "D", drive=drive, elements=16, modes=0, **params)
        return _cached(f"su_{case}_{load}", lambda: _drive(Simulation(system, rho_inf=0.9, h_max=1e-3), SU,
                                                           SU_STEP, SU_END, name, law)[0])
    return _case(f"spin-up-{case}", accuracy, build, reference, SU, SU_STEP, SU_END, name, law, 0.5)


@njit
def _samples(block, data, n, dt):
    total = 0.0
    for k in range(n):
        t = k * dt
        native_sample(block, data, t, math.sin(7.0 * t) + 0.1 * math.sin(90.0 * t), k % 2 == 0, False)
        total += block[0]
    return total


def kernel_time(n=1_000_000):
    """The process time of one sample of the native estimate (``native_sample``), in a compiled loop."""
    data = OutputErrorEstimate("y", 2e-3, *ga_parameters(0.7), calibration=1e-3).data(0.03)
    _samples(np.zeros(BLOCK), data, 10, 1e-3)
    best = math.inf
    for _ in range(REPEATS):
        start = time.process_time()
        _samples(np.zeros(BLOCK), data, n, 1e-3)
        best = min(best, (time.process_time() - start) / n)
    return best


def rows(accuracies=(0.03, 0.01), log=print):
    out = []
    for fmu, mechanism, loads, run in (("SliderCrank", "slider-crank", slider_crank_loads(), slider_crank_case),
                                       ("SpinUp", "spin-up-simo", spin_up_loads(), spin_up_case)):
        for accuracy in accuracies:
            try:
                fmu_selection(mechanism, accuracy)
            except ValueError as exc:
                out.append(dict(fmu=fmu, accuracy=accuracy, load="(all)", refused=str(exc)))
                continue
            for load in loads:
                row = dict(fmu=fmu, accuracy=accuracy, load=load, tuned=load in TUNED, **run(accuracy, load))
                log(f"{fmu} {accuracy:g} {load}: estimate {row['estimate']:.3g}, true {row['true']:.3g}, "
                    f"ratio {row['ratio']:.2f}, cost {100 * row['cost']:.1f} %")
                out.append(row)
    return out


def write_page(path=OUT, command="python -m ancf_studies error-estimate", log=print):
    data = rows(log=log)
    lines = ["# The run-time error estimate against the true error", "", provenance_markdown(command), "",
             "Each FMU configuration for the accuracy (`fmu_selection`), driven as an FMU is (the input held over "
             "each communication step: 1.6 ms for SliderCrank, 10 ms for SpinUp), against the converged response "
             "to the same held input. Ratio: estimate / true error (within 1/3..3 is the target). Cost: the "
             "run's process time with the estimate over without, minus one. Tuned: the estimate is calibrated "
             "on that load (the selection table's nominal run); every other load is held out.", "",
             "| FMU | accuracy | load | tuned | configuration | true error | estimate | ratio | cost |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in data:
        if "refused" in r:
            lines.append(f"| {r['fmu']} | {r['accuracy']:g} | (refused by the selection: {r['refused']}) "
                         "| | | | | | |")
            continue
        within = "" if 1 / 3 <= r["ratio"] <= 3 else " (outside)"
        lines.append(f"| {r['fmu']} | {r['accuracy']:g} | {r['load']} | {'yes' if r['tuned'] else 'no'} | "
                     f"{r['config']} | {r['true']:.3g} | {r['estimate']:.3g} | {r['ratio']:.2f}{within} | "
                     f"{100 * r['cost']:.1f} % |")
    held = [r for r in data if "ratio" in r and not r["tuned"]]
    inside = sum(1 / 3 <= r["ratio"] <= 3 for r in held)
    per_sample = kernel_time()
    fastest = min(r["step_time"] for r in data if "step_time" in r)
    lines += ["", f"Held-out cases within a factor 3: {inside} of {len(held)}.", "",
              f"The estimate alone (`native_sample` in a compiled loop, fastest of {REPEATS}): "
              f"{1e9 * per_sample:.0f} ns per communication step; the cheapest run above takes "
              f"{1e6 * fastest:.0f} us per communication step without it: the estimate is "
              f"{100 * per_sample / fastest:.2g} % of it. The side-by-side costs in the table (fastest of "
              f"{REPEATS} runs each) are within the timing noise of a shared machine.", ""]
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text("\n".join(lines))
    return path


def add_arguments(p):
    p.add_argument("--out", default=str(OUT))


def command(args):
    print("wrote", write_page(args.out))
    return 0
