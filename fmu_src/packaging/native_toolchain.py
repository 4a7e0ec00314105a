"""The C toolchain of the native build, and what it checks in what it linked.

zig (the PyPI package ``ziglang``: ``python -m ziglang cc -target x86_64-linux-gnu.2.17``) links against
the symbol versions of the glibc named in the target, from any build machine. The fallback, the system
gcc, links against the build machine's glibc: its libm binds exp, log and pow to their newest versions
(GLIBC_2.29 on current systems), and that is then the floor. binutils make numba_rt.c's hidden symbols local
(objcopy) and read the results (nm, readelf, objdump): the symbols, the glibc versions, the instructions.
"""
from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, List, Optional, Sequence, Tuple

#: libm functions the entries may call (C99 <math.h>, double and float)
LIBM = frozenset(
    name + suffix
    for name in ("acos", "asin", "atan", "atan2", "cos", "sin", "tan", "cosh", "sinh", "tanh", "acosh", "asinh",
                 "atanh", "exp", "exp2", "expm1", "log", "log10", "log1p", "log2", "pow", "sqrt", "cbrt", "hypot",
                 "fmod", "remainder", "floor", "ceil", "trunc", "round", "rint", "nearbyint", "lround", "llround",
                 "fabs", "copysign", "fmin", "fmax", "fma", "frexp", "ldexp", "modf", "erf", "erfc", "tgamma",
                 "lgamma")
    for suffix in ("", "f")) | {"sincos", "sincosf"}   # GNU libm: LLVM merges sin(x) and cos(x) into sincos
#: libc's memory functions, which LLVM emits for its memset/memcpy/memmove intrinsics
LIBC = frozenset({"memset", "memcpy", "memmove"})
ALLOWED_UNDEFINED = LIBM | LIBC
#: numba runtime symbols that numba's code references and c/native/numba_rt.c defines (hidden)
SUPPORT_SYMBOLS = frozenset({"NRT_MemInfo_call_dtor", "numba_attempt_nocopy_reshape"})
#: where the build's own C sources are
C_NATIVE_DIR = Path(__file__).resolve().parents[1] / "c" / "native"


class NativeBuildError(RuntimeError):
    """The native build failed, or what it built breaks a rule (symbols, instructions)."""


@dataclass(frozen=True)
class Toolchain:
    name: str                   # "zig" or "gcc"
    driver: Tuple[str, ...]     # the compiler driver
    target_flags: Tuple[str, ...]
    cpu_flags: Tuple[str, ...]  # a baseline x86-64 CPU
    version: str

    @property
    def cc(self) -> Tuple[str, ...]:
        return self.driver + self.target_flags

    @property
    def identity(self) -> str:
        return f"{self.name} {self.version} cc {' '.join(self.target_flags + self.cpu_flags)}".replace("  ", " ")


def run(cmd: Sequence[str], what: str) -> str:
    proc = subprocess.run(list(cmd), capture_output=True, text=True)
    if proc.returncode != 0:
        raise NativeBuildError(f"{what} failed ({' '.join(cmd)}):\n{proc.stderr.strip() or proc.stdout.strip()}")
    return proc.stdout


def zig_toolchain(target: str) -> Optional[Toolchain]:
    if importlib.util.find_spec("ziglang") is None:
        return None
    zig = (sys.executable, "-m", "ziglang")
    version = run(zig + ("version",), "zig version").strip()
    return Toolchain("zig", zig + ("cc",), ("-target", target), ("-mcpu=x86_64",), version)


def gcc_toolchain() -> Optional[Toolchain]:
    gcc = shutil.which("gcc")
    if gcc is None:
        return None
    version = run([gcc, "-dumpfullversion"], "gcc -dumpfullversion").strip()
    machine = run([gcc, "-dumpmachine"], "gcc -dumpmachine").strip()
    if not machine.startswith("x86_64-") or "linux" not in machine:
        return None
    libc = os.confstr("CS_GNU_LIBC_VERSION") if "CS_GNU_LIBC_VERSION" in os.confstr_names else "unknown libc"
    return Toolchain("gcc", (gcc,), (), ("-march=x86-64", "-mtune=generic"), f"{version} ({machine}, {libc})")


def find_toolchain(target: str, toolchain: str = "auto") -> Toolchain:
    """zig for ``target`` (toolchain "auto" or "zig"), else the system gcc ("auto" or "gcc")."""
    if toolchain not in ("auto", "zig", "gcc"):
        raise ValueError(f"toolchain must be 'auto', 'zig' or 'gcc', got {toolchain!r}")
    found = zig_toolchain(target) if toolchain in ("auto", "zig") else None
    if found is None and toolchain in ("auto", "gcc"):
        found = gcc_toolchain()
    if found is None:
        wanted = {"auto": "zig (pip install ziglang) or gcc", "zig": "zig (pip install ziglang)",
                  "gcc": "gcc for x86_64 Linux"}[toolchain]
        raise NativeBuildError(f"no C toolchain for the native step: install {wanted}")
    for tool in ("nm", "readelf", "objdump", "objcopy"):
        if shutil.which(tool) is None:
            raise NativeBuildError(f"the native build checks its output with binutils: {tool} is not on PATH")
    return found


