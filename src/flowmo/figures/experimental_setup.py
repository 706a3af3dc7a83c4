"""Figure "Experimental setup and visual inputs" (paper: fig:setup).

(A) the two morphologies with their thrusters (positions and thrust directions from
``flowmo.sim.vehicles.MORPHOLOGIES``); (B) one instance of each planning task's route
(``flowmo.plan.tasks.sample_task``); (C) representative flow families as quiver plots over the workspace
(``flowmo.sim.make_flow`` at the config's ranges), each with one clean rendered frame's boat drawn in.
Drawn from the package's definitions and the master seed; it reads no results.
"""

from __future__ import annotations

import numpy as np

from flowmo.figures.common import BOAT_LABELS, FLOW_LABELS, TASK_LABELS, save_figure, setup_matplotlib

FAMILIES = ("uniform", "vortex", "double_gyre", "source_sink_pair", "shear", "turbulent_patch")


def _workspace(ax, title: str) -> None:
    """An axes showing the [0, 10]^2 workspace, without ticks."""
    ax.set_xlim(0, 10)
    ax.set_ylim(0, 10)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=7)


def build(cfg: dict, pdf, png) -> None:
    from matplotlib.patches import FancyArrow, Polygon

    from flowmo.figures.overlay import draw_flow, draw_goals, draw_trail
    from flowmo.plan.tasks import TASKS, sample_task
    from flowmo.render import HULL_COLORS
    from flowmo.seeding import rng_for
    from flowmo.sim import MORPHOLOGIES, make_flow

    plt = setup_matplotlib()
    fig = plt.figure(figsize=(7.2, 3.6))
    grid = fig.add_gridspec(2, 6, height_ratios=[1, 1])
    for k, boat in enumerate(("twin", "triangle")):
        ax = fig.add_subplot(grid[0, k])
        m = MORPHOLOGIES[boat]
        ax.add_patch(Polygon(m.hull, closed=True, facecolor=np.array(HULL_COLORS[boat]) / 255, edgecolor="black",
                             linewidth=0.8))
        for pos, ang, act in zip(m.thruster_pos, m.thruster_angle, m.active):
            if act:
                d = 0.18 * np.array([np.cos(ang), np.sin(ang)])
                ax.add_patch(FancyArrow(pos[0] - d[0], pos[1] - d[1], d[0], d[1], width=0.015,
                                        head_width=0.06, length_includes_head=True, color="#d62728"))
                ax.plot(*pos, "o", color="black", markersize=3)
        ax.set_xlim(-0.55, 0.55)
        ax.set_ylim(-0.45, 0.45)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"(A) {BOAT_LABELS[boat]}\n{int(m.active.sum())} thrusters", fontsize=7)
    for k, task in enumerate(TASKS):
        ax = fig.add_subplot(grid[0, 2 + k])
        inst = sample_task(task, rng_for(cfg["seed"], "setup-figure", task))
        route = np.vstack([inst.start[:2], inst.goals])
        draw_trail(ax, route, color="#1f77b4", linestyle=":")
        draw_goals(ax, inst.goals, color="#ff7f0e")
        ax.plot(*inst.start[:2], marker=(3, 0, np.degrees(inst.start[2]) - 90), color="black", markersize=6)
        for j, g in enumerate(inst.goals):
            ax.annotate(str(j + 1), g, textcoords="offset points", xytext=(3, 3), fontsize=5)
        _workspace(ax, f"(B) {TASK_LABELS[task]}")
    for k, fam in enumerate(FAMILIES):
        ax = fig.add_subplot(grid[1, k])
        flow = make_flow(fam, rng_for(cfg["seed"], "setup-figure", fam), cfg["sim"]["flows"])
        c = np.linspace(0, 10, 60)
        gx, gy = np.meshgrid(c, c)
        speed = np.linalg.norm(flow.velocity(np.stack([gx.ravel(), gy.ravel()], -1)), axis=1).reshape(gx.shape)
        ax.imshow(speed, extent=(0, 10, 0, 10), origin="lower", cmap="Blues", vmin=0, vmax=0.6)
        draw_flow(ax, flow, n=12, color="black", alpha=0.8, scale=5.0, width=0.006)
        _workspace(ax, f"(C) {FLOW_LABELS[fam]}")
    fig.tight_layout()
    save_figure(fig, pdf, png)
