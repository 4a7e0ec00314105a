"""Building FMUs: one slave into one .fmu (``package``, ``build_one``), and the set the command line builds
(``build``: the FMUs, their cross-check files, the SSP systems whose components were all built).

An FMU holds
  modelDescription.xml               (model_description.py)
  binaries/linux64/<Name>.so         our FMI 2.0 binary, or pythonfmu's as the fallback (binary.py)
  resources/fmu_python.cfg           the Python that built the FMU (python_config.py)
  resources/<script>_<h>.py, ancf_fmu_runtime_<h>/, ancf_model_<h>/, pythonfmu_<h>/ and their
  __pycache__                        the renamed sources (sources.py)
"""
from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Dict, Optional, Sequence, Tuple

from .binary import PLATFORM, prepare_binary
from .cross_check import write_cross_check
from .model_description import fix_model_description
from .python_config import CONFIG_FILE, config_text, python_record
from .slaves import FMUS, build_defaults, check_against_library, slave_class, with_cross_check
from .sources import LIBRARY, LIBRARY_DIR, REPO, bytecode, describe_staged, stage_sources
from .ssp import build_ssp, systems_of

DIST = REPO / "dist"


def package(script: Path, class_name: str, dest: Path, library_dir: Path = LIBRARY_DIR,
            defaults: Optional[Dict[str, object]] = None, explicit: Sequence[str] = (),
            binary: Optional[Tuple[str, Path]] = None) -> Path:
    """The FMU ``dest/<class_name>.fmu`` of any pythonfmu slave script (ours, or a test's or benchmark's)."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    kind, binary_path = binary or prepare_binary()
    with tempfile.TemporaryDirectory(prefix=f"build_{class_name}_") as tmp:
        staged = stage_sources(Path(script), Path(tmp), Path(library_dir), defaults or {}, explicit)
        described = describe_staged(staged, class_name)
    guid = ET.fromstring(described["xml"]).get("guid")
    md = fix_model_description(described["xml"], described["attributes"], kind, described["initial_dependencies"])
    fmu = dest / f"{class_name}.fmu"
    tmp_fmu = fmu.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp_fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", md)
        z.write(binary_path, f"binaries/{PLATFORM}/{class_name}.so")
        z.writestr(f"resources/{CONFIG_FILE}", config_text(guid, python_record(), staged, class_name))
        z.writestr("resources/slavemodule.txt", staged.script_module)   # read by pythonfmu's binary only
        for rel, data in sorted(staged.files.items()):
            z.writestr(f"resources/{rel}", data)
        for rel, data in sorted(bytecode(staged.files).items()):
            z.writestr(f"resources/{rel}", data)
    os.replace(tmp_fmu, fmu)
    return fmu


def build_one(name: str, dest: Path = DIST, library_dir: Path = LIBRARY_DIR,
              overrides: Optional[Dict[str, object]] = None, binary: Optional[Tuple[str, Path]] = None) -> Path:
    """Build FMU ``name`` (a key of fmu_src.SLAVES) into ``dest``; returns the .fmu path. ``binary``: from
    prepare_binary()."""
    spec = FMUS[name]
    library_dir = Path(library_dir)
    if not (library_dir / "__init__.py").is_file():
        raise FileNotFoundError(f"{library_dir} is not the {LIBRARY} package")
    defaults = build_defaults(name, overrides, library_dir)
    check_against_library(slave_class(name, library_dir), defaults)
    return package(spec.path, name, dest, library_dir, defaults, tuple((overrides or {}).keys()), binary)


def build(names: Sequence[str] = tuple(FMUS), dest: Path = DIST, library_dir: Path = LIBRARY_DIR,
          overrides: Optional[Dict[str, Dict[str, object]]] = None, cross_check: bool = True,
          ref_stop_time: Optional[float] = None, verbose: bool = True, binary: str = "auto",
          ssp: bool = True) -> Dict[str, Path]:
    """Build the FMUs ``names`` into ``dest`` with one binary; for each whose slave declares them, its
    cross-check files (``cross_check``; the reference up to ``ref_stop_time``, default the slave's); then
    every SSP system the built slaves declare whose components were all built (``ssp``).
    Returns {name: .fmu path}."""
    overrides = overrides or {}
    out = {}
    say = print if verbose else (lambda *args: None)
    with tempfile.TemporaryDirectory(prefix="fmi2_cs_") as work:
        prepared = prepare_binary(binary, Path(work))
        say(f"binary: {'fmu_src/c compiled' if prepared[0] == 'ours' else 'pythonfmu 0.7 (fallback)'}")
        for name in names:
            out[name] = build_one(name, dest, library_dir, overrides.get(name), prepared)
            say(f"built {out[name]}")
            if cross_check and with_cross_check([name], library_dir):
                paths = write_cross_check(name, dest, library_dir, stop_time=ref_stop_time,
                                          overrides=overrides.get(name))
                say("wrote " + ", ".join(str(p) for p in paths.values()))
    systems = systems_of(slave_class(name, library_dir) for name in out) if ssp else []
    for system in systems:
        if all(comp in out for comp in system.components):
            say(f"built {build_ssp(system, out, dest)}")
    return out
