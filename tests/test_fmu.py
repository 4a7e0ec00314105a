"""FMU layer: build, fmpy CLI and API, libcosim, two instances, a C host, the cross-check files.

The FMUs are built once per session into a temporary directory by build_fmu's functions (our binary),
with cross-check references for short horizons (the full-horizon files are what
``python build_fmu.py`` writes into dist/). The FMI status rules, the modelDescription and the binary's
robustness (processes, valgrind) are in test_fmu_runtime.py.
"""
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.util import read_csv, read_ref_opt_file, validate_result  # noqa: E402

from fmu_support import (ROOT, SC_OUT, SHORT, SU_OUT, Instance, built_fmus, c_compiler,  # noqa: E402
                         c_host_args, compile_c_host, fmpy_command, lib_sim, lockstep, max_rel_error, parse_c_host,
                         scrubbed_env, torque)
from fmu_src.packaging.build import build  # noqa: E402
from fmu_src.packaging.cross_check import write_cross_check  # noqa: E402
from fmu_src.packaging.slaves import with_cross_check  # noqa: E402
from fmu_src.packaging.sources import rename_imports, source_hash  # noqa: E402


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return built_fmus(tmp_path_factory)


# ----------------------------------------------------------------------- build
def test_validate_and_bundle(fmus):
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
        with zipfile.ZipFile(path) as z:
            files = z.namelist()
            cfg = z.read("resources/fmu_python.cfg").decode()
        entries = dict(line.split("=", 1) for line in cfg.splitlines() if "=" in line and not line.startswith("#"))
        lib = next(line.split("=", 1)[1] for line in cfg.splitlines() if line.startswith("package=ancf_model_"))
        assert f"binaries/linux64/{name}.so" in files
        assert entries["version"] == f"{sys.version_info[0]}.{sys.version_info[1]}"
        assert entries["guid"] == md.guid
        assert f"resources/{lib}/__init__.py" in files
        assert f"resources/{entries['module'].replace('.', '/')}.py" in files       # the module the binary imports
        assert f"resources/{entries['slave_module']}.py" in files
        # the library modules the FMU never imports are not bundled, nor an un-renamed copy
        for unused in ("studies.py", "figures.py", "__main__.py"):
            assert f"resources/{lib}/{unused}" not in files
        assert not any(f.startswith(("resources/ancf_model/", "resources/pythonfmu/")) for f in files)
        assert not any(f.startswith("binaries/win64") for f in files)
    names = {v.name for v in read_model_description(str(paths["SliderCrank"])).modelVariables}
    assert {"crank_torque", *SC_OUT, "model", "formulation", "method", "rho_inf", "h_max", "tol"} <= names
    names = {v.name for v in read_model_description(str(paths["SpinUp"])).modelVariables}
    assert {"hub_speed_command", "hub_torque", *SU_OUT, "case", "drive", "omega_s", "T_s", "hub_inertia"} <= names


def test_module_names_are_content_hashes(fmus, tmp_path):
    """Same source: the same bundled module names; a different source (another start value): a different
    slave module, the same library."""
    _, paths = fmus

    def names(path):
        with zipfile.ZipFile(path) as z:
            cfg = z.read("resources/fmu_python.cfg").decode()
        return {k: v for k, v in (line.split("=", 1) for line in cfg.splitlines() if "=" in line and not
                                  line.startswith("#")) if k in ("module", "slave_module")} | \
            {"packages": sorted(line.split("=", 1)[1] for line in cfg.splitlines() if line.startswith("package="))}

    again = build(["SliderCrank"], dest=tmp_path / "same", cross_check=False, verbose=False, binary="ours")
    other = build(["SliderCrank"], dest=tmp_path / "other", overrides={"SliderCrank": {"E_rod": 1e8}},
                            cross_check=False, verbose=False, binary="ours")
    a, b, c = names(paths["SliderCrank"]), names(again["SliderCrank"]), names(other["SliderCrank"])
    assert a == b
    assert c["slave_module"] != a["slave_module"] and c["packages"] == a["packages"] and c["module"] == a["module"]
    with zipfile.ZipFile(other["SliderCrank"]) as z:
        md = z.read("modelDescription.xml").decode()
    assert 'name="E_rod"' in md and 'start="100000000"' in md


def test_build_help():
    proc = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--help"], capture_output=True, text=True)
    assert proc.returncode == 0
    for opt in ("--fmu", "--dest", "--set", "--no-cross-check", "--binary"):
        assert opt in proc.stdout


def test_rename_imports():
    m = {"ancf_model": "ancf_model_x"}
    src = "from ancf_model.a import b\nimport ancf_model\nfrom . import c\nx = 'ancf_model'\n"
    out = rename_imports(src, m)
    assert out == "from ancf_model_x.a import b\nimport ancf_model_x as ancf_model\nfrom . import c\nx = 'ancf_model'\n"
    with pytest.raises(ValueError):
        rename_imports("import ancf_model.a\n", m)


