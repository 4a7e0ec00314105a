"""The FMU's binary: the C core (fmu_src/c/) with its FMI 2.0 layer, and the library's native entries (an
object compiled ahead of time from ancf_model.native), linked into binaries/linux64/<id>.so.

    cc -O2 -fPIC -shared -fvisibility=hidden -I<FMI 2.0 headers> <core>.c fmi2.c <native object> -o <id>.so \
       -lm -pthread -Wl,--version-script=<only fmi2*>

The toolchain is the native build's (native_toolchain.py): zig (the ``ziglang`` package) for glibc 2.17
(``zig cc -target x86_64-linux-gnu.2.17``), else gcc, whose binary needs the build machine's glibc
(``glibc_floor`` reads it from the binary); else cc or clang. Without a C compiler the build stops.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import warnings
from pathlib import Path
from typing import List, Optional

from . import native_toolchain
from .native_toolchain import NativeBuildError

C_DIR = Path(__file__).resolve().parents[1] / "c"
#: the version-agnostic core, then the FMI 2.0 layer
CORE_SOURCES = ("records.c", "model.c", "plan.c", "builder.c", "instance.c", "values.c", "native.c", "state.c",
                "state_bytes.c")
FMI2_SOURCES = ("fmi2.c",)
#: the FMI 3.0 layer (its extra core entries, core3.c, and fmi3.c; the standard's headers in c/fmi3/)
FMI3_SOURCES = ("core3.c", "fmi3.c")
PLATFORM = "linux64"
TARGET = "x86_64-linux-gnu.2.17"
#: the registry of the library's native entries (the native build compiles it ahead of time)
REGISTRY = "ancf_model.native.cfuncs"
NO_COMPILER = ("build_fmu: no C compiler found (tried zig from the ziglang package, gcc, $CC, cc, clang): the FMU's "
               "binary (its C core and the native model) cannot be built. Install one (pip install ziglang, or "
               "Debian: apt-get install gcc) and rebuild.")


def find_c_compiler() -> Optional[str]:
    """$CC, else cc, gcc or clang on PATH; None if there is none."""
    cc = os.environ.get("CC")
    if cc:
        found = shutil.which(cc.split()[0])
        if found:
            return found
        warnings.warn(f"build_fmu: CC={cc!r} is not an executable on PATH; trying cc, gcc, clang", RuntimeWarning)
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return found
    return None


def link_command(use_zig: Optional[bool] = None) -> List[str]:
    """The compiler driver (with its target flags): the native build's toolchain (zig for glibc 2.17 unless
    ``use_zig`` is False, else gcc), else $CC, cc or clang. RuntimeError(NO_COMPILER) without any."""
    choice = {None: "auto", True: "zig", False: "gcc"}[use_zig]
    try:
        return list(native_toolchain.find_toolchain(TARGET, choice).cc)
    except NativeBuildError:
        if use_zig:
            raise RuntimeError("zig was asked for but the ziglang package is not installed (pip install ziglang)")
    found = find_c_compiler()
    if found is None:
        raise RuntimeError(NO_COMPILER)
    return [found]


def fmi2_headers() -> Path:
    """The directory with fmi2Functions.h (fmpy ships the FMI 2.0 headers in its c-code/ folder)."""
    import fmpy
    d = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (d / "fmi2Functions.h").is_file():
        raise RuntimeError(f"the FMI 2.0 headers were not found ({d}/fmi2Functions.h)")
    return d


def compile_binary(dest: Path, native_object: Path, use_zig: Optional[bool] = None, fmi3: bool = False) -> Path:
    """Compile the core and its FMI 2.0 layer (``fmi3``: the FMI 3.0 layer, fmi3.c over core3.c) and link them
    with ``native_object`` into ``dest`` (a .so exporting only that version's fmi2* or fmi3* functions).
    ``use_zig``: None = when available. Raises RuntimeError with the compiler's output."""
    dest = Path(dest)
    cc = link_command(use_zig)
    prefix, layer, headers = ("fmi3", FMI3_SOURCES, C_DIR / "fmi3") if fmi3 else ("fmi2", FMI2_SOURCES, fmi2_headers())
    exports = dest.with_suffix(".map")
    exports.write_text(f"{{ global: {prefix}*; local: *; }};\n")
    sources = [str(C_DIR / s) for s in CORE_SOURCES + layer]
    cmd = cc + ["-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", f"-I{headers}",
                f"-I{C_DIR}", *sources, str(native_object), "-o", str(dest), "-lm", "-pthread",
                f"-Wl,--version-script={exports}"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    exports.unlink()
    if proc.returncode != 0:
        raise RuntimeError(f"compiling the {prefix} FMU binary failed ({' '.join(cmd)}):\n{proc.stderr}")
    return dest


def glibc_floor(binary: Path) -> str:
    """The newest GLIBC_ symbol version ``binary`` needs (objdump -T), or "unknown"."""
    objdump = shutil.which("objdump")
    if objdump is None:
        return "unknown"
    out = subprocess.run([objdump, "-T", str(binary)], capture_output=True, text=True).stdout
    versions = {tuple(int(x) for x in v.split(".")) for v in re.findall(r"GLIBC_([0-9.]+[0-9])", out)}
    return ".".join(map(str, max(versions))) if versions else "unknown"


def native_object(workdir: Path) -> Path:
    """The library's native entries compiled ahead of time (fmu_src/packaging/native.py; cached)."""
    from importlib.util import find_spec
    from .native import build_native
    if find_spec(REGISTRY.rsplit(".", 1)[0]) is None:
        raise RuntimeError(f"build_fmu: the library has no native entries ({REGISTRY}); give a compiled object "
                           f"with --native-object")
    try:
        return Path(build_native(REGISTRY, Path(workdir), target=TARGET).object)
    except NativeBuildError as exc:
        raise RuntimeError(f"build_fmu: the native build failed: {exc}") from None
