"""Supplementary figure (the paper has none like it): where a world model loses the planner's success.

One panel per boat: success % (95 % Wilson) against the differential error at h = 20 (the planner's horizon
where it is shorter), 1 minus the explained share of the true differences between candidates (0: the true
simulator's), of the planner's ceiling and the ladder's rungs (black: ``flowmo.plan.ladder``; the curve runs
through the ceiling and the rungs of each candidate's own error) and of each learned planner over its model
(coloured, with the bootstrap interval of its error). The x axis is linear up to 0.1 and logarithmic above
(the rungs' errors reach many times the true differences). Reads ``results/plan/ladder.csv``.
"""

from __future__ import annotations

import numpy as np

from flowmo.figures.common import BOAT_LABELS, COLORS, read_csv, save_figure, setup_matplotlib
from flowmo.figures.ladder_table import label
from flowmo.names import BOATS, LADDER_RUNGS, MODELS
from flowmo.plan.ladder import LADDER_COLUMNS, mid_horizon

MARKERS = {"pose": "s", "velocity": "D", "flow_hidden": "^"}


def build(ladder, pdf, png) -> None:
    rows = read_csv(ladder, LADDER_COLUMNS)
    h = mid_horizon(rows)
    plt = setup_matplotlib()
    fig, axes = plt.subplots(1, 2, figsize=(7.2, 3.2), sharey=True)
    for ax, boat in zip(axes, BOATS):
        got = {r["entry"]: r for r in rows if r["boat"] == boat and int(r["h"]) == h}
        if not got:
            continue

        def point(r):
            x = 1.0 - float(r["explained"])
            lo, hi = (1.0 - float(r["explained_hi"]), 1.0 - float(r["explained_lo"])) if r["explained_lo"] else (x, x)
            s, slo, shi = (float(r[k]) for k in ("success_pct", "success_lo", "success_hi"))
            return x, lo, hi, s, slo, shi

        curve = [e for e in ("ceiling", "candidate_1", "candidate_2", "candidate_3") if e in got]
        pts = np.array([point(got[e]) for e in curve])
        ax.errorbar(pts[:, 0], pts[:, 3], yerr=[pts[:, 3] - pts[:, 4], pts[:, 5] - pts[:, 3]],
                    color="black", marker="o", ms=3, capsize=1.5, linewidth=1, label="ceiling, own errors")
        for e in LADDER_RUNGS:
            if e in got and e in MARKERS:
                x, lo, hi, s, slo, shi = point(got[e])
                ax.errorbar([x], [s], yerr=[[s - slo], [shi - s]], color="black", marker=MARKERS[e],
                            ms=3.5, mfc="white", capsize=1.5, linestyle="none", label=label(e))
        for m in MODELS:
            if m not in got:
                continue
            x, lo, hi, s, slo, shi = point(got[m])
            ax.errorbar([x], [s], xerr=[[max(x - lo, 0)], [max(hi - x, 0)]], yerr=[[s - slo], [shi - s]],
                        color=COLORS[m], marker="o", ms=4, capsize=1.5, linestyle="none", label=label(m))
        ax.set_xscale("symlog", linthresh=0.1)
        ax.set_ylim(-2, 102)
        ax.set_xlabel(f"differential error at h = {h} (1 - explained share)")
        ax.set_title(BOAT_LABELS[boat])
    axes[0].set_ylabel("success [%] (95 % Wilson)")
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=4, frameon=False, fontsize=6)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    save_figure(fig, pdf, png)
