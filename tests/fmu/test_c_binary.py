"""Our FMI binary's robustness: 200 processes that load both FMUs, step, free and exit; libcosim instances
destroyed after the interpreter ends; one valgrind run in each kind of host."""
import concurrent.futures
import os
import shutil
import subprocess
import sys
import textwrap

import pytest

from fmu_support import FMPY_WORKER, ROOT, SC_OUT, SU_OUT, c_host_args, scrubbed_env, unzipped  # noqa: E402
from fmu_src.packaging.binary import prepare_binary  # noqa: E402
from fmu_src.packaging.build import package  # noqa: E402


_CTYPES_WORKER = r"""
import ctypes, sys
from _ctypes import dlclose
LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", ctypes.c_void_p), ("freeMemory", ctypes.c_void_p),
                ("stepFinished", ctypes.c_void_p), ("componentEnvironment", ctypes.c_void_p)]
def log(env, name, status, category, message):
    if status > 1:
        print("log", status, message.decode(), file=sys.stderr)
callbacks = Callbacks(LOGGER(log), None, None, None, None)
out = []
args = sys.argv[1:]
for binary, guid, resources, out_vr in zip(args[0::4], args[1::4], args[2::4], args[3::4]):
    lib = ctypes.CDLL(binary)
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    c = lib.fmi2Instantiate(b"p", 1, guid.encode(), resources.encode(), ctypes.byref(callbacks), 0, 0)
    assert c, "fmi2Instantiate failed"
    c = ctypes.c_void_p(c)
    assert lib.fmi2SetupExperiment(c, 0, ctypes.c_double(0), ctypes.c_double(0), 0, ctypes.c_double(0)) == 0
    assert lib.fmi2EnterInitializationMode(c) == 0 and lib.fmi2ExitInitializationMode(c) == 0
    for k in range(3):
        assert lib.fmi2DoStep(c, ctypes.c_double(k * 1e-3), ctypes.c_double(1e-3), 1) == 0
    vr, value = (ctypes.c_uint * 1)(int(out_vr)), (ctypes.c_double * 1)()
    assert lib.fmi2GetReal(c, vr, 1, value) == 0
    out.append(value[0])
    assert lib.fmi2Terminate(c) == 0
    lib.fmi2FreeInstance(c)
    dlclose(lib._handle)        # as fmpy's freeInstance does
print("ok", *out)
"""


def test_200_processes_load_step_free_and_exit_cleanly(fmus, c_host):
    """100 Python hosts (ctypes, unloading the binary after fmi2FreeInstance as fmpy does) and 100 C hosts,
    each loading both FMUs, stepping, freeing and exiting; two at a time. Every one exits with code 0
    (pythonfmu 0.7's binary aborted at exit in about 1 run in 4 on one machine)."""
    _, paths = fmus
    python_cmd = [sys.executable, "-c", _CTYPES_WORKER]
    c_cmd = [str(c_host), "0.003", "0.001"]
    for name, inp, outs in (("SliderCrank", "crank_torque", SC_OUT), ("SpinUp", None, SU_OUT)):
        args = c_host_args(paths[name], inp, 0.01, outs)
        python_cmd += args[:3] + [args[5]]
        c_cmd += args + ["--"]
    c_cmd = c_cmd[:-1]
    env = scrubbed_env()

    def run(k):
        cmd = python_cmd if k % 2 == 0 else c_cmd
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=None if k % 2 == 0 else env)
        return k, proc.returncode, proc.stdout, proc.stderr

    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(run, range(200)))
    failed = [(k, rc, err[-500:]) for k, rc, out, err in results if rc != 0]
    assert not failed, failed
    assert all(out.startswith("ok") for k, rc, out, err in results if k % 2 == 0)
    assert all(len(out.splitlines()) == 6 for k, rc, out, err in results if k % 2 == 1)
    assert len({out for k, rc, out, err in results if k % 2 == 0}) == 1       # the same numbers every time


