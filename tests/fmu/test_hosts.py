"""The FMUs in each kind of host give the library's numbers: fmpy's API (one and several instances, both
FMUs in one process, many unzip directories), libcosim, and a plain C host; a Python host's interpreter is
left as it was (no module, no sys.path entry added)."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract  # noqa: E402

from fmu_support import (SC_OUT, SU_OUT, Instance, c_compiler, c_host_args, compile_c_host,  # noqa: E402
                         lib_sim, lockstep, parse_c_host, scrubbed_env, torque, unzipped)


def test_fmpy_api_equals_library_slider_crank(fmus):
    _, paths = fmus
    params = {"E_rod": 1e8, "h_max": 5e-4}
    inst = Instance(paths["SliderCrank"], params=params)
    sim = lib_sim("SliderCrank", {"E_rod": 1e8}, h_max=5e-4)
    try:
        assert inst.get(SC_OUT) == [sim.outputs()[n] for n in SC_OUT]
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


_ISOLATION = r"""
import json, sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
import fmpy.fmi1, fmpy.fmi2, fmpy.model_description   # fmpy's own modules, imported before the snapshot
changed = json.loads(sys.argv[1])
mds = [read_model_description(path) for path in sys.argv[2::2]]       # fmpy's reading: before the snapshot
before = (list(sys.path), set(sys.modules))
for md, unzip in zip(mds, sys.argv[3::2]):
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="p")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for name, value in changed.get(md.modelName, {}).items():
        fmu.setReal([vr[name]], [value])
    fmu.exitInitializationMode()
    for k in range(3):
        fmu.doStep(k * 1e-3, 1e-3)
    fmu.terminate()
    fmu.freeInstance()
after = (list(sys.path), set(sys.modules))
print(json.dumps({"path": [before[0], after[0]], "new": sorted(after[1] - before[1])}))
"""


def test_a_python_host_is_left_as_it_was(fmus):
    """fmpy loading, stepping and freeing both FMUs (at their start values, and SliderCrank with E_rod set, whose
    model a separate builder process makes): sys.path is unchanged and no module is imported into the host,
    not numpy, not the bundled library."""
    import json
    _, paths = fmus
    args = [a for name in ("SliderCrank", "SpinUp") for a in (str(paths[name]), str(unzipped(paths[name])))]
    for changed in ({}, {"SliderCrank": {"E_rod": 1e8}}):
        proc = subprocess.run([sys.executable, "-c", _ISOLATION, json.dumps(changed)] + args, capture_output=True,
                              text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr[-2000:]
        got = json.loads(proc.stdout.splitlines()[-1])
        assert got["path"][0] == got["path"][1]
        assert got["new"] == [], got["new"]
