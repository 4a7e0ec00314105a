#!/usr/bin/env python
"""Build the SliderCrank and SpinUp FMUs (FMI 2.0 co-simulation).

    python build_fmu.py                      # dist/SliderCrank.fmu, dist/SpinUp.fmu + cross-check files
    python build_fmu.py --fmu SpinUp --set SpinUp.case=wu --dest out
    python build_fmu.py --help

Each FMU holds:
  binaries/linux64/<Name>.so         our FMI 2.0 binary, fmu_src/c/ (core.c, python_link.c, fmi2.c), compiled
                                     here with the system C compiler (cc -O2 -fPIC -shared ... -ldl); without a
                                     compiler, pythonfmu's libpythonfmu-export.so, with a warning (see README)
  resources/fmu_python.cfg           the Python that built the FMU: its libpython, version, home and the
                                     site-packages that hold numpy and scipy (read by the binary)
  resources/<script>_<h>.py          the slave script from fmu_src/ (declarations only)
  resources/ancf_fmu_runtime_<h>/    a renamed copy of the runtime package fmu_src/runtime/ (all FMI logic)
  resources/ancf_model_<h>/          a renamed copy of the library modules the slave imports
  resources/pythonfmu_<h>/           a renamed copy of pythonfmu's Python side (the Fmi2Slave class)
<h> is the first 10 hex digits of a sha256 over the bundled source files (relative path and content):
FMUs built from the same source share these module names (identical code, so sharing sys.modules is
harmless), FMUs from different sources never collide in one Python process.

modelDescription.xml comes from pythonfmu's Fmi2Slave.to_xml, then gets: explicit variability for
Integer/String variables, units and UnitDefinitions, min/max/nominal, ModelStructure (Outputs and
InitialUnknowns with their dependencies), the CoSimulation capabilities of our binary, version and licence.

Then the build writes <Name>_in.csv, <Name>_ref.csv and <Name>_ref.opt (FMI Cross-Check layout).
The reference comes from the library directly, in a converged configuration (smaller
internal step, tighter tolerance, finer input sampling), not from the FMU.
"""
from __future__ import annotations

import argparse
import hashlib
import importlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, Iterable, List, Optional, Sequence, Tuple
from xml.dom.minidom import parseString
import xml.etree.ElementTree as ET

from ancf_model.drives import crank_torque_law

HERE = Path(__file__).resolve().parent
FMU_SRC = HERE / "fmu_src"
C_DIR = FMU_SRC / "c"
#: the sources of the FMI 2.0 binary: the model-agnostic core, the Python link, the FMI 2.0 layer
FMI2_SOURCES = ("core.c", "python_link.c", "fmi2.c")
REPO = HERE
LIBRARY = "ancf_model"
LIBRARY_DIR = HERE / LIBRARY
RUNTIME = "fmu_src.runtime"          # how the slaves import the runtime
RUNTIME_DIR = FMU_SRC / "runtime"
RUNTIME_BUNDLE = "ancf_fmu_runtime"  # its name in an FMU, before the hash
RUNTIME_ENTRY = "bootstrap"          # the runtime module the binary imports
PYTHONFMU = "pythonfmu"
CONFIG_FILE = "fmu_python.cfg"
ENV_PYTHON = "ANCF_FMU_PYTHON"
ENV_SITE = "ANCF_FMU_SITE"
PLATFORM = "linux64"


@dataclass(frozen=True)
class FmuSpec:
    name: str            # FMU model name = class name = model identifier
    script: str          # slave script in fmu_src/

    @property
    def script_module(self) -> str:
        return Path(self.script).stem


FMUS: Dict[str, FmuSpec] = {
    "SliderCrank": FmuSpec("SliderCrank", "slidercrank_fmu.py"),
    "SpinUp": FmuSpec("SpinUp", "spinup_fmu.py"),
    "SpeedController": FmuSpec("SpeedController", "speedcontroller_fmu.py"),
}
#: the FMUs with FMI Cross-Check files (a mechanism driven by its inputs; the controller has none)
CROSS_CHECK = ("SliderCrank", "SpinUp")

