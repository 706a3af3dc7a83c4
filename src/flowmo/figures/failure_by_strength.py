"""Supplementary figure: every method's failure against flow strength (the paper has none like it).

The Discussion: "when the ambient flow magnitude exceeds the vehicle's effective control authority, planning
can fail even with accurate prediction". One panel per boat: failure % against flow strength (the flow's
peak speed over the boat's still-water top speed, in the LOS calibration's bins), one line per method
(learned planners solid, LOS references dashed, the planner's ceiling over the true simulator dotted: the
Discussion's "even with accurate prediction"), with 95 % Wilson intervals. Reads
``results/plan/failure_by_strength.csv``.
"""

from __future__ import annotations

import numpy as np

from flowmo.figures.common import BOAT_LABELS, COLORS, LABELS, FigureError, read_csv, save_figure, setup_matplotlib
from flowmo.names import BOATS, DIAGNOSTICS, METHODS, MODELS

COLUMNS = ("method", "boat", "bin", "episodes", "failure_pct", "lo_pct", "hi_pct")


def build(table, pdf, png) -> None:
    rows = read_csv(table, COLUMNS)
    labels = list(dict.fromkeys(r["bin"] for r in sorted(rows, key=lambda r: float(r["bin"].split("-")[0]
                                                                                   .rstrip("+")))))
    methods = [m for m in METHODS + DIAGNOSTICS if any(r["method"] == m for r in rows)]
    if not methods:
        raise FigureError(f"{table}: no method's rows")
    plt = setup_matplotlib()
    fig, axes = plt.subplots(1, 2, figsize=(7.2, 3.2), sharey=True)
    for ax, boat in zip(axes, BOATS):
        for k, m in enumerate(methods):
            got = [r for r in rows if r["method"] == m and r["boat"] == boat]
            if not got:
                continue
            x = np.array([labels.index(r["bin"]) for r in got]) + (k - (len(methods) - 1) / 2) * 0.05
            f = np.array([float(r["failure_pct"]) for r in got])
            err = [f - np.array([float(r["lo_pct"]) for r in got]), np.array([float(r["hi_pct"]) for r in got]) - f]
            ax.errorbar(x, f, yerr=err, fmt="o", ms=2.5, capsize=1.5, linewidth=1, color=COLORS[m],
                        linestyle="-" if m in MODELS else ":" if m in DIAGNOSTICS else "--", label=LABELS[m])
        ax.set_xticks(range(len(labels)), labels, rotation=30)
        ax.set_xlabel("flow strength (peak flow / top speed)")
        ax.set_ylim(-2, 102)
        ax.set_title(BOAT_LABELS[boat])
    axes[0].set_ylabel("failure [%] (95 % Wilson)")
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=4, frameon=False, fontsize=6)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    save_figure(fig, pdf, png)
