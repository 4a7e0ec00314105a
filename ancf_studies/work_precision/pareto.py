"""Pareto fronts and the cheapest configuration that meets an error level."""
import math


def _ok(row):
    return row["status"] == "ok" and math.isfinite(row["error"]) and math.isfinite(row["cpu_time"])


def pareto_front(rows):
    """The rows no other row beats in both CPU time and error (ok rows only), sorted by CPU time: a row is
    on the front if every faster row has a larger error."""
    front, best = [], math.inf
    for row in sorted((r for r in rows if _ok(r)), key=lambda r: (r["cpu_time"], r["error"])):
        if row["error"] < best:
            front.append(row)
            best = row["error"]
    return front


def cheapest(rows, level):
    """The ok row with the least CPU time whose error is <= ``level`` (None if none reaches it)."""
    ok = [r for r in rows if _ok(r) and r["error"] <= level]
    return min(ok, key=lambda r: r["cpu_time"]) if ok else None
