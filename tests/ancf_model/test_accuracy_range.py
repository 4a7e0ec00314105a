"""The reach of ``model = "auto"``: an accuracy below what the selection table's configurations meet is
refused with the smallest accuracy that can be promised, and that value is accepted."""
import math
import re

import pytest

from ancf_model import selection


@pytest.mark.parametrize("mechanism", sorted(selection.FMU_DEFAULT_STEP))
def test_the_refusal_names_the_smallest_accepted_accuracy(mechanism):
    if not selection.table_records(mechanism):
        pytest.skip(f"{mechanism} has no rows in the selection table")
    with pytest.raises(ValueError) as exc:
        selection.fmu_selection(mechanism, 1e-5)
    match = re.search(r"choose accuracy >= ([0-9.eE+-]+)$", str(exc.value))
    assert match, str(exc.value)
    reach = float(match.group(1))
    chosen = selection.fmu_selection(mechanism, reach)          # the named value is met ...
    assert chosen.error * chosen.safety <= reach
    below = reach - 10.0 ** (math.floor(math.log10(reach)) - 2)   # one unit less in its third digit
    with pytest.raises(ValueError, match="cannot be met"):      # ... and is the smallest, to its 3 digits
        selection.fmu_selection(mechanism, below)
