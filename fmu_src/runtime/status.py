"""FMI statuses as the plan's messages carry them, and the error a slave raises on purpose."""

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4


class FmiError(Exception):
    """A deliberate FMI error: the parameters make no model; ``str(exc)`` names the parameter and its range."""
