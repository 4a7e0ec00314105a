"""The self-contained flavour's builder: the FMUs' builder process frozen with PyInstaller (one folder), so
that parameters other than the start values work on a machine without Python.

The frozen app is a Python with numpy and the standard-library modules the builder imports, and nothing
of the project: it runs the FMU's bundled sources from resources/ (frozen_entry.py), the same sources
that python3 runs in the light flavour. One app serves every FMU (build.py copies it into each, under
resources/builder/ancf_builder/). numba is left out (the library's ``njit`` falls back to plain Python,
and building a plan calls no kernel), and so are scipy and everything else the builder never imports.

Which modules: ``probe_modules`` builds a plan for each FMU in a fresh interpreter in which numba,
llvmlite and scipy cannot be imported, and lists the standard-library and numpy modules that were
imported (a build fails here if the builder needs one of the blocked packages). They are PyInstaller's
hidden imports. The app is cached under the library's cache root, ``frozen/<key>``, where the key hashes
this file, the entry script, the Python, numpy's and PyInstaller's versions and the module list.

After the freeze: SYSTEM_LIBRARIES are removed, and so are the symbolic links PyInstaller makes to numpy's
libraries (numpy's extension modules find them through their RPATH; a zip would store each twice);
libpython and the standard library's extension modules are
stripped (numpy's wheel libraries are not: strip breaks their patched ELF headers).
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Dict, List, Optional

from .sources import REPO

APP_NAME = "ancf_builder"
#: where build.py puts the app in an FMU (the C core looks for resources/BUNDLE_DIR/APP_NAME/APP_NAME)
BUNDLE_DIR = "builder"
ENTRY = Path(__file__).with_name("frozen_entry.py")
BLOCKED = ("numba", "llvmlite", "scipy")
#: never in the app, whatever a module's imports name (PyInstaller follows every static import)
EXCLUDES = BLOCKED + (
    "matplotlib", "tkinter", "_tkinter", "fmpy", "IPython", "pytest", "setuptools", "distutils", "pkg_resources",
    "pydoc", "doctest", "unittest", "lib2to3", "curses", "_curses", "readline", "sqlite3", "_sqlite3",
    "multiprocessing", "asyncio", "concurrent", "xmlrpc", "http", "urllib.request", "ftplib", "email",
    "ssl", "_ssl", "_decimal", "decimal", "numpy.random", "numpy.fft", "numpy.ma", "numpy.f2py",
    "numpy.testing", "numpy.distutils", "numpy.polynomial", "yaml")
#: imported, but optional: hashlib falls back to its built-in hashes without _hashlib (and OpenSSL's libcrypto)
OPTIONAL = ("_hashlib",)
#: system libraries PyInstaller copies from the build machine that every glibc Linux has (libgcc_s), or that
#: the C++ parts of numpy's wheel take from the system as any manylinux wheel does (libstdc++): left out,
#: they would pin the build machine's glibc
SYSTEM_LIBRARIES = ("libgcc_s.so.1", "libstdc++.so.6")
NO_PYINSTALLER = ("the self-contained FMU needs PyInstaller to freeze its builder (pip install -e '.[build]'); "
                  "build_fmu.py --runtime host builds the light flavour without it")

_PROBE = r"""
import importlib, importlib.abc, json, sys
blocked = tuple(sys.argv[2].split(","))
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in blocked:
            raise ImportError('the builder imports ' + name + ', which the frozen builder leaves out', name=name)
sys.meta_path.insert(0, Block())
sys.path.insert(0, sys.argv[1])
import fmu_src
from fmu_src.runtime.builder import make_plan
from fmu_src.runtime.plan_format import encode
for name, module in sorted(fmu_src.SLAVES.items()):
    plan = make_plan('fmu_src.' + module, name, {"values": {}, "vrs": {}, "t0": 0.0})
    if plan.error or plan.env_error:
        raise SystemExit(name + ': ' + (plan.error or plan.env_error))
    encode(plan)
std = set(sys.stdlib_module_names)
print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in std or m.split('.')[0] == 'numpy')))
"""


def have_pyinstaller() -> bool:
    from importlib.util import find_spec
    return find_spec("PyInstaller") is not None


def probe_modules(python: str = sys.executable) -> List[str]:
    """The standard-library and numpy modules the builder imports while it builds each FMU's plan at its
    start values, with numba, llvmlite and scipy blocked. RuntimeError if it needs a blocked one."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([python, "-c", _PROBE, str(REPO), ",".join(BLOCKED)], capture_output=True, text=True,
                          env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"the builder cannot build without {', '.join(BLOCKED)}:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout)


def _versions() -> Dict[str, str]:
    import numpy
    import PyInstaller
    return {"python": f"{sys.version} {os.path.realpath(sys.executable)}", "numpy": numpy.__version__,
            "pyinstaller": PyInstaller.__version__, "machine": platform.machine()}


def freeze_key(modules: List[str]) -> str:
    h = hashlib.sha256()
    for part in (Path(__file__).read_bytes(), ENTRY.read_bytes(), json.dumps(_versions(), sort_keys=True).encode(),
                 json.dumps(sorted(modules)).encode(), json.dumps(EXCLUDES + OPTIONAL + SYSTEM_LIBRARIES).encode()):
        h.update(hashlib.sha256(part).digest())
    return h.hexdigest()[:16]


def _strip(app: Path):
    strip = shutil.which("strip")
    if strip is None:
        return
    internal = app / "_internal"
    targets = list(internal.glob("libpython3*.so*")) + list((internal / f"python{sys.version_info[0]}."
                                                             f"{sys.version_info[1]}" / "lib-dynload").glob("*.so"))
    for f in targets:
        if f.is_file() and not f.is_symlink():
            subprocess.run([strip, "--strip-unneeded", str(f)], capture_output=True)


