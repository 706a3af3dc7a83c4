"""Figure "Planning sensitivity to ambient flow family" (paper: fig:failure_by_flow).

Two annotated heatmaps (twin, triangle): rows are the methods, learned planners above a divider and LOS
references below; columns the flow families; cells the failure % over the four tasks, read from the
summary's per-family rows (``results/plan/summary.csv``).
"""

from __future__ import annotations

import numpy as np

from flowmo.figures.common import (
    BOAT_LABELS,
    FLOW_LABELS,
    LABELS,
    LOS_METHODS,
    METHODS,
    MODELS,
    FigureError,
    read_csv,
    save_figure,
    setup_matplotlib,
)
from flowmo.names import BOATS, FLOW_FAMILIES


def failure_matrix(summary_csv):
    """(methods, families, {boat: (M, F) failure % array, NaN where absent}) from the summary."""
    rows = read_csv(summary_csv, ("method", "boat", "task", "flow", "failure_pct"))
    cells = {(r["method"], r["boat"], r["flow"]): float(r["failure_pct"])
             for r in rows if r["task"] == "all" and r["flow"] != "all"}
    if not cells:
        raise FigureError(f"{summary_csv}: no per-flow-family rows")
    methods = [m for m in METHODS if any(k[0] == m for k in cells)]
    families = [f for f in FLOW_FAMILIES if any(k[2] == f for k in cells)]
    mats = {b: np.array([[cells.get((m, b, f), np.nan) for f in families] for m in methods]) for b in BOATS}
    return methods, families, mats


def build(summary, pdf, png) -> None:
    plt = setup_matplotlib()
    import seaborn as sns

    methods, families, mats = failure_matrix(summary)
    n_learned = sum(m in MODELS for m in methods)
    fig, axes = plt.subplots(1, 2, figsize=(7.2, 0.3 * len(methods) + 1.6), sharey=True)
    for ax, boat in zip(axes, BOATS):
        sns.heatmap(mats[boat], ax=ax, vmin=0, vmax=100, cmap="Reds", annot=True, fmt=".0f", cbar=boat == BOATS[-1],
                    cbar_kws={"label": "failure [%]"}, linewidths=0.4, linecolor="white",
                    annot_kws={"fontsize": 6}, xticklabels=[FLOW_LABELS[f] for f in families],
                    yticklabels=[LABELS[m] for m in methods])
        if 0 < n_learned < len(methods):
            ax.axhline(n_learned, color="black", linewidth=1.2)
        ax.set_title(BOAT_LABELS[boat])
        ax.tick_params(axis="x", rotation=50)
        for t in ax.get_xticklabels():
            t.set_ha("right")
        ax.tick_params(axis="y", rotation=0)
    axes[0].set_ylabel("learned planners above, LOS references below" if any(m in LOS_METHODS for m in methods)
                       else "")
    fig.tight_layout()
    save_figure(fig, pdf, png)
