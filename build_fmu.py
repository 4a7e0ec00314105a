#!/usr/bin/env python
"""Build the SliderCrank and SpinUp FMUs (FMI 2.0 co-simulation, pythonfmu).

    python build_fmu.py                      # dist/SliderCrank.fmu, dist/SpinUp.fmu + cross-check files
    python build_fmu.py --fmu SpinUp --set SpinUp.case=wu --dest out
    python build_fmu.py --help

Each FMU bundles, in its resources/:
  <script>.py                  the slave script from fmu_src/ (slidercrank_fmu.py / spinup_fmu.py)
  ancf_fmu_base_<fmu>.py       a renamed copy of fmu_src/ancf_fmu_base.py
  ancf_model_<fmu>/            a renamed copy of the ancf_model package
  pythonfmu/                   pythonfmu itself (added by pythonfmu)
The per-FMU module names keep two different FMUs apart in one Python process
(pythonfmu imports everything into the host's single sys.modules).

After pythonfmu has written the FMU, the build post-processes modelDescription.xml:
explicit variability for Integer/String variables (pythonfmu 0.7 leaves it out, which
means "continuous" and is invalid), units and UnitDefinitions, and
ModelStructure/InitialUnknowns (pythonfmu 0.7 never writes it).

Then it writes <Name>_in.csv, <Name>_ref.csv and <Name>_ref.opt (FMI Cross-Check layout).
The reference comes from the library directly, in a converged configuration (smaller
internal step, tighter tolerance, finer input sampling), not from the FMU.
"""
from __future__ import annotations

import argparse
import importlib
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, Iterable, List, Optional, Sequence
from xml.dom.minidom import parseString
import xml.etree.ElementTree as ET

from ancf_model.drives import crank_torque_law

HERE = Path(__file__).resolve().parent
FMU_SRC = HERE / "fmu_src"
BASE_MODULE = "ancf_fmu_base"
LIBRARY = "ancf_model"


@dataclass(frozen=True)
class FmuSpec:
    name: str            # FMU model name = class name = model identifier
    script: str          # slave script in fmu_src/
    suffix: str          # module-name suffix for the bundled copies

    @property
    def library_module(self) -> str:
        return f"{LIBRARY}_{self.suffix}"

    @property
    def base_module(self) -> str:
        return f"{BASE_MODULE}_{self.suffix}"

    @property
    def script_module(self) -> str:
        return Path(self.script).stem


FMUS: Dict[str, FmuSpec] = {
    "SliderCrank": FmuSpec("SliderCrank", "slidercrank_fmu.py", "slidercrank"),
    "SpinUp": FmuSpec("SpinUp", "spinup_fmu.py", "spinup"),
}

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
}


# ----------------------------------------------------------------------------- staging
_IMPORT_RE = re.compile(r"^(?P<head>[ \t]*(?:from|import)[ \t]+)(?P<mod>[A-Za-z_][A-Za-z_0-9]*)(?P<tail>[ \t.].*)?$",
                        re.MULTILINE)


def rename_imports(source: str, mapping: Dict[str, str], filename: str = "<source>") -> str:
    """Rewrite absolute imports of the top-level modules in ``mapping``.

    ``from ancf_model.x import y`` -> ``from ancf_model_sc.x import y``;
    ``import ancf_model`` -> ``import ancf_model_sc as ancf_model``.
    ``import ancf_model.x`` (binds the name ``ancf_model``) is refused.
    """

    def repl(m: re.Match) -> str:
        mod = m.group("mod")
        if mod not in mapping:
            return m.group(0)
        head, tail = m.group("head"), m.group("tail") or ""
        new = mapping[mod]
        if head.lstrip().startswith("import"):
            if tail.startswith("."):
                raise ValueError(f"{filename}: 'import {mod}{tail.split()[0]}' cannot be renamed; "
                                 f"use 'from {mod}... import ...' or a relative import")
            if "," in tail:
                raise ValueError(f"{filename}: split 'import {mod}, ...' into one import per line")
            if not tail.strip():
                return f"{head}{new} as {mod}"
        return f"{head}{new}{tail}"

    return _IMPORT_RE.sub(repl, source)


def _copy_renamed_package(src: Path, dst: Path, mapping: Dict[str, str]):
    def ignore(_dir, names):
        return [n for n in names if n == "__pycache__" or n.endswith((".pyc", ".pyo"))]

    shutil.copytree(src, dst, ignore=ignore)
    for py in dst.rglob("*.py"):
        text = py.read_text(encoding="utf-8")
        new = rename_imports(text, mapping, str(py.relative_to(dst.parent)))
        if new != text:
            py.write_text(new, encoding="utf-8")


def _check_isolated(stage: Path, spec: FmuSpec):
    """Import the bundled modules in a fresh interpreter where 'ancf_model' and
    'ancf_fmu_base' are blocked: proves that no absolute import escaped the rename."""
    code = f"""
import importlib, importlib.abc, pkgutil, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ({LIBRARY!r}, {BASE_MODULE!r}):
            raise ImportError('bundled code imports ' + name + ' by its original name')
        return None
sys.meta_path.insert(0, Block())
sys.path.insert(0, {str(stage)!r})
pkg = importlib.import_module({spec.library_module!r})
for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):
    importlib.import_module(info.name)
importlib.import_module({spec.script_module!r})
"""
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=stage)
    if proc.returncode != 0:
        raise RuntimeError(f"{spec.name}: bundled modules are not self-contained:\n{proc.stderr}")


