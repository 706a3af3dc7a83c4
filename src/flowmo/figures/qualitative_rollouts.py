"""Figure "Representative FlowMo-WM planning rollouts" (paper: fig:qualitative_rollouts).

Rows: the grid's tasks, each with its own flow family (``row_flows``); for each boat, the first, middle and
final frame of one FlowMo-WM execution (the cell's first successful episode, else its first), rendered
with the clean renderer at ``FRAME_SIZE`` px, with the trajectory so far, the goals and the flow field
drawn over it.  Overlays are for the figure only; the model never sees them.  The flow instance is
recomputed from the cell's seed (``flowmo.plan.cell.cell_episodes``), the poses come from the cell's
trajectories file.
"""

from __future__ import annotations

import numpy as np

from flowmo.figures.common import BOAT_LABELS, BOATS, FLOW_LABELS, TASK_LABELS, save_figure, setup_matplotlib

FRAME_SIZE = 160
#: Preferred flow family per task, in order; a row takes the first the grid has and no earlier row took.
PREFERENCES = {
    "reach": ("vortex", "uniform", "none"),
    "station_keeping": ("uniform", "shear", "double_gyre", "none"),
    "square": ("double_gyre", "source_sink_pair", "turbulent_patch", "uniform", "none"),
    "zigzag": ("shear", "random_fourier", "gradient", "uniform", "none"),
}


def row_flows(tasks, flows) -> dict:
    """{task: flow family} for the figure's rows: a different family per row where the grid allows."""
    out, used = {}, set()
    for t in tasks:
        prefs = [f for f in (*PREFERENCES[t], *flows) if f in flows]
        pick = next((f for f in prefs if f not in used), prefs[0])
        out[t] = pick
        used.add(pick)
    return out


def row_inputs(cfg: dict) -> dict:
    """{``boat/task``: the FlowMo-WM cell's trajectories file} for the figure's rows under the run config."""
    tasks = cfg["plan"]["tasks"]
    flows = row_flows(tasks, cfg["plan"]["flows"])
    return {f"{b}/{t}": f"results/plan/flowmo/{b}/{t}/{flows[t]}.trajectories.npz" for b in BOATS for t in tasks}


def chosen_episode(arrays) -> int:
    ok = np.flatnonzero(arrays["success"])
    return int(ok[0]) if ok.size else 0


def build(cfg: dict, pdf, png, **trajectories) -> None:
    """``trajectories``: ``boat/task`` = the FlowMo-WM cell's trajectories file for the row's flow family."""
    trajectories = {tuple(key.split("/")): path for key, path in trajectories.items()}
    from flowmo.figures.overlay import draw_flow, draw_goals, draw_trail, show_frame
    from flowmo.plan.cell import cell_episodes, load_trajectories
    from flowmo.render import render

    plt = setup_matplotlib()
    tasks = [t for t in TASK_LABELS if any(k[1] == t for k in trajectories)]
    flows = row_flows(tasks, cfg["plan"]["flows"])
    fig, axes = plt.subplots(len(tasks), 6, figsize=(7.2, 1.25 * len(tasks) + 0.3), squeeze=False)
    for r, task in enumerate(tasks):
        for b, boat in enumerate(BOATS):
            arrays = load_trajectories(trajectories[(boat, task)])
            i = chosen_episode(arrays)
            steps = int(arrays["steps"][i])
            _, _, flow_list = cell_episodes(cfg, boat, task, flows[task], i + 1)
            poses = arrays["poses"][i, : steps + 1].astype(np.float64)
            goals = arrays["goals"][i, : int(arrays["n_goals"][i])]
            picks = (0, steps // 2, steps)
            frames = render(poses[list(picks)], boat, FRAME_SIZE)
            for k, (t, frame) in enumerate(zip(picks, frames)):
                ax = axes[r, 3 * b + k]
                show_frame(ax, frame)
                draw_flow(ax, flow_list[i], n=10, scale=4.0, width=0.006)
                draw_goals(ax, goals)
                draw_trail(ax, poses[: t + 1])
                ax.set_xticks([])
                ax.set_yticks([])
                ax.set_title(f"t = {t}", fontsize=6, pad=2)
                if k == 0 and b == 0:
                    ax.set_ylabel(f"{TASK_LABELS[task]}\n{FLOW_LABELS[flows[task]]}", fontsize=7)
            if r == 0:
                axes[0, 3 * b + 1].annotate(BOAT_LABELS[boat] + (" (success)" if arrays["success"][i] else ""),
                                            (0.5, 1.35), xycoords="axes fraction", ha="center", fontsize=8)
    fig.subplots_adjust(wspace=0.05, hspace=0.3)
    save_figure(fig, pdf, png)
