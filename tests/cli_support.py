"""A command line of the project run in a subprocess from the checkout (``python -m ancf_model ...`` or
``python -m ancf_studies ...``), as a user runs it."""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cli(module, *args, cwd=None, timeout=120):
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""), MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, env=env,
                          cwd=cwd or ROOT, timeout=timeout)


def assert_one_line_error(p, expect, tmp_path):
    """Bad input: exit code 2, one line on stderr naming every word of ``expect``, no traceback, no CSV written
    into ``tmp_path``."""
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, p.stderr
    for word in expect:
        assert word in lines[0]
    assert not list(tmp_path.glob("**/*.csv"))
