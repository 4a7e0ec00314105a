"""The FMU tests: fmu_support (in tests/) on sys.path, and the FMUs and the C host built once per session."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import pytest  # noqa: E402

from fmu_support import built_fmus, c_compiler, compile_c_host  # noqa: E402


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return built_fmus(tmp_path_factory)


@pytest.fixture(scope="session")
def light_fmus(tmp_path_factory):
    """The light flavour (``--runtime host``): its builder is the python3 of ANCF_FMU_PYTHON or PATH."""
    return built_fmus(tmp_path_factory, runtime="host")


@pytest.fixture(scope="session")
def c_host(tmp_path_factory):
    if c_compiler() is None:
        pytest.skip("no C compiler (cc, gcc, clang) on PATH")
    return compile_c_host(tmp_path_factory.mktemp("c_host"))
