"""resources/fmu_python.cfg: the Python that built the FMU (its libpython, version, home and the
site-packages that hold numpy and scipy), read by the binary and the runtime's bootstrap."""
from __future__ import annotations

import importlib
import sys
import sysconfig
import warnings
from pathlib import Path
from typing import Dict, List

from fmu_src.runtime.bootstrap import CONFIG_FILE, ENV_SITE

from .sources import Staged

#: the variable that names another libpython (read by the binary, fmu_src/c/python_link.h)
ENV_PYTHON = "ANCF_FMU_PYTHON"

__all__ = ["CONFIG_FILE", "ENV_PYTHON", "ENV_SITE", "config_text", "python_record"]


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