def freeze(dest: Path, modules: List[str], verbose: bool = False) -> Path:
    """Freeze the builder into ``dest``/APP_NAME (a PyInstaller one-folder app); returns that folder."""
    if not have_pyinstaller():
        raise RuntimeError(NO_PYINSTALLER)
    dest = Path(dest)
    cmd = [sys.executable, "-m", "PyInstaller", "--onedir", "--name", APP_NAME, "--noconfirm", "--clean",
           "--log-level", "INFO" if verbose else "WARN", "--distpath", str(dest), "--workpath", str(dest / "work"),
           "--specpath", str(dest / "work")]
    for m in modules:
        if m.split(".")[0] != "__main__" and m not in OPTIONAL:
            cmd += ["--hidden-import", m]
    for m in EXCLUDES + OPTIONAL:
        cmd += ["--exclude-module", m]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run(cmd + [str(ENTRY)], capture_output=True, text=True, env=env, cwd=str(dest))
    app = dest / APP_NAME
    if proc.returncode != 0 or not (app / APP_NAME).is_file():
        raise RuntimeError(f"PyInstaller failed ({' '.join(cmd[:4])} ...):\n{proc.stderr[-4000:]}")
    shutil.rmtree(dest / "work", ignore_errors=True)
    for lib in SYSTEM_LIBRARIES:
        (app / "_internal" / lib).unlink(missing_ok=True)
    for link in [p for p in app.rglob("*") if p.is_symlink()]:
        link.unlink()
    _strip(app)
    return app


def frozen_builder(cache: Optional[Path] = None, verbose: bool = True) -> Path:
    """The frozen builder's folder (containing APP_NAME, its executable), from the cache or frozen now."""
    if not have_pyinstaller():
        raise RuntimeError(NO_PYINSTALLER)
    modules = probe_modules()
    if cache is None:
        from ancf_model.compiled.jit import cache_root
        cache = cache_root() / "frozen"
    final = Path(cache) / freeze_key(modules)
    app = final / APP_NAME
    if (app / APP_NAME).is_file() and (final / "modules.json").is_file():
        return app
    final.parent.mkdir(parents=True, exist_ok=True)
    if verbose:
        print(f"freezing the builder with PyInstaller (a minute; cached in {final})", flush=True)
    with tempfile.TemporaryDirectory(prefix="freeze_", dir=final.parent) as tmp:
        freeze(Path(tmp), modules)
        (Path(tmp) / "modules.json").write_text(json.dumps(modules, indent=0))
        if final.exists() and not (final / "modules.json").is_file():
            shutil.rmtree(final, ignore_errors=True)    # an interrupted copy of an older run
        try:
            os.replace(tmp, final)
        except OSError:                         # another build froze the same app meanwhile: keep theirs
            if not (app / APP_NAME).is_file():
                raise
        os.makedirs(tmp, exist_ok=True)         # TemporaryDirectory removes what it made
    return app


def app_files(app: Path) -> Dict[str, Path]:
    """{path in the FMU (resources/...): file} of the app."""
    app = Path(app)
    return {f"resources/{BUNDLE_DIR}/{APP_NAME}/{p.relative_to(app).as_posix()}": p
            for p in sorted(app.rglob("*")) if p.is_file()}


def app_size(app: Path) -> int:
    return sum(p.stat().st_size for p in Path(app).rglob("*") if p.is_file())


def _newest(versions) -> str:
    parsed = {tuple(int(x) for x in v.split(".")) for v in versions}
    return ".".join(map(str, max(parsed))) if parsed else "unknown"


@functools.lru_cache(maxsize=None)
def app_floor(app: Path) -> Dict[str, str]:
    """What the app needs from the system, from its ELF files (objdump -T): {"glibc": the newest GLIBC_
    symbol version, "glibcxx": the newest GLIBCXX_ one (of the system's libstdc++.so.6)}."""
    objdump = shutil.which("objdump")
    if objdump is None:
        return {"glibc": "unknown", "glibcxx": "unknown"}
    found: Dict[str, set] = {"GLIBC": set(), "GLIBCXX": set()}
    for p in Path(app).rglob("*"):
        if p.is_file() and p.read_bytes()[:4] == b"\x7fELF":
            out = subprocess.run([objdump, "-T", str(p)], capture_output=True, text=True).stdout
            for kind, version in re.findall(r"\b(GLIBC|GLIBCXX)_([0-9]+(?:\.[0-9]+)+)", out):
                found[kind].add(version)
    return {"glibc": _newest(found["GLIBC"]), "glibcxx": _newest(found["GLIBCXX"])}


#: the sentence a self-contained FMU's description ends with (the light flavour's: builder.RUNTIME_NOTE)
SELF_CONTAINED_NOTE = ("Runs natively; parameters other than the start values are built by the FMU's own frozen "
                       "builder, with no Python needed (documentation/index.html).")


def flavoured(cls, runtime: str):
    """``cls`` as the FMU of ``runtime`` describes itself: a self-contained FMU's description ends with
    SELF_CONTAINED_NOTE instead of what the light flavour's builder needs."""
    if runtime != "self-contained":
        return cls

    def fmu_description(klass) -> str:
        return f"{klass.description} {SELF_CONTAINED_NOTE}"

    return type(cls.__name__, (cls,), {"fmu_description": classmethod(fmu_description), "__doc__": cls.__doc__,
                                       "__module__": cls.__module__})
