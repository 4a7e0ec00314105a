"""The FMUs' selection table (ancf_model/selection_table.py) is what the studies' table writer makes of the
measured rows (docs/selection/*.csv): not stale."""
import numpy as np
import pytest

from ancf_model import selection as S
from ancf_studies import selection_gen as G


def test_the_table_is_the_csvs():
    """selection_table.py is what `python -m ancf_studies selection table` writes from the CSVs (not stale)."""
    from ancf_model import selection_table
    for mech, src in selection_table.SOURCES.items():
        rows = S.read_records(str(G.ROOT) + "/" + src)
        keep = {S._norm_conditions([c])[0] for c in G.TABLE_CONDITIONS}
        expected = {(r["model"], r["formulation"], r["elements"], r["modes"], r["crank_elements"], r["h_max"], r["output"],
                     S._condition(r), r["case"]): r["error"] for r in rows
                    if r["output"] in G.outputs(mech) and S._condition(r) in keep}
        got = {(r["model"], r["formulation"], r["elements"], r["modes"], r["crank_elements"], r["h_max"], r["output"],
                S._condition(r), r["case"]): r["error"] for r in S.table_records(mech)}
        assert set(got) == set(expected), mech
        for k, e in expected.items():
            assert got[k] == pytest.approx(e, rel=1e-3) or (not np.isfinite(e) and not np.isfinite(got[k])), k