# FMI 2.0 BaseUnit exponents of the units used by the slaves
UNITS: Dict[str, Dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "m2": {"m": 2},
    "m4": {"m": 4},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "m/s": {"m": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "kg/m3": {"kg": 1, "m": -3},
    "kg.m2": {"kg": 1, "m": 2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
}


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
    """{relative path: source} of the runtime package (all of it: the binary calls its bootstrap)."""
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
        """The module our binary imports (it calls its ``_fmi2_instantiate``)."""
        return f"{self.runtime_module}.{RUNTIME_ENTRY}"


def _build_markers(text: str, script_name: str, overrides: Dict[str, object], explicit: Sequence[str]) -> str:
    """The slave script with the start-value overrides written into its BUILD_DEFAULTS / BUILD_EXPLICIT."""
    for marker, value in (("BUILD_DEFAULTS: dict = {}", repr(dict(overrides))),
                          ("BUILD_EXPLICIT: tuple = ()", repr(tuple(sorted(explicit))))):
        if marker in text:
            text = text.replace(marker, marker.split("=")[0] + "= " + value, 1)
        elif overrides or explicit:
            raise RuntimeError(f"{script_name}: marker {marker!r} not found")
    return text


def _renamed_package(prefix: str, files: Dict[str, bytes], mapping: Dict[str, str], label: str) -> Dict[str, bytes]:
    return {f"{prefix}/{rel}": rename_imports(data.decode("utf-8"), mapping, f"{label}/{rel}").encode("utf-8")
            for rel, data in files.items()}


def stage_sources(script: Path, stage: Path, library_dir: Path, overrides: Dict[str, object],
                  explicit: Sequence[str]) -> Staged:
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
                          overrides, explicit)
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


# ----------------------------------------------------------------------------- the staged copy
_DESCRIBE = r"""
import importlib, importlib.abc, json, pkgutil, sys
stage, originals, script, class_name, packages = sys.argv[1], sys.argv[2].split(","), sys.argv[3], sys.argv[4], sys.argv[5].split(",")
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in originals:
            raise ImportError('bundled code imports ' + name + ' by its original name')
        return None
sys.meta_path.insert(0, Block())
sys.path.insert(0, stage)
module = importlib.import_module(script)
for pkg_name in packages:
    pkg = importlib.import_module(pkg_name)
    for info in pkgutil.walk_packages(pkg.__path__, pkg_name + '.'):
        importlib.import_module(info.name)
cls = getattr(module, class_name)
import xml.etree.ElementTree as ET
slave = cls(instance_name="build", resources=stage)
if hasattr(cls, "Simulation") and getattr(cls, "Simulation", None) is not None:
    # warm the kernel cache of the bundled library (content-keyed: it serves the FMU wherever it is unzipped)
    warm = cls(instance_name="warm", resources=stage)
    warm.setup_experiment(0.0)
    warm.enter_initialization_mode()
    warm.exit_initialization_mode()
    for k in range(2):
        warm._fmi_do_step(k * 1e-3, 1e-3)
print(json.dumps({"xml": ET.tostring(slave.to_xml(), encoding="unicode"),
                  "attributes": cls.variable_attributes() if hasattr(cls, "variable_attributes") else {},
                  "initial_dependencies": getattr(cls, "INITIAL_DEPENDENCIES", None)}))
"""


def describe_staged(staged: Staged, class_name: str) -> dict:
    """Import the staged copy in a fresh interpreter where the original module names are blocked (proves
    that no absolute import escaped the renaming) and return its model description and variable attributes.
    A library slave is also initialised and stepped twice there: that compiles the bundled library's
    kernels into its cache (keyed by the bundle's content, so the FMU finds it wherever it is unzipped)."""
    originals = ",".join((LIBRARY, RUNTIME.split(".")[0], PYTHONFMU))
    proc = subprocess.run([sys.executable, "-c", _DESCRIBE, str(staged.stage), originals, staged.script_module,
                           class_name, ",".join(staged.packages)],
                          capture_output=True, text=True, env=_clean_env(), cwd=staged.stage)
    if proc.returncode != 0:
        raise RuntimeError(f"{class_name}: the bundled modules are not self-contained:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


# ----------------------------------------------------------------------------- the binary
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


# ----------------------------------------------------------------------------- the Python the FMU uses
def python_record() -> Dict[str, object]:
    """The Python running this build: version, libpython, home, and the site-packages of numpy and scipy."""
    version = f"{sys.version_info[0]}.{sys.version_info[1]}"
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    libpython = ""
    for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
        if name and ".so" in name and (Path(libdir) / name).is_file():
            libpython = str(Path(libdir) / name)
            break
    if not libpython:
        warnings.warn(f"build_fmu: this Python ({sys.executable}) has no shared libpython: the FMUs will run "
                      f"only inside a Python process (fmpy, libcosimpy, ...), unless {ENV_PYTHON} names one",
                      RuntimeWarning)
    sites: List[str] = []
    paths = sysconfig.get_paths()
    for mod in ("numpy", "scipy", "numba"):
        try:
            m = importlib.import_module(mod)
        except ImportError:
            continue
        sites.append(str(Path(m.__file__).resolve().parent.parent))
    sites += [paths["purelib"], paths["platlib"]]
    unique = []
    for s in sites:
        if s not in unique:
            unique.append(s)
    return {"version": version, "libpython": libpython, "home": sys.base_prefix, "site": unique}


def config_text(guid: str, record: Dict[str, object], staged: Staged, class_name: str) -> str:
    lines = [
        "# How the FMU's binary finds Python (written by build_fmu.py).",
        f"# {ENV_PYTHON}=/path/to/libpython{record['version']}.so overrides libpython;",
        f"# {ENV_SITE}=dir1:dir2 overrides the site-packages (they must hold numpy and scipy).",
        f"guid={guid}",
        f"version={record['version']}",
        f"libpython={record['libpython']}",
        f"home={record['home']}",
        *(f"site={s}" for s in record["site"]),
        f"module={staged.entry_module}",
        f"slave_module={staged.script_module}",
        f"slave_class={class_name}",
        *(f"package={p}" for p in staged.packages),
    ]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------- modelDescription.xml
def package_version() -> str:
    try:
        from importlib.metadata import version
        return version("cms-ancf-fmu")
    except Exception:  # noqa: BLE001 - not installed: read pyproject.toml
        m = re.search(r'^version\s*=\s*"([^"]+)"', (HERE / "pyproject.toml").read_text(), re.MULTILINE)
        return m.group(1) if m else "0"


def pretty_xml(root) -> bytes:
    """The element tree ``root`` as indented UTF-8 XML, without blank lines."""
    xml = parseString(ET.tostring(root, encoding="UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")
    return b"\n".join(line for line in xml.splitlines() if line.strip()) + b"\n"


def fix_model_description(xml_text: str, attributes: Dict[str, Dict[str, str]], binary: str,
                          initial_dependencies: Optional[Dict[str, Sequence[str]]] = None) -> bytes:
    """The modelDescription.xml of an FMU with ``binary`` ("ours" or "pythonfmu") from pythonfmu's XML."""
    root = ET.fromstring(xml_text)
    root.set("version", package_version())
    root.set("generationTool", f"cms-ancf-fmu build_fmu.py ({binary} binary, pythonfmu slave API)")
    cosim = root.find("CoSimulation")
    caps = {
        "needsExecutionTool": "true",
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "true" if binary == "ours" else "false",
        "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false",
    }
    for key, value in caps.items():
        cosim.set(key, value)

    variables = root.find("ModelVariables")
    problems: List[str] = []
    used_units = []
    index_of, outputs, parameters, inputs = {}, [], [], []
    for index, sv in enumerate(variables.findall("ScalarVariable"), start=1):
        name = sv.get("name")
        index_of[name] = index
        type_node = next(iter(sv))
        causality = sv.get("causality", "local")
        if type_node.tag != "Real" and sv.get("variability") in (None, "continuous"):
            sv.set("variability", "fixed" if causality == "parameter" else "discrete")
        if attributes and not sv.get("description"):
            problems.append(f"{name}: no description")
        attrs = dict(attributes.get(name, {}))
        unit = attrs.pop("unit", None)
        if type_node.tag == "Real" and attributes:
            if not unit:
                problems.append(f"{name}: no unit")
            elif unit not in UNITS:
                problems.append(f"{name}: unit {unit!r} missing from build_fmu.UNITS")
            else:
                type_node.set("unit", unit)
                if unit not in used_units:
                    used_units.append(unit)
        for key, value in attrs.items():
            type_node.set(key, value)
        {"output": outputs, "parameter": parameters, "input": inputs}.get(causality, []).append(index)
    if problems:
        raise RuntimeError("modelDescription problems: " + "; ".join(problems))

    # UnitDefinitions goes right after CoSimulation (FMI 2.0 element order)
    unit_defs = ET.Element("UnitDefinitions")
    for unit in used_units:
        u = ET.SubElement(unit_defs, "Unit", name=unit)
        ET.SubElement(u, "BaseUnit", {k: str(v) for k, v in UNITS[unit].items()})
    old = root.find("UnitDefinitions")
    if old is not None:
        root.remove(old)
    if used_units:
        root.insert(list(root).index(cosim) + 1, unit_defs)

    # No output depends directly on an input: an output is computed in fmi2DoStep from the inputs held (or
    # interpolated) over that step, and setting an input does not change it before the next step (the
    # SpeedController's torque is the command it sampled at the start of the last step). Initial outputs
    # depend on the parameters (knowns with initial="exact"), and, where the slave declares it, on an
    # input (SpinUp's hub_drive_torque is the hub_torque input with drive = torque).
    structure = root.find("ModelStructure")
    for tag in ("Outputs", "Derivatives", "InitialUnknowns"):
        node = structure.find(tag)
        if node is not None:
            structure.remove(node)
    out_node = ET.SubElement(structure, "Outputs") if outputs else None
    init_node = ET.SubElement(structure, "InitialUnknowns") if outputs else None
    by_index = {i: n for n, i in index_of.items()}
    for index in outputs:
        ET.SubElement(out_node, "Unknown", index=str(index), dependencies="")
        extra = [index_of[n] for n in (initial_dependencies or {}).get(by_index[index], ())]
        deps = sorted(set(parameters) | set(extra))
        ET.SubElement(init_node, "Unknown", index=str(index), dependencies=" ".join(map(str, deps)))
    return pretty_xml(root)


# ----------------------------------------------------------------------------- build
def _parse_value(text: str):
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def build_defaults(name: str, overrides: Optional[Dict[str, object]] = None,
                   library_dir: Path = HERE / LIBRARY) -> Dict[str, object]:
    """The start-value overrides written into the FMU for ``overrides`` (by FMU variable name): the given
    values, plus the values in use of the derived parameters that they change (e.g. SpinUp.case=wu changes
    the start value of length to Wu & Haug's 8 m)."""
    cls = slave_class(name, library_dir)
    known = {v.name: v for v in cls.VARIABLES}
    overrides = dict(overrides or {})
    bad = [k for k in overrides if k not in known or known[k].kind == "output"]
    if bad:
        raise ValueError(f"{name}: unknown parameter/input in --set: {bad}; "
                         f"known: {[v.name for v in cls.VARIABLES if v.kind != 'output']}")
    values = {k: known[k].type(v) for k, v in overrides.items()}
    if not values:
        return {}
    inst = _configured(cls, values)
    try:
        inst._build(final=True)
    except Exception as exc:  # noqa: BLE001 - FmiError from the slave
        raise ValueError(f"{name}: --set {values}: {exc}") from None
    out = dict(values)
    for v in cls.VARIABLES:
        if v.kind == "parameter" and v.derived and v.name not in values and getattr(inst, v.name) != v.start:
            out[v.name] = getattr(inst, v.name)
    return out


def _configured(cls, overrides: Dict[str, object]):
    """An instance of slave class ``cls`` as the FMU built with ``overrides`` starts."""
    sub = type(cls.__name__, (cls,), {"BUILD_DEFAULTS": dict(overrides), "BUILD_EXPLICIT": tuple(overrides),
                                      "__module__": cls.__module__})
    return sub(instance_name="build_fmu")


def build_one(name: str, dest: Path = HERE / "dist", library_dir: Path = HERE / LIBRARY,
              overrides: Optional[Dict[str, object]] = None, binary: Optional[Tuple[str, Path]] = None) -> Path:
    """Build one FMU into ``dest``; returns the .fmu path. ``binary``: from prepare_binary()."""
    spec = FMUS[name]
    library_dir = Path(library_dir)
    if not (library_dir / "__init__.py").is_file():
        raise FileNotFoundError(f"{library_dir} is not the {LIBRARY} package")
    defaults = build_defaults(name, overrides, library_dir)
    _check_against_library(slave_class(name, library_dir), defaults)
    return package(FMU_SRC / spec.script, name, dest, library_dir, defaults, tuple((overrides or {}).keys()), binary)


def package(script: Path, class_name: str, dest: Path, library_dir: Path = HERE / LIBRARY,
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


def bytecode(files: Dict[str, bytes]) -> Dict[str, bytes]:
    """__pycache__ entries for the bundled .py files, for this Python: hash-based .pyc (PEP 552), valid
    however the unzipped files' times are set (a host unzips the FMU afresh, often on every run, and
    Python would otherwise compile every bundled module each time: about 0.1 s per process)."""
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


def _check_against_library(cls, overrides):
    """The FMU's declared outputs/inputs exist in the library's System with the same units."""
    system = cls.make_system(**_configured(cls, overrides or {})._configuration()[0])
    signals = {**getattr(system, "input_signals", {}), **getattr(system, "output_signals", {})}
    problems = []
    for var in cls.VARIABLES:
        if var.kind == "output" and var.library_name not in system.output_names:
            problems.append(f"output {var.name}: not an output of the library system")
        sig = signals.get(var.library_name)
        if var.kind in ("input", "output") and sig is not None and getattr(sig, "unit", var.unit) not in ("", var.unit):
            problems.append(f"{var.name}: unit {var.unit!r} but the library says {sig.unit!r}")
    if problems:
        raise RuntimeError(f"{cls.__name__}: " + "; ".join(problems))


# ------------------------------------------------------------- cross-check files
#: The paper's crank torque law M(t) = 0.01 (1 - exp(-t/0.167)) N m for t <= 0.7 s, 0 after.
slider_crank_torque = crank_torque_law()
TORQUE_OFF = 0.7     # [s] the law's jump


def _grid(stop: float, step: float) -> List[float]:
    """Times k*step rounded to 12 decimals, so that 0.7 is 0.7 (70 * 0.01 is 0.7000000000000001)."""
    n = int(round(stop / step))
    return [round(k * step, 12) for k in range(n + 1)]


def _fmt(x: float) -> str:
    return repr(float(x))


def _write_csv(path: Path, header: Sequence[str], rows: Iterable[Sequence[float]]):
    with open(path, "w", newline="\n") as f:
        f.write(",".join(header) + "\n")
        for row in rows:
            f.write(",".join(_fmt(v) for v in row) + "\n")


def _library(library_dir: Path):
    """Import the library (from library_dir) for the reference runs."""
    parent = str(Path(library_dir).resolve().parent)
    if parent not in sys.path:
        sys.path.insert(0, parent)
    mechanisms = importlib.import_module(f"{LIBRARY}.mechanisms")
    simulation = importlib.import_module(f"{LIBRARY}.simulation")
    return mechanisms, simulation


def reference_run(name: str, stop_time: float, output_interval: float, library_dir: Path = HERE / LIBRARY,
                  overrides: Optional[Dict[str, object]] = None, refine: int = 4, tol_factor: float = 1e-2,
                  input_fn: Optional[Callable[[float], Dict[str, float]]] = None):
    """Run the library directly in a converged configuration.

    The internal step is h_max/refine, the tolerance tol*tol_factor and the inputs are
    sampled every min(output_interval, h_max/refine) (held in between).
    Returns (output_names, rows) with rows [t, outputs...] every output_interval.
    """
    cls = slave_class(name, library_dir)
    params, integ = fmu_parameters(name, overrides, library_dir)
    system = cls.make_system(**params)
    if input_fn is None:
        input_fn = ((lambda t: {"crank_torque": slider_crank_torque(t)}) if name == "SliderCrank"
                    else (lambda t: {}))
    h_ref = integ["h_max"] / refine
    sim = cls.Simulation(system, method=integ["method"], rho_inf=integ["rho_inf"], h_max=h_ref,
                         tol=integ["tol"] * tol_factor)
    out_names = list(system.output_names)
    sub = max(1, int(math.ceil(output_interval / h_ref - 1e-9)))
    rows = [[0.0] + [sim.outputs()[n] for n in out_names]]
    for k in range(1, int(round(stop_time / output_interval)) + 1):
        t_prev = (k - 1) * output_interval
        for j in range(1, sub + 1):
            t_a = t_prev + (j - 1) * output_interval / sub
            t_b = t_prev + j * output_interval / sub if j < sub else k * output_interval
            for inp, val in input_fn(t_a).items():
                if inp in system.input_names:
                    sim.set_input(inp, val)
            res = sim.advance_to(t_b)
            if not res.success:
                raise RuntimeError(f"reference run of {name} failed at t={t_b}: {res.message}")
        outs = sim.outputs()
        rows.append([k * output_interval] + [outs[n] for n in out_names])
    return out_names, rows


def slave_class(name: str, library_dir: Path = HERE / LIBRARY):
    """The slave class of FMU ``name`` (module ``fmu_src.<script>``), with the library from library_dir."""
    _library(library_dir)
    module = importlib.import_module(f"fmu_src.{FMUS[name].script_module}")
    return getattr(module, name)


def fmu_parameters(name: str, overrides: Optional[Dict[str, object]] = None,
                   library_dir: Path = HERE / LIBRARY):
    """(mechanism kwargs, Simulation kwargs) equal to what the FMU passes the library
    at its start values (plus ``overrides``, by FMU variable name, as build_fmu --set would give them)."""
    cls = slave_class(name, library_dir)
    inst = _configured(cls, build_defaults(name, overrides, library_dir) if overrides else {})
    return inst._configuration()        # with model = "auto": the selection's configuration


def write_input_file(name: str, path: Path, stop_time: float, output_interval: float) -> Path:
    """The cross-check input file <Name>_in.csv: the inputs every ``output_interval``."""
    grid = _grid(stop_time, output_interval)
    if name == "SliderCrank":
        if 0.0 < TORQUE_OFF < stop_time and TORQUE_OFF not in grid:     # the cut is an input event
            grid = sorted(grid + [TORQUE_OFF])
        rows = []
        for t in grid:
            if t == TORQUE_OFF:
                # the jump: two rows at the same time, the last value before it, then the value after it
                rows.append([t, slider_crank_torque(TORQUE_OFF)])
                rows.append([t, slider_crank_torque(math.nextafter(TORQUE_OFF, math.inf))])
            else:
                rows.append([t, slider_crank_torque(t)])
        _write_csv(path, ["time", "crank_torque"], rows)
    else:
        # SpinUp's default drive is the built-in profile: the inputs are unused (zero).
        _write_csv(path, ["time", "hub_speed_command", "hub_torque"], [[t, 0.0, 0.0] for t in grid])
    return Path(path)


def write_cross_check(name: str, dest: Path = HERE / "dist", library_dir: Path = HERE / LIBRARY,
                      stop_time: Optional[float] = None, output_interval: Optional[float] = None,
                      overrides: Optional[Dict[str, object]] = None, prefix: Optional[str] = None) -> Dict[str, Path]:
    """Write <prefix>_in.csv, <prefix>_ref.csv, <prefix>_ref.opt (prefix defaults to name)."""
    experiment = slave_class(name, library_dir).default_experiment
    stop_time = experiment.stop_time if stop_time is None else stop_time
    output_interval = experiment.step_size if output_interval is None else output_interval
    prefix = prefix or name
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    _, integ = fmu_parameters(name, overrides, library_dir)
    paths = {k: dest / f"{prefix}{k}" for k in ("_in.csv", "_ref.csv", "_ref.opt")}

    write_input_file(name, paths["_in.csv"], stop_time, output_interval)
    out_names, ref_rows = reference_run(name, stop_time, output_interval, library_dir, overrides)
    _write_csv(paths["_ref.csv"], ["time"] + out_names, ref_rows)
    with open(paths["_ref.opt"], "w") as f:
        f.write(f"StartTime, 0.0\nStopTime, {_fmt(stop_time)}\nStepSize, {_fmt(output_interval)}\n"
                f"RelTol, {_fmt(integ['tol'])}\n")
    return paths


# ------------------------------------------------------------------------------ the SSP
SSP_NAME = "SliderCrankSpeedControl"
#: (source, output, target, input) of the speed loop
SSP_CONNECTIONS = (("SliderCrank", "crank_speed", "SpeedController", "measured_speed"),
                   ("SpeedController", "torque", "SliderCrank", "crank_torque"))
SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"


def system_structure(fmus: Dict[str, Path], connections=SSP_CONNECTIONS, name: str = SSP_NAME,
                     stop_time: float = 40.0) -> bytes:
    """SystemStructure.ssd (SSP 1.0) of the FMUs (components in this order: the controller first) with
    their Real outputs and their connected Real inputs as connectors, and the connections. (An input left
    unconnected keeps its start value; it is not a connector: fmpy 0.3.32's SSP runner fails on an
    unconnected input connector, UnboundLocalError in fmpy.ssp.ssd.get_connections.)"""
    connected = {(target, input_) for _, _, target, input_ in connections}
    ET.register_namespace("ssd", SSD_NS)
    ET.register_namespace("ssc", SSC_NS)
    d, c = f"{{{SSD_NS}}}", f"{{{SSC_NS}}}"
    root = ET.Element(d + "SystemStructureDescription", version="1.0", name=name,
                      generationTool=f"cms-ancf-fmu build_fmu.py {package_version()}")
    system = ET.SubElement(root, d + "System", name=name,
                           description="PI speed controller (SpeedController.fmu) closing the crank-speed loop of "
                                       "the flexible slider-crank (SliderCrank.fmu)")
    elements = ET.SubElement(system, d + "Elements")
    units = []
    for comp, path in fmus.items():
        with zipfile.ZipFile(path) as z:
            md = ET.fromstring(z.read("modelDescription.xml"))
        element = ET.SubElement(elements, d + "Component", name=comp, source=f"resources/{comp}.fmu",
                                type="application/x-fmu-sharedlibrary")
        connectors = ET.SubElement(element, d + "Connectors")
        for sv in md.find("ModelVariables"):
            real = sv.find("Real")
            if sv.get("causality") not in ("input", "output") or real is None:
                continue
            if sv.get("causality") == "input" and (comp, sv.get("name")) not in connected:
                continue
            connector = ET.SubElement(connectors, d + "Connector", name=sv.get("name"), kind=sv.get("causality"))
            unit = real.get("unit")
            ET.SubElement(connector, c + "Real", **({"unit": unit} if unit else {}))
            if unit and unit not in units:
                units.append(unit)
    links = ET.SubElement(system, d + "Connections")
    for source, output, target, input_ in connections:
        ET.SubElement(links, d + "Connection", startElement=source, startConnector=output, endElement=target,
                      endConnector=input_)
    unit_node = ET.SubElement(root, d + "Units") if units else None
    for unit in units:
        u = ET.SubElement(unit_node, c + "Unit", name=unit)
        ET.SubElement(u, c + "BaseUnit", {k: str(v) for k, v in UNITS[unit].items()})
    ET.SubElement(root, d + "DefaultExperiment", startTime="0.0", stopTime=repr(float(stop_time)))
    return pretty_xml(root)


def check_ssd(ssd: bytes):
    """Validate SystemStructure.ssd against the SSP 1.0 schema (fmpy ships it); raises ValueError."""
    from lxml import etree
    import fmpy
    schema_file = Path(fmpy.__file__).resolve().parent / "ssp" / "schema" / "SystemStructureDescription.xsd"
    schema = etree.XMLSchema(file=str(schema_file))
    root = etree.fromstring(ssd)
    if not schema.validate(root):
        raise ValueError("SystemStructure.ssd is not valid SSP 1.0: " +
                         "; ".join(f"line {e.line}: {e.message}" for e in schema.error_log))


def build_ssp(fmus: Dict[str, Path], dest: Path, name: str = SSP_NAME) -> Path:
    """dest/<name>.ssp: SystemStructure.ssd and the FMUs in resources/ (validated against SSP 1.0)."""
    ordered = {k: Path(fmus[k]) for k in ("SpeedController", "SliderCrank")}
    ssd = system_structure(ordered, name=name)
    check_ssd(ssd)
    path = Path(dest) / f"{name}.ssp"
    tmp = path.with_suffix(".ssp.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        for comp, fmu in ordered.items():
            z.write(fmu, f"resources/{comp}.fmu")
    os.replace(tmp, path)
    return path


# ------------------------------------------------------------------------------ CLI
def build(names: Sequence[str] = tuple(FMUS), dest: Path = HERE / "dist", library_dir: Path = HERE / LIBRARY,
          overrides: Optional[Dict[str, Dict[str, object]]] = None, cross_check: bool = True,
          ref_stop_time: Optional[float] = None, verbose: bool = True, binary: str = "auto",
          ssp: bool = True) -> Dict[str, Path]:
    overrides = overrides or {}
    out = {}
    with tempfile.TemporaryDirectory(prefix="fmi2_cs_") as work:
        prepared = prepare_binary(binary, Path(work))
        if verbose:
            print(f"binary: {'fmu_src/c compiled' if prepared[0] == 'ours' else 'pythonfmu 0.7 (fallback)'}")
        for name in names:
            fmu = build_one(name, dest, library_dir, overrides.get(name), prepared)
            out[name] = fmu
            if verbose:
                print(f"built {fmu}")
            if cross_check and name in CROSS_CHECK:
                paths = write_cross_check(name, dest, library_dir, stop_time=ref_stop_time,
                                          overrides=overrides.get(name))
                if verbose:
                    print("wrote " + ", ".join(str(p) for p in paths.values()))
    if ssp and all(n in out for n in ("SliderCrank", "SpeedController")):
        path = build_ssp(out, dest)
        if verbose:
            print(f"built {path}")
    return out


def parse_sets(items: Sequence[str]) -> Dict[str, Dict[str, object]]:
    result: Dict[str, Dict[str, object]] = {}
    for item in items:
        key, sep, value = item.partition("=")
        fmu, dot, var = key.partition(".")
        if not sep or not dot or fmu not in FMUS:
            raise SystemExit(f"--set expects FMU.variable=value with FMU in {list(FMUS)}, got {item!r}")
        result.setdefault(fmu, {})[var] = _parse_value(value)
    return result


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(
        description="Build dist/SliderCrank.fmu and dist/SpinUp.fmu (FMI 2.0 co-simulation) "
                    "and their FMI Cross-Check files (<Name>_in.csv, _ref.csv, _ref.opt).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  python build_fmu.py\n"
               "  python build_fmu.py --fmu SliderCrank --set SliderCrank.model=C --set SliderCrank.h_max=5e-4\n"
               "  python build_fmu.py --fmu SpinUp --set SpinUp.case=wu --no-cross-check --dest /tmp/fmus\n"
               "Start-value overrides change the defaults written into modelDescription.xml;\n"
               "every parameter can still be set by the importing tool.")
    parser.add_argument("--fmu", action="append", choices=list(FMUS), dest="fmus",
                        help="FMU to build (repeatable; default: all)")
    parser.add_argument("--dest", default=str(HERE / "dist"), help="destination directory (default: dist/)")
    parser.add_argument("--set", action="append", default=[], metavar="FMU.VAR=VALUE",
                        help="override the default (start value) of a parameter or input, e.g. "
                             "SliderCrank.model=C, SpinUp.case=wu, SpinUp.drive=torque (repeatable)")
    parser.add_argument("--library", default=str(HERE / LIBRARY),
                        help=f"path of the {LIBRARY} package to bundle (default: ./{LIBRARY})")
    parser.add_argument("--binary", choices=("auto", "ours", "pythonfmu"), default="auto",
                        help="FMI binary: ours (fmu_src/c/, needs a C compiler), pythonfmu (pythonfmu "
                             "0.7's), or auto (ours; pythonfmu's with a warning when there is no compiler)")
    parser.add_argument("--no-cross-check", action="store_true",
                        help="do not write the _in.csv/_ref.csv/_ref.opt files")
    parser.add_argument("--ref-stop-time", type=float, default=None,
                        help="stop time of the cross-check reference (default: the DefaultExperiment's)")
    args = parser.parse_args(argv)
    build(args.fmus or list(FMUS), Path(args.dest), Path(args.library), parse_sets(args.set),
          cross_check=not args.no_cross_check, ref_stop_time=args.ref_stop_time, binary=args.binary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
