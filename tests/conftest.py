"""The checkout on sys.path (the studies, ``ancf_studies``, run from it; the FMU tests import build_fmu), and
the test helpers' directories too (``fmu_support``, the FMU tests' helpers, here or in tests/fmu/,
``cli_support`` and ``finite_differences``): the tests are collected with ``--import-mode=importlib``, which
adds no test directory to sys.path, and the helpers are imported by name from every test directory."""
import os
import sys

TESTS = os.path.dirname(os.path.abspath(__file__))
for path in (os.path.join(TESTS, "fmu"), TESTS, os.path.dirname(TESTS)):
    if os.path.isdir(path) and path not in sys.path:
        sys.path.insert(0, path)
