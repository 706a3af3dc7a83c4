"""Supplementary figure: every model's pos@60 against the flow its windows meet, in and out of the training
distribution (the paper has none like it).

The Discussion: "when the flow magnitude, spatial gradient, or family is outside the training distribution, the
inferred context may extrapolate poorly". Left: pos@60 against the window's mean flow speed along the boat's
true path; right: against the mean spatial gradient of the flow there (``flowmo.ood.window_flow``). The test
split's bins are solid, each split outside the training distribution (``ood.splits``) continues them in its
own line style, with 95 % bootstrap intervals over episodes. Reads ``results/eval/ood_bins.csv``
(``flowmo.ood.summarize_ood``).
"""

from __future__ import annotations

import numpy as np

from flowmo.figures.common import COLORS, LABELS, FigureError, read_csv, save_figure, setup_matplotlib
from flowmo.names import MODELS

COLUMNS = ("split", "covariate", "bin_lo", "bin_hi", "model", "windows", "episodes", "mean", "lo", "hi")
PANELS = (("flow_speed", "window flow speed [m/s]"), ("flow_gradient", "window flow gradient [1/s]"))
STYLES = ("--", ":", "-.", (0, (5, 1, 1, 1)))
MARKERS = ("s", "^", "D", "v")


def _centre(r) -> float:
    lo = float(r["bin_lo"])
    return lo * 1.25 + 0.02 if r["bin_hi"] == "inf" else 0.5 * (lo + float(r["bin_hi"]))


def build(bins, pdf, png) -> None:
    rows = read_csv(bins, COLUMNS)
    splits = list(dict.fromkeys(r["split"] for r in rows))
    if "test" not in splits:
        raise FigureError(f"{bins}: no rows of the test split")
    others = [s for s in splits if s != "test"]
    plt = setup_matplotlib()
    fig, axes = plt.subplots(1, 2, figsize=(7.2, 3.2), sharey=True)
    for ax, (cov, xlabel) in zip(axes, PANELS):
        for k, m in enumerate(MODELS):
            for j, split in enumerate(["test", *others]):
                got = [r for r in rows if r["split"] == split and r["covariate"] == cov and r["model"] == m]
                if not got:
                    continue
                x = np.array([_centre(r) for r in got])
                x = x * (1 + 0.015 * (k - 1.5)) if cov == "flow_gradient" else x + 0.003 * (k - 1.5)
                y = np.array([float(r["mean"]) for r in got])
                err = [y - np.array([float(r["lo"]) for r in got]), np.array([float(r["hi"]) for r in got]) - y]
                style = "-" if split == "test" else STYLES[(j - 1) % len(STYLES)]
                ax.errorbar(x, y, yerr=err, color=COLORS[m], linestyle=style, linewidth=1, capsize=1.5,
                            marker="o" if split == "test" else MARKERS[(j - 1) % len(MARKERS)], ms=2.5,
                            label=f"{LABELS[m]}, {split}")
        if cov == "flow_gradient":
            ax.set_xscale("log")
        ax.set_xlabel(xlabel)
    axes[0].set_ylabel("pos@60 [m] (95 % bootstrap)")
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=len(MODELS), frameon=False, fontsize=5.5)
    fig.tight_layout(rect=(0, 0.08 + 0.05 * len(splits), 1, 1))
    save_figure(fig, pdf, png)