def test_rename_imports_of_the_runtime_subpackage():
    """A dotted key renames the subpackage and what is under it, leaves its siblings alone (the describe step
    then refuses them), and refuses ``import`` of it (that would bind the top-level name)."""
    m = {"fmu_src.runtime": "ancf_fmu_runtime_x", "pythonfmu": "pythonfmu_y"}
    src = ("from fmu_src.runtime import AncfSlaveBase\nfrom fmu_src.runtime.variables import Var\n"
           "from fmu_src.packaging import build\nfrom pythonfmu import Fmi2Slave\n")
    assert rename_imports(src, m) == ("from ancf_fmu_runtime_x import AncfSlaveBase\n"
                                                "from ancf_fmu_runtime_x.variables import Var\n"
                                                "from fmu_src.packaging import build\nfrom pythonfmu_y import Fmi2Slave\n")
    for refused in ("import fmu_src.runtime\n", "import fmu_src.runtime.slave\n"):
        with pytest.raises(ValueError):
            rename_imports(refused, m)


def test_source_hash():
    a = source_hash({"x.py": b"1", "y.py": b"2"})
    assert len(a) == 10 and a == source_hash({"y.py": b"2", "x.py": b"1"})
    assert a != source_hash({"x.py": b"1", "y.py": b"3"})
    assert a != source_hash({"x.py": b"1", "z.py": b"2"})        # the path counts too


# ------------------------------------------------------------------- cross-check files
def test_cross_check_layout(fmus):
    dest, _ = fmus
    for name in with_cross_check():         # the mechanism FMUs (the controller has no cross-check files)
        opt = read_ref_opt_file(str(dest / f"{name}_ref.opt"))
        assert opt["StopTime"] == SHORT[name] and opt["StartTime"] == 0.0
        ref = read_csv(str(dest / f"{name}_ref.csv"))
        inp = read_csv(str(dest / f"{name}_in.csv"))
        assert ref.dtype.names[0] == "time" and inp.dtype.names[0] == "time"
        assert ref["time"][-1] == pytest.approx(SHORT[name])
    inp = read_csv(str(dest / "SliderCrank_in.csv"))
    k = np.searchsorted(inp["time"], 0.1)
    t = inp["time"][k]              # the DefaultExperiment grid (1.6 ms)
    assert inp["crank_torque"][k] == pytest.approx(0.01 * (1 - np.exp(-t / 0.167)))


def test_cross_check_input_has_both_sides_of_the_torque_cut(tmp_path):
    """At t = 0.7 s the input file holds two rows: the last value of the law before the cut,
    0.01 (1 - exp(-0.7/0.167)) = 0.00985 N.m, then 0. (A file with 0 in both rows ramps the torque down over
    0.69..0.70 s: 8 % off the reference at a 1 ms interval.)"""
    write_cross_check("SliderCrank", tmp_path, stop_time=0.72)
    inp = read_csv(str(tmp_path / "SliderCrank_in.csv"))
    at = np.flatnonzero(inp["time"] == 0.7)
    assert len(at) == 2 and at[1] == at[0] + 1
    before, after = inp["crank_torque"][at]
    assert before == pytest.approx(0.01 * (1 - np.exp(-0.7 / 0.167)), rel=1e-12) and before > 0.0098
    assert after == 0.0
    t_before = inp["time"][at[0] - 1]       # the grid point before the cut (DefaultExperiment step)
    assert t_before < 0.7 and inp["crank_torque"][at[0] - 1] == pytest.approx(
        0.01 * (1 - np.exp(-t_before / 0.167)), rel=1e-12)
    assert np.all(inp["crank_torque"][at[1]:] == 0.0)
    assert np.all(np.diff(inp["time"]) >= 0)


