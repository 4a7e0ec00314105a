"""The builder process: started only when no plan fits (never for the start values), found through
ANCF_FMU_PYTHON or python3 on PATH with one message that names what was tried and what is missing, killed at
its timeout, gone with its host, leaving no file behind; its plans are kept across fmi2Reset."""
import os
import signal
import subprocess
import sys
import time
import venv
from pathlib import Path

import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402

from fmu_support import (ENV_PYTHON, ENV_TIMEOUT, FMI_OK, SC_OUT, Instance, c_host_args, scrubbed_env,  # noqa: E402
                         unzipped)
from fmu_src.runtime.builder import REQUIREMENTS  # noqa: E402

BUILDING = "building the model in a Python process"


def _host(c_host, path, param="E_rod", value=1e8, stop=0.002):
    """The C host running SliderCrank with ``param`` set in initialization mode (its value reference passed as
    the host's input)."""
    args = c_host_args(path, param, value, SC_OUT)
    return [str(c_host), str(stop), "0.001"] + args


def _python_without_numpy(tmp_path):
    d = tmp_path / "bare"
    if not d.exists():
        venv.EnvBuilder(with_pip=False, symlinks=True).create(d)
    return d / "bin"


def _script(tmp_path, name, text):
    p = tmp_path / name
    p.write_text("#!/bin/sh\n" + text + "\n")
    p.chmod(0o755)
    return p


