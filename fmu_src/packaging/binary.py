"""The FMU's binary: the C core (fmu_src/c/) with its FMI 2.0 layer, and the library's native entries (an
object compiled ahead of time from ancf_model.native), linked into binaries/linux64/<id>.so.

    cc -O2 -fPIC -shared -fvisibility=hidden -I<FMI 2.0 headers> <core>.c fmi2.c <native object> -o <id>.so \
       -lm -pthread -Wl,--version-script=<only fmi2*>

With zig (``zig`` on PATH, or the ``ziglang`` package in this Python) the link targets glibc 2.17
(``zig cc -target x86_64-linux-gnu.2.17``); otherwise the build's C compiler, and the binary needs the glibc
the build found (``glibc_floor`` reads it from the binary). Without a C compiler the build stops.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path
from typing import List, Optional

C_DIR = Path(__file__).resolve().parents[1] / "c"
#: the version-agnostic core, then the FMI 2.0 layer
CORE_SOURCES = ("records.c", "model.c", "plan.c", "builder.c", "instance.c", "values.c", "native.c", "state.c",
                "state_bytes.c")
FMI2_SOURCES = ("fmi2.c",)
PLATFORM = "linux64"
GLIBC_TARGET = "2.17"
NO_COMPILER = ("build_fmu: no C compiler found (tried $CC, cc, gcc, clang, and zig): the FMU's binary (its C core "
               "and the native model) cannot be built. Install one (Debian: apt-get install gcc) and rebuild.")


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


def zig_cc() -> Optional[List[str]]:
    """The command of zig's C compiler (``zig`` on PATH, or ``python -m ziglang``), or None."""
    zig = shutil.which("zig")
    if zig:
        return [zig, "cc"]
    try:
        import ziglang  # noqa: F401
    except ImportError:
        return None
    return [sys.executable, "-m", "ziglang", "cc"]


def fmi2_headers() -> Path:
    """The directory with fmi2Functions.h (fmpy ships the FMI 2.0 headers in its c-code/ folder)."""
    import fmpy
    d = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (d / "fmi2Functions.h").is_file():
        raise RuntimeError(f"the FMI 2.0 headers were not found ({d}/fmi2Functions.h)")
    return d


def compile_binary(dest: Path, native_object: Path, use_zig: Optional[bool] = None) -> Path:
    """Compile the core and the FMI 2.0 layer and link them with ``native_object`` into ``dest`` (a .so).
    ``use_zig``: None = when available. Raises RuntimeError with the compiler's output."""
    dest = Path(dest)
    zig = zig_cc() if use_zig is not False else None
    if use_zig and zig is None:
        raise RuntimeError("zig was asked for but is neither on PATH nor importable (pip install ziglang)")
    if zig:
        cc = zig + ["-target", f"x86_64-linux-gnu.{GLIBC_TARGET}"]
    else:
        found = find_c_compiler()
        if found is None:
            raise RuntimeError(NO_COMPILER)
        cc = [found]
    exports = dest.with_suffix(".map")
    exports.write_text("{ global: fmi2*; local: *; };\n")
    sources = [str(C_DIR / s) for s in CORE_SOURCES + FMI2_SOURCES]
    cmd = cc + ["-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", f"-I{fmi2_headers()}",
                f"-I{C_DIR}", *sources, str(native_object), "-o", str(dest), "-lm", "-pthread",
                f"-Wl,--version-script={exports}"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    exports.unlink()
    if proc.returncode != 0:
        raise RuntimeError(f"compiling the FMU binary failed ({' '.join(cmd)}):\n{proc.stderr}")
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
    """The library's native entries compiled ahead of time (fmu_src/packaging/native.py)."""
    try:
        from . import native
    except ImportError:
        raise RuntimeError("build_fmu: the ahead-of-time build of the native entries (fmu_src/packaging/native.py) "
                           "is missing; give a compiled object with --native-object") from None
    return Path(native.build_object(Path(workdir)))
