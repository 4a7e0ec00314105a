"""The FMI 3.0 FMU tests: fmu_support and fmi3_support on sys.path; the FMUs (FMI 2.0 and 3.0, one build
shared with tests/fmu in a session) and the FMI 3.0 C host built once per session."""
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

import pytest  # noqa: E402

from fmi3_support import FMI3, compile_fmi3_host, fmi3_paths  # noqa: E402
import fmu_support  # noqa: E402
from fmu_support import c_compiler  # noqa: E402


@pytest.fixture(scope="session")
def fmus3(tmp_path_factory):
    """({name: FMI 2.0 .fmu}, {name: FMI 3.0 .fmu}) of SliderCrank and SpinUp: tests/fmu's build when it ran in
    this session (it writes the FMI 3.0 FMUs too), else a build of these two alone (no cross-check files)."""
    if "auto" in fmu_support._BUILT:
        dest, paths = fmu_support._BUILT["auto"]
    else:
        try:
            fmu_support.link_command()
        except RuntimeError as exc:
            pytest.skip(f"the FMU binary cannot be built: {exc}")
        dest = tmp_path_factory.mktemp("fmus3")
        paths = fmu_support.build(FMI3, dest=dest, cross_check=False, ssp=False, verbose=False)
    return {name: paths[name] for name in FMI3}, fmi3_paths(dest)


@pytest.fixture(scope="session")
def fmi3_host(tmp_path_factory):
    if c_compiler() is None:
        pytest.skip("no C compiler (cc, gcc, clang, zig) for the C host")
    return compile_fmi3_host(tmp_path_factory.mktemp("fmi3_host"))
