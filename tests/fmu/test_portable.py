"""The self-contained FMUs: their frozen builder (fmu_src/packaging/freeze.py) builds the model for changed
parameters where no Python is, gives the same plan as the light flavour's python3, and dies with its host.

The FMUs are built once per session (the frozen app is cached by content; the first freeze on a machine
takes a minute). Skipped with a message without PyInstaller. The fmpy test in a fresh virtual environment
installs fmpy from the package index (tens of seconds): it runs when ANCF_TEST_FMPY_VENV=1.
"""
import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from fmu_support import ROOT, c_compiler, c_host_args, compile_c_host, scrubbed_env  # noqa: E402
from fmpy import read_model_description  # noqa: E402
from fmu_src.packaging import freeze  # noqa: E402
from fmu_src.runtime.builder import BOOTSTRAP, encode_request  # noqa: E402
from fmu_src.runtime.records import TYPES  # noqa: E402

#: a changed parameter per FMU (so that the builder runs), an input held over the run, the outputs compared
CASES = {"SliderCrank": ({"E_rod": 6e7}, ("crank_torque", 0.01), ("crank_angle", "rod_midpoint_deflection")),
         "SpinUp": ({"E": 8e10}, None, ("hub_angle", "tip_transverse_deflection"))}
STOP, STEP = 0.2, 1e-3
ENV_FMPY_VENV = "ANCF_TEST_FMPY_VENV"
_SESSION = {}


@pytest.fixture(scope="session")
def portable(tmp_path_factory):
    """{name: (fmu path, unzip dir)} of self-contained SliderCrank and SpinUp, built once per session."""
    if not freeze.have_pyinstaller():
        pytest.skip("PyInstaller is not installed (pip install -e '.[build]'): no self-contained FMU")
    if c_compiler() is None:
        pytest.skip("no C compiler (cc, gcc, clang) on PATH: the FMU binary cannot be built")
    if "fmus" not in _SESSION:
        from fmu_support import built_fmus
        dest, paths = built_fmus(tmp_path_factory)     # the session's FMUs: self-contained with PyInstaller
        out = {}
        for name, path in paths.items():
            unzip = dest / f"{name}_unzipped"
            with zipfile.ZipFile(path) as z:
                z.extractall(unzip)             # as fmpy does: the mode bits are lost
            out[name] = (path, unzip)
        _SESSION["fmus"] = out
    return _SESSION["fmus"]