def test_the_start_values_need_no_python(light_fmus, c_host):
    """Both FMUs at their start values in a C host with no python3 on PATH and no ANCF_FMU_PYTHON: they run
    (the prebuilt plans); a changed parameter then fails at fmi2ExitInitializationMode with the message that
    says what it needs."""
    _, paths = light_fmus
    env = scrubbed_env(PATH="/nonexistent")
    cmd = [str(c_host), "0.002", "0.001"] + c_host_args(paths["SliderCrank"], "crank_torque", 0.01, SC_OUT)
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 0 and len(proc.stdout.splitlines()) == 2, proc.stderr
    proc = subprocess.run(_host(c_host, paths["SliderCrank"]), capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 2 and "fmi2ExitInitializationMode failed" in proc.stderr
    assert (f"{ENV_PYTHON} not set and no python3 on PATH: these parameters need a Python process to build the "
            f"model ({REQUIREMENTS}); set {ENV_PYTHON} to one") in proc.stderr, proc.stderr


def test_one_message_names_what_was_tried_and_what_is_missing(light_fmus, c_host, tmp_path):
    """python3 on PATH without numpy; ANCF_FMU_PYTHON naming no executable: fmi2Error, and one message with
    the Python tried and what it lacks."""
    _, paths = light_fmus
    bare = _python_without_numpy(tmp_path)
    cases = [({"PATH": f"{bare}:/usr/bin:/bin"},
              [f"{ENV_PYTHON} not set; python3 on PATH: {bare}/python3: import numpy failed: No module named "
               f"'numpy'", f"the builder needs {REQUIREMENTS}", f"Set {ENV_PYTHON} to a python executable"]),
             ({ENV_PYTHON: str(tmp_path / "nothing")},
              [f"{ENV_PYTHON}={tmp_path / 'nothing'}: not an executable file", REQUIREMENTS])]
    for extra, words in cases:
        proc = subprocess.run(_host(c_host, paths["SliderCrank"]), capture_output=True, text=True,
                              env=scrubbed_env(**extra), timeout=60)
        assert proc.returncode == 2, proc.stderr
        errors = [line for line in proc.stderr.splitlines() if "status=3" in line]
        assert len(errors) == 1 and all(w in errors[0] for w in words), (words, proc.stderr)


def test_a_builder_that_does_not_answer_is_killed_at_its_timeout(light_fmus, c_host, tmp_path):
    sleeper = f"sleep 60.{os.getpid()}"      # this test's own (other test sessions may run on the machine)
    hang = _script(tmp_path, "python3", f"exec {sleeper}")
    env = scrubbed_env(**{ENV_PYTHON: str(hang), ENV_TIMEOUT: "1"})
    start = time.monotonic()
    proc = subprocess.run(_host(c_host, light_fmus[1]["SliderCrank"]), capture_output=True, text=True, env=env,
                          timeout=60)
    took = time.monotonic() - start
    assert proc.returncode == 2 and 1.0 <= took < 20, (took, proc.stderr)
    assert f"did not answer within 1 s ({ENV_TIMEOUT}); it did not end; killed" in proc.stderr, proc.stderr
    assert str(hang) in proc.stderr
    left = subprocess.run(["pgrep", "-f", sleeper], capture_output=True, text=True).stdout.split()
    assert not left


def _builders(resources):
    """pids of the builder processes of the FMU unzipped at ``resources``"""
    out = subprocess.run(["pgrep", "-f", f"{resources} ancf_fmu_runtime_"], capture_output=True, text=True)
    return out.stdout.split()


#: the real builder (python -I -B -c <bootstrap> <resources> <module> ...) whose plan takes 30 s longer
_SLOW_BUILDER = ("#!/bin/sh\nexec {python} -I -B -c 'import importlib, sys, time\nsys.path.insert(0, sys.argv[1])\n"
                 "m = importlib.import_module(sys.argv[2])\nmake = m.make_plan\n"
                 "m.make_plan = lambda *a: (time.sleep(30), make(*a))[1]\nm.main(sys.argv[1:])' \"$5\" \"$6\" "
                 "\"$7\" \"$8\" \"$9\"\n")


def test_the_builder_dies_with_its_host(light_fmus, c_host, tmp_path):
    """A host killed (SIGKILL) while its builder works: the builder goes too (PR_SET_PDEATHSIG, and the end of
    its stdin)."""
    path = light_fmus[1]["SliderCrank"]
    resources = unzipped(path) / "resources"
    slow = tmp_path / "python3"
    slow.write_text(_SLOW_BUILDER.format(python=sys.executable))
    slow.chmod(0o755)
    env = scrubbed_env(**{ENV_PYTHON: str(slow)})
    host = subprocess.Popen(_host(c_host, path), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    try:
        deadline = time.monotonic() + 20
        while not _builders(resources) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _builders(resources), "the builder did not start"
        time.sleep(1.0)                                          # it is past its start, sleeping in the build
        host.send_signal(signal.SIGKILL)
        host.wait(timeout=10)
        deadline = time.monotonic() + 10
        while _builders(resources) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _builders(resources)
    finally:
        if host.poll() is None:
            host.kill()


def _listing(root):
    return sorted(str(p.relative_to(root)) for p in Path(root).rglob("*"))


def test_the_builder_leaves_no_file_behind(light_fmus, c_host, tmp_path):
    """A parameter change (a builder run) with HOME, the caches and TMPDIR in empty directories: afterwards
    they are still empty and the unzipped FMU holds the same files (no bytecode, no kernel cache)."""
    path = light_fmus[1]["SliderCrank"]
    unzip = unzipped(path)
    before = _listing(unzip)
    home = tmp_path / "home"
    for d in ("home", "cache", "tmp"):
        (tmp_path / d).mkdir()
    env = scrubbed_env(**{ENV_PYTHON: sys.executable, "HOME": str(home), "XDG_CACHE_HOME": str(tmp_path / "cache"),
                          "TMPDIR": str(tmp_path / "tmp")})
    proc = subprocess.run(_host(c_host, path), capture_output=True, text=True, env=env, timeout=120, cwd=tmp_path / "tmp")
    assert proc.returncode == 0, proc.stderr
    assert _listing(unzip) == before
    for d in ("home", "cache", "tmp"):
        assert _listing(tmp_path / d) == [], d


def test_plans_are_kept_across_reset(light_fmus):
    """The builder runs once per set of parameters: fmi2Reset and the same parameters again reuse its plan; the
    start values use the prebuilt plan (no builder); a parameter changed after an output was read in
    initialization mode builds again."""
    _, paths = light_fmus
    inst = Instance(paths["SliderCrank"], init=False, logging_on=True)
    try:
        for params in ({"E_rod": 1e8}, {"E_rod": 1e8}, {}, {"E_rod": 1e8}):
            inst.initialize(params)
            inst.set(crank_torque=0.01)
            inst.step(1e-3)
            inst.fmu.terminate()
            inst.fmu.reset()
            inst.t = 0.0
        assert [m for s, _, m in inst.messages if BUILDING in m].__len__() == 1
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.set(E_rod=2e8)
        inst.get(["crank_angle"])                                # builds for E_rod = 2e8
        inst.set(E_rod=3e8)
        inst.fmu.exitInitializationMode()                        # and again for 3e8
        assert len([m for s, _, m in inst.messages if BUILDING in m]) == 3
        assert all(s == FMI_OK for s, _, m in inst.messages if BUILDING in m)
    finally:
        inst.close()


def test_every_text_names_the_same_requirements(light_fmus):
    """What a host needs for other parameters is one text: the builder's errors (above), each FMU's
    modelDescription and documentation, and the C core's fallback name it alike, and nothing else names numpy."""
    import html
    import zipfile
    from fmpy import read_model_description
    dest, _ = light_fmus
    c_source = (Path(__file__).resolve().parents[2] / "fmu_src" / "c" / "builder.c").read_text()
    texts = {"builder.c": c_source[c_source.index("c->model.requires ?"):][:200]}
    for name in ("SliderCrank", "SpinUp", "SpeedController"):
        path = Path(dest) / f"{name}.fmu"
        texts[f"{name} modelDescription"] = read_model_description(str(path)).description
        with zipfile.ZipFile(path) as z:
            texts[f"{name} documentation"] = html.unescape(z.read("documentation/index.html").decode())
    for where, text in texts.items():
        assert REQUIREMENTS in text, where
        assert "numpy" not in text.replace(REQUIREMENTS, ""), where


#: the builder's work for SliderCrank with E_rod set, as the builder process does it (numba's JIT off),
#: with a profiler: prints the library functions it called from the integration's and the entries' modules
_PROFILED_PLAN = r"""
import json, os, sys
os.environ["NUMBA_DISABLE_JIT"] = "1"
sys.path.insert(0, sys.argv[1])
from fmu_src.packaging.slaves import slave_class
KERNELS = ("compiled/assembly.py", "integrators/generalized_alpha/step.py", "integrators/generalized_alpha/drivers.py",
           "integrators/generalized_alpha/python_driver.py", "native/mechanism.py", "native/restart.py",
           "native/controller.py")
cls = slave_class("SliderCrank")
called = set()
def profile(frame, event, arg):
    name = frame.f_code.co_filename.replace(os.sep, "/")
    if event == "call" and "/ancf_model/" in name:
        called.add((name.split("/ancf_model/")[-1], frame.f_code.co_name))
values = dict(cls.start_values(), E_rod=1e8)
sys.setprofile(profile)
plan = cls.build_plan(values, 0.0, 0)
sys.setprofile(None)
print(json.dumps({"kernels": sorted(f"{f}:{n}" for f, n in called if f in KERNELS), "plan": plan.family,
                  "library": len(called)}))
"""


def test_the_builder_runs_no_kernel_of_the_integration():
    """The plan is buffers only: building it calls no function of the assembly, the generalized-alpha step
    or the native entries (the consistent state at t0 is the native init's, in the FMU)."""
    import json
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.run([sys.executable, "-c", _PROFILED_PLAN, str(root)], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    got = json.loads(proc.stdout.splitlines()[-1])
    assert got["plan"] == "mechanism" and got["library"] > 20          # it did build the model
    assert got["kernels"] == [], got["kernels"]
