"""The ahead-of-time build of the library's native entries: from a registry of numba cfuncs to one
relocatable object that the FMU's binary links, for a baseline x86-64 CPU, with only the entries
exported and nothing of Python left in it.

    build = build_native("ancf_model.native.cfuncs", dest_dir)
    build.object    dest_dir/ancf_native.o      the FMU's binary links it (cc ... ancf_native.o -lm)
    build.shared    dest_dir/libancf_native.so  the same as a shared library (tests, ctypes)
    build.header    dest_dir/ancf_native.h      the entries' prototypes (c/native/ancf_native.h)
    build.symbols   the entries it exports;  build.floor: the newest GLIBC_ version the library needs

The registry (a module, or its name) is the only input: its ``CFUNCS`` maps each entry's C name to
(Python function, numba signature). The build:
  1. compile (``native_compile``, in a subprocess with NUMBA_CPU_NAME=generic and a numba cache of its
     own): each entry's LLVM IR with a thin C-ABI wrapper, one module with all but the entries
     internal, global dead-code elimination, a PIC object for cpu x86-64 -> entries.o
  2. link (``native_toolchain``: zig for the target's glibc, else gcc with a warning naming the floor):
     ancf_native.o = entries.o + c/native/numba_rt.o (cc -r; numba_rt's symbols then made local),
     libancf_native.so (cc -shared -lm)
  3. check, or fail naming the culprit: the object exports exactly the entries, each declared in
     ancf_native.h with the same C types; its undefined symbols are all in the allowlist (libm, memset,
     memcpy, memmove: a Python API symbol would mean Python at run time, an NRT one an allocation); no
     AVX or VEX instruction.
Both stages are cached under the library's cache root, ``native/<key>``; a key hashes every input of
its stage (the library's and the registry's sources, this build's code and C sources, the target, the
toolchain, and the versions of Python, numba, llvmlite and numpy), so a stale entry is never found.
"""
from __future__ import annotations

import hashlib
import importlib.metadata
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Dict, List, Tuple, Union

from . import native_toolchain as tools
from .native_toolchain import NativeBuildError

DEFAULT_TARGET = "x86_64-linux-gnu.2.17"
OBJECT, SHARED, HEADER = "ancf_native.o", "libancf_native.so", "ancf_native.h"
HERE = Path(__file__).resolve().parent
REPO_ROOT = HERE.parents[1]
BUILD_CODE = (HERE / "native.py", HERE / "native_compile.py", HERE / "native_toolchain.py",
              tools.C_NATIVE_DIR / "numba_rt.c", tools.C_NATIVE_DIR / HEADER)


@dataclass(frozen=True)
class NativeBuild:
    object: Path                # relocatable object: the entries global, the rest local or hidden
    shared: Path                # shared library of the same object (for tests)
    header: Path                # the entries' prototypes
    symbols: Tuple[str, ...]    # the entries, exported
    floor: str                  # newest GLIBC_ version the shared library references ("2.2.5"; "" if none)
    toolchain: str              # what linked it
    undefined: Tuple[str, ...]  # what the object leaves to libm and libc
    key: str                    # cache key of the link stage
    cached: bool                # both stages came from the cache
    seconds: float              # wall time of this call


def build_native(registry: Union[str, ModuleType], dest_dir, *, target: str = DEFAULT_TARGET,
                 toolchain: str = "auto") -> NativeBuild:
    """Build (or take from the cache) the native object of ``registry``'s entries into ``dest_dir``.
    ``toolchain``: "auto" (zig if ``ziglang`` is installed, else gcc), "zig" or "gcc". Raises
    NativeBuildError naming what failed."""
    start = time.perf_counter()
    name = registry_name(registry)
    glibc = parse_target(target)
    tc = tools.find_toolchain(target, toolchain)
    from ancf_model.compiled.jit import cache_root
    root = cache_root() / "native"
    obj_dir = root / object_key(name)
    link_dir = obj_dir / ("link-" + _digest([obj_dir.name, target, tc.identity]))
    cached = (link_dir / "build.json").is_file()
    if not cached:
        entries = compile_entries(name, obj_dir, numba_cache=root / "numba" / _registry_digest(name))
        _publish(link_dir, lambda tmp: link(entries, obj_dir / "entries.o", tmp, tc))
    manifest = json.loads((link_dir / "build.json").read_text())
    _verify(link_dir, manifest)
    dest = Path(dest_dir)
    dest.mkdir(parents=True, exist_ok=True)
    for file in (OBJECT, SHARED, HEADER):
        shutil.copyfile(link_dir / file, dest / file)
    floor = manifest["floor"]
    if glibc is not None and floor and tools.version_tuple(floor) > glibc:
        why = " (ziglang is not installed)" if toolchain == "auto" else ""
        warnings.warn(f"the native step was linked with {tc.name}{why}: it needs glibc "
                      f"{floor} (GLIBC_{floor}, from the build machine's libm), not the {glibc[0]}.{glibc[1]} of "
                      f"target {target}; pip install ziglang for that floor", RuntimeWarning, stacklevel=2)
    return NativeBuild(dest / OBJECT, dest / SHARED, dest / HEADER, tuple(manifest["symbols"]), floor,
                       manifest["toolchain"], tuple(manifest["undefined"]), link_dir.name, cached,
                       time.perf_counter() - start)


