"""FMU layer (issue 4): build, fmpy CLI and API, libcosim, two instances, a C host, bad input.

The FMUs are built once per session into a temporary directory by build_fmu's functions,
with cross-check references for short horizons (the full-horizon files are what
``python build_fmu.py`` writes into dist/).
"""
import math
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,  # noqa: E402
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2LastSuccessfulTime)
from fmpy import fmi2 as _fmi2  # noqa: E402
from fmpy.util import read_csv, read_ref_opt_file, validate_result  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import build_fmu  # noqa: E402
from ancf_model.mechanisms import slider_crank, spin_up  # noqa: E402
from ancf_model.simulation import Simulation  # noqa: E402

SHORT = {"SliderCrank": 0.2, "SpinUp": 0.5}    # cross-check horizons for the tests [s]
FMI_OK, FMI_DISCARD, FMI_ERROR, FMI_FATAL = 0, 2, 3, 4
SC_OUT = ("rod_midpoint_deflection", "crank_angle", "crank_speed", "slider_position", "slider_velocity")
SU_OUT = ("tip_transverse_deflection", "tip_longitudinal_deflection", "midpoint_transverse_deflection",
          "hub_angle", "hub_speed", "hub_drive_torque")


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    dest = tmp_path_factory.mktemp("fmus")
    paths = build_fmu.build(dest=dest, cross_check=False, verbose=False)
    for name in paths:
        build_fmu.write_cross_check(name, dest, stop_time=SHORT[name])
    return dest, paths


# ------------------------------------------------------------------ fmpy API helper
class Instance:
    """One FMU instance through fmpy's FMU2Slave, with the FMU's log messages captured."""

    def __init__(self, fmu_path, name="inst", params=None, unzip=None, init=True, start_time=0.0):
        self.md = read_model_description(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.unzip = unzip or extract(str(fmu_path))
        self.messages = []
        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(self._log)
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_fmi2.calloc)
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_fmi2.free)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=True)
        self.t = start_time
        if init:
            self.initialize(params or {}, start_time)

    def _log(self, env, inst, status, category, message):
        self.messages.append((status, message.decode()))

    def set(self, **values):
        for name, value in values.items():
            t = self.types[name]
            if t == "Real":
                self.fmu.setReal([self.vr[name]], [float(value)])
            elif t == "Integer":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            else:
                self.fmu.setString([self.vr[name]], [str(value)])

    def initialize(self, params, start_time=0.0):
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(**params)
        self.fmu.exitInitializationMode()

    def get(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def step(self, h):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t = self.t + h

    def close(self):
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()


def torque(t):
    return build_fmu.slider_crank_torque(t)


def lockstep(inst, sim, outputs, h, n, fmu_input, lib_input, law):
    """Step the FMU and a library Simulation side by side with the same held input ``law(t)``; after
    every step the outputs agree to 1e-9 (relative, absolute below 1)."""
    t = 0.0
    for _ in range(n):
        value = law(t)
        inst.set(**{fmu_input: value})
        inst.step(h)
        sim.set_input(lib_input, value)
        assert sim.advance_to(t + h).success
        t = t + h
        ref = [sim.outputs()[o] for o in outputs]
        got = inst.get(outputs)
        assert np.all(np.abs(np.subtract(got, ref)) <= 1e-9 * np.maximum(1.0, np.abs(ref))), (t, got, ref)


def fmu_default(name, variable):
    """The start value the FMU declares for ``variable`` (its defaults can differ from the library's)."""
    return next(v.start for v in build_fmu.slave_class(name).VARIABLES if v.name == variable)


def lib_sim(name, mech=None, **integ):
    """A library Simulation with the FMU's default model and internal step unless given."""
    mech = {"model": fmu_default(name, "model"), **(mech or {})}
    integ = {"h_max": fmu_default(name, "h_max"), **integ}
    system = slider_crank(crank_torque="input", **mech) if name == "SliderCrank" else spin_up(**mech)
    return Simulation(system, **integ)


# ----------------------------------------------------------------------- build
def test_validate_and_model_description(fmus):
    dest, paths = fmus
    from fmpy.validation import validate_fmu
    for name, path in paths.items():
        assert validate_fmu(str(path)) == [], name
        proc = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(path)], capture_output=True, text=True)
        assert proc.returncode == 0 and "No problems found" in proc.stdout, proc.stdout + proc.stderr
        md = read_model_description(str(path), validate=True)
        assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
        assert float(md.defaultExperiment.stopTime) == {"SliderCrank": 1.6, "SpinUp": 30.0}[name]
        assert float(md.defaultExperiment.startTime) == 0.0
        for v in md.modelVariables:
            assert v.description, v.name
            if v.type == "Real":
                assert v.unit, v.name
            else:
                assert v.variability in ("fixed", "discrete"), v.name
            if v.causality == "parameter":
                assert v.variability == "fixed" and v.initial == "exact", v.name
        outputs = [v for v in md.modelVariables if v.causality == "output"]
        assert [u.variable for u in md.initialUnknowns] == outputs
        with zipfile.ZipFile(path) as z:
            files = z.namelist()
        suffix = build_fmu.FMUS[name].suffix
        assert f"resources/ancf_model_{suffix}/__init__.py" in files
        assert f"resources/ancf_fmu_base_{suffix}.py" in files
        assert not any(f.startswith("resources/ancf_model/") for f in files)
    names = {v.name for v in read_model_description(str(paths["SliderCrank"])).modelVariables}
    assert {"crank_torque", *SC_OUT, "model", "formulation", "method", "rho_inf", "h_max", "tol"} <= names
    names = {v.name for v in read_model_description(str(paths["SpinUp"])).modelVariables}
    assert {"hub_speed_command", "hub_torque", *SU_OUT, "case", "drive", "omega_s", "T_s", "hub_inertia"} <= names


