"""Building FMUs: one slave into one .fmu (``build_one``), and the set the command line builds (``build``: the
FMUs, their cross-check files, the SSP systems whose components were all built).

An FMU (the light flavour, ``--runtime host``) holds
  modelDescription.xml               (model_description.py)
  binaries/linux64/<Name>.so         the C core, its FMI 2.0 layer and the native model (binary.py)
  resources/model.bin                the variables and their start values, for the core (model_table.py)
  resources/plan.bin                 the model for the start values (prebuilt.py): no Python at run time
  resources/<script>_<h>.py, ancf_fmu_runtime_<h>/, ancf_model_<h>/, pythonfmu_<h>/ and their
  __pycache__                        the renamed sources the builder process runs (sources.py)
  documentation/index.html           (documentation.py)
The self-contained flavour (``--runtime self-contained``; the command line's default when PyInstaller is
installed) adds
  resources/builder/ancf_builder/    the builder process frozen with numpy (freeze.py): no Python needed
"""
from __future__ import annotations

import hashlib
import os
import tempfile
import uuid
import zipfile
from pathlib import Path
from typing import Dict, Optional, Sequence, Tuple

from .binary import PLATFORM, compile_binary, glibc_floor, native_object
from .cross_check import write_cross_check
from .documentation import documentation
from . import freeze
from .model_description import model_description, package_version
from .model_table import model_table
from .prebuilt import build_prebuilt_plan
from .slaves import FMUS, build_defaults, check_against_library, configured, slave_class, with_cross_check
from .sources import LIBRARY, LIBRARY_DIR, REPO, bytecode, stage_sources
from .ssp import build_ssp, systems_of

DIST = REPO / "dist"
RUNTIMES = ("auto", "self-contained", "host")
_GUID_NAMESPACE = uuid.UUID("8f0f4d2e-63a5-4c0e-9a47-0d5c2b8f7a11")


def prepare_binary(workdir: Path, native: Optional[Path] = None, use_zig: Optional[bool] = None) -> Tuple[Path, str]:
    """(path of the FMI binary, its glibc floor): the core linked with the native object ``native`` (default:
    the ahead-of-time build of the library's native entries)."""
    workdir = Path(workdir)
    obj = Path(native) if native is not None else native_object(workdir)
    so = compile_binary(workdir / "fmi2_cs.so", obj, use_zig)
    return so, glibc_floor(so)


def _guid(files: Dict[str, bytes], defaults: Dict[str, object]) -> str:
    h = hashlib.sha256(repr(sorted(defaults.items())).encode())
    for rel in sorted(files):
        h.update(rel.encode() + b"\0" + files[rel])
    return "{" + str(uuid.uuid5(_GUID_NAMESPACE, h.hexdigest())) + "}"