# ------------------------------------------------------------------ compiling and linking
def compile_support(tc: Toolchain, dest: Path) -> Path:
    """c/native/numba_rt.c -> dest (its symbols hidden)."""
    run(tc.cc + tc.cpu_flags + ("-O2", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror", "-c",
                                str(C_NATIVE_DIR / "numba_rt.c"), "-o", str(dest)), "compiling numba_rt.c")
    return dest


def partial_link(tc: Toolchain, objects: Iterable[Path], dest: Path) -> Path:
    """One relocatable object of ``objects`` (cc -r), its hidden symbols (numba_rt.c's) made local."""
    run(tc.cc + ("-r", "-nostdlib", "-o", str(dest), *map(str, objects)), "linking the native object")
    run(["objcopy", "--localize-hidden", str(dest)], "objcopy --localize-hidden")
    return dest


def link_shared(tc: Toolchain, obj: Path, dest: Path) -> Path:
    run(tc.cc + ("-shared", "-o", str(dest), str(obj), "-lm", "-Wl,-z,defs", f"-Wl,-soname,{dest.name}"),
        "linking the native shared library")
    return dest


# ------------------------------------------------------------------ reading what was built
@dataclass(frozen=True)
class Symbol:
    name: str
    bind: str        # GLOBAL, WEAK, LOCAL
    visibility: str  # DEFAULT, HIDDEN, ...
    defined: bool


def symbols(path: Path) -> List[Symbol]:
    """The symbol table of a relocatable object (readelf -sW)."""
    out = run(["readelf", "-sW", str(path)], f"readelf {path.name}")
    table = []
    for line in out.splitlines():
        parts = line.split()
        if len(parts) < 8 or not parts[0].rstrip(":").isdigit() or parts[3] in ("SECTION", "FILE"):
            continue
        table.append(Symbol(parts[7], parts[4], parts[5], parts[6] != "UND"))
    return table


def exported(table: Sequence[Symbol]) -> List[str]:
    return sorted(s.name for s in table if s.defined and s.bind in ("GLOBAL", "WEAK") and s.visibility == "DEFAULT")


def hidden(table: Sequence[Symbol]) -> List[str]:
    return sorted(s.name for s in table if s.defined and s.bind in ("GLOBAL", "WEAK") and s.visibility != "DEFAULT")


def undefined(table: Sequence[Symbol]) -> List[str]:
    return sorted({s.name for s in table if not s.defined and s.name})


def dynamic_symbols(path: Path, defined: bool) -> List[str]:
    """The dynamic symbols a shared library defines (or needs): nm -D."""
    out = run(["nm", "-D", "--defined-only" if defined else "--undefined-only", str(path)], f"nm -D {path.name}")
    return sorted({line.split()[-1].split("@")[0] for line in out.splitlines() if line.strip()})


def glibc_versions(path: Path) -> List[str]:
    """The GLIBC_ symbol versions a shared library references (objdump -T), oldest first."""
    out = run(["objdump", "-T", str(path)], f"objdump -T {path.name}")
    return sorted(set(re.findall(r"GLIBC_([0-9]+(?:\.[0-9]+)+)", out)), key=version_tuple)


def version_tuple(version: str) -> Tuple[int, ...]:
    return tuple(int(p) for p in version.split("."))


#: an AVX/AVX-512 register, or a VEX/EVEX-encoded instruction (AT&T mnemonics v... on vector registers)
_VECTOR = re.compile(r"%[yz]mm\d|\tv[a-z0-9]+\s+.*%[xyz]mm\d|%k[0-7]\b")


def vector_extension_instructions(path: Path, limit: int = 5) -> List[str]:
    """Instructions beyond SSE2 of the baseline: AVX (ymm), AVX-512 (zmm, mask registers) or any
    VEX-encoded one (objdump -d); the first ``limit``."""
    out = run(["objdump", "-d", "--no-show-raw-insn", str(path)], f"objdump -d {path.name}")
    return [line.strip() for line in out.splitlines() if _VECTOR.search(line)][:limit]


def explain_undefined(names: Iterable[str]) -> str:
    """One line per symbol outside the allowlist, with what it means."""
    lines = []
    for name in sorted(names):
        if name.startswith(("Py", "_Py")) or name.startswith(("numba_gil", "numba_unpickle", "numba_do_raise",
                                                               "numba_runtime")):
            why = "Python's C API or numba's Python helpers: the entries would need Python at run time"
        elif name.startswith("NRT_"):
            why = "numba's runtime allocator: an entry allocates (every array must be a view of a caller's buffer)"
        else:
            why = "not in the allowlist (libm's functions, memset, memcpy, memmove)"
        lines.append(f"  {name}: {why}")
    return "\n".join(lines)
