"""The reach of ``model = "auto"``: every accuracy from 0.1 down to the smallest the table can promise is
accepted, met on the training loads with the learned margin, and no looser accuracy costs more; an accuracy
below the reach is refused with the smallest accuracy that can be promised, and that value is accepted."""
import math
import re

import numpy as np
import pytest

from ancf_model import selection


def _reach(mechanism):
    with pytest.raises(ValueError) as exc:
        selection.fmu_selection(mechanism, 1e-5)
    match = re.search(r"choose accuracy >= ([0-9.eE+-]+)$", str(exc.value))
    assert match, str(exc.value)
    return float(match.group(1))


@pytest.mark.parametrize("mechanism", sorted(selection.FMU_DEFAULT_STEP))
def test_the_refusal_names_the_smallest_accepted_accuracy(mechanism):
    if not selection.table_records(mechanism):
        pytest.skip(f"{mechanism} has no rows in the selection table")
    reach = _reach(mechanism)
    chosen = selection.fmu_selection(mechanism, reach)          # the named value is met ...
    assert chosen.error * chosen.safety <= reach
    below = reach - 10.0 ** (math.floor(math.log10(reach)) - 2)   # one unit less in its third digit
    with pytest.raises(ValueError, match="cannot be met"):      # ... and is the smallest, to its 3 digits
        selection.fmu_selection(mechanism, below)


@pytest.mark.parametrize("mechanism", sorted(selection.FMU_DEFAULT_STEP))
def test_every_accuracy_down_to_the_reach_is_met_and_looser_never_costs_more(mechanism):
    if not selection.table_records(mechanism):
        pytest.skip(f"{mechanism} has no rows in the selection table")
    accuracies = np.geomspace(0.1, _reach(mechanism), 13)
    costs = []
    for a in accuracies:
        sel = selection.fmu_selection(mechanism, float(a))
        assert sel.outputs == selection.accuracy_outputs(mechanism)
        assert sel.error * sel.safety <= a * (1 + 1e-12) and sel.safety >= 1
        costs.append(sel.cpu_time)
    assert all(c0 <= c1 for c0, c1 in zip(costs, costs[1:])), list(zip(accuracies, costs))