def stage_sources(spec: FmuSpec, stage: Path, library_dir: Path, overrides: Dict[str, object]) -> Path:
    """Write the slave script, the renamed base module and the renamed library into ``stage``."""
    mapping = {LIBRARY: spec.library_module, BASE_MODULE: spec.base_module}
    _copy_renamed_package(library_dir, stage / spec.library_module, mapping)
    base = (FMU_SRC / f"{BASE_MODULE}.py").read_text(encoding="utf-8")
    (stage / f"{spec.base_module}.py").write_text(rename_imports(base, mapping, BASE_MODULE), encoding="utf-8")
    script = rename_imports((FMU_SRC / spec.script).read_text(encoding="utf-8"), mapping, spec.script)
    marker = "BUILD_DEFAULTS: dict = {}"
    if marker not in script:
        raise RuntimeError(f"{spec.script}: marker {marker!r} not found")
    script = script.replace(marker, f"BUILD_DEFAULTS: dict = {overrides!r}", 1)
    script_path = stage / spec.script
    script_path.write_text(script, encoding="utf-8")
    return script_path


def _forget_modules(spec: FmuSpec, stage: Path):
    """Drop what the pythonfmu builder imported from the staging dir, so that FMUs loaded
    later in this process import their own bundled copies."""
    roots = (spec.library_module, spec.base_module, spec.script_module)
    for name in list(sys.modules):
        if name.split(".")[0] in roots:
            del sys.modules[name]
    while str(stage) in sys.path:
        sys.path.remove(str(stage))
    importlib.invalidate_caches()


