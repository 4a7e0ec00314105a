"""The runtime of the cms-ancf-fmu FMUs: the FMI variables of a slave mapped onto one library ``Simulation``,
and the binding that our FMI 2.0 binary (fmu_src/c/) calls.

The slave modules (``fmu_src/<name>_fmu.py``) import the names below and declare their variables, the
mechanism function that builds their ``System`` and their build data. The build bundles a renamed copy of
this package (``ancf_fmu_runtime_<hash>``), of the library (``ancf_model_<hash>``) and of pythonfmu's
Python side (``pythonfmu_<hash>``) in each FMU; the hash is over the bundled source, so FMUs built from the
same source share their modules and FMUs from different sources never collide in one process.

    variables.py      Var and its constructors (the declarations)
    slave.py          AncfSlaveBase (a pythonfmu Fmi2Slave): parameters, inputs and outputs of one mechanism
    binding.py        Binding: one per FMU instance, the object the binary calls; the FMI rules that do not
                      depend on the mechanism (which variable may be set when, value references, the status
                      of every call, the log filter) for any pythonfmu slave
    bootstrap.py      what the binary calls first: reads resources/fmu_python.cfg, finds the site
                      directories, imports the slave class and returns a Binding (``_fmi2_instantiate``)
    state_format.py   what fmi2GetFMUstate hands out, and its bytes
    status.py         FMI statuses and phases as the binary reads them; FmiError
    build_data.py     what a slave declares for the build (cross-check files, SSP systems)
    pythonfmu_compat.py  what pythonfmu 0.7's own binary (the build's fallback) needs

Errors: the binding never lets an ``Exception`` through: ``FmiError`` becomes fmi2Error (the call did
nothing), any other exception fmi2Error with the traceback logged and the instance in the error state. Only
a ``BaseException`` (or a broken interpreter) reaches the binary, which reports fmi2Fatal. Errors and
warnings always reach the host's logger; messages with status OK (debug information) only when logging is
on (``loggingOn`` / ``fmi2SetDebugLogging``).

With pythonfmu's own binary (the build's fallback when no C compiler is found) only ``AncfSlaveBase`` is
used, and pythonfmu 0.7's rules apply (an exception is fmi2Fatal).
"""
from .build_data import CrossCheck, SspSystem
from .slave import AncfSlaveBase
from .status import FmiError
from .variables import (POSITIVE, Var, int_param, integrator_variables, real_input, real_output, real_param,
                        str_param)

__all__ = ["AncfSlaveBase", "CrossCheck", "FmiError", "POSITIVE", "SspSystem", "Var", "int_param",
           "integrator_variables", "real_input", "real_output", "real_param", "str_param"]
