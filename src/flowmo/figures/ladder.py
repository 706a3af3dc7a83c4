"""Supplementary figure (the paper has none like it): where a world model loses the planner's success.

One column per boat. Top: success % (95 % Wilson) against the differential error at h = 20 (the planner's
horizon where it is shorter), 1 minus the explained share of the true differences between candidates (0: the
true simulator's), linear up to 0.1 and logarithmic above (the rungs' errors reach many times the true
differences). Bottom: against the ranking error, 1 minus the Spearman correlation of the model's and the true
route costs (over the whole horizon) over the candidates. In both, the planner's ceiling and the ladder's rungs
(black: ``flowmo.plan.ladder``; the line runs through the ceiling and the rungs of each candidate's own error)
and each learned planner over its model (coloured, with the bootstrap interval of its error). Reads
``results/plan/ladder.csv``.
"""

from __future__ import annotations

import numpy as np

from flowmo.figures.common import BOAT_LABELS, COLORS, read_csv, save_figure, setup_matplotlib
from flowmo.figures.ladder_table import label
from flowmo.names import BOATS, MODELS
from flowmo.plan.ladder import LADDER_COLUMNS, mid_horizon

MARKERS = {"pose": "s", "velocity": "D", "flow_hidden": "^"}
CURVE = ("ceiling", "candidate_1", "candidate_2", "candidate_3")
#: Each row's error: (its column of the ladder table, the axis label).
ERRORS = (("explained", "differential error at h = {h} (1 - explained share)"),
          ("rank", "ranking error (1 - rank correlation of the route costs)"))


def _point(r, key):
    """(x, x_lo, x_hi, success, lo, hi) of one entry: the error 1 - ``key`` and its interval."""
    x = 1.0 - float(r[key])
    lo, hi = (1.0 - float(r[f"{key}_hi"]), 1.0 - float(r[f"{key}_lo"])) if r[f"{key}_lo"] else (x, x)
    return (x, lo, hi, *(float(r[k]) for k in ("success_pct", "success_lo", "success_hi")))


def build(ladder, pdf, png) -> None:
    rows = read_csv(ladder, LADDER_COLUMNS)
    h = mid_horizon(rows)
    plt = setup_matplotlib()
    fig, axes = plt.subplots(2, 2, figsize=(7.2, 5.8), sharey=True)
    for col, boat in enumerate(BOATS):
        got = {r["entry"]: r for r in rows if r["boat"] == boat and int(r["h"]) == h}
        for row, (key, xlabel) in enumerate(ERRORS):
            ax = axes[row, col]
            if not got:
                ax.set_visible(False)
                continue
            pts = np.array([_point(got[e], key) for e in CURVE if e in got])
            ax.errorbar(pts[:, 0], pts[:, 3], yerr=[pts[:, 3] - pts[:, 4], pts[:, 5] - pts[:, 3]], color="black",
                        marker="o", ms=3, capsize=1.5, linewidth=1, label="ceiling, own errors")
            for e, marker in MARKERS.items():
                if e in got:
                    x, _, _, s, slo, shi = _point(got[e], key)
                    ax.errorbar([x], [s], yerr=[[s - slo], [shi - s]], color="black", marker=marker, ms=3.5,
                                mfc="white", capsize=1.5, linestyle="none", label=label(e))
            for m in (m for m in MODELS if m in got):
                x, lo, hi, s, slo, shi = _point(got[m], key)
                ax.errorbar([x], [s], xerr=[[max(x - lo, 0)], [max(hi - x, 0)]], yerr=[[s - slo], [shi - s]],
                            color=COLORS[m], marker="o", ms=4, capsize=1.5, linestyle="none", label=label(m))
            if key == "explained":
                ax.set_xscale("symlog", linthresh=0.1)
            ax.set_ylim(-2, 102)
            ax.set_xlabel(xlabel.format(h=h))
            if row == 0:
                ax.set_title(BOAT_LABELS[boat])
        axes[0, 0].set_ylabel("success [%] (95 % Wilson)")
        axes[1, 0].set_ylabel("success [%] (95 % Wilson)")
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=4, frameon=False, fontsize=6)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    save_figure(fig, pdf, png)
