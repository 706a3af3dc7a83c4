"""What every table and figure module shares: reading results, the house style, deterministic writers.

Byte-identical rebuilds: matplotlib's Agg and PDF backends with fixed fonts (the bundled DejaVu Sans), no
creation dates or software stamps in the metadata, a fixed SVG hash salt, and inputs read in a fixed order.
Every file is written through a temporary name and a rename.
"""

from __future__ import annotations

import io
from pathlib import Path

from flowmo.errors import FlowmoError
from flowmo.io import atomic_write_bytes, atomic_write_text, read_csv_rows, write_csv

# One colour per method, the same in every figure (learned: saturated; LOS: greys and muted): the registries'.
from flowmo.names import BOAT_LABELS, BOATS, COLORS, FLOW_LABELS, LABELS, LOS_METHODS, METHODS, MODELS, TASK_LABELS

__all__ = ["BOAT_LABELS", "BOATS", "COLORS", "FLOW_LABELS", "FigureError", "LABELS", "LOS_METHODS", "METHODS", "MODELS",
           "TASK_LABELS", "read_csv", "save_figure", "setup_matplotlib", "write_table"]


class FigureError(FlowmoError, ValueError):
    """A results file that a table or figure cannot be made from."""


def read_csv(path, columns) -> list[dict]:
    """Rows of the CSV ``path``, refusing a file without the expected ``columns``."""
    path = Path(path)
    try:
        fields, rows = read_csv_rows(path, FigureError)
    except FileNotFoundError:
        raise FigureError(f"{path}: results file does not exist") from None
    missing = [c for c in columns if c not in fields]
    if missing:
        raise FigureError(f"{path}: lacks column(s) {missing} (has {fields})")
    if not rows:
        raise FigureError(f"{path}: has no rows")
    return rows


def setup_matplotlib():
    """Agg backend and the house style; returns pyplot."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    plt.rcdefaults()
    plt.rcParams.update({
        "font.family": "DejaVu Sans",
        "font.size": 8,
        "axes.titlesize": 8,
        "axes.labelsize": 8,
        "legend.fontsize": 7,
        "xtick.labelsize": 7,
        "ytick.labelsize": 7,
        "axes.spines.top": False,
        "axes.spines.right": False,
        "svg.hashsalt": "flowmo-wm",
        "pdf.fonttype": 42,
        "savefig.dpi": 200,
        "figure.dpi": 100,
        "path.simplify": False,
    })
    return plt


def save_figure(fig, pdf, png) -> None:
    """Write ``fig`` as PDF and PNG with no dates or version stamps (same figure, same bytes)."""
    import matplotlib.pyplot as plt

    for path, fmt, meta in ((pdf, "pdf", {"CreationDate": None, "ModDate": None, "Producer": None,
                                          "Creator": None}),
                            (png, "png", {"Software": None})):
        if path is None:
            continue
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, metadata=meta, bbox_inches="tight", pad_inches=0.02)
        atomic_write_bytes(path, buf.getvalue())
    plt.close(fig)


def write_table(stem_paths: dict, header, rows, bold=None, latex_header=None) -> None:
    """One table as CSV, Markdown and LaTeX (``stem_paths`` maps csv/md/tex to paths; any may be absent).

    ``rows`` are lists of already formatted strings; ``bold`` a set of (row, column) to set in bold;
    ``latex_header`` replaces the LaTeX tabular's header rows (a string of LaTeX lines).
    Rows equal to None are block dividers (a rule in LaTeX, nothing in CSV and Markdown).
    """
    bold = bold or set()
    body = [r for r in rows if r is not None]
    if "csv" in stem_paths:
        write_csv(stem_paths["csv"], header, body)
    if "md" in stem_paths:
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        i = 0
        for r in rows:
            if r is None:
                continue
            cells = [f"**{c}**" if (i, j) in bold else c for j, c in enumerate(r)]
            lines.append("| " + " | ".join(cells) + " |")
            i += 1
        atomic_write_text(stem_paths["md"], "\n".join(lines) + "\n")
    if "tex" in stem_paths:
        cols = "l" + "r" * (len(header) - 1)
        lines = [f"\\begin{{tabular}}{{{cols}}}", "\\toprule"]
        lines += [latex_header] if latex_header else [" & ".join(_tex(h) for h in header) + " \\\\"]
        lines.append("\\midrule")
        i = 0
        for r in rows:
            if r is None:
                lines.append("\\midrule")
                continue
            cells = [f"\\textbf{{{_tex(c)}}}" if (i, j) in bold else _tex(c) for j, c in enumerate(r)]
            lines.append(" & ".join(cells) + " \\\\")
            i += 1
        lines += ["\\bottomrule", "\\end{tabular}"]
        atomic_write_text(stem_paths["tex"], "\n".join(lines) + "\n")


def _tex(s: str) -> str:
    return (str(s).replace("\\", "\\textbackslash{}").replace("&", "\\&").replace("%", "\\%")
            .replace("_", "\\_").replace("#", "\\#"))