# ------------------------------------------------------------------ inputs and keys
def registry_name(registry) -> str:
    if isinstance(registry, ModuleType):
        return registry.__name__
    if isinstance(registry, str) and re.fullmatch(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*", registry):
        return registry
    raise TypeError(f"registry must be a module or a module name, got {registry!r}")


def parse_target(target: str):
    """The glibc version (major, minor) of ``target``, or None for the build machine's."""
    m = re.fullmatch(r"x86_64-linux-gnu(?:\.(\d+)\.(\d+))?", target)
    if m is None:
        raise ValueError(f"target must be x86_64-linux-gnu or x86_64-linux-gnu.MAJOR.MINOR (a glibc version), "
                         f"got {target!r}")
    return (int(m[1]), int(m[2])) if m[1] else None


def registry_paths(name: str) -> Tuple[Path, Path]:
    """(the directory the registry is imported from, its top-level package or module)."""
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.origin or not Path(spec.origin).is_file():
        raise ValueError(f"registry {name!r} is not an importable module")
    origin = Path(spec.origin).resolve()
    root = origin.parents[name.count(".")] if origin.name != "__init__.py" else origin.parents[name.count(".") + 1]
    top = root / name.split(".")[0]
    return root, (top if top.is_dir() else origin)


def library_dir() -> Path:
    from ancf_model.compiled.jit import PACKAGE_DIR
    return PACKAGE_DIR


def input_files(name: str) -> List[Path]:
    """Every file the compile stage reads: the library's sources, the registry's (when it lives outside the
    library), this build's code and C sources."""
    lib = library_dir()
    _, top = registry_paths(name)
    files = sorted(lib.rglob("*.py"))
    if lib not in top.parents and top != lib:
        files += sorted(top.rglob("*.py")) if top.is_dir() else [top]
    return files + list(BUILD_CODE)


def versions() -> Dict[str, str]:
    found = {"python": sys.version}
    for dist in ("numba", "llvmlite", "numpy"):
        found[dist] = importlib.metadata.version(dist)
    return found


def _digest(parts) -> str:
    h = hashlib.sha256()
    for part in parts:
        h.update(part if isinstance(part, bytes) else str(part).encode())
        h.update(b"\0")
    return h.hexdigest()[:20]


def _files_digest(files) -> List[bytes]:
    """Each file's path (relative to the checkout or to where the library is installed) and content."""
    roots = [REPO_ROOT, library_dir().parent]
    out = []
    for path in files:
        label = next((path.relative_to(r) for r in roots if r in path.parents), path)
        out += [str(label).encode(), path.read_bytes()]
    return out


def object_key(name: str) -> str:
    """Key of the compile stage: the registry, every input file, the versions, the CPU it is built for."""
    return _digest([name, "x86_64 cpu x86-64", json.dumps(versions(), sort_keys=True)]
                   + _files_digest(input_files(name)))


def _registry_digest(name: str) -> str:
    """The numba cache of the compile stage: one per registry that lives outside the library (its code may
    change what the library's kernels call), the library's own otherwise."""
    lib = library_dir()
    _, top = registry_paths(name)
    if lib in top.parents or top == lib:
        return "library"
    return "registry-" + _digest(_files_digest(sorted(top.rglob("*.py")) if top.is_dir() else [top]))


# ------------------------------------------------------------------ the stages
def raised_status() -> int:
    text = (tools.C_NATIVE_DIR / HEADER).read_text()
    m = re.search(r"#define\s+ANCF_NATIVE_RAISED\s+\((-?\d+)\)", text)
    if m is None:
        raise NativeBuildError(f"{HEADER} defines no ANCF_NATIVE_RAISED")
    return int(m[1])


def compile_entries(name: str, obj_dir: Path, numba_cache: Path) -> dict:
    """The compile stage (cached in ``obj_dir``): entries.o and its compile.json."""
    if obj_dir.is_dir() and not (obj_dir / "compile.json").is_file():
        shutil.rmtree(obj_dir)                  # damaged: published directories are complete
    if not obj_dir.is_dir():
        root, _ = registry_paths(name)
        env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
        env.update(NUMBA_CPU_NAME="generic", NUMBA_CPU_FEATURES="", ANCF_MODEL_CACHE_DIR=str(numba_cache))
        paths = [str(REPO_ROOT), str(library_dir().parent), str(root)] + [env.get("PYTHONPATH", "")]
        env["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(p for p in paths if p))
        print(f"native build: compiling {name} for a baseline x86-64 CPU (minutes; cached in {obj_dir})",
              file=sys.stderr)

        def run(tmp: Path):
            cmd = [sys.executable, "-m", "fmu_src.packaging.native_compile", name, str(tmp), str(raised_status())]
            proc = subprocess.run(cmd, env=env, cwd=str(REPO_ROOT), capture_output=True, text=True)
            if proc.returncode != 0:
                tail = "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-25:])
                raise NativeBuildError(f"compiling the native entries of {name} failed:\n{tail}")
        _publish(obj_dir, run)
    return json.loads((obj_dir / "compile.json").read_text())


def link(entries: dict, entries_o: Path, out: Path, tc: tools.Toolchain):
    """The link stage into ``out``: ancf_native.o, libancf_native.so, the header, build.json; checked."""
    start = time.perf_counter()
    shutil.copyfile(tools.C_NATIVE_DIR / HEADER, out / HEADER)
    check_header(entries["entries"], (out / HEADER).read_text())
    support = tools.compile_support(tc, out / "numba_rt.o")
    obj = tools.partial_link(tc, [entries_o, support], out / OBJECT)
    support.unlink()
    undefined = check_object(set(entries["entries"]), obj)     # before the link would stumble on a symbol
    shared = tools.link_shared(tc, obj, out / SHARED)
    check_shared(set(entries["entries"]), shared)
    floor = (tools.glibc_versions(shared) or [""])[-1]      # "": no versioned glibc symbol at all
    manifest = dict(symbols=sorted(entries["entries"]), floor=floor, toolchain=tc.identity, undefined=undefined,
                    compile_seconds=entries["compile_seconds"], link_seconds=round(time.perf_counter() - start, 1),
                    sha256={f: hashlib.sha256((out / f).read_bytes()).hexdigest() for f in (OBJECT, SHARED, HEADER)})
    (out / "build.json").write_text(json.dumps(manifest, indent=1))


def check_object(names, obj: Path) -> List[str]:
    """The rules of the object (see the module's docstring); returns its undefined symbols."""
    table = tools.symbols(obj)
    exported = set(tools.exported(table))
    if exported != names:
        raise NativeBuildError(f"{obj.name} exports {sorted(exported)}, expected exactly the entries {sorted(names)}")
    stray = tools.hidden(table)
    if stray:
        raise NativeBuildError(f"{obj.name} has global hidden symbols left: {stray}")
    undefined = check_undefined(obj, table)
    vector = tools.vector_extension_instructions(obj)
    if vector:
        raise NativeBuildError(f"{obj.name} has instructions beyond the baseline x86-64: " + "; ".join(vector))
    return undefined


def check_shared(names, shared: Path):
    dynamic = set(tools.dynamic_symbols(shared, defined=True))
    if dynamic != names:
        raise NativeBuildError(f"{shared.name} exports {sorted(dynamic)}, expected exactly {sorted(names)}")


def check_undefined(obj: Path, table=None) -> List[str]:
    """The object's undefined symbols; NativeBuildError naming each one outside the allowlist."""
    undefined = tools.undefined(tools.symbols(obj) if table is None else table)
    outside = set(undefined) - tools.ALLOWED_UNDEFINED
    if outside:
        raise NativeBuildError(f"{obj.name} needs symbols outside the allowlist:\n{tools.explain_undefined(outside)}")
    return undefined


def check_header(entries: Dict[str, list], header: str):
    """Every entry declared in the header with the registry's C types."""
    declared = header_prototypes(header)
    for name, (ret, args) in entries.items():
        if name not in declared:
            raise NativeBuildError(f"entry {name} is not declared in {HEADER}")
        if declared[name] != (ret, list(args)):
            raise NativeBuildError(f"entry {name}: the registry's C types {ret} ({', '.join(args)}) differ from "
                                   f"{HEADER}'s {declared[name][0]} ({', '.join(declared[name][1])})")


def header_prototypes(text: str) -> Dict[str, Tuple[str, List[str]]]:
    """{entry: (return type, [parameter types])} of the header's prototypes, without const and names."""
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    found = {}
    for m in re.finditer(r"^(int64_t|int32_t)\s+(ancf_\w+)\s*\(([^)]*)\)\s*;", text, flags=re.M):
        params = []
        for p in m[3].split(","):
            p = re.sub(r"\bconst\b", " ", p).strip()
            q = re.fullmatch(r"(.+?)\s*(\*?)\s*\w+", p)
            params.append(q[1].strip() + (" *" if q[2] else "") if q else p)
        found[m[2]] = (m[1], params)
    return found


# ------------------------------------------------------------------ the cache
def _publish(final: Path, make):
    """Run make(tmp) in a fresh directory next to ``final`` and move it there (a build that another
    process finished first wins; a failed one leaves nothing)."""
    if final.is_dir():
        return
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".tmp-", dir=final.parent))
    try:
        make(tmp)
        try:
            os.rename(tmp, final)
        except OSError:
            if not final.is_dir():
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def _verify(link_dir: Path, manifest: dict):
    for file, digest in manifest["sha256"].items():
        path = link_dir / file
        if not path.is_file() or hashlib.sha256(path.read_bytes()).hexdigest() != digest:
            raise NativeBuildError(f"the cached native build {link_dir} is damaged ({file}); delete the directory")