def test_build_help():
    proc = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--help"], capture_output=True, text=True)
    assert proc.returncode == 0
    for opt in ("--fmu", "--dest", "--set", "--no-cross-check"):
        assert opt in proc.stdout


def test_rename_imports():
    m = {"ancf_model": "ancf_model_x"}
    src = "from ancf_model.a import b\nimport ancf_model\nfrom . import c\nx = 'ancf_model'\n"
    out = build_fmu.rename_imports(src, m)
    assert out == "from ancf_model_x.a import b\nimport ancf_model_x as ancf_model\nfrom . import c\nx = 'ancf_model'\n"
    with pytest.raises(ValueError):
        build_fmu.rename_imports("import ancf_model.a\n", m)


def test_cross_check_layout(fmus):
    dest, _ = fmus
    for name in build_fmu.FMUS:
        opt = read_ref_opt_file(str(dest / f"{name}_ref.opt"))
        assert opt["StopTime"] == SHORT[name] and opt["StartTime"] == 0.0
        ref = read_csv(str(dest / f"{name}_ref.csv"))
        inp = read_csv(str(dest / f"{name}_in.csv"))
        assert ref.dtype.names[0] == "time" and inp.dtype.names[0] == "time"
        assert ref["time"][-1] == pytest.approx(SHORT[name])
    inp = read_csv(str(dest / "SliderCrank_in.csv"))
    k = np.searchsorted(inp["time"], 0.1)
    assert inp["crank_torque"][k] == pytest.approx(0.01 * (1 - math.exp(-0.1 / 0.167)))


# --------------------------------------------------------------- 1. fmpy simulate
@pytest.mark.parametrize("name", ["SliderCrank", "SpinUp"])
def test_fmpy_simulate_cli_matches_reference(fmus, tmp_path, name):
    dest, paths = fmus
    out = tmp_path / f"{name}_out.csv"
    fmpy_exe = Path(sys.executable).with_name("fmpy")
    cmd = [str(fmpy_exe)] if fmpy_exe.exists() else [sys.executable, "-m", "fmpy"]
    cmd += ["simulate", str(paths[name]), "--input-file", str(dest / f"{name}_in.csv"),
            "--output-file", str(out), "--stop-time", str(SHORT[name])]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    result = read_csv(str(out))
    reference = read_csv(str(dest / f"{name}_ref.csv"))
    assert set(reference.dtype.names[1:]) <= set(result.dtype.names)
    assert validate_result(result, reference, stop_time=SHORT[name]) == 0


# ----------------------------------------------------- 2. fmpy API == library run
def test_fmpy_api_equals_library_slider_crank(fmus):
    _, paths = fmus
    params = {"E_rod": 1e8, "h_max": 5e-4}
    inst = Instance(paths["SliderCrank"], params=params)
    sim = lib_sim("SliderCrank", {"E_rod": 1e8}, h_max=5e-4)
    try:
        assert np.allclose(inst.get(SC_OUT), [sim.outputs()[n] for n in SC_OUT], rtol=0, atol=1e-12)
        lockstep(inst, sim, SC_OUT, 2e-3, 50, "crank_torque", "crank_torque", torque)
    finally:
        inst.close()