def build_one(name: str, dest: Path, binary: Tuple[Path, str], library_dir: Path = LIBRARY_DIR,
              overrides: Optional[Dict[str, object]] = None, builder_app: Optional[Path] = None,
              fmi3: bool = False) -> Path:
    """Build FMU ``name`` (a key of fmu_src.SLAVES) into ``dest`` with ``binary`` (from prepare_binary(), or
    build_fmi3.prepare_binary_fmi3() with ``fmi3``); ``builder_app``: the frozen builder
    (freeze.frozen_builder()) for a self-contained FMU, None for the light flavour; ``fmi3``: the FMI 3.0
    build (its layer, modelDescription, token and page; the rest is the FMI 2.0 build's). Returns the .fmu."""
    spec = FMUS[name]
    library_dir = Path(library_dir)
    if not (library_dir / "__init__.py").is_file():
        raise FileNotFoundError(f"{library_dir} is not the {LIBRARY} package")
    defaults = build_defaults(name, overrides, library_dir)
    check_against_library(slave_class(name, library_dir), defaults)
    cls = configured(slave_class(name, library_dir), defaults)
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"build_{name}_") as tmp:
        staged = stage_sources(spec.path, Path(tmp), library_dir, defaults)
        guid = _guid(staged.files, defaults)
        plan = build_prebuilt_plan(cls, staged, fmi3=fmi3)
    runtime = "self-contained" if builder_app else "host"
    described = freeze.flavoured(cls, runtime)
    bundled = freeze.app_floor(builder_app) if builder_app else None
    generator = f"cms-ancf-fmu build_fmu.py {package_version()}"
    if fmi3:
        from .build_fmi3 import PLATFORM as platform, documentation_fmi3, instantiation_token
        from .model_description_fmi3 import model_description_fmi3
        guid = instantiation_token(guid)
        md = model_description_fmi3(described, guid, f"{generator} (FMI 3.0, runtime {runtime})")
        page = documentation_fmi3(described, binary[1], bundled)
    else:
        platform = PLATFORM
        md = model_description(described, guid, f"{generator} (runtime {runtime})")
        page = documentation(described, binary[1], bundled)
    table = model_table(cls, guid, staged.runtime_module, staged.script_module, fmi3=fmi3)
    fmu = dest / f"{name}.fmu"
    tmp_fmu = fmu.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp_fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", md)
        z.write(binary[0], f"binaries/{platform}/{name}.so")
        z.writestr("resources/model.bin", table)
        z.writestr("resources/plan.bin", plan)
        for rel, data in sorted(staged.files.items()):
            z.writestr(f"resources/{rel}", data)
        for rel, data in sorted(bytecode(staged.files).items()):
            z.writestr(f"resources/{rel}", data)
        if builder_app:
            for rel, path in freeze.app_files(builder_app).items():
                z.write(path, rel)                      # with its mode bits (the C core restores lost ones)
        z.writestr("documentation/index.html", page)
    os.replace(tmp_fmu, fmu)
    return fmu


def build(names: Sequence[str] = tuple(FMUS), dest: Path = DIST, library_dir: Path = LIBRARY_DIR,
          overrides: Optional[Dict[str, Dict[str, object]]] = None, cross_check: bool = True,
          ref_stop_time: Optional[float] = None, verbose: bool = True, runtime: str = "auto",
          native: Optional[Path] = None, use_zig: Optional[bool] = None, ssp: bool = True,
          fmi3: bool = True) -> Dict[str, Path]:
    """Build the FMUs ``names`` into ``dest`` with one binary; for each whose slave declares them, its
    cross-check files (``cross_check``; the reference up to ``ref_stop_time``, default the slave's); then
    every SSP system the built slaves declare whose components were all built (``ssp``); with ``fmi3`` the
    FMI 3.0 FMUs of the mechanisms into dest/fmi3/ (build_fmi3.py).
    ``runtime``: "host" (the light flavour: a python3 of the host builds the model for non-default
    parameters), "self-contained" (the FMUs carry their builder, frozen: PyInstaller needed) or "auto"
    (self-contained where PyInstaller is installed, else host). ``native``: a compiled object of the native
    entries (default: built ahead of time).
    Returns {name: .fmu path}."""
    if runtime not in RUNTIMES:
        raise ValueError(f"runtime must be one of {RUNTIMES}, got {runtime!r}")
    overrides = overrides or {}
    out = {}
    say = print if verbose else (lambda *args: None)
    if runtime == "auto":
        runtime = "self-contained" if freeze.have_pyinstaller() else "host"
        if runtime == "host":
            say("PyInstaller is not installed: building the light flavour (--runtime host)")
    app = freeze.frozen_builder(verbose=verbose) if runtime == "self-contained" else None
    with tempfile.TemporaryDirectory(prefix="fmi2_cs_") as work:
        binary = prepare_binary(Path(work), native, use_zig)
        say(f"binary: fmu_src/c with the native entries, glibc >= {binary[1]}")
        for name in names:
            out[name] = build_one(name, dest, binary, library_dir, overrides.get(name), app)
            say(f"built {out[name]}")
            if cross_check and with_cross_check([name], library_dir):
                paths = write_cross_check(name, dest, library_dir, stop_time=ref_stop_time,
                                          overrides=overrides.get(name))
                say("wrote " + ", ".join(str(p) for p in paths.values()))
    if fmi3:
        from .build_fmi3 import build_fmi3
        build_fmi3(list(out), dest, library_dir, overrides, native, use_zig, say, app)
    systems = systems_of(slave_class(name, library_dir) for name in out) if ssp else []
    for system in systems:
        if all(comp in out for comp in system.components):
            say(f"built {build_ssp(system, out, dest)}")
    return out