# --------------------------------------------------------------- 1. fmpy simulate
@pytest.mark.parametrize("name", ["SliderCrank", "SpinUp"])
def test_fmpy_simulate_cli_matches_reference(fmus, tmp_path, name):
    """fmpy simulate with the cross-check input at a 1 ms interval against the library's converged reference.

    fmpy's validate_result only counts samples outside a band of +-10 % of the signal's range around the
    reference, widened by +-10 of 1000 samples in time: errors of several per cent pass it (8 % did, with
    the torque cut missing from the input file). So this test bounds the maximum error relative to the peak
    of each output too. Measured over these short horizons (model = auto): SliderCrank 1.9 % (slider velocity;
    rod deflection 1.2 %: the input is held over each 1 ms step while the reference samples it every
    0.25 ms), SpinUp 1.1e-5 (the FMU steps 1 ms, the reference h_max/4 = 2.5 ms)."""
    dest, paths = fmus
    out = tmp_path / f"{name}_out.csv"
    cmd = fmpy_command() + ["simulate", str(paths[name]), "--input-file", str(dest / f"{name}_in.csv"),
            "--output-file", str(out), "--stop-time", str(SHORT[name]), "--output-interval", "0.001"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    result = read_csv(str(out))
    reference = read_csv(str(dest / f"{name}_ref.csv"))
    assert set(reference.dtype.names[1:]) <= set(result.dtype.names)
    assert validate_result(result, reference, stop_time=SHORT[name]) == 0
    tol = {"SliderCrank": 0.03, "SpinUp": 5e-5}[name]
    for signal in reference.dtype.names[1:]:
        y = np.interp(reference["time"], result["time"], result[signal])
        if np.max(np.abs(reference[signal])) > 1e-9:
            assert max_rel_error(y, reference[signal]) < tol, signal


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
        # an input derivative is part of the state: set one, and keep it over the next steps
        a.set(**{inp: law(a.t)})
        a.fmu.setRealInputDerivatives([a.vr[inp]], [1], [0.3])
        state = a.fmu.getFMUstate()
        blob = a.fmu.serializeFMUstate(state)
        t_saved = a.t

        def run_with_derivative(inst):
            rows = []
            for _ in range(10):
                inst.step(h)
                rows.append(inst.get(outs + (inp,)))
            return rows

        first = run_with_derivative(a)
        a.fmu.setFMUstate(state)
        a.t = t_saved
        assert run_with_derivative(a) == first                     # bit-identical
        a.fmu.freeFMUstate(state)

        b = Instance(paths[name], name="b", params=params)        # fresh instance
        restored = b.fmu.deSerializeFMUstate(blob)
        b.fmu.setFMUstate(restored)
        b.fmu.freeFMUstate(restored)
        b.t = t_saved
        assert run_with_derivative(b) == first
        assert first[-1][-1] == pytest.approx(law(t_saved) + 0.3 * 10 * h)   # the input followed its line
    finally:
        a.close()
        if b is not None:
            b.close()


def test_start_time_offset(fmus):
    _, paths = fmus
    inst = Instance(paths["SliderCrank"], start_time=1.0)
    sim = lib_sim("SliderCrank", t0=1.0)          # the FMU's default configuration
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
    pytest.importorskip("libcosimpy")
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


def test_many_instances_and_deleted_unzip_dirs(fmus, tmp_path):
    """Instances one after the other, each from its own unzip directory, deleted after the instance is
    freed (fmpy's simulate_fmu does that): the bundled modules are all imported at the first instantiation."""
    _, paths = fmus
    values = []
    for k in range(6):
        unzip = extract(str(paths["SliderCrank"]), unzipdir=str(tmp_path / f"u{k}"))
        inst = Instance(paths["SliderCrank"], name=f"i{k}", unzip=unzip)
        inst.set(crank_torque=0.01)
        inst.step(1e-3)
        values.append(inst.get(SC_OUT))
        inst.close()
        assert str(Path(unzip) / "resources") not in sys.path     # the host's sys.path is left alone
        import shutil
        shutil.rmtree(unzip)
    assert all(v == values[0] for v in values)


# ----------------------------------------------------------------- 5. C host
def test_c_host_runs_both_fmus_without_preload_or_pythonpath(fmus, tmp_path):
    """A plain C program (no LD_PRELOAD, no PYTHONPATH, no venv in its environment) loads both FMUs into
    one process; every output matches fmpy's run of the same steps to 1e-9."""
    if c_compiler() is None:
        pytest.skip("no C compiler (cc, gcc, clang) on PATH")
    exe = compile_c_host(tmp_path)
    _, paths = fmus
    h, stop, tau = 1e-3, 0.02, 0.01
    cmd = [str(exe), str(stop), str(h)] + c_host_args(paths["SliderCrank"], "crank_torque", tau, SC_OUT) + ["--"] + \
        c_host_args(paths["SpinUp"], None, 0.0, SU_OUT)
    proc = subprocess.run(cmd, capture_output=True, text=True, env=scrubbed_env(), timeout=120)
    assert proc.returncode == 0, proc.stderr
    rows = parse_c_host(proc.stdout)
    assert len(rows[0]) == 20 and len(rows[1]) == 20
    for index, name, outs, inp in ((0, "SliderCrank", SC_OUT, {"crank_torque": tau}), (1, "SpinUp", SU_OUT, {})):
        inst = Instance(paths[name], params=inp)
        try:
            for k in range(20):
                inst.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
                got = inst.get(outs)
                assert rows[index][k][0] == pytest.approx((k + 1) * h)
                assert np.allclose(rows[index][k][1:], got, rtol=1e-9, atol=1e-12), (name, k)
        finally:
            inst.close()
    assert abs(rows[0][-1][2]) > 1e-6          # the crank turned
