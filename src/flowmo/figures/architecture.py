"""Figure "FlowMo-WM architecture" (paper: fig:architecture), drawn from the model definition.

Every box is labelled from the built model: the encoder's channels and embedding, the short branch's
GRU over the last K_z frames (``z_t``), the long branch's strided GRU and read-out (``c_t``), the base
dynamics F and the drift R with their widths, the zero-context residual z + F(z, a) + R(z, a, c) -
R(z, a, 0), the pose head; each with its parameter count.
"""

from __future__ import annotations


def describe(cfg: dict) -> dict:
    """Sizes and parameter counts of FlowMo-WM's parts from the ``models`` config (builds the model)."""
    from flowmo.models import build, model_section
    from flowmo.models import n_params as count
    from flowmo.models.flowmo import LONG, SHORT, STRIDE

    model = build("flowmo", model_section(cfg, "flowmo"))
    sec = model_section(cfg, "flowmo")
    return {
        "channels": list(sec["channels"]), "embed": sec["embed"], "z": sec["z_dim"], "c": sec["c_dim"],
        "long_hidden": sec["long_hidden"], "F": sec["transition_hidden"], "R": sec["drift_hidden"],
        "head": sec["head_hidden"], "K_z": len(SHORT), "K_c": len(LONG), "stride": STRIDE,
        "params": {"encoder": count(model.encoder), "short": count(model.short_gru),
                   "long": count(model.long_gru) + count(model.context_head), "F": count(model.F),
                   "R": count(model.R), "head": count(model.head), "total": count(model)},
    }


def build(cfg: dict, pdf, png) -> None:
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

    from flowmo.figures.common import save_figure, setup_matplotlib

    d = describe(cfg)
    p = d["params"]
    plt = setup_matplotlib()
    fig, ax = plt.subplots(figsize=(7.2, 2.8))
    ax.set_xlim(0, 100)
    ax.set_ylim(0, 40)
    ax.axis("off")

    def box(x, y, w, h, text, color):
        ax.add_patch(FancyBboxPatch((x, y), w, h, boxstyle="round,pad=0.4", facecolor=color, edgecolor="black",
                                    linewidth=0.7))
        ax.text(x + w / 2, y + h / 2, text, ha="center", va="center", fontsize=5.5)

    def arrow(a, b):
        ax.add_patch(FancyArrowPatch(a, b, arrowstyle="-|>", mutation_scale=7, linewidth=0.7, color="black"))

    box(1, 14, 12, 12, "image-action\nhistory\n32 frames $o_{t-31..t}$\nactions $a_{t-32..t-1}$", "#f0f0f0")
    ch = "-".join(str(c) for c in d["channels"])
    box(17, 14, 13, 12, f"shared CoordConv\nencoder\nconv {ch}\n-> {d['embed']}-d\n{p['encoder']:,} params",
        "#dbe9f6")
    box(35, 25, 18, 11, f"short branch\nGRU over last {d['K_z']} frames\n$z_t \\in \\mathbb{{R}}^{{{d['z']}}}$\n"
        f"{p['short']:,} params", "#fde0dd")
    box(35, 3, 18, 11, f"long branch\nGRU, {d['K_c']} frames at stride {d['stride']}\n"
        f"{d['long_hidden']} -> $c_t \\in \\mathbb{{R}}^{{{d['c']}}}$\n{p['long']:,} params", "#e5f5e0")
    box(57.5, 14, 27, 12, "zero-context residual transition\n$z_{t+1} = z_t + F(z_t,a_t)$\n"
        "$+ R(z_t,a_t,c_t) - R(z_t,a_t,0)$\n"
        f"F: {d['F']} x 2 ({p['F']:,} params)\nR: {d['R']} x 2 ({p['R']:,} params)", "#fff7bc")
    box(88.5, 14, 11, 12, f"pose head\n{d['head']} hidden\n$(x, y, \\cos, \\sin)$\n{p['head']:,} params", "#efedf5")
    arrow((13.6, 20), (16.4, 20))
    arrow((30.6, 22), (34.4, 30))
    arrow((30.6, 18), (34.4, 8.5))
    arrow((53.6, 30), (57.0, 23))
    arrow((53.6, 8.5), (57.0, 17))
    arrow((85.1, 20), (87.9, 20))
    ax.text(71, 32, "future actions $a_t, \\ldots, a_{t+H-1}$; $c_t$ held fixed", ha="center", fontsize=5.5)
    arrow((71, 31), (71, 27))
    ax.text(50, 0.2, f"FlowMo-WM: {p['total']:,} parameters in all (from the model definition)", ha="center",
            fontsize=6.5)
    save_figure(fig, pdf, png)
