"""The ahead-of-time build of the native entries (fmu_src/packaging/native.py): a plain C host steps the
built library over a plan dumped from Python and gets the library's ``Simulation``'s numbers bit for bit;
the object exports the entries only, needs nothing outside the allowlist (no Python, no allocation),
has no AVX/VEX instruction, and needs glibc 2.17 at most when linked with zig.

The registry is the library's own (``ancf_model.native.cfuncs``). The first build compiles for minutes; it
is cached under the library's cache root.
"""
import ctypes
import math
import re
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

from fmu_src.packaging import native, native_toolchain as tools
from fmu_support import c_compiler
from fmu_src.packaging.native import NativeBuildError

REGISTRY = "ancf_model.native.cfuncs"
TOY = "native_toy"
HOST_C = Path(__file__).resolve().parents[1] / "c_host" / "native_host.c"
H, T_END = 1e-3, 1.6


def _build(tmp_path_factory, registry, toolchain="auto"):
    try:
        return native.build_native(registry, tmp_path_factory.mktemp("native"), toolchain=toolchain)
    except NativeBuildError as exc:
        if "no C toolchain" in str(exc) or "binutils" in str(exc):
            pytest.skip(str(exc))
        raise


@pytest.fixture(scope="session")
def library_build(tmp_path_factory):
    return _build(tmp_path_factory, REGISTRY)


@pytest.fixture(scope="session")
def gcc_build(tmp_path_factory):
    if tools.gcc_toolchain() is None:
        pytest.skip("no gcc for x86_64 Linux")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        build = _build(tmp_path_factory, REGISTRY, toolchain="gcc")
    return build, [str(w.message) for w in caught]


@pytest.fixture(scope="session")
def native_host(tmp_path_factory):
    cc = c_compiler()
    if cc is None:
        pytest.skip("no C compiler for the test host")
    exe = tmp_path_factory.mktemp("native_host") / "native_host"
    subprocess.run(cc + ["-O2", "-Wall", "-Wextra", "-Werror", f"-I{tools.C_NATIVE_DIR}", str(HOST_C), "-o",
                         str(exe), "-ldl"], check=True)
    return exe


def slider_crank_default():
    """The SliderCrank FMU's model at its default configuration (the slave's own parameter mapping)."""
    from ancf_model.simulation import Simulation
    from fmu_src.packaging.slaves import fmu_parameters, slave_class
    mech, integ = fmu_parameters("SliderCrank")
    return Simulation(slave_class("SliderCrank").make_system(**mech), t0=0.0, **integ)


@pytest.fixture(scope="session")
def slider_crank_run(tmp_path_factory):
    """The plan of the default SliderCrank dumped for the C host, the inputs of every step (the paper's
    crank torque at the step's start) and the library's outputs after init and after every step."""
    from ancf_model.drives import crank_torque_law
    from ancf_model.native.plan import build_plan

    sim = slider_crank_default()
    p = build_plan(sim)
    directory = tmp_path_factory.mktemp("slider_crank_plan")
    for key in ("F", "I", "S0", "SI0"):
        np.ascontiguousarray(getattr(p, key)).tofile(directory / f"{key}.bin")
    torque = crank_torque_law()
    steps = int(round(T_END / H))
    name = p.inputs[0]
    U = np.empty((steps, 1))
    Y = np.empty((steps + 1, len(p.outputs)))
    Y[0] = [sim.outputs()[n] for n in p.outputs]
    t = 0.0
    for k in range(steps):
        U[k, 0] = torque(t)
        sim.set_input(name, U[k, 0])
        result = sim.advance_to(t + H)
        assert result.success, result.message
        t += H
        Y[k + 1] = [sim.outputs()[n] for n in p.outputs]
    U.tofile(directory / "U.bin")
    return directory, steps, Y, p.outputs


