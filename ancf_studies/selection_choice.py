"""The choice on the load family's data: the learned margin, the configuration per accuracy, how it does on
the held-out loads against the oracle, and the FMUs' table.

The data are ``selection_family``'s rows (docs/selection/family/<mechanism>.csv) that the FMU runs as
measured (``in_fmu_table``: SpinUp's steps up to its DefaultExperiment step). Per configuration:
its error on each load (the largest over the accuracy outputs), its cost (the median CPU time of its runs
on the training loads) and its training error E (the largest over the training loads).

**The margin** at an accuracy level L is learned by leaving one training load out at a time: for every
configuration c whose training error lies in the band [L/10, L] (those the choice at L is made among; where
fewer than 3 lie there, [L/30, 3 L], then all configurations) and every training load l, the ratio of c's error on l to its largest error on the other training loads. The
margin m(L) is the 95 % quantile of those ratios (at least 1, and at least the margin of every looser level):
how much worse a load outside the data was than everything the data had, over the configurations that
matter at L. The choice at L is the cheapest
configuration with E * m(L) <= L. The held-out loads are used for nothing but the check.

**The oracle** of a held-out load at L is the cheapest configuration whose error on that load is <= L.

    python -m ancf_studies selection family-table     # ancf_model/selection_table.py, docs/selection/family.md
"""
from __future__ import annotations

import math
import os
import statistics

import numpy as np
from collections import defaultdict
from typing import Dict, List, Optional, Tuple

from ancf_model.selection import _round_up, accuracy_margin, model_letter, promise, read_records
from .load_family import HELD_OUT, NOMINAL, TRAINING
from .provenance import commit
from .selection_family import ACCURACY_OUTPUTS, FAMILY_DIR, in_fmu_table
from .selection_gen import ROOT, TABLE_MODULE, write_table_module

LEVELS = (0.1, 0.03, 0.01, 0.003, 0.001)
#: the quantile of the leave-one-load-out ratios that is the margin
MARGIN_QUANTILE = 0.95
#: the held-out target: every held-out case within this factor of the accuracy
PASS_FACTOR = 1.1
MECHANISMS = ("slider-crank", "spin-up-simo", "spin-up-wu")
_CONFIG = ("model", "formulation", "elements", "modes", "crank_elements", "method", "h_max", "rho_inf", "tol",
           "newton_tol")


def family_csv(name, directory=FAMILY_DIR):
    return os.path.join(directory, f"{name}.csv")


class Data:
    """One mechanism's family rows, per configuration (a tuple of ``_CONFIG``)."""

    def __init__(self, name, rows):
        self.name, self.rows = name, rows
        self.errors: Dict[tuple, Dict[str, float]] = defaultdict(dict)
        self.split: Dict[str, str] = {}
        self.shape: Dict[str, str] = {}
        cpu: Dict[tuple, List[float]] = defaultdict(list)
        for r in rows:
            key = tuple(r.get(k) for k in _CONFIG)
            ok = (r.get("status") or "ok") == "ok" and math.isfinite(r["error"])
            e = r["error"] if ok else math.inf
            load = r["case"]
            self.errors[key][load] = max(self.errors[key].get(load, 0.0), e)
            self.split[load] = r["split"]
            self.shape[load] = r.get("shape", "")
            if r["split"] == TRAINING and r["output"] == ACCURACY_OUTPUTS[name][0] and math.isfinite(r["cpu_time"]):
                cpu[key].append(r["cpu_time"])
        self.training = sorted(k for k, s in self.split.items() if s == TRAINING)
        self.held_out = sorted(k for k, s in self.split.items() if s == HELD_OUT)
        self.cost = {k: statistics.median(v) if v else math.inf for k, v in cpu.items()}
        self.train_error = {k: max(e.get(l, math.inf) for l in self.training) for k, e in self.errors.items()}

    def margin(self, level) -> float:
        """m(level): the ``MARGIN_QUANTILE`` quantile of the leave-one-load-out ratios over the configurations
        whose training error lies in [level / 10, level] (at least 1); where fewer than 3 lie there, in
        [level / 30, 3 level], and where fewer than 3 lie there too, over all configurations."""
        for low, high in ((level / 10, level), (level / 30, 3 * level), (0.0, math.inf)):
            band = [k for k, e in self.train_error.items() if low <= e <= high and math.isfinite(e)]
            if len(band) >= 3:
                break
        ratios = []
        for k in band:
            e = self.errors[k]
            for load in self.training:
                rest = max(e[o] for o in self.training if o != load)
                if rest > 0 and math.isfinite(e[load]):
                    ratios.append(e[load] / rest)
        return max(1.0, float(np.quantile(ratios, MARGIN_QUANTILE))) if ratios else 1.0

    def margins(self) -> Tuple[Tuple[float, float], ...]:
        """(level, margin) ascending; each no smaller than any looser level's, so that a looser accuracy
        never demands a more accurate configuration."""
        out, running = [], 1.0
        for level in sorted(LEVELS, reverse=True):
            running = max(running, self.margin(level))
            out.append((level, round(running, 4)))
        return tuple(sorted(out))

    def choose(self, accuracy, table=None) -> Optional[tuple]:
        table = self.margins() if table is None else table
        m = accuracy_margin(self.name, accuracy, table)
        ok = [k for k, e in self.train_error.items() if e * m <= accuracy]
        return min(ok, key=lambda k: (self.cost[k], self.train_error[k])) if ok else None

    def oracle(self, load, accuracy) -> Optional[tuple]:
        ok = [k for k, e in self.errors.items() if e.get(load, math.inf) <= accuracy]
        return min(ok, key=lambda k: self.cost[k]) if ok else None

    def reach(self, table=None) -> float:
        table = self.margins() if table is None else table
        return _round_up(min(promise(e, table) for e in self.train_error.values()))

    def evaluate(self, accuracy, table=None) -> dict:
        """The choice at ``accuracy`` and how it does on the held-out loads."""
        table = self.margins() if table is None else table
        chosen = self.choose(accuracy, table)
        out = dict(accuracy=accuracy, margin=accuracy_margin(self.name, accuracy, table), chosen=chosen)
        if chosen is None:
            return out
        held = {l: self.errors[chosen].get(l, math.inf) for l in self.held_out}
        ratios = []
        for load in self.held_out:
            o = self.oracle(load, accuracy)
            ratios.append(self.cost[chosen] / self.cost[o] if o is not None else math.nan)
        finite = [r for r in ratios if math.isfinite(r)]
        out.update(train_error=self.train_error[chosen], cost=self.cost[chosen], held=held,
                   passed=sum(e <= PASS_FACTOR * accuracy for e in held.values()), cases=len(held),
                   worst=max(held.values()) if held else math.nan,
                   oracle_max=max(finite) if finite else math.nan,
                   oracle_median=statistics.median(finite) if finite else math.nan,
                   no_oracle=sum(not math.isfinite(r) for r in ratios))
        return out