def test_fmpy_api_equals_library_spin_up_speed_drive(fmus):
    _, paths = fmus
    inst = Instance(paths["SpinUp"], params={"drive": "speed", "elements": 1, "modes": 1})
    sim = lib_sim("SpinUp", {"drive": "speed", "elements": 1, "modes": 1})
    try:
        lockstep(inst, sim, SU_OUT, 1e-2, 30, "hub_speed_command", "hub_speed", lambda t: 0.2 * t)
    finally:
        inst.close()


STATE_CASES = {
    # FMU: (parameters, input, held-input law, outputs, communication step)
    "SliderCrank": ({}, "crank_torque", lambda t: torque(t) + 0.002, SC_OUT, 1e-3),
    # the speed drive carries its own state (angle at the interval start, held speed)
    "SpinUp": ({"drive": "speed", "elements": 1, "modes": 1}, "hub_speed_command", lambda t: 0.5 + 2.0 * t,
               SU_OUT, 1e-2),
}


@pytest.mark.parametrize("name", list(STATE_CASES))
def test_fmu_state_get_set_and_serialize(fmus, name):
    _, paths = fmus
    params, inp, law, outs, h = STATE_CASES[name]
    a = Instance(paths[name], name="a", params=params)
    b = None

    def run_on(inst):
        rows = []
        for _ in range(10):
            inst.set(**{inp: law(inst.t)})
            inst.step(h)
            rows.append(inst.get(outs))
        return rows

    try:
        run_on(a)
        state = a.fmu.getFMUstate()
        blob = a.fmu.serializeFMUstate(state)
        t_saved = a.t
        first = run_on(a)
        a.fmu.setFMUstate(state)
        a.t = t_saved
        assert run_on(a) == first                                 # bit-identical
        a.fmu.freeFMUstate(state)

        b = Instance(paths[name], name="b", params=params)        # fresh instance
        restored = b.fmu.deSerializeFMUstate(blob)
        b.fmu.setFMUstate(restored)
        b.fmu.freeFMUstate(restored)
        b.t = t_saved
        assert run_on(b) == first
    finally:
        a.close()
        if b is not None:
            b.close()


def test_start_time_offset(fmus):
    _, paths = fmus
    inst = Instance(paths["SliderCrank"], start_time=1.0)
    sim = Simulation(slider_crank(crank_torque="input"), t0=1.0)
    try:
        inst.set(crank_torque=0.01)
        inst.step(1e-3)
        sim.set_input("crank_torque", 0.01)
        sim.advance_to(1.0 + 1e-3)
        assert inst.get(SC_OUT) == pytest.approx([sim.outputs()[n] for n in SC_OUT], rel=1e-9, abs=1e-12)
    finally:
        inst.close()


# ------------------------------------------------------------------- 3. libcosim
def test_libcosim_matches_fmpy(fmus):
    libcosimpy = pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    _, paths = fmus
    log_output_level(CosimLogLevel.ERROR)
    h, n, tau = 1e-3, 40, 0.01
    execution = CosimExecution.from_step_size(step_size=int(round(h * 1e9)))
    # keep the slave objects referenced: libcosimpy frees a CosimLocalSlave when it is collected
    slaves = [CosimLocalSlave(fmu_path=str(paths[n]), instance_name=n) for n in ("SliderCrank", "SpinUp")]
    sc, su = (execution.add_local_slave(s) for s in slaves)

    def refs(index):
        return {(v.name.decode() if isinstance(v.name, bytes) else v.name): v.reference
                for v in execution.slave_variables(index)}

    sc_vr, su_vr = refs(sc), refs(su)
    manipulator = CosimManipulator.create_override()
    observer = CosimObserver.create_last_value()
    assert execution.add_manipulator(manipulator=manipulator)
    assert execution.add_observer(observer=observer)
    assert manipulator.slave_real_values(sc, [sc_vr["crank_torque"]], [tau])
    assert execution.step(step_count=n)
    cosim_sc = observer.last_real_values(sc, [sc_vr[o] for o in SC_OUT])
    cosim_su = observer.last_real_values(su, [su_vr[o] for o in SU_OUT])
    del execution, slaves, manipulator, observer

    for name, outs, got, inp in (("SliderCrank", SC_OUT, cosim_sc, {"crank_torque": tau}),
                                 ("SpinUp", SU_OUT, cosim_su, {})):
        inst = Instance(paths[name])
        try:
            step_ns = int(round(h * 1e9))
            for k in range(n):           # the communication points libcosim uses (ns -> s)
                inst.set(**inp)
                inst.fmu.doStep(currentCommunicationPoint=(k * step_ns) / 1e9, communicationStepSize=step_ns / 1e9)
            ref = inst.get(outs)
        finally:
            inst.close()
        assert any(abs(x) > 0 for x in ref)
        # SpinUp's hub_drive_torque is a Lagrange multiplier, converged to the Newton tolerance
        # only: last-bit differences between processes/threads move it by ~1e-7 relative.
        rtol = 1e-9 if name == "SliderCrank" else 1e-6
        assert np.allclose(got, ref, rtol=rtol, atol=1e-13), (name, got, ref)


