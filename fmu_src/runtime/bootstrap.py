"""What our binary calls first: ``_fmi2_instantiate`` reads resources/fmu_python.cfg (written by the build),
puts the recorded site directories on ``sys.path``, imports the slave class and every bundled module, and
returns a ``Binding`` for the new instance."""
from __future__ import annotations

import os
import sys
import traceback
from typing import Any, Dict, List

from . import pythonfmu_compat
from .binding import Binding
from .status import ERROR, OK

CONFIG_FILE = "fmu_python.cfg"
ENV_SITE = "ANCF_FMU_SITE"
_CLASSES: Dict[str, Any] = {}


def read_config(resources: str) -> Dict[str, List[str]]:
    """``key=value`` lines of resources/fmu_python.cfg (a key may repeat)."""
    cfg: Dict[str, List[str]] = {}
    with open(os.path.join(resources, CONFIG_FILE), encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#") or "=" not in line:
                continue
            key, value = line.split("=", 1)
            cfg.setdefault(key.strip(), []).append(value.strip())
    return cfg


def _site_dirs(cfg) -> List[str]:
    env = os.environ.get(ENV_SITE)
    if env:
        return [d for d in env.split(os.pathsep) if d]
    return cfg.get("site", [])


def _add_site_dirs(cfg, own_interpreter: bool):
    """The recorded site-packages (with their .pth files) on sys.path. In a host's interpreter they come
    after the host's own; in the interpreter our binary started they come before the base Python's
    site-packages, as in the (virtual) environment that built the FMU."""
    import site
    before = list(sys.path)
    for d in _site_dirs(cfg):
        if d not in sys.path and os.path.isdir(d):
            site.addsitedir(d)
    if own_interpreter:
        added = [p for p in sys.path if p not in before]
        rest = [p for p in sys.path if p not in added]
        first_site = next((i for i, p in enumerate(rest) if os.path.basename(p) in ("site-packages", "dist-packages")),
                          len(rest))
        sys.path[:] = rest[:first_site] + added + rest[first_site:]


def _load_class(cfg, resources: str, own_interpreter: bool = False):
    module_name = cfg["slave_module"][0]
    cls = _CLASSES.get(module_name)
    if cls is not None:
        return cls
    import importlib
    import pkgutil

    _add_site_dirs(cfg, own_interpreter)
    if resources not in sys.path:
        sys.path.insert(0, resources)
    try:
        try:
            module = importlib.import_module(module_name)
            # import every bundled module now: a host may delete the unzipped FMU after loading it
            for pkg_name in cfg.get("package", []):
                pkg = importlib.import_module(pkg_name)
                for info in pkgutil.walk_packages(pkg.__path__, pkg_name + "."):
                    importlib.import_module(info.name)
        except ImportError as exc:
            missing = getattr(exc, "name", None) or str(exc)
            raise RuntimeError(
                f"cannot import {missing!r} ({exc}). This FMU needs Python {sys.version_info[0]}."
                f"{sys.version_info[1]} with numpy and numba; it looked in the site-packages "
                f"{_site_dirs(cfg)} (resources/{CONFIG_FILE}) and sys.path. Install them there, or set "
                f"{ENV_SITE} to the site-packages directories (separated by {os.pathsep!r}) that hold them."
            ) from None
    finally:
        # everything is imported: the unzipped FMU (which a host may delete) leaves the host's sys.path
        while resources in sys.path:
            sys.path.remove(resources)
    cls = getattr(module, cfg["slave_class"][0])
    _CLASSES[module_name] = cls
    return cls


def _fmi2_instantiate(instance_name: str, resources: str, logging_on: int, visible: int, started: int = 0):
    """Entry point of the binary: (OK, Binding) or (ERROR, message). ``started``: the binary started this
    interpreter (a C host)."""
    pythonfmu_compat.use_own_binary()
    if started:
        sys._ancf_fmu_own_interpreter = True
    try:
        cfg = read_config(resources)
        cls = _load_class(cfg, resources, bool(getattr(sys, "_ancf_fmu_own_interpreter", False)))
        slave = cls(instance_name=instance_name, resources=resources, visible=bool(visible))
        return (OK, Binding(slave, bool(logging_on), bool(visible)))
    except Exception as exc:  # noqa: BLE001
        detail = "" if isinstance(exc, RuntimeError) else "\n" + traceback.format_exc()
        return (ERROR, f"fmi2Instantiate: {exc}{detail}")
    finally:
        while resources in sys.path:      # the binary put it there to import this module
            sys.path.remove(resources)
