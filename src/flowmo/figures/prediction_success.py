"""Figure "Learned world-model prediction and planning comparison" (paper: fig:prediction_success).

(A) open-loop position error over the rollout horizon for the four models, mean with its 95 % bootstrap
interval (``results/eval/prediction.csv``); (B) and (C) planning success per task for the twin and the
triangular boat, learned planners only, averaged over the flow families (``results/plan/summary.csv``).
"""

from __future__ import annotations

import numpy as np

from flowmo.figures.common import (
    BOAT_LABELS,
    COLORS,
    LABELS,
    MODELS,
    TASK_LABELS,
    FigureError,
    read_csv,
    save_figure,
    setup_matplotlib,
)
from flowmo.names import TASKS


def prediction_curves(prediction_csv) -> dict:
    """{model: (h, mean, lo, hi)} of the position error."""
    rows = read_csv(prediction_csv, ("model", "h", "metric", "mean", "lo", "hi"))
    out = {}
    for m in MODELS:
        sel = sorted((int(r["h"]), float(r["mean"]), float(r["lo"]), float(r["hi"]))
                     for r in rows if r["model"] == m and r["metric"] == "position")
        if sel:
            out[m] = tuple(np.array(c) for c in zip(*sel))
    if not out:
        raise FigureError(f"{prediction_csv}: no position rows for any model")
    return out


def success_per_task(summary_csv) -> dict:
    """{(model, boat, task): (success %, episodes)} from the summary's per-task rows."""
    rows = read_csv(summary_csv, ("method", "boat", "task", "flow", "success_pct", "episodes"))
    return {(r["method"], r["boat"], r["task"]): (float(r["success_pct"]), int(r["episodes"]))
            for r in rows if r["method"] in MODELS and r["task"] != "all" and r["flow"] == "all"}


def build(prediction, summary, pdf, png) -> None:
    plt = setup_matplotlib()
    curves = prediction_curves(prediction)
    succ = success_per_task(summary)
    fig, axes = plt.subplots(1, 3, figsize=(7.0, 2.3), gridspec_kw={"width_ratios": [1.2, 1, 1]})
    ax = axes[0]
    for m, (h, mean, lo, hi) in curves.items():
        ax.plot(h, mean, color=COLORS[m], label=LABELS[m], linewidth=1.3)
        ax.fill_between(h, lo, hi, color=COLORS[m], alpha=0.2, linewidth=0)
    ax.set_xlabel("rollout step h")
    ax.set_ylabel("position error [m]")
    ax.set_title("(A) open-loop prediction")
    ax.set_ylim(bottom=0)
    ax.legend(frameon=False, loc="upper left")
    tasks = [t for t in TASKS if any((m, b, t) in succ for m in MODELS for b in ("twin", "triangle"))]
    width = 0.8 / len(MODELS)
    for ax, boat, letter in ((axes[1], "twin", "B"), (axes[2], "triangle", "C")):
        x = np.arange(len(tasks))
        for k, m in enumerate(MODELS):
            vals = [succ.get((m, boat, t), (np.nan, 0))[0] for t in tasks]
            ax.bar(x + (k - (len(MODELS) - 1) / 2) * width, vals, width, color=COLORS[m], label=LABELS[m])
        ax.set_xticks(x, [TASK_LABELS[t] for t in tasks], rotation=30, ha="right")
        ax.set_ylim(0, 100)
        ax.set_ylabel("success [%]")
        n = {succ[(m, boat, t)][1] for m in MODELS for t in tasks if (m, boat, t) in succ}
        per_bar = f"{min(n)} episodes per bar" if len(n) == 1 else "episodes per bar vary"
        ax.set_title(f"({letter}) {BOAT_LABELS[boat].lower()}\n{per_bar}" if n else f"({letter}) {boat}")
    fig.tight_layout()
    save_figure(fig, pdf, png)
