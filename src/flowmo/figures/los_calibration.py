"""Supplementary figure: the LOS references against the paper's LOS block (the paper has none like it).

Left: success of the eight LOS entries (four controllers x two boats) as reproduced, with 95 % Wilson
intervals, beside the paper's value.  Right: the twin's success against flow strength (the flow's peak
speed over the boat's still-water top speed), one line per controller, with its intervals.  Reads the
calibration CSV (``results/plan/los_calibration.csv`` from the grid's LOS cells, or the one
``flowmo calibrate-los`` writes).
"""

from __future__ import annotations

import numpy as np

from flowmo.figures.common import BOAT_LABELS, LABELS, FigureError, read_csv, save_figure, setup_matplotlib
from flowmo.names import BOATS, LOS_METHODS

COLUMNS = ("boat", "method", "group", "value", "episodes", "success_pct", "lo_pct", "hi_pct", "paper_success_pct")


def build(calibration, pdf, png) -> None:
    rows = read_csv(calibration, COLUMNS)
    block = {(r["boat"], r["method"]): r for r in rows if r["group"] == "all"}
    if not block:
        raise FigureError(f"{calibration}: no whole-block rows (group 'all')")
    plt = setup_matplotlib()
    fig, (left, right) = plt.subplots(1, 2, figsize=(7.2, 2.8), gridspec_kw={"width_ratios": [1.1, 1]})

    entries = [(b, m) for b in BOATS for m in LOS_METHODS if (b, m) in block]
    y = np.arange(len(entries))[::-1]
    ours = np.array([float(block[e]["success_pct"]) for e in entries])
    lo = np.array([float(block[e]["lo_pct"]) for e in entries])
    hi = np.array([float(block[e]["hi_pct"]) for e in entries])
    paper = np.array([float(block[e]["paper_success_pct"]) for e in entries])
    left.errorbar(ours, y, xerr=[ours - lo, hi - ours], fmt="o", color="tab:blue", ms=4, capsize=2,
                  label="reproduced (95 % Wilson)")
    left.scatter(paper, y, marker="x", color="tab:red", s=25, zorder=3, label="paper")
    left.set_yticks(y, [f"{BOAT_LABELS[b]}: {LABELS[m]}" for b, m in entries])
    left.set_xlabel("success [%]")
    left.set_xlim(0, 102)
    n = {int(block[e]["episodes"]) for e in entries}
    left.set_title(f"LOS block of Table 1 ({'/'.join(map(str, sorted(n)))} episodes per entry)")
    left.legend(loc="lower left", frameon=False)

    bins = [r for r in rows if r["group"] == "strength" and r["boat"] == "twin"]
    labels = list(dict.fromkeys(r["value"] for r in bins))
    for k, m in enumerate(LOS_METHODS):
        got = {r["value"]: r for r in bins if r["method"] == m}
        if not got:
            continue
        x = np.array([labels.index(v) for v in got]) + (k - 1.5) * 0.08
        s = np.array([float(r["success_pct"]) for r in got.values()])
        err = [s - np.array([float(r["lo_pct"]) for r in got.values()]),
               np.array([float(r["hi_pct"]) for r in got.values()]) - s]
        right.errorbar(x, s, yerr=err, fmt="-o", ms=3, capsize=2, linewidth=1, label=LABELS[m])
    right.set_xticks(range(len(labels)), labels, rotation=30)
    right.set_xlabel("flow strength (peak flow / top speed)")
    right.set_ylabel("success [%]")
    right.set_ylim(0, 102)
    right.set_title(f"{BOAT_LABELS['twin']}: success against flow strength")
    right.legend(loc="lower left", frameon=False)
    fig.tight_layout()
    save_figure(fig, pdf, png)
