"""Table "Aggregate downstream planning results split by boat morphology" (paper: tab:planning_summary).

From ``results/plan/summary.csv`` (rows with task = flow = "all"): Succ. (%), Dist. (m, all episodes),
Energy and Steps (successful episodes) for each boat; learned planners in the upper block, LOS references
in the lower; in each block and column the best entry in bold (highest success, lowest otherwise; ties all
bold), compared on the printed values.
"""

from __future__ import annotations

from flowmo.figures.common import BOATS, LABELS, LOS_METHODS, MODELS, FigureError, read_csv, write_table

SUMMARY_COLUMNS = ("method", "boat", "task", "flow", "success_pct", "final_distance", "energy", "steps")
#: (summary column, header, format, better)
QUANTITIES = (("success_pct", "Succ.", "{:.1f}", max), ("final_distance", "Dist.", "{:.3f}", min),
              ("energy", "Energy", "{:.1f}", min), ("steps", "Steps", "{:.1f}", min))
DASH = "-"


def table_rows(summary_csv):
    """(header, rows with None as the block divider, bold cells) from the plan summary."""
    rows = read_csv(summary_csv, SUMMARY_COLUMNS)
    agg = {(r["method"], r["boat"]): r for r in rows if r["task"] == "all" and r["flow"] == "all"}
    header = ["Method"] + [f"{boat.capitalize()} {h}" for boat in BOATS for _, h, _, _ in QUANTITIES]
    out, bold, blocks = [], set(), []
    for block in (MODELS, LOS_METHODS):
        methods = [m for m in block if all((m, b) in agg for b in BOATS)]
        if not methods:
            continue
        if out:
            out.append(None)
        start = sum(r is not None for r in out)
        values = {}
        for i, m in enumerate(methods):
            cells = [LABELS[m]]
            for b in BOATS:
                for col, _, fmt, _ in QUANTITIES:
                    raw = agg[(m, b)][col]
                    cells.append(fmt.format(float(raw)) if raw != "" else DASH)
            out.append(cells)
            values[i] = cells
        for j in range(1, len(header)):
            better = QUANTITIES[(j - 1) % len(QUANTITIES)][3]
            printed = {i: float(c[j]) for i, c in values.items() if c[j] != DASH}
            if printed:
                best = better(printed.values())
                bold |= {(start + i, j) for i, v in printed.items() if v == best}
        blocks.append(methods)
    if not blocks:
        raise FigureError(f"{summary_csv}: no method has aggregate rows for both boats")
    return header, out, bold


LATEX_HEADER = (" & \\multicolumn{4}{c}{Twin} & \\multicolumn{4}{c}{Triangle} \\\\\n"
                "\\cmidrule(lr){2-5}\\cmidrule(lr){6-9}\n"
                "Method & Succ. $\\uparrow$ & Dist. $\\downarrow$ & Energy $\\downarrow$ & Steps $\\downarrow$ & "
                "Succ. $\\uparrow$ & Dist. $\\downarrow$ & Energy $\\downarrow$ & Steps $\\downarrow$ \\\\")


def build(summary, tex, csv, md) -> None:
    header, rows, bold = table_rows(summary)
    write_table({"tex": tex, "csv": csv, "md": md}, header, rows, bold, latex_header=LATEX_HEADER)