# -------------------------------------------------------------- 4. independence
def test_two_instances_and_both_fmus_in_one_process(fmus):
    _, paths = fmus
    a = Instance(paths["SliderCrank"], name="a", params={"E_rod": 5e7})
    b = Instance(paths["SliderCrank"], name="b", params={"E_rod": 2e8, "model": "A"})
    c = Instance(paths["SpinUp"], name="c")
    sims = {"a": lib_sim("SliderCrank", {"E_rod": 5e7}), "b": lib_sim("SliderCrank", {"E_rod": 2e8, "model": "A"}),
            "c": lib_sim("SpinUp")}
    try:
        t, h = 0.0, 2e-3
        for _ in range(25):
            for key, inst in (("a", a), ("b", b)):
                inst.set(crank_torque=0.01)
                inst.step(h)
                sims[key].set_input("crank_torque", 0.01)
                sims[key].advance_to(t + h)
            c.step(h)
            sims["c"].advance_to(t + h)
            t += h
        for key, inst, outs in (("a", a, SC_OUT), ("b", b, SC_OUT), ("c", c, SU_OUT)):
            ref = [sims[key].outputs()[o] for o in outs]
            assert np.allclose(inst.get(outs), ref, rtol=1e-9, atol=1e-13), key
        assert a.get(SC_OUT) != b.get(SC_OUT)
    finally:
        for inst in (a, b, c):
            inst.close()


def test_many_instances(fmus):
    """pythonfmu 0.7 steals a reference to the slave module's dict per instantiation; the base pins it."""
    _, paths = fmus
    unzip = extract(str(paths["SliderCrank"]))
    for k in range(12):
        inst = Instance(paths["SliderCrank"], name=f"i{k}", unzip=unzip)
        inst.step(1e-3)
        inst.close()


# ----------------------------------------------------------------- 5. C host
def _libpython():
    libdir, ldlib = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY")
    if not libdir or not ldlib or not ldlib.endswith(".so") and ".so." not in ldlib:
        return None
    for cand in (sysconfig.get_config_var("INSTSONAME"), ldlib):
        if cand and (Path(libdir) / cand).is_file():
            return Path(libdir) / cand
    return None


