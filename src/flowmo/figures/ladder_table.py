"""Supplementary table (the paper has none like it): the planner's ladder and each learned planner on it.

Per boat: the planner's ceiling (the shared planner over the true simulator), each rung of the ladder (that
planner with its simulator degraded one way: ``flowmo.plan.ladder``) and each learned planner over its world
model, with the success % (95 % Wilson interval and counts), the differential response at h = 20 (the
planner's horizon where it is shorter): gain and explained share, and the rank correlation of its route
costs (over the whole horizon) with the true simulator's, with 95 % bootstrap intervals over episodes. Reads
``results/plan/ladder.csv``.
"""

from __future__ import annotations

from flowmo.figures.common import read_csv, write_table
from flowmo.names import BOAT_LABELS, BOATS, LABELS, LADDER_LABELS
from flowmo.plan.ladder import LADDER_COLUMNS, mid_horizon


def label(entry: str) -> str:
    """The table's and figure's name of a ladder entry: a rung, the ceiling or a learned model."""
    return LADDER_LABELS.get(entry) or LABELS[entry]


def _interval(r, key) -> str:
    if not r[f"{key}_lo"]:
        return r[key]
    return f"{float(r[key]):.2f} [{float(r[f'{key}_lo']):.2f}, {float(r[f'{key}_hi']):.2f}]"


def build(ladder, tex, csv, md) -> None:
    rows = read_csv(ladder, LADDER_COLUMNS)
    h = mid_horizon(rows)
    header = ["Boat", "Planner's model", "Error", "Success % [95 %] (k/n)", f"Gain @{h}", f"Explained @{h}",
              "Rank corr. (route cost)"]
    out = []
    for boat in BOATS:
        got = [r for r in rows if r["boat"] == boat and int(r["h"]) == h]
        if not got:
            continue
        if out:
            out.append(None)
        for r in got:
            success = (f"{float(r['success_pct']):.1f} [{float(r['success_lo']):.1f}, {float(r['success_hi']):.1f}] "
                       f"({r['successes']}/{r['episodes']})")
            out.append([BOAT_LABELS[boat], label(r["entry"]), r["error"], success, _interval(r, "gain"),
                        _interval(r, "explained"), _interval(r, "rank")])
    write_table({"tex": tex, "csv": csv, "md": md}, header, out)