@pytest.fixture(scope="session")
def host(tmp_path_factory):
    exe = tmp_path_factory.mktemp("portable_host") / "portable_host"
    proc = subprocess.run(c_compiler() + ["-O1", "-Wall", "-Werror", "-o", str(exe),
                                          str(ROOT / "tests" / "c_host" / "portable_host.c"), "-ldl"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe


def host_args(path, unzip, name):
    params, held, outputs = CASES[name]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    args = [str(Path(unzip) / "binaries" / "linux64" / f"{name}.so"), md.guid, (Path(unzip) / "resources").as_uri(),
            repr(STOP), repr(STEP), str(vr[held[0]] if held else -1), repr(held[1] if held else 0.0)]
    args += [str(vr[o]) for o in outputs]
    for p, value in params.items():
        args += ["-p", f"{vr[p]}={value!r}"]
    return args


def parse(stdout):
    lines = dict(line.split(" ", 1) for line in stdout.splitlines())
    return float(lines["first_step"]), [float(x) for x in lines["y"].split()]


def light_copy(unzip, dest):
    """The unzipped FMU without its bundled builder: the light flavour, built by this Python."""
    shutil.copytree(unzip, dest)
    shutil.rmtree(Path(dest) / "resources" / freeze.BUNDLE_DIR)
    return dest


def request(path, name):
    md = read_model_description(str(path))
    params = CASES[name][0]
    types = {"Real": TYPES[float], "Integer": TYPES[int], "String": TYPES[str]}
    rows = [(v.valueReference, types[v.type], v.name, params.get(v.name, v.start if v.type == "String" else
             {"Real": float, "Integer": int}[v.type](v.start)))
            for v in md.modelVariables if v.causality == "parameter"]
    return encode_request(rows)


def run_builder(cmd, req):
    """The plan bytes a builder command writes for request ``req`` (stdin stays open until the plan is read)."""
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=scrubbed_env(NUMBA_DISABLE_JIT="1"))
    proc.stdin.write(req)
    proc.stdin.flush()
    data = proc.stdout.read()
    proc.stdin.close()
    proc.wait(timeout=120)
    return data


@pytest.mark.parametrize("name", list(CASES))
def test_the_frozen_builder_gives_the_python_builders_plan(portable, name):
    """For changed parameters, the bundled builder (frozen Python and numpy, no numba) writes the same plan,
    byte for byte, as the light flavour's python3 (this Python, with numba) on the same bundled sources."""
    path, unzip = portable[name]
    model = (Path(unzip) / "resources" / "model.bin").read_bytes()
    resources = Path(unzip) / "resources"
    args = [m for m in (p.name for p in resources.iterdir()) if m.startswith("ancf_fmu_runtime_")]
    runtime = args[0] + ".builder"
    script = next(p.stem for p in resources.glob("*_fmu_*.py"))
    assert runtime.encode() in model and script.encode() in model
    tail = [str(resources), runtime, script, name, str(os.getpid())]
    app = resources / freeze.BUNDLE_DIR / freeze.APP_NAME / freeze.APP_NAME
    app.chmod(0o755)
    frozen = run_builder([str(app)] + tail, request(path, name))
    python = run_builder([sys.executable, "-I", "-B", "-c", BOOTSTRAP] + tail, request(path, name))
    assert frozen[:8] == b"ANCFPLAN" and len(frozen) > 1000
    assert frozen == python


def _namespace_available():
    if os.geteuid() != 0 or shutil.which("unshare") is None:
        return "mount namespaces need root and unshare(1)"
    proc = subprocess.run(["unshare", "-m", "true"], capture_output=True, text=True)
    return None if proc.returncode == 0 else f"unshare -m fails here: {proc.stderr.strip()}"


def hidden_dirs():
    """Every Python installation, the checkout and the home caches: what the namespace hides."""
    home = Path.home()
    found = {Path(sys.base_prefix), Path(sys.prefix), ROOT, home / ".pyenv", home / ".cache", home / ".local"}
    for base in ("/usr/lib", "/usr/local/lib", "/usr/lib64"):
        found.update(Path(base).glob("python3*"))
    found.update(Path(p) for p in ("/work", "/opt") if Path(p).is_dir())
    return sorted(str(d) for d in found if d.is_dir())


NAMESPACE = r"""
set -e
mount --make-rprivate /
for d in "$@"; do [ -d "$d" ] && mount -t tmpfs tmpfs "$d"; done
if python3 -c 1 2>/dev/null || /usr/bin/python3 -c 1 2>/dev/null; then echo "python3 still runs"; exit 97; fi
exec "$HOST" $HOST_ARGS
"""


@pytest.mark.parametrize("name", list(CASES))
def test_a_c_host_where_no_python_is(portable, host, tmp_path, name, record_property):
    """A copy of the FMU (and of the C host) in a mount namespace that hides every Python installation, the
    checkout and the home caches: the changed parameter is built by the bundled builder, and the outputs equal
    the light flavour's on this machine (to 1e-12 relative; bit-identical expected). The time from
    fmi2Instantiate to the end of the first doStep is recorded (benchmarks/fmu.py measures it)."""
    why = _namespace_available()
    if why:
        pytest.skip(why)
    path, unzip = portable[name]
    copy = Path(shutil.copytree(unzip, tmp_path / "fmu"))
    exe = Path(shutil.copy(host, tmp_path / "portable_host"))
    env = scrubbed_env(HOST=str(exe), HOST_ARGS=" ".join(host_args(path, copy, name)), PATH="/usr/bin:/bin",
                       HOME=str(Path.home()), TMPDIR=str(tmp_path))
    proc = subprocess.run(["unshare", "-m", "sh", "-c", NAMESPACE, "sh"] + hidden_dirs(), capture_output=True,
                          text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "the FMU's bundled builder" in proc.stderr, proc.stderr
    first, y = parse(proc.stdout)
    record_property("first_step_seconds", first)
    print(f"{name}: first start in the namespace (fmi2Instantiate to the end of the first doStep) {first:.3f} s")

    light = light_copy(unzip, tmp_path / "light")
    ref = subprocess.run([str(host)] + host_args(path, light, name), capture_output=True, text=True,
                         env=scrubbed_env(ANCF_FMU_PYTHON=sys.executable), timeout=300)
    assert ref.returncode == 0, ref.stderr
    assert "the FMU's bundled builder" not in ref.stderr
    _, y_ref = parse(ref.stdout)
    assert y[0] == pytest.approx(STOP) and len(y) == len(y_ref)
    for got, want in zip(y[1:], y_ref[1:]):
        assert abs(got - want) <= 1e-12 * abs(want), (name, y, y_ref)


def _children(pid):
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _alive(pid):
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def test_sigkill_of_the_host_leaves_no_builder_and_no_file(portable, host, tmp_path):
    """SIGKILL of the host while the bundled builder runs: the builder is gone within seconds, and no file is
    left in the host's TMPDIR or in /dev/shm (a one-folder app unpacks nothing)."""
    path, unzip = portable["SliderCrank"]
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    shm = set(os.listdir("/dev/shm")) if os.path.isdir("/dev/shm") else set()
    proc = subprocess.Popen([str(host)] + host_args(path, unzip, "SliderCrank"), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=scrubbed_env(TMPDIR=str(tmp)))
    deadline, builders = time.monotonic() + 60, []
    while not builders and proc.poll() is None and time.monotonic() < deadline:
        builders = _children(proc.pid)
        time.sleep(0.002)
    assert builders, "the host started no builder"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 10
    while any(_alive(b) for b in builders) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(b) for b in builders)
    assert os.listdir(tmp) == []
    assert (set(os.listdir("/dev/shm")) if os.path.isdir("/dev/shm") else set()) <= shm


FMPY_RUN = r"""
import sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
path, unzip, stop, step, held, value = sys.argv[1:7]
params = dict(a.split("=") for a in sys.argv[7:])
md = read_model_description(path)
vr = {v.name: v.valueReference for v in md.modelVariables}
outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="venv")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
for name, v in params.items():
    fmu.setReal([vr[name]], [float(v)])
fmu.exitInitializationMode()
n, t = round(float(stop) / float(step)), 0.0
for k in range(n):
    if held != "-":
        fmu.setReal([vr[held]], [float(value)])
    fmu.doStep(t, float(step))
    t = (k + 1) * float(step)
print(" ".join(repr(y) for y in fmu.getReal(outs)))
fmu.terminate()
fmu.freeInstance()
"""


def _fmpy_args(path, unzip, name):
    params, held, _ = CASES[name]
    return [str(path), str(unzip), repr(STOP), repr(STEP), held[0] if held else "-", repr(held[1] if held else 0)] + \
        [f"{k}={v!r}" for k, v in params.items()]


def other_python():
    """A python3 of another minor version than this one that runs (pyenv's shims may not), else this one."""
    candidates = [shutil.which(f"python3.{m}") for m in (12, 13, 10, 11, 9)]
    candidates += sorted(str(p) for p in (Path.home() / ".pyenv" / "versions").glob("3.*/bin/python3"))
    for exe in filter(None, candidates):
        proc = subprocess.run([exe, "-c", "import sys, venv; print(sys.version_info[1])"], capture_output=True,
                              text=True)
        if proc.returncode == 0 and proc.stdout.strip() not in ("", str(sys.version_info[1])) and \
                int(proc.stdout) >= 9:
            return exe
    return sys.executable


def test_fmpy_in_a_venv_with_only_fmpy(portable, tmp_path):
    """fmpy in a fresh virtual environment of another Python minor version with only fmpy installed, no
    python3 on PATH: both FMUs with a changed parameter give the outputs this Python's fmpy gets."""
    if os.environ.get(ENV_FMPY_VENV) != "1":
        pytest.skip(f"installs fmpy into a fresh venv (tens of seconds): set {ENV_FMPY_VENV}=1 to run it")
    other = other_python()
    venv = tmp_path / "venv"
    subprocess.run([other, "-m", "venv", str(venv)], check=True, capture_output=True)
    pip = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "fmpy"], capture_output=True,
                         text=True)
    if pip.returncode != 0:
        pytest.skip(f"pip install fmpy failed (no package index?): {pip.stderr[-500:]}")
    for name in CASES:
        path, unzip = portable[name]
        copy = shutil.copytree(unzip, tmp_path / name)
        got = subprocess.run([str(venv / "bin" / "python"), "-I", "-c", FMPY_RUN] + _fmpy_args(path, copy, name),
                             capture_output=True, text=True, env=scrubbed_env(PATH="/nonexistent"), timeout=300)
        assert got.returncode == 0, got.stderr
        ref = subprocess.run([sys.executable, "-c", FMPY_RUN] + _fmpy_args(path, unzip, name),
                             capture_output=True, text=True, env=scrubbed_env(), timeout=300)
        assert ref.returncode == 0, ref.stderr
        assert [float(x) for x in got.stdout.split()] == [float(x) for x in ref.stdout.split()]