def test_c_host(fmus, tmp_path):
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc not found")
    libpython = _libpython()
    if libpython is None:
        pytest.skip(f"no shared libpython (LDLIBRARY={sysconfig.get_config_var('LDLIBRARY')!r}); "
                    "a static-only Python cannot host pythonfmu FMUs in a C program")
    exe = tmp_path / "fmu_host"
    proc = subprocess.run([gcc, "-O1", "-o", str(exe), str(ROOT / "tests" / "c_host" / "fmu_host.c"), "-ldl"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    _, paths = fmus
    unzip = Path(extract(str(paths["SliderCrank"])))
    md = read_model_description(str(paths["SliderCrank"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    site = sysconfig.get_paths()["purelib"]
    env = dict(os.environ, LD_PRELOAD=str(libpython), PYTHONPATH=site)
    h, stop, tau = 1e-3, 0.02, 0.01
    cmd = [str(exe), str(unzip / "binaries" / "linux64" / "SliderCrank.so"), md.guid, (unzip / "resources").as_uri(),
           str(stop), str(h), str(vr["crank_torque"]), str(tau)] + [str(vr[o]) for o in SC_OUT]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    rows = [list(map(float, line.split())) for line in proc.stdout.splitlines()]
    assert len(rows) == 20
    inst = Instance(paths["SliderCrank"])
    try:
        for k in range(20):
            inst.set(crank_torque=tau)
            inst.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            assert np.allclose(rows[k][1:], inst.get(SC_OUT), rtol=1e-12, atol=1e-15)
    finally:
        inst.close()


# ---------------------------------------------------------------- 6. bad input
@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_input_rejected(fmus, value):
    _, paths = fmus
    inst = Instance(paths["SliderCrank"])
    try:
        inst.set(crank_torque=0.01)
        inst.step(1e-3)
        before = inst.get(SC_OUT)
        inst.set(crank_torque=value)
        inst.messages.clear()
        with pytest.raises(FMICallException) as exc:
            inst.fmu.doStep(currentCommunicationPoint=inst.t, communicationStepSize=1e-3)
        # pythonfmu 0.7 has no fmi2Error path from doStep: the host sees fmi2Discard
        assert exc.value.status == FMI_DISCARD
        assert any(s == FMI_ERROR and "crank_torque" in m for s, m in inst.messages), inst.messages
        assert inst.get(SC_OUT) == before                          # nothing lost
        inst.set(crank_torque=0.01)
        inst.step(1e-3)                                            # continues
    finally:
        inst.close()


@pytest.mark.parametrize("name,params,needle", [
    ("SliderCrank", {"E_rod": -1.0}, "E_rod"),
    ("SliderCrank", {"E_crank": 0.0}, "E_crank"),
    ("SliderCrank", {"rod_elements": 0}, "rod_elements"),
    ("SliderCrank", {"rod_modes": 99}, "rod_modes"),
    ("SliderCrank", {"model": "Z"}, "model"),
    ("SliderCrank", {"h_max": float("nan")}, "h_max"),
    ("SpinUp", {"elements": 0}, "elements"),
    ("SpinUp", {"E": -5.0}, "E"),
    ("SpinUp", {"drive": "rocket"}, "drive"),
])
def test_invalid_parameter_fails_initialisation(fmus, name, params, needle):
    _, paths = fmus
    inst = Instance(paths[name], init=False)
    try:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.set(**params)
        with pytest.raises(FMICallException) as exc:
            inst.fmu.exitInitializationMode()
        # pythonfmu 0.7 maps a Python exception to fmi2Fatal (no fmi2Error path)
        assert exc.value.status == FMI_FATAL
        msgs = [m for s, m in inst.messages if s >= FMI_ERROR and "initialisation failed" in m]
        assert msgs and needle in msgs[0], inst.messages
    finally:
        inst.fmu.freeInstance()


def test_newton_divergence_discard_and_retry(fmus):
    _, paths = fmus
    inst = Instance(paths["SliderCrank"])
    try:
        inst.set(crank_torque=0.01)
        inst.step(1e-3)
        before = inst.get(SC_OUT)
        inst.set(crank_torque=100.0)           # 10^4 times the paper's torque
        inst.messages.clear()
        with pytest.raises(FMICallException) as exc:
            inst.fmu.doStep(currentCommunicationPoint=inst.t, communicationStepSize=1e-3)
        assert exc.value.status == FMI_DISCARD
        assert any(s == FMI_DISCARD and "rolled back" in m for s, m in inst.messages), inst.messages
        assert inst.fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(inst.t)
        assert inst.get(SC_OUT) == before                          # rolled back
        inst.step(1e-4)                                            # retry with a smaller step succeeds
        assert inst.get(SC_OUT) != before
    finally:
        inst.close()


def test_time_mismatch_and_bad_step_size(fmus):
    _, paths = fmus
    inst = Instance(paths["SliderCrank"])
    try:
        inst.step(1e-3)
        for t, h in ((0.5, 1e-3), (0.0, 1e-3), (inst.t, 0.0), (inst.t, -1e-3), (inst.t, float("nan"))):
            inst.messages.clear()
            with pytest.raises(FMICallException) as exc:
                inst.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            assert exc.value.status == FMI_DISCARD
            assert any(s == FMI_ERROR and "doStep" in m for s, m in inst.messages), inst.messages
        inst.step(1e-3)                                            # still usable
    finally:
        inst.close()