# ------------------------------------------------------------------ the numbers
@pytest.mark.parametrize("linked_by", ["library_build", "gcc_build"])
def test_c_host_steps_bit_identical_to_the_library(linked_by, request, native_host, slider_crank_run):
    build = request.getfixturevalue(linked_by)
    build = build[0] if linked_by == "gcc_build" else build
    directory, steps, Y_lib, names = slider_crank_run
    (directory / "Y.bin").unlink(missing_ok=True)
    proc = subprocess.run([str(native_host), str(build.shared), str(directory), "mechanism", repr(H),
                           str(steps)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    Y = np.fromfile(directory / "Y.bin").reshape(Y_lib.shape)
    scale = np.abs(Y_lib).max(axis=0)
    worst = {n: float(d) for n, d in zip(names, np.abs(Y - Y_lib).max(axis=0) / scale)}
    assert np.array_equal(Y, Y_lib), f"relative differences per output: {worst}"
    # the run is the paper's: the crank turns (a check that the comparison is not of two idle runs)
    assert abs(Y_lib[-1, names.index("crank_angle")] - Y_lib[0, names.index("crank_angle")]) > 1.0


def test_wrapper_returns_the_status_or_raised_without_python(tmp_path_factory):
    build = _build(tmp_path_factory, TOY)
    lib = ctypes.CDLL(str(build.shared))
    step = lib.ancf_controller_step
    step.restype = ctypes.c_int64
    step.argtypes = [ctypes.c_void_p] * 6 + [ctypes.c_double] * 2 + [ctypes.c_void_p] * 4
    S, y, u = (ctypes.c_double * 1)(0.0), (ctypes.c_double * 1)(0.0), (ctypes.c_double * 1)(2.0)
    spare, ispare = (ctypes.c_double * 8)(), (ctypes.c_int64 * 8)()

    def call(h):
        return step(spare, ispare, S, ispare, spare, ispare, 0.0, h, u, spare, y, spare)

    assert call(0.25) == 0 and y[0] == 0.5
    assert call(-1.0) == -1 and S[0] == 0.5          # the entry's own status, nothing changed
    u[0] = math.nan
    raised = int(re.search(r"ANCF_NATIVE_RAISED \((-?\d+)\)", build.header.read_text())[1])
    assert call(0.25) == raised


# ------------------------------------------------------------------ the object
def test_object_exports_only_the_entries(library_build):
    table = tools.symbols(library_build.object)
    entries = {f"ancf_{family}_{entry}" for family in ("mechanism", "controller") for entry in ("sizes", "init", "step")}
    assert set(tools.exported(table)) == entries == set(library_build.symbols)
    assert tools.hidden(table) == []
    local = {s.name for s in table if s.defined and s.bind == "LOCAL"}
    assert tools.SUPPORT_SYMBOLS <= local                # numba_rt.c's, inside the object only
    globals_nm = subprocess.run(["nm", "-g", "--defined-only", str(library_build.object)], capture_output=True,
                                text=True, check=True).stdout.split()
    assert set(globals_nm[2::3]) == entries
    assert set(tools.dynamic_symbols(library_build.shared, defined=True)) == entries


def test_undefined_symbols_are_libm_and_libc_only(library_build):
    undefined = set(tools.undefined(tools.symbols(library_build.object)))
    assert undefined and undefined <= tools.ALLOWED_UNDEFINED
    assert not any(n.startswith(("Py", "_Py", "NRT_", "numba_")) for n in undefined)
    assert set(library_build.undefined) == undefined


def test_allowlist_names_python_and_allocation(tmp_path):
    tc = tools.find_toolchain(native.DEFAULT_TARGET)
    src = tmp_path / "bad.c"
    src.write_text("#include <math.h>\nvoid *PyErr_SetString(void *, const char *);\n"
                   "void *NRT_MemInfo_alloc_aligned(long, int);\n"
                   "double bad(double x) { PyErr_SetString(0, \"\"); NRT_MemInfo_alloc_aligned(8, 8); return exp(x); }\n")
    obj = tmp_path / "bad.o"
    tools.run(tc.cc + ("-c", str(src), "-o", str(obj)), "compiling bad.c")
    with pytest.raises(NativeBuildError) as err:
        native.check_undefined(obj)
    text = str(err.value)
    assert "PyErr_SetString: Python's C API" in text and "NRT_MemInfo_alloc_aligned: numba's runtime allocator" in text
    assert "exp:" not in text


def test_no_avx_or_vex_instructions(library_build):
    for path in (library_build.object, library_build.shared):
        asm = subprocess.run(["objdump", "-d", str(path)], capture_output=True, text=True, check=True).stdout
        assert "xmm" in asm                              # SSE2 double arithmetic is there
        assert not re.search(r"%[yz]mm", asm), path.name
    assert tools.vector_extension_instructions(library_build.object) == []


def test_header_declares_the_registry_entries(library_build):
    declared = native.header_prototypes(library_build.header.read_text())
    step = ["double *", "int64_t *", "double *", "int64_t *", "double *", "int64_t *", "double", "double",
            "double *", "double *", "double *", "double *"]
    for family in ("mechanism", "controller"):
        assert declared[f"ancf_{family}_step"] == ("int64_t", step)
        assert declared[f"ancf_{family}_sizes"] == ("int64_t", ["double *", "int64_t *", "int64_t *"])
    wrong = {"ancf_mechanism_step": ["int64_t", step[:7] + step[8:]]}     # h missing
    with pytest.raises(NativeBuildError, match="ancf_mechanism_step: the registry's C types"):
        native.check_header(wrong, library_build.header.read_text())


# ------------------------------------------------------------------ the glibc floor
def _newest_glibc(path):
    out = subprocess.run(["objdump", "-T", str(path)], capture_output=True, text=True, check=True).stdout
    found = re.findall(r"GLIBC_([0-9.]+)", out)
    return max(found, key=tools.version_tuple) if found else ""


def test_glibc_floor_with_zig(library_build):
    if not library_build.toolchain.startswith("zig"):
        pytest.skip("ziglang is not installed: the build fell back to gcc")
    assert library_build.floor == _newest_glibc(library_build.shared)
    assert tools.version_tuple(library_build.floor) <= (2, 17)


def test_gcc_floor_is_reported_and_warned(gcc_build):
    build, messages = gcc_build
    assert build.floor == _newest_glibc(build.shared)
    if tools.version_tuple(build.floor) > (2, 17):
        assert any(f"GLIBC_{build.floor}" in m for m in messages), messages


# ------------------------------------------------------------------ the cache
def test_second_build_comes_from_the_cache(library_build, tmp_path):
    again = native.build_native(REGISTRY, tmp_path)
    assert again.cached and again.key == library_build.key
    for a, b in ((again.object, library_build.object), (again.shared, library_build.shared)):
        assert a.read_bytes() == b.read_bytes()


def test_cache_key_covers_every_input(tmp_path, monkeypatch):
    files = native.input_files(REGISTRY)
    names = {p.name for p in files}
    assert {"native.py", "native_compile.py", "native_toolchain.py", "numba_rt.c", "ancf_native.h"} <= names
    assert {"cfuncs.py", "mechanism.py", "controller.py"} <= names                # the registry's package
    assert native.library_dir() / "integrators" / "generalized_alpha" / "step.py" in files
    # a changed source of a registry gives another key (a copy of the toy registry, edited)
    copy = tmp_path / "toy_copy.py"
    shutil.copy(Path(__file__).resolve().parent / f"{TOY}.py", copy)
    monkeypatch.syspath_prepend(str(tmp_path))
    key = native.object_key("toy_copy")
    with open(copy, "a") as fh:
        fh.write("\n# edited\n")
    assert native.object_key("toy_copy") != key


def test_bad_target_names_the_parameter(tmp_path):
    with pytest.raises(ValueError, match="target must be x86_64-linux-gnu"):
        native.build_native(REGISTRY, tmp_path, target="aarch64-linux-gnu")