def test_libcosim_instances_freed_after_the_interpreter_ends(fmus):
    """libcosimpy objects that live until the script ends are destroyed after Python has finalized: the
    binary then only frees its C memory (fmi2Terminate and fmi2FreeInstance return fmi2OK, nothing is
    logged, the process exits with 0)."""
    pytest.importorskip("libcosimpy")
    _, paths = fmus
    script = textwrap.dedent("""
        import sys
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimSlave import CosimLocalSlave
        log_output_level(CosimLogLevel.WARNING)
        ex = CosimExecution.from_step_size(step_size=1_000_000)
        slaves = [CosimLocalSlave(fmu_path=p, instance_name=f"s{i}") for i, p in enumerate(sys.argv[1:])]
        for s in slaves:
            ex.add_local_slave(s)
        assert ex.step(step_count=3)
        print("stepped")
    """)
    proc = subprocess.run([sys.executable, "-c", script, str(paths["SliderCrank"]), str(paths["SpinUp"])],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "stepped", proc.stderr[-2000:]
    assert "fatal" not in proc.stderr.lower() and "error" not in proc.stderr.lower(), proc.stderr[-2000:]


def _valgrind_errors_in(binary, log):
    """valgrind's error blocks that concern ``binary``: memory errors (invalid read, write or free) with a
    frame of ``binary`` anywhere in their stack, and uses of uninitialised values with a frame of ``binary``
    except inside CPython's own start-up (Py_InitializeEx, which valgrind flags without us: CPython is not
    built for it). Returns (all error blocks, those)."""
    blocks, current = [], []
    for line in log.splitlines():
        body = line.split("== ", 1)[-1] if line.startswith("==") else line
        if not body.strip():
            if current:
                blocks.append(current)
            current = []
        else:
            current.append(body)
    if current:
        blocks.append(current)
    memory = ("Invalid read", "Invalid write", "Invalid free", "Mismatched free", "Source and destination overlap",
              "Syscall param")
    uninitialised = ("Use of uninitialised", "Conditional jump")
    errors = [b for b in blocks if b[0].startswith(memory + uninitialised)]
    ours = []
    for b in errors:
        frames = b[1:]
        mine = [i for i, f in enumerate(frames) if binary in f]
        if not mine:
            continue
        if b[0].startswith(memory) or not any("Py_InitializeEx" in f for f in frames[:mine[0]]):
            ours.append(b)
    return errors, ours


def test_valgrind_no_invalid_access_in_our_binary(c_host, tmp_path):
    """valgrind (PYTHONMALLOC=malloc) over load, three steps, free and exit of our binary, in a Python host (fmpy,
    which unloads the binary after fmi2FreeInstance; the host interpreter finalizes at exit) and in the C host
    (the binary starts Python and never finalizes it): no error that concerns the binary.

    The slave is the trivial y = u one (benchmarks/trivial_slave.py), packed by the build with our binary: the
    binary is the same in every FMU, and under valgrind the mechanism FMUs' numba import alone takes many
    minutes. (Run by hand on SliderCrank and SpinUp, the runs report invalid reads inside ld.so's own rpath
    handling and uninitialised values inside CPython, none with a frame of ours; pythonfmu 0.7's binary shows
    an invalid read in its finalizer.)"""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind not found on PATH (Debian: apt-get install valgrind)")
    fmu = package(ROOT / "benchmarks" / "trivial_slave.py", "Trivial", tmp_path / "trivial",
                            binary=prepare_binary("ours", tmp_path))
    base = [valgrind, "--error-limit=no", "--num-callers=40"]
    py = base + [sys.executable, "-c", FMPY_WORKER, str(fmu), str(unzipped(fmu))]
    c = base + [str(c_host), "0.003", "0.001"] + c_host_args(fmu, "u", 0.5, ("y",))
    runs = {"python": subprocess.Popen(py, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                       env=dict(os.environ, PYTHONMALLOC="malloc")),
            "c": subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  env=scrubbed_env(PYTHONMALLOC="malloc"))}
    for host, proc in runs.items():
        out, err = proc.communicate(timeout=900)
        assert proc.returncode == 0, (host, err[-3000:])
        assert "ERROR SUMMARY" in err
        _, ours = _valgrind_errors_in("Trivial.so", err)
        assert not ours, (host, ["\n".join(b) for b in ours])
        assert out.strip(), host


def test_valgrind_filter_reports_errors_of_our_binary():
    """The valgrind filter above flags a memory error with a frame of the binary, an uninitialised value used
    in it, and leaves CPython's start-up noise and errors without a frame of ours alone."""
    log = "\n".join([
        "==1== Invalid read of size 8",
        "==1==    at 0x1: PyObject_GetAttr (object.c:1)",
        "==1==    by 0x2: fmi2DoStep (in /tmp/u/binaries/linux64/SliderCrank.so)",
        "==1== ",
        "==1== Conditional jump or move depends on uninitialised value(s)",
        "==1==    at 0x3: maybe_small_long (longobject.c:71)",
        "==1==    by 0x4: Py_InitializeEx (pylifecycle.c:1292)",
        "==1==    by 0x5: fmi2Instantiate (in /tmp/u/binaries/linux64/SliderCrank.so)",
        "==1== ",
        "==1== Use of uninitialised value of size 8",
        "==1==    at 0x6: fmi2GetReal (in /tmp/u/binaries/linux64/SliderCrank.so)",
        "==1== ",
        "==1== Invalid read of size 8",
        "==1==    at 0x7: strncmp (strcmp-sse2.S:160)",
        "==1==    by 0x8: is_dst (dl-load.c:216)",
        "==1== ",
    ])
    errors, ours = _valgrind_errors_in("SliderCrank.so", log)
    assert len(errors) == 4
    assert [b[0] for b in ours] == ["Invalid read of size 8", "Use of uninitialised value of size 8"]
    assert "fmi2DoStep" in ours[0][2] and "fmi2GetReal" in ours[1][1]
