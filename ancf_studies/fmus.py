"""Our FMUs, built by the repository's build script in a subprocess (the studies never import it):

    python build_fmu.py --dest DIR [--fmu NAME ...] --no-cross-check

``build_fmus(dest, names)`` runs it (every FMU and the SSP without ``names``); ``c_compiler()`` tells whether
our FMI binary can be built here.
"""
import os
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BUILD_SCRIPT = REPO / "build_fmu.py"


class FmuUnavailable(RuntimeError):
    """The FMUs cannot be built here (no build script, no C compiler, a build error)."""


def c_compiler():
    """The C compiler our FMI binary needs (cc, gcc or clang on PATH), or None."""
    return next((c for c in ("cc", "gcc", "clang") if shutil.which(c)), None)


def build_command(dest, names=()):
    """The build script's command line that builds the FMUs ``names`` (all: none given) into ``dest``."""
    cmd = [sys.executable, str(BUILD_SCRIPT), "--dest", str(dest), "--no-cross-check"]
    for name in names:
        cmd += ["--fmu", name]
    return cmd


def require_repository():
    """FmuUnavailable unless the build script and the FMU sources are there (a checkout)."""
    if not BUILD_SCRIPT.is_file() or not (REPO / "fmu_src").is_dir():
        raise FmuUnavailable(f"build_fmu.py and fmu_src/ not found next to the package ({REPO}): "
                             "the FMUs need the repository")


def build_fmus(dest, names=()):
    """Build the FMUs ``names`` (all, and the SSP, without) into ``dest``; FmuUnavailable with the build's
    last line of output when it fails."""
    require_repository()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])))
    proc = subprocess.run(build_command(dest, names), capture_output=True, text=True, cwd=str(REPO), env=env)
    if proc.returncode != 0:
        detail = (proc.stderr or proc.stdout).strip().splitlines()
        raise FmuUnavailable(f"building the FMUs failed: {detail[-1] if detail else proc.returncode}")
    return {name: Path(dest) / f"{name}.fmu" for name in names}
