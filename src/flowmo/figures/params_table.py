"""Parameter-count table (paper: "Training and Evaluation"): each model's parameters against the paper's,
from ``results/tables/params.csv``."""

from __future__ import annotations

from flowmo.figures.common import read_csv, write_table


def build(params, tex, md) -> None:
    rows = read_csv(params, ("model", "label", "params", "paper_params", "rel_diff_pct"))
    header = ["Model", "Parameters", "Paper", "Difference (%)"]
    # a model that is not the paper's has no paper count: its cells are a dash
    body = [[r["label"], f"{int(r['params']):,}", f"{int(r['paper_params']):,}" if r["paper_params"] else "-",
             f"{float(r['rel_diff_pct']):+.2f}" if r["rel_diff_pct"] else "-"] for r in rows]
    write_table({"tex": tex, "md": md}, header, body)
