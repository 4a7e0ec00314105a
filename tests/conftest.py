"""The checkout on sys.path (the studies, ``ancf_studies``, run from it; the FMU tests import build_fmu), and
this directory too (``fmu_support``, the FMU tests' helpers, is imported by name from every test directory:
the tests are collected with ``--import-mode=importlib``, which adds no test directory to sys.path)."""
import os
import sys

TESTS = os.path.dirname(os.path.abspath(__file__))
for path in (TESTS, os.path.dirname(TESTS)):
    if path not in sys.path:
        sys.path.insert(0, path)