# ----------------------------------------------------------------------- XML fix-ups
def fix_model_description(xml_bytes: bytes, units: Dict[str, str]) -> bytes:
    root = ET.fromstring(xml_bytes)
    variables = root.find("ModelVariables")
    problems: List[str] = []
    used_units = []
    outputs = []
    for index, sv in enumerate(variables.findall("ScalarVariable"), start=1):
        name = sv.get("name")
        type_node = next(iter(sv))
        causality = sv.get("causality", "local")
        if type_node.tag != "Real" and sv.get("variability") in (None, "continuous"):
            sv.set("variability", "fixed" if causality == "parameter" else "discrete")
        if not sv.get("description"):
            problems.append(f"{name}: no description")
        if type_node.tag == "Real":
            unit = units.get(name)
            if not unit:
                problems.append(f"{name}: no unit")
            elif unit not in UNITS:
                problems.append(f"{name}: unit {unit!r} missing from build_fmu.UNITS")
            else:
                type_node.set("unit", unit)
                if unit not in used_units:
                    used_units.append(unit)
        if causality == "output":
            outputs.append(index)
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
    children = list(root)
    pos = children.index(root.find("CoSimulation")) + 1
    root.insert(pos, unit_defs)

    structure = root.find("ModelStructure")
    for tag in ("Outputs", "InitialUnknowns"):
        node = structure.find(tag)
        if node is not None:
            structure.remove(node)
    out_node = ET.SubElement(structure, "Outputs")
    init_node = ET.SubElement(structure, "InitialUnknowns")
    for index in outputs:
        ET.SubElement(out_node, "Unknown", index=str(index))
        ET.SubElement(init_node, "Unknown", index=str(index))
    return parseString(ET.tostring(root, encoding="UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")


def _strip_blank_lines(xml: bytes) -> bytes:
    return b"\n".join(line for line in xml.splitlines() if line.strip()) + b"\n"


def postprocess_fmu(fmu: Path, units: Dict[str, str]):
    tmp = fmu.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = _strip_blank_lines(fix_model_description(data, units))
            zout.writestr(item, data)
    os.replace(tmp, fmu)


# ----------------------------------------------------------------------------- build
def _parse_value(text: str):
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def build_one(name: str, dest: Path = HERE / "dist", library_dir: Path = HERE / LIBRARY,
              overrides: Optional[Dict[str, object]] = None) -> Path:
    """Build one FMU into ``dest``; returns the .fmu path."""
    from pythonfmu import FmuBuilder

    spec = FMUS[name]
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    library_dir = Path(library_dir)
    if not (library_dir / "__init__.py").is_file():
        raise FileNotFoundError(f"{library_dir} is not the {LIBRARY} package")
    with tempfile.TemporaryDirectory(prefix=f"build_{spec.suffix}_") as tmp:
        stage = Path(tmp)
        script = stage_sources(spec, stage, library_dir, dict(overrides or {}))
        _check_isolated(stage, spec)
        try:
            fmu = FmuBuilder.build_FMU(
                script, dest=dest / f"{name}.fmu",
                project_files=[stage / spec.library_module, stage / f"{spec.base_module}.py"],
                canGetAndSetFMUstate=True, canSerializeFMUstate=True)
            cls = getattr(sys.modules[spec.script_module], name)
            known = {v.name: v for v in cls.VARIABLES}
            bad = [k for k in (overrides or {}) if k not in known or known[k].kind == "output"]
            if bad:
                raise ValueError(f"{name}: unknown parameter/input in --set: {bad}; "
                                 f"known: {[v.name for v in cls.VARIABLES if v.kind != 'output']}")
            units = cls.variable_units()
            _check_against_library(cls, overrides)
        finally:
            _forget_modules(spec, stage)
    postprocess_fmu(Path(fmu), units)
    return Path(fmu)


def _check_against_library(cls, overrides):
    """The FMU's declared outputs/inputs exist in the library's System with the same units."""
    kwargs = {}
    for var in cls.VARIABLES:
        if var.kind == "parameter" and var.kwarg:
            value = var.type((overrides or {}).get(var.name, var.start))
            kwargs[var.kwarg] = var.library_value(value)
    system = cls.make_system(**kwargs)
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


def _grid(stop: float, step: float) -> List[float]:
    n = int(round(stop / step))
    return [k * step for k in range(n + 1)]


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
    """The slave class of ``name`` from fmu_src/, imported under a private module name
    (never under the slave script's own name, which the FMU uses at run time)."""
    import importlib.util

    _library(library_dir)
    if str(FMU_SRC) not in sys.path:
        sys.path.insert(0, str(FMU_SRC))
    modname = f"_build_fmu_{FMUS[name].script_module}"
    if modname not in sys.modules:
        spec = importlib.util.spec_from_file_location(modname, FMU_SRC / FMUS[name].script)
        module = importlib.util.module_from_spec(spec)
        sys.modules[modname] = module
        spec.loader.exec_module(module)
    return getattr(sys.modules[modname], name)


def fmu_parameters(name: str, overrides: Optional[Dict[str, object]] = None,
                   library_dir: Path = HERE / LIBRARY):
    """(mechanism kwargs, Simulation kwargs) equal to what the FMU passes the library
    at its start values (plus ``overrides``, by FMU variable name)."""
    cls = slave_class(name, library_dir)
    overrides = dict(overrides or {})
    mech, integ = {}, {}
    for var in cls.VARIABLES:
        if var.kind != "parameter":
            continue
        value = var.type(overrides.get(var.name, var.start))
        if var.kwarg:
            mech[var.kwarg] = var.library_value(value)
        else:
            integ[var.name] = value
    return mech, integ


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

    grid = _grid(stop_time, output_interval)
    if name == "SliderCrank":
        rows = []
        for t in grid:
            rows.append([t, slider_crank_torque(t)])
            if abs(t - 0.7) < 1e-12:          # the torque law's jump: duplicate time row
                rows.append([t, 0.0])
        _write_csv(paths["_in.csv"], ["time", "crank_torque"], rows)
    else:
        # SpinUp's default drive is the built-in profile: the inputs are unused (zero).
        _write_csv(paths["_in.csv"], ["time", "hub_speed_command", "hub_torque"], [[t, 0.0, 0.0] for t in grid])

    out_names, ref_rows = reference_run(name, stop_time, output_interval, library_dir, overrides)
    _write_csv(paths["_ref.csv"], ["time"] + out_names, ref_rows)
    with open(paths["_ref.opt"], "w") as f:
        f.write(f"StartTime, 0.0\nStopTime, {_fmt(stop_time)}\nStepSize, {_fmt(output_interval)}\n"
                f"RelTol, {_fmt(integ['tol'])}\n")
    return paths


# ------------------------------------------------------------------------------ CLI
def build(names: Sequence[str] = tuple(FMUS), dest: Path = HERE / "dist", library_dir: Path = HERE / LIBRARY,
          overrides: Optional[Dict[str, Dict[str, object]]] = None, cross_check: bool = True,
          ref_stop_time: Optional[float] = None, verbose: bool = True) -> Dict[str, Path]:
    overrides = overrides or {}
    out = {}
    for name in names:
        fmu = build_one(name, dest, library_dir, overrides.get(name))
        out[name] = fmu
        if verbose:
            print(f"built {fmu}")
        if cross_check:
            paths = write_cross_check(name, dest, library_dir, stop_time=ref_stop_time,
                                      overrides=overrides.get(name))
            if verbose:
                print("wrote " + ", ".join(str(p) for p in paths.values()))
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
        description="Build dist/SliderCrank.fmu and dist/SpinUp.fmu (FMI 2.0 co-simulation, pythonfmu) "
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
    parser.add_argument("--no-cross-check", action="store_true",
                        help="do not write the _in.csv/_ref.csv/_ref.opt files")
    parser.add_argument("--ref-stop-time", type=float, default=None,
                        help="stop time of the cross-check reference (default: the DefaultExperiment's)")
    args = parser.parse_args(argv)
    build(args.fmus or list(FMUS), Path(args.dest), Path(args.library), parse_sets(args.set),
          cross_check=not args.no_cross_check, ref_stop_time=args.ref_stop_time)
    return 0


if __name__ == "__main__":
    sys.exit(main())
