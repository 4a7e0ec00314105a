"""The FMUs fmu_src declares (``fmu_src.SLAVES``) and their slave classes, imported into the build process.

Everything the build knows of an FMU comes from its slave class: its variables, its DefaultExperiment, its
cross-check inputs (``CROSS_CHECK``), the SSP systems it closes (``SSP_SYSTEMS``).
"""
from __future__ import annotations

import importlib
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from fmu_src import SLAVES

from .sources import FMU_SRC, LIBRARY_DIR


@dataclass(frozen=True)
class FmuSpec:
    name: str            # FMU model name = class name = model identifier
    script: str          # slave script in fmu_src/

    @property
    def script_module(self) -> str:
        return Path(self.script).stem

    @property
    def path(self) -> Path:
        return FMU_SRC / self.script


FMUS: Dict[str, FmuSpec] = {name: FmuSpec(name, f"{module}.py") for name, module in SLAVES.items()}


def use_library(library_dir: Path = LIBRARY_DIR):
    """Make the library in ``library_dir`` importable (its parent on sys.path) for the build's own runs."""
    parent = str(Path(library_dir).resolve().parent)
    if parent not in sys.path:
        sys.path.insert(0, parent)


def slave_class(name: str, library_dir: Path = LIBRARY_DIR):
    """The slave class of FMU ``name`` (module ``fmu_src.<script>``), with the library from library_dir."""
    use_library(library_dir)
    module = importlib.import_module(f"fmu_src.{FMUS[name].script_module}")
    return getattr(module, name)


def with_cross_check(names: Sequence[str] = tuple(FMUS), library_dir: Path = LIBRARY_DIR) -> List[str]:
    """The FMUs among ``names`` whose slave declares FMI Cross-Check files (CROSS_CHECK)."""
    return [name for name in names if slave_class(name, library_dir).CROSS_CHECK is not None]


def configured(cls, overrides: Dict[str, object]):
    """Slave class ``cls`` with the start values of an FMU built with ``overrides`` (by variable name)."""
    return type(cls.__name__, (cls,), {"BUILD_DEFAULTS": dict(overrides), "__module__": cls.__module__})


def build_defaults(name: str, overrides: Optional[Dict[str, object]] = None,
                   library_dir: Path = LIBRARY_DIR) -> Dict[str, object]:
    """The start-value overrides of ``--set`` (by FMU variable name), checked: each one a parameter or input
    of the FMU, of its type, in its range, and together a model (ValueError naming the problem)."""
    cls = slave_class(name, library_dir)
    known = {v.name: v for v in cls.declared()}
    overrides = dict(overrides or {})
    bad = [k for k in overrides if k not in known or known[k].kind not in ("parameter", "input")]
    if bad:
        raise ValueError(f"{name}: unknown parameter/input in --set: {bad}; "
                         f"known: {[v.name for v in cls.declared() if v.kind in ('parameter', 'input')]}")
    values = {k: known[k].type(v) for k, v in overrides.items()}
    if values:
        try:
            sub = configured(cls, values)
            sub.configuration(sub.start_values(), [])
            sub.check(sub.start_values())
        except Exception as exc:  # noqa: BLE001 - FmiError from the slave
            raise ValueError(f"{name}: --set {values}: {exc}") from None
    return values


def fmu_parameters(name: str, overrides: Optional[Dict[str, object]] = None, library_dir: Path = LIBRARY_DIR):
    """(mechanism kwargs, integrator settings) equal to what the FMU passes the library at its start values
    (plus ``overrides``, by FMU variable name, as build_fmu --set would give them)."""
    cls = configured(slave_class(name, library_dir), build_defaults(name, overrides, library_dir))
    return cls.configuration(cls.start_values(), [])        # with model = "auto": the selection's configuration


def check_against_library(cls, overrides):
    """The FMU's declared outputs/inputs exist in the library's model with the same units."""
    sub = configured(cls, overrides or {})
    mech, integ = sub.configuration(sub.start_values(), [])
    system = cls.make_system(**mech)
    if cls.ERROR_ESTIMATE is not None:                  # the estimate output the plan adds (slave.build_plan)
        sub.add_error_estimate(system, sub.start_values(), mech, integ)
    signals = {**getattr(system, "input_signals", {}), **getattr(system, "output_signals", {})}
    problems = []
    for var in cls.declared():
        if var.kind == "output" and var.library_name not in system.output_names:
            problems.append(f"output {var.name}: not an output of the library system")
        sig = signals.get(var.library_name)
        if var.kind in ("input", "output") and sig is not None and getattr(sig, "unit", var.unit) not in ("", var.unit):
            problems.append(f"{var.name}: unit {var.unit!r} but the library says {sig.unit!r}")
    if problems:
        raise RuntimeError(f"{cls.__name__}: " + "; ".join(problems))


def parse_value(text: str):
    """``--set`` values: an int, else a float, else the text."""
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def parse_sets(items: Sequence[str]) -> Dict[str, Dict[str, object]]:
    """``["FMU.variable=value", ...]`` (build_fmu --set) -> {FMU: {variable: value}}."""
    result: Dict[str, Dict[str, object]] = {}
    for item in items:
        key, sep, value = item.partition("=")
        fmu, dot, var = key.partition(".")
        if not sep or not dot or fmu not in FMUS:
            raise SystemExit(f"--set expects FMU.variable=value with FMU in {list(FMUS)}, got {item!r}")
        result.setdefault(fmu, {})[var] = parse_value(value)
    return result

