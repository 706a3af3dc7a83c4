"""Frozen linear probe table (paper: "Representation analysis"): held-out R^2 of ridge probes from each
model's features to momentum, local flow and episode drift, from ``results/eval/probes.csv``."""

from __future__ import annotations

from flowmo.figures.common import LABELS, MODELS, FigureError, read_csv, write_table
from flowmo.names import PAPER_PROBE_TARGETS as TARGETS

TARGET_LABELS = {"momentum": "Momentum", "local_flow": "Local flow", "drift": "Episode drift"}
FEATURE_LABELS = {"z": "$z_t$", "c": "$c_t$", "z+c": "$[z_t, c_t]$", "latent": "latent"}


def values(probes_csv) -> dict:
    rows = read_csv(probes_csv, ("model", "features", "target", "r2"))
    return {(r["model"], r["features"], r["target"]): float(r["r2"]) for r in rows}


def build(probes, tex, csv, md) -> None:
    v = values(probes)
    keys = sorted({(m, f) for m, f, _ in v}, key=lambda k: (MODELS.index(k[0]) if k[0] in MODELS else 99,
                                                           list(FEATURE_LABELS).index(k[1])
                                                           if k[1] in FEATURE_LABELS else 99))
    if not keys:
        raise FigureError(f"{probes}: no probe rows")
    header = ["Model", "Features"] + [f"R2 {TARGET_LABELS[t]}" for t in TARGETS]
    rows = []
    for m, f in keys:
        rows.append([LABELS.get(m, m), f]
                    + [f"{v[(m, f, t)]:.3f}" if (m, f, t) in v else "-" for t in TARGETS])
    write_table({"tex": tex, "csv": csv, "md": md}, header, rows)
