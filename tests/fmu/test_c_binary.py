"""The FMU binary's robustness: both FMUs instantiated from 2 and 8 threads at once, 50 runs each; 200
processes that load both FMUs, step, free and exit; libcosim instances destroyed after the interpreter ends;
valgrind over the C host (load, parallel start, step, state round trip, free, exit)."""
import concurrent.futures
import os
import shutil
import subprocess
import sys
import textwrap

import pytest

from fmu_support import SC_OUT, SU_OUT, c_host_args, scrubbed_env  # noqa: E402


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


def _both(paths, torque=0.01):
    return c_host_args(paths["SliderCrank"], "crank_torque", torque, SC_OUT) + ["--"] + \
        c_host_args(paths["SpinUp"], None, 0.0, SU_OUT)


@pytest.mark.parametrize("threads", [2, 8])
def test_parallel_start_of_both_fmus(fmus, c_host, threads):
    """A C host starts ``threads`` threads at one barrier, half on each FMU, each instantiating, stepping
    (with an FMU state round trip) and freeing its own instance; 50 processes, none fails, and every thread of
    one FMU ends with the same outputs (no instance sees another's state)."""
    _, paths = fmus
    cmd = [str(c_host), "-threads", str(threads), "-states", "0.01", "0.001"] + _both(paths)
    env = scrubbed_env()

    def run(k):
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
        return proc.returncode, proc.stdout, proc.stderr

    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(run, range(50)))
    failed = [(rc, err[-800:]) for rc, out, err in results if rc != 0]
    assert not failed, failed[:3]
    finals = set()
    for _, out, _ in results:
        rows = [line.split() for line in out.splitlines()]
        assert len(rows) == threads
        by_fmu = {}
        for row in rows:
            by_fmu.setdefault(row[2], set()).add(tuple(row[3:]))
        assert set(by_fmu) == {"0", "1"} and all(len(v) == 1 for v in by_fmu.values()), by_fmu
        finals.add(tuple(sorted((k, next(iter(v))) for k, v in by_fmu.items())))
    assert len(finals) == 1                                      # every process: the same numbers


def test_200_processes_load_step_free_and_exit_cleanly(fmus, c_host):
    """100 Python hosts (ctypes, unloading the binary after fmi2FreeInstance as fmpy does) and 100 C hosts,
    each loading both FMUs, stepping, freeing and exiting; two at a time. Every one exits with code 0."""
    _, paths = fmus
    python_cmd = [sys.executable, "-c", _CTYPES_WORKER]
    c_cmd = [str(c_host), "0.003", "0.001"] + _both(paths)
    for name, inp, outs in (("SliderCrank", "crank_torque", SC_OUT), ("SpinUp", None, SU_OUT)):
        args = c_host_args(paths[name], inp, 0.01, outs)
        python_cmd += args[:3] + [args[5]]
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
    binary, which never touches Python, frees its instances then (nothing logged, exit code 0)."""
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


def _valgrind_blocks(log):
    """valgrind's message blocks (lists of lines without the ==pid== prefix)."""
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
    return blocks


MEMORY_ERRORS = ("Invalid read", "Invalid write", "Invalid free", "Mismatched free", "Source and destination overlap",
                 "Syscall param", "Use of uninitialised", "Conditional jump")


def _errors_in(binary, log):
    """(memory errors and definite leaks with a frame of ``binary`` in their stack, all of them)"""
    blocks = [b for b in _valgrind_blocks(log)
              if b[0].startswith(MEMORY_ERRORS) or ("definitely lost" in b[0] and "blocks are" in b[0])]
    return [b for b in blocks if any(binary in f for f in b[1:])], blocks


def test_valgrind_no_invalid_access_or_leak_in_our_binary(fmus, c_host):
    """valgrind --leak-check=full over the C host running both FMUs at their start values (the prebuilt plans:
    no builder process, no Python, no numba anywhere) from two threads at once, with an FMU state round trip
    (one state left to fmi2FreeInstance), then free and exit: no memory error and no definitely lost block
    with a frame in either binary."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind not found on PATH (Debian: apt-get install valgrind)")
    _, paths = fmus
    cmd = [valgrind, "--error-limit=no", "--num-callers=40", "--leak-check=full", "--show-leak-kinds=definite",
           str(c_host), "-threads", "2", "-states", "0.004", "0.001"] + _both(paths)
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=scrubbed_env())
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "ERROR SUMMARY" in proc.stderr and len(proc.stdout.splitlines()) == 2
    for name in ("SliderCrank.so", "SpinUp.so"):
        ours, _ = _errors_in(name, proc.stderr)
        assert not ours, ["\n".join(b) for b in ours]
    assert "definitely lost: 0 bytes" in proc.stderr or "no leaks are possible" in proc.stderr, proc.stderr[-2000:]


def test_valgrind_filter_reports_errors_of_our_binary():
    """The valgrind filter above flags a memory error and a definite leak with a frame of the binary, and
    leaves errors without a frame of ours alone."""
    log = "\n".join([
        "==1== Invalid read of size 8",
        "==1==    at 0x1: plan_parse (plan.c:1)",
        "==1==    by 0x2: fmi2Instantiate (in /tmp/u/binaries/linux64/SliderCrank.so)",
        "==1== ",
        "==1== 16 bytes in 1 blocks are definitely lost in loss record 1 of 1",
        "==1==    at 0x3: malloc (vg_replace_malloc.c:1)",
        "==1==    by 0x4: core_get_state (in /tmp/u/binaries/linux64/SliderCrank.so)",
        "==1== ",
        "==1== Invalid read of size 8",
        "==1==    at 0x7: strncmp (strcmp-sse2.S:160)",
        "==1==    by 0x8: is_dst (dl-load.c:216)",
        "==1== ",
    ])
    ours, blocks = _errors_in("SliderCrank.so", log)
    assert len(blocks) == 3
    assert [b[0].split(" of ")[0] for b in ours] == ["Invalid read", "16 bytes in 1 blocks are definitely lost in loss record 1"]
