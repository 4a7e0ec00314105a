"""The Python sources an FMU carries: found, copied and renamed per source hash.

Each FMU holds, in resources/, renamed copies of
  <script>_<h>.py               the slave script (declarations and data only)
  ancf_fmu_runtime_<h>/         the runtime package, fmu_src/runtime/ (the builder: parameters -> plan)
  ancf_model_<h>/               the library modules the slave imports
  pythonfmu_<h>/                pythonfmu's Python side (the Fmi2Slave class the declarations subclass)
The builder process (a python3 the FMU's core starts when the parameters differ from the start values)
runs them; nothing of them runs in the host's process.
<h> is the first 10 hex digits of a sha256 over the bundled source files (relative path and content):
FMUs built from the same source share these module names (identical code, so sharing sys.modules is
harmless), FMUs from different sources never collide in one Python process.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Sequence

FMU_SRC = Path(__file__).resolve().parents[1]
REPO = FMU_SRC.parent
LIBRARY = "ancf_model"
LIBRARY_DIR = REPO / LIBRARY
PYTHONFMU = "pythonfmu"
RUNTIME = "fmu_src.runtime"          # how the slaves import the runtime
RUNTIME_DIR = FMU_SRC / "runtime"
RUNTIME_BUNDLE = "ancf_fmu_runtime"  # its name in an FMU, before the hash
RUNTIME_ENTRY = "builder"            # the runtime module the builder process runs

# ----------------------------------------------------------------------------- renaming
_IMPORT_RE = re.compile(r"^(?P<head>[ \t]*(?:from|import)[ \t]+)(?P<mod>[A-Za-z_][A-Za-z_0-9]*)(?P<tail>[ \t.].*)?$",
                        re.MULTILINE)
_DOTTED_RE = re.compile(r"[A-Za-z_0-9.]*")


def rename_imports(source: str, mapping: Dict[str, str], filename: str = "<source>") -> str:
    """Rewrite absolute imports of the modules in ``mapping`` (a key may be dotted: a subpackage).

    ``from ancf_model.x import y`` -> ``from ancf_model_sc.x import y``;
    ``import ancf_model`` -> ``import ancf_model_sc as ancf_model``;
    ``from fmu_src.runtime import y`` (key ``fmu_src.runtime``) -> ``from ancf_fmu_runtime_sc import y``.
    ``import ancf_model.x`` (binds the name ``ancf_model``) is refused, as is ``import fmu_src.runtime``.
    """
    keys = sorted(mapping, key=len, reverse=True)

    def repl(m: re.Match) -> str:
        head, text = m.group("head"), m.group("mod") + (m.group("tail") or "")
        dotted = _DOTTED_RE.match(text).group(0)
        key = next((k for k in keys if dotted == k or dotted.startswith(k + ".")), None)
        if key is None:
            return m.group(0)
        new, tail = mapping[key], text[len(key):]
        if head.lstrip().startswith("import"):
            if tail.startswith(".") or "." in key:
                name = dotted.split(".")[0]
                raise ValueError(f"{filename}: 'import {dotted}' cannot be renamed (it binds {name!r}); "
                                 f"use 'from {dotted} import ...' or a relative import")
            if "," in tail:
                raise ValueError(f"{filename}: split 'import {key}, ...' into one import per line")
            if not tail.strip():
                return f"{head}{new} as {key}"
        return f"{head}{new}{tail}"

    return _IMPORT_RE.sub(repl, source)


def source_hash(files: Dict[str, bytes]) -> str:
    """First 10 hex digits of a sha256 over (relative path, content) of ``files``, in path order."""
    h = hashlib.sha256()
    for rel in sorted(files):
        data = files[rel]
        h.update(rel.encode("utf-8") + b"\0" + str(len(data)).encode("ascii") + b"\0" + data)
    return h.hexdigest()[:10]


def _clean_env() -> Dict[str, str]:
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    return env


# ----------------------------------------------------------------------------- what the slave imports
_TRACE = r"""
import importlib, importlib.util, json, os, sys
repo, library_parent, script, names, runtime_entry = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4].split(","), sys.argv[5]
sys.path.insert(0, repo)
import fmu_src                              # the runtime from this repository, the library from library_parent
sys.path.insert(0, library_parent)
spec = importlib.util.spec_from_file_location("_trace_slave", script)
module = importlib.util.module_from_spec(spec)
spec.loader.exec_module(module)
importlib.import_module(runtime_entry)      # the runtime's own imports (the FMU always carries it)
out = {}
for name, mod in sorted(sys.modules.items()):
    root = name.split(".")[0]
    if root in names and getattr(mod, "__file__", None):
        out.setdefault(root, []).append([name, os.path.abspath(mod.__file__)])
