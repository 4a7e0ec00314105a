"""The FMU's binary: our FMI 2.0 binary compiled from fmu_src/c/, or pythonfmu 0.7's as the fallback.

    cc -O2 -fPIC -shared -fvisibility=hidden -Wall -Wextra -I<FMI 2.0 headers> core.c python_link.c fmi2.c \
       -o <id>.so -ldl -pthread

Without a C compiler the FMUs get pythonfmu's libpythonfmu-export.so, with a warning (see its limits below).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Optional, Tuple

C_DIR = Path(__file__).resolve().parents[1] / "c"
#: the sources of the FMI 2.0 binary: the model-agnostic core, the Python link, the FMI 2.0 layer
FMI2_SOURCES = ("core.c", "python_link.c", "fmi2.c")
PLATFORM = "linux64"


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


def fmi2_headers() -> Optional[Path]:
    """The directory with fmi2Functions.h (fmpy ships the FMI 2.0 headers in its c-code/ folder)."""
    try:
        import fmpy
    except ImportError:
        return None
    d = Path(fmpy.__file__).resolve().parent / "c-code"
    return d if (d / "fmi2Functions.h").is_file() else None


def compile_binary(dest: Path, compiler: Optional[str] = None) -> Path:
    """Compile the FMI 2.0 binary from fmu_src/c/ into ``dest`` (a .so). Raises RuntimeError with the
    compiler's output."""
    compiler = compiler or find_c_compiler()
    if compiler is None:
        raise RuntimeError("no C compiler found (set CC, or install cc/gcc/clang)")
    headers = fmi2_headers()
    if headers is None:
        raise RuntimeError("the FMI 2.0 headers were not found (fmpy's c-code/fmi2Functions.h)")
    sources = [str(C_DIR / s) for s in FMI2_SOURCES]
    cmd = [compiler, "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", f"-I{headers}",
           *sources, "-o", str(dest), "-ldl", "-pthread"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"compiling {', '.join(FMI2_SOURCES)} failed ({' '.join(cmd)}):\n{proc.stderr}")
    return dest


def pythonfmu_binary() -> Path:
    import pythonfmu
    return Path(pythonfmu.__file__).resolve().parent / "resources" / "binaries" / PLATFORM / "libpythonfmu-export.so"


def prepare_binary(kind: str = "auto", workdir: Optional[Path] = None) -> Tuple[str, Path]:
    """("ours", path) or ("pythonfmu", path). kind "auto" falls back to pythonfmu's binary, with a warning,
    when there is no C compiler."""
    if kind not in ("auto", "ours", "pythonfmu"):
        raise ValueError(f"binary must be 'auto', 'ours' or 'pythonfmu', got {kind!r}")
    if kind == "pythonfmu":
        return "pythonfmu", pythonfmu_binary()
    workdir = Path(workdir or tempfile.mkdtemp(prefix="fmi2_cs_"))
    compiler = find_c_compiler()
    if compiler is None:
        if kind == "ours":
            raise RuntimeError("build_fmu: no C compiler found (set CC, or install cc/gcc/clang); "
                               "cannot build our FMI binary")
        msg = ("build_fmu: NO C COMPILER FOUND (tried $CC, cc, gcc, clang): the FMUs get pythonfmu 0.7's binary "
               "instead of ours. That binary needs libpython preloaded (LD_PRELOAD) in C tools, reports every "
               "error as fmi2Fatal, cannot interpolate inputs, and may crash at process exit. Install a C "
               "compiler and rebuild.")
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
        print(msg, file=sys.stderr)
        return "pythonfmu", pythonfmu_binary()
    return "ours", compile_binary(workdir / "fmi2_cs.so", compiler)
