"""FMI statuses and instance phases as the C binary reads them, and the error a slave raises on purpose."""

#: FMI statuses as the binary expects them; ERROR_STATE is fmi2Error with the instance now in the error state
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
ERROR_STATE = 13

#: FMI phases, with the bit the binary uses for each (fmu_src/c/core.h: S_INSTANTIATED ... S_ERROR)
PHASE_BITS = {"instantiated": 1, "initialization": 2, "step": 4, "terminated": 16, "error": 32}


class FmiError(Exception):
    """A deliberate FMI error: the call is rejected with fmi2Error and ``str(exc)`` is logged."""