def test_a_bundled_builder_that_fails_is_an_error_with_its_reason(portable, host, tmp_path):
    """A bundled builder that exits without a plan (here a stand-in script in its place): fmi2Error at the end
    of initialization, and one message that names the bundled builder, how it ended and where its needs are
    written; no fallback to a Python that is not what the FMU was built with."""
    path, unzip = portable["SliderCrank"]
    copy = Path(shutil.copytree(unzip, tmp_path / "fmu"))
    app = copy / "resources" / freeze.BUNDLE_DIR / freeze.APP_NAME / freeze.APP_NAME
    app.write_text("#!/bin/sh\nexit 3\n")
    app.chmod(0o755)
    proc = subprocess.run([str(host)] + host_args(path, copy, "SliderCrank"), capture_output=True, text=True,
                          env=scrubbed_env(ANCF_FMU_PYTHON=sys.executable), timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "status=3" in line or "status=4" in line]
    assert any(f"the FMU's bundled builder {app}" in e and "it exited with status 3" in e and
               "documentation/index.html" in e for e in errors), proc.stderr


def test_sixteen_threads_build_and_step_both_fmus(portable, tmp_path):
    """16 threads of one C host start at one barrier, half on each FMU, each with a changed parameter: 16
    bundled builders at once; every thread of one FMU ends with the same outputs, each FMU's equal to a
    single instance's (no instance sees another's plan or state)."""
    exe = compile_c_host(tmp_path)
    args = []
    for name, (params, _, outputs) in CASES.items():
        (param, value), = params.items()
        args += (["--"] if args else []) + c_host_args(portable[name][0], param, value, outputs, portable[name][1])
    env = scrubbed_env()
    proc = subprocess.run([str(exe), "-threads", "16", "0.01", "0.001"] + args, capture_output=True, text=True,
                          timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    by_fmu = {}
    for row in (line.split() for line in proc.stdout.splitlines()):
        by_fmu.setdefault(row[2], set()).add(tuple(row[3:]))
    assert sorted(by_fmu) == ["0", "1"] and all(len(v) == 1 for v in by_fmu.values()), by_fmu
    for index, name in enumerate(CASES):
        single = subprocess.run([str(exe), "0.01", "0.001"] + c_host_args(
            portable[name][0], *next(iter(CASES[name][0].items())), CASES[name][2], portable[name][1]),
            capture_output=True, text=True, timeout=300, env=env)
        assert single.returncode == 0, single.stderr[-2000:]
        last = single.stdout.splitlines()[-1].split()
        assert next(iter(by_fmu[str(index)])) == tuple(last[2:]), (name, by_fmu, last)


def test_a_self_contained_fmu_says_what_it_needs(portable):
    """modelDescription.xml and documentation/index.html of a self-contained FMU name its own builder and
    the frozen app's glibc floor (read from the app with objdump), not the light flavour's python3."""
    from fmu_src.runtime.builder import REQUIREMENTS
    path, unzip = portable["SliderCrank"]
    md = read_model_description(str(path))
    assert md.description.endswith(freeze.SELF_CONTAINED_NOTE) and REQUIREMENTS not in md.description
    page = (Path(unzip) / "documentation" / "index.html").read_text()
    floor = freeze.app_floor(Path(unzip) / "resources" / freeze.BUNDLE_DIR / freeze.APP_NAME)
    assert floor["glibc"] != "unknown" and f"It needs glibc {floor['glibc']} or newer" in page
    assert "ANCF_FMU_PYTHON" not in page