print(json.dumps(out))
"""


def imported_files(script: Path, library_dir: Path = LIBRARY_DIR) -> Dict[str, Dict[str, bytes]]:
    """package -> {relative path: source} of the library and pythonfmu modules the slave script and the
    runtime import (in a fresh interpreter). Only those are bundled: not the CLI, the studies, the figures."""
    script = Path(script).resolve()
    proc = subprocess.run([sys.executable, "-c", _TRACE, str(REPO), str(Path(library_dir).resolve().parent),
                           str(script), f"{LIBRARY},{PYTHONFMU}", f"{RUNTIME}.{RUNTIME_ENTRY}"],
                          capture_output=True, text=True, env=_clean_env())
    if proc.returncode != 0:
        raise RuntimeError(f"importing {script} failed:\n{proc.stderr}")
    found = json.loads(proc.stdout)
    out: Dict[str, Dict[str, bytes]] = {}
    for package, modules in found.items():
        root = Path(dict(modules)[package]).parent        # the package's __init__.py
        files = {}
        for name, path in modules:
            rel = Path(path).relative_to(root).as_posix()
            if not rel.endswith(".py"):
                raise RuntimeError(f"{script.name}: bundled module {name} is not a .py file ({path})")
            files[rel] = Path(path).read_bytes()
        out[package] = files
    if PYTHONFMU not in out:
        raise RuntimeError(f"{script.name} does not import {PYTHONFMU}: not a pythonfmu slave")
    return out


def runtime_files() -> Dict[str, bytes]:
    """{relative path: source} of the runtime package (all of it: the builder process runs it)."""
    return {p.relative_to(RUNTIME_DIR).as_posix(): p.read_bytes() for p in sorted(RUNTIME_DIR.rglob("*.py"))}


# ----------------------------------------------------------------------------- staging
@dataclass
class Staged:
    stage: Path
    script_module: str
    runtime_module: str
    library_module: str
    pythonfmu_module: str
    files: Dict[str, bytes]      # path in resources/ -> content

    @property
    def packages(self) -> Sequence[str]:
        """The bundled packages, each imported whole when the FMU loads."""
        return [p for p in (self.library_module, self.pythonfmu_module, self.runtime_module) if p]

    @property
    def entry_module(self) -> str:
        """The module the builder process runs (its ``main``)."""
        return f"{self.runtime_module}.{RUNTIME_ENTRY}"


def _build_markers(text: str, script_name: str, overrides: Dict[str, object]) -> str:
    """The slave script with the start-value overrides written into its BUILD_DEFAULTS."""
    marker = "BUILD_DEFAULTS: dict = {}"
    if marker in text:
        return text.replace(marker, marker.split("=")[0] + "= " + repr(dict(overrides)), 1)
    if overrides:
        raise RuntimeError(f"{script_name}: marker {marker!r} not found")
    return text


def _renamed_package(prefix: str, files: Dict[str, bytes], mapping: Dict[str, str], label: str) -> Dict[str, bytes]:
    return {f"{prefix}/{rel}": rename_imports(data.decode("utf-8"), mapping, f"{label}/{rel}").encode("utf-8")
            for rel, data in files.items()}


def stage_sources(script: Path, stage: Path, library_dir: Path, overrides: Dict[str, object]) -> Staged:
    """Renamed copies of the slave script, the runtime, the library and pythonfmu in ``stage``."""
    script = Path(script)
    packages = imported_files(script, library_dir)
    pfmu_name = f"{PYTHONFMU}_{source_hash(packages[PYTHONFMU])}"
    lib_name = f"{LIBRARY}_{source_hash(packages[LIBRARY])}" if LIBRARY in packages else ""
    mapping = {PYTHONFMU: pfmu_name}
    if lib_name:
        mapping[LIBRARY] = lib_name
    runtime = {rel: rename_imports(data.decode("utf-8"), mapping, f"runtime/{rel}").encode("utf-8")
               for rel, data in runtime_files().items()}
    runtime_name = f"{RUNTIME_BUNDLE}_{source_hash(runtime)}"
    mapping[RUNTIME] = runtime_name
    text = _build_markers(rename_imports(script.read_text(encoding="utf-8"), mapping, script.name), script.name,
                          overrides)
    script_name = f"{script.stem}_{source_hash({script.name: text.encode()})}"

    files: Dict[str, bytes] = {f"{script_name}.py": text.encode()}
    files.update({f"{runtime_name}/{rel}": data for rel, data in runtime.items()})
    for package, new in ((LIBRARY, lib_name), (PYTHONFMU, pfmu_name)):
        files.update(_renamed_package(new, packages.get(package, {}), mapping, package))
    for rel, data in files.items():
        path = stage / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    return Staged(stage, script_name, runtime_name, lib_name, pfmu_name, files)


# ----------------------------------------------------------------------------- bytecode
def bytecode(files: Dict[str, bytes]) -> Dict[str, bytes]:
    """__pycache__ entries for the bundled .py files, for this Python: hash-based .pyc (PEP 552), valid
    however the unzipped files' times are set (a host unzips the FMU afresh, often on every run, and
    Python would otherwise compile every bundled module each time)."""
    import importlib.util
    import py_compile
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for rel, data in files.items():
            if not rel.endswith(".py"):
                continue
            src = Path(tmp) / rel
            src.parent.mkdir(parents=True, exist_ok=True)
            src.write_bytes(data)
            cached = Path(importlib.util.cache_from_source(str(src)))
            py_compile.compile(str(src), cfile=str(cached), doraise=True,
                               invalidation_mode=py_compile.PycInvalidationMode.CHECKED_HASH)
            out[str(cached.relative_to(tmp))] = cached.read_bytes()
    return out