def load(name, directory=FAMILY_DIR) -> Data:
    """The rows the choice is made on: those the FMU runs as measured (``in_fmu_table``)."""
    return Data(name, [r for r in read_records(family_csv(name, directory)) if in_fmu_table(name, r)])


def describe(key) -> str:
    model, formulation, elements, modes, crank, method, h, *_ = key
    crank = f", crank {crank} el" if crank is not None else ""
    return f"{model} ({formulation}) {elements} el {modes} modes{crank}, h {h:g} s"


# ------------------------------------------------------------------ the FMUs' table
def write_table(mechanisms=MECHANISMS, directory=FAMILY_DIR, path=TABLE_MODULE):
    """``selection_table.py``: per configuration its errors on the training loads (never the held-out ones)
    under the FMU's condition, its cost, the learned margins per accuracy level and the nominal load's case
    (``NOMINAL_CASES``: the error estimate's calibration run)."""
    from ancf_model.selection import _condition, TABLE_CONFIG
    table, keys_of, used, margins_of = {}, {}, {}, {}
    for name in mechanisms:
        data = load(name, directory)
        rows = [r for r in data.rows if r["split"] == TRAINING]
        keys = sorted({(r["output"],) + _condition(r) + (r["case"],) for r in rows},
                      key=lambda k: (ACCURACY_OUTPUTS[name].index(k[0]), k[3]))
        index = {k: i for i, k in enumerate(keys)}
        entries: Dict[tuple, list] = {}
        for r in rows:
            key = tuple(r.get(k) for k in _CONFIG)
            errs = entries.setdefault(key, [None] * len(keys))
            ok = (r.get("status") or "ok") == "ok" and math.isfinite(r["error"])
            errs[index[(r["output"],) + _condition(r) + (r["case"],)]] = float(f"{r['error']:.4g}") if ok else -1.0
        table[name] = [tuple(key) + (float(f"{data.cost[key]:.4g}"),) + tuple(errs) for key, errs in entries.items()]
        assert TABLE_CONFIG[-1] == "cpu_time" and len(TABLE_CONFIG) == len(_CONFIG) + 1
        keys_of[name], margins_of[name] = keys, data.margins()
        used[name] = os.path.relpath(family_csv(name, directory), ROOT)
    write_table_module(path, ["Generated by ``python -m ancf_studies selection family-table`` from the load family's "
                              "rows; do not", "edit.", "", f"Written at commit {commit()}.", "",
                              "The measured configurations ``select_model`` and the FMUs' ``model = \"auto\"`` choose "
                              "from (their", "errors on the training loads only) and the margins learned per accuracy "
                              "level:"], used, keys_of, table, MARGINS=margins_of,
                       NOMINAL_CASES={name: NOMINAL[name] for name in mechanisms})
    return used
