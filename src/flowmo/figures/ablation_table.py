"""Context-ablation table (paper: "Prediction-time context ablations"): FlowMo-WM's pos@20 and pos@60 with
inferred, zero and shuffled context, from ``results/eval/ablation.csv`` (mean and 95 % interval)."""

from __future__ import annotations

from flowmo.figures.common import FigureError, read_csv, write_table
from flowmo.names import REPORTED_HORIZONS as HORIZONS
from flowmo.names import reported_horizon

CONTEXT_LABELS = {"inferred": "Inferred context", "zero": "Zero context ($c_t=0$)", "shuffled": "Shuffled context"}


def values(ablation_csv) -> dict:
    """{(context, h): (mean, lo, hi)} for the position metric at the table's horizons."""
    rows = read_csv(ablation_csv, ("context", "h", "metric", "mean", "lo", "hi"))
    horizon = max(int(r["h"]) for r in rows)
    out = {}
    for r in rows:
        for h in HORIZONS:
            if r["metric"] == "position" and int(r["h"]) == reported_horizon(h, horizon):
                out[(r["context"], h)] = (float(r["mean"]), float(r["lo"]), float(r["hi"]))
    missing = [(c, h) for c in CONTEXT_LABELS for h in HORIZONS if (c, h) not in out]
    if missing:
        raise FigureError(f"{ablation_csv}: lacks position rows for {missing}")
    return out


def build(ablation, tex, csv, md) -> None:
    v = values(ablation)
    header = ["Context", "pos@20", "pos@20 95% CI", "pos@60", "pos@60 95% CI"]
    rows = []
    for c, label in CONTEXT_LABELS.items():
        cells = [label if c != "zero" else "Zero context"]
        for h in HORIZONS:
            m, lo, hi = v[(c, h)]
            cells += [f"{m:.3f}", f"[{lo:.3f}, {hi:.3f}]"]
        rows.append(cells)
    best = {(0, 1), (0, 3)} if all(v[("inferred", h)][0] <= v[(c, h)][0] for c in CONTEXT_LABELS
                                   for h in HORIZONS) else set()
    write_table({"tex": tex, "csv": csv, "md": md}, header, rows, best)
