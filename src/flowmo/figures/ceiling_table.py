"""Supplementary table (the paper has none like it): the planner's ceiling beside the learned planners.

Per boat and task, the success % with its 95 % Wilson interval of the shared planner over the true simulator
(``ceiling``, perfect prediction: ``results/plan/ceiling_summary.csv``) and of each learned planner over its
world model (``results/plan/summary.csv``), on the same paired episodes (the ceiling on the first
``plan.ceiling.episodes`` of each cell). Where the ceiling is low, the planner limits the task; where it is
high and a learned planner low, its model does.
"""

from __future__ import annotations

from flowmo.figures.common import FigureError, read_csv, write_table
from flowmo.names import BOAT_LABELS, BOATS, LABELS, MODELS, TASK_LABELS, TASKS
from flowmo.stats import wilson

COLUMNS = ("method", "boat", "task", "flow", "episodes", "successes")


def _rates(path) -> dict:
    """{(method, boat, task): (successes, episodes)} of a summary's rows over every flow family."""
    return {(r["method"], r["boat"], r["task"]): (int(r["successes"]), int(r["episodes"]))
            for r in read_csv(path, COLUMNS) if r["flow"] == "all"}


def _cell(k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return f"{100 * k / n:.1f} [{100 * lo:.1f}, {100 * hi:.1f}] ({k}/{n})"


def build(ceiling, summary, tex, csv, md) -> None:
    top, learned = _rates(ceiling), _rates(summary)
    models = [m for m in MODELS if any(key[0] == m for key in learned)]
    header = ["Boat", "Task", LABELS["ceiling"], *(LABELS[m] for m in models)]
    rows = []
    for boat in BOATS:
        tasks = [t for t in ("all", *TASKS) if ("ceiling", boat, t) in top]
        if not tasks:
            continue
        if rows:
            rows.append(None)
        for task in tasks:
            missing = [m for m in models if (m, boat, task) not in learned]
            if missing:
                raise FigureError(f"{summary}: no {boat} {task} rows of {missing}, which the ceiling has")
            rows.append([BOAT_LABELS[boat], "All tasks" if task == "all" else TASK_LABELS[task],
                         _cell(*top[("ceiling", boat, task)]), *(_cell(*learned[(m, boat, task)]) for m in models)])
    if not rows:
        raise FigureError(f"{ceiling}: no rows of the planner's ceiling")
    write_table({"tex": tex, "csv": csv, "md": md}, header, rows)
