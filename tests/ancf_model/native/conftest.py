"""The C entries compiled once per session (``native.cfuncs``: tens of seconds)."""
import pytest


@pytest.fixture(scope="session")
def cfuncs():
    from ancf_model.native.cfuncs import compile_cfuncs
    return compile_cfuncs()
