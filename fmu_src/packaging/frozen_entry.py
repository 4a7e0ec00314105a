"""The builder process of a self-contained FMU, as frozen by freeze.py (resources/builder/ancf_builder/).

    ancf_builder <resources> <runtime builder module> <slave module> <slave class> <host pid>

It runs the FMU's own bundled sources in resources/ (the same ones a python3 runs in the light flavour)
on the frozen Python and numpy: nothing of the machine's Python is on sys.path, and no bytecode is
written. The C core starts it (fmu_src/c/builder.c) and talks to it as to the light flavour's python3.
"""
import importlib
import sys

sys.dont_write_bytecode = True
_APP = getattr(sys, "_MEIPASS", None)
if _APP:                                    # only the frozen app's own modules (no PYTHONPATH, no site)
    sys.path[:] = [p for p in sys.path if p.startswith(_APP)]
sys.path.insert(0, sys.argv[1])
importlib.import_module(sys.argv[2]).main(sys.argv[1:])
