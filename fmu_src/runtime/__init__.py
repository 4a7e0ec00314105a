"""The runtime of the cms-ancf-fmu FMUs, Python side: the declarations of a slave's variables and the
mapping of its parameter values onto one library model, as a plan for the FMU's C core (fmu_src/c/).

The C core owns the FMU at run time (every value, the phases, logging, FMU states, the native step); this
package runs only in the builder process (a python3 the core starts when the parameters differ from the
start values of the prebuilt plan) and in the build. The slave modules (``fmu_src/<name>_fmu.py``) import
the names below. The build bundles a renamed copy of this package (``ancf_fmu_runtime_<hash>``), of the
library (``ancf_model_<hash>``) and of pythonfmu's Python side (``pythonfmu_<hash>``) in each FMU.

    variables.py     Var and its constructors (the declarations; chosen parameters and calculated ones)
    slave.py         AncfSlaveBase: parameter values -> library model -> plan
    native_model.py  the library's native model of a built System (buffers, inputs, outputs, messages)
    plan_format.py   the plan the core reads, written here
    records.py       the binary container of the plan, the model table and the request; the digest
    builder.py       the builder process (what the core starts)
    status.py        statuses; FmiError
    build_data.py    what a slave declares for the build (cross-check files, SSP systems)
"""
from .build_data import CrossCheck, SspSystem
from .slave import AncfSlaveBase
from .status import FmiError
from .variables import (POSITIVE, Var, array_output, calculated, chosen, int_param, integrator_variables,
                        real_input, real_output, real_param, str_param, structural_param)

__all__ = ["AncfSlaveBase", "CrossCheck", "FmiError", "POSITIVE", "SspSystem", "Var", "calculated", "chosen",
           "int_param", "integrator_variables", "real_input", "real_output", "real_param", "str_param",
           "array_output", "structural_param"]
