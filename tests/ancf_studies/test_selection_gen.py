"""The FMUs' selection table (ancf_model/selection_table.py) is what the studies' table writer makes of the
load family's rows (docs/selection/family/*.csv): not stale, without any held-out load, and without a
SpinUp step longer than the FMU's DefaultExperiment step (its FMU would run it at that step)."""
import numpy as np
import pytest

from ancf_model import selection as S
from ancf_model.mechanisms import RECORDS
from ancf_studies import selection_choice as C
from ancf_studies import selection_gen as G
from ancf_studies.selection_family import in_fmu_table
from ancf_studies.load_family import HELD_OUT, TRAINING, family


def _key(r):
    return (r["model"], r["formulation"], r["elements"], r["modes"], r["crank_elements"], r["h_max"], r["output"],
            S._condition(r), r["case"])


def test_the_table_is_the_training_rows_of_the_family():
    from ancf_model import selection_table
    for mech, src in selection_table.SOURCES.items():
        rows = S.read_records(str(G.ROOT) + "/" + src)
        expected = {_key(r): r["error"] for r in rows if r["split"] == TRAINING and in_fmu_table(mech, r)}
        got = {_key(r): r["error"] for r in S.table_records(mech)}
        assert set(got) == set(expected), mech
        for k, e in expected.items():
            assert got[k] == pytest.approx(e, rel=1e-3) or (not np.isfinite(e) and not np.isfinite(got[k])), k
        held_out = {ld.label for ld in family(mech) if ld.split == HELD_OUT}
        assert held_out and not held_out & {r["case"] for r in S.table_records(mech)}, mech
        assert selection_table.MARGINS[mech] == C.load(mech).margins(), mech
        if mech.startswith("spin-up"):
            longest = max(r["h_max"] for r in S.table_records(mech))
            assert longest <= RECORDS[mech].fmu.step < max(r["h_max"] for r in rows), mech


def test_the_family_splits_by_shape():
    """No held-out load has a training load's shape (the split is not one of seeds or amplitudes)."""
    for mech in ("slider-crank",):
        shapes = {s: {ld.shape for ld in family(mech) if ld.split == s} for s in (TRAINING, HELD_OUT)}
        assert shapes[HELD_OUT] and not shapes[HELD_OUT] & shapes[TRAINING]
        amplitudes = [ld.amplitude for ld in family(mech)]
        assert min(amplitudes) == pytest.approx(0.2) and max(amplitudes) == pytest.approx(3.0)
